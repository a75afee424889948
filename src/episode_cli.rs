//! `grasplab bench` (the main job): blind-grasping episodes on the benchmark objects, four
//! methods side by side, as tables, JSON, CSV and plots; sharding and merging; and
//! `grasplab run --episode`, episodes on any scene.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::defaults_cli::{default_database, default_model, progress_bar};
use grasplab::episode::bench::{
    Bench, BenchSettings, MethodSummary, Summary, Targets, shard_units, summarise, targets, units,
};
use grasplab::episode::training::TrainingSettings;
use grasplab::episode::{EpisodeResult, Method, TimeSplit};
use grasplab::experience::adjust::{Adjuster, Experience};
use grasplab::experience::build::Shard;
use grasplab::experience::kinematic::KinematicHand;
use grasplab::experience::planner::name_hash;
use grasplab::experience::store::Store;
use grasplab::model::HandModel;
use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::ObjectSpec;
use grasplab::report::{csv_record, print_stdout, write_file};
use grasplab::stability::{FeatureLayout, StabilityModel};
use grasplab::tactile::SkinLayout;

/// How big a benchmark run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Minutes on a laptop: the default database (4,000 hand poses per object), 540 training
    /// grasps for the classifier, 60 episodes per object and method.
    Quick,
    /// The papers' sizes: a 19,800-grasp database (67,000 poses per object), 1,080 training
    /// grasps, 100 episodes per object and method.
    Paper,
}

impl Scale {
    fn database_samples(self) -> usize {
        match self {
            Scale::Quick => grasplab::experience::planner::PlanSettings::default().samples,
            Scale::Paper => 67_000,
        }
    }

    fn training(self) -> TrainingSettings {
        let base = TrainingSettings::default();
        match self {
            Scale::Quick => base,
            Scale::Paper => TrainingSettings {
                per_object: 120,
                ..base
            },
        }
    }

    fn episodes(self) -> usize {
        match self {
            Scale::Quick => 60,
            Scale::Paper => 100,
        }
    }
}

/// What the main job takes from the command line.
pub struct EpisodesArgs {
    /// The experience database; `None`: the cached default of the scale.
    pub db: Option<PathBuf>,
    /// The stability model; `None`: the cached default of the scale.
    pub stability: Option<PathBuf>,
    /// Objects (default: the seven benchmark objects).
    pub objects: Vec<String>,
    /// Methods (default: all four).
    pub methods: Vec<String>,
    /// Episodes per object and method (default: the scale's).
    pub episodes: Option<usize>,
    /// Adjustments after the initial grasp, at most.
    pub adjustments: usize,
    /// Seed.
    pub seed: u64,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Print JSON instead of the tables.
    pub json: bool,
    /// Folder for CSV, JSON and PNG files.
    pub out: Option<PathBuf>,
    /// No progress bars or cache lines.
    pub quiet: bool,
    /// Defaults' sizes.
    pub scale: Scale,
    /// Run only this shard (`I/N`).
    pub shard: Option<String>,
    /// Merge these shards' folders instead of running.
    pub merge: Vec<PathBuf>,
    /// Friction coefficient of the hand's surfaces.
    pub hand_friction: Option<f32>,
    /// How far the opened hand backs off and re-poses behind the goal, m (Algorithm 1's reach).
    pub back_off: f32,
    /// Adjust grasps whose pads feel nothing instead of lifting them.
    pub adjust_unfelt: bool,
    /// Algorithm 1 asked with taxels and touching links ([`grasplab::experience::adjust::AdjustSettings::link_contacts`]).
    pub link_contacts: bool,
}

/// Where a database or model came from, to check that shards used the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Source {
    file: String,
    /// A hash of what it holds (the database's build settings and size; the model's JSON).
    fingerprint: String,
    /// Grasps (database) or training sequences (model).
    size: usize,
}

/// Where the time went, seconds.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct TimeReport {
    /// Thread-seconds per part, over every episode.
    #[serde(flatten)]
    parts: TimeSplit,
    /// Thread-seconds of the episodes in all.
    episodes_thread_seconds: f64,
    /// Wall time building or opening the database.
    database: f64,
    /// Wall time training or loading the model.
    model: f64,
    /// Wall time of the episodes.
    episodes: f64,
    /// Wall time of the whole run.
    elapsed: f64,
    /// Worker threads.
    threads: usize,
}

/// The main job's report: `methods`, `time_split`, per object, the targets.
#[derive(Serialize)]
struct Report<'a> {
    methods: &'a [MethodSummary],
    time_split: TimeReport,
    objects: &'a [grasplab::episode::bench::ObjectSummary],
    targets: Option<Targets>,
    settings: &'a BenchSettings,
    database: &'a Source,
    model: &'a Source,
    /// Set when the report covers one shard only.
    shard: Option<Shard>,
    episodes: usize,
}

