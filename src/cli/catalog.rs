//! `grasplab hands`, `objects` and `check-urdf`: what is built in, and what a URDF holds.

use std::path::PathBuf;

use anyhow::{Context, Result};

use grasplab::model::builtin::{self, HANDS};
use grasplab::model::mesh::SearchPath;
use grasplab::model::profile::ProfileFile;
use grasplab::model::scene::ObjectSpec;
use grasplab::model::urdf::Kinematics;
use grasplab::report::print_stdout;

#[derive(clap::Args)]
pub(crate) struct CheckArgs {
    /// The URDF file.
    file: PathBuf,
    /// Hand profile (default: FILE.profile.toml beside it, when present).
    #[arg(long)]
    profile: Option<PathBuf>,
    /// Load only the sub-tree under this link.
    #[arg(long)]
    root_link: Option<String>,
    /// Folder searched for `package://` URIs (repeatable).
    #[arg(long)]
    package_path: Vec<PathBuf>,
}

pub(crate) fn hands() -> Result<()> {
    let mut out = String::new();
    outln!(
        out,
        "{:<14}{:>5}{:>8}{:>8}{:>9}  description",
        "name",
        "dofs",
        "joints",
        "taxels",
        "mass kg"
    );
    for h in HANDS {
        let hand = builtin::builtin_hand(h.name)?;
        let taxels: usize = hand.pads.iter().map(|p| p.taxel_count()).sum();
        outln!(
            out,
            "{:<14}{:>5}{:>8}{:>8}{:>9.3}  {}",
            hand.name,
            hand.actuated_dofs(),
            hand.joints.len(),
            taxels,
            hand.total_mass(),
            hand.description
        );
    }
    print_stdout(&out);
    Ok(())
}

pub(crate) fn objects() -> Result<()> {
    let mut out = String::new();
    outln!(
        out,
        "{:<16}{:>9}{:>12}{:>11}{:>8}",
        "name",
        "mass kg",
        "max radius",
        "height",
        "parts"
    );
    for name in builtin::object_names() {
        let o = builtin::resolve_object(&ObjectSpec {
            name: name.clone(),
            ..ObjectSpec::default()
        })?;
        outln!(
            out,
            "{:<16}{:>9.3}{:>12.4}{:>11.4}{:>8}",
            name,
            o.mass(),
            o.max_radius,
            o.height(),
            o.parts.len()
        );
    }
    print_stdout(&out);
    Ok(())
}

pub(crate) fn check_urdf(args: CheckArgs) -> Result<()> {
    let mut out = String::new();
    let text = std::fs::read_to_string(&args.file).with_context(|| format!("cannot read {}", args.file.display()))?;
    let profile_path = args.profile.clone().or_else(|| {
        let p = builtin::default_profile_path(&args.file);
        p.is_file().then_some(p)
    });
    let profile = profile_path.as_ref().map(|p| ProfileFile::load(p)).transpose()?;
    let root = args
        .root_link
        .clone()
        .or_else(|| profile.as_ref().and_then(|p| p.root_link.clone()));
    let search = SearchPath {
        package_dirs: args.package_path.clone(),
    };
    let kin = Kinematics::parse(&text, &args.file, root.as_deref(), &search)?;
    // A visual that cannot be drawn is a warning: headless runs draw nothing, and the renderer
    // draws the link's collision shapes instead.
    let visual_problems = kin.visual_problems();
    outln!(out, "robot '{}' from {}", kin.robot_name(), args.file.display());
    outln!(out, "links: {}", kin.links().len());
    for (i, l) in kin.links().iter().enumerate() {
        // The mass the simulation uses: the link's own, or for a body none of whose links has an
        // <inertial>, the default its first link is given.
        let body = &kin.bodies()[l.body];
        let first = kin.links().iter().position(|x| x.body == l.body) == Some(i);
        let given_none = kin.links().iter().filter(|x| x.body == l.body).all(|x| x.mass <= 0.0);
        let used = if given_none {
            if first { body.mass_properties.mass() } else { 0.0 }
        } else {
            l.mass
        };
        let note = if given_none && first {
            " (no <inertial> on its body: the default)"
        } else {
            ""
        };
        outln!(out, "  {:<32} body {:<3} mass {:.4} kg{note}", l.name, l.body, used);
    }
    outln!(out, "movable joints: {}", kin.joints().len());
    for j in kin.joints() {
        let lim = j
            .limits
            .map(|[a, b]| format!("[{a:.4}, {b:.4}]"))
            .unwrap_or_else(|| "none".into());
        let mimic = j
            .mimic
            .map(|m| {
                format!(
                    "  mimics {} x{} {:+}",
                    kin.joints()[m.leader].name,
                    m.multiplier,
                    m.offset
                )
            })
            .unwrap_or_default();
        outln!(
            out,
            "  {:<32} {:<10} axis [{:.3}, {:.3}, {:.3}] limits {}{}",
            j.name,
            format!("{:?}", j.kind).to_lowercase(),
            j.axis.x,
            j.axis.y,
            j.axis.z,
            lim,
            mimic
        );
    }
    outln!(out, "fixed joints: {}", kin.fixed_joints().len());
    for f in kin.fixed_joints() {
        outln!(out, "  {f}");
    }
    let colliders: usize = kin.bodies().iter().map(|b| b.colliders.len()).sum();
    let mass: f32 = kin.bodies().iter().map(|b| b.mass_properties.mass()).sum();
    outln!(
        out,
        "bodies: {} (after merging fixed joints), colliders: {}",
        kin.bodies().len(),
        colliders
    );
    let free = kin.joints().iter().filter(|j| j.mimic.is_none()).count();
    outln!(out, "independent DOFs (not mimic): {free}");
    outln!(out, "total mass: {mass:.4} kg");
    for w in kin.warnings() {
        outln!(out, "warning: {w}");
    }
    for w in &visual_problems {
        outln!(out, "warning: {w} (drawn by the link's collision shapes instead)");
    }
    match (profile, profile_path) {
        (Some(p), Some(path)) => {
            let hand = kin.into_hand(&p, &path, &args.file)?;
            outln!(out, "profile {}: hand '{}'", path.display(), hand.name);
            outln!(out, "actuated DOFs: {}", hand.actuated_dofs());
            for a in &hand.actuators {
                let joints: Vec<&str> = a.joints.iter().map(|(j, _)| hand.joints[*j].name.as_str()).collect();
                outln!(
                    out,
                    "  {:<12} {:<9} torque {:<6} joints {}",
                    a.name,
                    format!("{:?}", a.role).to_lowercase(),
                    a.torque,
                    joints.join(", ")
                );
            }
            outln!(
                out,
                "pads: {} ({} taxels)",
                hand.pads.len(),
                hand.pads.iter().map(|p| p.taxel_count()).sum::<usize>()
            );
            for pad in &hand.pads {
                outln!(
                    out,
                    "  {:<12} on {:<24} {} x {} grid, {} taxels",
                    pad.name,
                    hand.links[pad.link].name,
                    pad.rows,
                    pad.cols,
                    pad.taxel_count()
                );
            }
        }
        _ => outln!(
            out,
            "no hand profile: actuators and pads not checked (give one with --profile)"
        ),
    }
    print_stdout(&out);
    Ok(())
}
