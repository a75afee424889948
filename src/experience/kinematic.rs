//! Kinematic closing, as GraspIt's auto-grasp does it: the object stays put, and each closing
//! actuator turns its joints until one of the links it moves touches the object (or the support),
//! with parry distance queries. No forces, no time steps: what the planner and Algorithm 1 need
//! thousands of times per second. The tactile readings of the closed grasp come from the
//! simulation's skin model (ray-cast gaps, foam indentation, kernel), each touching link pressing
//! its pad with a nominal force.

use parry3d::query;
use parry3d::shape::{Cuboid, SharedShape};
use rapier3d::math::{Pose, Vector};

use super::record::RecordContact;
use crate::assess::contact_quality;
use crate::model::hand::ActuatorRole;
use crate::model::{HandModel, ObjectModel};
use crate::quality::{Contact, QualityResult};
use crate::sim::world::{hand_body_poses, preshape_locks};
use crate::tactile::SkinLayout;
use crate::tactile::pressure::{Scratch, gaps, pad_pressures};
use crate::tactile::raycast::FastPart;

/// Settings of the kinematic closing.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KinematicParams {
    /// A link stops once it is this close to the object, m.
    pub touch_tolerance: f32,
    /// A link within this distance of the object at the end counts as a contact, m.
    pub contact_distance: f32,
    /// The normal force on each pad a touching link presses on, N. A kinematic grasp's taxel
    /// readings are the simulation's skin model under it: ray-cast gaps, the foam indentation
    /// that carries the force, the foam kernel, the sensor's saturation and dead zone. 10 N is
    /// about the median fingertip-pad force at the end of the Barrett's dynamic close; the
    /// taxels it lights barely depend on it (5, 10 and 20 N light 10.2, 10.3 and 10.4 per
    /// bottle-m grasp of the agreement measurement). 0 selects the band model below, which databases built before this
    /// model used (their settings lack the field and read as 0).
    #[serde(default)]
    pub pad_force: f32,
    /// The band model (when `pad_force` is 0): taxels whose gap to the object is below this are
    /// activated, m.
    pub taxel_band: f32,
    /// Friction of the hand's skin (combined with the object's as the simulation does: the mean).
    pub hand_friction: f32,
    /// Treat the plane z = 0 of the object frame as a table the hand cannot pass through.
    pub support: bool,
}

impl Default for KinematicParams {
    fn default() -> Self {
        KinematicParams {
            touch_tolerance: 1e-4,
            contact_distance: 5e-4,
            pad_force: 10.0,
            taxel_band: 1e-3,
            hand_friction: 1.0,
            support: false,
        }
    }
}

/// The object (and table) a hand closes on, prepared once: its parts in the object frame.
pub struct Target<'a> {
    /// The object.
    pub object: &'a ObjectModel,
    /// Its parts prepared for the skin's ray casts.
    fast: Vec<FastPart>,
    /// The table top as a thick slab under z = 0, when there is one.
    support: Option<(Pose, SharedShape)>,
}

impl<'a> Target<'a> {
    /// Prepare an object; `support` adds the table under z = 0.
    pub fn new(object: &'a ObjectModel, support: bool) -> Self {
        Target {
            object,
            fast: object.parts.iter().map(|p| FastPart::new(&p.shape)).collect(),
            support: support.then(|| {
                (
                    Pose::from_translation(Vector::new(0.0, 0.0, -0.05)),
                    SharedShape::new(Cuboid::new(Vector::new(2.0, 2.0, 0.05))),
                )
            }),
        }
    }
}

/// One hand body's contact with the object, object frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkTouch {
    /// Hand body index.
    pub body: usize,
    /// Contact point (midway between the closest points).
    pub point: Vector,
    /// Unit normal into the object.
    pub normal: Vector,
    /// Signed distance, m (negative: penetrating).
    pub distance: f32,
}

/// A kinematically closed grasp.
#[derive(Clone, Debug)]
pub struct KinematicGrasp {
    /// Every joint's coordinate at the end.
    pub joints: Vec<f32>,
    /// One contact per hand body that touches the object.
    pub links: Vec<LinkTouch>,
    /// Every taxel's reading, kPa: the foam pressure of an indentation of the taxel band.
    pub taxels: Vec<f32>,
    /// The activated taxels, palm frame.
    pub contacts: Vec<RecordContact>,
}

/// Why a hand cannot close at a pose.
#[derive(Clone, Debug, PartialEq)]
pub enum Blocked {
    /// The open hand already penetrates the object or the table.
    Penetrating {
        /// The hand body.
        body: usize,
        /// How deep, m.
        depth: f32,
    },
}

/// Signed distance between two shapes, capped at `cap` (m) when farther, with the contact
/// (closest points and normal) when within `cap`. parry's `contact` with a large prediction
/// can overestimate the separation of some convex pairs, so separation comes from `distance`
/// (GJK) and `contact` only gives the penetration depth and the witness points.
fn signed_distance(
    x1: &Pose,
    s1: &SharedShape,
    x2: &Pose,
    s2: &SharedShape,
    cap: f32,
) -> (f32, Option<query::Contact>) {
    let d = query::distance(x1, &**s1, x2, &**s2).map_or(cap, |d| d.distance);
    if d >= cap {
        return (cap, None);
    }
    match query::contact(x1, &**s1, x2, &**s2, d + 1e-4) {
        Ok(Some(c)) if d == 0.0 => (c.dist, Some(c)),
        Ok(Some(c)) => (d, Some(c)),
        _ => (d, None),
    }
}

