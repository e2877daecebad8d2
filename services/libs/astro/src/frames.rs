//! Reference frames: GCRF ("ECI") <-> ITRF ("ECEF"), and WGS-84 geodetic coordinates.
//!
//! # Model
//! Equinox-based IAU 2006/2000B (IERS Conventions 2010, ch. 5.5; SOFA `pn06` + `nut00b` +
//! `gmst06` + `ee06a`):
//!
//! `r_ITRF = W(xp, yp, s') * R3(GAST) * N(dpsi, deps) * P(IAU 2006) * B * r_GCRF`
//!
//! - Frame bias B and IAU 2006 precession P as the four Fukushima-Williams angles
//!   (gamma_bar, phi_bar, psi_bar, eps_A) of Capitaine & Wallace (2006), SOFA `pfw06`/`fw2m`.
//! - Nutation N: IAU 2000B (McCarthy & Luzum 2003), the 77 largest luni-solar terms of
//!   IAU 2000A with linear fundamental arguments plus fixed planetary offsets. Its error against
//!   IAU 2000A is below 1 mas over 1995-2050 (IERS Conventions 2010 sec. 5.5.1); the IAU 2006
//!   adjustments of the nutation amplitudes (< 0.03 mas) are neglected.
//! - GAST = ERA(UT1) + GMST06 polynomial + equation of the equinoxes (dpsi cos eps_A plus the
//!   complementary terms of Capitaine et al. 2003, table 3, those above 0.5 uas: omitted terms
//!   add up to < 5 uas).
//! - W: polar motion (xp, yp) and the TIO locator s' = -47 uas T (SOFA `pom00`, `sp00`).
//!
//! Total error of the celestial-to-terrestrial rotation against IAU 2006/2000A is about 1 mas
//! (3 cm at GPS altitude, 2 cm at LEO), given the same UT1-UTC and polar motion (measured
//! against skyfield's IAU 2006/2000A ITRS rotation at 120 epochs over 2000-2035: 0.72 mas,
//! test `gcrf_to_itrf_matches_skyfield`); the celestial
//! pole offsets dX, dY (< 0.3 mas) are not modelled. The velocity transform adds w x r with
//! the constant ERA rate and neglects the length-of-day excess (< 2e-5 m/s in LEO) and the
//! slow motion of the celestial pole (< 1e-11 rad/s, < 1e-4 m/s in LEO), as Vallado (2013)
//! sec. 3.7 and IERS Conventions 2010 eq. 5.2 do.
//!
//! All angles in radians, positions in metres, velocities in m/s.

use crate::AstroError;
use crate::constants::{ARCSEC_TO_RAD, WGS84_A_M, WGS84_B_M, WGS84_E2};
use crate::interpolation::Quadratic;
use crate::time::Epoch;
use nalgebra::{Complex, Matrix3, Vector3};

/// Earth rotation rate, rad/s of TAI/UT1: d(ERA)/dt = 2 pi 1.00273781191135448 / 86400 s
/// (IERS Conventions 2010 eq. 5.15).
pub const EARTH_ROTATION_RATE_RAD_S: f64 = 7.292115146706979e-5;

/// Earth orientation parameters that are not predictable by theory (IERS Bulletin A/B).
/// The rotation functions take them as given: check external input with
/// [`EarthOrientation::validated`] (a NaN here would give a NaN matrix). Held constant, UT1-UTC
/// drifts by the excess length of day (|LOD| < 3 ms/day recently): a value a day old rotates the
/// frame by up to ~45 mas (1.5 m at LEO), so refresh it daily for sub-metre work.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EarthOrientation {
    /// UT1 - UTC, seconds (|value| < 0.9 s).
    pub ut1_utc_s: f64,
    /// Polar motion x_p, radians (IERS gives arcseconds: multiply by `ARCSEC_TO_RAD`).
    pub xp_rad: f64,
    /// Polar motion y_p, radians.
    pub yp_rad: f64,
}

impl EarthOrientation {
    /// Largest |UT1 - UTC| accepted, s (IERS keeps it below 0.9 s).
    pub const MAX_UT1_UTC_S: f64 = 1.0;
    /// Largest |x_p|, |y_p| accepted, rad (observed values stay below 0.6").
    pub const MAX_POLAR_MOTION_RAD: f64 = 2.0 * ARCSEC_TO_RAD;

    /// Returns `self` if every field is finite and physically plausible.
    ///
    /// # Errors
    /// [`AstroError::NonFinite`] or [`AstroError::OutOfRange`] naming the field.
    pub fn validated(self) -> Result<Self, AstroError> {
        let check = |what: &'static str, value: f64, max: f64| {
            if !value.is_finite() {
                Err(AstroError::NonFinite(what))
            } else if value.abs() > max {
                Err(AstroError::OutOfRange {
                    what,
                    value,
                    min: -max,
                    max,
                })
            } else {
                Ok(())
            }
        };
        check("ut1_utc_s", self.ut1_utc_s, Self::MAX_UT1_UTC_S)?;
        check("xp_rad", self.xp_rad, Self::MAX_POLAR_MOTION_RAD)?;
        check("yp_rad", self.yp_rad, Self::MAX_POLAR_MOTION_RAD)?;
        Ok(self)
    }
}

const TWO_PI: f64 = core::f64::consts::TAU;
/// 0.1 microarcsecond in radians (unit of the nutation table).
const TENTH_UAS_TO_RAD: f64 = ARCSEC_TO_RAD * 1e-7;
/// Arcseconds in a full circle.
const ARCSEC_PER_TURN: f64 = 1_296_000.0;
/// Days per Julian century.
const DAYS_PER_CENTURY: f64 = 36_525.0;

