//! Structured state-space fits to frequency responses with the CIFER cost, Cramer-Rao
//! bounds, insensitivities and model-structure reduction (Tischler and Remple, *Aircraft and
//! Rotorcraft System Identification*, 2nd ed., AIAA 2012, ch. 11 and 12).
//!
//! # Cost
//! For each transfer function `l` with `n_w` selected frequencies (eq 11.7 of Tischler and
//! Remple; ARCHITECTURE.md):
//! `J_l = (20 / n_w) sum_w W_gamma [W_g (|T_c|_dB - |T|_dB)^2 + W_p (phase_c - phase)^2]`,
//! phases in degrees, `W_g = 1`, `W_p = 0.01745`, `W_gamma = [1.58 (1 - exp(-gamma^2))]^2`.
//! The fit minimises `sum_l J_l` with Levenberg-Marquardt (the `levenberg-marquardt` crate,
//! a port of MINPACK's `lmder`); the average `J = sum_l J_l / n_tf` is reported. The phase
//! error is `arg(T_c / T)`, so no unwrapping is involved.
//!
//! # Error bounds
//! With `r(theta)` the weighted residuals (so that `sum r^2 = sum_l J_l`) and `R = dr/dtheta`
//! (analytic: `dT = C M dA M B + C M dB + dC M B + dD - s dtau T`, `M = (sI - A)^-1`), CIFER's Fisher
//! information is `F = R^T R / s^2` with one pooled residual variance
//! `s^2 = sum r^2 / (N - p)` (`N` residuals, `p` parameters), and its Cramer-Rao bound is
//! `sqrt((F^-1)_ii)`. That pooled form assumes every residual has the same variance, but
//! the coherence weight `W_gamma` changes by at most a factor of two over `gamma^2` in
//! `[0.6, 1]` while the variance of a response estimate, `(1 - gamma^2) / (2 n_d
//! gamma^2)`, changes by orders of magnitude across the band. On sweep records of known
//! models the pooled bound was 1.3-2 times smaller than the scatter of the estimates over
//! noise seeds. The bound reported here is the standard deviation of the estimate itself,
//! by the heteroscedasticity-consistent (sandwich) covariance
//! `(R^T R)^-1 R^T diag(r_k^2 / (1 - h_kk)^2) R (R^T R)^-1`, `h_kk` the leverages
//! (White 1980, Econometrica 48(4), eq 3; the small-sample form HC3 of MacKinnon and
//! White 1985, J. Econometrics 29(3), which a fit of 20 points per response needs). It
//! equals the Cramer-Rao bound when the weights are the inverse variances and stays
//! honest when they are not. It also absorbs the part of a spectral bias
//! that the model cannot follow. `tests/identify_known.rs` checks it against the Monte
//! Carlo scatter. The insensitivity (the one-at-a-time deviation that raises the cost by
//! one pooled residual variance, eq 11.33-11.35 of Tischler and Remple) stays
//! `s / sqrt((R^T R)_ii)`. Both are quoted in percent of the parameter value; guideline
//! `CR <= 20 %`, insensitivity `<= 10 %`.

use nalgebra::{DMatrix, DVector, Dyn, Owned};
use num_complex::Complex64;

use crate::SysidError;
use crate::frf::Frf;
use crate::structure::{Entry, Structure};
use haltere_lti::StateSpace;

/// CIFER's gain weight.
pub const W_GAIN: f64 = 1.0;
/// CIFER's phase weight (per degree squared; 1 dB is worth 7.57 deg).
pub const W_PHASE: f64 = 0.01745;
/// The guideline Cramer-Rao bound, percent.
pub const CR_GUIDELINE_PERCENT: f64 = 20.0;
/// The guideline insensitivity, percent.
pub const INSENSITIVITY_GUIDELINE_PERCENT: f64 = 10.0;

/// CIFER's coherence weight `[1.58 (1 - exp(-gamma^2))]^2`.
pub fn coherence_weight(g2: f64) -> f64 {
    (1.58 * (1.0 - (-g2).exp())).powi(2)
}

/// The square roots of the weights of the gain (dB) and phase (deg) errors at one of `nw`
/// points of a transfer function with coherence `g2`: `sqrt(20 / n_w W_gamma W_g)` and
/// `sqrt(20 / n_w W_gamma W_p)`, so that the squared weighted errors sum to `J_l`.
pub fn point_weights(nw: usize, g2: f64) -> (f64, f64) {
    let w = 20.0 / nw as f64 * coherence_weight(g2);
    ((w * W_GAIN).sqrt(), (w * W_PHASE).sqrt())
}

