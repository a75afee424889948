//! The defaults the benchmarks build on first use and cache: the experience database and the
//! episodes' stability model, in `$GRASPLAB_CACHE` (else the user's cache folder), named by
//! what they hold so that other settings give another file. Progress bars for long work.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};

use crate::bench::protocol::{PlannedGrasps, plan_grasps};
use crate::episode::training::{self, TrainingSettings};
use crate::experience::build::{Shard, build, build_meta, default_objects, resolve_objects};
use crate::experience::kinematic::KinematicHand;
use crate::experience::planner::{PlanSettings, name_hash};
use crate::model::builtin::builtin_hand;
use crate::model::{HandModel, ObjectModel};
use crate::stability::StabilityModel;
use crate::stability::eval::{TrainSettings, train_searched};
use crate::tactile::SkinLayout;

/// Which classifier the episodes' default stability model is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Classifier {
    /// The better of the two out of fold on the training set (balanced accuracy).
    Best,
    /// The paper's SVM on the last sample of each close.
    Svm,
    /// Extra trees trained along the close on normalised moments and joint changes (beyond the
    /// paper; `stability eval`'s forest).
    ExtraTrees,
}

/// How the default stability model is trained from `recipe`'s grasps: the paper's SVM, or the
/// extra trees.
fn default_train_settings(recipe: &TrainingSettings, forest: bool) -> TrainSettings {
    use crate::stability::eval::{EVAL_FOREST, EVAL_JOINT_LAG, EVAL_STRIDE, TrainOn};
    let svm = TrainSettings {
        contact_gate: recipe.contact_gate,
        moments: recipe.moments,
        ..TrainSettings::default()
    };
    if !forest {
        return svm;
    }
    TrainSettings {
        moments: crate::stability::Moments::Normalised,
        joint_velocity: Some(EVAL_JOINT_LAG),
        train_on: TrainOn::Every { stride: EVAL_STRIDE },
        forest: Some(EVAL_FOREST),
        ..svm
    }
}

/// What the default model's training chose and why: beside the model as `<model>.choice.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelChoice {
    /// `svm` or `extra-trees`.
    pub classifier: String,
    /// Out-of-fold balanced accuracy of each classifier trained: (name, accuracy).
    pub out_of_fold: Vec<(String, f64)>,
}