/// [`signed_distance`] without the contact: the same value, but the contact query (a second
/// GJK run) only where the shapes touch and the penetration depth is needed. The closing and
/// the approach ask for clearances thousands of times per grasp and never use the witnesses.
fn separation(x1: &Pose, s1: &SharedShape, x2: &Pose, s2: &SharedShape, cap: f32) -> f32 {
    let d = query::distance(x1, &**s1, x2, &**s2).map_or(cap, |d| d.distance);
    if d >= cap {
        return cap;
    }
    if d > 0.0 {
        return d;
    }
    match query::contact(x1, &**s1, x2, &**s2, d + 1e-4) {
        Ok(Some(c)) => c.dist,
        _ => d,
    }
}

/// The hand's joints, bodies and skin, ready to close on targets.
pub struct KinematicHand<'a> {
    /// The hand.
    pub hand: &'a HandModel,
    /// Its skin.
    pub layout: &'a SkinLayout,
    /// Closing actuators: their joints (with ratios), followers, and the bodies they move.
    chains: Vec<Chain>,
    /// Bounding sphere of each collider of each body: centre in the body frame, radius.
    spheres: Vec<Vec<(Vector, f32)>>,
}

/// What one closing actuator moves.
struct Chain {
    /// Driven joints and their closing ratios.
    joints: Vec<(usize, f32)>,
    /// Mimic followers of driven joints: (follower, leader).
    followers: Vec<(usize, usize)>,
    /// Bodies that move when the actuator turns.
    bodies: Vec<usize>,
}

impl<'a> KinematicHand<'a> {
    /// Prepare a hand.
    pub fn new(hand: &'a HandModel, layout: &'a SkinLayout) -> Self {
        let parent_joint: Vec<Option<usize>> = hand.bodies.iter().map(|b| b.parent_joint).collect();
        let chains = hand
            .actuators
            .iter()
            .filter(|a| a.role == ActuatorRole::Close)
            .map(|a| {
                let driven: Vec<usize> = a.joints.iter().map(|&(j, _)| j).collect();
                let followers: Vec<(usize, usize)> = hand
                    .joints
                    .iter()
                    .enumerate()
                    .filter_map(|(fi, j)| j.mimic.filter(|m| driven.contains(&m.leader)).map(|m| (fi, m.leader)))
                    .collect();
                let moving = |j: usize| driven.contains(&j) || followers.iter().any(|&(f, _)| f == j);
                // A body moves when any joint on its path to the root is driven by the actuator.
                let bodies = (0..hand.bodies.len())
                    .filter(|&b| {
                        let mut body = b;
                        while let Some(j) = parent_joint[body] {
                            if moving(j) {
                                return true;
                            }
                            body = hand.joints[j].parent_body;
                        }
                        false
                    })
                    .collect();
                Chain {
                    joints: a.joints.clone(),
                    followers,
                    bodies,
                }
            })
            .collect();
        let spheres = hand
            .bodies
            .iter()
            .map(|b| {
                b.colliders
                    .iter()
                    .map(|c| {
                        let bs = c.shape.compute_local_bounding_sphere();
                        (c.x_bc.transform_point(bs.center), bs.radius)
                    })
                    .collect()
            })
            .collect();
        KinematicHand {
            hand,
            layout,
            chains,
            spheres,
        }
    }

    /// The joints at rest with the pre-shape actuators at `preshape` (one value per actuator).
    pub fn open_joints(&self, preshape: &[f32]) -> Vec<f32> {
        let locks = preshape_locks(self.hand, preshape, true);
        self.hand
            .joints
            .iter()
            .zip(&locks)
            .map(|(j, l)| l.unwrap_or(j.rest))
            .collect()
    }