/// The weighted gain and phase errors of a model response `t` against the measured `h` at
/// one of `nw` points with coherence `g2` (the phase error is `arg(t / h)`, no unwrapping):
/// the two residuals of the cost at that point.
pub fn weighted_errors(t: Complex64, h: Complex64, nw: usize, g2: f64) -> [f64; 2] {
    let (wg, wp) = point_weights(nw, g2);
    let ratio = t / h;
    [
        wg * (20.0 / std::f64::consts::LN_10) * ratio.norm().ln(),
        wp * (180.0 / std::f64::consts::PI) * ratio.arg(),
    ]
}

/// Measured frequency response of one output to one input at the selected frequencies.
#[derive(Debug, Clone, PartialEq)]
pub struct TfData {
    /// Index of the output in the structure's outputs.
    pub output: usize,
    /// Index of the input in the structure's inputs.
    pub input: usize,
    /// Selected frequencies.
    pub freq_hz: Vec<f64>,
    /// Measured response there.
    pub h: Vec<Complex64>,
    /// Coherence there.
    pub coherence: Vec<f64>,
}

/// Which of a response's coherent frequencies [`select`] fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Picks {
    /// Up to `n` log-spaced frequencies, CIFER's `n_w` (Tischler and Remple 2012, sec
    /// 11.3): the nearest coherent grid frequency to each log-spaced target, without
    /// repeats. For responses on a grid much finer than their resolution (the composite's),
    /// whose neighbouring points rest on the same data.
    LogSpaced(usize),
    /// Every coherent frequency at least `spacing` grid steps after the last one taken,
    /// from the lowest up. For the local estimator ([`crate::local`]) with `spacing = 2n +
    /// 1`: its estimates that many bins apart are fitted to disjoint sets of DFT bins, and
    /// the DFT of the output noise at distinct bins is uncorrelated (exactly for white
    /// noise over the whole record, asymptotically in the record length for noise with a
    /// smooth spectrum; Pintelon and Schoukens 2012), so the points are statistically
    /// independent, as the bounds of [`fit`] assume; and the fit uses every independent
    /// estimate of the band rather than a few of them.
    Independent {
        /// Grid steps between points, at least 1.
        spacing: usize,
    },
}

/// Picks, for every output/input pair of `frf`, the frequencies `picks` asks for in
/// `[min_hz, max_hz]` among those with coherence `>= coherence_min`. With `contiguous`,
/// only the longest coherent band counts: the longest run with no gap over
/// [`MAX_GAP_STEPS`] grid steps, which leaves out isolated points that noise lifted over
/// the threshold (their magnitudes are biased upward). Pairs without any usable frequency
/// are returned as errors in the second list, so a caller can warn and go on.
pub fn select(
    frf: &Frf,
    min_hz: f64,
    max_hz: f64,
    coherence_min: f64,
    picks: Picks,
    names: (&[String], &[String]),
    contiguous: bool,
) -> (Vec<TfData>, Vec<SysidError>) {
    let (outputs, inputs) = names;
    let mut data = Vec::new();
    let mut skipped = Vec::new();
    for o in 0..frf.n_outputs {
        for i in 0..frf.n_inputs {
            let usable: Vec<usize> = (0..frf.freq_hz.len())
                .filter(|&k| {
                    let f = frf.freq_hz[k];
                    f >= min_hz
                        && f <= max_hz
                        && frf.coherence_at(o, i, k) >= coherence_min
                        && frf.h_at(o, i, k).norm() > 0.0
                })
                .collect();
            let usable = if contiguous {
                longest_band(&usable)
            } else {
                usable
            };
            let (Some(&lo), Some(&hi)) = (usable.first(), usable.last()) else {
                skipped.push(SysidError::NoCoherentFrequency {
                    output: outputs.get(o).cloned().unwrap_or_default(),
                    input: inputs.get(i).cloned().unwrap_or_default(),
                    min_hz,
                    max_hz,
                    threshold: coherence_min,
                });
                continue;
            };
            let chosen = match picks {
                Picks::LogSpaced(points) => log_spaced(frf, &usable, points, lo, hi),
                Picks::Independent { spacing } => {
                    let mut chosen: Vec<usize> = Vec::new();
                    for &k in &usable {
                        if chosen.last().is_none_or(|&l| k - l >= spacing.max(1)) {
                            chosen.push(k);
                        }
                    }
                    chosen
                }
            };
            data.push(TfData {
                output: o,
                input: i,
                freq_hz: chosen.iter().map(|&k| frf.freq_hz[k]).collect(),
                h: chosen.iter().map(|&k| frf.h_at(o, i, k)).collect(),
                coherence: chosen.iter().map(|&k| frf.coherence_at(o, i, k)).collect(),
            });
        }
    }
    (data, skipped)
}

