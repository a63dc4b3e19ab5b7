//! The `persp` command line. One subcommand per module; [`run`] parses and dispatches, so the
//! cargo binary and the Python console script are the same program.

mod compare;
mod dataset;
mod demo;
mod demo_scene;
mod info;
mod label;
mod output;
mod render;

use clap::{Parser, Subcommand};

/// persp: an exact, fast software rasterizer with perspective-correct interpolation.
#[derive(Parser)]
#[command(name = "persp", version, about = "persp: an exact, fast software rasterizer with perspective-correct interpolation.", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// The command is parsed once per run, so the size of its largest variant costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    Demo(demo::Args),
    Render(render::Args),
    Info(info::Args),
    Compare(compare::Args),
    Dataset(dataset::Args),
}

/// Runs the command line with `args` (program name first) and returns the process exit code.
/// Errors are printed as one line on stderr; nothing here panics on bad input.
pub fn run<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match cli.command {
        Command::Demo(args) => demo::run(args),
        Command::Render(args) => render::run(args),
        Command::Info(args) => info::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Dataset(args) => dataset::run(args),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("persp: error: {e:#}");
            1
        }
    }
}
