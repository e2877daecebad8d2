//! The world: truth dynamics plus every sensor, stepped by the caller's clock.
//!
//! [`World::step`] moves the world to `t` and returns every sensor sample that fell due in
//! `(t_previous, t]` (and at the epoch itself on the first call), each taken at its own
//! scheduled time with the truth advanced exactly there, in time order (ties: sun sensors,
//! magnetometer, frame tracker, boom tracker, GPS). Sample schedules: `epoch + k * period`
//! per sensor, GPS on whole multiples of its period in GPS time once locked. The truth is also
//! checkpointed every `truth.max_step_s` from the epoch, so it never lags far behind `now`.
//!
//! Sensor scenes come from the truth state and the environment models at the sample time:
//! Sun and Moon (high precision: VSOP87D, Meeus ch. 47), conical Earth shadow, IGRF-14 at
//! the configured degree (13 = full) in body axes, and the exact IAU 2006/2000B GCRF -> ITRF
//! transformation with the scenario's Earth orientation for the GPS fix.

use astro::eclipse::lit_fraction_conical;
use astro::frames::{EarthOrientation, FrameCache, state_gcrf_to_itrf};
use astro::igrf::Igrf;
use astro::time::Epoch;
use astro::{moon, sun};
use nalgebra::{UnitQuaternion, Vector3};

use crate::error::SimError;
use crate::scenario::Scenario;
use crate::schedule::PeriodicSchedule;
use crate::sensors::{
    GpsFrame, GpsReceiver, Magnetometer, MagnetometerFrame, StarTracker, StarTrackerFrame,
    StarTrackerId, StarTrackerScene, SunSensorFrame, SunSensorScene, SunSensors,
};
use crate::truth::Truth;

/// Largest number of samples one [`World::step`] may return.
pub const MAX_SAMPLES_PER_STEP: usize = 64;

/// One sensor output, as the hardware would deliver it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorSample {
    /// The 9 coarse-sun-sensor currents.
    Sun(SunSensorFrame),
    /// A magnetometer reading.
    Magnetometer(MagnetometerFrame),
    /// A star-tracker solution (valid or not).
    StarTracker(StarTrackerFrame),
    /// A GPS navigation fix.
    Gps(GpsFrame),
}

impl SensorSample {
    /// The time the sample is valid for.
    pub fn t(&self) -> Epoch {
        match self {
            Self::Sun(f) => f.t,
            Self::Magnetometer(f) => f.t,
            Self::StarTracker(f) => f.t,
            Self::Gps(f) => f.t,
        }
    }
}

/// The samples of one step, in time order (fixed capacity: no allocation per step).
pub type StepSamples = heapless::Vec<SensorSample, MAX_SAMPLES_PER_STEP>;

/// The truth and its environment at one instant (for evaluation and logging only).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSnapshot {
    /// Time of the snapshot.
    pub t: Epoch,
    /// Position, GCRF (m).
    pub r_eci_m: Vector3<f64>,
    /// Velocity, GCRF (m/s).
    pub v_eci_m_s: Vector3<f64>,
    /// Attitude `q_body_from_eci`.
    pub q_body_from_eci: UnitQuaternion<f64>,
    /// Body rate w.r.t. GCRF, body axes (rad/s).
    pub w_body_rad_s: Vector3<f64>,
    /// Sun position, GCRF (m).
    pub r_sun_eci_m: Vector3<f64>,
    /// Moon position, GCRF (m).
    pub r_moon_eci_m: Vector3<f64>,
    /// Fraction of the solar disc visible, [0, 1] (conical shadow).
    pub lit_fraction: f64,
    /// True magnetic field, GCRF axes (nT).
    pub b_eci_nt: Vector3<f64>,
    /// True magnetic field, body axes (nT).
    pub b_body_nt: Vector3<f64>,
    /// The magnetometer's true bias, body axes (nT).
    pub mag_bias_nt: Vector3<f64>,
    /// Whether the GPS receiver is powered.
    pub gps_powered: bool,
}

/// The environment at one instant, shared by every sensor sampled then.
#[derive(Clone, Copy, Debug)]
struct Scene {
    t: Epoch,
    r_sun_eci_m: Vector3<f64>,
    r_moon_eci_m: Vector3<f64>,
    lit_fraction: f64,
    b_eci_nt: Vector3<f64>,
}