/// The usable grid index nearest (in log frequency) to each of `points` log-spaced targets
/// from `frf.freq_hz[lo]` to `frf.freq_hz[hi]`, without repeats.
fn log_spaced(frf: &Frf, usable: &[usize], points: usize, lo: usize, hi: usize) -> Vec<usize> {
    let (f_lo, f_hi) = (frf.freq_hz[lo], frf.freq_hz[hi]);
    let mut chosen: Vec<usize> = Vec::new();
    for t in 0..points {
        let frac = if points > 1 {
            t as f64 / (points - 1) as f64
        } else {
            0.0
        };
        let target = f_lo * (f_hi / f_lo).powf(frac);
        let k = *usable
            .iter()
            .min_by(|a, b| {
                let da = (frf.freq_hz[**a] / target).ln().abs();
                let db = (frf.freq_hz[**b] / target).ln().abs();
                da.total_cmp(&db)
            })
            .expect("usable is not empty");
        if !chosen.contains(&k) {
            chosen.push(k);
        }
    }
    chosen
}

/// Grid steps a coherent band may skip: four steps of the default grid (a quarter of the
/// longest window's bin each) are one resolution bin, narrower than any dip a response
/// of these models can have between its coherent stretches.
pub const MAX_GAP_STEPS: usize = 4;

/// The longest run of grid indices with no gap over [`MAX_GAP_STEPS`]. Fitting only a
/// response's contiguous coherent band, as an analyst choosing each response's range
/// would, avoids the isolated points where noise alone lifted the coherence estimate over
/// the threshold: those points are selected because their noise happened to align with
/// the input, so their magnitudes are biased upward (on the lateral test model, Y_v by
/// -5 % and Y_Phi_d by -11 % over noise seeds, 1.3 bounds, against 0.1-0.2 % with the
/// band rule). It is a choice, not a default: where a response has genuinely coherent
/// stretches on both sides of a dip (an anti-resonance, or the low band of a flown
/// record), keeping only the longest drops real information.
fn longest_band(idx: &[usize]) -> Vec<usize> {
    let mut best: &[usize] = &[];
    let mut start = 0;
    for k in 1..=idx.len() {
        if k == idx.len() || idx[k] - idx[k - 1] > MAX_GAP_STEPS {
            if k - start > best.len() {
                best = &idx[start..k];
            }
            start = k;
        }
    }
    best.to_vec()
}

/// One identified parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Symbol.
    pub name: String,
    /// Identified value.
    pub value: f64,
    /// Cramer-Rao standard deviation (absolute).
    pub cr_sd: f64,
    /// Cramer-Rao bound, percent of |value|.
    pub cr_percent: f64,
    /// Insensitivity, percent of |value|.
    pub insensitivity_percent: f64,
}

impl Parameter {
    /// Past the guideline (CR > 20 % or insensitivity > 10 %).
    pub fn flagged(&self) -> bool {
        !(self.cr_percent <= CR_GUIDELINE_PERCENT
            && self.insensitivity_percent <= INSENSITIVITY_GUIDELINE_PERCENT)
    }
}

/// The cost of one transfer function.
#[derive(Debug, Clone, PartialEq)]
pub struct TfCost {
    /// Output index.
    pub output: usize,
    /// Input index.
    pub input: usize,
    /// `J_l`.
    pub cost: f64,
    /// Number of frequencies `n_w`.
    pub points: usize,
}

