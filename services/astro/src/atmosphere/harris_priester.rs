//! Harris-Priester atmosphere with the diurnal bulge (Montenbruck & Gill, *Satellite Orbits*,
//! 2000, sec. 3.5.2, Table 3.8; Harris & Priester 1962; Long et al. 1989, GTDS).
//!
//! `rho(h) = rho_min(h) + (rho_max(h) - rho_min(h)) cos^n(psi/2)`, where
//! rho_min/rho_max are the night-time minimum and bulge-apex maximum densities of Table 3.8,
//! interpolated exponentially between the tabulated heights (i.e. linearly in ln rho), and
//! psi is the angle between the satellite and the apex of the diurnal bulge, which has the
//! Sun's declination and lags the Sun by 30 deg in right ascension (all M&G sec. 3.5.2). The
//! exponent n is 2 for low-inclination and 6 for polar orbits (ibid.); the default is 6, for
//! SEAM's sun-synchronous orbit.
//!
//! Solar activity: Table 3.8 is tabulated for mean solar activity only, and no published
//! multi-flux Harris-Priester table is available to this project offline. The F10.7 value
//! given to [`HarrisPriester::new`] is therefore validated and recorded but does not yet
//! modulate the density (see [`HarrisPriester::f107_sfu`]): the model is the mean-activity
//! Harris-Priester model at every F10.7.
//!
//! Frames: the Sun and satellite vectors must be in the same inertial frame. M&G use true of
//! date; GCRF differs by precession (~0.36 deg over 25 years), negligible against the model's
//! own accuracy (tens of percent).

use crate::error::AstroError;
use nalgebra::Vector3;

/// Table 3.8 of Montenbruck & Gill (2000): height (km), rho_min, rho_max (g/km^3 = 1e-12
/// kg/m^3), mean solar activity.
const TABLE: [(f64, f64, f64); 50] = [
    (100.0, 497_400.0, 497_400.0),
    (120.0, 24_900.0, 24_900.0),
    (130.0, 8_377.0, 8_710.0),
    (140.0, 3_899.0, 4_059.0),
    (150.0, 2_122.0, 2_215.0),
    (160.0, 1_263.0, 1_344.0),
    (170.0, 800.8, 875.8),
    (180.0, 528.3, 601.0),
    (190.0, 361.7, 429.7),
    (200.0, 255.7, 316.2),
    (210.0, 183.9, 239.6),
    (220.0, 134.1, 185.3),
    (230.0, 99.49, 145.5),
    (240.0, 74.88, 115.7),
    (250.0, 57.09, 93.08),
    (260.0, 44.03, 75.55),
    (270.0, 34.30, 61.82),
    (280.0, 26.97, 50.95),
    (290.0, 21.39, 42.26),
    (300.0, 17.08, 35.26),
    (320.0, 10.99, 25.11),
    (340.0, 7.214, 18.19),
    (360.0, 4.824, 13.37),
    (380.0, 3.274, 9.955),
    (400.0, 2.249, 7.492),
    (420.0, 1.558, 5.684),
    (440.0, 1.091, 4.355),
    (460.0, 0.7701, 3.362),
    (480.0, 0.5474, 2.612),
    (500.0, 0.3916, 2.042),
    (520.0, 0.2819, 1.605),
    (540.0, 0.2042, 1.267),
    (560.0, 0.1488, 1.005),
    (580.0, 0.1092, 0.7997),
    (600.0, 0.08070, 0.6390),
    (620.0, 0.06012, 0.5123),
    (640.0, 0.04519, 0.4121),
    (660.0, 0.03430, 0.3325),
    (680.0, 0.02632, 0.2691),
    (700.0, 0.02043, 0.2185),
    (720.0, 0.01607, 0.1779),
    (740.0, 0.01281, 0.1452),
    (760.0, 0.01036, 0.1190),
    (780.0, 0.008496, 0.09776),
    (800.0, 0.007069, 0.08059),
    (840.0, 0.004680, 0.05741),
    (880.0, 0.003200, 0.04210),
    (920.0, 0.002210, 0.03130),
    (960.0, 0.001560, 0.02360),
    (1000.0, 0.001150, 0.01810),
];
/// g/km^3 to kg/m^3.
const G_PER_KM3_TO_KG_PER_M3: f64 = 1e-12;
/// Right-ascension lag of the bulge apex behind the Sun, rad (M&G: 30 deg).
const BULGE_LAG_RAD: f64 = core::f64::consts::PI / 6.0;
/// Accepted F10.7 range, sfu: the span of the classical Harris-Priester flux levels
/// (65-275 sfu, Long et al. 1989) widened to 300 for solar maximum.
const F107_MIN_SFU: f64 = 65.0;
const F107_MAX_SFU: f64 = 300.0;
/// Accepted cosine exponents (M&G: 2 for low inclination, 6 for polar orbits).
const EXPONENT_MIN: f64 = 2.0;
const EXPONENT_MAX: f64 = 6.0;

