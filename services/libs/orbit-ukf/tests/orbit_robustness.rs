//! Robustness of the orbit filter: NaN/Inf and absurd fixes, a 5 km outlier, time going backwards
//! or jumping, a non-positive-definite initial covariance, a restored state with an indefinite
//! covariance, the integration-step bounds, the frame conversion of a noise-free fix, and the state
//! at requested times before and after the epoch.

use astro::forces::ForceModel;
use nalgebra::{SMatrix, SVector, Vector3};
use orbit_ukf::{
    GpsMeasurement, MAX_STEP_S, MAX_STEPS_PER_PREDICTION, MIN_STEP_S, OrbitError, OrbitUkf,
    position_sigma_3d_m,
};
use test_support::orbit::*;
use ukf::{Repair, UkfError, cholesky_lower};

const Q_PSD: f64 = 1e-8;

/// A filter that has converged on 10 fixes, its truth, and a noise-free receiver.
fn converged() -> (OrbitUkf, Truth, Receiver) {
    let t0 = t0();
    let mut truth = Truth::new(
        ForceModel::new(&filter_forces()).expect("forces"),
        t0,
        seam_initial_state(),
    );
    let mut receiver = Receiver::new(7, GPS_SIGMA_POSITION_M, GPS_SIGMA_VELOCITY_M_S);
    let mut filter = OrbitUkf::from_first_fix(
        &filter_config(filter_forces(), Q_PSD),
        &receiver.fix(t0, &truth.state),
        1.0,
    )
    .expect("filter");
    for k in 1..=10 {
        let t = t0.plus_seconds(f64::from(k));
        truth.advance_to(t);
        filter
            .update_gps(&receiver.fix(t, &truth.state))
            .expect("fix");
    }
    (filter, truth, Receiver::new(8, 1e-9, 1e-12))
}

fn snapshot(f: &OrbitUkf) -> (SVector<f64, 6>, SMatrix<f64, 6, 6>, astro::time::Epoch) {
    (*f.state(), *f.covariance(), f.epoch())
}

#[test]
fn non_finite_and_absurd_fixes_are_rejected_with_state_unchanged() {
    let (mut f, mut truth, mut rx) = converged();
    let t = f.epoch().plus_seconds(1.0);
    truth.advance_to(t);
    let good = rx.fix(t, &truth.state);
    let before = snapshot(&f);
    let mut bad_fixes = Vec::new();
    for i in 0..3 {
        for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut fix = good;
            fix.r_ecef_m[i] = value;
            bad_fixes.push(fix);
            let mut fix = good;
            fix.v_ecef_m_s[i] = value;
            bad_fixes.push(fix);
        }
    }
    bad_fixes.push(GpsMeasurement {
        gps_time_s: f64::NAN,
        ..good
    });
    for fix in &bad_fixes {
        assert_eq!(
            f.update_gps(fix),
            Err(OrbitError::NonFiniteInput { what: "GPS fix" })
        );
    }
    assert_eq!(f.stats().rejected_non_finite, bad_fixes.len() as u64);
    // Absurd but finite: the Moon's distance, the Earth's centre, 100 km/s.
    for fix in [
        GpsMeasurement {
            r_ecef_m: good.r_ecef_m * 55.0,
            ..good
        },
        GpsMeasurement {
            r_ecef_m: Vector3::zeros(),
            ..good
        },
        GpsMeasurement {
            v_ecef_m_s: good.v_ecef_m_s.normalize() * 1e5,
            ..good
        },
    ] {
        assert!(matches!(
            f.update_gps(&fix),
            Err(OrbitError::ImplausibleFix { .. })
        ));
    }
    assert_eq!(f.stats().rejected_implausible, 3);
    assert_eq!(snapshot(&f), before);
    // The good fix is still accepted afterwards.
    f.update_gps(&good).expect("good fix accepted");
}

