//! Geocentric position of the Moon, GCRF, metres.
//!
//! - [`position_almanac`]: the Astronomical Almanac's six-term series (Vallado 2013
//!   Algorithm 31), 0.3 deg; reproduces Vallado's Example 5-3.
//! - [`position_low`]: Montenbruck & Gill (2000) eq. 3.47-3.48, a 14 + 9 + 9 term series in the
//!   ecliptic and equinox of J2000 (Brown's theory as condensed by Van Flandern & Pulkkinen
//!   1979 class), rotated by the J2000 obliquity and the frame bias to GCRF. Montenbruck & Gill
//!   quote an accuracy of several arcminutes and about 500 km. Promised here: 6 arcmin in
//!   direction and 500 km in distance; measured against DE421 at 120 epochs over 2000-2035
//!   (test `moon_against_de421`): 4.0' and 395 km.
//! - [`position_high`]: Meeus (1998) ch. 47, the truncated ELP-2000/82 of Chapront-Touze &
//!   Chapront (60 + 60 terms plus the additive A1-A3 terms), mean equinox of date, rotated by
//!   the IAU 2006 mean obliquity and precession to GCRF. Meeus quotes about 10" in longitude
//!   and 4" in latitude. Promised here: 15 arcsec in direction and 15 km in distance;
//!   measured against DE421 over 2000-2035: 8.0" and 7.5 km.

use crate::frames::{
    MAX_MULTIPLE, MultipleAngles, gcrf_to_mod, max_multiple, mean_obliquity_iau2006, rot1,
};
use crate::time::Epoch;
use nalgebra::Vector3;

/// Arcseconds to radians.
fn arcsec(x: f64) -> f64 {
    x * crate::constants::ARCSEC_TO_RAD
}

/// Low-precision Moon in the ecliptic and equinox of J2000, metres (Montenbruck & Gill 2000
/// eq. 3.47), as a function of Julian centuries TT `t`.
fn low_series_ecliptic_j2000_m(t: f64) -> Vector3<f64> {
    // Mean longitude (the -1.3972 deg T term refers it to the equinox of J2000) and the
    // fundamental arguments of Brown's theory, radians.
    let l0 = (218.316_17 + 481_267.880_88 * t - 1.397_2 * t).to_radians();
    let l = (134.962_92 + 477_198.867_53 * t).to_radians();
    let lp = (357.525_43 + 35_999.049_44 * t).to_radians();
    let f = (93.272_83 + 483_202.018_73 * t).to_radians();
    let d = (297.850_27 + 445_267.111_35 * t).to_radians();
    let lambda = l0
        + arcsec(
            22_640.0 * l.sin() + 769.0 * (2.0 * l).sin() - 4_586.0 * (l - 2.0 * d).sin()
                + 2_370.0 * (2.0 * d).sin()
                - 668.0 * lp.sin()
                - 412.0 * (2.0 * f).sin()
                - 212.0 * (2.0 * l - 2.0 * d).sin()
                - 206.0 * (l + lp - 2.0 * d).sin()
                + 192.0 * (l + 2.0 * d).sin()
                - 165.0 * (lp - 2.0 * d).sin()
                + 148.0 * (l - lp).sin()
                - 125.0 * d.sin()
                - 110.0 * (l + lp).sin()
                - 55.0 * (2.0 * f - 2.0 * d).sin(),
        );
    let beta = arcsec(
        18_520.0 * (f + lambda - l0 + arcsec(412.0 * (2.0 * f).sin() + 541.0 * lp.sin())).sin()
            - 526.0 * (f - 2.0 * d).sin()
            + 44.0 * (l + f - 2.0 * d).sin()
            - 31.0 * (-l + f - 2.0 * d).sin()
            - 25.0 * (-2.0 * l + f).sin()
            - 23.0 * (lp + f - 2.0 * d).sin()
            + 21.0 * (-l + f).sin()
            + 11.0 * (-lp + f - 2.0 * d).sin(),
    );
    let r_km = 385_000.0
        - 20_905.0 * l.cos()
        - 3_699.0 * (2.0 * d - l).cos()
        - 2_956.0 * (2.0 * d).cos()
        - 570.0 * (2.0 * l).cos()
        + 246.0 * (2.0 * l - 2.0 * d).cos()
        - 205.0 * (lp - 2.0 * d).cos()
        - 171.0 * (l + 2.0 * d).cos()
        - 152.0 * (l + lp - 2.0 * d).cos();
    let (sl, cl) = lambda.sin_cos();
    let (sb, cb) = beta.sin_cos();
    Vector3::new(cb * cl, cb * sl, sb) * (r_km * 1e3)
}

