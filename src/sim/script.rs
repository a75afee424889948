//! The standard grasp trial, built from the controllers: draw a pre-grasp that starts clear of
//! the objects, guarded approach, close until stall, lift, hold; the outcome of the lift is the
//! stability label. What `grasplab run` runs.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};
use serde::Serialize;

use super::controller::{self, CloseSpec, Ended, Guard};
use super::sampler::{PreGrasp, sample};
use super::trial::{Diverged, StepObserver, StepRecord, Trial, TrialSetup, object_poses, start_blocked};
use super::world::{HandContact, World, hand_lowest_z, preshape_locks};
use crate::model::ObjectModel;
use crate::model::scene::{ApproachStop, ControllerSpec};

/// Gap kept between a pre-grasp hand and the support, m.
pub(crate) const SUPPORT_CLEARANCE: f32 = 0.002;

/// How a trial ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize, Hash, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The object rose with the hand and stayed in it.
    Held,
    /// The hand touched the object but lost it during the lift or hold.
    Dropped,
    /// The hand closed without touching the object.
    NoContact,
    /// The physics blew up (NaN, runaway speed, deep penetration).
    Diverged,
    /// No pre-grasp was found whose hand starts clear of the objects: not a grasp, and not a
    /// label for any dataset.
    InvalidPregrasp,
}

impl Outcome {
    /// Every outcome, in report order.
    pub const ALL: [Outcome; 5] = [
        Outcome::Held,
        Outcome::Dropped,
        Outcome::NoContact,
        Outcome::Diverged,
        Outcome::InvalidPregrasp,
    ];

    /// The snake_case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Held => "held",
            Outcome::Dropped => "dropped",
            Outcome::NoContact => "no_contact",
            Outcome::Diverged => "diverged",
            Outcome::InvalidPregrasp => "invalid_pregrasp",
        }
    }

    /// Whether the trial was a grasp at all (its pre-grasp was valid).
    pub fn is_valid(self) -> bool {
        self != Outcome::InvalidPregrasp
    }

    /// The stability label: `Some(true)` held, `Some(false)` dropped or never touched, `None`
    /// for trials that say nothing about stability (a blow-up, an invalid pre-grasp).
    pub fn stable(self) -> Option<bool> {
        match self {
            Outcome::Held => Some(true),
            Outcome::Dropped | Outcome::NoContact => Some(false),
            Outcome::Diverged | Outcome::InvalidPregrasp => None,
        }
    }
}

/// What a trial reports.
#[derive(Clone, Debug, Serialize)]
pub struct TrialResult {
    /// Index of the trial in the run.
    pub index: usize,
    /// Seed of this trial (derived from the run seed and index).
    pub seed: u64,
    /// Outcome.
    pub outcome: Outcome,
    /// Why, in words.
    pub reason: String,
    /// The pre-grasp used (for an invalid one, the last drawn).
    pub pregrasp: PreGrasp,
    /// Pre-grasps drawn until one started clear of the objects.
    pub pregrasp_tries: usize,
    /// Simulated time spent closing, s.
    pub closing_time: f32,
    /// Whether closing ended by stall (rather than by the time limit).
    pub stalled: bool,
    /// Hand bodies touching the object at the end of closing.
    pub contact_links: Vec<String>,
    /// Total normal force on the object at the end of closing, N.
    pub grip_force: f32,
    /// Rise of the object's centre of mass over the trial, m.
    pub object_rise: f32,
    /// Physics steps simulated.
    pub steps: usize,
    /// Contacts at the end of closing (what grasp quality is computed from), lab frame.
    #[serde(skip)]
    pub closing_contacts: Vec<HandContact>,
    /// The target object's pose at the end of closing, lab frame.
    #[serde(skip)]
    pub closing_object_pose: Pose,
    /// Every control step, when recording.
    #[serde(skip)]
    pub record: Vec<StepRecord>,
}

/// The seed of trial `index` in a run with `seed`: SplitMix64 of both, so neighbouring
/// trials get unrelated streams.
pub fn trial_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A pre-grasp and the palm pose the approach starts from.
pub struct Start {
    /// The pre-grasp (its palm pose raised with the start when the support was in the way).
    pub pregrasp: PreGrasp,
    /// The palm frame at the start of the approach, lab.
    pub x_w_palm: Pose,
    /// Pre-grasps drawn.
    pub tries: usize,
}

/// A trial whose pre-grasps all started in contact: the last one drawn, why it was rejected,
/// and how many were drawn.
#[derive(Clone, Debug)]
pub struct Rejected {
    /// The last pre-grasp drawn.
    pub pregrasp: PreGrasp,
    /// Why it cannot start.
    pub reason: String,
    /// Pre-grasps drawn.
    pub tries: usize,
}

