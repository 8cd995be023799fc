//! Exact sampled-data simulation of a continuous linear model.
//!
//! Used to make test records and to verify identified models in the time domain. Between
//! samples the input is held either constant (zero-order hold) or linear (first-order,
//! triangle hold); in both cases the state update is exact, from one matrix exponential of an
//! augmented matrix (Van Loan, "Computing integrals involving the matrix exponential",
//! IEEE TAC 23(3), 1978):
//!
//! `exp([[A, B, 0], [0, 0, I/T], [0, 0, 0]] T) = [[Phi, G0, G1], [0, I, I], [0, 0, I]]`,
//! `x[k+1] = Phi x[k] + G0 u[k] + G1 (u[k+1] - u[k])` (the `G1` term only for linear hold).
//!
//! The exponential is nalgebra's `Matrix::exp` (scaling and squaring with Pade approximants,
//! Higham 2005); faer has none.
//!
//! With a linear hold the sampled response of the model matches its continuous transfer
//! function without the half-sample delay a zero-order hold introduces, so frequency
//! responses estimated from the record can be compared with `C (sI - A)^-1 B` directly.

use haltere_lti::StateSpace;
use nalgebra::DMatrix;

use crate::SysidError;
use crate::error::check_finite;

/// How the input varies between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Hold {
    /// Constant over each sample interval.
    Zero,
    /// Linear between successive samples.
    #[default]
    Linear,
}