/// The outcome of a fit.
#[derive(Debug, Clone)]
pub struct FitResult {
    /// The fitted structure's parameters with bounds.
    pub parameters: Vec<Parameter>,
    /// The identified model (outputs the measured outputs).
    pub model: StateSpace,
    /// Identified input delays, seconds.
    pub delays_s: Vec<f64>,
    /// Cost per transfer function.
    pub costs: Vec<TfCost>,
    /// Average cost over the transfer functions.
    pub average_cost: f64,
    /// The parameters' covariance, in parameter order, whose diagonal's square roots are
    /// the bounds [`Parameter::cr_sd`] (the sandwich form described in the module docs);
    /// `None` when the information matrix is singular. For the bounds of quantities derived
    /// from several parameters (the frequency and damping of a fitted denominator, say).
    pub covariance: Option<DMatrix<f64>>,
    /// Optimizer evaluations.
    pub evaluations: usize,
}

/// How a parameter enters the model.
#[derive(Debug, Clone, Copy)]
enum Slot {
    A(usize, usize, f64),
    B(usize, usize, f64),
    C(usize, usize, f64),
    D(usize, usize, f64),
    Delay(usize, f64),
}

fn slots(s: &Structure) -> Vec<Vec<Slot>> {
    let mut out = vec![Vec::new(); s.params.len()];
    for (r, row) in s.a.iter().enumerate() {
        for (c, e) in row.iter().enumerate() {
            if let Entry::Param { index, sign } = *e {
                out[index].push(Slot::A(r, c, sign));
            }
        }
    }
    for (r, row) in s.b.iter().enumerate() {
        for (c, e) in row.iter().enumerate() {
            if let Entry::Param { index, sign } = *e {
                out[index].push(Slot::B(r, c, sign));
            }
        }
    }
    for (r, row) in s.c.iter().enumerate() {
        for (c, e) in row.iter().enumerate() {
            if let Entry::Param { index, sign } = *e {
                out[index].push(Slot::C(r, c, sign));
            }
        }
    }
    for (r, row) in s.d.iter().enumerate() {
        for (c, e) in row.iter().enumerate() {
            if let Entry::Param { index, sign } = *e {
                out[index].push(Slot::D(r, c, sign));
            }
        }
    }
    for (i, e) in s.delays.iter().enumerate() {
        if let Entry::Param { index, sign } = *e {
            out[index].push(Slot::Delay(i, sign));
        }
    }
    out
}

/// Weighted residuals and their Jacobian with respect to `theta`; `None` if the model is
/// singular at a fitted frequency or anything is not finite.
fn evaluate(
    s: &Structure,
    slots: &[Vec<Slot>],
    data: &[TfData],
    theta: &[f64],
) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let n = s.states.len();
    let np = theta.len();
    let a = DMatrix::from_fn(n, n, |i, j| Complex64::new(s.a[i][j].value(theta), 0.0));
    let b = DMatrix::from_fn(n, s.inputs.len(), |i, j| {
        Complex64::new(s.b[i][j].value(theta), 0.0)
    });
    let tau = s.delays_s(theta);
    let c = DMatrix::from_fn(s.outputs.len(), n, |i, j| {
        Complex64::new(s.c[i][j].value(theta), 0.0)
    });
    let dm = DMatrix::from_fn(s.outputs.len(), s.inputs.len(), |i, j| {
        Complex64::new(s.d[i][j].value(theta), 0.0)
    });
    let rows: usize = data.iter().map(|d| 2 * d.freq_hz.len()).sum();
    let mut r = DVector::zeros(rows);
    let mut jac = DMatrix::zeros(rows, np);
    let db = 20.0 / std::f64::consts::LN_10;
    let deg = 180.0 / std::f64::consts::PI;
    let mut row = 0;
    for d in data {
        let (o, i) = (d.output, d.input);
        for ((&f, &hm), &g2) in d.freq_hz.iter().zip(&d.h).zip(&d.coherence) {
            let sv = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            let si_a = DMatrix::from_fn(
                n,
                n,
                |p, q| {
                    if p == q { sv - a[(p, q)] } else { -a[(p, q)] }
                },
            );
            let m = si_a.try_inverse()?;
            let mb = &m * b.column(i);
            // The output's row of C M.
            let cm = c.row(o) * &m;
            let lag = (-sv * tau[i]).exp();
            let t = ((0..n).map(|k| cm[k] * b[(k, i)]).sum::<Complex64>() + dm[(o, i)]) * lag;
            if !(t.norm() > 0.0 && t.is_finite()) {
                return None;
            }
            let (wg, wp) = point_weights(d.freq_hz.len(), g2);
            [r[row], r[row + 1]] = weighted_errors(t, hm, d.freq_hz.len(), g2);
            for (j, sl) in slots.iter().enumerate() {
                let mut dt = Complex64::new(0.0, 0.0);
                for slot in sl {
                    dt += match *slot {
                        Slot::A(k, l, sign) => cm[k] * mb[l] * lag * sign,
                        Slot::B(k, l, sign) if l == i => cm[k] * lag * sign,
                        Slot::B(..) => Complex64::new(0.0, 0.0),
                        Slot::C(r, k, sign) if r == o => mb[k] * lag * sign,
                        Slot::C(..) => Complex64::new(0.0, 0.0),
                        Slot::D(r, l, sign) if r == o && l == i => lag * sign,
                        Slot::D(..) => Complex64::new(0.0, 0.0),
                        Slot::Delay(l, sign) if l == i => -sv * t * sign,
                        Slot::Delay(..) => Complex64::new(0.0, 0.0),
                    };
                }
                let dl = dt / t;
                jac[(row, j)] = wg * db * dl.re;
                jac[(row + 1, j)] = wp * deg * dl.im;
            }
            row += 2;
        }
    }
    (r.iter().all(|v| v.is_finite()) && jac.iter().all(|v| v.is_finite())).then_some((r, jac))
}

