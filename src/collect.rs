//! The simulation side of continuous stability: recording the paper's datasets (grasp sequences
//! of the skin's moments and the joints, labelled by the lift) and running a trained estimator
//! inside a trial, where it can end the close.
//!
//! A sequence is one standard trial on a basket whose arrangement is drawn anew for every
//! sequence (the paper's Figure 5): a few everyday objects at random places and yaws, one of them
//! the target; a pre-grasp from the top, tilted-top or side family with any roll; the approach
//! until a palm pad reports contact; the close until the fingers stall; every control step of
//! approach and close recorded; the lift; label = held. Invalid pre-grasps and blow-ups give no
//! sequence.

use std::collections::BTreeMap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde_json::json;

use crate::model::scene::{ApproachStop, GraspFamily, ObjectSpec, Scene, SupportKind};
use crate::model::{HandModel, ObjectModel};
use crate::sim::trial::{Flow, Phase, StepObserver, StepView, TrialSetup};
use crate::sim::{Outcome, run_trial, trial_seed};
use crate::stability::dataset::{Dataset, Sequence};
use crate::stability::{Estimate, Estimator, FeatureLayout, StabilityModel};
use crate::tactile::{SkinLayout, TactileSensor};

/// A dataset recipe: the paper's D1 and D2 differ in seed and object set.
#[derive(Clone, Copy, Debug)]
pub struct Preset {
    /// `d1` or `d2`.
    pub name: &'static str,
    /// Seed of the arrangements and pre-grasps.
    pub seed: u64,
    /// Sequences (the paper's counts).
    pub sequences: usize,
    /// The objects drawn from.
    pub objects: &'static [&'static str],
    /// Objects in the basket per sequence.
    pub per_basket: usize,
}

/// The two presets.
pub const PRESETS: [Preset; 2] = [
    Preset {
        name: "d1",
        seed: 101,
        sequences: 165,
        objects: &[
            "mug-m",
            "bottle-s",
            "bottle-m",
            "vase-s",
            "vase-m",
            "mug-l",
            "hammer-m",
            "screwdriver-m",
        ],
        per_basket: 3,
    },
    Preset {
        name: "d2",
        seed: 202,
        sequences: 158,
        objects: &[
            "mug-s", "mug-l", "bottle-m", "vase-m", "sphere", "capsule", "cone", "hammer-s",
        ],
        per_basket: 3,
    },
];

/// A preset by name.
pub fn preset(name: &str) -> Option<Preset> {
    PRESETS.iter().copied().find(|p| p.name == name)
}

/// Everything a collection shares: the base scene (hand, physics, controller), the hand, its
/// skin and feature layout, the preset's objects.
pub struct Collector<'a> {
    base: Scene,
    hand: &'a HandModel,
    skin: SkinLayout,
    layout: FeatureLayout,
    preset: Preset,
    seed: u64,
    models: BTreeMap<&'static str, ObjectModel>,
}

impl<'a> Collector<'a> {
    /// A collector for `preset` with `hand`, on top of `base` (its physics, controller, grasp
    /// jitter and support height; the support becomes the basket, the family `mixed`, the
    /// approach ends on the palm pads).
    pub fn new(base: &Scene, hand: &'a HandModel, preset: Preset, seed: u64) -> crate::Result<Collector<'a>> {
        let mut base = base.clone();
        base.support.kind = SupportKind::Basket;
        base.grasp.family = GraspFamily::Mixed;
        base.grasp.explicit = None;
        base.controller.approach_stop = ApproachStop::PalmPads;
        let mut models = BTreeMap::new();
        for &name in preset.objects {
            let spec = ObjectSpec {
                name: name.into(),
                ..ObjectSpec::default()
            };
            models.insert(name, crate::model::builtin::resolve_object(&spec)?);
        }
        Ok(Collector {
            base,
            hand,
            skin: SkinLayout::new(hand),
            layout: FeatureLayout::for_hand(hand),
            preset,
            seed,
            models,
        })
    }

    /// The scene of candidate sequence `index`: objects drawn from the preset and placed apart on
    /// the basket floor at random yaws, one of them the target.
    pub fn scene(&self, index: usize) -> Scene {
        let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(self.seed ^ 0x5CE7E, index));
        let mut scene = self.base.clone();
        // Trial `index` of a run with the collection's seed draws the pre-grasp.
        scene.seed = self.seed;
        let [hx, hy] = [scene.support.size[0] / 2.0, scene.support.size[1] / 2.0];
        let mut names: Vec<&'static str> = self.preset.objects.to_vec();
        let mut placed: Vec<(ObjectSpec, [f32; 2], f32)> = Vec::new();
        while placed.len() < self.preset.per_basket && !names.is_empty() {
            let name = names.swap_remove(rng.random_range(0..names.len()));
            let model = &self.models[name];
            // Footprint: the farthest the object reaches across the floor from its base.
            let r = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
                .iter()
                .map(|d| model.support_distance(rapier3d::math::Vector::new(d[0], d[1], 0.0)))
                .fold(0.0f32, f32::max);
            for _ in 0..100 {
                let p = [
                    rng.random_range(-1.0f32..=1.0) * (hx - r).max(0.0),
                    rng.random_range(-1.0f32..=1.0) * (hy - r).max(0.0),
                ];
                let clear = placed.iter().all(|(_, q, rq)| {
                    let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                    d > r + rq + 0.01
                });
                if clear {
                    let spec = ObjectSpec {
                        name: name.into(),
                        position: p,
                        yaw: rng.random_range(0.0..std::f32::consts::TAU),
                        ..ObjectSpec::default()
                    };
                    placed.push((spec, p, r));
                    break;
                }
            }
        }
        // Never empty: the first object always fits (alone it is clear of everything, and a
        // basket smaller than its footprint puts it in the middle).
        scene.target = rng.random_range(0..placed.len());
        scene.objects = placed.into_iter().map(|(s, _, _)| s).collect();
        scene.trials = 1;
        scene
    }