/// Passive rotation about x by `a` (Vallado 2013 eq. 3-15): components of a fixed vector in
/// axes rotated by `a`.
pub(crate) fn rot1(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// Passive rotation about y by `a`.
fn rot2(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
}

/// Passive rotation about z by `a`.
pub(crate) fn rot3(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// IAU 2000B luni-solar nutation series (IERS Conventions 2010 table 5.3a, first 77 rows =
/// SOFA `nut00b`): multipliers of (l, l', F, D, Omega) and, in 0.1 uas, the longitude
/// coefficients (sin, t sin, cos) and obliquity coefficients (cos, t cos, sin).
/// Generated by `scripts/gen_core_vectors.py tables` from skyfield's `nutation.npz`.
#[rustfmt::skip]
const NUTATION_2000B: [([i8; 5], [f64; 6]); 77] = [
// BEGIN GENERATED nutation
    ([0, 0, 0, 0, 1], [-172064161.0, -174666.0, 33386.0, 92052331.0, 9086.0, 15377.0]),
    ([0, 0, 2, -2, 2], [-13170906.0, -1675.0, -13696.0, 5730336.0, -3015.0, -4587.0]),
    ([0, 0, 2, 0, 2], [-2276413.0, -234.0, 2796.0, 978459.0, -485.0, 1374.0]),
    ([0, 0, 0, 0, 2], [2074554.0, 207.0, -698.0, -897492.0, 470.0, -291.0]),
    ([0, 1, 0, 0, 0], [1475877.0, -3633.0, 11817.0, 73871.0, -184.0, -1924.0]),
    ([0, 1, 2, -2, 2], [-516821.0, 1226.0, -524.0, 224386.0, -677.0, -174.0]),
    ([1, 0, 0, 0, 0], [711159.0, 73.0, -872.0, -6750.0, 0.0, 358.0]),
    ([0, 0, 2, 0, 1], [-387298.0, -367.0, 380.0, 200728.0, 18.0, 318.0]),
    ([1, 0, 2, 0, 2], [-301461.0, -36.0, 816.0, 129025.0, -63.0, 367.0]),
    ([0, -1, 2, -2, 2], [215829.0, -494.0, 111.0, -95929.0, 299.0, 132.0]),
    ([0, 0, 2, -2, 1], [128227.0, 137.0, 181.0, -68982.0, -9.0, 39.0]),
    ([-1, 0, 2, 0, 2], [123457.0, 11.0, 19.0, -53311.0, 32.0, -4.0]),
    ([-1, 0, 0, 2, 0], [156994.0, 10.0, -168.0, -1235.0, 0.0, 82.0]),
    ([1, 0, 0, 0, 1], [63110.0, 63.0, 27.0, -33228.0, 0.0, -9.0]),
    ([-1, 0, 0, 0, 1], [-57976.0, -63.0, -189.0, 31429.0, 0.0, -75.0]),
    ([-1, 0, 2, 2, 2], [-59641.0, -11.0, 149.0, 25543.0, -11.0, 66.0]),
    ([1, 0, 2, 0, 1], [-51613.0, -42.0, 129.0, 26366.0, 0.0, 78.0]),
    ([-2, 0, 2, 0, 1], [45893.0, 50.0, 31.0, -24236.0, -10.0, 20.0]),
    ([0, 0, 0, 2, 0], [63384.0, 11.0, -150.0, -1220.0, 0.0, 29.0]),
    ([0, 0, 2, 2, 2], [-38571.0, -1.0, 158.0, 16452.0, -11.0, 68.0]),
    ([0, -2, 2, -2, 2], [32481.0, 0.0, 0.0, -13870.0, 0.0, 0.0]),
    ([-2, 0, 0, 2, 0], [-47722.0, 0.0, -18.0, 477.0, 0.0, -25.0]),
    ([2, 0, 2, 0, 2], [-31046.0, -1.0, 131.0, 13238.0, -11.0, 59.0]),
    ([1, 0, 2, -2, 2], [28593.0, 0.0, -1.0, -12338.0, 10.0, -3.0]),
    ([-1, 0, 2, 0, 1], [20441.0, 21.0, 10.0, -10758.0, 0.0, -3.0]),
    ([2, 0, 0, 0, 0], [29243.0, 0.0, -74.0, -609.0, 0.0, 13.0]),
    ([0, 0, 2, 0, 0], [25887.0, 0.0, -66.0, -550.0, 0.0, 11.0]),
    ([0, 1, 0, 0, 1], [-14053.0, -25.0, 79.0, 8551.0, -2.0, -45.0]),
    ([-1, 0, 0, 2, 1], [15164.0, 10.0, 11.0, -8001.0, 0.0, -1.0]),
    ([0, 2, 2, -2, 2], [-15794.0, 72.0, -16.0, 6850.0, -42.0, -5.0]),
    ([0, 0, -2, 2, 0], [21783.0, 0.0, 13.0, -167.0, 0.0, 13.0]),
    ([1, 0, 0, -2, 1], [-12873.0, -10.0, -37.0, 6953.0, 0.0, -14.0]),
    ([0, -1, 0, 0, 1], [-12654.0, 11.0, 63.0, 6415.0, 0.0, 26.0]),
    ([-1, 0, 2, 2, 1], [-10204.0, 0.0, 25.0, 5222.0, 0.0, 15.0]),
    ([0, 2, 0, 0, 0], [16707.0, -85.0, -10.0, 168.0, -1.0, 10.0]),
    ([1, 0, 2, 2, 2], [-7691.0, 0.0, 44.0, 3268.0, 0.0, 19.0]),
    ([-2, 0, 2, 0, 0], [-11024.0, 0.0, -14.0, 104.0, 0.0, 2.0]),
    ([0, 1, 2, 0, 2], [7566.0, -21.0, -11.0, -3250.0, 0.0, -5.0]),
    ([0, 0, 2, 2, 1], [-6637.0, -11.0, 25.0, 3353.0, 0.0, 14.0]),
    ([0, -1, 2, 0, 2], [-7141.0, 21.0, 8.0, 3070.0, 0.0, 4.0]),
    ([0, 0, 0, 2, 1], [-6302.0, -11.0, 2.0, 3272.0, 0.0, 4.0]),
    ([1, 0, 2, -2, 1], [5800.0, 10.0, 2.0, -3045.0, 0.0, -1.0]),
    ([2, 0, 2, -2, 2], [6443.0, 0.0, -7.0, -2768.0, 0.0, -4.0]),
    ([-2, 0, 0, 2, 1], [-5774.0, -11.0, -15.0, 3041.0, 0.0, -5.0]),
    ([2, 0, 2, 0, 1], [-5350.0, 0.0, 21.0, 2695.0, 0.0, 12.0]),
    ([0, -1, 2, -2, 1], [-4752.0, -11.0, -3.0, 2719.0, 0.0, -3.0]),
    ([0, 0, 0, -2, 1], [-4940.0, -11.0, -21.0, 2720.0, 0.0, -9.0]),
    ([-1, -1, 0, 2, 0], [7350.0, 0.0, -8.0, -51.0, 0.0, 4.0]),
    ([2, 0, 0, -2, 1], [4065.0, 0.0, 6.0, -2206.0, 0.0, 1.0]),
    ([1, 0, 0, 2, 0], [6579.0, 0.0, -24.0, -199.0, 0.0, 2.0]),
    ([0, 1, 2, -2, 1], [3579.0, 0.0, 5.0, -1900.0, 0.0, 1.0]),
    ([1, -1, 0, 0, 0], [4725.0, 0.0, -6.0, -41.0, 0.0, 3.0]),
    ([-2, 0, 2, 0, 2], [-3075.0, 0.0, -2.0, 1313.0, 0.0, -1.0]),
    ([3, 0, 2, 0, 2], [-2904.0, 0.0, 15.0, 1233.0, 0.0, 7.0]),
    ([0, -1, 0, 2, 0], [4348.0, 0.0, -10.0, -81.0, 0.0, 2.0]),
    ([1, -1, 2, 0, 2], [-2878.0, 0.0, 8.0, 1232.0, 0.0, 4.0]),
    ([0, 0, 0, 1, 0], [-4230.0, 0.0, 5.0, -20.0, 0.0, -2.0]),
    ([-1, -1, 2, 2, 2], [-2819.0, 0.0, 7.0, 1207.0, 0.0, 3.0]),
    ([-1, 0, 2, 0, 0], [-4056.0, 0.0, 5.0, 40.0, 0.0, -2.0]),
    ([0, -1, 2, 2, 2], [-2647.0, 0.0, 11.0, 1129.0, 0.0, 5.0]),
    ([-2, 0, 0, 0, 1], [-2294.0, 0.0, -10.0, 1266.0, 0.0, -4.0]),
    ([1, 1, 2, 0, 2], [2481.0, 0.0, -7.0, -1062.0, 0.0, -3.0]),
    ([2, 0, 0, 0, 1], [2179.0, 0.0, -2.0, -1129.0, 0.0, -2.0]),
    ([-1, 1, 0, 1, 0], [3276.0, 0.0, 1.0, -9.0, 0.0, 0.0]),
    ([1, 1, 0, 0, 0], [-3389.0, 0.0, 5.0, 35.0, 0.0, -2.0]),
    ([1, 0, 2, 0, 0], [3339.0, 0.0, -13.0, -107.0, 0.0, 1.0]),
    ([-1, 0, 2, -2, 1], [-1987.0, 0.0, -6.0, 1073.0, 0.0, -2.0]),
    ([1, 0, 0, 0, 2], [-1981.0, 0.0, 0.0, 854.0, 0.0, 0.0]),
    ([-1, 0, 0, 1, 0], [4026.0, 0.0, -353.0, -553.0, 0.0, -139.0]),
    ([0, 0, 2, 1, 2], [1660.0, 0.0, -5.0, -710.0, 0.0, -2.0]),
    ([-1, 0, 2, 4, 2], [-1521.0, 0.0, 9.0, 647.0, 0.0, 4.0]),
    ([-1, 1, 0, 1, 1], [1314.0, 0.0, 0.0, -700.0, 0.0, 0.0]),
    ([0, -2, 2, -2, 1], [-1283.0, 0.0, 0.0, 672.0, 0.0, 0.0]),
    ([1, 0, 2, 2, 1], [-1331.0, 0.0, 8.0, 663.0, 0.0, 4.0]),
    ([-2, 0, 2, 2, 2], [1383.0, 0.0, -2.0, -594.0, 0.0, -2.0]),
    ([-1, 0, 0, 0, 2], [1405.0, 0.0, 4.0, -610.0, 0.0, 2.0]),
    ([1, 1, 2, -2, 2], [1290.0, 0.0, 0.0, -556.0, 0.0, 0.0]),
// END GENERATED nutation
];

/// Complementary terms of the equation of the equinoxes above 0.5 uas (Capitaine, Wallace &
/// McCarthy 2003, table 3 = IERS Conventions 2010 table 5.2e): multipliers of
/// (l, l', F, D, Omega), sine and cosine coefficients in arcseconds.
#[rustfmt::skip]
const EE_COMPLEMENTARY: [([i8; 5], f64, f64); 12] = [
    ([0, 0, 0, 0, 1], 2640.96e-6, -0.39e-6),
    ([0, 0, 0, 0, 2], 63.52e-6, -0.02e-6),
    ([0, 0, 2, -2, 3], 11.75e-6, 0.01e-6),
    ([0, 0, 2, -2, 1], 11.21e-6, 0.01e-6),
    ([0, 0, 2, -2, 2], -4.55e-6, 0.0),
    ([0, 0, 2, 0, 3], 2.02e-6, 0.0),
    ([0, 0, 2, 0, 1], 1.98e-6, 0.0),
    ([0, 0, 0, 0, 3], -1.72e-6, 0.0),
    ([0, 1, 0, 0, 1], -1.41e-6, -0.01e-6),
    ([0, 1, 0, 0, -1], -1.26e-6, -0.01e-6),
    ([1, 0, 0, 0, -1], -0.63e-6, 0.0),
    ([1, 0, 0, 0, 1], -0.63e-6, 0.0),
];
/// The t^1 complementary term: -0.87 uas t sin(Omega).
const EE_COMPLEMENTARY_T1_SIN_OMEGA_AS: f64 = -0.87e-6;

/// Delaunay arguments (l, l', F, D, Omega) in radians, linear in TT centuries `t`, as used by
/// IAU 2000B (Simon et al. 1994; SOFA `nut00b`).
fn delaunay_arguments(t: f64) -> [f64; 5] {
    let arg = |c0: f64, c1: f64| (c0 + c1 * t).rem_euclid(ARCSEC_PER_TURN) * ARCSEC_TO_RAD;
    [
        arg(485_868.249_036, 1_717_915_923.217_8),
        arg(1_287_104.793_05, 129_596_581.048_1),
        arg(335_779.526_232, 1_739_527_262.847_8),
        arg(1_072_260.703_69, 1_602_961_601.209_0),
        arg(450_160.398_036, -6_962_890.543_1),
    ]
}

/// Largest |multiplier| of a fundamental argument that [`MultipleAngles`] tabulates.
pub(crate) const MAX_MULTIPLE: usize = 4;

/// The powers e^{i k x}, k = 0..=[`MAX_MULTIPLE`], of N angles, so that the sine and cosine of
/// an integer combination sum k_j x_j cost a few complex products instead of one `sin_cos` of
/// a large argument (rounding grows by ~1e-16 per product, far below any series' truncation).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MultipleAngles<const N: usize> {
    powers: [[Complex<f64>; MAX_MULTIPLE + 1]; N],
}

impl<const N: usize> MultipleAngles<N> {
    /// Tabulates the powers of each angle (radians).
    pub(crate) fn new(angles: &[f64; N]) -> Self {
        let mut powers = [[Complex::new(1.0, 0.0); MAX_MULTIPLE + 1]; N];
        for (row, &x) in powers.iter_mut().zip(angles) {
            let (s, c) = x.sin_cos();
            let unit = Complex::new(c, s);
            for k in 1..=MAX_MULTIPLE {
                row[k] = row[k - 1] * unit;
            }
        }
        MultipleAngles { powers }
    }

    /// (sin, cos) of sum_j k_j x_j. Every |k_j| must be <= [`MAX_MULTIPLE`]: each series
    /// table is checked at compile time with [`max_multiple`].
    pub(crate) fn sin_cos(&self, k: &[i8; N]) -> (f64, f64) {
        let mut z = Complex::new(1.0, 0.0);
        for (row, &kj) in self.powers.iter().zip(k) {
            let p = row[usize::from(kj.unsigned_abs())];
            z *= if kj >= 0 { p } else { p.conj() };
        }
        (z.im, z.re)
    }
}

/// Largest |multiplier| in a list of argument-multiplier rows (for compile-time checks).
pub(crate) const fn max_multiple<const N: usize>(rows: &[[i8; N]]) -> usize {
    let mut max = 0;
    let mut i = 0;
    while i < rows.len() {
        let mut j = 0;
        while j < N {
            let k = rows[i][j].unsigned_abs() as usize;
            if k > max {
                max = k;
            }
            j += 1;
        }
        i += 1;
    }
    max
}

/// The multiplier rows of the nutation and equation-of-the-equinoxes tables.
const fn delaunay_multipliers() -> [[i8; 5]; 77 + 12] {
    let mut out = [[0; 5]; 77 + 12];
    let mut i = 0;
    while i < 77 {
        out[i] = NUTATION_2000B[i].0;
        i += 1;
    }
    while i < 77 + 12 {
        out[i] = EE_COMPLEMENTARY[i - 77].0;
        i += 1;
    }
    out
}
const _: () = assert!(max_multiple(&delaunay_multipliers()) <= MAX_MULTIPLE);
/// Nutation in longitude and obliquity (dpsi, deps), radians, IAU 2000B (SOFA `nut00b`).
/// `t` in Julian centuries TT since J2000. Error against IAU 2000A < 1 mas (1995-2050).
pub fn nutation_iau2000b(t: f64) -> (f64, f64) {
    nutation_from_arguments(t, &MultipleAngles::new(&delaunay_arguments(t)))
}

/// IAU 2000B nutation (dpsi, deps), radians, from tabulated Delaunay multiple angles.
fn nutation_from_arguments(t: f64, a: &MultipleAngles<5>) -> (f64, f64) {
    // Fixed offsets standing in for the planetary terms (McCarthy & Luzum 2003), radians.
    const DPSI_PLANETARY: f64 = -0.135e-3 * ARCSEC_TO_RAD;
    const DEPS_PLANETARY: f64 = 0.388e-3 * ARCSEC_TO_RAD;
    let (mut dpsi, mut deps) = (0.0, 0.0);
    // Smallest terms first, as SOFA does, to limit rounding.
    for (m, c) in NUTATION_2000B.iter().rev() {
        let (s, co) = a.sin_cos(m);
        dpsi += (c[0] + c[1] * t) * s + c[2] * co;
        deps += (c[3] + c[4] * t) * co + c[5] * s;
    }
    (
        dpsi * TENTH_UAS_TO_RAD + DPSI_PLANETARY,
        deps * TENTH_UAS_TO_RAD + DEPS_PLANETARY,
    )
}

/// Mean obliquity of the ecliptic eps_A, radians, IAU 2006 (Hilton et al. 2006; SOFA `obl06`).
/// `t` in Julian centuries TT since J2000.
pub fn mean_obliquity_iau2006(t: f64) -> f64 {
    let p = -0.000_000_576 - 0.000_000_043_4 * t;
    let p = 0.002_003_40 + p * t;
    let p = -0.000_183_1 + p * t;
    let p = -46.836_769 + p * t;
    (84_381.406 + p * t) * ARCSEC_TO_RAD
}

/// Evaluates c0 + c1 t + ... + c5 t^5 (Horner) for coefficients in arcseconds, result radians.
fn poly5_arcsec(c: [f64; 6], t: f64) -> f64 {
    let mut acc = c[5];
    for &k in c[..5].iter().rev() {
        acc = k + acc * t;
    }
    acc * ARCSEC_TO_RAD
}

/// Fukushima-Williams bias-precession angles (gamma_bar, phi_bar, psi_bar), radians, IAU 2006
/// (Capitaine & Wallace 2006 eq. 30; SOFA `pfw06`). `t` in Julian centuries TT.
fn fukushima_williams_angles(t: f64) -> (f64, f64, f64) {
    let gamb = poly5_arcsec(
        [
            -0.052_928,
            10.556_378,
            0.493_204_4,
            -0.000_312_38,
            -0.000_002_788,
            0.000_000_026_0,
        ],
        t,
    );
    let phib = poly5_arcsec(
        [
            84_381.412_819,
            -46.811_016,
            0.051_126_8,
            0.000_532_89,
            -0.000_000_440,
            -0.000_000_017_6,
        ],
        t,
    );
    let psib = poly5_arcsec(
        [
            -0.041_775,
            5_038.481_484,
            1.558_417_5,
            -0.000_185_22,
            -0.000_026_452,
            -0.000_000_014_8,
        ],
        t,
    );
    (gamb, phib, psib)
}

/// Rotation from Fukushima-Williams angles: R1(-eps) R3(-psi) R1(phi) R3(gamma) (SOFA `fw2m`).
fn fukushima_williams_matrix(gamma: f64, phi: f64, psi: f64, eps: f64) -> Matrix3<f64> {
    rot1(-eps) * rot3(-psi) * rot1(phi) * rot3(gamma)
}

/// GCRF -> mean equator and equinox of date (MOD): frame bias and IAU 2006 precession, P B.
/// `t` in Julian centuries TT. (Vallado's MOD uses IAU-76 precession without bias: the two
/// differ by the 23 mas frame bias plus a few mas of precession up to 2035.)
pub fn gcrf_to_mod(t: f64) -> Matrix3<f64> {
    let (gamb, phib, psib) = fukushima_williams_angles(t);
    fukushima_williams_matrix(gamb, phib, psib, mean_obliquity_iau2006(t))
}

/// Earth rotation angle, radians in [0, 2 pi) (IERS Conventions 2010 eq. 5.15).
pub fn earth_rotation_angle(t: Epoch, ut1_utc_s: f64) -> f64 {
    let du = t.ut1_days_since_j2000(ut1_utc_s);
    let turns = 0.779_057_273_264_0 + 0.002_737_811_911_354_48 * du + du.rem_euclid(1.0);
    turns.rem_euclid(1.0) * TWO_PI
}

/// GAST - ERA (= minus the equation of the origins), radians: the GMST06 polynomial (Capitaine
/// et al. 2005; SOFA `gmst06`) plus the equation of the equinoxes (SOFA `ee06a`), given the
/// nutation in longitude and the mean obliquity. `t` in centuries TT.
fn gast_minus_era(t: f64, a: &MultipleAngles<5>, dpsi: f64, eps_a: f64) -> f64 {
    let gmst_poly = poly5_arcsec(
        [
            0.014_506,
            4_612.156_534,
            1.391_581_7,
            -0.000_000_44,
            -0.000_029_956,
            -0.000_000_036_8,
        ],
        t,
    );
    let (sin_omega, _) = a.sin_cos(&[0, 0, 0, 0, 1]);
    let mut complementary = EE_COMPLEMENTARY_T1_SIN_OMEGA_AS * sin_omega * t;
    for (m, s, c) in EE_COMPLEMENTARY.iter().rev() {
        let (sa, ca) = a.sin_cos(m);
        complementary += s * sa + c * ca;
    }
    gmst_poly + dpsi * eps_a.cos() + complementary * ARCSEC_TO_RAD
}

/// The slowly varying part C = R3(GAST - ERA) N P B, so that GCRF -> TIRS = R3(ERA) C.
/// `tc` in centuries TT.
fn celestial_part(tc: f64) -> Matrix3<f64> {
    let a = MultipleAngles::new(&delaunay_arguments(tc));
    let (dpsi, deps) = nutation_from_arguments(tc, &a);
    let eps_a = mean_obliquity_iau2006(tc);
    let (gamb, phib, psib) = fukushima_williams_angles(tc);
    let npb = fukushima_williams_matrix(gamb, phib, psib + dpsi, eps_a + deps);
    rot3(gast_minus_era(tc, &a, dpsi, eps_a)) * npb
}

/// Polar-motion matrix W = R1(-yp) R2(-xp) R3(s'), TIRS -> ITRF (SOFA `pom00`, s' from `sp00`).
pub fn polar_motion(t: Epoch, eop: &EarthOrientation) -> Matrix3<f64> {
    let s_prime = -47e-6 * ARCSEC_TO_RAD * t.tt_centuries();
    rot1(-eop.yp_rad) * rot2(-eop.xp_rad) * rot3(s_prime)
}

/// The three factors (W, R3(ERA), C) of GCRF -> ITRF.
fn factors(t: Epoch, eop: &EarthOrientation) -> (Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
    (
        polar_motion(t, eop),
        rot3(earth_rotation_angle(t, eop.ut1_utc_s)),
        celestial_part(t.tt_centuries()),
    )
}

/// GCRF -> ITRF rotation: `r_ecef = M * r_eci` (full IAU 2006/2000B evaluation, see the module
/// documentation for the model and its error).
pub fn gcrf_to_itrf(t: Epoch, eop: &EarthOrientation) -> Matrix3<f64> {
    let (w, r, c) = factors(t, eop);
    w * r * c
}

/// ITRF -> GCRF rotation, the transpose of [`gcrf_to_itrf`].
pub fn itrf_to_gcrf(t: Epoch, eop: &EarthOrientation) -> Matrix3<f64> {
    gcrf_to_itrf(t, eop).transpose()
}

/// Earth angular velocity in TIRS, rad/s.
const OMEGA_TIRS: Vector3<f64> = Vector3::new(0.0, 0.0, EARTH_ROTATION_RATE_RAD_S);

/// GCRF state -> ITRF state: `r_ecef = M r`, `v_ecef = W (R C v - w x (R C r))` with
/// w = (0, 0, [`EARTH_ROTATION_RATE_RAD_S`]) in TIRS (Vallado 2013 eq. 3-80). m, m/s.
pub fn state_gcrf_to_itrf(
    t: Epoch,
    eop: &EarthOrientation,
    r_eci: &Vector3<f64>,
    v_eci: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (w, r, c) = factors(t, eop);
    let rc = r * c;
    let r_tirs = rc * r_eci;
    let v_tirs = rc * v_eci - OMEGA_TIRS.cross(&r_tirs);
    (w * r_tirs, w * v_tirs)
}

/// ITRF state -> GCRF state, the inverse of [`state_gcrf_to_itrf`]. m, m/s.
pub fn state_itrf_to_gcrf(
    t: Epoch,
    eop: &EarthOrientation,
    r_ecef: &Vector3<f64>,
    v_ecef: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (w, r, c) = factors(t, eop);
    let r_tirs = w.transpose() * r_ecef;
    let v_tirs = w.transpose() * v_ecef + OMEGA_TIRS.cross(&r_tirs);
    let rc_t = (r * c).transpose();
    (rc_t * r_tirs, rc_t * v_tirs)
}

/// A fast GCRF -> ITRF rotation for force models.
///
/// At construction the celestial part C(t) = R3(GAST - ERA) N P B is evaluated at t0 - H, t0
/// and t0 + H (H = [`FrameCache::HALF_SPAN_S`] = 6 h) and replaced by the quadratic through
/// them; polar motion is held at its t0 value and UT1 - TAI is held at its t0 value (so the
/// Earth rotation angle advances exactly at the ERA rate, and stays continuous across a leap
/// second). For |t - t0| <= H the only approximation is the quadratic, whose error is bounded
/// by max|d3C/dt3| H^3 / (9 sqrt 3) < 0.05 mas (the fastest large nutation term, 13.66 d
/// period and 0.23" amplitude, gives |d3C/dt3| < 0.03"/d^3); the test
/// `frame_cache_matches_full_evaluation` measures it. Outside the span the cache falls back to
/// the full evaluation (exact, ~20x slower): a propagation longer than 6 h should build a new
/// cache (about 4 us) when it leaves the span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameCache {
    t0: Epoch,
    eop: EarthOrientation,
    era0: f64,
    w: Matrix3<f64>,
    celestial: Quadratic<3, 3>,
}

