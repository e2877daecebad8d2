//! The in-process engine: world, acquisition, prefilter and both filters in one process,
//! stepped at a fixed rate, for fast single runs (`aods sim`), Monte Carlo campaigns
//! (`aods campaign`) and tests.
//!
//! # Step k: the stages the processes run, fed with the payloads they would receive
//!
//! At `t_k = epoch + k * step_s` (`step_s` = [`mission::STEP_S`], 1 s):
//! 1. world ([`world`]): `sim::World::step(t_k)`, every sample due in `(t_{k-1}, t_k]` turned
//!    into the raw reading `aods-sim` publishes (`SensorSample::raw_reading`), then
//!    `acquisition::Acquisition::assemble` (range checks, the sensor frame, the GPS fix);
//! 2. prefilter: [`mission::PrefilterStage::step`] on the frame;
//! 3. orbit: [`mission::OrbitStage::step`] on the fix (`mission::wire::gps_measurement`); its
//!    power command is applied to the world at once, so it acts on the samples of step `k + 1`
//!    (the simulator waits for the relayed command in lockstep for the same reason);
//! 4. attitude: the orbit output as its payload (`mission::wire::orbit_estimate`) and the
//!    prefilter's payloads into [`mission::AttitudeStage::step`];
//! 5. evaluation: errors against the truth (read through its payload, as the recorder of
//!    `aods run` reads it), into the CSV and the statistics.
//!
//! With [`RunSpec::initial_attitude_offset`] set (the campaign's initial-state study, thesis
//! Fig. 5.1), the attitude stage starts from the true attitude rotated by the offset
//! ([`InitialAttitudeOffset::initial_estimate`]) instead of from its measurements; `None` (the
//! default, `aods sim` and the bus run) leaves the sequence above unchanged.
//!
//! Every stage's step depends only on its own state and the inputs of step `k`, and the
//! payloads cross the bus unchanged, so a lockstep run of the processes makes the same calls
//! on the same numbers and reproduces this engine bit for bit.
//!
//! # Examples
//!
//! ```
//! use engine::{Engine, RunSpec, SensorSet};
//!
//! let scenario = sim::Scenario::default_seam()?;
//! let spec = RunSpec::new(scenario, Some(1), Some(3.0), SensorSet::ALL, 0.0);
//! let mut engine = Engine::new(spec)?;
//! for k in 0..engine.step_count() {
//!     let record = engine.step(k)?;
//!     assert_eq!(record.t_s, k as f64);
//! }
//! assert_eq!(engine.counters().steps, 4);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod orbit;
pub mod record;
pub mod stats;
pub mod world;

