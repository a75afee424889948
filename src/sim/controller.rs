//! Small controllers over a [`Trial`]: guarded approach, close until stall or a predicate, lift,
//! hold, open, back off. Each steps the trial until its goal is met, shows every step to an
//! observer (which may end it with [`Flow::Stop`]) and says how it ended. A grasp trial, an
//! adjustment or an episode is a sequence of them.

use rapier3d::math::{Pose, Rotation, Vector};

use super::trial::{Command, Diverged, Fingers, Flow, Phase, StepObserver, Trial};
use crate::model::HandModel;
use crate::model::hand::ActuatorRole;
use crate::model::scene::ControllerSpec;

/// Acceleration at the start of a guarded approach, m/s^2.
pub const APPROACH_ACCEL: f32 = 3.0;

/// How a controller ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// It reached its goal (the distance, the height, the time, the open position).
    Done,
    /// A guarded move touched something.
    Touched,
    /// Every closing joint stalled.
    Stalled,
    /// A close ran out of time before the fingers stalled.
    TimeUp,
    /// The observer said stop.
    Stopped,
}

/// The joints the closing actuators drive.
fn closing_joints(hand: &HandModel) -> Vec<usize> {
    hand.actuators
        .iter()
        .filter(|a| a.role == ActuatorRole::Close)
        .flat_map(|a| a.joints.iter().map(|(j, _)| *j))
        .collect()
}

/// Step once with `command` and let the observer look.
fn step(trial: &mut Trial, command: Command, observer: &mut dyn StepObserver) -> Result<Flow, Diverged> {
    let view = trial.step(command)?;
    Ok(observer.observe(&view))
}

/// What a guarded move stops on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Guard {
    /// Any contact of the hand (object or support).
    Anything,
    /// Contact with the support only: objects may be pushed; the observer decides when the
    /// hand has arrived (for example when the palm pads report contact).
    Support,
}

/// Guarded approach: move the palm along `direction` (lab, unit) by up to `distance` at up to
/// `speed`, starting smoothly (at [`APPROACH_ACCEL`]: the support carries the objects, which
/// must not be jolted) and stopping at the first step the hand touches what `guard` names.
pub fn approach(
    trial: &mut Trial,
    direction: Vector,
    distance: f32,
    speed: f32,
    guard: Guard,
    observer: &mut dyn StepObserver,
) -> Result<Ended, Diverged> {
    trial.set_phase(Phase::Approach);
    let dt = trial.setup().scene.physics.dt;
    let start = trial.palm_frame().translation;
    let steps = ((distance / speed + speed / APPROACH_ACCEL) / dt).ceil() as usize;
    let (mut d, mut v) = (0.0f32, 0.0f32);
    for _ in 0..steps {
        if d >= distance {
            break;
        }
        v = (v + APPROACH_ACCEL * dt).min(speed);
        d = (d + v * dt).min(distance);
        let flow = step(trial, Command::move_palm(start + direction * d), observer)?;
        let touched = match guard {
            Guard::Anything => trial.world().hand_touches_anything(),
            Guard::Support => trial.world().hand_touches_support(),
        };
        if touched {
            return Ok(Ended::Touched);
        }
        if flow == Flow::Stop {
            return Ok(Ended::Stopped);
        }
    }
    Ok(Ended::Done)
}

/// When a close ends by itself.
#[derive(Clone, Copy, Debug)]
pub struct CloseSpec {
    /// Longest close, s.
    pub time: f32,
    /// Closing ends when every closing joint has been slower than `stall_speed` this long, s
    /// (0: never; the close runs its full time).
    pub stall_time: f32,
    /// Stall speed, rad/s or m/s.
    pub stall_speed: f32,
}

impl CloseSpec {
    /// The scene controller's close.
    pub fn of(c: &ControllerSpec) -> CloseSpec {
        CloseSpec {
            time: c.close_time,
            stall_time: c.stall_time,
            stall_speed: c.stall_speed,
        }
    }
}

