//! Excitation signals and sampling: frequency sweeps, doublets, 3-2-1-1, steps, and
//! decimation with anti-aliasing to the analysis rate.
//!
//! Every generator takes a sample rate and returns the samples at `t_k = k / fs_hz`,
//! `k = 0 .. round(duration_s fs_hz)`.

use std::f64::consts::PI;

use haltere_lti::signal::{ChirpLaw, chirp_phase};

use crate::SysidError;

fn check_positive(field: &'static str, value: f64) -> Result<(), SysidError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SysidError::OutOfRange {
            field,
            value,
            allowed: "(0, inf)",
        })
    }
}

fn n_samples(duration_s: f64, fs_hz: f64) -> Result<usize, SysidError> {
    check_positive("duration_s", duration_s)?;
    check_positive("fs_hz", fs_hz)?;
    Ok((duration_s * fs_hz).round() as usize + 1)
}

/// How the instantaneous frequency of a sweep moves from `f0_hz` to `f1_hz`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum SweepLaw {
    /// `f(t) = f0 + (f1 - f0) t / T`.
    Linear,
    /// Exponential (log) sweep, `f(t) = f0 (f1/f0)^(t/T)`: equal time per octave.
    Log,
    /// The CIFER sweep law of Tischler and Remple (2012, eq 5.10):
    /// `w(t) = w0 + K (w1 - w0)`, `K = C2 (exp(C1 t / T) - 1)`, `C1 = 4`, `C2 = 0.0187`,
    /// preceded by `low_periods` full periods at `f0` (the long low-frequency cycles flight
    /// testers fly first).
    Cifer {
        /// Number of periods at `f0` before the sweep proper.
        low_periods: usize,
    },
}

/// A frequency sweep (chirp) with raised-cosine fade-in and fade-out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sweep {
    /// Start frequency.
    pub f0_hz: f64,
    /// End frequency.
    pub f1_hz: f64,
    /// Duration of the sweep proper (excluding CIFER low-frequency periods).
    pub duration_s: f64,
    /// Peak amplitude.
    pub amplitude: f64,
    /// Length of the fade-in and of the fade-out.
    pub fade_s: f64,
    /// Frequency law.
    pub law: SweepLaw,
}

impl Sweep {
    /// Total length of the signal, including CIFER low-frequency periods.
    pub fn total_duration_s(&self) -> f64 {
        match self.law {
            SweepLaw::Cifer { low_periods } => self.duration_s + low_periods as f64 / self.f0_hz,
            _ => self.duration_s,
        }
    }

    /// Phase (rad) at time `t_s` of the sweep proper, `phi(t) = 2 pi int_0^t f`.
    fn phase(&self, t_s: f64) -> f64 {
        let law = match self.law {
            SweepLaw::Linear => ChirpLaw::Linear,
            SweepLaw::Log => ChirpLaw::Log,
            SweepLaw::Cifer { .. } => ChirpLaw::Cifer,
        };
        chirp_phase(law, self.f0_hz, self.f1_hz, self.duration_s, t_s)
    }

    /// The sampled sweep.
    ///
    /// # Errors
    /// [`SysidError::OutOfRange`] for non-positive frequencies, durations or sample rate,
    /// `f1_hz` above Nyquist, or fades longer than half the sweep.
    pub fn sample(&self, fs_hz: f64) -> Result<Vec<f64>, SysidError> {
        check_positive("f0_hz", self.f0_hz)?;
        check_positive("f1_hz", self.f1_hz)?;
        if self.f1_hz >= 0.5 * fs_hz {
            return Err(SysidError::OutOfRange {
                field: "f1_hz",
                value: self.f1_hz,
                allowed: "below the Nyquist frequency fs_hz / 2",
            });
        }
        if !(self.fade_s >= 0.0 && self.fade_s <= 0.5 * self.duration_s) {
            return Err(SysidError::OutOfRange {
                field: "fade_s",
                value: self.fade_s,
                allowed: "[0, duration_s / 2]",
            });
        }
        let total = self.total_duration_s();
        let n = n_samples(total, fs_hz)?;
        let low_s = total - self.duration_s;
        let fade = |t: f64| {
            if self.fade_s == 0.0 {
                1.0
            } else {
                let edge = t.min(total - t);
                if edge >= self.fade_s {
                    1.0
                } else {
                    0.5 * (1.0 - (PI * edge / self.fade_s).cos())
                }
            }
        };
        Ok((0..n)
            .map(|k| {
                let t = k as f64 / fs_hz;
                let phase = if t < low_s {
                    2.0 * PI * self.f0_hz * (t - low_s)
                } else {
                    self.phase(t - low_s)
                };
                self.amplitude * fade(t) * phase.sin()
            })
            .collect())
    }
}

