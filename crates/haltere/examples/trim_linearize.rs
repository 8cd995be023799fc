//! Trim a vehicle in hover and linearize its stroke-averaged longitudinal dynamics.
//!
//! `cargo run -p haltere --example trim_linearize [VEHICLE]` (default drosophila-male).

use haltere::flight::Vehicle;
use haltere::flight::average::{AverageSettings, Averager};
use haltere::flight::linearize::{StateSet, linearize};
use haltere::flight::trim::{TrimRequest, trim};

fn main() -> anyhow::Result<()> {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "drosophila-male".into());
    let vehicle = Vehicle::load(&name)?;
    let avg = Averager::new(&vehicle, AverageSettings::default())?;
    let t = trim(&avg, &TrimRequest::for_vehicle(&vehicle, 0.0))?;
    println!("{name} hover trim:");
    for (key, value, unit) in t.rows() {
        println!("  {key:<22} {value:>12.5} {unit}");
    }
    let (model, _) = linearize(&avg, &t, StateSet::Longitudinal)?;
    println!("A (states {:?}):", model.states);
    for i in 0..model.n_states() {
        let row: Vec<String> = (0..model.n_states())
            .map(|j| format!("{:>11.4}", model.a[(i, j)]))
            .collect();
        println!("  {}", row.join(" "));
    }
    println!("poles:");
    for p in haltere::lti::modes::eigenvalues(&model.a)? {
        println!("  {:>10.4} {:+10.4}i", p.re, p.im);
    }
    Ok(())
}