/// How a close ended, and after how many steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CloseEnd {
    /// [`Ended::Stalled`], [`Ended::TimeUp`] or [`Ended::Stopped`].
    pub ended: Ended,
    /// Steps of closing.
    pub steps: usize,
}

/// Close the fingers (force-limited velocity motors) until every closing joint has stalled for
/// `stall_time` (not before 0.1 s of closing), the observer says stop, or the time is up. The
/// fingers keep their closing drive afterwards (they squeeze): command [`Fingers::Stop`] to
/// hold them where they are instead.
pub fn close(trial: &mut Trial, spec: CloseSpec, observer: &mut dyn StepObserver) -> Result<CloseEnd, Diverged> {
    trial.set_phase(Phase::Close);
    let hand = trial.setup().hand;
    let dt = trial.setup().scene.physics.dt;
    let watched = closing_joints(hand);
    let close_steps = (spec.time / dt).round() as usize;
    let stall_steps = (spec.stall_time / dt).round() as usize;
    let min_steps = ((0.1 / dt).round() as usize).max(stall_steps);
    let mut still = 0;
    let mut command = Command::fingers(Fingers::Close);
    for k in 0..close_steps {
        let flow = step(trial, command, observer)?;
        command = Command::default();
        if flow == Flow::Stop {
            return Ok(CloseEnd {
                ended: Ended::Stopped,
                steps: k + 1,
            });
        }
        if spec.stall_time > 0.0 {
            let qd = trial.joint_velocities();
            let stalled = watched
                .iter()
                .all(|&j| qd.get(j).is_some_and(|v| v.abs() < spec.stall_speed));
            still = if stalled { still + 1 } else { 0 };
            if k + 1 >= min_steps && still >= stall_steps {
                return Ok(CloseEnd {
                    ended: Ended::Stalled,
                    steps: k + 1,
                });
            }
        }
    }
    Ok(CloseEnd {
        ended: Ended::TimeUp,
        steps: close_steps,
    })
}

/// The first grasp of a trial as the scene's controller makes it: guarded approach along the
/// palm axis by `approach_distance`, stopping at any contact, then the close. Returns the palm
/// frame where the approach ended (lab) and how the close ended.
pub fn approach_and_close(trial: &mut Trial, observer: &mut dyn StepObserver) -> Result<(Pose, CloseEnd), Diverged> {
    let c = &trial.setup().scene.controller;
    let axis = trial.palm_frame().rotation * Vector::Z;
    approach(
        trial,
        axis,
        c.approach_distance,
        c.approach_speed,
        Guard::Anything,
        observer,
    )?;
    let palm = trial.palm_frame();
    let close = close(trial, CloseSpec::of(c), observer)?;
    Ok((palm, close))
}

/// The smoothstep of step `k` (0-based) of `steps`: 0 before the first, 1 after the last, zero
/// slope at both ends.
fn smoothstep(k: usize, steps: usize) -> f32 {
    let u = (k + 1) as f32 / steps as f32;
    u * u * (3.0 - 2.0 * u)
}

/// Step through `time` labelled `phase`, each step with the command `at` gives for the trial and
/// the smoothstep of the step (0 to 1, zero slope at both ends); ends early when the observer
/// says stop.
fn smooth_profile(
    trial: &mut Trial,
    time: f32,
    phase: Phase,
    observer: &mut dyn StepObserver,
    mut at: impl FnMut(&mut Trial, f32) -> Command,
) -> Result<Ended, Diverged> {
    trial.set_phase(phase);
    let dt = trial.setup().scene.physics.dt;
    let steps = (time / dt).round().max(1.0) as usize;
    for k in 0..steps {
        let command = at(trial, smoothstep(k, steps));
        if step(trial, command, observer)? == Flow::Stop {
            return Ok(Ended::Stopped);
        }
    }
    Ok(Ended::Done)
}

