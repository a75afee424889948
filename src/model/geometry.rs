//! Small geometry helpers shared by the loaders: poses from URDF-style xyz/rpy, finiteness checks.

use rapier3d::math::{Pose, Rotation, Vector};

/// A pose from a translation and roll-pitch-yaw angles (URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)).
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(vec3(xyz), rotation_from_rpy(rpy))
}

/// The rotation of roll-pitch-yaw angles in the URDF convention.
pub fn rotation_from_rpy(rpy: [f64; 3]) -> Rotation {
    Rotation::from_rotation_z(rpy[2] as f32)
        * Rotation::from_rotation_y(rpy[1] as f32)
        * Rotation::from_rotation_x(rpy[0] as f32)
}

/// An f32 vector from f64 components.
pub fn vec3(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

/// True when every number is finite (no NaN, no infinity).
pub fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// A rotation taking the x axis onto `axis` (which need not be normalised, but must be non-zero).
pub fn rotation_x_to(axis: Vector) -> Rotation {
    Rotation::from_rotation_arc(Vector::X, axis.normalize())
}

/// The rotation whose z axis is `z` and whose x axis is `x` made perpendicular to it;
/// None when either is zero or they are parallel.
pub fn frame_from_z_x(z: Vector, x: Vector) -> Option<Rotation> {
    if z.length() < 1e-6 || x.length() < 1e-6 {
        return None;
    }
    let z = z.normalize();
    let x = x - z * x.dot(z);
    if x.length() < 1e-3 {
        return None;
    }
    let x = x.normalize();
    Some(Rotation::from_mat3(&rapier3d::math::Matrix::from_cols(
        x,
        z.cross(x),
        z,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_urdf_convention() {
        // Yaw of 90 degrees turns x into y.
        let r = rotation_from_rpy([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let v = r * Vector::X;
        assert!((v - Vector::Y).length() < 1e-6);
        // Roll then pitch: x stays x under roll, then pitch 90 turns x into -z.
        let r = rotation_from_rpy([0.3, std::f64::consts::FRAC_PI_2, 0.0]);
        assert!((r * Vector::X - Vector::NEG_Z).length() < 1e-6);
    }

    #[test]
    fn x_to_axis() {
        for axis in [Vector::X, Vector::Y, Vector::NEG_X, Vector::new(1.0, 2.0, -3.0)] {
            let r = rotation_x_to(axis);
            assert!((r * Vector::X - axis.normalize()).length() < 1e-6);
        }
    }
}
