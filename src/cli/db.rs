//! `grasplab db ...`: build, inspect, export, merge and query the tactile experience database.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use serde::{Deserialize, Serialize};

use grasplab::experience::build::{BuildSummary, Shard, build, build_until, default_objects, resolve_objects};
use grasplab::experience::distance::{ALPHA, ContactSet};
use grasplab::experience::knn::{KnnIndex, Neighbour};
use grasplab::experience::planner::PlanSettings;
use grasplab::experience::store::{Store, merge};
use grasplab::model::builtin::resolve_hand;
use grasplab::model::scene::HandSpec;
use grasplab::report::print_stdout;

/// The tactile experience database (Dang & Allen): stable grasps and their tactile contacts.
#[derive(Args)]
pub struct DbArgs {
    #[command(subcommand)]
    command: DbCommand,
}

#[derive(Subcommand)]
enum DbCommand {
    /// Plan grasps around objects (kinematic closing), keep those above an epsilon threshold.
    /// Rerunning the same command resumes a killed build.
    Build(BuildArgs),
    /// Grasps per object, epsilon distribution, schema version.
    Stats(StatsArgs),
    /// Write grasps.csv and contacts.csv into a folder.
    Export(ExportArgs),
    /// Join shards (`db build --shard I/N`) into one database.
    Merge(MergeArgs),
    /// The k nearest grasps under the contact distance (Eq. 1; millimetres, alpha = 100).
    Knn(KnnArgs),
}

