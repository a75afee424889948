//! A first hand profile drafted from a URDF's kinematic tree and collision geometry: what
//! `grasplab profile draft` writes. Every guess is made from the hand at rest and said in a
//! comment of the file, so a user can check and correct it:
//!
//! - the palm is the root link; the fingers are the chains of moving joints from it to each leaf;
//! - two kinds of hand: fingers that oppose each other across the palm (the Barrett, a gripper,
//!   the ARMAR-like hand), whose tips close at an axis along the fingers, and fingers that stand
//!   along the palm and wrap towards its face (the Allegro, the LEAP), whose hinges all turn
//!   their tips the same way into the larger side of their ranges; whichever describes the hinges
//!   better at rest wins;
//! - opposing: the approach is the palm box's face axis nearest the fingers' mean direction, the
//!   palm centre on that face midway between the outermost tips, and a joint closes in the
//!   direction that turns its fingertip towards the approach axis (ratio -1 when that is its
//!   negative direction); wrapping: the approach is the face axis the tips turn to, the palm
//!   centre on that face midway between the outermost finger bases, and a joint closes into the
//!   larger side of its range;
//! - a hinge about an axis along the approach moves the tip around the palm (a spread), and one
//!   whose axis points at its fingertip twists the finger about its length (the Allegro's first
//!   joints): either is a pre-shape, held at its rest value; mimic followers follow their leader
//!   and get no actuator;
//! - the roll axis is the direction along which the fingertips lie farthest apart across the palm;
//! - pads sit on the face of each distal and middle link that leads when the finger closes, and on
//!   the palm's face, with taxels on a pitch fitted to the face.

use std::fmt::Write as _;
use std::path::Path;

use rapier3d::math::{Pose, Vector};

use super::hand::{JointKind, joint_motion};
use super::urdf::Kinematics;
use crate::error::{Error, Result};

/// Torque given to a closing joint whose URDF states no effort (N m, or N for a prismatic one).
const DEFAULT_TORQUE: f32 = 1.0;
/// Largest torque a drafted revolute closing joint gets, N m: the Barrett's motors give 1.5-2,
/// the LEAP's 0.95; the Allegro's URDF states 15 on every joint.
const MAX_FINGER_TORQUE: f32 = 3.0;
/// Closing speed of a drafted revolute actuator, rad/s (the built-in profiles' 1.5).
const REVOLUTE_SPEED: f32 = 1.5;
/// Closing speed of a drafted prismatic actuator, m/s.
const PRISMATIC_SPEED: f32 = 0.05;
/// A joint closes when at least this share of its fingertip's motion points towards the
/// approach axis; below, it moves the tip around the palm (a spread: a pre-shape).
const CLOSING_SHARE: f32 = 0.3;
/// A hinge whose axis is within about 45 degrees of the approach is a spread (a pre-shape).
const SPREAD_AXIS: f32 = 0.7;
/// A hinge whose axis points within about 30 degrees of its fingertip (seen from the joint)
/// twists the finger about its length and cannot close it (the Allegro's first finger joints):
/// a pre-shape.
const TWIST_AXIS: f32 = 0.87;
/// Fingertip taxel pitch aimed at, m (about a human fingertip's and the Barrett's 5 mm).
const FINGER_PITCH: f32 = 0.005;
/// Palm taxel pitch aimed at, m.
const PALM_PITCH: f32 = 0.011;
/// Share of a face's extent the taxel grid covers (edges are rounded on real links).
const GRID_COVER: f32 = 0.8;

