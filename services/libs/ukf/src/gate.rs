//! Innovation gating by the normalised innovation squared (Bar-Shalom et al. 2001, 5.4.2).

use crate::{UkfError, chi2_quantile};

/// NIS gate for an `M`-dimensional measurement: a measurement whose NIS exceeds
/// [`Gate::threshold`] is rejected. The dimension comes from the type, so each measurement
/// kind gets the chi-square threshold of its own number of degrees of freedom.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gate<const M: usize> {
    threshold: f64,
}

impl<const M: usize> Gate<M> {
    /// Gate at the chi-square quantile `chi2_M(probability)`, e.g. 0.999 rejects one good
    /// measurement in a thousand. Errors: `probability` outside (0, 1) or `M == 0`.
    pub fn chi_square(probability: f64) -> Result<Self, UkfError> {
        Ok(Self {
            threshold: chi2_quantile(M, probability)?,
        })
    }

    /// A gate that accepts every finite NIS.
    pub fn disabled() -> Self {
        Self {
            threshold: f64::INFINITY,
        }
    }

    /// The NIS threshold (dimensionless).
    pub fn threshold(&self) -> f64 {
        self.threshold
    }
}