/// What a shard writes and a merge reads: `episodes.json`.
#[derive(Serialize, Deserialize)]
struct EpisodesFile {
    format: String,
    version: u32,
    settings: BenchSettings,
    database: Source,
    model: Source,
    shard: Shard,
    /// Wall time of this shard's set-up, s: database and model.
    setup: [f64; 2],
    episodes: Vec<EpisodeResult>,
}

const EPISODES_FORMAT: &str = "grasplab-episodes";

/// Methods by name (`-` or `_`), each once, in the order given; all of them for none; an unknown
/// name is an error listing the known ones.
pub(crate) fn resolve_methods(names: &[String]) -> Result<Vec<Method>> {
    if names.is_empty() {
        return Ok(Method::ALL.to_vec());
    }
    let mut out = Vec::new();
    for n in names {
        let m = Method::from_name(&n.replace('-', "_")).with_context(|| {
            format!(
                "unknown method '{n}'; known: {}",
                Method::ALL.map(|m| m.name()).join(", ")
            )
        })?;
        if !out.contains(&m) {
            out.push(m);
        }
    }
    Ok(out)
}

/// Open a database for `hand`: a clear error for a missing file, an empty one or another hand.
pub(crate) fn open_experience(path: &Path, hand: &HandModel) -> Result<(Experience, Source)> {
    let store = Store::open(path)?;
    let experience = Experience::load(&store)?;
    if experience.is_empty() {
        bail!("{}: the experience database holds no grasps", path.display());
    }
    if experience.hand != hand.name {
        bail!(
            "{}: the experience database was built for hand '{}', but the episodes use '{}'",
            path.display(),
            experience.hand,
            hand.name
        );
    }
    let key = serde_json::to_string(store.meta())? + &experience.len().to_string();
    let source = Source {
        file: path.display().to_string(),
        fingerprint: format!("{:016x}", name_hash(&key)),
        size: experience.len(),
    };
    Ok((experience, source))
}

/// Check a model against a hand: a clear error for another hand or feature layout.
pub(crate) fn check_model(model: &StabilityModel, path: &Path, hand: &HandModel) -> Result<Source> {
    if model.hand != hand.name {
        bail!(
            "{}: the stability model was trained for hand '{}', but the episodes use '{}'",
            path.display(),
            model.hand,
            hand.name
        );
    }
    model.check_layout(&FeatureLayout::for_hand(hand), path)?;
    Ok(Source {
        file: path.display().to_string(),
        fingerprint: format!("{:016x}", name_hash(&serde_json::to_string(model)?)),
        size: model.trained_on,
    })
}

