//! Sensor models: seeded statistical checks of each noise model, and the validity rules.
//!
//! Statistical bounds: for N independent samples of sigma, the sample mean has standard error
//! sigma / sqrt(N) and the sample standard deviation about sigma / sqrt(2 N); every check
//! allows 4 such standard errors (a false alarm probability of about 6e-5 per check), except
//! where stated. The seeds are fixed, so the tests are deterministic.

use astro::constants::AU_M;
use astro::time::Epoch;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use sim::Scenario;
use sim::rng::{GaussMarkov, NoiseStream, StreamId};
use sim::sensors::albedo::{EARTH_MEAN_RADIUS_M, albedo_irradiance_ratio};
use sim::sensors::{
    GpsReceiver, GpsState, Magnetometer, StarTracker, StarTrackerId, StarTrackerScene,
    StarTrackerStatus, SunSensorScene, SunSensors,
};

const ARCSEC: f64 = core::f64::consts::PI / (180.0 * 3600.0);

fn seam() -> Scenario {
    Scenario::default_seam().expect("default scenario is valid")
}

fn epoch() -> Epoch {
    Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid time")
}

fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

/// Asserts mean and sd of `x` against `mean` and `sigma` within 4 standard errors.
fn assert_normal_stats(what: &str, x: &[f64], mean: f64, sigma: f64) {
    let n = x.len() as f64;
    let (m, s) = mean_sd(x);
    let mean_bound = 4.0 * sigma / n.sqrt();
    let sd_bound = 4.0 * sigma / (2.0 * n).sqrt();
    assert!(
        (m - mean).abs() < mean_bound,
        "{what}: mean {m} vs {mean} (bound {mean_bound})"
    );
    assert!(
        (s - sigma).abs() < sd_bound,
        "{what}: sd {s} vs {sigma} (bound {sd_bound})"
    );
}

#[test]
fn noise_streams_are_reproducible_and_independent() {
    let draw = |id| {
        let mut s = NoiseStream::new(7, id);
        [
            s.standard_normal(),
            s.standard_normal(),
            s.standard_normal(),
        ]
    };
    assert_eq!(draw(StreamId::Magnetometer), draw(StreamId::Magnetometer));
    assert_ne!(draw(StreamId::Magnetometer), draw(StreamId::Gps));
    let mut other_seed = NoiseStream::new(8, StreamId::Magnetometer);
    assert_ne!(
        draw(StreamId::Magnetometer)[0],
        other_seed.standard_normal()
    );
}

// ----------------------------------------------------------------------------- magnetometer

/// N = 20000: mean bound 4 * 75 / sqrt(20000) = 2.1 nT, sd bound 1.5 nT. The 1.95 nT
/// quantisation adds lsb^2 / 12 = 0.32 nT^2 to the 5625 nT^2 variance (0.002 nT on the sd),
/// far inside the bound.
#[test]
fn magnetometer_noise_and_bias_have_configured_statistics() {
    let cfg = seam().sensors.magnetometer;
    let mut mag = Magnetometer::new(&cfg, 11);
    let truth = Vector3::new(21_000.0, -4_000.0, 38_000.0);
    let n = 20_000;
    let mut err: [Vec<f64>; 3] = Default::default();
    for k in 0..n {
        let f = mag.sample(epoch().plus_seconds(k as f64), &truth);
        for i in 0..3 {
            // Every reading is a whole number of ADC steps.
            let steps = f.b_body_nt[i] / cfg.lsb_nt;
            assert!(
                (steps - steps.round()).abs() < 1e-9,
                "not quantised: {}",
                f.b_body_nt[i]
            );
            err[i].push(f.b_body_nt[i] - truth[i]);
        }
        assert_eq!(f.saturated, [false; 3]);
    }
    for (i, axis_err) in err.iter().enumerate() {
        assert_normal_stats(
            &format!("mag axis {i}"),
            axis_err,
            cfg.bias_nt[i],
            cfg.noise_sigma_nt,
        );
    }
}

