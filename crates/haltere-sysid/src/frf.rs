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
    })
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
