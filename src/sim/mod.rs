//! Physics: the Rapier world of a trial, the grasp sampler, the trial phases and their outcome.

pub mod sampler;
pub mod trial;
pub mod world;

pub use trial::{Outcome, TrialResult};
pub use world::World;
