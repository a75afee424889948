//! One grasp trial: guarded approach, force-limited close until stall, lift, hold; the outcome
//! of the lift is the stability label. Every control step can be recorded.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::Serialize;

use super::sampler::{PreGrasp, sample};
use super::world::{FingerDrive, HandContact, World, preshape_locks};
use crate::model::hand::ActuatorRole;
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};
use crate::quality::{self, Contact, Grasp, QualityConfig, QualityResult};

/// Acceleration at the start of the approach, m/s^2.
const APPROACH_ACCEL: f32 = 3.0;

/// Gap kept between a pre-grasp hand and the support, m.
const SUPPORT_CLEARANCE: f32 = 0.002;

/// How a trial ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Hash, PartialOrd, Ord)]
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
}

impl Outcome {
    /// Every outcome, in report order.
    pub const ALL: [Outcome; 4] = [Outcome::Held, Outcome::Dropped, Outcome::NoContact, Outcome::Diverged];

    /// The snake_case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Held => "held",
            Outcome::Dropped => "dropped",
            Outcome::NoContact => "no_contact",
            Outcome::Diverged => "diverged",
        }
    }
}

/// Phases of a trial.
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
}

/// One recorded control step.
#[derive(Clone, Debug, Serialize)]
pub struct StepRecord {
    /// Simulated time, s.
    pub time: f32,
    /// Phase.
    pub phase: Phase,
    /// Joint positions (URDF coordinates), in [`HandModel::joints`] order.
    pub joints: Vec<f32>,
    /// Palm body pose: translation and quaternion (x, y, z, w).
    pub wrist: [f32; 7],
    /// Target object pose.
    pub object: [f32; 7],
    /// Contacts between hand and target object.
    #[serde(skip)]
    pub contacts: Vec<HandContact>,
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
    /// The pre-grasp used.
    pub pregrasp: PreGrasp,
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
    /// Contacts at the end of closing (what grasp quality is computed from).
    #[serde(skip)]
    pub closing_contacts: Vec<HandContact>,
    /// Grasp quality at the end of closing: epsilon and volume of the grasp wrench space of
    /// the per-link contacts (`null` epsilon-wise when there was no contact).
    pub quality: Option<QualityResult>,
    /// Every control step, when recording.
    #[serde(skip)]
    pub record: Vec<StepRecord>,
}

/// What a trial shows an observer after every step (all in the lab frame).
pub struct StepView<'a> {
    /// The world after the step.
    pub world: &'a World,
    /// Simulated time, s.
    pub time: f32,
    /// Phase of the step.
    pub phase: Phase,
    /// Joint positions.
    pub joints: &'a [f32],
    /// Contacts between the hand and the target object.
    pub contacts: &'a [HandContact],
}

/// Something that watches every step of a trial (a tactile sensor, a recorder, an estimator).
pub trait StepObserver {
    /// Called after every physics step.
    fn observe(&mut self, view: &StepView);
}

/// An observer that watches nothing.
pub struct NoObserver;

impl StepObserver for NoObserver {
    fn observe(&mut self, _view: &StepView) {}
}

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
    /// Compute the grasp quality (epsilon and volume) at the end of closing.
    pub quality: bool,
}

