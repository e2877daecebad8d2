//! Closed-loop checks of the attitude UKF against the simple truth of
//! `test_support::attitude` (issue 3, attitude bullets): star-tracker convergence from 30 deg,
//! magnetometer bias with all sensors, QUEST initialisation from 180 deg, NIS consistency,
//! eclipse handling, and robustness (including a restored state with an indefinite
//! covariance).

use attitude_ukf::{
    AttitudeConfig, AttitudeError, AttitudeEstimate, AttitudeUkf, InitSource, Measurements,
    UpdateOutcome,
};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use test_support::attitude::{SensorPeriods, SensorTruth, Truth, known_torque, slow_tumble_start};
use ukf::Repair;

/// Filter step, s: the fastest sensor's period (magnetometer at 2 Hz).
const DT_S: f64 = 0.5;

/// Star tracker at 1 Hz, magnetometer at 2 Hz, Sun at 0.5 Hz: different rates, so each step
/// uses a different subset.
const ALL_SENSORS: SensorPeriods = SensorPeriods {
    star_tracker: 2,
    magnetometer: 1,
    sun: 4,
};

fn config() -> AttitudeConfig {
    AttitudeConfig::seam()
}

/// Per-step record of a run.
struct Sample {
    t_s: f64,
    attitude_error_deg: f64,
    bias_error_nt: Vector3<f64>,
    star_tracker_nis: Option<f64>,
}

/// Runs `steps` filter steps against the truth with the given sensor periods.
fn run(
    filter: &mut AttitudeUkf,
    truth: &mut Truth,
    steps: u64,
    periods: &SensorPeriods,
) -> Vec<Sample> {
    let bias_true = SensorTruth::matching(filter.config()).mag_bias_nt;
    let mut out = Vec::with_capacity(steps as usize);
    for k in 1..=steps {
        let report = truth.step_filter(filter, k, periods, DT_S, |_| {});
        let est = filter.estimate().expect("initialised");
        let star_tracker_nis = match report.star_tracker {
            Some(Ok(UpdateOutcome::Accepted { nis })) => Some(nis),
            _ => None,
        };
        out.push(Sample {
            t_s: truth.t_s,
            attitude_error_deg: est.q_body_from_eci.angle_to(&truth.q).to_degrees(),
            bias_error_nt: est.mag_bias_nt - bias_true,
            star_tracker_nis,
        });
    }
    out
}

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (sum / n as f64).sqrt()
}

#[test]
fn star_tracker_converges_from_30_deg_below_001_deg_within_5_minutes() {
    let mut cfg = config();
    // The initial error is 30 deg: say so in the initial covariance (1 sigma 30 deg).
    cfg.initial_attitude_sigma_rad = 30f64.to_radians();
    let sensors = SensorTruth::matching(&cfg);
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, sensors, q0, w0, 1);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let wrong = UnitQuaternion::from_scaled_axis(
        Vector3::new(1.0, -1.0, 0.5).normalize() * 30f64.to_radians(),
    ) * q0;
    filter
        .initialise_from_star_tracker(truth.epoch(), &wrong.into_inner())
        .expect("init");
    assert!(
        (filter
            .estimate()
            .expect("init")
            .q_body_from_eci
            .angle_to(&q0)
            .to_degrees()
            - 30.0)
            .abs()
            < 1e-9
    );

    let periods = SensorPeriods {
        star_tracker: 2,
        magnetometer: 0,
        sun: 0,
    };
    let samples = run(&mut filter, &mut truth, 600, &periods); // 300 s
    let last_minute = rms(samples
        .iter()
        .filter(|s| s.t_s > 240.0)
        .map(|s| s.attitude_error_deg));
    let worst_last_minute = samples
        .iter()
        .filter(|s| s.t_s > 240.0)
        .map(|s| s.attitude_error_deg)
        .fold(0.0, f64::max);
    let first_below = samples
        .iter()
        .find(|s| s.attitude_error_deg < 0.01)
        .map(|s| s.t_s);
    println!(
        "star tracker only, 30 deg start: first below 0.01 deg at {first_below:?} s; \
         RMS error over 240-300 s {:.5} deg ({:.2} arcsec), worst {:.5} deg",
        last_minute,
        last_minute * 3600.0,
        worst_last_minute
    );
    // Requirement (issue 3): below 0.01 deg within 5 minutes. The RMS over the last minute is the
    // statistic (a single sample is one draw of noise); the expected steady state for 10/10/60
    // arcsec at 1 Hz and 1e-8 N m/sqrt(Hz) torque noise is ~20 arcsec RMS (docs/reference.md
    // section 4 formula, dominated by the 60 arcsec roll axis). Regression bounds, 2x what this
    // seeded run measured (`cargo test -p attitude-ukf --test filter -- --nocapture`): RMS 0.00277
    // deg (10.0 arcsec), first below 0.01 deg at 4.0 s. Both sit well inside the requirement, which
    // a 3.6x (RMS) or 75x (time) regression would still meet.
    assert!(
        last_minute < 0.0056,
        "RMS over the last minute {last_minute} deg (measured 0.00277)"
    );
    assert!(
        first_below.is_some_and(|t| t < 8.0),
        "first below 0.01 deg at {first_below:?} s (measured 4.0 s)"
    );
    // Star-tracker innovations are consistent after convergence: mean NIS over the last 2
    // minutes (120 updates, 360 dof) inside the two-sided 99 % chi-square band.
    let nis: Vec<f64> = samples
        .iter()
        .filter(|s| s.t_s > 180.0)
        .filter_map(|s| s.star_tracker_nis)
        .collect();
    let mean_nis = nis.iter().sum::<f64>() / nis.len() as f64;
    let (lo, hi) = ukf::nees_band(3, nis.len(), 0.99).expect("band");
    println!(
        "mean star-tracker NIS over {} updates: {mean_nis:.3} (99 % band [{lo:.3}, {hi:.3}])",
        nis.len()
    );
    assert!(
        mean_nis > lo && mean_nis < hi,
        "mean NIS {mean_nis} outside [{lo}, {hi}]"
    );
}

