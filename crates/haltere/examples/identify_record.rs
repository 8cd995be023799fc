//! Identify a model from a recorded run: a heave record of a known first-order model
//! (w' = Z_w w + Z_Phi Phi) under a log sweep, with measurement noise, written as CSV;
//! the frequency-domain fit recovers Z_w and Z_Phi with their Cramer-Rao bounds.
//!
//! `cargo run -p haltere --example identify_record`

use haltere::lti::StateSpace;
use haltere::pipeline::record::{RecordRequest, identify_record};
use haltere::sysid::signal::{Sweep, SweepLaw};
use haltere::sysid::sim::{Hold, simulate};

const STRUCTURE: &str = r#"
[data]
time = "t_s"
inputs = ["Phi"]
outputs = ["w"]
[band]
min_hz = 0.15
max_hz = 10.0
[model]
states = ["w"]
inputs = ["Phi"]
A = [["Zw"]]
B = [["Z_Phi"]]
start = { Zw = -2.0, Z_Phi = -8.0 }
"#;

fn main() -> anyhow::Result<()> {
    let (zw, zphi, fs_hz) = (-4.862, -17.1941, 100.0);
    let truth = StateSpace::new(
        faer::mat![[zw]],
        faer::mat![[zphi]],
        vec!["w".into()],
        vec!["Phi".into()],
    )?;
    let mut u = vec![0.0; 500];
    u.extend(
        Sweep {
            f0_hz: 0.1,
            f1_hz: 12.0,
            duration_s: 50.0,
            amplitude: 0.1,
            fade_s: 1.0,
            law: SweepLaw::Log,
        }
        .sample(fs_hz)?,
    );
    u.extend(vec![0.0; 500]);
    let y = simulate(&truth, &[u.clone()], 1.0 / fs_hz, Hold::Linear, &[])?;
    // white measurement noise, sd 0.02 m/s, from a fixed linear congruential generator
    let mut state: u64 = 17;
    let mut csv = String::from("t_s,Phi,w\n");
    for (k, (ui, yi)) in u.iter().zip(&y[0]).enumerate() {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let e = ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02 * 12f64.sqrt();
        csv += &format!("{},{ui},{}\n", k as f64 / fs_hz, yi + e);
    }
    let dir = std::env::temp_dir().join(format!("haltere-example-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (data, structure) = (dir.join("run.csv"), dir.join("structure.toml"));
    std::fs::write(&data, csv)?;
    std::fs::write(&structure, STRUCTURE)?;
    let out = identify_record(&RecordRequest {
        data,
        structure,
        ..Default::default()
    })?;
    print!("{}", out.parameter_table());
    println!("truth: Zw = {zw}, Z_Phi = {zphi}");
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
