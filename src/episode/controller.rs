//! The episode controller: both methods in one loop. Each control step the skin is read and the
//! stability estimator updated (see [`super::watch`]); the controller closes, and
//! * lifts once the estimator declares the grasp stable (with the early stop the close ends
//!   there; without it the close runs until the fingers stall and the verdict is read then);
//! * when the close ends without a stable verdict, or a lift drops the object, asks for an
//!   adjustment from the grasp's tactile contacts (experience: Algorithm 1; or a random local
//!   one), applies it (open, back off, re-pose, guarded approach, close) and tries again,
//!   up to N adjustments; the last grasp is lifted whatever the verdict;
//! * lifts a grasp whose pads feel nothing (beyond the papers, [`EpisodeSettings::lift_unfelt`]):
//!   neither method has anything to go on there.
//!
//! Every decision and its reason are recorded, and where the time went.

use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Pose;
use serde::{Deserialize, Serialize};

use super::watch::EpisodeWatch;
use crate::assess::epsilon_now;
use crate::experience::adjust::{AdjustSettings, Adjuster, Adjustment, Perturbation, preshape_with_dofs};
use crate::experience::apply::{Applied, ApplySettings, apply_adjustment};
use crate::experience::planner::selected_dofs;
use crate::model::hand::ActuatorRole;
use crate::model::{HandModel, ObjectModel};
use crate::sim::World;
use crate::sim::controller::{self, Ended, TransportSpec};
use crate::sim::script::{Outcome, Start, lift_verdict, plan_start, trial_seed};
use crate::sim::trial::{Diverged, StepObserver, Trial, TrialSetup};
use crate::tactile::contact_set::link_contact_points;

/// How an episode adjusts a grasp that is not stable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// (a) No adjustment: close, lift, done.
    None,
    /// (b) Random local adjustments within Algorithm 1's perturbation ranges.
    Random,
    /// (c) Experience adjustments (Algorithm 1); the verdict read when the close has ended.
    Experience,
    /// (d) Experience adjustments, and the estimator's early stop ends each close.
    ExperienceEarlyStop,
}

impl Method {
    /// The four methods, in report order.
    pub const ALL: [Method; 4] = [
        Method::None,
        Method::Random,
        Method::Experience,
        Method::ExperienceEarlyStop,
    ];

    /// The snake_case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Method::None => "none",
            Method::Random => "random",
            Method::Experience => "experience",
            Method::ExperienceEarlyStop => "experience_early_stop",
        }
    }

    /// A method by its name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether the method reads the estimator's verdict (all but `none`).
    pub fn uses_estimator(self) -> bool {
        self != Method::None
    }

    /// Whether the method asks the experience database.
    pub fn uses_experience(self) -> bool {
        matches!(self, Method::Experience | Method::ExperienceEarlyStop)
    }
}

/// The shake that follows the lift and hold: a lift counts as held only when the object stays
/// in the hand through it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShakeSpec {
    /// Stroke along each of lab x, y and z, m.
    pub amplitude: f32,
    /// Time of a stroke of one amplitude, s (the peak acceleration is 6 amplitude / time^2).
    pub stroke_time: f32,
    /// Hold after the shake, s.
    pub settle_time: f32,
}

impl Default for ShakeSpec {
    fn default() -> Self {
        ShakeSpec {
            amplitude: 0.02,
            stroke_time: 0.2,
            settle_time: 0.25,
        }
    }
}

/// How episodes run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSettings {
    /// Adjustments after the initial grasp, at most (N).
    pub attempts: usize,
    /// The shake after the lift and hold (`None`: lift and hold only).
    pub shake: Option<ShakeSpec>,
    /// The transport test after the lift, hold (and shake): files written before it read as
    /// `None`.
    #[serde(default)]
    pub transport: Option<TransportSpec>,
    /// Applying an adjustment.
    pub apply: ApplySettings,
    /// Algorithm 1's settings (k, the perturbation ranges), which the random method draws from
    /// too: pitch, yaw, roll and depth uniform within the ranges; the selected DOFs uniform in
    /// their range, as a random neighbour's would be. A scene's `[adjust]` sets them.
    pub random: AdjustSettings,
    /// Lift a grasp whose pads feel nothing (the hand holds the object with surfaces the skin
    /// does not cover) instead of adjusting it: the classifier has no tactile data to judge it (its
    /// contact gate calls it unstable) and the experience database nothing to look up (Algorithm
    /// 1 gives the identity, and the same grasp would be closed again). Files written before
    /// this setting read as `false`, the papers' loop.
    #[serde(default)]
    pub lift_unfelt: bool,
    /// Measure the estimator's confusion in the loop: at every verdict that sends a grasp to
    /// adjustment, lift a copy of the world (which a robot cannot) to learn whether that grasp
    /// would have held. Costs about one more lift test per adjustment.
    #[serde(default)]
    pub confusion: bool,
}