#[test]
fn magnetometer_bias_is_estimated_within_10_percent_with_all_sensors() {
    let cfg = config();
    let sensors = SensorTruth::matching(&cfg);
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, sensors, q0, w0, 2);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let first = truth.measurements(0, &ALL_SENSORS);
    assert_eq!(
        filter.initialise(truth.epoch(), &first, &truth.refs()),
        Ok(InitSource::StarTracker)
    );
    let samples = run(&mut filter, &mut truth, 1200, &ALL_SENSORS); // 600 s
    let bias = sensors.mag_bias_nt;
    let err = samples.last().expect("samples").bias_error_nt;
    let sigma = filter
        .estimate()
        .expect("init")
        .covariance
        .fixed_view::<3, 3>(6, 6)
        .diagonal()
        .map(f64::sqrt);
    println!(
        "bias truth {bias:?} nT, final error {err:?} nT ({:.1} % of |b|), filter sigma {sigma:?} nT",
        100.0 * err.norm() / bias.norm()
    );
    // Requirement (issue 3): within 10 % of the truth (|b| = 559 nT, so 56 nT). With the
    // attitude known to arcseconds the bias is seen directly, 150 nT / sqrt(1200) ~ 4 nT.
    // Regression bound 14 nT (2.5 % of |b|), 2x the 6.8 nT (1.2 %) this seeded run measured
    // (`cargo test -p attitude-ukf --test filter -- --nocapture`).
    assert!(
        err.norm() < 14.0,
        "bias error {} nT (measured 6.8 nT)",
        err.norm()
    );
    let counters = filter.counters();
    // The tracker start's 5 deg sigma is coarse (`coarse_attitude_sigma_rad`) until the first
    // tracker update (step 2): the lone magnetometer sample of step 1 waits.
    assert_eq!(counters.magnetometer.skipped_coarse, 1);
    assert_eq!(counters.magnetometer.accepted, 1199);
    assert_eq!(counters.sun.accepted, 300);
    assert_eq!(counters.star_tracker.accepted, 600);
}

#[test]
fn quest_initialisation_recovers_from_180_deg_and_converges_without_star_tracker() {
    let cfg = config();
    let sensors = SensorTruth::matching(&cfg);
    // The truth is 180 deg away from the identity a naive filter would start from.
    let q0 = UnitQuaternion::from_scaled_axis(
        Vector3::new(0.3, -0.8, 0.5).normalize() * std::f64::consts::PI,
    );
    let (_, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, sensors, q0, w0, 3);
    assert!((q0.angle_to(&UnitQuaternion::identity()).to_degrees() - 180.0).abs() < 1e-9);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let periods = SensorPeriods {
        star_tracker: 0,
        magnetometer: 1,
        sun: 1,
    };
    let first = truth.measurements(0, &periods);
    assert_eq!(
        filter.initialise(truth.epoch(), &first, &truth.refs()),
        Ok(InitSource::Quest)
    );
    let init_error = filter
        .estimate()
        .expect("init")
        .q_body_from_eci
        .angle_to(&q0)
        .to_degrees();
    let samples = run(&mut filter, &mut truth, 1200, &periods); // 600 s, sun + magnetometer at 2 Hz
    let last_minute = rms(samples
        .iter()
        .filter(|s| s.t_s > 540.0)
        .map(|s| s.attitude_error_deg));
    println!(
        "QUEST from 180 deg: initial error {init_error:.3} deg, RMS over 540-600 s {last_minute:.4} deg"
    );
    // QUEST with an unknown 559 nT bias on a ~25 000 nT field: ~1-2 deg. Sun (1 deg) and
    // magnetometer (150 nT ~ 0.3 deg) at 2 Hz: the stretch line of the thesis requirement (1 deg)
    // is met; the expected level is a few tenths of a degree. Regression bounds, 2x what this
    // seeded run measured (`cargo test -p attitude-ukf --test filter -- --nocapture`): QUEST error
    // 1.403 deg, RMS over the last minute 0.0372 deg.
    assert!(
        init_error < 2.8,
        "QUEST error {init_error} deg (measured 1.403)"
    );
    assert!(
        last_minute < 0.075,
        "RMS {last_minute} deg (measured 0.0372)"
    );
}

