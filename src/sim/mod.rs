//! Physics: the Rapier world of a trial, a trial the caller steps ([`trial::Trial`]), the
//! controllers that make up a grasp, the grasp sampler and the standard trial script.

pub mod controller;
pub mod sampler;
pub mod script;
pub mod trial;
pub mod world;

pub use script::{Outcome, TrialResult, run_trial, trial_seed};
pub use trial::{Command, Fingers, Flow, Phase, StepObserver, StepView, Trial, TrialSetup};
pub use world::World;