/// Move the palm in a straight line to `target` (lab) in `time` on a smoothstep profile (zero
/// speed at both ends, peak 1.5 times the mean), labelled `phase`. The fingers keep their drive.
pub fn move_palm(
    trial: &mut Trial,
    target: Vector,
    time: f32,
    phase: Phase,
    observer: &mut dyn StepObserver,
) -> Result<Ended, Diverged> {
    let start = trial.palm_frame().translation;
    smooth_profile(trial, time, phase, observer, |_, s| {
        Command::move_palm(start + (target - start) * s)
    })
}

/// Lift the palm `height` straight up (lab z) in `time`, smoothly.
pub fn lift(trial: &mut Trial, height: f32, time: f32, observer: &mut dyn StepObserver) -> Result<Ended, Diverged> {
    let target = trial.palm_frame().translation + Vector::Z * height;
    move_palm(trial, target, time, Phase::Lift, observer)
}

/// Shake the wrist: along lab x, then y, then z, out by `amplitude`, through to the other
/// side and back, each stroke a smoothstep of `stroke_time` per `amplitude` (peak acceleration
/// 6 amplitude / stroke_time^2), labelled [`Phase::Shake`]. The palm ends where it started.
pub fn shake(
    trial: &mut Trial,
    amplitude: f32,
    stroke_time: f32,
    observer: &mut dyn StepObserver,
) -> Result<Ended, Diverged> {
    let home = trial.palm_frame().translation;
    for axis in [Vector::X, Vector::Y, Vector::Z] {
        for (offset, time) in [(1.0, 1.0), (-1.0, 2.0), (0.0, 1.0)] {
            let target = home + axis * (amplitude * offset);
            if move_palm(trial, target, stroke_time * time, Phase::Shake, observer)? == Ended::Stopped {
                return Ok(Ended::Stopped);
            }
        }
    }
    Ok(Ended::Done)
}

/// Turn the wrist about the palm origin to `angle` (rad) about the lab axis `axis` (unit), from
/// the hand's current turn, in `time` on a smoothstep profile (peak angular acceleration
/// 6 angle / time^2), labelled `phase`. The palm stays where it is; the fingers keep their drive.
pub fn turn_wrist(
    trial: &mut Trial,
    axis: Vector,
    angle: f32,
    time: f32,
    phase: Phase,
    observer: &mut dyn StepObserver,
) -> Result<Ended, Diverged> {
    let start = trial.hand_turn();
    smooth_profile(trial, time, phase, observer, |trial, s| {
        trial.turn_hand(Rotation::from_axis_angle(axis, angle * s) * start);
        Command::default()
    })
}

/// The transport test after a lift: what carrying an object to somewhere else does to a grasp.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransportSpec {
    /// Stroke along each lab axis, out and back, m.
    pub amplitude: f32,
    /// Time of one stroke, s: the peak acceleration is 6 amplitude / time^2.
    pub stroke_time: f32,
    /// Wrist turn each way about the lab x axis (horizontal), degrees.
    pub turn_deg: f32,
    /// Time of a turn of `turn_deg`, s (peak angular acceleration 6 turn / time^2).
    pub turn_time: f32,
    /// Hold at the end, s.
    pub hold_time: f32,
}

impl Default for TransportSpec {
    /// Strokes of 4 cm in 0.15 s (peak 10.7 m/s^2, 1.09 g, along each axis, gravity's own
    /// included along z), turns of 60 degrees in 1 s, a 1 s hold. The turn's rotational inertial
    /// forces, left out (see [`World::set_hand_tilt`](super::world::World::set_hand_tilt)), peak
    /// at 6.3 rad/s^2 times the object's distance from the palm: about 0.4 m/s^2, 4 % of g, at
    /// 6 cm.
    fn default() -> Self {
        TransportSpec {
            amplitude: 0.04,
            stroke_time: 0.15,
            turn_deg: 60.0,
            turn_time: 1.0,
            hold_time: 1.0,
        }
    }
}