/// `grasplab bench`: the main job.
pub fn bench_episodes(a: EpisodesArgs) -> Result<()> {
    if !a.merge.is_empty() {
        return merge(&a);
    }
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start worker threads")?;
    let threads = pool.current_num_threads();
    let shard = match &a.shard {
        Some(s) => {
            if a.out.is_none() {
                bail!("--shard needs --out DIR: the shard's episodes are written there for `bench --merge`");
            }
            Shard::parse(s).map_err(anyhow::Error::msg)?
        }
        None => Shard::ALL,
    };
    let mut settings = BenchSettings {
        episodes_per_object: a.episodes.unwrap_or(a.scale.episodes()),
        methods: resolve_methods(&a.methods)?,
        seed: a.seed,
        ..BenchSettings::default()
    };
    settings.episode.attempts = a.adjustments;
    crate::adjust_cli::check_back_off(a.back_off)?;
    settings.episode.apply = settings.episode.apply.with_back_off(a.back_off);
    settings.episode.random.reach = a.back_off;
    settings.episode.lift_unfelt = !a.adjust_unfelt;
    settings.episode.random.link_contacts = a.link_contacts;
    if let Some(mu) = a.hand_friction {
        if !(mu.is_finite() && mu > 0.0) {
            bail!("--hand-friction must be a positive number, not {mu}");
        }
        settings.hand_friction = mu;
    }
    if !a.objects.is_empty() {
        settings.objects = a.objects.clone();
    }
    if settings.episodes_per_object == 0 {
        bail!("--episodes must be at least 1");
    }
    let objects = settings
        .objects
        .iter()
        .map(|name| {
            resolve_object(&ObjectSpec {
                name: name.clone(),
                ..ObjectSpec::default()
            })
        })
        .collect::<grasplab::Result<Vec<_>>>()?;
    let hand = builtin_hand("barrett")?;
    let needs_model = settings.methods.iter().any(|m| m.uses_estimator());
    let needs_db = settings.methods.iter().any(|m| m.uses_experience());
    if !a.quiet {
        eprintln!(
            "blind-grasping episodes: {} on {} objects, {} episodes per object and method, up to {} adjustments, {} methods, {threads} threads",
            hand.name,
            objects.len(),
            settings.episodes_per_object,
            settings.episode.attempts,
            settings.methods.len()
        );
    }

    let t = Instant::now();
    let db_path = match &a.db {
        Some(p) => p.clone(),
        None if needs_db => pool.install(|| default_database(a.quiet, a.scale.database_samples()))?,
        None => PathBuf::new(),
    };
    let (experience, db_source) = if needs_db || a.db.is_some() {
        let (e, s) = open_experience(&db_path, &hand)?;
        (Some(e), s)
    } else {
        (
            None,
            Source {
                file: String::new(),
                fingerprint: String::new(),
                size: 0,
            },
        )
    };
    let database_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let (model, model_source) = match &a.stability {
        Some(p) => {
            let m = StabilityModel::load(p)?;
            let s = check_model(&m, p, &hand)?;
            (Some(m), s)
        }
        None if needs_model => {
            let recipe = TrainingSettings {
                hand_friction: settings.hand_friction,
                shake: settings.episode.shake,
                ..a.scale.training()
            };
            let (p, m) = pool.install(|| default_model(&hand, &recipe, a.quiet))?;
            let s = check_model(&m, &p, &hand)?;
            (Some(m), s)
        }
        None => (
            None,
            Source {
                file: String::new(),
                fingerprint: String::new(),
                size: 0,
            },
        ),
    };
    let model_s = t.elapsed().as_secs_f64();

    let layout = SkinLayout::new(&hand);
    let khand = KinematicHand::new(&hand, &layout);
    let adjuster = match &experience {
        Some(e) => Some(Adjuster::new(e, &khand, settings.episode.random.clone()).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let bench = Bench {
        hand: &hand,
        skin: layout.clone(),
        objects,
        model: model.as_ref(),
        adjuster: adjuster.as_ref(),
        settings: settings.clone(),
    };
    let todo = shard_units(&settings, shard);
    let bar = progress_bar(a.quiet, "episodes");
    bar.set_length(todo.len() as u64);
    let done = AtomicUsize::new(0);
    let tick = || bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    let t = Instant::now();
    let episodes = pool.install(|| bench.run_all(&todo, &tick));
    let episodes_s = t.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let file = EpisodesFile {
        format: EPISODES_FORMAT.into(),
        version: 1,
        settings: settings.clone(),
        database: db_source,
        model: model_source,
        shard,
        setup: [database_s, model_s],
        episodes,
    };
    let time = |summary: &Summary| TimeReport {
        parts: summary.time_split,
        episodes_thread_seconds: summary.time_split.total(),
        database: database_s,
        model: model_s,
        episodes: episodes_s,
        elapsed: started.elapsed().as_secs_f64(),
        threads,
    };
    let summary = summarise(&settings, &file.episodes);
    let report = Report {
        methods: &summary.methods,
        time_split: time(&summary),
        objects: &summary.objects,
        targets: if shard == Shard::ALL { targets(&summary) } else { None },
        settings: &settings,
        database: &file.database,
        model: &file.model,
        shard: (shard != Shard::ALL).then_some(shard),
        episodes: file.episodes.len(),
    };
    if let Some(dir) = &a.out {
        write_outputs(dir, &report, &file)?;
    }
    emit(&a, &report)
}

fn emit(a: &EpisodesArgs, report: &Report) -> Result<()> {
    if a.json {
        print_stdout(&(serde_json::to_string_pretty(report)? + "\n"));
    } else {
        print_stdout(&tables(report));
    }
    Ok(())
}

/// `grasplab bench --merge DIR...`: join shards into the result one run gives.
fn merge(a: &EpisodesArgs) -> Result<()> {
    let started = Instant::now();
    let mut files: Vec<(PathBuf, EpisodesFile)> = Vec::new();
    for dir in &a.merge {
        let path = if dir.is_dir() {
            dir.join("episodes.json")
        } else {
            dir.clone()
        };
        let text =
            std::fs::read_to_string(&path).with_context(|| format!("cannot read the shard {}", path.display()))?;
        let f: EpisodesFile = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: not an episodes file written by `grasplab bench --shard`",
                path.display()
            )
        })?;
        if f.format != EPISODES_FORMAT || f.version != 1 {
            bail!(
                "{}: format '{}' version {}, expected '{EPISODES_FORMAT}' version 1",
                path.display(),
                f.format,
                f.version
            );
        }
        files.push((path, f));
    }
    let (first_path, first) = &files[0];
    let count = first.shard.count;
    let mut seen = vec![None::<&Path>; count];
    for (path, f) in &files {
        let differs = |what: &str| {
            anyhow::anyhow!(
                "{}: its {what} differs from {}'s: shards of one run share every setting",
                path.display(),
                first_path.display()
            )
        };
        if serde_json::to_value(&f.settings)? != serde_json::to_value(&first.settings)? {
            return Err(differs("settings"));
        }
        if f.database.fingerprint != first.database.fingerprint {
            return Err(differs("experience database"));
        }
        if f.model.fingerprint != first.model.fingerprint {
            return Err(differs("stability model"));
        }
        if f.shard.count != count {
            return Err(differs("shard count"));
        }
        if let Some(other) = seen[f.shard.index] {
            bail!(
                "{} and {} are both shard {}/{count}",
                other.display(),
                path.display(),
                f.shard.index
            );
        }
        seen[f.shard.index] = Some(path);
    }
    let missing: Vec<String> = (0..count)
        .filter(|&i| seen[i].is_none())
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!("missing shards: {}", missing.join(", "));
    }
    let settings = first.settings.clone();
    // Put the episodes back in the one run's order.
    let order = units(&settings);
    let mut episodes: Vec<EpisodeResult> = files.iter().flat_map(|(_, f)| f.episodes.iter().cloned()).collect();
    let position = |e: &EpisodeResult| {
        order
            .iter()
            .position(|u| settings.objects[u.object] == e.object && u.method == e.method && u.index == e.index)
    };
    let mut keyed = Vec::with_capacity(episodes.len());
    for e in episodes.drain(..) {
        let k = position(&e).with_context(|| {
            format!(
                "an episode ({} #{} {}) is not in the run's settings",
                e.object,
                e.index,
                e.method.name()
            )
        })?;
        keyed.push((k, e));
    }
    keyed.sort_by_key(|(k, _)| *k);
    if keyed.len() != order.len() || keyed.windows(2).any(|w| w[0].0 == w[1].0) {
        bail!(
            "the shards hold {} episodes, the run has {}: a shard is incomplete or repeated",
            keyed.len(),
            order.len()
        );
    }
    let episodes: Vec<EpisodeResult> = keyed.into_iter().map(|(_, e)| e).collect();
    let summary = summarise(&settings, &episodes);
    let setup = files.iter().fold([0.0f64; 2], |acc, (_, f)| {
        [acc[0].max(f.setup[0]), acc[1].max(f.setup[1])]
    });
    let file = EpisodesFile {
        format: EPISODES_FORMAT.into(),
        version: 1,
        settings: settings.clone(),
        database: first.database.clone(),
        model: first.model.clone(),
        shard: Shard::ALL,
        setup,
        episodes,
    };
    let report = Report {
        methods: &summary.methods,
        time_split: TimeReport {
            parts: summary.time_split,
            episodes_thread_seconds: summary.time_split.total(),
            database: setup[0],
            model: setup[1],
            episodes: 0.0,
            elapsed: started.elapsed().as_secs_f64(),
            threads: 0,
        },
        objects: &summary.objects,
        targets: targets(&summary),
        settings: &settings,
        database: &file.database,
        model: &file.model,
        shard: None,
        episodes: file.episodes.len(),
    };
    if let Some(dir) = &a.out {
        write_outputs(dir, &report, &file)?;
    }
    emit(a, &report)
}

