//! Periodic angle histories for measured kinematics: a Fourier series of any order and a
//! phase-periodic table interpolated by a periodic cubic spline, both with analytic rates.
//!
//! Both are functions of the wingbeat phase `s = f t` (cycles): a history measured at one
//! frequency is replayed at the frequency the inputs ask for. Values are in degrees in the
//! file and returned in rad and rad/s.
//!
//! The periodic cubic spline is the interpolating spline with continuous first and second
//! derivatives across the period boundary (de Boor 1978, ch. IV; Press et al. 2007,
//! sec 3.3, eq 3.3.3 and 3.3.7 for the value and slope inside one interval).

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::FlightError;

/// The most harmonics a Fourier series may have.
pub const MAX_FOURIER_ORDER: usize = 64;
/// The fewest and most knots of a phase table.
pub const TABLE_KNOTS: (usize, usize) = (4, 400);

/// `angle(s) = mean + sum_k [a_k cos(2 pi k s) + b_k sin(2 pi k s)]`, `s = f t`, all in deg.
///
/// `cos_deg[k-1] = a_k` and `sin_deg[k-1] = b_k`; the two lists have the same length, the
/// order of the series (0 to [`MAX_FOURIER_ORDER`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FourierSeries {
    /// Mean `a_0`, deg.
    pub mean_deg: f64,
    /// Cosine coefficients `a_1 .. a_N`, deg.
    pub cos_deg: Vec<f64>,
    /// Sine coefficients `b_1 .. b_N`, deg.
    pub sin_deg: Vec<f64>,
}

impl FourierSeries {
    /// `(angle, d angle / d s)` in rad and rad per cycle at phase `s` (cycles).
    pub fn eval_phase(&self, s: f64) -> (f64, f64) {
        let mut v = self.mean_deg;
        let mut dv = 0.0;
        for (k, (a, b)) in self.cos_deg.iter().zip(&self.sin_deg).enumerate() {
            let kw = 2.0 * PI * (k + 1) as f64;
            let (sn, cs) = (kw * s).sin_cos();
            v += a * cs + b * sn;
            dv += kw * (b * cs - a * sn);
        }
        (v.to_radians(), dv.to_radians())
    }

    /// Mean over a cycle, rad.
    pub fn mean_rad(&self) -> f64 {
        self.mean_deg.to_radians()
    }

    /// Amplitude of the fundamental harmonic, `sqrt(a_1^2 + b_1^2)`, rad (0 for order 0).
    pub fn fundamental_rad(&self) -> f64 {
        match (self.cos_deg.first(), self.sin_deg.first()) {
            (Some(a), Some(b)) => a.hypot(*b).to_radians(),
            _ => 0.0,
        }
    }

    /// Checks the series; `key` names it in errors (`kinematics.stroke`, ...).
    ///
    /// # Errors
    /// [`FlightError::OutOfRange`] for unequal lists, too many harmonics or a coefficient
    /// that is not finite or beyond 360 deg.
    pub fn validate(&self, path: &str, key: &str) -> Result<(), FlightError> {
        let n = self.cos_deg.len();
        if n != self.sin_deg.len() || n > MAX_FOURIER_ORDER {
            return Err(FlightError::OutOfRange {
                path: path.into(),
                key: format!("{key}.sin_deg"),
                value: self.sin_deg.len() as f64,
                allowed: format!(
                    "must have as many entries as {key}.cos_deg ({n}), at most \
                     {MAX_FOURIER_ORDER}"
                ),
            });
        }
        let lists = [("cos_deg", &self.cos_deg), ("sin_deg", &self.sin_deg)];
        for (name, list) in lists {
            for (i, &c) in list.iter().enumerate() {
                if !(c.is_finite() && c.abs() <= 360.0) {
                    return Err(FlightError::OutOfRange {
                        path: path.into(),
                        key: format!("{key}.{name}[{i}]"),
                        value: c,
                        allowed: "must be in [-360, 360] deg".into(),
                    });
                }
            }
        }
        if !(self.mean_deg.is_finite() && self.mean_deg.abs() <= 180.0) {
            return Err(FlightError::OutOfRange {
                path: path.into(),
                key: format!("{key}.mean_deg"),
                value: self.mean_deg,
                allowed: "must be in [-180, 180] deg".into(),
            });
        }
        Ok(())
    }
}