/// Why a run could not be set up or could not go on.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The scenario or a stage's configuration was refused.
    #[error(transparent)]
    Mission(#[from] mission::MissionError),
    /// The simulated world failed (truth dynamics or a sensor model).
    #[error("sim: {0}")]
    Sim(#[from] sim::SimError),
    /// The acquisition step's configuration was refused.
    #[error("acquisition: {0}")]
    Acquisition(#[from] acquisition::AcquisitionError),
    /// The initial attitude offset is out of range.
    #[error("initial attitude offset: {0}")]
    InitialOffset(String),
    /// A stage refused its own checkpoint on a warm restart ([`Engine::warm_restart`]).
    #[error("warm restart: {0}")]
    WarmRestart(#[from] mission::Refusal),
    /// The step CSV could not be written.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// A sensor list that [`SensorSet::parse`] refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SensorSetError {
    /// Not one of `sun`, `mag`, `st1`, `st2`.
    #[error("unknown sensor {0:?} (sun, mag, st1, st2)")]
    Unknown(String),
    /// Named twice.
    #[error("{0} given twice")]
    Duplicate(String),
    /// The list is empty.
    #[error("at least one sensor is needed")]
    Empty,
}

use astro::time::Epoch;
use attitude_ukf::UpdateOutcome;
use mission::{AttitudeInputs, AttitudeStage, AttitudeStep, OrbitStage, PrefilterStage};
use nalgebra::Vector3;
use prefilter::PrefilterCounters;
use serde::Serialize;
use sim::Scenario;

use record::{CsvWriter, FixUpdate, StepRecord, TruthAt};
use stats::{ErrorSeries, ErrorStats, MeanStat};

/// Lit fraction at or above which a step counts as sunlit in the statistics.
const SUNLIT_MIN_LIT_FRACTION: f64 = 0.99;
/// Lit fraction at or below which a step counts as eclipse (penumbra is in neither split).
const ECLIPSE_MAX_LIT_FRACTION: f64 = 0.01;

/// Which attitude sensors feed the attitude filter (GPS always feeds the orbit filter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SensorSet {
    /// Coarse sun sensors.
    pub sun: bool,
    /// Magnetometer.
    pub mag: bool,
    /// Frame star tracker.
    pub st1: bool,
    /// Boom star tracker.
    pub st2: bool,
}

impl SensorSet {
    /// Every attitude sensor (what the bus run feeds its attitude filter).
    pub const ALL: SensorSet = SensorSet {
        sun: true,
        mag: true,
        st1: true,
        st2: true,
    };

    /// Parses a comma-separated list of `sun`, `mag`, `st1`, `st2`.
    ///
    /// # Errors
    /// [`SensorSetError`] naming an unknown or duplicated entry, or an empty list.
    pub fn parse(list: &str) -> Result<Self, SensorSetError> {
        let mut set = SensorSet {
            sun: false,
            mag: false,
            st1: false,
            st2: false,
        };
        for name in list.split(',').map(str::trim) {
            let flag = match name {
                "sun" => &mut set.sun,
                "mag" => &mut set.mag,
                "st1" => &mut set.st1,
                "st2" => &mut set.st2,
                other => return Err(SensorSetError::Unknown(other.to_owned())),
            };
            if *flag {
                return Err(SensorSetError::Duplicate(name.to_owned()));
            }
            *flag = true;
        }
        if set
            == (SensorSet {
                sun: false,
                mag: false,
                st1: false,
                st2: false,
            })
        {
            return Err(SensorSetError::Empty);
        }
        Ok(set)
    }

    /// The canonical list, e.g. `sun,mag,st1,st2`.
    pub fn label(&self) -> String {
        [
            (self.sun, "sun"),
            (self.mag, "mag"),
            (self.st1, "st1"),
            (self.st2, "st2"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, name)| *name)
        .collect::<Vec<_>>()
        .join(",")
    }

    /// Switches the scenario's sensors off that are not in the set (they then produce nothing).
    pub fn apply(&self, scenario: &mut Scenario) {
        let sensors = &mut scenario.sensors;
        sensors.sun.enabled &= self.sun;
        sensors.magnetometer.enabled &= self.mag;
        sensors.star_tracker_frame.enabled &= self.st1;
        sensors.star_tracker_boom.enabled &= self.st2;
    }
}

/// A known initial attitude error: the attitude filter starts from the true attitude rotated by
/// `angle_deg` about `axis_body` (body axes), `q_start = dq(axis, angle) (x) q_true`, instead of
/// from its first measurements (thesis Fig. 5.1, convergence from 10 to 180 deg).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialAttitudeOffset {
    /// Rotation angle, deg, in `[0, 180]`.
    pub angle_deg: f64,
    /// Rotation axis in body axes (any non-zero length; normalised here).
    pub axis_body: [f64; 3],
}

impl InitialAttitudeOffset {
    /// The body diagonal `(1, 1, 1)`, the axis of the campaign's initial errors: the error is
    /// shared by all three body axes, and so by each star tracker's boresight (weak, roll) and
    /// cross axes.
    pub const DIAGONAL_AXIS: [f64; 3] = [1.0, 1.0, 1.0];

    /// The filter's starting estimate at `t` for the true attitude `q_true` (body from ECI):
    /// the rotated attitude, zero rate and zero magnetometer bias (the filter knows neither, as
    /// after a tracker start), and a covariance honest for the offset. The attitude block is
    /// isotropic (the filter is not told the axis) with per-axis sigma equal to the offset's
    /// GRP magnitude `4 tan(angle/4)` rad (Crassidis and Markley 2003, the filter's error
    /// parameters), so the true error is a 1-sigma error along its axis; at least the configured
    /// `initial_attitude_sigma_rad`. Rate and bias blocks: the configured
    /// `initial_rate_sigma_rad_s` and `initial_mag_bias_sigma_nt`, uncorrelated.
    ///
    /// # Errors
    /// [`EngineError::InitialOffset`] for a non-finite or out-of-range angle or a zero or
    /// non-finite axis.
    pub fn initial_estimate(
        &self,
        t: Epoch,
        q_true: &nalgebra::UnitQuaternion<f64>,
        config: &attitude_ukf::AttitudeConfig,
    ) -> Result<attitude_ukf::AttitudeEstimate, EngineError> {
        if !(0.0..=180.0).contains(&self.angle_deg) {
            return Err(EngineError::InitialOffset(format!(
                "angle {} deg is not in [0, 180]",
                self.angle_deg
            )));
        }
        let axis = Vector3::from(self.axis_body)
            .try_normalize(f64::EPSILON)
            .filter(|a| a.iter().all(|v| v.is_finite()))
            .ok_or_else(|| {
                EngineError::InitialOffset(format!(
                    "axis {:?} is zero or not finite",
                    self.axis_body
                ))
            })?;
        let angle_rad = self.angle_deg.to_radians();
        let offset = nalgebra::UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_unchecked(axis),
            angle_rad,
        );
        let attitude_sigma_rad = attitude_ukf::quaternion::grp_from_quaternion(&offset)
            .norm()
            .max(config.initial_attitude_sigma_rad);
        let mut covariance = attitude_ukf::filter::StateCovariance::zeros();
        for i in 0..3 {
            covariance[(i, i)] = attitude_sigma_rad.powi(2);
            covariance[(i + 3, i + 3)] = config.initial_rate_sigma_rad_s.powi(2);
            covariance[(i + 6, i + 6)] = config.initial_mag_bias_sigma_nt.powi(2);
        }
        Ok(attitude_ukf::AttitudeEstimate {
            t,
            q_body_from_eci: offset * q_true,
            omega_body_rad_s: Vector3::zeros(),
            mag_bias_nt: Vector3::zeros(),
            covariance,
        })
    }
}

