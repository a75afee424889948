//! The Rapier world of one trial: the hand, the objects, the support. Owned by one trial; the
//! models it is built from are shared read-only.
//!
//! The trial is simulated in the hand's frame: the palm is fixed and the support (with what
//! rests on it) moves, kinematically, opposite to the commanded hand motion. For a hand that
//! translates without turning this is the same physics, and it lets each finger chain be a
//! small multibody of its own on a fixed root, instead of one multibody of every finger plus
//! wrist degrees of freedom: Rapier's multibody cost grows with links x DOF^2 per substep.
//! Everything reported (poses, contacts) is converted back to the lab frame.
//!
//! The hand's frame accelerates whenever the hand does (the start and stop of a move, a lift),
//! and a simulation in an accelerating frame must add the inertial force `-m a` to every body
//! for it to be the lab's physics. With `physics.frame_inertia` (the default) the world does:
//! the gravity of each step is `g - a`, where `a` is the commanded hand acceleration of that
//! step, so an object resting on the moving support needs no friction to follow it, and a held
//! object's weight during a lift includes its inertia. Hand bodies are gravity compensated (as a
//! robot arm's controller makes them) and feel neither.
//!
//! Joints can be locked at a value for the whole trial (the pre-shape joints, see
//! [`preshape_locks`]): a locked joint whose parent is fixed makes its child a fixed body, and
//! the chain below it a multibody of its own on that body; a locked joint deeper in a chain is a
//! joint without degrees of freedom. The Barrett's spread then costs nothing, and its fingers
//! are 2-DOF chains instead of 3-DOF ones. Locking can split a chain in two below the locked
//! joint; a mimic pair split that way follows its leader's drive instead of an exact coupling
//! (none of the built-in hands has one).

use rapier3d::prelude::*;

use crate::model::hand::{ActuatorRole, JointKind, joint_motion};
use crate::model::scene::{PhysicsSpec, SupportKind, SupportSpec};
use crate::model::{HandModel, ObjectModel};

/// Collision groups: the hand never touches itself (fingers of real hands are built not to),
/// but touches objects and the support.
const HAND_GROUP: Group = Group::GROUP_1;
const OBJECT_GROUP: Group = Group::GROUP_2;
const SUPPORT_GROUP: Group = Group::GROUP_3;

/// Finger position-hold gains (pre-shape actuators, and closing joints before the close).
const HOLD_STIFFNESS: f32 = 200.0;
const HOLD_DAMPING: f32 = 10.0;
/// Velocity-servo gain of closing joints, as a multiple of limit/speed: the motor reaches its
/// force limit long before the joint stops, so the limit, not the gain, sets the grip.
pub(crate) const CLOSE_GAIN: f32 = 20.0;

/// Who a collider belongs to (stored in its user data).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Owner {
    /// A hand body (index into [`HandModel::bodies`]).
    Hand(usize),
    /// An object (index into the trial's objects).
    Object(usize),
    /// The support.
    Support,
}

impl Owner {
    fn encode(self) -> u128 {
        match self {
            Owner::Hand(i) => 1 << 32 | i as u128,
            Owner::Object(i) => 2 << 32 | i as u128,
            Owner::Support => 3 << 32,
        }
    }
    fn decode(v: u128) -> Owner {
        let i = (v & 0xffff_ffff) as usize;
        match v >> 32 {
            1 => Owner::Hand(i),
            2 => Owner::Object(i),
            _ => Owner::Support,
        }
    }
}

/// One contact point between a hand body and an object, in world coordinates.
#[derive(Clone, Copy, Debug)]
pub struct HandContact {
    /// Hand body index.
    pub body: usize,
    /// Object index.
    pub object: usize,
    /// Contact point on the object's surface.
    pub point: Vector,
    /// Unit normal pointing into the object.
    pub normal: Vector,
    /// Normal force (N): the step's normal impulse over dt.
    pub force: f32,
    /// Penetration depth (m, positive when penetrating).
    pub depth: f32,
}

/// The closest pair of a hand body and an object.
#[derive(Clone, Copy, Debug)]
pub struct Clearance {
    /// Hand body index.
    pub body: usize,
    /// Object index.
    pub object: usize,
    /// Signed distance, m (negative: penetrating).
    pub distance: f32,
}

/// One convex part of a body, lab frame.
#[derive(Clone)]
pub struct SnapshotPart {
    /// Pose of the part.
    pub pose: Pose,
    /// Its shape (shared with the simulation, not copied).
    pub shape: SharedShape,
}

/// One body of a snapshot.
#[derive(Clone)]
pub struct SnapshotBody {
    /// Name: the hand link (URDF), the object, or `support`.
    pub name: String,
    /// Body pose, lab frame.
    pub pose: Pose,
    /// Its collision parts.
    pub parts: Vec<SnapshotPart>,
}

/// The world at one moment in the lab frame: every hand body, object and the support.
#[derive(Clone)]
pub struct Snapshot {
    /// Hand bodies, in [`HandModel::bodies`] order.
    pub hand: Vec<SnapshotBody>,
    /// Objects, in scene order.
    pub objects: Vec<SnapshotBody>,
    /// The support (ground, table or basket).
    pub support: SnapshotBody,
}

/// How a finger joint is driven now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FingerDrive {
    /// Hold a position (URDF coordinate).
    Hold(f32),
    /// Close at a speed (signed, URDF coordinate per second) with a force limit.
    Close {
        /// Target speed.
        speed: f32,
        /// Torque or force limit.
        limit: f32,
    },
}

