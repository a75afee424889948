//! GraspLab: robot hands with tactile skins learn to grasp.
//!
//! Hands are loaded from URDF with a hand profile ([`model`]), close on objects in a Rapier
//! world ([`sim`]), and trials run many at a time, deterministically from a seed.
#![warn(missing_docs)]

pub mod assess;
pub mod bench;
pub mod collect;
pub mod env;
pub mod episode;
pub mod error;
pub mod experience;
pub mod files;
pub mod hash;
pub mod job;
pub mod model;
pub mod plot;
#[cfg(feature = "python")]
pub mod python;
pub mod quality;
#[cfg(feature = "render")]
pub mod render;
pub mod report;
pub mod sim;
pub mod stability;
pub mod tactile;
#[cfg(feature = "viewer")]
pub mod viewer;

pub use error::{Error, Result};
