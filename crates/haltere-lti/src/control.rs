//! Controllability and reachability: rank tests, the infinite-time controllability gramian,
//! reachable ellipsoids and the ranking of input combinations (Faruque 2011, eq 3.9-3.10 and
//! Chapter 7; Dullerud and Paganini, *A Course in Robust Control Theory*, 2000, ch 2).

use faer::Mat;
use serde::Serialize;

use crate::error::AnalysisError;
use crate::model::StateSpace;
use crate::modes::eigenvalues;

/// The controllability matrix `[B, A B, A^2 B, ..., A^(n-1) B]` (n x n m).
pub fn controllability_matrix(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let (n, m) = (a.nrows(), b.ncols());
    let mut out = Mat::zeros(n, n * m);
    let mut block = b.clone();
    for k in 0..n {
        for j in 0..m {
            for i in 0..n {
                out[(i, k * m + j)] = block[(i, j)];
            }
        }
        block = a * &block;
    }
    out
}

/// Result of a rank test.
#[derive(Debug, Clone, Serialize)]
pub struct RankTest {
    /// Numerical rank: singular values above `tolerance`.
    pub rank: usize,
    /// Number of states; the pair is controllable when `rank == n`.
    pub n: usize,
    /// Singular values, largest first.
    pub singular_values: Vec<f64>,
    /// The threshold used: `max(rows, cols) * eps * sigma_max` (as MATLAB's `rank`).
    pub tolerance: f64,
}

impl RankTest {
    /// Whether the rank is full.
    pub fn full(&self) -> bool {
        self.rank == self.n
    }
}

/// Rank of the controllability matrix from its singular values, not from a determinant.
///
/// The test is on the unscaled matrix. Its columns `A^k B` grow like `|lambda_max|^k`, so
/// for models whose poles span many decades the relative tolerance hides weakly
/// controllable directions; the gramian measures of [`reachability`] grade them instead.
///
/// # Errors
/// [`AnalysisError::SvdFailed`] if the SVD does not converge.
pub fn controllability_rank(a: &Mat<f64>, b: &Mat<f64>) -> Result<RankTest, AnalysisError> {
    let c = controllability_matrix(a, b);
    let (r, k) = (c.nrows(), c.ncols());
    let singular_values = if r == 0 || k == 0 {
        vec![]
    } else {
        c.singular_values()
            .map_err(|_| AnalysisError::SvdFailed { rows: r, cols: k })?
    };
    let smax = singular_values.first().copied().unwrap_or(0.0);
    let tolerance = r.max(k) as f64 * f64::EPSILON * smax;
    let rank = singular_values.iter().filter(|&&s| s > tolerance).count();
    Ok(RankTest {
        rank,
        n: a.nrows(),
        singular_values,
        tolerance,
    })
}

/// Largest order the Lyapunov solver accepts (its Kronecker system has n^2 unknowns).
pub const LYAPUNOV_MAX_STATES: usize = 40;

/// Checks that every eigenvalue of `a` has real part below `-8 n eps |A|_F`, the round-off
/// scale of the eigenvalues themselves.
///
/// # Errors
/// [`AnalysisError::NotHurwitz`] naming the least stable eigenvalue.
pub fn require_hurwitz(a: &Mat<f64>) -> Result<(), AnalysisError> {
    let n = a.nrows();
    let ev = eigenvalues(a)?;
    let threshold = -8.0 * n as f64 * f64::EPSILON * a.norm_l2();
    if let Some(z) = ev.first()
        && z.re >= threshold
    {
        return Err(AnalysisError::NotHurwitz {
            re: z.re,
            im: z.im,
            threshold,
        });
    }
    Ok(())
}

