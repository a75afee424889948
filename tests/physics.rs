//! Trials that state the physics they check.

use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::Scene;
use grasplab::sim::trial::{Flow, NoObserver, Phase, StepObserver, StepView, TrialSetup};
use grasplab::sim::{Outcome, run_trial};

fn trial(scene: &Scene, index: usize, record: bool) -> grasplab::sim::TrialResult {
    trial_observed(scene, index, record, &mut NoObserver)
}

fn trial_observed(
    scene: &Scene,
    index: usize,
    record: bool,
    observer: &mut dyn StepObserver,
) -> grasplab::sim::TrialResult {
    let hand = builtin_hand(&scene.hand.name).unwrap();
    let objects: Vec<_> = scene.objects.iter().map(|o| resolve_object(o).unwrap()).collect();
    let setup = TrialSetup {
        scene,
        hand: &hand,
        objects: &objects,
        record,
    };
    run_trial(&setup, index, observer)
}

#[test]
fn barrett_distal_joints_follow_their_mimic_rule() {
    let scene = Scene::default();
    let hand = builtin_hand("barrett").unwrap();
    let r = trial(&scene, 0, true);
    assert_eq!(r.outcome, Outcome::Held, "{}", r.reason);
    let prox = hand.joint_index("f2_proximal_joint").unwrap();
    let dist = hand.joint_index("f2_distal_joint").unwrap();
    let spread1 = hand.joint_index("f1_spread").unwrap();
    let spread2 = hand.joint_index("f2_spread").unwrap();
    let closing: Vec<_> = r.record.iter().filter(|s| s.phase == Phase::Close).collect();
    let q_end = closing.last().unwrap().joints[prox];
    assert!(q_end > 0.1, "the finger closed: proximal at {q_end}");
    for step in &closing {
        let (q, qd) = (step.joints[prox], step.joints[dist]);
        // GraspIt's Barrett coupling: distal = proximal / 3 + 42.46 degrees, at every step.
        assert!(
            (qd - (0.3333 * q + 0.7411)).abs() < 0.01,
            "distal {qd} for proximal {q} at t = {}",
            step.time
        );
    }
    // Locked by default, the spread joints sit exactly where the pre-shape put them.
    let first = &r.record[0].joints;
    assert!((first[spread1] - first[spread2]).abs() < 1e-6);
}

#[test]
fn servoed_spread_joints_turn_together() {
    let mut scene = Scene::default();
    scene.physics.lock_preshape = false;
    let hand = builtin_hand("barrett").unwrap();
    let r = trial(&scene, 0, true);
    assert_eq!(r.outcome, Outcome::Held, "{}", r.reason);
    let spread1 = hand.joint_index("f1_spread").unwrap();
    let spread2 = hand.joint_index("f2_spread").unwrap();
    let moved = r.record.last().unwrap().joints[spread1] - r.record[0].joints[spread1];
    assert!(moved > 0.1, "the servo turned the spread by {moved}");
    for step in &r.record {
        // The second spread joint, in another multibody, follows the first's drive.
        assert!(
            (step.joints[spread1] - step.joints[spread2]).abs() < 0.01,
            "t = {}: {} vs {}",
            step.time,
            step.joints[spread1],
            step.joints[spread2]
        );
    }
}

#[test]
fn closing_in_the_air_gives_no_contact() {
    let mut scene = Scene::default();
    // The palm stops 25 cm above the cylinder's top: the fingers (12 cm) close on nothing.
    scene.grasp.explicit = Some(grasplab::model::scene::ExplicitGrasp {
        depth: -0.25,
        ..Default::default()
    });
    let r = trial(&scene, 0, false);
    assert_eq!(r.outcome, Outcome::NoContact, "{}", r.reason);
    // Free fingers keep moving (1.5 rad/s toward a 2.44 rad limit): closing runs its full time.
    assert!(!r.stalled);
    assert!((r.closing_time - scene.controller.close_time).abs() < 1e-3);
}

#[test]
fn a_too_heavy_object_is_dropped() {
    let mut scene = Scene::default();
    // 10 kg: 98 N of weight against about 50 N of grip times friction 0.8.
    scene.objects[0].mass = Some(10.0);
    let r = trial(&scene, 0, false);
    assert_eq!(r.outcome, Outcome::Dropped, "{}", r.reason);
    assert!(r.object_rise < 0.05);
}