/// One run's set-up.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The scenario (sensor selection already applied by [`RunSpec::new`]).
    pub scenario: Scenario,
    /// Noise seed of every random stream.
    pub seed: u64,
    /// Run length, s.
    pub duration_s: f64,
    /// Sensors used.
    pub sensors: SensorSet,
    /// Statistics use only steps at or after this time, s since the epoch.
    pub convergence_s: f64,
    /// Engine step, s.
    pub step_s: f64,
    /// Start the attitude filter from the truth rotated by this offset (`None`: from the first
    /// measurements, as the bus services do).
    pub initial_attitude_offset: Option<InitialAttitudeOffset>,
}

impl RunSpec {
    /// A run of `scenario` with its seed and duration unless overridden.
    pub fn new(
        mut scenario: Scenario,
        seed: Option<u64>,
        duration_s: Option<f64>,
        sensors: SensorSet,
        convergence_s: f64,
    ) -> Self {
        sensors.apply(&mut scenario);
        if let Some(seed) = seed {
            scenario.seed = seed;
        }
        Self {
            seed: scenario.seed,
            duration_s: duration_s.unwrap_or(scenario.duration_s),
            sensors,
            convergence_s,
            step_s: mission::STEP_S,
            initial_attitude_offset: None,
            scenario,
        }
    }
}

// The scenario-to-configuration mappings live in `mission`, shared with the bus services.
pub use mission::{attitude_config, boom_tracker_covariance, orbital_period_s, prefilter_config};

/// Mean NIS per attitude sensor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AttitudeNis {
    /// Sun vector (3 dof).
    pub sun: MeanStat,
    /// Magnetometer (3 dof).
    pub mag: MeanStat,
    /// Frame star tracker (3 dof).
    pub star_tracker_frame: MeanStat,
    /// Boom star tracker (3 dof).
    pub star_tracker_boom: MeanStat,
}

