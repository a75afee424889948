//! `grasplab bench`: the main job (no name) and the single measurements.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use grasplab::model::builtin;
use grasplab::report::print_stdout;

use grasplab::bench::physics;

use super::scene::load_models;

#[derive(clap::Args)]
pub(crate) struct BenchArgs {
    /// What to measure (default: the episode benchmark, the main job).
    #[arg(value_enum)]
    what: Option<BenchWhat>,
    /// physics: trials to time.
    #[arg(long, default_value_t = 30)]
    trials: usize,
    /// physics, accuracy: contact prediction distance, m (default: the scene default, 0.002).
    #[arg(long)]
    prediction_distance: Option<f32>,
    /// physics, accuracy: solver substeps per step (default: the scene default, 1).
    #[arg(long)]
    solver_iterations: Option<usize>,
    /// physics, accuracy: Gauss-Seidel iterations per substep (default: the scene default, 6).
    #[arg(long)]
    pgs_iterations: Option<usize>,
    /// physics: the hand of the reference trials (a built-in name or a URDF path).
    #[arg(long, default_value = "barrett")]
    hand: String,
    /// physics: also run the same trials in MuJoCo in the same sitting, side by side
    /// (benches/mujoco_physics.py, with the `mujoco` package: pip install mujoco); the files go
    /// to --out (default: a temporary folder).
    #[arg(long)]
    mujoco: bool,
    /// physics --mujoco: rounds of both sides, taken in turn (the machine's load changes).
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// physics --mujoco: the Python that has `mujoco`.
    #[arg(long, default_value = "python3")]
    python: String,
    /// episodes, adjust: the experience database (default: build the default one, once, into
    /// the cache: $GRASPLAB_CACHE, else the user's cache folder).
    #[arg(long)]
    db: Option<PathBuf>,
    /// episodes: the stability model (default: train the default one, once, into the cache).
    #[arg(long)]
    stability: Option<PathBuf>,
    /// episodes, adjust: objects, comma-separated (default: the seven benchmark objects, scales
    /// the database does not hold).
    #[arg(long, value_delimiter = ',')]
    objects: Vec<String>,
    /// episodes: methods, comma-separated (default: none, random, experience,
    /// experience-early-stop).
    #[arg(long, value_delimiter = ',')]
    methods: Vec<String>,
    /// episodes: episodes per object and method (default: 60 at --scale quick, 100 at paper).
    #[arg(long)]
    episodes: Option<usize>,
    /// episodes: sizes of the defaults and the run: quick, or the papers' (a 19,800-grasp
    /// database, 100 episodes per object and method).
    #[arg(long, value_enum, default_value = "quick")]
    scale: grasplab::job::Scale,
    /// episodes: where the grasps come from: planned grasps executed on an object that is not
    /// where the planner believed (pose-uncertainty), or blind pre-grasps drawn around it
    /// (random-pregrasp, the protocol before).
    #[arg(long, value_enum, default_value = "pose-uncertainty")]
    protocol: grasplab::bench::protocol::ProtocolName,
    /// episodes: standard deviation of the object's shift from its believed pose along each
    /// support-plane axis, m (default: the calibrated one; see `bench calibrate`).
    #[arg(long, value_name = "M")]
    sigma_xy: Option<f32>,
    /// episodes: standard deviation of the object's turn about the vertical, degrees (default: 5
    /// per cm of --sigma-xy).
    #[arg(long, value_name = "DEG")]
    sigma_yaw: Option<f32>,
    /// episodes: planned grasps per object (the best by epsilon with distinct poses).
    #[arg(long, default_value_t = grasplab::bench::protocol::PLANNED_GRASPS)]
    planned_grasps: usize,
    /// episodes: hand poses the planning stage samples per object.
    #[arg(long, default_value_t = grasplab::bench::protocol::PLAN_SAMPLES)]
    plan_samples: usize,
    /// episodes: a saved --json result of the same protocol, scale and objects: exit 1, naming
    /// method and object, where a method's success after the last adjustment falls below it by
    /// more than the paired 95 % interval.
    #[arg(long, value_name = "FILE.json")]
    baseline: Option<PathBuf>,
    /// episodes: skip the estimator's confusion in the loop: by default, at every verdict that
    /// sends a grasp to adjustment, a copy of the world is lifted to learn whether that grasp
    /// would have held (about a fifth of the episodes' thread time).
    #[arg(long)]
    no_confusion: bool,
    /// episodes: the default stability model's classifier: the better out of fold on its
    /// training set (best), the paper's SVM, or extra trees.
    #[arg(long, value_enum, default_value = "best")]
    classifier: grasplab::job::cache::Classifier,
    /// episodes: friction coefficient of the hand's surfaces (default 0.6, rubber; the solver
    /// combines it with the objects', 0.6, by their mean).
    #[arg(long)]
    hand_friction: Option<f32>,
    /// episodes: run only shard I of N (every N-th episode); needs --out, join with --merge.
    #[arg(long)]
    shard: Option<String>,
    /// episodes: merge the shards' --out folders into the result of one run (no simulation).
    #[arg(long, num_args = 1..)]
    merge: Vec<PathBuf>,
    /// adjust: initial grasps per object.
    #[arg(long, default_value_t = 100)]
    grasps_per_object: usize,
    /// episodes, adjust: adjustments after the initial grasp, at most.
    #[arg(long, default_value_t = grasplab::job::DEFAULT_ADJUSTMENTS)]
    adjustments: usize,
    /// episodes, adjust: seed of every draw.
    #[arg(long, default_value_t = grasplab::job::DEFAULT_SEED)]
    seed: u64,
    /// episodes, adjust: print JSON instead of the tables.
    #[arg(long)]
    json: bool,
    /// episodes: write methods.csv, episodes.csv, decisions.csv, summary.json, episodes.json,
    /// success.png and time_split.png into this folder; adjust: figure3.csv, episodes.csv,
    /// figure3.json and figure3.png; quality: sets.json (the wrench sets timed) and
    /// scipy_quality.py, the script that times scipy on them (its scipy.json read back when there).
    #[arg(long)]
    out: Option<PathBuf>,
    /// quality: time scipy's ConvexHull on the same sets now (runs python3 with numpy and scipy).
    #[arg(long)]
    scipy: bool,
    /// adjust: Algorithm 1's perturbed grasps per neighbour and DOF value (k = 5 neighbours,
    /// 3 DOF values).
    #[arg(long, default_value_t = grasplab::experience::adjust::AdjustSettings::default().pose_samples)]
    perturbations: usize,
    /// episodes, adjust: how far the opened hand backs off, and how far behind the goal its
    /// guarded approach starts, m (Algorithm 1's approach reach too). The paper's 5 cm, "subject
    /// to change for different hands", knocks over or drops the Barrett's objects as it lets go.
    #[arg(long, default_value_t = grasplab::experience::apply::BACK_OFF)]
    back_off: f32,
    /// adjust: also run a re-close reference, the same grasp opened, backed off and closed again
    /// in place at every adjustment: what re-grasping alone gains, without any adjustment.
    #[arg(long)]
    reclose: bool,
    /// episodes, adjust: what Algorithm 1's contact sets hold (default: taxels-and-links for
    /// adjust; taxels, the paper's, for episodes, where the link points measured no different).
    /// The Barrett's taxels cover only the palm and fingertips, and which links touch decides
    /// epsilon.
    #[arg(long, value_enum)]
    contact_set: Option<ContactSetArg>,
    /// adjust: where the grasps are made: the simulation (dynamic), or the paper's kinematic
    /// world (kinematic: the object fixed on the table, every grasp the kinematic closing,
    /// epsilon of its touching links; several times faster).
    #[arg(long, value_enum, default_value = "dynamic")]
    world: WorldArg,
    /// adjust: only database grasps with at least this epsilon are searched as neighbours (0:
    /// all of them, the paper's). The default leaves a margin above the 0.1 a grasp needs to
    /// count as stable: an adjusted grasp lands near its neighbour, not on it.
    #[arg(long, default_value_t = grasplab::bench::figure3::NEIGHBOUR_EPSILON_MIN)]
    neighbour_epsilon_min: f64,
    /// episodes: adjust a grasp whose pads feel nothing (the hand holds the object with surfaces
    /// the skin does not cover), as the papers' loop does, instead of lifting it to test it: the
    /// classifier's contact gate calls such a grasp unstable and Algorithm 1 has nothing to look
    /// up, so the same grasp is closed again.
    #[arg(long)]
    adjust_unfelt: bool,
    /// episodes, adjust: worker threads (default: all cores); the results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// episodes, adjust: no progress bars.
    #[arg(long)]
    quiet: bool,
}

