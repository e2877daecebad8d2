//! The one error enum of the engine.

use crate::filter::Step;
use core::fmt;

/// Everything that can go wrong in the engine; each variant names what happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UkfError {
    /// A construction parameter is out of its documented range (`name` says which).
    InvalidParameter {
        /// Parameter name, e.g. `"w0"` or `"alpha"`.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// An input matrix or vector (state, covariance, Q, R) contains NaN or Inf.
    NonFiniteInput {
        /// Which input, e.g. `"process noise Q"`.
        what: &'static str,
    },
    /// A measurement (or its predicted value from `h`) contains NaN or Inf; state unchanged.
    NonFiniteMeasurement,
    /// The caller's propagation produced NaN or Inf in a sigma point; state unchanged.
    NonFinitePropagation,
    /// The covariance given to `new`/`set_state`/`draw` has no Cholesky factor even after the
    /// repair ladder.
    CovarianceNotPositiveDefinite,
    /// The innovation covariance `S = P_zz + R` has no Cholesky factor; measurement rejected.
    InnovationCovarianceNotPositiveDefinite,
    /// The NIS exceeded the gate threshold; measurement rejected, state unchanged.
    InnovationGated {
        /// Normalised innovation squared `nu^T S^-1 nu` (dimensionless).
        nis: f64,
        /// The gate threshold (chi-square quantile of the measurement dimension).
        threshold: f64,
    },
    /// The step produced a covariance the repair ladder could not fix; the filter rolled back
    /// to the state before the step.
    RolledBack {
        /// Which step was discarded.
        step: Step,
    },
    /// A chi-square function argument is out of range (dof 0 or too large, p outside (0, 1)).
    Chi2Domain,
}

impl fmt::Display for UkfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UkfError::InvalidParameter { name, value } => {
                write!(f, "invalid parameter {name} = {value}")
            }
            UkfError::NonFiniteInput { what } => write!(f, "non-finite value in {what}"),
            UkfError::NonFiniteMeasurement => write!(f, "non-finite measurement rejected"),
            UkfError::NonFinitePropagation => {
                write!(f, "propagation produced a non-finite sigma point")
            }
            UkfError::CovarianceNotPositiveDefinite => {
                write!(f, "covariance not positive definite after repair")
            }
            UkfError::InnovationCovarianceNotPositiveDefinite => {
                write!(f, "innovation covariance not positive definite")
            }
            UkfError::InnovationGated { nis, threshold } => {
                write!(f, "innovation gated: NIS {nis:.3} > {threshold:.3}")
            }
            UkfError::RolledBack { step } => {
                write!(
                    f,
                    "{step:?} step rolled back: covariance could not be repaired"
                )
            }
            UkfError::Chi2Domain => write!(f, "chi-square argument out of range"),
        }
    }
}

impl std::error::Error for UkfError {}
