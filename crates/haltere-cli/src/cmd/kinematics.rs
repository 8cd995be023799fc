//! `haltere kinematics fit`: wingbeat segmentation, time-synchronous averaging and fits of
//! the kinematic programs to digitized angles, printed, and written with `--toml` as the
//! `[kinematics]` table of a vehicle file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;
use haltere::bridge::{fit_kinematics, vehicle_block};
use haltere::digitize::curve_fit::ProgramKind;
use haltere::digitize::pipeline::read_angles_csv;
use haltere::flight::Vehicle;

/// Arguments of `haltere kinematics`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    sub: Sub,
}

#[derive(Subcommand)]
enum Sub {
    /// Average wingbeats and fit kinematic programs to an angles CSV.
    Fit(FitArgs),
}

#[derive(clap::Args)]
struct FitArgs {
    /// Angles CSV written by `haltere digitize`.
    #[arg(long)]
    angles: PathBuf,
    /// Program for stroke (sinusoid, eq2.2) or pitch (tanh, eq2.3); the other angle keeps
    /// its default (stroke eq2.2, pitch tanh). Deviation is fitted with a sinusoid.
    /// `fourier` fits Fourier series of `--order` to stroke, pitch and deviation and needs
    /// `--toml`.
    #[arg(long)]
    program: Option<String>,
    /// Order of the Fourier series of `--program fourier`.
    #[arg(long, default_value_t = 5)]
    order: usize,
    /// Phase bins per wingbeat.
    #[arg(long, default_value_t = 64)]
    bins: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Also write the fitted kinematics as a vehicle file's `[kinematics]` table here.
    #[arg(long)]
    toml: Option<PathBuf>,
    /// Vehicle (embedded name or path) whose allowed ranges the `--toml` block must meet
    /// and which supplies what the angles cannot measure (the stroke-plane inclination).
    #[arg(long, default_value = "drosophila-male")]
    vehicle: String,
    /// Wing whose fits go into the `--toml` block (a vehicle's nominal kinematics are
    /// symmetric): right or left.
    #[arg(long, value_enum, default_value_t = Wing::Right)]
    wing: Wing,
    /// Overwrite the `--toml` file if it exists.
    #[arg(long)]
    force: bool,
}

/// A wing, in the order of the digitizer's angle columns.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Wing {
    Right,
    Left,
}

/// Runs `haltere kinematics`.
pub fn run(args: &Args) -> Result<()> {
    let Sub::Fit(a) = &args.sub;
    let text = std::fs::read_to_string(&a.angles)
        .with_context(|| format!("reading {}", a.angles.display()))?;
    let rec = read_angles_csv(&text).with_context(|| format!("{}", a.angles.display()))?;
    if a.program.as_deref() == Some("fourier") {
        let Some(path) = &a.toml else {
            anyhow::bail!(
                "--program fourier writes a vehicle [kinematics] table: give --toml FILE"
            );
        };
        let base = Vehicle::load(&a.vehicle)?;
        let text =
            haltere::bridge::fourier_block(&base.spec, &rec, a.order, a.bins, a.wing as usize)
                .with_context(|| format!("{}", a.angles.display()))?;
        print!("{text}");
        crate::output::write_new_file(path, &text, a.force)?;
        eprintln!("wrote {}", path.display());
        return Ok(());
    }
    let (mut stroke_kind, mut pitch_kind) = (ProgramKind::Eq22, ProgramKind::Tanh);
    if let Some(p) = &a.program {
        match ProgramKind::parse(p)? {
            k @ (ProgramKind::Sinusoid | ProgramKind::Eq22) => stroke_kind = k,
            k => pitch_kind = k,
        }
    }
    let block = fit_kinematics(&rec, stroke_kind, pitch_kind, a.bins)
        .with_context(|| format!("{}", a.angles.display()))?;
    if a.json {
        println!("{}", haltere::to_json_pretty(&block)?);
    } else {
        println!(
            "wingbeat frequency {:.2} Hz over {} beats",
            block.freq_hz, block.beats
        );
        for w in &block.wings {
            for f in &w.fits {
                println!(
                    "{} {}: {:?}  R^2 = {:.4}",
                    w.wing,
                    f.angle,
                    f.fit.program.kind(),
                    f.fit.r_squared
                );
                for ((n, v), s) in f
                    .parameters
                    .iter()
                    .zip(f.fit.program.params())
                    .zip(&f.fit.std_errors)
                {
                    println!("    {n:<14} {v:12.5} +- {s:.5}");
                }
            }
        }
    }
    // after the fits are shown, so that an out-of-range fit is seen along with the error
    if let Some(path) = &a.toml {
        let k = a.wing as usize;
        let base = Vehicle::load(&a.vehicle)?;
        let [stroke, _, pitch] = [0, 1, 2].map(|i| &block.wings[k].fits[i].fit);
        let text = vehicle_block(&base.spec, block.freq_hz, stroke, pitch)
            .with_context(|| format!("{:?} wing fits as kinematics of {}", a.wing, base.source))?;
        crate::output::write_new_file(path, &text, a.force)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
