//! The harnesses that measure: Figure 3 of Dang & Allen in the dynamic and the kinematic world,
//! the main job's grasping episodes and their shards, the agreement of the kinematic and
//! the dynamic closing, the kNN and epsilon benchmarks, and their paired statistics.
//!
//! Library rooms never import this one; the command line does.

/// `writeln!` into a report String (writes into memory cannot fail); the harnesses' reports.
macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

pub mod accuracy;
pub mod agreement;
pub mod calibrate;
pub mod episodes;
pub mod figure3;
pub mod figure3_kinematic;
pub mod gate;
pub mod knn;
pub mod levers;
pub mod mujoco;
pub mod paired;
pub mod physics;
pub mod protocol;
pub mod quality;
pub mod stability;