    /// Least signed distance from `bodies` (all when `None`) to the object and the table.
    fn clearance(&self, target: &Target, poses: &[Pose], bodies: Option<&[usize]>, cap: f32) -> (f32, usize) {
        // Every collider-part pair with its bounding-sphere lower bound, nearest first: the
        // exact distances of the nearest pairs shrink the bound that prunes the rest.
        let mut pairs: Vec<(f32, usize, usize, usize)> = Vec::new();
        let mut best = (cap, usize::MAX);
        let mut check = |b: usize| {
            for (ci, (c, &(centre_b, r))) in self.hand.bodies[b].colliders.iter().zip(&self.spheres[b]).enumerate() {
                let centre = poses[b].transform_point(centre_b);
                for (pi, fast) in target.fast.iter().enumerate() {
                    let p = &target.object.parts[pi];
                    let lower = (p.pose.transform_point(fast.center) - centre).length() - fast.radius - r;
                    if lower < cap {
                        pairs.push((lower, b, ci, pi));
                    }
                }
                // (Once the table is penetrated no other table distance can lower the result.)
                if let Some((x_os, shape)) = target.support.as_ref().filter(|_| best.0 >= 0.0) {
                    let x_oc = poses[b] * c.x_bc;
                    let d = separation(&x_oc, &c.shape, x_os, shape, best.0);
                    if d < best.0 {
                        best = (d, b);
                    }
                }
            }
        };
        match bodies {
            Some(list) => list.iter().for_each(|&b| check(b)),
            None => (0..self.hand.bodies.len()).for_each(check),
        }
        let order = |a: &(f32, usize, usize, usize), b: &(f32, usize, usize, usize)| {
            a.0.total_cmp(&b.0).then((a.1, a.2, a.3).cmp(&(b.1, b.2, b.3)))
        };
        // Measures a pair unless its bound shows it cannot lower the result, and says whether the
        // pairs after it (bounds no smaller) still can: not once a penetration is found, since a
        // distance is never below a negative cap.
        let measure = |&(lower, b, ci, pi): &(f32, usize, usize, usize), best: &mut (f32, usize)| {
            if lower >= best.0 {
                return false;
            }
            let c = &self.hand.bodies[b].colliders[ci];
            let p = &target.object.parts[pi];
            let d = separation(&(poses[b] * c.x_bc), &c.shape, &p.pose, &p.shape, best.0);
            if d < best.0 {
                *best = (d, b);
            }
            best.0 >= 0.0
        };
        // The nearest pair by its bound first; then only the pairs whose bound is below what it
        // measured need sorting (a whole hand has a hundred or so pairs, and a clearance measures
        // about fifteen): the same pairs in the same order as sorting them all.
        let Some(first) = pairs.iter().min_by(|a, b| order(a, b)).copied() else {
            return best;
        };
        if !measure(&first, &mut best) {
            return best;
        }
        pairs.retain(|p| p.0 < best.0 && order(p, &first).is_gt());
        pairs.sort_unstable_by(order);
        for pair in &pairs {
            if !measure(pair, &mut best) {
                break;
            }
        }
        best
    }

    /// Close the hand with the palm frame at `x_o_palm` (object frame) and the pre-shape
    /// actuators at `preshape`: each closing actuator turns until a link it moves is within the
    /// touch tolerance of the object or the table, or its joints reach their limits.
    pub fn close(
        &self,
        target: &Target,
        x_o_palm: Pose,
        preshape: &[f32],
        params: &KinematicParams,
    ) -> Result<KinematicGrasp, Blocked> {
        self.close_open(target, x_o_palm, preshape, None, params)
    }

    /// [`KinematicHand::approach`], then [`KinematicHand::close`] where it stopped: the same
    /// results, without measuring the open hand's clearance twice (the approach's last
    /// measurement is the pose the close starts from).
    pub fn approach_and_close(
        &self,
        target: &Target,
        x_o_goal: Pose,
        preshape: &[f32],
        reach: f32,
        params: &KinematicParams,
    ) -> Option<(Pose, Result<KinematicGrasp, Blocked>)> {
        let (x, open) = self.approach_measured(target, x_o_goal, preshape, reach, params)?;
        Some((x, self.close_open(target, x, preshape, Some(open), params)))
    }

    /// [`KinematicHand::close`], given the open hand's clearance `open` where it is already known.
    fn close_open(
        &self,
        target: &Target,
        x_o_palm: Pose,
        preshape: &[f32],
        open: Option<(f32, usize)>,
        params: &KinematicParams,
    ) -> Result<KinematicGrasp, Blocked> {
        let mut q = self.open_joints(preshape);
        let mut poses = Vec::new();
        hand_body_poses(self.hand, x_o_palm, &q, &mut poses);
        let (d, body) = open.unwrap_or_else(|| self.clearance(target, &poses, None, 1.0));
        if d < -params.touch_tolerance {
            return Err(Blocked::Penetrating { body, depth: -d });
        }
        for chain in &self.chains {
            self.close_chain(chain, target, x_o_palm, &mut q, &mut poses, params);
        }
        hand_body_poses(self.hand, x_o_palm, &q, &mut poses);
        Ok(self.grasp_at(target, x_o_palm, q, &poses, params))
    }

    /// A guarded approach of the open hand toward `x_o_goal` along its approach axis (palm z):
    /// from `reach` (m) behind the goal forward, stopping at the goal or at the first touch of
    /// the object or the table, as GraspIt's approach does. `None` when the hand is blocked even
    /// at the far end.
    pub fn approach(
        &self,
        target: &Target,
        x_o_goal: Pose,
        preshape: &[f32],
        reach: f32,
        params: &KinematicParams,
    ) -> Option<Pose> {
        self.approach_measured(target, x_o_goal, preshape, reach, params)
            .map(|(x, _)| x)
    }

