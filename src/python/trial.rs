//! Scenes and steerable trials for Python.

use std::path::PathBuf;

use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::arrays::array;
use super::error;
use crate::env::grasp::{Shapes, write_taxels};
use crate::env::{Models, Session};
use crate::model::scene::{GraspFamily, Scene};
use crate::sim::trial::{Command, Fingers, pose7};

/// A scene: the hand, the objects on their support, the grasp family, physics and controller
/// settings (the TOML files under `assets/scenes/`).
#[pyclass(name = "Scene", module = "grasplab", from_py_object)]
#[derive(Clone)]
pub struct PyScene {
    pub(crate) scene: Scene,
}

#[pymethods]
impl PyScene {
    /// The default scene: `hand` and the one object `object` on the table.
    #[new]
    #[pyo3(signature = (hand = "barrett", object = "cylinder", seed = 0))]
    fn new(hand: &str, object: &str, seed: u64) -> Self {
        PyScene {
            scene: Scene::on_table(hand, object, seed),
        }
    }

    /// Read a scene TOML file.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        Scene::load(&path).map(|scene| PyScene { scene }).map_err(error)
    }

    /// Parse scene TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Scene::parse(text, std::path::Path::new("<scene>"))
            .map(|scene| PyScene { scene })
            .map_err(error)
    }

    /// The scene as TOML.
    fn to_toml(&self) -> PyResult<String> {
        self.scene.to_toml().map_err(error)
    }

    /// The hand's name (or URDF path).
    #[getter]
    fn hand(&self) -> String {
        self.scene.hand.name.clone()
    }

    /// The objects' names, in scene order.
    #[getter]
    fn objects(&self) -> Vec<String> {
        self.scene.objects.iter().map(|o| o.name.clone()).collect()
    }

    /// The seed every random number of a run comes from.
    #[getter]
    fn seed(&self) -> u64 {
        self.scene.seed
    }

    fn __repr__(&self) -> String {
        format!("Scene(hand={:?}, objects={:?})", self.hand(), self.objects())
    }
}

/// The scene a constructor's `hand`, `object` and `scene` arguments name.
pub(crate) fn scene_of(hand: &str, object: &str, scene: Option<&PyScene>) -> Scene {
    match scene {
        Some(s) => s.scene.clone(),
        None => Scene::on_table(hand, object, 0),
    }
}

/// The state of a trial after a step, lab frame; arrays are numpy (float32).
#[pyclass(name = "TrialView", module = "grasplab", frozen, get_all)]
pub struct PyTrialView {
    /// Simulated time, s.
    time: f32,
    /// Steps simulated so far.
    step: usize,
    /// The phase label (`approach`, `close`, `lift`, `hold`, `open`...).
    phase: &'static str,
    /// Joint positions (rad or m), in `joint_names` order.
    joints: Py<PyArrayDyn<f32>>,
    /// Joint velocities.
    joint_velocities: Py<PyArrayDyn<f32>>,
    /// Taxel readings, kPa: pads x rows x cols (cells a smaller pad lacks read 0).
    taxels: Py<PyArrayDyn<f32>>,
    /// The palm frame: x, y, z, qx, qy, qz, qw.
    palm_pose: Py<PyArrayDyn<f32>>,
    /// The target object's pose: x, y, z, qx, qy, qz, qw.
    object_pose: Py<PyArrayDyn<f32>>,
    /// Contacts between the hand and the target object: `link` (names), `point` and `normal`
    /// (n x 3, the normal into the object), `force` (N) and `depth` (m).
    contacts: Py<PyDict>,
}

#[pymethods]
impl PyTrialView {
    fn __repr__(&self) -> String {
        format!(
            "TrialView(time={:.3}, step={}, phase={:?})",
            self.time, self.step, self.phase
        )
    }
}

fn view_of(py: Python<'_>, session: &Session, shapes: &Shapes) -> PyResult<PyTrialView> {
    let models = session.models();
    let live = session.live();
    let trial = &live.trial;
    let mut taxels = Vec::new();
    write_taxels(&models.layout, &live.sensor.last.values, shapes, &mut taxels);
    let contacts = trial.contacts();
    let n = contacts.len();
    let d = PyDict::new(py);
    let links: Vec<&str> = contacts
        .iter()
        .map(|c| models.hand.bodies[c.body].name.as_str())
        .collect();
    d.set_item("link", links)?;
    let flat =
        |f: &dyn Fn(&crate::sim::world::HandContact) -> [f32; 3]| contacts.iter().flat_map(f).collect::<Vec<f32>>();
    d.set_item("point", array(py, flat(&|c| c.point.to_array()), &[n, 3])?)?;
    d.set_item("normal", array(py, flat(&|c| c.normal.to_array()), &[n, 3])?)?;
    d.set_item("force", array(py, contacts.iter().map(|c| c.force).collect(), &[n])?)?;
    d.set_item("depth", array(py, contacts.iter().map(|c| c.depth).collect(), &[n])?)?;
    let j = trial.joints().len();
    Ok(PyTrialView {
        time: trial.time(),
        step: trial.steps(),
        phase: trial.phase().name(),
        joints: array(py, trial.joints().to_vec(), &[j])?.unbind(),
        joint_velocities: array(py, trial.joint_velocities().to_vec(), &[j])?.unbind(),
        taxels: array(py, taxels, &[shapes.pads, shapes.rows, shapes.cols])?.unbind(),
        palm_pose: array(py, pose7(&trial.palm_frame()).to_vec(), &[7])?.unbind(),
        object_pose: array(
            py,
            pose7(&trial.world().object_pose(models.scene.target)).to_vec(),
            &[7],
        )?
        .unbind(),
        contacts: d.unbind(),
    })
}

