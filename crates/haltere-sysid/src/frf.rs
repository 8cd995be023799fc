//! Frequency responses from a spectral matrix: SISO `H = G_xy / G_xx` with ordinary
//! coherence, and multi-input responses conditioned on the other inputs,
//! `H^T = G_xx^-1 G_xy` at each frequency, with partial and multiple coherences (Bendat and
//! Piersol, *Random Data*, 4th ed., Wiley 2010, ch. 7 and 9; Tischler and Remple 2012,
//! ch. 9), for inputs that are correlated, e.g. by feedback.
//!
//! A spectral matrix's channels are ordered inputs first (`0 .. n_inputs`), then outputs.

use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::SysidError;
use crate::spectra::SpectralMatrix;

/// Frequency responses indexed (output, input, frequency).
#[derive(Debug, Clone, PartialEq)]
pub struct Frf {
    /// The frequencies.
    pub freq_hz: Vec<f64>,
    /// Number of inputs.
    pub n_inputs: usize,
    /// Number of outputs.
    pub n_outputs: usize,
    /// `H[o][i][k]` at `(o n_inputs + i) n_freq + k`.
    pub h: Vec<Complex64>,
    /// Coherence of each response at each frequency, same indexing as `h`: ordinary for a
    /// single input, partial (conditioned on the other inputs) for several.
    pub coherence: Vec<f64>,
    /// Multiple coherence of each output with all inputs, `[o][k]` at `o n_freq + k`.
    pub multiple_coherence: Vec<f64>,
    /// Normalised random error of `|H|` (and standard deviation of its phase in rad),
    /// `eps = sqrt(1 - g2) / (|g| sqrt(2 (n_d - q + 1)))` (Bendat and Piersol 2010,
    /// eq 9.73 and 9.91), same indexing as `h`.
    pub random_error: Vec<f64>,
    /// Equivalent independent averages behind each frequency ([`SpectralMatrix::averages`]).
    pub averages: Vec<f64>,
}

impl Frf {
    fn idx(&self, o: usize, i: usize, k: usize) -> usize {
        (o * self.n_inputs + i) * self.freq_hz.len() + k
    }

    /// `H_oi` at frequency index `k`.
    pub fn h_at(&self, o: usize, i: usize, k: usize) -> Complex64 {
        self.h[self.idx(o, i, k)]
    }

    /// Coherence of `H_oi` at frequency index `k`.
    pub fn coherence_at(&self, o: usize, i: usize, k: usize) -> f64 {
        self.coherence[self.idx(o, i, k)]
    }

    /// Random error of `H_oi` at frequency index `k`.
    pub fn random_error_at(&self, o: usize, i: usize, k: usize) -> f64 {
        self.random_error[self.idx(o, i, k)]
    }
}

fn random_error(g2: f64, averages: f64, q: usize) -> f64 {
    let dof = (averages - q as f64 + 1.0).max(1.0);
    if g2 <= 0.0 {
        f64::INFINITY
    } else {
        (1.0 - g2).max(0.0).sqrt() / (g2.sqrt() * (2.0 * dof).sqrt())
    }
}

/// The single-input response of channel `output` to channel `input`, `H = G_xy / G_xx`,
/// ignoring every other channel.
pub fn siso(sm: &SpectralMatrix, input: usize, output: usize) -> Frf {
    let nf = sm.freq_hz.len();
    let mut h = Vec::with_capacity(nf);
    let mut coherence = Vec::with_capacity(nf);
    let mut err = Vec::with_capacity(nf);
    for k in 0..nf {
        let gxx = sm.at(k, input, input).re;
        h.push(if gxx > 0.0 {
            sm.at(k, input, output) / gxx
        } else {
            Complex64::new(f64::NAN, f64::NAN)
        });
        let g2 = sm.coherence(k, input, output);
        coherence.push(g2);
        err.push(random_error(g2, sm.averages[k], 1));
    }
    Frf {
        freq_hz: sm.freq_hz.clone(),
        n_inputs: 1,
        n_outputs: 1,
        h,
        multiple_coherence: coherence.clone(),
        coherence,
        random_error: err,
        averages: sm.averages.clone(),
    }
}

