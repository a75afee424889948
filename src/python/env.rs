//! The grasping environment's native core for Python: one environment, and many stepped in
//! parallel. `grasplab.envs` wraps them in Gymnasium's `Env` and `VectorEnv`.

use numpy::{PyArrayDyn, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::array;
use super::error;
use super::trial::{PyScene, parse_family, scene_of};
use crate::env::grasp::{ACTION_LEN, EnvConfig, GraspEnv, Observation, Reward, Shapes, StepInfo};
use crate::env::vector::VectorEnv;

/// How a grasping environment is made and steered (one object for the single and the vector
/// environment); a wrong value fails here, naming its argument.
#[pyclass(name = "EnvConfig", module = "grasplab", frozen)]
pub struct PyEnvConfig {
    config: EnvConfig,
}

#[pymethods]
impl PyEnvConfig {
    #[new]
    #[pyo3(signature = (hand = "barrett", object = "cylinder", *, scene = None, grasp = None, frame_skip = 8,
        max_speed = 0.15, max_turn_rate = 0.5, reward_type = "sparse", object_offset = 0.0, max_episode_steps = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        hand: &str,
        object: &str,
        scene: Option<PyRef<'_, PyScene>>,
        grasp: Option<&str>,
        frame_skip: usize,
        max_speed: f32,
        max_turn_rate: f32,
        reward_type: &str,
        object_offset: f32,
        max_episode_steps: Option<usize>,
    ) -> PyResult<Self> {
        let mut c = EnvConfig::new(hand, object);
        if scene.is_some() {
            c.scene = scene_of(hand, object, scene.as_deref());
        }
        if let Some(g) = grasp {
            c.scene.grasp.family = parse_family(g)?;
        }
        c.frame_skip = frame_skip;
        c.max_speed = max_speed;
        c.max_turn_rate = max_turn_rate;
        c.reward = Reward::parse(reward_type).map_err(error)?;
        c.object_offset = object_offset;
        c.max_episode_steps = max_episode_steps;
        c.check().map_err(error)?;
        Ok(PyEnvConfig { config: c })
    }
}

/// What the Gymnasium classes build their spaces and names from: `shapes` (joints, pads, rows,
/// columns), `joint_names`, `pad_names`, `control_dt` (s), and `low` and `high`, the
/// observation's bounds as dicts of float32 arrays (observations are clamped to them).
fn description<'py>(py: Python<'py>, env: &GraspEnv) -> PyResult<Bound<'py, PyDict>> {
    let s = env.shapes();
    let [lo, hi] = env.bounds();
    let d = PyDict::new(py);
    d.set_item("shapes", (s.joints, s.pads, s.rows, s.cols))?;
    d.set_item("joint_names", env.joint_names())?;
    d.set_item("pad_names", env.pad_names())?;
    d.set_item("control_dt", env.control_dt())?;
    d.set_item("low", observation_dict(py, s, std::slice::from_ref(lo), false)?)?;
    d.set_item("high", observation_dict(py, s, std::slice::from_ref(hi), false)?)?;
    Ok(d)
}

/// Observation arrays (float32) of `n` environments stacked, as a dict; `n = None` for one
/// environment without the leading axis.
fn observation_dict<'py>(
    py: Python<'py>,
    s: &Shapes,
    obs: &[Observation],
    stacked: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let n = obs.len();
    let lead = |rest: &[usize]| -> Vec<usize> {
        if stacked {
            std::iter::once(n).chain(rest.iter().copied()).collect()
        } else {
            rest.to_vec()
        }
    };
    let d = PyDict::new(py);
    let gather =
        |f: &dyn Fn(&Observation) -> &[f32]| obs.iter().flat_map(|o| f(o).iter().copied()).collect::<Vec<f32>>();
    d.set_item("joints", array(py, gather(&|o| &o.joints), &lead(&[s.joints]))?)?;
    d.set_item(
        "joint_velocities",
        array(py, gather(&|o| &o.joint_velocities), &lead(&[s.joints]))?,
    )?;
    d.set_item(
        "taxels",
        array(py, gather(&|o| &o.taxels), &lead(&[s.pads, s.rows, s.cols]))?,
    )?;
    d.set_item("palm_pose", array(py, gather(&|o| &o.palm_pose), &lead(&[7]))?)?;
    Ok(d)
}

