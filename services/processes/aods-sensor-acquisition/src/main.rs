//! `aods-sensor-acquisition`: the bus shell of sensor acquisition. Per step: relay the orbit
//! UKF's GPS power command to the receiver, read the step's raw readings through the driver
//! (the device emulator's raw topics, or a replay file with `--replay FILE`), range-check and
//! time-tag them, publish the sensor frame and the GPS fix, report health.
//!
//! Two phases. The acquisition phase: in lockstep gated on the simulator's step marker; in
//! real time on acquisition's own flight schedule (`bus::StageShell::run_flight`: a cycle per
//! `mission::STEP_S / speed` on `CLOCK_MONOTONIC`, time-tagged by the OBC clock, which GPS
//! time corrects; docs/design.md "Flight timing"), so that the flight side owns its timing
//! and the simulator is only a device emulator. The GPS power relay is gated on the orbit
//! UKF's marker: its power command of step k is relayed to the rail and marked as
//! `Stage::GpsPowerRelay`; in lockstep the simulator waits for that marker, so the command of
//! step k is in force for step k + 1, as in the in-process engine.

use acquisition::Acquisition;
use astro::time::Epoch;
use bus::flight::{CycleGrid, ObcClock, TimeSource};
use bus::{
    Devices, FlightSchedule, InputGuard, Phase, Publisher, ServiceArgs, StageShell, StepReport,
    Subscriber, Timing, WakeSource,
};
use device_layer::DeviceSet;
use devices::{SensorDriver, SimRawPorts};
use error::AcquisitionServiceError as Error;
use ipc_types::{GpsFix, GpsPowerCommand, RawReading, SensorFrame, Stage};
use std::process::ExitCode;
use std::time::Duration;

mod device_layer;
mod devices;
mod error;
mod linux;

fn run() -> Result<(), Error> {
    let args = ServiceArgs::from_env()?;
    let scenario = mission::Scenario::load_or_default(args.scenario.as_deref())?;
    let mut acquisition = Acquisition::new(mission::range_limits(&scenario))?;

    let shell = StageShell::open(Stage::Acquisition, &args)?;
    shell.record(&args, &scenario)?;
    let power_commands: Subscriber<GpsPowerCommand> = shell.bus().subscriber()?;
    let mut frames_out: Publisher<SensorFrame> = shell.bus().publisher()?;
    let mut gps_out: Publisher<GpsFix> = shell.bus().publisher()?;
    let flight = flight_schedule(&args, &scenario)?;
    let emulated = args.replay.is_none() && args.devices == Devices::Emulated;
    let raw_ports = if emulated {
        Some(SimRawPorts::open(shell.bus())?)
    } else {
        None
    };
    let mut driver: Box<dyn SensorDriver + '_> = match (&args.replay, &raw_ports, args.devices) {
        (Some(path), _, _) => Box::new(DeviceSet::replay(path)?),
        (None, Some(ports), _) => {
            Box::new(DeviceSet::emulated(shell.bus(), ports, flight.is_some())?)
        }
        (None, None, Devices::Linux) => {
            if flight.is_none() {
                return Err(Error::Io(
                    "--devices linux needs --realtime: real devices are read on acquisition's \
                     own schedule"
                        .to_string(),
                ));
            }
            let config = scenario.devices.as_ref().ok_or_else(|| {
                Error::Io("--devices linux: the scenario has no [devices] section".to_string())
            })?;
            Box::new(DeviceSet::linux(config, &scenario)?)
        }
        (None, None, Devices::Emulated) => {
            return Err(Error::Io("no driver configured".to_string()));
        }
    };
    let mut wake_sources: Vec<&dyn WakeSource> = vec![&power_commands];
    if let Some(ports) = &raw_ports {
        wake_sources.extend(ports.wake_sources());
    }
    let mut command_guard = InputGuard::new();
    let mut readings = Vec::with_capacity(64);
    let mut stale_steps = 0u64;
    let mut time_unknown_logged = false;
    let acquire = Phase {
        upstream: &[Stage::Sim],
        marks_as: Stage::Acquisition,
    };
    let relay = Phase {
        upstream: &[Stage::OrbitUkf],
        marks_as: Stage::GpsPowerRelay,
    };
    // Phase 0 is the acquisition (the simulator's step or the flight cycle), 1 the relay.
    const ACQUIRE: usize = 0;
    tracing::info!(replay = ?args.replay, flight = ?flight, "acquisition ready");

    let step_fn =
        |shell: &StageShell, phase: usize, step: &ipc_types::StepDone| {
            if phase == ACQUIRE {
                readings.clear();
                driver.read(step.t_ns, &mut readings)?;
                // Known before this cycle's fixes: a cycle that set the time publishes
                // nothing (its marker carries the time from before the set).
                let time_known = shell.obc_clock().is_none_or(|c| c.is_known());
                // The OBC clock against the receiver's time (flight timing only).
                for r in &readings {
                    if let RawReading::Gps(_, fix) = r
                        && fix.valid != 0
                        && fix.gps_time_s.is_finite()
                    {
                        let gps = Epoch::from_gps_seconds(fix.gps_time_s).tai_ns();
                        shell.observe_gps_time(step.step, gps);
                    }
                }
                // Until the OBC's time is known (docs/design.md "Time on the OBC") nothing is
                // time-tagged: the cycle is marked, its readings are dropped and it is stale.
                if !time_known {
                    if !time_unknown_logged {
                        time_unknown_logged = true;
                        tracing::warn!(
                            "OBC time not known yet (system clock, no GPS fix): publishing no \
                             frame and no fix until GPS time confirms or sets it"
                        );
                    }
                    stale_steps += 1;
                } else {
                    let cycle = acquisition.assemble(&readings);
                    let published = shell.published_ns(step.t_ns);
                    match cycle.frame {
                        Some(frame) => {
                            frames_out.send(step.t_ns, published, &frame)?;
                        }
                        None => stale_steps += 1,
                    }
                    if let Some((t_latch, fix)) = cycle.gps {
                        gps_out.send(t_latch, published, &fix)?;
                    }
                }
            } else {
                let mut commanded = None;
                power_commands.drain_checked(&mut command_guard, step.t_ns, |r, verdict| {
                    match verdict {
                        Ok(()) => commanded = Some(r.payload.power_on != 0),
                        Err(reason) => tracing::warn!(?reason, "GPS power command rejected"),
                    }
                })?;
                if let Some(on) = commanded {
                    driver.set_gps_power(step.t_ns, on)?;
                }
            }
            Ok::<_, Error>(StepReport {
                inputs: driver.input_counts().plus(command_guard.counts()),
                stale_steps,
                devices: driver.device_counts(),
                ..StepReport::default()
            })
        };
    let exit = match flight {
        Some(schedule) => shell.run_flight::<Error>(schedule, &[relay], &wake_sources, step_fn)?,
        None => shell.run_phases::<Error>(&[acquire, relay], &wake_sources, step_fn)?,
    };
    tracing::info!(?exit, rejected = ?acquisition.rejected(), "acquisition stopped");
    Ok(())
}