/// A periodic sensor and its schedule (absent when disabled).
#[derive(Clone, Debug)]
struct Scheduled<S> {
    sensor: S,
    schedule: PeriodicSchedule,
}

impl<S> Scheduled<S> {
    fn new(enabled: bool, sensor: S, epoch: Epoch, period_s: f64) -> Option<Self> {
        enabled.then(|| Self {
            sensor,
            schedule: PeriodicSchedule::new(epoch, period_s),
        })
    }
}

fn due<S>(s: &Option<Scheduled<S>>) -> Option<Epoch> {
    s.as_ref().map(|s| s.schedule.next())
}

/// Which sensor is due next, in the tie-break order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Due {
    Sun,
    Magnetometer,
    StarTrackerFrame,
    StarTrackerBoom,
    Gps,
    /// Not a sensor: a truth checkpoint, so the truth never rests far behind `now` even when
    /// no sensor samples.
    TruthCheckpoint,
}

/// Truth plus sensors (see the module documentation).
#[derive(Debug)]
pub struct World {
    epoch: Epoch,
    eop: EarthOrientation,
    now: Epoch,
    truth: Truth,
    frames: FrameCache,
    igrf: Igrf,
    mag_bias_nt: Vector3<f64>,
    sun_sensors: Option<Scheduled<SunSensors>>,
    magnetometer: Option<Scheduled<Magnetometer>>,
    star_tracker_frame: Option<Scheduled<StarTracker>>,
    star_tracker_boom: Option<Scheduled<StarTracker>>,
    gps: GpsReceiver,
    truth_checkpoints: PeriodicSchedule,
    scene: Option<Scene>,
}

impl World {
    /// Builds the world of a scenario (validated again here), at its epoch.
    ///
    /// # Errors
    /// [`SimError::Scenario`] for an invalid scenario, [`SimError::Astro`] if a model
    /// cannot be built.
    pub fn new(scenario: &Scenario) -> Result<World, SimError> {
        scenario.validate()?;
        let epoch = scenario.epoch()?;
        let eop = scenario.earth_orientation();
        let s = &scenario.sensors;
        let seed = scenario.seed;
        Ok(World {
            epoch,
            eop,
            now: epoch,
            truth: Truth::new(scenario)?,
            frames: FrameCache::new(epoch, eop),
            igrf: Igrf::new(s.magnetometer.igrf_degree)?,
            mag_bias_nt: Vector3::from(s.magnetometer.bias_nt),
            sun_sensors: Scheduled::new(
                s.sun.enabled,
                SunSensors::new(&s.sun, seed),
                epoch,
                s.sun.period_s,
            ),
            magnetometer: Scheduled::new(
                s.magnetometer.enabled,
                Magnetometer::new(&s.magnetometer, seed),
                epoch,
                s.magnetometer.period_s,
            ),
            star_tracker_frame: Scheduled::new(
                s.star_tracker_frame.enabled,
                StarTracker::new(StarTrackerId::Frame, &s.star_tracker_frame, seed),
                epoch,
                s.star_tracker_frame.period_s,
            ),
            star_tracker_boom: Scheduled::new(
                s.star_tracker_boom.enabled,
                StarTracker::new(StarTrackerId::Boom, &s.star_tracker_boom, seed),
                epoch,
                s.star_tracker_boom.period_s,
            ),
            gps: GpsReceiver::new(&s.gps, seed, epoch),
            truth_checkpoints: PeriodicSchedule::new(epoch, scenario.truth.max_step_s),
            scene: None,
        })
    }

    /// The scenario epoch.
    pub fn epoch(&self) -> Epoch {
        self.epoch
    }

    /// The world's current time.
    pub fn now(&self) -> Epoch {
        self.now
    }

    /// The truth dynamics, at the last sample time (see [`Self::step`]).
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The GPS receiver (power state, powered time).
    pub fn gps(&self) -> &GpsReceiver {
        &self.gps
    }

