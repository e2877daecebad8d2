//! Measurement models of the attitude filter and the plausibility checks applied before a
//! measurement may touch the state.
//!
//! - Sun sensor: the prefilter's body unit vector, `s_b = A s_eci` (thesis eq. 3.14).
//! - Magnetometer: the field vector in body axes in **nT**, `m_b = A B_eci + b_mag + noise`.
//!   The thesis (eq. 3.15) adds the bias to a normalised vector, which leaves it without a unit
//!   (erratum 4). Here the bias lives on the field, in nT, and the filter consumes the
//!   magnitude too: the prefilter's unit vector times the magnitude it keeps. Normalising would
//!   discard the one component along the field that observes the bias along the field, and
//!   would make the noise model depend on |B|. The reference field `B_eci` comes from IGRF at
//!   the estimated position ([`crate::reference`]); its model error (tens to a few hundred nT
//!   at 600 km, crustal and external fields) belongs in the magnetometer's sigma.
//! - Star tracker: a body `q_body_from_eci` (mounting already applied by the prefilter); the
//!   residual is the 3-vector [`crate::quaternion::attitude_residual`] in radians, never a
//!   4-vector difference.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::error::AttitudeError;

/// Largest accepted deviation of a sun unit vector's norm from 1. The prefilter normalises;
/// anything further from 1 than this is a corrupted sample, not noise.
pub const SUN_UNIT_NORM_TOLERANCE: f64 = 1e-3;

/// Largest accepted deviation of a star-tracker quaternion's norm from 1 (the prefilter
/// normalises; single-precision transport leaves ~1e-7).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// Smallest plausible magnetic field magnitude in LEO, nT. The geomagnetic field at 600 km is
/// about 18 000-50 000 nT everywhere (IGRF); a reading below 5 000 nT is a dead sensor.
pub const MIN_PLAUSIBLE_FIELD_NT: f64 = 5_000.0;

/// Predicted body sun unit vector `A s_eci` for `q_body_from_eci` (thesis eq. 3.14).
pub fn predict_sun(
    q_body_from_eci: &UnitQuaternion<f64>,
    sun_eci_unit: &Vector3<f64>,
) -> Vector3<f64> {
    q_body_from_eci * sun_eci_unit
}

/// Predicted magnetometer output `A B_eci + b_mag`, nT (thesis eq. 3.15 with erratum 4).
pub fn predict_magnetometer(
    q_body_from_eci: &UnitQuaternion<f64>,
    field_eci_nt: &Vector3<f64>,
    bias_body_nt: &Vector3<f64>,
) -> Vector3<f64> {
    q_body_from_eci * field_eci_nt + bias_body_nt
}

fn finite3(v: &Vector3<f64>, what: &'static str) -> Result<(), AttitudeError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(AttitudeError::NonFinite(what))
    }
}

/// Checks a body sun unit vector: finite and of norm `1 +/- SUN_UNIT_NORM_TOLERANCE`.
pub fn check_sun(sun_body_unit: &Vector3<f64>) -> Result<(), AttitudeError> {
    const WHAT: &str = "sun vector";
    finite3(sun_body_unit, WHAT)?;
    let n = sun_body_unit.norm();
    if (n - 1.0).abs() > SUN_UNIT_NORM_TOLERANCE {
        return Err(AttitudeError::OutOfRange {
            what: WHAT,
            value: n,
            min: 1.0 - SUN_UNIT_NORM_TOLERANCE,
            max: 1.0 + SUN_UNIT_NORM_TOLERANCE,
        });
    }
    Ok(())
}

/// Checks a magnetometer vector (nT): finite, every axis within `+/- axis_range_nt` (the
/// instrument range, +/-64 000 nT for SEAM's fluxgate, thesis 3.1.2.2) and a magnitude of at
/// least [`MIN_PLAUSIBLE_FIELD_NT`].
pub fn check_magnetometer(
    mag_body_nt: &Vector3<f64>,
    axis_range_nt: f64,
) -> Result<(), AttitudeError> {
    const WHAT: &str = "magnetometer vector";
    finite3(mag_body_nt, WHAT)?;
    let largest = mag_body_nt.amax();
    if largest > axis_range_nt {
        return Err(AttitudeError::OutOfRange {
            what: "magnetometer axis",
            value: largest,
            min: -axis_range_nt,
            max: axis_range_nt,
        });
    }
    let n = mag_body_nt.norm();
    if n < MIN_PLAUSIBLE_FIELD_NT {
        return Err(AttitudeError::OutOfRange {
            what: "magnetometer magnitude",
            value: n,
            min: MIN_PLAUSIBLE_FIELD_NT,
            max: axis_range_nt * 3f64.sqrt(),
        });
    }
    Ok(())
}

/// Checks a star-tracker quaternion (scalar first on the bus, any sign) and returns it as a
/// unit quaternion: finite and of norm `1 +/- QUATERNION_NORM_TOLERANCE`.
pub fn check_star_tracker(q: &Quaternion<f64>) -> Result<UnitQuaternion<f64>, AttitudeError> {
    const WHAT: &str = "star-tracker quaternion";
    if !q.coords.iter().all(|c| c.is_finite()) {
        return Err(AttitudeError::NonFinite(WHAT));
    }
    let n = q.norm();
    if (n - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(AttitudeError::OutOfRange {
            what: WHAT,
            value: n,
            min: 1.0 - QUATERNION_NORM_TOLERANCE,
            max: 1.0 + QUATERNION_NORM_TOLERANCE,
        });
    }
    Ok(UnitQuaternion::from_quaternion(*q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plausibility_checks_reject_bad_samples() {
        assert!(check_sun(&Vector3::new(0.0, 0.6, 0.8)).is_ok());
        assert!(matches!(
            check_sun(&Vector3::new(f64::NAN, 0.0, 1.0)),
            Err(AttitudeError::NonFinite(_))
        ));
        assert!(matches!(
            check_sun(&Vector3::new(0.0, 0.0, 2.0)),
            Err(AttitudeError::OutOfRange { .. })
        ));
        assert!(check_magnetometer(&Vector3::new(20_000.0, -5_000.0, 30_000.0), 64_000.0).is_ok());
        assert!(matches!(
            check_magnetometer(&Vector3::new(70_000.0, 0.0, 0.0), 64_000.0),
            Err(AttitudeError::OutOfRange { .. })
        ));
        assert!(matches!(
            check_magnetometer(&Vector3::new(10.0, 0.0, 0.0), 64_000.0),
            Err(AttitudeError::OutOfRange { .. })
        ));
        assert!(matches!(
            check_magnetometer(&Vector3::new(0.0, f64::INFINITY, 0.0), 64_000.0),
            Err(AttitudeError::NonFinite(_))
        ));
        assert!(check_star_tracker(&Quaternion::new(0.5, 0.5, 0.5, 0.5)).is_ok());
        assert!(matches!(
            check_star_tracker(&Quaternion::new(1.0, 1.0, 0.0, 0.0)),
            Err(AttitudeError::OutOfRange { .. })
        ));
    }
}
