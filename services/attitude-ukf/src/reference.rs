//! Reference vectors for the measurement models: the Sun direction and the geomagnetic field
//! in ECI at the estimated position and time, and the lit fraction for the eclipse test.

use nalgebra::Vector3;

use crate::error::AttitudeError;

/// Model directions at one time, ECI (GCRF) axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceVectors {
    /// Unit vector from the spacecraft to the Sun, ECI.
    pub sun_eci_unit: Vector3<f64>,
    /// Geomagnetic field at the spacecraft, ECI, nT.
    pub field_eci_nt: Vector3<f64>,
    /// Fraction of the solar disc visible (1 = full Sun, 0 = umbra).
    pub lit_fraction: f64,
}

impl ReferenceVectors {
    /// Checks the vectors are finite, the Sun direction is a unit vector (within 1e-6) and the
    /// lit fraction is in [0, 1].
    pub fn check(&self) -> Result<(), AttitudeError> {
        if !(self
            .sun_eci_unit
            .iter()
            .chain(self.field_eci_nt.iter())
            .all(|v| v.is_finite())
            && self.lit_fraction.is_finite())
        {
            return Err(AttitudeError::NonFinite("reference vectors"));
        }
        let n = self.sun_eci_unit.norm();
        if (n - 1.0).abs() > 1e-6 {
            return Err(AttitudeError::OutOfRange {
                what: "reference sun direction norm",
                value: n,
                min: 1.0 - 1e-6,
                max: 1.0 + 1e-6,
            });
        }
        if !(0.0..=1.0).contains(&self.lit_fraction) {
            return Err(AttitudeError::OutOfRange {
                what: "reference lit fraction",
                value: self.lit_fraction,
                min: 0.0,
                max: 1.0,
            });
        }
        Ok(())
    }
}
