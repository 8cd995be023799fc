//! The `haltere` command: turns a flapping-wing vehicle description into trimmed,
//! linearized, simulated and identified flight-dynamics models.

mod cmd;
mod output;
mod published;
mod studies;

use clap::{Parser, Subcommand};

/// Control-oriented flight dynamics models of flapping-wing insects and micro air vehicles.
#[derive(Parser)]
#[command(name = "haltere", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// One subcommand per step of the data flow; each lives in its own module under `cmd/`,
/// exposing `Args` (clap) and `run(&Args) -> anyhow::Result<()>`.
#[derive(Subcommand)]
enum Command {
    /// Hover or level-flight trim of a vehicle: inputs, attitude and residuals.
    Trim(cmd::trim::Args),
    /// Stroke-averaged linear model (A, B) about trim, written as a model file.
    Linearize(cmd::linearize::Args),
    /// Modes, margins and bandwidth of every input/output pair, and controllability.
    Analyze(cmd::analyze::Args),
    /// Controllability gramian measures of a choice of inputs.
    Reach(cmd::reach::Args),
    /// Every study of the dissertation: index.html, results.json and figures in one folder.
    Reproduce(cmd::reproduce::Args),
    /// One study of the dissertation, by name or file.
    Study(cmd::study::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Trim(args) => cmd::trim::run(&args),
        Command::Linearize(args) => cmd::linearize::run(&args),
        Command::Analyze(args) => cmd::analyze::run(&args),
        Command::Reach(args) => cmd::reach::run(&args),
        Command::Reproduce(args) => cmd::reproduce::run(&args),
        Command::Study(args) => cmd::study::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
