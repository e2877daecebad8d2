//! Recovery of the attitude filter without a star tracker (`attitude_ukf::filter`, "Coarse
//! attitude and recovery without a star tracker"), against the simple truth of
//! `test_support::attitude`: coarse starts from 10 to 180 deg settle on the sun and
//! magnetometer alone, a lone vector sample waits while the attitude is coarse across it, a
//! magnetometer alone tracks from a start inside the coarse threshold, a confidently wrong
//! filter re-initialises from the vector pair, and a prediction that fails for the filter's
//! own reasons re-initialises from the step's measurements while a bad input never does.

use attitude_ukf::{
    AttitudeConfig, AttitudeError, AttitudeEstimate, AttitudeUkf, InitSource, Measurements,
    UpdateOutcome,
};
use nalgebra::{SMatrix, UnitQuaternion, Vector3};
use test_support::attitude::{SensorPeriods, SensorTruth, Truth, slow_tumble_start};

/// Filter step, s.
const DT_S: f64 = 0.5;

/// Sun sensor and magnetometer at every step, no star tracker.
const VECTORS_ONLY: SensorPeriods = SensorPeriods {
    star_tracker: 0,
    magnetometer: 1,
    sun: 1,
};

fn truth(cfg: &AttitudeConfig, seed: u64) -> Truth {
    let (q0, w0) = slow_tumble_start();
    Truth::new(cfg, SensorTruth::matching(cfg), q0, w0, seed)
}

/// The true attitude rotated by `angle_deg` about the body diagonal, with zero rate and bias,
/// an isotropic attitude sigma `sigma_rad` and the configured rate and bias sigmas.
fn start_off_by(
    truth: &Truth,
    angle_deg: f64,
    sigma_rad: f64,
    cfg: &AttitudeConfig,
) -> AttitudeEstimate {
    let axis = Vector3::new(1.0, 1.0, 1.0).normalize();
    let mut covariance = SMatrix::<f64, 9, 9>::zeros();
    for i in 0..3 {
        covariance[(i, i)] = sigma_rad.powi(2);
        covariance[(i + 3, i + 3)] = cfg.initial_rate_sigma_rad_s.powi(2);
        covariance[(i + 6, i + 6)] = cfg.initial_mag_bias_sigma_nt.powi(2);
    }
    AttitudeEstimate {
        t: truth.epoch(),
        q_body_from_eci: UnitQuaternion::from_scaled_axis(axis * angle_deg.to_radians()) * truth.q,
        omega_body_rad_s: Vector3::zeros(),
        mag_bias_nt: Vector3::zeros(),
        covariance,
    }
}

/// The honest sigma of an offset: its GRP magnitude `4 tan(angle/4)`, rad (the filter's
/// error parameters), so the offset is a 1-sigma error along its axis.
fn honest_sigma_rad(angle_deg: f64) -> f64 {
    4.0 * (angle_deg.to_radians() / 4.0).tan()
}

/// Steps the filter `steps` times against the truth; returns the attitude error (deg) after
/// each step and the reports' re-initialisations.
fn fly(
    filter: &mut AttitudeUkf,
    truth: &mut Truth,
    steps: u64,
    periods: &SensorPeriods,
) -> (Vec<f64>, Vec<InitSource>) {
    let mut errors = Vec::with_capacity(steps as usize);
    let mut reinitialisations = Vec::new();
    for k in 1..=steps {
        let report = truth.step_filter(filter, k, periods, DT_S, |_| {});
        reinitialisations.extend(report.reinitialised);
        let est = filter.estimate().expect("initialised");
        errors.push(est.q_body_from_eci.angle_to(&truth.q).to_degrees());
    }
    (errors, reinitialisations)
}

