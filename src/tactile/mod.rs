//! The tactile skin: taxel pads from the hand profile, a soft-contact pressure model, tactile
//! images and their moments, taxel contacts in the hand frame, per-link aggregate contacts,
//! recording and a terminal heatmap.

pub mod contact_set;
pub mod heatmap;
pub mod layout;
pub mod pressure;
pub mod raycast;
pub mod record;
pub mod sensor;

pub use layout::SkinLayout;
pub use sensor::{TactileFrame, TactileSensor};
