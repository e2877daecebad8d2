//! Time, frames, Sun and Moon against independent implementations, through committed vectors.
//!
//! `testdata/core_ephemeris_frames.csv` was written by `scripts/gen_core_vectors.py vectors`
//! with skyfield 1.55, skyfield-data 7.0.0 (JPL DE421) and numpy 2.4.6 (the versions are in
//! the file's header): 120 epochs spread over 2000-2035 with, for each, skyfield's TT,
//! TDB - TT and UT1-UTC, the geometric geocentric Sun and Moon (DE421, ICRF axes), its
//! GCRS -> ITRS rotation (IAU 2006/2000A, GAST) without and with polar motion
//! (finals2000A.all from skyfield-data), and its IAU 2000B nutation angles.

use astro::constants::{ARCSEC_TO_RAD, AU_M};
use astro::frames::{EarthOrientation, FrameCache, gcrf_to_itrf, nutation_iau2000b};
use astro::time::Epoch;
use astro::{moon, sun};
use nalgebra::{Matrix3, Vector3};

struct Row {
    utc: String,
    ut1_utc_s: f64,
    tt_jd: f64,
    tdb_minus_tt_s: f64,
    sun_m: Vector3<f64>,
    moon_m: Vector3<f64>,
    gcrs_to_itrs: Matrix3<f64>,
    dpsi: f64,
    deps: f64,
    xp_rad: f64,
    yp_rad: f64,
    gcrs_to_itrs_with_polar_motion: Matrix3<f64>,
}

fn rows() -> Vec<Row> {
    let text = include_str!("../testdata/core_ephemeris_frames.csv");
    let mut out = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("utc,"))
    {
        let mut fields = line.split(',');
        let utc = fields.next().expect("utc column").to_string();
        let v: Vec<f64> = fields.map(|f| f.parse().expect("number")).collect();
        assert_eq!(v.len(), 31, "{line}");
        out.push(Row {
            utc,
            ut1_utc_s: v[0],
            tt_jd: v[1],
            tdb_minus_tt_s: v[2],
            sun_m: Vector3::new(v[3], v[4], v[5]),
            moon_m: Vector3::new(v[6], v[7], v[8]),
            gcrs_to_itrs: Matrix3::from_row_slice(&v[9..18]),
            dpsi: v[18],
            deps: v[19],
            xp_rad: v[20] * ARCSEC_TO_RAD,
            yp_rad: v[21] * ARCSEC_TO_RAD,
            gcrs_to_itrs_with_polar_motion: Matrix3::from_row_slice(&v[22..31]),
        });
    }
    assert!(out.len() >= 100, "only {} rows", out.len());
    out
}

fn epoch(r: &Row) -> Epoch {
    Epoch::from_utc_iso(&r.utc).expect("valid UTC in the vectors")
}

/// Rotation angle between two rotation matrices, radians (well conditioned near zero).
fn rotation_angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let d = a.transpose() * b;
    let s = Vector3::new(
        d[(2, 1)] - d[(1, 2)],
        d[(0, 2)] - d[(2, 0)],
        d[(1, 0)] - d[(0, 1)],
    );
    (s.norm() / 2.0).asin()
}

#[test]
fn utc_to_tt_matches_skyfield() {
    // Exercises the leap-second table and the TT - TAI offset over 2000-2035. Tolerance
    // 1e-4 s: two ulps of a Julian date near 2.45e6 (40 us each).
    for r in rows() {
        let dt_s = (epoch(&r).jd_tt() - r.tt_jd) * 86_400.0;
        assert!(dt_s.abs() < 1e-4, "{}: {dt_s} s", r.utc);
    }
}

#[test]
fn tdb_minus_tt_matches_skyfield() {
    // The same published formula (USNO Circular 179 eq. 2.6) in both: agreement to the
    // rounding of the time argument (TT centuries to ~1e-16 relative: < 1 ns). Tolerance 1 ns.
    let mut worst: f64 = 0.0;
    for r in rows() {
        worst = worst.max((epoch(&r).tdb_minus_tt_s() - r.tdb_minus_tt_s).abs());
    }
    eprintln!("TDB - TT vs skyfield: {:.2e} s", worst);
    assert!(worst < 1e-9, "{worst} s");
}

#[test]
fn nutation_2000b_matches_skyfield() {
    // Same series (IAU 2000B), same linear arguments: agreement to rounding. Tolerance
    // 1e-12 rad = 0.2 uas.
    for r in rows() {
        let (dpsi, deps) = nutation_iau2000b(epoch(&r).tt_centuries());
        assert!(
            (dpsi - r.dpsi).abs() < 1e-12,
            "{}: dpsi {}",
            r.utc,
            dpsi - r.dpsi
        );
        assert!(
            (deps - r.deps).abs() < 1e-12,
            "{}: deps {}",
            r.utc,
            deps - r.deps
        );
    }
}