    /// [`KinematicHand::approach`] with the open hand's clearance where it stopped.
    fn approach_measured(
        &self,
        target: &Target,
        x_o_goal: Pose,
        preshape: &[f32],
        reach: f32,
        params: &KinematicParams,
    ) -> Option<(Pose, (f32, usize))> {
        let q = self.open_joints(preshape);
        let dir = x_o_goal.rotation * Vector::Z;
        let mut poses = Vec::new();
        let mut clearance_at = |back: f32| {
            let x = Pose::from_parts(x_o_goal.translation - dir * back, x_o_goal.rotation);
            hand_body_poses(self.hand, x, &q, &mut poses);
            (self.clearance(target, &poses, None, 1.0), x)
        };
        let mut back = reach;
        let (mut c, mut x) = clearance_at(back);
        if c.0 < 0.0 {
            return None;
        }
        // Conservative advancement: a rigid translation moves every point at unit speed.
        for _ in 0..100 {
            if c.0 <= params.touch_tolerance || back <= 0.0 {
                break;
            }
            let clear = (back, x, c);
            back = (back - 0.9 * c.0.max(params.touch_tolerance)).max(0.0);
            (c, x) = clearance_at(back);
            if c.0 < 0.0 {
                // parry's distance can overestimate a separation slightly, so a step may end
                // inside: bisect back to the touch, as a guarded move stops on contact.
                let (mut inside, mut outside) = (back, clear);
                for _ in 0..30 {
                    let mid = 0.5 * (inside + outside.0);
                    let (cm, xm) = clearance_at(mid);
                    if cm.0 >= 0.0 {
                        outside = (mid, xm, cm);
                        if cm.0 <= params.touch_tolerance {
                            break;
                        }
                    } else {
                        inside = mid;
                    }
                }
                return Some((outside.1, outside.2));
            }
        }
        Some((x, c))
    }

    /// Joint coordinates with the chain's actuator at `t` past the open joints `q0`.
    fn chain_joints(&self, chain: &Chain, q0: &[f32], t: f32, q: &mut [f32]) {
        let clamp = |j: usize, v: f32| self.hand.joints[j].limits.map_or(v, |[lo, hi]| v.clamp(lo, hi));
        for &(j, ratio) in &chain.joints {
            q[j] = clamp(j, q0[j] + ratio * t);
        }
        for &(f, leader) in &chain.followers {
            if let Some(m) = self.hand.joints[f].mimic {
                q[f] = clamp(f, m.follow(q[leader]));
            }
        }
    }

    /// The actuator value at which every driven joint sits at a limit (infinite without limits).
    fn chain_end(&self, chain: &Chain, q0: &[f32]) -> f32 {
        chain
            .joints
            .iter()
            .map(|&(j, ratio)| {
                match self.hand.joints[j].limits {
                    Some([_, hi]) if ratio > 0.0 => (hi - q0[j]) / ratio,
                    Some([lo, _]) if ratio < 0.0 => (lo - q0[j]) / ratio,
                    _ => f32::INFINITY,
                }
                .max(0.0)
            })
            .fold(0.0f32, f32::max)
            .min(100.0)
    }

    /// Fastest any point of the chain's bodies moves per unit of actuator value (m per rad):
    /// each joint's rate times the farthest its downstream colliders reach from its axis.
    fn chain_speed(&self, chain: &Chain, poses: &[Pose]) -> f32 {
        let joint_reach = |j: usize| -> f32 {
            let jm = &self.hand.joints[j];
            let origin = poses[jm.parent_body] * jm.x_pj;
            chain
                .bodies
                .iter()
                .flat_map(|&b| {
                    self.hand.bodies[b]
                        .colliders
                        .iter()
                        .zip(&self.spheres[b])
                        .map(move |(_, &(centre_b, r))| {
                            (poses[b].translation - origin.translation).length() + (r + centre_b.length())
                        })
                })
                .fold(0.0f32, f32::max)
        };
        let rate = |j: usize| -> f32 {
            let jm = &self.hand.joints[j];
            match jm.kind {
                crate::model::hand::JointKind::Prismatic => 1.0,
                _ => joint_reach(j),
            }
        };
        let mut v = 0.0;
        for &(j, ratio) in &chain.joints {
            v += ratio.abs() * rate(j);
        }
        for &(f, leader) in &chain.followers {
            let ratio = chain
                .joints
                .iter()
                .find(|&&(j, _)| j == leader)
                .map_or(0.0, |&(_, r)| r);
            let m = self.hand.joints[f].mimic.map_or(0.0, |m| m.multiplier);
            v += (ratio * m).abs() * rate(f);
        }
        v.max(1e-6)
    }