/// A sequence of rectangular pulses: `(duration_s, level)` pairs, then zero.
///
/// # Errors
/// [`SysidError::OutOfRange`] for a non-positive sample rate or total duration.
pub fn pulses(
    steps: &[(f64, f64)],
    start_s: f64,
    total_s: f64,
    fs_hz: f64,
) -> Result<Vec<f64>, SysidError> {
    let n = n_samples(total_s, fs_hz)?;
    // Edges on the sample grid (rounded), so pulse lengths are exact in samples.
    let mut edges = Vec::with_capacity(steps.len());
    let mut t_edge = start_s;
    for &(dur, level) in steps {
        t_edge += dur;
        let k = (t_edge * fs_hz).round();
        edges.push((
            if k.is_finite() {
                k.min(n as f64) as usize
            } else {
                n
            },
            level,
        ));
    }
    let first = ((start_s * fs_hz).round().max(0.0) as usize).min(n);
    let mut x = vec![0.0; n];
    let mut from = first;
    for (to, level) in edges {
        for v in x.iter_mut().take(to.max(from)).skip(from) {
            *v = level;
        }
        from = to.max(from);
    }
    Ok(x)
}

/// The doublet pattern for [`multistep`]: one unit up, one unit down.
pub const DOUBLET: &[f64] = &[1.0, -1.0];

/// The 3-2-1-1 pattern for [`multistep`] (Koehler's input): pulses of 3, 2, 1 and 1 units
/// with alternating sign.
pub const MULTISTEP_3211: &[f64] = &[3.0, -2.0, 1.0, -1.0];

/// A multistep input: each entry of `pattern` is a pulse `|entry| unit_s` long at level
/// `signum(entry) amplitude`, starting at `start_s` ([`DOUBLET`], [`MULTISTEP_3211`]).
///
/// # Errors
/// As [`pulses`], and [`SysidError::OutOfRange`] for a non-positive `unit_s`.
pub fn multistep(
    pattern: &[f64],
    amplitude: f64,
    unit_s: f64,
    start_s: f64,
    total_s: f64,
    fs_hz: f64,
) -> Result<Vec<f64>, SysidError> {
    check_positive("unit_s", unit_s)?;
    let steps: Vec<(f64, f64)> = pattern
        .iter()
        .map(|&p| (p.abs() * unit_s, p.signum() * amplitude))
        .collect();
    pulses(&steps, start_s, total_s, fs_hz)
}

/// A step of `amplitude` at `start_s`.
///
/// # Errors
/// As [`pulses`].
pub fn step(
    amplitude: f64,
    start_s: f64,
    total_s: f64,
    fs_hz: f64,
) -> Result<Vec<f64>, SysidError> {
    pulses(&[(f64::INFINITY, amplitude)], start_s, total_s, fs_hz)
}