#[test]
fn gcrf_to_itrf_matches_skyfield() {
    // Requirement: 0.5". Expected difference: IAU 2000B vs the IAU 2000A nutation skyfield
    // uses, < 1 mas over 1995-2050 (IERS Conventions 2010 sec. 5.5.1), plus the neglected
    // equation-of-the-equinoxes terms (< 5 uas). Asserted: 2 mas, 250 times tighter than the
    // requirement. The cached path must agree to the same bound (its own error < 0.1 mas).
    let mut worst_full: f64 = 0.0;
    let mut worst_cached: f64 = 0.0;
    for r in rows() {
        let t = epoch(&r);
        let eop = EarthOrientation {
            ut1_utc_s: r.ut1_utc_s,
            ..EarthOrientation::default()
        };
        worst_full = worst_full.max(rotation_angle(&gcrf_to_itrf(t, &eop), &r.gcrs_to_itrs));
        // Cache centred 5 h before t: exercises the interpolation, not just its centre.
        let cache = FrameCache::new(t.plus_seconds(-5.0 * 3_600.0), eop);
        worst_cached = worst_cached.max(rotation_angle(&cache.gcrf_to_itrf(t), &r.gcrs_to_itrs));
    }
    let mas = |x: f64| x / ARCSEC_TO_RAD * 1e3;
    eprintln!(
        "GCRF->ITRF vs skyfield: full {:.3} mas, cached {:.3} mas",
        mas(worst_full),
        mas(worst_cached)
    );
    assert!(
        worst_full < 2e-3 * ARCSEC_TO_RAD,
        "full: {} mas",
        mas(worst_full)
    );
    assert!(
        worst_cached < 2e-3 * ARCSEC_TO_RAD,
        "cached: {} mas",
        mas(worst_cached)
    );
}

#[test]
fn gcrf_to_itrf_with_polar_motion_matches_skyfield() {
    // As above, with skyfield's polar motion (finals2000A.all, up to 0.5" = 15 m at the
    // surface) applied by both: checks the W = R1(-yp) R2(-xp) R3(s') convention at 120
    // epochs. Same 2 mas bound (s' differs by < 0.01 uas: skyfield uses TDB, we use TT).
    let mut worst: f64 = 0.0;
    for r in rows() {
        let eop = EarthOrientation {
            ut1_utc_s: r.ut1_utc_s,
            xp_rad: r.xp_rad,
            yp_rad: r.yp_rad,
        };
        let m = gcrf_to_itrf(epoch(&r), &eop);
        worst = worst.max(rotation_angle(&m, &r.gcrs_to_itrs_with_polar_motion));
    }
    let mas = worst / ARCSEC_TO_RAD * 1e3;
    eprintln!("GCRF->ITRF with polar motion vs skyfield: {mas:.3} mas");
    assert!(worst < 2e-3 * ARCSEC_TO_RAD, "{mas} mas");
}

/// Largest direction error (arcsec) and distance error (m) of `f` against `truth` over the rows.
fn worst_errors(
    rows: &[Row],
    f: fn(Epoch) -> Vector3<f64>,
    truth: fn(&Row) -> Vector3<f64>,
) -> (f64, f64) {
    let mut worst_angle: f64 = 0.0;
    let mut worst_distance: f64 = 0.0;
    for r in rows {
        let ours = f(epoch(r));
        let theirs = truth(r);
        worst_angle = worst_angle.max(ours.angle(&theirs) / ARCSEC_TO_RAD);
        worst_distance = worst_distance.max((ours.norm() - theirs.norm()).abs());
    }
    (worst_angle, worst_distance)
}

#[test]
fn sun_against_de421() {
    let rows = rows();
    let (low_angle, low_dist) = worst_errors(&rows, sun::position_low, |r| r.sun_m);
    let (high_angle, high_dist) = worst_errors(&rows, sun::position_high, |r| r.sun_m);
    eprintln!(
        "Sun vs DE421: low {low_angle:.2}\" {:.0} km, high {high_angle:.3}\" {:.1} km",
        low_dist / 1e3,
        high_dist / 1e3
    );
    // Issue requirement: low within 1 arcmin, high within 10 arcsec; sun.rs promises 2" for
    // the high series, which is what is asserted.
    assert!(low_angle < 60.0, "low Sun {low_angle}\"");
    assert!(high_angle < 2.0, "high Sun {high_angle}\"");
    // Distance, as promised in sun.rs: the low series' three-term radius omits the Earth's
    // wobble about the Earth-Moon barycentre (3.1e-5 AU) and the planetary perturbations
    // (~3e-5 AU): 1e-4 AU. VSOP87 truncated at 5e-8 AU per term: 1e-6 AU.
    assert!(low_dist < 1e-4 * AU_M, "low Sun distance {low_dist} m");
    assert!(high_dist < 1e-6 * AU_M, "high Sun distance {high_dist} m");
}

#[test]
fn moon_against_de421() {
    let rows = rows();
    let (low_angle, low_dist) = worst_errors(&rows, moon::position_low, |r| r.moon_m);
    let (high_angle, high_dist) = worst_errors(&rows, moon::position_high, |r| r.moon_m);
    let (almanac_angle, almanac_dist) = worst_errors(&rows, moon::position_almanac, |r| r.moon_m);
    eprintln!(
        "Moon vs DE421: almanac {:.3} deg {:.0} km",
        almanac_angle / 3_600.0,
        almanac_dist / 1e3
    );
    // The Almanac's stated accuracy: 0.3 deg (longitude; latitude 0.2 deg) and 0.2 Earth radii.
    assert!(
        almanac_angle < 0.3 * 3_600.0,
        "almanac Moon {almanac_angle}\""
    );
    assert!(
        almanac_dist < 0.2 * 6_378.137e3,
        "almanac Moon distance {almanac_dist} m"
    );
    eprintln!(
        "Moon vs DE421: low {:.2}' {:.0} km, high {high_angle:.2}\" {:.2} km",
        low_angle / 60.0,
        low_dist / 1e3,
        high_dist / 1e3
    );
    // The promises stated in moon.rs: low 6' and 500 km, high 15" and 15 km.
    assert!(low_angle < 6.0 * 60.0, "low Moon {low_angle}\"");
    assert!(low_dist < 500e3, "low Moon distance {low_dist} m");
    assert!(high_angle < 15.0, "high Moon {high_angle}\"");
    assert!(high_dist < 15e3, "high Moon distance {high_dist} m");
}
