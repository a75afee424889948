//! The `grasplab` command line: parsing and wiring only (see [`cli`]).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
