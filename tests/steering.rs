//! Steerable trials: controllers that a predicate ends, re-poses between attempts, the lab-frame
//! physics of the hand's frame, bad pre-grasps kept out of the trials, and the standard trial on
//! every built-in hand.

use grasplab::assess::TrialReport;
use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::{ExplicitGrasp, GraspFamily, ObjectSpec, Scene};
use grasplab::model::{HandModel, ObjectModel};
use grasplab::sim::controller::{self, CloseSpec, Ended, Guard};
use grasplab::sim::sampler::sample;
use grasplab::sim::script::plan_start;
use grasplab::sim::trial::{Command, Fingers, Flow, NoObserver, StepObserver, StepView, from_fn, object_poses};
use grasplab::sim::world::{hand_lowest_z, preshape_locks};
use grasplab::sim::{Outcome, Trial, TrialSetup, run_trial, trial_seed};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};

fn models(scene: &Scene) -> (HandModel, Vec<ObjectModel>) {
    let hand = builtin_hand(&scene.hand.name).unwrap();
    let objects = scene.objects.iter().map(|o| resolve_object(o).unwrap()).collect();
    (hand, objects)
}

fn setup_of<'a>(scene: &'a Scene, hand: &'a HandModel, objects: &'a [ObjectModel], record: bool) -> TrialSetup<'a> {
    TrialSetup {
        scene,
        hand,
        objects,
        record,
    }
}

/// The start of trial `index` of `scene`, as the standard trial plans it.
fn start_of(setup: &TrialSetup, index: usize) -> (Pose, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(setup.scene.seed, index));
    let s = plan_start(setup, &mut rng).unwrap_or_else(|no| panic!("{}", no.reason));
    (s.x_w_palm, s.pregrasp.preshape)
}

fn angle_between(a: Pose, b: Pose) -> f32 {
    // From the vector part: acos of w near 1 loses every digit in f32.
    let d = a.rotation.inverse() * b.rotation;
    2.0 * Vector::new(d.x, d.y, d.z).length().min(1.0).asin()
}

/// Guarded approach along the palm axis, as the standard trial does.
fn approach(trial: &mut Trial) {
    let c = trial.setup().scene.controller.clone();
    let axis = trial.palm_frame().rotation * Vector::Z;
    controller::approach(
        trial,
        axis,
        c.approach_distance,
        c.approach_speed,
        Guard::Anything,
        &mut NoObserver,
    )
    .unwrap();
}

/// Approach, then close with `observer`, as the standard trial does.
fn approach_and_close(trial: &mut Trial, observer: &mut dyn StepObserver) -> controller::CloseEnd {
    approach(trial);
    let spec = CloseSpec::of(&trial.setup().scene.controller);
    controller::close(trial, spec, observer).unwrap()
}

#[test]
fn a_predicate_ends_a_close_at_the_step_it_fires() {
    let scene = Scene::default();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, true);
    let (start, preshape) = start_of(&setup, 0);
    let mut trial = Trial::new(&setup, start, &preshape).unwrap();
    // Stop on the 12th closing step: long before the fingers stall (they take 0.2 s or more).
    let mut seen = 0;
    let mut stop_after_12 = from_fn(|v: &StepView| {
        seen += 1;
        assert_eq!(v.phase, grasplab::sim::Phase::Close);
        if seen == 12 { Flow::Stop } else { Flow::Continue }
    });
    approach(&mut trial);
    let before = trial.steps();
    let end = controller::close(&mut trial, CloseSpec::of(&scene.controller), &mut stop_after_12).unwrap();
    assert_eq!(end.ended, Ended::Stopped);
    assert_eq!(end.steps, 12);
    assert_eq!(trial.steps(), before + 12, "no step after the predicate fired");
    // The fingers were still moving when it fired.
    let closing = hand.joint_index("f1_proximal_joint").unwrap();
    assert!(trial.joint_velocities()[closing].abs() > scene.controller.stall_speed);

    // Stopped, they stay where they are; closing again, they move on.
    let q_stop = trial.joints()[closing];
    trial.step(Command::fingers(Fingers::Stop)).unwrap();
    controller::hold(&mut trial, 0.2, &mut NoObserver).unwrap();
    let drift = (trial.joints()[closing] - q_stop).abs();
    assert!(drift < 0.02, "a stopped finger moved {drift} rad");
    let end = controller::close(&mut trial, CloseSpec::of(&scene.controller), &mut NoObserver).unwrap();
    assert!(trial.joints()[closing] > q_stop + 0.05, "{end:?}");
}

