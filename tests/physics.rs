//! Trials that state the physics they check.

use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::Scene;
use grasplab::sim::trial::{Outcome, Phase, TrialSetup, run_trial};

fn trial(scene: &Scene, index: usize, record: bool) -> grasplab::sim::TrialResult {
    let hand = builtin_hand(&scene.hand.name).unwrap();
    let objects: Vec<_> = scene.objects.iter().map(|o| resolve_object(o).unwrap()).collect();
    run_trial(
        &TrialSetup {
            scene,
            hand: &hand,
            objects: &objects,
            record,
            quality: true,
        },
        index,
    )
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
        // The two spread joints turn together (the second follows the first's drive).
        assert!((step.joints[spread1] - step.joints[spread2]).abs() < 0.01);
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

#[test]
fn locked_preshape_joints_hold_their_preshape_exactly() {
    let scene = Scene::default();
    assert!(scene.physics.lock_preshape, "locking is the default");
    let hand = builtin_hand("barrett").unwrap();
    let r = trial(&scene, 1, true);
    assert_eq!(r.outcome, Outcome::Held, "{}", r.reason);
    let spread1 = hand.joint_index("f1_spread").unwrap();
    let spread2 = hand.joint_index("f2_spread").unwrap();
    let first = &r.record[0].joints;
    assert!(
        first[spread1] > 0.1,
        "the sampled spread is not the rest angle: {}",
        first[spread1]
    );
    for step in &r.record {
        // Rigid, not servoed: not a micro-radian of give under the grip.
        assert_eq!(step.joints[spread1], first[spread1], "t = {}", step.time);
        assert_eq!(step.joints[spread2], first[spread2], "t = {}", step.time);
    }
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
}
