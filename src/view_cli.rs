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
    /// A stability model (`grasplab stability train`) whose estimate is shown live while closing.
    #[arg(long)]
    stability: Option<PathBuf>,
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
    /// trial N, phases on|off, set KEY VALUE, hand NAME, object NAME, filter none|mean W|exp A
    /// [THR], orbit DAZ DEL, pan DX DY, zoom Z, frame, open-scene FILE, save-scene FILE,
    /// screenshot FILE, quit).
    #[arg(long)]
    script: Option<PathBuf>,
    /// When the viewer closes, write the shown trial's result (as `grasplab run --json` gives
    /// each trial, epsilon included) to this JSON file; `null` if it had not ended.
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
    use grasplab::stability::{FeatureLayout, StabilityModel};
    use grasplab::viewer;

    let size = crate::render_cli::parse_size(&args.size)?;
    let scene = crate::cli::scene_with(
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
    let model = match &args.stability {
        Some(p) => {
            let model = StabilityModel::load(p)?;
            let (hand, _) = crate::cli::load_models(&scene)?;
            model.check_layout(&FeatureLayout::for_hand(&hand), p)?;
            Some(model)
        }
        None => None,
    };
    let summary = viewer::run(viewer::Options {
        scene,
        trial: args.trial,
        model,
        size,
        frames: args.frames,
        screenshot: args.screenshot,
        script,
    })?;
    if let Some(path) = &args.report {
        // Through a JSON value, as `run --json` writes its trials (f32 fields widened alike).
        let json = serde_json::to_string_pretty(&serde_json::to_value(&summary.finished)?)?;
        grasplab::report::write_file(path, json.as_bytes())?;
    }
    let ended = summary.finished.as_ref().map_or_else(
        || "had not ended".to_string(),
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