/// The value each hand joint is locked at for a trial (URDF coordinate), or `None` when it
/// moves: with `lock_preshape`, the joints of pre-shape actuators at `preshape` (one value per
/// actuator, times the joint's ratio) and their mimic followers, as a worm-geared spread
/// (the Barrett's) holds its pre-shape; without it, nothing is locked.
pub fn preshape_locks(hand: &HandModel, preshape: &[f32], lock_preshape: bool) -> Vec<Option<f32>> {
    let mut locked = vec![None; hand.joints.len()];
    if !lock_preshape {
        return locked;
    }
    // Within the joint's limits, where a servo would have stopped.
    let clamp = |j: usize, q: f32| hand.joints[j].limits.map_or(q, |[lo, hi]| q.clamp(lo, hi));
    for (a, &v) in hand.actuators.iter().zip(preshape) {
        if a.role == ActuatorRole::Preshape {
            for &(ji, ratio) in &a.joints {
                locked[ji] = Some(clamp(ji, v * ratio));
            }
        }
    }
    // Followers of locked joints (a mimic's leader is never itself a follower: one pass).
    for (fi, j) in hand.joints.iter().enumerate() {
        if let Some(m) = j.mimic
            && let Some(lv) = locked[m.leader]
        {
            locked[fi] = Some(clamp(fi, m.follow(lv)));
        }
    }
    locked
}

/// Forward kinematics: every hand body's pose with the palm frame at `x_w_palm` and joint `i`
/// at coordinate `q[i]` (URDF coordinates, rad or m; mimic followers take their own entry).
pub fn hand_body_poses(hand: &HandModel, x_w_palm: Pose, q: &[f32], out: &mut Vec<Pose>) {
    out.clear();
    out.resize(hand.bodies.len(), Pose::IDENTITY);
    out[0] = x_w_palm * hand.x_b_palm.inverse();
    for (j, &qj) in hand.joints.iter().zip(q) {
        out[j.child_body] = out[j.parent_body] * j.x_pj * joint_motion(j.kind, j.axis, qj);
    }
}

/// Every hand body's pose with the palm frame at `x_w_palm` and the joints at rest (locked joints
/// at their value), and whether it is fixed (every joint above it locked).
fn hand_rest_poses(hand: &HandModel, x_w_palm: Pose, locks: &[Option<f32>]) -> (Vec<Pose>, Vec<bool>) {
    let lock = |j: usize| locks.get(j).copied().flatten();
    let q: Vec<f32> = (0..hand.joints.len())
        .map(|ji| lock(ji).unwrap_or(hand.joints[ji].rest))
        .collect();
    let mut poses = Vec::new();
    hand_body_poses(hand, x_w_palm, &q, &mut poses);
    let mut fixed = vec![false; hand.bodies.len()];
    fixed[0] = true;
    for (ji, j) in hand.joints.iter().enumerate() {
        fixed[j.child_body] = fixed[j.parent_body] && lock(ji).is_some();
    }
    (poses, fixed)
}

/// The lowest point (lab z) of the hand's colliders with the palm frame at `x_w_palm`, joints at
/// rest: what must clear the support. No world is built.
pub fn hand_lowest_z(hand: &HandModel, x_w_palm: Pose, locks: &[Option<f32>]) -> f32 {
    let (poses, _) = hand_rest_poses(hand, x_w_palm, locks);
    hand.bodies
        .iter()
        .zip(&poses)
        .flat_map(|(b, x_wb)| {
            b.colliders
                .iter()
                .map(move |c| c.shape.compute_aabb(&(*x_wb * c.x_bc)).mins.z)
        })
        .fold(f32::MAX, f32::min)
}

/// The closest hand-object pair within `margin` (m) with the palm frame at `x_w_palm` and the
/// joints at rest, objects at their poses: `None` when the hand is farther than `margin` from
/// every object. What a pre-grasp or a re-pose is checked with; no world is built.
pub fn hand_clearance(
    hand: &HandModel,
    x_w_palm: Pose,
    locks: &[Option<f32>],
    objects: &[(&ObjectModel, Pose)],
    margin: f32,
) -> Option<Clearance> {
    use rapier3d::parry::query;
    let (poses, _) = hand_rest_poses(hand, x_w_palm, locks);
    let mut best: Option<Clearance> = None;
    for (b, (body, x_wb)) in hand.bodies.iter().zip(&poses).enumerate() {
        for c in &body.colliders {
            let x_wc = *x_wb * c.x_bc;
            for (oi, (obj, x_wo)) in objects.iter().enumerate() {
                for part in &obj.parts {
                    let x_wp = *x_wo * part.pose;
                    let Ok(Some(k)) = query::contact(&x_wc, &*c.shape, &x_wp, &*part.shape, margin) else {
                        continue;
                    };
                    if best.is_none_or(|x| k.dist < x.distance) {
                        best = Some(Clearance {
                            body: b,
                            object: oi,
                            distance: k.dist,
                        });
                    }
                }
            }
        }
    }
    best
}

