//! `grasplab bench physics`: the reference grasp trial timed on one thread, with the grasp
//! quality and the skin on top, and the cost of re-posing the hand.

use std::time::Instant;

use crate::assess::TrialReport;
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};
use crate::sim::run_trial;
use crate::sim::trial::{NoObserver, TrialSetup};
use crate::tactile::{SkinLayout, TactileSensor};

/// The reference trial of the speed target: Barrett, 0.3 kg cylinder (r 3 cm, h 12 cm),
/// 600 steps at 1/240 s: close 1 s, lift 10 cm in 1 s, hold 0.5 s; contacts read every step.
pub fn reference_scene() -> Scene {
    let mut scene = Scene::default();
    scene.objects[0].mass = Some(0.3);
    scene.controller.approach_distance = 0.0;
    scene.controller.stall_time = 0.0;
    scene.controller.close_time = 1.0;
    scene.controller.lift_height = 0.1;
    scene.controller.lift_time = 1.0;
    scene.controller.hold_time = 0.5;
    scene
}

/// Median costs (ms) of re-posing the open hand between two orientations over the reference
/// object, `n` times: the rebuild itself, the first step after it (Rapier builds its broad phase
/// and contact pairs anew there), and an ordinary step for comparison.
fn repose_cost(setup: &TrialSetup, n: usize) -> Result<[f64; 3], String> {
    use crate::sim::{Command, Trial};
    use rapier3d::math::{Pose, Rotation, Vector};
    let hand = setup.hand;
    let preshape: Vec<f32> = hand.actuators.iter().map(|a| a.preshape).collect();
    // Palm 25 cm above the ground facing down, then rolled by 90 degrees: clear of the 12 cm cylinder.
    let down = Rotation::from_rotation_x(std::f32::consts::PI);
    let poses = [
        Pose::from_parts(Vector::new(0.0, 0.0, 0.25), down),
        Pose::from_parts(
            Vector::new(0.0, 0.0, 0.25),
            Rotation::from_rotation_z(std::f32::consts::FRAC_PI_2) * down,
        ),
    ];
    let fail = |e: String| format!("re-pose bench: {e}");
    let mut trial = Trial::new(setup, poses[0], &preshape).map_err(fail)?;
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1000.0;
    let (mut rebuild, mut first, mut plain) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        let t = Instant::now();
        trial.repose(poses[(k + 1) % 2], &preshape).map_err(fail)?;
        rebuild.push(ms(t));
        let t = Instant::now();
        trial.step(Command::default()).map_err(|e| fail(e.0))?;
        first.push(ms(t));
        let t = Instant::now();
        trial.step(Command::default()).map_err(|e| fail(e.0))?;
        plain.push(ms(t));
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok([median(rebuild), median(first), median(plain)])
}

/// Times `trials` runs of `scene`'s trial 0.. on one thread (after one warm-up): physics alone,
/// with the grasp quality `run` adds, with the skin as well; the skin's cost per step; and the
/// re-pose cost. A plain-text report.
pub fn physics_report(
    scene: &Scene,
    hand: &HandModel,
    objects: &[ObjectModel],
    trials: usize,
) -> Result<String, String> {
    let mut out = String::new();
    // The reference trial is the physics with contacts read every step; the grasp quality
    // that `run` adds at the end of closing and the skin are timed on top of it.
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let graded = |i: usize, observer: &mut dyn crate::sim::StepObserver| {
        TrialReport::of(scene, objects, run_trial(&setup, i, observer))
    };
    let layout = SkinLayout::new(hand);
    // Warm up caches and the allocator.
    let _ = graded(0, &mut NoObserver);
    let (mut bare, mut with_quality, mut with_skin, mut skin) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut steps, mut held) = (0, 0);
    for i in 0..trials.max(1) {
        let t = Instant::now();
        let r = run_trial(&setup, i, &mut NoObserver);
        bare.push(t.elapsed().as_secs_f64() * 1000.0);
        steps += r.steps;
        held += usize::from(r.outcome == crate::sim::Outcome::Held);
        let t = Instant::now();
        let _ = graded(i, &mut NoObserver);
        with_quality.push(t.elapsed().as_secs_f64() * 1000.0);
        let mut sensor = TactileSensor::new(hand, &layout, 0, 0, false);
        let t = Instant::now();
        let r = graded(i, &mut sensor);
        with_skin.push(t.elapsed().as_secs_f64() * 1000.0);
        skin.push(sensor.elapsed.as_secs_f64() * 1e6 / r.trial.steps.max(1) as f64);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let n = bare.len();
    let (mb, mq, ms, mk) = (
        median(&mut bare),
        median(&mut with_quality),
        median(&mut with_skin),
        median(&mut skin),
    );
    let per_trial_steps = (steps / n) as f64;
    let per_step = mb * 1000.0 / per_trial_steps;
    outln!(
        out,
        "reference trial: barrett on a 0.3 kg cylinder, {} steps per trial at 1/240 s, {} solver substep(s) x {} Gauss-Seidel iterations, one thread",
        steps / n,
        scene.physics.solver_iterations,
        scene.physics.pgs_iterations
    );
    outln!(out, "trials timed:             {n}");
    outln!(out, "held:                     {held}/{n}");
    outln!(
        out,
        "ms per trial, physics:    {mb:.2} (median; min {:.2}, max {:.2})",
        bare[0],
        bare[n - 1]
    );
    outln!(out, "steps per second:         {:.0}", per_trial_steps / (mb / 1000.0));
    outln!(out, "physics step:             {per_step:.1} us");
    outln!(
        out,
        "skin update (96 taxels):  {mk:.1} us per step = {:.0}% of a physics step",
        mk / per_step * 100.0
    );
    outln!(
        out,
        "ms per trial, + quality:  {mq:.2} (median; epsilon at the end of closing, as `run` does; the volume only with --volume)"
    );
    outln!(out, "ms per trial, + skin:     {ms:.2} (median; quality and skin)");
    let [rebuild, first, plain] = repose_cost(&setup, trials.max(1) * 4)?;
    outln!(
        out,
        "re-pose:                  {:.3} ms (median; world rebuilt with the objects carried over and the start checked {rebuild:.3} ms, then a first step of {first:.3} ms against {plain:.3} ms for an ordinary one)",
        rebuild + first - plain
    );
    outln!(
        out,
        "peers, typed in from a run on another day (a label, not a ratio; docs/benchmarks.md): MuJoCo 7.7 ms (72 touch sensors), PyBullet 38.4 ms"
    );
    Ok(out)
}