fn info_dict<'py>(py: Python<'py>, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("is_success", info.success)?;
    d.set_item("object_pose", array(py, info.object_pose.to_vec(), &[7])?)?;
    d.set_item("object_rise", info.object_rise)?;
    d.set_item("touching_links", info.touching_links)?;
    d.set_item("grip_force", info.grip_force)?;
    d.set_item("diverged", info.diverged.as_str())?;
    Ok(d)
}

/// Seconds the Rust environment alone takes for `episodes` (each a seed for its reset and its
/// actions, n x 7): every step and its observation timed, resets not; the GIL is released.
/// `python -m grasplab.bench` runs the same episodes through the Gymnasium class to compare.
#[pyfunction]
pub(crate) fn time_native_steps(
    py: Python<'_>,
    episodes: Vec<(u64, PyReadonlyArray2<'_, f32>)>,
    config: PyRef<'_, PyEnvConfig>,
) -> PyResult<f64> {
    let c = config.config.clone();
    let mut plans = Vec::with_capacity(episodes.len());
    for (seed, actions) in &episodes {
        let a = actions.as_slice().map_err(|e| error(format!("actions: {e}")))?.to_vec();
        plans.push((*seed, a));
    }
    py.detach(move || {
        let mut env = GraspEnv::new(c)?;
        let mut obs = Observation::default();
        let mut spent = std::time::Duration::ZERO;
        for (seed, actions) in &plans {
            env.reset(*seed)?;
            for a in actions.chunks(ACTION_LEN) {
                if env.done() {
                    break;
                }
                let started = std::time::Instant::now();
                env.step(a)?;
                env.observe(&mut obs);
                spent += started.elapsed();
            }
        }
        Ok::<f64, String>(spent.as_secs_f64())
    })
    .map_err(error)
}

/// One grasping environment (see `grasplab.envs.GraspEnv`, which wraps it for Gymnasium).
#[pyclass(name = "NativeGraspEnv", module = "grasplab")]
pub struct PyGraspEnv {
    env: GraspEnv,
    obs: Observation,
    /// The renderer, made on the first `render` call (and again for another size).
    #[cfg(feature = "render")]
    camera: Option<crate::env::EnvCamera>,
}

/// Why a build without the renderer cannot render.
#[cfg(not(feature = "render"))]
pub(crate) const NO_RENDERER: &str = "render_mode='rgb_array' needs the renderer built in: \
     MATURIN_PEP517_ARGS='--features python,render' pip install . (on a machine without a GPU, with \
     the software Vulkan driver: apt-get install mesa-vulkan-drivers libvulkan1)";

#[pymethods]
impl PyGraspEnv {
    #[new]
    fn new(py: Python<'_>, config: PyRef<'_, PyEnvConfig>) -> PyResult<Self> {
        let c = config.config.clone();
        let env = py.detach(move || GraspEnv::new(c)).map_err(error)?;
        Ok(PyGraspEnv {
            env,
            obs: Observation::default(),
            #[cfg(feature = "render")]
            camera: None,
        })
    }

    /// Start an episode from `seed`; returns the observation dict and the info dict.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let env = &mut self.env;
        py.detach(|| env.reset(seed)).map_err(error)?;
        self.env.observe(&mut self.obs);
        Ok((
            observation_dict(py, self.env.shapes(), std::slice::from_ref(&self.obs), false)?,
            info_dict(py, self.env.last_info())?,
        ))
    }

    /// One environment step: (observation, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(Bound<'py, PyDict>, f32, bool, bool, Bound<'py, PyDict>)> {
        let a = action.as_slice().map_err(|e| error(format!("action: {e}")))?.to_vec();
        let env = &mut self.env;
        let info = py.detach(|| env.step(&a).cloned()).map_err(error)?;
        self.env.observe(&mut self.obs);
        Ok((
            observation_dict(py, self.env.shapes(), std::slice::from_ref(&self.obs), false)?,
            info.reward,
            info.terminated,
            info.truncated,
            info_dict(py, &info)?,
        ))
    }

    /// Shapes, names, control period and observation bounds (see `description`).
    #[getter]
    fn description<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        description(py, &self.env)
    }

    /// A picture of the world now, seen by the front camera: height x width x 3 uint8 (RGB),
    /// drawn with the GIL released. Needs the renderer built in (`grasplab._native.RENDER`).
    #[pyo3(signature = (width = 480, height = 360))]
    fn render<'py>(&mut self, py: Python<'py>, width: u32, height: u32) -> PyResult<Bound<'py, PyArrayDyn<u8>>> {
        #[cfg(feature = "render")]
        {
            let (env, camera) = (&self.env, &mut self.camera);
            let picture = py
                .detach(|| -> Result<crate::render::RgbaImage, String> {
                    if camera.as_ref().is_none_or(|c| c.size() != [width, height]) {
                        *camera = Some(crate::env::EnvCamera::new([width, height])?);
                    }
                    camera.as_mut().expect("made above").picture(env)
                })
                .map_err(error)?;
            let rgb: Vec<u8> = picture
                .as_raw()
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
            array(py, rgb, &[height as usize, width as usize, 3])
        }
        #[cfg(not(feature = "render"))]
        {
            let _ = (py, width, height);
            Err(error(NO_RENDERER))
        }
    }
}