/// A trial's physics state. Its Rapier state lives in the hand's (sim) frame and stays private;
/// everything it hands out is in the lab frame.
pub struct World {
    /// The Rapier sets, pipeline and parameters.
    physics: PhysicsWorld,
    /// One rigid body per hand body.
    hand_bodies: Vec<RigidBodyHandle>,
    /// Hand body names, for snapshots.
    hand_names: Vec<String>,
    /// The multibody joint of each hand joint; `None` for a locked joint whose child is a fixed
    /// body.
    hand_joints: Vec<Option<MultibodyJointHandle>>,
    /// The palm frame at build time, in the lab frame (and, fixed, in the sim frame).
    start_pose: Pose,
    /// The support: kinematic, moved opposite to the hand's commanded displacement.
    support: RigidBodyHandle,
    /// The hand's displacement from its start pose, lab frame, as of the last step.
    displacement: Vector,
    /// The displacement commanded for the next step.
    next_displacement: Vector,
    /// The hand's lab velocity during the last step (the sim frame's velocity).
    frame_velocity: Vector,
    /// The hand's turn from its start orientation about the palm origin, lab frame, as of the
    /// last step (a wrist turn; identity otherwise).
    tilt: Rotation,
    /// The turn commanded for the next step.
    next_tilt: Rotation,
    /// The support's pose at build time (lab, and sim while the hand has not moved).
    support_home: Pose,
    /// Lab gravity.
    gravity: Vector,
    /// Add the frame's inertial force to the objects (see the module docs).
    frame_inertia: bool,
    /// Object bodies.
    objects: Vec<RigidBodyHandle>,
    /// Object names, for snapshots.
    object_names: Vec<String>,
    /// Colliders of each object.
    object_colliders: Vec<Vec<ColliderHandle>>,
    /// Rest position of each hand joint (URDF coordinate at Rapier coordinate 0); a locked
    /// joint's value.
    rest: Vec<f32>,
    /// Whether each hand joint is locked.
    locked: Vec<bool>,
    /// Index into the Rapier joint coordinates of each hand joint's free axis.
    axis: Vec<JointAxis>,
    /// Mimic followers in other chains of each joint, with multiplier and offset.
    followers: Vec<Vec<(usize, f32, f32)>>,
}

impl Clone for World {
    /// A copy that steps on by itself from the same state: what a trial would do next, tried
    /// without touching the trial (the in-loop confusion's lift of a copy). The pipelines are
    /// workspaces and start empty; the sets, islands, broad and narrow phase are copied.
    fn clone(&self) -> Self {
        let pw = &self.physics;
        World {
            physics: PhysicsWorld {
                gravity: pw.gravity,
                integration_parameters: pw.integration_parameters,
                physics_pipeline: PhysicsPipeline::new(),
                collision_pipeline: CollisionPipeline::new(),
                islands: pw.islands.clone(),
                broad_phase: pw.broad_phase.clone(),
                narrow_phase: pw.narrow_phase.clone(),
                bodies: pw.bodies.clone(),
                colliders: pw.colliders.clone(),
                impulse_joints: pw.impulse_joints.clone(),
                multibody_joints: pw.multibody_joints.clone(),
                soft_bodies: pw.soft_bodies.clone(),
                ccd_solver: pw.ccd_solver.clone(),
            },
            hand_bodies: self.hand_bodies.clone(),
            hand_names: self.hand_names.clone(),
            hand_joints: self.hand_joints.clone(),
            start_pose: self.start_pose,
            support: self.support,
            displacement: self.displacement,
            next_displacement: self.next_displacement,
            frame_velocity: self.frame_velocity,
            tilt: self.tilt,
            next_tilt: self.next_tilt,
            support_home: self.support_home,
            gravity: self.gravity,
            frame_inertia: self.frame_inertia,
            objects: self.objects.clone(),
            object_names: self.object_names.clone(),
            object_colliders: self.object_colliders.clone(),
            rest: self.rest.clone(),
            locked: self.locked.clone(),
            axis: self.axis.clone(),
            followers: self.followers.clone(),
        }
    }
}

fn free_axis(kind: JointKind) -> JointAxis {
    match kind {
        JointKind::Prismatic => JointAxis::LinX,
        _ => JointAxis::AngX,
    }
}