/// Counts of what happened to the samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RunCounters {
    /// Engine steps.
    pub steps: u64,
    /// Sun vectors the prefilter produced.
    pub sun_vectors: u64,
    /// Valid star-tracker solutions that reached the prefilter: frame, boom.
    pub star_tracker_samples: [u64; 2],
    /// Sun readings withheld: eclipse, albedo detected, too little current, degenerate geometry.
    pub sun_withheld: u64,
    /// Single inputs rejected as NaN, Inf or out of range by the prefilter.
    pub inputs_rejected: u64,
    /// Attitude updates applied / gated / refused as invalid.
    pub attitude_updates_accepted: u64,
    /// Attitude updates rejected by the NIS gate.
    pub attitude_updates_gated: u64,
    /// Attitude samples refused as invalid.
    pub attitude_updates_invalid: u64,
    /// Attitude filter re-initialisations during the run (after a failed prediction, or after
    /// repeated gate rejections of a vector sensor confirmed by their QUEST pair), not counting
    /// the first start.
    pub attitude_reinitialisations: u64,
    /// Attitude steps refused as a whole (a failed prediction with nothing to re-initialise
    /// from): the filter keeps its last good state and the next step tries again.
    pub attitude_steps_refused: u64,
    /// GPS fixes used by the orbit filter (the first one initialises it).
    pub gps_fixes_used: u64,
    /// GPS fixes rejected by the orbit filter's NIS gate.
    pub gps_fixes_gated: u64,
    /// GPS fixes refused by the orbit filter's checks.
    pub gps_fixes_refused: u64,
    /// GPS fixes skipped as too close to the last one used (`filter.orbit.min_fix_spacing_s`).
    pub gps_fixes_skipped: u64,
    /// Attitude steps without reference vectors although an orbit output was known (its
    /// extrapolation or the field model refused the position).
    pub attitude_steps_without_reference: u64,
    /// Orbit steps refused (the filter's prediction or the scheduler failed).
    pub orbit_steps_refused: u64,
}

/// The JSON summary of one run (`aods sim --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Noise seed.
    pub seed: u64,
    /// Run length, s.
    pub duration_s: f64,
    /// Engine step, s.
    pub step_s: f64,
    /// Statistics start at this time, s since the epoch.
    pub convergence_s: f64,
    /// Sensors used (`sun,mag,st1,st2`).
    pub sensors: String,
    /// Time from the epoch to the attitude filter's initialisation, s (`null` if never).
    pub attitude_initialised_s: Option<f64>,
    /// Attitude error angle, deg.
    pub attitude_error_deg: ErrorStats,
    /// Attitude error angle in full Sun, deg.
    pub attitude_error_sunlit_deg: ErrorStats,
    /// Attitude error angle in umbra, deg.
    pub attitude_error_eclipse_deg: ErrorStats,
    /// Body-rate error magnitude, deg/s.
    pub rate_error_deg_s: ErrorStats,
    /// Angle between the prefilter's Max Current sun vector and the true Sun direction, deg
    /// (every sun vector produced after convergence: albedo, noise and quantisation).
    pub sun_vector_error_deg: ErrorStats,
    /// Magnetometer-bias error magnitude, nT.
    #[serde(rename = "mag_bias_error_nT")]
    pub mag_bias_error_nt: ErrorStats,
    /// Position error magnitude, m.
    pub position_error_m: ErrorStats,
    /// Velocity error magnitude, m/s.
    pub velocity_error_m_s: ErrorStats,
    /// Fraction of the run's steps with the GPS receiver powered.
    pub gps_duty: f64,
    /// Duty cycle as the GPS scheduler accounts it (commanded on-time over elapsed time).
    pub gps_scheduler_duty: f64,
    /// Mean attitude NEES (3 dof) after convergence.
    pub attitude_nees: MeanStat,
    /// Mean orbit NEES (6 dof) after convergence.
    pub orbit_nees: MeanStat,
    /// Mean NIS of the accepted attitude updates after convergence.
    pub attitude_nis: AttitudeNis,
    /// Counters.
    pub counters: RunCounters,
    /// Mean NIS of the accepted GPS fixes after convergence (6 dof).
    pub orbit_nis: MeanStat,
}

/// Statistics collected over a run, from its step records: by the engine, and by the
/// recorder of `aods run` from what crossed the bus.
#[derive(Clone, Debug)]
pub struct Collector {
    pub attitude: ErrorSeries,
    pub attitude_sunlit: ErrorSeries,
    pub attitude_eclipse: ErrorSeries,
    pub rate: ErrorSeries,
    pub sun_vector: ErrorSeries,
    pub mag_bias: ErrorSeries,
    pub position: ErrorSeries,
    pub velocity: ErrorSeries,
    pub attitude_nees: MeanStat,
    pub orbit_nees: MeanStat,
    pub nis: AttitudeNis,
    pub orbit_nis: MeanStat,
    pub gps_on_steps: u64,
}

