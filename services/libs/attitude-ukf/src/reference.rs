//! Reference vectors for the measurement models: the Sun direction and the geomagnetic field
//! in ECI at the estimated position and time, and the lit fraction for the eclipse test.

use astro::frames::{self, EarthOrientation};
use astro::igrf::Igrf;
use astro::time::Epoch;
use astro::{eclipse, sun};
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

/// Evaluates [`ReferenceVectors`] from the astro models for the filter's measurement models:
/// the low-precision Sun (the flight ephemeris of the thesis, ~1 arcmin), the conical eclipse
/// model, and IGRF (degree 13 in flight) at the estimated position, rotated GCRF <-> ITRF with
/// the full IAU 2006/2000B frame model. Built once (the IGRF table is loaded at construction);
/// [`ReferenceModel::evaluate`] does not allocate.
#[derive(Debug)]
pub struct ReferenceModel {
    igrf: Igrf,
    eop: EarthOrientation,
}

impl ReferenceModel {
    /// IGRF truncated at `igrf_degree` (1..=13) and the Earth orientation parameters used for
    /// the GCRF <-> ITRF rotation.
    pub fn new(igrf_degree: usize, eop: EarthOrientation) -> Result<Self, AttitudeError> {
        Ok(Self {
            igrf: Igrf::new(igrf_degree)?,
            eop,
        })
    }

    /// Reference vectors at time `t` for a spacecraft at `r_eci_m` (GCRF, m; the orbit filter's
    /// estimate). The Sun direction is taken from the spacecraft (parallax up to 10 arcsec at
    /// LEO); the field is evaluated in ITRF and rotated to GCRF. Errors: non-finite position,
    /// or a position outside the IGRF model's range.
    pub fn evaluate(
        &self,
        t: Epoch,
        r_eci_m: &Vector3<f64>,
    ) -> Result<ReferenceVectors, AttitudeError> {
        if !r_eci_m.iter().all(|v| v.is_finite()) {
            return Err(AttitudeError::NonFinite("r_eci_m"));
        }
        let r_sun = sun::position_low(t);
        let Some(sun_eci_unit) = (r_sun - r_eci_m).try_normalize(f64::MIN_POSITIVE) else {
            return Err(AttitudeError::NonFinite("sun direction"));
        };
        let lit_fraction = eclipse::lit_fraction_conical(r_eci_m, &r_sun);
        let eci_to_ecef = frames::gcrf_to_itrf(t, &self.eop);
        let refs = ReferenceVectors {
            sun_eci_unit,
            field_eci_nt: self.igrf.field_eci(t, r_eci_m, &eci_to_ecef)?,
            lit_fraction,
        };
        refs.check()?;
        Ok(refs)
    }
}