/// Solves the continuous Lyapunov equation `A X + X A^T + Q = 0` for Hurwitz `A`.
///
/// Neither faer nor nalgebra provides a Lyapunov or Sylvester solver, so it is written here
/// in the Kronecker form `(I (x) A + A (x) I) vec(X) = -vec(Q)` and solved by LU with full
/// pivoting. That costs O(n^6) but is exact up to the conditioning of the Kronecker sum and
/// needs no Schur reordering; for the n <= ~15 models of flight dynamics it takes well under
/// a millisecond to a few, and it is refused beyond [`LYAPUNOV_MAX_STATES`]. A
/// Bartels-Stewart solver (Bartels and Stewart, 1972, Comm. ACM 15(9)) would be the choice
/// for larger n. The result is symmetrised, as the exact solution is symmetric for
/// symmetric Q.
///
/// # Errors
/// [`AnalysisError::NotHurwitz`] when A has an eigenvalue with non-negative real part (the
/// infinite-time integral then diverges and the equation's solution, if any, is not the
/// gramian); [`AnalysisError::TooLarge`]; [`AnalysisError::BadArgument`] for shapes.
pub fn lyapunov(a: &Mat<f64>, q: &Mat<f64>) -> Result<Mat<f64>, AnalysisError> {
    let n = a.nrows();
    if a.ncols() != n || q.nrows() != n || q.ncols() != n {
        return Err(AnalysisError::BadArgument {
            name: "lyapunov",
            message: format!(
                "A is {} x {} and Q is {} x {}; both must be square of one size",
                n,
                a.ncols(),
                q.nrows(),
                q.ncols()
            ),
        });
    }
    if n > LYAPUNOV_MAX_STATES {
        return Err(AnalysisError::TooLarge {
            n,
            max: LYAPUNOV_MAX_STATES,
        });
    }
    if n == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    require_hurwitz(a)?;
    // vec stacks columns: vec(X)[i + n j] = X[i][j].
    // (A X)[i][j] = sum_k A[i][k] X[k][j]; (X A^T)[i][j] = sum_k X[i][k] A[j][k].
    let nn = n * n;
    let mut k = Mat::<f64>::zeros(nn, nn);
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for kk in 0..n {
                k[(row, kk + n * j)] += a[(i, kk)];
                k[(row, i + n * kk)] += a[(j, kk)];
            }
        }
    }
    let rhs = Mat::from_fn(nn, 1, |r, _| -q[(r % n, r / n)]);
    let lu = k.full_piv_lu();
    let x = faer::linalg::solvers::Solve::solve(&lu, &rhs);
    Ok(Mat::from_fn(n, n, |i, j| {
        0.5 * (x[(i + n * j, 0)] + x[(j + n * i, 0)])
    }))
}

/// Infinite-time controllability gramian `X_c = int_0^inf e^(A t) B B^T e^(A^T t) dt`, the
/// solution of `A X_c + X_c A^T + B B^T = 0` (Faruque 2011, eq 3.9).
///
/// # Errors
/// As [`lyapunov`].
pub fn controllability_gramian(a: &Mat<f64>, b: &Mat<f64>) -> Result<Mat<f64>, AnalysisError> {
    let bbt = b * b.transpose();
    lyapunov(a, &bbt)
}

/// Eigen-decomposition of a symmetric positive semi-definite matrix, eigenvalues largest
/// first. Eigenvalues within the round-off bound `8 n eps lambda_max` of zero are set to
/// zero (an uncontrollable direction then has a zero semi-axis, not one of sqrt(eps)).
fn psd_eigen(what: &'static str, x: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), AnalysisError> {
    let n = x.nrows();
    let evd = x
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|_| AnalysisError::EigenFailed { n })?;
    let s = evd.S();
    let u = evd.U();
    let lmax = (0..n).map(|i| s[i].abs()).fold(0.0, f64::max);
    let tolerance = 8.0 * n as f64 * f64::EPSILON * lmax;
    let mut vals = Vec::with_capacity(n);
    for i in (0..n).rev() {
        let v = s[i];
        if v < -tolerance {
            return Err(AnalysisError::NotPositiveSemiDefinite {
                what,
                eigenvalue: v,
                tolerance,
            });
        }
        vals.push(if v <= tolerance { 0.0 } else { v });
    }
    let vecs = Mat::from_fn(n, n, |i, j| u[(i, n - 1 - j)]);
    Ok((vals, vecs))
}

/// One semi-axis of the reachable ellipsoid.
#[derive(Debug, Clone, Serialize)]
pub struct EllipsoidAxis {
    /// Semi-axis length, sqrt of an eigenvalue of `X_c` (in the units of the states, per
    /// unit input norm).
    pub length: f64,
    /// Unit direction in state space.
    pub direction: Vec<f64>,
}

/// Reachability measures of one (A, B) pair.
#[derive(Debug, Clone, Serialize)]
pub struct Reachability {
    /// The controllability gramian `X_c`, row-major.
    pub gramian: Vec<Vec<f64>>,
    /// Its symmetric square root `X_c^(1/2)`, row-major.
    pub sqrt_gramian: Vec<Vec<f64>>,
    /// `det(X_c^(1/2))`, proportional to the volume of the reachable ellipsoid.
    pub det_sqrt_gramian: f64,
    /// `||X_c^(1/2)||_F = sqrt(trace X_c)`, the root sum square of the semi-axes (eq 7.10).
    pub frobenius_sqrt_gramian: f64,
    /// Semi-axes of the ellipsoid `X_c^(1/2) {||x|| <= 1}` reached with unit-energy input,
    /// longest first.
    pub axes: Vec<EllipsoidAxis>,
}