impl Default for EpisodeSettings {
    fn default() -> Self {
        EpisodeSettings {
            attempts: 5,
            shake: None,
            transport: Some(TransportSpec::default()),
            apply: ApplySettings {
                follow_object: true,
                ..ApplySettings::default()
            },
            random: AdjustSettings::default(),
            lift_unfelt: true,
            confusion: false,
        }
    }
}

/// What the controller decided after a close or a lift.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Lift the grasp.
    Lift,
    /// Adjust the grasp and try again.
    Adjust,
    /// Stop: the object is held, or no attempt is left, or the hand cannot be re-posed.
    Stop,
}

/// One decision, when and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecisionLog {
    /// The attempt it ends.
    pub attempt: usize,
    /// Trial step.
    pub step: usize,
    /// Simulated time, s.
    pub time: f32,
    /// What was decided.
    pub action: Action,
    /// Why, in words.
    pub reason: String,
}

/// The adjustment made after an attempt.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdjustLog {
    /// The experience grasp it leads to (its position in the database's load order), if any.
    pub neighbour: Option<usize>,
    /// Contact distance to that neighbour and to the best perturbed grasp, mm (experience only).
    pub distances: Option<[f32; 2]>,
    /// Rotation of the palm, degrees.
    pub angle_deg: f32,
    /// Translation of the palm, mm.
    pub shift_mm: f32,
    /// The identity: nothing to look up, or nothing came closer than its neighbour.
    pub identity: bool,
    /// The hand could not start behind the goal; the same grasp was closed again.
    pub blocked: bool,
    /// Perturbed grasps synthesised (experience only).
    pub evaluated: usize,
    /// Points in the contact set Algorithm 1 was asked with: the taxels, plus one per touching
    /// link with [`AdjustSettings::link_contacts`] (experience only; files written before this
    /// field read as 0).
    #[serde(default)]
    pub asked: usize,
}

/// One grasp of an episode: its close, verdict, quality and what followed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttemptLog {
    /// 0: the initial grasp; k: after k adjustments.
    pub attempt: usize,
    /// Simulated time at the end of the close, s.
    pub close_end: f32,
    /// Closing time, s.
    pub closing_time: f32,
    /// How the close ended: `stalled`, `time_up` or `stopped` (the early stop).
    pub close_ended: String,
    /// When the estimator declared the grasp stable (simulated time, s), if it did.
    pub declared_stable: Option<f32>,
    /// The verdict the controller acted on (`None`: the method reads none).
    pub verdict: Option<bool>,
    /// Ferrari-Canny epsilon at the end of the close (0: no force closure or no contact).
    pub epsilon: f64,
    /// Activated taxels at the end of the close.
    pub taxels: usize,
    /// Hand bodies touching the object at the end of the close.
    pub links: usize,
    /// What the lift gave, when the grasp was lifted.
    pub lift: Option<Outcome>,
    /// Where a lifted grasp lost the object and how far it slipped (files written before it
    /// read as `None`).
    #[serde(default)]
    pub carry: Option<CarryLog>,
    /// Whether a grasp sent to adjustment would have held, from a lift of a copy of the world
    /// (with [`EpisodeSettings::confusion`]; `None` otherwise, and for grasps that were lifted).
    #[serde(default)]
    pub would_have_held: Option<bool>,
    /// The adjustment that followed, if any.
    pub adjustment: Option<AdjustLog>,
}