/// Conditioned multi-input responses of every output channel to every input channel.
///
/// # Errors
/// [`SysidError::SingularInputs`] when the input spectral matrix is singular (reciprocal
/// condition below 1e-12) at some frequency.
pub fn mimo(sm: &SpectralMatrix, n_inputs: usize) -> Result<Frf, SysidError> {
    let (q, c) = (n_inputs, sm.channels);
    let p = c - q;
    let nf = sm.freq_hz.len();
    let mut h = vec![Complex64::new(0.0, 0.0); p * q * nf];
    let mut coherence = vec![0.0; p * q * nf];
    let mut err = vec![0.0; p * q * nf];
    let mut multiple = vec![0.0; p * nf];
    let idx = |o: usize, i: usize, k: usize| (o * q + i) * nf + k;
    for k in 0..nf {
        let g = |i: usize, j: usize| sm.at(k, i, j);
        let gxx = DMatrix::from_fn(q, q, g);
        let inv = invert(&gxx).ok_or(SysidError::SingularInputs {
            freq_hz: sm.freq_hz[k],
        })?;
        for o in 0..p {
            let gxy = DMatrix::from_fn(q, 1, |i, _| g(i, q + o));
            let hcol = &inv * &gxy;
            for i in 0..q {
                h[idx(o, i, k)] = hcol[i];
            }
            let gyy = g(q + o, q + o).re;
            // Multiple coherence: share of G_yy explained by all inputs, G_yx Gxx^-1 G_xy / G_yy.
            let explained = (gxy.adjoint() * &hcol)[0].re;
            multiple[o * nf + k] = if gyy > 0.0 {
                (explained / gyy).clamp(0.0, 1.0)
            } else {
                0.0
            };
            for i in 0..q {
                let g2 = partial_coherence(sm, k, q, i, q + o);
                coherence[idx(o, i, k)] = g2;
                err[idx(o, i, k)] = random_error(g2, sm.averages[k], q);
            }
        }
    }
    Ok(Frf {
        freq_hz: sm.freq_hz.clone(),
        n_inputs: q,
        n_outputs: p,
        h,
        coherence,
        multiple_coherence: multiple,
        random_error: err,
        averages: sm.averages.clone(),
    })
}

/// Squared random error below which no response is trusted: that of coherence 0.999 with
/// the window's averages, so noise-free records still give finite weights.
const COHERENCE_CAP: f64 = 0.999;

