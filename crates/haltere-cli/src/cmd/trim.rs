//! `haltere trim`: the trimmed inputs, attitude and residuals of a vehicle.

use anyhow::Result;
use haltere::flight::average::Averager;

use super::flight_args::FlightArgs;
use crate::output::outln;

/// Arguments of `haltere trim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    flight: FlightArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `haltere trim`.
pub fn run(args: &Args) -> Result<()> {
    let mut o = String::new();
    let vehicle = args.flight.vehicle()?;
    let avg = Averager::new(&vehicle, args.flight.settings())?;
    let trim = args.flight.trim(&avg)?;
    if args.json {
        outln!(
            o,
            "{}",
            haltere::to_json_pretty(&haltere::json::trim(&vehicle, &trim))?
        );
        return crate::output::print(&o);
    }
    let cond = if trim.speed_m_s == 0.0 {
        "hover".to_string()
    } else {
        format!("level flight at {} m/s", trim.speed_m_s)
    };
    outln!(
        o,
        "{} — {cond} trim ({} Newton iterations)",
        vehicle.name(),
        trim.iterations
    );
    outln!(
        o,
        "solved: {}, {} and theta",
        trim.solved[0].name(),
        trim.solved[1].name()
    );
    outln!(o, "{:<10} {:>14} {:>12}", "input", "value", "");
    for (name, value, unit) in trim.rows() {
        if unit == "rad" {
            outln!(
                o,
                "{name:<10} {value:>14.6} {unit:<4} ({:.4} deg)",
                value.to_degrees()
            );
        } else {
            outln!(o, "{name:<10} {value:>14.6} {unit}");
        }
    }
    let f = trim.force_residual;
    let m = trim.moment_residual;
    outln!(
        o,
        "residual force / mg:      X {:+.2e}  Y {:+.2e}  Z {:+.2e}",
        f[0],
        f[1],
        f[2]
    );
    outln!(
        o,
        "residual moment / (mgR):  L {:+.2e}  M {:+.2e}  N {:+.2e}",
        m[0],
        m[1],
        m[2]
    );
    let l = trim.lift;
    outln!(
        o,
        "lift coefficient: needed {:.3} at the file's nominal kinematics; the pitch program \
         gives {:.3} at trim; Sane & Dickinson peak {:.3}",
        l.required_at_nominal,
        l.effective_at_trim,
        l.coefficient_peak
    );
    crate::output::print(&o)
}