    /// Turn one actuator until its links touch: conservative advancement (a step never longer
    /// than the clearance over the fastest point's speed), then bisection on an overshoot.
    fn close_chain(
        &self,
        chain: &Chain,
        target: &Target,
        x_o_palm: Pose,
        q: &mut [f32],
        poses: &mut Vec<Pose>,
        params: &KinematicParams,
    ) {
        let q0 = q.to_vec();
        let end = self.chain_end(chain, &q0);
        let tol = params.touch_tolerance;
        let at = |t: f32, q: &mut [f32], poses: &mut Vec<Pose>| -> f32 {
            self.chain_joints(chain, &q0, t, q);
            hand_body_poses(self.hand, x_o_palm, q, poses);
            self.clearance(target, poses, Some(&chain.bodies), 1.0).0
        };
        let mut t = 0.0f32;
        let mut d = at(t, q, poses);
        let mut guard = 0;
        while d > tol && t < end && guard < 200 {
            guard += 1;
            let speed = self.chain_speed(chain, poses);
            let step = (0.9 * d / speed).max(1e-4).min(end - t);
            let next = t + step;
            let dn = at(next, q, poses);
            if dn >= 0.0 {
                (t, d) = (next, dn);
                continue;
            }
            // Overshot into the object: bisect between the clear t and the penetrating next.
            let (mut lo, mut hi) = (t, next);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                let dm = at(mid, q, poses);
                if dm >= 0.0 {
                    lo = mid;
                    if dm <= tol {
                        break;
                    }
                } else {
                    hi = mid;
                }
            }
            t = lo;
            break;
        }
        self.chain_joints(chain, &q0, t, q);
    }

    /// The grasp at joints `q`: link contacts, taxel readings and taxel contacts.
    fn grasp_at(
        &self,
        target: &Target,
        x_o_palm: Pose,
        q: Vec<f32>,
        poses: &[Pose],
        params: &KinematicParams,
    ) -> KinematicGrasp {
        // One contact per body with the object (not the table): its closest pair.
        let mut links: Vec<LinkTouch> = Vec::new();
        for (b, body) in self.hand.bodies.iter().enumerate() {
            let mut best: Option<LinkTouch> = None;
            for (c, &(centre_b, r)) in body.colliders.iter().zip(&self.spheres[b]) {
                let x_oc = poses[b] * c.x_bc;
                let centre = poses[b].transform_point(centre_b);
                for (p, fast) in target.object.parts.iter().zip(&target.fast) {
                    // Bounding spheres farther apart than a contact cannot touch.
                    if (p.pose.transform_point(fast.center) - centre).length() - fast.radius - r
                        > params.contact_distance
                    {
                        continue;
                    }
                    let (d, k) = signed_distance(&x_oc, &c.shape, &p.pose, &p.shape, params.contact_distance);
                    if let Some(k) = k
                        && d <= params.contact_distance
                        && best.is_none_or(|x| d < x.distance)
                    {
                        best = Some(LinkTouch {
                            body: b,
                            point: (k.point1 + k.point2) * 0.5,
                            normal: k.normal1,
                            distance: d,
                        });
                    }
                }
            }
            links.extend(best);
        }

        // The skin: the simulation's pressure model, each pad a link touches on pressed with
        // the nominal force (or, for older databases, a band of gaps).
        let skin = &self.hand.skin;
        let (thickness, stiffness) = (skin.thickness as f32, skin.stiffness as f32);
        let (saturation, dead_zone) = (skin.saturation_kpa as f32, skin.dead_zone_kpa as f32);
        let parts: Vec<(Pose, &FastPart)> = target
            .object
            .parts
            .iter()
            .map(|p| p.pose)
            .zip(target.fast.iter())
            .collect();
        let pads = &self.layout.pads;
        let x_o_pad = |pi: usize| poses[pads[pi].body] * pads[pi].x_bp;
        let mut pressed = vec![false; pads.len()];
        for l in &links {
            if let Some(pi) = self.layout.pressed_pad(l.body, l.point, thickness, x_o_pad) {
                pressed[pi] = true;
            }
        }
        let mut taxels = vec![0.0f32; self.layout.taxel_count];
        let mut contacts = Vec::new();
        let mut scratch = Scratch::default();
        let mut g = Vec::new();
        let x_palm_o = x_o_palm.inverse();
        for (pi, pad) in pads.iter().enumerate() {
            let x_o_pad = x_o_pad(pi);
            let readings = &mut taxels[pad.address..pad.address + pad.size()];
            if params.pad_force > 0.0 {
                if !pressed[pi] {
                    continue;
                }
                pad_pressures(
                    pad,
                    &x_o_pad,
                    &parts,
                    params.pad_force,
                    thickness,
                    stiffness,
                    skin.kernel,
                    &mut scratch,
                    readings,
                );
                // The sensor's saturation and dead zone (no noise: a plan is deterministic).
                for v in readings.iter_mut() {
                    *v = v.clamp(0.0, saturation);
                    if *v < dead_zone {
                        *v = 0.0;
                    }
                }
            } else {
                gaps(pad, &x_o_pad, &parts, thickness, &mut g);
                for (v, &gap) in readings.iter_mut().zip(&g) {
                    if gap < params.taxel_band {
                        *v = (stiffness * (params.taxel_band - gap) / 1000.0).min(saturation);
                    }
                }
            }
            let x_palm_pad = x_palm_o * x_o_pad;
            let n = x_palm_pad.rotation * Vector::Z;
            for (t, _) in pad.taxels.iter().zip(readings.iter()).filter(|(_, v)| **v > 0.0) {
                contacts.push(RecordContact {
                    position: x_palm_pad.transform_point(t.center).to_array(),
                    normal: n.to_array(),
                });
            }
        }
        KinematicGrasp {
            joints: q,
            links,
            taxels,
            contacts,
        }
    }
}

