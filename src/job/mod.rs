//! The main job (`grasplab bench`, and `grasplab.bench()` from Python): grasping episodes on
//! the benchmark objects, four methods side by side, as tables, JSON, CSV and plots; sharding
//! and merging; and `grasplab run --episode`, episodes on any scene. The defaults it builds on
//! first use are cached ([`cache`]).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::bench::episodes::{
    BENCH_OBJECT_FRICTION, Bench, BenchSettings, MethodSummary, Summary, Targets, shard_units, summarise, targets,
};
use crate::bench::protocol::{Protocol, ProtocolName, YAW_PER_SHIFT};
use crate::episode::training::TrainingSettings;
use crate::episode::{EpisodeResult, Method, TimeSplit};
use crate::experience::adjust::{Adjuster, Experience};
use crate::experience::build::Shard;
use crate::experience::kinematic::KinematicHand;
use crate::experience::planner::name_hash;
use crate::experience::store::Store;
use crate::model::HandModel;
use crate::model::builtin::{builtin_hand, resolve_object};
use crate::model::scene::ObjectSpec;
use crate::report::print_stdout;
use crate::stability::{FeatureLayout, StabilityModel};
use crate::tactile::SkinLayout;
use cache::{Classifier, ModelChoice, default_database, default_model, planned_grasps, progress_bar};

pub mod cache;
mod calibrate;
mod merge;
mod outputs;
mod run;
mod tables;

pub use calibrate::bench_calibrate;
use merge::merge;
use outputs::write_outputs;
pub use run::{EpisodeRunArgs, run_episodes};
use tables::{shares_table, summary_row, tables};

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
            Scale::Quick => crate::experience::planner::PlanSettings::default().samples,
            Scale::Paper => 67_000,
        }
    }

    /// The default stability model's training sizes at this scale.
    pub fn training(self) -> TrainingSettings {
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

/// Adjustments after the initial grasp, at most, unless asked otherwise (the papers' N = 5).
pub const DEFAULT_ADJUSTMENTS: usize = 5;
/// The seed of every draw, unless asked otherwise.
pub const DEFAULT_SEED: u64 = 1;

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
    /// Algorithm 1 asked with taxels and touching links ([`crate::experience::adjust::AdjustSettings::link_contacts`]).
    pub link_contacts: bool,
    /// Where the grasps come from.
    pub protocol: ProtocolName,
    /// The pose error's shift sigma, m (default: the calibrated one).
    pub sigma_xy: Option<f32>,
    /// The pose error's yaw sigma, degrees (default: 5 per cm of `sigma_xy`).
    pub sigma_yaw_deg: Option<f32>,
    /// Planned grasps per object.
    pub planned_grasps: usize,
    /// Hand poses the planning stage samples per object.
    pub plan_samples: usize,
    /// A saved `--json` result to compare with: exit 1 where a method falls below it.
    pub baseline: Option<PathBuf>,
    /// Which classifier the default stability model is.
    pub classifier: Classifier,
    /// Do not lift a copy of the world at the verdicts that send a grasp to adjustment.
    pub no_confusion: bool,
}

/// The protocol the arguments ask for: an error for a negative or non-finite sigma.
pub fn protocol_of(a: &EpisodesArgs) -> Result<Protocol> {
    let mut p = Protocol {
        name: a.protocol,
        planned_grasps: a.planned_grasps,
        plan_samples: a.plan_samples,
        ..Protocol::default()
    };
    if let Some(s) = a.sigma_xy {
        if !(s.is_finite() && s >= 0.0) {
            bail!("--sigma-xy must be a non-negative number of metres, not {s}");
        }
        p.sigma_xy = s;
        p.sigma_yaw = s * YAW_PER_SHIFT;
    }
    if let Some(d) = a.sigma_yaw_deg {
        if !(d.is_finite() && d >= 0.0) {
            bail!("--sigma-yaw must be a non-negative number of degrees, not {d}");
        }
        p.sigma_yaw = d.to_radians();
    }
    if p.planned_grasps == 0 || p.plan_samples == 0 {
        bail!("--planned-grasps and --plan-samples must be at least 1");
    }
    if p.name == ProtocolName::RandomPregrasp {
        (p.sigma_xy, p.sigma_yaw, p.planned_grasps, p.plan_samples) = (0.0, 0.0, 0, 0);
    }
    Ok(p)
}