#[test]
fn coarse_starts_from_10_to_180_deg_settle_below_1_deg_on_sun_and_magnetometer() {
    let cfg = AttitudeConfig::seam();
    for angle_deg in [10.0, 45.0, 90.0, 180.0] {
        for seed in 1..=5 {
            let mut truth = truth(&cfg, seed);
            let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
            filter
                .restore(&start_off_by(
                    &truth,
                    angle_deg,
                    honest_sigma_rad(angle_deg),
                    &cfg,
                ))
                .expect("valid start");
            let (errors, reinitialisations) = fly(&mut filter, &mut truth, 1200, &VECTORS_ONLY);
            let worst_last_minute = errors[1080..].iter().copied().fold(0.0, f64::max);
            let c = filter.counters();
            println!(
                "{angle_deg} deg, seed {seed}: error after three steps {:.2} deg, worst over \
                 540-600 s {worst_last_minute:.3} deg, {} pair updates, {} re-initialisations",
                errors[2],
                c.vector_pair.accepted,
                reinitialisations.len()
            );
            // Within `vector_reinitialise_after_gated` steps the QUEST pair has fixed the
            // attitude (sun 1 deg, magnetometer 150 nT widened by the 500 nT bias sigma: a few
            // degrees): by a pair update, or, from 180 deg, by a re-initialisation (a 180 deg
            // sigma puts the outer sigma points past 360 deg, the prediction folds them back,
            // the covariance shrinks and the pair is gated three times).
            //
            // Regression bounds, 2x the largest over the 20 seeded cases (`cargo test -p
            // attitude-ukf --test recovery -- --nocapture`): error after three steps 2.09 deg (180
            // deg, seed 1), worst over the last minute 0.093 deg (180 deg, seed 5), rate error at
            // the end 0.00071 deg/s (seed 3).
            let after = usize::try_from(cfg.vector_reinitialise_after_gated).expect("small");
            assert!(
                c.vector_pair.accepted + c.vector_reinitialisations >= 1,
                "coarse path not taken"
            );
            assert!(
                errors[after - 1] < 4.2,
                "{angle_deg} deg: {} deg after {after} steps (largest measured 2.09)",
                errors[after - 1]
            );
            // Then the ordinary vector updates bring it to a few tenths of a degree (the
            // requirement's 1 deg stretch line is met with a margin of 5).
            assert!(
                worst_last_minute < 0.19,
                "{angle_deg} deg, seed {seed}: {worst_last_minute} deg (largest measured 0.093)"
            );
            let est = filter.estimate().expect("initialised");
            let rate_error_deg_s = (est.omega_body_rad_s - truth.w).norm().to_degrees();
            println!(
                "{angle_deg} deg, seed {seed}: rate error at 600 s {rate_error_deg_s:.5} deg/s"
            );
            assert!(
                rate_error_deg_s < 0.0015,
                "rate error {rate_error_deg_s} deg/s (largest measured 0.00071)"
            );
        }
    }
}

#[test]
fn a_lone_magnetometer_sample_waits_while_the_attitude_is_coarse() {
    let cfg = AttitudeConfig::seam();
    let mut truth = truth(&cfg, 11);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    filter
        .restore(&start_off_by(&truth, 45.0, honest_sigma_rad(45.0), &cfg))
        .expect("valid start");
    let mut predicted_only = filter.clone();
    truth.advance(DT_S);
    let meas = Measurements {
        mag_body_nt: Some(truth.magnetometer()),
        ..Measurements::default()
    };
    let torque = Vector3::zeros();
    let report = filter
        .step(truth.epoch(), &torque, &meas, &truth.refs())
        .expect("step");
    assert_eq!(report.magnetometer, Some(Ok(UpdateOutcome::SkippedCoarse)));
    assert_eq!(report.vector_pair, None);
    assert_eq!(filter.counters().magnetometer.skipped_coarse, 1);
    assert_eq!(filter.counters().magnetometer.accepted, 0);
    // Nothing but the prediction touched the state.
    predicted_only
        .predict(truth.epoch(), &torque)
        .expect("prediction");
    assert_eq!(filter.estimate(), predicted_only.estimate());
    // With a fine attitude the same sample is applied.
    let mut fine = AttitudeUkf::new(&cfg).expect("valid config");
    fine.restore(&start_off_by(&truth, 0.5, 1f64.to_radians(), &cfg))
        .expect("valid start");
    truth.advance(DT_S);
    let meas = Measurements {
        mag_body_nt: Some(truth.magnetometer()),
        ..Measurements::default()
    };
    let report = fine
        .step(truth.epoch(), &torque, &meas, &truth.refs())
        .expect("step");
    assert!(matches!(
        report.magnetometer,
        Some(Ok(UpdateOutcome::Accepted { .. }))
    ));
}