/// A trial stepped from Python: the hand starts at a pre-grasp planned from the scene (the
/// approach distance back, fingers open) and moves as commanded.
#[pyclass(name = "Trial", module = "grasplab")]
pub struct PyTrial {
    pub(crate) session: Session,
    shapes: Shapes,
}

fn parse_fingers(name: &str) -> PyResult<Fingers> {
    match name {
        "close" => Ok(Fingers::Close),
        "stop" => Ok(Fingers::Stop),
        "open" => Ok(Fingers::Open),
        _ => Err(error(format!(
            "fingers must be 'close', 'stop' or 'open', not '{name}'"
        ))),
    }
}

#[pymethods]
impl PyTrial {
    /// A trial of `hand` on `object` (or of `scene`), its pre-grasp drawn from `seed`; the grasp
    /// family is `grasp` (`top`, `tilted_top`, `side`, `mixed`) or the scene's.
    #[new]
    #[pyo3(signature = (hand = "barrett", object = "cylinder", *, scene = None, seed = 0, grasp = None))]
    fn new(
        py: Python<'_>,
        hand: &str,
        object: &str,
        scene: Option<PyRef<'_, PyScene>>,
        seed: u64,
        grasp: Option<&str>,
    ) -> PyResult<Self> {
        let mut scene = scene_of(hand, object, scene.as_deref());
        scene.seed = seed;
        if let Some(g) = grasp {
            scene.grasp.family = parse_family(g)?;
        }
        let session = py.detach(move || {
            let models = Models::of(scene).map_err(|e| e.to_string())?;
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            Session::start(models, &mut rng, seed).map_err(|f| f.reason)
        });
        let session = session.map_err(error)?;
        let shapes = Shapes::of(session.models());
        Ok(PyTrial { session, shapes })
    }

    /// Step `steps` times: the palm frame's origin to `palm` (lab, m) by the end of the first
    /// step, the finger drive switched to `fingers` (`close`, `stop`, `open`). The world steps
    /// with the GIL released. A physics blow-up raises GraspLabError.
    #[pyo3(signature = (palm = None, fingers = None, steps = 1))]
    fn step(
        &mut self,
        py: Python<'_>,
        palm: Option<[f32; 3]>,
        fingers: Option<&str>,
        steps: usize,
    ) -> PyResult<PyTrialView> {
        let fingers = fingers.map(parse_fingers).transpose()?;
        if let Some(i) = palm.and_then(|p| p.iter().position(|v| !v.is_finite())) {
            return Err(error(format!("palm[{i}] is not a finite number")));
        }
        let session = &mut self.session;
        let stepped = py.detach(|| {
            session.with_live(|_, live| {
                let mut command = Command {
                    palm: palm.map(|p| rapier3d::math::Vector::new(p[0], p[1], p[2])),
                    fingers,
                };
                for _ in 0..steps {
                    live.trial.step(command).map_err(|d| d.0)?;
                    command.fingers = None;
                }
                live.sensor.read(&live.trial.view());
                Ok::<(), String>(())
            })
        });
        stepped.map_err(error)?;
        self.view(py)
    }

    /// The state after the last step.
    fn view(&self, py: Python<'_>) -> PyResult<PyTrialView> {
        view_of(py, &self.session, &self.shapes)
    }

    /// Joint names, in the order of `joints`.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.session
            .models()
            .hand
            .joints
            .iter()
            .map(|j| j.name.clone())
            .collect()
    }

    /// Pad names, in the order of `taxels`.
    #[getter]
    fn pad_names(&self) -> Vec<String> {
        self.session
            .models()
            .layout
            .pads
            .iter()
            .map(|p| p.name.clone())
            .collect()
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f32 {
        self.session.live().trial.time()
    }

    /// Physics time step, s.
    #[getter]
    fn dt(&self) -> f32 {
        self.session.models().scene.physics.dt
    }

    /// Ferrari-Canny quality of the grasp now, as the CLI's trials report it at the end of
    /// closing: one contact per touching link, the object's centre of mass and maximum radius,
    /// the solver's friction; the volume when `volume`. `None` when no link touches the object.
    #[pyo3(signature = (volume = true))]
    fn quality<'py>(&self, py: Python<'py>, volume: bool) -> PyResult<Option<Bound<'py, PyDict>>> {
        let models = self.session.models();
        let mut scene = models.scene.clone();
        scene.quality.volume = volume;
        let trial = &self.session.live().trial;
        let target = scene.target;
        let x_wo = trial.world().object_pose(target);
        let contacts = trial.contacts().to_vec();
        let object = &models.objects[target];
        let r = py.detach(|| crate::assess::grasp_quality(&scene, object, x_wo, &contacts));
        r.map(|r| super::quality::result_dict(py, &r)).transpose()
    }

    /// The target object's centre of mass, lab, m.
    #[getter]
    fn object_com(&self) -> [f32; 3] {
        self.session.live().trial.target_com().to_array()
    }
}

/// A grasp family by its scene name.
pub(crate) fn parse_family(name: &str) -> PyResult<GraspFamily> {
    match name {
        "top" => Ok(GraspFamily::Top),
        "tilted_top" => Ok(GraspFamily::TiltedTop),
        "side" => Ok(GraspFamily::Side),
        "mixed" => Ok(GraspFamily::Mixed),
        _ => Err(error(format!(
            "grasp must be 'top', 'tilted_top', 'side' or 'mixed', not '{name}'"
        ))),
    }
}