/// The table as written: knots `phase` in [0, 1), strictly increasing, and `angle_deg`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// Knot phases, cycles, in [0, 1) and strictly increasing.
    pub phase: Vec<f64>,
    /// Angle at each knot, deg.
    pub angle_deg: Vec<f64>,
}

/// A phase-periodic table interpolated by the periodic cubic spline through its knots.
///
/// Read from a file as [`TableSpec`]; the spline is set up on reading, and
/// [`PeriodicTable::validate`] names a bad knot (an invalid table evaluates to NaN).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "TableSpec", into = "TableSpec")]
pub struct PeriodicTable {
    spec: TableSpec,
    /// Second derivatives `d^2 angle / d s^2` at the knots, deg per cycle^2 (empty when the
    /// table is invalid).
    m: Vec<f64>,
    /// Cycle mean, rad (cached: [`PeriodicTable::spline_mean_rad`]).
    mean_rad: f64,
    /// Fundamental amplitude, rad (cached: [`PeriodicTable::spline_fundamental_rad`]).
    fundamental_rad: f64,
}

impl From<TableSpec> for PeriodicTable {
    fn from(spec: TableSpec) -> Self {
        let m = if table_error(&spec).is_none() {
            periodic_second_derivatives(&spec.phase, &spec.angle_deg).unwrap_or_default()
        } else {
            Vec::new()
        };
        let mut t = Self {
            spec,
            m,
            mean_rad: f64::NAN,
            fundamental_rad: f64::NAN,
        };
        t.mean_rad = t.spline_mean_rad();
        t.fundamental_rad = t.spline_fundamental_rad();
        t
    }
}

impl From<PeriodicTable> for TableSpec {
    fn from(t: PeriodicTable) -> Self {
        t.spec
    }
}

/// The first fault of a table: (field, index, value, allowed).
fn table_error(t: &TableSpec) -> Option<(&'static str, usize, f64, String)> {
    let n = t.phase.len();
    let (lo, hi) = TABLE_KNOTS;
    if t.angle_deg.len() != n || !(lo..=hi).contains(&n) {
        return Some((
            "angle_deg",
            0,
            t.angle_deg.len() as f64,
            format!("must have one entry per phase knot ({n}), {lo} to {hi} knots"),
        ));
    }
    for (i, &p) in t.phase.iter().enumerate() {
        let prev = if i == 0 { -1.0 } else { t.phase[i - 1] };
        if !(p.is_finite() && (0.0..1.0).contains(&p) && p > prev) {
            return Some((
                "phase",
                i,
                p,
                "must be in [0, 1) and strictly increasing".into(),
            ));
        }
    }
    for (i, &a) in t.angle_deg.iter().enumerate() {
        if !(a.is_finite() && a.abs() <= 180.0) {
            return Some(("angle_deg", i, a, "must be in [-180, 180] deg".into()));
        }
    }
    None
}

/// Knot spacings `h_i = x_{i+1} - x_i`, the last one across the period boundary.
fn spacings(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            if i + 1 < n {
                x[i + 1] - x[i]
            } else {
                x[0] + 1.0 - x[n - 1]
            }
        })
        .collect()
}