#[test]
fn magnetometer_saturates_at_its_range() {
    let cfg = seam().sensors.magnetometer;
    assert_eq!(cfg.range_nt, 64_000.0);
    let mut mag = Magnetometer::new(&cfg, 3);
    let f = mag.sample(epoch(), &Vector3::new(70_000.0, -90_000.0, 1_000.0));
    assert_eq!(f.b_body_nt[0], 64_000.0);
    assert_eq!(f.b_body_nt[1], -64_000.0);
    assert_eq!(f.saturated, [true, true, false]);
    // Far from the range, noise + bias stays well inside 10 sigma.
    assert!((f.b_body_nt[2] - 1_000.0 - cfg.bias_nt[2]).abs() < 10.0 * cfg.noise_sigma_nt);
}

// ----------------------------------------------------------------------------- sun sensors

fn sun_scene(sun_dir_body: Vector3<f64>, lit_fraction: f64) -> SunSensorScene {
    // Attitude identity: body axes = GCRF. Satellite at 600 km on -Y, so that the +X face,
    // which the tests illuminate, does not see the Earth.
    let q = UnitQuaternion::identity();
    let r_sat = Vector3::new(0.0, -(EARTH_MEAN_RADIUS_M + 600e3), 0.0);
    SunSensorScene {
        q_body_from_eci: q,
        r_sat_eci_m: r_sat,
        r_sun_eci_m: r_sat + sun_dir_body.normalize() * AU_M,
        lit_fraction,
    }
}

#[test]
fn sun_sensor_cosine_law_and_eclipse() {
    let mut cfg = seam().sensors.sun;
    cfg.albedo = 0.0;
    let css = SunSensors::new(&cfg, 1);
    // Sun at 60 deg from +X (in the XZ plane): +X reads I_max cos 60, +Z reads I_max cos 30,
    // faces turned away read 0. At exactly 1 AU from the Sun, (AU/d)^2 = 1.
    let s = Vector3::new(60f64.to_radians().cos(), 0.0, 60f64.to_radians().sin());
    let ideal = css.ideal_currents_ma(&sun_scene(s, 1.0));
    let names: Vec<&str> = cfg.faces.iter().map(|f| f.name.as_str()).collect();
    for (k, name) in names.iter().enumerate() {
        let expected = match *name {
            "+X body" | "+X wing" => 0.5,
            "+Z body" => 30f64.to_radians().cos(),
            _ => 0.0,
        } * cfg.i_max_ma;
        // 1e-12 mA: round-off only (the model is closed-form here).
        assert!(
            (ideal[k] - expected).abs() < 1e-12,
            "{name}: {} vs {expected}",
            ideal[k]
        );
    }
    // Half the disc hidden: half the current. Umbra: nothing.
    let half = css.ideal_currents_ma(&sun_scene(s, 0.5));
    assert!((half[0] - 0.25 * cfg.i_max_ma).abs() < 1e-12);
    let umbra = css.ideal_currents_ma(&sun_scene(s, 0.0));
    assert!(umbra.iter().all(|&i| i == 0.0));
}

/// Over the sub-solar point at 600 km (Sun at the zenith, body axes = GCRF, satellite on +Z):
/// the nadir-facing -Z sensor sees only albedo, I_max x 0.828992 a (the exact integral of
/// `albedo_in_low_orbit_is_bounded_and_dark_over_the_night_side`, 0.2 %), the zenith-facing
/// +Z sensor only the direct Sun, and the side faces about the limb's albedo, less than the
/// nadir face's.
#[test]
fn sun_sensors_add_earth_albedo_to_the_cosine_law() {
    let cfg = seam().sensors.sun;
    let css = SunSensors::new(&cfg, 1);
    let r_sat = Vector3::new(0.0, 0.0, EARTH_MEAN_RADIUS_M + 600e3);
    let scene = SunSensorScene {
        q_body_from_eci: UnitQuaternion::identity(),
        r_sat_eci_m: r_sat,
        r_sun_eci_m: r_sat + Vector3::z() * AU_M,
        lit_fraction: 1.0,
    };
    let ideal = css.ideal_currents_ma(&scene);
    let index = |name: &str| cfg.faces.iter().position(|f| f.name == name).expect("face");
    let nadir = ideal[index("-Z body")];
    let expected = cfg.i_max_ma * 0.828_992 * cfg.albedo;
    assert!(
        (nadir / expected - 1.0).abs() < 2e-3,
        "{nadir} vs {expected}"
    );
    assert!((ideal[index("+Z body")] - cfg.i_max_ma).abs() < 1e-12);
    let side = ideal[index("+X body")];
    assert!(side > 0.0 && side < nadir, "{side}");
}

