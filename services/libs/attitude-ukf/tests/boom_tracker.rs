//! The boom star tracker alone (issue 3; `aods sim --sensors st2` diverged to ~125 deg): no
//! gyro, no other sensor, a slow 0.1 Hz tracker with anisotropic noise (30 arcsec across,
//! 200 arcsec about its boresight, here body y) and 30-minute outages (Earth/Sun exclusions)
//! while the spacecraft turns at 0.7 deg/s. The rate must come from the quaternion sequence:
//! the filter acquires it from the first pair of samples and re-acquires from the tracker
//! after consecutive gate rejections (`attitude_ukf::filter`, "Rate acquisition and
//! recovery"). The truth is the simple one of `test_support::attitude` (same rigid-body model,
//! the configured disturbance torque, seeded noise).

use attitude_ukf::{AttitudeConfig, AttitudeEstimate, AttitudeUkf, UpdateOutcome};
use nalgebra::{UnitQuaternion, Vector3};
use test_support::attitude::{SensorPeriods, SensorTruth, Truth};

/// Filter step, s.
const DT_S: f64 = 1.0;
/// Tracker period in steps: 0.1 Hz.
const TRACKER_PERIOD: u64 = 10;
/// Visibility pattern: the tracker gives samples for 10 minutes, then is out for 30.
const VISIBLE_S: f64 = 600.0;
const OUTAGE_S: f64 = 1800.0;
/// Three visibility cycles (2 h) after the first window.
const STEPS: u64 = 4 * 2400;

fn arcsec(a: f64) -> f64 {
    a.to_radians() / 3600.0
}

/// SEAM defaults with the boom tracker's noise about body x, y (its boresight), z.
fn config() -> AttitudeConfig {
    AttitudeConfig {
        star_tracker_sigma_rad: [arcsec(30.0), arcsec(200.0), arcsec(30.0)],
        initial_attitude_sigma_rad: 30f64.to_radians(),
        initial_rate_sigma_rad_s: 1f64.to_radians(),
        ..AttitudeConfig::seam()
    }
}

fn visible(t_s: f64) -> bool {
    t_s % (VISIBLE_S + OUTAGE_S) < VISIBLE_S
}

/// 0.7 deg/s about an axis off every principal axis (so Euler's coupling moves the rate).
fn true_start() -> (UnitQuaternion<f64>, Vector3<f64>) {
    (
        UnitQuaternion::from_euler_angles(0.4, 1.1, -2.0),
        Vector3::new(0.6, -0.5, 0.62).normalize() * 0.7f64.to_radians(),
    )
}

struct Run {
    /// (t_s, attitude error deg, attitude NEES, tracker outcome if a sample arrived).
    samples: Vec<(f64, f64, f64, Option<UpdateOutcome>)>,
}

fn run(filter: &mut AttitudeUkf, truth: &mut Truth, steps: u64) -> Run {
    let periods = SensorPeriods {
        star_tracker: TRACKER_PERIOD,
        magnetometer: 0,
        sun: 0,
    };
    let mut samples = Vec::with_capacity(steps as usize);
    for k in 1..=steps {
        // No known torque (the common profile would spin the body up over hours): the truth
        // is torque-free but for the configured random disturbance.
        let torque = Vector3::zeros();
        truth.advance_under(DT_S, &torque);
        let mut meas = truth.measurements(k, &periods);
        if !visible(truth.t_s) {
            meas.star_tracker = None;
        }
        if !filter.is_initialised() {
            if let Some(q) = meas.star_tracker {
                filter
                    .initialise_from_star_tracker(truth.epoch(), &q)
                    .expect("valid sample");
            }
            continue;
        }
        let report = filter
            .step(truth.epoch(), &torque, &meas, &truth.refs())
            .expect("step");
        let est = filter.estimate().expect("initialised");
        let error = attitude_ukf::quaternion::attitude_residual(&truth.q, &est.q_body_from_eci);
        let p_att = est.covariance.fixed_view::<3, 3>(0, 0).into_owned();
        let nees = ukf::nees(&error, &p_att).expect("positive definite");
        let outcome = report.star_tracker.map(|r| r.expect("plausible sample"));
        samples.push((
            truth.t_s,
            est.q_body_from_eci.angle_to(&truth.q).to_degrees(),
            nees,
            outcome,
        ));
    }
    Run { samples }
}

