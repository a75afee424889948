//! The grasping environment: a hand above an object on the table, steered by a palm twist and a
//! finger drive, rewarded for a lift that holds. The Gymnasium environments of the Python module
//! are this, stepped from Python one at a time or many in parallel ([`super::vector`]).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Rotation, Vector};

use super::session::{Models, Session};
use crate::model::scene::{GraspFamily, Scene};
use crate::sim::trial::{Command, Fingers, Phase, pose7};
use crate::sim::world::World;
use crate::tactile::layout::SkinLayout;

/// Length of an action: the palm's twist in its own frame (vx, vy, vz, wx, wy, wz), then the
/// finger drive.
pub const ACTION_LEN: usize = 7;

/// How rewards are paid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reward {
    /// 1 at the step a lift has held for the hold time, else 0.
    Sparse,
    /// The sparse reward plus small terms per step for reaching, touching and raising the
    /// object (at most 0.04 a step).
    Shaped,
}

impl Reward {
    /// From its name: `sparse` or `shaped`.
    pub fn parse(name: &str) -> Result<Reward, String> {
        match name {
            "sparse" => Ok(Reward::Sparse),
            "shaped" => Ok(Reward::Shaped),
            _ => Err(format!("reward_type must be 'sparse' or 'shaped', not '{name}'")),
        }
    }
}

/// What the environment is made of and how it is steered.
#[derive(Clone, Debug)]
pub struct EnvConfig {
    /// The scene: hand, object, table and physics. Its seed is replaced at every reset.
    pub scene: Scene,
    /// Physics steps per environment step.
    pub frame_skip: usize,
    /// Palm speed at an action of 1, m/s.
    pub max_speed: f32,
    /// Palm turn rate at an action of 1, rad/s.
    pub max_turn_rate: f32,
    /// The reward.
    pub reward: Reward,
    /// The object is placed up to this far (m, uniform on a disc) from where the planner
    /// believes it is at every reset: the planned pre-grasp misses it by as much.
    pub object_offset: f32,
    /// Environment steps after which an episode is truncated (`None`: never, a wrapper does it).
    pub max_episode_steps: Option<usize>,
}

impl EnvConfig {
    /// The default environment for `hand` and `object`: top grasps, 8 physics steps (1/30 s) an
    /// environment step.
    pub fn new(hand: &str, object: &str) -> EnvConfig {
        let mut scene = Scene::on_table(hand, object, 0);
        scene.grasp.family = GraspFamily::Top;
        EnvConfig {
            scene,
            frame_skip: 8,
            max_speed: 0.15,
            max_turn_rate: 1.0,
            reward: Reward::Sparse,
            object_offset: 0.0,
            max_episode_steps: None,
        }
    }

    /// Check values that make no environment, naming the argument.
    pub fn check(&self) -> Result<(), String> {
        if self.frame_skip == 0 {
            return Err("frame_skip must be at least 1".into());
        }
        for (name, v) in [
            ("max_speed", self.max_speed),
            ("max_turn_rate", self.max_turn_rate),
            ("object_offset", self.object_offset),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a finite number >= 0, not {v}"));
            }
        }
        if self.max_episode_steps == Some(0) {
            return Err("max_episode_steps must be at least 1".into());
        }
        Ok(())
    }
}

/// The sizes of an observation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Shapes {
    /// Joints of the hand.
    pub joints: usize,
    /// Pads.
    pub pads: usize,
    /// Most rows of any pad (smaller pads are padded with zeros).
    pub rows: usize,
    /// Most columns of any pad.
    pub cols: usize,
}

impl Shapes {
    /// The sizes of a hand's observations.
    pub fn of(models: &Models) -> Shapes {
        let pads = &models.layout.pads;
        Shapes {
            joints: models.hand.joints.len(),
            pads: pads.len(),
            rows: pads.iter().map(|p| p.rows).max().unwrap_or(0),
            cols: pads.iter().map(|p| p.cols).max().unwrap_or(0),
        }
    }

    /// Values in one tactile image stack (pads x rows x cols).
    pub fn taxels(&self) -> usize {
        self.pads * self.rows * self.cols
    }
}

