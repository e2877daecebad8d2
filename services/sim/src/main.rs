//! `aods-sim`: the world and hardware stand-in process. Publishes the raw sensor frames as the
//! hardware would, the truth on the evaluation-only topic, obeys the GPS power rail, and drives
//! the lockstep (or real-time) pacing of a run.
//!
//! STAND-IN: until `sim::World` lands, the truth is an analytic circular orbit and a constant
//! body rate, and the raw frames are noise-free ideal readings of it (see [`StandInWorld`]).

use astro::time::Epoch;
use bus::{InputGuard, Publisher, ServiceArgs, StageShell, Subscriber};
use ipc_types::{
    GpsPowerRail, RawGpsFix, RawMagnetometer, RawStarTracker, RawSunSensors, STAR_TRACKER_COUNT,
    Stage, StepDone, Truth,
};
use nalgebra::{UnitQuaternion, Vector3};
use std::process::ExitCode;
use std::time::Duration;

/// Simulation base step of the stand-in, s (every sensor sampled each step).
const STEP_S: f64 = 1.0;
/// How long the consumers may take to report ready at start-up (process start and node and
/// port creation take tens of milliseconds each; a loaded CI machine is far slower).
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// Stages the simulator waits for in lockstep.
const CONSUMERS: [Stage; 5] = [
    Stage::Acquisition,
    Stage::Prefilter,
    Stage::AttitudeUkf,
    Stage::OrbitUkf,
    Stage::Recorder,
];
/// Earth's gravitational parameter, m^3/s^2 (EGM96), for the stand-in's circular orbit.
const GM_EARTH_M3_S2: f64 = 3.986_004_415e14;
/// Stand-in body rate about body z, rad/s (an orbit-rate-like slow spin).
const STAND_IN_RATE_RAD_S: f64 = 1.0e-3;
/// Stand-in geomagnetic field, ECI, nT (a fixed vector of typical LEO magnitude).
const STAND_IN_FIELD_ECI_NT: [f64; 3] = [18_000.0, -6_000.0, 35_000.0];

/// STAND-IN truth and ideal sensors (replaced by `sim::World` when it lands).
struct StandInWorld {
    epoch: Epoch,
    radius_m: f64,
    inclination_rad: f64,
    normals_body: [Vector3<f64>; 9],
    i_max_a: f64,
    gps_powered: bool,
    eop: astro::frames::EarthOrientation,
}

impl StandInWorld {
    fn new(scenario: &sim::Scenario, epoch: Epoch) -> Self {
        let normals_body = scenario
            .sensors
            .sun
            .faces
            .clone()
            .map(|f| Vector3::from(f.normal).normalize());
        Self {
            epoch,
            radius_m: scenario.semi_major_axis_m(),
            inclination_rad: scenario.inclination_deg().to_radians(),
            normals_body,
            i_max_a: scenario.sensors.sun.i_max_ma * 1e-3,
            gps_powered: scenario.sensors.gps.initially_powered,
            eop: scenario.earth_orientation(),
        }
    }

    fn truth(&self, t: Epoch) -> Truth {
        let dt = t.seconds_since(self.epoch);
        let n = (GM_EARTH_M3_S2 / self.radius_m.powi(3)).sqrt();
        let (s, c) = (n * dt).sin_cos();
        let (si, ci) = self.inclination_rad.sin_cos();
        let r = Vector3::new(c, s * ci, s * si) * self.radius_m;
        let v = Vector3::new(-s, c * ci, c * si) * (self.radius_m * n);
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), STAND_IN_RATE_RAD_S * dt);
        Truth {
            lit_fraction: 1.0,
            gps_power_on: u8::from(self.gps_powered),
            r_eci_m: r.into(),
            v_eci_m_s: v.into(),
            q_body_from_eci_wxyz: [q.w, q.i, q.j, q.k],
            omega_body_rad_s: [0.0, 0.0, STAND_IN_RATE_RAD_S],
            mag_bias_body_nT: [0.0; 3],
        }
    }
}