#[test]
fn a_blow_up_is_reported_as_a_diverged_trial() {
    let mut scene = Scene::default();
    // Any motion faster than 1 mm/s counts as a runaway here: the approach itself trips it.
    scene.controller.divergence_speed = 0.001;
    let r = trial(&scene, 0, false);
    assert_eq!(r.outcome, Outcome::Diverged);
    assert!(r.reason.contains("m/s"), "{}", r.reason);
}

#[test]
fn held_objects_rise_with_the_hand() {
    let scene = Scene::default();
    let r = trial(&scene, 3, false);
    assert_eq!(r.outcome, Outcome::Held, "{}", r.reason);
    assert!(
        (r.object_rise - scene.controller.lift_height).abs() < 0.01,
        "rose {}",
        r.object_rise
    );
    assert!(r.grip_force > 1.0);
}

/// Records, every step, the pose of one hand body relative to the palm.
struct RelativePose {
    body: usize,
    poses: Vec<rapier3d::math::Pose>,
}

impl StepObserver for RelativePose {
    fn observe(&mut self, view: &StepView) -> Flow {
        self.poses
            .push(view.world.palm_pose().inverse() * view.world.body_pose(self.body));
        Flow::Continue
    }
}

/// The largest rotation (rad) and translation (m) of the spread link of finger 1 relative to
/// the palm over a trial, from its first step.
fn spread_link_motion(scene: &Scene) -> (f32, f32) {
    let hand = builtin_hand("barrett").unwrap();
    let spread = hand.joint_index("f1_spread").unwrap();
    let mut watch = RelativePose {
        body: hand.joints[spread].child_body,
        poses: Vec::new(),
    };
    let r = trial_observed(scene, 1, false, &mut watch);
    assert_eq!(r.outcome, Outcome::Held, "{}", r.reason);
    let first = watch.poses[0];
    watch.poses.iter().fold((0.0f32, 0.0f32), |(ang, lin), p| {
        let d = first.inverse() * *p;
        (
            ang.max(2.0 * d.rotation.w.abs().min(1.0).acos()),
            lin.max(d.translation.length()),
        )
    })
}

#[test]
fn locked_preshape_joints_hold_their_preshape_exactly() {
    let scene = Scene::default();
    assert!(scene.physics.lock_preshape, "locking is the default");
    // Rigid, not servoed: the spread link does not move against the palm under the grip.
    let (ang, lin) = spread_link_motion(&scene);
    assert!(ang < 1e-5 && lin < 1e-6, "spread link moved {ang} rad, {lin} m");
    // Servoed, the same link swings from rest to the pre-shape.
    let mut servoed = Scene::default();
    servoed.physics.lock_preshape = false;
    let (ang, _) = spread_link_motion(&servoed);
    assert!(ang > 0.1, "servoed spread link turned only {ang} rad");
}

#[test]
fn unlocked_preshape_joints_are_servoed_to_their_preshape() {
    let mut scene = Scene::default();
    scene.physics.lock_preshape = false;
    let hand = builtin_hand("barrett").unwrap();
    let locked = trial(&Scene::default(), 1, true);
    let r = trial(&scene, 1, true);
    let spread1 = hand.joint_index("f1_spread").unwrap();
    let target = locked.record[0].joints[spread1];
    // The servo starts from the rest angle (0) and moves to the same pre-shape.
    assert!(r.record[0].joints[spread1].abs() < target / 2.0);
    let end = r.record.last().unwrap().joints[spread1];
    assert!((end - target).abs() < 0.05, "servoed spread {end}, pre-shape {target}");
}

#[test]
fn a_real_penetration_past_the_threshold_is_reported() {
    let mut scene = Scene::default();
    // The grip presses the pads a fraction of a millimetre into the cylinder: with a 0.1 mm
    // threshold that real (exactly confirmed) penetration is a blow-up.
    scene.controller.divergence_depth = 0.0001;
    let r = trial(&scene, 0, false);
    assert_eq!(r.outcome, Outcome::Diverged, "{}", r.reason);
    assert!(r.reason.contains("penetration"), "{}", r.reason);
    assert!(r.reason.contains("hand body"), "{}", r.reason);
}
