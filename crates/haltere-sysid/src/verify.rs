//! Time-domain verification of an identified model, as CIFER's VERIFY does (Tischler and
//! Remple 2012, sec 14.2): simulate the model with an input it was not identified from
//! (doublets, 3-2-1-1), fit a constant bias per output, and report the time-domain cost and
//! Theil's inequality coefficient (Theil, *Applied Economic Forecasting*, 1966; Jategaonkar,
//! *Flight Vehicle System Identification*, 2006, sec 11.4).
//!
//! `J_rms = sqrt( (1 / (n_t n_o)) sum_t sum_o (y_o - yhat_o - b_o)^2 )` in the outputs' own
//! units (guideline: about 1-2 in deg, ft/s units), and per output
//! `TIC = rms(y - yhat - b) / (rms(y) + rms(yhat + b))` (0 perfect, 1 useless; < 0.25-0.3
//! is a good model).

use haltere_lti::StateSpace;

use crate::SysidError;
use crate::sim::{Hold, simulate};

/// The verification of one output.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputVerification {
    /// Output name.
    pub name: String,
    /// Fitted constant bias `b` (measured minus simulated, mean).
    pub bias: f64,
    /// RMS of the residual after the bias.
    pub rms_error: f64,
    /// Theil's inequality coefficient.
    pub theil: f64,
}

/// The verification of a model against a record.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// Per output.
    pub outputs: Vec<OutputVerification>,
    /// Time-domain cost over all outputs.
    pub j_rms: f64,
}

/// Verifies `model` (with input delays `delays_s`, or empty) against `measured` (one record
/// per model output, sampled every `dt_s`) under `inputs` (one per model input).
///
/// # Errors
/// As [`simulate`], and [`SysidError::Length`] when `measured` does not match the outputs.
pub fn verify(
    model: &StateSpace,
    delays_s: &[f64],
    inputs: &[Vec<f64>],
    measured: &[Vec<f64>],
    dt_s: f64,
) -> Result<Verification, SysidError> {
    if measured.len() != model.n_outputs() {
        return Err(SysidError::Length {
            signal: "measured outputs".into(),
            expected: model.n_outputs(),
            found: measured.len(),
        });
    }
    let sim = simulate(model, inputs, dt_s, Hold::Linear, delays_s)?;
    let mut outputs = Vec::with_capacity(sim.len());
    let mut total = 0.0;
    let mut count = 0usize;
    for ((name, y), yhat) in model.outputs.iter().zip(measured).zip(&sim) {
        if y.len() != yhat.len() {
            return Err(SysidError::Length {
                signal: name.clone(),
                expected: yhat.len(),
                found: y.len(),
            });
        }
        crate::error::check_finite(name, y)?;
        let n = y.len().max(1) as f64;
        let bias = y.iter().zip(yhat).map(|(a, b)| a - b).sum::<f64>() / n;
        let sq: f64 = y
            .iter()
            .zip(yhat)
            .map(|(a, b)| (a - b - bias).powi(2))
            .sum();
        let rms = |v: &mut dyn Iterator<Item = f64>| (v.map(|x| x * x).sum::<f64>() / n).sqrt();
        let rms_error = (sq / n).sqrt();
        let denom = rms(&mut y.iter().copied()) + rms(&mut yhat.iter().map(|v| v + bias));
        outputs.push(OutputVerification {
            name: name.clone(),
            bias,
            rms_error,
            theil: if denom > 0.0 { rms_error / denom } else { 0.0 },
        });
        total += sq;
        count += y.len();
    }
    Ok(Verification {
        outputs,
        j_rms: (total / count.max(1) as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::{DOUBLET, multistep};
    use faer::mat;

    fn lcg_gauss(n: usize, seed: u64) -> Vec<f64> {
        // Sum of 12 uniforms minus 6: unit variance, near-Gaussian (Irwin-Hall).
        let mut s = seed;
        let mut uni = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| (0..12).map(|_| uni()).sum::<f64>() - 6.0)
            .collect()
    }

    /// Against its own truth with noise sd `sigma` and an offset `c`, verification finds the
    /// offset (within 4 sigma / sqrt(n)) and `J_rms = sigma` (within 4 % for n = 4000 samples:
    /// the sample sd's relative error is 1/sqrt(2n) = 1.1 %); a wrong model (Z_w halved)
    /// has a far larger cost and Theil coefficient.
    /// The Theil coefficient matches its value predicted from the noise-free signal.
    #[test]
    fn verification_of_truth_and_of_a_wrong_model() {
        let (zw, zphi) = (-4.862, -17.19);
        let truth = StateSpace::new(
            mat![[zw]],
            mat![[zphi]],
            vec!["w".into()],
            vec!["Phi".into()],
        )
        .expect("valid");
        let dt = 0.001;
        let u = multistep(DOUBLET, 0.1, 0.5, 0.5, 3.999, 1000.0).expect("valid");
        let n = u.len();
        let clean = simulate(&truth, std::slice::from_ref(&u), dt, Hold::Linear, &[]).expect("sim");
        let (sigma, c) = (0.02, 0.05);
        let noisy: Vec<f64> = clean[0]
            .iter()
            .zip(lcg_gauss(n, 9))
            .map(|(y, e)| y + c + sigma * e)
            .collect();
        let v = verify(
            &truth,
            &[],
            std::slice::from_ref(&u),
            std::slice::from_ref(&noisy),
            dt,
        )
        .expect("ok");
        assert!((v.outputs[0].bias - c).abs() < 4.0 * sigma / (n as f64).sqrt());
        assert!((v.j_rms / sigma - 1.0).abs() < 0.04, "J_rms {}", v.j_rms);
        // Expected Theil coefficient from the noise-free signal: with R = rms(clean + c),
        // rms(y) = sqrt(R^2 + sigma^2) and rms(yhat + b) = R, so TIC = sigma / (that + R).
        let r = (clean[0].iter().map(|y| (y + c).powi(2)).sum::<f64>() / n as f64).sqrt();
        let tic = sigma / ((r * r + sigma * sigma).sqrt() + r);
        assert!(
            (v.outputs[0].theil / tic - 1.0).abs() < 0.05,
            "TIC {}",
            v.outputs[0].theil
        );
        let wrong = StateSpace::new(
            mat![[zw / 2.0]],
            mat![[zphi]],
            vec!["w".into()],
            vec!["Phi".into()],
        )
        .expect("valid");
        let w = verify(&wrong, &[], &[u], &[noisy], dt).expect("ok");
        assert!(w.j_rms > 3.0 * v.j_rms && w.outputs[0].theil > 2.0 * v.outputs[0].theil);
    }
}
