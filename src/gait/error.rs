//! Why a gait could not be built or sampled: the model, the leg inverse kinematics, the spline
//! timing, or the size of a key-pose vector.

use super::spline::SplineError;
use crate::model::{IkError, ModelError};

/// Why a gait could not be built or sampled.
#[derive(Debug, thiserror::Error)]
pub enum GaitError {
    /// The robot model lacks something.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Leg inverse kinematics failed (a footprint out of reach).
    #[error("{what}: {source}")]
    Ik {
        /// Where.
        what: String,
        /// The failure.
        source: IkError,
    },
    /// The key-pose timing is degenerate.
    #[error(transparent)]
    Spline(#[from] SplineError),
    /// A key-pose vector has the wrong size.
    #[error("key poses: expected {expected} values, got {got}")]
    Dimension {
        /// Expected.
        expected: usize,
        /// Got.
        got: usize,
    },
}
