//! Shared helpers for identification tests: published models, sweep records, structures.

#![allow(dead_code)] // each test file uses a different subset

use std::collections::BTreeMap;

use faer::Mat;
use haltere_lti::StateSpace;
use haltere_sysid::identify::Record;
use haltere_sysid::signal::{Sweep, SweepLaw, decimate};
use haltere_sysid::sim::{Hold, simulate};
use haltere_sysid::structure::{RawEntry, RawStructure, Structure};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// `[section]` of the published reference numbers (the repository's `reference/published.toml`).
pub fn published(section: &str) -> toml::Table {
    let text = include_str!("../../../../reference/published.toml");
    let all: toml::Table = text.parse().expect("published.toml is valid TOML");
    all.get(section)
        .and_then(|v| v.as_table())
        .unwrap_or_else(|| panic!("published.toml has no [{section}]"))
        .clone()
}

pub fn matrix(t: &toml::Table, key: &str) -> Vec<Vec<f64>> {
    t[key]
        .as_array()
        .expect("matrix rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|v| {
                    v.as_float()
                        .or(v.as_integer().map(|i| i as f64))
                        .expect("number")
                })
                .collect()
        })
        .collect()
}

pub fn names(t: &toml::Table, key: &str) -> Vec<String> {
    t[key]
        .as_array()
        .expect("names")
        .iter()
        .map(|v| v.as_str().expect("name").to_string())
        .collect()
}

pub fn model(a: &[Vec<f64>], b: &[Vec<f64>], states: &[String], inputs: &[String]) -> StateSpace {
    let am = Mat::from_fn(a.len(), a.len(), |i, j| a[i][j]);
    let bm = Mat::from_fn(b.len(), b[0].len(), |i, j| b[i][j]);
    StateSpace::new(am, bm, states.to_vec(), inputs.to_vec()).expect("published model is valid")
}

/// The structure with entries named in `free` (`("A"|"B", row, col, symbol)`) free and all
/// others fixed at the truth; starting values the truth scaled by `start_factor`.
pub fn structure(
    truth: &StateSpace,
    outputs: &[&str],
    free: &[(&str, usize, usize, &str)],
    start_factor: f64,
) -> Structure {
    let raw = |which: &str, m: &Mat<f64>| -> Vec<Vec<RawEntry>> {
        (0..m.nrows())
            .map(|i| {
                (0..m.ncols())
                    .map(|j| {
                        match free
                            .iter()
                            .find(|(w, r, c, _)| *w == which && *r == i && *c == j)
                        {
                            Some((_, _, _, s)) => RawEntry::Symbol(s.to_string()),
                            None => RawEntry::Number(m[(i, j)]),
                        }
                    })
                    .collect()
            })
            .collect()
    };
    let start: BTreeMap<String, f64> = free
        .iter()
        .map(|(w, r, c, s)| {
            let m = if *w == "A" { &truth.a } else { &truth.b };
            (s.to_string(), m[(*r, *c)] * start_factor)
        })
        .collect();
    Structure::from_raw(RawStructure {
        states: truth.states.clone(),
        inputs: truth.inputs.clone(),
        outputs: outputs.iter().map(|s| s.to_string()).collect(),
        a: (raw("A", &truth.a)),
        b: (raw("B", &truth.b)),
        start: start.clone(),
        ..Default::default()
    })
    .expect("test structure is valid")
}

/// Truth value of each free parameter.
pub fn truth_values(
    truth: &StateSpace,
    free: &[(&str, usize, usize, &str)],
) -> BTreeMap<String, f64> {
    free.iter()
        .map(|(w, r, c, s)| {
            let m = if *w == "A" { &truth.a } else { &truth.b };
            (s.to_string(), m[(*r, *c)])
        })
        .collect()
}

/// The nine free derivatives of Table 3.5 (Faruque 2011) in the hover longitudinal model;
/// the kinematic entries (-g, 1) and zeros stay fixed.
pub const LONGITUDINAL_FREE: [(&str, usize, usize, &str); 9] = [
    ("A", 0, 0, "Xu"),
    ("A", 1, 1, "Zw"),
    ("A", 2, 0, "Mu"),
    ("A", 2, 2, "Mq"),
    ("B", 0, 1, "X_beta"),
    ("B", 0, 2, "X_phioff"),
    ("B", 1, 0, "Z_Phi"),
    ("B", 2, 1, "M_beta"),
    ("B", 2, 2, "M_phioff"),
];