/// The gramian, its square root and the reachable ellipsoid of `(A, B)`.
///
/// # Errors
/// As [`lyapunov`]; [`AnalysisError::NotPositiveSemiDefinite`] if the computed gramian is
/// indefinite beyond round-off (an ill-conditioned Lyapunov solve).
pub fn reachability(a: &Mat<f64>, b: &Mat<f64>) -> Result<Reachability, AnalysisError> {
    let x = controllability_gramian(a, b)?;
    let n = x.nrows();
    let (vals, vecs) = psd_eigen("controllability gramian", &x)?;
    let roots: Vec<f64> = vals.iter().map(|v| v.sqrt()).collect();
    let sqrt = Mat::from_fn(n, n, |i, j| {
        (0..n).map(|k| vecs[(i, k)] * roots[k] * vecs[(j, k)]).sum()
    });
    let axes = (0..n)
        .map(|k| EllipsoidAxis {
            length: roots[k],
            direction: (0..n).map(|i| vecs[(i, k)]).collect(),
        })
        .collect();
    Ok(Reachability {
        gramian: crate::model::mat_to_rows(&x),
        sqrt_gramian: crate::model::mat_to_rows(&sqrt),
        det_sqrt_gramian: roots.iter().product(),
        frobenius_sqrt_gramian: vals.iter().sum::<f64>().sqrt(),
        axes,
    })
}

/// Percentage gain of `a` over `b`, `100 (a / b - 1)`, as Chapter 7 reports them
/// ("u3 provides a 672% increase over u1").
pub fn percent_gain(a: f64, b: f64) -> f64 {
    100.0 * (a / b - 1.0)
}

/// Controllability and reachability of one combination of inputs.
#[derive(Debug, Clone, Serialize)]
pub struct Combination {
    /// The inputs in the combination.
    pub inputs: Vec<String>,
    /// Rank test of the controllability matrix.
    pub rank: RankTest,
    /// Gramian measures (the same for every combination when A is Hurwitz; `None` with the
    /// reason in `reachability_error` otherwise).
    pub reachability: Option<Reachability>,
    /// Why the gramian could not be computed, if it could not.
    pub reachability_error: Option<String>,
}

/// Every non-empty combination of `inputs` (in the order given, subsets by increasing size)
/// on the sub-system of the given states, each with its rank test and gramian measures.
/// Sorted by `det(X_c^(1/2))`, largest first, then by size; combinations without a
/// gramian last.
///
/// # Errors
/// [`crate::ModelError::UnknownName`] for names the model lacks; [`AnalysisError::BadArgument`]
/// for an empty input list or more than 16 inputs; SVD and eigen failures.
pub fn rank_combinations(
    ss: &StateSpace,
    states: &[&str],
    inputs: &[&str],
) -> Result<Vec<Combination>, AnalysisError> {
    if inputs.is_empty() || inputs.len() > 16 {
        return Err(AnalysisError::BadArgument {
            name: "inputs",
            message: format!("need 1 to 16 inputs, got {}", inputs.len()),
        });
    }
    let mut masks: Vec<u32> = (1..(1u32 << inputs.len())).collect();
    masks.sort_by_key(|m| (m.count_ones(), m.reverse_bits()));
    let mut out = Vec::with_capacity(masks.len());
    for mask in masks {
        let chosen: Vec<&str> = inputs
            .iter()
            .enumerate()
            .filter(|(k, _)| mask & (1 << k) != 0)
            .map(|(_, s)| *s)
            .collect();
        out.push(combination(ss, states, &chosen)?);
    }
    out.sort_by(|x, y| {
        let d = |c: &Combination| c.reachability.as_ref().map(|r| r.det_sqrt_gramian);
        match (d(x), d(y)) {
            (Some(a), Some(b)) => b.total_cmp(&a),
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (None, None) => std::cmp::Ordering::Equal,
        }
        .then(x.inputs.len().cmp(&y.inputs.len()))
    });
    Ok(out)
}

/// Rank test and gramian measures of one input combination on a sub-system.
///
/// # Errors
/// As [`rank_combinations`].
pub fn combination(
    ss: &StateSpace,
    states: &[&str],
    inputs: &[&str],
) -> Result<Combination, AnalysisError> {
    let sub = ss.subsystem(states, inputs)?;
    let rank = controllability_rank(&sub.a, &sub.b)?;
    let (reachability, reachability_error) = match reachability(&sub.a, &sub.b) {
        Ok(r) => (Some(r), None),
        Err(e @ (AnalysisError::NotHurwitz { .. } | AnalysisError::TooLarge { .. })) => {
            (None, Some(e.to_string()))
        }
        Err(e) => return Err(e),
    };
    Ok(Combination {
        inputs: inputs.iter().map(|s| s.to_string()).collect(),
        rank,
        reachability,
        reachability_error,
    })
}
