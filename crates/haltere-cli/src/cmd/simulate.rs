//! `haltere simulate`: a time history of the within-stroke model, with the haltere loop, the
//! hold loop and the excitations of an input file.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use haltere::flight::sim::DEFAULT_STEPS_PER_WINGBEAT;
use haltere::pipeline::simulate::{SimulateRequest, haltere_axes, simulate};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::flight_args::FlightArgs;
use crate::output::write_new_file;

/// On or off.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Switch {
    /// Closed.
    On,
    /// Open.
    Off,
}

/// Arguments of `haltere simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    flight: FlightArgs,
    /// Input file (TOML) of excitations; without it the trim inputs are held.
    #[arg(long)]
    input: Option<PathBuf>,
    /// Haltere rate feedback.
    #[arg(long, value_enum, default_value_t = Switch::On)]
    haltere: Switch,
    /// Haltere axes fed back (comma separated from pitch, roll, yaw).
    #[arg(long, value_delimiter = ',', default_value = "pitch,roll,yaw")]
    haltere_axes: Vec<String>,
    /// The low-gain hold loop (identification controller) keeping the vehicle near trim.
    #[arg(long, value_enum, default_value_t = Switch::On)]
    hold: Switch,
    /// Simulated time, s.
    #[arg(long, default_value_t = 1.0, value_parser = super::positive)]
    duration: f64,
    /// RK4 steps per wingstroke.
    #[arg(long, default_value_t = DEFAULT_STEPS_PER_WINGBEAT)]
    steps_per_wingbeat: usize,
    /// Record every n-th step.
    #[arg(long, default_value_t = 1)]
    record_every: usize,
    /// Also write the per-stroke averaged record here.
    #[arg(long)]
    strokes: Option<PathBuf>,
    /// The time history (CSV); the run description goes beside it with extension .json.
    #[arg(short = 'o', long)]
    output: PathBuf,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

/// Runs `haltere simulate`.
pub fn run(args: &Args) -> Result<()> {
    // Refuse before simulating, not after, when an output exists and --force is not given.
    let json_path = args.output.with_extension("json");
    if !args.force {
        for p in [Some(&args.output), Some(&json_path), args.strokes.as_ref()]
            .into_iter()
            .flatten()
        {
            anyhow::ensure!(
                !p.exists(),
                "{} already exists; pass --force to overwrite it",
                p.display()
            );
        }
    }
    let vehicle = args.flight.vehicle()?;
    let mut request = SimulateRequest {
        average: args.flight.settings(),
        trim: Some(args.flight.trim_request(&vehicle)),
        haltere: (args.haltere == Switch::On)
            .then(|| haltere_axes(&args.haltere_axes))
            .transpose()
            .context("--haltere-axes")?,
        hold: args.hold == Switch::On,
        duration_s: args.duration,
        steps_per_wingbeat: args.steps_per_wingbeat,
        record_every: args.record_every,
        ..Default::default()
    };
    if let Some(p) = &args.input {
        request.read_input_file(p)?;
    }

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second handler cannot be installed in one process; the run then simply cannot be
        // interrupted cleanly, which is not worth failing for.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let bar = ProgressBar::with_draw_target(
        Some((args.duration * 1000.0).ceil() as u64),
        ProgressDrawTarget::hidden(),
    );
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} ms simulated, eta {eta}")
            .expect("a valid template"),
    );
    let began = Instant::now();
    let mut shown = false;
    let run = simulate(&vehicle, &request, |t| {
        if !shown && began.elapsed().as_secs_f64() > 1.0 {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            shown = true;
        }
        bar.set_position((t * 1000.0) as u64);
        !stop.load(Ordering::SeqCst)
    })?;
    bar.finish_and_clear();
    let mut description = run.description;
    if description.stop == "interrupted" {
        description.stop = "interrupted (Ctrl-C)".into();
    }
    let (record, failure, wall, stop_reason) = (
        run.record,
        run.divergence,
        description.wall_time_s,
        description.stop.clone(),
    );
    let meta = &description;
    write_new_file(&args.output, &record.to_csv(), args.force)?;
    write_new_file(&json_path, &haltere::to_json_pretty(meta)?, args.force)?;
    if let Some(p) = &args.strokes {
        write_new_file(p, &record.strokes_csv(), args.force)?;
    }
    eprintln!(
        "{} wingbeats ({:.3} s simulated) in {wall:.2} s; {stop_reason}; wrote {} and {}",
        record.strokes.len(),
        record.t_s.last().copied().unwrap_or(0.0),
        args.output.display(),
        json_path.display()
    );
    match failure {
        Some(msg) => Err(anyhow::anyhow!(msg)),
        None => Ok(()),
    }
}
