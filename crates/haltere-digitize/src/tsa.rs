//! Wingbeat segmentation and time-synchronous averaging (Faruque 2011 sec 2.4.1, after
//! Dalpiaz et al. 2000): each wingbeat of a periodic angle history is resampled onto the
//! same phase grid and averaged, giving a stereotyped stroke and its spread.

use serde::{Deserialize, Serialize};

use crate::DigitizeError;

/// Times (s) where `signal - mean(signal)` crosses zero downward, linearly interpolated:
/// one per wingbeat for a stroke angle (the mid-downstroke crossing).
pub fn downward_crossings(t_s: &[f64], signal: &[f64]) -> Result<Vec<f64>, DigitizeError> {
    if t_s.len() != signal.len() || t_s.len() < 3 {
        return Err(DigitizeError::NotEnoughData(format!(
            "{} times and {} samples; need equal lengths of at least 3",
            t_s.len(),
            signal.len()
        )));
    }
    let mean = signal.iter().sum::<f64>() / signal.len() as f64;
    let mut out = Vec::new();
    for k in 1..signal.len() {
        let (a, b) = (signal[k - 1] - mean, signal[k] - mean);
        if a > 0.0 && b <= 0.0 {
            let f = a / (a - b);
            out.push(t_s[k - 1] + f * (t_s[k] - t_s[k - 1]));
        }
    }
    Ok(out)
}

/// A time-synchronous average.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Averaged {
    /// Phase of each bin centre within the beat, in [0, 1).
    pub phase: Vec<f64>,
    /// Mean over beats at each phase.
    pub mean: Vec<f64>,
    /// Standard deviation over beats at each phase.
    pub std: Vec<f64>,
    /// Beats averaged.
    pub beats: usize,
    /// Wingbeat frequency from the mean beat period, Hz.
    pub freq_hz: f64,
    /// Time of the first beat's start (phase 0), s: absolute phase is
    /// `2 pi (phase + freq_hz * t_ref_s)`.
    pub t_ref_s: f64,
}

impl Averaged {
    /// Absolute wingbeat phase `2 pi f t` (rad) of each bin, for fitting programs written
    /// in absolute time.
    pub fn absolute_phase_rad(&self) -> Vec<f64> {
        self.phase
            .iter()
            .map(|p| 2.0 * std::f64::consts::PI * (p + self.freq_hz * self.t_ref_s))
            .collect()
    }
}

/// Cubic (Catmull-Rom) interpolation between samples, linear in the end intervals: at
/// 7002 fps and ~200 Hz a wingbeat has ~33 samples, where linear interpolation would
/// flatten the stroke peaks by (2 pi f dt)^2 / 8 ~ 0.4 %, a bias larger than the fits'
/// standard errors; the cubic's error is of fourth order.
fn interp(t: &[f64], y: &[f64], x: f64) -> Option<f64> {
    if x < t[0] || x > t[t.len() - 1] {
        return None;
    }
    let k = t.partition_point(|v| *v <= x).clamp(1, t.len() - 1);
    let f = (x - t[k - 1]) / (t[k] - t[k - 1]);
    if k < 2 || k + 1 >= t.len() {
        return Some(y[k - 1] + f * (y[k] - y[k - 1]));
    }
    let (p0, p1, p2, p3) = (y[k - 2], y[k - 1], y[k], y[k + 1]);
    Some(
        0.5 * (2.0 * p1
            + (p2 - p0) * f
            + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * f * f
            + (3.0 * p1 - p0 - 3.0 * p2 + p3) * f * f * f),
    )
}

/// Averages `signal` over the beats delimited by consecutive `boundaries_s` on `bins` phase
/// bins (linear interpolation between samples). Times must increase.
pub fn average(
    t_s: &[f64],
    signal: &[f64],
    boundaries_s: &[f64],
    bins: usize,
) -> Result<Averaged, DigitizeError> {
    if boundaries_s.len() < 3 {
        return Err(DigitizeError::NotEnoughData(format!(
            "{} beat boundaries; need at least 3 (two whole beats)",
            boundaries_s.len()
        )));
    }
    if bins < 8 {
        return Err(DigitizeError::BadParameter {
            name: "bins",
            value: bins as f64,
            allowed: ">= 8",
        });
    }
    if t_s.windows(2).any(|w| w[1] <= w[0]) || t_s.len() != signal.len() {
        return Err(DigitizeError::NotEnoughData(
            "times must increase and match the samples".into(),
        ));
    }
    let phase: Vec<f64> = (0..bins).map(|j| (j as f64 + 0.5) / bins as f64).collect();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for w in boundaries_s.windows(2) {
        let row: Option<Vec<f64>> = phase
            .iter()
            .map(|p| interp(t_s, signal, w[0] + p * (w[1] - w[0])))
            .collect();
        if let Some(r) = row {
            rows.push(r);
        }
    }
    let n = rows.len();
    if n < 2 {
        return Err(DigitizeError::NotEnoughData(
            "fewer than two whole beats inside the record".into(),
        ));
    }
    let mean: Vec<f64> = (0..bins)
        .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n as f64)
        .collect();
    let std: Vec<f64> = (0..bins)
        .map(|j| {
            (rows.iter().map(|r| (r[j] - mean[j]).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        })
        .collect();
    let periods = boundaries_s.len() - 1;
    let period = (boundaries_s[periods] - boundaries_s[0]) / periods as f64;
    Ok(Averaged {
        phase,
        mean,
        std,
        beats: n,
        freq_hz: 1.0 / period,
        t_ref_s: boundaries_s[0],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pure cosine at 213 Hz sampled at 7002 Hz: beat boundaries a period apart, the
    /// frequency back to 1e-4 relative (linearly interpolated crossings), the average equal
    /// to the cosine well within the linear-interpolation error bound (A (2 pi f dt)^2 / 8
    /// ~ 4e-3 A) that the cubic improves on, and no spread beyond that.
    #[test]
    fn average_of_cosine() {
        let (f, fs) = (213.0, 7002.0);
        let t: Vec<f64> = (0..700).map(|i| i as f64 / fs).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * f * t).cos())
            .collect();
        let c = downward_crossings(&t, &y).expect("long enough");
        let a = average(&t, &y, &c, 64).expect("enough beats");
        assert!((a.freq_hz / f - 1.0).abs() < 1e-4, "{}", a.freq_hz);
        let w = a.absolute_phase_rad();
        let lin_err = (2.0 * std::f64::consts::PI * f / fs).powi(2) / 8.0;
        for ((m, s), w) in a.mean.iter().zip(&a.std).zip(&w) {
            assert!((m - w.cos()).abs() < 2.0 * lin_err);
            assert!(*s < 2.0 * lin_err);
        }
        assert!(a.beats >= 18);
    }
}