    /// The sun-sensor array (its mounting table), if enabled.
    pub fn sun_sensors(&self) -> Option<&SunSensors> {
        self.sun_sensors.as_ref().map(|s| &s.sensor)
    }

    /// A star tracker (its mounting `q_sensor_from_body`: the noise is anisotropic in sensor
    /// axes, so a filter's R in body axes is the sensor-axes R rotated by it), if enabled.
    pub fn star_tracker(&self, id: StarTrackerId) -> Option<&StarTracker> {
        match id {
            StarTrackerId::Frame => self.star_tracker_frame.as_ref(),
            StarTrackerId::Boom => self.star_tracker_boom.as_ref(),
        }
        .map(|s| &s.sensor)
    }

    /// The GPS power command, effective now (see [`GpsReceiver::set_power`]).
    pub fn set_gps_power(&mut self, on: bool) {
        self.gps.set_power(self.now(), on);
    }

    /// When the next sample of any sensor is due.
    pub fn next_sample_time(&self) -> Option<Epoch> {
        self.next_due()
            .filter(|(_, which)| *which != Due::TruthCheckpoint)
            .map(|(t, _)| t)
    }

    /// Moves the world to `t` and returns the samples that fell due on the way.
    ///
    /// The truth is integrated from sample time to sample time only (it rests at the last
    /// sample time, and [`Self::truth_snapshot`] looks ahead to `now` without moving it), so
    /// the trajectory and every sample are bit-identical however the caller divides time into
    /// steps: the in-process engine and the bus process see the same world.
    ///
    /// # Errors
    /// [`SimError::TimeWentBackwards`] if `t` is before [`Self::now`];
    /// [`SimError::TooManySamples`] if more than [`MAX_SAMPLES_PER_STEP`] would fall due (the
    /// world is left unchanged: step again with a nearer `t`); truth or environment failures.
    pub fn step(&mut self, t: Epoch) -> Result<StepSamples, SimError> {
        let now = self.now();
        if t < now {
            return Err(SimError::TimeWentBackwards {
                now_s: now.seconds_since(self.epoch),
                requested_s: t.seconds_since(self.epoch),
            });
        }
        let due = self.samples_due_by(t);
        if due > MAX_SAMPLES_PER_STEP as u64 {
            return Err(SimError::TooManySamples {
                capacity: MAX_SAMPLES_PER_STEP,
            });
        }
        let mut out = StepSamples::new();
        while let Some((t_due, which)) = self.next_due().filter(|(t_due, _)| *t_due <= t) {
            self.truth.advance_to(t_due)?;
            if which == Due::TruthCheckpoint {
                self.truth_checkpoints.advance();
                continue;
            }
            let sample = self.take_sample(t_due, which)?;
            out.push(sample)
                .map_err(|_| SimError::Internal("more samples than counted"))?;
        }
        self.now = t;
        Ok(out)
    }

    /// The truth and its environment now.
    ///
    /// # Errors
    /// Environment model failures (e.g. IGRF outside its altitude or date range).
    pub fn truth_snapshot(&mut self) -> Result<TruthSnapshot, SimError> {
        let t = self.now;
        let x = self.truth.state_at(t)?;
        let scene = self.scene_at(t, &x.r_eci_m)?;
        Ok(TruthSnapshot {
            t,
            r_eci_m: x.r_eci_m,
            v_eci_m_s: x.v_eci_m_s,
            q_body_from_eci: x.q_body_from_eci,
            w_body_rad_s: x.w_body_rad_s,
            r_sun_eci_m: scene.r_sun_eci_m,
            r_moon_eci_m: scene.r_moon_eci_m,
            lit_fraction: scene.lit_fraction,
            b_eci_nt: scene.b_eci_nt,
            b_body_nt: x.q_body_from_eci * scene.b_eci_nt,
            mag_bias_nt: self.mag_bias_nt,
            gps_powered: self.gps.is_powered(),
        })
    }

    /// How many sensor samples fall due at or before `t`.
    fn samples_due_by(&self, t: Epoch) -> u64 {
        fn count<S>(s: &Option<Scheduled<S>>, t: Epoch) -> u64 {
            s.as_ref().map_or(0, |s| s.schedule.count_due_by(t))
        }
        count(&self.sun_sensors, t)
            + count(&self.magnetometer, t)
            + count(&self.star_tracker_frame, t)
            + count(&self.star_tracker_boom, t)
            + self.gps.fixes_due_by(t)
    }

