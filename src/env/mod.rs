//! Trials kept across calls, and the grasping environment built on them: what the Python module
//! and its Gymnasium environments step.

pub mod grasp;
#[cfg(feature = "render")]
pub mod render;
pub mod session;
pub mod vector;

pub use grasp::{ACTION_LEN, EnvConfig, GraspEnv, Observation, Reward, Shapes, StepInfo};
#[cfg(feature = "render")]
pub use render::EnvCamera;
pub use session::{Models, Session};
pub use vector::VectorEnv;