fn pct(v: f64) -> String {
    format!("{:.0}%", v * 100.0)
}

/// A share with one decimal, where whole percents would hide the difference.
fn pct1(v: f64) -> String {
    format!("{:.1}%", v * 100.0)
}

fn shares_table(out: &mut String, title: &str, methods: &[MethodSummary], f: impl Fn(&MethodSummary) -> &[f64]) {
    let stages = methods.first().map_or(0, |m| f(m).len());
    let _ = writeln!(out, "{title}");
    let _ = write!(out, "  {:<22}", "method");
    for k in 0..stages {
        let _ = write!(out, "{k:>6}");
    }
    let _ = writeln!(out);
    for m in methods {
        let _ = write!(out, "  {:<22}", m.name);
        for v in f(m) {
            let _ = write!(out, "{:>6}", pct(*v));
        }
        let _ = writeln!(out);
    }
}

fn tables(r: &Report) -> String {
    let mut out = String::new();
    let n = r.settings.episode.attempts;
    if let Some(s) = r.shard {
        let _ = writeln!(
            out,
            "shard {}/{} only ({} episodes): merge all shards with `grasplab bench --merge DIR...` for the result",
            s.index, s.count, r.episodes
        );
    }
    shares_table(
        &mut out,
        &format!("lift success after 0..{n} adjustments (share of episodes holding the object)"),
        r.methods,
        |m| &m.success,
    );
    let _ = writeln!(out);
    shares_table(
        &mut out,
        &format!("grasps with epsilon > 0.1 after 0..{n} adjustments"),
        r.methods,
        |m| &m.epsilon_above_0_1,
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "  {:<22}{:>9}{:>10}{:>12}{:>11}{:>10}{:>10}{:>8}",
        "method", "episodes", "attempts", "decision s", "closing s", "sim s", "wall s", "failed"
    );
    for m in r.methods {
        let _ = writeln!(
            out,
            "  {:<22}{:>9}{:>10.2}{:>12}{:>11.2}{:>10.0}{:>10.0}{:>8}",
            m.name,
            m.episodes,
            m.mean_attempts,
            m.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}")),
            m.mean_closing_time,
            m.sim_time,
            m.wall_time,
            m.failed
        );
    }
    let _ = writeln!(
        out,
        "  (decision s: simulated time from the start of an episode to the decision to lift the grasp that held)"
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "lift success after {n} adjustments, per object");
    let _ = write!(out, "  {:<14}", "object");
    for m in r.methods {
        let _ = write!(out, "{:>23}", m.name);
    }
    let _ = writeln!(out);
    for o in r.objects {
        let _ = write!(out, "  {:<14}", o.object);
        for m in &o.methods {
            let _ = write!(
                out,
                "{:>23}",
                format!("{} ({})", pct(m.success.last().copied().unwrap_or(0.0)), m.episodes)
            );
        }
        let _ = writeln!(out);
    }
    if let Some(t) = &r.targets {
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "targets: experience beats no adjustment and random adjustments after {n} on {} of {} objects{}",
            t.experience_beats_both.len(),
            t.experience_beats_both.len() + t.experience_does_not.len(),
            if t.experience_does_not.is_empty() {
                String::new()
            } else {
                format!(" (not on {})", t.experience_does_not.join(", "))
            }
        );
        let find = |name: &str| r.methods.iter().find(|m| m.name == name);
        if let (Some(c), Some(d)) = (find("experience"), find("experience_early_stop")) {
            let _ = writeln!(
                out,
                "         the early stop decides sooner: {} ({} s vs {} s); keeps the success: {} ({} vs {})",
                if t.early_stop_decides_sooner { "yes" } else { "no" },
                d.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}")),
                c.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}")),
                if t.early_stop_keeps_success { "yes" } else { "no" },
                pct1(d.success.last().copied().unwrap_or(0.0)),
                pct1(c.success.last().copied().unwrap_or(0.0)),
            );
        }
    }
    let ts = &r.time_split;
    let total = ts.episodes_thread_seconds.max(1e-9);
    let _ = writeln!(out);
    let _ = write!(out, "where the episodes' time went ({:.0} thread-seconds):", total);
    for (name, v) in ts.parts.parts() {
        let _ = write!(out, " {name} {:.0}%", v / total * 100.0);
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "wall time {:.0} s: database {:.0} s, stability model {:.0} s, episodes {:.0} s on {} threads",
        ts.elapsed, ts.database, ts.model, ts.episodes, ts.threads
    );
    let _ = writeln!(
        out,
        "database: {} grasps ({}); stability model: {} training grasps ({}); Algorithm 1's contact sets: {}",
        r.database.size,
        r.database.file,
        r.model.size,
        r.model.file,
        crate::adjust_cli::contact_set_words(r.settings.episode.random.link_contacts)
    );
    out
}