/// Decimates `x` by an integer `factor` after a zero-phase anti-aliasing low-pass filter.
///
/// The filter is a Blackman-windowed sinc FIR of `40 factor + 1` taps whose -6 dB point sits
/// at `0.42 / factor` cycles per input sample (0.84 of the new Nyquist frequency). The Blackman transition band is about `5.5 / taps` of the sample rate
/// (Oppenheim and Schafer, *Discrete-Time Signal Processing*, 3rd ed., Table 7.2), so the
/// passband is flat to about 70 % of the new Nyquist frequency and the stopband (about
/// -74 dB) begins before it. Applied centred, so no phase shift; the record is extended at
/// both ends by odd reflection so the edges do not droop.
///
/// # Errors
/// [`SysidError::OutOfRange`] for `factor == 0`.
pub fn decimate(x: &[f64], factor: usize) -> Result<Vec<f64>, SysidError> {
    if factor == 0 {
        return Err(SysidError::OutOfRange {
            field: "factor",
            value: 0.0,
            allowed: "1, 2, 3, ...",
        });
    }
    if factor == 1 || x.is_empty() {
        return Ok(x.to_vec());
    }
    let half = 20 * factor;
    let taps = 2 * half + 1;
    let fc = 0.42 / factor as f64; // cycles per input sample
    let mut h: Vec<f64> = (0..taps)
        .map(|i| {
            let m = i as f64 - half as f64;
            let sinc = if m == 0.0 {
                2.0 * fc
            } else {
                (2.0 * PI * fc * m).sin() / (PI * m)
            };
            let w = 0.42 - 0.5 * (2.0 * PI * i as f64 / (taps - 1) as f64).cos()
                + 0.08 * (4.0 * PI * i as f64 / (taps - 1) as f64).cos();
            sinc * w
        })
        .collect();
    let gain: f64 = h.iter().sum();
    h.iter_mut().for_each(|v| *v /= gain);
    let n = x.len() as isize;
    // Odd reflection about the end samples keeps value and slope continuous.
    let at = |i: isize| -> f64 {
        if i < 0 {
            let j = (-i).min(n - 1);
            2.0 * x[0] - x[j as usize]
        } else if i >= n {
            let j = (2 * (n - 1) - i).max(0);
            2.0 * x[(n - 1) as usize] - x[j as usize]
        } else {
            x[i as usize]
        }
    };
    // The reflected record laid out once, so the filter is a plain dot product per output
    // sample (the same products summed in the same order as indexing through `at`).
    let extended: Vec<f64> = (-(half as isize)..n + half as isize).map(at).collect();
    Ok((0..x.len())
        .step_by(factor)
        .map(|k| {
            h.iter()
                .zip(&extended[k..k + taps])
                .map(|(hi, xi)| hi * xi)
                .sum()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Instantaneous frequency (phase derivative by central difference) matches each law.
    #[test]
    fn sweep_frequency_laws() {
        let fs = 1000.0;
        for law in [
            SweepLaw::Linear,
            SweepLaw::Log,
            SweepLaw::Cifer { low_periods: 0 },
        ] {
            let s = Sweep {
                f0_hz: 0.5,
                f1_hz: 20.0,
                duration_s: 10.0,
                amplitude: 1.0,
                fade_s: 0.0,
                law,
            };
            let h = 1e-4;
            let f_at = |t: f64| (s.phase(t + h) - s.phase(t - h)) / (2.0 * h) / (2.0 * PI);
            // Start at f0 (exactly for linear/log; CIFER starts at w0 since K(0) = 0).
            assert!((f_at(h) - 0.5).abs() < 1e-3, "{law:?}: {}", f_at(h));
            // End at f1: exact for linear/log; CIFER's K(T) = C2 (e^4 - 1) = 1.00232, so
            // f(T) = f0 + 1.00232 (f1 - f0).
            let want_end = match law {
                SweepLaw::Cifer { .. } => 0.5 + 0.0187 * (4.0_f64.exp() - 1.0) * 19.5,
                _ => 20.0,
            };
            assert!((f_at(10.0 - h) - want_end).abs() < 1e-3, "{law:?}");
            let x = s.sample(fs).expect("valid sweep");
            assert_eq!(x.len(), 10001);
            assert!(x.iter().all(|v| v.abs() <= 1.0));
        }
    }

    #[test]
    fn cifer_low_periods_and_fade() {
        let s = Sweep {
            f0_hz: 0.5,
            f1_hz: 10.0,
            duration_s: 8.0,
            amplitude: 2.0,
            fade_s: 1.0,
            law: SweepLaw::Cifer { low_periods: 2 },
        };
        assert_eq!(s.total_duration_s(), 12.0);
        let x = s.sample(100.0).expect("valid sweep");
        assert_eq!(x.len(), 1201);
        // Fade: starts and ends at zero.
        assert!(x[0].abs() < 1e-12 && x[1200].abs() < 1e-9);
        // During the low periods (after the fade), a sine at 0.5 Hz: t = 1.5 s gives
        // 2 sin(2 pi 0.5 (1.5 - 4)) = 2 sin(-2.5 pi) = -2.
        assert!((x[150] + 2.0).abs() < 1e-9, "{}", x[150]);
    }

    #[test]
    fn pulse_shapes() {
        let d = multistep(DOUBLET, 1.0, 0.5, 1.0, 3.0, 10.0).expect("valid");
        assert_eq!(d[9], 0.0);
        assert_eq!(d[10], 1.0);
        assert_eq!(d[15], -1.0);
        assert_eq!(d[20], 0.0);
        let m = multistep(MULTISTEP_3211, 1.0, 0.1, 0.0, 1.0, 100.0).expect("valid");
        let sum: f64 = m.iter().sum();
        // 30 - 20 + 10 - 10 samples.
        assert!((sum - 10.0).abs() < 1e-12);
        let st = step(2.0, 0.5, 1.0, 10.0).expect("valid");
        assert_eq!((st[4], st[5], st[10]), (0.0, 2.0, 2.0));
        assert!(multistep(DOUBLET, 1.0, -1.0, 0.0, 1.0, 10.0).is_err());
    }

    /// A sine in the passband passes with its amplitude and phase; one above the new Nyquist
    /// frequency is suppressed by more than 60 dB (the Blackman stopband is ~74 dB).
    #[test]
    fn decimation_passes_band_and_rejects_alias() {
        let fs = 1000.0;
        let factor = 5; // new Nyquist 100 Hz
        let n = 5000;
        let sine = |f: f64| -> Vec<f64> {
            (0..n)
                .map(|k| (2.0 * PI * f * k as f64 / fs).sin())
                .collect()
        };
        let pass = decimate(&sine(30.0), factor).expect("valid");
        let stop = decimate(&sine(170.0), factor).expect("valid");
        // Away from the edges (filter half-length 100 samples = 20 decimated samples).
        for (k, v) in pass.iter().enumerate().skip(30).take(900) {
            let want = (2.0 * PI * 30.0 * (k * factor) as f64 / fs).sin();
            // Blackman passband ripple ~2e-4.
            assert!((v - want).abs() < 2e-3, "{k}: {v} vs {want}");
        }
        let peak = stop[30..970].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(peak < 1e-3, "alias leak {peak}");
    }
}
