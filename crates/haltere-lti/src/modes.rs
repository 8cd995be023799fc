//! Modes of a linear model: eigenvalues, right eigenvectors, natural frequency, damping,
//! time constants, and how strongly each state takes part in each mode.
//!
//! Eigenvectors are printed as the dissertation prints them (Faruque 2011, eq 3.31 and
//! 4.16): unit 2-norm, as magnitude and phase per state, the phase measured from the
//! component of largest magnitude (which therefore has phase 0).

use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;

use crate::error::AnalysisError;

/// Eigenvalues and right eigenvectors of a real square matrix: `A v_k = lambda_k v_k`.
#[derive(Debug, Clone)]
pub struct Eigen {
    /// Eigenvalues, least stable (largest real part) first; a conjugate pair is listed with
    /// its positive imaginary part first.
    pub values: Vec<Complex64>,
    /// Right eigenvectors as columns, in the order of `values`, each of unit 2-norm.
    pub vectors: Mat<Complex64>,
}

fn square(a: &Mat<f64>) -> Result<usize, AnalysisError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(AnalysisError::BadArgument {
            name: "A",
            message: format!("must be square, is {} x {}", n, a.ncols()),
        });
    }
    Ok(n)
}

/// Eigenvalues and unit right eigenvectors of a real square matrix (faer's real Schur-based
/// `eigen`, which returns complex pairs unpacked).
///
/// # Errors
/// [`AnalysisError::EigenFailed`] if the QR iteration does not converge;
/// [`AnalysisError::BadArgument`] if `a` is not square.
pub fn eigen(a: &Mat<f64>) -> Result<Eigen, AnalysisError> {
    let n = square(a)?;
    if n == 0 {
        return Ok(Eigen {
            values: vec![],
            vectors: Mat::zeros(0, 0),
        });
    }
    let evd = a.eigen().map_err(|_| AnalysisError::EigenFailed { n })?;
    let s = evd.S();
    let u = evd.U();
    let mut order: Vec<usize> = (0..n).collect();
    let val = |k: usize| Complex64::new(s[k].re, s[k].im);
    order.sort_by(|&i, &j| {
        let (a, b) = (val(i), val(j));
        b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im))
    });
    let values: Vec<Complex64> = order.iter().map(|&k| val(k)).collect();
    let mut vectors = Mat::from_fn(n, n, |i, j| {
        let z = u[(i, order[j])];
        Complex64::new(z.re, z.im)
    });
    for j in 0..n {
        let norm = (0..n)
            .map(|i| vectors[(i, j)].norm_sqr())
            .sum::<f64>()
            .sqrt();
        if norm > 0.0 {
            for i in 0..n {
                vectors[(i, j)] /= norm;
            }
        }
    }
    Ok(Eigen { values, vectors })
}

/// Eigenvalues only, least stable first.
///
/// # Errors
/// As [`eigen`].
pub fn eigenvalues(a: &Mat<f64>) -> Result<Vec<Complex64>, AnalysisError> {
    let n = square(a)?;
    if n == 0 {
        return Ok(vec![]);
    }
    let mut v: Vec<Complex64> = a
        .eigenvalues()
        .map_err(|_| AnalysisError::EigenFailed { n })?
        .into_iter()
        .map(|z| Complex64::new(z.re, z.im))
        .collect();
    v.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    Ok(v)
}

/// How one state takes part in a mode.
#[derive(Debug, Clone, Serialize)]
pub struct Participation {
    /// State name.
    pub state: String,
    /// Magnitude of the state's component of the unit eigenvector (in the state's units).
    pub magnitude: f64,
    /// Phase relative to the largest component, deg, in (-180, 180].
    pub phase_deg: f64,
}

/// One mode (eigenvalue) of a linear model with its derived quantities.
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// Eigenvalue real part, 1/s.
    pub re: f64,
    /// Eigenvalue imaginary part, rad/s.
    pub im: f64,
    /// Natural frequency |lambda|, rad/s.
    pub omega_n_rad_s: f64,
    /// Damping ratio -Re(lambda)/|lambda|; `None` for lambda = 0, where it is undefined.
    pub damping_ratio: Option<f64>,
    /// Time constant -1/Re(lambda), s, for a decaying mode (of the envelope, if
    /// oscillatory); `None` otherwise.
    pub time_constant_s: Option<f64>,
    /// Time to double ln 2 / Re(lambda), s, for a growing mode; `None` otherwise.
    pub time_to_double_s: Option<f64>,
    /// Period 2 pi / |Im(lambda)|, s, of an oscillatory mode; `None` for a real one.
    pub period_s: Option<f64>,
    /// Normalised right eigenvector, state by state.
    pub shape: Vec<Participation>,
}

impl Mode {
    /// The eigenvalue as a complex number.
    pub fn eigenvalue(&self) -> Complex64 {
        Complex64::new(self.re, self.im)
    }

