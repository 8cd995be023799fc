//! Fly a stroke-offset frequency sweep through the within-stroke simulator, haltere and
//! hold loops closed, and print the pitch-rate response stroke by stroke.
//!
//! `cargo run -p haltere --example simulate_sweep`

use haltere::flight::Vehicle;
use haltere::flight::input::InputFile;
use haltere::pipeline::simulate::{SimulateRequest, simulate};

const INPUT: &str = r#"
units = "deg"
[[signal]]
kind = "chirp"
channel = "phi_off"
amplitude = 0.05
duration_s = 0.3
f0_hz = 2.0
f1_hz = 30.0
sweep = "log"
"#;

fn main() -> anyhow::Result<()> {
    let vehicle = Vehicle::load("drosophila-male")?;
    let request = SimulateRequest {
        input: Some(InputFile::from_toml_str(INPUT, "example")?),
        duration_s: 0.3,
        ..Default::default()
    };
    let run = simulate(&vehicle, &request, |_| true)?;
    println!(
        "{} wingbeats, {:.3} s simulated in {:.3} s wall time ({})",
        run.description.wingbeats,
        run.description.simulated_s,
        run.description.wall_time_s,
        run.description.stop
    );
    let q = run
        .record
        .csv_headers()
        .iter()
        .position(|h| h == "q_radps")
        .expect("the record has a pitch-rate column")
        - 1;
    let peak = run
        .record
        .states
        .iter()
        .map(|x| x[q].abs())
        .fold(0.0, f64::max);
    println!("peak |q| = {peak:.4} rad/s (within-stroke samples: the wingbeat ripple included)");
    Ok(())
}
