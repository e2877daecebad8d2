//! `aods-orbit-ukf`: the bus shell of orbit determination. Per lockstep step: drain the GPS
//! fixes (input guard), update the estimate, publish the orbit estimate for the step's time and
//! the GPS power command for the next step, report health.
//!
//! STUB: the estimate is the last accepted fix converted from ITRF to GCRF (no filtering, no
//! propagation between fixes: it is flagged stale once older than [`STALE_AFTER_S`]) and the
//! receiver is commanded on at every step. `orbit_ukf::OrbitUkf` and `GpsScheduler` replace it
//! once the scenario-to-filter configuration mapping is shared with the in-process engine.

use astro::frames::state_itrf_to_gcrf;
use astro::time::Epoch;
use bus::{InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{GpsFix, GpsPowerCommand, ORBIT_STATE_DIM, OrbitEstimate, Stage};
use nalgebra::Vector3;
use std::process::ExitCode;

/// A fix older than this flags the estimate stale, s (GPS delivers 1 Hz while powered).
const STALE_AFTER_S: f64 = 10.0;

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let scenario_name = args
        .scenario
        .as_ref()
        .map_or_else(|| "seam".to_string(), |p| p.display().to_string());
    let scenario = sim::Scenario::load(&scenario_name).map_err(|e| e.to_string())?;
    let eop = scenario.earth_orientation();
    let sigma_r = scenario.filter.orbit.r_position_m;
    let sigma_v = scenario.filter.orbit.r_velocity_m_s;

    let shell = StageShell::open(Stage::OrbitUkf, &args).map_err(|e| e.to_string())?;
    let fixes: Subscriber<GpsFix> = shell.bus().subscriber().map_err(|e| e.to_string())?;
    let mut estimate_out: Publisher<OrbitEstimate> =
        shell.bus().publisher().map_err(|e| e.to_string())?;
    let mut power_out: Publisher<GpsPowerCommand> =
        shell.bus().publisher().map_err(|e| e.to_string())?;
    let mut guard = InputGuard::new();
    let mut estimate = OrbitEstimate::default();
    let mut last_fix_t: Option<Epoch> = None;
    let mut stale_steps = 0u64;
    tracing::info!("orbit determination ready (STUB: fix forwarder)");

    let exit = shell
        .run_consumer::<bus::BusError>(&[Stage::Acquisition], &[&fixes], |shell, step| {
            fixes.drain(|r| match guard.check(&r.header, &r.payload) {
                Ok(()) => {
                    let t = Epoch::from_tai_ns(r.header.t_valid_ns);
                    let (r_eci, v_eci) = state_itrf_to_gcrf(
                        t,
                        &eop,
                        &Vector3::from(r.payload.r_ecef_m),
                        &Vector3::from(r.payload.v_ecef_m_s),
                    );
                    estimate.r_eci_m = r_eci.into();
                    estimate.v_eci_m_s = v_eci.into();
                    let mut cov = [0.0; ORBIT_STATE_DIM * ORBIT_STATE_DIM];
                    for i in 0..3 {
                        cov[i * ORBIT_STATE_DIM + i] = sigma_r * sigma_r;
                        cov[(i + 3) * ORBIT_STATE_DIM + i + 3] = sigma_v * sigma_v;
                    }
                    estimate.covariance_rv = cov;
                    last_fix_t = Some(t);
                }
                Err(reason) => tracing::warn!(?reason, "GPS fix rejected"),
            })?;
            let t = Epoch::from_tai_ns(step.t_ns);
            let fresh = last_fix_t.is_some_and(|f| t.seconds_since(f) <= STALE_AFTER_S);
            estimate.stale = u8::from(!fresh);
            estimate.gps_power_on = 1;
            if !fresh {
                stale_steps += 1;
            }
            let published = shell.published_ns(step.t_ns);
            if last_fix_t.is_some() {
                estimate_out.send(step.t_ns, published, &estimate)?;
            }
            power_out.send(step.t_ns, published, &GpsPowerCommand { power_on: 1 })?;
            Ok(StepReport {
                inputs: guard.counts(),
                stale_steps,
                finished: false,
            })
        })
        .map_err(|e| e.to_string())?;
    tracing::info!(?exit, "orbit determination stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::init_tracing("aods-orbit-ukf");
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aods-orbit-ukf: {e}");
            ExitCode::FAILURE
        }
    }
}
