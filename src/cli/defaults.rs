//! The defaults the benchmarks build on first use and cache: the experience database and the
//! episodes' stability model, in `$GRASPLAB_CACHE` (else the user's cache folder), named by
//! what they hold so that other settings give another file. Progress bars for long work.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};

use grasplab::episode::training::{self, TrainingSettings};
use grasplab::experience::build::{Shard, build, build_meta, default_objects, resolve_objects};
use grasplab::experience::planner::{PlanSettings, name_hash};
use grasplab::model::HandModel;
use grasplab::model::builtin::builtin_hand;
use grasplab::stability::StabilityModel;
use grasplab::stability::eval::{TrainSettings, train_searched};

/// How the default stability model is trained from `recipe`'s grasps.
fn default_train_settings(recipe: &TrainingSettings) -> TrainSettings {
    TrainSettings {
        contact_gate: recipe.contact_gate,
        moments: recipe.moments,
        ..TrainSettings::default()
    }
}

/// The cache file name of the default stability model for `hand` and `recipe`: named by what
/// it holds, so that other settings give another file.
fn default_model_name(hand: &HandModel, recipe: &TrainingSettings) -> String {
    let train = default_train_settings(recipe);
    let key = serde_json::json!({
        "recipe": "episodes-stability-model-v1",
        "hand": hand.name,
        "training": recipe,
        "folds": train.folds,
        "seed": train.seed,
        "filter": train.filter,
        "gate": train.contact_gate,
    })
    .to_string();
    format!("stability-{}-{:016x}.json", hand.name, name_hash(&key))
}

/// The default stability model for `hand` (the main job's recipe) if a run has cached it, with
/// its path; `None` when none is cached (nothing is trained here).
#[cfg(feature = "viewer")]
pub fn cached_default_model(hand: &HandModel, recipe: &TrainingSettings) -> Result<Option<(PathBuf, StabilityModel)>> {
    let path = cache_dir().join(default_model_name(hand, recipe));
    if !path.exists() {
        return Ok(None);
    }
    Ok(Some((path.clone(), StabilityModel::load(&path)?)))
}

/// The folder defaults are cached in: `$GRASPLAB_CACHE`, else the user's cache folder
/// (`$XDG_CACHE_HOME/grasplab` or `~/.cache/grasplab`), else `target/grasplab-cache`.
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("GRASPLAB_CACHE") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("grasplab");
    }
    if let Some(h) = std::env::var_os("HOME") {
        return PathBuf::from(h).join(".cache").join("grasplab");
    }
    PathBuf::from("target").join("grasplab-cache")
}

fn ensure_cache() -> Result<PathBuf> {
    let dir = cache_dir();
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create the cache folder {}", dir.display()))?;
    Ok(dir)
}

/// A progress bar on stderr (hidden with `quiet`).
pub fn progress_bar(quiet: bool, what: &str) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{what} {{pos}}/{{len}} [{{bar:30}}] {{msg}} {{elapsed_precise}} eta {{eta}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

/// Build the default database (Barrett, every generated object, `samples` hand poses per
/// object, seed 1) into the cache, or resume it: a finished one costs nothing. Says which.
pub fn default_database(quiet: bool, samples: usize) -> Result<PathBuf> {
    let hand = builtin_hand("barrett")?;
    let objects = resolve_objects(&default_objects())?;
    let settings = PlanSettings {
        samples,
        ..PlanSettings::default()
    };
    let seed = 1;
    let dir = ensure_cache()?;
    let meta = build_meta(&hand, &objects, seed, &settings);
    let key = serde_json::to_string(&meta)?;
    let path = dir.join(format!("experience-{}-{:016x}.sqlite", hand.name, name_hash(&key)));
    let bar = progress_bar(quiet, "building the default experience database");
    let progress = |done: usize, total: usize, kept: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(format!("{kept} grasps"));
    };
    let summary = build(&path, &hand, &objects, seed, &settings, Shard::ALL, &progress)?;
    bar.finish_and_clear();
    if !quiet {
        if summary.samples > 0 {
            eprintln!(
                "built the default experience database: {} grasps in {:.0} s, cached as {}",
                summary.grasps_total,
                summary.seconds,
                path.display()
            );
        } else {
            eprintln!(
                "using the cached default experience database ({} grasps): {}",
                summary.grasps_total,
                path.display()
            );
        }
    }
    Ok(path)
}

/// The default stability model of episodes with `hand`: trained on grasp sequences recorded
/// from the episodes' initial-grasp distribution on the database's own objects, as `stability
/// train` trains; cached (the training set beside it, in `<model>.data/`), and reused when the
/// recipe is the same. Says which.
pub fn default_model(hand: &HandModel, recipe: &TrainingSettings, quiet: bool) -> Result<(PathBuf, StabilityModel)> {
    let train = default_train_settings(recipe);
    let path = ensure_cache()?.join(default_model_name(hand, recipe));
    if path.exists() {
        let model = StabilityModel::load(&path)?;
        if !quiet {
            eprintln!(
                "using the cached default stability model ({} training sequences): {}",
                model.trained_on,
                path.display()
            );
        }
        return Ok((path, model));
    }
    let started = std::time::Instant::now();
    let objects = resolve_objects(&recipe.objects)?;
    let bar = progress_bar(quiet, "recording the stability model's training grasps");
    bar.set_length((objects.len() * recipe.per_object) as u64);
    let done = AtomicUsize::new(0);
    let tick = || bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    let ds = training::collect(hand, &objects, recipe, &tick);
    bar.finish_and_clear();
    let (stable, unstable) = ds.label_counts();
    if stable < 2 || unstable < 2 || ds.sequences.len() < train.folds {
        bail!(
            "the stability model's training grasps gave {stable} stable and {unstable} unstable sequences: too few to train on"
        );
    }
    // The training set stays beside the model: `grasplab stability eval` reads it.
    ds.write(&path.with_extension("data"))?;
    let trained = train_searched(&ds, &train).map_err(anyhow::Error::msg)?;
    trained.model.save(&path)?;
    if !quiet {
        eprintln!(
            "trained the default stability model on {} grasps ({stable} held, {unstable} not; cross-validated balanced accuracy {:.2}, whole sequences {:.2}) in {:.0} s, cached as {}",
            ds.sequences.len(),
            trained.cv_accuracy.unwrap_or(f64::NAN),
            trained.sequences.confusion.balanced_accuracy(),
            started.elapsed().as_secs_f64(),
            path.display()
        );
    }
    Ok((path, trained.model))
}