#[test]
fn a_confidently_wrong_filter_reinitialises_from_the_vector_pair() {
    let cfg = AttitudeConfig::seam();
    let mut truth = truth(&cfg, 12);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    // 20 deg off with a 0.3 deg sigma: every sun and magnetometer sample is far beyond the gate.
    filter
        .restore(&start_off_by(&truth, 20.0, 0.3f64.to_radians(), &cfg))
        .expect("valid start");
    let (errors, reinitialisations) = fly(&mut filter, &mut truth, 600, &VECTORS_ONLY);
    let c = filter.counters();
    println!(
        "gated sun {} magnetometer {} pair {}, re-initialisations {reinitialisations:?}, \
         error {:.3} deg at 300 s",
        c.sun.gated, c.magnetometer.gated, c.vector_pair.gated, errors[599]
    );
    assert_eq!(reinitialisations, vec![InitSource::Quest]);
    assert_eq!(c.vector_reinitialisations, 1);
    // Both sensors gated `vector_reinitialise_after_gated` (3) times, then the pair check.
    let after = u64::from(cfg.vector_reinitialise_after_gated);
    assert_eq!((c.sun.gated, c.magnetometer.gated), (after, after));
    assert_eq!(c.vector_pair.gated, 1);
    // Regression bound, 2x the 0.067 deg this seeded run measured (`cargo test -p attitude-ukf
    // --test recovery -- --nocapture`).
    assert!(
        errors[599] < 0.14,
        "{} deg at 300 s (measured 0.067)",
        errors[599]
    );
}

#[test]
fn a_faulty_magnetometer_never_replaces_a_tracker_attitude() {
    let cfg = AttitudeConfig::seam();
    let mut truth = truth(&cfg, 14);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let all = SensorPeriods {
        star_tracker: 1,
        magnetometer: 1,
        sun: 1,
    };
    let first = truth.measurements(0, &all);
    filter
        .initialise(truth.epoch(), &first, &truth.refs())
        .expect("tracker start");
    fly(&mut filter, &mut truth, 120, &all);
    // The magnetometer fails: 5000 nT added on x, beyond its gate at every sample.
    let mut worst_deg: f64 = 0.0;
    for k in 1..=120 {
        let report = truth.step_filter(&mut filter, k, &all, DT_S, |meas| {
            meas.mag_body_nt = meas.mag_body_nt.map(|m| m + Vector3::new(5000.0, 0.0, 0.0));
        });
        assert_eq!(report.reinitialised, None, "step {k}");
        let est = filter.estimate().expect("initialised");
        worst_deg = worst_deg.max(est.q_body_from_eci.angle_to(&truth.q).to_degrees());
    }
    let c = filter.counters();
    println!(
        "faulty magnetometer: {} gated, {} pair checks, worst error {worst_deg:.4} deg",
        c.magnetometer.gated,
        c.vector_pair.accepted + c.vector_pair.gated
    );
    assert!(
        c.magnetometer.gated >= 100,
        "{} gated",
        c.magnetometer.gated
    );
    assert_eq!(c.vector_reinitialisations, 0);
    assert_eq!(c.vector_pair.accepted + c.vector_pair.gated, 0);
    // Regression bound, 2x the 0.0055 deg this seeded run measured (`cargo test -p attitude-ukf
    // --test recovery -- --nocapture`).
    assert!(worst_deg < 0.011, "{worst_deg} deg (measured 0.0055)");
}

