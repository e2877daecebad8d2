//! The attitude filter's process noise against the torque error it stands for: the filter's
//! dynamics (Euler's equations and the kinematics under `mission::KnownTorqueModel`, the torque
//! held over each 1 s step as the filter holds it) are propagated from true states along an
//! orbit and compared with the truth, which adds the aerodynamic and SRP torques.

use astro::forces::ForceModel;
use astro::igrf::Igrf;
use astro::integrators::{Tableau, propagate_fixed};
use mission::{KnownTorqueModel, attitude_config, inertia_matrix, orbital_period_s};
use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector3};
use sim::Scenario;
use sim::attitude::{RigidBody, quaternion_rate};
use sim::truth::{Truth, TruthState};

/// The filter's step, s: the known torque is held over it.
const STEP_S: f64 = mission::STEP_S;
/// Filter-model propagations start every this many steps along the orbit.
const START_SPACING_STEPS: usize = 150;

/// A truth state and the geomagnetic field there (GCRF, nT), from IGRF of the attitude filter's
/// reference degree (`mission::REFERENCE_IGRF_DEGREE`).
type TruthAndField = (TruthState, Vector3<f64>);

/// One orbit of truth at every step.
fn truth_orbit(scenario: &Scenario) -> Vec<TruthAndField> {
    let epoch = scenario.epoch().expect("epoch");
    let mut truth = Truth::new(scenario).expect("truth");
    let frames = ForceModel::new(&truth.force_model_config()).expect("force model");
    let igrf = Igrf::new(mission::REFERENCE_IGRF_DEGREE).expect("IGRF");
    let steps = (orbital_period_s(scenario) / STEP_S).ceil() as usize;
    (0..=steps)
        .map(|k| {
            let t = epoch.plus_seconds(k as f64 * STEP_S);
            truth.advance_to(t).expect("truth");
            let state = truth.state();
            let m = frames.environment(t).gcrf_to_itrf;
            let b_ecef = igrf.field_ecef(t, &(m * state.r_eci_m)).expect("field");
            (state, m.transpose() * b_ecef)
        })
        .collect()
}

fn quaternion_of(x: &SVector<f64, 7>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::from(x.fixed_rows::<4>(0).into_owned()))
}

/// The filter model's attitude miss (rotation vector of `q_true (x) q_model^-1`, body axes,
/// rad) after `window` steps from the true state at step `start`.
fn model_miss(
    orbit: &[TruthAndField],
    start: usize,
    window: usize,
    model: &KnownTorqueModel,
    body: &RigidBody,
) -> Vector3<f64> {
    let s0 = &orbit[start].0;
    let mut x = SVector::<f64, 7>::zeros();
    x.fixed_rows_mut::<4>(0)
        .copy_from(&s0.q_body_from_eci.coords);
    x.fixed_rows_mut::<3>(4).copy_from(&s0.w_body_rad_s);
    for (state, field_eci_nt) in &orbit[start..start + window] {
        let torque = model.torque_nm(&quaternion_of(&x), &state.r_eci_m, field_eci_nt);
        let mut f = |_t: f64, y: &SVector<f64, 7>| {
            let q = Quaternion::from(y.fixed_rows::<4>(0).into_owned());
            let w = y.fixed_rows::<3>(4).into_owned();
            let mut d = SVector::<f64, 7>::zeros();
            d.fixed_rows_mut::<4>(0)
                .copy_from(&quaternion_rate(&q, &w).coords);
            d.fixed_rows_mut::<3>(4)
                .copy_from(&body.angular_acceleration(&w, &torque));
            d
        };
        x = propagate_fixed(Tableau::Dp87, &mut f, 0.0, &x, STEP_S, STEP_S).expect("propagation");
        let norm = x.fixed_rows::<4>(0).norm();
        x.fixed_rows_mut::<4>(0).unscale_mut(norm);
    }
    let q_true = orbit[start + window].0.q_body_from_eci;
    (q_true * quaternion_of(&x).inverse()).scaled_axis()
}

/// The white torque density (N m / sqrt(Hz)) that explains the model's miss after `window`
/// steps, worst body axis: for white torque noise `sigma_L` on axis `i` the attitude variance
/// after `T` is `(sigma_L / I_i)^2 T^3 / 3` (double integrator, Bar-Shalom et al. 2001,
/// eq. 6.2.3-8, the filter's own discrete model), so `sigma_L = I_i sqrt(3 <e_i^2> / T^3)`.
fn equivalent_torque_density(
    orbit: &[TruthAndField],
    window: usize,
    model: &KnownTorqueModel,
    body: &RigidBody,
) -> f64 {
    let starts: Vec<usize> = (0..orbit.len() - window)
        .step_by(START_SPACING_STEPS)
        .collect();
    let mean_square = starts
        .iter()
        .map(|&s| model_miss(orbit, s, window, model, body).map(|e| e * e))
        .sum::<Vector3<f64>>()
        / starts.len() as f64;
    let t = window as f64 * STEP_S;
    mean_square
        .zip_map(&body.inertia().diagonal(), |ms, i| {
            i * (3.0 * ms / t.powi(3)).sqrt()
        })
        .max()
}

