//! Monte Carlo pole spread: the poles of a model whose parameters carry normally distributed
//! errors, as Faruque 2011 draws them in Fig 3.16 and 4.9 from the Cramer-Rao standard
//! deviations of Tables 3.5 and 4.2.

use faer::Mat;
use num_complex::Complex64;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::AnalysisError;
use crate::model::StateSpace;
use crate::modes::{PoleStructure, eigenvalues, pole_structure};

/// Which matrix an uncertain parameter lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Matrix {
    /// The state matrix.
    A,
    /// The input matrix.
    B,
}

/// One uncertain entry of A or B with its standard deviation in percent of its value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Parameter {
    /// The matrix.
    pub matrix: Matrix,
    /// Row index (a state).
    pub row: usize,
    /// Column index (a state for A, an input for B).
    pub col: usize,
    /// Standard deviation, percent of the nominal value.
    pub std_percent: f64,
}

impl Parameter {
    /// The entry `matrix[row][col]` named by signals: `row` is a state; `col` is a state
    /// for A and an input for B (e.g. `M_u = A[q][u]`, `M_phioff = B[q][phi_off]`).
    ///
    /// # Errors
    /// Unknown names; [`AnalysisError::OutOfRange`] for a negative or non-finite deviation.
    pub fn new(
        ss: &StateSpace,
        matrix: Matrix,
        row: &str,
        col: &str,
        std_percent: f64,
    ) -> Result<Self, AnalysisError> {
        check_std(std_percent)?;
        let col = match matrix {
            Matrix::A => ss.state_index(col)?,
            Matrix::B => ss.input_index(col)?,
        };
        Ok(Self {
            matrix,
            row: ss.state_index(row)?,
            col,
            std_percent,
        })
    }
}

fn check_std(std_percent: f64) -> Result<(), AnalysisError> {
    AnalysisError::check(
        std_percent >= 0.0 && std_percent.is_finite(),
        "std_percent",
        std_percent,
        "[0, inf)",
    )
}

/// The pole clouds of a Monte Carlo run.
#[derive(Debug, Clone, Serialize)]
pub struct PoleSpread {
    /// Nominal poles, least stable first.
    pub nominal: Vec<Complex64>,
    /// Structure of the nominal poles.
    pub nominal_structure: PoleStructure,
    /// Poles of each sample, least stable first.
    pub samples: Vec<Vec<Complex64>>,
    /// Whether each sample keeps the nominal structure.
    pub structure_kept: Vec<bool>,
}

impl PoleSpread {
    /// Fraction of samples that keep the nominal structure.
    pub fn fraction_kept(&self) -> f64 {
        let kept = self.structure_kept.iter().filter(|&&k| k).count();
        kept as f64 / self.structure_kept.len().max(1) as f64
    }
}

/// Poles of `A - B K` (or of A when `feedback` is `None`) for `n_samples` draws in which each
/// parameter is `p (1 + std_percent / 100 * z)` with independent standard normal z, from
/// rand's `StdRng` (ChaCha12) seeded with `seed`, so a run is reproducible.
///
/// Errors in B move the poles only through a feedback loop; without one, give A entries.
///
/// # Errors
/// [`AnalysisError::BadArgument`] for `n_samples == 0`, an index outside the model or a K of
/// the wrong shape; eigen failures.
pub fn pole_spread(
    ss: &StateSpace,
    parameters: &[Parameter],
    feedback: Option<&Mat<f64>>,
    n_samples: usize,
    seed: u64,
) -> Result<PoleSpread, AnalysisError> {
    if n_samples == 0 {
        return Err(AnalysisError::BadArgument {
            name: "n_samples",
            message: "must be at least 1".into(),
        });
    }
    let (n, m) = (ss.n_states(), ss.n_inputs());
    for p in parameters {
        let cols = if p.matrix == Matrix::A { n } else { m };
        if p.row >= n || p.col >= cols {
            return Err(AnalysisError::BadArgument {
                name: "parameters",
                message: format!("{:?}[{}][{}] is outside the model", p.matrix, p.row, p.col),
            });
        }
    }
    if let Some(k) = feedback
        && (k.nrows() != m || k.ncols() != n)
    {
        return Err(AnalysisError::BadArgument {
            name: "feedback",
            message: format!("K must be {m} x {n}, is {} x {}", k.nrows(), k.ncols()),
        });
    }
    let closed = |a: &Mat<f64>, b: &Mat<f64>| match feedback {
        Some(k) => a - b * k,
        None => a.clone(),
    };
    let nominal = eigenvalues(&closed(&ss.a, &ss.b))?;
    let nominal_structure = pole_structure(&nominal);
    // Draw every factor first, in one sequence, so the result does not depend on how the
    // eigenvalue work is split across threads.
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let factors: Vec<f64> = (0..n_samples * parameters.len())
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            z
        })
        .collect();
    let np = parameters.len();
    let samples: Vec<Vec<Complex64>> = (0..n_samples)
        .into_par_iter()
        .map(|k| {
            let zs = &factors[k * np..(k + 1) * np];
            let (mut a, mut b) = (ss.a.clone(), ss.b.clone());
            for (p, z) in parameters.iter().zip(zs) {
                let f = 1.0 + p.std_percent / 100.0 * z;
                match p.matrix {
                    Matrix::A => a[(p.row, p.col)] = ss.a[(p.row, p.col)] * f,
                    Matrix::B => b[(p.row, p.col)] = ss.b[(p.row, p.col)] * f,
                }
            }
            eigenvalues(&closed(&a, &b))
        })
        .collect::<Result<_, _>>()?;
    let structure_kept = samples
        .iter()
        .map(|p| pole_structure(p) == nominal_structure)
        .collect();
    Ok(PoleSpread {
        nominal,
        nominal_structure,
        samples,
        structure_kept,
    })
}
