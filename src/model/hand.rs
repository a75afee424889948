//! The compiled hand: rigid bodies (links merged across fixed joints), movable joints,
//! actuators and pads, all resolved to indices. Immutable and shared by every trial.

use parry3d::mass_properties::MassProperties;
use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Vector};

pub use super::profile::ActuatorRole;

/// Kinds of movable joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rotation about an axis, within limits.
    Revolute,
    /// Rotation about an axis without limits.
    Continuous,
    /// Translation along an axis, within limits.
    Prismatic,
}

/// The pose of a child body relative to its joint frame at URDF coordinate `q` (rad or m).
pub fn joint_motion(kind: JointKind, axis: Vector, q: f32) -> Pose {
    match kind {
        JointKind::Prismatic => Pose::from_translation(axis * q),
        _ => Pose::from_rotation(rapier3d::math::Rotation::from_axis_angle(axis, q)),
    }
}

/// A joint that follows another: `q = multiplier * q_leader + offset`.
#[derive(Clone, Copy, Debug)]
pub struct Mimic {
    /// Index of the leading joint in [`HandModel::joints`] (never itself a follower).
    pub leader: usize,
    /// Multiplier of the leader's coordinate.
    pub multiplier: f32,
    /// Offset added (rad or m).
    pub offset: f32,
}

impl Mimic {
    /// The follower's coordinate when the leader is at `leader_q`.
    pub fn follow(&self, leader_q: f32) -> f32 {
        self.multiplier * leader_q + self.offset
    }
}

/// A movable joint between two bodies.
#[derive(Clone, Debug)]
pub struct JointModel {
    /// URDF name.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Index of the parent body.
    pub parent_body: usize,
    /// Index of the child body (the body this joint creates).
    pub child_body: usize,
    /// The joint frame (= the child body frame at q = 0) in the parent body frame.
    pub x_pj: Pose,
    /// Unit axis in the joint frame.
    pub axis: Vector,
    /// Position limits (lower, upper), if any.
    pub limits: Option<[f32; 2]>,
    /// Effort limit from the URDF (0 when not given).
    pub effort: f32,
    /// Coupling to a leader joint.
    pub mimic: Option<Mimic>,
    /// Where the joint starts (the open hand): inside the limits, consistent with mimic.
    pub rest: f32,
}

/// A collision shape on a body.
#[derive(Clone)]
pub struct ColliderModel {
    /// The URDF link it came from (index into [`HandModel::links`]).
    pub link: usize,
    /// Its pose in the body frame.
    pub x_bc: Pose,
    /// The shape.
    pub shape: SharedShape,
}

/// What a URDF `<visual>` draws.
#[derive(Clone, Debug)]
pub enum VisualGeometry {
    /// A primitive (box, sphere, cylinder, capsule) as a shape, placed by the visual's pose.
    Shape(SharedShape),
    /// A mesh file, resolved but not loaded: headless runs never read it; a renderer does.
    Mesh {
        /// The mesh file.
        path: std::path::PathBuf,
        /// The URI as the URDF writes it.
        uri: String,
        /// Scale along x, y, z.
        scale: Vector,
        /// The URDF and the element, for messages.
        urdf: std::path::PathBuf,
        /// The element, `link 'NAME' <visual> #I`.
        element: String,
    },
    /// A visual that cannot be drawn (its mesh is not found, a size is not positive): why,
    /// naming the file, link, element and URI; reported by `check-urdf` and by renderers.
    Missing {
        /// The URDF.
        file: std::path::PathBuf,
        /// The element, `link 'NAME' <visual> #I`.
        element: String,
        /// What is wrong (for a mesh: its URI and the paths tried).
        message: String,
    },
}

/// A `<visual>` of a link.
#[derive(Clone, Debug)]
pub struct VisualModel {
    /// The URDF link it came from (index into [`HandModel::links`]).
    pub link: usize,
    /// Its pose in the body frame.
    pub x_bv: Pose,
    /// What it draws.
    pub geometry: VisualGeometry,
    /// Its material's colour (linear 0..1 RGBA as the URDF gives it), when one is given.
    pub rgba: Option<[f32; 4]>,
}