/// `--back-off`: a positive distance, at most 0.5 m.
pub fn check_back_off(back_off: f32) -> Result<()> {
    if !(back_off.is_finite() && back_off > 0.0 && back_off <= 0.5) {
        bail!("--back-off must be above 0 and at most 0.5 m, got {back_off}");
    }
    Ok(())
}

/// What Algorithm 1's contact sets hold, in words for the tables.
pub fn contact_set_words(link_contacts: bool) -> &'static str {
    if link_contacts {
        "activated taxels and one point per touching link"
    } else {
        "activated taxels (the paper's)"
    }
}

/// Where a database or model came from, to check that shards used the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Source {
    file: String,
    /// A hash of what it holds (the database's build settings and size; the model's JSON).
    fingerprint: String,
    /// Grasps (database) or training sequences (model).
    size: usize,
    /// The default model's classifier and the out-of-fold scores it was chosen by.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    classifier: Option<ModelChoice>,
}

/// The classifier chosen, in words.
pub fn choice_words(c: &ModelChoice) -> String {
    let scores: Vec<String> = c.out_of_fold.iter().map(|(n, v)| format!("{n} {v:.3}")).collect();
    format!(
        "{} (out-of-fold balanced accuracy on its training set: {})",
        c.classifier,
        scores.join(", ")
    )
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
    /// Wall time planning or loading the planned grasps.
    #[serde(default)]
    planning: f64,
    /// Wall time of the episodes.
    episodes: f64,
    /// Wall time of the whole run.
    elapsed: f64,
    /// Worker threads.
    threads: usize,
}

/// The main job's report: `methods`, `time_split`, per object, the targets.
#[derive(Serialize)]
pub struct Report<'a> {
    /// Where the grasps came from, and what counts as success.
    protocol: ProtocolReport,
    methods: &'a [MethodSummary],
    /// The paired differences after N: (c) - (a), (c) - (b), (d) - (c).
    paired: &'a [crate::bench::episodes::PairedDifference],
    time_split: TimeReport,
    objects: &'a [crate::bench::episodes::ObjectSummary],
    targets: Option<Targets>,
    settings: &'a BenchSettings,
    database: &'a Source,
    model: &'a Source,
    /// Set when the report covers one shard only.
    shard: Option<Shard>,
    episodes: usize,
}

/// The protocol as the report states it.
#[derive(Serialize)]
struct ProtocolReport {
    name: &'static str,
    /// m.
    sigma_xy: f32,
    /// rad.
    sigma_yaw: f32,
    planned_grasps: usize,
    /// What the success shares count.
    success: &'static str,
}

impl ProtocolReport {
    fn of(s: &BenchSettings) -> ProtocolReport {
        ProtocolReport {
            name: s.protocol.name.name(),
            sigma_xy: s.protocol.sigma_xy,
            sigma_yaw: s.protocol.sigma_yaw,
            planned_grasps: s.protocol.planned_grasps,
            success: "held",
        }
    }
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
/// 2: the protocol in the settings, the transport's outcomes in the episodes.
const EPISODES_VERSION: u32 = 2;

/// Methods by name (`-` or `_`), each once, in the order given; all of them for none; an unknown
/// name is an error listing the known ones.
pub fn resolve_methods(names: &[String]) -> Result<Vec<Method>> {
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
pub fn open_experience(path: &Path, hand: &HandModel) -> Result<(Experience, Source)> {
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
        classifier: None,
    };
    Ok((experience, source))
}

/// Check a model against a hand: a clear error for another hand or feature layout.
pub fn check_model(model: &StabilityModel, path: &Path, hand: &HandModel) -> Result<Source> {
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
        classifier: None,
    })
}

/// The default stability model's training set for a run's settings: grasps made as the run
/// makes them (its protocol and pose error, friction and lift test) on the training objects.
pub fn training_recipe(settings: &BenchSettings, scale: Scale) -> TrainingSettings {
    let p = &settings.protocol;
    let under_uncertainty = p.name == ProtocolName::PoseUncertainty;
    TrainingSettings {
        hand_friction: settings.hand_friction,
        shake: settings.episode.shake,
        transport: settings.episode.transport,
        pose_error: under_uncertainty.then(|| p.sigma()),
        planned_grasps: if under_uncertainty { p.planned_grasps } else { 0 },
        plan_samples: if under_uncertainty { p.plan_samples } else { 0 },
        ..scale.training()
    }
}