#[test]
fn process_noise_cross_term_has_the_sign_of_the_propagated_covariance() {
    // With only rate uncertainty, the sigma-point propagation itself builds the attitude-rate
    // cross-covariance; the additive Q model assumes d(dtheta)/dt = -dw, so P_pw ~ -P_ww dt.
    let mut cfg = config();
    cfg.initial_attitude_sigma_rad = 1e-9;
    cfg.initial_rate_sigma_rad_s = 1e-3;
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let t0 = astro::time::Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("epoch");
    filter
        .initialise_from_star_tracker(t0, &Quaternion::identity())
        .expect("init");
    let dt = 1.0;
    filter
        .predict(t0.plus_seconds(dt), &Vector3::zeros())
        .expect("predict");
    let p = filter.estimate().expect("init").covariance;
    for i in 0..3 {
        let ratio = p[(i, i + 3)] / (-p[(i + 3, i + 3)] * dt);
        // Exact for the linearised error dynamics; the w x dtheta coupling is zero at w = 0.
        assert!((ratio - 1.0).abs() < 1e-6, "axis {i}: ratio {ratio}");
    }
}

#[test]
fn no_sun_update_in_eclipse() {
    let cfg = config();
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, SensorTruth::matching(&cfg), q0, w0, 4);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    filter
        .initialise_from_star_tracker(truth.epoch(), &truth.star_tracker())
        .expect("init");
    let mut refs = truth.refs();
    refs.lit_fraction = 0.3; // penumbra
    let before = filter.estimate();
    assert_eq!(
        filter.update_sun(&truth.sun(), &refs),
        Ok(UpdateOutcome::SkippedEclipse)
    );
    assert_eq!(filter.estimate(), before);
    assert_eq!(filter.counters().sun.skipped_eclipse, 1);
    assert_eq!(filter.counters().sun.accepted, 0);
}

#[test]
fn bad_measurements_and_bad_times_are_rejected_with_the_state_unchanged() {
    let cfg = config();
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, SensorTruth::matching(&cfg), q0, w0, 5);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let refs = truth.refs();
    // Not initialised yet.
    assert_eq!(
        filter.predict(truth.epoch(), &Vector3::zeros()),
        Err(AttitudeError::NotInitialised)
    );
    filter
        .initialise_from_star_tracker(truth.epoch(), &truth.star_tracker())
        .expect("init");
    truth.advance(1.0);
    filter
        .predict(truth.epoch(), &Vector3::zeros())
        .expect("predict");
    let before = filter.estimate();

    let nan = Vector3::new(f64::NAN, 0.0, 1.0);
    assert!(matches!(
        filter.update_sun(&nan, &refs),
        Err(AttitudeError::NonFinite(_))
    ));
    assert!(matches!(
        filter.update_magnetometer(&Vector3::new(1e6, 0.0, 0.0), &refs),
        Err(AttitudeError::OutOfRange { .. })
    ));
    assert!(matches!(
        filter.update_magnetometer(&Vector3::new(0.0, f64::INFINITY, 0.0), &refs),
        Err(AttitudeError::NonFinite(_))
    ));
    assert!(matches!(
        filter.update_star_tracker(&Quaternion::new(f64::NAN, 0.0, 0.0, 1.0)),
        Err(AttitudeError::NonFinite(_))
    ));
    assert!(matches!(
        filter.update_star_tracker(&Quaternion::new(3.0, 0.0, 0.0, 0.0)),
        Err(AttitudeError::OutOfRange { .. })
    ));
    let mut bad_refs = refs;
    bad_refs.field_eci_nt.z = f64::NAN;
    assert!(matches!(
        filter.update_magnetometer(&truth.magnetometer(), &bad_refs),
        Err(AttitudeError::NonFinite(_))
    ));
    // A star-tracker quaternion 90 deg off is an outlier: the NIS gate rejects it.
    let outlier =
        UnitQuaternion::from_scaled_axis(Vector3::new(0.0, std::f64::consts::FRAC_PI_2, 0.0))
            * truth.q;
    assert!(matches!(
        filter.update_star_tracker(&outlier.into_inner()),
        Ok(UpdateOutcome::Gated { .. })
    ));
    assert_eq!(
        filter.estimate(),
        before,
        "state changed by a rejected measurement"
    );
    let c = filter.counters();
    assert_eq!(
        (
            c.sun.invalid,
            c.magnetometer.invalid,
            c.star_tracker.invalid
        ),
        (1, 3, 2)
    );
    assert_eq!(
        (c.star_tracker.gated, c.star_tracker.consecutive_gated),
        (1, 1)
    );

    // Time going backwards and a jump beyond max_predict_interval_s are named errors.
    let now = truth.epoch();
    assert!(matches!(
        filter.predict(now.plus_seconds(-0.1), &Vector3::zeros()),
        Err(AttitudeError::TimeWentBackwards { .. })
    ));
    assert!(matches!(
        filter.predict(
            now.plus_seconds(cfg.max_predict_interval_s + 1.0),
            &Vector3::zeros()
        ),
        Err(AttitudeError::TimeJump { .. })
    ));
    assert!(matches!(
        filter.predict(now.plus_seconds(1.0), &Vector3::new(f64::NAN, 0.0, 0.0)),
        Err(AttitudeError::NonFinite(_))
    ));
    assert_eq!(
        filter.estimate(),
        before,
        "state changed by a rejected prediction"
    );
    assert_eq!(filter.counters().rejected_predictions, 3);
    // The filter keeps working afterwards.
    truth.advance(1.0);
    let meas = Measurements {
        star_tracker: Some(truth.star_tracker()),
        ..Default::default()
    };
    let report = filter
        .step(truth.epoch(), &Vector3::zeros(), &meas, &truth.refs())
        .expect("step");
    assert!(matches!(
        report.star_tracker,
        Some(Ok(UpdateOutcome::Accepted { .. }))
    ));
}

