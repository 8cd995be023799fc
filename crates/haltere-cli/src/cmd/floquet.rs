//! `haltere floquet`: how good wingstroke averaging is for a vehicle, from the Floquet
//! multipliers of the within-stroke model's periodic orbit at hover trim beside exp(lambda T)
//! of the averaged linear model.

use anyhow::Result;
use haltere::flight::average::Averager;
use haltere::flight::floquet::floquet;
use haltere::flight::linearize::jacobians;
use haltere::flight::sim::{DEFAULT_STEPS_PER_WINGBEAT, SimSettings, Simulator};

use super::flight_args::FlightArgs;

/// Arguments of `haltere floquet`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    flight: FlightArgs,
    /// RK4 steps per wingstroke of the within-stroke model.
    #[arg(long, default_value_t = DEFAULT_STEPS_PER_WINGBEAT)]
    steps_per_wingbeat: usize,
    /// Print JSON (`multipliers` and `averaged` as [[re, im], ...]) instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `haltere floquet`.
pub fn run(args: &Args) -> Result<()> {
    let vehicle = args.flight.vehicle()?;
    let avg = Averager::new(&vehicle, args.flight.settings())?;
    let trim = args.flight.trim(&avg)?;
    let jac = jacobians(&avg, &trim)?;
    let sim = Simulator::new(
        &vehicle,
        SimSettings {
            steps_per_wingbeat: args.steps_per_wingbeat,
            blade_elements: args.flight.blade_elements,
            aero: args.flight.settings().aero,
            ..Default::default()
        },
    )?;
    let fl = floquet(&sim, &trim, &jac)?;
    if args.json {
        let obj = haltere::json::floquet(
            &vehicle,
            &fl,
            args.steps_per_wingbeat,
            args.flight.blade_elements,
        );
        println!("{}", haltere::to_json_pretty(&obj)?);
        return Ok(());
    }
    println!(
        "{} — Floquet multipliers of the periodic orbit at hover trim (T = {:.4} ms, {} Newton \
         iterations, residual {:.1e})",
        vehicle.name(),
        fl.period_s * 1e3,
        fl.iterations,
        fl.residual
    );
    println!(
        "{:<13} {:>24} {:>24} {:>22} {:>10} {:>10}",
        "block",
        "multiplier mu",
        "averaged exp(lambda T)",
        "lambda (1/s)",
        "|diff|",
        "|diff|/|1-e|"
    );
    for k in 0..fl.multipliers.len() {
        let (m, a, l) = (
            fl.multipliers[k],
            fl.averaged[k],
            fl.averaged_eigenvalues[k],
        );
        let step = (1.0 - a[0]).hypot(a[1]);
        println!(
            "{:<13} {:>11.6} {:+10.6}i {:>11.6} {:+10.6}i {:>9.3} {:+10.3}i {:>10.2e} {:>10.3}",
            fl.modes[k],
            m[0],
            m[1],
            a[0],
            a[1],
            l[0],
            l[1],
            fl.difference[k],
            fl.difference[k] / step
        );
    }
    println!(
        "|diff|/|1-e|: the multiplier's error as a fraction of the averaged model's per-stroke \
         change; small means averaging holds for that mode."
    );
    Ok(())
}
