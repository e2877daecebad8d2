//! Failure paths: the repair ladder, rollback, rejection of NaN/Inf and gated measurements,
//! and the NIS/NEES helpers. Every rejection must leave state and covariance bit-identical
//! and increment its counter.

use nalgebra::{SMatrix, SVector, Vector3};
use ukf::{
    Gate, Repair, SigmaPoints, Step, Ukf, UkfError, cholesky_lower, nees, nis, repair_covariance,
};

type Filter = Ukf<3, 7>;

fn filter() -> Filter {
    let points = SigmaPoints::<3, 7>::scaled_symmetric(1.0, 2.0, 0.0).expect("valid");
    let p0 = SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::new(4.0, 1.0, 0.25));
    Ukf::new(points, Vector3::new(1.0, 2.0, 3.0), p0).expect("valid")
}

fn identity_propagation(_: &mut SMatrix<f64, 3, 7>) -> Result<(), UkfError> {
    Ok(())
}

fn r() -> SMatrix<f64, 3, 3> {
    SMatrix::<f64, 3, 3>::identity() * 0.01
}

#[test]
fn non_finite_measurements_are_rejected_and_counted() {
    let mut f = filter();
    let gate = Gate::<3>::chi_square(0.999).expect("valid");
    let (x0, p0) = (*f.state(), *f.covariance());
    let bad = [
        SVector::<f64, 3>::new(f64::NAN, 2.0, 3.0),
        Vector3::new(1.0, f64::INFINITY, 3.0),
        Vector3::new(1.0, 2.0, f64::NEG_INFINITY),
    ];
    for (n, z) in bad.iter().enumerate() {
        assert_eq!(
            f.update(z, &r(), &gate, |p| *p),
            Err(UkfError::NonFiniteMeasurement)
        );
        assert_eq!(f.stats().rejected_non_finite, n as u64 + 1);
    }
    let mut r_nan = r();
    r_nan[(1, 1)] = f64::NAN;
    assert_eq!(
        f.update(&Vector3::new(1.0, 2.0, 3.0), &r_nan, &gate, |p| *p),
        Err(UkfError::NonFiniteMeasurement)
    );
    // A measurement model that returns NaN is rejected the same way.
    assert_eq!(
        f.update(&Vector3::new(1.0, 2.0, 3.0), &r(), &gate, |_| {
            SVector::repeat(f64::NAN)
        }),
        Err(UkfError::NonFiniteMeasurement)
    );
    assert_eq!(f.stats().rejected_non_finite, 5);
    assert_eq!(f.stats().accepted, 0);
    assert_eq!((*f.state(), *f.covariance()), (x0, p0));
}

#[test]
fn outlier_is_gated_and_good_measurement_accepted() {
    let mut f = filter();
    let gate = Gate::<3>::chi_square(0.999).expect("valid");
    let (x0, p0) = (*f.state(), *f.covariance());
    // 50 sigma away in the first component: NIS = 100^2/(4 + 0.01) >> 16.27.
    let outlier = SVector::<f64, 3>::new(101.0, 2.0, 3.0);
    match f.update(&outlier, &r(), &gate, |p| *p) {
        Err(UkfError::InnovationGated { nis, threshold }) => {
            assert!((nis - 100.0 * 100.0 / 4.01).abs() < 1e-9 * nis, "nis {nis}");
            assert!((threshold - 16.266).abs() < 5e-4);
        }
        other => panic!("expected a gate rejection, got {other:?}"),
    }
    assert_eq!(f.stats().rejected_gate, 1);
    assert_eq!((*f.state(), *f.covariance()), (x0, p0));
    let report = f
        .update(&Vector3::new(1.5, 2.1, 2.9), &r(), &gate, |p| *p)
        .expect("accepted");
    assert_eq!(f.stats().accepted, 1);
    // NIS of the accepted one by hand: diagonal S = P + R.
    let by_hand = 0.5f64.powi(2) / 4.01 + 0.1f64.powi(2) / 1.01 + 0.1f64.powi(2) / 0.26;
    assert!(
        (report.nis - by_hand).abs() < 1e-12,
        "{} vs {by_hand}",
        report.nis
    );
}

#[test]
fn indefinite_process_noise_rolls_back_and_the_filter_keeps_running() {
    let mut f = filter();
    let (x0, p0) = (*f.state(), *f.covariance());
    // Q with a large negative eigenvalue forces a non-positive-definite predicted covariance.
    let q_bad = SMatrix::<f64, 3, 3>::from_diagonal(&Vector3::new(-10.0, 0.0, 0.0));
    assert_eq!(
        f.predict(&q_bad, identity_propagation),
        Err(UkfError::RolledBack {
            step: Step::Predict
        })
    );
    assert_eq!(f.stats().rollbacks, 1);
    assert_eq!(f.stats().predictions, 0);
    assert_eq!((*f.state(), *f.covariance()), (x0, p0));
    // Next steps work normally from the last good state.
    let q = SMatrix::<f64, 3, 3>::identity() * 0.1;
    assert_eq!(f.predict(&q, identity_propagation), Ok(Repair::None));
    f.update(&Vector3::new(1.1, 2.0, 3.0), &r(), &Gate::disabled(), |p| {
        *p
    })
    .expect("update");
    assert!(cholesky_lower(f.covariance()).is_some());
}

