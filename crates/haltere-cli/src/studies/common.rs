//! Reading published numbers and building the pieces every study uses.

use anyhow::{Context, Result, anyhow, bail};
use haltere_flight::average::AverageSettings;
use haltere_lti::StateSpace;
use haltere_report::plot::{Mark, Plot, Series};
use num_complex::Complex64;

use super::Params;

fn section<'a>(doc: &'a toml::Table, sec: &str) -> Result<&'a toml::Table> {
    doc.get(sec)
        .and_then(toml::Value::as_table)
        .with_context(|| format!("published.toml has no [{sec}]"))
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A value `doc[sec][key]` (dotted keys descend into inline tables).
pub fn value<'a>(doc: &'a toml::Table, sec: &str, key: &str) -> Result<&'a toml::Value> {
    let mut t = section(doc, sec)?;
    let mut parts = key.split('.').peekable();
    loop {
        let k = parts.next().ok_or_else(|| anyhow!("empty key"))?;
        let v = t
            .get(k)
            .with_context(|| format!("published.toml [{sec}] has no {key}"))?;
        if parts.peek().is_none() {
            return Ok(v);
        }
        t = v
            .as_table()
            .with_context(|| format!("[{sec}] {key}: {k} is not a table"))?;
    }
}

/// A number `doc[sec][key]`.
pub fn num(doc: &toml::Table, sec: &str, key: &str) -> Result<f64> {
    as_f64(value(doc, sec, key)?).with_context(|| format!("[{sec}] {key} is not a number"))
}

/// An array of numbers.
pub fn nums(doc: &toml::Table, sec: &str, key: &str) -> Result<Vec<f64>> {
    value(doc, sec, key)?
        .as_array()
        .with_context(|| format!("[{sec}] {key} is not an array"))?
        .iter()
        .map(|v| as_f64(v).with_context(|| format!("[{sec}] {key}: {v} is not a number")))
        .collect()
}

/// The `i`-th of a per-speed array `[sec] key`, which must hold one number per entry of
/// `[sec] speeds` (`n_speeds`).
pub fn per_speed(doc: &toml::Table, sec: &str, key: &str, n_speeds: usize, i: usize) -> Result<f64> {
    let v = nums(doc, sec, key)?;
    if v.len() != n_speeds {
        bail!(
            "[{sec}] {key} has {} values; it needs one per entry of [{sec}] speeds ({n_speeds})",
            v.len()
        );
    }
    v.get(i)
        .copied()
        .with_context(|| format!("[{sec}] {key}: no value for speed index {i}"))
}

/// An array of strings.
pub fn strings(doc: &toml::Table, sec: &str, key: &str) -> Result<Vec<String>> {
    value(doc, sec, key)?
        .as_array()
        .with_context(|| format!("[{sec}] {key} is not an array"))?
        .iter()
        .map(|v| {
            v.as_str()
                .map(str::to_string)
                .with_context(|| format!("[{sec}] {key}: {v} is not a string"))
        })
        .collect()
}

/// Poles `[[re, im], ...]`.
pub fn poles(doc: &toml::Table, sec: &str, key: &str) -> Result<Vec<Complex64>> {
    value(doc, sec, key)?
        .as_array()
        .with_context(|| format!("[{sec}] {key} is not an array"))?
        .iter()
        .map(|p| {
            let xs: Vec<f64> = p
                .as_array()
                .map(|a| a.iter().filter_map(as_f64).collect())
                .unwrap_or_default();
            match xs.as_slice() {
                [re, im] => Ok(Complex64::new(*re, *im)),
                _ => Err(anyhow!("[{sec}] {key}: {p} is not [re, im]")),
            }
        })
        .collect()
}

/// A published model.
pub fn model(doc: &toml::Table, name: &str) -> Result<StateSpace> {
    Ok(haltere_lti::table::state_space_from_toml(doc, name)?)
}

/// `A[row][col]` when `col` is a state, else `B[row][col]`.
pub fn entry(ss: &StateSpace, row: &str, col: &str) -> Result<f64> {
    let i = ss.state_index(row)?;
    Ok(match ss.state_index(col) {
        Ok(j) => ss.a[(i, j)],
        Err(_) => ss.b[(i, ss.input_index(col)?)],
    })
}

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

/// Eigenvalues of a model's A.
pub fn eig(ss: &StateSpace) -> Result<Vec<Complex64>> {
    Ok(haltere_lti::modes::eigenvalues(&ss.a)?)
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

/// The note every study that compares stroke-plane derivatives carries.
pub const BETA_CONVENTION: &str = "Stroke-plane inputs (beta, beta_d) of our models are shown in the \
     dissertation's sense, the opposite of haltere's (our positive beta tilts the mean lift backward, \
     X_beta = -g; the dissertation's M_beta = -4660 is our +4661): their B columns are negated before \
     comparison.";

/// Our model with the stroke-plane inputs negated into the dissertation's sense (see
/// [`BETA_CONVENTION`]); inputs it lacks are left alone.
pub fn dissertation_convention(mut ss: StateSpace) -> Result<StateSpace> {
    for u in ["beta", "beta_d"] {
        if ss.input_index(u).is_ok() {
            let unit = ss.unit(u).to_string();
            ss.scale_input(u, -1.0, &unit)?;
        }
    }
    Ok(ss)
}
