//! `haltere calibrate SPEC.toml`: fit numeric vehicle keys to published or measured numbers
//! of the trimmed, linearized vehicle, and write the calibrated vehicle file.

use std::path::PathBuf;

use anyhow::Result;
use haltere::calibrate::{Spec, calibrate, vehicle_text};

use crate::output::outln;

/// Arguments of `haltere calibrate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The calibration file: vehicle, [[free]] keys with bounds, [[target]] numbers.
    spec: PathBuf,
    /// Write the calibrated vehicle file here (refused if it exists, without --force).
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    force: bool,
    /// Print the result as JSON instead of tables.
    #[arg(long)]
    json: bool,
}

/// Runs `haltere calibrate`.
pub fn run(args: &Args) -> Result<()> {
    let spec = Spec::load(&args.spec)?;
    eprintln!(
        "calibrating {} keys of {} to {} targets",
        spec.free.len(),
        spec.vehicle,
        spec.target.len()
    );
    let c = calibrate(&spec, &|n| eprintln!("  {n} model evaluations"))?;
    let mut o = String::new();
    if args.json {
        outln!(o, "{}", haltere::to_json_pretty(&c)?);
    } else {
        outln!(
            o,
            "{}: cost {:.6} -> {:.6} ({} evaluations); sensitivity rank {} of {}, condition {:.3e}",
            c.vehicle,
            c.cost_start,
            c.cost,
            c.evaluations,
            c.rank,
            c.parameters.len(),
            c.condition
        );
        outln!(
            o,
            "{:<44} {:>13} {:>13} {:>9}  bounds",
            "key",
            "start",
            "calibrated",
            "CR %"
        );
        for p in &c.parameters {
            let note = if !p.identifiable {
                "  UNIDENTIFIABLE: fixed at its start"
            } else if p.at_bound {
                "  at a bound"
            } else {
                ""
            };
            outln!(
                o,
                "{:<44} {:>13.5e} {:>13.5e} {:>9.2}  [{:e}, {:e}]{note}",
                p.key,
                p.start,
                p.value,
                p.cr_percent,
                p.bounds[0],
                p.bounds[1]
            );
        }
        for (a, b, r) in &c.high_correlations {
            outln!(o, "correlated: {a} and {b}, {r:+.3}");
        }
        outln!(
            o,
            "{:<24} {:>13} {:>13} {:>13} {:>10}  source",
            "target",
            "value",
            "start",
            "calibrated",
            "resid/sig"
        );
        for r in &c.residuals {
            outln!(
                o,
                "{:<24} {:>13.5e} {:>13.5e} {:>13.5e} {:>10.3}  {}",
                r.name,
                r.value,
                r.start_model,
                r.model,
                r.normalized,
                r.source
            );
        }
    }
    if let Some(path) = &args.output {
        let command = format!("haltere calibrate {}", args.spec.display());
        let text = c.rewrite(&vehicle_text(&spec.vehicle)?, &command)?;
        haltere::io::write_new_file(path, &text, args.force)?;
        eprintln!("wrote {}", path.display());
    }
    crate::output::print(&o)
}