/// Box of a body's colliders in its own frame: (centre, half extents); `None` without colliders.
/// For the root body only one link's colliders count, the first link with any: other links fused
/// into it by fixed joints (the Barrett's third knuckle) are not the palm.
fn body_box(kin: &Kinematics, body: usize) -> Option<(Vector, Vector)> {
    let b = &kin.bodies()[body];
    // The first of the body's links that has colliders (a root link is often a bare frame).
    let own = kin
        .links()
        .iter()
        .enumerate()
        .filter(|(_, l)| l.body == body)
        .map(|(i, _)| i)
        .find(|&i| b.colliders.iter().any(|c| c.link == i));
    let mut boxes = b
        .colliders
        .iter()
        .filter(|c| body != 0 || Some(c.link) == own)
        .map(|c| c.shape.compute_aabb(&c.x_bc));
    let first = boxes.next()?;
    let (mut lo, mut hi) = (first.mins, first.maxs);
    for a in boxes {
        lo = lo.min(a.mins);
        hi = hi.max(a.maxs);
    }
    Some(((lo + hi) / 2.0, (hi - lo) / 2.0))
}

/// Every body's pose in the root body's frame with every joint at rest.
fn rest_poses(kin: &Kinematics) -> Vec<Pose> {
    let mut poses = vec![Pose::IDENTITY; kin.bodies().len()];
    for j in kin.joints() {
        poses[j.child_body] = poses[j.parent_body] * j.x_pj * joint_motion(j.kind, j.axis, j.rest);
    }
    poses
}

/// The unit axis of a box (±x, ±y, ±z) closest to `dir`.
fn nearest_axis(dir: Vector) -> Vector {
    let axes = [Vector::X, Vector::Y, Vector::Z];
    let (i, _) = axes
        .iter()
        .enumerate()
        .map(|(i, a)| (i, dir.dot(*a).abs()))
        .fold((0, -1.0), |best, x| if x.1 > best.1 { x } else { best });
    axes[i] * dir.dot(axes[i]).signum()
}

/// `v`'s component along the box axis `axis` (a unit ±x/y/z), as a positive length.
fn along(v: Vector, axis: Vector) -> f32 {
    v.dot(axis).abs()
}

/// One moving joint as the draft sees it.
struct DraftJoint {
    index: usize,
    /// Closing ratio sign (+1 or -1), or `None` for a pre-shape joint.
    closes: Option<f32>,
    /// Share of the tip's motion towards the approach axis.
    share: f32,
    tip: String,
}

/// A pad on one face of a body's box: (link name, centre and normal and row axis in the link
/// frame, rows, cols, taxel size, pitch).
struct DraftPad {
    name: String,
    link: String,
    xyz: Vector,
    normal: Vector,
    row_axis: Vector,
    rows: usize,
    cols: usize,
    pitch: [f32; 2],
    why: String,
}

/// A grid fitted to a face of extents `long` x `short` (m) at about `pitch`.
fn grid(long: f32, short: f32, pitch: f32) -> (usize, usize, [f32; 2]) {
    let fit = |len: f32| ((len * GRID_COVER / pitch).floor() as usize).max(1);
    let (rows, cols) = (fit(long), fit(short));
    (
        rows,
        cols,
        [long * GRID_COVER / rows as f32, short * GRID_COVER / cols as f32],
    )
}

/// The first link of `body` and its frame in the body frame.
fn body_link(kin: &Kinematics, body: usize) -> (String, Pose) {
    let l = kin
        .links()
        .iter()
        .find(|l| l.body == body)
        .expect("every body has its first link");
    (l.name.clone(), l.x_bl)
}

/// A pad on the face of `body`'s box whose outward normal (root frame) points most along
/// `towards` (root frame).
fn face_pad(
    kin: &Kinematics,
    poses: &[Pose],
    body: usize,
    towards: Vector,
    pitch: f32,
    why: String,
) -> Option<DraftPad> {
    let (centre, half) = body_box(kin, body)?;
    let r = poses[body].rotation;
    let local = nearest_axis(r.inverse() * towards);
    let others: Vec<Vector> = [Vector::X, Vector::Y, Vector::Z]
        .into_iter()
        .filter(|a| a.dot(local).abs() < 0.5)
        .collect();
    let (mut long, mut short) = (others[0], others[1]);
    if along(half, short) > along(half, long) {
        std::mem::swap(&mut long, &mut short);
    }
    let face = centre + local * along(half, local);
    let name = format!("{}_pad", body_link(kin, body).0);
    let extent = [2.0 * along(half, long), 2.0 * along(half, short)];
    Some(pad_on(kin, body, name, [face, local, long], extent, pitch, why))
}

