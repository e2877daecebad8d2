//! IGRF-14 main field to degree 13 with secular variation, 1900.0-2030.0.
//!
//! The internal potential `V = a sum_n (a/r)^(n+1) sum_m (g_nm cos m lambda + h_nm sin m
//! lambda) P_nm(cos theta)` with Schmidt semi-normalised P_nm and a = 6371.2 km (Alken et al.
//! 2021, *IGRF-13*, Earth Planets Space 73:49, eq. 1; IGRF-14 uses the same form), and
//! `B = -grad V`. The Schmidt coefficients are scaled to fully normalised ones
//! (`P_nm = Pbar_nm / sqrt(2n + 1)`) and the gradient is taken in Cartesian ECEF by the same
//! normalised V/W recursion as the geopotential ([`crate::gravity`]), so there is no
//! singularity at the poles and no allocation per call.
//!
//! Time: the coefficients are interpolated linearly between the 5-year epochs of the table;
//! from 2025.0 to 2030.0 the table's 2030.0 column is 2025.0 plus 5 years of the IGRF-14
//! secular variation, so that segment applies the SV. The interpolation is linear in elapsed
//! time between the January 1 00:00 UTC instants of the epochs, which is what ppigrf 2.1.0
//! does (pandas `interpolate(method="time")` on a datetime index) and what the decimal-year
//! convention of the IGRF means: the decimal year of [`Epoch::decimal_year_utc`] is converted
//! back to days since the epoch with the Gregorian year lengths.
//!
//! Validity: 1900.0 <= t <= 2030.0, geodetic height -1 km (ground below sea level) to 2000 km;
//! outside, [`AstroError::OutOfRange`].

mod coeffs;

use crate::error::AstroError;
use crate::frames::{ecef_to_geodetic, geodetic_to_ecef};
use crate::gravity::harmonics::{Harmonics, term_count};
use crate::time::Epoch;
use coeffs::{IGRF14_EPOCHS, IGRF14_GH, IGRF14_TERMS};
use nalgebra::{Matrix3, Vector3};

/// IGRF reference radius a, m (6371.2 km).
pub const IGRF_REFERENCE_RADIUS_M: f64 = 6_371_200.0;
/// Highest degree of IGRF-14.
pub const IGRF_MAX_DEGREE: usize = 13;
/// Lowest accepted geodetic height, m: 1 km below the ellipsoid covers all land.
pub const IGRF_MIN_ALT_M: f64 = -1.0e3;
/// Highest accepted geodetic height, m.
pub const IGRF_MAX_ALT_M: f64 = 2.0e6;

/// Terms (n, m), n = 0..=13, in the row-major layout of the harmonic engine (n = 0 is zero).
const TERMS: usize = IGRF14_TERMS + 1;
const _: () = assert!(TERMS == (IGRF_MAX_DEGREE + 1) * (IGRF_MAX_DEGREE + 2) / 2);

/// The IGRF-14 model truncated to a maximum degree.
#[derive(Clone, Debug)]
pub struct Igrf {
    harmonics: Harmonics,
    terms: usize,
}

impl Igrf {
    /// IGRF-14 truncated to `max_degree` (1..=13; 13 is the full model, lower degrees give the
    /// optional lower truncation, e.g. 1 = dipole).
    ///
    /// Errors: [`AstroError::DegreeTooHigh`] above 13, [`AstroError::OutOfRange`] for 0.
    pub fn new(max_degree: usize) -> Result<Igrf, AstroError> {
        if max_degree > IGRF_MAX_DEGREE {
            return Err(AstroError::DegreeTooHigh {
                requested: max_degree,
                max: IGRF_MAX_DEGREE,
            });
        }
        if max_degree == 0 {
            return Err(AstroError::OutOfRange {
                what: "IGRF degree",
                value: 0.0,
                min: 1.0,
                max: IGRF_MAX_DEGREE as f64,
            });
        }
        Ok(Igrf {
            harmonics: Harmonics::new(max_degree, max_degree),
            terms: term_count(max_degree, max_degree),
        })
    }

    /// Truncation degree.
    pub fn max_degree(&self) -> usize {
        self.harmonics.degree()
    }

    /// Field (nT) in the local geodetic North-East-Down frame (WGS-84 ellipsoid normal) at
    /// geodetic latitude/longitude (rad) and height (m), at UTC epoch `t`.
    ///
    /// Errors: non-finite input, |lat| > pi/2, height outside [-1 km, 2000 km], or a date
    /// outside 1900.0-2030.0.
    pub fn field_ned_geodetic(
        &self,
        t: Epoch,
        lat_rad: f64,
        lon_rad: f64,
        alt_m: f64,
    ) -> Result<Vector3<f64>, AstroError> {
        self.field_ned_geodetic_at_year(t.decimal_year_utc(), lat_rad, lon_rad, alt_m)
    }