/// The Harris-Priester density model (see the module docs).
#[derive(Clone, Debug)]
pub struct HarrisPriester {
    f107_sfu: f64,
    exponent: f64,
    /// Heights, m, and ln of the minimum/maximum densities, ln(kg/m^3), at the table nodes.
    height_m: [f64; TABLE.len()],
    ln_min: [f64; TABLE.len()],
    ln_max: [f64; TABLE.len()],
}

impl HarrisPriester {
    /// Model for a daily F10.7 solar flux in sfu (1e-22 W m^-2 Hz^-1), 65..=300, with the
    /// polar-orbit cosine exponent n = 6. (The density does not yet depend on F10.7: see the
    /// module docs.)
    ///
    /// Errors: [`AstroError::NonFinite`] or [`AstroError::OutOfRange`] for the flux.
    pub fn new(f107_sfu: f64) -> Result<Self, AstroError> {
        if !f107_sfu.is_finite() {
            return Err(AstroError::NonFinite("F10.7"));
        }
        if !(F107_MIN_SFU..=F107_MAX_SFU).contains(&f107_sfu) {
            return Err(AstroError::OutOfRange {
                what: "F10.7 (sfu)",
                value: f107_sfu,
                min: F107_MIN_SFU,
                max: F107_MAX_SFU,
            });
        }
        Ok(HarrisPriester {
            f107_sfu,
            exponent: EXPONENT_MAX,
            height_m: TABLE.map(|(h, _, _)| h * 1e3),
            ln_min: TABLE.map(|(_, lo, _)| (lo * G_PER_KM3_TO_KG_PER_M3).ln()),
            ln_max: TABLE.map(|(_, _, hi)| (hi * G_PER_KM3_TO_KG_PER_M3).ln()),
        })
    }

    /// The same model with cosine exponent `n` in [2, 6] (M&G: 2 for low-inclination,
    /// 6 for polar orbits; intermediate values for intermediate inclinations).
    pub fn with_cosine_exponent(self, n: f64) -> Result<Self, AstroError> {
        if !n.is_finite() {
            return Err(AstroError::NonFinite("Harris-Priester exponent"));
        }
        if !(EXPONENT_MIN..=EXPONENT_MAX).contains(&n) {
            return Err(AstroError::OutOfRange {
                what: "Harris-Priester exponent",
                value: n,
                min: EXPONENT_MIN,
                max: EXPONENT_MAX,
            });
        }
        Ok(HarrisPriester {
            exponent: n,
            ..self
        })
    }

    /// The F10.7 the model was built for, sfu (recorded; not yet used, see the module docs).
    pub fn f107_sfu(&self) -> f64 {
        self.f107_sfu
    }

    /// The cosine exponent n.
    pub fn cosine_exponent(&self) -> f64 {
        self.exponent
    }

