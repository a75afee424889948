//! The two learned parts for Python: the continuous stability model and the experience
//! database with its nearest neighbours and Algorithm 1.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::array;
use super::error;
use super::trial::PyTrial;
use crate::experience::adjust::{AdjustSettings, Experience};
use crate::experience::build::{Shard, build, resolve_objects};
use crate::experience::distance::ContactSet;
use crate::experience::owned::{OwnedExperience, Parts};
use crate::experience::planner::{PlanSettings, selected_dofs};
use crate::experience::store::Store;
use crate::model::HandModel;
use crate::model::builtin::builtin_hand;
use crate::sim::trial::pose7;
use crate::stability::{Estimator, FeatureLayout, StabilityModel};
use crate::tactile::contact_set::contact_set;
use crate::tactile::layout::SkinLayout;

/// Feature names of a built-in hand's stability samples: each pad's six image moments, then
/// each joint that is not a mimic follower.
#[pyfunction]
pub(crate) fn stability_features(hand: &str) -> PyResult<Vec<String>> {
    let hand = builtin_hand(hand).map_err(|e| error(format!("hand: {e}")))?;
    Ok(FeatureLayout::for_hand(&hand).names)
}

/// A trained continuous stability estimator (`grasplab stability train` writes them).
#[pyclass(name = "StabilityModel", module = "grasplab", frozen)]
pub struct PyStabilityModel {
    model: StabilityModel,
    path: PathBuf,
}

#[pymethods]
impl PyStabilityModel {
    /// Read a model file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let model = StabilityModel::load(&path).map_err(error)?;
        Ok(PyStabilityModel { model, path })
    }

    /// The hand it was trained for.
    #[getter]
    fn hand(&self) -> String {
        self.model.hand.clone()
    }

    /// Feature names, in the order `decision` takes them.
    #[getter]
    fn features(&self) -> Vec<String> {
        self.model.features.clone()
    }

    /// The classifier in words.
    #[getter]
    fn classifier(&self) -> String {
        self.model.describe_classifier()
    }

    /// The features of a trial's latest skin frame, in the model's order (the trial's hand must
    /// be the model's).
    fn features_of(&self, py: Python<'_>, trial: PyRef<'_, PyTrial>) -> PyResult<Py<PyAny>> {
        let x = self.trial_features(&trial)?;
        let n = x.len();
        Ok(array(py, x, &[n])?.into_any().unbind())
    }

    /// The classifier's decision value (at least 0: stable) for one sample: a trial (its latest
    /// skin frame) or a sequence of features in the model's order. One sample alone: no filter.
    fn decision(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let features: Vec<f64> = if let Ok(trial) = x.cast::<PyTrial>() {
            self.trial_features(&trial.borrow())?
        } else {
            x.extract()
                .map_err(|_| error("x: expected a Trial or a sequence of numbers"))?
        };
        if features.len() != self.model.features.len() {
            return Err(error(format!(
                "x: {} features, but the model takes {} ({})",
                features.len(),
                self.model.features.len(),
                self.model.features.join(", ")
            )));
        }
        Ok(Estimator::new(&self.model).update(&features).decision)
    }

    fn __repr__(&self) -> String {
        format!(
            "StabilityModel({:?}, hand={:?})",
            self.path.display().to_string(),
            self.model.hand
        )
    }
}

impl PyStabilityModel {
    fn trial_features(&self, trial: &PyTrial) -> PyResult<Vec<f64>> {
        let hand = &trial.session.models().hand;
        if hand.name != self.model.hand {
            return Err(error(format!(
                "trial: the model was trained for hand '{}', the trial has '{}'",
                self.model.hand, hand.name
            )));
        }
        let layout = FeatureLayout::for_hand(hand);
        self.model.check_layout(&layout, &self.path).map_err(error)?;
        let mut x = Vec::new();
        layout.extract(&trial.session.live().sensor.last, &mut x);
        Ok(x)
    }
}

/// An experience database: stable grasps with their tactile contacts.
#[pyclass(name = "Experience", module = "grasplab", frozen)]
pub struct PyExperience {
    /// The database, its hand, and the adjusters `adjust` made (one per search setting).
    owned: OwnedExperience,
}

fn open(path: &std::path::Path) -> PyResult<PyExperience> {
    let store = Store::open(path).map_err(error)?;
    let experience = Experience::load(&store).map_err(error)?;
    let hand = builtin_hand(&experience.hand).map_err(|e| error(format!("{}: {e}", path.display())))?;
    let layout = SkinLayout::new(&hand);
    Ok(PyExperience {
        owned: OwnedExperience::new(Parts {
            experience,
            hand,
            layout,
        }),
    })
}

impl PyExperience {
    fn experience(&self) -> &Experience {
        &self.owned.parts().experience
    }
}

#[pymethods]
impl PyExperience {
    /// Open a database file (`grasplab db build` or `Experience.build` writes them).
    #[staticmethod]
    fn open(path: PathBuf) -> PyResult<Self> {
        open(&path)
    }

