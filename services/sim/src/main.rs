//! `aods-sim`: the world and hardware stand-in process. Publishes the raw sensor frames as the
//! hardware would, the truth on the evaluation-only topic, obeys the GPS power rail, and drives
//! the lockstep (or real-time) pacing of a run.
//!
//! Step k at `t_k = epoch + k * STEP_S` (the in-process engine's sequence): apply the GPS power
//! rail as relayed for step k - 1, move `sim::World` to `t_k`, publish every sample that fell
//! due (each stamped with its own sample time), then the truth at `t_k`, then the step marker.

use bus::{InputGuard, Publisher, ServiceArgs, StageShell, Subscriber};
use ipc_types::{
    GpsPowerRail, RawGpsFix, RawMagnetometer, RawStarTracker, RawSunSensors, Stage, StepDone, Truth,
};
use mission::STEP_S;
use sim::world::{SensorSample, TruthSnapshot, World};
use std::process::ExitCode;
use std::time::Duration;

/// A failure of the world or of the bus, ending the simulator.
#[derive(Debug)]
struct SimFailure(String);

impl From<bus::BusError> for SimFailure {
    fn from(e: bus::BusError) -> Self {
        SimFailure(e.to_string())
    }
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
    let t_ns = sample.t().tai_ns();
    match sample {
        SensorSample::Sun(f) => ports.sun.send(
            t_ns,
            published_ns,
            &RawSunSensors {
                currents_a: f.currents_a,
            },
        )?,
        SensorSample::Magnetometer(f) => ports.mag.send(
            t_ns,
            published_ns,
            &RawMagnetometer {
                b_body_nT: f.b_body_nt,
            },
        )?,
        SensorSample::StarTracker(f) => ports.star_tracker.send(
            t_ns,
            published_ns,
            &RawStarTracker {
                tracker_index: f.tracker as u8,
                valid: u8::from(f.valid()),
                q_body_from_eci_wxyz: f.q_body_from_eci_wxyz,
            },
        )?,
        SensorSample::Gps(f) => ports.gps.send(
            t_ns,
            published_ns,
            &RawGpsFix {
                valid: 1,
                r_ecef_m: f.r_ecef_m,
                v_ecef_m_s: f.v_ecef_m_s,
                gps_time_s: f.gps_time_s,
            },
        )?,
    };
    Ok(())
}

fn truth_payload(t: &TruthSnapshot) -> Truth {
    let q = t.q_body_from_eci.quaternion();
    Truth {
        lit_fraction: t.lit_fraction,
        gps_power_on: u8::from(t.gps_powered),
        r_eci_m: t.r_eci_m.into(),
        v_eci_m_s: t.v_eci_m_s.into(),
        q_body_from_eci_wxyz: [q.w, q.i, q.j, q.k],
        omega_body_rad_s: t.w_body_rad_s.into(),
        mag_bias_body_nT: t.mag_bias_nt.into(),
    }
}

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let mut scenario =
        sim::Scenario::load_or_default(args.scenario.as_deref()).map_err(|e| e.to_string())?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let epoch = scenario.epoch().map_err(|e| e.to_string())?;
    let duration_s = args.duration_s.unwrap_or(scenario.duration_s);
    // Steps 0..=last_step: the last lands on or before the duration (as the in-process engine).
    let last_step = (duration_s / STEP_S).floor() as u64;

    let consumers: &[Stage] = match args.timing {
        bus::Timing::Lockstep { .. } => &LOCKSTEP_CONSUMERS,
        bus::Timing::Realtime { .. } => &FLIGHT_CONSUMERS,
    };
    let shell = StageShell::open(Stage::Sim, &args).map_err(|e| e.to_string())?;
    let bus = shell.bus();
    let mut ports = Ports {
        sun: bus.publisher().map_err(|e| e.to_string())?,
        mag: bus.publisher().map_err(|e| e.to_string())?,
        star_tracker: bus.publisher().map_err(|e| e.to_string())?,
        gps: bus.publisher().map_err(|e| e.to_string())?,
        truth: bus.publisher().map_err(|e| e.to_string())?,
    };
    let power_rail: Subscriber<GpsPowerRail> = bus.subscriber().map_err(|e| e.to_string())?;
    let mut rail_guard = InputGuard::new();
    let mut world = World::new(&scenario).map_err(|e| e.to_string())?;
    tracing::info!(
        scenario = scenario.name,
        duration_s,
        steps = last_step + 1,
        "simulator ready"
    );

    let exit = shell
        .run_driver::<SimFailure>(
            consumers,
            &[&power_rail],
            STARTUP_TIMEOUT,
            Duration::from_secs_f64(STEP_S),
            |shell, step| {
                if step > last_step {
                    return Ok(None);
                }
                let mut rail = None;
                power_rail.drain(|r| match rail_guard.check(&r.header, &r.payload) {
                    Ok(()) => rail = Some(r.payload.power_on != 0),
                    Err(reason) => tracing::warn!(?reason, "power rail command rejected"),
                })?;
                if let Some(on) = rail {
                    world.set_gps_power(on);
                }
                let t = epoch.plus_seconds(step as f64 * STEP_S);
                let samples = world.step(t).map_err(|e| SimFailure(e.to_string()))?;
                // Stamped when the samples leave the hardware stand-in, after the world's own
                // computation: the start of the latency that `aods run --realtime` reports.
                let published = shell.published_ns(t.tai_ns());
                for sample in &samples {
                    publish_sample(&mut ports, sample, published)?;
                }
                let truth = world
                    .truth_snapshot()
                    .map_err(|e| SimFailure(e.to_string()))?;
                ports
                    .truth
                    .send(t.tai_ns(), published, &truth_payload(&truth))?;
                Ok(Some(StepDone {
                    stage: Stage::Sim.code(),
                    final_step: u8::from(step == last_step),
                    step,
                    t_ns: t.tai_ns(),
                }))
            },
        )
        .map_err(|e| e.0)?;
    tracing::info!(?exit, "simulator stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::service_main("aods-sim", run)
}
