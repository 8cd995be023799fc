//! The whole analysis of a model, as `haltere analyze` prints it: modes, handling qualities
//! of every input/output pair, and controllability of all inputs and of each alone.

use crate::control::{Combination, combination};
use crate::error::AnalysisError;
use crate::freq::{
    HandlingQualities, default_grid, frequency_response_all, handling_qualities_sampled, siso,
};
use crate::model::StateSpace;
use crate::modes::{Mode, modes};

/// Handling qualities of one input/output pair.
#[derive(Debug, Clone)]
pub struct PairQualities {
    /// Input name.
    pub input: String,
    /// Output name.
    pub output: String,
    /// Margins, bandwidth and phase delay.
    pub qualities: HandlingQualities,
}

/// The analysis of one model.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The model analysed.
    pub model: StateSpace,
    /// Its modes, least stable first.
    pub modes: Vec<Mode>,
    /// Handling qualities of every (output, input) pair, outputs outer.
    pub responses: Vec<PairQualities>,
    /// Controllability from all inputs together, then from each alone (when there are
    /// several).
    pub controllability: Vec<Combination>,
}

/// Runs every analysis on a model, on the frequency grid of [`default_grid`].
///
/// # Errors
/// Eigen or SVD failures; a grid frequency that is a pole on the imaginary axis.
pub fn analyze(model: StateSpace) -> Result<Analysis, AnalysisError> {
    let modes = modes(&model.a, &model.states)?;
    let grid = default_grid(&model)?;
    let mut responses = Vec::new();
    for row in frequency_response_all(&model, &grid)? {
        for fr in row {
            let g = siso(&model, &fr.input, &fr.output)?;
            responses.push(PairQualities {
                input: fr.input.clone(),
                output: fr.output.clone(),
                qualities: handling_qualities_sampled(&g, fr)?,
            });
        }
    }
    let states: Vec<&str> = model.states.iter().map(String::as_str).collect();
    let inputs: Vec<&str> = model.inputs.iter().map(String::as_str).collect();
    let mut controllability = Vec::new();
    if !inputs.is_empty() {
        controllability.push(combination(&model, &states, &inputs)?);
        if inputs.len() > 1 {
            for u in &inputs {
                controllability.push(combination(&model, &states, &[u])?);
            }
        }
    }
    Ok(Analysis {
        model,
        modes,
        responses,
        controllability,
    })
}
