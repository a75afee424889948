//! Scenes in TOML: hand, objects, support, physics, controller and seed. Every field has a
//! default, and no scene at all is the built-in default (Barrett hand, 0.3 kg cylinder).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::object::Primitive;
use crate::error::{Error, Result};

/// A whole scene.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// Seed of every random number in the run.
    pub seed: u64,
    /// Number of trials when `--trials` is not given.
    pub trials: usize,
    /// The hand.
    pub hand: HandSpec,
    /// The objects; the first is the one to grasp (see `target`).
    pub objects: Vec<ObjectSpec>,
    /// Index into `objects` of the object to grasp.
    pub target: usize,
    /// What the objects rest on.
    pub support: SupportSpec,
    /// How pre-grasps are chosen.
    pub grasp: GraspSpec,
    /// Physics settings.
    pub physics: PhysicsSpec,
    /// Controller settings.
    pub controller: ControllerSpec,
    /// What the grasp quality at the end of closing computes.
    pub quality: QualitySpec,
    /// How an episode adjusts a grasp that is not stable (`run --episode`, the viewer).
    pub adjust: AdjustSpec,
}

/// Algorithm 1's search settings for an episode's adjustments (the random method draws from the
/// same ranges). The defaults are the paper's ranges, k and alpha.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AdjustSpec {
    /// Nearest stable grasps searched around.
    pub k: usize,
    /// Largest wrist pitch perturbation, degrees.
    pub pitch_deg: f32,
    /// Largest wrist yaw perturbation, degrees.
    pub yaw_deg: f32,
    /// Largest roll perturbation about the approach axis, degrees.
    pub roll_deg: f32,
    /// Largest approach-depth perturbation, m.
    pub depth: f32,
    /// Weight of the DOF term in the contact distance neighbours are found by, mm per rad.
    pub alpha: f32,
    /// Beyond the paper: ask Algorithm 1 with the touching links as well as the activated taxels
    /// (`AdjustSettings::link_contacts`). Scenes written before this key read as `false`.
    pub link_contacts: bool,
}

impl Default for AdjustSpec {
    /// The paper's ranges, k and alpha (`experience` builds Algorithm 1's defaults from these).
    fn default() -> Self {
        AdjustSpec {
            k: 5,
            pitch_deg: 15.0,
            yaw_deg: 15.0,
            roll_deg: 30.0,
            depth: 0.02,
            alpha: 100.0,
            link_contacts: false,
        }
    }
}

/// Grasp-quality settings of a scene.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct QualitySpec {
    /// Also compute the 6-D hull volume of each grasp (it needs the full hull, about as slow as
    /// scipy; epsilon alone needs only the facets near the origin). Off by default.
    pub volume: bool,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            seed: 1,
            trials: 20,
            hand: HandSpec::default(),
            objects: vec![ObjectSpec::default()],
            target: 0,
            support: SupportSpec::default(),
            grasp: GraspSpec::default(),
            physics: PhysicsSpec::default(),
            controller: ControllerSpec::default(),
            quality: QualitySpec::default(),
            adjust: AdjustSpec::default(),
        }
    }
}

/// Which hand.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HandSpec {
    /// A built-in hand name (`barrett`, `armar`, `parallel-jaw`), or a URDF path.
    pub name: String,
    /// Hand profile TOML for a URDF (default: the URDF path with `.profile.toml`).
    pub profile: Option<String>,
    /// Folders searched for `package://` URIs.
    pub package_path: Vec<String>,
    /// Load only the sub-tree under this link.
    pub root_link: Option<String>,
    /// Grip torque (N m; N for a prismatic finger) of every closing actuator, instead of the
    /// profile's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub close_torque: Option<f32>,
    /// Closing speed (rad/s; m/s for a prismatic finger) of every closing actuator, instead of
    /// the profile's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub close_speed: Option<f32>,
    /// Skin settings instead of the profile's.
    #[serde(skip_serializing_if = "SkinOverrides::is_empty")]
    pub skin: SkinOverrides,
}

impl Default for HandSpec {
    fn default() -> Self {
        HandSpec {
            name: "barrett".into(),
            profile: None,
            package_path: Vec::new(),
            root_link: None,
            close_torque: None,
            close_speed: None,
            skin: SkinOverrides::default(),
        }
    }
}