    /// [`Igrf::field_ned_geodetic`] at a decimal UTC year (see [`Epoch::decimal_year_utc`]).
    pub fn field_ned_geodetic_at_year(
        &self,
        decimal_year: f64,
        lat_rad: f64,
        lon_rad: f64,
        alt_m: f64,
    ) -> Result<Vector3<f64>, AstroError> {
        for (value, what) in [
            (lat_rad, "latitude"),
            (lon_rad, "longitude"),
            (alt_m, "altitude"),
        ] {
            if !value.is_finite() {
                return Err(AstroError::NonFinite(what));
            }
        }
        if lat_rad.abs() > core::f64::consts::FRAC_PI_2 {
            return Err(AstroError::OutOfRange {
                what: "geodetic latitude (rad)",
                value: lat_rad,
                min: -core::f64::consts::FRAC_PI_2,
                max: core::f64::consts::FRAC_PI_2,
            });
        }
        check_altitude(alt_m)?;
        let b_ecef =
            self.field_ecef_unchecked(decimal_year, &geodetic_to_ecef(lat_rad, lon_rad, alt_m))?;
        Ok(ecef_to_ned(lat_rad, lon_rad, &b_ecef))
    }

    /// Field (nT) in ECEF (ITRF) axes at the ECEF position `r_ecef_m` (m), at UTC epoch `t`.
    ///
    /// Errors: non-finite input, geodetic height outside [-1 km, 2000 km], or a date outside
    /// 1900.0-2030.0.
    pub fn field_ecef(
        &self,
        t: Epoch,
        r_ecef_m: &Vector3<f64>,
    ) -> Result<Vector3<f64>, AstroError> {
        self.field_ecef_at_year(t.decimal_year_utc(), r_ecef_m)
    }

    /// [`Igrf::field_ecef`] at a decimal UTC year (see [`Epoch::decimal_year_utc`]).
    pub fn field_ecef_at_year(
        &self,
        decimal_year: f64,
        r_ecef_m: &Vector3<f64>,
    ) -> Result<Vector3<f64>, AstroError> {
        if !r_ecef_m.iter().all(|c| c.is_finite()) {
            return Err(AstroError::NonFinite("ECEF position"));
        }
        check_altitude(ecef_to_geodetic(r_ecef_m).2)?;
        self.field_ecef_unchecked(decimal_year, r_ecef_m)
    }

    /// Field (nT) in ECI (GCRF) axes at the ECI position `r_eci_m` (m), at UTC epoch `t`,
    /// given the rotation `gcrf_to_itrf` (`r_ecef = M r_eci`, e.g. from
    /// [`crate::frames::gcrf_to_itrf`] or a [`crate::frames::FrameCache`]): `B_eci = M^T
    /// B_ecef(M r_eci)`. Errors as for [`Igrf::field_ecef`].
    pub fn field_eci(
        &self,
        t: Epoch,
        r_eci_m: &Vector3<f64>,
        gcrf_to_itrf: &Matrix3<f64>,
    ) -> Result<Vector3<f64>, AstroError> {
        let b_ecef = self.field_ecef(t, &(gcrf_to_itrf * r_eci_m))?;
        Ok(gcrf_to_itrf.transpose() * b_ecef)
    }

    /// B = -grad V in ECEF for a validated position; validates the date.
    fn field_ecef_unchecked(
        &self,
        decimal_year: f64,
        r_ecef_m: &Vector3<f64>,
    ) -> Result<Vector3<f64>, AstroError> {
        let (epoch, weight) = epoch_and_weight(decimal_year)?;
        let (before, after) = (&IGRF14_GH[epoch], &IGRF14_GH[epoch + 1]);
        // Fully normalised coefficients: g_nm P_nm = (g_nm / sqrt(2n + 1)) Pbar_nm.
        let mut c = [0.0_f64; TERMS];
        let mut s = [0.0_f64; TERMS];
        let mut k = 0;
        for n in 1..=self.max_degree() {
            let to_full = 1.0 / ((2 * n + 1) as f64).sqrt();
            for _ in 0..=n {
                let ((g0, h0), (g1, h1)) = (before[k], after[k]);
                c[k + 1] = (g0 + weight * (g1 - g0)) * to_full;
                s[k + 1] = (h0 + weight * (h1 - h0)) * to_full;
                k += 1;
            }
        }
        let grad = self.harmonics.gradient(
            r_ecef_m,
            IGRF_REFERENCE_RADIUS_M,
            &c[..self.terms],
            &s[..self.terms],
        );
        Ok(-grad)
    }
}