/// A faer matrix as a nalgebra one.
pub(crate) fn to_na(m: &faer::Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// The exact discretisation `(Phi, G0, G1)` of `x' = A x + B u` over `dt_s`.
pub fn discretise(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> [DMatrix<f64>; 3] {
    let (n, m) = (a.nrows(), b.ncols());
    let size = n + 2 * m;
    let mut big = DMatrix::<f64>::zeros(size, size);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    big.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    for i in 0..m {
        big[(n + i, n + m + i)] = 1.0;
    }
    let e = big.exp();
    [
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
        e.view((0, n + m), (n, m)).into_owned(),
    ]
}

/// Simulates `model` from zero initial state for inputs sampled every `dt_s`, one vector
/// per model input, and returns one vector per model output (`y = C x + D u`).
///
/// `delays_s` (one per input, or empty for none) delays each input by a (fractional) time
/// before it enters, by linear interpolation between samples; the input is zero before the
/// record starts.
///
/// # Errors
/// [`SysidError::Length`] when the number or lengths of inputs disagree with the model,
/// [`SysidError::NotFinite`] for bad samples, [`SysidError::OutOfRange`] for a non-positive
/// time step or a negative delay.
pub fn simulate(
    model: &StateSpace,
    inputs: &[Vec<f64>],
    dt_s: f64,
    hold: Hold,
    delays_s: &[f64],
) -> Result<Vec<Vec<f64>>, SysidError> {
    let (n, m, p) = (model.n_states(), model.n_inputs(), model.n_outputs());
    if inputs.len() != m {
        return Err(SysidError::Length {
            signal: "inputs (channels)".into(),
            expected: m,
            found: inputs.len(),
        });
    }
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(SysidError::OutOfRange {
            field: "dt_s",
            value: dt_s,
            allowed: "(0, inf)",
        });
    }
    let len = inputs.first().map_or(0, Vec::len);
    for (j, u) in inputs.iter().enumerate() {
        if u.len() != len {
            return Err(SysidError::Length {
                signal: model.inputs[j].clone(),
                expected: len,
                found: u.len(),
            });
        }
        check_finite(&model.inputs[j], u)?;
    }
    let delayed: Vec<Vec<f64>> = if delays_s.is_empty() {
        inputs.to_vec()
    } else {
        if delays_s.len() != m {
            return Err(SysidError::Length {
                signal: "delays_s".into(),
                expected: m,
                found: delays_s.len(),
            });
        }
        inputs
            .iter()
            .zip(delays_s)
            .map(|(u, &tau)| delay(u, tau / dt_s))
            .collect::<Result<_, _>>()?
    };
    let [phi, g0, g1] = discretise(&to_na(&model.a), &to_na(&model.b), dt_s);
    let (c, d) = (to_na(&model.c), to_na(&model.d));
    let mut x = nalgebra::DVector::<f64>::zeros(n);
    let mut y = vec![Vec::with_capacity(len); p];
    let u_at = |k: usize| nalgebra::DVector::from_fn(m, |j, _| delayed[j][k]);
    for k in 0..len {
        let uk = u_at(k);
        let yk = &c * &x + &d * &uk;
        for (i, yi) in y.iter_mut().enumerate() {
            yi.push(yk[i]);
        }
        if k + 1 < len {
            let mut next = &phi * &x + &g0 * &uk;
            if hold == Hold::Linear {
                next += &g1 * (u_at(k + 1) - &uk);
            }
            x = next;
        }
    }
    Ok(y)
}

/// `u` delayed by `samples` (fractional), linear interpolation, zero before the start.
fn delay(u: &[f64], samples: f64) -> Result<Vec<f64>, SysidError> {
    if !(samples.is_finite() && samples >= 0.0) {
        return Err(SysidError::OutOfRange {
            field: "delay_s",
            value: samples,
            allowed: "[0, inf) (in samples)",
        });
    }
    let whole = samples.floor() as usize;
    let frac = samples - whole as f64;
    let at = |i: isize| if i < 0 { 0.0 } else { u[i as usize] };
    Ok((0..u.len())
        .map(|k| {
            let i = k as isize - whole as isize;
            (1.0 - frac) * at(i) + frac * at(i - 1)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::mat;

    /// exp of a rotation generator is a rotation; exp of an upper-triangular matrix with
    /// distinct eigenvalues has the closed form `[[e^a, b (e^a - e^d)/(a - d)], [0, e^d]]`.
    #[test]
    fn expm_closed_forms() {
        let w: f64 = 3.7;
        let r = DMatrix::from_row_slice(2, 2, &[0.0, w, -w, 0.0]).exp();
        let want = DMatrix::from_row_slice(2, 2, &[w.cos(), w.sin(), -w.sin(), w.cos()]);
        assert!((r - want).amax() < 1e-13);
        let (a, b, d): (f64, f64, f64) = (-1.5, 2.0, 0.7);
        let e = DMatrix::from_row_slice(2, 2, &[a, b, 0.0, d]).exp();
        let want = DMatrix::from_row_slice(
            2,
            2,
            &[a.exp(), b * (a.exp() - d.exp()) / (a - d), 0.0, d.exp()],
        );
        assert!((e - want).amax() < 1e-13);
    }

    /// First-order lag `x' = a x + b u` under a unit ramp input `u = t`: the closed form is
    /// `x(t) = (b/a^2)(e^{a t} - 1 - a t)`, which the linear hold reproduces exactly (to
    /// rounding); the zero-order hold under a step reproduces `(b/a)(e^{at} - 1)`.
    #[test]
    fn holds_are_exact_for_their_input_class() {
        let (a, b) = (-2.0, 3.0);
        let model = StateSpace::new(mat![[a]], mat![[b]], vec!["x".into()], vec!["u".into()])
            .expect("valid model");
        let dt = 0.05;
        let t: Vec<f64> = (0..200).map(|k| k as f64 * dt).collect();
        let y = simulate(&model, std::slice::from_ref(&t), dt, Hold::Linear, &[]).expect("sim");
        for (k, &tk) in t.iter().enumerate() {
            let want = b / (a * a) * ((a * tk).exp() - 1.0 - a * tk);
            assert!((y[0][k] - want).abs() < 1e-12, "{k}");
        }
        let ones = vec![1.0; 200];
        let y = simulate(&model, &[ones], dt, Hold::Zero, &[]).expect("sim");
        for (k, &tk) in t.iter().enumerate() {
            let want = b / a * ((a * tk).exp() - 1.0);
            assert!((y[0][k] - want).abs() < 1e-12, "{k}");
        }
        // A delay of 2.5 samples shifts the ramp response by 2.5 dt: the delayed ramp is
        // max(t - tau, 0), exactly linear between samples after the kink.
        let y = simulate(
            &model,
            std::slice::from_ref(&t),
            dt,
            Hold::Linear,
            &[2.5 * dt],
        )
        .expect("sim");
        let k = 100;
        let tk = t[k] - 2.5 * dt;
        // The linear interpolation of max(t - tau, 0) differs from it only in the interval
        // containing tau; its effect decays as e^{a t}: bounded by b dt^2 e^{a (tk - dt)}.
        let want = b / (a * a) * ((a * tk).exp() - 1.0 - a * tk);
        assert!((y[0][k] - want).abs() < b * dt * dt * (a * (tk - dt)).exp());
    }
}