/// Where a lift test lost the object, and how far the object moved in the hand.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CarryLog {
    /// Where a dropped object was lost (`None`: held, or never touched).
    pub dropped_in: Option<CarryStage>,
    /// Held, and moved less than [`SECURE_SHIFT`] and [`SECURE_TURN_DEG`] relative to the
    /// palm since the lift began.
    pub secure: bool,
    /// How far the object's centre of mass moved relative to the palm since the lift began, mm.
    pub slip_mm: f32,
    /// How far the object turned relative to the palm since the lift began, degrees.
    pub slip_deg: f32,
}

/// Where a lift test can lose the object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CarryStage {
    /// The lift and hold (and the shake, when there is one).
    Lift,
    /// The transport.
    Transport,
}

/// A held grasp is secure when the object moved less than this relative to the palm, m.
pub const SECURE_SHIFT: f32 = 0.01;
/// ... and turned less than this, degrees.
pub const SECURE_TURN_DEG: f32 = 10.0;

/// Where an episode's wall time went, seconds of the thread that ran it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeSplit {
    /// Physics steps and re-pose rebuilds.
    pub physics: f64,
    /// The skin (ray casts, pressures, moments).
    pub tactile: f64,
    /// Grasp quality (epsilon).
    pub quality: f64,
    /// The stability estimator (features, scaler, SVM, filter).
    pub estimator: f64,
    /// k-nearest-neighbour queries.
    pub knn: f64,
    /// Algorithm 1's perturbed grasps (kinematic approaches and closes).
    #[serde(rename = "adjustment_search")]
    pub search: f64,
    /// Lifts of copies of the world for the in-loop confusion ([`EpisodeSettings::confusion`]).
    #[serde(default)]
    pub confusion: f64,
    /// Everything else (controllers, start checks, logging).
    pub other: f64,
}

impl TimeSplit {
    /// The sum of all parts.
    pub fn total(&self) -> f64 {
        self.physics
            + self.tactile
            + self.quality
            + self.estimator
            + self.knn
            + self.search
            + self.confusion
            + self.other
    }

    /// Add another split.
    pub fn add(&mut self, o: &TimeSplit) {
        self.physics += o.physics;
        self.tactile += o.tactile;
        self.quality += o.quality;
        self.estimator += o.estimator;
        self.knn += o.knn;
        self.search += o.search;
        self.confusion += o.confusion;
        self.other += o.other;
    }

    /// The parts with their names, in report order.
    pub fn parts(&self) -> [(&'static str, f64); 8] {
        [
            ("physics", self.physics),
            ("tactile", self.tactile),
            ("quality", self.quality),
            ("estimator", self.estimator),
            ("knn", self.knn),
            ("adjustment_search", self.search),
            ("confusion", self.confusion),
            ("other", self.other),
        ]
    }
}

/// One episode: its grasps, decisions, outcome and times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The object.
    pub object: String,
    /// Episode index on the object.
    pub index: usize,
    /// Seed of the initial grasp and of every later draw.
    pub seed: u64,
    /// The method.
    pub method: Method,
    /// Every grasp (empty when no initial pre-grasp started clear).
    pub attempts: Vec<AttemptLog>,
    /// Every decision.
    pub decisions: Vec<DecisionLog>,
    /// Adjustments made before the lift that held (`None`: never held).
    pub held_after: Option<usize>,
    /// Simulated time from the start of the episode to the decision to lift the grasp that
    /// held, s.
    pub decision_time: Option<f32>,
    /// Simulated time of the whole episode, s.
    pub sim_time: f32,
    /// Physics steps.
    pub steps: usize,
    /// A physics blow-up or an impossible re-pose that ended the episode, if any.
    pub failed: Option<String>,
    /// The planned grasp the episode executed (its position in the object's planned grasps),
    /// under a protocol of planned grasps.
    #[serde(default)]
    pub planned_grasp: Option<usize>,
    /// The object's true pose against the believed one, under pose uncertainty: shift x, y (m)
    /// and yaw (rad).
    #[serde(default)]
    pub pose_error: Option<[f32; 3]>,
    /// Wall time of the episode, s (not part of the deterministic result).
    pub wall_time: f64,
    /// Where the wall time went.
    pub split: TimeSplit,
}

impl EpisodeResult {
    /// An episode that has not started.
    pub fn new(object: &str, index: usize, seed: u64, method: Method) -> EpisodeResult {
        EpisodeResult {
            object: object.to_string(),
            index,
            seed,
            method,
            attempts: Vec::new(),
            decisions: Vec::new(),
            held_after: None,
            decision_time: None,
            sim_time: 0.0,
            steps: 0,
            failed: None,
            planned_grasp: None,
            pose_error: None,
            wall_time: 0.0,
            split: TimeSplit::default(),
        }
    }