#[test]
fn five_km_outlier_is_gated_and_leaves_a_pure_prediction() {
    let (mut f, mut truth, mut rx) = converged();
    let t = f.epoch().plus_seconds(1.0);
    truth.advance_to(t);
    let mut fix = rx.fix(t, &truth.state);
    fix.r_ecef_m += Vector3::new(3.0e3, 4.0e3, 0.0); // 5 km
    let (x_pred, p_pred) = f.estimate_at(t).expect("prediction");
    let gated_before = f.engine_stats().rejected_gate;
    match f.update_gps(&fix) {
        Err(OrbitError::Gated { nis, threshold }) => assert!(nis > threshold, "{nis} {threshold}"),
        other => panic!("expected a gate rejection, got {other:?}"),
    }
    assert_eq!(f.engine_stats().rejected_gate, gated_before + 1);
    // The filter is now the pure prediction to the fix time (bit-identical: same computation).
    assert_eq!(f.epoch(), t);
    assert_eq!(*f.state(), x_pred);
    assert_eq!(*f.covariance(), p_pred);
}

#[test]
fn time_backwards_and_jumps_are_rejected() {
    let (mut f, mut truth, mut rx) = converged();
    let before = snapshot(&f);
    let earlier = f.epoch().plus_seconds(-5.0);
    let old_fix = rx.fix(earlier, &truth.state);
    assert!(
        matches!(f.update_gps(&old_fix), Err(OrbitError::TimeBackwards { dt_s }) if (dt_s + 5.0).abs() < 1e-6)
    );
    assert!(matches!(
        f.predict_to(earlier),
        Err(OrbitError::TimeBackwards { .. })
    ));
    let far = f.epoch().plus_seconds(7.0 * 3600.0);
    truth.advance_to(far);
    assert!(
        matches!(f.update_gps(&rx.fix(far, &truth.state)), Err(OrbitError::TimeJump { max_s, .. }) if max_s == 6.0 * 3600.0)
    );
    assert!(matches!(
        f.estimate_at(far),
        Err(OrbitError::TimeJump { .. })
    ));
    assert_eq!(f.stats().rejected_time, 3);
    assert_eq!(snapshot(&f), before);
}

#[test]
fn non_positive_definite_initial_covariance_and_bad_config_are_refused() {
    let config = filter_config(filter_forces(), Q_PSD);
    let mut p0 = SMatrix::<f64, 6, 6>::identity();
    p0[(0, 1)] = 2.0;
    p0[(1, 0)] = 2.0;
    assert_eq!(
        OrbitUkf::new(&config, t0(), seam_initial_state(), p0).err(),
        Some(OrbitError::Ukf(UkfError::CovarianceNotPositiveDefinite))
    );
    let mut bad = config.clone();
    bad.gps_sigma_position_m = 0.0;
    assert_eq!(
        OrbitUkf::new(&bad, t0(), seam_initial_state(), SMatrix::identity()).err(),
        Some(OrbitError::InvalidConfig {
            field: "gps_sigma_position_m"
        })
    );
    let mut bad = config;
    bad.gate_probability = 1.0;
    assert_eq!(
        OrbitUkf::new(&bad, t0(), seam_initial_state(), SMatrix::identity()).err(),
        Some(OrbitError::InvalidConfig {
            field: "gate_probability"
        })
    );
}

#[test]
fn noise_free_fix_converts_back_to_the_gcrf_truth() {
    // Receiver ECEF (state_gcrf_to_itrf) and filter GCRF (state_itrf_to_gcrf) are inverse
    // frame chains: the round trip through a GPS-seconds time tag (f64 resolution 2.4e-7 s at
    // 1.4e9 s, i.e. 2 mm along track) must return the truth to 1 cm and 1e-5 m/s.
    let truth = seam_initial_state();
    let mut rx = Receiver::new(1, 1e-12, 1e-15);
    let f = OrbitUkf::from_first_fix(
        &filter_config(filter_forces(), Q_PSD),
        &rx.fix(t0(), &truth),
        1.0,
    )
    .expect("filter");
    let error = f.state() - truth;
    assert!(
        error.fixed_rows::<3>(0).norm() < 1e-2,
        "position {}",
        error.fixed_rows::<3>(0).norm()
    );
    assert!(
        error.fixed_rows::<3>(3).norm() < 1e-5,
        "velocity {}",
        error.fixed_rows::<3>(3).norm()
    );
    // R in GCRF keeps the ECEF variances (a rotation) plus the small w x r coupling.
    let p = f.covariance();
    assert!((p.fixed_view::<3, 3>(0, 0).trace() - 3.0 * GPS_SIGMA_POSITION_M.powi(2)).abs() < 1e-6);
}

