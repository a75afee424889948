//! Grasp quality (Ferrari-Canny epsilon on GraspLab's own hull) for Python.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::error;
use crate::quality::{
    Contact, ContactModel, DEFAULT_EDGES, DEFAULT_FRICTION, DEFAULT_PATCH_RADIUS, Grasp, QualityConfig, QualityResult,
};

/// A quality result as a dict: epsilon, volume (None when not computed), force_closure, reason
/// and the wrench counts.
pub(crate) fn result_dict<'py>(py: Python<'py>, r: &QualityResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("epsilon", r.epsilon)?;
    d.set_item("volume", r.volume)?;
    d.set_item("force_closure", r.force_closure())?;
    d.set_item("reason", r.reason())?;
    d.set_item("wrenches", r.wrenches)?;
    d.set_item("distinct_wrenches", r.distinct_wrenches)?;
    Ok(d)
}

/// Ferrari-Canny quality of contacts on an object: `points` and `normals` (n x 3; normals into
/// the object, any length), the object's centre of mass `center` and maximum radius
/// `max_radius` (torques are divided by it). `forces` (n, N) weigh the contacts when
/// `force_weighted`; `soft_finger` adds torsional friction over a `patch_radius` patch. Returns
/// a dict: epsilon, volume, force_closure, reason, wrenches, distinct_wrenches.
#[pyfunction]
#[pyo3(signature = (points, normals, center, max_radius, *, forces = None, friction = DEFAULT_FRICTION,
    edges = DEFAULT_EDGES, soft_finger = false, patch_radius = DEFAULT_PATCH_RADIUS, volume = true,
    force_weighted = false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn quality<'py>(
    py: Python<'py>,
    points: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    center: [f64; 3],
    max_radius: f64,
    forces: Option<Vec<f64>>,
    friction: f64,
    edges: usize,
    soft_finger: bool,
    patch_radius: f64,
    volume: bool,
    force_weighted: bool,
) -> PyResult<Bound<'py, PyDict>> {
    if points.len() != normals.len() {
        return Err(error(format!(
            "normals: {} normals for {} points",
            normals.len(),
            points.len()
        )));
    }
    if let Some(f) = &forces
        && f.len() != points.len()
    {
        return Err(error(format!("forces: {} forces for {} points", f.len(), points.len())));
    }
    let contacts = points
        .iter()
        .zip(&normals)
        .enumerate()
        .map(|(i, (&position, &normal))| Contact {
            position,
            normal,
            force: forces.as_ref().map(|f| f[i]),
        })
        .collect();
    let grasp = Grasp {
        center,
        max_radius,
        contacts,
    };
    let config = QualityConfig {
        friction,
        edges,
        model: if soft_finger {
            ContactModel::SoftFinger { patch_radius }
        } else {
            ContactModel::Point
        },
        volume,
        force_weighted,
    };
    let r = py.detach(|| crate::quality::evaluate(&grasp, &config)).map_err(error)?;
    result_dict(py, &r)
}
