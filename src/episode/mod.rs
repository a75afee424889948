//! Blind-grasping episodes with both methods in one loop: the continuous stability estimator
//! decides when a grasp is stable (and may end the close early), the tactile experience says
//! how to adjust one that is not. The benchmark that compares the four methods on them is
//! [`crate::bench::episodes`].

pub mod controller;
pub mod training;
pub mod watch;

pub use controller::{EpisodeContext, EpisodeResult, EpisodeSettings, Method, TimeSplit, run_episode, start_on_scene};
pub use watch::{EpisodeWatch, StepLog};