    /// Simulate candidate sequence `index`; `None` when its pre-grasp was invalid or the physics
    /// blew up (no label).
    pub fn sequence(&self, index: usize) -> Option<Sequence> {
        let scene = self.scene(index);
        let objects: Vec<ObjectModel> = scene
            .objects
            .iter()
            .map(|o| self.models[o.name.as_str()].clone())
            .collect();
        let setup = TrialSetup {
            scene: &scene,
            hand: self.hand,
            objects: &objects,
            record: false,
        };
        let noise_seed = trial_seed(self.seed, index);
        let sensor =
            TactileSensor::new(self.hand, &self.skin, scene.target, noise_seed, false).stop_on_palm_contact(true);
        let mut rec = Recorder::new(sensor, &self.layout, &[Phase::Approach, Phase::Close]);
        let r = run_trial(&setup, index, &mut rec);
        let label = r.outcome.stable()?;
        (!rec.rows.is_empty()).then(|| Sequence {
            id: index,
            object: scene.objects[scene.target].name.clone(),
            family: r.pregrasp.family.clone(),
            label,
            outcome: r.outcome.name().to_string(),
            times: rec.times,
            rows: rec.rows,
        })
    }

    /// Collect `n` sequences: candidates are simulated in parallel (in the current rayon pool)
    /// and kept in index order, so the dataset depends only on the seed. `tick` is called once
    /// per candidate.
    pub fn collect(&self, n: usize, tick: &(dyn Fn() + Sync)) -> Dataset {
        let mut sequences: Vec<Sequence> = Vec::with_capacity(n);
        let mut next = 0;
        while sequences.len() < n {
            let want = n - sequences.len();
            let batch = want + want / 4 + 4;
            let got: Vec<Option<Sequence>> = (next..next + batch)
                .into_par_iter()
                .map(|i| {
                    let s = self.sequence(i);
                    tick();
                    s
                })
                .collect();
            next += batch;
            sequences.extend(got.into_iter().flatten().take(want));
            if next > 20 * n + 100 {
                break; // a scene where almost nothing is valid: return what there is
            }
        }
        for (k, s) in sequences.iter_mut().enumerate() {
            s.id = k;
        }
        let (stable, unstable) = {
            let s = sequences.iter().filter(|s| s.label).count();
            (s, sequences.len() - s)
        };
        let meta = json!({
            "hand": self.hand.name,
            "preset": self.preset.name,
            "seed": self.seed,
            "sequences": sequences.len(),
            "candidates_simulated": next,
            "stable": stable,
            "unstable": unstable,
            "objects": self.preset.objects,
            "objects_per_basket": self.preset.per_basket,
            "features": self.layout.names,
            "joints": self.layout.joints.iter().map(|&j| self.hand.joints[j].name.clone()).collect::<Vec<_>>(),
            "pads": self.skin.pads.iter().map(|p| json!({
                "name": p.name, "link": self.hand.bodies[p.body].name,
                "rows": p.rows, "cols": p.cols, "address": p.address, "size": p.size(),
            })).collect::<Vec<_>>(),
            "dt": self.base.physics.dt,
            "sequence": "every control step from the start of the approach (until a palm pad reports contact) to the end of the close (all closing joints stalled)",
            "label": "1: the object was held after a 10 cm lift and hold; 0: dropped, or the hand closed on nothing",
            "units": {"time": "s", "moments": "kPa (x = column, y = row, raw moments up to order 2)", "joints": "rad or m"},
        });
        Dataset {
            meta,
            features: self.layout.names.clone(),
            sequences,
        }
    }
}

/// Records the features of every step in `phases`, the skin read every step.
pub(crate) struct Recorder<'a> {
    sensor: TactileSensor<'a>,
    layout: &'a FeatureLayout,
    phases: &'static [Phase],
    /// Time of each recorded step, s.
    pub times: Vec<f64>,
    /// Features of each recorded step.
    pub rows: Vec<Vec<f64>>,
    scratch: Vec<f64>,
}