/// Combines the responses of several window lengths on one grid into a composite response,
/// pair by pair (CIFER's COMPOSITE, which fits each pair's composite to its window
/// estimates by their random errors; Tischler and Remple 2012, sec 7.8).
///
/// At frequency `k`, for each pair, window `w` gets the weight `1 / (eps_w^2 + b_w^2)`,
/// the inverse of its expected squared relative error. `eps_w` is its random error
/// ([`Frf::random_error`], from its partial coherence and equivalent averages, floored at
/// that of coherence 0.999). `b_w^2` is its resolution bias, estimated against the
/// longest window valid there (the finest resolution) as
/// `max(0, |H_w / H_ref - 1|^2 - 2 (eps_w^2 + eps_ref^2))`: without it, short windows,
/// having the most averages, would dominate near a lightly damped mode, where their
/// coarse resolution flattens the peak by `(B_e / B_r)^2 / 3` (Bendat and Piersol 2010,
/// eq 8.141; 2.4 % for a 5 s Hann window at a mode of damping 0.3 near 1.9 Hz). A
/// window counts from two periods per window upward (`f >= 2 / T_w`); below every
/// window's limit the longest one is used alone.
///
/// The composite response is the weighted mean of the window estimates, its coherence
/// the weighted mean coherence and its random error the weighted root-mean-square of
/// theirs: the windows see the same data, so their errors are not independent and
/// combining them is not credited with any reduction.
///
/// # Errors
/// [`SysidError::Length`] when the responses do not share a grid and shape, or their
/// count differs from that of `window_s`.
pub fn composite(frfs: &[Frf], window_s: &[f64]) -> Result<Frf, SysidError> {
    let first = frfs.first().ok_or(SysidError::Length {
        signal: "frequency responses".into(),
        expected: 1,
        found: 0,
    })?;
    if window_s.len() != frfs.len() {
        return Err(SysidError::Length {
            signal: "composite window lengths".into(),
            expected: frfs.len(),
            found: window_s.len(),
        });
    }
    for f in frfs {
        if f.freq_hz != first.freq_hz
            || f.n_inputs != first.n_inputs
            || f.n_outputs != first.n_outputs
        {
            return Err(SysidError::Length {
                signal: "composite grid".into(),
                expected: first.freq_hz.len(),
                found: f.freq_hz.len(),
            });
        }
    }
    let (q, p, nf) = (first.n_inputs, first.n_outputs, first.freq_hz.len());
    let longest = (0..frfs.len())
        .max_by(|a, b| window_s[*a].total_cmp(&window_s[*b]))
        .unwrap_or(0);
    let mut out = Frf {
        freq_hz: first.freq_hz.clone(),
        n_inputs: q,
        n_outputs: p,
        h: vec![Complex64::new(0.0, 0.0); p * q * nf],
        coherence: vec![0.0; p * q * nf],
        multiple_coherence: vec![0.0; p * nf],
        random_error: vec![0.0; p * q * nf],
        averages: vec![0.0; nf],
    };
    for k in 0..nf {
        let f = first.freq_hz[k];
        let valid: Vec<usize> = (0..frfs.len())
            .filter(|&w| f >= 2.0 / window_s[w])
            .collect();
        let valid = if valid.is_empty() {
            vec![longest]
        } else {
            valid
        };
        let reference = *valid
            .iter()
            .max_by(|a, b| window_s[**a].total_cmp(&window_s[**b]))
            .expect("valid is not empty");
        for o in 0..p {
            let mut mult = (0.0, 0.0);
            for i in 0..q {
                let idx = (o * q + i) * nf + k;
                let e2 = |w: usize| {
                    let dof = (frfs[w].averages[k] - q as f64 + 1.0).max(1.0);
                    let floor = (1.0 - COHERENCE_CAP) / (2.0 * dof * COHERENCE_CAP);
                    frfs[w].random_error[idx].powi(2).max(floor)
                };
                let h_ref = frfs[reference].h[idx];
                let mut acc = (Complex64::new(0.0, 0.0), 0.0, 0.0, 0.0, 0.0);
                for &w in &valid {
                    let fw = &frfs[w];
                    let e2w = e2(w);
                    let b2 = if w == reference {
                        0.0
                    } else {
                        let d2 = (fw.h[idx] / h_ref - 1.0).norm_sqr();
                        let b2 = d2 - 2.0 * (e2w + e2(reference));
                        if b2.is_finite() { b2.max(0.0) } else { 0.0 }
                    };
                    let wt = 1.0 / (e2w + b2);
                    if !(wt.is_finite() && fw.h[idx].is_finite()) {
                        continue;
                    }
                    acc.0 += fw.h[idx] * wt;
                    acc.1 += fw.coherence[idx] * wt;
                    acc.2 += fw.random_error[idx].powi(2) * wt;
                    acc.3 += wt;
                    acc.4 += fw.multiple_coherence[o * nf + k] * wt;
                }
                let (h, g2, err) = if acc.3 > 0.0 {
                    (acc.0 / acc.3, acc.1 / acc.3, (acc.2 / acc.3).sqrt())
                } else {
                    let r = &frfs[reference];
                    (r.h[idx], r.coherence[idx], r.random_error[idx])
                };
                out.h[idx] = h;
                out.coherence[idx] = g2;
                out.random_error[idx] = err;
                if acc.3 > 0.0 {
                    mult.0 += acc.4 / acc.3;
                    mult.1 += 1.0;
                }
            }
            out.multiple_coherence[o * nf + k] = if mult.1 > 0.0 {
                mult.0 / mult.1
            } else {
                frfs[reference].multiple_coherence[o * nf + k]
            };
        }
        out.averages[k] = frfs[reference].averages[k];
    }
    Ok(out)
}

