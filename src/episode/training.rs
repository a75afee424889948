//! The episodes' default stability model: grasp sequences recorded from initial grasps of the
//! benchmark's distribution (the same sampler, the same dynamic approach and close) on the
//! object kinds and sizes the experience database holds, never on the benchmark's own objects;
//! labelled by the lift; an SVM trained on them as `grasplab stability train` trains.

use rayon::prelude::*;
use serde::Serialize;
use serde_json::json;

use super::controller::{ShakeSpec, lift_test};
use crate::collect::Recorder;
use crate::experience::initial::with_initial_trial;
use crate::experience::planner::sample_seed;
use crate::model::{HandModel, ObjectModel};
use crate::sim::controller;
use crate::sim::trial::{Diverged, Phase};
use crate::stability::FeatureLayout;
use crate::stability::dataset::{Dataset, Sequence};
use crate::tactile::{SkinLayout, TactileSensor};

/// The training objects: the database's mugs, bottles and vases at its own sizes.
pub const TRAINING_OBJECTS: [&str; 9] = [
    "mug-s", "mug-m", "mug-l", "bottle-s", "bottle-m", "bottle-l", "vase-s", "vase-m", "vase-l",
];

/// What the training set is made of.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrainingSettings {
    /// The objects.
    pub objects: Vec<String>,
    /// Sequences simulated per object (invalid pre-grasps and blow-ups give none).
    pub per_object: usize,
    /// Seed of every draw.
    pub seed: u64,
    /// Initial palm pitch from straight down (min, max), degrees.
    pub pitch_deg: [f32; 2],
    /// Initial approach depth past the near surface (min, max), m.
    pub depth: [f32; 2],
    /// The shake of the lift test that labels the grasps (the episodes' own).
    pub shake: Option<ShakeSpec>,
    /// Friction coefficient of the hand's surfaces (the episodes' own).
    pub hand_friction: f32,
    /// Train with the contact gate (a sample without pad pressure is unstable).
    pub contact_gate: bool,
    /// How the pads' moments enter the SVM.
    pub moments: crate::stability::Moments,
}

impl Default for TrainingSettings {
    fn default() -> Self {
        TrainingSettings {
            objects: TRAINING_OBJECTS.iter().map(|s| s.to_string()).collect(),
            per_object: 60,
            seed: 7,
            pitch_deg: [0.0, 90.0],
            depth: [-0.02, 0.03],
            shake: Some(ShakeSpec::default()),
            hand_friction: crate::model::scene::PhysicsSpec::default().hand_friction,
            contact_gate: true,
            moments: crate::stability::Moments::Raw,
        }
    }
}

/// One training sequence: initial grasp `index` of `object`, its close recorded, then the
/// lift test. `None` when no pre-grasp started clear or the physics blew up.
fn sequence(
    hand: &HandModel,
    skin: &SkinLayout,
    layout: &FeatureLayout,
    object: &ObjectModel,
    s: &TrainingSettings,
    index: usize,
) -> Option<Sequence> {
    let seed = sample_seed(s.seed, &object.name, index as u64);
    let (outcome, rec) = with_initial_trial(hand, object, s.pitch_deg, s.depth, s.hand_friction, seed, |trial, _| {
        let sensor = TactileSensor::new(hand, skin, 0, seed, false);
        let mut rec = Recorder::new(sensor, layout, &[Phase::Close]);
        let outcome = (|| -> Result<_, Diverged> {
            controller::approach_and_close(trial, &mut rec)?;
            Ok(lift_test(trial, s.shake, &mut rec)?.0)
        })();
        (outcome, rec)
    })?;
    let outcome = outcome.ok()?;
    let label = outcome.stable()?;
    Some(Sequence {
        id: 0,
        object: object.name.clone(),
        family: "uniform".into(),
        label,
        outcome: outcome.name().to_string(),
        times: rec.times,
        rows: rec.rows,
    })
}

/// Record the training set (in parallel in the current rayon pool; the dataset depends only on
/// the settings). `tick` is called once per simulated candidate.
pub fn collect(hand: &HandModel, objects: &[ObjectModel], s: &TrainingSettings, tick: &(dyn Fn() + Sync)) -> Dataset {
    let skin = SkinLayout::new(hand);
    let layout = FeatureLayout::for_hand(hand);
    let units: Vec<(usize, usize)> = (0..objects.len())
        .flat_map(|o| (0..s.per_object).map(move |i| (o, i)))
        .collect();
    let got: Vec<Option<Sequence>> = units
        .par_iter()
        .map(|&(o, i)| {
            let q = sequence(hand, &skin, &layout, &objects[o], s, i);
            tick();
            q
        })
        .collect();
    let mut sequences: Vec<Sequence> = got.into_iter().flatten().collect();
    for (k, q) in sequences.iter_mut().enumerate() {
        q.id = k;
    }
    let stable = sequences.iter().filter(|q| q.label).count();
    let meta = json!({
        "hand": hand.name,
        "preset": "episodes",
        "seed": s.seed,
        "sequences": sequences.len(),
        "candidates_simulated": units.len(),
        "stable": stable,
        "unstable": sequences.len() - stable,
        "objects": s.objects,
        "features": layout.names,
        "joints": layout.joints.iter().map(|&j| hand.joints[j].name.clone()).collect::<Vec<_>>(),
        "sequence": "every control step of the initial grasp's close (until the fingers stall), the samples the episodes' estimator sees",
        "label": "1: the object was held after the lift and hold; 0: dropped, or the hand closed on nothing",
        "units": {"time": "s", "moments": "kPa (x = column, y = row, raw moments up to order 2)", "joints": "rad or m"},
    });
    Dataset {
        meta,
        features: layout.names.clone(),
        sequences,
    }
}