#[test]
fn invalid_config_is_refused_naming_the_field() {
    let mut cfg = config();
    cfg.gate_probability = 1.5;
    assert_eq!(
        AttitudeUkf::new(&cfg).err(),
        Some(AttitudeError::InvalidConfig {
            field: "gate_probability",
            reason: "must be in (0, 1)"
        })
    );
    let mut cfg = config();
    cfg.mag_sigma_nt = -1.0;
    assert!(matches!(
        AttitudeUkf::new(&cfg),
        Err(AttitudeError::InvalidConfig {
            field: "mag_sigma_nt",
            ..
        })
    ));
}

#[test]
fn mean_nees_over_25_seeded_runs_is_inside_the_95_percent_band() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let cfg = config();
    let sensors = SensorTruth::matching(&cfg);
    const RUNS: usize = 25;
    let mut nees_sum = 0.0;
    let mut attitude_nees_sum = 0.0;
    for run_index in 0..RUNS {
        // Random truth attitude and tumble for each run (seeded), QUEST initialisation.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + run_index as u64);
        let mut normal3 = || Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng));
        let q0 = UnitQuaternion::from_scaled_axis(normal3() * 2.0);
        let w0: Vector3<f64> = normal3() * 0.003;
        let mut truth = Truth::new(&cfg, sensors, q0, w0, 2000 + run_index as u64);
        let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
        let periods = SensorPeriods {
            star_tracker: 0,
            ..ALL_SENSORS
        };
        let first = truth.measurements(0, &periods);
        assert_eq!(
            filter.initialise(truth.epoch(), &first, &truth.refs()),
            Ok(InitSource::Quest)
        );
        run(&mut filter, &mut truth, 600, &ALL_SENSORS); // 300 s, all sensors after the start
        let est = filter.estimate().expect("initialised");
        let mut error = nalgebra::SVector::<f64, 9>::zeros();
        error
            .fixed_rows_mut::<3>(0)
            .copy_from(&attitude_ukf::quaternion::attitude_residual(
                &truth.q,
                &est.q_body_from_eci,
            ));
        error
            .fixed_rows_mut::<3>(3)
            .copy_from(&(truth.w - est.omega_body_rad_s));
        error
            .fixed_rows_mut::<3>(6)
            .copy_from(&(sensors.mag_bias_nt - est.mag_bias_nt));
        nees_sum += ukf::nees(&error, &est.covariance).expect("nees");
        let e3 = error.fixed_rows::<3>(0).into_owned();
        attitude_nees_sum +=
            ukf::nees(&e3, &est.covariance.fixed_view::<3, 3>(0, 0).into_owned()).expect("nees");
    }
    let mean = nees_sum / RUNS as f64;
    let mean_attitude = attitude_nees_sum / RUNS as f64;
    let (lo, hi) = ukf::nees_band(9, RUNS, 0.95).expect("band");
    let (lo3, hi3) = ukf::nees_band(3, RUNS, 0.95).expect("band");
    println!(
        "mean NEES over {RUNS} runs after 300 s: 9-state {mean:.3} (95 % band [{lo:.3}, {hi:.3}]), \
         attitude {mean_attitude:.3} (band [{lo3:.3}, {hi3:.3}])"
    );
    // A consistent filter's mean NEES lies in the chi-square band (docs/reference.md section 8;
    // Bar-Shalom et al. 2001, 5.4.2): the covariance neither over- nor under-states the error.
    assert!(
        mean > lo && mean < hi,
        "9-state mean NEES {mean} outside [{lo}, {hi}]"
    );
    assert!(
        mean_attitude > lo3 && mean_attitude < hi3,
        "attitude mean NEES {mean_attitude}"
    );
}

