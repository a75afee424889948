//! The `grasplab._native` Python module (feature `python`): the library's trials, scenes and
//! grasping environments for Python. The pure-Python package `python/grasplab` wraps it
//! (Gymnasium classes, registration); errors arrive as `grasplab.GraspLabError` with the
//! library's message, and the world steps with the GIL released.

mod arrays;
mod env;
mod job;
mod learned;
mod quality;
mod trial;

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::model::builtin::{HANDS, object_names};

create_exception!(
    grasplab._native,
    GraspLabError,
    PyValueError,
    "An error of GraspLab: bad input (a file, an argument) or a trial that cannot go on."
);

/// A GraspLab error as a Python exception, with the same message.
pub(crate) fn error(msg: impl std::fmt::Display) -> PyErr {
    GraspLabError::new_err(msg.to_string())
}

/// Names of the built-in hands.
#[pyfunction]
fn hands() -> Vec<&'static str> {
    HANDS.iter().map(|h| h.name).collect()
}

/// Names of the built-in objects (primitives and generated kinds with their sizes).
#[pyfunction]
fn objects() -> Vec<String> {
    object_names()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GraspLabError", m.py().get_type::<GraspLabError>())?;
    m.add_function(wrap_pyfunction!(hands, m)?)?;
    m.add_function(wrap_pyfunction!(objects, m)?)?;
    m.add_class::<trial::PyScene>()?;
    m.add_class::<trial::PyTrial>()?;
    m.add_class::<trial::PyTrialView>()?;
    m.add_class::<env::PyEnvConfig>()?;
    m.add_class::<env::PyGraspEnv>()?;
    m.add_class::<env::PyVectorEnv>()?;
    m.add_function(wrap_pyfunction!(env::time_native_steps, m)?)?;
    m.add_function(wrap_pyfunction!(quality::quality, m)?)?;
    m.add_function(wrap_pyfunction!(job::bench, m)?)?;
    m.add_function(wrap_pyfunction!(learned::stability_features, m)?)?;
    m.add_class::<learned::PyStabilityModel>()?;
    m.add_class::<learned::PyExperience>()?;
    m.add("ACTION_LEN", crate::env::ACTION_LEN)?;
    m.add("RENDER", cfg!(feature = "render"))?;
    #[cfg(not(feature = "render"))]
    m.add("NO_RENDERER", env::NO_RENDERER)?;
    #[cfg(feature = "render")]
    m.add("NO_RENDERER", "")?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
