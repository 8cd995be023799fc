//! Kinematic programs (MODEL.md section 2; Faruque 2011 eqs 2.2, 2.3, 3.1, 5.3, 8.3) and their
//! least-squares fits with R^2 and parameter uncertainty.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// The sharpness of the flight model's tanh pitch program (Faruque 2011, eq 5.3), the
/// start of a tanh fit and the value of the synthetic model's pitch; the same number as
/// `haltere_flight::kinematics::TANH_SHARPNESS`, which this crate does not depend on.
pub const TANH_SHARPNESS: f64 = 2.7;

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

/// Which program to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ProgramKind {
    /// [`Program::Sinusoid`].
    Sinusoid,
    /// [`Program::Eq22`].
    Eq22,
    /// [`Program::Tanh`].
    Tanh,
    /// [`Program::Eq23`].
    Eq23,
}

impl ProgramKind {
    /// Parses `sinusoid`, `eq2.2`, `tanh`, `eq2.3`.
    pub fn parse(s: &str) -> Result<Self, crate::DigitizeError> {
        match s {
            "sinusoid" => Ok(Self::Sinusoid),
            "eq2.2" => Ok(Self::Eq22),
            "tanh" => Ok(Self::Tanh),
            "eq2.3" => Ok(Self::Eq23),
            other => Err(crate::DigitizeError::Views(format!(
                "unknown program {other:?}; known: sinusoid, eq2.2, tanh, eq2.3"
            ))),
        }
    }

    /// Parameter names, in the order of [`Program::params`].
    pub fn names(self) -> &'static [&'static str] {
        match self {
            Self::Sinusoid => &["amplitude_rad", "phase_rad", "offset_rad"],
            Self::Eq22 => &[
                "amplitude_rad",
                "phase1_rad",
                "stretch",
                "phase2_rad",
                "offset_rad",
            ],
            Self::Tanh => &["amplitude_rad", "sharpness", "phase_rad", "offset_rad"],
            Self::Eq23 => &[
                "a1_rad",
                "b1",
                "psi_e_rad",
                "psi_rad",
                "a2_rad",
                "b2",
                "psi_c_rad",
                "offset_rad",
            ],
        }
    }
}

impl Program {
    /// Its kind.
    pub fn kind(&self) -> ProgramKind {
        match self {
            Program::Sinusoid { .. } => ProgramKind::Sinusoid,
            Program::Eq22 { .. } => ProgramKind::Eq22,
            Program::Tanh { .. } => ProgramKind::Tanh,
            Program::Eq23 { .. } => ProgramKind::Eq23,
        }
    }

    /// Parameters as a vector (order of [`ProgramKind::names`]).
    pub fn params(&self) -> Vec<f64> {
        match *self {
            Program::Sinusoid {
                amplitude_rad,
                phase_rad,
                offset_rad,
            } => vec![amplitude_rad, phase_rad, offset_rad],
            Program::Eq22 {
                amplitude_rad,
                phase1_rad,
                stretch,
                phase2_rad,
                offset_rad,
            } => {
                vec![amplitude_rad, phase1_rad, stretch, phase2_rad, offset_rad]
            }
            Program::Tanh {
                amplitude_rad,
                sharpness,
                phase_rad,
                offset_rad,
            } => {
                vec![amplitude_rad, sharpness, phase_rad, offset_rad]
            }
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
                vec![
                    a1_rad, b1, psi_e_rad, psi_rad, a2_rad, b2, psi_c_rad, offset_rad,
                ]
            }
        }
    }

    /// A program of `kind` from its parameter vector.
    pub fn from_params(kind: ProgramKind, p: &[f64]) -> Self {
        match kind {
            ProgramKind::Sinusoid => Program::Sinusoid {
                amplitude_rad: p[0],
                phase_rad: p[1],
                offset_rad: p[2],
            },
            ProgramKind::Eq22 => Program::Eq22 {
                amplitude_rad: p[0],
                phase1_rad: p[1],
                stretch: p[2],
                phase2_rad: p[3],
                offset_rad: p[4],
            },
            ProgramKind::Tanh => Program::Tanh {
                amplitude_rad: p[0],
                sharpness: p[1],
                phase_rad: p[2],
                offset_rad: p[3],
            },
            ProgramKind::Eq23 => Program::Eq23 {
                a1_rad: p[0],
                b1: p[1],
                psi_e_rad: p[2],
                psi_rad: p[3],
                a2_rad: p[4],
                b2: p[5],
                psi_c_rad: p[6],
                offset_rad: p[7],
            },
        }
    }
}

