//! A transfer-function fit chosen in the structure file (`[transfer_function]`), on a
//! record of a known system: the second-order system with an equivalent time delay of
//! handling-qualities practice, `y/u = K wn^2 e^(-s tau) / (s^2 + 2 zeta wn s + wn^2)`.

mod common;

use haltere_sysid::fit::FitResult;
use haltere_sysid::identify::{self, Settings};
use haltere_sysid::structure::{Structure, StructureFile};

const WN: f64 = 6.0;
const ZETA: f64 = 0.5;
const GAIN: f64 = 1.5;
/// 40 simulation steps at 4 x 200 Hz, so the simulated delay is exact.
const TAU: f64 = 0.05;

/// The structure file: a second-order denominator, a constant numerator, a free delay,
/// starting 20-40 % from the truth; responses by `[responses]`.
fn file(responses: &str) -> String {
    format!(
        r#"
[data]
time = "t_s"
inputs = ["u"]
outputs = ["y"]
[band]
min_hz = 0.1
max_hz = 5.0
[transfer_function]
numerator = 0
denominator = 2
delay = true
start = {{ a1 = 4.0, a2 = 50.0, b2 = 40.0, tau = 0.02 }}
[responses]
{responses}
"#
    )
}

/// `(wn, zeta, gain, tau)` of `fit` (parameters a1, a2, b2, tau) and their standard
/// deviations by the delta method from the fit's covariance.
fn second_order(fit: &FitResult) -> [(f64, f64); 4] {
    let v: Vec<f64> = fit.parameters.iter().map(|p| p.value).collect();
    let (a1, a2, b2) = (v[0], v[1], v[2]);
    let cov = fit
        .covariance
        .as_ref()
        .expect("a regular information matrix");
    let sd = |g: [f64; 4]| {
        let mut s = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                s += g[i] * cov[(i, j)] * g[j];
            }
        }
        s.sqrt()
    };
    let r = a2.sqrt();
    [
        (r, sd([0.0, 0.5 / r, 0.0, 0.0])),
        (
            a1 / (2.0 * r),
            sd([0.5 / r, -a1 / (4.0 * a2 * r), 0.0, 0.0]),
        ),
        (b2 / a2, sd([0.0, -b2 / (a2 * a2), 1.0 / a2, 0.0])),
        (v[3], sd([0.0, 0.0, 0.0, 1.0])),
    ]
}

/// The system is simulated (a log sweep 0.05-6 Hz over 60 s at 200 Hz, 1 % output noise)
/// and identified from the structure file through [`identify::identify`], as `haltere
/// identify` does. Each of `wn`, `zeta`, `K` and `tau` must come back within 3 of its
/// standard deviations, propagated from the fit's covariance (the sandwich bound that
/// `tests/identify_known.rs` and `tests/hold_sweep.rs` check against the scatter over noise
/// seeds): a correct fit fails one of the four with probability about 1 %, and with the
/// fixed seed the test is deterministic.
///
/// The responses are the local rational model's of degree 1 (the default neighbourhood,
/// 7 noise degrees of freedom), fitted at every coherent bin `2n + 1` apart. Measured over
/// seeds 1-20 (mean error in standard deviations; scatter over the mean standard
/// deviation): wn -0.02 (1.18), zeta -0.14 (1.15), K -0.31 (1.10), tau +0.18 (1.37),
/// standard deviations wn 0.08 %, zeta 0.36 %, K 0.22 %, tau 0.40 %; with 3 degrees of
/// freedom, wn -0.42, zeta -0.42, K -0.28, tau -0.41; degree 2, wn -1.61, zeta -1.32, tau
/// -1.69 (the phase lead of the degree-2 model's noise bias noted in
/// `tests/hold_sweep.rs`) with standard deviations four to five times as large; the default
/// composite (seeds 1-10), wn +1.01, K -0.92, tau -0.89: the windows' resolution bias of
/// issue 18.
#[test]
fn second_order_with_delay_from_the_structure_file() {
    let (f, s) = StructureFile::parse(
        &file("estimator = \"local-rational\"\ndegree = 1"),
        std::path::Path::new("."),
    )
    .expect("valid structure file");
    assert_eq!(s.params, ["a1", "a2", "b2", "tau"]);
    let theta = [2.0 * ZETA * WN, WN * WN, GAIN * WN * WN, 0.0];
    let truth = s.model(&theta).expect("finite");
    let plan = common::SweepPlan {
        amplitudes: vec![1.0],
        f0_hz: 0.05,
        f1_hz: 6.0,
        sweep_s: 60.0,
        settle_s: 5.0,
        fs_hz: 200.0,
        noise_frac: 0.01,
        seed: 3,
    };
    let rec = common::sweep_record_delayed(&truth, &["y"], &plan, &[TAU]);
    let record_s = rec.inputs[0].len() as f64 / rec.fs_hz;
    let mut set = Settings::for_record(record_s, f.band.min_hz, f.band.max_hz);
    set.estimator = f.estimator(1).expect("valid estimator");
    let fit = identify::identify(&rec, &s, &set).expect("fit");
    let got = second_order(&fit);
    eprintln!("J = {:.3}", fit.average_cost);
    for ((name, want), (value, sd)) in ["wn", "zeta", "gain", "tau"]
        .into_iter()
        .zip([WN, ZETA, GAIN, TAU])
        .zip(got)
    {
        eprintln!(
            "  {name:>4} {value:.5} (truth {want}) err {:+.3} % sd {:.3} % -> {:+.2} sd",
            100.0 * (value / want - 1.0),
            100.0 * sd / want,
            (value - want) / sd
        );
        assert!(
            (value - want).abs() <= 3.0 * sd,
            "{name} = {value} vs {want}, sd {sd}"
        );
    }
}

/// Orders the strictly proper form cannot hold are refused, naming the field and range.
#[test]
fn bad_orders_are_refused() {
    for (num, den, field) in [
        (2, 2, "transfer_function.numerator"),
        (3, 2, "transfer_function.numerator"),
        (0, 0, "transfer_function.denominator"),
        (0, 21, "transfer_function.denominator"),
        (0, 1_000_000_000, "transfer_function.denominator"),
    ] {
        let text = file("")
            .replace("numerator = 0", &format!("numerator = {num}"))
            .replace("denominator = 2", &format!("denominator = {den}"))
            .replace("start = {", "# start = {");
        match StructureFile::parse(&text, std::path::Path::new(".")) {
            Err(haltere_sysid::SysidError::Structure { field: f, message }) => {
                assert_eq!(f, field, "{message}");
                eprintln!("{f}: {message}");
            }
            other => panic!("({num}, {den}): expected a structure error, got {other:?}"),
        }
        assert!(Structure::transfer_function(num, den, true, "u", "y").is_err());
    }
}
