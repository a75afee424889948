//! Hand profiles: what a URDF cannot say (actuators, closing, tactile pads, selectable DOFs).
//!
//! A profile is a TOML file beside the URDF. Every field but `actuators` has a default.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};

/// A hand profile as written in its TOML file (names, not yet resolved against the URDF).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileFile {
    /// Short name of the hand (defaults to the URDF robot name).
    #[serde(default)]
    pub name: Option<String>,
    /// One-line description shown by `grasplab hands`.
    #[serde(default)]
    pub description: String,
    /// Load only the sub-tree under this link (the hand of a whole-robot URDF).
    #[serde(default)]
    pub root_link: Option<String>,
    /// The link the wrist drives (defaults to the root link).
    #[serde(default)]
    pub palm_link: Option<String>,
    /// Approach direction (palm normal, pointing at the object) in the palm link frame.
    #[serde(default = "default_approach")]
    pub approach: [f64; 3],
    /// The palm centre in the palm link frame: the point placed on the approach line.
    #[serde(default)]
    pub palm_center: [f64; 3],
    /// The hand's closing direction in the palm frame (made perpendicular to `approach`): it
    /// fixes the roll. Roll 0 puts it horizontal, so side grasps close level.
    #[serde(default = "default_roll_axis")]
    pub roll_axis: [f64; 3],
    /// Actuated joint groups.
    pub actuators: Vec<ActuatorFile>,
    /// Tactile pads.
    #[serde(default)]
    pub pads: Vec<PadFile>,
    /// Actuators an adjustment may change (for example the Barrett spread).
    #[serde(default)]
    pub selected_dofs: Vec<String>,
    /// The soft skin over every pad.
    #[serde(default)]
    pub skin: SkinParams,
}

/// The compliant layer over the pads and the sensor's imperfections.
#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SkinParams {
    /// Foam thickness, m: objects farther than this from a taxel never press it.
    pub thickness: f64,
    /// Foam stiffness, Pa per m of indentation (a Winkler foundation: pressure = stiffness x indentation).
    pub stiffness: f64,
    /// Largest reading of a taxel, kPa.
    pub saturation_kpa: f64,
    /// Spread readings over neighbouring taxels with a 3x3 binomial kernel, as foam does.
    pub kernel: bool,
    /// Standard deviation of Gaussian noise added to active readings, kPa (seeded per trial).
    pub noise_kpa: f64,
    /// Readings below this are reported as zero, kPa.
    pub dead_zone_kpa: f64,
    /// Width of the hysteresis band, kPa: a reading changes only once the true pressure has
    /// moved this far from it (a play operator).
    pub hysteresis_kpa: f64,
}

impl Default for SkinParams {
    fn default() -> Self {
        SkinParams {
            thickness: 0.004,
            stiffness: 2.5e7,
            saturation_kpa: 1500.0,
            kernel: true,
            noise_kpa: 0.0,
            dead_zone_kpa: 0.0,
            hysteresis_kpa: 0.0,
        }
    }
}

fn default_approach() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}
fn default_roll_axis() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

/// What an actuator does in a grasp.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorRole {
    /// Closes on the object with a force-limited motor until it stalls.
    Close,
    /// Holds a pre-shape value chosen per grasp (spread, thumb rotation).
    Preshape,
}

/// One actuator: joints driven together.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorFile {
    /// Name of the actuator.
    pub name: String,
    /// The joints it drives (mimic followers of these follow on their own).
    pub joints: Vec<String>,
    /// Closing speed of each joint per unit of actuator speed (default 1 each); the sign gives
    /// the closing direction of each joint.
    #[serde(default)]
    pub ratios: Vec<f64>,
    /// `close` (default) or `preshape`.
    #[serde(default = "default_role")]
    pub role: ActuatorRole,
    /// Torque (N m, or N for prismatic joints) limit of each joint's motor.
    #[serde(default = "default_torque")]
    pub torque: f64,
    /// Closing speed (rad/s or m/s).
    #[serde(default = "default_speed")]
    pub speed: f64,
    /// Pre-shape value (for `preshape` actuators) and its allowed range for sampling.
    #[serde(default)]
    pub preshape: Option<f64>,
    /// Range a sampler may draw pre-shape values from.
    #[serde(default)]
    pub preshape_range: Option<[f64; 2]>,
}

fn default_role() -> ActuatorRole {
    ActuatorRole::Close
}
fn default_torque() -> f64 {
    1.0
}
fn default_speed() -> f64 {
    1.5
}