/// Cost per transfer function for parameters `theta` (`None` where the model is singular).
pub fn costs(s: &Structure, data: &[TfData], theta: &[f64]) -> Option<Vec<TfCost>> {
    let sl = slots(s);
    let mut out = Vec::with_capacity(data.len());
    for d in data {
        let (r, _) = evaluate(s, &sl, std::slice::from_ref(d), theta)?;
        out.push(TfCost {
            output: d.output,
            input: d.input,
            cost: r.norm_squared(),
            points: d.freq_hz.len(),
        });
    }
    Some(out)
}

struct Problem<'a> {
    s: &'a Structure,
    slots: Vec<Vec<Slot>>,
    data: &'a [TfData],
    scale: Vec<f64>,
    p: DVector<f64>,
    cache: Option<(DVector<f64>, DMatrix<f64>)>,
    evaluations: usize,
}

impl Problem<'_> {
    fn theta(&self, p: &DVector<f64>) -> Vec<f64> {
        p.iter().zip(&self.scale).map(|(v, s)| v * s).collect()
    }
}

impl levenberg_marquardt::LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, p: &DVector<f64>) {
        self.p = p.clone();
        self.evaluations += 1;
        let theta = self.theta(p);
        self.cache = evaluate(self.s, &self.slots, self.data, &theta).map(|(r, mut j)| {
            for (c, s) in self.scale.iter().enumerate() {
                j.column_mut(c).scale_mut(*s);
            }
            (r, j)
        });
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.cache.as_ref().map(|(r, _)| r.clone())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.cache.as_ref().map(|(_, j)| j.clone())
    }
}

/// Fits the free parameters of `s`, starting from `s.start`.
///
/// # Errors
/// [`SysidError::Fit`] when there is nothing to fit, when the starting model cannot be
/// evaluated, or when the optimizer reaches a singular or non-finite model (an unstable
/// step); [`SysidError::Model`] if the final model is invalid.
pub fn fit(s: &Structure, data: &[TfData]) -> Result<FitResult, SysidError> {
    let np = s.params.len();
    if data.is_empty() {
        return Err(SysidError::Fit {
            message: "no transfer function with usable coherence to fit".into(),
        });
    }
    let scale: Vec<f64> = s
        .start
        .iter()
        .map(|v| if v.abs() > 0.0 { v.abs() } else { 1.0 })
        .collect();
    let mut theta = s.start.clone();
    let mut evaluations = 0;
    if np > 0 {
        let mut problem = Problem {
            s,
            slots: slots(s),
            data,
            scale: scale.clone(),
            p: DVector::zeros(np),
            cache: None,
            evaluations: 0,
        };
        let p0 = DVector::from_fn(np, |i, _| s.start[i] / scale[i]);
        levenberg_marquardt::LeastSquaresProblem::set_params(&mut problem, &p0);
        if problem.cache.is_none() {
            return Err(SysidError::Fit {
                message: format!(
                    "the starting model is singular or non-finite at a fitted frequency \
                     (start = {:?})",
                    s.start
                ),
            });
        }
        let (done, report) = levenberg_marquardt::LevenbergMarquardt::new()
            .with_patience(400)
            .minimize(problem);
        theta = done.theta(&done.p);
        evaluations = done.evaluations;
        if done.cache.is_none() || report.termination.was_usage_issue() {
            return Err(SysidError::Fit {
                message: format!(
                    "optimizer step to a singular or non-finite model ({:?}) at {:?}",
                    report.termination,
                    s.params.iter().zip(&theta).collect::<Vec<_>>()
                ),
            });
        }
    }
    summarise(s, data, &theta, evaluations)
}

