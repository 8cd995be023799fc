//! The `haltere` command: turns a flapping-wing vehicle description into trimmed,
//! linearized, simulated and identified flight-dynamics models.

mod cmd;
mod output;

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
    /// Identify a linear model from a recorded run (frequency-domain, CIFER cost).
    Identify(cmd::identify::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Identify(args) => cmd::identify::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
