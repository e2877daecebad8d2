//! Attitude dynamics: the quaternion convention, torque-free conservation laws and the
//! disturbance-torque formulas.

use astro::integrators::{AdaptiveOptions, Tableau, propagate_adaptive};
use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};
use sim::attitude::{
    RigidBody, aerodynamic_torque, gravity_gradient_torque, magnetic_torque, quaternion_rate,
    srp_torque,
};

fn seam_like_inertia() -> Matrix3<f64> {
    // The SEAM inertia with small products of inertia, so that no axis is principal.
    Matrix3::new(
        0.040, 0.002, -0.001, 0.002, 0.189, 0.003, -0.001, 0.003, 0.155,
    )
}

/// dA/dt = -[w x] A (docs/bus-contract.md): the derivative of the rotation matrix of
/// `quaternion_rate`, by central differences of the exact rotation over +/- h, matches it.
/// h = 1e-3 s with |w| = 0.1 rad/s: the central-difference error is about |w|^3 h^2 / 6 = 2e-10.
#[test]
fn quaternion_rate_matches_the_attitude_matrix_convention() {
    let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
    let w = Vector3::new(0.05, -0.07, 0.04);
    let h = 1e-3;
    let step = |dt: f64| {
        // Exact solution for constant w: A(t + dt) = R(-w dt) A(t).
        UnitQuaternion::from_scaled_axis(-w * dt) * q
    };
    let a_dot_fd = (step(h).to_rotation_matrix().into_inner()
        - step(-h).to_rotation_matrix().into_inner())
        / (2.0 * h);
    let a = q.to_rotation_matrix().into_inner();
    let expected = -w.cross_matrix() * a;
    assert!(
        (a_dot_fd - expected).abs().max() < 1e-9,
        "{a_dot_fd} vs {expected}"
    );
    // And the analytic quaternion rate is the derivative of the same exact solution.
    let q_dot_fd = (step(h).into_inner() - step(-h).into_inner()) / (2.0 * h);
    let q_dot = quaternion_rate(q.quaternion(), &w);
    assert!(
        (q_dot_fd - q_dot).norm() < 1e-9,
        "{q_dot_fd:?} vs {q_dot:?}"
    );
}

/// Torque-free tumbling for 6000 s (about one orbit) at 5 deg/s with a full inertia tensor,
/// adaptive RKF7(8) at rel/abs tolerance 1e-13: kinetic energy and the inertial angular
/// momentum vector H_eci = A^T I w must be conserved to 1e-10 relative (the integrator's
/// global error over ~2000 steps of ~1e-13 each is a few 1e-11), and |q| stays 1 to 1e-10.
#[test]
fn torque_free_motion_conserves_energy_and_momentum() {
    let body = RigidBody::new(seam_like_inertia()).expect("invertible");
    let q0 = UnitQuaternion::from_euler_angles(0.4, 0.2, -0.7);
    let w0 = Vector3::new(3.0, -2.0, 2.5).normalize() * 5f64.to_radians();
    let mut x0 = SVector::<f64, 7>::zeros();
    x0.fixed_rows_mut::<4>(0).copy_from(&q0.coords);
    x0.fixed_rows_mut::<3>(4).copy_from(&w0);
    let mut f = |_t: f64, x: &SVector<f64, 7>| {
        let q = Quaternion::from(x.fixed_rows::<4>(0).into_owned());
        let w: Vector3<f64> = x.fixed_rows::<3>(4).into_owned();
        let mut d = SVector::<f64, 7>::zeros();
        d.fixed_rows_mut::<4>(0)
            .copy_from(&quaternion_rate(&q, &w).coords);
        d.fixed_rows_mut::<3>(4)
            .copy_from(&body.angular_acceleration(&w, &Vector3::zeros()));
        d
    };
    let opts = AdaptiveOptions {
        rel_tol: 1e-13,
        abs_tol: 1e-13,
        initial_step_s: 1.0,
        max_step_s: 10.0,
        ..AdaptiveOptions::default()
    };
    let (x1, _) =
        propagate_adaptive(Tableau::Rkf78, &mut f, 0.0, &x0, 6000.0, &opts).expect("propagates");
    let q1 = Quaternion::from(x1.fixed_rows::<4>(0).into_owned());
    let w1: Vector3<f64> = x1.fixed_rows::<3>(4).into_owned();
    assert!((q1.norm() - 1.0).abs() < 1e-10, "|q| = {}", q1.norm());
    let q1 = UnitQuaternion::from_quaternion(q1);
    let e0 = body.kinetic_energy(&w0);
    let e1 = body.kinetic_energy(&w1);
    assert!((e1 / e0 - 1.0).abs() < 1e-10, "energy {e0} -> {e1}");
    let h0 = q0.inverse() * body.angular_momentum_body(&w0);
    let h1 = q1.inverse() * body.angular_momentum_body(&w1);
    assert!((h1 - h0).norm() / h0.norm() < 1e-10, "H {h0} -> {h1}");
    // The motion is not trivial: the body rate changed direction substantially.
    assert!(w1.angle(&w0) > 0.1, "w barely moved: {w0} -> {w1}");
}