/// Skin settings a scene sets instead of the hand profile's (`[hand.skin]`); what is left out
/// keeps the profile's value.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SkinOverrides {
    /// Foam stiffness, Pa per m of indentation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// Foam thickness, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thickness: Option<f64>,
    /// Standard deviation of the readings' noise, kPa.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_kpa: Option<f64>,
}

impl SkinOverrides {
    /// Nothing overridden.
    pub fn is_empty(&self) -> bool {
        *self == SkinOverrides::default()
    }
}

/// One object and where it stands.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectSpec {
    /// A built-in object name (`cylinder`, `mug-m`, ...) or a mesh file (OBJ, STL, DAE).
    pub name: String,
    /// A primitive given by its dimensions instead of a name.
    pub primitive: Option<Primitive>,
    /// Mass (kg); overrides `density`.
    pub mass: Option<f32>,
    /// Density (kg/m^3) when no mass is given.
    pub density: f32,
    /// Scale applied to a mesh file.
    pub scale: f32,
    /// Position of the object's base on the support (x, y), m.
    pub position: [f32; 2],
    /// Rotation about the vertical axis, rad.
    pub yaw: f32,
    /// Surface friction coefficient.
    pub friction: f32,
}

impl Default for ObjectSpec {
    fn default() -> Self {
        ObjectSpec {
            name: "cylinder".into(),
            primitive: None,
            mass: None,
            density: 500.0,
            scale: 1.0,
            position: [0.0, 0.0],
            yaw: 0.0,
            friction: 0.8,
        }
    }
}

/// Kinds of support.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SupportKind {
    /// An infinite floor at z = 0.
    Ground,
    /// A table top of `size` whose surface is at `height`.
    Table,
    /// A basket: a floor with four walls, holding several objects.
    Basket,
}

/// What objects rest on.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SupportSpec {
    /// Ground, table or basket.
    pub kind: SupportKind,
    /// Height of the support surface (table top, basket floor), m.
    pub height: f32,
    /// Size of the table top or basket floor (x, y), m.
    pub size: [f32; 2],
    /// Basket wall height, m.
    pub wall_height: f32,
    /// Friction coefficient.
    pub friction: f32,
}

impl Default for SupportSpec {
    fn default() -> Self {
        SupportSpec {
            kind: SupportKind::Ground,
            height: 0.0,
            size: [0.6, 0.4],
            wall_height: 0.1,
            friction: 0.6,
        }
    }
}

/// Families of sampled pre-grasps.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum GraspFamily {
    /// Straight down from above, any roll.
    Top,
    /// From above, tilted from the vertical, any roll and azimuth.
    TiltedTop,
    /// Horizontal, at the object's centre of mass height.
    Side,
    /// A mix of the three, chosen per trial.
    Mixed,
}

/// How a pre-grasp is chosen: sampled from a family, or given relative to the object.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GraspSpec {
    /// Family to sample from.
    pub family: GraspFamily,
    /// Tilt from the vertical for `tilted_top` (min, max), degrees.
    pub tilt_deg: [f32; 2],
    /// Roll about the approach axis (min, max), degrees; side grasps add it to 90.
    pub roll_deg: [f32; 2],
    /// How far the palm centre stops past the object's near surface (negative: short of it), m.
    pub depth: f32,
    /// Random variation of the depth (+/-), m.
    pub depth_jitter: f32,
    /// Random offset of the aim point across the approach (+/-), m.
    pub offset_jitter: f32,
    /// Vary pre-shape actuators (spread) within their range by up to this fraction.
    pub preshape_jitter: f32,
    /// Pre-grasps drawn per trial until one starts clear of every object; when none does, the
    /// trial is `invalid_pregrasp` (an explicit pre-grasp gets one try).
    pub pregrasp_tries: usize,
    /// An explicit pre-grasp instead of sampling.
    pub explicit: Option<ExplicitGrasp>,
}

impl Default for GraspSpec {
    fn default() -> Self {
        GraspSpec {
            family: GraspFamily::Top,
            tilt_deg: [15.0, 35.0],
            roll_deg: [0.0, 360.0],
            depth: -0.01,
            depth_jitter: 0.005,
            offset_jitter: 0.005,
            preshape_jitter: 0.1,
            pregrasp_tries: 20,
            explicit: None,
        }
    }
}