fn summary_row(object: &str, m: &MethodSummary) -> String {
    let mut row = vec![object.to_string(), m.name.clone(), m.episodes.to_string()];
    row.extend(m.success.iter().map(|v| v.to_string()));
    row.extend(m.epsilon_above_0_1.iter().map(|v| v.to_string()));
    row.extend([
        m.mean_attempts.to_string(),
        m.mean_decision_time.map_or(String::new(), |t| t.to_string()),
        m.mean_closing_time.to_string(),
        m.mean_lifts.to_string(),
        m.sim_time.to_string(),
        m.wall_time.to_string(),
        m.failed.to_string(),
    ]);
    csv_record(row)
}

fn write_outputs(dir: &Path, report: &Report, file: &EpisodesFile) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stages = file.settings.episode.attempts + 1;
    let mut header = vec!["object".to_string(), "method".into(), "episodes".into()];
    header.extend((0..stages).map(|k| format!("success_{k}")));
    header.extend((0..stages).map(|k| format!("epsilon_above_0_1_{k}")));
    header.extend(
        [
            "mean_attempts",
            "mean_decision_time",
            "mean_closing_time",
            "mean_lifts",
            "sim_time",
            "wall_time",
            "failed",
        ]
        .map(String::from),
    );
    let mut csv = csv_record(&header);
    for m in report.methods {
        csv.push_str(&summary_row("all", m));
    }
    for o in report.objects {
        for m in &o.methods {
            csv.push_str(&summary_row(&o.object, m));
        }
    }
    write_file(&dir.join("methods.csv"), csv.as_bytes())?;

    let mut header: Vec<String> = [
        "object",
        "index",
        "method",
        "seed",
        "attempts",
        "held_after",
        "decision_time",
        "sim_time",
        "steps",
        "failed",
    ]
    .map(String::from)
    .to_vec();
    header.extend((0..stages).map(|k| format!("epsilon_{k}")));
    let mut csv = csv_record(&header);
    let mut decisions = String::from("object,index,method,attempt,step,time,action,reason\n");
    for e in &file.episodes {
        let mut row = vec![
            e.object.clone(),
            e.index.to_string(),
            e.method.name().to_string(),
            e.seed.to_string(),
            e.attempts.len().to_string(),
            e.held_after.map_or(String::new(), |h| h.to_string()),
            e.decision_time.map_or(String::new(), |t| t.to_string()),
            e.sim_time.to_string(),
            e.steps.to_string(),
            e.failed.clone().unwrap_or_default(),
        ];
        row.extend((0..stages).map(|k| {
            if e.valid() {
                e.epsilon_after(k).to_string()
            } else {
                String::new()
            }
        }));
        csv.push_str(&csv_record(row));
        for d in &e.decisions {
            decisions.push_str(&csv_record([
                e.object.clone(),
                e.index.to_string(),
                e.method.name().to_string(),
                d.attempt.to_string(),
                d.step.to_string(),
                d.time.to_string(),
                serde_json::to_value(d.action)?.as_str().unwrap_or("").to_string(),
                d.reason.clone(),
            ]));
        }
    }
    write_file(&dir.join("episodes.csv"), csv.as_bytes())?;
    write_file(&dir.join("decisions.csv"), decisions.as_bytes())?;
    write_file(
        &dir.join("summary.json"),
        (serde_json::to_string_pretty(report)? + "\n").as_bytes(),
    )?;
    write_file(&dir.join("episodes.json"), serde_json::to_string(file)?.as_bytes())?;

    let curves = |f: &dyn Fn(&MethodSummary) -> Vec<f64>| -> Vec<(String, Vec<f64>)> {
        report.methods.iter().map(|m| (m.name.clone(), f(m))).collect()
    };
    grasplab::plot::share_curves(
        &dir.join("success.png"),
        "Blind grasping: share of episodes after 0..N adjustments",
        &[
            ("lift success", curves(&|m| m.success.clone())),
            ("epsilon > 0.1", curves(&|m| m.epsilon_above_0_1.clone())),
        ],
    )?;
    let parts: Vec<(String, f64)> = report
        .time_split
        .parts
        .parts()
        .iter()
        .map(|(n, v)| (n.to_string(), *v))
        .collect();
    grasplab::plot::bars(
        &dir.join("time_split.png"),
        "Where the episodes' time went (thread-seconds)",
        &parts,
    )?;
    Ok(())
}

