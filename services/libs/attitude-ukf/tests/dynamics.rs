//! Rigid-body model checks against closed forms and conservation laws (not against our own
//! code): the kinematics sign `dA/dt = -[w x] A`, the closed-form spin about a principal axis,
//! the response to a constant torque, and energy and angular momentum over an orbit.

use astro::integrators::Tableau;
use attitude_ukf::dynamics::{RigidBody, pack_body_state, unpack_body_state};
use attitude_ukf::quaternion::skew;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// A non-principal, asymmetric 3U-like inertia tensor, kg m^2 (positive definite, obeys the
/// triangle inequality).
fn inertia() -> Matrix3<f64> {
    Matrix3::new(
        0.035, 0.001, -0.0005, 0.001, 0.033, 0.0008, -0.0005, 0.0008, 0.008,
    )
}

#[test]
fn kinematics_sign_is_da_dt_equals_minus_w_cross_a() {
    let body = RigidBody::new(inertia(), Tableau::Dp87, 1.0).expect("valid inertia");
    let q = UnitQuaternion::from_euler_angles(0.4, -0.9, 2.2);
    let w = Vector3::new(0.05, -0.12, 0.08);
    let expected = -skew(&w) * q.to_rotation_matrix().into_inner();

    // (1) the derivative used inside the filter, through nalgebra's quaternion-to-matrix map.
    let dx = body.derivative(&pack_body_state(&q, &w), &Vector3::zeros());
    let dq = Quaternion::new(dx[0], dx[1], dx[2], dx[3]);
    let h = 1e-5;
    let a_of = |qq: Quaternion<f64>| {
        UnitQuaternion::from_quaternion(qq)
            .to_rotation_matrix()
            .into_inner()
    };
    let numeric = (a_of(q.into_inner() + dq * h) - a_of(q.into_inner() - dq * h)) / (2.0 * h);
    // Central difference: truncation h^2 |dq|^3 ~ 1e-13, rounding eps/h ~ 1e-11.
    assert!(
        (numeric - expected).norm() < 1e-9,
        "derivative: {}",
        (numeric - expected).norm()
    );

    // (2) the RK7(8) propagation forward and backward by h = 1 ms.
    let h = 1e-3;
    let step = |dt: f64| {
        let x = body
            .propagate(&pack_body_state(&q, &w), &Vector3::zeros(), dt)
            .expect("propagate");
        unpack_body_state(&x).0.to_rotation_matrix().into_inner()
    };
    let numeric = (step(h) - step(-h)) / (2.0 * h);
    // The rate changes under Euler's equations too: truncation h^2 |d^3A/dt^3| ~ 1e-9.
    assert!(
        (numeric - expected).norm() < 1e-8,
        "propagation: {}",
        (numeric - expected).norm()
    );
}

#[test]
fn spin_about_a_principal_axis_matches_the_closed_form() {
    let diag = Matrix3::from_diagonal(&Vector3::new(0.035, 0.033, 0.008));
    let body = RigidBody::new(diag, Tableau::Rkf78, 1.0).expect("valid inertia");
    let q0 = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
    let w = Vector3::new(0.0, 0.0, 0.3);
    let t = 100.0;
    let x = body
        .propagate(&pack_body_state(&q0, &w), &Vector3::zeros(), t)
        .expect("propagate");
    let (q, w_t) = unpack_body_state(&x);
    // A(t) = exp(-[w x] t) A(0): the body turns by -w t relative to ECI in body axes.
    let closed = UnitQuaternion::from_scaled_axis(-w * t) * q0;
    // 100 steps of an 8th-order method at w h = 0.3 rad per step: the Taylor remainder
    // (w h)^9 / 9! = 5e-11 per step bounds the error by 5e-9 rad; measured 3e-12 rad. 1e-10
    // rad keeps a 30x margin over the measurement and catches any sign or order defect.
    assert!(q.angle_to(&closed) < 1e-10, "angle {}", q.angle_to(&closed));
    assert!((w_t - w).norm() < 1e-15);
}

#[test]
fn constant_torque_about_a_principal_axis_spins_up_linearly() {
    let diag = Matrix3::from_diagonal(&Vector3::new(0.035, 0.033, 0.008));
    let body = RigidBody::new(diag, Tableau::Dp87, 1.0).expect("valid inertia");
    let torque = Vector3::new(0.0, 2e-5, 0.0);
    let w0 = Vector3::new(0.0, 0.01, 0.0);
    let t = 60.0;
    let x = body
        .propagate(
            &pack_body_state(&UnitQuaternion::identity(), &w0),
            &torque,
            t,
        )
        .expect("propagate");
    let (_, w) = unpack_body_state(&x);
    // I dw/dt = +L (erratum 3 sign): w(t) = w0 + L t / I_yy exactly (w x Iw = 0 on an axis).
    let expected = w0 + torque * (t / 0.033);
    assert!((w - expected).norm() < 1e-15, "{w} vs {expected}");
}

#[test]
fn torque_free_energy_and_angular_momentum_are_conserved_over_an_orbit() {
    let body = RigidBody::new(inertia(), Tableau::Dp87, 1.0).expect("valid inertia");
    let q0 = UnitQuaternion::from_euler_angles(-0.3, 0.7, 1.9);
    // A tumble of a few deg/s about all axes (far from a pure spin).
    let w0 = Vector3::new(0.05, -0.03, 0.1);
    let e0 = body.kinetic_energy_j(&w0);
    let h0 = body.angular_momentum_eci(&q0, &w0);
    let mut x = pack_body_state(&q0, &w0);
    // One SEAM orbit (96.7 min ~ 5800 s) in the filter's own 1 s steps, renormalising the
    // quaternion after every step as the filter does.
    for _ in 0..5800 {
        x = body
            .propagate(&x, &Vector3::zeros(), 1.0)
            .expect("propagate");
    }
    let (q, w) = unpack_body_state(&x);
    let de = (body.kinetic_energy_j(&w) - e0).abs() / e0;
    let dh = (body.angular_momentum_eci(&q, &w) - h0).norm() / h0.norm();
    println!("relative drift over 5800 s: energy {de:.2e}, angular momentum {dh:.2e}");
    // An 8th-order step at |w| h = 0.1 rad has a local error ~ 1e-10 of the state at most, far
    // less in practice; 5800 steps of rounding (1e-16 each) give ~1e-13. 1e-10 relative is a
    // wide bound that still catches any sign or coupling error in Euler's equations (those
    // drift by O(1) within the run).
    assert!(de < 1e-10, "energy drift {de}");
    assert!(dh < 1e-10, "momentum drift {dh}");
}

#[test]
fn invalid_inertia_is_rejected_by_name() {
    let not_triangle = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0));
    let not_pd = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let not_sym = Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    for m in [not_triangle, not_pd, not_sym] {
        assert!(matches!(
            RigidBody::new(m, Tableau::Dp87, 1.0),
            Err(attitude_ukf::AttitudeError::InvalidConfig {
                field: "inertia_kg_m2",
                ..
            })
        ));
    }
}