/// The Astronomical Almanac's low-precision Moon (Vallado 2013 Algorithm 31) in the mean
/// equator and equinox of date, metres, for Julian centuries TDB `t`.
fn almanac_series_mod_m(t: f64) -> Vector3<f64> {
    let sin_deg = |c0: f64, c1: f64| (c0 + c1 * t).to_radians().sin();
    let cos_deg = |c0: f64, c1: f64| (c0 + c1 * t).to_radians().cos();
    let lambda = (218.32 + 481_267.881_3 * t + 6.29 * sin_deg(134.9, 477_198.85)
        - 1.27 * sin_deg(259.2, -413_335.38)
        + 0.66 * sin_deg(235.7, 890_534.23)
        + 0.21 * sin_deg(269.9, 954_397.70)
        - 0.19 * sin_deg(357.5, 35_999.05)
        - 0.11 * sin_deg(186.6, 966_404.05))
    .to_radians();
    let phi = (5.13 * sin_deg(93.3, 483_202.03) + 0.28 * sin_deg(228.2, 960_400.87)
        - 0.28 * sin_deg(318.3, 6_003.18)
        - 0.17 * sin_deg(217.6, -407_332.20))
    .to_radians();
    let parallax = (0.950_8
        + 0.051_8 * cos_deg(134.9, 477_198.85)
        + 0.009_5 * cos_deg(259.2, -413_335.38)
        + 0.007_8 * cos_deg(235.7, 890_534.23)
        + 0.002_8 * cos_deg(269.9, 954_397.70))
    .to_radians();
    let eps = (23.439_291 - 0.013_004_2 * t).to_radians();
    // Vallado uses the WGS-84 equatorial radius for the parallax-to-distance conversion.
    let r = crate::constants::WGS84_A_M / parallax.sin();
    let (sl, cl) = lambda.sin_cos();
    let (sp, cp) = phi.sin_cos();
    let (se, ce) = eps.sin_cos();
    Vector3::new(cp * cl, ce * cp * sl - se * sp, se * cp * sl + ce * sp) * r
}

/// The Astronomical Almanac's low-precision Moon (Vallado 2013 Algorithm 31), GCRF, m: the
/// cheapest series, the one Vallado's Example 5-3 uses. The Almanac states 0.3 deg in
/// longitude, 0.2 deg in latitude and 0.2 Earth radii in distance; measured against DE421
/// at 120 epochs over 2000-2035 (test `moon_against_de421`): 0.25 deg and 892 km. No model
/// uses it: prefer [`position_low`] (four times more accurate). It is kept for validation
/// only: issue 2 requires Vallado's Example 5-3, which is worked with this series, and
/// reproducing it (test `vallado_example_5_3`) checks the time scales and the shared
/// GCRF <-> MOD rotation ([`gcrf_to_mod`]) that [`position_high`] also uses against a
/// published number.
pub fn position_almanac(t: Epoch) -> Vector3<f64> {
    gcrf_to_mod(t.tt_centuries()).transpose() * almanac_series_mod_m(t.tdb_centuries())
}