#[test]
fn a_second_tracker_with_its_own_covariance_weights_its_weak_roll_axis() {
    let cfg = config();
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, SensorTruth::matching(&cfg), q0, w0, 6);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    filter
        .initialise_from_star_tracker(truth.epoch(), &truth.star_tracker())
        .expect("init");
    // A boom tracker looking along body x: 10 arcsec across, 600 arcsec in roll about x.
    let arcsec = std::f64::consts::PI / (180.0 * 3600.0);
    let r = nalgebra::Matrix3::from_diagonal(
        &Vector3::new(600.0, 10.0, 10.0).map(|s| (s * arcsec).powi(2)),
    );
    let outcome = filter
        .update_star_tracker_with_covariance(&truth.star_tracker(), &r)
        .expect("update");
    assert!(matches!(outcome, UpdateOutcome::Accepted { .. }));
    let p = filter.estimate().expect("init").covariance;
    // The star-tracker update is linear in the state (GRP residual), so the UKF equals the
    // Kalman filter: posterior sigma = (prior^-2 + meas^-2)^-1/2 per axis, from the 5 deg
    // (18 000 arcsec) prior, to rounding (1e-6 relative).
    let sigma_arcsec = Vector3::new(p[(0, 0)], p[(1, 1)], p[(2, 2)]).map(|v| v.sqrt() / arcsec);
    let prior = cfg.initial_attitude_sigma_rad / arcsec;
    let expected =
        Vector3::new(600.0, 10.0, 10.0).map(|m: f64| (prior.powi(-2) + m.powi(-2)).powf(-0.5));
    println!("posterior attitude sigma {sigma_arcsec:?} arcsec, Kalman {expected:?}");
    for i in 0..3 {
        assert!(
            (sigma_arcsec[i] / expected[i] - 1.0).abs() < 1e-6,
            "axis {i}"
        );
    }
    // An invalid covariance is refused and counted, the state unchanged.
    let before = filter.estimate();
    let bad = nalgebra::Matrix3::new(1e-10, 1e-9, 0.0, 0.0, 1e-10, 0.0, 0.0, 0.0, 1e-10);
    assert!(matches!(
        filter.update_star_tracker_with_covariance(&truth.star_tracker(), &bad),
        Err(AttitudeError::OutOfRange { .. })
    ));
    assert_eq!(filter.estimate(), before);
    assert_eq!(filter.counters().star_tracker.invalid, 1);
}

#[test]
fn initialisation_needs_a_star_tracker_or_a_vector_pair() {
    let cfg = config();
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, SensorTruth::matching(&cfg), q0, w0, 8);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let t = truth.epoch();
    let refs = truth.refs();
    let sun_only = Measurements {
        sun_body_unit: Some(truth.sun()),
        ..Default::default()
    };
    assert_eq!(
        filter.initialise(t, &sun_only, &refs),
        Err(AttitudeError::NoInitialisationData)
    );
    let bad_tracker = Measurements {
        star_tracker: Some(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0)),
        ..Default::default()
    };
    assert!(matches!(
        filter.initialise(t, &bad_tracker, &refs),
        Err(AttitudeError::NonFinite(_))
    ));
    // A bad tracker sample with a good vector pair falls back to QUEST.
    let fallback = Measurements {
        mag_body_nt: Some(truth.magnetometer()),
        ..sun_only
    };
    let fallback = Measurements {
        star_tracker: bad_tracker.star_tracker,
        ..fallback
    };
    assert_eq!(
        filter.initialise(t, &fallback, &refs),
        Ok(InitSource::Quest)
    );
    assert!(filter.is_initialised());
    // QUEST refuses a pair closer than min_vector_separation_deg (sun along the field).
    let mut parallel = refs;
    parallel.sun_eci_unit = refs.field_eci_nt.normalize();
    let mut fresh = AttitudeUkf::new(&cfg).expect("valid config");
    let along_field = truth.q * parallel.sun_eci_unit;
    assert!(matches!(
        fresh.initialise_from_vectors(t, &along_field, &truth.magnetometer(), &parallel),
        Err(AttitudeError::DegenerateGeometry { .. })
    ));
    assert!(!fresh.is_initialised());
}