impl World {
    /// Build the world: the hand with its palm frame at `x_w_palm`, joints locked per `locks`
    /// (from [`preshape_locks`], one entry per hand joint), objects at their poses.
    pub fn build(
        hand: &HandModel,
        objects: &[(&ObjectModel, Pose)],
        support: &SupportSpec,
        physics: &PhysicsSpec,
        x_w_palm: Pose,
        locks: &[Option<f32>],
    ) -> World {
        let mut pw = PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -physics.gravity),
            ..PhysicsWorld::default()
        };
        let ip = &mut pw.integration_parameters;
        ip.dt = physics.dt;
        ip.num_solver_iterations = physics.solver_iterations;
        ip.num_internal_pgs_iterations = physics.pgs_iterations;
        ip.contact_softness = SpringCoefficients::new(physics.contact_natural_frequency, physics.contact_damping_ratio);
        // Measured on this Rapier version: without these a held object creeps, and read-back
        // contacts lag the geometry.
        ip.friction_in_bias_pass = physics.friction_in_bias_pass;
        ip.max_ccd_substeps = usize::from(physics.ccd);
        // Rapier's default recycling distance (5 cm) lets read-back contacts lag the geometry by
        // centimetres; a fraction of a millimetre keeps them true to the geometry and still skips
        // contact generation for the pairs of a static grasp (all of them, in the hand's frame,
        // during lift and hold).
        ip.contact_recycling = physics.contact_recycle_distance > 0.0;
        ip.normalized_contact_recycle_distance = physics.contact_recycle_distance;
        ip.normalized_prediction_distance = physics.prediction_distance;

        let support_body = build_support(&mut pw, support);

        // The hand: bodies at their rest pose (locked joints at their value), palm where the
        // pre-grasp puts it. A body is fixed when every joint above it is locked.
        let lock = |j: usize| locks.get(j).copied().flatten();
        let (poses, fixed) = hand_rest_poses(hand, x_w_palm, locks);
        let hand_groups = InteractionGroups::new(HAND_GROUP, OBJECT_GROUP | SUPPORT_GROUP, InteractionTestMode::And);
        // Every moving joint on a fixed body starts a multibody of its own (mimic joints across
        // multibodies follow their leader's drive, see below).
        let chain_group = chain_groups(hand, &fixed);
        let mut hand_bodies = Vec::with_capacity(hand.bodies.len());
        for (b, body) in hand.bodies.iter().enumerate() {
            // Gravity-compensated, as a robot arm's controller would make it.
            let rb = if fixed[b] {
                RigidBodyBuilder::fixed().pose(poses[b]).build()
            } else {
                RigidBodyBuilder::dynamic()
                    .pose(poses[b])
                    .gravity_scale(0.0)
                    .can_sleep(false)
                    .additional_mass_properties(body.mass_properties)
                    .build()
            };
            let h = pw.bodies.insert(rb);
            for c in &body.colliders {
                let col = ColliderBuilder::new(c.shape.clone())
                    .position(c.x_bc)
                    .density(0.0)
                    .friction(physics.hand_friction)
                    .collision_groups(hand_groups)
                    .user_data(Owner::Hand(b).encode())
                    .build();
                pw.colliders.insert_with_parent(col, h, &mut pw.bodies);
            }
            hand_bodies.push(h);
        }
        // A fixed body roots at most one multibody (Rapier would merge two chains on one root):
        // further chains on it get a fixed root of their own at its pose.
        let mut root_used = vec![false; hand.bodies.len()];

        // Finger joints. Rapier coordinates start at 0, so the rest angle is folded into frame 1.
        let mut hand_joints = Vec::with_capacity(hand.joints.len());
        let mut rest = Vec::with_capacity(hand.joints.len());
        let mut axes = Vec::with_capacity(hand.joints.len());
        for (ji, j) in hand.joints.iter().enumerate() {
            let axis = free_axis(j.kind);
            let q0 = lock(ji).unwrap_or(j.rest);
            rest.push(q0);
            axes.push(axis);
            if fixed[j.child_body] {
                hand_joints.push(None);
                continue;
            }
            let align = Pose::from_rotation(crate::model::geometry::rotation_x_to(j.axis));
            let locked = match (lock(ji), j.kind) {
                (Some(_), _) => JointAxesMask::LOCKED_FIXED_AXES,
                (None, JointKind::Prismatic) => JointAxesMask::LOCKED_PRISMATIC_AXES,
                (None, _) => JointAxesMask::LOCKED_REVOLUTE_AXES,
            };
            let mut gj = GenericJointBuilder::new(locked)
                .local_frame1(j.x_pj * joint_motion(j.kind, j.axis, q0) * align)
                .local_frame2(align)
                .build();
            if let (Some([lo, hi]), None) = (j.limits, lock(ji)) {
                gj.set_limits(axis, [lo - q0, hi - q0]);
            }
            let parent = if fixed[j.parent_body] {
                if root_used[j.parent_body] {
                    pw.bodies
                        .insert(RigidBodyBuilder::fixed().pose(poses[j.parent_body]).build())
                } else {
                    root_used[j.parent_body] = true;
                    hand_bodies[j.parent_body]
                }
            } else {
                hand_bodies[j.parent_body]
            };
            let h = pw
                .multibody_joints
                .insert(parent, hand_bodies[j.child_body], gj, true)
                .expect("a URDF tree always forms a valid multibody");
            hand_joints.push(Some(h));
        }
        let locked: Vec<bool> = (0..hand.joints.len()).map(|j| lock(j).is_some()).collect();
        // Mimic joints inside a chain are exact coordinate couplings:
        // q_f' = m q_l' + (m r_l + o - r_f), which is 0 at rest. A mimic across chains (the
        // Barrett's second spread joint) follows its leader's drive instead, as a geared motor.
        let mut followers = vec![Vec::new(); hand.joints.len()];
        for (fi, j) in hand.joints.iter().enumerate() {
            let Some(m) = j.mimic else { continue };
            if locked[fi] || locked[m.leader] {
                continue; // a locked follower stays where its locked leader put it
            }
            if chain_group[fi] != chain_group[m.leader] {
                followers[m.leader].push((fi, m.multiplier, m.offset));
                continue;
            }
            let leader = &hand.joints[m.leader];
            let (Some(lh), Some(fh)) = (hand_joints[m.leader], hand_joints[fi]) else {
                continue; // unreachable: only locked joints have no multibody joint
            };
            let l_link = pw.multibody_joints.get(lh).map(|(_, id)| id).unwrap();
            let (mb, f_link) = pw.multibody_joints.get_mut(fh).unwrap();
            mb.add_dof_coupling(MultibodyDofCoupling {
                link1: l_link,
                dof1: 0,
                axis1: free_axis(leader.kind) as usize,
                link2: f_link,
                dof2: 0,
                axis2: free_axis(j.kind) as usize,
                coeff: m.multiplier,
                offset: m.follow(leader.rest) - j.rest,
            });
        }

        // Objects.
        let object_groups = InteractionGroups::new(OBJECT_GROUP, Group::ALL, InteractionTestMode::And);
        let mut object_bodies = Vec::new();
        let mut object_colliders = Vec::new();
        for (i, (obj, pose)) in objects.iter().enumerate() {
            let rb = RigidBodyBuilder::dynamic()
                .pose(*pose)
                .can_sleep(false)
                .additional_mass_properties(obj.mass_properties)
                .build();
            let h = pw.bodies.insert(rb);
            let mut cols = Vec::new();
            for part in &obj.parts {
                let col = ColliderBuilder::new(part.shape.clone())
                    .position(part.pose)
                    .density(0.0)
                    .friction(obj.friction)
                    .collision_groups(object_groups)
                    .user_data(Owner::Object(i).encode())
                    .build();
                cols.push(pw.colliders.insert_with_parent(col, h, &mut pw.bodies));
            }
            object_bodies.push(h);
            object_colliders.push(cols);
        }

        let support_home = *pw.bodies[support_body].position();
        let mut world = World {
            gravity: pw.gravity,
            physics: pw,
            hand_bodies,
            hand_names: hand.bodies.iter().map(|b| b.name.clone()).collect(),
            hand_joints,
            start_pose: x_w_palm,
            support: support_body,
            displacement: Vector::ZERO,
            next_displacement: Vector::ZERO,
            frame_velocity: Vector::ZERO,
            tilt: Rotation::IDENTITY,
            next_tilt: Rotation::IDENTITY,
            support_home,
            frame_inertia: physics.frame_inertia,
            objects: object_bodies,
            object_names: objects.iter().map(|(o, _)| o.name.clone()).collect(),
            object_colliders,
            rest,
            locked,
            axis: axes,
            followers,
        };
        for a in &hand.actuators {
            for &(ji, _) in &a.joints {
                let target = match a.role {
                    ActuatorRole::Preshape => a.preshape,
                    ActuatorRole::Close => hand.joints[ji].rest,
                };
                world.drive_joint(ji, FingerDrive::Hold(target), a.torque);
            }
        }
        world
    }

    /// Set how one hand joint is driven (and its mimic followers in other chains).
    pub fn drive_joint(&mut self, joint: usize, drive: FingerDrive, torque_limit: f32) {
        for (f, m, o) in self.followers[joint].clone() {
            let follow = match drive {
                FingerDrive::Hold(q) => FingerDrive::Hold(m * q + o),
                FingerDrive::Close { speed, limit } => FingerDrive::Close {
                    speed: m * speed,
                    limit,
                },
            };
            self.drive_joint(f, follow, torque_limit);
        }
        self.drive_own_joint(joint, drive, torque_limit);
    }

    fn drive_own_joint(&mut self, joint: usize, drive: FingerDrive, torque_limit: f32) {
        if self.locked[joint] {
            return;
        }
        let rest = self.rest[joint];
        let axis = self.axis[joint];
        let Some((mb, link)) = self.hand_joints[joint].and_then(|h| self.physics.multibody_joints.get_mut(h)) else {
            return;
        };
        let Some(link) = mb.link_mut(link) else {
            return;
        };
        let data = &mut link.joint.data;
        data.set_motor_model(axis, MotorModel::ForceBased);
        match drive {
            FingerDrive::Hold(q) => {
                data.set_motor(axis, q - rest, 0.0, HOLD_STIFFNESS, HOLD_DAMPING);
                data.set_motor_max_force(axis, torque_limit);
            }
            FingerDrive::Close { speed, limit } => {
                data.set_motor_velocity(axis, speed, CLOSE_GAIN * limit / speed.abs().max(1e-6));
                data.set_motor_max_force(axis, limit);
            }
        }
    }

    /// Command the hand's displacement from the palm's build pose, lab frame: the hand is there
    /// at the end of the next step (the support moves the opposite way during it).
    pub fn set_hand_displacement(&mut self, d: Vector) {
        self.next_displacement = d;
        self.place_support();
    }

    /// Command the hand's turn about the palm origin from its start orientation, lab frame (a
    /// wrist turn): the hand is turned so at the end of the next step. The support turns the
    /// opposite way about the palm, and gravity with it; the frame's rotational inertial forces
    /// (Euler, centrifugal, Coriolis) are left out, so keep turns slow (see
    /// [`crate::sim::controller::turn_wrist`]).
    pub fn set_hand_tilt(&mut self, r: Rotation) {
        self.next_tilt = r;
        self.place_support();
    }

    /// The hand's turn from its start orientation, as of the last step.
    pub fn hand_tilt(&self) -> Rotation {
        self.tilt
    }

    /// Move the support to where the hand's next displacement and turn leave it in the sim frame.
    fn place_support(&mut self) {
        let p0 = self.start_pose.translation;
        let inv = self.next_tilt.inverse();
        let lab_to_sim = Pose::from_parts(p0 - inv * (p0 + self.next_displacement), inv);
        let rb = &mut self.physics.bodies[self.support];
        rb.set_next_kinematic_position(lab_to_sim * self.support_home);
    }

    /// The hand's displacement from the palm's build pose, lab frame, as of the last step.
    pub fn hand_displacement(&self) -> Vector {
        self.displacement
    }

    /// The palm frame this world was built with, lab frame (the palm is there at displacement 0).
    pub fn start_pose(&self) -> Pose {
        self.start_pose
    }

    /// A sim-frame pose in the lab frame.
    fn to_lab(&self, p: Pose) -> Pose {
        Pose::from_parts(self.point_to_lab(p.translation), self.tilt * p.rotation)
    }

    /// A sim-frame point in the lab frame.
    fn point_to_lab(&self, x: Vector) -> Vector {
        let p0 = self.start_pose.translation;
        self.tilt * (x - p0) + p0 + self.displacement
    }

    /// Advance one step. With frame inertia on, the step's gravity carries the inertial force of
    /// the hand's acceleration over it (its velocity change from the last step's).
    pub fn step(&mut self) {
        let dt = self.physics.integration_parameters.dt;
        let velocity = (self.next_displacement - self.displacement) / dt;
        let lab_gravity = if self.frame_inertia {
            self.gravity - (velocity - self.frame_velocity) / dt
        } else {
            self.gravity
        };
        // Gravity in the hand's frame: the lab's turned back by the hand's turn.
        self.physics.gravity = self.next_tilt.inverse() * lab_gravity;
        self.physics.step();
        self.displacement = self.next_displacement;
        self.tilt = self.next_tilt;
        self.frame_velocity = velocity;
    }

    /// The hand's lab velocity over the last step.
    pub fn hand_velocity(&self) -> Vector {
        self.frame_velocity
    }

    /// Number of objects.
    pub fn object_count(&self) -> usize {
        self.objects.len()
    }

    /// Lab linear and angular velocity of an object.
    pub fn object_velocity(&self, i: usize) -> (Vector, Vector) {
        let rb = &self.physics.bodies[self.objects[i]];
        (self.tilt * rb.linvel() + self.frame_velocity, self.tilt * rb.angvel())
    }

    /// Set an object's lab linear and angular velocity (the hand must be still: use right after
    /// [`World::build`]).
    pub fn set_object_velocity(&mut self, i: usize, linvel: Vector, angvel: Vector) {
        let frame = self.frame_velocity;
        let rb = &mut self.physics.bodies[self.objects[i]];
        let inv = self.tilt.inverse();
        rb.set_linvel(inv * (linvel - frame), true);
        rb.set_angvel(inv * angvel, true);
    }

    /// Every hand link, object and support part with its lab pose and shape: what a renderer or a
    /// recorder draws.
    pub fn snapshot(&self) -> Snapshot {
        let parts = |body: RigidBodyHandle| -> Vec<SnapshotPart> {
            self.physics.bodies[body]
                .colliders()
                .iter()
                .filter_map(|&c| self.physics.colliders.get(c))
                .map(|c| SnapshotPart {
                    pose: self.to_lab(*c.position()),
                    shape: c.shared_shape().clone(),
                })
                .collect()
        };
        let body = |name: &str, h: RigidBodyHandle| SnapshotBody {
            name: name.to_string(),
            pose: self.to_lab(*self.physics.bodies[h].position()),
            parts: parts(h),
        };
        Snapshot {
            hand: self
                .hand_bodies
                .iter()
                .zip(&self.hand_names)
                .map(|(&h, n)| body(n, h))
                .collect(),
            objects: self
                .objects
                .iter()
                .zip(&self.object_names)
                .map(|(&h, n)| body(n, h))
                .collect(),
            support: body("support", self.support),
        }
    }

    /// Every hand joint's position (URDF coordinate) and velocity.
    pub fn joint_state(&self, q: &mut Vec<f32>, qd: &mut Vec<f32>) {
        q.clear();
        qd.clear();
        for (j, &h) in self.hand_joints.iter().enumerate() {
            if self.locked[j] {
                q.push(self.rest[j]);
                qd.push(0.0);
                continue;
            }
            // Every unlocked joint has a multibody link (World::build makes one); should one be
            // missing, its rest value keeps the indices aligned with HandModel::joints.
            let link = h
                .and_then(|h| self.physics.multibody_joints.get(h))
                .and_then(|(mb, id)| mb.link(id).map(|l| (mb, l)));
            match link {
                Some((mb, link)) => {
                    q.push(link.joint.coords()[self.axis[j] as usize] + self.rest[j]);
                    qd.push(mb.joint_velocity(link).get(0).copied().unwrap_or(0.0));
                }
                None => {
                    q.push(self.rest[j]);
                    qd.push(0.0);
                }
            }
        }
    }

    /// Lab pose of a hand body.
    pub fn body_pose(&self, body: usize) -> Pose {
        self.to_lab(*self.physics.bodies[self.hand_bodies[body]].position())
    }

    /// The convex parts of an object with their lab poses.
    pub fn object_parts(&self, i: usize) -> impl Iterator<Item = (Pose, &SharedShape)> + '_ {
        self.object_colliders[i]
            .iter()
            .filter_map(|&c| self.physics.colliders.get(c))
            .map(|c| (self.to_lab(*c.position()), c.shared_shape()))
    }

    /// Lab pose of the palm body.
    pub fn palm_pose(&self) -> Pose {
        self.body_pose(0)
    }

    /// Lab pose of an object.
    pub fn object_pose(&self, i: usize) -> Pose {
        self.to_lab(*self.physics.bodies[self.objects[i]].position())
    }

    /// Every contact point between the hand and any object, in this step, with force (lab frame).
    pub fn hand_contacts(&self, out: &mut Vec<HandContact>) {
        out.clear();
        let dt = self.physics.integration_parameters.dt;
        for (oi, cols) in self.object_colliders.iter().enumerate() {
            for &oc in cols {
                for pair in self.physics.narrow_phase.contact_pairs_with(oc) {
                    let (c1, c2) = (pair.collider1, pair.collider2);
                    let other = if c1 == oc { c2 } else { c1 };
                    let Some(other_col) = self.physics.colliders.get(other) else {
                        continue;
                    };
                    let Owner::Hand(body) = Owner::decode(other_col.user_data) else {
                        continue;
                    };
                    let Some(col1) = self.physics.colliders.get(c1) else {
                        continue;
                    };
                    // The manifold normal points from collider 1 to collider 2: into the object
                    // when the object is collider 2.
                    let sign = if c2 == oc { 1.0 } else { -1.0 };
                    for m in pair.manifolds() {
                        for p in &m.points {
                            if p.dist > 0.0 && p.data.impulse <= 0.0 {
                                continue;
                            }
                            let on_1 = col1.position().transform_point(p.local_p1);
                            let normal = m.data.normal * sign;
                            let point = if c1 == oc { on_1 } else { on_1 + m.data.normal * p.dist };
                            out.push(HandContact {
                                body,
                                object: oi,
                                point: self.point_to_lab(point),
                                normal: self.tilt * normal,
                                force: p.data.impulse / dt,
                                depth: (-p.dist).max(0.0),
                            });
                        }
                    }
                }
            }
        }
    }

    /// The hand bodies among `contacts`, each once, in index order.
    pub fn touching_bodies(contacts: &[HandContact]) -> Vec<usize> {
        let mut bodies: Vec<usize> = contacts.iter().map(|c| c.body).collect();
        bodies.sort_unstable();
        bodies.dedup();
        bodies
    }

    /// One contact per touching hand body: the force-weighted point and unit normal of its
    /// contacts with force, their total force and deepest penetration.
    pub fn link_contacts(contacts: &[HandContact]) -> Vec<HandContact> {
        let mut links: Vec<HandContact> = Vec::new();
        for c in contacts.iter().filter(|c| c.force > 0.0) {
            let l = match links.iter().position(|l| l.body == c.body) {
                Some(i) => &mut links[i],
                None => {
                    links.push(HandContact {
                        point: Vector::ZERO,
                        normal: Vector::ZERO,
                        force: 0.0,
                        depth: 0.0,
                        ..*c
                    });
                    links.last_mut().expect("just pushed")
                }
            };
            l.point += c.point * c.force;
            l.normal += c.normal * c.force;
            l.force += c.force;
            l.depth = l.depth.max(c.depth);
        }
        for l in &mut links {
            l.point /= l.force;
            l.normal = l.normal.normalize_or_zero();
        }
        links
    }

    /// True when any collider of the hand touches anything (object or support) with a
    /// non-separated contact: what a guarded move stops on.
    pub fn hand_touches_anything(&self) -> bool {
        self.hand_touches(|_| true)
    }

    /// True when any collider of the hand touches an object (what a re-pose must not start from).
    pub fn hand_touches_objects(&self) -> bool {
        self.hand_touches(|o| matches!(o, Owner::Object(_)))
    }

    /// True when any collider of the hand touches the support (table, ground, basket walls): what
    /// a move that may push objects must still stop on, since the support's contacts with the
    /// fixed palm are detected but not solved.
    pub fn hand_touches_support(&self) -> bool {
        self.hand_touches(|o| o == Owner::Support)
    }

    /// True when any hand collider has a non-separated contact with a collider whose owner
    /// passes `partner`.
    fn hand_touches(&self, partner: impl Fn(Owner) -> bool) -> bool {
        self.hand_bodies.iter().any(|&h| {
            self.physics.bodies[h].colliders().iter().any(|&c| {
                self.physics.narrow_phase.contact_pairs_with(c).any(|pair| {
                    let other = if pair.collider1 == c {
                        pair.collider2
                    } else {
                        pair.collider1
                    };
                    let wanted = self
                        .physics
                        .colliders
                        .get(other)
                        .is_some_and(|o| partner(Owner::decode(o.user_data)));
                    wanted && pair.manifolds().iter().any(|m| m.points.iter().any(|p| p.dist <= 0.0))
                })
            })
        })
    }

    /// A description of a physics blow-up, if one happened: NaN, runaway speed, deep penetration.
    pub fn divergence(&self, max_speed: f32, max_depth: f32) -> Option<String> {
        for (h, rb) in self.physics.bodies.iter() {
            let p = rb.position();
            if !p.translation.is_finite() || !p.rotation.is_finite() || !rb.linvel().is_finite() {
                return Some(format!("body {:?} has a NaN or infinite state", h.into_raw_parts()));
            }
            if rb.linvel().length() > max_speed {
                return Some(format!("a body moves at {:.1} m/s", rb.linvel().length()));
            }
        }
        for pair in self.physics.narrow_phase.contact_pairs() {
            let deepest = pair
                .manifolds()
                .iter()
                .flat_map(|m| m.points.iter())
                .map(|p| -p.dist)
                .fold(0.0f32, f32::max);
            if deepest > max_depth {
                // Contact manifolds between some convex shapes (a cylinder against a box or a
                // convex hull) can report a point centimetres deep for one step while the shapes
                // barely overlap; only a penetration the exact query confirms is a blow-up.
                let (c1, c2) = (pair.collider1, pair.collider2);
                let depth = match (self.physics.colliders.get(c1), self.physics.colliders.get(c2)) {
                    (Some(a), Some(b)) => exact_depth(a.position(), a.shape(), b.position(), b.shape()),
                    _ => None,
                }
                .unwrap_or(deepest);
                if depth > max_depth {
                    let who =
                        |c: ColliderHandle| match self.physics.colliders.get(c).map(|c| Owner::decode(c.user_data)) {
                            Some(Owner::Hand(b)) => format!("hand body {b}"),
                            Some(Owner::Object(i)) => format!("object {i}"),
                            Some(Owner::Support) => "the support".to_string(),
                            None => "a removed collider".to_string(),
                        };
                    return Some(format!(
                        "penetration of {:.1} mm between {} and {}",
                        depth * 1000.0,
                        who(pair.collider1),
                        who(pair.collider2)
                    ));
                }
            }
        }
        None
    }
}