/// Low-precision Moon (Montenbruck & Gill 2000 eq. 3.47-3.48), GCRF, m. See the module
/// documentation for the accuracy.
pub fn position_low(t: Epoch) -> Vector3<f64> {
    let ecliptic = low_series_ecliptic_j2000_m(t.tt_centuries());
    // Ecliptic J2000 -> mean equator J2000 (eps_0 = 84381.406") -> GCRF (frame bias: the
    // IAU 2006 bias-precession matrix at T = 0 is the frame bias alone).
    gcrf_to_mod(0.0).transpose() * (rot1(-mean_obliquity_iau2006(0.0)) * ecliptic)
}

/// Meeus (1998) tables 47.A (multipliers of D, M, M', F; longitude coefficient in 1e-6 deg,
/// distance coefficient in metres) and 47.B (latitude coefficient in 1e-6 deg), generated by
/// `scripts/gen_core_vectors.py tables` from pymeeus 0.5.12.
#[rustfmt::skip]
mod meeus47 {
// BEGIN GENERATED moon_meeus47
pub(super) const MOON_LONGITUDE_DISTANCE: [([i8; 4], f64, f64); 60] = [
    ([0, 0, 1, 0], 6288774.0, -20905355.0),
    ([2, 0, -1, 0], 1274027.0, -3699111.0),
    ([2, 0, 0, 0], 658314.0, -2955968.0),
    ([0, 0, 2, 0], 213618.0, -569925.0),
    ([0, 1, 0, 0], -185116.0, 48888.0),
    ([0, 0, 0, 2], -114332.0, -3149.0),
    ([2, 0, -2, 0], 58793.0, 246158.0),
    ([2, -1, -1, 0], 57066.0, -152138.0),
    ([2, 0, 1, 0], 53322.0, -170733.0),
    ([2, -1, 0, 0], 45758.0, -204586.0),
    ([0, 1, -1, 0], -40923.0, -129620.0),
    ([1, 0, 0, 0], -34720.0, 108743.0),
    ([0, 1, 1, 0], -30383.0, 104755.0),
    ([2, 0, 0, -2], 15327.0, 10321.0),
    ([0, 0, 1, 2], -12528.0, 0.0),
    ([0, 0, 1, -2], 10980.0, 79661.0),
    ([4, 0, -1, 0], 10675.0, -34782.0),
    ([0, 0, 3, 0], 10034.0, -23210.0),
    ([4, 0, -2, 0], 8548.0, -21636.0),
    ([2, 1, -1, 0], -7888.0, 24208.0),
    ([2, 1, 0, 0], -6766.0, 30824.0),
    ([1, 0, -1, 0], -5163.0, -8379.0),
    ([1, 1, 0, 0], 4987.0, -16675.0),
    ([2, -1, 1, 0], 4036.0, -12831.0),
    ([2, 0, 2, 0], 3994.0, -10445.0),
    ([4, 0, 0, 0], 3861.0, -11650.0),
    ([2, 0, -3, 0], 3665.0, 14403.0),
    ([0, 1, -2, 0], -2689.0, -7003.0),
    ([2, 0, -1, 2], -2602.0, 0.0),
    ([2, -1, -2, 0], 2390.0, 10056.0),
    ([1, 0, 1, 0], -2348.0, 6322.0),
    ([2, -2, 0, 0], 2236.0, -9884.0),
    ([0, 1, 2, 0], -2120.0, 5751.0),
    ([0, 2, 0, 0], -2069.0, 0.0),
    ([2, -2, -1, 0], 2048.0, -4950.0),
    ([2, 0, 1, -2], -1773.0, 4130.0),
    ([2, 0, 0, 2], -1595.0, 0.0),
    ([4, -1, -1, 0], 1215.0, -3958.0),
    ([0, 0, 2, 2], -1110.0, 0.0),
    ([3, 0, -1, 0], -892.0, 3258.0),
    ([2, 1, 1, 0], -810.0, 2616.0),
    ([4, -1, -2, 0], 759.0, -1897.0),
    ([0, 2, -1, 0], -713.0, -2117.0),
    ([2, 2, -1, 0], -700.0, 2354.0),
    ([2, 1, -2, 0], 691.0, 0.0),
    ([2, -1, 0, -2], 596.0, 0.0),
    ([4, 0, 1, 0], 549.0, -1423.0),
    ([0, 0, 4, 0], 537.0, -1117.0),
    ([4, -1, 0, 0], 520.0, -1571.0),
    ([1, 0, -2, 0], -487.0, -1739.0),
    ([2, 1, 0, -2], -399.0, 0.0),
    ([0, 0, 2, -2], -381.0, -4421.0),
    ([1, 1, 1, 0], 351.0, 0.0),
    ([3, 0, -2, 0], -340.0, 0.0),
    ([4, 0, -3, 0], 330.0, 0.0),
    ([2, -1, 2, 0], 327.0, 0.0),
    ([0, 2, 1, 0], -323.0, 1165.0),
    ([1, 1, -1, 0], 299.0, 0.0),
    ([2, 0, 3, 0], 294.0, 0.0),
    ([2, 0, -1, -2], 0.0, 8752.0),
];
pub(super) const MOON_LATITUDE: [([i8; 4], f64); 60] = [
    ([0, 0, 0, 1], 5128122.0),
    ([0, 0, 1, 1], 280602.0),
    ([0, 0, 1, -1], 277693.0),
    ([2, 0, 0, -1], 173237.0),
    ([2, 0, -1, 1], 55413.0),
    ([2, 0, -1, -1], 46271.0),
    ([2, 0, 0, 1], 32573.0),
    ([0, 0, 2, 1], 17198.0),
    ([2, 0, 1, -1], 9266.0),
    ([0, 0, 2, -1], 8822.0),
    ([2, -1, 0, -1], 8216.0),
    ([2, 0, -2, -1], 4324.0),
    ([2, 0, 1, 1], 4200.0),
    ([2, 1, 0, -1], -3359.0),
    ([2, -1, -1, 1], 2463.0),
    ([2, -1, 0, 1], 2211.0),
    ([2, -1, -1, -1], 2065.0),
    ([0, 1, -1, -1], -1870.0),
    ([4, 0, -1, -1], 1828.0),
    ([0, 1, 0, 1], -1794.0),
    ([0, 0, 0, 3], -1749.0),
    ([0, 1, -1, 1], -1565.0),
    ([1, 0, 0, 1], -1491.0),
    ([0, 1, 1, 1], -1475.0),
    ([0, 1, 1, -1], -1410.0),
    ([0, 1, 0, -1], -1344.0),
    ([1, 0, 0, -1], -1335.0),
    ([0, 0, 3, 1], 1107.0),
    ([4, 0, 0, -1], 1021.0),
    ([4, 0, -1, 1], 833.0),
    ([0, 0, 1, -3], 777.0),
    ([4, 0, -2, 1], 671.0),
    ([2, 0, 0, -3], 607.0),
    ([2, 0, 2, -1], 596.0),
    ([2, -1, 1, -1], 491.0),
    ([2, 0, -2, 1], -451.0),
    ([0, 0, 3, -1], 439.0),
    ([2, 0, 2, 1], 422.0),
    ([2, 0, -3, -1], 421.0),
    ([2, 1, -1, 1], -366.0),
    ([2, 1, 0, 1], -351.0),
    ([4, 0, 0, 1], 331.0),
    ([2, -1, 1, 1], 315.0),
    ([2, -2, 0, -1], 302.0),
    ([0, 0, 1, 3], -283.0),
    ([2, 1, 1, -1], -229.0),
    ([1, 1, 0, -1], 223.0),
    ([1, 1, 0, 1], 223.0),
    ([0, 1, -2, -1], -220.0),
    ([2, 1, -1, -1], -220.0),
    ([1, 0, 1, 1], -185.0),
    ([2, -1, -2, -1], 181.0),
    ([0, 1, 2, 1], -177.0),
    ([4, 0, -2, -1], 176.0),
    ([4, -1, -1, -1], 166.0),
    ([1, 0, 1, -1], -164.0),
    ([4, 0, 1, -1], 132.0),
    ([1, 0, -1, -1], -119.0),
    ([4, -1, 0, -1], 115.0),
    ([2, -2, 0, 1], 107.0),
];
// END GENERATED moon_meeus47
}

