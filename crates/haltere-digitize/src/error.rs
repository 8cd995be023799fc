//! Errors of the digitization path.

use thiserror::Error;

/// Everything that can go wrong between images and fitted kinematics.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DigitizeError {
    /// A parameter is outside its allowed range.
    #[error("{name} = {value} is outside the allowed range {allowed}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Allowed range, in words.
        allowed: &'static str,
    },
    /// A calibration file could not be read or has the wrong shape.
    #[error("calibration: {0}")]
    Calibration(String),
    /// A DLT calibration value parses as a number but is NaN or infinite.
    #[error(
        "calibration: line {line}, column {column}: {text:?} = {value} is not a finite DLT \
         coefficient"
    )]
    NonFiniteCoefficient {
        /// Line of the file (from 1).
        line: usize,
        /// Column, i.e. camera (from 1).
        column: usize,
        /// The value as written.
        text: String,
        /// The value read.
        value: f64,
    },
    /// A DLT camera is degenerate (its 3x3 part is singular).
    #[error("camera {camera}: DLT coefficients are degenerate (|det| = {det:e})")]
    DegenerateCamera {
        /// Camera index.
        camera: usize,
        /// Determinant of the 3x3 part.
        det: f64,
    },
    /// The views disagree in frame count or size.
    #[error("views: {0}")]
    Views(String),
    /// An image could not be read or written.
    #[error("image {path}: {message}")]
    Image {
        /// File involved.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A frame could not be reconstructed (too few voxels, a wing not found, ...).
    #[error("frame {frame}: {reason}")]
    Frame {
        /// Frame index.
        frame: usize,
        /// Why.
        reason: String,
    },
    /// Too few samples or wingbeats to average or fit.
    #[error("not enough data: {0}")]
    NotEnoughData(String),
    /// A curve fit failed to converge.
    #[error("fit of {program} did not converge: {reason}")]
    FitFailed {
        /// Program being fitted.
        program: String,
        /// Termination reason.
        reason: String,
    },
    /// File input/output.
    #[error("{path}: {source}")]
    Io {
        /// File involved.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), DigitizeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DigitizeError::BadParameter {
            name,
            value,
            allowed: "finite and > 0",
        })
    }
}
