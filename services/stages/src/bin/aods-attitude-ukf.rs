//! `aods-attitude-ukf`: the bus shell of the attitude UKF. Per lockstep step (gated on the
//! prefilter and the orbit service): drain the prefiltered vectors and the orbit estimate (one
//! input guard each: duplicates, time backwards, NaN), then, once a position is known,
//! initialise or step `attitude_ukf::AttitudeUkf` exactly as the in-process engine does: the
//! reference vectors at the latest orbit output moved to the step's time
//! (`mission::orbit::OrbitOutput::extrapolate`), the frame tracker in the step, the boom
//! tracker after it with `mission::boom_tracker_covariance` (either tracker to initialise),
//! the gravity-gradient torque; publish the estimate, report health.
//!
//! Missing inputs (a dead prefilter, no new orbit estimate) do not stop the filter: it
//! propagates without a measurement and flags its estimate stale once no measurement was
//! accepted for [`STALE_AFTER_NS`], or once the latest orbit output is older than
//! [`ORBIT_STALE_AFTER_NS`] or flagged stale itself.
//!
//! The scenario-to-filter mapping (`mission::attitude_config`) and the known torque
//! (`mission::KnownTorqueModel`) are the in-process engine's.

use astro::gravity::Geopotential;
use astro::time::Epoch;
use attitude_ukf::reference::ReferenceModel;
use attitude_ukf::{AttitudeUkf, Measurements};
use bus::{InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{
    ATTITUDE_STATE_DIM, AttitudeEstimate, MagVector, OrbitEstimate, Stage, StarTrackerQuat,
    SunVector,
};
use mission::orbit::OrbitOutput;
use mission::telemetry::AcceptedUpdates;
use nalgebra::{Quaternion, Vector3};
use std::process::ExitCode;

/// Without an accepted measurement for this long the estimate is flagged stale, ns (10 s: ten
/// star-tracker periods).
const STALE_AFTER_NS: i64 = 10_000_000_000;
/// An orbit output older than this flags the estimate stale, ns: the orbit estimate's own
/// deadline (three of the orbit service's 10 s output intervals), so a dead or silent orbit
/// service shows within 30 s.
const ORBIT_STALE_AFTER_NS: i64 = ipc_types::ORBIT_ESTIMATE_DEADLINE_NS as i64;

/// The orbit output an estimate on the bus carries (valid at its header's time).
fn orbit_output(t_valid_ns: i64, orbit: &OrbitEstimate) -> OrbitOutput {
    OrbitOutput::from_arrays(
        t_valid_ns,
        orbit.r_eci_m,
        orbit.v_eci_m_s,
        &orbit.covariance_rv,
    )
}

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let scenario =
        mission::Scenario::load_or_default(args.scenario.as_deref()).map_err(|e| e.to_string())?;
    let mut filter =
        AttitudeUkf::new(&mission::attitude_config(&scenario)).map_err(|e| e.to_string())?;
    let references =
        ReferenceModel::new(mission::REFERENCE_IGRF_DEGREE, scenario.earth_orientation())
            .map_err(|e| e.to_string())?;
    let torque_model = mission::KnownTorqueModel::from_scenario(&scenario);
    let boom_tracker_r_body_rad2 = mission::boom_tracker_covariance(&scenario);
    let extrapolation_gravity = Geopotential::j2_only();

    let shell = StageShell::open(Stage::AttitudeUkf, &args).map_err(|e| e.to_string())?;
    let bus = shell.bus();
    let sun: Subscriber<SunVector> = bus.subscriber().map_err(|e| e.to_string())?;
    let mag: Subscriber<MagVector> = bus.subscriber().map_err(|e| e.to_string())?;
    let star_tracker: Subscriber<StarTrackerQuat> = bus.subscriber().map_err(|e| e.to_string())?;
    let orbit: Subscriber<OrbitEstimate> = bus.subscriber().map_err(|e| e.to_string())?;
    let mut estimate_out: Publisher<AttitudeEstimate> =
        bus.publisher().map_err(|e| e.to_string())?;
    let mut guards: [InputGuard; 4] = Default::default();
    let mut last_orbit: Option<(OrbitOutput, bool)> = None;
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
                // As in the in-process engine: the frame tracker (index 0) in the filter's
                // step, the boom tracker (index 1) after it with its own covariance, and
                // either one to initialise.
                let mut trackers: [Option<Quaternion<f64>>; 2] = [None, None];
                star_tracker.drain(|r| match g_st.check(&r.header, &r.payload) {
                    Ok(()) => match trackers.get_mut(usize::from(r.payload.tracker_index)) {
                        Some(slot) => {
                            let [w, x, y, z] = r.payload.q_body_from_eci_wxyz;
                            *slot = Some(Quaternion::new(w, x, y, z));
                        }
                        None => {
                            tracing::warn!(index = r.payload.tracker_index, "unknown star tracker")
                        }
                    },
                    Err(e) => reject("star-tracker quaternion", e),
                })?;
                let [frame_tracker, boom_tracker] = trackers;
                m.star_tracker = frame_tracker;
                orbit.drain(|r| match g_orbit.check(&r.header, &r.payload) {
                    Ok(()) => {
                        last_orbit = Some((
                            orbit_output(r.header.t_valid_ns, &r.payload),
                            r.payload.stale == 0,
                        ));
                    }
                    Err(e) => reject("orbit estimate", e),
                })?;

                let t = Epoch::from_tai_ns(step.t_ns);
                let mut updates = AcceptedUpdates::default();
                let mut initialised = false;
                let r_now = last_orbit
                    .as_ref()
                    .map(|(o, _)| o.extrapolate(t, &extrapolation_gravity))
                    .transpose();
                let r_now = match r_now {
                    Ok(rv) => rv.map(|(r, _)| r),
                    Err(e) => {
                        tracing::warn!(%e, "orbit output not extrapolated");
                        None
                    }
                };
                if let Some(r_est) = r_now {
                    match references.evaluate(t, &r_est) {
                        Ok(refs) if filter.is_initialised() => {
                            let torque = filter.estimate().map_or_else(Vector3::zeros, |est| {
                                torque_model.torque_nm(
                                    &est.q_body_from_eci,
                                    &r_est,
                                    &refs.field_eci_nt,
                                )
                            });
                            match filter.step(t, &torque, &m, &refs) {
                                Ok(report) => {
                                    if let Some(source) = report.reinitialised {
                                        tracing::warn!(
                                            ?source,
                                            t_ns = step.t_ns,
                                            "attitude re-initialised"
                                        );
                                        initialised = true;
                                    }
                                    let boom = boom_tracker.map(|q| {
                                        filter.update_star_tracker_with_covariance(
                                            &q,
                                            &boom_tracker_r_body_rad2,
                                        )
                                    });
                                    updates = AcceptedUpdates::of(&report, boom.as_ref());
                                }
                                Err(e) => tracing::warn!(%e, "attitude step refused"),
                            }
                        }
                        Ok(refs) => {
                            let first = Measurements {
                                star_tracker: frame_tracker.or(boom_tracker),
                                ..m
                            };
                            if let Ok(source) = filter.initialise(t, &first, &refs) {
                                tracing::info!(?source, t_ns = step.t_ns, "attitude initialised");
                                initialised = true;
                            }
                        }
                        Err(e) => tracing::warn!(%e, "no reference vectors"),
                    }
                }
                if initialised || updates.measurements_used != 0 {
                    last_update_ns = Some(step.t_ns);
                }
                let fresh = last_update_ns.is_some_and(|t| step.t_ns - t <= STALE_AFTER_NS)
                    && last_orbit.as_ref().is_some_and(|(o, fresh)| {
                        *fresh && step.t_ns - o.t.tai_ns() <= ORBIT_STALE_AFTER_NS
                    });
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
                        measurements_used: updates.measurements_used,
                        nis: updates.nis,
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
    bus::service_main("aods-attitude-ukf", run)
}