/// One observation, flat, in the environment's buffers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation {
    /// Joint positions, in the hand's joint order.
    pub joints: Vec<f32>,
    /// Joint velocities.
    pub joint_velocities: Vec<f32>,
    /// Taxel readings, kPa, pads x rows x cols row-major; cells a pad does not have are 0.
    pub taxels: Vec<f32>,
    /// The palm frame, lab: x, y, z, qx, qy, qz, qw.
    pub palm_pose: [f32; 7],
}

/// What one step tells besides the observation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// Reward of the step.
    pub reward: f32,
    /// The episode ended: the lift held, the object left the workspace, or the physics blew up.
    pub terminated: bool,
    /// The episode ran out of steps.
    pub truncated: bool,
    /// The lift held for the hold time.
    pub success: bool,
    /// The target object's pose, lab.
    pub object_pose: [f32; 7],
    /// How far the object's centre of mass rose since the reset, m.
    pub object_rise: f32,
    /// Hand links touching the object.
    pub touching_links: usize,
    /// Total normal force of the hand on the object, N.
    pub grip_force: f32,
    /// Why the physics was stopped, when it blew up (empty otherwise).
    pub diverged: String,
}

/// How far the object may move across the table before the episode ends, m.
const WORKSPACE_RADIUS: f32 = 0.25;

/// The grasping environment.
pub struct GraspEnv {
    config: EnvConfig,
    shapes: Shapes,
    bounds: [Observation; 2],
    joint_names: Vec<String>,
    pad_names: Vec<String>,
    /// The planner's belief of the object's position: the scene's.
    planned_position: [f32; 2],
    session: Option<Session>,
    /// Kept when a start failed, for the next reset.
    parked: Option<Models>,
    /// The palm's commanded position and turn from its start orientation.
    palm_target: Vector,
    turn: Rotation,
    com0: Vector,
    held_since: Option<f32>,
    steps: usize,
    /// Episodes started.
    episodes: u64,
    done: bool,
    last: StepInfo,
}

impl GraspEnv {
    /// Build the environment and reset it with seed 0.
    pub fn new(config: EnvConfig) -> Result<GraspEnv, String> {
        config.check()?;
        let models = Models::of(config.scene.clone()).map_err(|e| e.to_string())?;
        let shapes = Shapes::of(&models);
        let bounds = observation_bounds(&models, &shapes);
        let target = &config.scene.objects[config.scene.target];
        let mut env = GraspEnv {
            bounds,
            shapes,
            joint_names: models.hand.joints.iter().map(|j| j.name.clone()).collect(),
            pad_names: models.layout.pads.iter().map(|p| p.name.clone()).collect(),
            planned_position: target.position,
            session: None,
            parked: Some(models),
            palm_target: Vector::ZERO,
            turn: Rotation::IDENTITY,
            com0: Vector::ZERO,
            held_since: None,
            steps: 0,
            episodes: 0,
            done: false,
            last: StepInfo::default(),
            config,
        };
        env.reset(0)?;
        Ok(env)
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Observation sizes.
    pub fn shapes(&self) -> &Shapes {
        &self.shapes
    }

    /// The lowest and highest value of every observation (what a Gymnasium `Box` bounds);
    /// observations are clamped to them.
    pub fn bounds(&self) -> &[Observation; 2] {
        &self.bounds
    }

    /// Joint names, in observation order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Pad names, in observation order.
    pub fn pad_names(&self) -> &[String] {
        &self.pad_names
    }

    /// Control period, s.
    pub fn control_dt(&self) -> f32 {
        self.config.scene.physics.dt * self.config.frame_skip as f32
    }

    /// The running session (between a successful reset and the next).
    pub fn session(&self) -> Option<&Session> {
        self.session.as_ref()
    }

    /// Episodes started so far (successful resets): which episode is running.
    pub fn episode(&self) -> u64 {
        self.episodes
    }

    /// The episode has ended (a step after it is an error until the next reset).
    pub fn done(&self) -> bool {
        self.done
    }

    /// The last step's info (after a reset: the reset state, reward 0).
    pub fn last_info(&self) -> &StepInfo {
        &self.last
    }

    /// Start an episode: a top pre-grasp planned for where the object is believed to be, the
    /// object then placed up to `object_offset` from there, the hand the approach distance back,
    /// fingers open. Everything random comes from `seed`. A failed start leaves the environment
    /// done; a later reset may succeed.
    pub fn reset(&mut self, seed: u64) -> Result<(), String> {
        let mut models = match (self.session.take(), self.parked.take()) {
            (Some(s), _) => s.into_models(),
            (None, Some(m)) => m,
            (None, None) => unreachable!("the models are either running or parked"),
        };
        self.done = true;
        let target = models.scene.target;
        models.scene.seed = seed;
        models.scene.objects[target].position = self.planned_position;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut models, planned) = Session::plan(models, &mut rng);
        let start = match planned {
            Ok(s) => s,
            Err(why) => {
                self.parked = Some(models);
                return Err(format!("reset(seed={seed}): {why}"));
            }
        };
        let mut why = String::new();
        for _ in 0..OFFSET_TRIES {
            let offset = self.config.object_offset * rng.random::<f32>().sqrt();
            let angle = rng.random_range(0.0..std::f32::consts::TAU);
            let [x, y] = self.planned_position;
            models.scene.objects[target].position = [x + offset * angle.cos(), y + offset * angle.sin()];
            match Session::build(models, start.x_w_palm, &start.pregrasp.preshape, seed) {
                Ok(session) => {
                    self.start_episode(session);
                    return Ok(());
                }
                Err(failed) => {
                    models = failed.models;
                    why = failed.reason;
                }
            }
            if self.config.object_offset == 0.0 {
                break;
            }
        }
        self.parked = Some(models);
        Err(format!("reset(seed={seed}): {why}"))
    }

