//! Pre-grasp poses: sampled from families (top, tilted top, side, with roll variations) or
//! given relative to the object, from a per-trial random generator.

use rand::{Rng, RngExt};
use rapier3d::math::{Pose, Rotation, Vector};

use crate::model::geometry::frame_from_z_x;
use crate::model::hand::ActuatorRole;
use crate::model::scene::{GraspFamily, GraspSpec};
use crate::model::{HandModel, ObjectModel};

/// A chosen pre-grasp.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PreGrasp {
    /// The family it was drawn from (`explicit` when given).
    pub family: String,
    /// Approach angle from straight down, degrees.
    pub pitch_deg: f32,
    /// Approach azimuth, degrees.
    pub yaw_deg: f32,
    /// Roll about the approach, degrees.
    pub roll_deg: f32,
    /// Palm depth past the object's near surface, m.
    pub depth: f32,
    /// Pre-shape value per actuator (0 for closing actuators).
    pub preshape: Vec<f32>,
    /// The palm frame at the end of the approach, in the world.
    #[serde(skip)]
    pub x_w_palm: Pose,
}

/// Choose a pre-grasp for the object at `x_wo`.
pub fn sample(spec: &GraspSpec, hand: &HandModel, obj: &ObjectModel, x_wo: Pose, rng: &mut impl Rng) -> PreGrasp {
    let (family, pitch, yaw, roll, depth, mut preshape) = match &spec.explicit {
        Some(e) => {
            let pre: Vec<f32> = hand
                .actuators
                .iter()
                .map(|a| e.preshape.get(&a.name).copied().unwrap_or(a.preshape))
                .collect();
            ("explicit".to_string(), e.pitch_deg, e.yaw_deg, e.roll_deg, e.depth, pre)
        }
        None => {
            let family = match spec.family {
                GraspFamily::Mixed => {
                    [GraspFamily::Top, GraspFamily::TiltedTop, GraspFamily::Side][rng.random_range(0..3)]
                }
                f => f,
            };
            let roll = rng.random_range(spec.roll_deg[0]..=spec.roll_deg[1]);
            let (pitch, yaw, roll) = match family {
                GraspFamily::Top => (0.0, 0.0, roll),
                GraspFamily::TiltedTop => (
                    rng.random_range(spec.tilt_deg[0]..=spec.tilt_deg[1]),
                    rng.random_range(0.0..360.0),
                    roll,
                ),
                // Side grasps close horizontally: the closing direction (the profile's roll axis)
                // level, with a small variation.
                _ => (90.0, rng.random_range(0.0..360.0), (roll / 360.0 - 0.5) * 40.0),
            };
            let depth = spec.depth + rng.random_range(-1.0f32..=1.0) * spec.depth_jitter;
            let pre: Vec<f32> = hand.actuators.iter().map(|a| a.preshape).collect();
            let name = match family {
                GraspFamily::Top => "top",
                GraspFamily::TiltedTop => "tilted_top",
                _ => "side",
            };
            (name.to_string(), pitch, yaw, roll, depth, pre)
        }
    };
    // Pre-shape variation within each actuator's range.
    if spec.explicit.is_none() {
        for (a, v) in hand.actuators.iter().zip(preshape.iter_mut()) {
            if a.role == ActuatorRole::Preshape {
                let [lo, hi] = a.preshape_range;
                let jitter = rng.random_range(-1.0f32..=1.0) * spec.preshape_jitter * (hi - lo);
                *v = (*v + jitter).clamp(lo.min(hi), hi.max(lo));
            }
        }
    }
    let offset =
        Vector::new(rng.random_range(-1.0f32..=1.0), rng.random_range(-1.0f32..=1.0), 0.0) * spec.offset_jitter;

    // Approach direction: straight down tilted by pitch toward the azimuth.
    let (p, y, r) = (pitch.to_radians(), yaw.to_radians(), roll.to_radians());
    let horizontal = Vector::new(y.cos(), y.sin(), 0.0);
    let approach = (Vector::NEG_Z * p.cos() + horizontal * p.sin()).normalize();
    // Roll 0 puts the palm x axis along the horizontal reference perpendicular to the approach.
    let reference = if approach.cross(Vector::Z).length() < 1e-3 {
        Vector::X
    } else {
        Vector::Z.cross(approach)
    };
    let base = frame_from_z_x(approach, reference).unwrap_or(Rotation::IDENTITY);
    let rot = Rotation::from_axis_angle(approach, r) * base;

    // Aim at the centre of mass; stop `depth` past the object's surface toward the hand.
    let com_w = x_wo.transform_point(obj.center_of_mass());
    let rot_o = x_wo.rotation.inverse();
    let near = obj.support_distance(rot_o * -approach);
    let aim = com_w + rot * offset;
    let palm = aim - approach * (near - depth);
    PreGrasp {
        family,
        pitch_deg: pitch,
        yaw_deg: yaw,
        roll_deg: roll,
        depth,
        preshape,
        x_w_palm: Pose::from_parts(palm, rot),
    }
}
