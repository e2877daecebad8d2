//! The scenario-to-configuration mappings against values worked out by hand from
//! `deploy/scenarios/seam.toml` and against invariants of the formulas.

use astro::gravity::EGM96_GM;
use mission::{
    KnownTorqueModel, Scenario, attitude_config, boom_tracker_covariance, gravity_gradient_torque,
    known_torque_nm, magnetic_torque, orbital_period_s, scheduler_config,
};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use orbit_ukf::PowerPolicy;

fn seam() -> Scenario {
    Scenario::default_seam().expect("compiled-in scenario")
}

/// The boom tracker's boresight (sensor +Z) is body -Y (seam.toml: a -90 deg rotation about
/// X). Its covariance in body axes must then be diag(30, 200, 30)^2 arcsec^2: the roll sigma
/// (200 arcsec) about body Y, the cross-boresight sigmas (30) about body X and Z. Tolerance
/// 1e-12 relative: the only error is the rounding of the mounting quaternion
/// (0.7071067811865476 = 1/sqrt(2) to 1 ulp) through two 3x3 products.
#[test]
fn boom_tracker_covariance_puts_the_roll_sigma_on_body_y() {
    let r = boom_tracker_covariance(&seam());
    let arcsec = std::f64::consts::PI / (180.0 * 3600.0);
    let expected = Matrix3::from_diagonal(&Vector3::new(30.0, 200.0, 30.0).map(|s| {
        let rad = s * arcsec;
        rad * rad
    }));
    let scale = expected.max();
    assert!(
        (r - expected).abs().max() <= 1e-12 * scale,
        "R_body = {r}, expected {expected}"
    );
}

/// `q_rate` 1.6e-13 rad^2/s^3 and the mean principal moment (0.040 + 0.189 + 0.155) / 3
/// = 0.128 kg m^2 give sqrt(1.6e-13) * 0.128 = 5.12e-8 N m / sqrt(Hz) (to a few ulp of the
/// products: 1e-21 is 2e-14 relative).
#[test]
fn attitude_torque_noise_is_the_rate_psd_times_the_mean_moment() {
    let c = attitude_config(&seam());
    assert!((c.torque_noise_nm_per_sqrt_hz - 5.12e-8).abs() <= 1e-21);
}

/// The SEAM window: 90 s on, 50 s worst time to first fix, 1 s fixes: 40 fixes per window,
/// every 900 s; the period is Kepler's for a = 6978.1 km: 5801 s, thesis 1.2.4's 96.7 min to
/// its 0.05 min rounding.
#[test]
fn scheduler_window_and_orbit_period_follow_the_scenario() {
    let scenario = seam();
    let c = scheduler_config(&scenario);
    assert_eq!(
        c.policy,
        PowerPolicy::FixedInterval {
            period_s: 900.0,
            fixes_per_window: 40
        }
    );
    assert!((orbital_period_s(&scenario) / 60.0 - 96.7).abs() < 0.05);
    assert_eq!(c.orbit_period_s, orbital_period_s(&scenario));
}

/// Gravity gradient (Wertz 1978, eq. 17-32): zero with the position along a principal axis;
/// with the position at 45 deg between body x and y, `3 mu / r^3 (I_yy - I_xx) / 2` about z
/// (r_hat = (1, 1, 0)/sqrt 2: r_hat x I r_hat = (0, 0, (I_yy - I_xx)/2)). Tolerance 1e-12
/// relative (a few roundings). The filter's known torque is the same formula at the rotated
/// position, bit for bit.
#[test]
fn gravity_gradient_torque_matches_the_closed_form() {
    let inertia = Matrix3::from_diagonal(&Vector3::new(0.040, 0.189, 0.155));
    let r = 6_978_137.0;
    assert_eq!(
        gravity_gradient_torque(EGM96_GM, &(Vector3::y() * r), &inertia),
        Vector3::zeros()
    );
    let diagonal = Vector3::new(1.0, 1.0, 0.0).normalize() * r;
    let torque = gravity_gradient_torque(EGM96_GM, &diagonal, &inertia);
    let expected = 3.0 * EGM96_GM / r.powi(3) * (0.189 - 0.040) / 2.0;
    assert!(torque.x.abs() <= 1e-12 * expected && torque.y.abs() <= 1e-12 * expected);
    assert!((torque.z - expected).abs() <= 1e-12 * expected, "{torque}");
    let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
    let r_eci = q.inverse() * diagonal;
    assert_eq!(
        known_torque_nm(&q, &r_eci, &inertia),
        gravity_gradient_torque(EGM96_GM, &(q * r_eci), &inertia)
    );
}

/// The residual-dipole torque `m x B` (Wertz 1978, sec. 17.2): a dipole along body z in a field
/// along body x gives `|m| |B|` about +y; parallel vectors give none. The known torque model of
/// SEAM is the gravity gradient plus that torque of `spacecraft.residual_dipole_a_m2` in the
/// reference field (nT) rotated into body axes: with the position along a principal axis (no
/// gravity gradient) and a 30 000 nT field along ECI x, `m x (A B) * 1e-9`. Tolerance 1e-12
/// relative: a rotation and a cross product of rounded numbers.
#[test]
fn known_torque_model_adds_the_residual_dipole_in_the_reference_field() {
    let m = Vector3::new(0.0, 0.0, 2e-3);
    let b = Vector3::new(3e-5, 0.0, 0.0);
    let torque = magnetic_torque(&m, &b);
    assert!(
        (torque - Vector3::new(0.0, 6e-8, 0.0)).norm() <= 1e-12 * 6e-8,
        "{torque}"
    );
    assert_eq!(magnetic_torque(&m, &(m * 1e-2)), Vector3::zeros());

    let scenario = seam();
    let model = KnownTorqueModel::from_scenario(&scenario);
    let dipole = Vector3::new(0.5e-3, -0.3e-3, 1.0e-3);
    assert_eq!(model.residual_dipole_a_m2, dipole);
    assert_eq!(
        model.inertia_kg_m2,
        Matrix3::from_diagonal(&Vector3::new(0.040, 0.189, 0.155))
    );
    let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
    let r_eci = q.inverse() * (Vector3::z() * 6_978_137.0);
    let field_eci_nt = Vector3::new(30_000.0, 0.0, 0.0);
    let torque = model.torque_nm(&q, &r_eci, &field_eci_nt);
    let expected = dipole.cross(&(q * field_eci_nt * 1e-9));
    assert!(
        (torque - expected).norm() <= 1e-12 * expected.norm(),
        "{torque} vs {expected}"
    );
    // Away from a principal axis the gravity gradient is added unchanged.
    let r_eci = q.inverse() * (Vector3::new(1.0, 1.0, 0.0).normalize() * 6_978_137.0);
    let torque = model.torque_nm(&q, &r_eci, &field_eci_nt);
    let expected = known_torque_nm(&q, &r_eci, &model.inertia_kg_m2)
        + magnetic_torque(&dipole, &(q * field_eci_nt * 1e-9));
    assert!((torque - expected).norm() <= 1e-12 * expected.norm());
}
