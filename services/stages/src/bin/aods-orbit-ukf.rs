//! `aods-orbit-ukf`: the bus shell of orbit determination, `mission::orbit::OrbitStage` (the
//! in-process engine's orbit stage: `OrbitUkf` on the GPS fixes, started by the first one, one
//! fix per `filter.orbit.min_fix_spacing_s`, and the `GpsScheduler`), configured by
//! `mission::orbit_config` and `mission::scheduler_config`. Per lockstep step (gated on the
//! acquisition): drain the GPS fixes (input guard: duplicates, time backwards, NaN), run one
//! `OrbitStage::step` at the step's time, publish the new orbit output if the stage made one
//! (at each fix taken and otherwise every `mission::orbit::OUTPUT_INTERVAL_S`; its header's
//! valid time is the output's time, and consumers extrapolate it with
//! `mission::orbit::OrbitOutput::extrapolate`, as the engine does), and publish the scheduler's
//! power command for the next step, then report health.
//!
//! Missing fixes (a dead acquisition, the receiver off) do not stop the stage: it propagates at
//! the output cadence and flags its outputs stale once no fix was taken for [`STALE_AFTER_S`].
//! A restarted upstream is a new producer instance to the guard; a restart of this service
//! starts the filter again from the next fix.

use astro::time::Epoch;
use bus::{InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{GpsFix, GpsPowerCommand, ORBIT_STATE_DIM, OrbitEstimate, Stage};
use mission::orbit::OrbitStage;
use nalgebra::Vector3;
use orbit_ukf::GpsMeasurement;
use std::process::ExitCode;

/// Without a fix taken into the filter for this long its output is flagged stale, s: two SEAM
/// GPS windows (`gps_policy.period_s` = 900 s), so one missed window is not yet stale.
const STALE_AFTER_S: f64 = 1_800.0;

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let scenario =
        mission::Scenario::load_or_default(args.scenario.as_deref()).map_err(|e| e.to_string())?;
    let epoch = scenario.epoch().map_err(|e| e.to_string())?;
    let mut stage = OrbitStage::new(&scenario, epoch).map_err(|e| e.to_string())?;

    let shell = StageShell::open(Stage::OrbitUkf, &args).map_err(|e| e.to_string())?;
    let fixes: Subscriber<GpsFix> = shell.bus().subscriber().map_err(|e| e.to_string())?;
    let mut estimate_out: Publisher<OrbitEstimate> =
        shell.bus().publisher().map_err(|e| e.to_string())?;
    let mut power_out: Publisher<GpsPowerCommand> =
        shell.bus().publisher().map_err(|e| e.to_string())?;
    let mut guard = InputGuard::new();
    let mut stale_steps = 0u64;
    let mut fixes_dropped = 0u64;
    tracing::info!("orbit determination ready");

    let exit = shell
        .run_consumer::<bus::BusError>(&[Stage::Acquisition], &[&fixes], |shell, step| {
            // At 1 Hz and one step per second there is at most one fix per step; should more
            // arrive (a backlog after a stall), the latest is taken and the others counted.
            let mut fix: Option<GpsMeasurement> = None;
            fixes.drain(|r| match guard.check(&r.header, &r.payload) {
                Ok(()) => {
                    fixes_dropped += u64::from(fix.is_some());
                    fix = Some(GpsMeasurement {
                        gps_time_s: r.payload.gps_time_s,
                        r_ecef_m: Vector3::from(r.payload.r_ecef_m),
                        v_ecef_m_s: Vector3::from(r.payload.v_ecef_m_s),
                    });
                }
                Err(reason) => tracing::warn!(?reason, "GPS fix rejected"),
            })?;
            let t = Epoch::from_tai_ns(step.t_ns);
            let published = shell.published_ns(step.t_ns);
            let (output, power_on, update) = match stage.step(t, fix.as_ref()) {
                Ok(s) => (s.output, s.power_on, s.nis.zip(s.innovation_position_m)),
                Err(e) => {
                    // A refused step leaves the filter as it was; the receiver is powered so
                    // that fixes can bring the estimate back.
                    tracing::warn!(%e, t_ns = step.t_ns, "orbit step refused");
                    (None, true, None)
                }
            };
            let fresh = stage
                .last_fix_taken()
                .is_some_and(|f| t.seconds_since(f) <= STALE_AFTER_S);
            if !fresh {
                stale_steps += 1;
            }
            if let Some(o) = output {
                let mut covariance_rv = [0.0; ORBIT_STATE_DIM * ORBIT_STATE_DIM];
                for (i, c) in covariance_rv.iter_mut().enumerate() {
                    *c = o.covariance[(i / ORBIT_STATE_DIM, i % ORBIT_STATE_DIM)];
                }
                let estimate = OrbitEstimate {
                    stale: u8::from(!fresh),
                    gps_power_on: u8::from(power_on),
                    fix_used: u8::from(update.is_some()),
                    fix_nis: update.map_or(0.0, |(nis, _)| nis),
                    fix_innovation_position_m: update.map_or([0.0; 3], |(_, r)| r.into()),
                    r_eci_m: o.r_eci_m.into(),
                    v_eci_m_s: o.v_eci_m_s.into(),
                    covariance_rv,
                };
                estimate_out.send(o.t.tai_ns(), published, &estimate)?;
            }
            power_out.send(
                step.t_ns,
                published,
                &GpsPowerCommand {
                    power_on: u8::from(power_on),
                },
            )?;
            Ok(StepReport {
                inputs: guard.counts(),
                stale_steps,
                finished: false,
            })
        })
        .map_err(|e| e.to_string())?;
    tracing::info!(?exit, fixes = ?stage.fixes(), fixes_dropped, duty = ?stage.duty(), "orbit determination stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-orbit-ukf", run)
}
