//! A steerable trial: the caller steps it with a [`Command`] and reads a [`StepView`] back, so
//! whatever watches a trial (a controller, an estimator, an episode loop) also drives it.
//! Between attempts the hand can be re-posed to any pre-grasp with the objects left where they
//! rest. The phases of a grasp are small controllers over this (see [`super::controller`]).

use rapier3d::math::{Pose, Rotation, Vector};
use serde::Serialize;

use super::world::{FingerDrive, HandContact, Snapshot, World, hand_clearance, hand_lowest_z, preshape_locks};
use crate::model::hand::ActuatorRole;
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};

/// How close (m) the hand may start to an object: nearer counts as starting in contact.
pub const START_CLEARANCE: f32 = 0.0005;

/// Everything a trial needs, shared read-only by all trials of a run.
pub struct TrialSetup<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The hand.
    pub hand: &'a HandModel,
    /// The objects, in scene order.
    pub objects: &'a [ObjectModel],
    /// Keep every step's record.
    pub record: bool,
}

/// What a trial is doing: a label that controllers set and records carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Guarded move toward the object.
    Approach,
    /// Fingers closing.
    Close,
    /// Wrist rising.
    Lift,
    /// Wrist still, object in hand (or not).
    Hold,
    /// Wrist shaken back and forth with the object in hand: a robustness test after the hold.
    Shake,
    /// Object carried through accelerations and wrist turns: the transport test after the lift.
    Transport,
    /// Fingers opening.
    Open,
    /// Wrist moving back, away from the object.
    BackOff,
}

impl Phase {
    /// The snake_case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Approach => "approach",
            Phase::Close => "close",
            Phase::Lift => "lift",
            Phase::Hold => "hold",
            Phase::Shake => "shake",
            Phase::Transport => "transport",
            Phase::Open => "open",
            Phase::BackOff => "back_off",
        }
    }
}

/// How the closing actuators are driven.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fingers {
    /// Held at their rest (open) position: before the first close, and after an open.
    Open,
    /// Force-limited velocity motors toward closed: they close at the actuator's speed until they
    /// meet resistance, then push with at most its torque. A stalled close keeps squeezing, so
    /// this is also how a grip is held during a lift.
    Close,
    /// Held, with at most the actuator torque, where they are at the step this is commanded: a
    /// close stopped without squeezing further.
    Stop,
}

/// What to do during one step. The default does nothing new: the palm stays, the fingers keep
/// their drive.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Where the palm frame's origin should be at the end of this step, lab frame (the hand
    /// translates; turning it needs a [`Trial::repose`]). `None` leaves it where it is.
    pub palm: Option<Vector>,
    /// The finger drive from this step on; `None` keeps the current one.
    pub fingers: Option<Fingers>,
}

impl Command {
    /// Palm to `p` (lab) by the end of the step.
    pub fn move_palm(p: Vector) -> Command {
        Command {
            palm: Some(p),
            fingers: None,
        }
    }

    /// Switch the finger drive.
    pub fn fingers(f: Fingers) -> Command {
        Command {
            palm: None,
            fingers: Some(f),
        }
    }
}

/// What a trial shows after every step (all in the lab frame).
pub struct StepView<'a> {
    /// The world after the step.
    pub world: &'a World,
    /// Steps simulated so far in the trial, this one included.
    pub step: usize,
    /// Simulated time, s.
    pub time: f32,
    /// Phase of the step.
    pub phase: Phase,
    /// Attempt number: 0, and one more after each re-pose.
    pub attempt: usize,
    /// Joint positions, in [`HandModel::joints`] order.
    pub joints: &'a [f32],
    /// Joint velocities.
    pub joint_velocities: &'a [f32],
    /// Contacts between the hand and the target object.
    pub contacts: &'a [HandContact],
}

/// What an observer tells the controller after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// End the current controller at this step (a close the estimator calls stable, an approach
    /// the palm pads call touched).
    Stop,
}

/// Something that watches every step (a tactile sensor, a recorder, an estimator) and may end
/// the controller that is running.
pub trait StepObserver {
    /// Called after every step.
    fn observe(&mut self, view: &StepView) -> Flow;
}

/// An observer that watches nothing.
pub struct NoObserver;

impl StepObserver for NoObserver {
    fn observe(&mut self, _view: &StepView) -> Flow {
        Flow::Continue
    }
}