/// The penetration depth of two shapes by parry's exact contact query (0 when they are apart),
/// or `None` when it cannot say: the pair is unsupported, or the query found no contact although
/// the shapes intersect (its EPA step gives up on some deep, degenerate overlaps).
fn exact_depth(pos1: &Pose, g1: &dyn Shape, pos2: &Pose, g2: &dyn Shape) -> Option<f32> {
    use rapier3d::parry::query;
    match query::contact(pos1, g1, pos2, g2, 0.0).ok()? {
        Some(c) => Some((-c.dist).max(0.0)),
        None if query::intersection_test(pos1, g1, pos2, g2).ok()?.intersecting => None,
        None => Some(0.0),
    }
}

fn build_support(pw: &mut PhysicsWorld, s: &SupportSpec) -> RigidBodyHandle {
    let groups = InteractionGroups::new(SUPPORT_GROUP, HAND_GROUP | OBJECT_GROUP, InteractionTestMode::And);
    let body = pw.bodies.insert(RigidBodyBuilder::kinematic_position_based().build());
    let mut add = |half: Vector, center: Vector| {
        let col = ColliderBuilder::cuboid(half.x, half.y, half.z)
            .translation(center)
            .friction(s.friction)
            .collision_groups(groups)
            // The palm and locked links are fixed bodies: without this, Rapier makes no contacts
            // between them and the (kinematic) support, and a guarded approach would not stop
            // when the palm meets the table. Such contacts are detected, not solved.
            .active_collision_types(ActiveCollisionTypes::default() | ActiveCollisionTypes::KINEMATIC_FIXED)
            .user_data(Owner::Support.encode())
            .build();
        pw.colliders.insert_with_parent(col, body, &mut pw.bodies);
    };
    let t = 0.05; // slab thickness
    match s.kind {
        SupportKind::Ground => add(Vector::new(5.0, 5.0, t), Vector::new(0.0, 0.0, s.height - t)),
        SupportKind::Table => add(
            Vector::new(s.size[0] / 2.0, s.size[1] / 2.0, t),
            Vector::new(0.0, 0.0, s.height - t),
        ),
        SupportKind::Basket => {
            let (hx, hy, h) = (s.size[0] / 2.0, s.size[1] / 2.0, s.wall_height);
            let w = 0.005;
            add(Vector::new(5.0, 5.0, t), Vector::new(0.0, 0.0, s.height - t));
            add(
                Vector::new(w, hy, h / 2.0),
                Vector::new(hx + w, 0.0, s.height + h / 2.0),
            );
            add(
                Vector::new(w, hy, h / 2.0),
                Vector::new(-hx - w, 0.0, s.height + h / 2.0),
            );
            add(
                Vector::new(hx + 2.0 * w, w, h / 2.0),
                Vector::new(0.0, hy + w, s.height + h / 2.0),
            );
            add(
                Vector::new(hx + 2.0 * w, w, h / 2.0),
                Vector::new(0.0, -hy - w, s.height + h / 2.0),
            );
        }
    }
    body
}