/// Inverse of a small Hermitian matrix, or `None` when its reciprocal condition number
/// (by the 1-norm) is below 1e-12.
fn invert(m: &DMatrix<Complex64>) -> Option<DMatrix<Complex64>> {
    let inv = m.clone().try_inverse()?;
    let norm1 = |a: &DMatrix<Complex64>| {
        (0..a.ncols())
            .map(|j| a.column(j).iter().map(|v| v.norm()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let rcond = 1.0 / (norm1(m) * norm1(&inv));
    (rcond.is_finite() && rcond >= 1e-12).then_some(inv)
}

/// Partial coherence of input `i` with channel `y`, both conditioned on the other inputs
/// `R`: `G_ab.R = G_ab - G_aR G_RR^-1 G_Rb` (Bendat and Piersol 2010, eq 7.100-7.107),
/// `g2 = |G_iy.R|^2 / (G_ii.R G_yy.R)`.
fn partial_coherence(sm: &SpectralMatrix, k: usize, q: usize, i: usize, y: usize) -> f64 {
    let rest: Vec<usize> = (0..q).filter(|&r| r != i).collect();
    let g = |a: usize, b: usize| sm.at(k, a, b);
    let cond = |a: usize, b: usize| -> Complex64 {
        if rest.is_empty() {
            return g(a, b);
        }
        let grr = DMatrix::from_fn(rest.len(), rest.len(), |u, v| g(rest[u], rest[v]));
        let grb = DMatrix::from_fn(rest.len(), 1, |u, _| g(rest[u], b));
        let gar = DMatrix::from_fn(1, rest.len(), |_, v| g(a, rest[v]));
        match grr.lu().solve(&grb) {
            Some(x) => g(a, b) - (gar * x)[0],
            None => Complex64::new(0.0, 0.0),
        }
    };
    let (gii, gyy) = (cond(i, i).re, cond(y, y).re);
    if gii <= 0.0 || gyy <= 0.0 {
        0.0
    } else {
        (cond(i, y).norm_sqr() / (gii * gyy)).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_pair(h: Complex64, g2: f64, err: f64, averages: f64) -> Frf {
        Frf {
            freq_hz: vec![1.0],
            n_inputs: 1,
            n_outputs: 1,
            h: vec![h],
            coherence: vec![g2],
            multiple_coherence: vec![g2],
            random_error: vec![err],
            averages: vec![averages],
        }
    }

    /// A short window whose estimate departs from the longest one by far more than their
    /// random errors allow is down-weighted by that bias; one that agrees within them
    /// keeps its random-error weight.
    #[test]
    fn composite_down_weights_a_biased_window() {
        let truth = Complex64::new(2.0, -1.0);
        let long = one_pair(truth, 0.99, 0.01, 5.0);
        // 5 % low, with a quarter of the long window's random error.
        let biased = one_pair(truth * 0.95, 0.99, 0.0025, 80.0);
        let c = composite(&[long.clone(), biased], &[20.0, 5.0]).expect("same grid");
        let e = (c.h[0] / truth - 1.0).norm();
        // Weights 1/1e-4 and 1/(6.25e-6 + b^2) with b^2 = 0.0025 - 2 (1e-4 + 6.25e-6):
        // the biased window gets 4 %, so the composite is 0.2 % low.
        assert!(e < 0.003, "composite error {e}");
        let agreeing = one_pair(truth * 1.001, 0.99, 0.0025, 80.0);
        let c = composite(&[long, agreeing], &[20.0, 5.0]).expect("same grid");
        // Random-error weights 1e4 and 1.6e5: the short window carries 94 %.
        let share = (c.h[0] / truth - 1.0).norm() / 0.001;
        assert!((share - 0.941).abs() < 0.01, "share {share}");
    }

    /// Below every window's two-period limit the longest window is used alone.
    #[test]
    fn composite_falls_back_to_the_longest_window() {
        let long = one_pair(Complex64::new(1.0, 0.0), 0.9, 0.05, 3.0);
        let short = one_pair(Complex64::new(3.0, 0.0), 0.9, 0.01, 30.0);
        // At 1 Hz a 1.5 s window has 1.5 periods, a 0.5 s window 0.5.
        let c = composite(&[long, short], &[1.5, 0.5]).expect("same grid");
        assert_eq!(c.h[0], Complex64::new(1.0, 0.0));
    }
}
