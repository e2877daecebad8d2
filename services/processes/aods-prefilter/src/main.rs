//! `aods-prefilter`: the bus shell of the prefilter stage (`mission::PrefilterStage`: Max
//! Current sun vector, magnetometer and star-tracker checks, configured by
//! `mission::prefilter_config`). Per lockstep step: drain the acquisition's sensor frames
//! (input guard: duplicates, time backwards, NaN), run each through the stage, publish the
//! payloads it returns (a sun vector marked invalid when the Sun is withheld, so the topic
//! keeps its beat through eclipse), report health.

use bus::{InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{MagVector, SensorFrame, Stage, StarTrackerQuat, SunVector, TopicPayload};
use mission::PrefilterStage;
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

struct Outputs {
    sun: Publisher<SunVector>,
    mag: Publisher<MagVector>,
    star_tracker: Publisher<StarTrackerQuat>,
}

fn run() -> Result<(), Error> {
    let args = ServiceArgs::from_env()?;
    let scenario = mission::Scenario::load_or_default(args.scenario.as_deref())?;
    let mut stage = PrefilterStage::new(&scenario)?;

    let shell = StageShell::open(Stage::Prefilter, &args)?;
    shell.record(&args, &scenario)?;
    let frames: Subscriber<SensorFrame> = shell.bus().subscriber()?;
    let mut out = Outputs {
        sun: shell.bus().publisher()?,
        mag: shell.bus().publisher()?,
        star_tracker: shell.bus().publisher()?,
    };
    let mut guard = InputGuard::new();
    let mut stale_steps = 0u64;
    let mut accepted = Vec::with_capacity(SensorFrame::TOPIC.qos.subscriber_max_buffer_size);
    tracing::info!("prefilter ready");

    let exit = shell.run_consumer::<Error>(&[Stage::Acquisition], &[&frames], |shell, step| {
        accepted.clear();
        frames.drain_checked(&mut guard, step.t_ns, |r, verdict| match verdict {
            Ok(()) => accepted.push(r),
            Err(reason) => tracing::warn!(
                ?reason,
                sequence = r.header.sequence,
                "sensor frame rejected"
            ),
        })?;
        if accepted.is_empty() {
            stale_steps += 1;
        }
        for r in &accepted {
            let t = r.header.t_valid_ns;
            let published = shell.published_ns(step.t_ns);
            let outputs = stage.step(&r.payload);
            if let Some(sun) = &outputs.sun {
                out.sun.send(t, published, sun)?;
            }
            if let Some(mag) = &outputs.mag {
                out.mag.send(t, published, mag)?;
            }
            for quat in outputs.star_trackers.iter().flatten() {
                out.star_tracker.send(t, published, quat)?;
            }
            let result = &outputs.result;
            if let Some(Err(reason)) = &result.sun {
                tracing::debug!(%reason, "no sun vector");
            }
            if let Some(Err(reason)) = &result.mag {
                tracing::debug!(%reason, "no magnetometer vector");
            }
            for (index, tracker) in result.star_trackers.iter().enumerate() {
                if let Some(Err(reason)) = tracker {
                    tracing::debug!(%reason, index, "no quaternion");
                }
            }
        }
        Ok(StepReport {
            inputs: guard.counts(),
            stale_steps,
            state: bus::StateReport::default(),
            finished: false,
            ..StepReport::default()
        })
    })?;
    tracing::info!(?exit, counters = ?stage.counters(), "prefilter stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-prefilter", run)
}
