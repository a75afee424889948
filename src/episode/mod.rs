//! Blind-grasping episodes with both methods in one loop: the continuous stability estimator
//! decides when a grasp is stable (and may end the close early), the tactile experience says
//! how to adjust one that is not; and the benchmark that compares no adjustment, random
//! adjustments, experience adjustments and experience adjustments with the early stop.

pub mod controller;
pub mod training;
pub mod watch;

pub use controller::{EpisodeContext, EpisodeResult, EpisodeSettings, Method, TimeSplit, run_episode, start_on_scene};
pub use watch::{EpisodeWatch, StepLog};