/// The cache file name of the default stability model for `hand` and `recipe`: named by what
/// it holds, so that other settings give another file.
fn default_model_name(hand: &HandModel, recipe: &TrainingSettings, classifier: Classifier) -> String {
    let train = default_train_settings(recipe, false);
    let key = serde_json::json!({
        "recipe": "episodes-stability-model-v2",
        "classifier": classifier,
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
    let path = cache_dir().join(default_model_name(hand, recipe, Classifier::Best));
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
pub fn default_model(
    hand: &HandModel,
    recipe: &TrainingSettings,
    classifier: Classifier,
    quiet: bool,
) -> Result<(PathBuf, StabilityModel, ModelChoice)> {
    let path = ensure_cache()?.join(default_model_name(hand, recipe, classifier));
    let choice_path = path.with_extension("choice.json");
    if path.exists()
        && let Some(choice) = std::fs::read_to_string(&choice_path)
            .ok()
            .and_then(|t| serde_json::from_str::<ModelChoice>(&t).ok())
    {
        let model = StabilityModel::load(&path)?;
        if !quiet {
            eprintln!(
                "using the cached default stability model ({} training sequences): {}",
                model.trained_on,
                path.display()
            );
        }
        return Ok((path, model, choice));
    }
    let started = std::time::Instant::now();
    let mut objects = resolve_objects(&recipe.objects)?;
    for o in &mut objects {
        o.friction = recipe.object_friction;
    }
    let bar = progress_bar(quiet, "recording the stability model's training grasps");
    bar.set_length((objects.len() * recipe.per_object) as u64);
    let done = AtomicUsize::new(0);
    let tick = || bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    let planned = if recipe.pose_error.is_some() {
        bar.suspend(|| planned_grasps(hand, &objects, recipe.planned_grasps, recipe.plan_samples, quiet))?
    } else {
        Vec::new()
    };
    let ds = training::collect(hand, &objects, &planned, recipe, &tick);
    bar.finish_and_clear();
    let (stable, unstable) = ds.label_counts();
    let folds = TrainSettings::default().folds;
    if stable < 2 || unstable < 2 || ds.sequences.len() < folds {
        bail!(
            "the stability model's training grasps gave {stable} stable and {unstable} unstable sequences: too few to train on"
        );
    }
    // The training set stays beside the model: `grasplab stability eval` reads it.
    ds.write(&path.with_extension("data"))?;
    let candidates: &[(&str, bool)] = match classifier {
        Classifier::Best => &[("svm", false), ("extra-trees", true)],
        Classifier::Svm => &[("svm", false)],
        Classifier::ExtraTrees => &[("extra-trees", true)],
    };
    let mut trained = Vec::new();
    for &(name, forest) in candidates {
        let t = train_searched(&ds, &default_train_settings(recipe, forest)).map_err(anyhow::Error::msg)?;
        trained.push((name, t));
    }
    let score = |t: &crate::stability::eval::Trained| t.out_of_fold.confusion.balanced_accuracy();
    let out_of_fold: Vec<(String, f64)> = trained.iter().map(|(n, t)| (n.to_string(), score(t))).collect();
    // The better out of fold; the SVM, the paper's, on a tie.
    let best = (0..trained.len())
        .max_by(|&a, &b| score(&trained[a].1).total_cmp(&score(&trained[b].1)).then(b.cmp(&a)))
        .expect("at least one classifier");
    let (name, chosen) = trained.swap_remove(best);
    let choice = ModelChoice {
        classifier: name.to_string(),
        out_of_fold,
    };
    chosen.model.save(&path)?;
    crate::files::write_file(&choice_path, (serde_json::to_string_pretty(&choice)? + "\n").as_bytes())?;
    if !quiet {
        eprintln!(
            "trained the default stability model on {} grasps ({stable} held, {unstable} not) in {:.0} s: {name}, cached as {}",
            ds.sequences.len(),
            started.elapsed().as_secs_f64(),
            path.display()
        );
    }
    Ok((path, chosen.model, choice))
}

/// The planner's settings for the pose-uncertainty protocol: the database's, with the table in
/// the kinematic world (the database plans on a floating object, as GraspIt does; a grasp to
/// execute on a table must leave the hand above it).
pub fn planning_settings(samples: usize) -> PlanSettings {
    let mut s = PlanSettings {
        samples,
        ..PlanSettings::default()
    };
    s.kinematic.support = true;
    s
}

/// The planning stage of the pose-uncertainty protocol: the best `k` planned grasps with
/// distinct poses on each of `objects` (the experience database's planner at its default
/// settings, seed 1, on each object's exact model on the table), cached by what they hold as the default
/// database is. Says which.
pub fn planned_grasps(
    hand: &HandModel,
    objects: &[ObjectModel],
    k: usize,
    samples: usize,
    quiet: bool,
) -> Result<Vec<PlannedGrasps>> {
    let settings = planning_settings(samples);
    let seed = 1;
    let names: Vec<&str> = objects.iter().map(|o| o.name.as_str()).collect();
    let key = serde_json::json!({
        "recipe": "planned-grasps-v1",
        "hand": hand.name,
        "objects": names,
        "masses": objects.iter().map(|o| o.mass()).collect::<Vec<_>>(),
        "settings": settings,
        "seed": seed,
        "k": k,
    })
    .to_string();
    let path = ensure_cache()?.join(format!("planned-{}-{:016x}.json", hand.name, name_hash(&key)));
    if path.exists() {
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        if let Ok(p) = serde_json::from_str::<Vec<PlannedGrasps>>(&text) {
            if !quiet {
                eprintln!("using the cached planned grasps: {}", path.display());
            }
            return Ok(p);
        }
        eprintln!("{}: not a planned-grasps file; planning again", path.display());
    }
    let started = std::time::Instant::now();
    let layout = SkinLayout::new(hand);
    let khand = KinematicHand::new(hand, &layout);
    let bar = progress_bar(quiet, "planning grasps");
    bar.set_length(objects.len() as u64);
    let mut out = Vec::new();
    for o in objects {
        bar.set_message(o.name.clone());
        out.push(plan_grasps(&khand, o, &settings, seed, k));
        bar.inc(1);
    }
    bar.finish_and_clear();
    for p in out.iter().filter(|p| p.grasps.is_empty()) {
        eprintln!(
            "warning: the planner found no grasp on '{}' in {} poses: it has nothing to execute",
            p.object, p.samples
        );
    }
    crate::files::write_file(&path, (serde_json::to_string(&out)? + "\n").as_bytes())?;
    if !quiet {
        eprintln!(
            "planned {} grasps per object on {} objects ({} poses each) in {:.0} s, cached as {}",
            k,
            objects.len(),
            settings.samples,
            started.elapsed().as_secs_f64(),
            path.display()
        );
    }
    Ok(out)
}