/// One rigid body of the hand: a URDF link plus every link welded to it by fixed joints.
#[derive(Clone)]
pub struct BodyModel {
    /// Name of its first link.
    pub name: String,
    /// The joint that creates it (none for the root).
    pub parent_joint: Option<usize>,
    /// Mass properties in the body frame.
    pub mass_properties: MassProperties,
    /// Collision shapes.
    pub colliders: Vec<ColliderModel>,
    /// Visual elements (only what renderers draw; a link without any is drawn by its colliders).
    pub visuals: Vec<VisualModel>,
}

/// A URDF link and where it sits.
#[derive(Clone, Debug)]
pub struct LinkInfo {
    /// URDF name.
    pub name: String,
    /// The body it belongs to.
    pub body: usize,
    /// Its frame in the body frame.
    pub x_bl: Pose,
    /// Mass given by its `<inertial>` (0 when absent).
    pub mass: f32,
}

/// An actuator resolved to joint indices.
#[derive(Clone, Debug)]
pub struct Actuator {
    /// Name from the profile.
    pub name: String,
    /// Joints driven, with their closing ratios (the sign is the closing direction).
    pub joints: Vec<(usize, f32)>,
    /// Close or pre-shape.
    pub role: ActuatorRole,
    /// Motor force/torque limit per joint.
    pub torque: f32,
    /// Closing speed.
    pub speed: f32,
    /// Default pre-shape value.
    pub preshape: f32,
    /// Range for sampling pre-shape values.
    pub preshape_range: [f32; 2],
}

/// A tactile pad resolved to its body.
#[derive(Clone, Debug)]
pub struct PadModel {
    /// Name from the profile.
    pub name: String,
    /// Link index.
    pub link: usize,
    /// Body index.
    pub body: usize,
    /// Pad frame in the body frame (z: outward normal).
    pub x_bp: Pose,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Cells in each row.
    pub row_cells: Vec<usize>,
    /// Taxel size (m).
    pub taxel_size: [f32; 2],
    /// Taxel pitch (m).
    pub pitch: [f32; 2],
    /// Length of each row's taxels along the rows (m).
    pub row_sizes: Vec<f32>,
}

impl PadModel {
    /// Number of taxels.
    pub fn taxel_count(&self) -> usize {
        self.row_cells.iter().sum()
    }
}

/// A hand ready to simulate.
#[derive(Clone)]
pub struct HandModel {
    /// Short name.
    pub name: String,
    /// Description from the profile.
    pub description: String,
    /// The URDF links of the loaded sub-tree.
    pub links: Vec<LinkInfo>,
    /// Bodies in topological order; body 0 is the root.
    pub bodies: Vec<BodyModel>,
    /// Movable joints, in topological order.
    pub joints: Vec<JointModel>,
    /// Names of the fixed joints merged away.
    pub fixed_joints: Vec<String>,
    /// Actuators.
    pub actuators: Vec<Actuator>,
    /// Tactile pads.
    pub pads: Vec<PadModel>,
    /// Actuators an adjustment may change.
    pub selected_dofs: Vec<usize>,
    /// The body the wrist drives.
    pub palm_body: usize,
    /// The palm frame (palm centre, z along the approach, x along the roll axis) in the palm body frame.
    pub x_b_palm: Pose,
    /// The soft skin over the pads.
    pub skin: super::profile::SkinParams,
    /// Things worth knowing that are not errors (massless links given a default mass...).
    pub warnings: Vec<String>,
}

impl HandModel {
    /// Total mass (kg).
    pub fn total_mass(&self) -> f32 {
        self.bodies.iter().map(|b| b.mass_properties.mass()).sum()
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Number of actuated degrees of freedom (one per actuator).
    pub fn actuated_dofs(&self) -> usize {
        self.actuators.len()
    }
}