/// The worst equivalent density ([`equivalent_torque_density`]) over each window of `windows`
/// (s) along one orbit of the built-in scenario, its tumble scaled to `tumble_deg_s` (deg/s, the
/// direction of the scenario's initial rate kept), printed with the scenario's own density.
/// Returns the equivalent densities and the scenario's (N m / sqrt(Hz)).
fn densities_at_tumble(tumble_deg_s: Option<f64>, windows: &[usize]) -> (Vec<f64>, f64) {
    let nominal = Scenario::default_seam().expect("built-in scenario");
    let scenario = match tumble_deg_s {
        Some(rate) => nominal.with_tumble_rate(rate).expect("tumble rate"),
        None => nominal,
    };
    let orbit = truth_orbit(&scenario);
    let body = RigidBody::new(inertia_matrix(&scenario)).expect("inertia");
    let model = KnownTorqueModel::from_scenario(&scenario);
    let configured = attitude_config(&scenario).torque_noise_nm_per_sqrt_hz;
    let tumble = Vector3::from(scenario.initial_attitude.w_body_deg_s).norm();
    let needed = windows
        .iter()
        .map(|&window| {
            let needed = equivalent_torque_density(&orbit, window, &model, &body);
            println!(
                "tumble {tumble:.2} deg/s, {window} s: equivalent {needed:.3e}, scenario \
                 {configured:.3e} N m/sqrt(Hz)"
            );
            needed
        })
        .collect();
    (needed, configured)
}

/// Windows of the comparison, s: 60 s (a few samples of the boom tracker), 300 and 900 s (gaps
/// behind the Sun and the Earth limb) and 1900 s (the boom tracker's longest gap at the nominal
/// tumble: its -Y boresight is behind the Earth for 1600 to 1960 s once per orbit).
const WINDOWS_S: [usize; 4] = [60, 300, 900, 1900];

/// The known torque (gravity gradient and the residual dipole) leaves an error that the
/// scenario's white torque noise covers on every time scale the filter meets ([`WINDOWS_S`]).
/// The scenario's density must reach the worst equivalent density
/// within a factor sqrt(3) (variance factor 3: the white model of a torque that the tumble
/// decorrelates in about 1/|w| = 82 s holds only to a few, as the orbit filter's process-noise
/// test allows). Measured: 4.4e-8, 8.6e-8, 5.3e-8 and 3.8e-8 N m / sqrt(Hz). Gravity gradient
/// alone (the filter's known torque before the residual dipole was added) needs up to 3.5e-7
/// at 300 s, 2.7 times the scenario's 1.28e-7: with it the boom-only attitude NEES was 10.
#[test]
fn scenario_torque_noise_covers_the_known_torque_model_error() {
    let (needed, configured) = densities_at_tumble(None, &WINDOWS_S);
    for (window, needed) in WINDOWS_S.iter().zip(needed) {
        assert!(
            configured * 3f64.sqrt() >= needed,
            "{window} s: the model error needs {needed:e} N m/sqrt(Hz), the scenario has \
             {configured:e}"
        );
    }
}

/// The README's known limit, measured: the scenario's density is derived for its 0.7 deg/s
/// tumble and does not cover a slow one. At 0.1 and 0.2 deg/s the unmodelled drag and SRP
/// torque stays coherent in body axes for thousands of seconds, not 1/|w| (the part of the
/// force along the rate vector is not averaged by the tumble, and the polhode slows with it),
/// so the equivalent white density keeps growing with the window like that of a constant
/// torque, `tau sqrt(3 T / 4)`. Measured at 1900 s: 3.0e-7 and 2.8e-7 N m / sqrt(Hz), 5.8 and
/// 5.6 times the scenario's (1 orbit); at 0.05, 0.35 and 1.4 deg/s (the same function, not run
/// here) 1.5e-7, 9.4e-8 and 2.2e-8, so no law in |w| alone fits. This test fails when the tuning or the
/// torque models change so that the README's statement no longer holds.
#[test]
fn a_slow_tumble_needs_more_torque_noise_than_the_nominal_tuning() {
    for tumble_deg_s in [0.1, 0.2] {
        let (needed, configured) = densities_at_tumble(Some(tumble_deg_s), &WINDOWS_S);
        let at_1900_s = needed[WINDOWS_S.len() - 1];
        assert!(
            at_1900_s > 5.0 * configured,
            "{tumble_deg_s} deg/s: the model error needs {at_1900_s:e} N m/sqrt(Hz) at 1900 s, \
             within 5 times the scenario's {configured:e}: update the README's known limits"
        );
    }
}