    /// Whether it had an initial grasp at all.
    pub fn valid(&self) -> bool {
        !self.attempts.is_empty()
    }

    /// Epsilon of the grasp after `k` adjustments (the last grasp's when the episode ended
    /// before; 0 after a failure).
    pub fn epsilon_after(&self, k: usize) -> f64 {
        if self.failed.is_some() && k >= self.attempts.len() {
            return 0.0;
        }
        self.attempts
            .get(k.min(self.attempts.len().saturating_sub(1)))
            .map_or(0.0, |a| a.epsilon)
    }

    /// The same episode without its wall times, for comparing runs.
    pub fn without_timing(&self) -> EpisodeResult {
        EpisodeResult {
            wall_time: 0.0,
            split: TimeSplit::default(),
            ..self.clone()
        }
    }
}

/// What every episode of a run shares.
pub struct EpisodeContext<'a> {
    /// The hand.
    pub hand: &'a HandModel,
    /// The grasped object.
    pub object: &'a ObjectModel,
    /// Algorithm 1 over the experience (needed by the experience methods).
    pub adjuster: Option<&'a Adjuster<'a>>,
    /// The settings.
    pub settings: &'a EpisodeSettings,
}

/// A random local adjustment: pitch, yaw, roll and depth uniform within the ranges, the
/// selected DOFs uniform in their range.
pub fn random_local_adjustment(
    hand: &HandModel,
    ranges: &AdjustSettings,
    dofs: &[f32],
    rng: &mut ChaCha8Rng,
) -> Adjustment {
    let mut adj = Adjustment::identity(dofs);
    adj.goal = Perturbation::draw(ranges, rng).offset();
    for (v, &a) in adj.dofs.iter_mut().zip(&hand.selected_dofs) {
        let act = &hand.actuators[a];
        if act.role == ActuatorRole::Preshape {
            let [lo, hi] = act.preshape_range;
            let (lo, hi) = (lo.min(hi), hi.max(lo));
            *v = if hi > lo { rng.random_range(lo..=hi) } else { lo };
        }
    }
    adj
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// Lift, hold, shake (when `shake` is set) and transport (when `transport` is set); held when
/// the object rose with the hand (by `held_fraction` of the lift, measured from the start of
/// the lift) and still touches it, checked after the lift and again after the transport.
pub(crate) fn lift_test(
    trial: &mut Trial,
    shake: Option<ShakeSpec>,
    transport: Option<&TransportSpec>,
    watch: &mut dyn StepObserver,
) -> Result<(Outcome, String, CarryLog), Diverged> {
    let c = &trial.setup().scene.controller;
    let target = trial.setup().scene.target;
    let mut carry = CarryLog {
        dropped_in: None,
        secure: false,
        slip_mm: 0.0,
        slip_deg: 0.0,
    };
    if trial.contacts().is_empty() {
        return Ok((
            Outcome::NoContact,
            "the hand closed without touching the object".into(),
            carry,
        ));
    }
    let in_palm = |trial: &Trial| trial.palm_frame().inverse() * trial.world().object_pose(target);
    let com = trial.setup().objects[target].center_of_mass();
    let rel0 = in_palm(trial);
    let com0 = trial.target_com();
    controller::lift(trial, c.lift_height, c.lift_time, watch)?;
    controller::hold(trial, c.hold_time, watch)?;
    if let Some(s) = shake {
        controller::shake(trial, s.amplitude, s.stroke_time, watch)?;
        controller::hold(trial, s.settle_time, watch)?;
    }
    let verdict = |trial: &Trial| lift_verdict(c, trial.target_com().z - com0.z, !trial.contacts().is_empty());
    let (mut outcome, mut why) = verdict(trial);
    if outcome != Outcome::Held {
        carry.dropped_in = Some(CarryStage::Lift);
    } else if let Some(t) = transport {
        controller::transport(trial, t, watch)?;
        (outcome, why) = verdict(trial);
        if outcome != Outcome::Held {
            carry.dropped_in = Some(CarryStage::Transport);
            why = format!("lost in the transport: {why}");
        }
    }
    let rel1 = in_palm(trial);
    carry.slip_mm = (rel1.transform_point(com) - rel0.transform_point(com)).length() * 1000.0;
    carry.slip_deg = rel1.rotation.angle_between(rel0.rotation).to_degrees();
    carry.secure =
        outcome == Outcome::Held && carry.slip_mm < SECURE_SHIFT * 1000.0 && carry.slip_deg < SECURE_TURN_DEG;
    Ok((outcome, why, carry))
}

/// Where an episode on a scene starts, as `grasplab run --episode` and the viewer start theirs:
/// the pre-grasp drawn from the episode's `seed` and the trial standing at it, the hand open.
/// Fails with "no valid pre-grasp" when every pre-grasp drawn starts in contact.
pub fn start_on_scene<'a>(setup: &'a TrialSetup<'a>, seed: u64) -> Result<(Start, Trial<'a>), String> {
    let none = || "no valid pre-grasp".to_string();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = plan_start(setup, &mut rng).map_err(|_| none())?;
    let trial = Trial::new(setup, start.x_w_palm, &start.pregrasp.preshape).map_err(|_| none())?;
    Ok((start, trial))
}