#[derive(Args)]
struct BuildArgs {
    /// The database file (SQLite); created, or resumed when it exists.
    #[arg(long)]
    out: PathBuf,
    /// Hand: a built-in name or a URDF with a profile beside it.
    #[arg(long, default_value = "barrett")]
    hand: String,
    /// Objects, comma-separated generated names (default: every mug, bottle, vase, hammer,
    /// screwdriver and wrench in sizes s, m, l).
    #[arg(long, value_delimiter = ',')]
    objects: Vec<String>,
    /// Hand poses sampled per object.
    #[arg(long, default_value_t = PlanSettings::default().samples)]
    samples: usize,
    /// Plan until the database holds at least this many grasps (instead of --samples): poses
    /// are added in rounds of --round per object, every object alike, and the build stops after
    /// the first round that reaches the count, so the file is exactly the database `--samples`
    /// of that many poses builds (the end says how many). Rerunning resumes; a larger count
    /// extends the same file.
    #[arg(long, conflicts_with_all = ["samples", "shard"])]
    grasps: Option<usize>,
    /// Poses per object added in each round of a --grasps build (whole batches of 100).
    #[arg(long, default_value_t = grasplab::experience::build::GROW_ROUND, requires = "grasps")]
    round: usize,
    /// Keep grasps with epsilon above this.
    #[arg(long, default_value_t = PlanSettings::default().epsilon_min)]
    epsilon_min: f64,
    /// How far behind each sampled pose its guarded approach starts, m (0.03: where the
    /// benchmarks' trials start).
    #[arg(long, default_value_t = PlanSettings::default().approach_reach)]
    approach_reach: f32,
    /// Keep only grasps that also pass --epsilon-min closed again in the dynamic world (Rapier,
    /// guarded approach and force-limited close from the same pose relative to the object).
    #[arg(long)]
    confirm_dynamic: bool,
    /// Seed of every sample.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (default: all cores). The database does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Build only share I of N (0-based), for cluster job arrays; `db merge` joins the shards.
    #[arg(long)]
    shard: Option<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct StatsArgs {
    /// The database file.
    file: PathBuf,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ExportArgs {
    /// The database file.
    file: PathBuf,
    /// Folder for grasps.csv and contacts.csv.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct MergeArgs {
    /// The merged database (created, or added to).
    out: PathBuf,
    /// Shards to merge.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

#[derive(Args)]
#[command(group(clap::ArgGroup::new("query").required(true).args(["grasp", "contacts"])))]
struct KnnArgs {
    /// The database file.
    file: PathBuf,
    /// Query with a grasp of the database (its id, as in `db export`); it is left out of the answer.
    #[arg(long)]
    grasp: Option<u64>,
    /// Query with contacts from a JSON file: {"contacts": [{"position": [x, y, z]}, ...],
    /// "dofs": [..]}, hand frame, metres and radians.
    #[arg(long)]
    contacts: Option<PathBuf>,
    /// Neighbours wanted.
    #[arg(long, default_value_t = 5)]
    k: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Run a `db` subcommand.
pub fn db(args: DbArgs) -> Result<()> {
    match args.command {
        DbCommand::Build(a) => db_build(a),
        DbCommand::Stats(a) => db_stats(a),
        DbCommand::Export(a) => {
            Store::open(&a.file)?.export(&a.out)?;
            eprintln!(
                "wrote {} and {}",
                a.out.join("grasps.csv").display(),
                a.out.join("contacts.csv").display()
            );
            Ok(())
        }
        DbCommand::Merge(a) => {
            let s = merge(&a.out, &a.inputs)?;
            println!(
                "merged {} inputs into {}: {} batches and {} grasps added",
                s.inputs,
                a.out.display(),
                s.batches_added,
                s.grasps_added
            );
            Ok(())
        }
        DbCommand::Knn(a) => db_knn(a),
    }
}

fn db_build(a: BuildArgs) -> Result<()> {
    let hand = resolve_hand(&HandSpec {
        name: a.hand.clone(),
        ..HandSpec::default()
    })?;
    let names = if a.objects.is_empty() {
        default_objects()
    } else {
        a.objects.clone()
    };
    let objects = resolve_objects(&names)?;
    let shard = match &a.shard {
        Some(s) => Shard::parse(s).map_err(anyhow::Error::msg)?,
        None => Shard::ALL,
    };
    if a.samples == 0 {
        bail!("--samples must be at least 1");
    }
    if !a.epsilon_min.is_finite() {
        bail!("--epsilon-min must be a number");
    }
    if !(a.approach_reach.is_finite() && a.approach_reach > 0.0) {
        bail!("--approach-reach must be a positive distance in metres");
    }
    let settings = PlanSettings {
        samples: a.samples,
        epsilon_min: a.epsilon_min,
        approach_reach: a.approach_reach,
        confirm_dynamic: a.confirm_dynamic,
        ..PlanSettings::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .context("cannot start worker threads")?;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    if let Some(target) = a.grasps {
        return db_grow(&a, &hand, &objects, &settings, target, &pool, bar);
    }
    bar.set_style(progress_style("batches"));
    let progress = |done: usize, total: usize, kept: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(format!("{kept} grasps"));
    };
    let summary = pool.install(|| build(&a.out, &hand, &objects, a.seed, &settings, shard, &progress))?;
    bar.finish_and_clear();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: {} grasps ({} hand, {} objects, shard {}/{})",
        a.out.display(),
        summary.grasps_total,
        hand.name,
        objects.len(),
        shard.index,
        shard.count
    );
    let _ = writeln!(out, "{}", this_run(&summary, &settings));
    print_stdout(&out);
    Ok(())
}

/// `db build --grasps N`: rounds of poses until the database holds N grasps.
fn db_grow(
    a: &BuildArgs,
    hand: &grasplab::model::HandModel,
    objects: &[grasplab::model::ObjectModel],
    settings: &PlanSettings,
    target: usize,
    pool: &rayon::ThreadPool,
    bar: indicatif::ProgressBar,
) -> Result<()> {
    if target == 0 {
        bail!("--grasps must be at least 1");
    }
    bar.set_length(target as u64);
    bar.set_style(progress_style("grasps"));
    let progress = |grasps: usize, samples: usize| {
        // The message first: a redraw between the two then shows the round of the count.
        bar.set_message(format!("{samples} poses per object"));
        bar.set_position(grasps.min(target) as u64);
    };
    let grow = pool.install(|| build_until(&a.out, hand, objects, a.seed, settings, target, a.round, &progress))?;
    bar.finish_and_clear();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: {} grasps ({} hand, {} objects), planned from {} poses per object: the database `--samples {}` builds",
        a.out.display(),
        grow.build.grasps_total,
        hand.name,
        objects.len(),
        grow.samples,
        grow.samples
    );
    let _ = writeln!(out, "{}", this_run(&grow.build, settings));
    print_stdout(&out);
    match grow.why_not {
        Some(why) => bail!(
            "{}: stopped short of {target} grasps ({why}); what was built is kept",
            a.out.display()
        ),
        None => Ok(()),
    }
}

/// A build's progress bar, counting `what` (batches or grasps), with its ETA.
fn progress_style(what: &str) -> indicatif::ProgressStyle {
    indicatif::ProgressStyle::with_template(&format!(
        "{{spinner}} {what} {{pos}}/{{len}} [{{bar:30}}] {{msg}} {{elapsed_precise}} eta {{eta}}"
    ))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
    .progress_chars("=> ")
}

/// The line saying what this run of a build did.
fn this_run(summary: &BuildSummary, settings: &PlanSettings) -> String {
    let unconfirmed = if settings.confirm_dynamic {
        format!(", {} not confirmed dynamically", summary.counts.unconfirmed)
    } else {
        String::new()
    };
    format!(
        "this run: {} of {} batches ({} already committed), {} samples: {} kept, {} below epsilon {}, {} blocked{unconfirmed}; {:.1} s ({:.0} samples/s)",
        summary.batches - summary.resumed,
        summary.batches,
        summary.resumed,
        summary.samples,
        summary.counts.kept,
        summary.counts.weak,
        settings.epsilon_min,
        summary.counts.blocked,
        summary.seconds,
        summary.samples as f64 / summary.seconds.max(1e-9)
    )
}

/// How a database's grasps were planned, as `db stats` shows it: every setting spelled out,
/// the defaults included.
#[derive(Serialize)]
struct PlannerSummary {
    samples: usize,
    epsilon_min: f64,
    /// Metres, as written (0.4, not the f32's 0.4000000059604645).
    approach_reach: f64,
    confirm_dynamic: bool,
}

/// `db stats --json`: the store's statistics and the planner's settings.
#[derive(Serialize)]
struct StatsDoc<'a> {
    #[serde(flatten)]
    stats: &'a grasplab::experience::store::Stats,
    planner: Option<PlannerSummary>,
}

fn db_stats(a: StatsArgs) -> Result<()> {
    let store = Store::open(&a.file)?;
    let stats = store.stats()?;
    // Settings written by this program always parse; anything else is shown as unknown.
    let planner = serde_json::from_str::<PlanSettings>(&store.meta().settings)
        .ok()
        .map(|p| PlannerSummary {
            samples: p.samples,
            epsilon_min: p.epsilon_min,
            approach_reach: p.approach_reach.to_string().parse().unwrap_or(f64::NAN),
            confirm_dynamic: p.confirm_dynamic,
        });
    if a.json {
        let doc = StatsDoc { stats: &stats, planner };
        print_stdout(&(serde_json::to_string_pretty(&doc)? + "\n"));
    } else {
        let line = match &planner {
            Some(p) => format!(
                "{} poses per object, kept above epsilon {}, approached from {} m, confirmed dynamically: {}",
                p.samples,
                p.epsilon_min,
                p.approach_reach,
                if p.confirm_dynamic { "yes" } else { "no" }
            ),
            None => "settings not readable".to_string(),
        };
        print_stdout(&stats.table_with(&[("planner", line)]));
    }
    Ok(())
}

/// A query read from a JSON file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct QueryFile {
    contacts: Vec<QueryContact>,
    #[serde(default)]
    dofs: Vec<f32>,
}