#[test]
fn boom_tracker_alone_converges_and_stays_converged_through_30_minute_outages() {
    let cfg = config();
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let (q0, w0) = true_start();
    let mut truth = Truth::new(&cfg, SensorTruth::matching(&cfg), q0, w0, 41);
    let run = run(&mut filter, &mut truth, STEPS);
    let c = filter.counters();
    println!("counters: {c:?}");
    // Acquired once from the first pair, never lost: no re-acquisition was needed.
    assert_eq!(c.tracker_rate_acquisitions, 1, "{c:?}");
    assert_eq!(c.tracker_reacquisitions, 0, "{c:?}");
    // Every sample after the first window is accepted by the 99.99 % gate, including the
    // first one after each 30-minute outage: the covariance grew honestly.
    let after_first_window = |t: f64| t > VISIBLE_S;
    let later: Vec<_> = run
        .samples
        .iter()
        .filter(|s| after_first_window(s.0))
        .filter_map(|s| s.3)
        .collect();
    let gated = later
        .iter()
        .filter(|o| matches!(o, UpdateOutcome::Gated { .. }))
        .count();
    println!(
        "samples after the first window: {}, gated {gated}",
        later.len()
    );
    assert!(later.len() > 150, "{} samples", later.len());
    assert_eq!(gated, 0);
    // Converged: inside the later windows (from 60 s after a window opens) the error RMS is
    // below 0.028 deg, half the 200 arcsec (0.056 deg) sigma of one sample about y: the filter
    // must average at least about four samples through the dynamics (measured: 0.020 deg).
    let in_window: Vec<f64> = run
        .samples
        .iter()
        .filter(|s| after_first_window(s.0) && visible(s.0) && visible(s.0 - 60.0))
        .map(|s| s.1)
        .collect();
    let rms = (in_window.iter().map(|e| e * e).sum::<f64>() / in_window.len() as f64).sqrt();
    let worst_outage = run
        .samples
        .iter()
        .filter(|s| after_first_window(s.0) && !visible(s.0))
        .map(|s| s.1)
        .fold(0.0, f64::max);
    println!("in-window RMS {rms:.4} deg, worst error in an outage {worst_outage:.3} deg");
    assert!(rms < 0.028, "in-window RMS {rms} deg");
    // Stays converged and honest through the outages: the attitude NEES (3 dof) of every
    // step after the first window stays below the 99.9 % chi-square quantile 16.27 in at
    // least 99 % of the steps (a consistent filter: 99.9 %; the margin covers the
    // correlation of consecutive steps).
    let nees: Vec<f64> = run
        .samples
        .iter()
        .filter(|s| after_first_window(s.0))
        .map(|s| s.2)
        .collect();
    let inside = nees.iter().filter(|&&n| n < 16.27).count() as f64 / nees.len() as f64;
    let mean = nees.iter().sum::<f64>() / nees.len() as f64;
    println!("NEES: mean {mean:.2}, fraction below 16.27: {inside:.4}");
    assert!(inside >= 0.99, "fraction {inside}");
}

#[test]
fn a_lost_filter_reacquires_from_the_trusted_tracker_after_consecutive_gated_samples() {
    let cfg = config();
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    let (q0, w0) = true_start();
    let mut truth = Truth::new(&cfg, SensorTruth::matching(&cfg), q0, w0, 42);
    // A lost filter: 20 deg off in attitude and with the rate reversed, but confident
    // (0.01 deg, 0.001 deg/s sigmas), so every tracker sample is gated.
    let mut covariance = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for i in 0..3 {
        covariance[(i, i)] = 0.01f64.to_radians().powi(2);
        covariance[(i + 3, i + 3)] = 0.001f64.to_radians().powi(2);
        covariance[(i + 6, i + 6)] = cfg.initial_mag_bias_sigma_nt.powi(2);
    }
    let lost = AttitudeEstimate {
        t: truth.epoch(),
        q_body_from_eci: UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.35)) * q0,
        omega_body_rad_s: -w0,
        mag_bias_nt: Vector3::zeros(),
        covariance,
    };
    filter.restore(&lost).expect("valid estimate");
    let run = run(&mut filter, &mut truth, 2400);
    let c = filter.counters();
    println!("counters: {c:?}");
    // The first three samples (0-30 s) are gated, then the filter re-acquires from the third
    // with the rate from the pair of the second and third.
    assert_eq!(c.star_tracker.gated, 3, "{c:?}");
    assert_eq!(c.tracker_reacquisitions, 1, "{c:?}");
    assert_eq!(c.tracker_rate_acquisitions, 1, "{c:?}");
    // After the re-acquisition every sample is accepted and, from 60 s on in the window, the
    // error RMS is below 0.056 deg, the sigma of one sample about y (200 arcsec): the
    // filter is back to doing better than a single sample.
    let late: Vec<f64> = run
        .samples
        .iter()
        .filter(|s| s.0 > 90.0 && visible(s.0))
        .map(|s| s.1)
        .collect();
    let late_rms = (late.iter().map(|e| e * e).sum::<f64>() / late.len() as f64).sqrt();
    println!("in-window error RMS after re-acquisition: {late_rms:.4} deg");
    // Regression bound, 2x the 0.0229 deg this seeded run measured (`cargo test -p attitude-ukf
    // --test boom_tracker -- --nocapture`).
    assert!(late_rms < 0.046, "{late_rms} deg (measured 0.0229)");
    // The run ends as the second window opens, after a 30-minute outage: the rate error is
    // inside the filter's own rate covariance (NEES below the 3-dof 99.9 % quantile 16.27).
    let est = filter.estimate().expect("initialised");
    let rate_error = est.omega_body_rad_s - truth.w;
    let rate_nees = ukf::nees(
        &rate_error,
        &est.covariance.fixed_view::<3, 3>(3, 3).into_owned(),
    )
    .expect("positive definite");
    println!(
        "rate error at the end: {:.5} deg/s, NEES {rate_nees:.2}",
        rate_error.norm().to_degrees()
    );
    assert!(rate_nees < 16.27, "rate NEES {rate_nees}");
}