struct Ports {
    sun: Publisher<RawSunSensors>,
    mag: Publisher<RawMagnetometer>,
    star_tracker: Publisher<RawStarTracker>,
    gps: Publisher<RawGpsFix>,
    truth: Publisher<Truth>,
}

fn publish_step(
    world: &StandInWorld,
    ports: &mut Ports,
    t: Epoch,
    published_ns: i64,
) -> Result<(), bus::BusError> {
    let t_ns = t.tai_ns();
    let truth = world.truth(t);
    let [w, x, y, z] = truth.q_body_from_eci_wxyz;
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let sun_body = q * Vector3::x();
    let currents_a = world
        .normals_body
        .map(|n| world.i_max_a * n.dot(&sun_body).max(0.0));
    ports
        .sun
        .send(t_ns, published_ns, &RawSunSensors { currents_a })?;
    let b_body = q * Vector3::from(STAND_IN_FIELD_ECI_NT);
    ports.mag.send(
        t_ns,
        published_ns,
        &RawMagnetometer {
            b_body_nT: b_body.into(),
        },
    )?;
    for tracker_index in 0..STAR_TRACKER_COUNT as u8 {
        let raw = RawStarTracker {
            tracker_index,
            valid: 1,
            q_body_from_eci_wxyz: truth.q_body_from_eci_wxyz,
        };
        ports.star_tracker.send(t_ns, published_ns, &raw)?;
    }
    if world.gps_powered {
        let (r_ecef, v_ecef) = astro::frames::state_gcrf_to_itrf(
            t,
            &world.eop,
            &Vector3::from(truth.r_eci_m),
            &Vector3::from(truth.v_eci_m_s),
        );
        let fix = RawGpsFix {
            valid: 1,
            r_ecef_m: r_ecef.into(),
            v_ecef_m_s: v_ecef.into(),
            gps_time_s: t.gps_seconds(),
        };
        ports.gps.send(t_ns, published_ns, &fix)?;
    }
    ports.truth.send(t_ns, published_ns, &truth)?;
    Ok(())
}

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let scenario_name = args
        .scenario
        .as_ref()
        .map_or_else(|| "seam".to_string(), |p| p.display().to_string());
    let scenario = sim::Scenario::load(&scenario_name).map_err(|e| e.to_string())?;
    let epoch = scenario.epoch().map_err(|e| e.to_string())?;
    let duration_s = args.duration_s.unwrap_or(scenario.duration_s);
    // Steps 0..=last_step: the last lands on or before the duration (as the in-process engine).
    let last_step = (duration_s / STEP_S).floor() as u64;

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
    let mut world = StandInWorld::new(&scenario, epoch);
    tracing::info!(
        scenario = scenario.name,
        duration_s,
        steps = last_step + 1,
        "simulator ready (STAND-IN world)"
    );

    let exit = shell
        .run_driver::<bus::BusError>(
            &CONSUMERS,
            &[&power_rail],
            STARTUP_TIMEOUT,
            Duration::from_secs_f64(STEP_S),
            |shell, step| {
                if step > last_step {
                    return Ok(None);
                }
                power_rail.drain(|r| {
                    if rail_guard.check(&r.header, &r.payload).is_ok() {
                        world.gps_powered = r.payload.power_on != 0;
                    }
                })?;
                let t = epoch.plus_seconds(step as f64 * STEP_S);
                publish_step(&world, &mut ports, t, shell.published_ns(t.tai_ns()))?;
                Ok(Some(StepDone {
                    stage: Stage::Sim.code(),
                    final_step: u8::from(step == last_step),
                    step,
                    t_ns: t.tai_ns(),
                }))
            },
        )
        .map_err(|e| e.to_string())?;
    tracing::info!(?exit, "simulator stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::init_tracing("aods-sim");
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aods-sim: {e}");
            ExitCode::FAILURE
        }
    }
}
