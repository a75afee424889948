//! The main job from Python: `grasplab.bench(...)` runs what `grasplab bench` runs, with the same
//! defaults, and returns the report `grasplab bench --json` prints.

use std::path::PathBuf;

use clap::ValueEnum;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::error;
use crate::bench::protocol::ProtocolName;
use crate::job::cache::Classifier;
use crate::job::{EpisodesArgs, Scale, run_job};

/// A value of a command-line enum by its name (`-` or `_`, any case); a ValueError naming the
/// argument and the known names otherwise.
fn choice<T: ValueEnum>(argument: &str, name: &str) -> PyResult<T> {
    T::from_str(&name.replace('_', "-"), true).map_err(|_| {
        let known: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        PyValueError::new_err(format!("{argument}: unknown '{name}'; known: {}", known.join(", ")))
    })
}

/// The main job, as `grasplab bench --json` runs it, with the CLI's defaults: the report as a
/// JSON string (`grasplab.bench` parses it into a dict). With `out`, the CLI's files are written
/// there as well. The episodes run with the GIL released, on `threads` workers (0: all cores);
/// the same seed gives the same episodes whatever the thread count.
#[pyfunction]
#[pyo3(signature = (*, objects=None, methods=None, episodes=None, adjustments=crate::job::DEFAULT_ADJUSTMENTS,
    seed=crate::job::DEFAULT_SEED, threads=0,
    scale="quick", protocol="pose-uncertainty", sigma_xy=None, sigma_yaw=None,
    planned_grasps=crate::bench::protocol::PLANNED_GRASPS, plan_samples=crate::bench::protocol::PLAN_SAMPLES,
    db=None, stability=None, classifier="best", hand_friction=None,
    back_off=crate::experience::apply::BACK_OFF, adjust_unfelt=false, link_contacts=false,
    no_confusion=false, shard=None, out=None, quiet=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn bench(
    py: Python<'_>,
    objects: Option<Vec<String>>,
    methods: Option<Vec<String>>,
    episodes: Option<usize>,
    adjustments: usize,
    seed: u64,
    threads: usize,
    scale: &str,
    protocol: &str,
    sigma_xy: Option<f32>,
    sigma_yaw: Option<f32>,
    planned_grasps: usize,
    plan_samples: usize,
    db: Option<PathBuf>,
    stability: Option<PathBuf>,
    classifier: &str,
    hand_friction: Option<f32>,
    back_off: f32,
    adjust_unfelt: bool,
    link_contacts: bool,
    no_confusion: bool,
    shard: Option<String>,
    out: Option<PathBuf>,
    quiet: bool,
) -> PyResult<String> {
    let args = EpisodesArgs {
        db,
        stability,
        objects: objects.unwrap_or_default(),
        methods: methods.unwrap_or_default(),
        episodes,
        adjustments,
        seed,
        threads,
        json: true,
        out,
        quiet,
        scale: choice::<Scale>("scale", scale)?,
        shard,
        merge: Vec::new(),
        hand_friction,
        back_off,
        adjust_unfelt,
        link_contacts,
        protocol: choice::<ProtocolName>("protocol", protocol)?,
        sigma_xy,
        sigma_yaw_deg: sigma_yaw,
        planned_grasps,
        plan_samples,
        baseline: None,
        classifier: choice::<Classifier>("classifier", classifier)?,
        no_confusion,
    };
    py.detach(move || -> anyhow::Result<String> {
        let run = run_job(&args)?;
        if let Some(dir) = &args.out {
            run.write(dir)?;
        }
        run.report_json()
    })
    .map_err(|e| error(format!("{e:#}")))
}
