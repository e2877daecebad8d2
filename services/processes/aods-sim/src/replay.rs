//! The simulator's replay mode (`--recording FILE`, what `aods replay` starts): no world is
//! simulated. Step k publishes the raw samples a bus recording holds for it (those valid after
//! step k - 1 and at or before step k, as the world delivers them) and the recorded truth at
//! step k, with the lockstep or real-time pacing of a run; the flight services behind it
//! cannot tell the difference, so a lockstep replay reproduces the recorded estimates bit for
//! bit (tests/tests/replay.rs).
//!
//! The GPS power rail is not obeyed: the recorded fixes are replayed as recorded. A replayed
//! orbit filter that commands the rail otherwise than the recording is told once, in the log.

use crate::{Error, Ports, publish_reading};
use bus::{InputGuard, StageShell, Subscriber};
use ipc_types::{GpsPowerRail, RawReading, Stage, StepDone, Truth};
use recording::Recording;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// Simulated ns per step (`mission::STEP_S`).
const STEP_NS: i64 = 1_000_000_000;

/// One step of the recording.
#[derive(Debug, Default)]
struct Step {
    readings: Vec<RawReading>,
    truth: Option<Truth>,
}

/// The recorded steps, by index.
#[derive(Debug)]
pub struct Replay {
    steps: BTreeMap<u64, Step>,
}

/// The step a sample valid at `t_ns` is published in: the first step at or after it.
fn step_of(epoch_ns: i64, t_ns: i64) -> Option<u64> {
    let after = t_ns.checked_sub(epoch_ns).filter(|d| *d >= 0)?;
    u64::try_from(after / STEP_NS + i64::from(after % STEP_NS != 0)).ok()
}

impl Replay {
    /// Reads the recording at `path` for a run starting at `epoch_ns`: up to its damage, if
    /// any (logged). A sample recorded twice (a restarted simulator published its step again)
    /// is replayed once.
    pub fn load(path: &Path, epoch_ns: i64) -> Result<Replay, recording::RecordingError> {
        let recording = Recording::read(path)?;
        if let Some(damage) = &recording.damage {
            tracing::warn!(%damage, "recording damaged: replaying what precedes the damage");
        }
        let mut steps: BTreeMap<u64, Step> = BTreeMap::new();
        let (readings, mut undecodable) = recording.raw_readings();
        for reading in readings {
            if let Some(k) = step_of(epoch_ns, reading.t_valid_ns()) {
                steps.entry(k).or_default().readings.push(reading);
            }
        }
        let (truths, bad) = recording.samples::<Truth>();
        undecodable += bad;
        for (h, p) in &truths {
            if let Some(k) = step_of(epoch_ns, h.t_valid_ns) {
                steps.entry(k).or_default().truth.get_or_insert(*p);
            }
        }
        if undecodable > 0 {
            tracing::warn!(undecodable, "recorded samples of a wrong length left out");
        }
        Ok(Replay { steps })
    }

    /// The last step of the recording with its truth (the recorder writes a step's raw
    /// samples in the chunk of its truth or an earlier one, so such a step is whole).
    pub fn last_step(&self) -> Option<u64> {
        self.steps
            .iter()
            .rev()
            .find(|(_, s)| s.truth.is_some())
            .map(|(k, _)| *k)
    }
}

/// Drives the run from `replay` until its last step (or `last_step`, if earlier).
pub fn run(
    shell: StageShell,
    mut ports: Ports,
    power_rail: Subscriber<GpsPowerRail>,
    consumers: &[Stage],
    replay: Replay,
    epoch_ns: i64,
    last_step: u64,
) -> Result<bus::LoopExit, Error> {
    let last_step = replay.last_step().map_or(0, |k| k.min(last_step));
    tracing::info!(
        steps = last_step + 1,
        "replaying a recording: no world is simulated"
    );
    let mut rail_guard = InputGuard::new();
    let mut told = false;
    let exit = shell.run_driver::<Error>(
        consumers,
        &[&power_rail],
        crate::STARTUP_TIMEOUT,
        Duration::from_secs_f64(mission::STEP_S),
        |shell, step| {
            if step > last_step {
                return Ok(None);
            }
            let t_ns = epoch_ns + step as i64 * STEP_NS;
            let recorded = replay.steps.get(&step);
            let mut rail = None;
            power_rail.drain_checked(&mut rail_guard, t_ns, |r, verdict| {
                if verdict.is_ok() {
                    rail = Some(r.payload.power_on);
                }
            })?;
            // The rail relayed in step k - 1 is the one in force at step k, as its truth says.
            let recorded_rail = recorded.and_then(|s| s.truth).map(|t| t.gps_power_on);
            if let (Some(on), Some(was)) = (rail, recorded_rail)
                && on != was
                && !told
            {
                told = true;
                tracing::warn!(
                    step,
                    commanded = on,
                    recorded = was,
                    "the replayed GPS power command differs from the recording: its fixes are \
                     replayed as recorded"
                );
            }
            let published = shell.published_ns(t_ns);
            if let Some(recorded) = recorded {
                for reading in &recorded.readings {
                    publish_reading(&mut ports, *reading, published)?;
                }
                if let Some(truth) = &recorded.truth {
                    ports.truth.send(t_ns, published, truth)?;
                }
            }
            Ok(Some(StepDone {
                stage: Stage::Sim.code(),
                final_step: u8::from(step == last_step),
                step,
                t_ns,
            }))
        },
    )?;
    Ok(exit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_is_published_at_the_first_step_at_or_after_its_time() {
        let e = 1_000 * STEP_NS;
        assert_eq!(step_of(e, e), Some(0));
        assert_eq!(step_of(e, e + 1), Some(1));
        assert_eq!(step_of(e, e + STEP_NS), Some(1));
        assert_eq!(step_of(e, e + STEP_NS + 1), Some(2));
        assert_eq!(step_of(e, e - 1), None, "before the epoch");
    }
}