/// The multiplier rows of Meeus tables 47.A and 47.B, for the compile-time range check.
const fn meeus_multipliers() -> [[i8; 4]; 120] {
    let mut out = [[0; 4]; 120];
    let mut i = 0;
    while i < 60 {
        out[i] = meeus47::MOON_LONGITUDE_DISTANCE[i].0;
        out[60 + i] = meeus47::MOON_LATITUDE[i].0;
        i += 1;
    }
    out
}
const _: () = assert!(max_multiple(&meeus_multipliers()) <= MAX_MULTIPLE);

/// Degrees-polynomial c0 + c1 t + c2 t^2 + c3 t^3 + c4 t^4, returned in radians.
fn poly_deg(c: [f64; 5], t: f64) -> f64 {
    (c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * c[4])))).to_radians()
}

/// Meeus ch. 47 Moon in the mean ecliptic and equinox of date, metres, for Julian centuries
/// TDB `t`.
fn high_series_ecliptic_of_date_m(t: f64) -> Vector3<f64> {
    // Meeus eqs. 47.1-47.6.
    let lp = poly_deg(
        [
            218.316_447_7,
            481_267.881_234_21,
            -0.001_578_6,
            1.0 / 538_841.0,
            -1.0 / 65_194_000.0,
        ],
        t,
    );
    let d = poly_deg(
        [
            297.850_192_1,
            445_267.111_403_4,
            -0.001_881_9,
            1.0 / 545_868.0,
            -1.0 / 113_065_000.0,
        ],
        t,
    );
    let m = poly_deg(
        [
            357.529_109_2,
            35_999.050_290_9,
            -0.000_153_6,
            1.0 / 24_490_000.0,
            0.0,
        ],
        t,
    );
    let mp = poly_deg(
        [
            134.963_396_4,
            477_198.867_505_5,
            0.008_741_4,
            1.0 / 69_699.0,
            -1.0 / 14_712_000.0,
        ],
        t,
    );
    let f = poly_deg(
        [
            93.272_095_0,
            483_202.017_523_3,
            -0.003_653_9,
            -1.0 / 3_526_000.0,
            1.0 / 863_310_000.0,
        ],
        t,
    );
    let a1 = (119.75 + 131.849 * t).to_radians();
    let a2 = (53.09 + 479_264.290 * t).to_radians();
    let a3 = (313.45 + 481_266.484 * t).to_radians();
    let e = 1.0 - 0.002_516 * t - 0.000_007_4 * t * t;
    let args = MultipleAngles::new(&[d, m, mp, f]);
    let eccentricity_factor = |mult_m: i8| match mult_m.unsigned_abs() {
        0 => 1.0,
        1 => e,
        _ => e * e,
    };
    let (mut sum_l, mut sum_r, mut sum_b) = (0.0, 0.0, 0.0);
    for (k, cl, cr) in meeus47::MOON_LONGITUDE_DISTANCE.iter().rev() {
        let (s, c) = args.sin_cos(k);
        let ef = eccentricity_factor(k[1]);
        sum_l += cl * ef * s;
        sum_r += cr * ef * c;
    }
    for (k, cb) in meeus47::MOON_LATITUDE.iter().rev() {
        sum_b += cb * eccentricity_factor(k[1]) * args.sin_cos(k).0;
    }
    // Additive terms (Venus, Jupiter, flattening of the Earth), Meeus p. 338.
    sum_l += 3_958.0 * a1.sin() + 1_962.0 * (lp - f).sin() + 318.0 * a2.sin();
    sum_b += -2_235.0 * lp.sin()
        + 382.0 * a3.sin()
        + 175.0 * (a1 - f).sin()
        + 175.0 * (a1 + f).sin()
        + 127.0 * (lp - mp).sin()
        - 115.0 * (lp + mp).sin();
    let lambda = lp + (sum_l * 1e-6).to_radians();
    let beta = (sum_b * 1e-6).to_radians();
    let r_m = 385_000_560.0 + sum_r;
    let (sl, cl) = lambda.sin_cos();
    let (sb, cb) = beta.sin_cos();
    Vector3::new(cb * cl, cb * sl, sb) * r_m
}