/// The multibody group of each joint: each joint on a fixed body starts a group (numbered
/// densely in joint order), and deeper joints inherit their chain's group.
fn chain_groups(hand: &HandModel, fixed: &[bool]) -> Vec<usize> {
    let mut group = vec![0; hand.joints.len()];
    let mut next = 0;
    for (i, j) in hand.joints.iter().enumerate() {
        group[i] = if fixed[j.parent_body] {
            next += 1;
            next - 1
        } else {
            group[hand.bodies[j.parent_body]
                .parent_joint
                .expect("a non-root body has a parent joint")]
        };
    }
    group
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::builtin_hand;

    #[test]
    fn preshape_locks_cover_preshape_joints_and_their_mimic_followers() {
        let hand = builtin_hand("barrett").unwrap();
        let preshape: Vec<f32> = hand.actuators.iter().map(|_| 0.5).collect();
        let locks = preshape_locks(&hand, &preshape, true);
        let s1 = hand.joint_index("f1_spread").unwrap();
        let s2 = hand.joint_index("f2_spread").unwrap();
        let m = hand.joints[s2].mimic.expect("the second spread joint is a mimic");
        assert_eq!(m.leader, s1);
        assert_eq!(locks[s1], Some(0.5));
        assert_eq!(locks[s2], Some(m.multiplier * 0.5 + m.offset));
        let locked = locks.iter().filter(|l| l.is_some()).count();
        assert_eq!(locked, 2, "only the spread joints: {locks:?}");
        assert!(preshape_locks(&hand, &preshape, false).iter().all(Option::is_none));
    }

    #[test]
    fn preshape_locks_stay_within_joint_limits() {
        let hand = builtin_hand("barrett").unwrap();
        let s1 = hand.joint_index("f1_spread").unwrap();
        let [_, hi] = hand.joints[s1].limits.expect("the spread joint has limits");
        let preshape: Vec<f32> = hand.actuators.iter().map(|_| hi + 1.0).collect();
        assert_eq!(preshape_locks(&hand, &preshape, true)[s1], Some(hi));
    }

    #[test]
    fn the_fixed_palm_touches_the_moving_support() {
        let hand = builtin_hand("barrett").unwrap();
        let support = SupportSpec::default();
        // Approach along +z: the fingers point up and the back of the palm is the lowest part.
        let start = Pose::from_translation(Vector::new(0.0, 0.0, 0.3));
        let locks = vec![None; hand.joints.len()];
        let mut w = World::build(&hand, &[], &support, &PhysicsSpec::default(), start, &locks);
        let palm_colliders = w.physics.bodies[w.hand_bodies[0]].colliders().to_vec();
        let palm_low = palm_colliders
            .iter()
            .map(|&c| w.physics.colliders[c].compute_aabb().mins.z)
            .fold(f32::MAX, f32::min);
        let palm_touches = |w: &World| {
            palm_colliders.iter().any(|&c| {
                w.physics
                    .narrow_phase
                    .contact_pairs_with(c)
                    .any(|p| p.manifolds().iter().any(|m| m.points.iter().any(|q| q.dist <= 0.0)))
            })
        };
        w.step();
        assert!(!palm_touches(&w) && !w.hand_touches_anything());
        // Lower the hand until the palm is 2 mm into the ground.
        w.set_hand_displacement(Vector::new(0.0, 0.0, support.height - palm_low - 0.002));
        w.step();
        w.step();
        assert!(
            palm_touches(&w),
            "no contact between the fixed palm and the kinematic ground"
        );
        assert!(w.hand_touches_anything());
    }

    #[test]
    fn exact_depth_measures_overlap_and_separation() {
        let a = Cuboid::new(Vector::new(0.05, 0.05, 0.05));
        let b = Cuboid::new(Vector::new(0.05, 0.05, 0.05));
        let at = |x: f32| Pose::from_translation(Vector::new(x, 0.0, 0.0));
        // Boxes 10 cm wide with centres 7 cm apart overlap by 3 cm.
        let d = exact_depth(&at(0.0), &a, &at(0.07), &b).unwrap();
        assert!((d - 0.03).abs() < 1e-4, "{d}");
        assert_eq!(exact_depth(&at(0.0), &a, &at(0.2), &b), Some(0.0));
    }
}
