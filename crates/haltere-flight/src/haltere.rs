//! Haltere rate feedback (Faruque 2011, sec 3.3.1.1 and Fig 3.6; MODEL sec 6).
//!
//! The halteres act as rate gyros: band-pass filtered body rates `p, q, r` feed the kinematic
//! inputs, `q -> phi_off` and/or `beta`, `p -> Phi_d`, optionally `r -> beta_d`, with the
//! static form `u = -K x` of eq 6.3 (positive gains oppose the rate when the control
//! derivative is positive, as `M_phioff` is).
//!
//! The haltere beats once per wingstroke in antiphase with the wings, and the wings change
//! their kinematics at most once per stroke (MODEL sec 2), so the feedback is a discrete-time
//! system at the stroke rate: its input is the stroke-mean body rate of the stroke just
//! flown, and its output sets the next stroke's inputs (one stroke of transport delay). The
//! band-pass is `order` first-order high-pass sections at `band_low_hz` in cascade with
//! `order` first-order low-pass sections at `band_high_hz`, each discretised by the bilinear
//! (Tustin) transform prewarped at its corner, so that the discrete filter has exactly the
//! continuous prototype's gain at each corner (Oppenheim & Schafer 2010, sec 7.2). The
//! coefficients are recomputed each stroke from that stroke's length, because the stroke
//! period changes when the frequency is a control input.

use serde::{Deserialize, Serialize};

use crate::kinematics::{Input, Inputs};
use crate::vehicle::HaltereSpec;

/// A first-order section `(b1 s + b0) / (s + a0)` in direct form, discretised by Tustin.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    high_pass: bool,
    corner_rad_s: f64,
    x_prev: f64,
    y_prev: f64,
}

impl Section {
    fn step(&mut self, x: f64, dt_s: f64) -> f64 {
        let k = 2.0 / dt_s;
        // Prewarped corner: the discrete gain at the corner equals the prototype's.
        let wa = k * (0.5 * self.corner_rad_s * dt_s).tan();
        let (b1, b0) = if self.high_pass {
            (1.0, 0.0)
        } else {
            (0.0, wa)
        };
        let y =
            ((b1 * k + b0) * x + (b0 - b1 * k) * self.x_prev - (wa - k) * self.y_prev) / (k + wa);
        self.x_prev = x;
        self.y_prev = y;
        y
    }
}

/// The haltere band-pass: `order` high-pass and `order` low-pass first-order sections.
#[derive(Debug, Clone, PartialEq)]
pub struct BandPass {
    sections: Vec<Section>,
}

impl BandPass {
    /// A band-pass with corners `low_hz < high_hz` and `order` sections per corner, at rest.
    pub fn new(low_hz: f64, high_hz: f64, order: u32) -> Self {
        let mut sections = Vec::new();
        for _ in 0..order {
            sections.push(Section {
                high_pass: true,
                corner_rad_s: 2.0 * std::f64::consts::PI * low_hz,
                x_prev: 0.0,
                y_prev: 0.0,
            });
            sections.push(Section {
                high_pass: false,
                corner_rad_s: 2.0 * std::f64::consts::PI * high_hz,
                x_prev: 0.0,
                y_prev: 0.0,
            });
        }
        Self { sections }
    }

    /// Filters one sample taken `dt_s` after the previous one.
    pub fn step(&mut self, x: f64, dt_s: f64) -> f64 {
        self.sections.iter_mut().fold(x, |v, s| s.step(v, dt_s))
    }

    /// The continuous prototype's gain `|H(j omega)|`.
    pub fn prototype_gain(low_hz: f64, high_hz: f64, order: u32, omega_rad_s: f64) -> f64 {
        let wl = 2.0 * std::f64::consts::PI * low_hz;
        let wh = 2.0 * std::f64::consts::PI * high_hz;
        let hp = omega_rad_s / omega_rad_s.hypot(wl);
        let lp = wh / omega_rad_s.hypot(wh);
        (hp * lp).powi(order as i32)
    }
}

/// Which haltere axes feed back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HaltereAxes {
    /// Pitch rate `q` to `phi_off` and `beta`.
    pub pitch: bool,
    /// Roll rate `p` to `Phi_d`.
    pub roll: bool,
    /// Yaw rate `r` to `beta_d`.
    pub yaw: bool,
}