/// A pre-grasp relative to the object: the approach direction by pitch and yaw, a roll, a
/// depth and the pre-shape values.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ExplicitGrasp {
    /// Angle of the approach from straight down, degrees (90: horizontal).
    pub pitch_deg: f32,
    /// Azimuth of the approach about the vertical, degrees.
    pub yaw_deg: f32,
    /// Roll of the hand about the approach axis, degrees.
    pub roll_deg: f32,
    /// Palm depth past the object's near surface, m.
    pub depth: f32,
    /// Pre-shape values by actuator name (for example `spread = 1.0`), rad or m.
    pub preshape: std::collections::BTreeMap<String, f32>,
}

/// Physics settings.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// Time step, s.
    pub dt: f32,
    /// Solver substeps per step (Rapier's `num_solver_iterations`): each redoes the multibody
    /// dynamics and the constraint solve.
    pub solver_iterations: usize,
    /// Gauss-Seidel iterations per substep (Rapier's `num_internal_pgs_iterations`): far cheaper
    /// than substeps. 1 substep x 6 iterations holds grasps as well as 2 substeps x 1 iteration
    /// (measured: the same held rates over 600 trials, less slip) at 10% less cost.
    pub pgs_iterations: usize,
    /// Friction coefficient of the hand's surfaces.
    pub hand_friction: f32,
    /// Contact softness: natural frequency (Hz-like Rapier units); higher is stiffer.
    pub contact_natural_frequency: f32,
    /// Contact softness: damping ratio.
    pub contact_damping_ratio: f32,
    /// Gravity along -z, m/s^2.
    pub gravity: f32,
    /// Distance within which Rapier already makes (speculative) contacts, m. Rapier's default
    /// is 2 cm; 2 mm is ample at grasping speeds and makes the solver 1.3x faster.
    pub prediction_distance: f32,
    /// Hold the pre-shape joints (the Barrett's spread) rigidly at their pre-shape for the whole
    /// trial, as a worm-geared spread drive does, instead of position-servoing them with their
    /// actuator torque. Rigid is also cheaper: the fingers become smaller multibodies.
    pub lock_preshape: bool,
    /// A contact pair whose bodies moved less than this (m) since its last full update keeps its
    /// contact points (Rapier's contact recycling): read-back contact points and depths are at
    /// most this stale, and a reference trial costs about 7% fewer instructions. 0 turns
    /// recycling off.
    pub contact_recycle_distance: f32,
    /// Add the hand's acceleration as an inertial force on the objects (the trial runs in the
    /// hand's frame; with this it is the lab's physics for a hand that translates). `false`
    /// simulates the accelerating frame as if it were inertial (the behaviour before this key).
    pub frame_inertia: bool,
    /// Solve friction in the solver's biased (position-correcting) pass as well as in its relax
    /// pass (Rapier's `friction_in_bias_pass`). Off is cheaper; measured on this Rapier version,
    /// without it a held object creeps.
    pub friction_in_bias_pass: bool,
    /// Continuous collision detection for fast bodies (Rapier's CCD substeps: 1 on, 0 off). Off
    /// by default: nothing in a grasp moves fast enough to tunnel, and with it on the trials were
    /// bit for bit the same (200 trials' every step) at 0-2.4 % more time (two runs of `bench levers`:
    /// within its noise).
    pub ccd: bool,
    /// Most physics steps one trial may take (re-poses included): a trial past it ends as
    /// `diverged`, so a run always finishes. 100,000 steps are 7 minutes at 1/240 s.
    pub max_steps: usize,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        PhysicsSpec {
            dt: 1.0 / 240.0,
            solver_iterations: 1,
            pgs_iterations: 6,
            hand_friction: 1.0,
            contact_natural_frequency: 90.0,
            contact_damping_ratio: 10.0,
            gravity: 9.81,
            prediction_distance: 0.002,
            lock_preshape: true,
            contact_recycle_distance: 0.0005,
            frame_inertia: true,
            friction_in_bias_pass: true,
            ccd: false,
            max_steps: 100_000,
        }
    }
}