fn check_altitude(alt_m: f64) -> Result<(), AstroError> {
    if (IGRF_MIN_ALT_M..=IGRF_MAX_ALT_M).contains(&alt_m) {
        Ok(())
    } else {
        Err(AstroError::OutOfRange {
            what: "IGRF geodetic height (m)",
            value: alt_m,
            min: IGRF_MIN_ALT_M,
            max: IGRF_MAX_ALT_M,
        })
    }
}

/// Rotates an ECEF vector into local geodetic North-East-Down axes.
fn ecef_to_ned(lat_rad: f64, lon_rad: f64, v: &Vector3<f64>) -> Vector3<f64> {
    let (slat, clat) = lat_rad.sin_cos();
    let (slon, clon) = lon_rad.sin_cos();
    let north = -slat * clon * v.x - slat * slon * v.y + clat * v.z;
    let east = -slon * v.x + clon * v.y;
    let down = -clat * clon * v.x - clat * slon * v.y - slat * v.z;
    Vector3::new(north, east, down)
}

/// Gregorian year length, days.
fn days_in_year(year: i32) -> f64 {
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    if leap { 366.0 } else { 365.0 }
}

/// Table segment and interpolation weight for a decimal UTC year: linear in elapsed days
/// between the January 1 instants of the two epochs (see the module docs).
fn epoch_and_weight(decimal_year: f64) -> Result<(usize, f64), AstroError> {
    if !decimal_year.is_finite() {
        return Err(AstroError::NonFinite("decimal year"));
    }
    let (first, last) = (IGRF14_EPOCHS[0], IGRF14_EPOCHS[IGRF14_EPOCHS.len() - 1]);
    if !(first..=last).contains(&decimal_year) {
        return Err(AstroError::OutOfRange {
            what: "IGRF-14 date (decimal year)",
            value: decimal_year,
            min: first,
            max: last,
        });
    }
    let step = IGRF14_EPOCHS[1] - IGRF14_EPOCHS[0];
    let epoch = (((decimal_year - first) / step).floor() as usize).min(IGRF14_EPOCHS.len() - 2);
    let (start, end) = (IGRF14_EPOCHS[epoch] as i32, IGRF14_EPOCHS[epoch + 1] as i32);
    let year = (decimal_year.floor() as i32).min(end - 1);
    let elapsed: f64 = (start..year).map(days_in_year).sum::<f64>()
        + (decimal_year - f64::from(year)) * days_in_year(year);
    let span: f64 = (start..end).map(days_in_year).sum();
    Ok((epoch, elapsed / span))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One row of testdata/fields_igrf_ppigrf.csv.
    struct Case {
        geodetic: bool,
        utc: String,
        decimal_year: f64,
        degree: usize,
        inputs: [f64; 3],
        field: Vector3<f64>,
    }

    fn cases() -> Vec<Case> {
        include_str!("../../testdata/fields_igrf_ppigrf.csv")
            .lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                let num = |i: usize| f[i].parse::<f64>().expect("numeric CSV field");
                Case {
                    geodetic: f[0] == "geodetic",
                    utc: f[1].to_string(),
                    decimal_year: num(2),
                    degree: f[3].parse().expect("degree"),
                    inputs: [num(4), num(5), num(6)],
                    field: Vector3::new(num(7), num(8), num(9)),
                }
            })
            .collect()
    }

    /// Against ppigrf 2.1.0 (scripts/gen_fields_vectors.py): 240 geodetic points (200 at
    /// degree 13, 40 truncated to degrees 1-12) and 60 geocentric points, random dates
    /// 1965-2030, latitudes uniform in sin(lat) plus +-89.99 deg, all longitudes, 0-2000 km.
    /// Requirement (issue 2): max |dB| <= 1 nT. Both interpolate linearly in elapsed time, so
    /// agreement is expected far inside that; ppigrf's geocentric-to-geodetic conversion is a
    /// series in e^2 to e^8 (Olsen), good to ~1e-9 rad, i.e. ~1e-4 nT on 60000 nT.
    #[test]
    fn matches_ppigrf() {
        let all = cases();
        assert_eq!(all.len(), 300);
        let (mut worst_geodetic, mut worst_geocentric) = (0.0_f64, 0.0_f64);
        let mut years_covered = (f64::INFINITY, f64::NEG_INFINITY);
        for case in &all {
            let model = Igrf::new(case.degree).expect("valid degree");
            let t = Epoch::from_utc_iso(&case.utc).expect("valid UTC");
            assert!((t.decimal_year_utc() - case.decimal_year).abs() < 1e-9);
            years_covered = (
                years_covered.0.min(case.decimal_year),
                years_covered.1.max(case.decimal_year),
            );
            let [a, b, c] = case.inputs;
            if case.geodetic {
                let got = model
                    .field_ned_geodetic(t, a.to_radians(), b.to_radians(), c)
                    .expect("in range");
                worst_geodetic = worst_geodetic.max((got - case.field).norm());
            } else {
                let got = model
                    .field_ecef(t, &Vector3::new(a, b, c))
                    .expect("in range");
                worst_geocentric = worst_geocentric.max((got - case.field).norm());
            }
        }
        eprintln!(
            "IGRF vs ppigrf: max |dB| geodetic NED {worst_geodetic:.2e} nT, \
             geocentric ECEF {worst_geocentric:.2e} nT, dates {:.2}-{:.2}",
            years_covered.0, years_covered.1
        );
        assert!(years_covered.0 < 1966.0 && years_covered.1 > 2029.0);
        assert!(worst_geodetic <= 1.0 && worst_geocentric <= 1.0);
        // Much tighter than the requirement, to catch small convention slips (e.g.
        // interpolating in decimal years instead of elapsed time moves the field by up to
        // ~0.3 nT): 1e-3 nT.
        assert!(worst_geodetic <= 1e-3 && worst_geocentric <= 1e-3);
    }

    /// The field is continuous across a table epoch (2020.0): one second either side differs
    /// by the secular variation only (< 200 nT/yr, i.e. < 1e-5 nT in 2 s).
    #[test]
    fn continuous_across_epochs() {
        let model = Igrf::new(13).expect("valid");
        let r = geodetic_to_ecef(0.3, -1.2, 500e3);
        let t = Epoch::from_utc_iso("2020-01-01T00:00:00Z").expect("valid");
        let before = model
            .field_ecef(t.plus_seconds(-1.0), &r)
            .expect("in range");
        let after = model.field_ecef(t.plus_seconds(1.0), &r).expect("in range");
        assert!(
            (after - before).norm() < 1e-5,
            "{}",
            (after - before).norm()
        );
    }

    /// NED and ECEF outputs are the same vector in two frames.
    #[test]
    fn ned_and_ecef_agree() {
        let model = Igrf::new(13).expect("valid");
        let (lat, lon, alt) = (0.7, 2.5, 600e3);
        let ned = model
            .field_ned_geodetic_at_year(2026.2, lat, lon, alt)
            .expect("in range");
        let ecef = model
            .field_ecef_at_year(2026.2, &geodetic_to_ecef(lat, lon, alt))
            .expect("in range");
        assert!((ecef.norm() - ned.norm()).abs() < 1e-9 * ned.norm());
        assert!((ecef_to_ned(lat, lon, &ecef) - ned).norm() < 1e-9 * ned.norm());
    }

    /// The ECI field is the ECEF field rotated back: with a rotation about z by the Earth
    /// rotation angle at 2026-03-20 (any rotation would do), B_eci = M^T B_ecef(M r_eci).
    #[test]
    fn eci_is_rotated_ecef() {
        let model = Igrf::new(13).expect("valid");
        let t = Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid");
        let m = crate::frames::gcrf_to_itrf(t, &crate::frames::EarthOrientation::default());
        let r_eci = Vector3::new(-2.1e6, 6.3e6, 1.9e6);
        let b_eci = model.field_eci(t, &r_eci, &m).expect("in range");
        let b_ecef = model.field_ecef(t, &(m * r_eci)).expect("in range");
        assert!((m * b_eci - b_ecef).norm() < 1e-9 * b_ecef.norm());
        assert!((b_eci.norm() - b_ecef.norm()).abs() < 1e-9 * b_ecef.norm());
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            Igrf::new(14),
            Err(AstroError::DegreeTooHigh {
                requested: 14,
                max: 13
            })
        ));
        assert!(matches!(Igrf::new(0), Err(AstroError::OutOfRange { .. })));
        let model = Igrf::new(13).expect("valid");
        let r = geodetic_to_ecef(0.1, 0.2, 400e3);
        assert!(matches!(
            model.field_ecef_at_year(1899.99, &r),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(matches!(
            model.field_ecef_at_year(2030.01, &r),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(model.field_ecef_at_year(2030.0, &r).is_ok());
        assert!(matches!(
            model.field_ecef_at_year(f64::NAN, &r),
            Err(AstroError::NonFinite(_))
        ));
        let high = geodetic_to_ecef(0.1, 0.2, 2001e3);
        assert!(matches!(
            model.field_ecef_at_year(2020.0, &high),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(matches!(
            model.field_ned_geodetic_at_year(2020.0, 0.1, 0.2, -2e3),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(matches!(
            model.field_ned_geodetic_at_year(2020.0, 1.6, 0.2, 0.0),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(matches!(
            model.field_ned_geodetic_at_year(2020.0, 0.1, f64::INFINITY, 0.0),
            Err(AstroError::NonFinite("longitude"))
        ));
    }
}
