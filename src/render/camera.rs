//! Cameras: an orbit camera (a point looked at, azimuth, elevation, distance, field of view)
//! and presets that frame the hand and the target object from the front, the side, above, or
//! close up on the hand.

use rapier3d::math::Vector;
use rapier3d::math::glamx::Mat4;
use rapier3d::math::glamx::glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};

use super::scene::Focus;

/// A camera orbiting a point, z up. Azimuth 0 looks along +y (from -y), 90 along -x (from +x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The point looked at, lab frame, m.
    pub target: Vector,
    /// Angle about the vertical, degrees.
    pub azimuth_deg: f32,
    /// Angle above the horizontal, degrees (kept within +/- 89.5 so that "up" stays defined).
    pub elevation_deg: f32,
    /// Distance from the target, m.
    pub distance: f32,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

/// The named camera presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraPreset {
    /// From the front (-y), a little above: hand and object.
    Front,
    /// From the side (+x), a little above.
    Side,
    /// From above.
    Top,
    /// Close up on the hand, from the front and above.
    Hand,
    /// Closer still, on the loaded taxels (their pressure-weighted centre), from the front and
    /// above.
    Pads,
}

impl CameraPreset {
    /// Every preset.
    pub const ALL: [CameraPreset; 5] = [
        CameraPreset::Front,
        CameraPreset::Side,
        CameraPreset::Top,
        CameraPreset::Hand,
        CameraPreset::Pads,
    ];

    /// The lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            CameraPreset::Front => "front",
            CameraPreset::Side => "side",
            CameraPreset::Top => "top",
            CameraPreset::Hand => "hand",
            CameraPreset::Pads => "pads",
        }
    }

    /// The camera of this preset for a scene whose interesting part is `focus`.
    pub fn camera(self, focus: &Focus) -> Camera {
        let fov: f32 = 35.0;
        // Distance that fits a sphere of radius r in the narrower field (4:3 and wider frames are
        // limited vertically), with a margin.
        let fit = |r: f32| 1.15 * r.max(0.02) / (fov.to_radians() / 2.0).sin();
        let (target, radius, azimuth, elevation) = match self {
            CameraPreset::Front => (focus.center, focus.radius, 0.0, 20.0),
            CameraPreset::Side => (focus.center, focus.radius, 90.0, 20.0),
            CameraPreset::Top => (focus.center, focus.radius, 0.0, 89.5),
            CameraPreset::Hand => (focus.hand_center, focus.hand_radius * 0.8, 25.0, 35.0),
            CameraPreset::Pads => (focus.pressed_center, focus.hand_radius * 0.3, 25.0, 35.0),
        };
        Camera {
            target,
            azimuth_deg: azimuth,
            elevation_deg: elevation,
            distance: fit(radius),
            fov_y_deg: fov,
        }
    }
}

impl Camera {
    /// Where the camera is, lab frame.
    pub fn eye(&self) -> Vector {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.clamp(-89.5, 89.5).to_radians(),
        );
        // Azimuth 0: the camera on -y looking along +y.
        let dir = Vector::new(az.sin() * el.cos(), -az.cos() * el.cos(), el.sin());
        self.target + dir * self.distance
    }

    /// Whether every number is finite and the distances and angle usable.
    pub fn is_valid(&self) -> bool {
        [
            self.target.x,
            self.target.y,
            self.target.z,
            self.azimuth_deg,
            self.elevation_deg,
            self.distance,
            self.fov_y_deg,
        ]
        .iter()
        .all(|v| v.is_finite())
            && self.distance > 1e-4
            && self.fov_y_deg > 1.0
            && self.fov_y_deg < 170.0
    }

    /// The view-projection matrix for a frame of `aspect` (width / height), depth 0..1 (wgpu).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let eye = self.eye();
        let view = look_at_mat4(eye, self.target, Vector::Z);
        // Near and far planes from the distance keep depth precision where the scene is.
        let near = (self.distance * 0.02).max(1e-3);
        let far = self.distance * 50.0 + 20.0;
        let proj = perspective(self.fov_y_deg.to_radians(), aspect, near, far);
        proj * view
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn azimuth_zero_looks_along_plus_y_and_ninety_from_plus_x() {
        let mut c = Camera {
            target: Vector::ZERO,
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            distance: 1.0,
            fov_y_deg: 40.0,
        };
        assert!((c.eye() - Vector::new(0.0, -1.0, 0.0)).length() < 1e-6);
        c.azimuth_deg = 90.0;
        assert!((c.eye() - Vector::new(1.0, 0.0, 0.0)).length() < 1e-6);
        c.elevation_deg = 90.0; // clamped: the view matrix stays defined
        assert!(c.view_proj(1.0).is_finite());
    }
}