#[test]
fn one_orbit_with_sun_and_magnetometer_through_eclipse_using_the_flight_references() {
    use astro::frames::EarthOrientation;
    use attitude_ukf::reference::ReferenceModel;
    let cfg = config();
    let sensors = SensorTruth::matching(&cfg);
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, sensors, q0, w0, 9);
    // Sun, eclipse and IGRF-14 (degree 13) at the true position for the truth, and the same
    // models for the filter (the orbit estimate is taken as exact here); equinox, beta ~ 0, so
    // the eclipse is the longest of the year (~35 min).
    truth.use_environment(ReferenceModel::new(13, EarthOrientation::default()).expect("igrf"));
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let periods = SensorPeriods {
        star_tracker: 0,
        magnetometer: 1,
        sun: 1,
    };
    let first = truth.measurements(0, &periods);
    assert_eq!(
        filter.initialise(truth.epoch(), &first, &truth.refs()),
        Ok(InitSource::Quest)
    );
    let (mut lit_sq, mut lit_n, mut dark_sq, mut dark_n, mut worst) = (0.0, 0, 0.0, 0, 0.0f64);
    let mut expected_skips = 0;
    const STEPS: u64 = 5800; // one orbit (96.7 min) in 1 s steps
    for k in 1..=STEPS {
        let torque = known_torque(truth.t_s);
        truth.advance(1.0);
        let refs = truth.refs();
        let meas = truth.measurements(k, &periods);
        filter
            .step(truth.epoch(), &torque, &meas, &refs)
            .expect("step");
        if refs.lit_fraction < cfg.min_lit_fraction_for_sun {
            expected_skips += 1;
        }
        let error = filter
            .estimate()
            .expect("init")
            .q_body_from_eci
            .angle_to(&truth.q)
            .to_degrees();
        if truth.t_s > 600.0 {
            worst = worst.max(error);
            if refs.lit_fraction < 1.0 {
                (dark_sq, dark_n) = (dark_sq + error * error, dark_n + 1);
            } else {
                (lit_sq, lit_n) = (lit_sq + error * error, lit_n + 1);
            }
        }
    }
    let c = filter.counters();
    let (lit_rms, dark_rms) = (
        (lit_sq / lit_n as f64).sqrt(),
        (dark_sq / dark_n as f64).sqrt(),
    );
    println!(
        "one orbit, sun + magnetometer: RMS error lit {lit_rms:.3} deg, eclipse {dark_rms:.3} deg \
         ({dark_n} s), worst after 10 min {worst:.3} deg; sun accepted {}, skipped {}, gated {}",
        c.sun.accepted, c.sun.skipped_eclipse, c.sun.gated
    );
    // Eclipse is real here and the sun sensor sees nadir in it: every sample below the lit
    // threshold, and only those, is skipped; the others are used (or gated).
    assert!(
        expected_skips > 1000,
        "no eclipse on this orbit: {expected_skips} s"
    );
    assert_eq!(c.sun.skipped_eclipse, expected_skips);
    assert_eq!(c.sun.accepted + c.sun.gated + c.sun.skipped_eclipse, STEPS);
    // The thesis requirement is 10 deg (1 deg stretch, docs/reference.md section 1); without the
    // star tracker the thesis did not meet it. With this benign truth (dynamics matched, torque
    // noise 1e-8 N m/sqrt(Hz)) the stretch line holds all orbit, eclipse included. Regression
    // bound, 2x what this seeded run measured (`cargo test -p attitude-ukf --test filter --
    // --nocapture`): worst after 10 min 0.271 deg.
    assert!(worst < 0.55, "worst error {worst} deg (measured 0.271)");
}

/// `p` with the smallest eigenvalue `c_min` of its correlation matrix `C = D^-1/2 P D^-1/2`
/// (`D = diag P`) replaced by `factor * c_min`, scaled back. Working on `C` keeps the
/// construction exact to rounding although the blocks of `P` span 20 orders of magnitude
/// (rad^2 to nT^2); the jitter rung `eps` adds `eps I` to `C`.
fn with_correlation_eigenvalue_scaled(
    p: &attitude_ukf::filter::StateCovariance,
    factor: f64,
) -> attitude_ukf::filter::StateCovariance {
    let d = p.diagonal().map(f64::sqrt);
    let c = p.component_div(&(d * d.transpose()));
    let eigen = c.symmetric_eigen();
    let k = eigen.eigenvalues.imin();
    let v = eigen.eigenvectors.column(k).into_owned();
    let c_new = c + (factor - 1.0) * eigen.eigenvalues[k] * v * v.transpose();
    c_new.component_mul(&(d * d.transpose()))
}