impl Collector {
    /// An empty collector with room for `steps` samples per series.
    pub fn new(steps: usize) -> Self {
        Self {
            attitude: ErrorSeries::with_capacity(steps),
            attitude_sunlit: ErrorSeries::with_capacity(steps),
            attitude_eclipse: ErrorSeries::with_capacity(steps),
            rate: ErrorSeries::with_capacity(steps),
            sun_vector: ErrorSeries::with_capacity(steps),
            mag_bias: ErrorSeries::with_capacity(steps),
            position: ErrorSeries::with_capacity(steps),
            velocity: ErrorSeries::with_capacity(steps),
            attitude_nees: MeanStat::new(3),
            orbit_nees: MeanStat::new(6),
            nis: AttitudeNis {
                sun: MeanStat::new(3),
                mag: MeanStat::new(3),
                star_tracker_frame: MeanStat::new(3),
                star_tracker_boom: MeanStat::new(3),
            },
            orbit_nis: MeanStat::new(6),
            gps_on_steps: 0,
        }
    }

    /// Adds step `record`; its errors count only once `converged`.
    pub fn add(&mut self, record: &StepRecord, converged: bool) {
        self.gps_on_steps += u64::from(record.gps_power_on);
        if !converged {
            return;
        }
        self.attitude.push(record.attitude_error_deg);
        if record.lit_fraction >= SUNLIT_MIN_LIT_FRACTION {
            self.attitude_sunlit.push(record.attitude_error_deg);
        } else if record.lit_fraction <= ECLIPSE_MAX_LIT_FRACTION {
            self.attitude_eclipse.push(record.attitude_error_deg);
        }
        let norm =
            |est: [f64; 3], truth: [f64; 3]| (Vector3::from(est) - Vector3::from(truth)).norm();
        self.rate
            .push(norm(record.omega_est_deg_s, record.omega_true_deg_s));
        self.sun_vector.push(record.sun_vector_error_deg);
        self.mag_bias
            .push(norm(record.mag_bias_est_nt, record.mag_bias_true_nt));
        self.position.push(record.position_error_m);
        self.velocity.push(record.velocity_error_m_s);
        self.attitude_nees.push(record.attitude_nees);
        self.orbit_nees.push(record.orbit_nees);
        let [sun, mag, frame, boom] = record.attitude_nis;
        self.nis.sun.push(sun);
        self.nis.mag.push(mag);
        self.nis.star_tracker_frame.push(frame);
        self.nis.star_tracker_boom.push(boom);
        self.orbit_nis.push(record.orbit_nis);
    }
}

/// The engine: every stage's state.
#[derive(Debug)]
pub struct Engine {
    spec: RunSpec,
    epoch: Epoch,
    world: world::WorldStage,
    prefilter: PrefilterStage,
    orbit: OrbitStage,
    attitude: AttitudeStage,
    attitude_initialised_s: Option<f64>,
    counters: RunCounters,
}

impl Engine {
    /// Builds every stage for `spec`.
    ///
    /// # Errors
    /// [`EngineError`] naming the stage whose configuration was refused.
    pub fn new(spec: RunSpec) -> Result<Self, EngineError> {
        let scenario = &spec.scenario;
        let epoch = scenario.epoch()?;
        Ok(Self {
            epoch,
            world: world::WorldStage::new(scenario)?,
            prefilter: PrefilterStage::new(scenario)?,
            orbit: OrbitStage::new(scenario, epoch)?,
            attitude: AttitudeStage::new(scenario)?,
            attitude_initialised_s: None,
            counters: RunCounters::default(),
            spec,
        })
    }

    /// The run's counters so far.
    pub fn counters(&self) -> &RunCounters {
        &self.counters
    }

    /// Number of steps of the run (the last lands on or before `duration_s`).
    pub fn step_count(&self) -> u64 {
        (self.spec.duration_s / self.spec.step_s).floor() as u64 + 1
    }