/// An observer made of a closure (or a predicate: return [`Flow::Stop`] when it holds).
pub struct FromFn<F>(pub F);

/// An observer made of a closure: `from_fn(|v| if v.step == 40 { Flow::Stop } else { Flow::Continue })`.
pub fn from_fn<F: FnMut(&StepView) -> Flow>(f: F) -> FromFn<F> {
    FromFn(f)
}

impl<F: FnMut(&StepView) -> Flow> StepObserver for FromFn<F> {
    fn observe(&mut self, view: &StepView) -> Flow {
        (self.0)(view)
    }
}

/// Two observers: both see every step, in order; either can stop.
impl<A: StepObserver, B: StepObserver> StepObserver for (A, B) {
    fn observe(&mut self, view: &StepView) -> Flow {
        let a = self.0.observe(view);
        let b = self.1.observe(view);
        if a == Flow::Stop || b == Flow::Stop {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

impl<T: StepObserver + ?Sized> StepObserver for &mut T {
    fn observe(&mut self, view: &StepView) -> Flow {
        (**self).observe(view)
    }
}

/// A physics blow-up: NaN, runaway speed or deep penetration, with when it happened.
#[derive(Clone, Debug, PartialEq)]
pub struct Diverged(pub String);

impl std::fmt::Display for Diverged {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// One recorded control step.
#[derive(Clone, Debug, Serialize)]
pub struct StepRecord {
    /// Simulated time, s.
    pub time: f32,
    /// Phase.
    pub phase: Phase,
    /// Attempt number.
    pub attempt: usize,
    /// Joint positions (URDF coordinates), in [`HandModel::joints`] order.
    pub joints: Vec<f32>,
    /// Palm frame pose (the profile's palm: origin at `palm_center`, z along `approach`):
    /// translation and quaternion (x, y, z, w), lab frame.
    pub palm: [f32; 7],
    /// Target object pose.
    pub object: [f32; 7],
    /// Contacts between hand and target object.
    #[serde(skip)]
    pub contacts: Vec<HandContact>,
}

/// A pose as translation and quaternion (x, y, z, w).
pub fn pose7(p: &Pose) -> [f32; 7] {
    let (t, q) = (p.translation, p.rotation);
    [t.x, t.y, t.z, q.x, q.y, q.z, q.w]
}

/// Where each object stands: on the support, at its scene position and yaw.
pub fn object_poses(scene: &Scene) -> Vec<Pose> {
    scene
        .objects
        .iter()
        .map(|spec| {
            let base = Vector::new(spec.position[0], spec.position[1], scene.support.height);
            Pose::from_parts(base, Rotation::from_rotation_z(spec.yaw))
        })
        .collect()
}

/// Why the hand cannot start at a pose, in words (naming the hand body and the object), or
/// `None` when it can: it must clear the support's surface and be at least [`START_CLEARANCE`]
/// from every object. Basket walls are not checked.
pub fn start_blocked(
    setup: &TrialSetup,
    x_w_palm: Pose,
    locks: &[Option<f32>],
    objects: &[(&ObjectModel, Pose)],
) -> Option<String> {
    let hand = setup.hand;
    if let Some(c) = hand_clearance(hand, x_w_palm, locks, objects, START_CLEARANCE) {
        let what = if c.distance < 0.0 {
            format!("{:.1} mm inside", -c.distance * 1000.0)
        } else {
            format!("{:.2} mm from", c.distance * 1000.0)
        };
        return Some(format!(
            "hand body '{}' would start {what} object '{}'",
            hand.bodies[c.body].name, objects[c.object].0.name
        ));
    }
    let below = setup.scene.support.height - hand_lowest_z(hand, x_w_palm, locks);
    (below > 0.0).then(|| {
        format!(
            "the hand would start {:.1} mm below the support's surface",
            below * 1000.0
        )
    })
}

/// A trial in progress: its world, the drives, the time, the last step's readings. A clone steps
/// on by itself from the same state.
#[derive(Clone)]
pub struct Trial<'a> {
    setup: &'a TrialSetup<'a>,
    world: World,
    fingers: Fingers,
    phase: Phase,
    steps: usize,
    attempt: usize,
    q: Vec<f32>,
    qd: Vec<f32>,
    contacts: Vec<HandContact>,
    record: Vec<StepRecord>,
    physics: std::time::Duration,
}

impl<'a> Trial<'a> {
    /// A trial with the palm frame at `x_w_palm`, the pre-shape actuators at `preshape` (one
    /// value per actuator), the fingers open, the objects at their scene poses. Fails, saying
    /// why, when the hand would start in contact (see [`start_blocked`]).
    pub fn new(setup: &'a TrialSetup<'a>, x_w_palm: Pose, preshape: &[f32]) -> Result<Trial<'a>, String> {
        let poses = object_poses(setup.scene);
        let placed: Vec<(&ObjectModel, Pose)> = setup.objects.iter().zip(poses).collect();
        let world = Self::build(setup, x_w_palm, preshape, &placed)?;
        let mut trial = Trial {
            setup,
            world,
            fingers: Fingers::Open,
            phase: Phase::Approach,
            steps: 0,
            attempt: 0,
            q: Vec::new(),
            qd: Vec::new(),
            contacts: Vec::new(),
            record: Vec::new(),
            physics: std::time::Duration::ZERO,
        };
        trial.read();
        Ok(trial)
    }

    fn build(
        setup: &TrialSetup,
        x_w_palm: Pose,
        preshape: &[f32],
        placed: &[(&ObjectModel, Pose)],
    ) -> Result<World, String> {
        let (scene, hand) = (setup.scene, setup.hand);
        let locks = preshape_locks(hand, preshape, scene.physics.lock_preshape);
        if let Some(why) = start_blocked(setup, x_w_palm, &locks, placed) {
            return Err(why);
        }
        let mut world = World::build(hand, placed, &scene.support, &scene.physics, x_w_palm, &locks);
        for (a, &v) in hand.actuators.iter().zip(preshape) {
            if a.role == ActuatorRole::Preshape {
                for &(ji, ratio) in &a.joints {
                    world.drive_joint(ji, FingerDrive::Hold(v * ratio), a.torque);
                }
            }
        }
        Ok(world)
    }

    /// Move the hand to a new pre-grasp: the palm frame to `x_w_palm` (any orientation), the
    /// pre-shape to `preshape`, the fingers open at rest; the objects stay where they are, with
    /// their velocities. The hand must be clear of every object now (open it and back off
    /// first) and at the new pose. The world is rebuilt; time and step count go on, and the
    /// attempt number grows by one.
    pub fn repose(&mut self, x_w_palm: Pose, preshape: &[f32]) -> Result<(), String> {
        let mut touching = Vec::new();
        self.world.hand_contacts(&mut touching);
        if let Some(c) = touching.first() {
            return Err(format!(
                "cannot re-pose while hand body '{}' touches object '{}': open and back off first",
                self.setup.hand.bodies[c.body].name, self.setup.objects[c.object].name
            ));
        }
        let n = self.setup.objects.len();
        let states: Vec<(Pose, (Vector, Vector))> = (0..n)
            .map(|i| (self.world.object_pose(i), self.world.object_velocity(i)))
            .collect();
        let placed: Vec<(&ObjectModel, Pose)> = self.setup.objects.iter().zip(states.iter().map(|s| s.0)).collect();
        let started = std::time::Instant::now();
        let built = Self::build(self.setup, x_w_palm, preshape, &placed);
        self.physics += started.elapsed();
        let mut world = built?;
        for (i, (_, (lin, ang))) in states.iter().enumerate() {
            world.set_object_velocity(i, *lin, *ang);
        }
        self.world = world;
        self.fingers = Fingers::Open;
        self.attempt += 1;
        self.read();
        Ok(())
    }

    /// Turn the hand about its palm origin to `r` from its start orientation (lab frame) by the
    /// end of the next step: a wrist turn (see [`World::set_hand_tilt`]).
    pub fn turn_hand(&mut self, r: Rotation) {
        self.world.set_hand_tilt(r);
    }

    /// The hand's turn from its start orientation, as of the last step.
    pub fn hand_turn(&self) -> Rotation {
        self.world.hand_tilt()
    }

    /// Label the steps that follow.
    pub fn set_phase(&mut self, phase: Phase) {
        self.phase = phase;
    }

    /// Apply `command` and advance one step. A blow-up is an error naming what, when and in
    /// which phase; the trial should not be stepped after it.
    pub fn step(&mut self, command: Command) -> Result<StepView<'_>, Diverged> {
        if let Some(f) = command.fingers {
            self.set_fingers(f);
        }
        if let Some(p) = command.palm {
            let d = p - self.world.start_pose().translation;
            self.world.set_hand_displacement(d);
        }
        let budget = self.setup.scene.physics.max_steps;
        if self.steps >= budget {
            return Err(Diverged(format!(
                "the step budget of {budget} steps (physics.max_steps) ran out during {}",
                self.phase.name()
            )));
        }
        let started = std::time::Instant::now();
        self.world.step();
        self.physics += started.elapsed();
        self.steps += 1;
        let c = &self.setup.scene.controller;
        if let Some(why) = self.world.divergence(c.divergence_speed, c.divergence_depth) {
            return Err(Diverged(format!(
                "{why} during {} at t = {:.3} s",
                self.phase.name(),
                self.time()
            )));
        }
        self.read();
        if self.setup.record {
            let target = self.setup.scene.target;
            self.record.push(StepRecord {
                time: self.time(),
                phase: self.phase,
                attempt: self.attempt,
                joints: self.q.clone(),
                palm: pose7(&self.palm_frame()),
                object: pose7(&self.world.object_pose(target)),
                contacts: self.contacts.clone(),
            });
        }
        Ok(self.view())
    }

    /// Read joints and target contacts from the world.
    fn read(&mut self) {
        self.world.joint_state(&mut self.q, &mut self.qd);
        self.world.hand_contacts(&mut self.contacts);
        let target = self.setup.scene.target;
        self.contacts.retain(|k| k.object == target);
    }

    fn set_fingers(&mut self, f: Fingers) {
        let hand = self.setup.hand;
        for a in hand.actuators.iter().filter(|a| a.role == ActuatorRole::Close) {
            for &(ji, ratio) in &a.joints {
                let drive = match f {
                    Fingers::Open => FingerDrive::Hold(hand.joints[ji].rest),
                    Fingers::Close => FingerDrive::Close {
                        speed: a.speed * ratio,
                        limit: a.torque * ratio.abs(),
                    },
                    Fingers::Stop => FingerDrive::Hold(self.q.get(ji).copied().unwrap_or(hand.joints[ji].rest)),
                };
                self.world.drive_joint(ji, drive, a.torque);
            }
        }
        self.fingers = f;
    }

    /// The last step as a view.
    pub fn view(&self) -> StepView<'_> {
        StepView {
            world: &self.world,
            step: self.steps,
            time: self.time(),
            phase: self.phase,
            attempt: self.attempt,
            joints: &self.q,
            joint_velocities: &self.qd,
            contacts: &self.contacts,
        }
    }