impl HaltereAxes {
    /// All three axes on (axes with zero gain in the vehicle file contribute nothing).
    pub const ALL: HaltereAxes = HaltereAxes {
        pitch: true,
        roll: true,
        yaw: true,
    };
    /// No feedback.
    pub const NONE: HaltereAxes = HaltereAxes {
        pitch: false,
        roll: false,
        yaw: false,
    };
}

/// The gains of the haltere loop, rad of input per rad/s of filtered rate (eq 6.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HaltereGains {
    /// `q -> phi_off`.
    pub q_to_phi_off: f64,
    /// `q -> beta`.
    pub q_to_beta: f64,
    /// `p -> Phi_d`.
    pub p_to_phi_d: f64,
    /// `r -> beta_d`.
    pub r_to_beta_d: f64,
}

impl HaltereGains {
    /// The vehicle file's gains.
    pub fn from_spec(h: &HaltereSpec) -> Self {
        Self {
            q_to_phi_off: h.pitch_rate_to_stroke_offset,
            q_to_beta: h.pitch_rate_to_stroke_plane,
            p_to_phi_d: h.roll_rate_to_differential_amplitude,
            r_to_beta_d: h.yaw_rate_to_differential_stroke_plane,
        }
    }

    /// All gains multiplied by `k` (a root-locus style gain factor, Faruque 2011 sec 6.2).
    pub fn scaled(self, k: f64) -> Self {
        Self {
            q_to_phi_off: k * self.q_to_phi_off,
            q_to_beta: k * self.q_to_beta,
            p_to_phi_d: k * self.p_to_phi_d,
            r_to_beta_d: k * self.r_to_beta_d,
        }
    }
}

/// The haltere feedback loop with its filter state.
#[derive(Debug, Clone, PartialEq)]
pub struct HaltereFeedback {
    /// Gains.
    pub gains: HaltereGains,
    /// Axes switched on.
    pub axes: HaltereAxes,
    filters: [BandPass; 3],
}

impl HaltereFeedback {
    /// The vehicle file's haltere with the given axes switched on, filters at rest.
    pub fn new(spec: &HaltereSpec, axes: HaltereAxes) -> Self {
        Self::with_gains(spec, HaltereGains::from_spec(spec), axes)
    }

    /// The vehicle file's filter with other gains.
    pub fn with_gains(spec: &HaltereSpec, gains: HaltereGains, axes: HaltereAxes) -> Self {
        let f = || BandPass::new(spec.band_low_hz, spec.band_high_hz, spec.filter_order);
        Self {
            gains,
            axes,
            filters: [f(), f(), f()],
        }
    }

    /// Feeds the stroke-mean rates `(p, q, r)` of the stroke just flown (length `dt_s`) and
    /// returns the input increments for the next stroke.
    pub fn update(&mut self, rates_rad_s: [f64; 3], dt_s: f64) -> Inputs {
        let pf = self.filters[0].step(rates_rad_s[0], dt_s);
        let qf = self.filters[1].step(rates_rad_s[1], dt_s);
        let rf = self.filters[2].step(rates_rad_s[2], dt_s);
        let g = self.gains;
        let mut d = Inputs::default();
        if self.axes.pitch {
            d.set(Input::PhiOff, -g.q_to_phi_off * qf);
            d.set(Input::Beta, -g.q_to_beta * qf);
        }
        if self.axes.roll {
            d.set(Input::PhiD, -g.p_to_phi_d * pf);
        }
        if self.axes.yaw {
            d.set(Input::BetaD, -g.r_to_beta_d * rf);
        }
        d
    }

