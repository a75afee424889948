//! Continuous grasp stability (Schill et al.): an SVM with a Gaussian kernel on the tactile
//! image moments of every pad and the joint angles, applied to every sample while the hand
//! closes, its 0/1 output smoothed by a mean or exponential filter and thresholded, so that a
//! stable grasp is recognised before the hand has finished closing.
//!
//! Pure maths on features: nothing here knows the simulation. [`crate::collect`] records the
//! datasets and runs the estimator inside trials.

pub mod dataset;
pub mod eval;
pub mod features;
pub mod filter;
pub mod forest;
pub mod model;
pub mod scaler;
pub mod svm;

pub use features::{FeatureLayout, Moments};
pub use filter::{Estimate, Estimator, Filter, FilterSettings};
pub use model::StabilityModel;