/// A fitted program with its quality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// The fitted program.
    pub program: Program,
    /// Coefficient of determination R^2 = 1 - SSR / SST.
    pub r_squared: f64,
    /// Standard error of each parameter (order of [`ProgramKind::names`]):
    /// sqrt of the diagonal of s^2 (J^T J)^-1, s^2 = SSR / (n - p).
    pub std_errors: Vec<f64>,
    /// RMS residual.
    pub rms: f64,
}

struct Problem<'a> {
    kind: ProgramKind,
    w: &'a [f64],
    y: &'a [f64],
    p: nalgebra::DVector<f64>,
}

impl Problem<'_> {
    fn residuals_at(&self, p: &[f64]) -> nalgebra::DVector<f64> {
        let prog = Program::from_params(self.kind, p);
        nalgebra::DVector::from_iterator(
            self.w.len(),
            self.w
                .iter()
                .zip(self.y)
                .map(|(w, y)| prog.eval_phase(*w) - y),
        )
    }

    /// Jacobian by central differences (step 1e-6 relative, at least 1e-7): the programs
    /// are smooth and cheap, and this keeps one code path for all four.
    fn jac_at(&self, p: &[f64]) -> nalgebra::DMatrix<f64> {
        let mut j = nalgebra::DMatrix::zeros(self.w.len(), p.len());
        for k in 0..p.len() {
            let h = (1e-6 * p[k].abs()).max(1e-7);
            let (mut a, mut b) = (p.to_vec(), p.to_vec());
            a[k] += h;
            b[k] -= h;
            let col = (self.residuals_at(&a) - self.residuals_at(&b)) / (2.0 * h);
            j.set_column(k, &col);
        }
        j
    }
}

impl levenberg_marquardt::LeastSquaresProblem<f64, nalgebra::Dyn, nalgebra::Dyn> for Problem<'_> {
    type ResidualStorage = nalgebra::VecStorage<f64, nalgebra::Dyn, nalgebra::U1>;
    type JacobianStorage = nalgebra::VecStorage<f64, nalgebra::Dyn, nalgebra::Dyn>;
    type ParameterStorage = nalgebra::VecStorage<f64, nalgebra::Dyn, nalgebra::U1>;

    fn set_params(&mut self, x: &nalgebra::DVector<f64>) {
        self.p.copy_from(x);
    }
    fn params(&self) -> nalgebra::DVector<f64> {
        self.p.clone()
    }
    fn residuals(&self) -> Option<nalgebra::DVector<f64>> {
        Some(self.residuals_at(self.p.as_slice()))
    }
    fn jacobian(&self) -> Option<nalgebra::DMatrix<f64>> {
        Some(self.jac_at(self.p.as_slice()))
    }
}

/// Initial guesses from the first Fourier harmonic and the range of the data.
fn starts(kind: ProgramKind, w: &[f64], y: &[f64]) -> Vec<Vec<f64>> {
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    let a1 = 2.0 / n
        * w.iter()
            .zip(y)
            .map(|(w, y)| (y - mean) * w.cos())
            .sum::<f64>();
    let b1 = 2.0 / n
        * w.iter()
            .zip(y)
            .map(|(w, y)| (y - mean) * w.sin())
            .sum::<f64>();
    let amp = a1.hypot(b1);
    // y ~ amp cos(w + ph): a1 = amp cos ph, b1 = -amp sin ph
    let ph = (-b1).atan2(a1);
    let half_range = 0.5
        * (y.iter().copied().fold(f64::MIN, f64::max) - y.iter().copied().fold(f64::MAX, f64::min));
    let sin_ph = ph + std::f64::consts::FRAC_PI_2; // cos(w + ph) = sin(w + ph + pi/2)
    use std::f64::consts::PI;
    match kind {
        ProgramKind::Sinusoid => vec![vec![amp, ph, mean]],
        ProgramKind::Eq22 => {
            let mut v = Vec::new();
            for d in [0.3, -0.3] {
                for k in 0..4 {
                    v.push(vec![amp, ph, d, k as f64 * PI / 4.0, mean]);
                }
            }
            v
        }
        ProgramKind::Tanh => vec![
            vec![half_range, TANH_SHARPNESS, sin_ph, mean],
            vec![amp, 1.0, sin_ph, mean],
        ],
        ProgramKind::Eq23 => {
            let mut v = Vec::new();
            for k in 0..4 {
                let pe = k as f64 * PI / 2.0;
                v.push(vec![
                    half_range,
                    2.0,
                    pe,
                    0.0,
                    half_range,
                    2.0,
                    sin_ph,
                    mean - 0.5 * half_range,
                ]);
                v.push(vec![
                    half_range,
                    2.0,
                    pe,
                    PI / 2.0,
                    0.5 * half_range,
                    2.0,
                    sin_ph,
                    mean,
                ]);
            }
            v
        }
    }
}