    /// The inputs this loop can move.
    pub fn channels(&self) -> Vec<Input> {
        let g = self.gains;
        let mut c = Vec::new();
        if self.axes.pitch && g.q_to_phi_off != 0.0 {
            c.push(Input::PhiOff);
        }
        if self.axes.pitch && g.q_to_beta != 0.0 {
            c.push(Input::Beta);
        }
        if self.axes.roll && g.p_to_phi_d != 0.0 {
            c.push(Input::PhiD);
        }
        if self.axes.yaw && g.r_to_beta_d != 0.0 {
            c.push(Input::BetaD);
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Steady-state gain of the discrete filter to a sampled sinusoid, measured by projecting
    /// the last whole periods of the output on sin and cos.
    fn measured_gain(low: f64, high: f64, order: u32, f_hz: f64, fs_hz: f64) -> f64 {
        let mut bp = BandPass::new(low, high, order);
        let dt = 1.0 / fs_hz;
        // Settle for 40 time constants of the slowest corner, then measure 40 periods (a
        // whole number of samples at every test frequency).
        let settle = (40.0 / (2.0 * PI * low)).max(40.0 / f_hz);
        let n_settle = (settle * fs_hz).ceil() as usize;
        let per = fs_hz / f_hz;
        let n_meas = (40.0 * per).round() as usize;
        let (mut s, mut c) = (0.0, 0.0);
        for k in 0..n_settle + n_meas {
            let ph = 2.0 * PI * f_hz * k as f64 * dt;
            let y = bp.step(ph.sin(), dt);
            if k >= n_settle {
                s += y * ph.sin();
                c += y * ph.cos();
            }
        }
        2.0 * s.hypot(c) / n_meas as f64
    }

    #[test]
    fn discrete_filter_is_the_warped_prototype() {
        // The bilinear transform maps omega to omega_a = (2/T) tan(omega T / 2), and the
        // prewarping makes each section's corner exact, so the discrete gain at frequency w is
        // the prototype's gain with each section evaluated at its own warped ratio. At the
        // corners themselves the section of that corner has the prototype's gain exactly, and
        // the other corner's warping changes its section's gain by less than (f_l/f_h)^2 per
        // order (2e-5 for three orders). The projection over 40 whole periods with a
        // settled filter is exact to the transient left (e^-40) and rounding: 1e-6.
        let fs = 250.0;
        for order in [1, 2, 3] {
            for &f in &[0.1, 2.0, 10.0, 40.0, 62.5] {
                let got = measured_gain(0.1, 40.0, order, f, fs);
                let t = 1.0 / fs;
                let warp = |w: f64| (0.5 * w * t).tan();
                let w = 2.0 * PI * f;
                let (wl, wh) = (2.0 * PI * 0.1, 2.0 * PI * 40.0);
                let rl = warp(w) / warp(wl);
                let rh = warp(w) / warp(wh);
                let want = ((rl / rl.hypot(1.0)) * (1.0 / rh.hypot(1.0))).powi(order as i32);
                assert!(
                    (got - want).abs() < 1e-6,
                    "order {order} f {f}: {got} vs {want}"
                );
                if f == 40.0 || f == 0.1 {
                    let proto = BandPass::prototype_gain(0.1, 40.0, order, w);
                    assert!((got - proto).abs() < 2e-5, "corner {f}: {got} vs {proto}");
                }
            }
        }
    }

    #[test]
    fn feedback_opposes_the_rate_on_the_axes_switched_on() {
        let spec = HaltereSpec {
            pitch_rate_to_stroke_offset: 0.004,
            pitch_rate_to_stroke_plane: 0.002,
            roll_rate_to_differential_amplitude: 0.001,
            yaw_rate_to_differential_stroke_plane: 0.003,
            band_low_hz: 0.1,
            band_high_hz: 40.0,
            filter_order: 1,
        };
        let mut h = HaltereFeedback::new(
            &spec,
            HaltereAxes {
                pitch: true,
                roll: false,
                yaw: true,
            },
        );
        let d = h.update([1.0, 2.0, 3.0], 1.0 / 250.0);
        assert!(d.get(Input::PhiOff) < 0.0 && d.get(Input::Beta) < 0.0);
        assert_eq!(d.get(Input::PhiD), 0.0);
        assert!(d.get(Input::BetaD) < 0.0);
        // The first output of the cascade to a step x is x * HP(first) * LP(first): the ratio
        // between channels is the ratio of gain times rate.
        let ratio = d.get(Input::PhiOff) / d.get(Input::Beta);
        assert!((ratio - 2.0).abs() < 1e-12);
        let ratio = d.get(Input::BetaD) / d.get(Input::PhiOff);
        assert!((ratio - (0.003 * 3.0) / (0.004 * 2.0)).abs() < 1e-12);
        assert_eq!(h.channels(), vec![Input::PhiOff, Input::Beta, Input::BetaD]);
    }
}