/// Records every closing step's joint velocities.
struct Velocities(Vec<Vec<f32>>);

impl StepObserver for Velocities {
    fn observe(&mut self, view: &StepView) -> Flow {
        self.0.push(view.joint_velocities.to_vec());
        Flow::Continue
    }
}

#[test]
fn the_stall_ends_a_close_when_every_closing_joint_has_been_still_long_enough() {
    let scene = Scene::default();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let c = &scene.controller;
    let dt = scene.physics.dt;
    let stall_steps = (c.stall_time / dt).round() as usize;
    let min_steps = ((0.1 / dt).round() as usize).max(stall_steps);
    let closing: Vec<usize> = ["f1_proximal_joint", "f2_proximal_joint", "f3_proximal_joint"]
        .iter()
        .map(|n| hand.joint_index(n).unwrap())
        .collect();
    let mut checked = 0;
    for index in 0..6 {
        let (start, preshape) = start_of(&setup, index);
        let mut trial = Trial::new(&setup, start, &preshape).unwrap();
        let mut v = Velocities(Vec::new());
        let end = approach_and_close(&mut trial, &mut v);
        if end.ended != Ended::Stalled {
            continue; // a finger still creeping at the time limit: not this test's case
        }
        checked += 1;
        assert_eq!(end.steps, v.0.len());
        let still = |qd: &Vec<f32>| closing.iter().all(|&j| qd[j].abs() < c.stall_speed);
        // The close ended at the first step with `stall_steps` still steps behind it (and at
        // least `min_steps` of closing): not earlier, not later.
        let first_end = (0..v.0.len())
            .find(|&k| k + 1 >= min_steps && k + 1 >= stall_steps && v.0[k + 1 - stall_steps..=k].iter().all(still))
            .expect("a stalled close has a still window");
        assert_eq!(end.steps, first_end + 1, "trial {index}");
        assert!(end.steps < (c.close_time / dt).round() as usize);
    }
    assert!(checked >= 2, "only {checked} of 6 closes stalled");
}