impl TransportSpec {
    /// Peak linear acceleration of a stroke, m/s^2.
    pub fn peak_acceleration(&self) -> f32 {
        6.0 * self.amplitude / (self.stroke_time * self.stroke_time)
    }
}

/// Carry the object: along lab x, y and z out by the amplitude and back (two strokes each),
/// then turn the wrist about lab x by +turn, through to -turn and back to where it was, then
/// hold; labelled [`Phase::Transport`] (the hold [`Phase::Hold`]). The palm ends where it
/// started.
pub fn transport(trial: &mut Trial, spec: &TransportSpec, observer: &mut dyn StepObserver) -> Result<Ended, Diverged> {
    let home = trial.palm_frame().translation;
    for axis in [Vector::X, Vector::Y, Vector::Z] {
        for offset in [1.0, 0.0] {
            let target = home + axis * (spec.amplitude * offset);
            if move_palm(trial, target, spec.stroke_time, Phase::Transport, observer)? == Ended::Stopped {
                return Ok(Ended::Stopped);
            }
        }
    }
    let turn = spec.turn_deg.to_radians();
    for (angle, time) in [(turn, 1.0), (-2.0 * turn, 2.0), (turn, 1.0)] {
        if turn_wrist(
            trial,
            Vector::X,
            angle,
            spec.turn_time * time,
            Phase::Transport,
            observer,
        )? == Ended::Stopped
        {
            return Ok(Ended::Stopped);
        }
    }
    // Back exactly where it started (the smoothstep sums leave float dust).
    trial.turn_hand(Rotation::IDENTITY);
    hold(trial, spec.hold_time, observer)
}

/// Keep everything as it is for `time`.
pub fn hold(trial: &mut Trial, time: f32, observer: &mut dyn StepObserver) -> Result<Ended, Diverged> {
    trial.set_phase(Phase::Hold);
    let dt = trial.setup().scene.physics.dt;
    for _ in 0..(time / dt).round() as usize {
        if step(trial, Command::default(), observer)? == Flow::Stop {
            return Ok(Ended::Stopped);
        }
    }
    Ok(Ended::Done)
}

/// Open the fingers: drive the closing joints back to rest, for at most `time`; done early once
/// every closing joint is within 0.02 (rad or m) of rest and slower than `stall_speed`.
pub fn open(
    trial: &mut Trial,
    time: f32,
    stall_speed: f32,
    observer: &mut dyn StepObserver,
) -> Result<Ended, Diverged> {
    trial.set_phase(Phase::Open);
    let hand = trial.setup().hand;
    let dt = trial.setup().scene.physics.dt;
    let watched: Vec<(usize, f32)> = closing_joints(hand)
        .into_iter()
        .map(|j| (j, hand.joints[j].rest))
        .collect();
    let mut command = Command::fingers(Fingers::Open);
    for _ in 0..(time / dt).round().max(1.0) as usize {
        let flow = step(trial, command, observer)?;
        command = Command::default();
        let (q, qd) = (trial.joints(), trial.joint_velocities());
        let at_rest = watched
            .iter()
            .all(|&(j, rest)| (q[j] - rest).abs() < 0.02 && qd[j].abs() < stall_speed);
        if at_rest {
            return Ok(Ended::Done);
        }
        if flow == Flow::Stop {
            return Ok(Ended::Stopped);
        }
    }
    Ok(Ended::TimeUp)
}

/// Move the palm `distance` back along its approach axis (away from the object) at a mean
/// `speed`, smoothly.
pub fn back_off(
    trial: &mut Trial,
    distance: f32,
    speed: f32,
    observer: &mut dyn StepObserver,
) -> Result<Ended, Diverged> {
    let x = trial.palm_frame();
    let target = x.translation - x.rotation * Vector::Z * distance;
    move_palm(trial, target, distance / speed, Phase::BackOff, observer)
}
