//! The world stage of the engine: `sim`'s world (truth dynamics and every sensor) and
//! `sensor-acquisition`'s checks, exactly as the bus runs them: each sensor sample becomes the
//! raw payload the `aods-sim` process publishes, and one [`Acquisition::assemble`] per step
//! turns them into the sensor frame and the GPS fix the flight services receive.

use astro::time::Epoch;
use ipc_types::{RawGpsFix, RawMagnetometer, RawStarTracker, RawSunSensors, SensorFrame};
use prefilter::AttitudeSamples;
use sensor_acquisition::{Acquisition, RangeLimits, RawReading};
use sim::Scenario;
use sim::scenario::SUN_SENSOR_COUNT;
use sim::sensors::StarTrackerId;
use sim::world::{SensorSample, TruthSnapshot, World};

/// What the world gives the flight pipeline at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldSample {
    /// Truth and environment at the step time, for evaluation only.
    pub truth: TruthSnapshot,
    /// Attitude-sensor samples of the step, after acquisition (the prefilter's input).
    pub attitude: AttitudeSamples<SUN_SENSOR_COUNT>,
    /// The GPS fix accepted by acquisition in this step, if any.
    pub gps: Option<orbit_ukf::GpsMeasurement>,
}

/// `sim`'s world plus acquisition.
#[derive(Debug)]
pub struct WorldStage {
    world: World,
    acquisition: Acquisition,
    readings: Vec<RawReading>,
}

/// The raw payload `aods-sim` publishes for a sample, with its latch time (TAI ns).
fn raw_reading(sample: &SensorSample) -> RawReading {
    match sample {
        SensorSample::Sun(f) => RawReading::Sun(
            f.t.tai_ns(),
            RawSunSensors {
                currents_a: f.currents_a,
            },
        ),
        SensorSample::Magnetometer(f) => RawReading::Mag(
            f.t.tai_ns(),
            RawMagnetometer {
                b_body_nT: f.b_body_nt,
            },
        ),
        SensorSample::StarTracker(f) => RawReading::StarTracker(
            f.t.tai_ns(),
            RawStarTracker {
                tracker_index: match f.tracker {
                    StarTrackerId::Frame => 0,
                    StarTrackerId::Boom => 1,
                },
                valid: u8::from(f.valid()),
                q_body_from_eci_wxyz: f.q_body_from_eci_wxyz,
            },
        ),
        SensorSample::Gps(f) => RawReading::Gps(
            f.t.tai_ns(),
            RawGpsFix {
                valid: 1,
                r_ecef_m: f.r_ecef_m,
                v_ecef_m_s: f.v_ecef_m_s,
                gps_time_s: f.gps_time_s,
            },
        ),
    }
}

/// The prefilter's input from an acquisition frame (fields with a fresh flag of 0 are absent).
fn attitude_samples(frame: &SensorFrame) -> AttitudeSamples<SUN_SENSOR_COUNT> {
    let fresh = |flag: u8| flag != 0;
    AttitudeSamples {
        sun_currents_a: fresh(frame.sun_fresh).then_some(frame.sun_currents_a),
        mag_body_nt: fresh(frame.mag_fresh).then_some(frame.mag_body_nT),
        star_tracker_q_wxyz: [0, 1]
            .map(|i| fresh(frame.star_tracker_fresh[i]).then_some(frame.star_tracker_q_wxyz[i])),
    }
}

impl WorldStage {
    /// The world of `scenario` (its `seed` seeds every sensor stream).
    ///
    /// # Errors
    /// A message naming what `sim` or acquisition refused.
    pub fn new(scenario: &Scenario) -> Result<Self, String> {
        Ok(Self {
            world: World::new(scenario).map_err(|e| format!("sim: {e}"))?,
            acquisition: Acquisition::new(RangeLimits::for_scenario(scenario))
                .map_err(|e| format!("acquisition: {e}"))?,
            readings: Vec::with_capacity(sim::world::MAX_SAMPLES_PER_STEP),
        })
    }

    /// Commands the GPS receiver's power rail, effective at the world's current time.
    pub fn set_gps_power(&mut self, on: bool) {
        self.world.set_gps_power(on);
    }

    /// Moves the world to `t` and returns the samples that fell due since the last step,
    /// through acquisition, with the truth at `t`.
    ///
    /// # Errors
    /// A message if the truth or a model fails.
    pub fn step(&mut self, t: Epoch) -> Result<WorldSample, String> {
        let samples = self.world.step(t).map_err(|e| format!("sim: {e}"))?;
        self.readings.clear();
        self.readings.extend(samples.iter().map(raw_reading));
        let cycle = self.acquisition.assemble(&self.readings);
        let truth = self
            .world
            .truth_snapshot()
            .map_err(|e| format!("sim: {e}"))?;
        Ok(WorldSample {
            truth,
            attitude: cycle
                .frame
                .as_ref()
                .map(attitude_samples)
                .unwrap_or_default(),
            gps: cycle.gps.map(|(_, fix)| orbit_ukf::GpsMeasurement {
                gps_time_s: fix.gps_time_s,
                r_ecef_m: fix.r_ecef_m.into(),
                v_ecef_m_s: fix.v_ecef_m_s.into(),
            }),
        })
    }
}