impl FrameCache {
    /// Half-width of the interpolation span, seconds.
    pub const HALF_SPAN_S: f64 = 6.0 * 3600.0;

    /// Evaluates the cache around `t0` with the given Earth orientation.
    pub fn new(t0: Epoch, eop: EarthOrientation) -> Self {
        let h = Self::HALF_SPAN_S;
        let tc = t0.tt_centuries();
        let h_centuries = h / 86_400.0 / DAYS_PER_CENTURY;
        let cm = celestial_part(tc - h_centuries);
        let c0 = celestial_part(tc);
        let cp = celestial_part(tc + h_centuries);
        FrameCache {
            t0,
            eop,
            era0: earth_rotation_angle(t0, eop.ut1_utc_s),
            w: polar_motion(t0, &eop),
            celestial: Quadratic::through(cm, c0, cp, h),
        }
    }

    /// The epoch the cache is centred on.
    pub fn epoch(&self) -> Epoch {
        self.t0
    }

    /// True if `t` lies inside the interpolation span.
    pub fn covers(&self, t: Epoch) -> bool {
        t.seconds_since(self.t0).abs() <= Self::HALF_SPAN_S
    }

    /// GCRF -> ITRF rotation at `t` (`r_ecef = M r_eci`); see the type documentation.
    pub fn gcrf_to_itrf(&self, t: Epoch) -> Matrix3<f64> {
        let dt = t.seconds_since(self.t0);
        if dt.abs() > Self::HALF_SPAN_S {
            return gcrf_to_itrf(t, &self.eop);
        }
        let c = self.celestial.at(dt);
        let era = self.era0 + EARTH_ROTATION_RATE_RAD_S * dt;
        self.w * (rot3(era) * c)
    }