/// The published model `[section]` with keys `A`, `B`, `states`, `inputs`.
pub fn published_model(section: &str) -> StateSpace {
    let t = published(section);
    model(
        &matrix(&t, "A"),
        &matrix(&t, "B"),
        &names(&t, "states"),
        &names(&t, "inputs"),
    )
}

/// How to excite and measure: see [`sweep_record`].
pub struct SweepPlan {
    /// Sweep amplitude per input.
    pub amplitudes: Vec<f64>,
    /// Sweep start frequency.
    pub f0_hz: f64,
    /// Sweep end frequency.
    pub f1_hz: f64,
    /// Sweep length per input.
    pub sweep_s: f64,
    /// Quiet time after each sweep.
    pub settle_s: f64,
    /// Sample rate.
    pub fs_hz: f64,
    /// Noise standard deviation as a fraction of each output's RMS.
    pub noise_frac: f64,
    /// Noise seed.
    pub seed: u64,
}

/// Simulation rate over record rate in [`sweep_record`]: the interpolation droop is then
/// `sinc^2(f / (4 fs))`, under 0.2 % at the top of every test band.
pub const OVERSAMPLE: usize = 4;

/// One input at a time swept (log sweep `f0..f1` over `sweep_s` with 1 s fades, then
/// `settle_s` of zero before and after, so the lowest frequencies sit inside the analysis
/// windows rather than at the tapered record edge), the segments concatenated; outputs
/// plus white measurement noise of `noise_frac` times each output's RMS.
///
/// The model is simulated exactly for a linearly interpolated input at
/// [`OVERSAMPLE`] times `fs_hz`, and every channel, input and output alike, is then
/// decimated to `fs_hz` through the same anti-aliasing filter, as a data system would. At
/// `fs_hz` itself the interpolation would be part of the measured system: its sampled
/// response is `H(jw) sinc^2(f / fs)`, a 2.8 % droop at 14 Hz sampled at 150 Hz that
/// biased the identified derivatives by about 1 %.
pub fn sweep_record(truth: &StateSpace, outputs: &[&str], plan: &SweepPlan) -> Record {
    sweep_record_delayed(truth, outputs, plan, &[])
}

/// [`sweep_record`] with each input delayed by `delays_s` (one per input, or empty) before
/// it enters the model; the recorded inputs are the undelayed ones. A delay that is a
/// whole number of simulation steps (`1 / (OVERSAMPLE fs_hz)`) is exact.
pub fn sweep_record_delayed(
    truth: &StateSpace,
    outputs: &[&str],
    plan: &SweepPlan,
    delays_s: &[f64],
) -> Record {
    let m = truth.n_inputs();
    let SweepPlan {
        ref amplitudes,
        f0_hz,
        f1_hz,
        sweep_s,
        settle_s,
        fs_hz,
        noise_frac,
        seed,
    } = *plan;
    let sweep = Sweep {
        f0_hz,
        f1_hz,
        duration_s: sweep_s,
        amplitude: 1.0,
        fade_s: 1.0,
        law: SweepLaw::Log,
    }
    .sample(fs_hz * OVERSAMPLE as f64)
    .expect("valid sweep");
    let quiet = (settle_s * fs_hz) as usize * OVERSAMPLE;
    let seg = sweep.len() + 2 * quiet;
    let mut inputs = vec![vec![0.0; seg * m]; m];
    for (j, u) in inputs.iter_mut().enumerate() {
        for (k, v) in sweep.iter().enumerate() {
            u[j * seg + quiet + k] = amplitudes[j] * v;
        }
    }
    let dt_s = 1.0 / (fs_hz * OVERSAMPLE as f64);
    let y = simulate(truth, &inputs, dt_s, Hold::Linear, delays_s).expect("simulation");
    let down = |x: &[f64]| decimate(x, OVERSAMPLE).expect("factor is positive");
    let inputs: Vec<Vec<f64>> = inputs.iter().map(|u| down(u)).collect();
    let y: Vec<Vec<f64>> = y.iter().map(|v| down(v)).collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let outputs = outputs
        .iter()
        .map(|o| {
            let yo = &y[truth.output_index(o).expect("output is a state")];
            let rms = (yo.iter().map(|v| v * v).sum::<f64>() / yo.len() as f64).sqrt();
            yo.iter()
                .map(|v| {
                    let e: f64 = StandardNormal.sample(&mut rng);
                    v + noise_frac * rms * e
                })
                .collect()
        })
        .collect();
    Record {
        fs_hz,
        inputs,
        outputs,
    }
}