/// Run one episode of `method` on `trial` (just built at its start with the pre-shape
/// `preshape`, the hand open): the initial guarded approach and close, then the loop. `r` gets
/// every grasp and decision.
pub fn run_episode(
    ctx: &EpisodeContext,
    method: Method,
    trial: &mut Trial,
    preshape: &[f32],
    watch: &mut EpisodeWatch,
    r: &mut EpisodeResult,
) {
    let started = Instant::now();
    let t0 = trial.time();
    let steps0 = trial.steps();
    let mut split = TimeSplit::default();
    watch.early_stop = method == Method::ExperienceEarlyStop;
    if let Err(Diverged(why)) = episode_loop(ctx, method, trial, preshape, watch, r, &mut split) {
        r.failed = Some(why);
    }
    r.sim_time = trial.time() - t0;
    r.steps = trial.steps() - steps0;
    split.physics = secs(trial.physics_time());
    split.tactile = secs(watch.sensor.elapsed);
    split.estimator = secs(watch.estimator_time);
    r.wall_time = started.elapsed().as_secs_f64();
    split.other = (r.wall_time - split.total()).max(0.0);
    r.split = split;
}

/// The grasp adjustments start from: where the hand was, where the object was then, the
/// selected DOFs and the contact set Algorithm 1 is asked with (palm frame).
struct Base {
    x_grasp: Pose,
    x_object: Pose,
    dofs: Vec<f32>,
    contacts: Vec<[f32; 3]>,
}