#[test]
fn a_second_attempt_after_a_repose_with_a_new_orientation_holds_the_object() {
    let scene = Scene::default();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, true);
    let c = scene.controller.clone();
    let (start, preshape) = start_of(&setup, 0);
    let mut trial = Trial::new(&setup, start, &preshape).unwrap();

    // Attempt 0: a close cut short by a predicate (as an estimator would), judged not good
    // enough: open, back off.
    let mut n = 0;
    let mut early = from_fn(|_: &StepView| {
        n += 1;
        if n == 20 { Flow::Stop } else { Flow::Continue }
    });
    assert_eq!(approach_and_close(&mut trial, &mut early).ended, Ended::Stopped);
    assert!(trial.repose(start, &preshape).unwrap_err().contains("touches"));
    assert_eq!(
        controller::open(&mut trial, 0.5, c.stall_speed, &mut NoObserver).unwrap(),
        Ended::Done,
        "the fingers are back at rest"
    );
    let prox = hand.joint_index("f3_proximal_joint").unwrap();
    assert!((trial.joints()[prox] - hand.joints[prox].rest).abs() < 0.02);
    controller::back_off(&mut trial, 0.06, 0.1, &mut NoObserver).unwrap();
    let steps_before = trial.steps();

    // Re-pose: a tilted grasp from another side, drawn by the sampler for where the object is now.
    let x_wo = trial.world().object_pose(0);
    let mut spec = scene.grasp.clone();
    spec.explicit = Some(ExplicitGrasp {
        pitch_deg: 30.0,
        yaw_deg: 120.0,
        roll_deg: 90.0,
        depth: -0.01,
        ..Default::default()
    });
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let pre = sample(&spec, &hand, &objects[0], x_wo, &mut rng);
    let axis = pre.x_w_palm.rotation * Vector::Z;
    let new_start = Pose::from_parts(
        pre.x_w_palm.translation - axis * c.approach_distance,
        pre.x_w_palm.rotation,
    );
    assert!(angle_between(new_start, trial.palm_frame()) > 0.4, "a new orientation");
    let (p_before, v_before) = (trial.world().object_pose(0), trial.world().object_velocity(0));
    trial.repose(new_start, &pre.preshape).unwrap();
    assert_eq!(trial.attempt(), 1);
    assert_eq!(trial.steps(), steps_before, "a re-pose takes no simulated time");
    // The palm is where it was asked to be; the object has not moved.
    let palm = trial.palm_frame();
    assert!((palm.translation - new_start.translation).length() < 1e-5);
    assert!(angle_between(palm, new_start) < 1e-4);
    let p_after = trial.world().object_pose(0);
    assert!((p_after.translation - p_before.translation).length() < 1e-6);
    assert!((trial.world().object_velocity(0).0 - v_before.0).length() < 1e-6);
    // And it stays where it rests.
    controller::hold(&mut trial, 0.2, &mut NoObserver).unwrap();
    let settled = trial.world().object_pose(0);
    assert!((settled.translation - p_before.translation).length() < 5e-4);

    // Attempt 1: approach along the new axis, close until stall, lift, hold.
    let end = approach_and_close(&mut trial, &mut NoObserver);
    assert_ne!(end.ended, Ended::Stopped);
    assert!(!trial.contacts().is_empty(), "the second close touched the object");
    let z0 = trial.target_com().z;
    controller::lift(&mut trial, c.lift_height, c.lift_time, &mut NoObserver).unwrap();
    controller::hold(&mut trial, c.hold_time, &mut NoObserver).unwrap();
    let rise = trial.target_com().z - z0;
    assert!(rise > 0.08, "the object rose {rise} m");
    // Records say which attempt each step belongs to.
    let record = trial.take_record();
    assert!(record.iter().any(|s| s.attempt == 0) && record.last().unwrap().attempt == 1);
}

#[test]
fn a_repose_into_the_object_is_refused() {
    let scene = Scene::default();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let (start, preshape) = start_of(&setup, 0);
    let mut trial = Trial::new(&setup, start, &preshape).unwrap();
    controller::hold(&mut trial, 0.05, &mut NoObserver).unwrap();
    // Palm 3 cm into the top of the cylinder.
    let inside = Pose::from_parts(Vector::new(0.0, 0.0, 0.09), start.rotation);
    let err = trial.repose(inside, &preshape).unwrap_err();
    assert!(err.contains("inside object 'cylinder'"), "{err}");
    assert_eq!(trial.attempt(), 0);
}

/// Moves the palm sideways, far from the object, with an abrupt start and stop: in the lab the
/// resting object feels nothing. Returns the farthest it got from where it rested, m.
fn object_drift_under_a_lurching_hand(frame_inertia: bool) -> f32 {
    let mut scene = Scene::default();
    scene.physics.frame_inertia = frame_inertia;
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let start = Pose::from_parts(Vector::new(0.3, 0.0, 0.4), Pose::IDENTITY.rotation);
    let preshape: Vec<f32> = hand.actuators.iter().map(|a| a.preshape).collect();
    let mut trial = Trial::new(&setup, start, &preshape).unwrap();
    controller::hold(&mut trial, 0.2, &mut NoObserver).unwrap();
    let p0 = trial.world().object_pose(0).translation;
    // 0.5 m/s from one step to the next, for 0.1 s, then a dead stop; then wait.
    let dt = scene.physics.dt;
    let mut x = start.translation;
    let mut farthest = 0.0f32;
    for k in 0..96 {
        if k < 24 {
            x += Vector::new(0.5 * dt, 0.0, 0.0);
        }
        trial.step(Command::move_palm(x)).unwrap();
        farthest = farthest.max((trial.world().object_pose(0).translation - p0).length());
    }
    farthest
}

#[test]
fn the_hand_frame_adds_the_inertia_of_its_accelerations() {
    // With the frame's inertial force the support's jerk moves nothing; without it the object
    // slides on the support at each jerk, by about v^2 / (2 mu g) = 18 mm in the lab.
    let with = object_drift_under_a_lurching_hand(true);
    let without = object_drift_under_a_lurching_hand(false);
    assert!(with < 1e-4, "the object moved {with} m in the lab");
    assert!(without > 5e-3, "without the inertial force it moved only {without} m");
}