/// High-precision Moon (Meeus 1998 ch. 47, truncated ELP-2000/82), GCRF, m. Geometric (no
/// light time, no aberration). See the module documentation for the accuracy.
pub fn position_high(t: Epoch) -> Vector3<f64> {
    let ecliptic = high_series_ecliptic_of_date_m(t.tdb_centuries());
    let tt = t.tt_centuries();
    gcrf_to_mod(tt).transpose() * (rot1(-mean_obliquity_iau2006(tt)) * ecliptic)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meeus_example_47a() {
        // Meeus (1998) Example 47.a: 1992-04-12 0h TD (JDE 2448724.5): lambda = 133.162655 deg,
        // beta = -3.229126 deg, distance 368409.7 km (mean ecliptic and equinox of date).
        // Tolerances at Meeus's printed precision.
        let t = (2_448_724.5 - 2_451_545.0) / 36_525.0;
        let r = high_series_ecliptic_of_date_m(t);
        let lambda = r.y.atan2(r.x).to_degrees().rem_euclid(360.0);
        let beta = (r.z / r.norm()).asin().to_degrees();
        assert!((lambda - 133.162_655).abs() < 1e-6, "{lambda}");
        assert!((beta - -3.229_126).abs() < 1e-6, "{beta}");
        assert!((r.norm() - 368_409.7e3).abs() < 100.0, "{}", r.norm());
    }

    #[test]
    fn vallado_example_5_3() {
        // Vallado (2013) Example 5-3: 1994-04-28 00:00 TDB (T_TDB = (2449470.5 - 2451545) /
        // 36525), Algorithm 31: r_MOD = (-134240.626, -311571.590, -126693.785) km.
        // Tolerance 1 m: Vallado prints metres.
        let r = almanac_series_mod_m((2_449_470.5 - 2_451_545.0) / 36_525.0);
        let expected = Vector3::new(-134_240.626e3, -311_571.590e3, -126_693.785e3);
        assert!((r - expected).amax() < 1.0, "{r:?}");
        // Through the public function (TDB - UTC = 60.184 s + 1 ms periodic: ~1 m of motion)
        // and the MOD -> GCRF -> MOD round trip.
        let t = Epoch::from_utc_iso("1994-04-27T23:58:59.816Z").expect("valid");
        let r_mod = gcrf_to_mod(t.tt_centuries()) * position_almanac(t);
        assert!((r_mod - expected).amax() < 5.0, "{r_mod:?}");
        // Our two better series lie within the Almanac series' stated 0.3 deg / 0.2 Earth
        // radii of it (they are 0.11 deg from it here, and within 4' of DE421 themselves).
        for r in [position_low(t), position_high(t)] {
            let r_mod = gcrf_to_mod(t.tt_centuries()) * r;
            assert!(r_mod.angle(&expected) < 0.3_f64.to_radians(), "{r_mod:?}");
            assert!(
                (r_mod.norm() - expected.norm()).abs() < 0.2 * 6_378.137e3,
                "{r_mod:?}"
            );
        }
    }
}
