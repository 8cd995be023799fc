//! Kinematic programs (MODEL.md section 2; Faruque 2011 eqs 2.2, 2.3, 3.1, 5.3, 8.3) and their
//! least-squares fits with R^2 and parameter uncertainty.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// A closed-form periodic angle history, evaluated at `2 pi f t`. Angles in rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "program", rename_all = "snake_case")]
pub enum Program {
    /// `A cos(2 pi f t + phase) + offset` (eq 3.1 / 5.2).
    Sinusoid {
        /// Amplitude A.
        amplitude_rad: f64,
        /// Phase.
        phase_rad: f64,
        /// Offset.
        offset_rad: f64,
    },
    /// Stretched sinusoid, eq 2.2:
    /// `Phi cos(2 pi f t + psi1) (d cos^2(pi f t + psi2) + 1) + offset`.
    Eq22 {
        /// Amplitude Phi.
        amplitude_rad: f64,
        /// Phase psi1.
        phase1_rad: f64,
        /// Stretch parameter d.
        stretch: f64,
        /// Phase psi2 of the stretch.
        phase2_rad: f64,
        /// Offset phi_off.
        offset_rad: f64,
    },
    /// Smoothed square wave, eq 5.3 / 8.3: `A tanh(b sin(2 pi f t + zeta)) + u_d`; the
    /// dissertation uses b = 2.7 and does not normalise by tanh(b), and neither does this.
    Tanh {
        /// Amplitude A (alpha_max).
        amplitude_rad: f64,
        /// Sharpness b.
        sharpness: f64,
        /// Phase zeta.
        phase_rad: f64,
        /// Up/down asymmetry u_d.
        offset_rad: f64,
    },
    /// Combined sinusoid and square wave, eq 2.3:
    /// `A1 [0.5 tanh(b1 sin(w t + psi_e)) + 0.48] sin^2(w t + psi + psi_e)
    ///  + A2 [0.5 tanh(b2 sin(w t + psi_c)) + 0.48] tanh(3 sin(w t + psi_c)) + d`, w = 2 pi f.
    Eq23 {
        /// A1.
        a1_rad: f64,
        /// b1.
        b1: f64,
        /// psi_e.
        psi_e_rad: f64,
        /// psi.
        psi_rad: f64,
        /// A2.
        a2_rad: f64,
        /// b2.
        b2: f64,
        /// psi_c.
        psi_c_rad: f64,
        /// d.
        offset_rad: f64,
    },
}

impl Program {
    /// Value at time `t_s` for wingbeat frequency `freq_hz`.
    pub fn eval(&self, freq_hz: f64, t_s: f64) -> f64 {
        self.eval_phase(2.0 * PI * freq_hz * t_s)
    }

    /// Value at wingbeat phase `w` = 2 pi f t (rad).
    pub fn eval_phase(&self, w: f64) -> f64 {
        match *self {
            Program::Sinusoid {
                amplitude_rad,
                phase_rad,
                offset_rad,
            } => amplitude_rad * (w + phase_rad).cos() + offset_rad,
            Program::Eq22 {
                amplitude_rad,
                phase1_rad,
                stretch,
                phase2_rad,
                offset_rad,
            } => {
                amplitude_rad
                    * (w + phase1_rad).cos()
                    * (stretch * (0.5 * w + phase2_rad).cos().powi(2) + 1.0)
                    + offset_rad
            }
            Program::Tanh {
                amplitude_rad,
                sharpness,
                phase_rad,
                offset_rad,
            } => amplitude_rad * (sharpness * (w + phase_rad).sin()).tanh() + offset_rad,
            Program::Eq23 {
                a1_rad,
                b1,
                psi_e_rad,
                psi_rad,
                a2_rad,
                b2,
                psi_c_rad,
                offset_rad,
            } => {
                a1_rad
                    * (0.5 * (b1 * (w + psi_e_rad).sin()).tanh() + 0.48)
                    * (w + psi_rad + psi_e_rad).sin().powi(2)
                    + a2_rad
                        * (0.5 * (b2 * (w + psi_c_rad).sin()).tanh() + 0.48)
                        * (3.0 * (w + psi_c_rad).sin()).tanh()
                    + offset_rad
            }
        }
    }
}
