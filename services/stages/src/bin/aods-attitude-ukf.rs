//! `aods-attitude-ukf`: the bus shell of the attitude UKF. Per lockstep step (gated on the
//! prefilter and the orbit service): drain the prefiltered vectors and the orbit estimate (one
//! input guard each: duplicates, time backwards, NaN), then, once a position is known,
//! initialise or step `attitude_ukf::AttitudeUkf` with the reference vectors at the estimated
//! position and the gravity-gradient torque, publish the estimate, report health.
//!
//! Missing inputs (a dead prefilter, no new orbit estimate) do not stop the filter: it
//! propagates without a measurement and flags its estimate stale once no measurement was
//! accepted for [`STALE_AFTER_NS`].
//!
//! The scenario-to-filter mapping ([`attitude_config`]) and the torque are the same formulas as
//! the in-process engine's (`services/aods/src/engine`): to be moved into one shared place.

use astro::time::Epoch;
use attitude_ukf::reference::ReferenceModel;
use attitude_ukf::{AttitudeConfig, AttitudeUkf, Measurements, UpdateOutcome};
use bus::{InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{
    ATTITUDE_STATE_DIM, AttitudeEstimate, MagVector, OrbitEstimate, Stage, StarTrackerQuat,
    SunVector,
};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use std::process::ExitCode;

/// Without an accepted measurement for this long the estimate is flagged stale, ns (10 s: ten
/// star-tracker periods).
const STALE_AFTER_NS: i64 = 10_000_000_000;
/// IGRF degree of the flight reference model (thesis 3.1.1: 13).
const IGRF_DEGREE: usize = 13;
/// Earth's gravitational parameter, m^3/s^2 (EGM96).
const GM_EARTH_M3_S2: f64 = 3.986_004_415e14;

/// The attitude filter configuration of a scenario (its `[filter.attitude]` tuning and the
/// spacecraft inertia; the rest from [`AttitudeConfig::seam`]); the angular-acceleration PSD
/// `q_rate` becomes a torque noise density `sqrt(q_rate) * I_mean`.
fn attitude_config(scenario: &sim::Scenario) -> AttitudeConfig {
    let f = &scenario.filter.attitude;
    let inertia = scenario.spacecraft.inertia_kg_m2;
    let mean_moment = (inertia[0][0] + inertia[1][1] + inertia[2][2]) / 3.0;
    let arcsec = std::f64::consts::PI / (180.0 * 3600.0);
    AttitudeConfig {
        inertia_kg_m2: inertia,
        torque_noise_nm_per_sqrt_hz: f.q_rate_rad2_s3.sqrt() * mean_moment,
        mag_bias_random_walk_nt_per_sqrt_s: f.q_mag_bias_nt2_s.sqrt(),
        sun_sigma_rad: f.r_sun_rad,
        mag_sigma_nt: f.r_mag_nt,
        star_tracker_sigma_rad: f.r_star_tracker_frame_arcsec.map(|s| s * arcsec),
        gate_probability: f.gate_probability,
        initial_attitude_sigma_rad: f.initial_sigma_attitude_deg.to_radians(),
        initial_rate_sigma_rad_s: f.initial_sigma_rate_deg_s.to_radians(),
        initial_mag_bias_sigma_nt: f.initial_sigma_mag_bias_nt,
        mag_axis_range_nt: scenario.sensors.magnetometer.range_nt,
        ..AttitudeConfig::seam()
    }
}

/// Gravity-gradient torque, body axes, N m: `3 mu / |r|^5 (r_b x I r_b)` (Wertz 1978,
/// eq. 17-32; point-mass Earth), from the attitude and orbit estimates.
fn gravity_gradient_torque_nm(
    q_body_from_eci: &UnitQuaternion<f64>,
    r_eci_m: &Vector3<f64>,
    inertia_kg_m2: &Matrix3<f64>,
) -> Vector3<f64> {
    let r_body = q_body_from_eci * r_eci_m;
    r_body.cross(&(inertia_kg_m2 * r_body)) * (3.0 * GM_EARTH_M3_S2 / r_body.norm().powi(5))
}

/// Position at `t_ns` from an orbit estimate valid at `t_est_ns`: a second-order two-body
/// Taylor step (below 1 m over the 10 s between orbit outputs).
fn position_at(t_ns: i64, t_est_ns: i64, orbit: &OrbitEstimate) -> Vector3<f64> {
    let dt = (t_ns - t_est_ns) as f64 * 1e-9;
    let r = Vector3::from(orbit.r_eci_m);
    let a = r * (-GM_EARTH_M3_S2 / r.norm().powi(3));
    r + Vector3::from(orbit.v_eci_m_s) * dt + a * (0.5 * dt * dt)
}

fn accepted(outcome: &Option<Result<UpdateOutcome, attitude_ukf::AttitudeError>>) -> bool {
    matches!(outcome, Some(Ok(UpdateOutcome::Accepted { .. })))
}

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let scenario_name = args
        .scenario
        .as_ref()
        .map_or_else(|| "seam".to_string(), |p| p.display().to_string());
    let scenario = sim::Scenario::load(&scenario_name).map_err(|e| e.to_string())?;
    let mut filter = AttitudeUkf::new(&attitude_config(&scenario)).map_err(|e| e.to_string())?;
    let references = ReferenceModel::new(IGRF_DEGREE, scenario.earth_orientation())
        .map_err(|e| e.to_string())?;
    let inertia = Matrix3::from(scenario.spacecraft.inertia_kg_m2).transpose();

    let shell = StageShell::open(Stage::AttitudeUkf, &args).map_err(|e| e.to_string())?;
    let bus = shell.bus();
    let sun: Subscriber<SunVector> = bus.subscriber().map_err(|e| e.to_string())?;
    let mag: Subscriber<MagVector> = bus.subscriber().map_err(|e| e.to_string())?;
    let star_tracker: Subscriber<StarTrackerQuat> = bus.subscriber().map_err(|e| e.to_string())?;
    let orbit: Subscriber<OrbitEstimate> = bus.subscriber().map_err(|e| e.to_string())?;
    let mut estimate_out: Publisher<AttitudeEstimate> =
        bus.publisher().map_err(|e| e.to_string())?;
    let mut guards: [InputGuard; 4] = Default::default();
    let mut last_orbit: Option<(i64, OrbitEstimate)> = None;
    let mut last_update_ns: Option<i64> = None;
    let mut stale_steps = 0u64;
    tracing::info!("attitude UKF ready");

    let exit = shell
        .run_consumer::<bus::BusError>(
            &[Stage::Prefilter, Stage::OrbitUkf],
            &[&sun, &mag, &star_tracker, &orbit],
            |shell, step| {
                let [g_sun, g_mag, g_st, g_orbit] = &mut guards;
                let reject = |what: &str, reason| tracing::warn!(what, ?reason, "input rejected");
                let mut m = Measurements::default();
                sun.drain(|r| match g_sun.check(&r.header, &r.payload) {
                    Ok(()) if r.payload.valid != 0 => {
                        m.sun_body_unit = Some(Vector3::from(r.payload.s_body_unit));
                    }
                    Ok(()) => {}
                    Err(e) => reject("sun vector", e),
                })?;
                mag.drain(|r| match g_mag.check(&r.header, &r.payload) {
                    Ok(()) => m.mag_body_nt = Some(Vector3::from(r.payload.b_body_nT)),
                    Err(e) => reject("magnetometer vector", e),
                })?;
                // The filter holds the frame tracker's noise model: the boom tracker is used
                // when the frame tracker gave nothing (as in the in-process engine).
                let mut best: Option<StarTrackerQuat> = None;
                star_tracker.drain(|r| match g_st.check(&r.header, &r.payload) {
                    Ok(()) => {
                        if best.is_none_or(|b| r.payload.tracker_index <= b.tracker_index) {
                            best = Some(r.payload);
                        }
                    }
                    Err(e) => reject("star-tracker quaternion", e),
                })?;
                m.star_tracker = best.map(|q| {
                    let [w, x, y, z] = q.q_body_from_eci_wxyz;
                    Quaternion::new(w, x, y, z)
                });
                orbit.drain(|r| match g_orbit.check(&r.header, &r.payload) {
                    Ok(()) => last_orbit = Some((r.header.t_valid_ns, r.payload)),
                    Err(e) => reject("orbit estimate", e),
                })?;

                let t = Epoch::from_tai_ns(step.t_ns);
                let mut used = 0u8;
                if let Some((t_orbit, o)) = &last_orbit {
                    let r_est = position_at(step.t_ns, *t_orbit, o);
                    match references.evaluate(t, &r_est) {
                        Ok(refs) if filter.is_initialised() => {
                            let torque = filter.estimate().map_or_else(Vector3::zeros, |est| {
                                gravity_gradient_torque_nm(&est.q_body_from_eci, &r_est, &inertia)
                            });
                            match filter.step(t, &torque, &m, &refs) {
                                Ok(report) => {
                                    used = u8::from(accepted(&report.sun))
                                        | u8::from(accepted(&report.magnetometer)) << 1
                                        | u8::from(accepted(&report.star_tracker)) << 2;
                                }
                                Err(e) => tracing::warn!(%e, "attitude step refused"),
                            }
                        }
                        Ok(refs) => {
                            if let Ok(source) = filter.initialise(t, &m, &refs) {
                                tracing::info!(?source, t_ns = step.t_ns, "attitude initialised");
                                used = 0x80;
                            }
                        }
                        Err(e) => tracing::warn!(%e, "no reference vectors"),
                    }
                }
                if used != 0 {
                    last_update_ns = Some(step.t_ns);
                }
                let fresh = last_update_ns.is_some_and(|t| step.t_ns - t <= STALE_AFTER_NS)
                    && last_orbit.is_some_and(|(_, o)| o.stale == 0);
                if !fresh {
                    stale_steps += 1;
                }
                if let Some(est) = filter.estimate() {
                    let q = est.q_body_from_eci.quaternion();
                    let mut covariance = [0.0; ATTITUDE_STATE_DIM * ATTITUDE_STATE_DIM];
                    for (i, c) in covariance.iter_mut().enumerate() {
                        *c = est.covariance[(i / ATTITUDE_STATE_DIM, i % ATTITUDE_STATE_DIM)];
                    }
                    let payload = AttitudeEstimate {
                        stale: u8::from(!fresh),
                        measurements_used: used & 0x7,
                        q_body_from_eci_wxyz: [q.w, q.i, q.j, q.k],
                        omega_body_rad_s: est.omega_body_rad_s.into(),
                        mag_bias_body_nT: est.mag_bias_nt.into(),
                        covariance,
                    };
                    estimate_out.send(step.t_ns, shell.published_ns(step.t_ns), &payload)?;
                }
                let inputs = guards
                    .iter()
                    .fold(bus::GuardCounts::default(), |acc, g| acc.plus(g.counts()));
                Ok(StepReport {
                    inputs,
                    stale_steps,
                    finished: false,
                })
            },
        )
        .map_err(|e| e.to_string())?;
    tracing::info!(?exit, counters = ?filter.counters(), "attitude UKF stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::init_tracing("aods-attitude-ukf");
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aods-attitude-ukf: {e}");
            ExitCode::FAILURE
        }
    }
}