/// N = 20000 on the fully lit +X face: mean bound 4 * 0.005 / sqrt(20000) = 1.4e-4 mA,
/// sd bound 1.0e-4 mA; the 3.7e-4 mA ADC step adds lsb^2/12 = 1.1e-8 mA^2 to the 2.5e-5 mA^2
/// variance (2.2e-7 mA on the sd).
#[test]
fn sun_sensor_noise_and_bias_have_configured_statistics() {
    let mut cfg = seam().sensors.sun;
    cfg.albedo = 0.0;
    let mut css = SunSensors::new(&cfg, 5);
    let scene = sun_scene(Vector3::x(), 1.0);
    let ideal = css.ideal_currents_ma(&scene)[0];
    let n = 20_000;
    let mut err = Vec::with_capacity(n);
    for k in 0..n {
        let f = css.sample(epoch().plus_seconds(k as f64), &scene);
        err.push(f.currents_a[0] * 1e3 - ideal);
    }
    assert_normal_stats("css +X", &err, cfg.bias_ma, cfg.noise_sigma_ma);

    // In umbra (no albedo) a lit face shows only dark current and noise: below bias + 6 sigma.
    let dark = css.sample(epoch(), &sun_scene(Vector3::x(), 0.0));
    let limit_a = (cfg.bias_ma + 6.0 * cfg.noise_sigma_ma) * 1e-3;
    assert!(
        dark.currents_a.iter().all(|&i| (0.0..limit_a).contains(&i)),
        "{dark:?}"
    );
}

/// Far from the Earth the uniform-albedo Lambertian sphere at full phase gives the flux
/// (2/3) a E (R / d)^2 (a Lambert sphere's geometric albedo is 2/3 of its Bond albedo:
/// Russell 1916, ApJ 43, 173); at d = 1e4 R the finite distance adds 7.5e-5 relative. The
/// 16 x 32 cell quadrature must match it to 1 % (its error there is +0.45 %).
#[test]
fn albedo_matches_the_lambert_sphere_far_field() {
    let a = 0.3;
    let d = 1e4 * EARTH_MEAN_RADIUS_M;
    let r_sat = Vector3::new(d, 0.0, 0.0);
    let sun_hat = Vector3::x(); // the Sun behind the satellite: full phase
    let faces = [-Vector3::x(), Vector3::x(), Vector3::y()];
    let e = albedo_irradiance_ratio(&r_sat, &sun_hat, &faces, a);
    let expected = 2.0 / 3.0 * a * (EARTH_MEAN_RADIUS_M / d).powi(2);
    assert!(
        (e[0] / expected - 1.0).abs() < 0.01,
        "{} vs {expected}",
        e[0]
    );
    assert_eq!(
        e[1], 0.0,
        "a face turned away from the Earth sees no albedo"
    );
    // An edge-on face sees half the disc at incidence cosines below sin(disc radius) = R / d.
    assert!(
        e[2] > 0.0 && e[2] < 1.01 * (EARTH_MEAN_RADIUS_M / d) * e[0],
        "{}",
        e[2]
    );
}

