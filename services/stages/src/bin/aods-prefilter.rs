//! `aods-prefilter`: the bus shell of the measurement prefilter. Per lockstep step: drain the
//! acquisition's sensor frames (input guard: duplicates, time backwards, NaN), run each through
//! `Prefilter::process` (Max Current sun vector, magnetometer and star-tracker checks), publish
//! the accepted vectors (and a sun vector marked invalid when the Sun is refused), report
//! health. The configuration is `mission::prefilter_config`, the
//! in-process engine's.

use bus::{InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{MagVector, SensorFrame, Stage, StarTrackerQuat, SunVector, TopicPayload};
use prefilter::{AttitudeSamples, Prefilter};
use std::process::ExitCode;

const SENSOR_COUNT: usize = ipc_types::SUN_SENSOR_COUNT;

fn samples_of(frame: &SensorFrame) -> AttitudeSamples<SENSOR_COUNT> {
    AttitudeSamples {
        sun_currents_a: (frame.sun_fresh != 0).then_some(frame.sun_currents_a),
        mag_body_nt: (frame.mag_fresh != 0).then_some(frame.mag_body_nT),
        star_tracker_q_wxyz: [0, 1]
            .map(|i| (frame.star_tracker_fresh[i] != 0).then_some(frame.star_tracker_q_wxyz[i])),
    }
}

struct Outputs {
    sun: Publisher<SunVector>,
    mag: Publisher<MagVector>,
    star_tracker: Publisher<StarTrackerQuat>,
}

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let scenario =
        mission::Scenario::load_or_default(args.scenario.as_deref()).map_err(|e| e.to_string())?;
    let mut prefilter =
        Prefilter::new(mission::prefilter_config(&scenario)).map_err(|e| e.to_string())?;

    let shell = StageShell::open(Stage::Prefilter, &args).map_err(|e| e.to_string())?;
    let frames: Subscriber<SensorFrame> = shell.bus().subscriber().map_err(|e| e.to_string())?;
    let mut out = Outputs {
        sun: shell.bus().publisher().map_err(|e| e.to_string())?,
        mag: shell.bus().publisher().map_err(|e| e.to_string())?,
        star_tracker: shell.bus().publisher().map_err(|e| e.to_string())?,
    };
    let mut guard = InputGuard::new();
    let mut stale_steps = 0u64;
    let mut accepted = Vec::with_capacity(SensorFrame::TOPIC.qos.subscriber_max_buffer_size);
    tracing::info!("prefilter ready");

    let exit = shell
        .run_consumer::<bus::BusError>(&[Stage::Acquisition], &[&frames], |shell, step| {
            accepted.clear();
            frames.drain(|r| match guard.check(&r.header, &r.payload) {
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
                let result = prefilter.process(&samples_of(&r.payload));
                match result.sun {
                    Some(Ok(s)) => {
                        let d = s.direction_body;
                        let v = SunVector {
                            valid: 1,
                            s_body_unit: [d.x, d.y, d.z],
                        };
                        out.sun.send(t, published, &v)?;
                    }
                    Some(Err(reason)) => {
                        // Published all the same, marked invalid (the attitude filter skips
                        // it): the topic keeps its 1 Hz beat through eclipse, so that its
                        // real-time deadline tells a hung prefilter from the Earth's shadow.
                        tracing::debug!(%reason, "no sun vector");
                        out.sun.send(t, published, &SunVector::default())?;
                    }
                    None => {}
                }
                match result.mag {
                    Some(Ok(m)) => {
                        let b = m.field_body_nt;
                        out.mag.send(
                            t,
                            published,
                            &MagVector {
                                b_body_nT: [b.x, b.y, b.z],
                            },
                        )?;
                    }
                    Some(Err(reason)) => tracing::debug!(%reason, "no magnetometer vector"),
                    None => {}
                }
                for (index, tracker) in result.star_trackers.iter().enumerate() {
                    match tracker {
                        Some(Ok(q)) => {
                            let quat = StarTrackerQuat {
                                tracker_index: index as u8,
                                q_body_from_eci_wxyz: [q.w, q.i, q.j, q.k],
                            };
                            out.star_tracker.send(t, published, &quat)?;
                        }
                        Some(Err(reason)) => tracing::debug!(%reason, index, "no quaternion"),
                        None => {}
                    }
                }
            }
            Ok(StepReport {
                inputs: guard.counts(),
                stale_steps,
                finished: false,
            })
        })
        .map_err(|e| e.to_string())?;
    tracing::info!(?exit, counters = ?prefilter.counters(), "prefilter stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-prefilter", run)
}
