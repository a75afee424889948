//! `grasplab profile draft`: a first hand profile from a URDF.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Subcommand;

use grasplab::model::draft::draft_profile;
use grasplab::model::mesh::SearchPath;
use grasplab::model::profile::ProfileFile;
use grasplab::model::urdf::Kinematics;
use grasplab::report::print_stdout;

#[derive(clap::Args)]
pub(crate) struct ProfileArgs {
    #[command(subcommand)]
    command: ProfileCommand,
}

#[derive(Subcommand)]
enum ProfileCommand {
    /// Draft a profile from the URDF's kinematic tree and collision geometry: fingers as chains
    /// from the palm to each leaf, each joint's closing direction, pre-shape joints, the palm
    /// frame, tactile pads on the distal and middle links and the palm; comments say what was
    /// guessed. Check it, then `grasplab run --hand URDF --profile FILE`.
    Draft(DraftArgs),
}

#[derive(clap::Args)]
struct DraftArgs {
    /// The URDF file.
    urdf: PathBuf,
    /// Draft the hand under this link (the hand of a whole-robot URDF).
    #[arg(long)]
    root_link: Option<String>,
    /// Folder searched for `package://` URIs (repeatable).
    #[arg(long)]
    package_path: Vec<PathBuf>,
    /// Write the profile here (default: standard output). An existing file is kept unless
    /// --force.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing --out file.
    #[arg(long)]
    force: bool,
}

pub(crate) fn profile(args: ProfileArgs) -> Result<()> {
    match args.command {
        ProfileCommand::Draft(a) => draft(a),
    }
}

fn draft(a: DraftArgs) -> Result<()> {
    if let Some(out) = &a.out
        && out.exists()
        && !a.force
    {
        bail!("{} exists; pass --force to replace it", out.display());
    }
    let text = std::fs::read_to_string(&a.urdf).with_context(|| format!("cannot read {}", a.urdf.display()))?;
    let search = SearchPath {
        package_dirs: a.package_path.clone(),
    };
    let parse = || Kinematics::parse(&text, &a.urdf, a.root_link.as_deref(), &search);
    let profile_text = draft_profile(&parse()?, &a.urdf, a.root_link.as_deref())?;
    // The draft must load as any profile does: parse it and build the hand with it.
    let name = a.out.clone().unwrap_or_else(|| PathBuf::from("draft.profile.toml"));
    let file = ProfileFile::parse(&profile_text, &name).context("the drafted profile does not parse (a bug)")?;
    let hand = parse()?
        .into_hand(&file, &name, &a.urdf)
        .context("the drafted profile does not load with its URDF (a bug)")?;
    let closing = hand
        .actuators
        .iter()
        .filter(|x| x.role == grasplab::model::hand::ActuatorRole::Close)
        .count();
    let taxels: usize = hand.pads.iter().map(|p| p.taxel_count()).sum();
    let summary = format!(
        "drafted '{}': {} actuators ({} closing, {} pre-shape), {} pads, {} taxels",
        hand.name,
        hand.actuators.len(),
        closing,
        hand.actuators.len() - closing,
        hand.pads.len(),
        taxels
    );
    match &a.out {
        Some(out) => {
            std::fs::write(out, &profile_text).with_context(|| format!("cannot write {}", out.display()))?;
            eprintln!("{summary}; written to {}", out.display());
        }
        None => {
            print_stdout(&profile_text);
            eprintln!("{summary}");
        }
    }
    Ok(())
}
