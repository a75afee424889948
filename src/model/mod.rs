//! Immutable models: hands (URDF + profile), objects, scenes. Parsing only; no physics state.

pub mod builtin;
pub mod draft;
pub mod generated;
pub mod geometry;
pub mod hand;
pub mod mesh;
pub mod object;
pub mod profile;
pub mod scene;
pub mod urdf;

pub use hand::HandModel;
pub use object::ObjectModel;
pub use scene::Scene;
