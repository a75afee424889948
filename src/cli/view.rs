//! `grasplab view`: the interactive viewer. Built without the `viewer` feature, it says so and
//! exits 1.

use std::path::PathBuf;

/// Arguments of `grasplab view`.
#[derive(clap::Args)]
pub struct ViewArgs {
    /// Scene file (TOML); without one the built-in default scene.
    scene: Option<PathBuf>,
    /// Hand: a built-in name or a URDF file (as for `run`).
    #[arg(long)]
    hand: Option<String>,
    /// Object to grasp: a built-in name or a mesh file (as for `run`).
    #[arg(long)]
    object: Option<String>,
    /// Seed of the run (as for `run`).
    #[arg(long)]
    seed: Option<u64>,
    /// Which trial of the scene to show first (its seed follows from the scene's, as in `run`).
    #[arg(long, default_value_t = 0)]
    trial: usize,
    /// A stability model (`grasplab stability train`) whose estimate is shown live while closing
    /// (and whose verdict the episodes read; with --episode the cached default when not given).
    #[arg(long)]
    stability: Option<PathBuf>,
    /// Start with blind-grasping episodes of this method instead of single trials: none,
    /// random, experience or experience_early_stop (as `grasplab run --episode --method`).
    #[arg(long)]
    episode: Option<String>,
    /// Adjustments an episode may make, at most.
    #[arg(long, default_value_t = 5)]
    attempts: usize,
    /// Experience database for the experience methods (default: the cached default database of
    /// the Barrett hand, built on first use, as `grasplab bench` builds it).
    #[arg(long)]
    db: Option<PathBuf>,
    /// Window size, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "1280x800")]
    size: String,
    /// Close after this many frames (for scripts and CI); each frame then counts as 1/60 s of
    /// playback and waits for its physics, so the run is the same every time.
    #[arg(long)]
    frames: Option<u64>,
    /// With --frames: save the last frame (window, panels included) as PNG.
    #[arg(long, requires = "frames")]
    screenshot: Option<PathBuf>,
    /// Scripted input: lines of `FRAME ACTION [ARGS]` (play, pause, step N, reset, speed X,
    /// trial N, phases on|off, set KEY VALUE, episode off|METHOD, attempts N, hand NAME, object
    /// NAME, filter none|mean W|exp A [THR], orbit DAZ DEL, pan DX DY, zoom Z, frame, open-scene
    /// FILE, save-scene FILE, screenshot FILE, quit).
    #[arg(long)]
    script: Option<PathBuf>,
    /// When the viewer closes, write the shown trial's result (as `grasplab run --json` gives
    /// each trial, epsilon included) to this JSON file, or in episode mode the episode's (as
    /// `run --episode --json` gives each, less its wall times); `null` if it had not ended.
    #[arg(long)]
    report: Option<PathBuf>,
}

#[cfg(not(feature = "viewer"))]
/// `grasplab view`.
pub fn view(_args: ViewArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "this grasplab was built without the viewer: rebuild with `cargo build --release --features viewer` \
         (on a machine without a GPU also install the software Vulkan driver: apt-get install mesa-vulkan-drivers libvulkan1)"
    )
}

#[cfg(feature = "viewer")]
/// `grasplab view`.
pub fn view(args: ViewArgs) -> anyhow::Result<()> {
    use anyhow::{Context, bail};
    use grasplab::stability::StabilityModel;
    use grasplab::viewer;

    let size = crate::cli::render::parse_size(&args.size)?;
    let scene = crate::cli::scene::scene_with(
        args.scene.as_deref(),
        args.hand.as_deref(),
        args.object.as_deref(),
        args.seed,
    )?;
    let script = match &args.script {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            viewer::parse_script(&text, p)?
        }
        None => Vec::new(),
    };
    if args.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    let (hand, objects) = crate::cli::scene::load_models(&scene)?;
    let method = match &args.episode {
        Some(name) => Some(grasplab::job::resolve_methods(std::slice::from_ref(name))?[0]),
        None => None,
    };
    // The database and model the methods need (defaults as `run --episode` takes them); a
    // model given without an episode is for the live estimate alone.
    let (experience, mut model) = match method {
        Some(m) => grasplab::job::episode_inputs(m, args.db.as_deref(), args.stability.as_deref(), &hand, false)?,
        None => (None, None),
    };
    if model.is_none()
        && let Some(p) = &args.stability
    {
        let m = StabilityModel::load(p)?;
        grasplab::job::check_model(&m, p, &hand)?;
        model = Some(m);
    }
    // With no model named, the live estimate uses the main job's cached default, when one exists.
    if model.is_none()
        && args.stability.is_none()
        && let Some((p, m)) = grasplab::job::cache::cached_default_model(
            &hand,
            &grasplab::job::training_recipe(
                &grasplab::bench::episodes::BenchSettings::default(),
                grasplab::job::Scale::Quick,
            ),
        )?
        && grasplab::job::check_model(&m, &p, &hand).is_ok()
    {
        eprintln!("live estimate: the cached default stability model {}", p.display());
        model = Some(m);
    }
    let experience = match (experience, &args.db) {
        (Some(e), _) => Some(e),
        (None, Some(p)) => Some(grasplab::job::open_experience(p, &hand)?.0),
        (None, None) => None,
    };
    let summary = viewer::run(
        viewer::Options {
            scene,
            trial: args.trial,
            model,
            experience,
            episode: method.map(|m| (m, args.attempts)),
            size,
            frames: args.frames,
            screenshot: args.screenshot,
            script,
        },
        hand,
        objects,
    )?;
    if let Some(path) = &args.report {
        // Through a JSON value, as `run --json` writes its trials (f32 fields widened alike);
        // an episode without its wall times, which no two runs share.
        let value = match &summary.episode {
            Some(e) => serde_json::to_value(e.without_timing())?,
            None => serde_json::to_value(&summary.finished)?,
        };
        let json = serde_json::to_string_pretty(&value)?;
        grasplab::report::write_file(path, json.as_bytes())?;
    }
    let ended = summary.finished.as_ref().map_or_else(
        || match &summary.episode {
            Some(e) => format!(
                "ended as an episode of {} grasps ({})",
                e.attempts.len(),
                e.held_after
                    .map_or("never held".to_string(), |k| format!("held after {k} adjustments"))
            ),
            None => "had not ended".to_string(),
        },
        |r| {
            let eps = r
                .quality
                .as_ref()
                .map_or("no epsilon".into(), |q| format!("epsilon {:.4}", q.epsilon));
            format!("ended {} ({eps})", r.trial.outcome.name())
        },
    );
    eprintln!(
        "{} frames, {:.1} ms a frame ({:.0} fps) on {}; the trial {ended} after {} steps",
        summary.frames,
        summary.mean_frame_ms,
        1000.0 / summary.mean_frame_ms.max(1e-9),
        summary.adapter,
        summary.steps
    );
    for s in &summary.screenshots {
        eprintln!("screenshot written to {}", s.display());
    }
    Ok(())
}