/// The cyclic system `h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} =
/// 6 [(y_{i+1} - y_i)/h_i - (y_i - y_{i-1})/h_{i-1}]` of the periodic spline, solved by LU
/// (the matrix is strictly diagonally dominant, hence regular).
fn periodic_second_derivatives(x: &[f64], y: &[f64]) -> Option<Vec<f64>> {
    let n = x.len();
    let h = spacings(x);
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut rhs = DVector::<f64>::zeros(n);
    for i in 0..n {
        let ip = (i + 1) % n;
        let im = (i + n - 1) % n;
        a[(i, im)] += h[im];
        a[(i, i)] += 2.0 * (h[im] + h[i]);
        a[(i, ip)] += h[i];
        rhs[i] = 6.0 * ((y[ip] - y[i]) / h[i] - (y[i] - y[im]) / h[im]);
    }
    a.lu().solve(&rhs).map(|m| m.iter().copied().collect())
}

impl PeriodicTable {
    /// A table from knots, checked.
    ///
    /// # Errors
    /// [`FlightError::OutOfRange`] as [`PeriodicTable::validate`].
    pub fn new(phase: Vec<f64>, angle_deg: Vec<f64>) -> Result<Self, FlightError> {
        let t = Self::from(TableSpec { phase, angle_deg });
        t.validate("table", "table")?;
        Ok(t)
    }

    /// The knots as written.
    pub fn spec(&self) -> &TableSpec {
        &self.spec
    }

    /// Checks the knots; `key` names the table in errors.
    ///
    /// # Errors
    /// [`FlightError::OutOfRange`] for a knot count outside [`TABLE_KNOTS`], phases not
    /// strictly increasing in [0, 1), or an angle beyond 180 deg.
    pub fn validate(&self, path: &str, key: &str) -> Result<(), FlightError> {
        if let Some((field, i, value, allowed)) = table_error(&self.spec) {
            return Err(FlightError::OutOfRange {
                path: path.into(),
                key: format!("{key}.{field}[{i}]"),
                value,
                allowed,
            });
        }
        if self.m.len() != self.spec.phase.len() {
            return Err(FlightError::OutOfRange {
                path: path.into(),
                key: format!("{key}.phase"),
                value: self.spec.phase.len() as f64,
                allowed: "knots for which the periodic spline exists".into(),
            });
        }
        Ok(())
    }

    /// `(angle, d angle / d s)` in rad and rad per cycle at phase `s` (cycles, any value:
    /// the table repeats every cycle).
    pub fn eval_phase(&self, s: f64) -> (f64, f64) {
        let (x, y, m) = (&self.spec.phase, &self.spec.angle_deg, &self.m);
        let n = x.len();
        if m.len() != n || n == 0 {
            return (f64::NAN, f64::NAN);
        }
        let mut u = s - s.floor();
        // Interval i runs from x_i to x_{i+1} (the last from x_{n-1} to x_0 + 1).
        let i = match x.partition_point(|&xi| xi <= u) {
            0 => {
                u += 1.0;
                n - 1
            }
            k => k - 1,
        };
        let ip = (i + 1) % n;
        let x1 = if ip == 0 { x[0] + 1.0 } else { x[ip] };
        let h = x1 - x[i];
        let a = (x1 - u) / h;
        let b = 1.0 - a;
        // Press et al. (2007) eq 3.3.3 and 3.3.5.
        let v =
            a * y[i] + b * y[ip] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[ip]) * h * h / 6.0;
        let dv = (y[ip] - y[i]) / h - (3.0 * a * a - 1.0) / 6.0 * h * m[i]
            + (3.0 * b * b - 1.0) / 6.0 * h * m[ip];
        (v.to_radians(), dv.to_radians())
    }

    /// Mean over a cycle, rad: the exact integral of the cubic pieces,
    /// `sum_i [h_i (y_i + y_{i+1}) / 2 - h_i^3 (M_i + M_{i+1}) / 24]`.
    pub fn spline_mean_rad(&self) -> f64 {
        let (x, y, m) = (&self.spec.phase, &self.spec.angle_deg, &self.m);
        let n = x.len();
        if m.len() != n {
            return f64::NAN;
        }
        let h = spacings(x);
        let s: f64 = (0..n)
            .map(|i| {
                let ip = (i + 1) % n;
                h[i] * (y[i] + y[ip]) / 2.0 - h[i].powi(3) * (m[i] + m[ip]) / 24.0
            })
            .sum();
        s.to_radians()
    }

    /// Amplitude of the fundamental harmonic of the spline, rad: `2 |int y e^{-2 pi i s} ds|`
    /// by the trapezoid rule on 4096 points, which for a periodic C2 function errs by far
    /// less than the knots' own precision.
    pub fn spline_fundamental_rad(&self) -> f64 {
        let n = 4096;
        let (mut c, mut s) = (0.0, 0.0);
        for k in 0..n {
            let u = k as f64 / n as f64;
            let (v, _) = self.eval_phase(u);
            let (sn, cs) = (2.0 * PI * u).sin_cos();
            c += v * cs;
            s += v * sn;
        }
        2.0 * c.hypot(s) / n as f64
    }
}