#[test]
fn restored_indefinite_covariance_is_repaired_or_refused_and_the_filter_keeps_running() {
    let cfg = config();
    let (q0, w0) = slow_tumble_start();
    let mut truth = Truth::new(&cfg, SensorTruth::matching(&cfg), q0, w0, 21);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    filter
        .initialise_from_star_tracker(truth.epoch(), &truth.star_tracker())
        .expect("init");
    run(&mut filter, &mut truth, 120, &ALL_SENSORS);
    let est = filter.estimate().expect("initialised");

    // The critical-data-store round trip: restoring the filter's own estimate changes nothing,
    // and restores it into a fresh (uninitialised) filter too.
    assert_eq!(filter.restore(&est), Ok(Repair::None));
    assert_eq!(filter.estimate(), Some(est));
    let mut fresh = AttitudeUkf::new(&cfg).expect("valid config");
    assert_eq!(fresh.restore(&est), Ok(Repair::None));
    assert_eq!(fresh.estimate(), Some(est));

    // Slightly indefinite, as storage rounding could leave it: the smallest correlation
    // eigenvalue c_min (<= 1, the trace of C is 9) becomes -1e-7 c_min, which the last jitter
    // rung (1e-6 I on C) must repair.
    let slightly = with_correlation_eigenvalue_scaled(&est.covariance, -1e-7);
    assert!(
        slightly.cholesky().is_none(),
        "test matrix must be indefinite"
    );
    let repair = filter
        .restore(&AttitudeEstimate {
            covariance: slightly,
            ..est
        })
        .expect("repaired");
    assert!(matches!(repair, Repair::Jitter { .. }), "{repair:?}");
    let repaired = filter.estimate().expect("initialised");
    assert!(repaired.covariance.cholesky().is_some());

    // Refused with the filter unchanged: a badly indefinite covariance (its smallest
    // correlation eigenvalue made -0.5, beyond every jitter rung), a non-unit quaternion, a
    // NaN rate.
    let c_min = {
        let d = est.covariance.diagonal().map(f64::sqrt);
        est.covariance
            .component_div(&(d * d.transpose()))
            .symmetric_eigen()
            .eigenvalues
            .min()
    };
    let badly = with_correlation_eigenvalue_scaled(&est.covariance, -0.5 / c_min);
    assert_eq!(
        filter.restore(&AttitudeEstimate {
            covariance: badly,
            ..est
        }),
        Err(AttitudeError::Engine(
            ukf::UkfError::CovarianceNotPositiveDefinite
        ))
    );
    let stretched = UnitQuaternion::new_unchecked(est.q_body_from_eci.into_inner() * 1.01);
    assert!(matches!(
        filter.restore(&AttitudeEstimate {
            q_body_from_eci: stretched,
            ..est
        }),
        Err(AttitudeError::OutOfRange { .. })
    ));
    assert!(matches!(
        filter.restore(&AttitudeEstimate {
            omega_body_rad_s: Vector3::new(f64::NAN, 0.0, 0.0),
            ..est
        }),
        Err(AttitudeError::NonFinite(_))
    ));
    assert_eq!(filter.estimate(), Some(repaired));

    // The filter keeps running on the repaired covariance: one more minute with all sensors,
    // every star-tracker update accepted, the RMS attitude error over that minute below the
    // 0.01 deg of the convergence requirement (as in the star-tracker convergence test) and
    // no engine rollback.
    let accepted_before = filter.counters().star_tracker.accepted;
    let samples = run(&mut filter, &mut truth, 120, &ALL_SENSORS);
    assert_eq!(
        filter.counters().star_tracker.accepted,
        accepted_before + 60
    );
    let minute_rms = rms(samples.iter().map(|s| s.attitude_error_deg));
    println!("after the restore with repair ({repair:?}): attitude RMS {minute_rms:.4} deg");
    // Measured 0.0055 deg (`cargo test -p attitude-ukf --test filter -- --nocapture`): the 0.01 deg
    // bound is already within 2x of it.
    assert!(minute_rms < 0.01, "attitude error RMS {minute_rms} deg");
    assert_eq!(filter.engine_stats().expect("initialised").rollbacks, 0);
}

