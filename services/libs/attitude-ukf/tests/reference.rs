//! The reference-vector function against the astro models it composes, evaluated a second
//! way: the field from IGRF's geodetic NED output rotated by hand to ECI, the Sun direction
//! from the Sun's position, and the eclipse geometry.

use astro::frames::{self, EarthOrientation};
use astro::igrf::Igrf;
use astro::time::Epoch;
use attitude_ukf::reference::ReferenceModel;
use nalgebra::{Matrix3, Vector3};

fn epoch() -> Epoch {
    Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid epoch")
}

#[test]
fn field_matches_igrf_ned_rotated_by_hand_and_sun_is_seen_from_the_spacecraft() {
    let eop = EarthOrientation {
        ut1_utc_s: 0.05,
        xp_rad: 0.0,
        yp_rad: 0.0,
    };
    let model = ReferenceModel::new(13, eop).expect("igrf");
    let igrf = Igrf::new(13).expect("igrf");
    let t = epoch();
    for r_eci in [
        Vector3::new(6_971_000.0, 0.0, 0.0),
        Vector3::new(-1_000_000.0, 3_000_000.0, 6_200_000.0),
        Vector3::new(2_000_000.0, -4_000_000.0, -5_300_000.0),
    ] {
        let refs = model.evaluate(t, &r_eci).expect("evaluate");
        // Second way: geodetic position, NED field, NED -> ECEF by the local-level axes,
        // ECEF -> ECI by the transpose of the frame matrix.
        let m = frames::gcrf_to_itrf(t, &eop);
        let (lat, lon, alt) = frames::ecef_to_geodetic(&(m * r_eci));
        let ned = igrf.field_ned_geodetic(t, lat, lon, alt).expect("igrf");
        let (sl, cl) = lat.sin_cos();
        let (so, co) = lon.sin_cos();
        let north = Vector3::new(-sl * co, -sl * so, cl);
        let east = Vector3::new(-so, co, 0.0);
        let down = Vector3::new(-cl * co, -cl * so, -sl);
        let ecef = Matrix3::from_columns(&[north, east, down]) * ned;
        let expected = m.transpose() * ecef;
        // Same model, two evaluation paths: agreement to 1e-6 nT on ~30 000 nT (rounding of
        // the geodetic conversion and of two rotations).
        assert!(
            (refs.field_eci_nt - expected).norm() < 1e-6,
            "{} nT",
            (refs.field_eci_nt - expected).norm()
        );
        // 600 km: the field magnitude is 18 000 - 50 000 nT everywhere.
        assert!((18_000.0..50_000.0).contains(&refs.field_eci_nt.norm()));
        let sun = astro::sun::position_low(t);
        assert!((refs.sun_eci_unit - (sun - r_eci).normalize()).norm() < 1e-15);
    }
}

#[test]
fn behind_the_earth_is_eclipse_and_bad_positions_are_refused() {
    let model = ReferenceModel::new(13, EarthOrientation::default()).expect("igrf");
    let t = epoch();
    let sun_dir = astro::sun::position_low(t).normalize();
    let lit = model
        .evaluate(t, &(sun_dir * 6_971_000.0))
        .expect("evaluate");
    let dark = model
        .evaluate(t, &(-sun_dir * 6_971_000.0))
        .expect("evaluate");
    assert_eq!(lit.lit_fraction, 1.0);
    assert_eq!(dark.lit_fraction, 0.0);
    assert!(
        model
            .evaluate(t, &Vector3::new(f64::NAN, 0.0, 7e6))
            .is_err()
    );
}
