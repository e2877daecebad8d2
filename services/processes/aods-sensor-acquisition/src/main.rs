//! `aods-sensor-acquisition`: the bus shell of sensor acquisition. Per lockstep step: relay
//! the orbit UKF's GPS power command to the receiver, read the step's raw readings through the
//! driver (the simulator's raw topics, or a replay file with `--replay FILE`), range-check and
//! time-tag them, publish the sensor frame and the GPS fix, report health.
//!
//! Two lockstep phases: the acquisition phase (gated on the simulator's step marker) and the
//! GPS power relay (gated on the orbit UKF's marker: its power command of step k is relayed to
//! the rail and marked as `Stage::GpsPowerRelay`; the simulator waits for that marker, so the
//! command of step k is in force for step k + 1, as in the in-process engine).

use acquisition::Acquisition;
use bus::{
    InputGuard, Phase, Publisher, ServiceArgs, StageShell, StepReport, Subscriber, WakeSource,
};
use devices::{ReplayDriver, SensorDriver, SimBusDriver, SimRawPorts};
use error::AcquisitionServiceError as Error;
use ipc_types::{GpsFix, GpsPowerCommand, SensorFrame, Stage};
use std::process::ExitCode;

mod devices;
mod error;

fn run() -> Result<(), Error> {
    let args = ServiceArgs::from_env()?;
    let scenario = mission::Scenario::load_or_default(args.scenario.as_deref())?;
    let mut acquisition = Acquisition::new(mission::range_limits(&scenario))?;

    let shell = StageShell::open(Stage::Acquisition, &args)?;
    shell.record(&args, &scenario)?;
    let power_commands: Subscriber<GpsPowerCommand> = shell.bus().subscriber()?;
    let mut frames_out: Publisher<SensorFrame> = shell.bus().publisher()?;
    let mut gps_out: Publisher<GpsFix> = shell.bus().publisher()?;
    let raw_ports = match &args.replay {
        Some(_) => None,
        None => Some(SimRawPorts::open(shell.bus())?),
    };
    let mut driver: Box<dyn SensorDriver + '_> = match (&args.replay, &raw_ports) {
        (Some(path), _) => Box::new(ReplayDriver::from_file(path)?),
        (None, Some(ports)) => Box::new(SimBusDriver::new(shell.bus(), ports)?),
        (None, None) => return Err(Error::Io("no driver configured".to_string())),
    };
    let mut wake_sources: Vec<&dyn WakeSource> = vec![&power_commands];
    if let Some(ports) = &raw_ports {
        wake_sources.extend(ports.wake_sources());
    }
    let mut command_guard = InputGuard::new();
    let mut readings = Vec::with_capacity(64);
    let mut stale_steps = 0u64;
    let phases = [
        Phase {
            upstream: &[Stage::Sim],
            marks_as: Stage::Acquisition,
        },
        Phase {
            upstream: &[Stage::OrbitUkf],
            marks_as: Stage::GpsPowerRelay,
        },
    ];
    const ACQUIRE: usize = 0;
    tracing::info!(replay = ?args.replay, "acquisition ready");

    let exit =
        shell.run_phases::<Error>(&phases, &wake_sources, |shell, phase, step| {
            if phase == ACQUIRE {
                readings.clear();
                driver.read(step.t_ns, &mut readings)?;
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
            Ok(StepReport {
                inputs: driver.input_counts().plus(command_guard.counts()),
                stale_steps,
                devices: driver.device_counts(),
                clock: bus::ClockReport::default(),
                state: bus::StateReport::default(),
                finished: false,
            })
        })?;
    tracing::info!(?exit, rejected = ?acquisition.rejected(), "acquisition stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-sensor-acquisition", run)
}