    /// What a restart of the filter processes does, in process: each filter stage (the
    /// attitude stage once it has started, and the orbit stage) is replaced by a new one of
    /// the scenario that resumes from the old one's checkpoint, converted to its bus payload
    /// and back (`mission::wire`), as `aods-attitude-ukf` and `aods-orbit-ukf` store and
    /// restore it. `now` is the time of the next step. The run then continues as if nothing
    /// had happened, to the bit; the tests use it to show that a checkpoint is complete.
    ///
    /// # Errors
    /// [`EngineError::WarmRestart`] if a stage refuses its checkpoint,
    /// [`EngineError::Mission`] if a new stage cannot be built.
    pub fn warm_restart(&mut self, now: Epoch) -> Result<(), EngineError> {
        let scenario = &self.spec.scenario;
        if let Some(state) = self.attitude.checkpoint() {
            let payload = mission::wire::attitude_checkpoint(&state);
            let mut stage = AttitudeStage::new(scenario)?;
            stage.resume(&mission::wire::attitude_stage_state(&payload)?, now)?;
            self.attitude = stage;
        }
        let payload = mission::wire::orbit_checkpoint(&self.orbit.checkpoint());
        let mut stage = OrbitStage::new(scenario, self.epoch)?;
        stage.resume(&mission::wire::orbit_stage_state(&payload)?, now)?;
        self.orbit = stage;
        Ok(())
    }

    /// The orbit stage.
    pub fn orbit(&self) -> &OrbitStage {
        &self.orbit
    }

    /// The attitude stage.
    pub fn attitude(&self) -> &AttitudeStage {
        &self.attitude
    }

    /// The time of step `k`.
    pub fn step_time(&self, k: u64) -> Epoch {
        self.epoch.plus_seconds(k as f64 * self.spec.step_s)
    }

    /// Runs step `k` (steps must be run in order 0, 1, 2, ...). Every stage is the one the
    /// processes run, fed with the payloads they would receive.
    ///
    /// # Errors
    /// [`EngineError`] if the world fails or the initial attitude offset is refused; a stage
    /// never fails a run (the stages' error policy: refused, counted, carried on).
    pub fn step(&mut self, k: u64) -> Result<StepRecord, EngineError> {
        let t_s = k as f64 * self.spec.step_s;
        let t = self.epoch.plus_seconds(t_s);
        self.counters.steps += 1;
        // 1. World and acquisition (the rail as commanded at the previous step).
        let sample = self.world.step(t)?;
        let truth = TruthAt::from_payload(&sample.truth.payload());
        // 2. Prefilter, on the frame as `aods-prefilter` receives it.
        let before = *self.prefilter.counters();
        let pre = sample
            .cycle
            .frame
            .map(|frame| self.prefilter.step(&frame))
            .unwrap_or_default();
        if let Some(frame) = &sample.cycle.frame {
            for (count, fresh) in self
                .counters
                .star_tracker_samples
                .iter_mut()
                .zip(frame.star_tracker_fresh)
            {
                *count += u64::from(fresh != 0);
            }
        }
        self.count_prefilter(&before);
        // 3. Orbit stage; its power command takes effect now, for the next step's samples.
        let fix = sample
            .cycle
            .gps
            .map(|(_, fix)| mission::wire::gps_measurement(&fix));
        let orbit_step = self.orbit.step(t, fix.as_ref());
        self.world.set_gps_power(orbit_step.power_on);
        let fixes = self.orbit.fixes();
        self.counters.gps_fixes_used = fixes.used;
        self.counters.gps_fixes_gated = fixes.gated;
        self.counters.gps_fixes_refused = fixes.refused;
        self.counters.gps_fixes_skipped = fixes.skipped;
        self.counters.orbit_steps_refused = self.orbit.steps_refused();
        // 4. Attitude stage, on the prefilter's payloads and the orbit output as the
        // attitude process receives them.
        if let Some((t_valid_ns, estimate)) = mission::wire::orbit_estimate(&orbit_step) {
            self.attitude.set_orbit_estimate(t_valid_ns, &estimate);
        }
        let mut inputs = AttitudeInputs::default();
        if let Some(sun) = &pre.sun {
            inputs.add_sun(sun);
        }
        if let Some(mag) = &pre.mag {
            inputs.add_mag(mag);
        }
        for quat in pre.star_trackers.iter().flatten() {
            inputs.add_star_tracker(quat)?;
        }
        let start = match &self.spec.initial_attitude_offset {
            Some(offset) if !self.attitude.filter().is_initialised() => {
                Some(offset.initial_estimate(
                    t,
                    &truth.q_body_from_eci,
                    self.attitude.filter().config(),
                )?)
            }
            _ => None,
        };
        let attitude_step = self.attitude.step(t, &inputs, start.as_ref());
        if attitude_step.started.is_some() || attitude_step.restored {
            self.attitude_initialised_s = Some(t_s);
        }
        self.count_attitude(&attitude_step);
        // 5. Evaluation.
        let mut record = StepRecord::evaluate(
            t_s,
            &truth,
            self.attitude.estimate().as_ref(),
            &attitude_step.updates,
            attitude_step.orbit_now.as_ref(),
            orbit_step.output.as_ref(),
            &FixUpdate::of_step(&orbit_step),
        );
        let sun_true_body =
            sample.truth.q_body_from_eci * (sample.truth.r_sun_eci_m - sample.truth.r_eci_m);
        record.sun_vector_error_deg = inputs
            .measurements
            .sun_body_unit
            .map_or(f64::NAN, |s| s.angle(&sun_true_body).to_degrees());
        Ok(record)
    }

