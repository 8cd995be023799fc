//! `haltere kinematics fit`: wingbeat segmentation, time-synchronous averaging and fits of
//! the kinematic programs to digitized angles, printed as a kinematics block.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use haltere_digitize::curve_fit::{Fit, ProgramKind, fit};
use haltere_digitize::pipeline::read_angles_csv;
use haltere_digitize::tsa::{average, downward_crossings};
use serde::Serialize;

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
    #[arg(long)]
    program: Option<String>,
    /// Phase bins per wingbeat.
    #[arg(long, default_value_t = 64)]
    bins: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct AngleFit {
    angle: &'static str,
    fit: Fit,
    parameters: Vec<&'static str>,
}

#[derive(Serialize)]
struct WingFits {
    wing: &'static str,
    fits: Vec<AngleFit>,
}

#[derive(Serialize)]
struct Block {
    freq_hz: f64,
    beats: usize,
    wings: Vec<WingFits>,
}

/// Runs `haltere kinematics`.
pub fn run(args: &Args) -> Result<()> {
    let Sub::Fit(a) = &args.sub;
    let text = std::fs::read_to_string(&a.angles)
        .with_context(|| format!("reading {}", a.angles.display()))?;
    let rec = read_angles_csv(&text)?;
    if rec.len() < 8 {
        bail!(
            "{} has {} frames; need several wingbeats",
            a.angles.display(),
            rec.len()
        );
    }
    let (mut stroke_kind, mut pitch_kind) = (ProgramKind::Eq22, ProgramKind::Tanh);
    if let Some(p) = &a.program {
        match ProgramKind::parse(p)? {
            k @ (ProgramKind::Sinusoid | ProgramKind::Eq22) => stroke_kind = k,
            k => pitch_kind = k,
        }
    }
    let t: Vec<f64> = rec.iter().map(|r| r.t_s).collect();
    let mut wings = Vec::new();
    let mut freq = 0.0;
    let mut beats = 0;
    for (k, name) in ["right", "left"].into_iter().enumerate() {
        let stroke: Vec<f64> = rec.iter().map(|r| r.wings[k].stroke_rad).collect();
        let dev: Vec<f64> = rec.iter().map(|r| r.wings[k].deviation_rad).collect();
        let pitch: Vec<f64> = rec.iter().map(|r| r.wings[k].pitch_rad).collect();
        let cuts = downward_crossings(&t, &stroke)?;
        let mut fits = Vec::new();
        for (angle, y, kind) in [
            ("stroke", &stroke, stroke_kind),
            ("deviation", &dev, ProgramKind::Sinusoid),
            ("pitch", &pitch, pitch_kind),
        ] {
            let avg = average(&t, y, &cuts, a.bins)?;
            freq = avg.freq_hz;
            beats = avg.beats;
            let f = fit(kind, &avg.absolute_phase_rad(), &avg.mean)?;
            fits.push(AngleFit {
                angle,
                fit: f,
                parameters: kind.names().to_vec(),
            });
        }
        wings.push(WingFits { wing: name, fits });
    }
    let block = Block {
        freq_hz: freq,
        beats,
        wings,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&block)?);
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
    Ok(())
}