/// Draw pre-grasps from the scene until one starts clear of the objects, as a planner would:
/// the start is `approach_distance` back along the approach; one whose hand would be inside the
/// support (a side grasp of a short object) is raised until it clears it; one whose hand would
/// touch an object is drawn again, up to `grasp.pregrasp_tries` times (an explicit pre-grasp
/// once).
pub fn plan_start(setup: &TrialSetup, rng: &mut ChaCha8Rng) -> Result<Start, Box<Rejected>> {
    let (scene, hand) = (setup.scene, setup.hand);
    let poses = object_poses(scene);
    let placed: Vec<(&ObjectModel, Pose)> = setup.objects.iter().zip(poses.iter().copied()).collect();
    let target = scene.target;
    let tries = if scene.grasp.explicit.is_some() {
        1
    } else {
        scene.grasp.pregrasp_tries
    };
    let mut last = None;
    for t in 1..=tries {
        let mut pre = sample(&scene.grasp, hand, &setup.objects[target], poses[target], rng);
        let approach_w = pre.x_w_palm.rotation * Vector::Z;
        let mut start = Pose::from_parts(
            pre.x_w_palm.translation - approach_w * scene.controller.approach_distance,
            pre.x_w_palm.rotation,
        );
        let locks = preshape_locks(hand, &pre.preshape, scene.physics.lock_preshape);
        let below = scene.support.height + SUPPORT_CLEARANCE - hand_lowest_z(hand, start, &locks);
        if below > 0.0 {
            start.translation.z += below;
            pre.x_w_palm.translation.z += below;
        }
        match start_blocked(setup, start, &locks, &placed) {
            None => {
                return Ok(Start {
                    pregrasp: pre,
                    x_w_palm: start,
                    tries: t,
                });
            }
            Some(reason) => {
                last = Some(Rejected {
                    pregrasp: pre,
                    reason,
                    tries: t,
                })
            }
        }
    }
    Err(Box::new(last.expect("at least one try")))
}

/// Run trial `index` of a run, showing every step to `observer`.
pub fn run_trial(setup: &TrialSetup, index: usize, observer: &mut dyn StepObserver) -> TrialResult {
    let seed = trial_seed(setup.scene.seed, index);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let result = |pregrasp: PreGrasp, tries: usize| TrialResult {
        index,
        seed,
        outcome: Outcome::Held,
        reason: String::new(),
        pregrasp,
        pregrasp_tries: tries,
        closing_time: 0.0,
        stalled: false,
        contact_links: Vec::new(),
        grip_force: 0.0,
        object_rise: 0.0,
        steps: 0,
        closing_contacts: Vec::new(),
        closing_object_pose: Pose::IDENTITY,
        record: Vec::new(),
    };
    let invalid = |mut r: TrialResult, why: String| {
        r.outcome = Outcome::InvalidPregrasp;
        r.reason = format!("no valid pre-grasp in {} tries: {why}", r.pregrasp_tries);
        r
    };
    let start = match plan_start(setup, &mut rng) {
        Ok(s) => s,
        Err(no) => return invalid(result(no.pregrasp, no.tries), no.reason),
    };
    let mut r = result(start.pregrasp, start.tries);
    let mut trial = match Trial::new(setup, start.x_w_palm, &r.pregrasp.preshape) {
        Ok(t) => t,
        Err(why) => return invalid(r, why),
    };
    let com0 = trial.target_com();
    if let Err(Diverged(why)) = grasp_and_lift(&mut trial, &mut r, observer) {
        r.outcome = Outcome::Diverged;
        r.reason = why;
    }
    let rise = trial.target_com().z - com0.z;
    r.object_rise = if rise.is_finite() { rise } else { 0.0 };
    r.steps = trial.steps();
    r.record = trial.take_record();
    r
}

/// The verdict of a lift: held when the object rose by `held_fraction` of the lift height and
/// still touches the hand, else dropped; and why, in words.
pub fn lift_verdict(c: &ControllerSpec, rise: f32, touching: bool) -> (Outcome, String) {
    if rise >= c.held_fraction * c.lift_height && touching {
        (
            Outcome::Held,
            format!("object rose {:.1} mm with the hand", rise * 1000.0),
        )
    } else if touching {
        (
            Outcome::Dropped,
            format!(
                "object rose only {:.1} mm of {:.1}",
                rise * 1000.0,
                c.lift_height * 1000.0
            ),
        )
    } else {
        (
            Outcome::Dropped,
            format!("object left the hand (rose {:.1} mm)", rise * 1000.0),
        )
    }
}

/// The standard script: approach along the palm axis, close until stall, lift, hold, label.
fn grasp_and_lift(trial: &mut Trial, r: &mut TrialResult, observer: &mut dyn StepObserver) -> Result<(), Diverged> {
    let setup = trial.setup();
    let c = &setup.scene.controller;
    let com0 = trial.target_com();
    let approach_w = trial.palm_frame().rotation * Vector::Z;
    // With palm pads deciding, the observer (the skin) ends the approach; the hand stops on the
    // support regardless.
    let (guard, distance) = match c.approach_stop {
        ApproachStop::Contact => (Guard::Anything, c.approach_distance),
        ApproachStop::PalmPads => (Guard::Support, c.approach_distance + c.approach_overshoot),
    };
    controller::approach(trial, approach_w, distance, c.approach_speed, guard, observer)?;

    let closed = controller::close(trial, CloseSpec::of(c), observer)?;
    r.closing_time = closed.steps as f32 * setup.scene.physics.dt;
    r.stalled = closed.ended == Ended::Stalled;
    r.closing_contacts = trial.contacts().to_vec();
    r.closing_object_pose = trial.world().object_pose(setup.scene.target);
    r.grip_force = trial.contacts().iter().map(|k| k.force).sum();
    let bodies = World::touching_bodies(trial.contacts());
    r.contact_links = bodies.iter().map(|&b| setup.hand.bodies[b].name.clone()).collect();
    if trial.contacts().is_empty() {
        r.outcome = Outcome::NoContact;
        r.reason = "the hand closed without touching the object".into();
        return Ok(());
    }

    controller::lift(trial, c.lift_height, c.lift_time, observer)?;
    controller::hold(trial, c.hold_time, observer)?;

    let rise = trial.target_com().z - com0.z;
    (r.outcome, r.reason) = lift_verdict(c, rise, !trial.contacts().is_empty());
    Ok(())
}