/// What Algorithm 1's contact sets hold ([`grasplab::experience::adjust::AdjustSettings::link_contacts`]).
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ContactSetArg {
    /// The paper's: the activated taxels (palm frame).
    Taxels,
    /// The activated taxels and one point per hand link touching the object.
    TaxelsAndLinks,
}

/// Where `bench adjust` makes its grasps ([`grasplab::bench::figure3::BenchWorld`]).
#[derive(Clone, Copy, clap::ValueEnum)]
enum WorldArg {
    /// The Rapier simulation.
    Dynamic,
    /// The paper's (GraspIt's) kinematic world.
    Kinematic,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BenchWhat {
    /// The main job: grasping episodes under pose uncertainty, four methods side by side (what `bench` alone runs).
    Episodes,
    /// Calibrate the main job's pose error on method (a) alone: its success at sigma_xy 0, 0.5,
    /// 1, 1.5, 2 and 3 cm (yaw 5 degrees per cm), and the sigma closest to 50 %.
    Calibrate,
    /// The reference grasp trial, one thread (with --mujoco: side by side with MuJoCo).
    Physics,
    /// The guard on simulation changes: six reference scenes of 120 trials, every outcome saved
    /// (--out DIR: accuracy.json) and compared trial by trial with a saved file (--baseline
    /// FILE): exit 1 where the trials that flip are more than chance (McNemar p <= 0.05).
    Accuracy,
    /// Each solver lever alone against the default physics: ms per reference trial (both in turn
    /// on one thread) and the accuracy guard's scenes paired with the default's.
    Levers,
    /// The off-screen renderer (feature `render`): device set-up, then the 640x480 frame time.
    Render,
    /// Epsilon on seeded random contacts on a 5 cm sphere (3, 6, 12, 24, 96 contacts).
    Quality,
    /// The stability estimator: training on a paper-sized dataset (D1, collected first) and the
    /// cost per sample of features, SVM and filter.
    Stability,
    /// Exact k-nearest-neighbour search under the contact distance on synthetic databases of
    /// 20k, 100k and 1M grasps, pruned search beside brute force.
    Knn,
    /// The experience planner's kinematic closing beside the simulation's dynamic close on the
    /// same Barrett pre-grasps, drawn as the benchmarks' initial grasps (bottle-m, mug-m, vase-s;
    /// 60 each): epsilon, links, taxels, contact distance, pad forces.
    Agreement,
    /// Figure 3 of the tactile-experience paper: initial grasps on seven benchmark objects, then
    /// consecutive experience adjustments (Algorithm 1, applied in the simulation) beside random
    /// adjustments of the same sizes; the shares with epsilon > 0 and > 0.1 after each.
    Adjust,
}

/// The URDF text of a built-in hand by name, or of a hand's URDF file.
fn hand_urdf_text(name: &str) -> Result<String> {
    match builtin::HANDS.iter().find(|h| h.name == name) {
        Some(h) => Ok(h.urdf.to_string()),
        None => std::fs::read_to_string(name).with_context(|| format!("reading the hand's URDF {name}")),
    }
}

/// The solver settings of `bench physics` and `bench accuracy` the flags give.
fn physics_overrides(args: &BenchArgs, scene: &mut grasplab::model::scene::Scene) -> Result<()> {
    if let Some(n) = args.solver_iterations {
        scene.physics.solver_iterations = n;
        scene.check(Path::new("--solver-iterations"))?;
    }
    if let Some(n) = args.pgs_iterations {
        scene.physics.pgs_iterations = n;
        scene.check(Path::new("--pgs-iterations"))?;
    }
    if let Some(d) = args.prediction_distance {
        scene.physics.prediction_distance = d;
        scene.check(Path::new("--prediction-distance"))?;
    }
    Ok(())
}

/// `bench accuracy`: run the reference scenes, save them with --out, compare with --baseline.
fn accuracy(args: &BenchArgs, out: &mut String) -> Result<()> {
    use grasplab::bench::accuracy::{AccuracyFile, compare, comparison_table, held_table, outcomes, reference_scenes};
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .context("cannot start worker threads")?;
    let mut scenes = Vec::new();
    for (name, mut scene) in reference_scenes() {
        physics_overrides(args, &mut scene)?;
        let (hand, objects) = load_models(&scene)?;
        if !args.quiet {
            eprintln!("accuracy: {name}, {} trials", scene.trials);
        }
        scenes.push(pool.install(|| outcomes(&name, &scene, &hand, &objects)));
    }
    // The training set takes the default physics: with overrides its labels would not tell them.
    let overridden =
        args.solver_iterations.is_some() || args.pgs_iterations.is_some() || args.prediction_distance.is_some();
    let labels = if overridden {
        out.push_str(
            "stability labels: not collected (the training set runs the default physics, not the flags' overrides)\n",
        );
        None
    } else {
        if !args.quiet {
            eprintln!("accuracy: the stability model's training labels");
        }
        let hand = builtin::builtin_hand("barrett")?;
        Some(pool.install(|| grasplab::bench::accuracy::labels(&hand))?)
    };
    let file = AccuracyFile {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scenes,
        labels,
    };
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join("accuracy.json");
        std::fs::write(&path, serde_json::to_string_pretty(&file)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        out.push_str(&format!("outcomes written to {}\n", path.display()));
    }
    let Some(path) = &args.baseline else {
        out.push_str(&held_table(&file));
        if let Some(l) = &file.labels {
            out.push_str(&(l.summary() + "\n"));
        }
        return Ok(());
    };
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read the baseline {}", path.display()))?;
    let baseline: AccuracyFile = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a `grasplab bench accuracy --out` accuracy.json",
            path.display()
        )
    })?;
    let rows = compare(&baseline, &file).map_err(|why| anyhow::anyhow!("{}: {why}", path.display()))?;
    out.push_str(&format!("against {} (version {}):\n", path.display(), baseline.version));
    out.push_str(&comparison_table(&rows));
    let mut changed: Vec<&str> = rows.iter().filter(|r| !r.passes()).map(|r| r.name.as_str()).collect();
    match (&baseline.labels, &file.labels) {
        (Some(before), Some(now)) => {
            let c = grasplab::bench::accuracy::compare_labels(before, now)
                .map_err(|why| anyhow::anyhow!("{}: {why}", path.display()))?;
            out.push_str(&c.line());
            out.push('\n');
            if !c.passes() {
                changed.push("the stability labels");
            }
        }
        (None, Some(_)) => out.push_str("stability labels: the baseline has none (an older file): not compared\n"),
        _ => {}
    }
    if !changed.is_empty() {
        print_stdout(out);
        out.clear();
        anyhow::bail!("the simulation changed beyond chance on: {}", changed.join(", "));
    }
    Ok(())
}