#[test]
fn perfect_measurement_collapse_is_repaired_without_nan() {
    // R = 0 and h = identity drive P - K S K^T to (numerically) zero: not positive definite.
    // The ladder must either jitter it back or roll back; never NaN, never a panic.
    let mut f = filter();
    let zero_r = SMatrix::<f64, 3, 3>::zeros();
    let outcome = f.update(
        &Vector3::new(1.2, 2.2, 3.2),
        &zero_r,
        &Gate::disabled(),
        |p| *p,
    );
    match outcome {
        Ok(report) => assert!(matches!(report.repair, Repair::Jitter { .. }), "{report:?}"),
        Err(e) => assert_eq!(e, UkfError::RolledBack { step: Step::Update }),
    }
    assert!(
        f.state()
            .iter()
            .chain(f.covariance().iter())
            .all(|v| v.is_finite())
    );
    assert!(cholesky_lower(f.covariance()).is_some());
    let q = SMatrix::<f64, 3, 3>::identity() * 0.1;
    f.predict(&q, identity_propagation)
        .expect("filter keeps running");
}

#[test]
fn ladder_rungs() {
    // Rung 1: an asymmetric but otherwise positive-definite matrix is symmetrised.
    let mut asym = SMatrix::<f64, 2, 2>::new(2.0, 0.5, 0.3, 1.0);
    assert_eq!(repair_covariance(&mut asym), Ok(Repair::Symmetrised));
    assert_eq!(asym[(0, 1)], 0.4);
    assert_eq!(asym[(1, 0)], 0.4);
    // Rung 2: a rank-one (singular) covariance gets the smallest jitter that works, and the
    // change is tiny relative to the diagonal.
    let v = SVector::<f64, 3>::new(1.0, 2.0, 3.0);
    let mut singular = v * v.transpose();
    let original = singular;
    match repair_covariance(&mut singular) {
        Ok(Repair::Jitter { relative }) => {
            assert!(relative <= 1e-8, "relative {relative}");
            for i in 0..3 {
                let change = singular[(i, i)] - original[(i, i)];
                assert!((change - relative * original[(i, i)]).abs() < 1e-12 * original[(i, i)]);
            }
        }
        other => panic!("expected jitter, got {other:?}"),
    }
    assert!(cholesky_lower(&singular).is_some());
    // Rung 3: clearly indefinite: refused.
    let mut indefinite = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0);
    assert_eq!(
        repair_covariance(&mut indefinite),
        Err(UkfError::CovarianceNotPositiveDefinite)
    );
    // Non-finite: refused at once.
    let mut nan = SMatrix::<f64, 2, 2>::new(1.0, f64::NAN, 0.0, 1.0);
    assert_eq!(
        repair_covariance(&mut nan),
        Err(UkfError::NonFiniteInput { what: "covariance" })
    );
}

#[test]
fn non_finite_propagation_and_inputs_are_rejected() {
    let mut f = filter();
    let (x0, p0) = (*f.state(), *f.covariance());
    let q = SMatrix::<f64, 3, 3>::identity() * 0.1;
    let nan_propagation = |chi: &mut SMatrix<f64, 3, 7>| -> Result<(), UkfError> {
        chi[(2, 4)] = f64::NAN;
        Ok(())
    };
    assert_eq!(
        f.predict(&q, nan_propagation),
        Err(UkfError::NonFinitePropagation)
    );
    let mut q_inf = q;
    q_inf[(0, 0)] = f64::INFINITY;
    assert_eq!(
        f.predict(&q_inf, identity_propagation),
        Err(UkfError::NonFiniteInput {
            what: "process noise Q"
        })
    );
    assert_eq!((*f.state(), *f.covariance()), (x0, p0));
    assert_eq!(
        f.set_state(Vector3::new(f64::NAN, 0.0, 0.0), p0),
        Err(UkfError::NonFiniteInput { what: "state" })
    );
    assert_eq!((*f.state(), *f.covariance()), (x0, p0));
}

#[test]
fn singular_innovation_covariance_is_rejected() {
    let mut f = filter();
    // h constant and R = 0: S = 0.
    let result = f.update(
        &Vector3::new(0.0, 0.0, 0.0),
        &SMatrix::zeros(),
        &Gate::disabled(),
        |_| SVector::zeros(),
    );
    assert_eq!(
        result,
        Err(UkfError::InnovationCovarianceNotPositiveDefinite)
    );
    assert_eq!(f.stats().rejected_singular_innovation, 1);
}

#[test]
fn nis_and_nees_are_the_inverse_quadratic_forms() {
    let c = SMatrix::<f64, 2, 2>::new(4.0, 1.0, 1.0, 3.0);
    let e = SVector::<f64, 2>::new(1.0, -2.0);
    // Closed form with the explicit 2x2 inverse: det = 11, C^-1 = [[3, -1], [-1, 4]] / 11,
    // e^T C^-1 e = (3 + 4 + 16) / 11 = 23 / 11.
    let expected = 23.0 / 11.0;
    assert!((nis(&e, &c).expect("PD") - expected).abs() < 1e-15);
    assert!((nees(&e, &c).expect("PD") - expected).abs() < 1e-15);
    let not_pd = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0);
    assert_eq!(
        nis(&e, &not_pd),
        Err(UkfError::InnovationCovarianceNotPositiveDefinite)
    );
    assert_eq!(
        nees(&e, &not_pd),
        Err(UkfError::CovarianceNotPositiveDefinite)
    );
}