    /// Plan a database into `path` (resuming one that was cut short): `samples` poses per
    /// object, kept where the kinematic grasp's epsilon clears the planner's threshold, then
    /// open it. `objects`: built-in names (default: the database's standard set).
    #[staticmethod]
    #[pyo3(signature = (path, hand = "barrett", objects = None, samples = 200, seed = 1))]
    fn build(
        py: Python<'_>,
        path: PathBuf,
        hand: &str,
        objects: Option<Vec<String>>,
        samples: usize,
        seed: u64,
    ) -> PyResult<Self> {
        let model = builtin_hand(hand).map_err(|e| error(format!("hand: {e}")))?;
        let names = objects.unwrap_or_else(crate::experience::build::default_objects);
        let objects = resolve_objects(&names).map_err(|e| error(format!("objects: {e}")))?;
        if samples == 0 {
            return Err(error("samples must be at least 1"));
        }
        let settings = PlanSettings {
            samples,
            ..PlanSettings::default()
        };
        py.detach(|| build(&path, &model, &objects, seed, &settings, Shard::ALL, &|_, _, _| {}))
            .map_err(error)?;
        open(&path)
    }

    /// Number of grasps.
    fn __len__(&self) -> usize {
        self.experience().len()
    }

    /// The hand the database was built for.
    #[getter]
    fn hand(&self) -> String {
        self.experience().hand.clone()
    }

    /// Every grasp's epsilon, in index order.
    #[getter]
    fn epsilon(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let e: Vec<f64> = self.experience().grasps.iter().map(|g| g.epsilon).collect();
        let n = e.len();
        Ok(array(py, e, &[n])?.into_any().unbind())
    }

    /// Grasp `i`: its id, object, epsilon, palm pose in the object frame (x, y, z, qx, qy, qz,
    /// qw), selected DOFs and contact points (palm frame, m).
    fn grasp<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let g = self
            .experience()
            .grasps
            .get(i)
            .ok_or_else(|| error(format!("i: grasp {i} of a database of {}", self.experience().len())))?;
        let d = PyDict::new(py);
        d.set_item("id", self.experience().ids[i])?;
        d.set_item("object", g.object.as_str())?;
        d.set_item("epsilon", g.epsilon)?;
        d.set_item("pose", array(py, g.pose.to_vec(), &[7])?)?;
        d.set_item("dofs", array(py, g.dofs.clone(), &[g.dofs.len()])?)?;
        let points: Vec<f32> = g.contacts.iter().flat_map(|c| c.position).collect();
        d.set_item("contacts", array(py, points, &[g.contacts.len(), 3])?)?;
        Ok(d)
    }

    /// The `k` nearest grasps to a contact set (`points`, palm frame, m; `dofs`, the selected
    /// DOFs) by the paper's contact distance: a list of (index, id, distance in mm), nearest first.
    #[pyo3(signature = (points, dofs, k = 5))]
    fn knn(&self, points: Vec<[f32; 3]>, dofs: Vec<f32>, k: usize) -> PyResult<Vec<(usize, u64, f32)>> {
        let want = self.owned.parts().hand.selected_dofs.len();
        if dofs.len() != want {
            return Err(error(format!("dofs: {} values, the hand selects {want}", dofs.len())));
        }
        let q = ContactSet::from_positions(&points, &dofs);
        Ok(self
            .experience()
            .index()
            .query(&q, k, None)
            .into_iter()
            .map(|n| (n.index, self.experience().ids[n.index], n.distance))
            .collect())
    }

    /// Algorithm 1 on a trial's grasp now (its activated taxels, and one point per touching link
    /// with `link_contacts`): the goal palm frame in the current palm frame (x, y, z, qx, qy, qz,
    /// qw), the selected DOFs there, the neighbour it leads to and the contact distances (mm).
    /// The adjuster a setting needs is made on its first call and kept.
    #[pyo3(signature = (trial, seed = 0, k = None, link_contacts = None))]
    fn adjust<'py>(
        &self,
        py: Python<'py>,
        trial: PyRef<'py, PyTrial>,
        seed: u64,
        k: Option<usize>,
        link_contacts: Option<bool>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let session = &trial.session;
        let hand = &session.models().hand;
        if hand.name != self.experience().hand {
            return Err(error(format!(
                "trial: the database was built for hand '{}', the trial has '{}'",
                self.experience().hand,
                hand.name
            )));
        }
        let mut settings = AdjustSettings::default();
        if let Some(k) = k {
            settings.k = k;
        }
        if let Some(l) = link_contacts {
            settings.link_contacts = l;
        }
        let live = session.live();
        let contacts = contact_set(&live.trial, &live.sensor, settings.link_contacts);
        let dofs = selected_dofs_now(hand, live.trial.joints());
        let a = py
            .detach(|| self.owned.adjust(&settings, &contacts, &dofs, seed))
            .map_err(error)?;
        let d = PyDict::new(py);
        d.set_item("goal", array(py, pose7(&a.goal).to_vec(), &[7])?)?;
        d.set_item("dofs", array(py, a.dofs.clone(), &[a.dofs.len()])?)?;
        d.set_item("neighbour", a.neighbour)?;
        d.set_item("neighbour_distance", a.neighbour_distance)?;
        d.set_item("distance", a.distance)?;
        d.set_item("angle", a.angle())?;
        d.set_item("shift", a.shift())?;
        Ok(d)
    }
}

/// The selected DOFs' values at joint positions `q`: each selected actuator's first joint.
fn selected_dofs_now(hand: &HandModel, q: &[f32]) -> Vec<f32> {
    let preshape: Vec<f32> = hand
        .actuators
        .iter()
        .map(|a| {
            a.joints
                .first()
                .map_or(0.0, |&(j, ratio)| q.get(j).copied().unwrap_or(0.0) / ratio)
        })
        .collect();
    selected_dofs(hand, &preshape)
}
