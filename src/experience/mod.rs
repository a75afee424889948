//! Tactile experience (Dang & Allen): a database of stable grasps with their tactile contacts,
//! the contact distance between grasps, exact k-nearest-neighbour search under it, the
//! kinematic closing and planner that fill the database, and the hand adjustment it yields.

pub mod adjust;
pub mod apply;
pub mod build;
pub mod confirm;
pub mod distance;
pub mod initial;
pub mod kinematic;
pub mod knn;
pub mod owned;
pub mod planned;
pub mod planner;
pub mod record;
pub mod store;

pub use record::{GraspRecord, RecordContact};
