//! The frequency sweep's phase law, shared by the simulator's excitations and the
//! identification's sampled sweeps (one formula, so that a sweep flown and a sweep analysed
//! are the same signal).

use std::f64::consts::PI;

/// How a sweep's frequency runs from `f0` to `f1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChirpLaw {
    /// `f(t) = f0 + (f1 - f0) t / D`.
    Linear,
    /// `f(t) = f0 (f1 / f0)^(t / D)`.
    Log,
    /// The CIFER practice sweep, `omega(t) = omega0 + (omega1 - omega0) C2 (exp(C1 t / D) - 1)`
    /// with `C1 = 4`, `C2 = 0.0187` (Tischler & Remple 2012, ch 5).
    Cifer,
}

/// The phase (rad) `phi(t) = 2 pi int_0^t f` of a sweep from `f0_hz` to `f1_hz` over
/// `duration_s`, at `t_s` into it:
/// `2 pi (f0 t + (f1 - f0) t^2 / (2 D))` (linear) or `2 pi f0 D (k^(t/D) - 1) / ln k`,
/// `k = f1 / f0` (log; `2 pi f0 t` when `f1 = f0`).
///
/// ```
/// use haltere_lti::signal::{ChirpLaw, chirp_phase};
/// // a log sweep's instantaneous frequency at the end is f1
/// let (f0, f1, d, h) = (0.5, 20.0, 10.0, 1e-6);
/// let f_end = (chirp_phase(ChirpLaw::Log, f0, f1, d, d) - chirp_phase(ChirpLaw::Log, f0, f1, d, d - h))
///     / (2.0 * std::f64::consts::PI * h);
/// assert!((f_end - f1).abs() < 1e-3 * f1);
/// ```
pub fn chirp_phase(law: ChirpLaw, f0_hz: f64, f1_hz: f64, duration_s: f64, t_s: f64) -> f64 {
    let (f0, f1, t_end) = (f0_hz, f1_hz, duration_s);
    match law {
        ChirpLaw::Linear => 2.0 * PI * (f0 * t_s + (f1 - f0) * t_s * t_s / (2.0 * t_end)),
        ChirpLaw::Log => {
            let k = (f1 / f0).ln();
            if k.abs() < 1e-12 {
                2.0 * PI * f0 * t_s
            } else {
                2.0 * PI * f0 * t_end / k * ((k * t_s / t_end).exp() - 1.0)
            }
        }
        ChirpLaw::Cifer => {
            const C1: f64 = 4.0;
            const C2: f64 = 0.0187;
            let (w0, w1) = (2.0 * PI * f0, 2.0 * PI * f1);
            w0 * t_s + (w1 - w0) * C2 * (t_end / C1 * ((C1 * t_s / t_end).exp() - 1.0) - t_s)
        }
    }
}