#[test]
fn the_snapshot_is_in_the_lab_frame() {
    let scene = Scene::default();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let (start, preshape) = start_of(&setup, 0);
    let mut trial = Trial::new(&setup, start, &preshape).unwrap();
    let c = scene.controller.clone();
    approach_and_close(&mut trial, &mut NoObserver);
    controller::lift(&mut trial, c.lift_height, c.lift_time, &mut NoObserver).unwrap();
    let snap = trial.snapshot();
    assert_eq!(snap.hand.len(), hand.bodies.len());
    assert_eq!(snap.hand[0].name, hand.bodies[0].name);
    assert_eq!(snap.objects[0].name, "cylinder");
    // The ground stays where it is in the lab although it moves in the simulation.
    assert!(snap.support.pose.translation.length() < 1e-6, "{:?}", snap.support.pose);
    // The palm and the object rose with the lift.
    let palm = trial.palm_frame();
    let x_wp = snap.hand[0].pose * hand.x_b_palm;
    assert!((x_wp.translation - palm.translation).length() < 1e-6);
    assert!(snap.objects[0].pose.translation.z > 0.08);
    assert!(!snap.objects[0].parts.is_empty() && !snap.support.parts.is_empty());
}

#[test]
fn a_known_held_grasp_has_force_closure() {
    let scene = Scene::default();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let r = TrialReport::of(&scene, &objects, run_trial(&setup, 0, &mut NoObserver));
    assert_eq!(r.trial.outcome, Outcome::Held, "{}", r.trial.reason);
    assert_eq!(r.trial.contact_links.len(), 3, "{:?}", r.trial.contact_links);
    let q = r.quality.expect("a grasp with contacts is graded");
    assert!(q.force_closure(), "{q:?}");
    assert!(q.epsilon > 0.05, "epsilon {}", q.epsilon);
    // The volume only when the scene asks for it; the epsilon is the same either way.
    assert_eq!(q.volume, None);
    let mut with_volume = scene.clone();
    with_volume.quality.volume = true;
    let v = TrialReport::of(&with_volume, &objects, r.trial.clone())
        .quality
        .unwrap();
    assert!(v.volume.is_some_and(|v| v > 0.0), "{v:?}");
    assert_eq!(v.epsilon, q.epsilon);
}

#[test]
fn a_close_on_nothing_has_no_quality() {
    let mut scene = Scene::default();
    scene.grasp.explicit = Some(ExplicitGrasp {
        depth: -0.25,
        ..Default::default()
    });
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let r = TrialReport::of(&scene, &objects, run_trial(&setup, 0, &mut NoObserver));
    assert_eq!(r.trial.outcome, Outcome::NoContact);
    assert!(r.quality.is_none());
}

#[test]
fn side_grasps_of_a_large_vase_are_invalid_pregrasps_not_blow_ups() {
    let mut scene = Scene::default();
    scene.objects[0] = ObjectSpec {
        name: "vase-l".into(),
        ..ObjectSpec::default()
    };
    scene.grasp.family = GraspFamily::Side;
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    for i in 0..4 {
        let r = run_trial(&setup, i, &mut NoObserver);
        assert_eq!(r.outcome, Outcome::InvalidPregrasp, "{}", r.reason);
        assert_eq!(r.pregrasp_tries, scene.grasp.pregrasp_tries);
        assert!(r.reason.contains("inside object 'vase-l'"), "{}", r.reason);
        assert_eq!(r.steps, 0, "no physics for a grasp that cannot start");
    }
}