#[derive(Deserialize)]
struct QueryContact {
    position: [f32; 3],
    #[serde(default)]
    #[allow(dead_code)]
    normal: Option<[f32; 3]>,
}

/// One neighbour in the JSON answer.
#[derive(Serialize)]
struct NeighbourOut {
    id: u64,
    object: String,
    distance: f32,
}

fn read_query(path: &Path, dofs_expected: usize) -> Result<ContactSet> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let q: QueryFile =
        serde_json::from_str(&text).with_context(|| format!("{}: not a contacts query", path.display()))?;
    if q.contacts.is_empty() {
        bail!("{}: contacts: the query has no contacts", path.display());
    }
    if q.dofs.len() != dofs_expected {
        bail!(
            "{}: dofs: {} values given, the database's hand has {} selected DOFs",
            path.display(),
            q.dofs.len(),
            dofs_expected
        );
    }
    let positions: Vec<[f32; 3]> = q.contacts.iter().map(|c| c.position).collect();
    if positions.iter().flatten().chain(&q.dofs).any(|v| !v.is_finite()) {
        bail!("{}: contacts: every number must be finite", path.display());
    }
    Ok(ContactSet::from_positions(&positions, &q.dofs))
}

fn db_knn(a: KnnArgs) -> Result<()> {
    let store = Store::open(&a.file)?;
    let grasps = store.grasps()?;
    let (query, exclude, query_json) = match (a.grasp, &a.contacts) {
        (Some(id), _) => {
            let g = store.grasp(id)?;
            let pos = grasps.iter().position(|s| s.id == id);
            (
                ContactSet::from_record(&g.record),
                pos,
                serde_json::json!({"grasp": id}),
            )
        }
        (None, Some(path)) => (
            read_query(path, store.meta().dof_names.len())?,
            None,
            serde_json::json!({"contacts": path.display().to_string()}),
        ),
        (None, None) => bail!("give --grasp ID or --contacts FILE"),
    };
    let index = KnnIndex::new(
        grasps.iter().map(|g| ContactSet::from_record(&g.record)).collect(),
        ALPHA,
    );
    let started = std::time::Instant::now();
    let found: Vec<Neighbour> = index.query(&query, a.k, exclude);
    let ms = started.elapsed().as_secs_f64() * 1000.0;
    let out: Vec<NeighbourOut> = found
        .iter()
        .map(|n| NeighbourOut {
            id: grasps[n.index].id,
            object: grasps[n.index].record.object.clone(),
            distance: n.distance,
        })
        .collect();
    if a.json {
        let v = serde_json::json!({"query": query_json, "neighbours": out});
        print_stdout(&(serde_json::to_string_pretty(&v)? + "\n"));
    } else {
        let mut s = format!(
            "{} nearest of {} grasps ({:.3} ms; distance in mm, alpha {ALPHA})\n{:>8}  {:<16} {:>10}\n",
            out.len(),
            grasps.len(),
            ms,
            "id",
            "object",
            "distance"
        );
        for n in &out {
            let _ = writeln!(s, "{:>8}  {:<16} {:>10.3}", n.id, n.object, n.distance);
        }
        print_stdout(&s);
    }
    Ok(())
}
