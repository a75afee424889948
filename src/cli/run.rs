//! `grasplab run`: grasp trials, their table and files, with the skin, the estimator or
//! episodes when asked.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use rayon::prelude::*;

use grasplab::assess::TrialReport;
use grasplab::model::scene::{GraspFamily, Scene};
use grasplab::model::{HandModel, ObjectModel};
use grasplab::report::{self, Summary, print_stdout, write_file};
use grasplab::sim::trial::{NoObserver, TrialSetup};
use grasplab::sim::{TrialResult, run_trial};
use grasplab::tactile::{self, SkinLayout, TactileFrame, TactileSensor};

use super::scene::{load_models, scene_overridden};

#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// Scene file (TOML); without one the built-in default scene runs.
    scene: Option<PathBuf>,
    /// Hand: a built-in name (see `grasplab hands`) or a URDF file with a `.profile.toml` beside it.
    #[arg(long)]
    hand: Option<String>,
    /// Profile for a URDF hand (default: NAME.profile.toml beside the URDF).
    #[arg(long)]
    profile: Option<String>,
    /// Folder searched for the hand's `package://` mesh URIs (repeatable; added to the scene's).
    #[arg(long)]
    package_path: Vec<String>,
    /// Object to grasp: a built-in name (see `grasplab objects`) or a mesh file (OBJ, STL, DAE).
    #[arg(long)]
    object: Option<String>,
    /// Mass of the object, kg.
    #[arg(long)]
    mass: Option<f32>,
    /// Pre-grasp family to sample from.
    #[arg(long, value_enum)]
    family: Option<GraspFamily>,
    /// Number of trials (default: the scene's, 20 for the built-in scene).
    #[arg(long)]
    trials: Option<usize>,
    /// Seed of the run; trial i uses a seed derived from it.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object (trials and summary) on stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// Also compute each grasp's 6-D wrench-hull volume (as the scene key `quality.volume`);
    /// epsilon alone is many times faster.
    #[arg(long)]
    volume: bool,
    /// Write summary.json, trials.csv and per-trial step and contact CSVs into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Record every trial's tactile frames (numpy .npy arrays, CSV, JSON layout) into this folder.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Print each pad's final tactile image as a heatmap.
    #[arg(long)]
    tactile: bool,
    /// A stability model (`grasplab stability train`): its estimator runs every step and ends the
    /// close when it declares the grasp stable; each trial also runs with the full close, to compare.
    #[arg(long)]
    stability: Option<PathBuf>,
    /// Write one PNG per phase (approach, closed, lifted) of each trial into this folder (needs the `render` feature).
    #[arg(long)]
    screenshots: Option<PathBuf>,
    /// Run episodes instead of single trials: each step the stability estimator decides whether
    /// to lift; a grasp it does not call stable (or that drops the object) is adjusted from
    /// the experience database and closed again, up to --attempts times. `--stability` then
    /// names the model (default: the cached default one).
    #[arg(long)]
    episode: bool,
    /// --episode: the experience database (default: the cached default one, Barrett).
    #[arg(long)]
    db: Option<PathBuf>,
    /// --episode: adjustments after the initial grasp, at most.
    #[arg(long, default_value_t = 5)]
    attempts: usize,
    /// --episode: how a grasp that is not stable is adjusted: none, random, experience or
    /// experience-early-stop (the estimator also ends each close when it calls the grasp stable).
    #[arg(long, default_value = "experience-early-stop")]
    method: String,
}

fn load_scene(args: &RunArgs) -> Result<Scene> {
    let mut scene = scene_overridden(
        args.scene.as_deref(),
        args.hand.as_deref(),
        args.profile.as_deref(),
        args.object.as_deref(),
        args.seed,
    )?;
    scene.hand.package_path.extend(args.package_path.iter().cloned());
    if let Some(m) = args.mass {
        scene.objects[scene.target].mass = Some(m);
    }
    if let Some(f) = args.family {
        scene.grasp.family = f;
    }
    if let Some(t) = args.trials {
        scene.trials = t;
    }
    if args.volume {
        scene.quality.volume = true;
    }
    scene.check(args.scene.as_deref().unwrap_or(Path::new("<command line>")))?;
    Ok(scene)
}

