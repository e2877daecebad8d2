//! On a linear-Gaussian model the UKF must reproduce the Kalman filter exactly (up to
//! rounding), with both point sets: the unscented transform of a linear map is exact for any
//! valid point set, provided the points are redrawn after the prediction (docs/reference.md
//! section 3). The Kalman filter is written out here independently (Bar-Shalom et al. 2001,
//! eqs. 5.2.3-5 to 5.2.3-17).

use nalgebra::{SMatrix, SVector};
use ukf::{Gate, SigmaPoints, Ukf, UkfError};

type Mat4 = SMatrix<f64, 4, 4>;

/// 2-D constant-velocity model, 1 s step: state [x, y, vx, vy] (m, m/s), position measured.
fn model() -> (Mat4, Mat4, SMatrix<f64, 2, 4>, SMatrix<f64, 2, 2>) {
    let dt = 1.0;
    let f = Mat4::new(
        1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    );
    let qa = 0.01; // m^2/s^3, white acceleration noise
    let (a, b, c) = (qa * dt.powi(3) / 3.0, qa * dt.powi(2) / 2.0, qa * dt);
    let q = Mat4::new(
        a, 0.0, b, 0.0, 0.0, a, 0.0, b, b, 0.0, c, 0.0, 0.0, b, 0.0, c,
    );
    let h = SMatrix::<f64, 2, 4>::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    let r = SMatrix::<f64, 2, 2>::new(4.0, 0.5, 0.5, 9.0);
    (f, q, h, r)
}

/// A fixed, irregular measurement sequence (deterministic; the values only need to be finite
/// and not to trip the disabled gate).
fn measurement(k: usize) -> SVector<f64, 2> {
    let t = k as f64;
    SVector::<f64, 2>::new(
        3.0 * t + 5.0 * (1.7 * t).sin(),
        -2.0 * t + 4.0 * (0.9 * t).cos(),
    )
}

/// `|a - b| <= 1e-9 max|b|` elementwise (issue 3's "1e-9 relative", relative to the largest
/// entry so that near-zero off-diagonal elements do not make the test meaningless).
fn assert_close<const R: usize, const C: usize>(
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
    what: &str,
) {
    let scale = b.amax();
    let error = (a - b).amax();
    assert!(
        error <= 1e-9 * scale,
        "{what}: error {error:e} vs scale {scale:e}"
    );
}

fn run_against_kalman<const P: usize>(points: SigmaPoints<4, P>) -> f64 {
    let (f, q, h, r) = model();
    let mut x = SVector::<f64, 4>::new(1.0, -2.0, 2.5, -1.5);
    let mut p = Mat4::from_diagonal(&SVector::<f64, 4>::new(100.0, 100.0, 10.0, 10.0));
    let mut filter = Ukf::new(points, x, p).expect("valid initial state");
    let gate = Gate::<2>::disabled();
    let mut worst = 0.0f64;
    for k in 1..=60 {
        x = f * x;
        p = f * p * f.transpose() + q;
        filter
            .predict(&q, |chi: &mut SMatrix<f64, 4, P>| -> Result<(), UkfError> {
                *chi = f * *chi;
                Ok(())
            })
            .expect("predict");
        assert_close(filter.state(), &x, "predicted state");
        assert_close(filter.covariance(), &p, "predicted covariance");

        let z = measurement(k);
        let s = h * p * h.transpose() + r;
        let gain = p * h.transpose() * s.try_inverse().expect("S invertible");
        x += gain * (z - h * x);
        p -= gain * s * gain.transpose();
        filter
            .update(&z, &r, &gate, |point| h * point)
            .expect("update");
        assert_close(filter.state(), &x, "updated state");
        assert_close(filter.covariance(), &p, "updated covariance");
        worst = worst.max((filter.covariance() - p).amax() / p.amax());
    }
    worst
}

#[test]
fn ukf_equals_kalman_filter_on_linear_model_with_both_point_sets() {
    let mut worst = 0.0f64;
    for w0 in [0.0, 0.2, 0.6] {
        worst = worst.max(run_against_kalman(
            SigmaPoints::<4, 6>::spherical_simplex(w0).expect("valid"),
        ));
    }
    for (alpha, beta, kappa) in [(1.0, 2.0, 0.0), (0.5, 2.0, 1.0)] {
        let points = SigmaPoints::<4, 9>::scaled_symmetric(alpha, beta, kappa).expect("valid");
        worst = worst.max(run_against_kalman(points));
    }
    println!("worst relative covariance difference UKF vs KF over 60 steps: {worst:e}");
}

#[test]
fn stale_points_do_not_reproduce_the_kalman_filter() {
    // The docs/reference.md section 3 trap: updating with the propagated points instead of points
    // redrawn from the predicted (x, P) leaves Q out of P_zz and P_xz, so the update differs
    // from the Kalman filter. This guards the redraw in `Ukf::update`: with the stale points
    // the updated covariance is off by far more than the 1e-9 of the test above.
    let (f, q, h, r) = model();
    let p0 = Mat4::from_diagonal(&SVector::<f64, 4>::new(1.0, 1.0, 0.1, 0.1));
    let points = SigmaPoints::<4, 9>::scaled_symmetric(1.0, 2.0, 0.0).expect("valid");
    let mut redrawn = Ukf::new(points.clone(), SVector::zeros(), p0).expect("valid");
    let mut stale = redrawn.clone();
    let mut chi = stale.draw().expect("PD");
    let propagate = |c: &mut SMatrix<f64, 4, 9>| -> Result<(), UkfError> {
        *c = f * *c;
        Ok(())
    };
    redrawn.predict(&q, propagate).expect("predict");
    stale.predict(&q, propagate).expect("predict");
    chi = f * chi;
    let z = measurement(1);
    let z_points = h * chi;
    stale
        .update_with_points(&chi, &z_points, &z, &r, &Gate::disabled())
        .expect("update");
    redrawn
        .update(&z, &r, &Gate::disabled(), |p| h * p)
        .expect("update");
    let difference =
        (stale.covariance() - redrawn.covariance()).amax() / redrawn.covariance().amax();
    assert!(
        difference > 1e-3,
        "stale points should differ from the Kalman filter: {difference:e}"
    );
}