    /// The setup the trial runs.
    pub fn setup(&self) -> &'a TrialSetup<'a> {
        self.setup
    }

    /// The world, read-only.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Steps simulated.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Wall time spent in the physics engine so far: world steps and re-pose rebuilds.
    pub fn physics_time(&self) -> std::time::Duration {
        self.physics
    }

    /// Simulated time, s.
    pub fn time(&self) -> f32 {
        self.steps as f32 * self.setup.scene.physics.dt
    }

    /// Attempt number (re-poses so far).
    pub fn attempt(&self) -> usize {
        self.attempt
    }

    /// The current finger drive.
    pub fn fingers(&self) -> Fingers {
        self.fingers
    }

    /// The current phase label.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Contacts between the hand and the target object after the last step.
    pub fn contacts(&self) -> &[HandContact] {
        &self.contacts
    }

    /// Joint positions after the last step.
    pub fn joints(&self) -> &[f32] {
        &self.q
    }

    /// Joint velocities after the last step.
    pub fn joint_velocities(&self) -> &[f32] {
        &self.qd
    }

    /// The palm frame (the profile's palm: origin at `palm_center`, z along `approach`), lab.
    pub fn palm_frame(&self) -> Pose {
        self.world.body_pose(self.setup.hand.palm_body) * self.setup.hand.x_b_palm
    }

    /// The target object's centre of mass, lab frame.
    pub fn target_com(&self) -> Vector {
        let t = self.setup.scene.target;
        self.world
            .object_pose(t)
            .transform_point(self.setup.objects[t].center_of_mass())
    }

    /// The world in the lab frame: every hand link, object and the support with their shapes.
    pub fn snapshot(&self) -> Snapshot {
        self.world.snapshot()
    }

    /// Every step recorded so far (when the setup records), taken out of the trial.
    pub fn take_record(&mut self) -> Vec<StepRecord> {
        std::mem::take(&mut self.record)
    }
}