/// What ends a guarded approach.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ApproachStop {
    /// The first contact of any part of the hand with anything.
    Contact,
    /// Contact reported by a palm pad (the skin decides), or any contact with the support.
    PalmPads,
}

/// Controller settings: approach, close, lift, hold.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// Distance the hand starts back from the pre-grasp along the approach, m.
    pub approach_distance: f32,
    /// Approach speed, m/s.
    pub approach_speed: f32,
    /// What ends the approach: the first contact of any hand part (`contact`), or contact on a
    /// palm pad (`palm_pads`, as the stability paper's data collection does: fingers may push
    /// objects on the way, and the approach may go `approach_overshoot` past the pre-grasp).
    pub approach_stop: ApproachStop,
    /// How far past the pre-grasp a `palm_pads` approach may go, m.
    pub approach_overshoot: f32,
    /// Longest closing time, s.
    pub close_time: f32,
    /// Joints slower than this (rad/s or m/s) count as stalled.
    pub stall_speed: f32,
    /// Closing ends when every closing joint has stalled for this long, s (0: always close for `close_time`).
    pub stall_time: f32,
    /// Lift height, m.
    pub lift_height: f32,
    /// Lift duration, s.
    pub lift_time: f32,
    /// Hold time after the lift, s.
    pub hold_time: f32,
    /// Fraction of the lift height the object must keep to count as held.
    pub held_fraction: f32,
    /// Speed above which a body counts as a blow-up, m/s.
    pub divergence_speed: f32,
    /// Penetration deeper than this counts as a blow-up, m.
    pub divergence_depth: f32,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        ControllerSpec {
            approach_distance: 0.03,
            approach_speed: 0.15,
            approach_stop: ApproachStop::Contact,
            approach_overshoot: 0.05,
            close_time: 1.0,
            stall_speed: 0.05,
            stall_time: 0.08,
            lift_height: 0.1,
            lift_time: 1.0,
            hold_time: 0.5,
            held_fraction: 0.5,
            divergence_speed: 20.0,
            divergence_depth: 0.02,
        }
    }
}

impl Scene {
    /// The default scene with `hand` and the one object `object` on the table.
    pub fn single(hand: &str, object: ObjectSpec) -> Scene {
        let mut scene = Scene {
            objects: vec![object],
            ..Scene::default()
        };
        scene.hand.name = hand.to_string();
        scene
    }

    /// The default scene with `hand` and the object named `object` alone on the default table,
    /// every random number from `seed`.
    pub fn on_table(hand: &str, object: &str, seed: u64) -> Scene {
        let spec = ObjectSpec {
            name: object.to_string(),
            ..ObjectSpec::default()
        };
        let mut scene = Scene::single(hand, spec);
        scene.seed = seed;
        scene
    }