/// One tactile pad: a grid of taxels on a link surface.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PadFile {
    /// Name of the pad.
    pub name: String,
    /// The link it sits on.
    pub link: String,
    /// Pad frame origin in the link frame: the centre of the grid, on the surface.
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Pad frame orientation (roll, pitch, yaw); its z axis is the outward normal, x the rows.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Outward normal in the link frame; with `row_axis`, replaces `rpy`.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Direction along which rows advance, in the link frame (made perpendicular to `normal`).
    #[serde(default)]
    pub row_axis: Option<[f64; 3]>,
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Cells actually present in each row, centred (for pads that are not rectangular,
    /// like the Barrett palm's 5/7/7/5); default: `cols` in every row.
    #[serde(default)]
    pub row_cells: Vec<usize>,
    /// Taxel size (along rows, along columns), m.
    pub taxel_size: [f64; 2],
    /// Taxel pitch (row spacing, column spacing), m.
    pub pitch: [f64; 2],
    /// Length of each row's taxels along the row axis, m, for pads whose rows differ (the
    /// Barrett fingertip's shorter rows toward the tip); rows then sit edge to edge with a gap
    /// of `pitch[0] - taxel_size[0]`. Default: every row `taxel_size[0]` on `pitch[0]`.
    #[serde(default)]
    pub row_sizes: Vec<f64>,
}

impl PadFile {
    /// Number of taxels on the pad.
    pub fn taxel_count(&self) -> usize {
        if self.row_cells.is_empty() {
            self.rows * self.cols
        } else {
            self.row_cells.iter().sum()
        }
    }
}

impl ProfileFile {
    /// Parse a profile from TOML text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Self> {
        let profile: ProfileFile =
            toml::from_str(text).map_err(|e| Error::invalid(file, "profile", e.to_string().trim_end().to_string()))?;
        profile.check(file)?;
        Ok(profile)
    }

    /// Read and parse a profile file.
    pub fn load(file: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(file).map_err(|e| Error::invalid(file, "profile", format!("cannot read: {e}")))?;
        Self::parse(&text, file)
    }

    /// Checks that need no URDF: numbers finite and positive where they must be.
    fn check(&self, file: &Path) -> Result<()> {
        let finite3 = |v: &[f64; 3], what: &str| -> Result<()> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(Error::invalid(file, what.to_string(), "value is NaN or infinite"))
            }
        };
        finite3(&self.approach, "approach")?;
        finite3(&self.palm_center, "palm_center")?;
        finite3(&self.roll_axis, "roll_axis")?;
        if self.actuators.is_empty() {
            return Err(Error::invalid(file, "actuators", "a hand needs at least one actuator"));
        }
        for a in &self.actuators {
            let el = format!("actuator '{}'", a.name);
            if a.joints.is_empty() {
                return Err(Error::invalid(file, el, "drives no joints"));
            }
            if !a.ratios.is_empty() && a.ratios.len() != a.joints.len() {
                return Err(Error::invalid(
                    file,
                    el,
                    format!("{} ratios for {} joints", a.ratios.len(), a.joints.len()),
                ));
            }
            if !(a.torque.is_finite() && a.torque > 0.0 && a.speed.is_finite() && a.speed > 0.0) {
                return Err(Error::invalid(file, el, "torque and speed must be positive and finite"));
            }
            if a.ratios.iter().any(|r| !r.is_finite()) {
                return Err(Error::invalid(file, el, "ratio is NaN or infinite"));
            }
        }
        for p in &self.pads {
            let el = format!("pad '{}'", p.name);
            if p.rows == 0 || p.cols == 0 {
                return Err(Error::invalid(file, el, "rows and cols must be at least 1"));
            }
            if !p.row_cells.is_empty() && (p.row_cells.len() != p.rows || p.row_cells.iter().any(|&c| c > p.cols)) {
                return Err(Error::invalid(
                    file,
                    el,
                    "row_cells needs one entry per row, each at most cols",
                ));
            }
            if !p.row_sizes.is_empty() && p.row_sizes.len() != p.rows {
                return Err(Error::invalid(file, el, "row_sizes needs one entry per row"));
            }
            if p.row_sizes.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(Error::invalid(file, el, "row_sizes must be positive and finite"));
            }
            let nums = [p.taxel_size[0], p.taxel_size[1], p.pitch[0], p.pitch[1]];
            if nums.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(Error::invalid(
                    file,
                    el,
                    "taxel_size and pitch must be positive and finite",
                ));
            }
        }
        let k = &self.skin;
        let skin = [k.thickness, k.stiffness, k.saturation_kpa];
        if skin.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(Error::invalid(
                file,
                "skin",
                "thickness, stiffness and saturation_kpa must be positive and finite",
            ));
        }
        if [k.noise_kpa, k.dead_zone_kpa, k.hysteresis_kpa]
            .iter()
            .any(|x| !(x.is_finite() && *x >= 0.0))
        {
            return Err(Error::invalid(
                file,
                "skin",
                "noise, dead zone and hysteresis must be non-negative and finite",
            ));
        }
        for name in &self.selected_dofs {
            if !self.actuators.iter().any(|a| &a.name == name) {
                return Err(Error::invalid(
                    file,
                    format!("selected_dofs '{name}'"),
                    "names no actuator",
                ));
            }
        }
        Ok(())
    }
}