fn episode_loop(
    ctx: &EpisodeContext,
    method: Method,
    trial: &mut Trial,
    preshape: &[f32],
    watch: &mut EpisodeWatch,
    r: &mut EpisodeResult,
    split: &mut TimeSplit,
) -> Result<(), Diverged> {
    let setup = trial.setup();
    let target = setup.scene.target;
    let t0 = trial.time();
    let n = ctx.settings.attempts;
    let mut dofs = selected_dofs(ctx.hand, preshape);
    let (mut x_grasp, mut close) = controller::approach_and_close(trial, watch)?;
    let dt = setup.scene.physics.dt;
    let mut base: Option<Base> = None;
    for attempt in 0..=n {
        let q = Instant::now();
        let epsilon = epsilon_now(trial, ctx.object);
        split.quality += secs(q.elapsed());
        let contacts: Vec<[f32; 3]> = watch.frame().contacts.iter().map(|k| k.position).collect();
        let verdict = method.uses_estimator().then(|| watch.stable());
        r.attempts.push(AttemptLog {
            attempt,
            close_end: trial.time() - t0,
            closing_time: close.steps as f32 * dt,
            close_ended: match close.ended {
                Ended::Stalled => "stalled",
                Ended::Stopped => "stopped",
                _ => "time_up",
            }
            .into(),
            declared_stable: watch.declared.map(|(_, t)| t - t0),
            verdict,
            epsilon,
            taxels: contacts.len(),
            links: World::touching_bodies(trial.contacts()).len(),
            lift: None,
            carry: None,
            would_have_held: None,
            adjustment: None,
        });
        let last = attempt == n || method == Method::None;
        let decide = |r: &mut EpisodeResult, trial: &Trial, action, reason: String| {
            r.decisions.push(DecisionLog {
                attempt,
                step: trial.steps(),
                time: trial.time() - t0,
                action,
                reason,
            })
        };
        let x_object_close = trial.world().object_pose(target);
        // What Algorithm 1 is asked with: the taxels, and the touching links where it wants them.
        let mut lookup = contacts.clone();
        if ctx.adjuster.is_some_and(|a| a.settings.link_contacts) {
            lookup.extend(link_contact_points(trial));
        }
        let unfelt = ctx.settings.lift_unfelt && r.attempts[attempt].links > 0 && contacts.is_empty();
        if verdict != Some(false) || last || unfelt {
            let why = match (verdict, method) {
                (_, Method::None) => "no adjustment method: lift once the close has ended".to_string(),
                (Some(true), _) => format!(
                    "the estimator declared the grasp stable at t = {:.3} s",
                    watch.declared.map_or(0.0, |(_, t)| t - t0)
                ),
                _ if last => "no adjustment left: lift whatever the verdict".to_string(),
                _ => "the pads feel nothing (the hand touches with surfaces the skin does not cover): no verdict \
                      and nothing to look up, so lift to test"
                    .to_string(),
            };
            let lift_at = trial.time() - t0;
            decide(r, trial, Action::Lift, why);
            let (outcome, why, carry) = lift_test(trial, ctx.settings.shake, ctx.settings.transport.as_ref(), watch)?;
            r.attempts[attempt].lift = Some(outcome);
            r.attempts[attempt].carry = Some(carry);
            if outcome == Outcome::Held {
                r.held_after = Some(attempt);
                r.decision_time = Some(lift_at);
                decide(r, trial, Action::Stop, format!("held: {why}"));
                return Ok(());
            }
            if last {
                decide(
                    r,
                    trial,
                    Action::Stop,
                    format!("{}: {why}; no adjustment left", outcome.name()),
                );
                return Ok(());
            }
            decide(
                r,
                trial,
                Action::Adjust,
                format!("the lift failed ({}): {why}", outcome.name()),
            );
        } else {
            if ctx.settings.confusion {
                // What the lift would have said, on a copy: the trial itself goes on unlifted.
                let started = Instant::now();
                let mut copy = trial.clone();
                let mut blind = crate::sim::trial::from_fn(|_| crate::sim::trial::Flow::Continue);
                let held = lift_test(
                    &mut copy,
                    ctx.settings.shake,
                    ctx.settings.transport.as_ref(),
                    &mut blind,
                )
                .is_ok_and(|(o, _, _)| o == Outcome::Held);
                r.attempts[attempt].would_have_held = Some(held);
                split.confusion += secs(started.elapsed());
            }
            let filtered = watch.last.map_or(0.0, |e| e.filtered);
            decide(
                r,
                trial,
                Action::Adjust,
                format!(
                    "the close ended ({}) without a stable verdict (filtered output {filtered:.2})",
                    r.attempts[attempt].close_ended
                ),
            );
        }

        // Adjust from the last grasp that touched the object: one that closed on nothing says
        // nothing about where the object is. Its pose is re-aimed at where the object lies now
        // (it may have fallen out of a failed lift).
        if r.attempts[attempt].links > 0 || base.is_none() {
            base = Some(Base {
                x_grasp,
                x_object: x_object_close,
                dofs: dofs.clone(),
                contacts: lookup,
            });
        }
        let from = base.as_ref().expect("set above");
        let x_from = trial.world().object_pose(target) * from.x_object.inverse() * from.x_grasp;
        let (contacts, from_dofs) = (&from.contacts, from.dofs.clone());
        let seed = trial_seed(r.seed, attempt + 1);
        let (adjustment, mut log) = match method {
            Method::Experience | Method::ExperienceEarlyStop => {
                let adjuster = ctx
                    .adjuster
                    .ok_or_else(|| Diverged("the experience method needs an experience database".into()))?;
                let (adj, timing) = adjuster.adjust_timed(contacts, &from_dofs, seed);
                split.knn += secs(timing.knn);
                split.search += secs(timing.search);
                let log = AdjustLog {
                    neighbour: adj.neighbour,
                    distances: adj.neighbour.map(|_| [adj.neighbour_distance, adj.distance]),
                    angle_deg: adj.angle().to_degrees(),
                    shift_mm: adj.shift() * 1000.0,
                    identity: false,
                    blocked: false,
                    evaluated: adj.evaluated,
                    asked: contacts.len(),
                };
                (adj, log)
            }
            _ => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let adj = random_local_adjustment(ctx.hand, &ctx.settings.random, &from_dofs, &mut rng);
                let log = AdjustLog {
                    neighbour: None,
                    distances: None,
                    angle_deg: adj.angle().to_degrees(),
                    shift_mm: adj.shift() * 1000.0,
                    identity: false,
                    blocked: false,
                    evaluated: 0,
                    asked: 0,
                };
                (adj, log)
            }
        };
        let goal_dofs = selected_dofs(ctx.hand, &preshape_with_dofs(ctx.hand, &adjustment.dofs));
        log.identity = adjustment.goal == Pose::IDENTITY && goal_dofs == from_dofs;
        let mut applied = apply_adjustment(trial, x_from, &adjustment, &ctx.settings.apply, watch)?;
        if let Applied::Blocked(_) = applied {
            // The goal cannot be started from: close again where the grasp was.
            log.blocked = true;
            let stay = Adjustment::identity(&from_dofs);
            applied = apply_adjustment(trial, x_from, &stay, &ctx.settings.apply, watch)?;
            dofs = from_dofs;
        } else {
            dofs = goal_dofs;
        }
        r.attempts[attempt].adjustment = Some(log);
        match applied {
            Applied::Closed { palm, close: ended, .. } => {
                x_grasp = palm;
                close = ended;
            }
            Applied::Blocked(why) => {
                decide(r, trial, Action::Stop, format!("cannot re-pose the hand: {why}"));
                return Ok(());
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::{builtin_hand, resolve_object};
    use crate::model::scene::Scene;

    /// Top grasp `index` of the default scene (the Barrett over the 0.3 kg cylinder) with hand
    /// and object friction `mu`, closed, then the lift test with the transport: the outcome and
    /// its log; `None` when the close touches nothing.
    fn carried(mu: f32, index: usize) -> Option<(Outcome, CarryLog)> {
        let hand = builtin_hand("barrett").unwrap();
        let mut scene = Scene::default();
        scene.physics.hand_friction = mu;
        scene.objects[0].friction = mu;
        scene.objects[0].mass = Some(0.3);
        let objects = vec![resolve_object(&scene.objects[0]).unwrap()];
        let setup = TrialSetup {
            scene: &scene,
            hand: &hand,
            objects: &objects,
            record: false,
        };
        let (_, mut trial) = start_on_scene(&setup, trial_seed(scene.seed, index)).ok()?;
        let mut blind = crate::sim::trial::from_fn(|_| crate::sim::trial::Flow::Continue);
        controller::approach_and_close(&mut trial, &mut blind).ok()?;
        if trial.contacts().is_empty() {
            return None;
        }
        let (outcome, _, carry) = lift_test(&mut trial, None, Some(&TransportSpec::default()), &mut blind).ok()?;
        Some((outcome, carry))
    }

    #[test]
    fn the_transport_keeps_a_firm_grasp_and_drops_a_slippery_one() {
        let spec = TransportSpec::default();
        assert!(
            spec.peak_acceleration() >= 9.81,
            "at least 1 g: {}",
            spec.peak_acceleration()
        );
        // The first top grasps that touch and hold firmly through the transport.
        let firm: Vec<usize> = (0..12)
            .filter(|&i| carried(1.5, i).is_some_and(|(o, log)| o == Outcome::Held && log.secure))
            .take(2)
            .collect();
        assert!(!firm.is_empty(), "a firm grasp of the cylinder survives the transport");
        for i in firm {
            // Nearly frictionless (at 0 the close itself pushes the cylinder out): the lift still
            // holds it, the transport's accelerations and turns do not.
            let (slick, log) = carried(0.05, i).expect("the close touches at 0.05");
            assert_ne!(slick, Outcome::Held, "grasp {i}: {log:?}");
            assert_eq!(log.dropped_in, Some(CarryStage::Transport), "grasp {i}: {log:?}");
            assert!(!log.secure);
        }
    }
}