impl<'a> Recorder<'a> {
    /// A recorder of the steps in `phases`.
    pub(crate) fn new(sensor: TactileSensor<'a>, layout: &'a FeatureLayout, phases: &'static [Phase]) -> Self {
        Recorder {
            sensor,
            layout,
            phases,
            times: Vec::new(),
            rows: Vec::new(),
            scratch: Vec::new(),
        }
    }
}

impl StepObserver for Recorder<'_> {
    fn observe(&mut self, view: &StepView) -> Flow {
        let flow = self.sensor.observe(view);
        if self.phases.contains(&view.phase) {
            self.layout.extract(&self.sensor.last, &mut self.scratch);
            self.times.push(view.time as f64);
            self.rows.push(self.scratch.clone());
        }
        flow
    }
}

/// When the estimator declared a trial's grasp stable.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Decision {
    /// Sample of the sequence (0: the first approach step).
    pub sample: usize,
    /// Trial step.
    pub step: usize,
    /// Simulated time, s.
    pub time: f32,
    /// Closing steps done when it fired (0 when it fired during the approach).
    pub close_step: usize,
}

/// The skin and the stability estimator inside a trial: every approach and close step goes
/// through features, SVM and filter; with `early_stop`, the close ends at the step the grasp is
/// declared stable (the fingers keep their grip for the lift).
pub struct StabilityWatch<'a> {
    /// The skin.
    pub sensor: TactileSensor<'a>,
    layout: FeatureLayout,
    estimator: Estimator<'a>,
    features: Vec<f64>,
    early_stop: bool,
    samples: usize,
    close_steps: usize,
    /// The latest estimate.
    pub last: Option<Estimate>,
    /// When the grasp was declared stable.
    pub decision: Option<Decision>,
}

impl<'a> StabilityWatch<'a> {
    /// A watch with `model` (checked against the hand's feature layout by the caller).
    pub fn new(sensor: TactileSensor<'a>, hand: &HandModel, model: &'a StabilityModel, early_stop: bool) -> Self {
        StabilityWatch {
            sensor,
            layout: FeatureLayout::for_hand(hand),
            estimator: Estimator::new(model),
            features: Vec::new(),
            early_stop,
            samples: 0,
            close_steps: 0,
            last: None,
            decision: None,
        }
    }

    /// Closing steps seen.
    pub fn close_steps(&self) -> usize {
        self.close_steps
    }
}

impl StepObserver for StabilityWatch<'_> {
    fn observe(&mut self, view: &StepView) -> Flow {
        let flow = self.sensor.observe(view);
        if !matches!(view.phase, Phase::Approach | Phase::Close) {
            return flow;
        }
        if view.phase == Phase::Close {
            self.close_steps += 1;
        }
        self.layout.extract(&self.sensor.last, &mut self.features);
        let e = self.estimator.update(&self.features);
        self.last = Some(e);
        if e.stable && self.decision.is_none() {
            self.decision = Some(Decision {
                sample: self.samples,
                step: view.step,
                time: view.time,
                close_step: self.close_steps,
            });
        }
        self.samples += 1;
        if self.early_stop && e.stable && view.phase == Phase::Close {
            return Flow::Stop;
        }
        flow
    }
}

/// What a trial with the estimator did: the decision, the outcome with and without the early
/// stop (the same trial run twice), and the close lengths.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EarlyStop {
    /// When the grasp was declared stable (null: never).
    pub decision: Option<Decision>,
    /// Decision closing steps as a fraction of the full close (null: never declared).
    pub decision_fraction: Option<f64>,
    /// Outcome of the trial whose close the estimator ended.
    pub outcome: Outcome,
    /// Outcome of the same trial closed until stall.
    pub full_close_outcome: Outcome,
    /// Closing time with the early stop, s.
    pub closing_time: f32,
    /// Closing time of the full close, s.
    pub full_closing_time: f32,
}

/// Outcome of a trial index with and without the estimator's early stop.
pub fn early_stop_trial(
    setup: &TrialSetup,
    skin: &SkinLayout,
    model: &StabilityModel,
    index: usize,
) -> (crate::sim::TrialResult, EarlyStop) {
    let palm = setup.scene.controller.approach_stop == ApproachStop::PalmPads;
    let seed = trial_seed(setup.scene.seed, index);
    let sensor = |s| TactileSensor::new(setup.hand, skin, setup.scene.target, s, false).stop_on_palm_contact(palm);
    let mut full = StabilityWatch::new(sensor(seed), setup.hand, model, false);
    let r_full = run_trial(setup, index, &mut full);
    let mut early = StabilityWatch::new(sensor(seed), setup.hand, model, true);
    let r = run_trial(setup, index, &mut early);
    let decision = early.decision;
    let fraction = decision.map(|d| d.close_step as f64 / full.close_steps().max(1) as f64);
    let report = EarlyStop {
        decision,
        decision_fraction: fraction,
        outcome: r.outcome,
        full_close_outcome: r_full.outcome,
        closing_time: r.closing_time,
        full_closing_time: r_full.closing_time,
    };
    (r, report)
}