#[test]
fn a_failed_prediction_reinitialises_from_the_step_and_a_bad_input_never_does() {
    let cfg = AttitudeConfig::seam();
    let mut truth = truth(&cfg, 13);
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let first = truth.measurements(0, &VECTORS_ONLY);
    filter
        .initialise(truth.epoch(), &first, &truth.refs())
        .expect("QUEST start");
    fly(&mut filter, &mut truth, 20, &VECTORS_ONLY);
    let torque = Vector3::zeros();

    // An outage longer than max_predict_interval_s with nothing to start from: refused, the
    // state kept.
    let before = filter.estimate();
    truth.advance(cfg.max_predict_interval_s + 60.0);
    let nothing = Measurements::default();
    let refused = filter.step(truth.epoch(), &torque, &nothing, &truth.refs());
    assert!(matches!(refused, Err(AttitudeError::TimeJump { .. })));
    assert_eq!(filter.estimate(), before);
    // The next step with a sun and magnetometer pair starts again by QUEST, at its own time.
    truth.advance(DT_S);
    let meas = truth.measurements(1, &VECTORS_ONLY);
    let report = filter
        .step(truth.epoch(), &torque, &meas, &truth.refs())
        .expect("re-initialised");
    assert_eq!(report.reinitialised, Some(InitSource::Quest));
    assert_eq!(filter.counters().prediction_reinitialisations, 1);
    let est = filter.estimate().expect("initialised");
    assert_eq!(est.t, truth.epoch());
    let quest_error_deg = est.q_body_from_eci.angle_to(&truth.q).to_degrees();
    println!("re-initialised by QUEST after the outage: error {quest_error_deg:.3} deg");
    // Measured 2.708 deg (`cargo test -p attitude-ukf --test recovery -- --nocapture`): 5 deg is
    // already within 2x of it.
    assert!(quest_error_deg < 5.0, "{quest_error_deg} deg");

    // A time going backwards is a bad input: refused, no re-initialisation.
    let before = filter.estimate();
    let earlier = truth.epoch().plus_seconds(-1.0);
    let refused = filter.step(earlier, &torque, &meas, &truth.refs());
    assert!(matches!(
        refused,
        Err(AttitudeError::TimeWentBackwards { .. })
    ));
    assert_eq!(filter.estimate(), before);
    // So is a non-finite torque.
    let later = truth.epoch().plus_seconds(DT_S);
    let nan_torque = Vector3::new(f64::NAN, 0.0, 0.0);
    let refused = filter.step(later, &nan_torque, &meas, &truth.refs());
    assert!(matches!(refused, Err(AttitudeError::NonFinite(_))));
    assert_eq!(filter.estimate(), before);
    assert_eq!(filter.counters().prediction_reinitialisations, 1);

    // A predicted rate beyond max_body_rate_rad_s (0.95 rad/s about x, spun up by 0.05 N m on
    // the 0.035 kg m^2 axis) is a divergence: rolled back, and the star tracker of the step
    // starts the filter again.
    let mut spinning = filter.estimate().expect("initialised");
    spinning.omega_body_rad_s = Vector3::new(0.95, 0.0, 0.0);
    filter.restore(&spinning).expect("valid estimate");
    truth.advance(DT_S);
    let spin_up = Vector3::new(0.05, 0.0, 0.0);
    // That prediction alone is refused as implausible ...
    let mut alone = filter.clone();
    assert!(matches!(
        alone.predict(truth.epoch(), &spin_up),
        Err(AttitudeError::ImplausibleState { .. })
    ));
    // ... and within a step it re-initialises from the step's tracker sample.
    let meas = Measurements {
        star_tracker: Some(truth.star_tracker()),
        ..Measurements::default()
    };
    let report = filter
        .step(truth.epoch(), &spin_up, &meas, &truth.refs())
        .expect("re-initialised");
    assert_eq!(report.reinitialised, Some(InitSource::StarTracker));
    assert_eq!(filter.counters().prediction_reinitialisations, 2);
    let est = filter.estimate().expect("initialised");
    assert!(est.omega_body_rad_s.norm() < cfg.max_body_rate_rad_s);
    let tracker_error_deg = est.q_body_from_eci.angle_to(&truth.q).to_degrees();
    println!(
        "re-initialised from the tracker after the divergence: error {tracker_error_deg:.4} deg"
    );
    // Regression bound, 2x the 0.0190 deg this seeded run measured (`cargo test -p attitude-ukf
    // --test recovery -- --nocapture`).
    assert!(
        tracker_error_deg < 0.04,
        "{tracker_error_deg} deg (measured 0.0190)"
    );
}

#[test]
fn a_magnetometer_alone_tracks_from_a_start_inside_the_coarse_threshold() {
    let cfg = AttitudeConfig::seam();
    let mag_only = SensorPeriods {
        star_tracker: 0,
        magnetometer: 1,
        sun: 0,
    };
    for seed in 1..=5 {
        let mut truth = truth(&cfg, 20 + seed);
        let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
        filter
            .restore(&start_off_by(&truth, 2.0, honest_sigma_rad(2.0), &cfg))
            .expect("valid start");
        // 20 min at 2 Hz: the field direction turns in body axes with the tumble and along
        // the orbit, so every axis is seen in turn.
        let (errors, _) = fly(&mut filter, &mut truth, 2400, &mag_only);
        let c = filter.counters();
        let worst_last_minutes = errors[2160..].iter().copied().fold(0.0, f64::max);
        println!(
            "seed {seed}: {} magnetometer updates, {} skipped, worst over the last 2 min \
             {worst_last_minutes:.3} deg",
            c.magnetometer.accepted, c.magnetometer.skipped_coarse
        );
        // The spread across the field stays fine, so no sample waits.
        assert_eq!(c.magnetometer.skipped_coarse, 0);
        // Regression bound, 2x the largest over the 5 seeds (0.282 deg, seed 1) measured with
        // `cargo test -p attitude-ukf --test recovery -- --nocapture`; the 1 deg stretch line is
        // met with a margin of 3.5.
        assert!(
            worst_last_minutes < 0.57,
            "seed {seed}: {worst_last_minutes} deg (largest measured 0.282)"
        );
    }
}
