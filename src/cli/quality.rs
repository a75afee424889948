//! `grasplab quality`: epsilon (and the volume) of grasps given as contacts in a JSON file.

use std::path::PathBuf;

use anyhow::Result;

use grasplab::report::print_stdout;

#[derive(clap::Args)]
pub(crate) struct QualityArgs {
    /// JSON: {"center": [x,y,z], "max_radius": r, "friction": mu, "contacts": [{"position": [..], "normal": [..]}, ..]},
    /// normals pointing into the object, friction optional; or a JSON array of such grasps (then
    /// one result per grasp, in order: a line each, or with --json an array).
    #[arg(long)]
    contacts: PathBuf,
    /// Friction coefficient (overrides the file's; default 0.5).
    #[arg(long)]
    friction: Option<f64>,
    /// Friction cone edges.
    #[arg(long, default_value_t = grasplab::quality::DEFAULT_EDGES)]
    edges: usize,
    /// Soft-finger contacts (torsional friction, as GraspIt uses for rubber pads).
    #[arg(long)]
    soft: bool,
    /// Also compute the 6-D hull volume (it needs the full hull, about as slow as scipy; epsilon
    /// alone needs only the facets near the origin). Without it the volume is null.
    #[arg(long)]
    volume: bool,
    /// Print {"epsilon", "volume", "force_closure", "reason"} as JSON (an array of them for a
    /// batch file).
    #[arg(long)]
    json: bool,
}

pub(crate) fn quality(args: QualityArgs) -> Result<()> {
    if args.edges < 3 {
        anyhow::bail!("--edges must be at least 3");
    }
    if args.friction.is_some_and(|f| !(f.is_finite() && f >= 0.0)) {
        anyhow::bail!("--friction must be non-negative and finite");
    }
    use grasplab::quality::Evaluated;
    let text = match grasplab::quality::evaluate_file_batch(
        &args.contacts,
        args.friction,
        args.edges,
        args.soft,
        args.volume,
    )? {
        Evaluated::One(q) if args.json => serde_json::to_string(&q)?,
        Evaluated::One(q) => q.line(),
        Evaluated::Many(list) if args.json => serde_json::to_string(&list)?,
        Evaluated::Many(list) => list
            .iter()
            .enumerate()
            .map(|(i, q)| format!("[{i}] {}", q.line()))
            .collect::<Vec<_>>()
            .join("\n"),
    };
    print_stdout(&format!("{text}\n"));
    Ok(())
}