/// What `grasplab run --episode` takes from the command line.
pub struct EpisodeRunArgs {
    /// The experience database (default: the cached default, Barrett only).
    pub db: Option<PathBuf>,
    /// The stability model (default: the cached default for the scene's hand).
    pub stability: Option<PathBuf>,
    /// Adjustments after the initial grasp, at most.
    pub attempts: usize,
    /// The method.
    pub method: String,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Print JSON.
    pub json: bool,
    /// Per-episode CSVs.
    pub out: Option<PathBuf>,
    /// Tactile frames of every episode.
    pub record: Option<PathBuf>,
}

/// One `run --episode` episode with what it saw.
struct RunEpisode {
    result: EpisodeResult,
    log: Vec<grasplab::episode::StepLog>,
    frames: Vec<grasplab::tactile::TactileFrame>,
    pregrasp: Option<(grasplab::sim::sampler::PreGrasp, usize)>,
}

/// What episodes of `method` need: the experience database (`db`, or the cached default for the
/// Barrett hand, built on first use) for the experience methods, and the stability model
/// (`stability`, or the cached default) for every method that reads a verdict; each checked
/// against `hand`.
pub(crate) fn episode_inputs(
    method: Method,
    db: Option<&Path>,
    stability: Option<&Path>,
    hand: &HandModel,
    quiet: bool,
) -> Result<(Option<Experience>, Option<StabilityModel>)> {
    let experience = if method.uses_experience() {
        let path = match db {
            Some(p) => p.to_path_buf(),
            None if hand.name == "barrett" => {
                default_database(quiet, grasplab::experience::planner::PlanSettings::default().samples)?
            }
            None => bail!(
                "the default experience database is for hand 'barrett', not '{}': build one with `grasplab db build --hand ...` and give it with --db",
                hand.name
            ),
        };
        Some(open_experience(&path, hand)?.0)
    } else {
        None
    };
    let model = if method.uses_estimator() {
        Some(match stability {
            Some(p) => {
                let m = StabilityModel::load(p)?;
                check_model(&m, p, hand)?;
                m
            }
            None => {
                let (p, m) = default_model(hand, &Scale::Quick.training(), quiet)?;
                check_model(&m, &p, hand)?;
                m
            }
        })
    } else {
        None
    };
    Ok((experience, model))
}