/// Ferrari-Canny quality of a kinematic grasp: one unit contact per touching link, the object's
/// centre of mass and maximum radius, the friction combined as the simulation combines it.
pub fn kinematic_quality(
    object: &ObjectModel,
    grasp: &KinematicGrasp,
    params: &KinematicParams,
    volume: bool,
) -> QualityResult {
    let f64s = |v: Vector| [v.x as f64, v.y as f64, v.z as f64];
    let contacts: Vec<Contact> = grasp
        .links
        .iter()
        .map(|l| Contact::new(f64s(l.point), f64s(l.normal)))
        .collect();
    contact_quality(object, object.center_of_mass(), contacts, params.hand_friction, volume)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::builtin_hand;
    use crate::model::generated;
    use crate::sim::sampler::palm_pose;
    use crate::sim::world::hand_lowest_z;

    /// The hand's least signed distance to the object at joints `q`.
    fn gap(k: &KinematicHand, t: &Target, x: Pose, q: &[f32]) -> f32 {
        let mut poses = Vec::new();
        hand_body_poses(k.hand, x, q, &mut poses);
        k.clearance(t, &poses, None, 1.0).0
    }

    /// The Barrett's kinematic hand, the generated `object` and the default pre-shape, for `test`.
    fn with_barrett(object: &str, test: impl FnOnce(&KinematicHand, &ObjectModel, &[f32])) {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let k = KinematicHand::new(&hand, &layout);
        let obj = generated::build(object).unwrap();
        let pre: Vec<f32> = hand.actuators.iter().map(|a| a.preshape).collect();
        test(&k, &obj, &pre);
    }

    /// The Barrett over bottle-m (no table) at its default pre-shape, approached guarded from
    /// above toward palm depth `depth` with `params`: `test` gets the hand, the target, the palm
    /// frame where the approach stopped and the pre-shape.
    fn from_above(depth: f32, params: &KinematicParams, test: impl FnOnce(&KinematicHand, &Target, Pose, &[f32])) {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let k = KinematicHand::new(&hand, &layout);
        let obj = generated::build("bottle-m").unwrap();
        let t = Target::new(&obj, false);
        let pre: Vec<f32> = hand.actuators.iter().map(|a| a.preshape).collect();
        let goal = palm_pose(&obj, Pose::IDENTITY, [0.0, 0.0, 0.0], depth, Vector::ZERO);
        let x = k
            .approach(&t, goal, &pre, 0.4, params)
            .expect("the approach is clear far back");
        test(&k, &t, x, &pre);
    }

    /// The object's parts as the skin's ray casts take them.
    fn cast_parts<'t>(t: &'t Target) -> Vec<(Pose, &'t FastPart)> {
        t.object.parts.iter().map(|p| p.pose).zip(&t.fast).collect()
    }

    /// `separation` is `signed_distance`'s value, apart and penetrating, under any cap: boxes
    /// (the Barrett's links) against each kind of part the generated objects are made of.
    #[test]
    fn separation_is_the_signed_distance_without_the_contact() {
        use rand::{RngExt, SeedableRng};
        let hand = builtin_hand("barrett").unwrap();
        let link = &hand.bodies[2].colliders[0].shape;
        let mut parts: Vec<SharedShape> = Vec::new();
        for name in ["mug-m", "bottle-m", "hammer-m"] {
            parts.extend(generated::build(name).unwrap().parts.iter().map(|p| p.shape.clone()));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut apart, mut inside) = (0, 0);
        for shape in &parts {
            for _ in 0..40 {
                let mut coord = || rng.random_range(-0.06f32..0.06);
                let at = Vector::new(coord(), coord(), coord());
                let axis = Vector::new(coord(), coord(), coord()).normalize_or_zero();
                let x = Pose::from_parts(at, rapier3d::math::Rotation::from_scaled_axis(axis * 1.3));
                for cap in [1.0, 0.01, 0.0, -0.002] {
                    let want = signed_distance(&x, link, &Pose::IDENTITY, shape, cap).0;
                    let got = separation(&x, link, &Pose::IDENTITY, shape, cap);
                    assert_eq!(got.to_bits(), want.to_bits(), "cap {cap}: {got} against {want}");
                    if cap == 1.0 {
                        apart += (want > 0.0) as usize;
                        inside += (want < 0.0) as usize;
                    }
                }
            }
        }
        assert!(apart > 100 && inside > 100, "{apart} apart, {inside} penetrating");
    }

    /// The clearance as it was first written (every pair sorted by its bound, measured nearest
    /// first until the bound passes the best): the reference for the one that sorts less.
    fn clearance_by_full_sort(k: &KinematicHand, target: &Target, poses: &[Pose]) -> (f32, usize) {
        let mut pairs = Vec::new();
        let mut best = (1.0f32, usize::MAX);
        for (b, body) in k.hand.bodies.iter().enumerate() {
            for (ci, (c, &(centre_b, r))) in body.colliders.iter().zip(&k.spheres[b]).enumerate() {
                let centre = poses[b].transform_point(centre_b);
                for (pi, fast) in target.fast.iter().enumerate() {
                    let p = &target.object.parts[pi];
                    let lower = (p.pose.transform_point(fast.center) - centre).length() - fast.radius - r;
                    if lower < 1.0 {
                        pairs.push((lower, b, ci, pi));
                    }
                }
                if let Some((x_os, shape)) = &target.support {
                    let (d, _) = signed_distance(&(poses[b] * c.x_bc), &c.shape, x_os, shape, best.0);
                    if d < best.0 {
                        best = (d, b);
                    }
                }
            }
        }
        pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2, a.3).cmp(&(b.1, b.2, b.3))));
        for &(lower, b, ci, pi) in &pairs {
            if lower >= best.0 {
                break;
            }
            let c = &k.hand.bodies[b].colliders[ci];
            let p = &target.object.parts[pi];
            let (d, _) = signed_distance(&(poses[b] * c.x_bc), &c.shape, &p.pose, &p.shape, best.0);
            if d < best.0 {
                best = (d, b);
            }
        }
        best
    }

    /// The clearance equals the reference bit for bit, body included, with the hand apart from
    /// the mug, touching it and deep inside it (where the first penetration found decides), with
    /// and without the table, fingers open and curled.
    #[test]
    fn clearance_equals_measuring_every_pair_in_sorted_order() {
        use rand::{RngExt, SeedableRng};
        with_barrett("mug-m", |k, obj, _| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            let (mut apart, mut inside) = (0, 0);
            let mut poses = Vec::new();
            for support in [false, true] {
                let t = Target::new(obj, support);
                for _ in 0..150 {
                    let angles = [0.0..90.0, 0.0..360.0, 0.0..360.0].map(|r| rng.random_range(r));
                    let depth = rng.random_range(-0.2..0.05);
                    let x = palm_pose(obj, Pose::IDENTITY, angles, depth, Vector::ZERO);
                    let q: Vec<f32> = (k.hand.joints.iter())
                        .map(|j| j.limits.map_or(0.0, |[lo, hi]| rng.random_range(lo..=hi)))
                        .collect();
                    hand_body_poses(k.hand, x, &q, &mut poses);
                    let want = clearance_by_full_sort(k, &t, &poses);
                    let got = k.clearance(&t, &poses, None, 1.0);
                    assert_eq!(
                        (got.0.to_bits(), got.1),
                        (want.0.to_bits(), want.1),
                        "{got:?} against {want:?}"
                    );
                    apart += (want.0 > 0.0) as usize;
                    inside += (want.0 < 0.0) as usize;
                }
            }
            assert!(apart > 50 && inside > 50, "{apart} apart, {inside} penetrating");
        });
    }

    /// The approach and close in one call give what the two calls give, bit for bit: on the
    /// mug with and without the table, from many directions, including poses the close cannot
    /// leave and goals inside the object.
    #[test]
    fn approach_and_close_is_the_approach_then_the_close() {
        let params = KinematicParams::default();
        with_barrett("mug-m", |k, obj, pre| {
            let (mut closed, mut none) = (0, 0);
            for support in [false, true] {
                let t = Target::new(obj, support);
                for i in 0..24 {
                    let angles = [(i % 4) as f32 * 25.0, i as f32 * 47.0, i as f32 * 31.0];
                    let depth = (i % 5) as f32 * 0.01 - 0.02;
                    let goal = palm_pose(obj, Pose::IDENTITY, angles, depth, Vector::ZERO);
                    let reach = if i % 6 == 0 { 0.0 } else { 0.2 };
                    let both = k.approach_and_close(&t, goal, pre, reach, &params);
                    let apart = (k.approach(&t, goal, pre, reach, &params)).map(|x| (x, k.close(&t, x, pre, &params)));
                    assert_eq!(format!("{both:?}"), format!("{apart:?}"), "pose {i}, table {support}");
                    match both {
                        Some((_, Ok(_))) => closed += 1,
                        None => none += 1,
                        Some((_, Err(_))) => {}
                    }
                }
            }
            assert!(
                closed > 10 && none > 0,
                "{closed} closed, {none} blocked from the start"
            );
        });
    }

    #[test]
    fn taxels_read_the_simulations_skin_with_the_nominal_force_on_each_touched_pad() {
        let params = KinematicParams::default();
        from_above(0.01, &params, |k, t, x, pre| {
            let (hand, layout) = (k.hand, k.layout);
            let g = k.close(t, x, pre, &params).unwrap();
            let mut poses = Vec::new();
            hand_body_poses(hand, x, &g.joints, &mut poses);
            let x_o_pad = |i: usize| poses[layout.pads[i].body] * layout.pads[i].x_bp;
            let (thickness, stiffness) = (hand.skin.thickness as f32, hand.skin.stiffness as f32);
            let mut pressed = 0;
            for (pi, pad) in layout.pads.iter().enumerate() {
                let readings = &g.taxels[pad.address..pad.address + pad.size()];
                // The foam carries the pad's force: the readings (kPa) times the taxel areas.
                let carried: f32 = readings.iter().zip(&pad.taxels).map(|(v, t)| v * 1000.0 * t.area).sum();
                let touched = g
                    .links
                    .iter()
                    .any(|l| layout.pressed_pad(l.body, l.point, thickness, x_o_pad) == Some(pi));
                if !touched {
                    assert_eq!(carried, 0.0, "{} is not touched", pad.name);
                    continue;
                }
                pressed += 1;
                let force = params.pad_force;
                assert!((carried - force).abs() < 1e-3 * force, "{}: {carried} N", pad.name);
                // The simulation's pressures for that force, foam kernel included.
                let mut want = vec![0.0; pad.size()];
                let mut scratch = Scratch::default();
                let parts = cast_parts(t);
                let kernel = hand.skin.kernel;
                pad_pressures(
                    pad,
                    &x_o_pad(pi),
                    &parts,
                    force,
                    thickness,
                    stiffness,
                    kernel,
                    &mut scratch,
                    &mut want,
                );
                assert_eq!(readings, &want[..], "{}", pad.name);
            }
            assert!(pressed >= 2, "the close presses pads: {:?}", g.links);
            let lit = g.taxels.iter().filter(|&&v| v > 0.0).count();
            assert_eq!(g.contacts.len(), lit, "one contact per activated taxel");
        });
    }

    #[test]
    fn a_pad_near_the_object_reads_nothing_while_its_link_does_not_touch() {
        let params = KinematicParams::default();
        // The palm stops 2 mm above the bottle's cap: within a foam thickness, not touching.
        from_above(-0.002, &params, |k, t, x, pre| {
            let hand = k.hand;
            let g = k.close(t, x, pre, &params).unwrap();
            assert!(g.links.iter().all(|l| l.body != hand.palm_body), "{:?}", g.links);
            let pad = k.layout.pads.iter().find(|p| p.body == hand.palm_body).unwrap();
            let mut poses = Vec::new();
            hand_body_poses(hand, x, &g.joints, &mut poses);
            let (mut palm_gaps, thickness) = (Vec::new(), hand.skin.thickness as f32);
            gaps(
                pad,
                &(poses[pad.body] * pad.x_bp),
                &cast_parts(t),
                thickness,
                &mut palm_gaps,
            );
            assert!(
                palm_gaps.iter().any(|&d| d < thickness),
                "the palm is within reach: {palm_gaps:?}"
            );
            let readings = &g.taxels[pad.address..pad.address + pad.size()];
            assert!(readings.iter().all(|&v| v == 0.0), "{readings:?}");
        });
    }

    #[test]
    fn older_settings_without_a_pad_force_read_as_the_band_model() {
        let old = r#"{"touch_tolerance":0.0001,"contact_distance":0.0005,"taxel_band":0.001,"hand_friction":1.0,"support":false}"#;
        let band: KinematicParams = serde_json::from_str(old).unwrap();
        assert_eq!(band.pad_force, 0.0);
        assert_eq!(KinematicParams::default().pad_force, 10.0);
        // The band model lights fewer taxels of the same grasp (no force spread by the kernel).
        from_above(0.01, &band, |k, t, x, pre| {
            let by_band = k.close(t, x, pre, &band).unwrap();
            let by_skin = k.close(t, x, pre, &KinematicParams::default()).unwrap();
            assert_eq!(by_band.joints, by_skin.joints, "the skin model does not move the hand");
            let (nb, ns) = (by_band.contacts.len(), by_skin.contacts.len());
            assert!(nb < ns, "{nb} / {ns}");
        });
    }

    #[test]
    fn fingers_stop_touching_the_object_not_inside_it() {
        let params = KinematicParams::default();
        // A grasp from above: the guarded approach ends on the bottle, the close wraps its top.
        from_above(0.01, &params, |k, t, x, pre| {
            let d0 = gap(k, t, x, &k.open_joints(pre));
            assert!(
                (0.0..=params.touch_tolerance).contains(&d0),
                "the approach stops at the touch: {d0}"
            );
            let g = k.close(t, x, pre, &params).unwrap();
            let d = gap(k, t, x, &g.joints);
            assert!(d >= -params.touch_tolerance, "a link penetrates by {}", -d);
            // Each finger ends touching: three finger bodies (and the palm) in the contacts.
            let fingers = g.links.iter().filter(|l| l.body != k.hand.palm_body).count();
            assert!(fingers >= 3, "{:?}", g.links);
            assert!(g.links.iter().all(|l| l.distance <= params.contact_distance));
            assert!(!g.contacts.is_empty(), "some taxels touch");
            assert!(kinematic_quality(t.object, &g, &params, false).epsilon > 0.0);
        });
    }

    #[test]
    fn a_hand_that_starts_inside_the_object_is_blocked() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let k = KinematicHand::new(&hand, &layout);
        let obj = generated::build("bottle-m").unwrap();
        let t = Target::new(&obj, false);
        let pre: Vec<f32> = hand.actuators.iter().map(|a| a.preshape).collect();
        let inside = palm_pose(&obj, Pose::IDENTITY, [90.0, 0.0, 0.0], 0.03, Vector::ZERO);
        assert!(matches!(
            k.close(&t, inside, &pre, &KinematicParams::default()),
            Err(Blocked::Penetrating { .. })
        ));
    }

    #[test]
    fn the_table_stops_the_approach() {
        with_barrett("bottle-m", |k, obj, pre| {
            let params = KinematicParams::default();
            // From above, aimed far below the bottle's top: without a table the palm meets the
            // top; the fingers reach past it, so with the table beneath they can only stop higher
            // or at it.
            let goal = palm_pose(obj, Pose::IDENTITY, [0.0, 0.0, 0.0], 0.3, Vector::ZERO);
            let free = k.approach(&Target::new(obj, false), goal, pre, 0.6, &params).unwrap();
            let table = k.approach(&Target::new(obj, true), goal, pre, 0.6, &params).unwrap();
            assert!(table.translation.z >= free.translation.z - 1e-6);
            let lowest = hand_lowest_z(k.hand, table, &preshape_locks(k.hand, pre, true));
            assert!(
                lowest >= -params.touch_tolerance,
                "the hand goes {} m under the table",
                -lowest
            );
        });
    }
}