/// A measured periodic angle history, as the kinematic programs use it.
pub trait AngleHistory: std::fmt::Debug {
    /// `(angle, d angle / d s)` in rad and rad per cycle at phase `s` (cycles).
    fn eval_phase(&self, s: f64) -> (f64, f64);
    /// Mean over a cycle, rad.
    fn mean_rad(&self) -> f64;
    /// Amplitude of the fundamental harmonic, rad.
    fn fundamental_rad(&self) -> f64;
    /// Checks the history; `key` names it in errors.
    ///
    /// # Errors
    /// [`FlightError::OutOfRange`] naming the bad entry.
    fn validate(&self, path: &str, key: &str) -> Result<(), FlightError>;
}

impl AngleHistory for FourierSeries {
    fn eval_phase(&self, s: f64) -> (f64, f64) {
        FourierSeries::eval_phase(self, s)
    }
    fn mean_rad(&self) -> f64 {
        FourierSeries::mean_rad(self)
    }
    fn fundamental_rad(&self) -> f64 {
        FourierSeries::fundamental_rad(self)
    }
    fn validate(&self, path: &str, key: &str) -> Result<(), FlightError> {
        FourierSeries::validate(self, path, key)
    }
}

impl AngleHistory for PeriodicTable {
    fn eval_phase(&self, s: f64) -> (f64, f64) {
        PeriodicTable::eval_phase(self, s)
    }
    fn mean_rad(&self) -> f64 {
        self.mean_rad
    }
    fn fundamental_rad(&self) -> f64 {
        self.fundamental_rad
    }
    fn validate(&self, path: &str, key: &str) -> Result<(), FlightError> {
        PeriodicTable::validate(self, path, key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> PeriodicTable {
        // Irregular knots of a smooth periodic history with three harmonics.
        let phase: Vec<f64> = (0..23)
            .map(|k| (k as f64 + 0.3 * ((k * 7 % 5) as f64) / 5.0) / 23.0)
            .collect();
        let y = |s: f64| {
            60.0 * (2.0 * PI * s).cos()
                + 12.0 * (4.0 * PI * s + 0.4).sin()
                + 5.0 * (6.0 * PI * s).cos()
                + 3.0
        };
        let angle = phase.iter().map(|&s| y(s)).collect();
        PeriodicTable::new(phase, angle).unwrap()
    }

    #[test]
    fn spline_interpolates_and_is_c2_across_the_period() {
        let t = table();
        for (x, y) in t.spec.phase.iter().zip(&t.spec.angle_deg) {
            // The knot values are reproduced to rounding (1e-12 of 80 deg).
            assert!((t.eval_phase(*x).0.to_degrees() - y).abs() < 1e-10);
            assert!((t.eval_phase(*x + 3.0).0.to_degrees() - y).abs() < 1e-10);
        }
        // Slope continuous at the period boundary: evaluated just either side of s = 0.
        let e = 1e-9;
        let (_, d_lo) = t.eval_phase(1.0 - e);
        let (_, d_hi) = t.eval_phase(e);
        // The slope changes by at most |y''| 2e ~ 1e5 deg * 2e-9 across the gap.
        assert!((d_lo - d_hi).abs() < 1e-3, "{d_lo} {d_hi}");
    }

    #[test]
    fn rates_match_central_differences() {
        // Central differences err by h^2/6 |y'''|; |y'''| <= (2 pi 3)^3 * 80 deg ~ 1e7 deg per
        // cycle^3 (and the spline's piecewise-constant third derivative is bounded by the
        // same), so h = 1e-5 cycle gives < 2e-3 deg/cycle; rounding adds eps 80 / h ~ 2e-9.
        // Stay off the knots, where the third derivative of the spline jumps.
        let t = table();
        let f = FourierSeries {
            mean_deg: 4.0,
            cos_deg: vec![70.0, -3.0, 2.0, 0.5],
            sin_deg: vec![10.0, 8.0, -1.0, 0.25],
        };
        let h = 1e-5;
        for k in 0..97 {
            let s = (k as f64 + 0.5) / 97.0;
            for series in [&t as &dyn AngleHistory, &f] {
                let (_, d) = series.eval_phase(s);
                let fd = (series.eval_phase(s + h).0 - series.eval_phase(s - h).0) / (2.0 * h);
                assert!(
                    (fd - d).abs().to_degrees() < 2e-3,
                    "{series:?} s={s}: {fd} vs {d}"
                );
            }
        }
    }

    #[test]
    fn mean_and_fundamental_are_those_of_the_history() {
        // The spline through 23 knots of a smooth history recovers its mean (3 deg) and
        // fundamental (60 deg) to the interpolation error, O(h^4 y'''') ~ (1/23)^4 (6 pi)^4
        // 5 deg / 384 ~ 0.05 deg; the Fourier series returns its own coefficients exactly.
        let t = table();
        assert!((t.mean_rad().to_degrees() - 3.0).abs() < 0.05);
        assert!((t.fundamental_rad().to_degrees() - 60.0).abs() < 0.05);
        // The spline's mean is its exact integral: compare with a fine midpoint sum (error
        // ~ |y''| / (24 N^2) ~ 1e5 / 24 / 4e10 deg).
        let n = 200_000;
        let mid: f64 = (0..n)
            .map(|k| t.eval_phase((k as f64 + 0.5) / n as f64).0)
            .sum::<f64>()
            / n as f64;
        assert!((mid - t.mean_rad()).abs().to_degrees() < 1e-6);
        let f = FourierSeries {
            mean_deg: -7.0,
            cos_deg: vec![3.0, 1.0],
            sin_deg: vec![4.0, 9.0],
        };
        assert_eq!(f.mean_rad(), (-7f64).to_radians());
        assert_eq!(f.fundamental_rad(), 5f64.to_radians());
    }

    #[test]
    fn bad_tables_and_series_are_named() {
        let bad = PeriodicTable::new(vec![0.0, 0.5, 0.4, 0.9], vec![0.0; 4]);
        let e = bad.unwrap_err().to_string();
        assert!(
            e.contains("table.phase[2] = 0.4") && e.contains("strictly increasing"),
            "{e}"
        );
        let e = PeriodicTable::new(vec![0.0, 0.5, 0.7], vec![0.0; 3])
            .unwrap_err()
            .to_string();
        assert!(e.contains("4 to 400 knots"), "{e}");
        let e = PeriodicTable::new(vec![0.0, 0.25, 0.5, 1.0], vec![0.0; 4])
            .unwrap_err()
            .to_string();
        assert!(e.contains("phase[3] = 1"), "{e}");
        let f = FourierSeries {
            mean_deg: 0.0,
            cos_deg: vec![1.0, 2.0],
            sin_deg: vec![1.0],
        };
        let e = f
            .validate("v.toml", "kinematics.stroke")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("kinematics.stroke.sin_deg = 1") && e.contains("(2)"),
            "{e}"
        );
    }
}