#[test]
fn estimate_at_any_time_before_and_after_the_epoch() {
    let (f, mut truth, _) = converged();
    let before = snapshot(&f);
    // Forward 10 min: the prediction follows the (same-model) truth to within a few sigma and
    // its sigma has grown; the filter itself is unchanged.
    let later = f.epoch().plus_seconds(600.0);
    let (x_later, p_later) = f.estimate_at(later).expect("forward");
    truth.advance_to(later);
    let error = position_error_m(&x_later, &truth.state);
    let sigma_later = position_sigma_3d_m(&p_later);
    println!("10 min prediction: error {error:.3} m, 3D sigma {sigma_later:.3} m");
    assert!(sigma_later > position_sigma_3d_m(f.covariance()));
    // Regression bound, 2x the ratio this seeded run measured (`cargo test -p orbit-ukf --test
    // orbit_robustness -- --nocapture`): error 22.5 m against a 3D sigma of 16.9 m, 1.33 sigma.
    assert!(
        error < 2.7 * sigma_later,
        "error {error} m vs sigma {sigma_later} m (measured 1.33 sigma)"
    );
    assert_eq!(snapshot(&f), before);
    // Backward 10 min then forward again returns to the epoch state (RK7(8) at 60 s: below a
    // millimetre per orbit, docs/reference.md section 5; 1 cm allows for the round trip).
    let earlier = f.epoch().plus_seconds(-600.0);
    let (x_earlier, p_earlier) = f.estimate_at(earlier).expect("backward");
    assert!(position_sigma_3d_m(&p_earlier) > position_sigma_3d_m(f.covariance()));
    let mut g = OrbitUkf::new(f.config(), earlier, x_earlier, p_earlier).expect("filter");
    g.predict_to(before.2).expect("forward again");
    assert!(
        position_error_m(g.state(), &before.0) < 1e-2,
        "{}",
        position_error_m(g.state(), &before.0)
    );
}

/// `p` with its smallest eigenvalue replaced by `new_eigenvalue` (same eigenvector).
fn with_smallest_eigenvalue(p: &SMatrix<f64, 6, 6>, new_eigenvalue: f64) -> SMatrix<f64, 6, 6> {
    let eigen = p.symmetric_eigen();
    let k = eigen.eigenvalues.imin();
    let v = eigen.eigenvectors.column(k).into_owned();
    p + (new_eigenvalue - eigen.eigenvalues[k]) * v * v.transpose()
}

