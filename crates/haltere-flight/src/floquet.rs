//! How good is wingstroke averaging? The periodic orbit of the within-stroke model at hover
//! trim and its Floquet multipliers, set against `exp(lambda T)` of the averaged linear
//! model's eigenvalues (an analysis beyond the dissertation, which assumes averaging holds).
//!
//! The trim balances the stroke-averaged loads; the within-stroke model instead has a
//! periodic orbit, a fixed point `y* = P(y*)` of its one-stroke map `P` over the eight states
//! that enter the dynamics (`u v w p q r phi theta`; heading and position do not). It is found
//! by Newton's method on `P(y) - y` from the trim state (shooting over one stroke). The
//! monodromy matrix `M = dP/dy` at the orbit is taken by central differences of the map (the
//! map is that of the RK4 integrator at the simulator's discretisation), and its eigenvalues
//! are the Floquet multipliers (Floquet 1883; e.g. Guckenheimer & Holmes 1983, sec 1.5). For a
//! time-invariant averaged model `x' = A x`, one stroke multiplies perturbations by
//! `exp(A T)`, with eigenvalues `exp(lambda T)`: when averaging holds, the two sets agree to
//! higher order in `T` (Sanders, Verhulst & Murdock 2007, Ch 2).
//!
//! Eigenvalues are computed with faer's general eigensolver.

use faer::Mat;
use faer::prelude::Solve;
use serde::Serialize;

use crate::body::{N_DYN, N_STATE, StateVec, dynamic};
use crate::error::FlightError;
use crate::linearize::Jacobians;
use crate::sim::{SimError, Simulator, StrokeInputs};
use crate::trim::Trim;

/// The result of the averaging check.
#[derive(Debug, Clone, Serialize)]
pub struct Floquet {
    /// Stroke period at trim, s.
    pub period_s: f64,
    /// The periodic orbit's state at the stroke boundary (`u v w p q r phi theta`).
    pub orbit: [f64; N_DYN],
    /// Newton iterations used to find the orbit.
    pub iterations: usize,
    /// Final `|P(y) - y|` scaled by the state scales.
    pub residual: f64,
    /// Floquet multipliers `[re, im]`, by block, sorted by modulus within each (largest
    /// first).
    pub multipliers: Vec<[f64; 2]>,
    /// `exp(lambda T)` of the averaged model, `[re, im]`, each paired with the multiplier at
    /// the same index (nearest within the same block, greedily).
    pub averaged: Vec<[f64; 2]>,
    /// The averaged model's eigenvalues `lambda`, `[re, im]`, 1/s, in the same order.
    pub averaged_eigenvalues: Vec<[f64; 2]>,
    /// `|mu - exp(lambda T)|` per pair.
    pub difference: Vec<f64>,
    /// Which block each pair belongs to: `longitudinal`, `lateral` (when the monodromy
    /// decouples them, as it does for symmetric kinematics) or `coupled`.
    pub modes: Vec<String>,
    /// The monodromy matrix, row-major.
    pub monodromy: Vec<Vec<f64>>,
}

fn embed(y: &[f64; N_DYN], template: &StateVec) -> StateVec {
    let mut x = *template;
    x[..N_DYN].copy_from_slice(y);
    x
}

/// The one-stroke map on the dynamic states.
fn map(sim: &Simulator, held: &StrokeInputs, period: f64, y: &[f64; N_DYN]) -> [f64; N_DYN] {
    let x = sim.stroke_map(&embed(y, &[0.0; N_STATE]), held, period);
    let mut o = [0.0; N_DYN];
    o.copy_from_slice(&x[..N_DYN]);
    o
}

fn eigenvalues(m: &Mat<f64>, what: &str) -> Result<Vec<[f64; 2]>, FlightError> {
    let ev = m.eigenvalues().map_err(|e| FlightError::NotFinite {
        what: format!("the eigenvalues of {what}"),
        value: f64::NAN,
        context: format!("faer eigensolver: {e:?}"),
    })?;
    Ok(ev.iter().map(|c| [c.re, c.im]).collect())
}