/// The seed of trial `index` in a run with `seed`: SplitMix64 of both, so neighbouring
/// trials get unrelated streams.
pub fn trial_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn pose7(p: &Pose) -> [f32; 7] {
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

/// Run trial `index` of a run.
pub fn run_trial(setup: &TrialSetup, index: usize) -> TrialResult {
    run_trial_observed(setup, index, &mut NoObserver)
}

/// Run trial `index` of a run, showing every step to `observer`.
pub fn run_trial_observed(setup: &TrialSetup, index: usize, observer: &mut dyn StepObserver) -> TrialResult {
    let scene = setup.scene;
    let hand = setup.hand;
    let c = &scene.controller;
    let seed = trial_seed(scene.seed, index);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let poses = object_poses(scene);
    let target = scene.target;
    let mut pre = sample(&scene.grasp, hand, &setup.objects[target], poses[target], &mut rng);

    // Start back along the approach.
    let approach_w = pre.x_w_palm.rotation * Vector::Z;
    let mut start = Pose::from_parts(
        pre.x_w_palm.translation - approach_w * c.approach_distance,
        pre.x_w_palm.rotation,
    );
    let placed: Vec<(&ObjectModel, Pose)> = setup.objects.iter().zip(poses.iter().copied()).collect();
    let locks = preshape_locks(hand, &pre.preshape, scene.physics.lock_preshape);
    let mut world = World::build(hand, &placed, &scene.support, &scene.physics, start, &locks);
    // A pre-grasp whose hand would start inside the support (a side grasp of a short object)
    // is raised until the hand clears it, as a planner would.
    let below = scene.support.height + SUPPORT_CLEARANCE - world.hand_lowest_z();
    if below > 0.0 {
        start.translation.z += below;
        pre.x_w_palm.translation.z += below;
        world = World::build(hand, &placed, &scene.support, &scene.physics, start, &locks);
    }
    for (a, &v) in hand.actuators.iter().zip(&pre.preshape) {
        if a.role == ActuatorRole::Preshape {
            for &(ji, ratio) in &a.joints {
                world.drive_joint(ji, FingerDrive::Hold(v * ratio), a.torque);
            }
        }
    }

    let dt = scene.physics.dt;
    let com0 = world
        .object_pose(target)
        .transform_point(setup.objects[target].center_of_mass());
    let mut run = Runner {
        com0,
        world,
        setup,
        observer,
        dt,
        steps: 0,
        record: Vec::new(),
        q: Vec::new(),
        qd: Vec::new(),
        contacts: Vec::new(),
    };
    let mut result = TrialResult {
        index,
        seed,
        outcome: Outcome::Held,
        reason: String::new(),
        pregrasp: pre,
        closing_time: 0.0,
        stalled: false,
        contact_links: Vec::new(),
        grip_force: 0.0,
        object_rise: 0.0,
        steps: 0,
        closing_contacts: Vec::new(),
        quality: None,
        record: Vec::new(),
    };
    match run.phases(&mut result) {
        Ok(()) => {}
        Err(reason) => {
            result.outcome = Outcome::Diverged;
            result.reason = reason;
        }
    }
    let rise = run.object_rise();
    result.object_rise = if rise.is_finite() { rise } else { 0.0 };
    result.steps = run.steps;
    result.record = std::mem::take(&mut run.record);
    result
}

/// The stepping loop's state.
struct Runner<'a> {
    /// Target object's centre of mass at the start.
    com0: Vector,
    world: World,
    setup: &'a TrialSetup<'a>,
    observer: &'a mut dyn StepObserver,
    dt: f32,
    steps: usize,
    record: Vec<StepRecord>,
    q: Vec<f32>,
    qd: Vec<f32>,
    contacts: Vec<HandContact>,
}