    fn start_episode(&mut self, session: Session) {
        let trial = &session.live().trial;
        self.palm_target = trial.palm_frame().translation;
        self.turn = Rotation::IDENTITY;
        self.com0 = trial.target_com();
        self.held_since = None;
        self.steps = 0;
        self.episodes += 1;
        self.done = false;
        self.session = Some(session);
        self.last = StepInfo::default();
        self.judge(None);
        self.last.reward = 0.0;
    }

    /// Apply `action` (see [`ACTION_LEN`]; each value clipped to [-1, 1]) for one environment
    /// step: the palm moves at `max_speed` times its first three values and turns at
    /// `max_turn_rate` times the next three, in its own frame; the finger drive closes above 1/3,
    /// opens below -1/3 and holds the fingers where they are between.
    pub fn step(&mut self, action: &[f32]) -> Result<&StepInfo, String> {
        if action.len() != ACTION_LEN {
            return Err(format!(
                "action must have {ACTION_LEN} values (palm twist vx, vy, vz, wx, wy, wz and the finger drive), not {}",
                action.len()
            ));
        }
        if let Some(i) = action.iter().position(|v| !v.is_finite()) {
            return Err(format!("action[{i}] is {}, not a finite number", action[i]));
        }
        if self.done {
            return Err("the episode has ended: call reset() first".into());
        }
        let a: Vec<f32> = action.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
        let fingers = if a[6] > 1.0 / 3.0 {
            Fingers::Close
        } else if a[6] < -1.0 / 3.0 {
            Fingers::Open
        } else {
            Fingers::Stop
        };
        let cfg = &self.config;
        let dt = cfg.scene.physics.dt;
        let support = cfg.scene.support.height;
        let [px, py] = self.planned_position;
        let (lo, hi) = (
            Vector::new(px - WORKSPACE_RADIUS, py - WORKSPACE_RADIUS, support),
            Vector::new(
                px + WORKSPACE_RADIUS,
                py + WORKSPACE_RADIUS,
                support + 2.0 * WORKSPACE_RADIUS,
            ),
        );
        let (target, turn) = (&mut self.palm_target, &mut self.turn);
        let session = self.session.as_mut().expect("a running episode has a session");
        let stepped = session.with_live(|_, live| {
            let trial = &mut live.trial;
            let palm = trial.palm_frame().rotation;
            let v = palm * Vector::new(a[0], a[1], a[2]) * cfg.max_speed;
            let w = palm * Vector::new(a[3], a[4], a[5]) * cfg.max_turn_rate;
            let d_turn = Rotation::from_scaled_axis(w * dt);
            let mut command = Command {
                palm: None,
                fingers: (trial.fingers() != fingers).then_some(fingers),
            };
            trial.set_phase(match fingers {
                Fingers::Close => Phase::Close,
                Fingers::Open => Phase::Open,
                Fingers::Stop => Phase::Hold,
            });
            for _ in 0..cfg.frame_skip {
                *target = (*target + v * dt).clamp(lo, hi);
                *turn = (d_turn * *turn).normalize();
                trial.turn_hand(*turn);
                command.palm = Some(*target);
                trial.step(command).map_err(|d| d.0)?;
                command.fingers = None;
            }
            live.sensor.read(&trial.view());
            Ok::<(), String>(())
        });
        self.steps += 1;
        self.judge(stepped.err());
        Ok(&self.last)
    }