    /// Density, kg/m^3, at the satellite position `r_eci_m` (m) with the Sun at `r_sun_eci_m`
    /// (m, same inertial frame) and height `alt_m` (m) above the ellipsoid, 100-1000 km.
    ///
    /// Errors: non-finite input, a zero position vector, or a height outside 100-1000 km
    /// (the table's span; M&G set the density to zero above it, we refuse instead).
    pub fn density(
        &self,
        r_eci_m: &Vector3<f64>,
        r_sun_eci_m: &Vector3<f64>,
        alt_m: f64,
    ) -> Result<f64, AstroError> {
        if !alt_m.is_finite() {
            return Err(AstroError::NonFinite("altitude"));
        }
        if !r_eci_m
            .iter()
            .chain(r_sun_eci_m.iter())
            .all(|c| c.is_finite())
        {
            return Err(AstroError::NonFinite("satellite or Sun position"));
        }
        let (bottom, top) = (self.height_m[0], self.height_m[TABLE.len() - 1]);
        if !(bottom..=top).contains(&alt_m) {
            return Err(AstroError::OutOfRange {
                what: "Harris-Priester height (m)",
                value: alt_m,
                min: bottom,
                max: top,
            });
        }
        let r = r_eci_m.norm();
        let sun_xy = r_sun_eci_m.x.hypot(r_sun_eci_m.y);
        if r == 0.0 || (sun_xy == 0.0 && r_sun_eci_m.z == 0.0) {
            return Err(AstroError::OutOfRange {
                what: "position vector length (m)",
                value: 0.0,
                min: f64::MIN_POSITIVE,
                max: f64::INFINITY,
            });
        }
        // Node i with h_i <= h < h_{i+1} (the last interval includes its top).
        let i = self.height_m[1..TABLE.len() - 1].partition_point(|&h| h <= alt_m);
        let frac = (alt_m - self.height_m[i]) / (self.height_m[i + 1] - self.height_m[i]);
        let rho_min = (self.ln_min[i] + frac * (self.ln_min[i + 1] - self.ln_min[i])).exp();
        let rho_max = (self.ln_max[i] + frac * (self.ln_max[i + 1] - self.ln_max[i])).exp();
        // Bulge apex: Sun's declination, right ascension + 30 deg (M&G sec. 3.5.2).
        let ra_apex = r_sun_eci_m.y.atan2(r_sun_eci_m.x) + BULGE_LAG_RAD;
        let dec_sun = r_sun_eci_m.z.atan2(sun_xy);
        let (s_ra, c_ra) = ra_apex.sin_cos();
        let (s_dec, c_dec) = dec_sun.sin_cos();
        let apex = Vector3::new(c_dec * c_ra, c_dec * s_ra, s_dec);
        // cos^n(psi/2) = ((1 + cos psi)/2)^(n/2)
        let half_angle_cos2 = (0.5 + 0.5 * apex.dot(r_eci_m) / r).max(0.0);
        let bulge = half_angle_cos2.powf(0.5 * self.exponent);
        Ok(rho_min + (rho_max - rho_min) * bulge)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sun at right ascension 40 deg, declination 15 deg (any distance).
    fn sun() -> Vector3<f64> {
        let (ra, dec) = (40.0_f64.to_radians(), 15.0_f64.to_radians());
        1.5e11 * Vector3::new(dec.cos() * ra.cos(), dec.cos() * ra.sin(), dec.sin())
    }

    /// Unit vector at the bulge apex (RA + 30 deg, same declination) and its antipode.
    fn apex() -> Vector3<f64> {
        let (ra, dec) = (70.0_f64.to_radians(), 15.0_f64.to_radians());
        Vector3::new(dec.cos() * ra.cos(), dec.cos() * ra.sin(), dec.sin())
    }

    /// At the apex cos(psi/2) = 1, so rho = rho_max; at the antapex cos(psi/2) = 0, so
    /// rho = rho_min: the published Table 3.8 values at every tabulated height, to 1e-12
    /// (exp(ln x) round trip and the apex direction's rounding).
    #[test]
    fn reproduces_table_at_apex_and_antapex() {
        let model = HarrisPriester::new(150.0).expect("valid");
        for (h_km, rho_min, rho_max) in TABLE {
            let h = h_km * 1e3;
            let r = 6.9e6 * apex();
            let at_apex = model.density(&r, &sun(), h).expect("in range");
            let at_antapex = model.density(&(-r), &sun(), h).expect("in range");
            let (max, min) = (rho_max * 1e-12, rho_min * 1e-12);
            assert!(
                (at_apex / max - 1.0).abs() < 1e-12,
                "{h_km} km apex {at_apex} vs {max}"
            );
            assert!((at_antapex / min - 1.0).abs() < 1e-12, "{h_km} km antapex");
        }
    }

    /// Exponential interpolation: half-way between two nodes the density is their geometric
    /// mean (exponential interpolation); checked at 410 km on the apex side.
    #[test]
    fn interpolates_exponentially() {
        let model = HarrisPriester::new(150.0).expect("valid");
        let got = model
            .density(&(7e6 * apex()), &sun(), 410e3)
            .expect("in range");
        let expected = (7.492e-12_f64 * 5.684e-12).sqrt();
        assert!((got / expected - 1.0).abs() < 1e-12);
    }

    /// Continuous in height: across every node, +-1 um differ by < 1e-9 relative (the
    /// smallest scale height, 6.7 km at 100-120 km, makes the smooth change 3e-10, while a
    /// step between table segments would be >= 1e-3). Continuous in direction: a 1e-6 rad
    /// rotation changes the density by < 1e-5 (|d ln rho/d psi| <= (n/2) max(c^(n-1) s)
    /// rho_max/rho_min = 3 x 0.30 x 7.9 = 7 per rad at 600 km, c, s = cos, sin(psi/2)).
    #[test]
    fn continuous_in_height_and_direction() {
        let model = HarrisPriester::new(150.0).expect("valid");
        let dir = Vector3::new(0.3, -0.8, 0.52).normalize();
        for (h_km, _, _) in &TABLE[1..TABLE.len() - 1] {
            let h = h_km * 1e3;
            let below = model
                .density(&(7e6 * dir), &sun(), h - 1e-6)
                .expect("in range");
            let above = model
                .density(&(7e6 * dir), &sun(), h + 1e-6)
                .expect("in range");
            assert!((above / below - 1.0).abs() < 1e-9, "jump at {h_km} km");
        }
        let mut highest = 0.0_f64;
        for k in 1..=200 {
            let angle = k as f64 * 0.0314;
            let d = Vector3::new(angle.cos(), angle.sin(), 0.0);
            let d_near = Vector3::new((angle + 1e-6).cos(), (angle + 1e-6).sin(), 0.0);
            let rho = model.density(&(7e6 * d), &sun(), 600e3).expect("in range");
            let rho_near = model
                .density(&(7e6 * d_near), &sun(), 600e3)
                .expect("in range");
            assert!((rho_near / rho - 1.0).abs() < 1e-5);
            highest = highest.max(rho);
        }
        assert!(highest <= 0.6390e-12 * (1.0 + 1e-12));
    }

    /// The bulge lags the Sun: at the sub-solar direction the density is below the apex value,
    /// and a smaller exponent widens the bulge (higher density off the apex).
    #[test]
    fn bulge_lags_the_sun_and_exponent_widens_it() {
        let model = HarrisPriester::new(150.0).expect("valid");
        let sub_solar = 7e6 * sun().normalize();
        let at_sun = model.density(&sub_solar, &sun(), 500e3).expect("in range");
        let at_apex = model
            .density(&(7e6 * apex()), &sun(), 500e3)
            .expect("in range");
        assert!(at_sun < at_apex);
        let wide = model.clone().with_cosine_exponent(2.0).expect("valid");
        assert!(wide.density(&sub_solar, &sun(), 500e3).expect("in range") > at_sun);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            HarrisPriester::new(f64::NAN),
            Err(AstroError::NonFinite(_))
        ));
        assert!(matches!(
            HarrisPriester::new(20.0),
            Err(AstroError::OutOfRange { .. })
        ));
        let model = HarrisPriester::new(150.0).expect("valid");
        assert!(model.clone().with_cosine_exponent(7.0).is_err());
        let r = 7e6 * apex();
        assert!(matches!(
            model.density(&r, &sun(), 99e3),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(matches!(
            model.density(&r, &sun(), 1001e3),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(matches!(
            model.density(&r, &sun(), f64::NAN),
            Err(AstroError::NonFinite(_))
        ));
        assert!(model.density(&Vector3::zeros(), &sun(), 500e3).is_err());
        let bad_sun = Vector3::new(f64::INFINITY, 0.0, 0.0);
        assert!(matches!(
            model.density(&r, &bad_sun, 500e3),
            Err(AstroError::NonFinite(_))
        ));
        assert!(model.density(&r, &sun(), 1000e3).is_ok());
        assert_eq!(model.f107_sfu(), 150.0);
        assert_eq!(model.cosine_exponent(), 6.0);
    }
}
