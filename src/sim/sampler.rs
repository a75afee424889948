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

    let x_w_palm = palm_pose(obj, x_wo, [pitch, yaw, roll], depth, offset);
    PreGrasp {
        family,
        pitch_deg: pitch,
        yaw_deg: yaw,
        roll_deg: roll,
        depth,
        preshape,
        x_w_palm,
    }
}

/// The palm frame of a pre-grasp on the object at `x_wo`: the approach straight down tilted by
/// `pitch` (degrees from vertical) toward the azimuth `yaw`, rolled by `roll` about it, aimed at
/// the centre of mass (plus `offset` across the approach, palm frame), the palm centre `depth`
/// past the object's near surface (negative: short of it).
pub fn palm_pose(obj: &ObjectModel, x_wo: Pose, [pitch, yaw, roll]: [f32; 3], depth: f32, offset: Vector) -> Pose {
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
    Pose::from_parts(palm, rot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::{builtin_hand, resolve_object};
    use crate::model::scene::{ExplicitGrasp, ObjectSpec};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn draws(spec: &GraspSpec, seed: u64, n: usize) -> Vec<PreGrasp> {
        let hand = builtin_hand("barrett").unwrap();
        let obj = resolve_object(&ObjectSpec::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| sample(spec, &hand, &obj, Pose::IDENTITY, &mut rng))
            .collect()
    }

    fn approach(p: &PreGrasp) -> Vector {
        p.x_w_palm.rotation * Vector::Z
    }

    #[test]
    fn top_grasps_come_straight_down_with_any_roll() {
        let spec = GraspSpec::default();
        let d = draws(&spec, 3, 200);
        for p in &d {
            assert_eq!(p.family, "top");
            assert_eq!(p.pitch_deg, 0.0);
            assert!((approach(p) - Vector::NEG_Z).length() < 1e-5, "{:?}", approach(p));
        }
        // Rolls spread over the whole circle.
        let (lo, hi) = d
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.roll_deg), b.max(p.roll_deg)));
        assert!(lo < 20.0 && hi > 340.0, "rolls in [{lo}, {hi}]");
    }

    #[test]
    fn tilted_and_side_grasps_keep_their_angles() {
        let spec = GraspSpec {
            family: GraspFamily::TiltedTop,
            ..GraspSpec::default()
        };
        for p in draws(&spec, 4, 200) {
            assert_eq!(p.family, "tilted_top");
            assert!((15.0..=35.0).contains(&p.pitch_deg), "{}", p.pitch_deg);
            let down = approach(&p).dot(Vector::NEG_Z);
            assert!((down - p.pitch_deg.to_radians().cos()).abs() < 1e-4);
        }
        let spec = GraspSpec {
            family: GraspFamily::Side,
            ..GraspSpec::default()
        };
        for p in draws(&spec, 5, 200) {
            assert_eq!(p.family, "side");
            assert!(approach(&p).z.abs() < 1e-5, "side approaches are horizontal");
            assert!(
                p.roll_deg.abs() <= 20.0 + 1e-4,
                "closing direction level +/- 20: {}",
                p.roll_deg
            );
        }
    }

    #[test]
    fn mixed_draws_every_family() {
        let spec = GraspSpec {
            family: GraspFamily::Mixed,
            ..GraspSpec::default()
        };
        let d = draws(&spec, 6, 90);
        for f in ["top", "tilted_top", "side"] {
            let n = d.iter().filter(|p| p.family == f).count();
            assert!(n > 15, "{n} of 90 draws are {f}");
        }
    }

    #[test]
    fn jitter_stays_within_its_ranges() {
        let hand = builtin_hand("barrett").unwrap();
        let spread = hand
            .actuators
            .iter()
            .position(|a| a.role == ActuatorRole::Preshape)
            .unwrap();
        let a = &hand.actuators[spread];
        let spec = GraspSpec::default();
        let d = draws(&spec, 7, 300);
        let obj = resolve_object(&ObjectSpec::default()).unwrap();
        let band = spec.preshape_jitter * (a.preshape_range[1] - a.preshape_range[0]);
        let (mut depth_lo, mut depth_hi) = (f32::MAX, f32::MIN);
        for p in &d {
            assert!(
                (p.depth - spec.depth).abs() <= spec.depth_jitter + 1e-6,
                "depth {}",
                p.depth
            );
            depth_lo = depth_lo.min(p.depth);
            depth_hi = depth_hi.max(p.depth);
            let v = p.preshape[spread];
            assert!((v - a.preshape).abs() <= band + 1e-5, "spread {v}");
            // The aim point is off the axis by at most the offset jitter (per axis).
            let palm = p.x_w_palm.translation;
            assert!(palm.x.abs() <= spec.offset_jitter * 1.5 && palm.y.abs() <= spec.offset_jitter * 1.5);
            // From above, the palm stops `depth` past the top of the cylinder.
            assert!(
                (palm.z - (obj.height() - p.depth)).abs() < 1e-4,
                "{} vs {}",
                palm.z,
                obj.height()
            );
        }
        // The jitter is used, not just bounded.
        assert!(
            depth_hi - depth_lo > spec.depth_jitter,
            "depths in [{depth_lo}, {depth_hi}]"
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_pregrasps() {
        let spec = GraspSpec {
            family: GraspFamily::Mixed,
            ..GraspSpec::default()
        };
        let key = |d: Vec<PreGrasp>| -> Vec<[f32; 5]> {
            d.iter()
                .map(|p| [p.pitch_deg, p.yaw_deg, p.roll_deg, p.depth, p.preshape[0]])
                .collect()
        };
        assert_eq!(key(draws(&spec, 11, 20)), key(draws(&spec, 11, 20)));
        assert_ne!(key(draws(&spec, 11, 20)), key(draws(&spec, 12, 20)));
    }

    #[test]
    fn an_explicit_grasp_is_taken_as_given() {
        let spec = GraspSpec {
            explicit: Some(ExplicitGrasp {
                pitch_deg: 90.0,
                yaw_deg: 30.0,
                roll_deg: 5.0,
                depth: 0.01,
                preshape: [("spread".to_string(), 0.4)].into_iter().collect(),
            }),
            offset_jitter: 0.0,
            ..GraspSpec::default()
        };
        for p in draws(&spec, 1, 3) {
            assert_eq!(p.family, "explicit");
            assert_eq!((p.pitch_deg, p.yaw_deg, p.roll_deg, p.depth), (90.0, 30.0, 5.0, 0.01));
            assert!(p.preshape.contains(&0.4));
            let a = approach(&p);
            let want = Vector::new(30f32.to_radians().cos(), 30f32.to_radians().sin(), 0.0);
            assert!((a - want).length() < 1e-5, "{a:?}");
        }
    }
}