#[test]
fn a_blocked_start_is_drawn_again_and_the_drawn_start_is_clear() {
    // The Barrett's curled fingertips start inside a medium mug in many side pre-grasps.
    let scene = Scene::load(std::path::Path::new("assets/scenes/mug-side.toml")).unwrap();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let placed: Vec<(&ObjectModel, Pose)> = objects.iter().zip(object_poses(&scene)).collect();
    let mut redrawn = 0;
    for i in 0..8 {
        let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(scene.seed, i));
        let Ok(s) = plan_start(&setup, &mut rng) else { continue };
        let locks = preshape_locks(&hand, &s.pregrasp.preshape, scene.physics.lock_preshape);
        assert!(grasplab::sim::trial::start_blocked(&setup, s.x_w_palm, &locks, &placed).is_none());
        let clear = grasplab::sim::world::hand_clearance(&hand, s.x_w_palm, &locks, &placed, 0.0005);
        assert!(clear.is_none(), "{clear:?}");
        if s.tries > 1 {
            redrawn += 1;
            // The first draw of this trial was the blocked one.
            let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(scene.seed, i));
            let first = sample(&scene.grasp, &hand, &objects[0], placed[0].1, &mut rng);
            let first_locks = preshape_locks(&hand, &first.preshape, true);
            let axis = first.x_w_palm.rotation * Vector::Z;
            let mut x = Pose::from_parts(
                first.x_w_palm.translation - axis * scene.controller.approach_distance,
                first.x_w_palm.rotation,
            );
            x.translation.z += (0.002 - hand_lowest_z(&hand, x, &first_locks)).max(0.0);
            assert!(grasplab::sim::trial::start_blocked(&setup, x, &first_locks, &placed).is_some());
        }
    }
    assert!(redrawn > 0, "no trial needed a second draw");
}

#[test]
fn a_side_grasp_below_the_support_is_raised_clear_of_it() {
    // A 4 cm box on a table: a side grasp at its centre of mass would put the Barrett's palm
    // (8 cm across) under the table top.
    let mut scene = Scene::default();
    scene.objects[0].primitive = Some(grasplab::model::object::Primitive::Box {
        size: [0.04, 0.04, 0.04],
    });
    scene.support.kind = grasplab::model::scene::SupportKind::Table;
    scene.support.height = 0.7;
    scene.grasp.family = GraspFamily::Side;
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    for i in 0..4 {
        let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(scene.seed, i));
        let unraised = sample(&scene.grasp, &hand, &objects[0], object_poses(&scene)[0], &mut rng);
        let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(scene.seed, i));
        let s = plan_start(&setup, &mut rng).unwrap_or_else(|no| panic!("{}", no.reason));
        assert_eq!(s.tries, 1, "raised, not drawn again");
        let locks = preshape_locks(&hand, &s.pregrasp.preshape, true);
        let lowest = hand_lowest_z(&hand, s.x_w_palm, &locks);
        assert!((lowest - (0.7 + 0.002)).abs() < 1e-4, "lowest point {lowest}");
        assert!(s.pregrasp.x_w_palm.translation.z > unraised.x_w_palm.translation.z + 0.01);
    }
}

#[test]
fn the_armar_hand_and_the_parallel_jaw_hold_the_cylinder() {
    // Two point contacts with friction cannot resist a torque about the line through them: the
    // parallel jaw's grasps hold by friction but have no force closure (epsilon 0).
    for (name, links, closure) in [("armar", 3, true), ("parallel-jaw", 2, false)] {
        let mut scene = Scene::default();
        scene.hand.name = name.into();
        let (hand, objects) = models(&scene);
        let setup = setup_of(&scene, &hand, &objects, false);
        for i in 0..2 {
            let r = TrialReport::of(&scene, &objects, run_trial(&setup, i, &mut NoObserver));
            assert_eq!(r.trial.outcome, Outcome::Held, "{name} trial {i}: {}", r.trial.reason);
            assert!(
                r.trial.contact_links.len() >= links,
                "{name}: {:?}",
                r.trial.contact_links
            );
            assert!((r.trial.object_rise - scene.controller.lift_height).abs() < 0.01);
            let q = r.quality.expect("a held grasp has contacts");
            assert_eq!(q.force_closure(), closure, "{name}: {q:?}");
        }
    }
}

/// Keeps every object's lab height after each step.
struct Heights(Vec<Vec<f32>>);

impl StepObserver for Heights {
    fn observe(&mut self, view: &StepView) -> Flow {
        self.0.push(
            (0..view.world.object_count())
                .map(|i| view.world.object_pose(i).translation.z)
                .collect(),
        );
        Flow::Continue
    }
}