/// Maps parameters to a canonical representative of their equivalence class, so that a
/// fit can be compared with a prescription: amplitudes positive (phase shifted by pi),
/// tanh sharpness positive, and for eq 2.2 the stretch non-negative, using
/// `d cos^2(x + pi/2) = d - d cos^2 x`, i.e. (Phi, d, psi2) ~ (Phi (1 + d), -d / (1 + d),
/// psi2 + pi/2); phases wrapped to (-pi, pi] (psi2 to (-pi/2, pi/2], cos^2 has period pi).
pub fn canonical(kind: ProgramKind, p: &[f64]) -> Vec<f64> {
    use std::f64::consts::PI;
    let wrap = |a: f64| {
        let a = (a + PI).rem_euclid(2.0 * PI) - PI;
        if a <= -PI { a + 2.0 * PI } else { a }
    };
    let wrap_half = |a: f64| crate::angles::wrap_half_turn(a);
    let mut p = p.to_vec();
    match kind {
        ProgramKind::Sinusoid => {
            if p[0] < 0.0 {
                p[0] = -p[0];
                p[1] += PI;
            }
            p[1] = wrap(p[1]);
        }
        ProgramKind::Eq22 => {
            if p[2] < 0.0 && p[2] > -1.0 {
                let d = p[2];
                p[0] *= 1.0 + d;
                p[2] = -d / (1.0 + d);
                p[3] += PI / 2.0;
            }
            if p[0] < 0.0 {
                p[0] = -p[0];
                p[1] += PI;
            }
            p[1] = wrap(p[1]);
            p[3] = wrap_half(p[3]);
        }
        ProgramKind::Tanh => {
            if p[1] < 0.0 {
                p[1] = -p[1];
                p[0] = -p[0];
            }
            if p[0] < 0.0 {
                p[0] = -p[0];
                p[2] += PI;
            }
            p[2] = wrap(p[2]);
        }
        ProgramKind::Eq23 => {
            for k in [2, 3, 6] {
                p[k] = wrap(p[k]);
            }
        }
    }
    p
}