/// At 600 km over the sub-solar point, for a nadir face: below the view-factor bound
/// a (R/r)^2 (plate facing a sphere of uniform radiance a E / pi; Howell, "A Catalog of
/// Radiation Heat Transfer Configuration Factors", C-62), and within 0.2 % of 0.828992 a, the
/// axisymmetric 1-D form of the same integral, E/a = 2 int_0^asin(R/r) cos(theta_in(eta))
/// cos(eta) sin(eta) d eta, evaluated by scipy.integrate.quad (scipy 1.x, epsrel 1e-12).
/// Over the anti-solar point it is exactly 0 (the whole visible cap is in night).
#[test]
fn albedo_in_low_orbit_is_bounded_and_dark_over_the_night_side() {
    let a = 0.3;
    let r = EARTH_MEAN_RADIUS_M + 600e3;
    let r_sat = Vector3::new(0.0, 0.0, r);
    let nadir = [-Vector3::z()];
    let view_factor = (EARTH_MEAN_RADIUS_M / r).powi(2);
    let day = albedo_irradiance_ratio(&r_sat, &Vector3::z(), &nadir, a)[0];
    assert!(day < a * view_factor, "{day}");
    assert!((day / (0.828_992 * a) - 1.0).abs() < 2e-3, "{day}");
    let night = albedo_irradiance_ratio(&r_sat, &-Vector3::z(), &nadir, a)[0];
    assert_eq!(night, 0.0);
}

// ----------------------------------------------------------------------------- star trackers

fn q_from_wxyz(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// Scene for `tracker` with its boresight pointing along `bore_eci` (and the body rate `w`):
/// satellite at 600 km on +Z (so a +Z boresight looks at the zenith), Sun and Moon far along
/// `sun_dir` / `moon_dir` as seen from the satellite.
fn st_scene(
    tracker: &StarTracker,
    bore_eci: Vector3<f64>,
    w: Vector3<f64>,
    sun_dir: Vector3<f64>,
    moon_dir: Vector3<f64>,
) -> StarTrackerScene {
    // q_sensor_from_eci takes bore_eci to +Z; then q_body = q_sb^-1 * q_sensor.
    let q_sensor =
        UnitQuaternion::rotation_between(&bore_eci, &Vector3::z()).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), core::f64::consts::PI)
        });
    let q_body = tracker.q_sensor_from_body().inverse() * q_sensor;
    let r_sat = Vector3::new(0.0, 0.0, 6_978_137.0);
    StarTrackerScene {
        q_body_from_eci: q_body,
        w_body_rad_s: w,
        r_sat_eci_m: r_sat,
        r_sun_eci_m: r_sat + sun_dir.normalize() * AU_M,
        r_moon_eci_m: r_sat + moon_dir.normalize() * 3.84e8,
    }
}

/// `from` rotated towards `to` (orthogonal unit vectors) by `deg`.
fn at_angle(from: Vector3<f64>, to: Vector3<f64>, deg: f64) -> Vector3<f64> {
    let (s, c) = deg.to_radians().sin_cos();
    from * c + to * s
}

/// Both trackers, N = 20000 each: per-axis error mean within 4 sigma / sqrt(N) of the
/// configured bias and sd within 4 sigma / sqrt(2N) of the configured sigma. The 1e-9
/// quaternion quantum is 2e-4 arcsec, negligible.
#[test]
fn star_tracker_noise_is_anisotropic_as_configured() {
    let sc = seam();
    for (id, mut cfg) in [
        (StarTrackerId::Frame, sc.sensors.star_tracker_frame.clone()),
        (StarTrackerId::Boom, sc.sensors.star_tracker_boom.clone()),
    ] {
        cfg.bias_arcsec = [4.0, -6.0, 15.0];
        let mut st = StarTracker::new(id, &cfg, 9);
        // Boresight at the zenith, Sun along +Y and Moon along -Y (90 deg away).
        let scene = st_scene(
            &st,
            Vector3::z(),
            Vector3::zeros(),
            Vector3::y(),
            -Vector3::y(),
        );
        let q_sensor_true = st.q_sensor_from_body() * scene.q_body_from_eci;
        let n = 20_000;
        let mut err: [Vec<f64>; 3] = Default::default();
        for k in 0..n {
            let f = st.sample(epoch().plus_seconds(k as f64), &scene);
            assert!(f.valid(), "{:?}", f.status);
            assert!(f.q_body_from_eci_wxyz[0] >= 0.0);
            let q_meas_sensor = st.q_sensor_from_body() * q_from_wxyz(f.q_body_from_eci_wxyz);
            let d = (q_meas_sensor * q_sensor_true.inverse()).scaled_axis() / ARCSEC;
            for i in 0..3 {
                err[i].push(d[i]);
            }
        }
        let sig = [
            cfg.cross_sigma_arcsec,
            cfg.cross_sigma_arcsec,
            cfg.roll_sigma_arcsec,
        ];
        for i in 0..3 {
            assert_normal_stats(
                &format!("{id:?} axis {i}"),
                &err[i],
                cfg.bias_arcsec[i],
                sig[i],
            );
        }
    }
}