    /// ITRF -> GCRF rotation at `t`, the transpose of [`FrameCache::gcrf_to_itrf`].
    pub fn itrf_to_gcrf(&self, t: Epoch) -> Matrix3<f64> {
        self.gcrf_to_itrf(t).transpose()
    }
}

/// WGS-84 geodetic (latitude, longitude in radians, height above the ellipsoid in m) to ITRF
/// Cartesian, m (Vallado 2013 eq. 3-14). Inputs must be finite.
pub fn geodetic_to_ecef(lat_rad: f64, lon_rad: f64, alt_m: f64) -> Vector3<f64> {
    let (slat, clat) = lat_rad.sin_cos();
    let (slon, clon) = lon_rad.sin_cos();
    let n = WGS84_A_M / (1.0 - WGS84_E2 * slat * slat).sqrt();
    Vector3::new(
        (n + alt_m) * clat * clon,
        (n + alt_m) * clat * slon,
        (n * (1.0 - WGS84_E2) + alt_m) * slat,
    )
}

/// ITRF Cartesian (m) to WGS-84 geodetic (latitude, longitude in radians, height in m).
///
/// Bowring's (1976) iteration on the parametric latitude, three passes (cubic convergence;
/// the test `geodetic_round_trip` checks < 0.1 mm from -1 km to 40000 km height at all
/// latitudes). At the poles longitude is 0. Valid for points more than ~100 km from the
/// geocentre (the iteration's start value degenerates at the centre itself).
pub fn ecef_to_geodetic(r_ecef: &Vector3<f64>) -> (f64, f64, f64) {
    let (x, y, z) = (r_ecef.x, r_ecef.y, r_ecef.z);
    let p = x.hypot(y);
    let lon = if p > 0.0 { y.atan2(x) } else { 0.0 };
    let a = WGS84_A_M;
    let b = WGS84_B_M;
    let ep2 = (a * a - b * b) / (b * b);
    // Parametric latitude start value, then Bowring's update.
    let mut beta = z.atan2((b / a) * p);
    let mut lat = 0.0;
    for _ in 0..3 {
        let (sb, cb) = beta.sin_cos();
        lat = (z + ep2 * b * sb * sb * sb).atan2(p - WGS84_E2 * a * cb * cb * cb);
        beta = ((b / a) * lat.sin()).atan2(lat.cos());
    }
    let (slat, clat) = lat.sin_cos();
    let n = a / (1.0 - WGS84_E2 * slat * slat).sqrt();
    let alt = p * clat + (z + WGS84_E2 * n * slat) * slat - n;
    (lat, lon, alt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotation angle (rad) between two rotation matrices.
    fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        let d = a.transpose() * b;
        // acos is ill-conditioned near 0: use the skew part, |axis| sin(angle).
        let s = Vector3::new(
            d[(2, 1)] - d[(1, 2)],
            d[(0, 2)] - d[(2, 0)],
            d[(1, 0)] - d[(0, 1)],
        );
        (s.norm() / 2.0).asin()
    }

    #[test]
    fn vallado_example_3_14_gcrf_itrf() {
        // Vallado (2013) Example 3-14: 2004-04-06 07:51:28.386009 UTC, UT1-UTC -0.4399619 s,
        // xp -0.140682", yp 0.333309". ITRF r = (-1033.4793830, 7901.2952754, 6380.3565958) km,
        // v = (-3.225636520, -2.872451450, 5.531924446) km/s; GCRF (IAU 2006/2000A CIO-based)
        // r = (5102.508958, 6123.011401, 6378.136928) km, v = (-4.743220157, 0.790536497,
        // 5.533755727) km/s. Tolerance 0.1 m / 0.1 mm/s: IAU 2000B vs 2000A (< 1 mas = 0.04 m
        // at 8000 km) and Vallado's dX, dY (~0.3 mas = 0.01 m); LOD neglected (< 2e-5 m/s).
        let t = Epoch::from_utc_calendar(2004, 4, 6, 7, 51, 28.386_009).expect("valid");
        let eop = EarthOrientation {
            ut1_utc_s: -0.439_961_9,
            xp_rad: -0.140_682 * ARCSEC_TO_RAD,
            yp_rad: 0.333_309 * ARCSEC_TO_RAD,
        };
        let r_itrf = Vector3::new(-1_033_479.383_0, 7_901_295.275_4, 6_380_356.595_8);
        let v_itrf = Vector3::new(-3_225.636_520, -2_872.451_450, 5_531.924_446);
        let r_gcrf = Vector3::new(5_102_508.958, 6_123_011.401, 6_378_136.928);
        let v_gcrf = Vector3::new(-4_743.220_157, 790.536_497, 5_533.755_727);
        let (r, v) = state_itrf_to_gcrf(t, &eop, &r_itrf, &v_itrf);
        assert!((r - r_gcrf).norm() < 0.1, "r err {} m", (r - r_gcrf).norm());
        assert!(
            (v - v_gcrf).norm() < 1e-4,
            "v err {} m/s",
            (v - v_gcrf).norm()
        );
        let (r2, v2) = state_gcrf_to_itrf(t, &eop, &r_gcrf, &v_gcrf);
        assert!((r2 - r_itrf).norm() < 0.1);
        assert!((v2 - v_itrf).norm() < 1e-4);
    }

    #[test]
    fn frame_cache_matches_full_evaluation() {
        // The quadratic interpolation of the celestial part is promised to 0.05 mas; test
        // against 0.1 mas = 4.8e-10 rad at many offsets inside the span, for several centres.
        let eop = EarthOrientation {
            ut1_utc_s: 0.1,
            xp_rad: 1e-6,
            yp_rad: 2e-6,
        };
        let mut worst: f64 = 0.0;
        for k in 0..12 {
            let t0 =
                Epoch::from_utc_calendar(2000 + 3 * k, 1 + k as u32, 3, 5, 0, 0.0).expect("valid");
            let cache = FrameCache::new(t0, eop);
            for j in -24..=24 {
                let t = t0.plus_seconds(f64::from(j) * FrameCache::HALF_SPAN_S / 24.0 + 0.37);
                let err = angle_between(&cache.gcrf_to_itrf(t), &gcrf_to_itrf(t, &eop));
                worst = worst.max(err);
            }
        }
        eprintln!(
            "FrameCache vs full: worst {:.2e} mas",
            worst / ARCSEC_TO_RAD * 1e3
        );
        assert!(
            worst < 0.1e-3 * ARCSEC_TO_RAD,
            "worst {} mas",
            worst / ARCSEC_TO_RAD * 1e3
        );
        // Outside the span it falls back to the full evaluation.
        let t0 = Epoch::J2000;
        let cache = FrameCache::new(t0, eop);
        let far = t0.plus_seconds(2.0 * 86_400.0);
        assert!(!cache.covers(far));
        assert_eq!(cache.gcrf_to_itrf(far), gcrf_to_itrf(far, &eop));
    }

    #[test]
    fn earth_orientation_validation() {
        let ok = EarthOrientation {
            ut1_utc_s: -0.4,
            xp_rad: 1e-6,
            yp_rad: -1e-6,
        };
        assert_eq!(ok.validated(), Ok(ok));
        let nan = EarthOrientation {
            xp_rad: f64::NAN,
            ..ok
        };
        assert_eq!(nan.validated(), Err(AstroError::NonFinite("xp_rad")));
        let big = EarthOrientation {
            ut1_utc_s: 1.5,
            ..ok
        };
        assert!(matches!(
            big.validated(),
            Err(AstroError::OutOfRange {
                what: "ut1_utc_s",
                ..
            })
        ));
    }

    #[test]
    fn rotations_are_orthonormal_and_inverse() {
        let t = Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid");
        let eop = EarthOrientation {
            ut1_utc_s: 0.05,
            xp_rad: 5e-7,
            yp_rad: 1.5e-6,
        };
        let m = gcrf_to_itrf(t, &eop);
        assert!((m * itrf_to_gcrf(t, &eop) - Matrix3::identity()).norm() < 1e-15);
        assert!((m.determinant() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn velocity_transform_is_derivative_of_position_transform() {
        // For a point fixed in GCRF, d/dt (M r) = -W (w x r_tirs) + W R dC/dt r; the transform
        // neglects dC/dt (the motion of the celestial pole, < 1e-11 rad/s, so < 1e-4 m/s at
        // 7.1e6 m, as in IERS Conventions and Vallado). Central difference over 1 s
        // (truncation ~ w^3 r dt^2 / 24 ~ 1e-7 m/s): tolerance 1e-4 m/s.
        let t = Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid");
        let eop = EarthOrientation::default();
        let r = Vector3::new(7.0e6, 1.0e6, 0.5e6);
        let (_, v) = state_gcrf_to_itrf(t, &eop, &r, &Vector3::zeros());
        let d = gcrf_to_itrf(t.plus_seconds(0.5), &eop) * r
            - gcrf_to_itrf(t.plus_seconds(-0.5), &eop) * r;
        assert!((d - v).norm() < 1e-4, "{}", (d - v).norm());
    }

    #[test]
    fn geodetic_round_trip() {
        // Round trip over latitudes -90..90, heights -1 km..40000 km: < 0.1 mm in position.
        let mut worst: f64 = 0.0;
        for i in 0..=36 {
            let lat = (-90.0 + 5.0 * f64::from(i)).to_radians();
            for &alt in &[-1_000.0, 0.0, 600e3, 2_000e3, 20_000e3, 40_000e3] {
                let lon = (f64::from(i) * 37.0 - 180.0).to_radians();
                let r = geodetic_to_ecef(lat, lon, alt);
                let (la, lo, h) = ecef_to_geodetic(&r);
                worst = worst.max((geodetic_to_ecef(la, lo, h) - r).norm());
                assert!((h - alt).abs() < 1e-4, "lat {lat} alt {alt}: h {h}");
            }
        }
        assert!(worst < 1e-4, "worst {worst} m");
    }

    #[test]
    fn geodetic_published_point() {
        // Vallado (2013) Example 3-3: r_ITRF = (6524.834, 6862.875, 6448.296) km gives
        // geodetic latitude 34.352496 deg, longitude 46.4464 deg, height 5085.22 km.
        // Tolerances at Vallado's printed precision.
        let (lat, lon, h) = ecef_to_geodetic(&Vector3::new(6_524_834.0, 6_862_875.0, 6_448_296.0));
        assert!(
            (lat.to_degrees() - 34.352_496).abs() < 1e-6,
            "{}",
            lat.to_degrees()
        );
        assert!(
            (lon.to_degrees() - 46.446_4).abs() < 1e-4,
            "{}",
            lon.to_degrees()
        );
        assert!((h - 5_085_220.0).abs() < 10.0, "{h}");
    }
}
