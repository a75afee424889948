//! Planned grasps and their execution under pose uncertainty: the grasps a planner would send
//! for an object (the database's planner on the object's exact model, the best by epsilon with
//! distinct poses), and the start of one of them on an object that stands elsewhere than the
//! planner believed. The main job's pose-uncertainty protocol ([`crate::bench::protocol`]) and
//! the stability model's training set under it start from here.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rapier3d::math::{Pose, Vector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::adjust::{preshape_with_dofs, record_pose};
use super::kinematic::{KinematicHand, Target};
use super::planner::{PlanSettings, SampleOutcome, plan_sample};
use super::record::GraspRecord;
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};
use crate::sim::script::trial_seed;
use crate::sim::trial::{Trial, TrialSetup, object_poses, start_blocked};
use crate::sim::world::preshape_locks;

/// The pose error's standard deviations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseSigma {
    /// Of the object's shift along each support-plane axis, m.
    pub xy: f32,
    /// Of the object's turn about the vertical, rad.
    pub yaw: f32,
}

/// Two planned grasps are distinct when their palms are this far apart, m, ...
pub const DISTINCT_SHIFT: f32 = 0.01;
/// ... or turned by this much, degrees.
pub const DISTINCT_TURN_DEG: f32 = 15.0;

/// The planner's grasps on one object: the best by epsilon, with distinct poses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedGrasps {
    /// The object.
    pub object: String,
    /// Hand poses sampled.
    pub samples: usize,
    /// Grasps the planner kept (epsilon above its threshold).
    pub kept: usize,
    /// The chosen grasps, best first (palm frame in the object frame).
    pub grasps: Vec<GraspRecord>,
}

/// Plan grasps on `object` alone on the table, as the experience database's planner does
/// (`settings.samples` poses, in parallel in the current rayon pool), and keep the best `k` by
/// epsilon whose poses are distinct from every better one. Depends only on the arguments.
pub fn plan_grasps(
    khand: &KinematicHand,
    object: &ObjectModel,
    settings: &PlanSettings,
    seed: u64,
    k: usize,
) -> PlannedGrasps {
    let target = Target::new(object, settings.kinematic.support);
    let mut kept: Vec<GraspRecord> = (0..settings.samples as u64)
        .into_par_iter()
        .filter_map(|i| match plan_sample(khand, &target, settings, seed, i) {
            SampleOutcome::Kept(r) => Some(*r),
            _ => None,
        })
        .collect();
    let total = kept.len();
    kept.sort_by(|a, b| b.epsilon.total_cmp(&a.epsilon).then(a.sample.cmp(&b.sample)));
    let mut chosen: Vec<GraspRecord> = Vec::new();
    for g in kept {
        if chosen.len() == k {
            break;
        }
        let x = record_pose(&g);
        let distinct = chosen.iter().all(|c| {
            let y = record_pose(c);
            (x.translation - y.translation).length() >= DISTINCT_SHIFT
                || x.rotation.angle_between(y.rotation).to_degrees() >= DISTINCT_TURN_DEG
        });
        if distinct {
            chosen.push(g);
        }
    }
    PlannedGrasps {
        object: object.name.clone(),
        samples: settings.samples,
        kept: total,
        grasps: chosen,
    }
}

/// What an episode draws under pose uncertainty: which planned grasp, and the object's true
/// pose against the believed one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseDraw {
    /// The planned grasp (its position in the object's planned grasps).
    pub grasp: usize,
    /// The object's shift in the support plane, m.
    pub shift: [f32; 2],
    /// The object's turn about the vertical, rad.
    pub yaw: f32,
}

/// The draw of the episode with `seed`: the same for every method. The error is the standard
/// normal draws scaled by the sigmas, so every sigma sees the same directions.
pub fn draw(seed: u64, grasps: usize, sigma: PoseSigma) -> PoseDraw {
    // A stream of its own: the seed's first stream is the random-pregrasp protocol's.
    let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(seed, 0x5053));
    let grasp = rng.random_range(0..grasps.max(1));
    let z: [f32; 3] = [
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    ];
    PoseDraw {
        grasp,
        shift: [z[0] * sigma.xy, z[1] * sigma.xy],
        yaw: z[2] * sigma.yaw,
    }
}

/// How much further back than the controller's approach distance the hand may start when the
/// object's error puts it in the way of the planned start, m (in steps of 1 cm).
pub const EXTRA_BACK_OFF: f32 = 0.08;

/// Where an episode under pose uncertainty starts.
pub struct PlannedStart {
    /// The scene: the object at its true pose, the approach distance of this start.
    pub scene: Scene,
    /// The planned palm frame relative to the believed pose, lab.
    pub x_w_planned: Pose,
    /// The palm frame the approach starts from, lab: the planned one backed off along the
    /// approach by the scene's approach distance.
    pub x_w_start: Pose,
    /// The pre-shape (one value per actuator).
    pub preshape: Vec<f32>,
}

/// The start of planned grasp `grasp` on `object` standing at `error` from its believed pose
/// (the origin of the default table): the hand backs off along its approach by the
/// controller's approach distance, or up to [`EXTRA_BACK_OFF`] further when the object's true
/// pose is in the way, and the approach distance is that. `None` when even that is blocked.
pub fn planned_start(
    hand: &HandModel,
    object: &ObjectModel,
    grasp: &GraspRecord,
    error: &PoseDraw,
    hand_friction: f32,
    seed: u64,
) -> Option<PlannedStart> {
    let mut scene = Scene::on_table(&hand.name, &object.name, seed);
    scene.physics.hand_friction = hand_friction;
    let believed = object_poses(&scene)[0];
    scene.objects[0].position = error.shift;
    scene.objects[0].yaw = error.yaw;
    let x_w_planned = believed * record_pose(grasp);
    let preshape = preshape_with_dofs(hand, &grasp.dofs);
    let axis = x_w_planned.rotation * Vector::Z;
    let base = scene.controller.approach_distance;
    let locks = preshape_locks(hand, &preshape, scene.physics.lock_preshape);
    let placed: Vec<(&ObjectModel, Pose)> = vec![(object, object_poses(&scene)[0])];
    let steps = (EXTRA_BACK_OFF / 0.01).round() as usize;
    let back = (0..=steps).map(|i| base + 0.01 * i as f32).find(|&d| {
        let setup = TrialSetup {
            scene: &scene,
            hand,
            objects: std::slice::from_ref(object),
            record: false,
        };
        let start = Pose::from_parts(x_w_planned.translation - axis * d, x_w_planned.rotation);
        start_blocked(&setup, start, &locks, &placed).is_none()
    })?;
    scene.controller.approach_distance = back;
    Some(PlannedStart {
        scene,
        x_w_planned,
        x_w_start: Pose::from_parts(x_w_planned.translation - axis * back, x_w_planned.rotation),
        preshape,
    })
}

/// Run `f` on the trial of `start`, the hand open at its start; `None` when the trial cannot
/// be built.
pub fn with_planned_trial<R>(
    hand: &HandModel,
    object: &ObjectModel,
    start: &PlannedStart,
    f: impl FnOnce(&mut Trial) -> R,
) -> Option<R> {
    let setup = TrialSetup {
        scene: &start.scene,
        hand,
        objects: std::slice::from_ref(object),
        record: false,
    };
    let mut trial = Trial::new(&setup, start.x_w_start, &start.preshape).ok()?;
    Some(f(&mut trial))
}