    fn next_due(&self) -> Option<(Epoch, Due)> {
        [
            (due(&self.sun_sensors), Due::Sun),
            (due(&self.magnetometer), Due::Magnetometer),
            (due(&self.star_tracker_frame), Due::StarTrackerFrame),
            (due(&self.star_tracker_boom), Due::StarTrackerBoom),
            (self.gps.next_fix_time(), Due::Gps),
            (Some(self.truth_checkpoints.next()), Due::TruthCheckpoint),
        ]
        .into_iter()
        .filter_map(|(t, which)| t.map(|t| (t, which)))
        // min_by_key keeps the first of equal times: the tie-break order above.
        .min_by_key(|(t, _)| *t)
    }

    /// The environment at `t` for a satellite at `r` (computed once per distinct time).
    fn scene_at(&mut self, t: Epoch, r: &Vector3<f64>) -> Result<Scene, SimError> {
        if let Some(scene) = self.scene.filter(|s| s.t == t) {
            return Ok(scene);
        }
        if !self.frames.covers(t) {
            self.frames = FrameCache::new(t, self.eop);
        }
        let r_sun_eci_m = sun::position_high(t);
        let m = self.frames.gcrf_to_itrf(t);
        let b_ecef = self.igrf.field_ecef(t, &(m * r))?;
        let scene = Scene {
            t,
            r_sun_eci_m,
            r_moon_eci_m: moon::position_high(t),
            lit_fraction: lit_fraction_conical(r, &r_sun_eci_m),
            b_eci_nt: m.transpose() * b_ecef,
        };
        self.scene = Some(scene);
        Ok(scene)
    }

    fn take_sample(&mut self, t: Epoch, which: Due) -> Result<SensorSample, SimError> {
        let x = self.truth.state();
        let scene = self.scene_at(t, &x.r_eci_m)?;
        let star_scene = StarTrackerScene {
            q_body_from_eci: x.q_body_from_eci,
            w_body_rad_s: x.w_body_rad_s,
            r_sat_eci_m: x.r_eci_m,
            r_sun_eci_m: scene.r_sun_eci_m,
            r_moon_eci_m: scene.r_moon_eci_m,
        };
        // `next_due` only names a sensor that exists and `step` handles checkpoints itself, so
        // the error arms are unreachable; they report the inconsistency instead of panicking.
        let missing = SimError::Internal("a sample fell due for an absent sensor");
        let sample = match which {
            Due::Sun => {
                let s = self.sun_sensors.as_mut().ok_or(missing)?;
                s.schedule.advance();
                SensorSample::Sun(s.sensor.sample(
                    t,
                    &SunSensorScene {
                        q_body_from_eci: x.q_body_from_eci,
                        r_sat_eci_m: x.r_eci_m,
                        r_sun_eci_m: scene.r_sun_eci_m,
                        lit_fraction: scene.lit_fraction,
                    },
                ))
            }
            Due::Magnetometer => {
                let s = self.magnetometer.as_mut().ok_or(missing)?;
                s.schedule.advance();
                SensorSample::Magnetometer(
                    s.sensor.sample(t, &(x.q_body_from_eci * scene.b_eci_nt)),
                )
            }
            Due::StarTrackerFrame | Due::StarTrackerBoom => {
                let s = if which == Due::StarTrackerFrame {
                    self.star_tracker_frame.as_mut()
                } else {
                    self.star_tracker_boom.as_mut()
                }
                .ok_or(missing)?;
                s.schedule.advance();
                SensorSample::StarTracker(s.sensor.sample(t, &star_scene))
            }
            Due::Gps => {
                let (r_ecef, v_ecef) = state_gcrf_to_itrf(t, &self.eop, &x.r_eci_m, &x.v_eci_m_s);
                SensorSample::Gps(self.gps.fix(&r_ecef, &v_ecef).ok_or(missing)?)
            }
            Due::TruthCheckpoint => return Err(missing),
        };
        Ok(sample)
    }
}