/// Gravity gradient against the principal-axes component form
/// L = 3 mu / r^3 [(Izz - Iyy) c2 c3, (Ixx - Izz) c3 c1, (Iyy - Ixx) c1 c2]
/// (Wertz 1978, eq. 17-36; Markley and Crassidis 2014, eq. 3.155), and zero along a principal
/// axis. Tolerance: 1e-15 relative (rounding).
#[test]
fn gravity_gradient_matches_component_form() {
    let (ixx, iyy, izz) = (0.040, 0.189, 0.155);
    let inertia = Matrix3::from_diagonal(&Vector3::new(ixx, iyy, izz));
    let gm = 3.986_004_415e14;
    let r = 6_978_136.3;
    let c = Vector3::new(0.3, -0.5, 0.7).normalize();
    let l = gravity_gradient_torque(gm, &(c * r), &inertia);
    let k = 3.0 * gm / (r * r * r);
    let expected = Vector3::new(
        (izz - iyy) * c.y * c.z,
        (ixx - izz) * c.z * c.x,
        (iyy - ixx) * c.x * c.y,
    ) * k;
    assert!(
        (l - expected).norm() < 1e-15 * expected.norm().max(1e-30) * 10.0,
        "{l} vs {expected}"
    );
    assert!(gravity_gradient_torque(gm, &(Vector3::y() * r), &inertia).norm() == 0.0);
}

/// Magnitudes for SEAM at 600 km (Wertz 1978, sec. 17.2 order-of-magnitude checks):
/// m x B with 1e-3 A m^2 and 30 uT is 3e-8 N m at most; drag at rho = 1e-13 kg/m^3, 7.5 km/s,
/// 0.06 m^2, 2 cm arm gives 1/2 rho Cd A v^2 x 0.02 = 7.4e-11 N m; SRP 4.5e-6 N/m^2 x 1.3 x
/// 0.06 m^2 x 0.02 m = 7.1e-9 N m. Each torque is perpendicular to its arm and its force.
#[test]
fn disturbance_torques_have_the_textbook_magnitudes() {
    let m = Vector3::new(0.0, 0.0, 1e-3);
    let b = Vector3::new(30e-6, 0.0, 0.0);
    assert!((magnetic_torque(&m, &b) - Vector3::new(0.0, 3e-8, 0.0)).norm() < 1e-22);

    let arm = Vector3::new(0.0, 0.0, 0.02);
    let v = Vector3::new(7500.0, 0.0, 0.0);
    let l_aero = aerodynamic_torque(&arm, 1e-13, 2.2, 0.06, &v);
    let expected = 0.5 * 1e-13 * 2.2 * 0.06 * 7500.0f64.powi(2) * 0.02;
    assert!((l_aero.norm() / expected - 1.0).abs() < 1e-12);
    assert!(l_aero.dot(&arm).abs() < 1e-25 && l_aero.dot(&v).abs() < 1e-20);

    let p = 1361.0 / 299_792_458.0;
    let s = Vector3::new(0.0, 1.0, 0.0);
    let l_srp = srp_torque(&arm, p, 1.3, 0.06, &s);
    assert!((l_srp.norm() / (p * 1.3 * 0.06 * 0.02) - 1.0).abs() < 1e-12);
    // Force pushes away from the Sun (-Y) at +Z: torque (0,0,a) x (0,-F,0) = (+aF, 0, 0).
    assert!(l_srp.x > 0.0);
}
