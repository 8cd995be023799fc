//! `haltere simulate`: a time history of the within-stroke model, with the haltere loop, the
//! hold loop and the excitations of an input file.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use haltere_flight::average::Averager;
use haltere_flight::haltere::{HaltereAxes, HaltereFeedback};
use haltere_flight::hold::{HoldBandwidths, HoldController};
use haltere_flight::input::InputFile;
use haltere_flight::linearize::{jacobians, trim_json};
use haltere_flight::sim::from_vec;
use haltere_flight::sim::{
    DEFAULT_STEPS_PER_WINGBEAT, Limits, RunSpec, SimError, SimSettings, Simulator,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nalgebra::Vector3;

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

fn axes(names: &[String]) -> Result<HaltereAxes> {
    let mut a = HaltereAxes::NONE;
    for n in names {
        match n.trim() {
            "pitch" => a.pitch = true,
            "roll" => a.roll = true,
            "yaw" => a.yaw = true,
            other => anyhow::bail!("--haltere-axes: unknown axis {other:?} (pitch, roll, yaw)"),
        }
    }
    Ok(a)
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
    let avg = Averager::new(&vehicle, args.flight.settings())?;
    let trim = args.flight.trim(&avg)?;
    let (input_file, input_text) = match &args.input {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            (
                InputFile::from_toml_str(&text, &p.display().to_string())?,
                Some(text),
            )
        }
        None => (InputFile::default(), None),
    };
    let base_dir = args
        .input
        .as_ref()
        .and_then(|p| p.parent())
        .unwrap_or(Path::new("."));
    let excitations = input_file.excitations(base_dir)?;
    let settings = SimSettings {
        steps_per_wingbeat: args.steps_per_wingbeat,
        blade_elements: args.flight.blade_elements,
        aero: args.flight.settings().aero,
        record_every: args.record_every,
        limits: Limits {
            advance_ratio: (trim.speed_m_s == 0.0).then_some(0.1),
            ..Default::default()
        },
        ..Default::default()
    };
    let sim = Simulator::new(&vehicle, settings)?;
    let v_trim = Vector3::new(trim.velocity_m_s[0], 0.0, trim.velocity_m_s[2]);
    let x_trim = crate::studies::trim_state(&trim);
    let start = sim.mean_matched_start(&x_trim, &trim.inputs);
    let haltere_axes = axes(&args.haltere_axes)?;
    let haltere = (args.haltere == Switch::On)
        .then(|| HaltereFeedback::new(&vehicle.spec.haltere, haltere_axes));
    let hold = if args.hold == Switch::On {
        let jac = jacobians(&avg, &trim)?;
        Some(HoldController::design(
            &vehicle,
            &trim,
            &jac,
            HoldBandwidths::default(),
            &start,
        ))
    } else {
        None
    };
    let hold_json = serde_json::to_value(&hold)?;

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
    let result = sim.run(
        RunSpec {
            initial: from_vec(&start),
            base_inputs: trim.inputs,
            trim_velocity_m_s: v_trim,
            excitations: &excitations,
            haltere,
            hold,
            duration_s: args.duration,
        },
        |t| {
            if !shown && began.elapsed().as_secs_f64() > 1.0 {
                bar.set_draw_target(ProgressDrawTarget::stderr());
                shown = true;
            }
            bar.set_position((t * 1000.0) as u64);
            !stop.load(Ordering::SeqCst)
        },
    );
    bar.finish_and_clear();
    let wall = began.elapsed().as_secs_f64();
    let (record, stop_reason, failure) = match result {
        Ok(r) if r.complete => (r, "completed".to_string(), None),
        Ok(r) => (r, "interrupted (Ctrl-C)".to_string(), None),
        Err(SimError::Diverged(d)) => {
            let msg = SimError::Diverged(d.clone()).to_string();
            (d.record, format!("diverged: {msg}"), Some(msg))
        }
        Err(e) => return Err(e.into()),
    };
    let meta = serde_json::json!({
        "vehicle": vehicle.name(),
        "vehicle_source": vehicle.source,
        "vehicle_file": vehicle.spec,
        "trim": trim_json(&trim),
        "input_file": args.input.as_ref().map(|p| p.display().to_string()),
        "input_text": input_text,
        "inputs": input_file,
        "integrator": "classical Runge-Kutta 4, fixed step locked to the wingbeat",
        "steps_per_wingbeat": settings.steps_per_wingbeat,
        "blade_elements": settings.blade_elements,
        "aero": settings.aero,
        "limits": settings.limits,
        "record_every": settings.record_every,
        "start": "trim state shifted so that the first stroke's mean is the trim",
        "haltere": if args.haltere == Switch::On {
            serde_json::json!({"axes": haltere_axes, "spec": vehicle.spec.haltere})
        } else {
            serde_json::Value::Null
        },
        "hold": hold_json,
        "seed": serde_json::Value::Null,
        "seed_note": "no random inputs: the run is deterministic",
        "version": env!("CARGO_PKG_VERSION"),
        "duration_s": args.duration,
        "wingbeats": record.strokes.len(),
        "simulated_s": record.t_s.last().copied().unwrap_or(0.0),
        "wall_time_s": wall,
        "complete": record.complete,
        "stop": stop_reason,
        "columns": record.csv_headers(),
    });
    write_new_file(&args.output, &record.to_csv(), args.force)?;
    write_new_file(
        &json_path,
        &serde_json::to_string_pretty(&meta)?,
        args.force,
    )?;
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