/// The benchmark objects by name, with the benchmark's surface friction.
pub fn bench_objects(names: &[String]) -> Result<Vec<crate::model::ObjectModel>> {
    names
        .iter()
        .map(|name| {
            resolve_object(&ObjectSpec {
                name: name.clone(),
                friction: BENCH_OBJECT_FRICTION,
                ..ObjectSpec::default()
            })
            .map_err(anyhow::Error::from)
        })
        .collect()
}

/// `grasplab bench`: the main job, or the merge of its shards; tables or JSON on stdout, files in
/// `--out`, and the `--baseline` gate (an error where a method fell below it).
pub fn bench_episodes(a: EpisodesArgs) -> Result<()> {
    if !a.merge.is_empty() {
        return merge(&a);
    }
    let run = run_job(&a)?;
    let report = run.report();
    if let Some(dir) = &a.out {
        write_outputs(dir, &report, &run.file)?;
    }
    emit(&a, &report)?;
    match &a.baseline {
        Some(path) => gate(path, &run.summary, &run.file.settings, a.json),
        None => Ok(()),
    }
}

/// A finished run of the main job: its episodes, their summary and where the time went.
pub struct JobRun {
    file: EpisodesFile,
    summary: Summary,
    time: TimeReport,
}

impl JobRun {
    /// The report `grasplab bench --json` prints: protocol, methods, paired differences, time
    /// split, objects, targets, settings and sources.
    pub fn report(&self) -> Report<'_> {
        let settings = &self.file.settings;
        let shard = self.file.shard;
        Report {
            protocol: ProtocolReport::of(settings),
            paired: &self.summary.paired,
            methods: &self.summary.methods,
            time_split: self.time.clone(),
            objects: &self.summary.objects,
            targets: if shard == Shard::ALL {
                targets(&self.summary)
            } else {
                None
            },
            settings,
            database: &self.file.database,
            model: &self.file.model,
            shard: (shard != Shard::ALL).then_some(shard),
            episodes: self.file.episodes.len(),
        }
    }

    /// The report as pretty JSON, as `grasplab bench --json` prints it.
    pub fn report_json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(&self.report())?)
    }

    /// Write the run's files into `dir`, as `grasplab bench --out DIR` does: `methods.csv`,
    /// `episodes.csv`, `decisions.csv`, `summary.json`, `episodes.json` and the plots.
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_outputs(dir, &self.report(), &self.file)
    }
}

/// Run the main job as `a` asks (its merge and baseline fields aside): the defaults built or
/// opened, the grasps planned, every episode run; nothing printed but progress (none with
/// `quiet`) and nothing written but the caches.
pub fn run_job(a: &EpisodesArgs) -> Result<JobRun> {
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
        protocol: protocol_of(a)?,
        ..BenchSettings::default()
    };
    settings.episode.attempts = a.adjustments;
    check_back_off(a.back_off)?;
    settings.episode.apply = settings.episode.apply.with_back_off(a.back_off);
    settings.episode.random.reach = a.back_off;
    settings.episode.lift_unfelt = !a.adjust_unfelt;
    settings.episode.confusion = !a.no_confusion;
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
    let objects = bench_objects(&settings.objects)?;
    let hand = builtin_hand("barrett")?;
    let needs_model = settings.methods.iter().any(|m| m.uses_estimator());
    let needs_db = settings.methods.iter().any(|m| m.uses_experience());
    if !a.quiet {
        eprintln!(
            "grasping episodes ({}): {} on {} objects, {} episodes per object and method, up to {} adjustments, {} methods, {threads} threads",
            settings.protocol.name.name(),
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
                classifier: None,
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
            let recipe = training_recipe(&settings, a.scale);
            let (p, m, choice) = pool.install(|| default_model(&hand, &recipe, a.classifier, a.quiet))?;
            let mut s = check_model(&m, &p, &hand)?;
            if !a.quiet {
                eprintln!("stability model: {}", choice_words(&choice));
            }
            s.classifier = Some(choice);
            (Some(m), s)
        }
        None => (
            None,
            Source {
                file: String::new(),
                fingerprint: String::new(),
                size: 0,
                classifier: None,
            },
        ),
    };
    let model_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let planned = match settings.protocol.name {
        ProtocolName::PoseUncertainty => {
            let p = planned_grasps(
                &hand,
                &objects,
                settings.protocol.planned_grasps,
                settings.protocol.plan_samples,
                a.quiet,
            )?;
            if let Some(none) = p.iter().find(|p| p.grasps.is_empty()) {
                bail!(
                    "the planner found no grasp on '{}' in {} poses: the pose-uncertainty protocol has nothing to execute there (leave it out with --objects, or use --protocol random-pregrasp)",
                    none.object,
                    none.samples
                );
            }
            p
        }
        ProtocolName::RandomPregrasp => Vec::new(),
    };
    let planning_s = t.elapsed().as_secs_f64();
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
        planned,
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
        version: EPISODES_VERSION,
        settings: settings.clone(),
        database: db_source,
        model: model_source,
        shard,
        setup: [database_s, model_s],
        episodes,
    };
    let summary = summarise(&settings, &file.episodes);
    let time = TimeReport {
        parts: summary.time_split,
        episodes_thread_seconds: summary.time_split.total(),
        database: database_s,
        model: model_s,
        planning: planning_s,
        episodes: episodes_s,
        elapsed: started.elapsed().as_secs_f64(),
        threads,
    };
    Ok(JobRun { file, summary, time })
}

