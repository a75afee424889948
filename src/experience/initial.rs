//! Initial grasps: a hand and an object alone on the default table, pre-grasps drawn uniformly
//! until one starts clear, and the trial of that grasp. Figure 3, the main job's episodes, the
//! stability training set and the dynamic confirmation all start from here.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::planner::{PlanSettings, sample_pose};
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};
use crate::sim::script::{Start, plan_start};
use crate::sim::trial::{Trial, TrialSetup};

/// The scene of an initial grasp of `object` alone on the default table, with `seed`, and its
/// start: pre-grasps drawn uniformly (palm pitch in `pitch_deg`, any yaw and roll, approach
/// depth in `depth`, any spread) until one starts clear of the object and the table, 20 draws
/// at most. `None` when none does.
pub fn initial_start(
    hand: &HandModel,
    object: &ObjectModel,
    pitch_deg: [f32; 2],
    depth: [f32; 2],
    seed: u64,
) -> Option<(Scene, Start)> {
    let mut scene = Scene::on_table(&hand.name, &object.name, seed);
    let plan = PlanSettings {
        pitch_deg,
        depth,
        offset: 0.0,
        ..PlanSettings::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let objects = std::slice::from_ref(object);
    for _ in 0..20 {
        let pose = sample_pose(hand, &plan, &mut rng);
        scene.grasp.explicit = Some(pose.explicit(hand));
        let setup = TrialSetup {
            scene: &scene,
            hand,
            objects,
            record: false,
        };
        if let Ok(start) = plan_start(&setup, &mut rng) {
            return Some((scene, start));
        }
    }
    None
}

/// Run `f` on the trial of the initial grasp drawn from `seed` (see [`initial_start`]), with the
/// hand's friction `hand_friction`, the hand open at its start. `None` when no pre-grasp starts
/// clear.
pub fn with_initial_trial<R>(
    hand: &HandModel,
    object: &ObjectModel,
    pitch_deg: [f32; 2],
    depth: [f32; 2],
    hand_friction: f32,
    seed: u64,
    f: impl FnOnce(&mut Trial, &Start) -> R,
) -> Option<R> {
    let (mut scene, start) = initial_start(hand, object, pitch_deg, depth, seed)?;
    scene.physics.hand_friction = hand_friction;
    let setup = TrialSetup {
        scene: &scene,
        hand,
        objects: std::slice::from_ref(object),
        record: false,
    };
    let mut trial = Trial::new(&setup, start.x_w_palm, &start.pregrasp.preshape).ok()?;
    Some(f(&mut trial, &start))
}