impl Runner<'_> {
    /// How far the target's centre of mass has risen since the start, m.
    fn object_rise(&self) -> f32 {
        let target = self.setup.scene.target;
        self.world
            .object_pose(target)
            .transform_point(self.setup.objects[target].center_of_mass())
            .z
            - self.com0.z
    }

    /// Step once, check for a blow-up, record.
    fn step(&mut self, phase: Phase) -> Result<(), String> {
        self.world.step();
        self.steps += 1;
        let c = &self.setup.scene.controller;
        if let Some(why) = self.world.divergence(c.divergence_speed, c.divergence_depth) {
            let phase = format!("{phase:?}").to_lowercase();
            return Err(format!(
                "{why} during {phase} at t = {:.3} s",
                self.steps as f32 * self.dt
            ));
        }
        self.world.joint_state(&mut self.q, &mut self.qd);
        self.world.hand_contacts(&mut self.contacts);
        let target = self.setup.scene.target;
        self.contacts.retain(|k| k.object == target);
        let time = self.steps as f32 * self.dt;
        self.observer.observe(&StepView {
            world: &self.world,
            time,
            phase,
            joints: &self.q,
            contacts: &self.contacts,
        });
        if self.setup.record {
            self.record.push(StepRecord {
                time,
                phase,
                joints: self.q.clone(),
                wrist: pose7(&self.world.palm_pose()),
                object: pose7(&self.world.object_pose(target)),
                contacts: self.contacts.clone(),
            });
        }
        Ok(())
    }

    /// Ferrari-Canny quality of the current grasp: one contact per touching link (the
    /// force-weighted point and normal of its solver contacts), the object's centre of mass
    /// and maximum radius, and the friction the solver combines (the mean of hand and object).
    fn closing_quality(&self) -> QualityResult {
        let scene = self.setup.scene;
        let obj = &self.setup.objects[scene.target];
        let com = self
            .world
            .object_pose(scene.target)
            .transform_point(obj.center_of_mass());
        let f64s = |v: Vector| [v.x as f64, v.y as f64, v.z as f64];
        let contacts = World::link_contacts(&self.contacts)
            .iter()
            .filter(|l| l.normal.length() > 0.0)
            .map(|l| Contact {
                position: f64s(l.point),
                normal: f64s(l.normal),
                force: Some(l.force as f64),
            })
            .collect();
        let grasp = Grasp {
            center: f64s(com),
            max_radius: obj.max_radius as f64,
            contacts,
        };
        let config = QualityConfig {
            friction: ((scene.physics.hand_friction + obj.friction) / 2.0) as f64,
            ..QualityConfig::default()
        };
        quality::evaluate(&grasp, &config)
            .unwrap_or_else(|e| QualityResult::degenerate(format!("{}: {}", e.field, e.message)))
    }

    fn phases(&mut self, result: &mut TrialResult) -> Result<(), String> {
        let scene = self.setup.scene;
        let c = &scene.controller;
        let hand = self.setup.hand;

        // Guarded approach along the palm's z axis: a smooth start (the support carries the
        // objects, which must not be jolted), a stop at the first contact.
        let approach_steps =
            ((c.approach_distance / c.approach_speed + c.approach_speed / APPROACH_ACCEL) / self.dt).ceil() as usize;
        let (mut d, mut v) = (0.0f32, 0.0f32);
        for _ in 0..approach_steps {
            if d >= c.approach_distance {
                break;
            }
            v = (v + APPROACH_ACCEL * self.dt).min(c.approach_speed);
            d = (d + v * self.dt).min(c.approach_distance);
            self.world.set_hand_displacement(Vector::new(0.0, 0.0, d));
            self.step(Phase::Approach)?;
            if self.world.hand_touches_anything() {
                break;
            }
        }
        let hold_at = self.world.hand_displacement();

        // Close with force-limited velocity motors until every closing joint stalls.
        let closing: Vec<usize> = hand
            .actuators
            .iter()
            .enumerate()
            .filter(|(_, a)| a.role == ActuatorRole::Close)
            .map(|(i, _)| i)
            .collect();
        for &ai in &closing {
            let a = &hand.actuators[ai];
            for &(ji, ratio) in &a.joints {
                self.world.drive_joint(
                    ji,
                    FingerDrive::Close {
                        speed: a.speed * ratio,
                        limit: a.torque * ratio.abs(),
                    },
                    a.torque,
                );
            }
        }
        let watched: Vec<usize> = closing
            .iter()
            .flat_map(|&ai| hand.actuators[ai].joints.iter().map(|(j, _)| *j))
            .collect();
        let close_steps = (c.close_time / self.dt).round() as usize;
        let stall_steps = (c.stall_time / self.dt).round() as usize;
        let min_steps = ((0.1 / self.dt).round() as usize).max(stall_steps);
        let mut still = 0;
        let mut closed_for = close_steps;
        for k in 0..close_steps {
            self.step(Phase::Close)?;
            if c.stall_time > 0.0 {
                let stalled = watched
                    .iter()
                    .all(|&j| self.qd.get(j).is_some_and(|v| v.abs() < c.stall_speed));
                still = if stalled { still + 1 } else { 0 };
                if k + 1 >= min_steps && still >= stall_steps {
                    closed_for = k + 1;
                    result.stalled = true;
                    break;
                }
            }
        }
        result.closing_time = closed_for as f32 * self.dt;
        result.closing_contacts = self.contacts.clone();
        if self.setup.quality {
            result.quality = Some(self.closing_quality());
        }
        result.grip_force = self.contacts.iter().map(|k| k.force).sum();
        let mut bodies: Vec<usize> = self.contacts.iter().map(|k| k.body).collect();
        bodies.sort_unstable();
        bodies.dedup();
        result.contact_links = bodies.iter().map(|&b| hand.bodies[b].name.clone()).collect();
        if self.contacts.is_empty() {
            result.outcome = Outcome::NoContact;
            result.reason = "the hand closed without touching the object".into();
            return Ok(());
        }

        // Lift straight up in the lab on a smooth (smoothstep) profile, then hold.
        let up = self.world.start_pose.rotation.inverse() * Vector::Z;
        let lift_steps = (c.lift_time / self.dt).round().max(1.0) as usize;
        for k in 0..lift_steps {
            let u = (k + 1) as f32 / lift_steps as f32;
            let s = u * u * (3.0 - 2.0 * u);
            self.world.set_hand_displacement(hold_at + up * (c.lift_height * s));
            self.step(Phase::Lift)?;
        }
        for _ in 0..(c.hold_time / self.dt).round() as usize {
            self.step(Phase::Hold)?;
        }

        let rise = self.object_rise();
        let touching = !self.contacts.is_empty();
        if rise >= c.held_fraction * c.lift_height && touching {
            result.outcome = Outcome::Held;
            result.reason = format!("object rose {:.1} mm with the hand", rise * 1000.0);
        } else {
            result.outcome = Outcome::Dropped;
            result.reason = if touching {
                format!(
                    "object rose only {:.1} mm of {:.1}",
                    rise * 1000.0,
                    c.lift_height * 1000.0
                )
            } else {
                format!("object left the hand (rose {:.1} mm)", rise * 1000.0)
            };
        }
        Ok(())
    }
}