/// `--baseline`: compare with a saved `--json` result; an error (exit 1) naming every method and
/// object that fell below it by more than the paired 95 % interval.
fn gate(path: &Path, summary: &Summary, settings: &BenchSettings, json: bool) -> Result<()> {
    use crate::bench::gate::{SavedRun, compare};
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read the baseline {}", path.display()))?;
    let baseline: SavedRun = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a `grasplab bench --json` result of this version (save one with `grasplab bench --json > FILE.json`)",
            path.display()
        )
    })?;
    let current = SavedRun {
        methods: summary.methods.clone(),
        objects: summary.objects.clone(),
        settings: settings.clone(),
    };
    let rows = compare(&baseline, &current)
        .map_err(|why| anyhow::anyhow!("{}: cannot be compared with this run: {why}", path.display()))?;
    let mut out = format!(
        "against the baseline {} (success after {} adjustments; a fall beyond the paired 95 % interval fails):\n",
        path.display(),
        settings.episode.attempts
    );
    out += &format!(
        "  {:<22} {:<12} {:>9} {:>9} {:>10}  verdict\n",
        "method", "object", "baseline", "this run", "+-95%"
    );
    for r in &rows {
        out += &format!(
            "  {:<22} {:<12} {:>8.1}% {:>8.1}% {:>9.1}%  {}\n",
            r.method,
            r.object,
            r.baseline * 100.0,
            r.current * 100.0,
            r.half_width * 100.0,
            if r.regressed() { "REGRESSED" } else { "ok" }
        );
    }
    if json {
        eprint!("{out}");
    } else {
        print_stdout(&out);
    }
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.regressed())
        .map(|r| {
            format!(
                "{} on {} ({:.1}% -> {:.1}%)",
                r.method,
                r.object,
                r.baseline * 100.0,
                r.current * 100.0
            )
        })
        .collect();
    if !failed.is_empty() {
        bail!("regression against {}: {}", path.display(), failed.join("; "));
    }
    Ok(())
}

fn emit(a: &EpisodesArgs, report: &Report) -> Result<()> {
    if a.json {
        print_stdout(&(serde_json::to_string_pretty(report)? + "\n"));
    } else {
        print_stdout(&tables(report));
    }
    Ok(())
}

/// An episode's outcome as CSV cells, as both episode files write them: attempts, held after,
/// decision time, simulated time, steps, failure (empty cells for what did not happen).
fn outcome_cells(e: &EpisodeResult) -> [String; 6] {
    [
        e.attempts.len().to_string(),
        e.held_after.map_or(String::new(), |h| h.to_string()),
        e.decision_time.map_or(String::new(), |t| t.to_string()),
        e.sim_time.to_string(),
        e.steps.to_string(),
        e.failed.clone().unwrap_or_default(),
    ]
}

/// What episodes of `method` need: the experience database (`db`, or the cached default for the
/// Barrett hand, built on first use) for the experience methods, and the stability model
/// (`stability`, or the cached default) for every method that reads a verdict; each checked
/// against `hand`.
pub fn episode_inputs(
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
                default_database(quiet, crate::experience::planner::PlanSettings::default().samples)?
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
                let recipe = training_recipe(&BenchSettings::default(), Scale::Quick);
                let (p, m, _) = default_model(hand, &recipe, Classifier::Best, quiet)?;
                check_model(&m, &p, hand)?;
                m
            }
        })
    } else {
        None
    };
    Ok((experience, model))
}