/// Fits a program of `kind` to samples `y` at absolute wingbeat phases `w = 2 pi f t`
/// (rad) by Levenberg-Marquardt (MINPACK-style, the `levenberg-marquardt` crate) from
/// several starts, keeping the smallest residual.
pub fn fit(kind: ProgramKind, w: &[f64], y: &[f64]) -> Result<Fit, crate::DigitizeError> {
    let np = kind.names().len();
    if w.len() != y.len() || y.len() <= np + 1 {
        return Err(crate::DigitizeError::NotEnoughData(format!(
            "{} samples for {} parameters",
            y.len(),
            np
        )));
    }
    if y.iter().chain(w).any(|v| !v.is_finite()) {
        return Err(crate::DigitizeError::NotEnoughData(
            "non-finite sample".into(),
        ));
    }
    let mut best: Option<(f64, Vec<f64>)> = None;
    for s in starts(kind, w, y) {
        let prob = Problem {
            kind,
            w,
            y,
            p: nalgebra::DVector::from_vec(s),
        };
        let (prob, report) = levenberg_marquardt::LevenbergMarquardt::new().minimize(prob);
        if report.termination.was_usage_issue() {
            continue;
        }
        let ssr = prob.residuals_at(prob.p.as_slice()).norm_squared();
        if ssr.is_finite() && best.as_ref().is_none_or(|b| ssr < b.0) {
            best = Some((ssr, prob.p.as_slice().to_vec()));
        }
    }
    let (ssr, p) = best.ok_or_else(|| crate::DigitizeError::FitFailed {
        program: format!("{kind:?}"),
        reason: "no start converged".into(),
    })?;
    let p = canonical(kind, &p);
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    let sst = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
    let prob = Problem {
        kind,
        w,
        y,
        p: nalgebra::DVector::from_vec(p.clone()),
    };
    let j = prob.jac_at(&p);
    let s2 = ssr / (n - np as f64);
    let cov = (j.transpose() * &j).try_inverse();
    let std_errors = match cov {
        Some(c) => (0..np).map(|k| (s2 * c[(k, k)]).max(0.0).sqrt()).collect(),
        None => vec![f64::INFINITY; np],
    };
    Ok(Fit {
        program: Program::from_params(kind, &p),
        r_squared: 1.0 - ssr / sst.max(f64::MIN_POSITIVE),
        std_errors,
        rms: (ssr / n).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsa::{average, downward_crossings};
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, Normal};

    /// Noisy synthetic record (2 deg white noise, 10 beats at 213 Hz sampled at 7002 Hz)
    /// averaged and fitted: each parameter within 4 of its reported standard errors of the
    /// truth (a 4-sigma band, so the test checks the uncertainty too) and R^2 > 0.9.
    /// `truth` sampled at 7002 Hz over 10.5 beats at 213 Hz with 2 deg white noise
    /// (seeded), cut into beats at the downward crossings of a cosine stroke and averaged
    /// into 64 phase bins.
    fn noisy_average(truth: &Program, seed: u64) -> crate::tsa::Averaged {
        let (f, fs) = (213.0, 7002.0);
        let mut rng = StdRng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 2f64.to_radians()).expect("valid sigma");
        let t: Vec<f64> = (0..(fs / f * 10.5) as usize)
            .map(|i| i as f64 / fs)
            .collect();
        let stroke: Vec<f64> = t
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * f * t).cos())
            .collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| truth.eval(f, *t) + noise.sample(&mut rng))
            .collect();
        let c = downward_crossings(&t, &stroke).expect("long enough");
        average(&t, &y, &c, 64).expect("enough beats")
    }

    fn recover(truth: Program, kind: ProgramKind, phase_params: &[usize]) -> Fit {
        let a = noisy_average(&truth, 7);
        let r = fit(kind, &a.absolute_phase_rad(), &a.mean).expect("fit");
        let (tp, fp) = (truth.params(), r.program.params());
        for k in 0..tp.len() {
            let mut d = fp[k] - tp[k];
            if phase_params.contains(&k) {
                d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
            }
            assert!(
                d.abs() <= 4.0 * r.std_errors[k] + 1e-3,
                "{}: fitted {} true {} (se {})",
                kind.names()[k],
                fp[k],
                tp[k],
                r.std_errors[k]
            );
        }
        assert!(r.r_squared > 0.9, "R^2 = {}", r.r_squared);
        println!(
            "{kind:?}: R^2 = {:.5}, rms = {:.3} deg, se = {:?}",
            r.r_squared,
            r.rms.to_degrees(),
            r.std_errors
        );
        r
    }

    #[test]
    fn eq22_recovered() {
        recover(
            Program::Eq22 {
                amplitude_rad: 55f64.to_radians(),
                phase1_rad: 0.3,
                stretch: 0.3,
                phase2_rad: 0.4,
                offset_rad: 3f64.to_radians(),
            },
            ProgramKind::Eq22,
            &[1],
        );
    }

    #[test]
    fn tanh_recovered() {
        recover(
            Program::Tanh {
                amplitude_rad: 45f64.to_radians(),
                sharpness: 2.7,
                phase_rad: 66f64.to_radians(),
                offset_rad: 2f64.to_radians(),
            },
            ProgramKind::Tanh,
            &[2],
        );
    }

    #[test]
    fn sinusoid_recovered() {
        recover(
            Program::Sinusoid {
                amplitude_rad: 74.9f64.to_radians(),
                phase_rad: -0.2,
                offset_rad: 0.05,
            },
            ProgramKind::Sinusoid,
            &[1],
        );
    }

    /// Eq 2.3 has strongly correlated parameters; the check is the fit quality: R^2 > 0.9
    /// and residual RMS at the averaged noise level (2 deg / sqrt(10 beats) ~ 0.63 deg,
    /// allowed 1.5x for a local minimum).
    #[test]
    fn eq23_fits_well() {
        let truth = Program::Eq23 {
            a1_rad: 40f64.to_radians(),
            b1: 2.0,
            psi_e_rad: 0.5,
            psi_rad: 0.3,
            a2_rad: 30f64.to_radians(),
            b2: 1.5,
            psi_c_rad: 1.2,
            offset_rad: 40f64.to_radians(),
        };
        let a = noisy_average(&truth, 3);
        let r = fit(ProgramKind::Eq23, &a.absolute_phase_rad(), &a.mean).expect("fit");
        println!(
            "Eq23: R^2 = {:.5}, rms = {:.3} deg",
            r.r_squared,
            r.rms.to_degrees()
        );
        assert!(r.r_squared > 0.9);
        assert!(r.rms.to_degrees() < 1.5 * 2.0 / 10f64.sqrt());
    }
}