    fn from_pair(lambda: Complex64, v: &[Complex64], states: &[String]) -> Self {
        let wn = lambda.norm();
        let (re, im) = (lambda.re, lambda.im);
        let big = v
            .iter()
            .copied()
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
            .unwrap_or(Complex64::new(1.0, 0.0));
        let reference = if big.norm() > 0.0 {
            big / big.norm()
        } else {
            Complex64::new(1.0, 0.0)
        };
        let shape = v
            .iter()
            .zip(states)
            .map(|(z, s)| {
                let r = z / reference;
                let phase_deg = if r.norm() == 0.0 {
                    0.0
                } else {
                    r.arg().to_degrees()
                };
                Participation {
                    state: s.clone(),
                    magnitude: z.norm(),
                    phase_deg,
                }
            })
            .collect();
        Mode {
            re,
            im,
            omega_n_rad_s: wn,
            damping_ratio: (wn > 0.0).then(|| -re / wn),
            time_constant_s: (re < 0.0).then(|| -1.0 / re),
            time_to_double_s: (re > 0.0).then(|| std::f64::consts::LN_2 / re),
            period_s: (im != 0.0).then(|| 2.0 * std::f64::consts::PI / im.abs()),
            shape,
        }
    }
}

/// The modes of a model's state matrix, least stable first.
///
/// # Errors
/// As [`eigen`].
pub fn modes(a: &Mat<f64>, states: &[String]) -> Result<Vec<Mode>, AnalysisError> {
    let e = eigen(a)?;
    let n = e.values.len();
    Ok((0..n)
        .map(|j| {
            let v: Vec<Complex64> = (0..n).map(|i| e.vectors[(i, j)]).collect();
            Mode::from_pair(e.values[j], &v, states)
        })
        .collect())
}

/// Counts that describe the qualitative structure of a pole set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PoleStructure {
    /// Real poles.
    pub real: usize,
    /// Complex-conjugate pairs.
    pub complex_pairs: usize,
    /// Poles with positive real part.
    pub unstable: usize,
}

/// The structure of a pole set. A pole counts as real when its imaginary part is exactly
/// zero, as faer's real Schur form returns real eigenvalues (1 x 1 blocks).
pub fn pole_structure(poles: &[Complex64]) -> PoleStructure {
    let real = poles.iter().filter(|z| z.im == 0.0).count();
    PoleStructure {
        real,
        complex_pairs: (poles.len() - real) / 2,
        unstable: poles.iter().filter(|z| z.re > 0.0).count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mat_from_rows;

    #[test]
    fn second_order_mode_quantities() {
        // x'' + 2 zeta wn x' + wn^2 x = 0: lambda = -zeta wn +- i wn sqrt(1 - zeta^2).
        let (wn, zeta) = (5.0, 0.3);
        let a = mat_from_rows(
            "A",
            &[vec![0.0, 1.0], vec![-wn * wn, -2.0 * zeta * wn]],
            2,
            2,
        )
        .expect("2 x 2");
        let m = modes(&a, &["x".into(), "v".into()]).expect("converges");
        // Round-off of a 2 x 2 QR iteration: a few eps times |A| = 25.
        let tol = 1e-12 * 25.0;
        assert!((m[0].omega_n_rad_s - wn).abs() < tol);
        assert!((m[0].damping_ratio.expect("nonzero") - zeta).abs() < tol);
        assert!((m[0].time_constant_s.expect("stable") - 1.0 / (zeta * wn)).abs() < tol);
        assert!(m[0].im > 0.0 && m[1].im < 0.0);
        let period = 2.0 * std::f64::consts::PI / (wn * (1.0 - zeta * zeta).sqrt());
        assert!((m[0].period_s.expect("oscillatory") - period).abs() < tol);
        // Velocity over position is lambda, so |v|/|x| = wn and the phase of v leads x by
        // arg(lambda); v is the larger component and is the phase reference.
        let (x, v) = (&m[0].shape[0], &m[0].shape[1]);
        assert!((v.magnitude / x.magnitude - wn).abs() < 1e-10);
        assert!((x.phase_deg + m[0].eigenvalue().arg().to_degrees()).abs() < 1e-9);
        assert_eq!(v.phase_deg, 0.0);
    }

    #[test]
    fn unstable_real_mode_time_to_double() {
        let a = mat_from_rows("A", &[vec![2.0]], 1, 1).expect("1 x 1");
        let m = modes(&a, &["x".into()]).expect("converges");
        assert_eq!(m[0].time_to_double_s, Some(std::f64::consts::LN_2 / 2.0));
        assert_eq!(m[0].time_constant_s, None);
        assert_eq!(m[0].period_s, None);
        let zero = modes(&Mat::zeros(1, 1), &["x".into()]).expect("converges");
        assert_eq!(zero[0].damping_ratio, None);
    }
}