/// `grasplab run --episode`: episodes instead of single trials on the run's scene: its
/// pre-grasps start each episode, the estimator and the adjuster decide the rest.
pub fn run_episodes(
    a: EpisodeRunArgs,
    scene: &grasplab::model::scene::Scene,
    hand: &HandModel,
    objects: &[grasplab::model::ObjectModel],
) -> Result<()> {
    use grasplab::episode::{EpisodeContext, EpisodeSettings, EpisodeWatch, run_episode, start_on_scene};
    use grasplab::sim::trial::TrialSetup;

    let method = resolve_methods(std::slice::from_ref(&a.method))?[0];
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start worker threads")?;
    let quiet = a.json;
    let (experience, model) =
        pool.install(|| episode_inputs(method, a.db.as_deref(), a.stability.as_deref(), hand, quiet))?;
    let experience = match experience {
        Some(e) if e.alpha() != scene.adjust.alpha => Some(e.with_alpha(scene.adjust.alpha)?),
        e => e,
    };
    let layout = SkinLayout::new(hand);
    let khand = KinematicHand::new(hand, &layout);
    let settings = EpisodeSettings {
        attempts: a.attempts,
        random: scene.adjust.settings(),
        ..EpisodeSettings::default()
    };
    let adjuster = match &experience {
        Some(e) => Some(Adjuster::new(e, &khand, settings.random.clone()).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let target = &objects[scene.target];
    let ctx = EpisodeContext {
        hand,
        object: target,
        adjuster: adjuster.as_ref(),
        settings: &settings,
    };
    let bar = progress_bar(quiet, "episodes");
    bar.set_length(scene.trials as u64);
    let done = AtomicUsize::new(0);
    let one = |i: usize| -> RunEpisode {
        let seed = grasplab::sim::trial_seed(scene.seed, i);
        let mut r = EpisodeResult::new(&target.name, i, seed, method);
        let mut out = RunEpisode {
            result: r.clone(),
            log: Vec::new(),
            frames: Vec::new(),
            pregrasp: None,
        };
        let (start, mut trial) = match start_on_scene(&setup, seed) {
            Ok(s) => s,
            Err(why) => {
                r.failed = Some(why);
                out.result = r;
                return out;
            }
        };
        out.pregrasp = Some((start.pregrasp.clone(), start.tries));
        let sensor = grasplab::tactile::TactileSensor::new(hand, &layout, scene.target, seed, a.record.is_some());
        let mut watch = EpisodeWatch::new(sensor, hand, model.as_ref()).logging(a.out.is_some());
        run_episode(&ctx, method, &mut trial, &start.pregrasp.preshape, &mut watch, &mut r);
        out.result = r;
        out.log = std::mem::take(&mut watch.log);
        out.frames = std::mem::take(&mut watch.sensor.frames);
        bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
        out
    };
    let runs: Vec<RunEpisode> = pool.install(|| {
        use rayon::prelude::*;
        (0..scene.trials).into_par_iter().map(one).collect()
    });
    bar.finish_and_clear();
    let results: Vec<EpisodeResult> = runs.iter().map(|r| r.result.clone()).collect();
    let refs: Vec<&EpisodeResult> = results.iter().collect();
    let summary = grasplab::episode::bench::summarise_method(method, &refs, settings.attempts + 1);
    let json = serde_json::json!({"summary": summary, "episodes": results, "settings": settings});

    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut decisions = String::from("episode,attempt,step,time,action,reason\n");
        let mut episodes =
            String::from("episode,seed,method,attempts,held_after,decision_time,sim_time,steps,failed,epsilons\n");
        for (k, run) in runs.iter().enumerate() {
            let e = &run.result;
            episodes.push_str(&csv_record([
                k.to_string(),
                e.seed.to_string(),
                e.method.name().to_string(),
                e.attempts.len().to_string(),
                e.held_after.map_or(String::new(), |h| h.to_string()),
                e.decision_time.map_or(String::new(), |t| t.to_string()),
                e.sim_time.to_string(),
                e.steps.to_string(),
                e.failed.clone().unwrap_or_default(),
                e.attempts
                    .iter()
                    .map(|x| x.epsilon.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
            ]));
            for d in &e.decisions {
                decisions.push_str(&csv_record([
                    k.to_string(),
                    d.attempt.to_string(),
                    d.step.to_string(),
                    d.time.to_string(),
                    serde_json::to_value(d.action)?.as_str().unwrap_or("").to_string(),
                    d.reason.clone(),
                ]));
            }
            let mut steps = String::from("step,time,attempt,phase,taxels,force,class,filtered,stable\n");
            let opt = |v: Option<String>| v.unwrap_or_default();
            for s in &run.log {
                steps.push_str(&csv_record([
                    s.step.to_string(),
                    s.time.to_string(),
                    s.attempt.to_string(),
                    s.phase.name().to_string(),
                    s.taxels.to_string(),
                    s.force.to_string(),
                    opt(s.class.map(|c| u8::from(c).to_string())),
                    opt(s.filtered.map(|f| f.to_string())),
                    opt(s.stable.map(|c| u8::from(c).to_string())),
                ]));
            }
            write_file(&dir.join(format!("episode_{k:04}_steps.csv")), steps.as_bytes())?;
        }
        write_file(&dir.join("episodes.csv"), episodes.as_bytes())?;
        write_file(&dir.join("decisions.csv"), decisions.as_bytes())?;
        write_file(
            &dir.join("summary.json"),
            (serde_json::to_string_pretty(&json)? + "\n").as_bytes(),
        )?;
    }
    if let Some(dir) = &a.record {
        for (k, run) in runs.iter().enumerate() {
            let Some((pregrasp, tries)) = &run.pregrasp else {
                continue;
            };
            let e = &run.result;
            let outcome = match (e.held_after, e.attempts.last().and_then(|x| x.lift)) {
                (Some(_), _) => grasplab::sim::Outcome::Held,
                (None, Some(o)) => o,
                (None, None) if e.failed.is_some() => grasplab::sim::Outcome::Diverged,
                (None, None) => grasplab::sim::Outcome::Dropped,
            };
            let result = grasplab::sim::TrialResult {
                index: k,
                seed: e.seed,
                outcome,
                reason: e.decisions.last().map(|d| d.reason.clone()).unwrap_or_default(),
                pregrasp: pregrasp.clone(),
                pregrasp_tries: *tries,
                closing_time: e.attempts.iter().map(|x| x.closing_time).sum(),
                stalled: e.attempts.last().is_some_and(|x| x.close_ended == "stalled"),
                contact_links: Vec::new(),
                grip_force: 0.0,
                object_rise: 0.0,
                steps: e.steps,
                closing_contacts: Vec::new(),
                closing_object_pose: rapier3d::math::Pose::IDENTITY,
                record: Vec::new(),
            };
            grasplab::tactile::record::write_trial(
                &dir.join(format!("episode_{k:04}")),
                hand,
                &target.name,
                &layout,
                &result,
                &run.frames,
            )?;
        }
    }
    if a.json {
        print_stdout(&(serde_json::to_string_pretty(&json)? + "\n"));
    } else {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{} episodes of {} with {} on {} (up to {} adjustments), {:.1} s",
            scene.trials,
            method.name(),
            hand.name,
            target.name,
            settings.attempts,
            started.elapsed().as_secs_f64()
        );
        shares_table(
            &mut out,
            "held after 0..N adjustments",
            std::slice::from_ref(&summary),
            |m| &m.success,
        );
        let _ = writeln!(
            out,
            "mean grasps per episode {:.2}, lifts {:.2}; time to the decision to lift a grasp that held {} s (simulated)",
            summary.mean_attempts,
            summary.mean_lifts,
            summary.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}"))
        );
        for e in &results {
            let _ = writeln!(
                out,
                "  episode {:>3}: {:<8} after {} grasps; {}",
                e.index,
                if e.held_after.is_some() { "held" } else { "not held" },
                e.attempts.len(),
                e.decisions
                    .last()
                    .map_or_else(|| e.failed.clone().unwrap_or_default(), |d| d.reason.clone())
            );
        }
        print_stdout(&out);
    }
    Ok(())
}
