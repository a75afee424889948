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
use crate::experience::planned::{PlannedGrasps, PoseSigma, draw, planned_start, with_planned_trial};
use crate::experience::planner::sample_seed;
use crate::model::{HandModel, ObjectModel};
use crate::sim::controller;
use crate::sim::controller::TransportSpec;
use crate::sim::trial::{Diverged, Phase};
use crate::stability::FeatureLayout;
use crate::stability::dataset::{Dataset, Sequence};
use crate::tactile::{SkinLayout, TactileSensor};

/// The training objects: the database's mugs, bottles and vases at its own sizes.
pub const TRAINING_OBJECTS: [&str; 9] = [
    "mug-s", "mug-m", "mug-l", "bottle-s", "bottle-m", "bottle-l", "vase-s", "vase-m", "vase-l",
];

/// Friction coefficient of the hand's surfaces in episodes: rubber on plastic or glazed ceramic
/// (the main job's and its training set's).
pub const EPISODE_HAND_FRICTION: f32 = 0.6;
/// Friction coefficient of the objects' surfaces in episodes (the solver takes the mean of the
/// two).
pub const EPISODE_OBJECT_FRICTION: f32 = 0.6;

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
    /// The transport test of the lift that labels the grasps (the episodes' own).
    pub transport: Option<TransportSpec>,
    /// Friction coefficient of the hand's surfaces (the episodes' own).
    pub hand_friction: f32,
    /// Friction coefficient of the objects' surfaces (the episodes' own).
    pub object_friction: f32,
    /// Under the pose-uncertainty protocol: its sigmas, and the grasps start from the training
    /// objects' planned grasps (see [`collect`]); `None`: from blind pre-grasps in `pitch_deg`
    /// and `depth`.
    pub pose_error: Option<PoseSigma>,
    /// Planned grasps per object under the pose-uncertainty protocol.
    pub planned_grasps: usize,
    /// Hand poses its planning stage samples per object.
    pub plan_samples: usize,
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
            shake: None,
            transport: Some(TransportSpec::default()),
            hand_friction: EPISODE_HAND_FRICTION,
            object_friction: EPISODE_OBJECT_FRICTION,
            pose_error: None,
            planned_grasps: 0,
            plan_samples: 0,
            contact_gate: true,
            moments: crate::stability::Moments::Raw,
        }
    }
}

/// One training sequence: grasp `index` of `object` (an initial grasp, or under pose
/// uncertainty one of `planned` on the object where it really stands), its close recorded, then
/// the lift test. `None` when no start was clear or the physics blew up.
fn sequence(
    hand: &HandModel,
    skin: &SkinLayout,
    layout: &FeatureLayout,
    object: &ObjectModel,
    planned: Option<&PlannedGrasps>,
    s: &TrainingSettings,
    index: usize,
) -> Option<Sequence> {
    let seed = sample_seed(s.seed, &object.name, index as u64);
    let record = |trial: &mut crate::sim::Trial| {
        let sensor = TactileSensor::new(hand, skin, 0, seed, false);
        let mut rec = Recorder::new(sensor, layout, &[Phase::Close]);
        let outcome = (|| -> Result<_, Diverged> {
            controller::approach_and_close(trial, &mut rec)?;
            Ok(lift_test(trial, s.shake, s.transport.as_ref(), &mut rec)?.0)
        })();
        (outcome, rec)
    };
    let (outcome, rec) = match (s.pose_error, planned) {
        (Some(_), None) => return None,
        (Some(sigma), Some(p)) => {
            // An object the planner found no grasp on gives no sequences.
            if p.grasps.is_empty() {
                return None;
            }
            let d = draw(seed, p.grasps.len(), sigma);
            let start = planned_start(hand, object, &p.grasps[d.grasp], &d, s.hand_friction, seed)?;
            with_planned_trial(hand, object, &start, record)?
        }
        (None, _) => with_initial_trial(hand, object, s.pitch_deg, s.depth, s.hand_friction, seed, |trial, _| {
            record(trial)
        })?,
    };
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

/// Every candidate's label as [`collect`] records it, in candidate order (object by object, then
/// index): `None` where it gives no sequence (no clear start, a blow-up). What the accuracy guard
/// pairs between two binaries.
pub fn labels(hand: &HandModel, objects: &[ObjectModel], s: &TrainingSettings) -> Vec<Option<bool>> {
    candidates(hand, objects, &[], s, &|| {})
        .into_iter()
        .map(|q| q.map(|q| q.label))
        .collect()
}

/// Every candidate's sequence, in candidate order (object by object, then index), in parallel in
/// the current rayon pool; `tick` is called once per candidate.
fn candidates(
    hand: &HandModel,
    objects: &[ObjectModel],
    planned: &[PlannedGrasps],
    s: &TrainingSettings,
    tick: &(dyn Fn() + Sync),
) -> Vec<Option<Sequence>> {
    let skin = SkinLayout::new(hand);
    let layout = FeatureLayout::for_hand(hand);
    let units: Vec<(usize, usize)> = (0..objects.len())
        .flat_map(|o| (0..s.per_object).map(move |i| (o, i)))
        .collect();
    units
        .par_iter()
        .map(|&(o, i)| {
            let q = sequence(hand, &skin, &layout, &objects[o], planned.get(o), s, i);
            tick();
            q
        })
        .collect()
}

/// Record the training set (in parallel in the current rayon pool; the dataset depends only on
/// the settings and `planned`, each object's planned grasps in `objects`' order, which only the
/// pose-uncertainty protocol reads). `tick` is called once per simulated candidate.
pub fn collect(
    hand: &HandModel,
    objects: &[ObjectModel],
    planned: &[PlannedGrasps],
    s: &TrainingSettings,
    tick: &(dyn Fn() + Sync),
) -> Dataset {
    let got = candidates(hand, objects, planned, s, tick);
    let candidates_simulated = got.len();
    let layout = FeatureLayout::for_hand(hand);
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
        "candidates_simulated": candidates_simulated,
        "stable": stable,
        "unstable": sequences.len() - stable,
        "objects": s.objects,
        "features": layout.names,
        "joints": layout.joints.iter().map(|&j| hand.joints[j].name.clone()).collect::<Vec<_>>(),
        "protocol": if s.pose_error.is_some() { "pose-uncertainty" } else { "random-pregrasp" },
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
