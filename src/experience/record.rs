//! A grasp of the experience database, G = {P, J, T, C, s} plus its quality and identity.

use serde::{Deserialize, Serialize};

/// One tactile contact: an activated taxel's centre and outward normal in the hand (palm) frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordContact {
    /// Taxel centre, palm frame, m.
    pub position: [f32; 3],
    /// Outward unit normal (into the object), palm frame.
    pub normal: [f32; 3],
}

/// A stable grasp found by the planner.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspRecord {
    /// The object's name (a generated object such as `mug-m`).
    pub object: String,
    /// The planner's sample index for this object: with the build's seed, what makes the grasp
    /// reproducible, and the key that resuming and merging use.
    pub sample: u64,
    /// P: the palm frame in the object frame, `[px, py, pz, qx, qy, qz, qw]` (m; unit quaternion).
    pub pose: [f32; 7],
    /// J: every hand joint's angle (rad) or position (m), in the hand model's joint order.
    pub joints: Vec<f32>,
    /// T: every taxel's reading, kPa, in the skin layout's order.
    pub taxels: Vec<f32>,
    /// C: the activated taxels as contacts.
    pub contacts: Vec<RecordContact>,
    /// s: the selected DOF values (the profile's `selected_dofs`: the Barrett spread), rad.
    pub dofs: Vec<f32>,
    /// Ferrari-Canny epsilon.
    pub epsilon: f64,
    /// Volume of the grasp wrench space hull.
    pub volume: f64,
}
