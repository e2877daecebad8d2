//! Warm restart: the checks a checkpoint must pass before a restarted filter stage continues
//! from it (docs/design.md "Warm restart"). The stages build and resume their own state
//! ([`crate::AttitudeStage::checkpoint`], [`crate::OrbitStage::checkpoint`] and their
//! `resume`), [`crate::wire`] converts it to and from the bus payloads, and the service's bus
//! shell stores and loads it. A refused checkpoint leaves the stage as it was: it starts cold
//! and says why.

use astro::time::Epoch;
use attitude_ukf::AttitudeError;
use nalgebra::SMatrix;
use orbit_ukf::OrbitError;

/// Why a checkpoint was not restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// Written by a build with another checkpoint format.
    #[error("format version {found}, this build reads {expected}")]
    Version {
        /// The checkpoint's version.
        found: u64,
        /// [`ipc_types::CHECKPOINT_FORMAT_VERSION`].
        expected: u64,
    },
    /// Dated after the restart's first step (another run, or a clock stepped back).
    #[error("dated {ahead_s:.3} s after the first step")]
    Future {
        /// How far ahead, s.
        ahead_s: f64,
    },
    /// Older than the stage can bridge with one prediction.
    #[error("{age_s:.1} s old, more than the {max_s} s one prediction may bridge")]
    TooOld {
        /// Its age at the first step, s.
        age_s: f64,
        /// The stage's limit, s.
        max_s: f64,
    },
    /// A non-finite number, or flag bits this format does not define.
    #[error("invalid {0}")]
    Invalid(&'static str),
    /// A covariance without a Cholesky factor (the checkpoint is refused rather than
    /// repaired: a repaired covariance is not the one the filter had).
    #[error("the {0} covariance is not symmetric positive definite")]
    NotPositiveDefinite(&'static str),
    /// The attitude filter refused the state.
    #[error("attitude filter: {0}")]
    Attitude(AttitudeError),
    /// The orbit filter or the GPS scheduler refused the state.
    #[error("orbit stage: {0}")]
    Orbit(OrbitError),
}

/// The checkpoint's age at `now` if it is within `0..=max_age_s`.
///
/// # Errors
/// [`Refusal::Future`] or [`Refusal::TooOld`].
pub fn age_s(checkpoint: Epoch, now: Epoch, max_age_s: f64) -> Result<f64, Refusal> {
    let age_s = now.seconds_since(checkpoint);
    if age_s < 0.0 {
        return Err(Refusal::Future { ahead_s: -age_s });
    }
    if age_s > max_age_s {
        return Err(Refusal::TooOld {
            age_s,
            max_s: max_age_s,
        });
    }
    Ok(age_s)
}

/// Largest relative asymmetry accepted, `|p_ij - p_ji| <= SYMMETRY_TOLERANCE * max |p|`: a
/// filter's covariance is symmetric up to the rounding of its update (about 1e-16 relative;
/// the factor 1e4 leaves room for the accumulated rounding of long runs), so more is damage.
pub const SYMMETRY_TOLERANCE: f64 = 1e-12;

/// Checks that `p` is finite, symmetric and has a Cholesky factor.
///
/// # Errors
/// [`Refusal::Invalid`] for a non-finite entry, [`Refusal::NotPositiveDefinite`] otherwise.
pub fn positive_definite<const N: usize>(
    p: &SMatrix<f64, N, N>,
    what: &'static str,
) -> Result<(), Refusal> {
    if !p.iter().all(|v| v.is_finite()) {
        return Err(Refusal::Invalid(what));
    }
    let scale = p.amax();
    if (p - p.transpose()).amax() > SYMMETRY_TOLERANCE * scale || p.cholesky().is_none() {
        return Err(Refusal::NotPositiveDefinite(what));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn ages_outside_the_window_are_refused() {
        let t = Epoch::from_tai_ns(1_000_000_000_000);
        assert_eq!(age_s(t, t.plus_seconds(2.0), 60.0), Ok(2.0));
        assert!(matches!(
            age_s(t, t.plus_seconds(-1.0), 60.0),
            Err(Refusal::Future { .. })
        ));
        assert!(matches!(
            age_s(t, t.plus_seconds(61.0), 60.0),
            Err(Refusal::TooOld { .. })
        ));
    }

    #[test]
    fn only_finite_symmetric_positive_definite_covariances_pass() {
        let good = Matrix3::new(4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 2.0);
        assert_eq!(positive_definite(&good, "test"), Ok(()));
        let mut nan = good;
        nan[(2, 2)] = f64::NAN;
        assert_eq!(
            positive_definite(&nan, "test"),
            Err(Refusal::Invalid("test"))
        );
        let mut asymmetric = good;
        asymmetric[(0, 1)] += 1e-6;
        assert_eq!(
            positive_definite(&asymmetric, "test"),
            Err(Refusal::NotPositiveDefinite("test"))
        );
        let indefinite = Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert_eq!(
            positive_definite(&indefinite, "test"),
            Err(Refusal::NotPositiveDefinite("test"))
        );
    }
}