/// Finds the periodic orbit at the trim and compares its multipliers with the averaged
/// model (`jac` from [`crate::linearize::jacobians`] at the same trim).
///
/// # Errors
/// [`FlightError::TrimNotConverged`] when the Newton iteration for the orbit stalls;
/// [`FlightError::NotFinite`] when the map or an eigensolver fails.
pub fn floquet(sim: &Simulator, trim: &Trim, jac: &Jacobians) -> Result<Floquet, SimError> {
    let inputs = trim.inputs;
    let f = inputs.collective.f_hz;
    let period = 1.0 / f;
    let held = StrokeInputs::at_phase_zero(&inputs);
    let c = inputs.collective;
    let omega = 2.0 * std::f64::consts::PI * f * c.stroke_amplitude_rad;
    let tip = omega * sim.vehicle().spec.wing.length_m;
    // Natural scales of the states, as in the linearization: tip speed, flapping rate, 1 rad.
    let scale = [tip, tip, tip, omega, omega, omega, 1.0, 1.0];
    let mut y = dynamic(&trim.body_state());
    let scaled_norm = |r: &[f64; N_DYN]| {
        r.iter()
            .zip(&scale)
            .map(|(a, s)| (a / s).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    // Relative step 1e-6 of each scale: the map is smooth at that scale (the force jumps of
    // wing rotation stay between the same grid nodes), truncation ~1e-12 relative, rounding
    // ~1e-16 / 1e-6 = 1e-10 relative.
    let h_rel = 1e-6;
    let monodromy = |y: &[f64; N_DYN]| {
        let mut m = Mat::<f64>::zeros(N_DYN, N_DYN);
        for j in 0..N_DYN {
            let h = h_rel * scale[j];
            let mut yp = *y;
            yp[j] += h;
            let mut ym = *y;
            ym[j] -= h;
            let (p, q) = (map(sim, &held, period, &yp), map(sim, &held, period, &ym));
            for i in 0..N_DYN {
                m[(i, j)] = (p[i] - q[i]) / (2.0 * h);
            }
        }
        m
    };
    let tol = 1e-12;
    let mut iterations = 0;
    let mut r = sub(&map(sim, &held, period, &y), &y);
    while scaled_norm(&r) > tol {
        if iterations == 20 || !r.iter().all(|v| v.is_finite()) {
            return Err(FlightError::TrimNotConverged {
                condition: "the periodic orbit at hover trim".into(),
                iterations,
                residual: scaled_norm(&r),
                tolerance: tol,
                last: format!("{y:?}"),
            }
            .into());
        }
        iterations += 1;
        let mut jm = monodromy(&y);
        for i in 0..N_DYN {
            jm[(i, i)] -= 1.0;
        }
        let rhs = Mat::<f64>::from_fn(N_DYN, 1, |i, _| -r[i]);
        let step = jm.partial_piv_lu().solve(&rhs);
        for i in 0..N_DYN {
            y[i] += step[(i, 0)];
        }
        r = sub(&map(sim, &held, period, &y), &y);
    }
    let m = monodromy(&y);
    let a = Mat::<f64>::from_fn(N_DYN, N_DYN, |i, j| jac.a[i][j]);
    // Mirror symmetry of the wing pair decouples the longitudinal and lateral states; when
    // the monodromy shows it (off-block entries below the finite-difference error, 1e-6 of
    // the largest entry), multipliers are paired with the averaged eigenvalues block by block.
    let big = (0..N_DYN)
        .flat_map(|i| (0..N_DYN).map(move |j| (i, j)))
        .fold(0.0f64, |acc, (i, j)| acc.max(m[(i, j)].abs()));
    let (lon, lat) = ([0usize, 2, 4, 7], [1usize, 3, 5, 6]);
    let decoupled = lon.iter().all(|&i| {
        lat.iter()
            .all(|&j| m[(i, j)].abs() < 1e-6 * big && m[(j, i)].abs() < 1e-6 * big)
    });
    let blocks: Vec<(&str, Vec<usize>)> = if decoupled {
        vec![("longitudinal", lon.to_vec()), ("lateral", lat.to_vec())]
    } else {
        vec![("coupled", (0..N_DYN).collect())]
    };
    let mut mult = Vec::new();
    let mut averaged = Vec::new();
    let mut averaged_eigenvalues = Vec::new();
    let mut difference = Vec::new();
    let mut modes = Vec::new();
    for (name, idx) in &blocks {
        let sub =
            |x: &Mat<f64>| Mat::<f64>::from_fn(idx.len(), idx.len(), |i, j| x[(idx[i], idx[j])]);
        let mut mu = eigenvalues(&sub(&m), "the monodromy matrix")?;
        mu.sort_by(|a, b| b[0].hypot(b[1]).total_cmp(&a[0].hypot(a[1])));
        let mut pool = eigenvalues(&sub(&a), "the averaged model")?;
        for x in &mu {
            let (k, d) = pool
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    let e = exp_lt(l, period);
                    (k, (e[0] - x[0]).hypot(e[1] - x[1]))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("as many eigenvalues as multipliers");
            let l = pool.remove(k);
            averaged.push(exp_lt(&l, period));
            averaged_eigenvalues.push(l);
            difference.push(d);
            modes.push(name.to_string());
        }
        mult.extend(mu);
    }
    Ok(Floquet {
        period_s: period,
        orbit: y,
        iterations,
        residual: scaled_norm(&r),
        multipliers: mult,
        averaged,
        averaged_eigenvalues,
        difference,
        modes,
        monodromy: (0..N_DYN)
            .map(|i| (0..N_DYN).map(|j| m[(i, j)]).collect())
            .collect(),
    })
}

fn exp_lt(l: &[f64; 2], period: f64) -> [f64; 2] {
    let mag = (l[0] * period).exp();
    [mag * (l[1] * period).cos(), mag * (l[1] * period).sin()]
}

fn sub(a: &[f64; N_DYN], b: &[f64; N_DYN]) -> [f64; N_DYN] {
    let mut o = [0.0; N_DYN];
    for i in 0..N_DYN {
        o[i] = a[i] - b[i];
    }
    o
}