fn summarise(
    s: &Structure,
    data: &[TfData],
    theta: &[f64],
    evaluations: usize,
) -> Result<FitResult, SysidError> {
    let np = theta.len();
    let (r, jac) = evaluate(s, &slots(s), data, theta).ok_or_else(|| SysidError::Fit {
        message: "the fitted model is singular at a fitted frequency".into(),
    })?;
    let dof = (r.len() as f64 - np as f64).max(1.0);
    // Pooled residual variance, for the insensitivities.
    let var = r.norm_squared() / dof;
    let info = jac.transpose() * &jac;
    let cov = info.clone().try_inverse().map(|bread| {
        // Heteroscedasticity-consistent (sandwich) covariance: each residual's own square,
        // inflated by its leverage `h_kk` (the diagonal of the hat matrix R (R^T R)^-1 R^T),
        // stands in for its variance (MacKinnon and White 1985, HC3).
        let jb = &jac * &bread;
        let scaled: Vec<f64> = (0..r.len())
            .map(|k| {
                let h = jb.row(k).dot(&jac.row(k));
                (r[k] / (1.0 - h).max(1e-3)).powi(2)
            })
            .collect();
        let weighted = DMatrix::from_fn(r.len(), np, |k, a| jac[(k, a)] * scaled[k]);
        let meat = jac.transpose() * weighted;
        &bread * meat * &bread
    });
    let parameters = (0..np)
        .map(|i| {
            let v = theta[i];
            let fii = info[(i, i)];
            let cr_sd = match &cov {
                Some(c) if c[(i, i)] >= 0.0 && fii > 0.0 => c[(i, i)].sqrt(),
                _ => f64::INFINITY,
            };
            let ins = if fii > 0.0 {
                (var / fii).sqrt()
            } else {
                f64::INFINITY
            };
            Parameter {
                name: s.params[i].clone(),
                value: v,
                cr_sd,
                cr_percent: 100.0 * cr_sd / v.abs(),
                insensitivity_percent: 100.0 * ins / v.abs(),
            }
        })
        .collect();
    let costs = costs(s, data, theta).ok_or_else(|| SysidError::Fit {
        message: "the fitted model is singular at a fitted frequency".into(),
    })?;
    let average_cost = costs.iter().map(|c| c.cost).sum::<f64>() / costs.len() as f64;
    Ok(FitResult {
        parameters,
        model: s.model(theta)?,
        delays_s: s.delays_s(theta),
        costs,
        average_cost,
        evaluations,
        covariance: cov,
    })
}

/// Model-structure reduction (Tischler and Remple 2012, sec 12.5): fit; while some parameter
/// is past the guideline, drop the worst one (largest insensitivity if any is past 10 %,
/// else largest Cramer-Rao bound), fixing it at zero, and refit from the previous values.
/// Returns the final fit and the dropped parameters in order.
///
/// # Errors
/// As [`fit`].
pub fn reduce(s: &Structure, data: &[TfData]) -> Result<(FitResult, Vec<String>), SysidError> {
    let mut current = s.clone();
    let mut dropped = Vec::new();
    loop {
        let result = fit(&current, data)?;
        let worst = |key: fn(&Parameter) -> f64, limit: f64| {
            result
                .parameters
                .iter()
                .filter(|p| key(p).is_nan() || key(p) > limit)
                .max_by(|a, b| key(a).total_cmp(&key(b)))
                .map(|p| p.name.clone())
        };
        let victim = worst(|p| p.insensitivity_percent, INSENSITIVITY_GUIDELINE_PERCENT)
            .or_else(|| worst(|p| p.cr_percent, CR_GUIDELINE_PERCENT));
        let Some(name) = victim else {
            return Ok((result, dropped));
        };
        let mut next = current.fixed(&name, 0.0);
        next.start = next
            .params
            .iter()
            .map(|p| {
                result
                    .parameters
                    .iter()
                    .find(|q| &q.name == p)
                    .map_or(0.0, |q| q.value)
            })
            .collect();
        dropped.push(name);
        current = next;
    }
}
