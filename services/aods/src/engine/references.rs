//! The attitude filter's reference vectors at the estimated position (thesis 3.1.1: "a sun
//! propagator, an eclipse predictor and a 13th order IGRF"): the flight models, evaluated at the
//! orbit filter's estimate, never at the truth.

use astro::frames::{EarthOrientation, gcrf_to_itrf};
use astro::igrf::Igrf;
use astro::time::Epoch;
use astro::{eclipse, sun};
use attitude_ukf::ReferenceVectors;
use nalgebra::Vector3;
use sim::Scenario;

/// IGRF degree of the flight model (thesis 3.1.1: 13).
const IGRF_DEGREE: usize = 13;

/// Sun, eclipse and field models of the attitude filter.
#[derive(Debug)]
pub struct ReferenceModel {
    igrf: Igrf,
    eop: EarthOrientation,
}

impl ReferenceModel {
    /// The models with the scenario's Earth orientation parameters (the filters are told the
    /// same values as the world).
    ///
    /// # Errors
    /// A message if the IGRF table cannot be built.
    pub fn new(scenario: &Scenario) -> Result<Self, String> {
        Ok(Self {
            igrf: Igrf::new(IGRF_DEGREE).map_err(|e| format!("IGRF: {e:?}"))?,
            eop: scenario.earth_orientation(),
        })
    }

    /// Reference vectors at `t` for a spacecraft at `r_eci_m` (GCRF, m): the low-precision
    /// Sun (Astronomical Almanac, Vallado 2013 Algorithm 29: the Van Flandern and Pulkkinen
    /// class of the thesis's filter), the conical shadow, and IGRF-14 of degree 13 rotated from
    /// ITRF to GCRF with the full IAU 2006/2000B chain.
    ///
    /// # Errors
    /// A message if IGRF refuses the position or time.
    pub fn evaluate(&self, t: Epoch, r_eci_m: &Vector3<f64>) -> Result<ReferenceVectors, String> {
        let r_sun = sun::position_low(t);
        let to_sun = r_sun - r_eci_m;
        let field_eci_nt = self
            .igrf
            .field_eci(t, r_eci_m, &gcrf_to_itrf(t, &self.eop))
            .map_err(|e| format!("IGRF: {e:?}"))?;
        Ok(ReferenceVectors {
            sun_eci_unit: to_sun / to_sun.norm(),
            field_eci_nt,
            lit_fraction: eclipse::lit_fraction_conical(r_eci_m, &r_sun),
        })
    }
}
