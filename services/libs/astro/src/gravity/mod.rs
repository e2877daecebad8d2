//! Earth geopotential: EGM96 spherical harmonics to degree and order 70, with J2-only and
//! point-mass degenerate cases.
//!
//! The acceleration is the gradient of
//! `U = GM/r * sum_n (R/r)^n sum_m Pbar_nm(sin phi) (Cbar_nm cos m lambda + Sbar_nm sin m lambda)`
//! (Montenbruck & Gill, *Satellite Orbits*, 2000, sec. 3.2, with fully normalised
//! coefficients), evaluated in ECEF with the normalised Cunningham V/W recursion of the
//! crate-internal `harmonics` module (Holmes & Featherstone 2002 column recursion; M&G
//! eq. 3.33).
//! All factors are precomputed at construction; a call allocates nothing.
//!
//! Tide system: tide-free, as the EGM96 file states (C20 is used unchanged).

mod egm96_coeffs;
pub(crate) mod harmonics;

use crate::error::AstroError;
use egm96_coeffs::{EGM96_CS, EGM96_GM_M3_S2, EGM96_MAX_DEGREE, EGM96_RADIUS_M};
use harmonics::Harmonics;
use nalgebra::Vector3;

/// EGM96 gravitational parameter GM, m^3/s^2 (Lemoine et al. 1998, from the `.gfc` header).
pub const EGM96_GM: f64 = EGM96_GM_M3_S2;
/// EGM96 reference radius R, m (Lemoine et al. 1998, from the `.gfc` header).
pub const EGM96_RADIUS: f64 = EGM96_RADIUS_M;
/// Highest degree and order available from the shipped EGM96 table.
pub const MAX_DEGREE: usize = EGM96_MAX_DEGREE;
const _: () = assert!(EGM96_MAX_DEGREE <= harmonics::MAX_DEGREE);
/// Smallest geocentric radius, m, accepted by [`Geopotential::try_accel_ecef`]: 6300 km lies
/// more than 50 km below the WGS-84 polar radius (6356.75 km), i.e. inside the solid Earth
/// where the exterior series is not meant to be evaluated.
pub const MIN_RADIUS_M: f64 = 6.3e6;

/// A spherical-harmonic model of the Earth's gravitational potential, truncated to a chosen
/// degree and order, evaluated in ECEF (ITRF).
#[derive(Clone, Debug)]
pub struct Geopotential {
    gm: f64,
    radius_m: f64,
    harmonics: Harmonics,
    /// Cbar_nm, Sbar_nm, row-major: n = 0..=degree, m = 0..=min(n, order).
    c: Vec<f64>,
    s: Vec<f64>,
}

impl Geopotential {
    /// EGM96 truncated to `degree` and `order` (`order <= degree <= 70`), tide-free,
    /// GM = 3.986004415e14 m^3/s^2, R = 6378136.3 m. `degree` 0 or 1 is the point mass.
    ///
    /// Errors: [`AstroError::DegreeTooHigh`] above 70, [`AstroError::OutOfRange`] if
    /// `order > degree`.
    pub fn egm96(degree: usize, order: usize) -> Result<Geopotential, AstroError> {
        if degree > MAX_DEGREE {
            return Err(AstroError::DegreeTooHigh {
                requested: degree,
                max: MAX_DEGREE,
            });
        }
        if order > degree {
            return Err(AstroError::OutOfRange {
                what: "gravity order",
                value: order as f64,
                min: 0.0,
                max: degree as f64,
            });
        }
        Ok(Self::build(degree, order))
    }

    /// J2-only field: EGM96's GM, R and Cbar_20 (J2 = -sqrt(5) Cbar_20 = 1.08263e-3), i.e.
    /// EGM96 truncated to degree 2, order 0 (degree 1 is zero for a geocentric model).
    pub fn j2_only() -> Geopotential {
        Self::build(2, 0)
    }

    /// Point-mass field `-GM r / |r|^3` with EGM96's GM.
    pub fn point_mass() -> Geopotential {
        Self::build(0, 0)
    }

    /// Gravitational parameter, m^3/s^2.
    pub fn gm(&self) -> f64 {
        self.gm
    }