pub(crate) fn bench(args: BenchArgs) -> Result<()> {
    let mut out = String::new();
    let what = args.what.unwrap_or(BenchWhat::Episodes);
    match what {
        BenchWhat::Episodes | BenchWhat::Calibrate => {
            let run = if matches!(what, BenchWhat::Calibrate) {
                grasplab::job::bench_calibrate
            } else {
                grasplab::job::bench_episodes
            };
            return run(grasplab::job::EpisodesArgs {
                db: args.db,
                stability: args.stability,
                objects: args.objects,
                methods: args.methods,
                episodes: args.episodes,
                adjustments: args.adjustments,
                seed: args.seed,
                threads: args.threads,
                json: args.json,
                out: args.out,
                quiet: args.quiet,
                scale: args.scale,
                shard: args.shard,
                merge: args.merge,
                hand_friction: args.hand_friction,
                back_off: args.back_off,
                adjust_unfelt: args.adjust_unfelt,
                link_contacts: args.contact_set == Some(ContactSetArg::TaxelsAndLinks),
                protocol: args.protocol,
                sigma_xy: args.sigma_xy,
                sigma_yaw_deg: args.sigma_yaw,
                planned_grasps: args.planned_grasps,
                plan_samples: args.plan_samples,
                baseline: args.baseline,
                classifier: args.classifier,
                no_confusion: args.no_confusion,
            });
        }
        BenchWhat::Adjust => {
            return crate::cli::adjust::bench_adjust(crate::cli::adjust::AdjustBenchArgs {
                db: args.db,
                objects: args.objects,
                grasps_per_object: args.grasps_per_object,
                adjustments: args.adjustments,
                seed: args.seed,
                json: args.json,
                out: args.out,
                threads: args.threads,
                perturbations: args.perturbations,
                back_off: args.back_off,
                reclose: args.reclose,
                link_contacts: args.contact_set != Some(ContactSetArg::Taxels),
                neighbour_epsilon_min: args.neighbour_epsilon_min,
                world: match args.world {
                    WorldArg::Dynamic => grasplab::bench::figure3::BenchWorld::Dynamic,
                    WorldArg::Kinematic => grasplab::bench::figure3::BenchWorld::Kinematic,
                },
                quiet: args.quiet,
            });
        }
        BenchWhat::Physics => {
            let mut scene = physics::reference_scene();
            physics_overrides(&args, &mut scene)?;
            scene.hand.name = args.hand.clone();
            let (hand, objects) = load_models(&scene)?;
            if args.mujoco {
                let urdf = hand_urdf_text(&scene.hand.name)?;
                let dir = args.out.clone().unwrap_or_else(|| {
                    std::env::temp_dir().join(format!("grasplab-bench-physics-{}", std::process::id()))
                });
                out.push_str(
                    &grasplab::bench::mujoco::mujoco_report(
                        &scene,
                        &hand,
                        &urdf,
                        &objects,
                        args.trials,
                        args.rounds,
                        &dir,
                        &args.python,
                    )
                    .map_err(anyhow::Error::msg)?,
                );
            } else {
                out.push_str(
                    &physics::physics_report(&scene, &hand, &objects, args.trials).map_err(anyhow::Error::msg)?,
                );
            }
        }
        BenchWhat::Accuracy => accuracy(&args, &mut out)?,
        BenchWhat::Levers => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(args.threads)
                .build()
                .context("cannot start worker threads")?;
            let quiet = args.quiet;
            let rows = pool
                .install(|| {
                    grasplab::bench::levers::measure(args.trials, &|what| {
                        if !quiet {
                            eprintln!("levers: {what}")
                        }
                    })
                })
                .map_err(anyhow::Error::msg)?;
            out.push_str(&grasplab::bench::levers::lever_table(&rows));
        }
        BenchWhat::Render => crate::cli::render::bench(&mut out)?,
        BenchWhat::Quality => out.push_str(&grasplab::bench::quality::bench_report(
            args.out.as_deref(),
            args.scipy,
        )?),
        BenchWhat::Stability => {
            out.push_str(&grasplab::bench::stability::stability_report().map_err(anyhow::Error::msg)?)
        }
        BenchWhat::Agreement => {
            let hand = builtin::builtin_hand("barrett")?;
            for object in ["bottle-m", "mug-m", "vase-s"] {
                let rows = grasplab::bench::agreement::agreement(&hand, object, 60, 1)?;
                out.push_str(&grasplab::bench::agreement::summary(object, &rows));
            }
        }
        BenchWhat::Knn => out.push_str(&grasplab::bench::knn::bench_report(
            &[20_000, 100_000, 1_000_000],
            200,
            1,
        )),
    }
    print_stdout(&out);
    Ok(())
}