    fn count_prefilter(&mut self, before: &PrefilterCounters) {
        let now = self.prefilter.counters();
        let delta = |f: fn(&PrefilterCounters) -> u64| f(now) - f(before);
        self.counters.sun_vectors += delta(|c| c.sun_accepted);
        self.counters.sun_withheld += delta(|c| {
            c.sun_eclipse
                + c.sun_albedo_detected
                + c.sun_too_little_current
                + c.sun_degenerate_geometry
                + c.sun_no_valid_sensor
        });
        self.counters.inputs_rejected += delta(|c| {
            c.sun_sensor_non_finite
                + c.sun_sensor_out_of_range
                + c.mag_non_finite
                + c.mag_out_of_range
                + c.mag_too_weak
                + c.star_tracker_non_finite
                + c.star_tracker_not_unit
        });
    }

    fn count_attitude(&mut self, step: &AttitudeStep) {
        let stage = self.attitude.counters();
        self.counters.attitude_reinitialisations = stage.reinitialisations;
        self.counters.attitude_steps_refused = stage.steps_refused;
        self.counters.attitude_steps_without_reference = stage.steps_without_reference;
        let report = &step.report;
        let outcomes = [
            &report.sun,
            &report.magnetometer,
            &report.star_tracker,
            &report.vector_pair,
        ];
        for outcome in outcomes.into_iter().flatten().chain(step.boom.as_ref()) {
            match outcome {
                Ok(UpdateOutcome::Accepted { .. }) => self.counters.attitude_updates_accepted += 1,
                Ok(UpdateOutcome::Gated { .. }) => self.counters.attitude_updates_gated += 1,
                Ok(UpdateOutcome::SkippedEclipse | UpdateOutcome::SkippedCoarse) => {}
                Err(_) => self.counters.attitude_updates_invalid += 1,
            }
        }
    }
}

pub use mission::telemetry::AttitudeOutcome;

