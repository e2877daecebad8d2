//! `aods-sim`: the world and hardware stand-in process. Publishes the raw sensor frames as the
//! hardware would, the truth on the evaluation-only topic, obeys the GPS power rail, and drives
//! the lockstep (or real-time) pacing of a run.
//!
//! Step k at `t_k = epoch + k * STEP_S` (the in-process engine's sequence): apply the GPS power
//! rail as relayed for step k - 1, move `sim::World` to `t_k`, publish every sample that fell
//! due (each stamped with its own sample time), then the truth at `t_k`, then the step marker.
//!
//! A restarted simulator finds the run in progress (the consumers' markers) and rebuilds its
//! world from the rail journal (`journal`) before it drives on.

mod devices;
mod journal;
mod replay;

use bus::{InputGuard, Publisher, ServiceArgs, StageShell, Subscriber};
use ipc_types::{
    GpsPowerRail, RawGpsFix, RawMagnetometer, RawReading, RawStarTracker, RawSunSensors, Stage,
    StepDone, Truth,
};
use mission::STEP_S;
use sim::world::{SensorSample, World};
use std::process::ExitCode;
use std::time::Duration;

/// Why the simulator stopped (or refused to start).
#[derive(Debug, thiserror::Error)]
enum Error {
    /// The bus plumbing failed.
    #[error(transparent)]
    Bus(#[from] bus::BusError),
    /// The scenario was refused.
    #[error(transparent)]
    Mission(#[from] mission::MissionError),
    /// The world (truth dynamics or a sensor model) failed.
    #[error("world: {0}")]
    World(#[from] sim::SimError),
    /// The rail journal cannot be written, or cannot rebuild the world of a run in progress.
    #[error("rail journal: {0}")]
    Journal(#[from] journal::JournalError),
    /// The recording to replay cannot be read.
    #[error("--recording: {0}")]
    Recording(#[from] recording::RecordingError),
    /// An emulated Linux device cannot be made or written (`--devices linux`).
    #[error("device emulator: {0}")]
    Devices(String),
}

/// How long the consumers may take to report ready at start-up (process start and node and
/// port creation take tens of milliseconds each; a loaded CI machine is far slower).
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// Flight stages the simulator waits for (ready at start; each step in lockstep).
const FLIGHT_CONSUMERS: [Stage; 5] = [
    Stage::Acquisition,
    Stage::GpsPowerRelay,
    Stage::Prefilter,
    Stage::AttitudeUkf,
    Stage::OrbitUkf,
];
/// In lockstep the evaluation recorder of `aods run` is waited for too, so no truth sample is
/// overwritten before it is recorded; in real time (the bench, no recorder) it is not.
const LOCKSTEP_CONSUMERS: [Stage; 6] = [
    Stage::Acquisition,
    Stage::GpsPowerRelay,
    Stage::Prefilter,
    Stage::AttitudeUkf,
    Stage::OrbitUkf,
    Stage::Recorder,
];
/// The simulator's publishers.
#[derive(Debug)]
struct Ports {
    sun: Publisher<RawSunSensors>,
    mag: Publisher<RawMagnetometer>,
    star_tracker: Publisher<RawStarTracker>,
    gps: Publisher<RawGpsFix>,
    truth: Publisher<Truth>,
}

/// Publishes one sample as the hardware delivers it, valid at its own sample time.
fn publish_sample(
    ports: &mut Ports,
    sample: &SensorSample,
    published_ns: i64,
) -> Result<(), bus::BusError> {
    publish_reading(ports, sample.raw_reading(), published_ns)
}

/// Publishes one raw reading, valid at its own time.
fn publish_reading(
    ports: &mut Ports,
    reading: RawReading,
    published_ns: i64,
) -> Result<(), bus::BusError> {
    match reading {
        RawReading::Sun(t_ns, raw) => ports.sun.send(t_ns, published_ns, &raw)?,
        RawReading::Mag(t_ns, raw) => ports.mag.send(t_ns, published_ns, &raw)?,
        RawReading::StarTracker(t_ns, raw) => ports.star_tracker.send(t_ns, published_ns, &raw)?,
        RawReading::Gps(t_ns, raw) => ports.gps.send(t_ns, published_ns, &raw)?,
    };
    Ok(())
}

fn run() -> Result<(), Error> {
    let args = ServiceArgs::from_env()?;
    let mut scenario = sim::Scenario::load_or_default(args.scenario.as_deref())?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let epoch = scenario.epoch()?;
    let duration_s = args.duration_s.unwrap_or(scenario.duration_s);
    // Steps 0..=last_step: the last lands on or before the duration (as the in-process engine).
    let last_step = (duration_s / STEP_S).floor() as u64;

    let consumers: &[Stage] = match args.timing {
        bus::Timing::Lockstep { .. } => &LOCKSTEP_CONSUMERS,
        bus::Timing::Realtime { .. } => &FLIGHT_CONSUMERS,
    };
    let shell = StageShell::open(Stage::Sim, &args)?;
    shell.record(&args, &scenario)?;
    let bus = shell.bus();
    let mut ports = Ports {
        sun: bus.publisher()?,
        mag: bus.publisher()?,
        star_tracker: bus.publisher()?,
        gps: bus.publisher()?,
        truth: bus.publisher()?,
    };
    let power_rail: Subscriber<GpsPowerRail> = bus.subscriber()?;
    if let Some(path) = args.recording.as_deref() {
        let replay = replay::Replay::load(path, epoch.tai_ns())?;
        let exit = replay::run(
            shell,
            ports,
            power_rail,
            consumers,
            replay,
            epoch.tai_ns(),
            last_step,
        )?;
        tracing::info!(?exit, "replay stopped");
        return Ok(());
    }
    // `--devices linux`: the world's readings go to emulated Linux devices (ptys, IIO trees,
    // the rail's stand-in) instead of the raw topics (docs/devices.md).
    let mut emulator = match args.devices {
        bus::Devices::Emulated => None,
        bus::Devices::Linux => {
            let config = scenario.devices.as_ref().ok_or_else(|| {
                Error::Devices("--devices linux: the scenario has no [devices] section".to_string())
            })?;
            let emulator = devices::DeviceEmulator::create(config, &scenario)
                .map_err(|e| Error::Devices(e.to_string()))?;
            tracing::info!("device emulator: writing the Linux devices of the scenario");
            Some(emulator)
        }
    };
    let mut rail_guard = InputGuard::new();
    let mut world = World::new(&scenario)?;
    let journal_path = bus::checkpoint::store_dir(args.state_dir.as_deref(), bus.domain())?
        .join(format!("{}aods-sim.journal", bus.domain().prefix()));
    let mut journal: Option<journal::Journal> = None;
    // The step the world is ready for.
    let mut world_step: u64 = 0;
    // The rail line's last reading (`--devices linux`).
    let mut world_rail: Option<bool> = None;
    tracing::info!(
        scenario = scenario.name,
        duration_s,
        steps = last_step + 1,
        "simulator ready"
    );

    let exit = shell.run_driver::<Error>(
        consumers,
        &[&power_rail],
        STARTUP_TIMEOUT,
        Duration::from_secs_f64(STEP_S),
        |shell, step| {
            if step > last_step {
                return Ok(None);
            }
            let t = epoch.plus_seconds(step as f64 * STEP_S);
            if journal.is_none() {
                journal = Some(if step == 0 {
                    journal::Journal::create(&journal_path, scenario.seed, epoch.tai_ns())?
                } else {
                    // A restart: the same world, replayed through the journal to `step`.
                    let (rails, j) = journal::Journal::resume(
                        &journal_path,
                        scenario.seed,
                        epoch.tai_ns(),
                        step,
                        matches!(args.timing, bus::Timing::Realtime { .. }),
                    )?;
                    for (k, rail) in rails.iter().enumerate().skip(world_step as usize) {
                        if let Some(on) = rail {
                            world.set_gps_power(*on);
                        }
                        world.step(epoch.plus_seconds(k as f64 * STEP_S))?;
                    }
                    tracing::warn!(step, "world rebuilt from the rail journal");
                    world_step = step;
                    j
                });
            }
            let mut rail = None;
            power_rail.drain_checked(&mut rail_guard, t.tai_ns(), |r, verdict| match verdict {
                Ok(()) => rail = Some(r.payload.power_on != 0),
                Err(reason) => tracing::warn!(?reason, "power rail command rejected"),
            })?;
            if let Some(e) = &emulator {
                // The rail as the GPIO line (or its stand-in) reads, when it changed.
                let line = e.gps_power();
                rail = line.filter(|on| Some(*on) != world_rail);
                if line.is_some() {
                    world_rail = line;
                }
            }
            if let Some(j) = journal.as_mut() {
                j.append(rail)?;
            }
            if let Some(on) = rail {
                world.set_gps_power(on);
            }
            let samples = world.step(t)?;
            world_step = step + 1;
            // Stamped when the samples leave the hardware stand-in, after the world's own
            // computation: the start of the latency that `aods run --realtime` reports.
            let published = shell.published_ns(t.tai_ns());
            for sample in &samples {
                match emulator.as_mut() {
                    Some(e) => e
                        .emit(&sample.raw_reading())
                        .map_err(|err| Error::Devices(err.to_string()))?,
                    None => publish_sample(&mut ports, sample, published)?,
                }
            }
            let truth = world.truth_snapshot()?;
            ports.truth.send(t.tai_ns(), published, &truth.payload())?;
            Ok(Some(StepDone {
                stage: Stage::Sim.code(),
                final_step: u8::from(step == last_step),
                step,
                t_ns: t.tai_ns(),
            }))
        },
    )?;
    if let Some(e) = &emulator {
        tracing::info!(
            injected = ?e.injected(),
            unheard_writes = e.unheard_writes(),
            "device emulator: faults injected into what acquisition heard"
        );
    }
    tracing::info!(?exit, "simulator stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-sim", run)
}