#[test]
fn star_tracker_is_invalid_inside_exclusions_and_above_rate() {
    let sc = seam();
    for (id, cfg) in [
        (StarTrackerId::Frame, sc.sensors.star_tracker_frame.clone()),
        (StarTrackerId::Boom, sc.sensors.star_tracker_boom.clone()),
    ] {
        let mut st = StarTracker::new(id, &cfg, 1);
        let bore = Vector3::z();
        let still = Vector3::zeros();
        let far = -Vector3::y(); // 90 deg from the boresight
        let clear = st_scene(&st, bore, still, Vector3::y(), far);
        assert_eq!(st.status(&clear), StarTrackerStatus::Valid, "{id:?}");

        // Sun 0.5 deg inside / outside its exclusion cone (away from the Earth, towards +Y).
        let e = cfg.sun_exclusion_deg;
        let inside = st_scene(&st, bore, still, at_angle(bore, Vector3::y(), e - 0.5), far);
        let outside = st_scene(&st, bore, still, at_angle(bore, Vector3::y(), e + 0.5), far);
        assert_eq!(
            st.status(&inside),
            StarTrackerStatus::SunInExclusion,
            "{id:?}"
        );
        assert_eq!(st.status(&outside), StarTrackerStatus::Valid, "{id:?}");
        let f = st.sample(epoch(), &inside);
        assert!(!f.valid() && f.q_body_from_eci_wxyz == [0.0; 4]);

        // Moon likewise.
        let e = cfg.moon_exclusion_deg;
        let inside = st_scene(
            &st,
            bore,
            still,
            Vector3::y(),
            at_angle(bore, -Vector3::y(), e - 0.5),
        );
        let outside = st_scene(
            &st,
            bore,
            still,
            Vector3::y(),
            at_angle(bore, -Vector3::y(), e + 0.5),
        );
        assert_eq!(
            st.status(&inside),
            StarTrackerStatus::MoonInExclusion,
            "{id:?}"
        );
        assert_eq!(st.status(&outside), StarTrackerStatus::Valid, "{id:?}");

        // Earth: the satellite is on +Z, the Earth centre along -Z with angular radius
        // asin(R / r). Tilt the boresight from +Z towards +X until the limb is e -/+ 0.5 deg off.
        let rho = (6_378_137.0f64 / 6_978_137.0).asin().to_degrees();
        let e = cfg.earth_limb_exclusion_deg;
        let tilt_inside = 180.0 - rho - e + 0.5;
        let tilt_outside = 180.0 - rho - e - 0.5;
        let inside = st_scene(
            &st,
            at_angle(bore, Vector3::x(), tilt_inside),
            still,
            Vector3::y(),
            far,
        );
        let outside = st_scene(
            &st,
            at_angle(bore, Vector3::x(), tilt_outside),
            still,
            Vector3::y(),
            far,
        );
        assert_eq!(
            st.status(&inside),
            StarTrackerStatus::EarthInExclusion,
            "{id:?}"
        );
        assert_eq!(st.status(&outside), StarTrackerStatus::Valid, "{id:?}");
        let nadir = st_scene(&st, -Vector3::z(), still, Vector3::y(), far);
        assert_eq!(
            st.status(&nadir),
            StarTrackerStatus::EarthInExclusion,
            "{id:?}"
        );

        // Rate: 1 % above / below the tolerance, about an arbitrary axis.
        let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
        let w_max = cfg.max_rate_deg_s.to_radians();
        let fast = st_scene(&st, bore, axis * w_max * 1.01, Vector3::y(), far);
        let slow = st_scene(&st, bore, axis * w_max * 0.99, Vector3::y(), far);
        assert_eq!(st.status(&fast), StarTrackerStatus::RateTooHigh, "{id:?}");
        assert_eq!(st.status(&slow), StarTrackerStatus::Valid, "{id:?}");
    }
    // The boom unit is the less rate-tolerant and slower one.
    assert!(
        sc.sensors.star_tracker_boom.max_rate_deg_s < sc.sensors.star_tracker_frame.max_rate_deg_s
    );
    assert!(sc.sensors.star_tracker_boom.period_s > sc.sensors.star_tracker_frame.period_s);
}

