//! The interactive viewer (cargo feature `viewer`): a window with the shared renderer and egui
//! panels to watch a grasp trial, pause it, step it, tune the scene and run it again, with the
//! skin, the stability estimate and epsilon live.
//!
//! The parts that need no window carry the logic and are tested without one: [`params`] (the
//! tuning knobs, each a scene key), [`state`] (playback, camera, tuning; every input becomes an
//! [`state::Action`], also from a script), [`player`] (the trial, simulated on a worker thread
//! exactly as `grasplab run` does, paced by the window), [`panels`] (egui). [`app`] is the
//! window: winit, a wgpu surface, egui-wgpu.

pub mod app;
pub mod panels;
pub mod params;
pub mod player;
pub mod state;

pub use app::{Options, Summary, ViewerError, run};
pub use state::{Action, ViewerState, parse_script, save_scene};
