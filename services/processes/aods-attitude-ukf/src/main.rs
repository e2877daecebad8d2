//! `aods-attitude-ukf`: the bus shell of the attitude stage (`mission::AttitudeStage`, the
//! in-process engine's: the reference vectors at the latest orbit output moved to the step's
//! time, the attitude UKF's step under the known torque, the boom tracker after it with its
//! own covariance). Per lockstep step (gated on the prefilter and the orbit service): drain the
//! prefiltered vectors and the orbit estimate (one input guard each: duplicates, time
//! backwards, NaN), run one stage step, publish the estimate
//! (`mission::wire::attitude_estimate`), report health.
//!
//! Missing inputs (a dead prefilter, no new orbit estimate) do not stop the filter: it
//! propagates without a measurement and flags its estimate stale (`mission::attitude`). A
//! refused step is logged and counted, and the next step tries again.
//!
//! Warm restart: after every step the stage's checkpoint is published and stored
//! (`bus::Checkpoints`); at its first step a restarted process resumes from the stored one if
//! it passes the stage's checks (`mission::AttitudeStage::resume`) and starts cold otherwise,
//! saying which on its health topic and in the log.

use astro::time::Epoch;
use bus::{Checkpoints, InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{
    AttitudeCheckpoint, AttitudeEstimate, MagVector, OrbitEstimate, Stage, StarTrackerQuat,
    SunVector,
};
use mission::{AttitudeInputs, AttitudeStage, wire};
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
    let mut stage = AttitudeStage::new(&scenario)?;

    let shell = StageShell::open(Stage::AttitudeUkf, &args)?;
    shell.record(&args, &scenario)?;
    let bus = shell.bus();
    let sun: Subscriber<SunVector> = bus.subscriber()?;
    let mag: Subscriber<MagVector> = bus.subscriber()?;
    let star_tracker: Subscriber<StarTrackerQuat> = bus.subscriber()?;
    let orbit: Subscriber<OrbitEstimate> = bus.subscriber()?;
    let mut estimate_out: Publisher<AttitudeEstimate> = bus.publisher()?;
    let store = bus::checkpoint::store_dir(args.state_dir.as_deref(), bus.domain())?;
    let mut checkpoints: Checkpoints<AttitudeCheckpoint> =
        Checkpoints::open(bus, Stage::AttitudeUkf, &store)?;
    let mut guards: [InputGuard; 4] = Default::default();
    tracing::info!("attitude UKF ready");

    let exit = shell.run_consumer::<Error>(
        &[Stage::Prefilter, Stage::OrbitUkf],
        &[&sun, &mag, &star_tracker, &orbit],
        |shell, step| {
            let t = Epoch::from_tai_ns(step.t_ns);
            // First step: resume from the stored checkpoint, before this step's inputs (a
            // newer orbit estimate replaces the checkpoint's).
            checkpoints.start(step.t_ns, |payload| {
                stage.resume(&wire::attitude_stage_state(payload)?, t)
            });
            let [g_sun, g_mag, g_st, g_orbit] = &mut guards;
            let reject = |what: &str, reason| tracing::warn!(what, ?reason, "input rejected");
            let mut inputs = AttitudeInputs::default();
            sun.drain_checked(g_sun, step.t_ns, |r, verdict| match verdict {
                Ok(()) => inputs.add_sun(&r.payload),
                Err(e) => reject("sun vector", e),
            })?;
            mag.drain_checked(g_mag, step.t_ns, |r, verdict| match verdict {
                Ok(()) => inputs.add_mag(&r.payload),
                Err(e) => reject("magnetometer vector", e),
            })?;
            star_tracker.drain_checked(g_st, step.t_ns, |r, verdict| match verdict {
                Ok(()) => {
                    if let Err(e) = inputs.add_star_tracker(&r.payload) {
                        tracing::warn!(%e, "star-tracker quaternion not used");
                    }
                }
                Err(e) => reject("star-tracker quaternion", e),
            })?;
            orbit.drain_checked(g_orbit, step.t_ns, |r, verdict| match verdict {
                Ok(()) => stage.set_orbit_estimate(r.header.t_valid_ns, &r.payload),
                Err(e) => reject("orbit estimate", e),
            })?;

            let result = stage.step(t, &inputs, None);
            if let Some(source) = result.started {
                tracing::info!(?source, t_ns = step.t_ns, "attitude initialised");
            }
            if let Some(source) = result.report.reinitialised {
                tracing::warn!(?source, t_ns = step.t_ns, "attitude re-initialised");
            }
            if let Some(e) = &result.refused {
                tracing::warn!(%e, t_ns = step.t_ns, "attitude step refused");
            }
            // A repeated step (the restart's checkpoint was made after it) was published by
            // the predecessor.
            if let Some(estimate) = stage.estimate().filter(|_| !result.repeated) {
                let payload = wire::attitude_estimate(&estimate, &result.updates, result.fresh);
                estimate_out.send(step.t_ns, shell.published_ns(step.t_ns), &payload)?;
            }
            if let Some(state) = stage.checkpoint().filter(|_| !result.repeated) {
                let payload = wire::attitude_checkpoint(&state);
                checkpoints.save(step.t_ns, shell.published_ns(step.t_ns), &payload)?;
            }
            let inputs = guards
                .iter()
                .fold(bus::GuardCounts::default(), |acc, g| acc.plus(g.counts()));
            Ok(StepReport {
                inputs,
                stale_steps: stage.counters().stale_steps,
                state: checkpoints.report(),
                finished: false,
                ..StepReport::default()
            })
        },
    )?;
    tracing::info!(
        ?exit,
        filter = ?stage.filter().counters(),
        stage = ?stage.counters(),
        "attitude UKF stopped"
    );
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-attitude-ukf", run)
}
