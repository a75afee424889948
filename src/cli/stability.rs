//! `grasplab stability ...`: collect datasets, train, evaluate beside the paper, predict.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use grasplab::collect::{Collector, PRESETS, preset};
use grasplab::model::scene::Scene;
use grasplab::report::{print_stdout, write_file};
use grasplab::stability::dataset::Dataset;
use grasplab::stability::eval::{
    self, Confusion, SequenceResult, classify_sequences, cross_validated_classes, last_sample_confusion,
};
use grasplab::stability::eval::{EVAL_FOREST, EVAL_JOINT_LAG, EVAL_STRIDE};
use grasplab::stability::forest::ForestParams;
use grasplab::stability::{Estimator, FeatureLayout, FilterSettings, Moments, StabilityModel};

/// Continuous grasp stability (Schill et al.): datasets, an SVM on tactile moments and joints,
/// filters, evaluation beside the paper.
#[derive(Args)]
pub struct StabilityArgs {
    #[command(subcommand)]
    command: StabilityCommand,
}

#[derive(Subcommand)]
enum StabilityCommand {
    /// Record grasp sequences (ARMAR-like hand in a basket of everyday objects) into DIR.
    Collect(CollectArgs),
    /// Train the SVM on the last sample of each sequence (C and gamma by cross-validation).
    Train(TrainArgs),
    /// Evaluate by cross-validation (Tables I-IV), or on another dataset (Table V), beside the paper.
    Eval(EvalArgs),
    /// Run a model over every step of a dataset: one CSV row per step.
    Predict(PredictArgs),
}