// ----------------------------------------------------------------------------- GPS

#[test]
fn gps_is_silent_before_first_fix_and_while_unpowered() {
    let cfg = seam().sensors.gps;
    let t0 = epoch();
    let mut gps = GpsReceiver::new(&cfg, 2, t0);
    assert!(matches!(gps.state(), GpsState::Acquiring { .. }));
    let first = gps
        .next_fix_time()
        .expect("powered: a first fix is scheduled");
    let ttff = first.seconds_since(t0);
    assert!(
        ttff >= cfg.ttff_min_s && ttff < cfg.ttff_max_s + cfg.period_s,
        "ttff {ttff}"
    );
    let r = Vector3::new(7e6, 0.0, 0.0);
    let v = Vector3::new(0.0, 7.5e3, 0.0);
    let fix = gps.fix(&r, &v).expect("due");
    assert_eq!(fix.t, first);
    assert_eq!(gps.state(), GpsState::Locked);
    // Fixes are tagged on whole GPS seconds (period 1 s) and follow at the period.
    assert_eq!(fix.gps_time_s, fix.gps_time_s.round());
    let second = gps.fix(&r, &v).expect("locked");
    assert_eq!(second.t.seconds_since(fix.t), cfg.period_s);

    // Power off: nothing, however often we ask.
    let t_off = second.t.plus_seconds(0.5);
    gps.set_power(t_off, false);
    assert_eq!(gps.state(), GpsState::Off);
    assert_eq!(gps.next_fix_time(), None);
    assert!(gps.fix(&r, &v).is_none());
    // The powered time is the on-interval.
    assert!(
        (gps.powered_seconds(t_off.plus_seconds(100.0)) - t_off.seconds_since(t0)).abs() < 1e-9
    );

    // Power on again: a fresh TTFF, then fixes again.
    let t_on = t_off.plus_seconds(600.0);
    gps.set_power(t_on, true);
    let first = gps.next_fix_time().expect("scheduled");
    let ttff = first.seconds_since(t_on);
    assert!(
        ttff >= cfg.ttff_min_s && ttff < cfg.ttff_max_s + cfg.period_s,
        "ttff {ttff}"
    );
    assert!(gps.fix(&r, &v).is_some());

    // A disabled receiver never powers up.
    let mut off_cfg = cfg.clone();
    off_cfg.enabled = false;
    let mut dead = GpsReceiver::new(&off_cfg, 2, t0);
    dead.set_power(t0, true);
    assert_eq!(dead.state(), GpsState::Off);
    assert!(dead.fix(&r, &v).is_none());
}

