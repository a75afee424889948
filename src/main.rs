//! The `grasplab` command line: parsing and wiring only.

mod adjust_cli;
mod cli;
mod db_cli;
mod defaults_cli;
mod episode_cli;
mod render_cli;
mod stability_cli;
mod view_cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