/// Run every trial on a pool of `threads`; results come back in trial order.
fn run_trials<T: Send>(
    trials: usize,
    threads: Option<usize>,
    progress: bool,
    trial: impl Fn(usize) -> T + Sync,
) -> Result<Vec<T>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("cannot start worker threads")?;
    let bar = if progress {
        indicatif::ProgressBar::new(trials as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} trials {pos}/{len} [{bar:30}] {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let results = pool.install(|| {
        (0..trials)
            .into_par_iter()
            .map(|i| {
                let r = trial(i);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    Ok(results)
}

/// One trial with the skin read every step; its frames are written to `record` when given
/// (not for an invalid pre-grasp, which is no grasp to learn from).
fn tactile_trial(
    setup: &TrialSetup,
    layout: &SkinLayout,
    object: &str,
    index: usize,
    record: Option<&Path>,
) -> grasplab::Result<(TrialResult, TactileFrame)> {
    let seed = grasplab::sim::trial_seed(setup.scene.seed, index);
    let palm = setup.scene.controller.approach_stop == grasplab::model::scene::ApproachStop::PalmPads;
    let mut sensor =
        TactileSensor::new(setup.hand, layout, setup.scene.target, seed, record.is_some()).stop_on_palm_contact(palm);
    let result = run_trial(setup, index, &mut sensor);
    if let Some(dir) = record
        && result.outcome.is_valid()
    {
        let trial_dir = dir.join(format!("trial_{index:04}"));
        tactile::record::write_trial(&trial_dir, setup.hand, object, layout, &result, &sensor.frames)?;
    }
    Ok((result, sensor.last))
}

pub(crate) fn run(args: RunArgs) -> Result<()> {
    let mut out = String::new();
    if args.threads == Some(0) {
        anyhow::bail!("--threads must be at least 1");
    }
    let scene = load_scene(&args)?;
    let (hand, objects) = load_models(&scene)?;
    if args.episode {
        if args.tactile || args.screenshots.is_some() {
            anyhow::bail!("--tactile and --screenshots do not work with --episode yet: run them without it");
        }
        return grasplab::job::run_episodes(
            grasplab::job::EpisodeRunArgs {
                db: args.db,
                stability: args.stability,
                attempts: args.attempts,
                method: args.method,
                threads: args.threads.unwrap_or(0),
                json: args.json,
                out: args.out,
                record: args.record,
            },
            &scene,
            &hand,
            &objects,
        );
    }
    if let Some(dir) = &args.screenshots {
        crate::cli::render::screenshots(&scene, &hand, &objects, dir)?;
    }
    let setup = TrialSetup {
        scene: &scene,
        hand: &hand,
        objects: &objects,
        record: args.out.is_some(),
    };
    let object_name = objects[scene.target].name.clone();
    let started = Instant::now();
    // A palm-pad approach needs the skin in the loop to end it.
    let palm = scene.controller.approach_stop == grasplab::model::scene::ApproachStop::PalmPads;
    let skin = (args.record.is_some() || args.tactile || palm).then(|| SkinLayout::new(&hand));
    if let Some(dir) = &args.record {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    if let Some(model_file) = &args.stability {
        if args.record.is_some() || args.tactile {
            anyhow::bail!("--record and --tactile do not work with --stability yet: run them without it");
        }
        return run_with_stability(&args, &scene, &hand, &objects, model_file);
    }
    let (results, frames): (Vec<TrialResult>, Vec<Option<TactileFrame>>) = match &skin {
        Some(layout) => {
            let runs = run_trials(scene.trials, args.threads, !args.json, |i| {
                tactile_trial(&setup, layout, &object_name, i, args.record.as_deref())
            })?;
            let runs: Vec<(TrialResult, TactileFrame)> = runs.into_iter().collect::<grasplab::Result<_>>()?;
            runs.into_iter().map(|(r, f)| (r, Some(f))).unzip()
        }
        None => run_trials(scene.trials, args.threads, !args.json, |i| {
            (run_trial(&setup, i, &mut NoObserver), None)
        })?
        .into_iter()
        .unzip(),
    };
    let results: Vec<TrialReport> = results
        .into_iter()
        .map(|r| TrialReport::of(&scene, &objects, r))
        .collect();
    let seconds = started.elapsed().as_secs_f64();
    let summary = Summary::of(&results);
    if let Some(dir) = &args.record {
        write_file(&dir.join("trials.csv"), report::trials_csv(&results).as_bytes())?;
    }
    if let Some(dir) = &args.out {
        write_outputs(dir, &scene, &hand, &results, &summary)?;
    }
    if args.json {
        let doc = serde_json::json!({
            "hand": hand.name,
            "object": objects[scene.target].name,
            "seed": scene.seed,
            "trials": results,
            "summary": summary,
        });
        outln!(out, "{}", serde_json::to_string_pretty(&doc)?);
    } else {
        outln!(
            out,
            "{} on {} ({:.3} kg), {} {} grasps, seed {}",
            hand.name,
            objects[scene.target].name,
            objects[scene.target].mass(),
            scene.trials,
            serde_json::to_value(scene.grasp.family)?.as_str().unwrap_or(""),
            scene.seed
        );
        out.push_str(&summary.table(seconds));
        if let Some(dir) = &args.out {
            outln!(out, "results written to {}", dir.display());
        }
        if let (true, Some(layout)) = (args.tactile, &skin) {
            // (the skin also runs, unprinted, for a palm-pad approach)
            for (r, f) in results.iter().map(|r| &r.trial).zip(&frames) {
                if let Some(f) = f
                    && r.outcome.is_valid()
                {
                    outln!(
                        out,
                        "trial {} ({}), skin at t = {:.2} s:",
                        r.index,
                        r.outcome.name(),
                        f.time
                    );
                    out.push_str(&tactile::heatmap::render(layout, f));
                }
            }
        }
        if let Some(dir) = &args.record {
            outln!(
                out,
                "tactile frames recorded in {} (one folder per trial; see README)",
                dir.display()
            );
        }
    }
    print_stdout(&out);
    Ok(())
}

/// `run --stability`: every trial with the estimator ending its close, and again closed until
/// stall; the table and JSON say when it decided and what the early stop did to the outcome.
fn run_with_stability(
    args: &RunArgs,
    scene: &Scene,
    hand: &HandModel,
    objects: &[ObjectModel],
    model_file: &Path,
) -> Result<()> {
    use grasplab::collect::early_stop_trial;
    use grasplab::sim::Outcome;
    use grasplab::stability::{FeatureLayout, StabilityModel};
    let model = StabilityModel::load(model_file)?;
    model.check_layout(&FeatureLayout::for_hand(hand), model_file)?;
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: args.out.is_some(),
    };
    let skin = SkinLayout::new(hand);
    let started = Instant::now();
    let runs = run_trials(scene.trials, args.threads, !args.json, |i| {
        early_stop_trial(&setup, &skin, &model, i)
    })?;
    let seconds = started.elapsed().as_secs_f64();
    let (results, stops): (Vec<TrialResult>, Vec<_>) = runs.into_iter().unzip();
    let reports: Vec<TrialReport> = results
        .into_iter()
        .map(|r| TrialReport::of(scene, objects, r))
        .collect();
    let summary = Summary::of(&reports);
    let stopped: Vec<_> = stops
        .iter()
        .filter(|s| s.decision.is_some() && s.outcome.is_valid())
        .collect();
    let valid = stops.iter().filter(|s| s.outcome.is_valid()).count();
    let dropped = |o: Outcome| o == Outcome::Dropped;
    let share = |n: usize, d: usize| if d == 0 { 0.0 } else { n as f64 / d as f64 };
    let early_drop = share(stopped.iter().filter(|s| dropped(s.outcome)).count(), stopped.len());
    let full_drop_same = share(
        stopped.iter().filter(|s| dropped(s.full_close_outcome)).count(),
        stopped.len(),
    );
    let full_drop_all = share(stops.iter().filter(|s| dropped(s.full_close_outcome)).count(), valid);
    let fractions: Vec<f64> = stopped.iter().filter_map(|s| s.decision_fraction).collect();
    let mean_fraction = if fractions.is_empty() {
        0.0
    } else {
        fractions.iter().sum::<f64>() / fractions.len() as f64
    };
    let stability = serde_json::json!({
        "model": model_file.display().to_string(),
        "filter": model.filter,
        "early_stopped": stopped.len(),
        "dropped_share_early_stopped": early_drop,
        "dropped_share_same_trials_full_close": full_drop_same,
        "dropped_share_all_full_close": full_drop_all,
        "mean_decision_fraction_of_close": mean_fraction,
    });
    if let Some(dir) = &args.out {
        write_outputs(dir, scene, hand, &reports, &summary)?;
    }
    let mut out = String::new();
    if args.json {
        let trials: Vec<serde_json::Value> = reports
            .iter()
            .zip(&stops)
            .map(|(r, s)| {
                let mut v = serde_json::to_value(r).unwrap_or_default();
                v["stability"] = serde_json::to_value(s).unwrap_or_default();
                v
            })
            .collect();
        let doc = serde_json::json!({
            "hand": hand.name, "object": objects[scene.target].name, "seed": scene.seed,
            "trials": trials, "summary": summary, "stability": stability,
        });
        outln!(out, "{}", serde_json::to_string_pretty(&doc)?);
    } else {
        outln!(
            out,
            "{} on {}, {} trials with the stability estimator ({})",
            hand.name,
            objects[scene.target].name,
            scene.trials,
            model_file.display()
        );
        out.push_str(&summary.table(seconds));
        outln!(out, "{:<22}{:>10}", "early stopped", stopped.len());
        outln!(out, "{:<22}{:>9.1}%", "  of the close", mean_fraction * 100.0);
        outln!(out, "{:<22}{:>9.1}%", "  then dropped", early_drop * 100.0);
        outln!(out, "{:<22}{:>9.1}%", "  dropped, full close", full_drop_same * 100.0);
        outln!(out, "{:<22}{:>9.1}%", "all dropped, full", full_drop_all * 100.0);
    }
    print_stdout(&out);
    Ok(())
}

fn write_outputs(
    dir: &Path,
    scene: &Scene,
    hand: &HandModel,
    results: &[TrialReport],
    summary: &Summary,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let doc = serde_json::json!({ "scene": scene, "hand": hand.name, "trials": results, "summary": summary });
    write_file(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&doc)?.as_bytes(),
    )?;
    write_file(&dir.join("trials.csv"), report::trials_csv(results).as_bytes())?;
    for r in results.iter().map(|r| &r.trial).filter(|r| r.outcome.is_valid()) {
        write_file(
            &dir.join(format!("trial_{:04}_steps.csv", r.index)),
            report::steps_csv(hand, r).as_bytes(),
        )?;
        write_file(
            &dir.join(format!("trial_{:04}_contacts.csv", r.index)),
            report::contacts_csv(hand, r).as_bytes(),
        )?;
    }
    Ok(())
}
