//! Hard physics: every trial ends with an outcome and a reason (a blow-up as `diverged`), never a
//! panic, a NaN or a hang.

use grasplab::assess::TrialReport;
use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::object::Primitive;
use grasplab::model::scene::{ExplicitGrasp, GraspFamily, Scene};
use grasplab::sim::trial::NoObserver;
use grasplab::sim::{Outcome, TrialSetup, run_trial};

/// Run `trials` trials of `scene` (with the hand changed by `tune`) and check every result.
fn survive(name: &str, scene: &Scene, trials: usize, tune: impl Fn(&mut grasplab::model::HandModel)) -> Vec<Outcome> {
    let mut hand = builtin_hand(&scene.hand.name).unwrap();
    tune(&mut hand);
    let objects: Vec<_> = scene.objects.iter().map(|o| resolve_object(o).unwrap()).collect();
    let setup = TrialSetup {
        scene,
        hand: &hand,
        objects: &objects,
        record: false,
    };
    (0..trials)
        .map(|i| {
            let r = TrialReport::of(scene, &objects, run_trial(&setup, i, &mut NoObserver));
            let t = &r.trial;
            assert!(!t.reason.is_empty(), "{name} trial {i}: no reason");
            assert!(
                t.object_rise.is_finite() && t.grip_force.is_finite(),
                "{name} trial {i}: NaN"
            );
            assert!(
                t.steps <= scene.physics.max_steps,
                "{name} trial {i}: {} steps",
                t.steps
            );
            if let Some(q) = &r.quality {
                assert!(
                    q.epsilon.is_finite() && q.epsilon >= 0.0,
                    "{name} trial {i}: epsilon {}",
                    q.epsilon
                );
            }
            t.outcome
        })
        .collect()
}

fn with_object(primitive: Primitive, mass: f32) -> Scene {
    let mut s = Scene::default();
    s.objects[0].primitive = Some(primitive);
    s.objects[0].mass = Some(mass);
    s.grasp.family = GraspFamily::Mixed;
    s
}

#[test]
fn very_light_and_very_heavy_objects() {
    let cylinder = Primitive::Cylinder {
        radius: 0.03,
        height: 0.12,
    };
    let light = survive("5 g", &with_object(cylinder, 0.005), 3, |_| {});
    assert!(light.contains(&Outcome::Held), "{light:?}");
    // 5 kg: 49 N of weight against about 50 N of grip times friction 0.9: held or dropped, as
    // the grasp goes, but an outcome.
    survive("5 kg", &with_object(cylinder, 5.0), 3, |_| {});
}

#[test]
fn a_thin_plate_and_an_object_smaller_than_a_taxel() {
    survive(
        "2 mm plate",
        &with_object(
            Primitive::Box {
                size: [0.08, 0.06, 0.002],
            },
            0.05,
        ),
        3,
        |_| {},
    );
    // A 2 mm bead: smaller than one taxel (the Barrett's are 4-6 mm).
    survive(
        "2 mm bead",
        &with_object(Primitive::Sphere { radius: 0.001 }, 0.001),
        3,
        |_| {},
    );
}

#[test]
fn friction_zero_and_two() {
    for mu in [0.0, 2.0] {
        let mut s = Scene::default();
        s.objects[0].friction = mu;
        s.physics.hand_friction = mu;
        s.support.friction = mu;
        let out = survive(&format!("friction {mu}"), &s, 3, |_| {});
        if mu == 0.0 {
            assert!(!out.contains(&Outcome::Held), "frictionless grasps held: {out:?}");
        }
    }
}

#[test]
fn a_hand_closing_ten_times_faster_and_a_coarse_time_step() {
    survive("10x closing speed", &Scene::default(), 3, |h| {
        for a in &mut h.actuators {
            a.speed *= 10.0;
        }
    });
    let mut s = Scene::default();
    s.physics.dt = 1.0 / 60.0;
    survive("dt 1/60 s", &s, 3, |_| {});
}

#[test]
fn an_object_already_touching_a_finger_is_not_a_trial() {
    // The palm frame 2 cm inside the cylinder's top: the fingers start in it.
    let mut s = Scene::default();
    s.controller.approach_distance = 0.0;
    s.grasp.explicit = Some(ExplicitGrasp {
        depth: 0.02,
        ..Default::default()
    });
    let out = survive("start in contact", &s, 2, |_| {});
    assert!(out.iter().all(|&o| o == Outcome::InvalidPregrasp), "{out:?}");
}