    /// Judge the state after a step (or the blow-up that ended it) into `self.last`.
    fn judge(&mut self, diverged: Option<String>) {
        let cfg = &self.config;
        let c = &cfg.scene.controller;
        let session = self.session.as_ref().expect("judged with a session");
        let trial = &session.live().trial;
        let mut info = StepInfo {
            object_pose: pose7(&trial.world().object_pose(cfg.scene.target)),
            ..StepInfo::default()
        };
        sanitize(&mut info.object_pose);
        if let Some(why) = diverged {
            info.diverged = why;
            info.terminated = true;
            self.done = true;
            self.last = info;
            return;
        }
        let com = trial.target_com();
        let rise = com.z - self.com0.z;
        let contacts = trial.contacts();
        let touching = !contacts.is_empty();
        info.object_rise = rise;
        info.touching_links = World::touching_bodies(contacts).len();
        info.grip_force = contacts.iter().map(|k| k.force).sum();
        let held = touching && rise >= c.held_fraction * c.lift_height;
        let now = trial.time();
        self.held_since = if held {
            Some(self.held_since.unwrap_or(now))
        } else {
            None
        };
        info.success = self.held_since.is_some_and(|t0| now - t0 >= c.hold_time - 1e-6);
        let [x0, y0] = cfg.scene.objects[cfg.scene.target].position;
        let moved = ((com.x - x0).powi(2) + (com.y - y0).powi(2)).sqrt();
        let left = moved > WORKSPACE_RADIUS || com.z < cfg.scene.support.height - 0.05;
        info.reward = f32::from(info.success);
        if cfg.reward == Reward::Shaped {
            let reach = 1.0 - (10.0 * (trial.palm_frame().translation - com).length()).tanh();
            let grasp = (info.touching_links.min(3) as f32) / 3.0;
            let lift = if touching {
                (rise / (c.held_fraction * c.lift_height)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            info.reward += 0.01 * (reach + grasp + 2.0 * lift);
        }
        info.terminated = info.success || left;
        info.truncated = !info.terminated && cfg.max_episode_steps.is_some_and(|m| self.steps >= m);
        self.done = info.terminated || info.truncated;
        self.last = info;
    }

    /// The current observation into `out`, within [`GraspEnv::bounds`] (non-finite values,
    /// after a blow-up, read 0).
    pub fn observe(&self, out: &mut Observation) {
        let Some(session) = self.session.as_ref() else {
            out.joints = vec![0.0; self.shapes.joints];
            out.joint_velocities = vec![0.0; self.shapes.joints];
            out.taxels = vec![0.0; self.shapes.taxels()];
            out.palm_pose = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
            let [lo, hi] = &self.bounds;
            clamp(&mut out.joints, &lo.joints, &hi.joints);
            return;
        };
        let live = session.live();
        out.joints.clear();
        out.joints.extend_from_slice(live.trial.joints());
        out.joint_velocities.clear();
        out.joint_velocities.extend_from_slice(live.trial.joint_velocities());
        write_taxels(
            &session.models().layout,
            &live.sensor.last.values,
            &self.shapes,
            &mut out.taxels,
        );
        out.palm_pose = pose7(&live.trial.palm_frame());
        let [lo, hi] = &self.bounds;
        clamp(&mut out.joints, &lo.joints, &hi.joints);
        clamp(&mut out.joint_velocities, &lo.joint_velocities, &hi.joint_velocities);
        clamp(&mut out.taxels, &lo.taxels, &hi.taxels);
        clamp(&mut out.palm_pose, &lo.palm_pose, &hi.palm_pose);
    }
}

/// A limited joint may read a little past its limits (rad or m); one without limits is bounded
/// at +-2 pi.
const JOINT_MARGIN: f32 = 0.1;
/// Joint speeds are bounded at this, rad/s or m/s.
const JOINT_SPEED_BOUND: f32 = 50.0;
/// Palm positions are bounded at this, m.
const POSITION_BOUND: f32 = 5.0;

/// The bounds of every observation value.
fn observation_bounds(models: &Models, shapes: &Shapes) -> [Observation; 2] {
    let joints = &models.hand.joints;
    let limit = |j: &crate::model::hand::JointModel, side: usize| match j.limits {
        Some(l) if side == 0 => l[0] - JOINT_MARGIN,
        Some(l) => l[1] + JOINT_MARGIN,
        None if side == 0 => -std::f32::consts::TAU,
        None => std::f32::consts::TAU,
    };
    let saturation = models.hand.skin.saturation_kpa as f32;
    let side = |k: usize, sign: f32| Observation {
        joints: joints.iter().map(|j| limit(j, k)).collect(),
        joint_velocities: vec![sign * JOINT_SPEED_BOUND; shapes.joints],
        taxels: vec![if k == 0 { 0.0 } else { saturation }; shapes.taxels()],
        palm_pose: [
            sign * POSITION_BOUND,
            sign * POSITION_BOUND,
            sign * POSITION_BOUND,
            sign,
            sign,
            sign,
            sign,
        ],
    };
    [side(0, -1.0), side(1, 1.0)]
}

/// Each value within its bounds; a non-finite one (after a blow-up) reads 0, clamped.
fn clamp(values: &mut [f32], lo: &[f32], hi: &[f32]) {
    for ((v, &l), &h) in values.iter_mut().zip(lo).zip(hi) {
        let x = if v.is_finite() { *v } else { 0.0 };
        *v = x.clamp(l, h);
    }
}

/// Tries at placing the offset object where the planned start does not touch it.
const OFFSET_TRIES: usize = 20;

/// Every pad's taxels into a zero-padded pads x rows x cols stack.
pub fn write_taxels(layout: &SkinLayout, values: &[f32], shapes: &Shapes, out: &mut Vec<f32>) {
    out.clear();
    out.resize(shapes.taxels(), 0.0);
    for (pi, pad) in layout.pads.iter().enumerate() {
        let base = pi * shapes.rows * shapes.cols;
        for (t, &v) in pad.taxels.iter().zip(&values[pad.address..pad.address + pad.size()]) {
            out[base + t.row * shapes.cols + t.col] = v;
        }
    }
}

fn sanitize(values: &mut [f32]) {
    for v in values {
        if !v.is_finite() {
            *v = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scripted grasp over the environment: approach 6 steps, close 30, lift straight up.
    fn scripted(env: &mut GraspEnv) -> StepInfo {
        for t in 0..150 {
            let mut a = [0.0f32; ACTION_LEN];
            if t < 6 {
                a[2] = 1.0;
                a[6] = -1.0;
            } else if t < 36 {
                a[6] = 1.0;
            } else {
                let palm = env.session().unwrap().live().trial.palm_frame().rotation;
                let up = palm.inverse() * Vector::Z;
                a[..3].copy_from_slice(&up.to_array());
                a[6] = 1.0;
            }
            let info = env.step(&a).unwrap().clone();
            if info.terminated || info.truncated {
                return info;
            }
        }
        env.last_info().clone()
    }

    fn observation(env: &GraspEnv) -> Observation {
        let mut o = Observation::default();
        env.observe(&mut o);
        o
    }

    #[test]
    fn the_scripted_grasp_lifts_and_holds_the_cylinder() {
        let mut env = GraspEnv::new(EnvConfig::new("barrett", "cylinder")).unwrap();
        env.reset(3).unwrap();
        let info = scripted(&mut env);
        assert!(info.success && info.terminated && info.reward == 1.0, "{info:?}");
        assert!(env.done());
        assert!(env.step(&[0.0; ACTION_LEN]).unwrap_err().contains("reset"));
    }

    #[test]
    fn fingers_that_never_close_hold_nothing() {
        let mut config = EnvConfig::new("barrett", "cylinder");
        config.max_episode_steps = Some(30);
        let mut env = GraspEnv::new(config).unwrap();
        let mut last = StepInfo::default();
        for _ in 0..30 {
            last = env.step(&[0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]).unwrap().clone();
            assert_eq!(last.reward, 0.0);
        }
        assert!(last.truncated && !last.terminated && !last.success);
    }

    #[test]
    fn the_same_seed_gives_the_same_episode_and_another_seed_another() {
        let mut env = GraspEnv::new(EnvConfig::new("barrett", "cylinder")).unwrap();
        let mut run = |seed| {
            env.reset(seed).unwrap();
            let first = observation(&env);
            let info = scripted(&mut env);
            (first, observation(&env), info)
        };
        let (a0, a1, ai) = run(5);
        let (b0, b1, bi) = run(5);
        let (c0, _, _) = run(6);
        assert_eq!((a0.clone(), a1, ai), (b0, b1, bi));
        assert_ne!(a0.palm_pose, c0.palm_pose);
    }

    #[test]
    fn the_object_offset_moves_the_object_not_the_planned_start() {
        let plain = GraspEnv::new(EnvConfig::new("barrett", "cylinder")).unwrap();
        let mut config = EnvConfig::new("barrett", "cylinder");
        config.object_offset = 0.02;
        let moved = GraspEnv::new(config).unwrap();
        assert_eq!(observation(&plain).palm_pose, observation(&moved).palm_pose);
        let (p, m) = (plain.last_info().object_pose, moved.last_info().object_pose);
        let d = ((p[0] - m[0]).powi(2) + (p[1] - m[1]).powi(2)).sqrt();
        assert!(d > 1e-4 && d <= 0.02 + 1e-6, "moved {d} m");
    }

    #[test]
    fn taxels_fill_a_zero_padded_stack() {
        let env = GraspEnv::new(EnvConfig::new("armar", "cylinder")).unwrap();
        let s = env.shapes().clone();
        let layout = &env.session().unwrap().models().layout;
        assert!(
            layout.pads.iter().any(|p| p.cols < s.cols),
            "the ARMAR has pads of two widths"
        );
        let values: Vec<f32> = (0..layout.taxel_count).map(|i| i as f32 + 1.0).collect();
        let mut out = Vec::new();
        write_taxels(layout, &values, &s, &mut out);
        assert_eq!(out.len(), s.taxels());
        assert_eq!(out.iter().filter(|&&v| v > 0.0).count(), layout.taxel_count);
        let pad = &layout.pads[1];
        let t = &pad.taxels[pad.size() - 1];
        assert_eq!(
            out[s.rows * s.cols + t.row * s.cols + t.col],
            values[pad.address + pad.size() - 1]
        );
    }

    #[test]
    fn bad_actions_and_settings_are_refused_with_their_names() {
        let mut env = GraspEnv::new(EnvConfig::new("parallel-jaw", "box")).unwrap();
        assert!(env.step(&[0.0; 6]).unwrap_err().contains("7 values"));
        let nan = [0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 0.0];
        assert!(env.step(&nan).unwrap_err().contains("action[3]"));
        let mut c = EnvConfig::new("barrett", "cylinder");
        c.frame_skip = 0;
        assert!(GraspEnv::new(c).err().unwrap().contains("frame_skip"));
        let mut c = EnvConfig::new("barrett", "cylinder");
        c.max_speed = f32::INFINITY;
        assert!(GraspEnv::new(c).err().unwrap().contains("max_speed"));
        assert!(Reward::parse("dense").unwrap_err().contains("reward_type"));
        assert!(
            GraspEnv::new(EnvConfig::new("no-hand", "box"))
                .err()
                .unwrap()
                .contains("no-hand")
        );
    }
}