#[test]
fn integrator_step_and_prediction_length_are_bounded() {
    use attitude_ukf::dynamics::{
        MAX_INTEGRATOR_STEP_S, MAX_STEPS_PER_PREDICTION, MIN_INTEGRATOR_STEP_S, RigidBody,
    };
    // A step below 1 ms (a 60 s prediction would take ages: the hang of a flight service),
    // above 10 s, or not a number is refused naming the field and the bounds.
    for bad in [0.0, 1e-4, 10.5, f64::NAN, f64::INFINITY, -1.0] {
        let cfg = AttitudeConfig {
            integrator_max_step_s: bad,
            ..config()
        };
        match AttitudeUkf::new(&cfg) {
            Err(AttitudeError::OutOfRange {
                what: "integrator_max_step_s",
                min,
                max,
                ..
            }) => assert_eq!((min, max), (MIN_INTEGRATOR_STEP_S, MAX_INTEGRATOR_STEP_S)),
            other => panic!("step {bad} s: {other:?}"),
        }
        let inertia = nalgebra::Matrix3::from_fn(|i, j| cfg.inertia_kg_m2[i][j]);
        assert!(matches!(
            RigidBody::new(inertia, cfg.integrator, bad),
            Err(AttitudeError::OutOfRange {
                what: "max_step_s",
                ..
            })
        ));
    }
    // The bounds themselves are accepted (60 s at 1 ms is exactly the step budget).
    for good in [MIN_INTEGRATOR_STEP_S, MAX_INTEGRATOR_STEP_S] {
        let cfg = AttitudeConfig {
            integrator_max_step_s: good,
            max_predict_interval_s: 60.0,
            ..config()
        };
        assert!(AttitudeUkf::new(&cfg).is_ok(), "step {good} s");
    }
    assert_eq!(60.0 / MIN_INTEGRATOR_STEP_S, MAX_STEPS_PER_PREDICTION);
    // A prediction interval needing more steps than the budget is refused.
    let cfg = AttitudeConfig {
        integrator_max_step_s: MIN_INTEGRATOR_STEP_S,
        max_predict_interval_s: 61.0,
        ..config()
    };
    assert!(matches!(
        AttitudeUkf::new(&cfg),
        Err(AttitudeError::OutOfRange {
            what: "max_predict_interval_s",
            ..
        })
    ));
}

/// Regression for the NaN of the campaign (sensors study, boom tracker only; reproduced with
/// `aods sim --sensors st2 --duration-orbits 3 --seed 7`, also seeds 11, 13, 16, 19: "attitude
/// filter at t = 6873 s: environment model: propagated state: not a finite number"). The first
/// star-tracker sample after a long outage met a prior with a large attitude sigma strongly
/// correlated with the rate; the update passed the gate and its gain threw the rate far beyond
/// anything physical, the next sigma-point propagation overflowed, and every later prediction
/// failed the same way. Here the same situation is built directly: an update that would leave
/// a rate beyond `max_body_rate_rad_s` is rolled back, named and counted, and the filter
/// keeps running from the last good state.
#[test]
fn an_update_that_throws_the_rate_beyond_plausible_is_rolled_back() {
    let cfg = config();
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let t0 = astro::time::Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("epoch");
    // Attitude sigma 1 rad, rate sigma 0.2 rad/s, correlation -0.95 on x (a long outage).
    let mut covariance = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for i in 0..3 {
        covariance[(i, i)] = 1.0;
        covariance[(i + 3, i + 3)] = 0.04;
        covariance[(i + 6, i + 6)] = 500.0 * 500.0;
    }
    covariance[(0, 3)] = -0.95 * 1.0 * 0.2;
    covariance[(3, 0)] = covariance[(0, 3)];
    let start = AttitudeEstimate {
        t: t0,
        q_body_from_eci: UnitQuaternion::identity(),
        omega_body_rad_s: Vector3::new(-0.8, 0.0, 0.0),
        mag_bias_nt: Vector3::zeros(),
        covariance,
    };
    filter.restore(&start).expect("valid estimate");
    // A tracker sample 1.5 rad about x away: NIS about 4 tan(1.5/4)^2 = 2.5 (gate 21.1 at
    // 3 dof, 0.9999), but the gain on w_x (about -0.19 s^-1) would take the rate to about
    // -1.1 rad/s, beyond the configured 1 rad/s.
    let q_meas = UnitQuaternion::from_scaled_axis(Vector3::new(1.5, 0.0, 0.0));
    let result = filter.update_star_tracker(q_meas.quaternion());
    match result {
        Err(AttitudeError::ImplausibleState { value, max, .. }) => {
            assert_eq!(max, cfg.max_body_rate_rad_s);
            assert!(value > max && value.is_finite(), "rate {value}");
        }
        other => panic!("expected a rollback, got {other:?}"),
    }
    // Rolled back exactly: the last good state, counted once.
    assert_eq!(filter.estimate().expect("initialised"), start);
    assert_eq!(filter.counters().star_tracker.rolled_back, 1);
    assert_eq!(filter.counters().star_tracker.accepted, 0);
    // The filter keeps running: a prediction and a plausible sample go through.
    filter
        .predict(t0.plus_seconds(1.0), &Vector3::zeros())
        .expect("prediction from the last good state");
    let est = filter.estimate().expect("initialised");
    assert!(est.omega_body_rad_s.norm() <= cfg.max_body_rate_rad_s);
    let near = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.01)) * est.q_body_from_eci;
    assert!(matches!(
        filter.update_star_tracker(near.quaternion()),
        Ok(UpdateOutcome::Accepted { .. })
    ));
}