#[test]
fn a_basket_trial_grasps_its_target_and_leaves_the_others() {
    let scene = Scene::load(std::path::Path::new("assets/scenes/basket.toml")).unwrap();
    assert_eq!(scene.target, 1, "the bottle, not the first object");
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, true);
    let mut heights = Heights(Vec::new());
    let r = run_trial(&setup, 0, &mut heights);
    assert_eq!(r.outcome, Outcome::Held, "{}", r.reason);
    assert!(r.closing_contacts.iter().all(|c| c.object == 1));
    let (first, last) = (&heights.0[0], heights.0.last().unwrap());
    let rose = last[1] - first[1];
    assert!(rose > 0.8 * scene.controller.lift_height, "the bottle rose {rose} m");
    for i in [0, 2] {
        assert!(
            (last[i] - first[i]).abs() < 0.01,
            "object {i} moved {} m",
            last[i] - first[i]
        );
    }
    // The recorded object pose is the target's.
    let z_rec = r.record.last().unwrap().object[2];
    assert!((z_rec - last[1]).abs() < 1e-6);
}

#[test]
fn a_trial_past_its_step_budget_ends_as_diverged() {
    let mut scene = Scene::default();
    scene.physics.max_steps = 50;
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, false);
    let r = run_trial(&setup, 0, &mut NoObserver);
    assert_eq!(r.outcome, Outcome::Diverged);
    assert!(r.reason.contains("step budget of 50"), "{}", r.reason);
    assert_eq!(r.steps, 50);
}

#[test]
fn an_adjustment_opens_backs_off_and_closes_again_at_its_goal_with_its_dofs() {
    use grasplab::experience::adjust::{Adjustment, adjusted_palm};
    use grasplab::experience::apply::{Applied, ApplySettings, apply_adjustment};
    use rapier3d::math::Rotation;

    let scene = Scene::default();
    let (hand, objects) = models(&scene);
    let setup = setup_of(&scene, &hand, &objects, true);
    let (start, preshape) = start_of(&setup, 0);
    let mut trial = Trial::new(&setup, start, &preshape).unwrap();
    approach(&mut trial);
    let x_grasp = trial.palm_frame();
    let spec = CloseSpec::of(&scene.controller);
    controller::close(&mut trial, spec, &mut NoObserver).unwrap();
    assert!(!trial.contacts().is_empty());

    // Roll the hand 20 degrees about its approach axis, spread to 0.4 rad.
    let spread = hand.selected_dofs[0];
    let adjustment = Adjustment {
        goal: Pose::from_parts(Vector::ZERO, Rotation::from_rotation_z(20f32.to_radians())),
        dofs: vec![0.4],
        ..Adjustment::identity(&[preshape[spread]])
    };
    let goal = adjusted_palm(x_grasp, &adjustment);
    let applied = apply_adjustment(
        &mut trial,
        x_grasp,
        &adjustment,
        &ApplySettings::default(),
        &mut NoObserver,
    )
    .unwrap();
    let Applied::Closed { palm, .. } = applied else {
        panic!("the adjustment was blocked: {applied:?}");
    };
    // The hand arrived with the goal's orientation, on the goal's approach line, no farther than the goal.
    assert!(angle_between(palm, goal) < 1e-3, "{}", angle_between(palm, goal));
    let axis = goal.rotation * Vector::Z;
    let off = goal.translation - palm.translation;
    let along = off.dot(axis);
    assert!(
        (off - axis * along).length() < 1e-3 && along > -1e-3,
        "off the approach line: {off:?}"
    );
    assert!(!trial.contacts().is_empty(), "closed on the object again");
    assert_eq!(trial.attempt(), 1, "one re-pose");
    // The spread joints hold the new DOF value.
    let (ji, ratio) = hand.actuators[spread].joints[0];
    assert!(
        (trial.joints()[ji] - 0.4 * ratio).abs() < 0.05,
        "spread {}",
        trial.joints()[ji]
    );
    // The recorded steps show the open and back-off of section 4.3.
    let phases: Vec<_> = trial.take_record().iter().map(|s| s.phase).collect();
    for p in [grasplab::sim::trial::Phase::Open, grasplab::sim::trial::Phase::BackOff] {
        assert!(phases.contains(&p), "{p:?}");
    }
}