/// A pad on `body` centred at `at[0]` with outward normal `at[1]` and rows along `at[2]` (body
/// frame), its grid fitted to a face of `extent` (along the rows, across) at about `pitch`; the
/// pad is given in the body's first link's frame.
fn pad_on(
    kin: &Kinematics,
    body: usize,
    name: String,
    at: [Vector; 3],
    extent: [f32; 2],
    pitch: f32,
    why: String,
) -> DraftPad {
    let (rows, cols, pitch) = grid(extent[0], extent[1], pitch);
    let (link, x_bl) = body_link(kin, body);
    let x_lb = x_bl.inverse();
    DraftPad {
        name,
        link,
        xyz: x_lb * at[0],
        normal: x_lb.rotation * at[1],
        row_axis: x_lb.rotation * at[2],
        rows,
        cols,
        pitch,
        why,
    }
}

fn fmt3(v: Vector) -> String {
    let c = |x: f32| {
        let x = if x.abs() < 5e-7 { 0.0 } else { x };
        format!("{x:.4}")
    };
    format!("[{}, {}, {}]", c(v.x), c(v.y), c(v.z))
}

/// Draft a profile for the hand of `kin` (parsed from `urdf`, under `root_link` when given): the
/// TOML text, with comments saying what was guessed and from what. An error when the tree has no
/// moving joint or the palm no collision geometry.
pub fn draft_profile(kin: &Kinematics, urdf: &Path, root_link: Option<&str>) -> Result<String> {
    let bad = |what: String| Error::invalid(urdf, "robot", what);
    let joints = kin.joints();
    if joints.is_empty() {
        return Err(bad(
            "no moving joint: nothing to close (is the root link the hand's?)".into()
        ));
    }
    let poses = rest_poses(kin);
    let (palm_centre_box, palm_half) =
        body_box(kin, 0).ok_or_else(|| bad("the root link has no collision geometry: no palm to draft".into()))?;

    // Leaves: bodies no joint starts from. Each ends a finger; its tip is its box centre.
    let has_child: Vec<bool> = (0..kin.bodies().len())
        .map(|b| joints.iter().any(|j| j.parent_body == b))
        .collect();
    let leaves: Vec<usize> = (1..kin.bodies().len()).filter(|&b| !has_child[b]).collect();
    let tip_of = |b: usize| poses[b] * body_box(kin, b).map_or(Vector::ZERO, |(c, _)| c);
    let mean_tip = leaves.iter().map(|&b| tip_of(b)).sum::<Vector>() / leaves.len().max(1) as f32;

    // The chain of joints from the root to each body, and the first fingertip below a joint.
    let parent_joint = |b: usize| joints.iter().position(|j| j.child_body == b);
    let chain = |mut b: usize| {
        let mut c = Vec::new();
        while let Some(j) = parent_joint(b) {
            c.push(j);
            b = joints[j].parent_body;
        }
        c.reverse();
        c
    };
    let leaf_below = |ji: usize| leaves.iter().copied().find(|&l| chain(l).contains(&ji));
    // Where joint `ji` moves the point `p` (root frame) at rest, per unit of its coordinate.
    // A joint's origin and axis at rest, root frame.
    let frame_of = |ji: usize| {
        let j = &joints[ji];
        let x_j = poses[j.parent_body] * j.x_pj;
        (x_j.translation, x_j.rotation * j.axis)
    };
    let motion_of = |ji: usize, p: Vector| {
        let (origin, axis) = frame_of(ji);
        match joints[ji].kind {
            JointKind::Prismatic => axis,
            _ => axis.cross(p - origin),
        }
    };
    // The side of its range a joint has more room on from rest: hands rest open and close into
    // the larger side (+1 or -1); `None` without limits.
    let roomier = |ji: usize| {
        let j = &joints[ji];
        let [lo, hi] = j.limits?;
        let (down, up) = (j.rest - lo, hi - j.rest);
        (down.max(up) > 1e-6).then_some(if up >= down { 1.0 } else { -1.0 })
    };

    // A hand whose hinges all turn their tips the same way, into the larger side of their
    // ranges, wraps its fingers towards the palm's face (the Allegro, the LEAP): it approaches
    // with that face. Otherwise its fingers oppose each other across the palm (the Barrett, a
    // gripper) and it approaches with their tips.
    let (mut agree, mut counted) = (Vector::ZERO, 0);
    for (ji, j) in joints.iter().enumerate() {
        if j.kind == JointKind::Prismatic {
            continue;
        }
        let (Some(leaf), Some(side)) = (leaf_below(ji), roomier(ji)) else {
            continue;
        };
        let m = motion_of(ji, tip_of(leaf));
        if m.length() > 1e-9 {
            agree += m.normalize() * side;
            counted += 1;
        }
    }
    // The palm centre for an approach: on the palm's face; for opposing fingers midway between
    // the outermost fingertips across it, where an object closed on by all of them sits.
    let palm_point = |approach: Vector, wraps: bool| {
        let face = palm_centre_box + approach * along(palm_half, approach);
        let across_palm = |v: Vector| v - approach * v.dot(approach);
        // Opposing fingers: midway between the outermost tips; wrapping ones: midway between
        // the outermost finger bases (where each chain leaves the palm), which the curled
        // fingers and the thumb close around.
        let point = |b: usize| {
            if wraps {
                chain(b).first().map_or(tip_of(b), |&j| frame_of(j).0)
            } else {
                tip_of(b)
            }
        };
        let (mut lo, mut hi) = (Vector::splat(f32::MAX), Vector::splat(f32::MIN));
        for &b in &leaves {
            let p = across_palm(point(b) - face);
            (lo, hi) = (lo.min(p), hi.max(p));
        }
        if leaves.is_empty() {
            face
        } else {
            face + across_palm((lo + hi) / 2.0)
        }
    };
    // How much of a joint's tip motion at rest points at the approach axis (signed).
    let radial_share = |ji: usize, approach: Vector, palm_face: Vector| {
        let Some(leaf) = leaf_below(ji) else {
            return 0.0;
        };
        let tip = tip_of(leaf);
        let motion = motion_of(ji, tip);
        let r = tip - palm_face;
        let inward = -(r - approach * r.dot(approach));
        if motion.length() > 1e-9 && inward.length() > 1e-9 {
            motion.normalize().dot(inward.normalize())
        } else {
            0.0
        }
    };
    // How nearly a hinge's axis points at its fingertip: 1 for a twist about the finger's length.
    let twist = |ji: usize| {
        let j = &joints[ji];
        let Some(leaf) = leaf_below(ji) else {
            return 0.0;
        };
        let (origin, axis) = frame_of(ji);
        let to_tip = tip_of(leaf) - origin;
        if j.kind == JointKind::Prismatic || to_tip.length() < 1e-6 {
            return 0.0;
        }
        axis.dot(to_tip.normalize()).abs()
    };
    let is_twist = |ji: usize| twist(ji) > TWIST_AXIS;
    let is_spread = |ji: usize, approach: Vector| {
        let axis = frame_of(ji).1;
        joints[ji].kind != JointKind::Prismatic && axis.dot(approach).abs() > SPREAD_AXIS
    };
    // Opposing fingers point along the approach and close straight at its axis; how well they
    // do is the mean share of their tips' motion that points at it.
    let opposing = nearest_axis(mean_tip - palm_centre_box);
    let opposing_face = palm_point(opposing, false);
    let flexing: Vec<usize> = (0..joints.len())
        .filter(|&ji| leaf_below(ji).is_some() && !is_spread(ji, opposing))
        .collect();
    let oppose_score = flexing
        .iter()
        .map(|&ji| radial_share(ji, opposing, opposing_face).abs())
        .sum::<f32>()
        / flexing.len().max(1) as f32;
    let wrap_score = agree.length() / counted.max(1) as f32;
    let wraps = counted >= 3 && wrap_score > oppose_score;
    let approach = if wraps { nearest_axis(agree) } else { opposing };
    let palm_face = palm_point(approach, wraps);

    // Each joint judged by the fingertip farthest down its chain (the first leaf below it).
    let mut drafted = Vec::new();
    for ji in 0..joints.len() {
        let Some(leaf) = leaf_below(ji) else {
            continue;
        };
        let share = if wraps {
            // Wrapping fingers close towards the palm's side.
            let m = motion_of(ji, tip_of(leaf));
            if m.length() > 1e-9 {
                m.normalize().dot(approach)
            } else {
                0.0
            }
        } else {
            radial_share(ji, approach, palm_face)
        };
        // A hinge about an axis along the approach swings the finger around the palm, never
        // towards it: a spread, whatever the tip's offset makes of `share`. A wrapping hand's
        // joints close into the larger side of their ranges (a thumb's turn moves its tip across
        // the palm, not towards it, yet it closes).
        // A twist about the finger's length moves the tip around its own axis: no closing either.
        let closes = match (is_spread(ji, approach) || is_twist(ji), wraps, roomier(ji)) {
            (true, _, _) => None,
            (false, true, Some(side)) => Some(side),
            _ => (share.abs() >= CLOSING_SHARE).then_some(share.signum()),
        };
        drafted.push(DraftJoint {
            index: ji,
            closes,
            share,
            tip: body_link(kin, leaf).0,
        });
    }

    // Roll axis: the principal direction of the tips across the palm plane.
    let across: Vec<Vector> = leaves
        .iter()
        .map(|&b| {
            let r = tip_of(b) - palm_face;
            r - approach * r.dot(approach)
        })
        .collect();
    let (u, v) = {
        let a = nearest_axis(if approach.x.abs() > 0.5 { Vector::Y } else { Vector::X });
        (a, approach.cross(a))
    };
    let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
    for r in &across {
        let (x, y) = (r.dot(u), r.dot(v));
        (suu, suv, svv) = (suu + x * x, suv + x * y, svv + y * y);
    }
    let angle = 0.5 * (2.0 * suv).atan2(suu - svv);
    let roll = nearest_axis(u * angle.cos() + v * angle.sin());

    // Pads: distal (leaf) and middle bodies of each finger, faces leading the close; the palm face.
    let mut pads = Vec::new();
    let mut padded = Vec::new();
    let closing: Vec<&DraftJoint> = drafted.iter().filter(|d| d.closes.is_some()).collect();
    for &leaf in &leaves {
        let c = chain(leaf);
        let mut bodies = vec![leaf];
        if c.len() >= 2 {
            bodies.push(joints[c[c.len() - 1]].parent_body);
        }
        for b in bodies {
            if b == 0 || padded.contains(&b) {
                continue;
            }
            padded.push(b);
            // Where the body's centre goes when every closing joint above it closes.
            let centre = poses[b] * body_box(kin, b).map_or(Vector::ZERO, |(c, _)| c);
            let mut towards = Vector::ZERO;
            for d in closing.iter().filter(|d| chain(b).contains(&d.index)) {
                towards += motion_of(d.index, centre) * d.closes.unwrap_or(0.0);
            }
            if towards.length() < 1e-9 {
                continue;
            }
            let role = if b == leaf { "distal" } else { "middle" };
            let why = format!("the {role} link, its face that leads when the finger closes");
            if let Some(p) = face_pad(kin, &poses, b, towards.normalize(), FINGER_PITCH, why) {
                pads.push(p);
            }
        }
    }
    // The palm pad: its face towards the object, rows along the roll axis.
    {
        let long = roll;
        let short = approach.cross(roll);
        pads.push(pad_on(
            kin,
            0,
            "palm".into(),
            [palm_face, approach, long],
            [2.0 * along(palm_half, long), 2.0 * along(palm_half, short)],
            PALM_PITCH,
            "the palm's face towards the fingers, rows along the roll axis".into(),
        ));
    }

    // The file.
    let (palm_link, x_bl) = body_link(kin, 0);
    let x_lb = x_bl.inverse();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Hand profile drafted by `grasplab profile draft` from {} (robot '{}').",
        urdf.file_name()
            .map_or_else(|| urdf.display().to_string(), |f| f.to_string_lossy().into_owned()),
        kin.robot_name()
    );
    let _ = writeln!(
        t,
        "# Every value below is a guess from the hand at rest; check them before trusting a result."
    );
    let _ = writeln!(t, "name = {:?}", kin.robot_name());
    let _ = writeln!(
        t,
        "description = \"{}: {} moving joints, {} fingers (drafted)\"",
        kin.robot_name(),
        joints.len(),
        leaves.len()
    );
    if let Some(root) = root_link {
        let _ = writeln!(t, "root_link = {root:?}");
    }
    let _ = writeln!(t, "# The root link, where the wrist holds the hand.");
    let _ = writeln!(t, "palm_link = {palm_link:?}");
    if wraps {
        let _ = writeln!(
            t,
            "# The fingers wrap: their hinges turn the tips the same way, into the larger side of their ranges ({:.0} % agreement), more than they point at any axis along the fingers ({:.0} %); the approach is the palm box's face axis nearest that way.",
            100.0 * wrap_score,
            100.0 * oppose_score
        );
    } else {
        let _ = writeln!(
            t,
            "# The fingers oppose each other: their tips close at an axis along the fingers ({:.0} % of their motion), more than they turn the same way ({:.0} %); the approach is the palm box's face axis nearest the fingertips' mean direction from the palm's centre.",
            100.0 * oppose_score,
            100.0 * wrap_score
        );
    }
    let _ = writeln!(t, "approach = {}", fmt3(x_lb.rotation * approach));
    if wraps {
        let _ = writeln!(
            t,
            "# On that face, midway between the outermost finger bases across it."
        );
    } else {
        let _ = writeln!(t, "# On that face, midway between the outermost fingertips across it.");
    }
    let _ = writeln!(t, "palm_center = {}", fmt3(x_lb * palm_face));
    let _ = writeln!(
        t,
        "# The direction along which the fingertips lie farthest apart across the palm."
    );
    let _ = writeln!(t, "roll_axis = {}", fmt3(x_lb.rotation * roll));
    let preshape: Vec<&DraftJoint> = drafted.iter().filter(|d| d.closes.is_none()).collect();
    let selected: Vec<String> = preshape
        .iter()
        .filter(|d| joints[d.index].mimic.is_none())
        .map(|d| format!("{:?}", joints[d.index].name))
        .collect();
    let _ = writeln!(t, "selected_dofs = [{}]", selected.join(", "));
    for d in &drafted {
        let j = &joints[d.index];
        let _ = writeln!(t);
        if let Some(m) = j.mimic {
            let _ = writeln!(
                t,
                "# '{}' follows '{}' (URDF mimic): no actuator of its own.",
                j.name, joints[m.leader].name
            );
            continue;
        }
        let prismatic = j.kind == JointKind::Prismatic;
        match d.closes {
            Some(sign) => {
                let capped;
                let (torque, from) = if j.effort > MAX_FINGER_TORQUE && !prismatic {
                    capped = format!(
                        "the URDF's effort, {} N m, capped at {MAX_FINGER_TORQUE} N m (more than finger motors give; published URDFs carry placeholders)",
                        j.effort
                    );
                    (MAX_FINGER_TORQUE, capped.as_str())
                } else if j.effort > 0.0 {
                    (j.effort, "the URDF's effort")
                } else {
                    (DEFAULT_TORQUE, "a default: the URDF gives no effort")
                };
                let ratio = if sign > 0.0 { "" } else { " (so the ratio is -1)" };
                if wraps {
                    let _ = writeln!(
                        t,
                        "# Closes into the larger side of its range{ratio}, moving fingertip '{}'; torque from {from}.",
                        d.tip
                    );
                } else {
                    let _ = writeln!(
                        t,
                        "# Closes: {:.0} % of the motion of fingertip '{}' at rest points {} the approach axis{ratio}; torque from {from}.",
                        100.0 * d.share.abs(),
                        d.tip,
                        if sign > 0.0 { "towards" } else { "away from" }
                    );
                }
                let _ = writeln!(t, "[[actuators]]");
                let _ = writeln!(t, "name = {:?}", j.name);
                let _ = writeln!(t, "joints = [{:?}]", j.name);
                if sign < 0.0 {
                    let _ = writeln!(t, "ratios = [-1.0]");
                }
                let _ = writeln!(t, "torque = {torque}");
                let _ = writeln!(
                    t,
                    "speed = {}",
                    if prismatic { PRISMATIC_SPEED } else { REVOLUTE_SPEED }
                );
            }
            None => {
                let range = j.limits.unwrap_or([j.rest, j.rest]);
                if is_twist(d.index) {
                    let _ = writeln!(
                        t,
                        "# Pre-shape: its axis points at fingertip '{}' ({:.0} degrees off), so it twists the finger about its length and cannot close it; held at its rest value.",
                        d.tip,
                        twist(d.index).clamp(0.0, 1.0).acos().to_degrees()
                    );
                } else {
                    let _ = writeln!(
                        t,
                        "# Pre-shape: it swings fingertip '{}' around the palm (its axis near the approach, or {:.0} % of the tip's motion towards the approach axis); held at its rest value.",
                        d.tip,
                        100.0 * d.share.abs()
                    );
                }
                let _ = writeln!(t, "[[actuators]]");
                let _ = writeln!(t, "name = {:?}", j.name);
                let _ = writeln!(t, "role = \"preshape\"");
                let _ = writeln!(t, "joints = [{:?}]", j.name);
                let torque = if j.effort > 0.0 { j.effort } else { DEFAULT_TORQUE };
                let _ = writeln!(t, "torque = {torque}");
                let _ = writeln!(t, "preshape = {}", j.rest);
                let _ = writeln!(t, "preshape_range = [{}, {}]", range[0], range[1]);
            }
        }
    }
    for p in &pads {
        let _ = writeln!(t);
        let _ = writeln!(
            t,
            "# Pad on {}: {} x {} taxels covering {:.0} % of the face.",
            p.why,
            p.rows,
            p.cols,
            100.0 * GRID_COVER
        );
        let _ = writeln!(t, "[[pads]]");
        let _ = writeln!(t, "name = {:?}", p.name);
        let _ = writeln!(t, "link = {:?}", p.link);
        let _ = writeln!(t, "xyz = {}", fmt3(p.xyz));
        let _ = writeln!(t, "normal = {}", fmt3(p.normal));
        let _ = writeln!(t, "row_axis = {}", fmt3(p.row_axis));
        let _ = writeln!(t, "rows = {}", p.rows);
        let _ = writeln!(t, "cols = {}", p.cols);
        let size = [p.pitch[0] * 0.9, p.pitch[1] * 0.9];
        let _ = writeln!(t, "taxel_size = [{:.4}, {:.4}]", size[0], size[1]);
        let _ = writeln!(t, "pitch = [{:.4}, {:.4}]", p.pitch[0], p.pitch[1]);
    }
    Ok(t)
}