    /// Parse scene TOML; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Self> {
        let scene: Scene =
            toml::from_str(text).map_err(|e| Error::invalid(file, "scene", e.to_string().trim_end().to_string()))?;
        scene.check(file)?;
        Ok(scene)
    }

    /// The scene as TOML, as [`Scene::parse`] reads it back.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self)
            .map_err(|e| Error::invalid(Path::new("<scene>"), "scene", format!("cannot write as TOML: {e}")))
    }

    /// Read and parse a scene file.
    pub fn load(file: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(file).map_err(|e| Error::invalid(file, "scene", format!("cannot read: {e}")))?;
        Self::parse(&text, file)
    }

    /// Values that parse but make no sense.
    pub fn check(&self, file: &Path) -> Result<()> {
        let bad = |el: &str, msg: &str| Err(Error::invalid(file, el.to_string(), msg.to_string()));
        if self.objects.is_empty() {
            return bad("objects", "a scene needs at least one object");
        }
        if self.target >= self.objects.len() {
            return bad("target", "index is past the last object");
        }
        let p = &self.physics;
        if !(p.dt.is_finite() && p.dt > 0.0 && p.dt <= 0.05) {
            return bad("physics.dt", "must be in (0, 0.05] s");
        }
        if p.solver_iterations == 0 || p.solver_iterations > 100 {
            return bad("physics.solver_iterations", "must be 1..=100");
        }
        if !(p.contact_recycle_distance.is_finite() && (0.0..=0.01).contains(&p.contact_recycle_distance)) {
            return bad("physics.contact_recycle_distance", "must be in [0, 0.01] m");
        }
        if p.pgs_iterations == 0 || p.pgs_iterations > 100 {
            return bad("physics.pgs_iterations", "must be 1..=100");
        }
        let positive = [
            ("physics.contact_natural_frequency", p.contact_natural_frequency),
            ("physics.contact_damping_ratio", p.contact_damping_ratio),
            ("physics.prediction_distance", p.prediction_distance),
            ("controller.approach_speed", self.controller.approach_speed),
            ("controller.close_time", self.controller.close_time),
            ("controller.lift_time", self.controller.lift_time),
            ("controller.divergence_speed", self.controller.divergence_speed),
            ("controller.divergence_depth", self.controller.divergence_depth),
        ];
        for (el, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(el, "must be positive and finite");
            }
        }
        let h = &self.hand;
        let overrides = [
            ("hand.close_torque", h.close_torque.map(f64::from)),
            ("hand.close_speed", h.close_speed.map(f64::from)),
            ("hand.skin.stiffness", h.skin.stiffness),
            ("hand.skin.thickness", h.skin.thickness),
        ];
        for (el, v) in overrides {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return bad(el, "must be positive and finite");
            }
        }
        if let Some(v) = h.skin.noise_kpa
            && !(v.is_finite() && v >= 0.0)
        {
            return bad("hand.skin.noise_kpa", "must be non-negative and finite");
        }
        let c = &self.controller;
        let non_negative = [
            ("physics.hand_friction", p.hand_friction),
            ("physics.gravity", p.gravity),
            ("controller.approach_distance", c.approach_distance),
            ("controller.approach_overshoot", c.approach_overshoot),
            ("controller.stall_speed", c.stall_speed),
            ("controller.stall_time", c.stall_time),
            ("controller.lift_height", c.lift_height),
            ("controller.hold_time", c.hold_time),
            ("controller.held_fraction", c.held_fraction),
            ("support.friction", self.support.friction),
        ];
        for (el, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(el, "must be non-negative and finite");
            }
        }
        let sup = &self.support;
        if !sup.height.is_finite() || sup.height.abs() > 10.0 {
            return bad("support.height", "must be finite, within 10 m of 0");
        }
        if !(sup.size.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= 20.0)) {
            return bad("support.size", "must be positive and finite (at most 20 m)");
        }
        if !(sup.wall_height.is_finite() && sup.wall_height >= 0.0 && sup.wall_height <= 5.0) {
            return bad("support.wall_height", "must be in [0, 5] m");
        }
        // Upper bounds: a trial must end in a bounded number of steps.
        let bounded = [
            ("controller.close_time", c.close_time, 60.0),
            ("controller.lift_time", c.lift_time, 60.0),
            ("controller.hold_time", c.hold_time, 60.0),
            ("controller.stall_time", c.stall_time, 60.0),
            ("controller.approach_distance", c.approach_distance, 2.0),
            ("controller.approach_overshoot", c.approach_overshoot, 2.0),
            ("controller.lift_height", c.lift_height, 5.0),
        ];
        for (el, v, max) in bounded {
            if v > max {
                return bad(el, &format!("must be at most {max}"));
            }
        }
        if c.approach_speed < 1e-3 {
            return bad("controller.approach_speed", "must be at least 1 mm/s");
        }
        if p.max_steps == 0 {
            return bad("physics.max_steps", "must be at least 1");
        }
        let a = &self.adjust;
        if a.k == 0 || a.k > 100 {
            return bad("adjust.k", "must be 1..=100");
        }
        let ranges = [
            ("adjust.pitch_deg", a.pitch_deg, 90.0),
            ("adjust.yaw_deg", a.yaw_deg, 90.0),
            ("adjust.roll_deg", a.roll_deg, 180.0),
            ("adjust.depth", a.depth, 0.2),
            ("adjust.alpha", a.alpha, 10_000.0),
        ];
        for (el, v, max) in ranges {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return bad(el, &format!("must be in [0, {max}]"));
            }
        }
        if let Some(e) = &self.grasp.explicit {
            let nums = [e.pitch_deg, e.yaw_deg, e.roll_deg, e.depth];
            if nums.iter().chain(e.preshape.values()).any(|v| !v.is_finite()) {
                return bad("grasp.explicit", "has a NaN or infinite number");
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            let el = format!("objects[{i}]");
            let nums = [
                o.density,
                o.scale,
                o.friction,
                o.position[0],
                o.position[1],
                o.yaw,
                o.mass.unwrap_or(1.0),
            ];
            if nums.iter().any(|v| !v.is_finite()) {
                return bad(&el, "has a NaN or infinite number");
            }
            if o.density <= 0.0 || o.scale <= 0.0 || o.mass.is_some_and(|m| m <= 0.0) || o.friction < 0.0 {
                return bad(&el, "density, scale and mass must be positive, friction non-negative");
            }
            if o.primitive.is_some_and(|p| !p.is_valid()) {
                return bad(&el, "primitive dimensions must be positive and finite");
            }
        }
        let g = &self.grasp;
        let nums = [
            g.tilt_deg[0],
            g.tilt_deg[1],
            g.roll_deg[0],
            g.roll_deg[1],
            g.depth,
            g.depth_jitter,
            g.offset_jitter,
            g.preshape_jitter,
        ];
        if nums.iter().any(|v| !v.is_finite()) {
            return bad("grasp", "has a NaN or infinite number");
        }
        if g.pregrasp_tries == 0 || g.pregrasp_tries > 10_000 {
            return bad("grasp.pregrasp_tries", "must be 1..=10000");
        }
        if g.tilt_deg[0] > g.tilt_deg[1] || g.roll_deg[0] > g.roll_deg[1] {
            return bad("grasp", "a (min, max) range has min above max");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_scene_is_the_default() {
        let s = Scene::parse("", Path::new("empty.toml")).unwrap();
        assert_eq!(s, Scene::default());
    }

    #[test]
    fn unknown_key_is_named() {
        let err = Scene::parse("[physics]\ndtt = 0.01\n", Path::new("bad.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("bad.toml") && err.contains("dtt"), "{err}");
    }

    #[test]
    fn primitive_object_parses() {
        let s = Scene::parse(
            "[[objects]]\nprimitive = { shape = \"box\", size = [0.05, 0.05, 0.1] }\nmass = 0.2\n",
            Path::new("s.toml"),
        )
        .unwrap();
        assert_eq!(
            s.objects[0].primitive,
            Some(Primitive::Box {
                size: [0.05, 0.05, 0.1]
            })
        );
    }

    #[test]
    fn support_numbers_and_absurd_times_are_named() {
        for (text, key) in [
            ("[support]\nheight = nan\n", "support.height"),
            ("[support]\nkind = \"table\"\nsize = [-1.0, 0.4]\n", "support.size"),
            ("[support]\nwall_height = -0.1\n", "support.wall_height"),
            ("[controller]\nclose_time = 1e9\n", "controller.close_time"),
            ("[controller]\nhold_time = 1e9\n", "controller.hold_time"),
            ("[physics]\nmax_steps = 0\n", "physics.max_steps"),
            ("[grasp.explicit]\npitch_deg = inf\n", "grasp.explicit"),
        ] {
            let err = Scene::parse(text, Path::new("s.toml")).unwrap_err().to_string();
            assert!(err.contains(key) && err.contains("s.toml"), "{text}: {err}");
        }
    }

    #[test]
    fn nonsense_values_are_rejected() {
        let err = Scene::parse("[physics]\ndt = -1.0\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("physics.dt"), "{err}");
    }

    #[test]
    fn adjust_settings_are_read_and_checked() {
        let s = Scene::parse("[adjust]\nk = 3\nroll_deg = 10.0\n", Path::new("s.toml")).unwrap();
        let a = &s.adjust;
        assert_eq!((a.k, a.roll_deg, a.pitch_deg), (3, 10.0, 15.0));
        for (text, key) in [
            ("[adjust]\nk = 0\n", "adjust.k"),
            ("[adjust]\ndepth = -0.01\n", "adjust.depth"),
            ("[adjust]\nyaw_deg = nan\n", "adjust.yaw_deg"),
            ("[adjust]\nalpha = -1.0\n", "adjust.alpha"),
        ] {
            let err = Scene::parse(text, Path::new("s.toml")).unwrap_err().to_string();
            assert!(err.contains(key), "{text}: {err}");
        }
    }
}
