//! The `grasplab` command line, one file per command group: parsing, wiring and printing. The
//! work happens in the library.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// `println!` into a String: output is written once at the end, and a closed pipe
/// (`grasplab objects | head`) is not a panic.
macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

mod adjust;
mod bench;
mod catalog;
mod db;
mod profile;
mod quality;
mod render;
mod run;
mod scene;
mod stability;
mod view;

/// GraspLab: robot hands from URDF grasp objects in a Rapier world, many trials at once.
#[derive(Parser)]
#[command(name = "grasplab", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run grasp trials (approach, close, lift, hold) and report how many held the object.
    Run(run::RunArgs),
    /// Run a trial headless to a moment and draw it into a PNG (needs the `render` feature).
    Render(render::RenderArgs),
    /// Watch a trial in a window, pause, step, tune the scene and rerun it, save what was tuned
    /// as a scene (needs the `viewer` feature and a display).
    View(view::ViewArgs),
    /// List the built-in hands.
    Hands,
    /// List the built-in objects.
    Objects,
    /// Load a URDF (and its hand profile, if any) and report links, joints, DOFs, pads, mass.
    CheckUrdf(catalog::CheckArgs),
    /// Hand profiles: `draft` writes a first profile from a URDF.
    Profile(profile::ProfileArgs),
    /// Ferrari-Canny epsilon and volume of a grasp given as contacts in a JSON file.
    Quality(quality::QualityArgs),
    /// Continuous grasp stability: collect datasets, train the SVM, evaluate beside the paper.
    Stability(stability::StabilityArgs),
    /// Tactile experience database: build (planner), stats, export, merge, knn.
    Db(db::DbArgs),
    /// The main job without a name: grasping episodes on seven objects under pose uncertainty (planned
    /// grasps on objects that are not quite where the planner believed), comparing no
    /// adjustment, random adjustments, experience adjustments and experience adjustments with the
    /// stability estimator's early stop (builds and caches its database and model on first use).
    /// With a name, one measurement: `physics`, `quality`, `stability`, `knn`, `adjust`, ...
    Bench(bench::BenchArgs),
}

/// Entry point: errors are printed with their causes, and give exit code 1.
pub fn main() -> ExitCode {
    #[cfg(feature = "render")]
    quiet_runtime_dir();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Render(args) => render::render(args),
        Command::View(args) => view::view(args),
        Command::Hands => catalog::hands(),
        Command::Objects => catalog::objects(),
        Command::CheckUrdf(args) => catalog::check_urdf(args),
        Command::Profile(args) => profile::profile(args),
        Command::Quality(args) => quality::quality(args),
        Command::Stability(args) => stability::stability(args),
        Command::Db(args) => db::db(args),
        Command::Bench(args) => bench::bench(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Mesa's Vulkan driver probes Wayland, whose client library prints "XDG_RUNTIME_DIR is invalid
/// or not set" on every run where the variable is missing (headless machines, CI, `sudo`); no
/// window is opened through it (the viewer is X11), so a missing one is pointed at the temporary
/// folder, before any thread starts.
#[cfg(feature = "render")]
fn quiet_runtime_dir() {
    let usable = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if !usable {
        // SAFETY: called first thing in main, while this process has no other thread that could
        // read the environment concurrently.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
}