#[derive(Args)]
struct CollectArgs {
    /// Scene whose hand, physics, controller and grasp jitter are used (default: built-in, ARMAR hand).
    scene: Option<PathBuf>,
    /// Output folder (meta.json, sequences.csv, features.csv).
    #[arg(long)]
    out: PathBuf,
    /// Dataset recipe: d1 (165 sequences) or d2 (158), as in the paper.
    #[arg(long, default_value = "d1")]
    preset: String,
    /// Number of sequences (default: the preset's).
    #[arg(long)]
    sequences: Option<usize>,
    /// Seed (default: the preset's).
    #[arg(long)]
    seed: Option<u64>,
    /// Hand: a built-in name or a URDF with a profile (default: armar, or the scene's).
    #[arg(long)]
    hand: Option<String>,
    /// Worker threads (default: all cores). The dataset does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args)]
struct TrainArgs {
    /// Dataset folder.
    dir: PathBuf,
    /// Model file to write (JSON).
    #[arg(long)]
    out: PathBuf,
    /// SVM penalty C (default: cross-validated grid search).
    #[arg(long)]
    c: Option<f64>,
    /// Kernel gamma, k(x, y) = exp(-gamma |x - y|^2) on standardised features (default: grid search).
    #[arg(long)]
    gamma: Option<f64>,
    /// Folds of the cross-validation.
    #[arg(long, default_value_t = 10)]
    folds: usize,
    /// Filter stored with the model: exponential, mean or none (its settings by grid search).
    #[arg(long, default_value = "exponential")]
    filter: String,
    /// Seed of the fold assignment.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The paper's estimator exactly: no contact gate (by default a sample with no pressure on
    /// any pad is classed unstable, whatever the SVM says).
    #[arg(long)]
    no_contact_gate: bool,
    /// How the pads' moments enter the SVM: normalised (beyond the paper: log pressure, centroid,
    /// central second moments) or raw (the paper's).
    #[arg(long, value_enum, default_value = "normalised")]
    moments: MomentsArg,
    /// Which samples the SVM learns from: the last of each sequence (the paper's), or every
    /// `--stride`-th sample with pressure on a pad and the last (beyond the paper: earlier
    /// verdicts; C and gamma then from a small grid scored on whole sequences).
    #[arg(long, value_enum, default_value = "last")]
    train_on: TrainOnArg,
    /// Steps between training samples with `--train-on every`.
    #[arg(long, default_value_t = EVAL_STRIDE)]
    stride: usize,
    /// Beyond the paper: append the change of every joint angle over the last LAG samples to
    /// the features (`eval` reports it with LAG = 5, trained along the close).
    #[arg(long, value_name = "LAG")]
    joint_velocity: Option<usize>,
    /// The per-sample classifier: the paper's RBF SVM, or (beyond the paper) extremely
    /// randomised trees on the same standardised inputs (no C or gamma; best with
    /// `--train-on every --joint-velocity 5`, as `eval` reports it).
    #[arg(long, value_enum, default_value = "svm")]
    classifier: ClassifierArg,
    /// Trees of the forest with `--classifier extra-trees`.
    #[arg(long, default_value_t = EVAL_FOREST.trees)]
    trees: usize,
    /// Fewest training samples in a leaf with `--classifier extra-trees`.
    #[arg(long, default_value_t = EVAL_FOREST.min_leaf)]
    min_leaf: usize,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ClassifierArg {
    Svm,
    ExtraTrees,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum TrainOnArg {
    Last,
    Every,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum MomentsArg {
    Raw,
    Normalised,
}

impl From<MomentsArg> for Moments {
    fn from(m: MomentsArg) -> Moments {
        match m {
            MomentsArg::Raw => Moments::Raw,
            MomentsArg::Normalised => Moments::Normalised,
        }
    }
}

#[derive(Args)]
struct EvalArgs {
    /// Dataset folder (training data, cross-validated).
    dir: PathBuf,
    /// A second dataset: train on DIR, test on this one (the paper's Table V).
    #[arg(long)]
    test: Option<PathBuf>,
    /// Folds of the cross-validation.
    #[arg(long, default_value_t = 10)]
    folds: usize,
    /// Seed of the fold assignment.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object with a key per table.
    #[arg(long)]
    json: bool,
    /// Write PNGs of sequences' raw and filtered output with the threshold (the paper's
    /// Figures 1 and 2) into this folder.
    #[arg(long)]
    plots: Option<PathBuf>,
}

#[derive(Args)]
struct PredictArgs {
    /// Model file.
    model: PathBuf,
    /// Dataset folder.
    dir: PathBuf,
    /// CSV to write: sequence, step, decision, class, filtered, stable.
    #[arg(long)]
    out: PathBuf,
}

/// Entry point of `grasplab stability`.
pub fn stability(args: StabilityArgs) -> Result<()> {
    match args.command {
        StabilityCommand::Collect(a) => collect(a),
        StabilityCommand::Train(a) => train(a),
        StabilityCommand::Eval(a) => evaluate(a),
        StabilityCommand::Predict(a) => predict(a),
    }
}

fn collect(args: CollectArgs) -> Result<()> {
    let Some(p) = preset(&args.preset) else {
        let known: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        bail!("unknown preset '{}'; known: {}", args.preset, known.join(", "));
    };
    if args.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let mut scene = match &args.scene {
        Some(f) => Scene::load(f)?,
        None => {
            let mut s = Scene::default();
            s.hand.name = "armar".into();
            s
        }
    };
    if let Some(h) = &args.hand {
        scene.hand.name = h.clone();
    }
    let hand = grasplab::model::builtin::resolve_hand(&scene.hand)?;
    if hand.pads.is_empty() {
        bail!(
            "hand '{}' has no tactile pads: nothing to learn stability from",
            hand.name
        );
    }
    let n = args.sequences.unwrap_or(p.sequences);
    let seed = args.seed.unwrap_or(p.seed);
    let collector = Collector::new(&scene, &hand, p, seed)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("cannot start worker threads")?;
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} grasps {pos} [{bar:30}] {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let ds = pool.install(|| collector.collect(n, &|| bar.inc(1)));
    bar.finish_and_clear();
    ds.write(&args.out)?;
    let (stable, unstable) = ds.label_counts();
    let steps: usize = ds.sequences.iter().map(|s| s.rows.len()).sum();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} sequences ({stable} stable, {unstable} unstable: {:.0}% stable), {steps} samples, {} features, hand {}, preset {} seed {seed}, {:.1} s",
        ds.sequences.len(),
        100.0 * stable as f64 / ds.sequences.len().max(1) as f64,
        ds.features.len(),
        hand.name,
        p.name,
        started.elapsed().as_secs_f64()
    );
    let share = stable as f64 / ds.sequences.len().max(1) as f64;
    if !(0.35..=0.65).contains(&share) {
        let _ = writeln!(out, "warning: the labels are unbalanced (fewer than 35% of one label)");
    }
    let _ = writeln!(out, "written to {}", args.out.display());
    print_stdout(&out);
    Ok(())
}

fn read(dir: &std::path::Path) -> Result<Dataset> {
    let ds = Dataset::read(dir)?;
    let (s, u) = ds.label_counts();
    if s == 0 || u == 0 {
        bail!(
            "{}: the dataset has only {} sequences: an SVM needs both stable and unstable grasps",
            dir.display(),
            if s == 0 { "unstable" } else { "stable" }
        );
    }
    Ok(ds)
}

fn folds_ok(k: usize, ds: &Dataset) -> Result<()> {
    let (s, u) = ds.label_counts();
    if k < 2 || k > s.min(u) {
        bail!("--folds must be between 2 and the smaller label count ({})", s.min(u));
    }
    Ok(())
}

fn train(args: TrainArgs) -> Result<()> {
    let ds = read(&args.dir)?;
    folds_ok(args.folds, &ds)?;
    let started = std::time::Instant::now();
    let moments: Moments = args.moments.into();
    let gate = !args.no_contact_gate;
    if args.stride == 0 {
        bail!("--stride must be at least 1");
    }
    if let Some(lag) = args.joint_velocity
        && !(1..=grasplab::stability::model::MAX_JOINT_LAG).contains(&lag)
    {
        bail!(
            "--joint-velocity {lag}: must look back 1 to {} samples",
            grasplab::stability::model::MAX_JOINT_LAG
        );
    }
    let train_on = match args.train_on {
        TrainOnArg::Last => eval::TrainOn::Last,
        TrainOnArg::Every => eval::TrainOn::Every { stride: args.stride },
    };
    let forest = (args.classifier == ClassifierArg::ExtraTrees).then_some(ForestParams {
        trees: args.trees,
        min_leaf: args.min_leaf,
        ..EVAL_FOREST
    });
    if forest.is_some() && (args.c.is_some() || args.gamma.is_some()) {
        bail!("--c and --gamma set the SVM; --classifier extra-trees has none");
    }
    if forest.is_some() && (args.trees == 0 || args.min_leaf == 0) {
        bail!("--trees and --min-leaf must be at least 1");
    }
    let settings = eval::TrainSettings {
        c: args.c,
        gamma: args.gamma,
        folds: args.folds,
        seed: args.seed,
        filter: args.filter.clone(),
        contact_gate: gate,
        moments,
        train_on,
        joint_velocity: args.joint_velocity,
        forest,
    };
    let trained = eval::train_searched(&ds, &settings).map_err(anyhow::Error::msg)?;
    let (model, c, gamma, cv, best, oof) = (
        trained.model,
        trained.c,
        trained.gamma,
        trained.cv_accuracy,
        trained.sequences,
        trained.out_of_fold,
    );
    model.save(&args.out)?;
    let mut out = String::new();
    let svm_settings = match (c, gamma) {
        (Some(c), Some(gamma)) => format!("C = {c}, gamma = {gamma:.5}, "),
        _ => String::new(),
    };
    let _ = writeln!(
        out,
        "trained on {} sequences ({}): {svm_settings}{}",
        model.trained_on,
        train_on.describe(),
        model.describe_classifier()
    );
    if let Some(acc) = cv {
        let what = match train_on {
            eval::TrainOn::Last => "last-sample",
            eval::TrainOn::Every { .. } => "whole-sequence (best filter)",
        };
        let _ = writeln!(
            out,
            "cross-validated {what} balanced accuracy: {acc:.3} ({} folds)",
            args.folds
        );
    }
    let _ = writeln!(
        out,
        "filter: {}{}, {} moments{} (whole-sequence balanced accuracy {:.3}, stable decided at {:.1}% of the sequence)",
        filter_name(best.filter),
        if gate { ", contact gate" } else { "" },
        if moments == Moments::Raw { "raw" } else { "normalised" },
        args.joint_velocity
            .map_or(String::new(), |lag| format!(", joint changes over {lag} samples")),
        best.confusion.balanced_accuracy(),
        best.decision_fraction * 100.0
    );
    let _ = writeln!(
        out,
        "scored out of fold (each fold classified with the {} that score best on the other folds): {}",
        if forest.is_none()
            && matches!(train_on, eval::TrainOn::Every { .. })
            && (args.c.is_none() || args.gamma.is_none())
        {
            "C, gamma and filter settings"
        } else {
            "filter settings"
        },
        rates_text(&oof.confusion, oof.decision_fraction)
    );
    let _ = writeln!(
        out,
        "model written to {} ({:.1} s in all)",
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    print_stdout(&out);
    Ok(())
}

fn filter_name(f: FilterSettings) -> String {
    use grasplab::stability::Filter;
    match f.filter {
        Filter::None => "none".into(),
        Filter::Mean { window } => format!("mean, w = {window}, thr = {:.2}", f.threshold),
        Filter::Exponential { alpha } => format!("exponential, alpha = {alpha}, thr = {:.2}", f.threshold),
    }
}

/// The paper's confusion rates: Tables I-IV for D1 and D2, Table V (mean, exponential, none).
fn paper(table: &str, dataset: &str) -> [[f64; 2]; 2] {
    match (table, dataset) {
        ("I", "d2") => [[0.72, 0.28], [0.26, 0.74]],
        ("I", _) => [[0.79, 0.21], [0.28, 0.72]],
        ("II", "d2") => [[0.74, 0.26], [0.16, 0.84]],
        ("II", _) => [[0.77, 0.23], [0.24, 0.76]],
        ("III", "d2") => [[0.73, 0.27], [0.16, 0.84]],
        ("III", _) => [[0.79, 0.21], [0.23, 0.77]],
        ("IV", "d2") => [[0.87, 0.13], [0.21, 0.79]],
        ("IV", _) => [[0.90, 0.10], [0.46, 0.54]],
        ("V-mean", _) => [[0.77, 0.23], [0.39, 0.61]],
        ("V-exponential", _) => [[0.76, 0.24], [0.38, 0.62]],
        _ => [[0.90, 0.10], [0.46, 0.54]],
    }
}

/// One confusion table beside the paper's.
fn table(out: &mut String, title: &str, ours: &Confusion, theirs: [[f64; 2]; 2], extra: &str) {
    let r = ours.rates();
    let _ = writeln!(out, "{title}");
    let _ = writeln!(
        out,
        "             ours: P. stab. P. unstab.   paper: P. stab. P. unstab."
    );
    for (i, name) in ["stable", "unstable"].iter().enumerate() {
        let _ = writeln!(
            out,
            "  {name:<10}       {:>6.2}     {:>6.2}           {:>6.2}     {:>6.2}",
            r[i][0], r[i][1], theirs[i][0], theirs[i][1]
        );
    }
    let _ = writeln!(
        out,
        "  balanced accuracy {:.3} (paper {:.3}); counts {:?}{extra}",
        ours.balanced_accuracy(),
        (theirs[0][0] + theirs[1][1]) / 2.0,
        [
            [ours.stable_stable, ours.stable_unstable],
            [ours.unstable_stable, ours.unstable_unstable]
        ]
    );
}

/// Rates, balanced accuracy and decision time, as `eval`'s one-line results print them.
fn rates_text(c: &Confusion, decision_fraction: f64) -> String {
    let rates = c.rates();
    format!(
        "stable {:.2}, unstable {:.2}, balanced {:.3}, decided at {:.1}%",
        rates[0][0],
        rates[1][1],
        c.balanced_accuracy(),
        decision_fraction * 100.0
    )
}

fn line(out: &mut String, what: &str, r: &SequenceResult) {
    let _ = writeln!(out, "  {what:<62} {}", rates_text(&r.confusion, r.decision_fraction));
}

fn out_of_fold_line(out: &mut String, what: &str, r: &eval::OutOfFold) {
    let mut kinds: Vec<&str> = r
        .choices
        .iter()
        .map(|c| match c.filter.filter {
            grasplab::stability::Filter::Mean { .. } => "mean",
            grasplab::stability::Filter::Exponential { .. } => "exponential",
            grasplab::stability::Filter::None => "none",
        })
        .collect();
    kinds.sort();
    kinds.dedup();
    let _ = writeln!(
        out,
        "  {what:<62} {} ({} folds; filters: {})",
        rates_text(&r.confusion, r.decision_fraction),
        r.choices.len(),
        kinds.join(", ")
    );
}

fn out_of_fold_json(r: &eval::OutOfFold) -> serde_json::Value {
    serde_json::json!({"confusion": r.confusion, "rates": r.confusion.rates(), "balanced_accuracy": r.confusion.balanced_accuracy(), "decision_fraction": r.decision_fraction, "choices": r.choices})
}

fn summary_json(r: &SequenceResult) -> serde_json::Value {
    serde_json::json!({"filter": r.filter, "rates": r.confusion.rates(), "balanced_accuracy": r.confusion.balanced_accuracy(), "decision_fraction": r.decision_fraction})
}

fn json_table(ours: &Confusion, theirs: [[f64; 2]; 2]) -> serde_json::Value {
    serde_json::json!({"confusion": ours, "rates": ours.rates(), "balanced_accuracy": ours.balanced_accuracy(), "paper_rates": theirs})
}

/// One beyond-the-paper section of `eval`: the last-sample rates and the best mean and
/// exponential filters of the cross-validated `classes`, printed under `title`.
fn beyond_section(
    out: &mut String,
    title: &str,
    ds: &Dataset,
    classes: &[Vec<bool>],
) -> (Confusion, [SequenceResult; 2]) {
    let last = last_sample_confusion(ds, classes);
    let searched = [
        eval::search_filter(ds, classes, "mean"),
        eval::search_filter(ds, classes, "exponential"),
    ];
    let _ = writeln!(out);
    let _ = writeln!(out, "{title}");
    let r = last.rates();
    let _ = writeln!(
        out,
        "  {:<62} stable {:.2}, unstable {:.2}, balanced {:.3}",
        "Table I (last sample)",
        r[0][0],
        r[1][1],
        last.balanced_accuracy()
    );
    for r in &searched {
        line(out, &format!("searched: {}", filter_name(r.filter)), r);
    }
    (last, searched)
}

/// One trained-along-the-close section of `eval` (`eval`'s stride, the contact gate): C and
/// gamma searched on whole sequences of `ds`, then what [`beyond_section`] prints under
/// `title(C, gamma)`.
fn along_section(
    out: &mut String,
    ds: &Dataset,
    folds: usize,
    seed: u64,
    title: impl Fn(f64, f64) -> String,
) -> Result<(eval::SequenceSearch, Confusion, [SequenceResult; 2])> {
    let every = eval::TrainOn::Every { stride: EVAL_STRIDE };
    let search = eval::search_svm_sequences(ds, true, folds, seed, every, (None, None)).map_err(anyhow::Error::msg)?;
    let (last, searched) = beyond_section(out, &title(search.c, search.gamma), ds, search.classes());
    Ok((search, last, searched))
}

fn evaluate(args: EvalArgs) -> Result<()> {
    let ds = read(&args.dir)?;
    folds_ok(args.folds, &ds)?;
    let started = std::time::Instant::now();
    let name = ds.meta["preset"].as_str().unwrap_or("d1").to_string();
    let (c, gamma, _) = eval::search_svm(&ds, args.folds, args.seed).map_err(anyhow::Error::msg)?;
    let classes = cross_validated_classes(&ds, args.folds, c, gamma, args.seed, true).map_err(anyhow::Error::msg)?;
    let last = last_sample_confusion(&ds, &classes);
    let fixed: [(&str, &str, FilterSettings); 3] = [
        (
            "II",
            "mean filter, paper's w = 25, thr = 0.61",
            FilterSettings::PAPER_MEAN,
        ),
        (
            "III",
            "exponential filter, paper's alpha = 0.056, thr = 0.61",
            FilterSettings::PAPER_EXPONENTIAL,
        ),
        ("IV", "no filter", FilterSettings::NONE),
    ];
    let seq: Vec<SequenceResult> = fixed.iter().map(|f| classify_sequences(&ds, &classes, f.2)).collect();
    let searched = [
        eval::search_filter(&ds, &classes, "mean"),
        eval::search_filter(&ds, &classes, "exponential"),
    ];
    let mut out = String::new();
    let (s, u) = ds.label_counts();
    let _ = writeln!(
        out,
        "dataset {} ({name}): {} sequences, {s} stable, {u} unstable; SVM C = {c}, gamma = {gamma:.5} (grid search, {}-fold)",
        args.dir.display(),
        ds.sequences.len(),
        args.folds
    );
    let _ = writeln!(out);
    table(
        &mut out,
        &format!("Table I: last sample, {}-fold cross-validation", args.folds),
        &last,
        paper("I", &name),
        "",
    );
    let paper_time = [68.6, 66.9, 59.6];
    for (k, ((t, title, _), r)) in fixed.iter().zip(&seq).enumerate() {
        let extra = format!(
            "\n  stable grasps decided at {:.1}% of the sequence (paper {:.1}%)",
            r.decision_fraction * 100.0,
            paper_time[k]
        );
        let _ = writeln!(out);
        table(
            &mut out,
            &format!("Table {t}: whole sequences, {title}"),
            &r.confusion,
            paper(t, &name),
            &extra,
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "Filters by grid search on the same folds (optimistic: chosen on the data they are scored on):"
    );
    for r in &searched {
        line(&mut out, &filter_name(r.filter), r);
    }
    // Beyond the paper: no stable verdict without pressure on some pad.
    let gated = eval::gated(&ds, &classes);
    let gated_fixed: Vec<SequenceResult> = fixed.iter().map(|f| classify_sequences(&ds, &gated, f.2)).collect();
    let gated_searched = [
        eval::search_filter(&ds, &gated, "mean"),
        eval::search_filter(&ds, &gated, "exponential"),
    ];
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "Beyond the paper: the contact gate (a sample without pressure on any pad is unstable):"
    );
    for ((t, title, _), r) in fixed.iter().zip(&gated_fixed) {
        line(&mut out, &format!("Table {t} settings ({title})"), r);
    }
    for r in &gated_searched {
        line(&mut out, &format!("searched: {}", filter_name(r.filter)), r);
    }
    // Beyond the paper, second step: normalised moments (with the gate).
    let norm = eval::with_moments(&ds, Moments::Normalised);
    let (nc, ngamma, _) = eval::search_svm(&norm, args.folds, args.seed).map_err(anyhow::Error::msg)?;
    let nclasses = eval::gated(
        &norm,
        &cross_validated_classes(&norm, args.folds, nc, ngamma, args.seed, true).map_err(anyhow::Error::msg)?,
    );
    let (nlast, norm_searched) = beyond_section(
        &mut out,
        &format!(
            "Beyond the paper: normalised moments (log pressure, centroid, central second moments) and the gate; SVM C = {nc}, gamma = {ngamma:.5}:"
        ),
        &norm,
        &nclasses,
    );
    // Beyond the paper, third step: the SVM learns from samples all along the close.
    let every = eval::TrainOn::Every { stride: EVAL_STRIDE };
    let (esearch, elast, every_searched) = along_section(&mut out, &norm, args.folds, args.seed, |c, g| {
        format!(
            "Beyond the paper: trained on {} (not the last alone), normalised moments and the gate; SVM C = {c}, gamma = {g:.5} (grid scored on whole sequences):",
            every.describe()
        )
    })?;
    let (ec, egamma) = (esearch.c, esearch.gamma);
    // Beyond the paper, fourth step: how the joints moved over the last samples as well.
    let velocity = eval::Inputs {
        moments: Moments::Normalised,
        joint_velocity: Some(EVAL_JOINT_LAG),
    };
    let moving = velocity.apply(&ds);
    let (vsearch, vlast, velocity_searched) = along_section(&mut out, &moving, args.folds, args.seed, |c, g| {
        format!(
            "Beyond the paper: joint changes over the last {EVAL_JOINT_LAG} samples added, trained along the close, normalised moments and the gate; SVM C = {c}, gamma = {g:.5}:"
        )
    })?;
    let (vc, vgamma) = (vsearch.c, vsearch.gamma);
    // Beyond the paper, fifth step: the same inputs to extremely randomised trees instead of the
    // SVM.
    let fclasses = eval::gated(
        &moving,
        &eval::cross_validated_forest_classes(&moving, args.folds, args.seed, EVAL_FOREST, every)
            .map_err(anyhow::Error::msg)?,
    );
    let (flast, forest_searched) = beyond_section(
        &mut out,
        &format!(
            "Beyond the paper: extra trees ({} trees, at least {} rows a leaf) in place of the SVM, on the same inputs (joint changes, normalised moments, the gate), trained along the close:",
            EVAL_FOREST.trees, EVAL_FOREST.min_leaf
        ),
        &moving,
        &fclasses,
    );
    // The searches above choose among thousands of settings on the sequences they score: score
    // the same choices made out of fold.
    let labels: Vec<bool> = ds.sequences.iter().map(|s| s.label).collect();
    let fold = eval::folds(&labels, args.folds, args.seed);
    let kinds = ["mean", "exponential"];
    let norm_oof = eval::select_out_of_fold(
        &norm,
        &[eval::Candidate {
            c: Some(nc),
            gamma: Some(ngamma),
            classes: nclasses,
        }],
        &fold,
        &kinds,
    );
    let every_oof = eval::select_out_of_fold(&norm, &esearch.grid, &fold, &kinds);
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "Beyond the paper, scored out of fold (each fold classified with the settings that score best on the other folds):"
    );
    out_of_fold_line(&mut out, "normalised moments and the gate, filter chosen", &norm_oof);
    out_of_fold_line(
        &mut out,
        "trained along the close, C, gamma and filter chosen",
        &every_oof,
    );
    let velocity_oof = eval::select_out_of_fold(&moving, &vsearch.grid, &fold, &kinds);
    out_of_fold_line(
        &mut out,
        "the same with joint changes, C, gamma and filter chosen",
        &velocity_oof,
    );
    let forest_oof = eval::select_out_of_fold(
        &moving,
        &[eval::Candidate {
            c: None,
            gamma: None,
            classes: fclasses,
        }],
        &fold,
        &kinds,
    );
    out_of_fold_line(&mut out, "extra trees on the same inputs, filter chosen", &forest_oof);
    let mut doc = serde_json::json!({
        "dataset": args.dir.display().to_string(),
        "preset": name,
        "svm": {"c": c, "gamma": gamma, "folds": args.folds},
        "table_i": json_table(&last, paper("I", &name)),
        "table_ii": {"decision_fraction": seq[0].decision_fraction, "filter": seq[0].filter, "result": json_table(&seq[0].confusion, paper("II", &name))},
        "table_iii": {"decision_fraction": seq[1].decision_fraction, "filter": seq[1].filter, "result": json_table(&seq[1].confusion, paper("III", &name))},
        "table_iv": {"decision_fraction": seq[2].decision_fraction, "result": json_table(&seq[2].confusion, paper("IV", &name))},
        "searched_filters": searched.iter().map(summary_json).collect::<Vec<_>>(),
        "contact_gate": {
            "paper_filters": gated_fixed.iter().map(summary_json).collect::<Vec<_>>(),
            "searched_filters": gated_searched.iter().map(summary_json).collect::<Vec<_>>(),
        },
        "normalised_moments": {
            "svm": {"c": nc, "gamma": ngamma},
            "table_i": json_table(&nlast, paper("I", &name)),
            "searched_filters": norm_searched.iter().map(summary_json).collect::<Vec<_>>(),
            "out_of_fold": out_of_fold_json(&norm_oof),
        },
        "trained_along_the_close": {
            "train_on": every,
            "svm": {"c": ec, "gamma": egamma},
            "table_i": json_table(&elast, paper("I", &name)),
            "searched_filters": every_searched.iter().map(summary_json).collect::<Vec<_>>(),
            "out_of_fold": out_of_fold_json(&every_oof),
        },
        "joint_velocity": {
            "lag": EVAL_JOINT_LAG,
            "train_on": every,
            "svm": {"c": vc, "gamma": vgamma},
            "table_i": json_table(&vlast, paper("I", &name)),
            "searched_filters": velocity_searched.iter().map(summary_json).collect::<Vec<_>>(),
            "out_of_fold": out_of_fold_json(&velocity_oof),
        },
        "extra_trees": {
            "forest": EVAL_FOREST,
            "lag": EVAL_JOINT_LAG,
            "train_on": every,
            "table_i": json_table(&flast, paper("I", &name)),
            "searched_filters": forest_searched.iter().map(summary_json).collect::<Vec<_>>(),
            "out_of_fold": out_of_fold_json(&forest_oof),
        },
    });
    if let Some(test_dir) = &args.test {
        let test = read(test_dir)?;
        if test.features != ds.features {
            bail!(
                "{}: its features differ from {}'s",
                test_dir.display(),
                args.dir.display()
            );
        }
        let mut v = serde_json::Map::new();
        for gate in [false, true] {
            let model = eval::train_model(&ds, c, gamma, FilterSettings::PAPER_MEAN, gate, Moments::Raw)
                .map_err(anyhow::Error::msg)?;
            let tc = eval::model_classes(&model, &test);
            let _ = writeln!(out);
            let _ = writeln!(
                out,
                "Table V{}: trained on {}, tested on {} ({} sequences)",
                if gate {
                    ", with the contact gate (beyond the paper)"
                } else {
                    ""
                },
                args.dir.display(),
                test_dir.display(),
                test.sequences.len()
            );
            for (key, label, f) in [
                ("mean", "mean filter (paper's settings)", FilterSettings::PAPER_MEAN),
                (
                    "exponential",
                    "exponential filter (paper's settings)",
                    FilterSettings::PAPER_EXPONENTIAL,
                ),
                ("none", "no filter", FilterSettings::NONE),
            ] {
                let r = classify_sequences(&test, &tc, f);
                let p = paper(&format!("V-{key}"), "");
                let extra = format!(
                    "\n  stable grasps decided at {:.1}% of the sequence",
                    r.decision_fraction * 100.0
                );
                table(&mut out, &format!("  {label}"), &r.confusion, p, &extra);
                let key = if gate {
                    format!("{key}_contact_gate")
                } else {
                    key.to_string()
                };
                v.insert(key, json_table(&r.confusion, p));
            }
        }
        // Beyond the paper, honestly scored: the gate (and normalised moments), the filter chosen
        // on DIR's folds only.
        let best = |r: &[SequenceResult; 2]| {
            if r[0].confusion.balanced_accuracy() >= r[1].confusion.balanced_accuracy() {
                r[0]
            } else {
                r[1]
            }
        };
        // What each row grows on DIR: an SVM at its (C, gamma), or the forest.
        enum Fit {
            Svm(f64, f64),
            Forest(ForestParams),
        }
        for (key, what, inputs, fit, chosen, on) in [
            (
                "searched_contact_gate",
                "contact gate".to_string(),
                Moments::Raw.into(),
                Fit::Svm(c, gamma),
                best(&gated_searched),
                eval::TrainOn::Last,
            ),
            (
                "searched_contact_gate_normalised",
                "contact gate and normalised moments".to_string(),
                Moments::Normalised.into(),
                Fit::Svm(nc, ngamma),
                best(&norm_searched),
                eval::TrainOn::Last,
            ),
            (
                "searched_trained_along_the_close",
                format!("contact gate, normalised moments, trained on every {EVAL_STRIDE}th sample"),
                Moments::Normalised.into(),
                Fit::Svm(ec, egamma),
                best(&every_searched),
                every,
            ),
            (
                "searched_joint_velocity",
                format!(
                    "contact gate, normalised moments, joint changes over {EVAL_JOINT_LAG} samples, trained on every {EVAL_STRIDE}th sample"
                ),
                velocity,
                Fit::Svm(vc, vgamma),
                best(&velocity_searched),
                every,
            ),
            (
                "searched_extra_trees",
                format!(
                    "extra trees, contact gate, normalised moments, joint changes over {EVAL_JOINT_LAG} samples, trained on every {EVAL_STRIDE}th sample"
                ),
                velocity,
                Fit::Forest(EVAL_FOREST),
                best(&forest_searched),
                every,
            ),
        ] {
            let model = match fit {
                Fit::Svm(c, gamma) => eval::train_model_on(&ds, c, gamma, chosen.filter, true, inputs, on),
                Fit::Forest(params) => eval::train_forest_model(&ds, params, chosen.filter, true, inputs, on),
            }
            .map_err(anyhow::Error::msg)?;
            let r = classify_sequences(&test, &eval::model_classes(&model, &test), chosen.filter);
            let _ = writeln!(out);
            let _ = writeln!(
                out,
                "Table V, beyond the paper: {what}, the filter chosen on {}'s folds ({}), scored on {}:",
                args.dir.display(),
                filter_name(chosen.filter),
                test_dir.display()
            );
            line(&mut out, "", &r);
            v.insert(key.into(), summary_json(&r));
        }
        doc["table_v"] = serde_json::Value::Object(v);
    }
    if let Some(dir) = &args.plots {
        let written = plots(dir, &ds, &classes)?;
        let _ = writeln!(out);
        let _ = writeln!(out, "plots: {} written to {}", written.join(", "), dir.display());
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "{:.1} s", started.elapsed().as_secs_f64());
    if args.json {
        print_stdout(&format!("{}\n", serde_json::to_string_pretty(&doc)?));
    } else {
        print_stdout(&out);
    }
    Ok(())
}

/// The paper's Figures 1 and 2 for the stable and the unstable sequence whose raw
/// (cross-validated) classes change most often: raw output, mean and exponential filter outputs
/// with the paper's thresholds and decisions.
fn plots(dir: &std::path::Path, ds: &Dataset, classes: &[Vec<bool>]) -> Result<Vec<String>> {
    use grasplab::plot::{Panel, time_panels};
    use grasplab::stability::filter::FilterState;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let flips = |c: &Vec<bool>| c.windows(2).filter(|w| w[0] != w[1]).count();
    let mut written = Vec::new();
    for label in [true, false] {
        let Some(i) = (0..ds.sequences.len())
            .filter(|&i| ds.sequences[i].label == label)
            .max_by_key(|&i| (flips(&classes[i]), std::cmp::Reverse(i)))
        else {
            continue;
        };
        let s = &ds.sequences[i];
        let raw: Vec<f64> = classes[i].iter().map(|&c| f64::from(u8::from(c))).collect();
        let run = |f: FilterSettings| {
            let mut st = FilterState::new(f);
            let v: Vec<f64> = classes[i].iter().map(|&c| st.update(c).0).collect();
            (v, st.decided_at())
        };
        let (mean, mean_at) = run(FilterSettings::PAPER_MEAN);
        let (exp, exp_at) = run(FilterSettings::PAPER_EXPONENTIAL);
        let name = format!("sequence_{:04}_{}.png", s.id, if label { "stable" } else { "unstable" });
        let title = format!(
            "sequence {} ({}, {}, {}): SVM output and filters",
            s.id,
            s.object,
            s.family,
            if label { "stable" } else { "unstable" }
        );
        time_panels(
            &dir.join(&name),
            &title,
            &s.times,
            &[
                Panel {
                    title: "SVM class (1: stable)",
                    values: &raw,
                    threshold: None,
                    decision: None,
                },
                Panel {
                    title: "mean filter, w = 25, thr = 0.61",
                    values: &mean,
                    threshold: Some(0.61),
                    decision: mean_at,
                },
                Panel {
                    title: "exponential filter, alpha = 0.056, thr = 0.61",
                    values: &exp,
                    threshold: Some(0.61),
                    decision: exp_at,
                },
            ],
        )?;
        written.push(name);
    }
    Ok(written)
}

fn predict(args: PredictArgs) -> Result<()> {
    let model = StabilityModel::load(&args.model)?;
    let ds = Dataset::read(&args.dir)?;
    if ds.features != model.features {
        let layout = FeatureLayout {
            names: ds.features.clone(),
            pads: 0,
            joints: Vec::new(),
        };
        model.check_layout(&layout, &args.model)?;
    }
    let mut csv = String::from("sequence,step,decision,class,filtered,stable\n");
    for s in &ds.sequences {
        let mut est = Estimator::new(&model);
        for (k, row) in s.rows.iter().enumerate() {
            let e = est.update(row);
            let _ = writeln!(
                csv,
                "{},{k},{},{},{},{}",
                s.id,
                e.decision,
                u8::from(e.class),
                e.filtered,
                u8::from(e.stable)
            );
        }
    }
    write_file(&args.out, csv.as_bytes())?;
    print_stdout(&format!(
        "{} sequences predicted, written to {}\n",
        ds.sequences.len(),
        args.out.display()
    ));
    Ok(())
}
