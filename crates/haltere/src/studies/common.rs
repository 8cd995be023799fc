//! The pieces every study uses: averaging settings from its parameters, pole maps, the
//! derivative model of a load table, and the record of identified bounds.

use anyhow::{Result, anyhow};
use haltere_flight::average::AverageSettings;
use haltere_lti::StateSpace;
use haltere_report::plot::{Mark, Plot, Series};
use num_complex::Complex64;

use crate::studies::Params;

/// Pole sets of our models against published ones: a 10 % distance, of the order of the
/// published Cramer-Rao deviations of the A entries (3.6-9.1 %, Table 3.5).
pub const POLE_REL: f64 = 0.10;
/// Where [`POLE_REL`] comes from.
pub const POLE_BASIS: &str = "10 % distance, of the order of the published Cramer-Rao deviations \
     of the A entries (3.6-9.1 %, Table 3.5)";

/// Averaging settings with the study's overrides.
pub fn settings(p: &Params) -> AverageSettings {
    let mut s = AverageSettings::default();
    if let Some(n) = p.time_steps {
        s.time_steps = n;
    }
    if let Some(n) = p.blade_elements {
        s.blade_elements = n;
    }
    s
}

/// Points of a pole set.
pub fn pts(p: &[Complex64]) -> Vec<(f64, f64)> {
    p.iter().map(|z| (z.re, z.im)).collect()
}

/// A pole map with the given series.
pub fn pole_map(title: &str, series: Vec<Series>) -> Result<String> {
    let mut plot = Plot::new(title, "Re (rad/s)", "Im (rad/s)");
    plot.series = series;
    plot.to_svg(640, 440)
        .map_err(|e| anyhow!("drawing {title}: {e}"))
}

/// A pole series.
pub fn pole_series(label: &str, p: &[Complex64], mark: Mark) -> Series {
    Series::new(label, pts(p), mark)
}

/// The longitudinal A from Table 5.1 style derivatives named `Xu, Zu, ..., Mq` (gravity
/// in `X_theta`, hover, theta0 = 0).
///
/// # Errors
/// A derivative missing from `names`.
pub fn derivative_model(names: &[String], d: &[f64], g: f64) -> Result<StateSpace> {
    let get = |k: String| -> Result<f64> {
        names
            .iter()
            .position(|n| *n == k)
            .and_then(|i| d.get(i).copied())
            .ok_or_else(|| anyhow::anyhow!("derivative {k} missing"))
    };
    let mut a = faer::Mat::zeros(4, 4);
    for (i, load) in ["X", "Z", "M"].iter().enumerate() {
        for (j, var) in ["u", "w", "q"].iter().enumerate() {
            a[(i, j)] = get(format!("{load}{var}"))?;
        }
    }
    a[(0, 3)] = -g;
    a[(3, 2)] = 1.0;
    Ok(StateSpace::new(
        a,
        faer::Mat::zeros(4, 0),
        ["u", "w", "q", "theta"].map(String::from).to_vec(),
        vec![],
    )?)
}

/// Records a parameter's Cramer-Rao and insensitivity percentages and our linearized value
/// under `key/...`.
pub fn record_bounds(
    r: &mut haltere_report::StudyResult,
    key: &str,
    par: &haltere_sysid::fit::Parameter,
    linearized: f64,
) {
    r.number(&format!("{key}/cr_percent"), par.cr_percent);
    r.number(
        &format!("{key}/insensitivity_percent"),
        par.insensitivity_percent,
    );
    r.number(&format!("{key}/linearized"), linearized);
}