/// The flight schedule of a real-time run (`None` in lockstep, where the simulator's markers
/// lead; with `--replay` and no simulator, a lockstep run has no one to lead it): a cycle
/// every `mission::STEP_S` of OBC time, i.e. `STEP_S / speed` of `CLOCK_MONOTONIC`, from the
/// time anchor (`--time-anchor-ns`: the OBC clock as set by ground, shared with the device
/// emulator) or from now (the OBC clock from the system clock, `CLOCK_REALTIME` as TAI through
/// the leap-second table, not known until GPS confirms or sets it).
fn flight_schedule(
    args: &ServiceArgs,
    scenario: &mission::Scenario,
) -> Result<Option<FlightSchedule>, Error> {
    let Timing::Realtime { speed } = args.timing else {
        return Ok(None);
    };
    let step_ns = (mission::STEP_S * 1e9).round() as i64;
    let period = Duration::from_secs_f64(mission::STEP_S / speed);
    let (grid, clock) = match args.time_anchor_ns {
        Some(anchor) => {
            let epoch = scenario.epoch()?.tai_ns();
            let clock = ObcClock::new(epoch, 0, step_ns, TimeSource::Ground);
            (CycleGrid::new(anchor, period), clock)
        }
        None => {
            let now = bus::monotonic_ns();
            let unix_ns = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
            let tai = Epoch::from_unix_ns(unix_ns).tai_ns();
            let clock = ObcClock::new(tai, 0, step_ns, TimeSource::SystemClock);
            (CycleGrid::new(now, period), clock)
        }
    };
    let last = args
        .duration_s
        .map(|d| (d / mission::STEP_S).floor() as u64);
    Ok(Some(FlightSchedule {
        grid,
        clock,
        last,
        marks_as: Stage::Acquisition,
    }))
}

fn main() -> ExitCode {
    bus::service_main("aods-sensor-acquisition", run)
}