/// White part alone (Gauss-Markov sigma 0), N = 20000 fixes: per-axis mean 0 and sd as set.
#[test]
fn gps_white_noise_has_configured_statistics() {
    let mut cfg = seam().sensors.gps;
    cfg.position_gm_sigma_m = 0.0;
    cfg.velocity_gm_sigma_m_s = 0.0;
    let mut gps = GpsReceiver::new(&cfg, 4, epoch());
    let r = Vector3::new(-2.1e6, 5.3e6, 3.9e6);
    let v = Vector3::new(1.0e3, -3.0e3, 6.5e3);
    let n = 20_000;
    let (mut dr, mut dv): ([Vec<f64>; 3], [Vec<f64>; 3]) = Default::default();
    for _ in 0..n {
        let f = gps.fix(&r, &v).expect("locked");
        for i in 0..3 {
            dr[i].push(f.r_ecef_m[i] - r[i]);
            dv[i].push(f.v_ecef_m_s[i] - v[i]);
        }
    }
    for i in 0..3 {
        assert_normal_stats("gps r", &dr[i], 0.0, cfg.position_white_sigma_m);
        assert_normal_stats("gps v", &dv[i], 0.0, cfg.velocity_white_sigma_m_s);
    }
}

/// Gauss-Markov part alone, tau = 10 s sampled at 1 s (phi = exp(-0.1) = 0.905), N = 200000.
/// The sample variance of an AR(1) sequence has relative standard error
/// sqrt(2 (1 + phi^2) / (N (1 - phi^2))) = 1.0 %, so the sd is checked to 4 x 0.5 % = 2 %;
/// the lag-1 autocorrelation estimate has standard error (1 - phi^2) / sqrt(N) = 4.0e-4
/// (Bartlett's formula; Box and Jenkins 1976, eq. 2.1.13), checked to 4 x that.
#[test]
fn gps_gauss_markov_has_configured_sigma_and_correlation_time() {
    let mut cfg = seam().sensors.gps;
    cfg.position_white_sigma_m = 0.0;
    cfg.velocity_white_sigma_m_s = 0.0;
    cfg.gm_tau_s = 10.0;
    let mut gps = GpsReceiver::new(&cfg, 6, epoch());
    let r = Vector3::zeros();
    let n = 200_000;
    let x: Vec<f64> = (0..n)
        .map(|_| gps.fix(&r, &r).expect("locked").r_ecef_m[0])
        .collect();
    let (m, s) = mean_sd(&x);
    let phi = (-cfg.period_s / cfg.gm_tau_s).exp();
    assert!((s / cfg.position_gm_sigma_m - 1.0).abs() < 0.02, "sd {s}");
    let lag1 = x.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>()
        / x.iter().map(|v| (v - m) * (v - m)).sum::<f64>();
    let bound = 4.0 * (1.0 - phi * phi) / (n as f64).sqrt();
    assert!(
        (lag1 - phi).abs() < bound,
        "lag-1 {lag1} vs {phi} (bound {bound})"
    );
}

#[test]
fn gauss_markov_exact_discretisation_keeps_the_stationary_variance() {
    // Sampling the same process at dt = 50 s (phi = 0.006738 at tau = 10 s): nearly white,
    // N = 20000, sd within 4 sigma / sqrt(2N).
    let mut noise = NoiseStream::new(1, StreamId::Gps);
    let mut gm = GaussMarkov::new(3.0, 10.0);
    gm.restart(&mut noise);
    let x: Vec<f64> = (0..20_000).map(|_| gm.advance(50.0, &mut noise)).collect();
    assert_normal_stats("gm", &x, 0.0, 3.0);
}

/// The sample count of a schedule agrees with walking it, also for a period that is not
/// representable in binary (0.1 s) and at exact sample times.
#[test]
fn schedule_counts_match_walking_the_schedule() {
    use sim::schedule::PeriodicSchedule;
    for period in [0.1, 1.0, 4.0, 0.37] {
        let mut s = PeriodicSchedule::new(epoch(), period);
        for _ in 0..3 {
            s.advance();
        }
        for end_s in [0.0, 0.2, 1.0, 9.99, 10.0, 37.0] {
            let t = epoch().plus_seconds(end_s);
            let mut walk = s;
            let mut n = 0;
            while walk.next() <= t {
                walk.advance();
                n += 1;
            }
            assert_eq!(s.count_due_by(t), n, "period {period}, end {end_s}");
        }
    }
}