    /// Reference radius of the harmonic coefficients, m.
    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }

    /// Truncation degree.
    pub fn degree(&self) -> usize {
        self.harmonics.degree()
    }

    /// Truncation order.
    pub fn order(&self) -> usize {
        self.harmonics.order()
    }

    fn build(degree: usize, order: usize) -> Geopotential {
        Self::from_coefficients(EGM96_GM, EGM96_RADIUS, degree, order, |n, m| {
            EGM96_CS[n * (n + 1) / 2 + m]
        })
    }

    /// A model from any fully normalised coefficient source `cs(n, m) -> (Cbar_nm, Sbar_nm)`
    /// (`order <= degree <= MAX_DEGREE`, checked by the callers).
    fn from_coefficients(
        gm: f64,
        radius_m: f64,
        degree: usize,
        order: usize,
        cs: impl Fn(usize, usize) -> (f64, f64),
    ) -> Geopotential {
        let (mut c, mut s) = (Vec::new(), Vec::new());
        for n in 0..=degree {
            for m in 0..=n.min(order) {
                let (cnm, snm) = cs(n, m);
                c.push(cnm);
                s.push(snm);
            }
        }
        Geopotential {
            gm,
            radius_m,
            harmonics: Harmonics::new(degree, order),
            c,
            s,
        }
    }

    /// Gravitational acceleration, m/s^2, in ECEF (ITRF) at `r_ecef_m` (m): the full truncated
    /// series including the central term `-GM r/|r|^3`; no centrifugal term.
    /// Montenbruck & Gill (2000) eq. 3.33 in normalised form (see the module docs).
    ///
    /// No input checks (hot path of the force model, which validates its state): a
    /// non-finite or zero `r_ecef_m` gives a non-finite result. Use
    /// [`Geopotential::try_accel_ecef`] for unchecked input.
    pub fn accel_ecef(&self, r_ecef_m: &Vector3<f64>) -> Vector3<f64> {
        let sums = self
            .harmonics
            .gradient(r_ecef_m, self.radius_m, &self.c, &self.s);
        sums * (self.gm / (self.radius_m * self.radius_m))
    }

    /// [`Geopotential::accel_ecef`] with input checks: rejects non-finite components
    /// ([`AstroError::NonFinite`]) and geocentric radii below [`MIN_RADIUS_M`]
    /// ([`AstroError::OutOfRange`]).
    pub fn try_accel_ecef(&self, r_ecef_m: &Vector3<f64>) -> Result<Vector3<f64>, AstroError> {
        if !r_ecef_m.iter().all(|c| c.is_finite()) {
            return Err(AstroError::NonFinite("ECEF position"));
        }
        let r = r_ecef_m.norm();
        if r < MIN_RADIUS_M {
            return Err(AstroError::OutOfRange {
                what: "geocentric radius (m)",
                value: r,
                min: MIN_RADIUS_M,
                max: f64::INFINITY,
            });
        }
        Ok(self.accel_ecef(r_ecef_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of a committed CSV vector file (skipping `#` comments and the header line).
    fn csv_rows(text: &str) -> impl Iterator<Item = Vec<f64>> + '_ {
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|f| f.parse::<f64>().expect("numeric CSV field"))
                    .collect()
            })
    }

    /// 138 points from scripts/gen_fields_vectors.py (satkit 0.24.1 + satkit-data 0.9.0,
    /// offline): 200-2000 km altitude, random directions plus both poles and the equator,
    /// degrees 2..=70 twice, once with order = degree and once with a random order <= degree.
    #[test]
    fn matches_satkit_egm96_degrees_2_to_70() {
        let rows: Vec<Vec<f64>> =
            csv_rows(include_str!("../../testdata/fields_gravity_satkit.csv")).collect();
        assert_eq!(rows.len(), 138);
        let mut worst_total = 0.0_f64;
        let mut worst_perturbation = 0.0_f64;
        for row in &rows {
            let r = Vector3::new(row[0], row[1], row[2]);
            let (degree, order) = (row[3] as usize, row[4] as usize);
            let expected = Vector3::new(row[5], row[6], row[7]);
            let model = Geopotential::egm96(degree, order).expect("valid degree/order");
            let got = model.accel_ecef(&r);
            worst_total = worst_total.max((got - expected).norm() / expected.norm());
            let central = -EGM96_GM * r / r.norm().powi(3);
            worst_perturbation =
                worst_perturbation.max((got - expected).norm() / (expected - central).norm());
        }
        eprintln!(
            "EGM96 vs satkit: max |da|/|a| = {worst_total:.3e}, \
             max |da|/|a - a_central| = {worst_perturbation:.3e}"
        );
        // Issue 2 requirement: relative difference of the total acceleration <= 1e-12.
        assert!(worst_total <= 1e-12, "total: {worst_total:e}");
        // Much stricter, to catch any wrong coefficient or factor: 64 eps (1.4e-14). satkit
        // adds each of up to 2556 terms straight onto the running total (its m = 0 sum
        // starts with the central term), so its rounding alone is a random walk of about
        // sqrt(2556)/2 = 25 ulp of |a|; ours sums per order first. Measured: 3.8e-15 = 17 eps,
        // which is 3.6e-12 of the non-central part at the worst point (degree-70 points).
        assert!(worst_total <= 64.0 * f64::EPSILON, "total: {worst_total:e}");
    }

    /// The degenerate point mass is exactly Newton's field (to rounding, 4 ulps).
    #[test]
    fn point_mass_is_newtonian() {
        let model = Geopotential::point_mass();
        for r in [
            Vector3::new(7.0e6, -1.2e6, 3.3e6),
            Vector3::new(0.0, 0.0, -6.9e6),
            Vector3::new(-4.2e7, 1.0, 0.0),
        ] {
            let expected = -EGM96_GM * r / r.norm().powi(3);
            let got = model.accel_ecef(&r);
            assert!((got - expected).norm() <= 4.0 * f64::EPSILON * expected.norm());
        }
    }

    /// J2-only against the closed-form J2 acceleration (Vallado, Fundamentals of
    /// Astrodynamics, 4th ed., eq. 8-30 / Montenbruck & Gill eq. 3.29 expanded), with
    /// J2 = -sqrt(5) Cbar_20. Tolerance 1e-14 relative: both are a handful of roundings.
    #[test]
    fn j2_only_matches_closed_form() {
        let model = Geopotential::j2_only();
        let j2 = -(5.0_f64).sqrt() * EGM96_CS[3].0;
        assert!((j2 - 1.082_626_7e-3).abs() < 1e-10);
        for r in [
            Vector3::new(7.0e6, -1.2e6, 3.3e6),
            Vector3::new(100.0, 0.0, 6.9e6),
            Vector3::new(-5.2e6, 4.1e6, -1.0e5),
        ] {
            let rn: f64 = r.norm();
            let zr2: f64 = (r.z / rn).powi(2);
            let k = -1.5 * j2 * EGM96_GM * EGM96_RADIUS.powi(2) / rn.powi(5);
            let expected = -EGM96_GM * r / rn.powi(3)
                + k * Vector3::new(
                    r.x * (1.0 - 5.0 * zr2),
                    r.y * (1.0 - 5.0 * zr2),
                    r.z * (3.0 - 5.0 * zr2),
                );
            let got = model.accel_ecef(&r);
            assert!(
                (got - expected).norm() <= 1e-14 * expected.norm(),
                "{got} vs {expected}"
            );
        }
    }

    /// ICGEM calculation service check value (docs/reference.md section 6): JGM3 16x16 at
    /// geodetic 42.4473 N, -71.2272 E, h = 0: |gravitation| = 9.822206169031 m/s^2, with the
    /// centrifugal term (w = 7.292115e-5 rad/s) 9.803696372738 m/s^2. The JGM3 coefficients
    /// come from satkit-data's JGM3.gfc (testdata/fields_gravity_jgm3_16.csv, same GM and R
    /// as EGM96), so this checks our recursion against a service we did not write. The point
    /// is placed on the WGS-84 ellipsoid (GRS80's semi-minor axis is 0.1 mm shorter, which
    /// would move g by 1.5e-11 relative here: the agreement shows the value was computed on
    /// WGS-84). Tolerance 1e-12 m/s^2: the 13 printed digits carry +-5e-13. Measured
    /// 2.7e-13 (gravitation) and 2.1e-13 (gravity).
    #[test]
    fn matches_icgem_jgm3_check_value() {
        let rows: Vec<Vec<f64>> =
            csv_rows(include_str!("../../testdata/fields_gravity_jgm3_16.csv")).collect();
        assert_eq!(rows.len(), 153);
        // The file is ordered by order m, then degree n: place each row by its (n, m).
        let mut table = [(0.0, 0.0); 153];
        for row in &rows {
            let (n, m) = (row[0] as usize, row[1] as usize);
            table[n * (n + 1) / 2 + m] = (row[2], row[3]);
        }
        let jgm3 = Geopotential::from_coefficients(EGM96_GM, EGM96_RADIUS, 16, 16, |n, m| {
            table[n * (n + 1) / 2 + m]
        });
        let r = crate::frames::geodetic_to_ecef(
            42.4473_f64.to_radians(),
            (-71.2272_f64).to_radians(),
            0.0,
        );
        let gravitation = jgm3.accel_ecef(&r);
        let omega = Vector3::new(0.0, 0.0, 7.292115e-5);
        let gravity = gravitation - omega.cross(&omega.cross(&r));
        eprintln!(
            "ICGEM JGM3 16x16: |gravitation| = {:.15} (9.822206169031), |gravity| = {:.15} \
             (9.803696372738)",
            gravitation.norm(),
            gravity.norm()
        );
        assert!((gravitation.norm() - 9.822_206_169_031).abs() < 1e-12);
        assert!((gravity.norm() - 9.803_696_372_738).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_truncation_and_input() {
        assert!(matches!(
            Geopotential::egm96(71, 0),
            Err(AstroError::DegreeTooHigh {
                requested: 71,
                max: 70
            })
        ));
        assert!(matches!(
            Geopotential::egm96(10, 11),
            Err(AstroError::OutOfRange {
                what: "gravity order",
                ..
            })
        ));
        let model = Geopotential::egm96(18, 18).expect("valid");
        assert_eq!(model.degree(), 18);
        assert_eq!(model.order(), 18);
        assert!(matches!(
            model.try_accel_ecef(&Vector3::new(f64::NAN, 0.0, 7e6)),
            Err(AstroError::NonFinite(_))
        ));
        assert!(matches!(
            model.try_accel_ecef(&Vector3::new(1.0e6, 0.0, 0.0)),
            Err(AstroError::OutOfRange { .. })
        ));
        let r = Vector3::new(7.0e6, 1.0e5, 2.0e5);
        assert_eq!(model.try_accel_ecef(&r), Ok(model.accel_ecef(&r)));
    }
}