/// Many grasping environments stepped in parallel in Rust (see `grasplab.envs.GraspVectorEnv`).
#[pyclass(name = "NativeVectorEnv", module = "grasplab")]
pub struct PyVectorEnv {
    envs: VectorEnv,
    obs: Vec<Observation>,
}

#[pymethods]
impl PyVectorEnv {
    #[new]
    fn new(py: Python<'_>, num_envs: usize, config: PyRef<'_, PyEnvConfig>) -> PyResult<Self> {
        let c = config.config.clone();
        let envs = py.detach(move || VectorEnv::new(&c, num_envs)).map_err(error)?;
        let obs = vec![Observation::default(); num_envs];
        Ok(PyVectorEnv { envs, obs })
    }

    /// Shapes, names, control period and observation bounds of each environment (see
    /// `description`).
    #[getter]
    fn description<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.envs.with_first(|env| description(py, env))
    }

    /// Reset environment i with `seeds[i]`; returns the stacked observation dict.
    fn reset<'py>(&mut self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<Bound<'py, PyDict>> {
        let envs = &mut self.envs;
        py.detach(|| envs.reset(&seeds)).map_err(error)?;
        self.observations(py)
    }

    /// Step every environment with its row of `actions` (n x 7, float32): the stacked
    /// observation dict, then rewards, terminated, truncated, is_success and autoreset (arrays
    /// of n), and the object poses (n x 7).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let shape = actions.shape();
        if shape[1] != ACTION_LEN {
            return Err(error(format!(
                "actions must have shape ({}, {ACTION_LEN}), not ({}, {})",
                self.envs.len(),
                shape[0],
                shape[1]
            )));
        }
        let a = actions.as_slice().map_err(|e| error(format!("actions: {e}")))?.to_vec();
        let envs = &mut self.envs;
        py.detach(|| envs.step(&a)).map_err(error)?;
        let n = self.envs.len();
        let infos: Vec<StepInfo> = (0..n).map(|i| self.envs.info(i)).collect();
        let out = PyDict::new(py);
        out.set_item(
            "reward",
            array(py, infos.iter().map(|i| f64::from(i.reward)).collect(), &[n])?,
        )?;
        out.set_item(
            "terminated",
            array(py, infos.iter().map(|i| i.terminated).collect(), &[n])?,
        )?;
        out.set_item(
            "truncated",
            array(py, infos.iter().map(|i| i.truncated).collect(), &[n])?,
        )?;
        out.set_item(
            "is_success",
            array(py, infos.iter().map(|i| i.success).collect(), &[n])?,
        )?;
        out.set_item(
            "autoreset",
            array(py, (0..n).map(|i| self.envs.autoreset(i)).collect(), &[n])?,
        )?;
        out.set_item(
            "object_pose",
            array(py, infos.iter().flat_map(|i| i.object_pose).collect(), &[n, 7])?,
        )?;
        out.set_item(
            "object_rise",
            array(py, infos.iter().map(|i| i.object_rise).collect(), &[n])?,
        )?;
        out.set_item(
            "touching_links",
            array(py, infos.iter().map(|i| i.touching_links as i64).collect(), &[n])?,
        )?;
        out.set_item(
            "grip_force",
            array(py, infos.iter().map(|i| i.grip_force).collect(), &[n])?,
        )?;
        out.set_item(
            "diverged",
            infos.iter().map(|i| i.diverged.clone()).collect::<Vec<String>>(),
        )?;
        Ok((self.observations(py)?, out))
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }
}

impl PyVectorEnv {
    fn observations<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        for (i, o) in self.obs.iter_mut().enumerate() {
            self.envs.observe(i, o);
        }
        observation_dict(py, self.envs.shapes(), &self.obs, true)
    }
}