/// Runs `spec` to the end, writing every step to `csv` if given and calling `progress` with
/// the fraction done (0..=1) after each step.
///
/// # Errors
/// [`EngineError`] from [`Engine::new`], [`Engine::step`] or the CSV writer.
pub fn run(
    spec: RunSpec,
    mut csv: Option<&mut CsvWriter>,
    progress: &mut dyn FnMut(f64),
) -> Result<Summary, EngineError> {
    let convergence_s = spec.convergence_s;
    let mut engine = Engine::new(spec)?;
    let steps = engine.step_count();
    let mut collector = Collector::new(usize::try_from(steps).unwrap_or(0));
    for k in 0..steps {
        let record = engine.step(k)?;
        let converged = record.t_s >= convergence_s;
        collector.add(&record, converged);
        if let Some(writer) = csv.as_deref_mut() {
            writer.write(&record)?;
        }
        progress((k + 1) as f64 / steps as f64);
    }
    let spec = &engine.spec;
    Ok(Summary {
        scenario: spec.scenario.name.clone(),
        seed: spec.seed,
        duration_s: spec.duration_s,
        step_s: spec.step_s,
        convergence_s,
        sensors: spec.sensors.label(),
        attitude_initialised_s: engine.attitude_initialised_s,
        attitude_error_deg: collector.attitude.stats(),
        attitude_error_sunlit_deg: collector.attitude_sunlit.stats(),
        attitude_error_eclipse_deg: collector.attitude_eclipse.stats(),
        rate_error_deg_s: collector.rate.stats(),
        sun_vector_error_deg: collector.sun_vector.stats(),
        mag_bias_error_nt: collector.mag_bias.stats(),
        position_error_m: collector.position.stats(),
        velocity_error_m_s: collector.velocity.stats(),
        gps_duty: collector.gps_on_steps as f64 / steps as f64,
        gps_scheduler_duty: engine.orbit.duty().duty_cycle,
        attitude_nees: collector.attitude_nees,
        orbit_nees: collector.orbit_nees,
        attitude_nis: collector.nis,
        counters: engine.counters,
        orbit_nis: collector.orbit_nis,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_lists_parse_and_print_canonically() {
        let set = SensorSet::parse("st2, sun").expect("valid list");
        assert_eq!(
            set,
            SensorSet {
                sun: true,
                mag: false,
                st1: false,
                st2: true
            }
        );
        assert_eq!(set.label(), "sun,st2");
        assert!(SensorSet::parse("sun,sun").is_err());
        assert!(SensorSet::parse("gyro").is_err());
        assert!(SensorSet::parse("").is_err());
    }

    #[test]
    fn initial_attitude_offset_rotates_the_truth_with_an_honest_covariance() {
        let scenario = Scenario::default_seam().expect("built-in scenario");
        let config = attitude_config(&scenario);
        let t = scenario.epoch().expect("scenario epoch");
        let q_true = nalgebra::UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
        for angle_deg in [10.0, 45.0, 90.0, 180.0] {
            let offset = InitialAttitudeOffset {
                angle_deg,
                axis_body: [1.0, 1.0, 1.0],
            };
            let start = offset
                .initial_estimate(t, &q_true, &config)
                .expect("valid offset");
            // The start is `angle_deg` from the truth (nalgebra's angle, not our residual);
            // 1e-9 deg is far above the rounding of a few quaternion products.
            let error_deg = q_true.angle_to(&start.q_body_from_eci).to_degrees();
            assert!(
                (error_deg - angle_deg).abs() < 1e-9,
                "{angle_deg}: {error_deg}"
            );
            // The error in the filter's parameters is 4 tan(angle/4) along the axis
            // (Crassidis and Markley 2003), and the per-axis sigma equals it: NEES 1 (3 dof),
            // inside the 95 % chi-square bound 7.81, however large the offset.
            let residual =
                attitude_ukf::quaternion::attitude_residual(&q_true, &start.q_body_from_eci);
            let grp = 4.0 * (angle_deg.to_radians() / 4.0).tan();
            assert!((residual.norm() - grp).abs() < 1e-9 * grp);
            let p_att = start.covariance.fixed_view::<3, 3>(0, 0).into_owned();
            let nees = ukf::nees(&residual, &p_att).expect("positive definite");
            assert!((nees - 1.0).abs() < 1e-9, "{angle_deg}: NEES {nees}");
        }
        for (angle_deg, axis_body) in [
            (f64::NAN, [1.0, 0.0, 0.0]),
            (-1.0, [1.0, 0.0, 0.0]),
            (181.0, [1.0, 0.0, 0.0]),
            (10.0, [0.0, 0.0, 0.0]),
            (10.0, [f64::INFINITY, 0.0, 0.0]),
        ] {
            let offset = InitialAttitudeOffset {
                angle_deg,
                axis_body,
            };
            assert!(offset.initial_estimate(t, &q_true, &config).is_err());
        }
    }

    #[test]
    fn seam_orbit_period_is_96_7_minutes() {
        let scenario = Scenario::default_seam().expect("built-in scenario");
        // Thesis 1.2.4: 96.7 min; Kepler with a = 6978.1 km gives 5801 s.
        assert!((orbital_period_s(&scenario) / 60.0 - 96.7).abs() < 0.05);
    }
}
