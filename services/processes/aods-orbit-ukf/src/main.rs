//! `aods-orbit-ukf`: the bus shell of the orbit stage (`mission::OrbitStage`: `OrbitUkf` on
//! the GPS fixes, started by the first one, one fix per `filter.orbit.min_fix_spacing_s`, and
//! the `GpsScheduler`, configured by `mission::orbit_config` and `mission::scheduler_config`).
//! Per lockstep step (gated on the acquisition): drain the GPS fixes (input guard: duplicates,
//! time backwards, NaN), run one stage step at the step's time, publish the new orbit output if
//! the stage made one (`mission::wire::orbit_estimate`; its header's valid time is the
//! output's time), publish the scheduler's power command for the next step, report health.
//!
//! Missing fixes (a dead acquisition, the receiver off) do not stop the stage: it propagates
//! at the output cadence and flags its outputs stale (`mission::orbit::STALE_AFTER_S`). A
//! refused step is logged and counted, and powers the receiver. A restarted upstream is a new
//! producer instance to the guard.
//!
//! Warm restart: after every step the stage's checkpoint (filter, GPS scheduler, fix spacing,
//! counters) is published and stored (`bus::Checkpoints`); at its first step a restarted
//! process resumes from the stored one if it passes the stage's checks
//! (`mission::OrbitStage::resume`): the filter carries on without waiting for the next GPS
//! window and the scheduler resumes its duty accounting. Otherwise it starts cold (the filter
//! from the next fix), saying which on its health topic and in the log.

use astro::time::Epoch;
use bus::{Checkpoints, InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{GpsFix, GpsPowerCommand, OrbitCheckpoint, OrbitEstimate, Stage};
use mission::{OrbitStage, wire};
use orbit_ukf::GpsMeasurement;
use std::process::ExitCode;

/// Why the process stopped (or refused to start).
#[derive(Debug, thiserror::Error)]
enum Error {
    /// The bus plumbing failed.
    #[error(transparent)]
    Bus(#[from] bus::BusError),
    /// The scenario or the stage's configuration was refused.
    #[error(transparent)]
    Mission(#[from] mission::MissionError),
}

fn run() -> Result<(), Error> {
    let args = ServiceArgs::from_env()?;
    let scenario = mission::Scenario::load_or_default(args.scenario.as_deref())?;
    let epoch = scenario.epoch()?;
    let mut stage = OrbitStage::new(&scenario, epoch)?;

    let shell = StageShell::open(Stage::OrbitUkf, &args)?;
    shell.record(&args, &scenario)?;
    let fixes: Subscriber<GpsFix> = shell.bus().subscriber()?;
    let mut estimate_out: Publisher<OrbitEstimate> = shell.bus().publisher()?;
    let mut power_out: Publisher<GpsPowerCommand> = shell.bus().publisher()?;
    let store = bus::checkpoint::store_dir(args.state_dir.as_deref(), shell.bus().domain())?;
    let mut checkpoints: Checkpoints<OrbitCheckpoint> =
        Checkpoints::open(shell.bus(), Stage::OrbitUkf, &store)?;
    let mut guard = InputGuard::new();
    let mut fixes_dropped = 0u64;
    tracing::info!("orbit determination ready");

    let exit = shell.run_consumer::<Error>(&[Stage::Acquisition], &[&fixes], |shell, step| {
        let t = Epoch::from_tai_ns(step.t_ns);
        checkpoints.start(step.t_ns, |payload| {
            stage.resume(&wire::orbit_stage_state(payload)?, t)
        });
        // At 1 Hz and one step per second there is at most one fix per step; should more
        // arrive (a backlog after a stall), the latest is taken and the others counted.
        let mut fix: Option<GpsMeasurement> = None;
        fixes.drain_checked(&mut guard, step.t_ns, |r, verdict| match verdict {
            Ok(()) => {
                fixes_dropped += u64::from(fix.is_some());
                fix = Some(wire::gps_measurement(&r.payload));
            }
            Err(reason) => tracing::warn!(?reason, "GPS fix rejected"),
        })?;
        let published = shell.published_ns(step.t_ns);
        let result = stage.step(t, fix.as_ref());
        if let Some(e) = &result.refused {
            tracing::warn!(%e, t_ns = step.t_ns, "orbit step refused");
        }
        // A repeated step (the restart's checkpoint was made after it) was published by the
        // predecessor: its output, its power command and its checkpoint.
        if !result.repeated {
            if let Some((t_valid_ns, estimate)) = wire::orbit_estimate(&result) {
                estimate_out.send(t_valid_ns, published, &estimate)?;
            }
            power_out.send(
                step.t_ns,
                published,
                &GpsPowerCommand {
                    power_on: u8::from(result.power_on),
                },
            )?;
            let checkpoint = wire::orbit_checkpoint(&stage.checkpoint());
            checkpoints.save(step.t_ns, published, &checkpoint)?;
        }
        Ok(StepReport {
            inputs: guard.counts(),
            stale_steps: stage.stale_steps(),
            state: checkpoints.report(),
            finished: false,
            ..StepReport::default()
        })
    })?;
    tracing::info!(
        ?exit,
        fixes = ?stage.fixes(),
        fixes_dropped,
        steps_refused = stage.steps_refused(),
        duty = ?stage.duty(),
        "orbit determination stopped"
    );
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-orbit-ukf", run)
}