#[test]
fn restored_indefinite_covariance_is_repaired_or_refused_and_the_filter_keeps_running() {
    let (mut f, mut truth, mut rx) = converged();
    let (x, p, epoch) = snapshot(&f);
    // Restoring the filter's own estimate (the critical-data-store round trip) changes nothing.
    assert_eq!(f.restore(epoch, &x, &p), Ok(Repair::None));
    assert_eq!(snapshot(&f), (x, p, epoch));

    // Slightly indefinite, as storage rounding could leave it: the smallest eigenvalue
    // lambda_min becomes -1e-9 lambda_min. Jitter eps * P_ii with eps <= 1e-6 exceeds that
    // (every P_ii >= lambda_min), so the ladder must repair it.
    let lambda_min = p.symmetric_eigen().eigenvalues.min();
    let mut slightly = with_smallest_eigenvalue(&p, -1e-9 * lambda_min);
    slightly[(0, 3)] *= 1.0 + 1e-12; // and a rounding asymmetry
    assert!(
        cholesky_lower(&slightly).is_none(),
        "test matrix must be indefinite"
    );
    let repair = f.restore(epoch, &x, &slightly).expect("repaired");
    assert!(matches!(repair, Repair::Jitter { .. }), "{repair:?}");
    assert!(cholesky_lower(f.covariance()).is_some());
    // The repair is tiny: the position sigma is unchanged to 1e-6 relative.
    let sigma = position_sigma_3d_m(&p);
    assert!((position_sigma_3d_m(f.covariance()) - sigma).abs() < 1e-6 * sigma);

    // Badly indefinite (an eigenvalue of -100 m^2-scale), NaN, or an implausible state: refused,
    // filter unchanged.
    let repaired = snapshot(&f);
    let badly = with_smallest_eigenvalue(&p, -100.0);
    assert_eq!(
        f.restore(epoch, &x, &badly),
        Err(OrbitError::Ukf(UkfError::CovarianceNotPositiveDefinite))
    );
    let mut nan = p;
    nan[(2, 2)] = f64::NAN;
    assert_eq!(
        f.restore(epoch, &x, &nan),
        Err(OrbitError::Ukf(UkfError::NonFiniteInput {
            what: "covariance"
        }))
    );
    let mut inside_earth = x;
    inside_earth.fixed_rows_mut::<3>(0).scale_mut(0.5);
    assert!(matches!(
        f.restore(epoch, &inside_earth, &p),
        Err(OrbitError::ImplausibleFix { .. })
    ));
    assert_eq!(snapshot(&f), repaired);

    // The filter keeps running on the repaired covariance: 30 more fixes (1 Hz) are all accepted
    // and the position error stays below 3 sigma of the GPS noise (30 m); regression bound 2.7 m,
    // 2x the 1.31 m this seeded run measured (`cargo test -p orbit-ukf --test orbit_robustness --
    // --nocapture`).
    for _ in 0..30 {
        let t = f.epoch().plus_seconds(1.0);
        truth.advance_to(t);
        f.update_gps(&rx.fix(t, &truth.state))
            .expect("fix accepted");
    }
    let error = position_error_m(f.state(), &truth.state);
    println!("after the repaired restore and 30 fixes: position error {error:.3} m");
    assert!(error < 2.7, "error {error} m (measured 1.31)");
    assert_eq!(f.engine_stats().rollbacks, 0);
}

#[test]
fn integration_step_and_prediction_length_are_bounded() {
    let config = filter_config(filter_forces(), Q_PSD);
    let build = |cfg: &orbit_ukf::OrbitUkfConfig| {
        OrbitUkf::new(cfg, t0(), seam_initial_state(), SMatrix::identity())
    };
    // A step below 1 s (a 6 h prediction at 1 ms would take hours: the hang of a flight
    // service), above 120 s, or not a number is refused naming the field and the bounds.
    for bad in [0.0, 1e-3, 0.999, 120.5, f64::NAN, f64::INFINITY, -60.0] {
        let cfg = orbit_ukf::OrbitUkfConfig {
            max_step_s: bad,
            ..config.clone()
        };
        match build(&cfg) {
            Err(OrbitError::StepOutOfRange {
                field: "max_step_s",
                min_s,
                max_s,
                ..
            }) => assert_eq!((min_s, max_s), (MIN_STEP_S, MAX_STEP_S)),
            other => panic!("step {bad} s: {other:?}"),
        }
    }
    // The bounds are accepted; 6 h at 1 s is exactly the step budget.
    for good in [MIN_STEP_S, MAX_STEP_S] {
        let cfg = orbit_ukf::OrbitUkfConfig {
            max_step_s: good,
            max_time_jump_s: 6.0 * 3600.0,
            ..config.clone()
        };
        assert!(build(&cfg).is_ok(), "step {good} s");
    }
    assert_eq!(6.0 * 3600.0 / MIN_STEP_S, MAX_STEPS_PER_PREDICTION);
    // A time-jump limit needing more steps than the budget is refused.
    let cfg = orbit_ukf::OrbitUkfConfig {
        max_step_s: MIN_STEP_S,
        max_time_jump_s: 6.0 * 3600.0 + 1.0,
        ..config
    };
    assert!(matches!(
        build(&cfg),
        Err(OrbitError::StepOutOfRange {
            field: "max_time_jump_s",
            ..
        })
    ));
}
