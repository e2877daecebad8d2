//! The in-process engine: world, sensors, prefilter and both filters in one process, stepped at
//! a fixed rate, for fast single runs (`aods sim`) and Monte Carlo campaigns (`aods campaign`).
//!
//! # Step k (the same sequence of library calls the bus services make)
//!
//! At `t_k = epoch + k * step_s`:
//! 1. world: truth and raw samples at `t_k`, with the GPS rail as commanded at step `k - 1`
//!    (the scenario's `initially_powered` at `k = 0`);
//! 2. prefilter: [`prefilter::Prefilter::process`] on the raw attitude samples;
//! 3. orbit stage: GPS fix (if any) into the orbit filter, estimate at `t_k`, and the power
//!    command that takes effect at step `k + 1`;
//! 4. attitude filter: initialise from the first usable samples, then one
//!    [`attitude_ukf::AttitudeUkf::step`] per engine step (prediction to `t_k`, sequential
//!    updates) with the reference vectors at `t_k`;
//! 5. evaluation: errors against the truth, into the CSV and the statistics.
//!
//! Each stage's step depends only on its own state and the inputs of step `k`, and the inputs
//! are plain numbers that cross the bus unchanged, so the multi-process run reproduces this one
//! bit for bit.
//!
//! **STUBS** (marked in their modules): [`world`] until `sim`'s world lands, [`orbit`] until
//! `orbit-ukf` lands, and the attitude filter's reference vectors (taken from the stub world).

pub mod orbit;
pub mod record;
pub mod stats;
pub mod world;

use astro::time::Epoch;
use attitude_ukf::{AttitudeConfig, AttitudeUkf, Measurements, StepReport, UpdateOutcome};
use nalgebra::{Matrix3, Quaternion, Vector3};
use prefilter::{Prefilter, PrefilterConfig, PrefilterCounters, SunSensorMount};
use serde::Serialize;
use sim::Scenario;
use sim::scenario::SUN_SENSOR_COUNT;

use record::{CsvWriter, StepRecord};
use stats::{ErrorSeries, ErrorStats, MeanStat};

/// Earth's gravitational parameter for the orbital period, m^3/s^2 (EGM96).
const GM_EARTH: f64 = 3.986_004_415e14;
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
    /// Parses a comma-separated list of `sun`, `mag`, `st1`, `st2`.
    ///
    /// # Errors
    /// A message naming an unknown or duplicated entry, or an empty list.
    pub fn parse(list: &str) -> Result<Self, String> {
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
                other => {
                    return Err(format!(
                        "--sensors: unknown sensor {other:?} (sun, mag, st1, st2)"
                    ));
                }
            };
            if *flag {
                return Err(format!("--sensors: {name} given twice"));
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
            return Err("--sensors: at least one sensor is needed".to_owned());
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
        Self {
            seed: seed.unwrap_or(scenario.seed),
            duration_s: duration_s.unwrap_or(scenario.duration_s),
            sensors,
            convergence_s,
            step_s: 1.0,
            scenario,
        }
    }
}

/// Keplerian period of the scenario's initial orbit, s.
pub fn orbital_period_s(scenario: &Scenario) -> f64 {
    std::f64::consts::TAU * (scenario.semi_major_axis_m().powi(3) / GM_EARTH).sqrt()
}

/// The prefilter configuration of a scenario: its sun-sensor mounting and instrument ranges,
/// with thresholds derived from its noise figures (the prefilter service uses the same).
pub fn prefilter_config(scenario: &Scenario) -> PrefilterConfig<SUN_SENSOR_COUNT> {
    let sun = &scenario.sensors.sun;
    let mounting = sun.faces.clone().map(|face| SunSensorMount {
        normal_body: Vector3::from(face.normal),
        max_current_a: sun.i_max_ma * 1e-3,
    });
    PrefilterConfig {
        sun_sensors: mounting,
        // Dark: the offset plus four noise sigmas (a dark diode exceeds it with probability
        // 3e-5 per reading), relative to the full-Sun current.
        dark_fraction: (sun.bias_ma.abs() + 4.0 * sun.noise_sigma_ma) / sun.i_max_ma,
        // Readable range: the offset minus the same margin, up to the ADC full scale.
        min_reading_fraction: -(sun.bias_ma.abs() + 4.0 * sun.noise_sigma_ma) / sun.i_max_ma,
        max_reading_fraction: sun.full_scale_ma / sun.i_max_ma,
        // Below half the Sun's flux (deep penumbra) the vector is dominated by albedo and noise.
        min_sun_vector_norm: 0.5,
        // Smallest/largest eigenvalue 0.05: an axis seen at less than about 13 deg.
        min_conditioning: 0.05,
        mag_range_nt: scenario.sensors.magnetometer.range_nt,
        // The weakest LEO field is about 18 000 nT; below 1 000 nT the reading is not the Earth's.
        min_field_nt: 1_000.0,
        // Star-tracker quaternions are unit to their quantum (1e-9); 1e-3 flags corruption only.
        quaternion_norm_tolerance: 1e-3,
    }
}

/// The attitude filter configuration of a scenario (its `[filter.attitude]` tuning and the
/// spacecraft inertia; the rest from [`AttitudeConfig::seam`]).
///
/// The scenario gives the angular-acceleration noise PSD `q_rate` (rad^2/s^3); the filter wants
/// a torque noise density, `sqrt(q_rate) * I_mean` with `I_mean` the mean principal moment.
/// The frame star tracker's sigmas are used (its axes are the body axes).
pub fn attitude_config(scenario: &Scenario) -> AttitudeConfig {
    let f = &scenario.filter.attitude;
    let inertia = scenario.spacecraft.inertia_kg_m2;
    let mean_moment = (inertia[0][0] + inertia[1][1] + inertia[2][2]) / 3.0;
    let arcsec = std::f64::consts::PI / (180.0 * 3600.0);
    AttitudeConfig {
        inertia_kg_m2: inertia,
        torque_noise_nm_per_sqrt_hz: f.q_rate_rad2_s3.sqrt() * mean_moment,
        mag_bias_random_walk_nt_per_sqrt_s: f.q_mag_bias_nt2_s.sqrt(),
        sun_sigma_rad: f.r_sun_rad,
        mag_sigma_nt: f.r_mag_nt,
        star_tracker_sigma_rad: f.r_star_tracker_frame_arcsec.map(|s| s * arcsec),
        gate_probability: f.gate_probability,
        initial_attitude_sigma_rad: f.initial_sigma_attitude_deg.to_radians(),
        initial_rate_sigma_rad_s: f.initial_sigma_rate_deg_s.to_radians(),
        initial_mag_bias_sigma_nt: f.initial_sigma_mag_bias_nt,
        mag_axis_range_nt: scenario.sensors.magnetometer.range_nt,
        ..AttitudeConfig::seam()
    }
}

/// Mean NIS per attitude sensor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AttitudeNis {
    /// Sun vector (3 dof).
    pub sun: MeanStat,
    /// Magnetometer (3 dof).
    pub mag: MeanStat,
    /// Star trackers (3 dof).
    pub star_tracker: MeanStat,
}

/// Counts of what happened to the samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RunCounters {
    /// Engine steps.
    pub steps: u64,
    /// Sun vectors the prefilter produced.
    pub sun_vectors: u64,
    /// Sun readings withheld in eclipse, with too little current or degenerate geometry.
    pub sun_withheld: u64,
    /// Single inputs rejected as NaN, Inf or out of range by the prefilter.
    pub inputs_rejected: u64,
    /// Attitude updates applied / gated / refused as invalid.
    pub attitude_updates_accepted: u64,
    /// Attitude updates rejected by the NIS gate.
    pub attitude_updates_gated: u64,
    /// Attitude samples refused as invalid.
    pub attitude_updates_invalid: u64,
    /// GPS fixes delivered to the orbit stage.
    pub gps_fixes: u64,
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
    /// Magnetometer-bias error magnitude, nT.
    #[serde(rename = "mag_bias_error_nT")]
    pub mag_bias_error_nt: ErrorStats,
    /// Position error magnitude, m.
    pub position_error_m: ErrorStats,
    /// Velocity error magnitude, m/s.
    pub velocity_error_m_s: ErrorStats,
    /// Fraction of the run with the GPS receiver powered.
    pub gps_duty: f64,
    /// Mean attitude NEES (3 dof) after convergence.
    pub attitude_nees: MeanStat,
    /// Mean orbit NEES (6 dof) after convergence.
    pub orbit_nees: MeanStat,
    /// Mean NIS of the accepted attitude updates after convergence.
    pub attitude_nis: AttitudeNis,
    /// Counters.
    pub counters: RunCounters,
    /// Pieces of the engine that are still stand-ins (empty when every stage is real).
    pub stubs: Vec<&'static str>,
}

/// Statistics collected over a run.
#[derive(Clone, Debug)]
struct Collector {
    attitude: ErrorSeries,
    attitude_sunlit: ErrorSeries,
    attitude_eclipse: ErrorSeries,
    rate: ErrorSeries,
    mag_bias: ErrorSeries,
    position: ErrorSeries,
    velocity: ErrorSeries,
    attitude_nees: MeanStat,
    orbit_nees: MeanStat,
    nis: AttitudeNis,
    gps_on_steps: u64,
}

impl Collector {
    fn new(steps: usize) -> Self {
        Self {
            attitude: ErrorSeries::with_capacity(steps),
            attitude_sunlit: ErrorSeries::with_capacity(steps),
            attitude_eclipse: ErrorSeries::with_capacity(steps),
            rate: ErrorSeries::with_capacity(steps),
            mag_bias: ErrorSeries::with_capacity(steps),
            position: ErrorSeries::with_capacity(steps),
            velocity: ErrorSeries::with_capacity(steps),
            attitude_nees: MeanStat::new(3),
            orbit_nees: MeanStat::new(6),
            nis: AttitudeNis {
                sun: MeanStat::new(3),
                mag: MeanStat::new(3),
                star_tracker: MeanStat::new(3),
            },
            gps_on_steps: 0,
        }
    }

    fn add(&mut self, record: &StepRecord, report: &StepReport, converged: bool) {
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
        self.mag_bias
            .push(norm(record.mag_bias_est_nt, record.mag_bias_true_nt));
        self.position.push(record.position_error_m);
        self.velocity.push(record.velocity_error_m_s);
        self.attitude_nees.push(record.attitude_nees);
        self.orbit_nees.push(record.orbit_nees);
        let accepted_nis =
            |outcome: &Option<Result<UpdateOutcome, attitude_ukf::AttitudeError>>| match outcome {
                Some(Ok(UpdateOutcome::Accepted { nis })) => *nis,
                _ => f64::NAN,
            };
        self.nis.sun.push(accepted_nis(&report.sun));
        self.nis.mag.push(accepted_nis(&report.magnetometer));
        self.nis
            .star_tracker
            .push(accepted_nis(&report.star_tracker));
    }
}

/// The engine: every stage's state.
#[derive(Debug)]
pub struct Engine {
    spec: RunSpec,
    epoch: Epoch,
    world: world::World,
    prefilter: Prefilter<SUN_SENSOR_COUNT>,
    attitude: AttitudeUkf,
    orbit: orbit::OrbitStage,
    gps_power_on: bool,
    attitude_initialised_s: Option<f64>,
    counters: RunCounters,
}

fn vector_error_norm(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a - b).norm()
}

fn sigmas(cov: &Matrix3<f64>) -> [f64; 3] {
    [cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt(), cov[(2, 2)].sqrt()]
}

impl Engine {
    /// Builds every stage for `spec`.
    ///
    /// # Errors
    /// A message naming the stage whose configuration was refused.
    pub fn new(spec: RunSpec) -> Result<Self, String> {
        let scenario = &spec.scenario;
        let epoch =
            Epoch::from_utc_iso(&scenario.epoch_utc).map_err(|e| format!("epoch_utc: {e:?}"))?;
        let prefilter =
            Prefilter::new(prefilter_config(scenario)).map_err(|e| format!("prefilter: {e}"))?;
        let attitude = AttitudeUkf::new(&attitude_config(scenario))
            .map_err(|e| format!("attitude filter: {e}"))?;
        Ok(Self {
            epoch,
            world: world::World::new(scenario, spec.seed)?,
            prefilter,
            attitude,
            orbit: orbit::OrbitStage::new(scenario),
            gps_power_on: scenario.sensors.gps.initially_powered,
            attitude_initialised_s: None,
            counters: RunCounters::default(),
            spec,
        })
    }

    /// Number of steps of the run (the last lands on or before `duration_s`).
    pub fn step_count(&self) -> u64 {
        (self.spec.duration_s / self.spec.step_s).floor() as u64 + 1
    }

    /// Runs step `k` (steps must be run in order 0, 1, 2, ...).
    ///
    /// # Errors
    /// A message if a stage fails in a way the run cannot continue from.
    pub fn step(&mut self, k: u64) -> Result<(StepRecord, StepReport), String> {
        let t_s = k as f64 * self.spec.step_s;
        let t = self.epoch.plus_seconds(t_s);
        self.counters.steps += 1;
        // 1. World, with the rail as commanded at the previous step.
        let sample = self.world.step(t, self.gps_power_on);
        // 2. Prefilter.
        let before = *self.prefilter.counters();
        let pre = self.prefilter.process(&sample.attitude);
        self.count_prefilter(&before);
        // 3. Orbit stage.
        self.counters.gps_fixes += u64::from(sample.gps.is_some());
        let orbit_estimate = self.orbit.step(t_s, sample.gps.as_ref())?;
        self.gps_power_on = self.orbit.gps_power_command(t_s);
        // 4. Attitude filter (the boom tracker only when the frame tracker gave nothing).
        let star_tracker = pre.star_trackers[0]
            .and_then(Result::ok)
            .or_else(|| pre.star_trackers[1].and_then(Result::ok))
            .map(|q| *q.quaternion());
        let measurements = Measurements {
            sun_body_unit: pre
                .sun
                .and_then(Result::ok)
                .map(|s| s.direction_body.into_inner()),
            mag_body_nt: pre.mag.and_then(Result::ok).map(|m| m.field_body_nt),
            star_tracker,
        };
        let refs = sample.references;
        let report = if self.attitude.is_initialised() {
            self.attitude
                .step(t, &Vector3::zeros(), &measurements, &refs)
                .map_err(|e| format!("attitude filter at t = {t_s} s: {e}"))?
        } else {
            if self.attitude.initialise(t, &measurements, &refs).is_ok() {
                self.attitude_initialised_s = Some(t_s);
            }
            StepReport::default()
        };
        self.count_attitude(&report);
        // 5. Evaluation.
        let truth = &sample.truth;
        let mut record = StepRecord {
            t_s,
            lit_fraction: truth.lit_fraction,
            gps_power_on: truth.gps_power_on,
            measurements_used: measurements_used(&report),
            q_true_wxyz: quaternion_wxyz(truth.q_body_from_eci.quaternion()),
            omega_true_deg_s: truth.omega_body_rad_s.map(f64::to_degrees).into(),
            mag_bias_true_nt: truth.mag_bias_nt.into(),
            r_true_m: truth.r_eci_m.into(),
            v_true_m_s: truth.v_eci_m_s.into(),
            ..StepRecord::default()
        };
        if let Some(est) = self.attitude.estimate() {
            let error = attitude_ukf::quaternion::attitude_residual(
                &truth.q_body_from_eci,
                &est.q_body_from_eci,
            );
            let p_att = est.covariance.fixed_view::<3, 3>(0, 0).into_owned();
            record.q_est_wxyz = quaternion_wxyz(est.q_body_from_eci.quaternion());
            record.attitude_error_deg = truth
                .q_body_from_eci
                .angle_to(&est.q_body_from_eci)
                .to_degrees();
            record.attitude_error_body_deg = error.map(f64::to_degrees).into();
            record.attitude_sigma_deg = sigmas(&p_att).map(f64::to_degrees);
            record.omega_est_deg_s = est.omega_body_rad_s.map(f64::to_degrees).into();
            record.omega_sigma_deg_s =
                sigmas(&est.covariance.fixed_view::<3, 3>(3, 3).into_owned()).map(f64::to_degrees);
            record.mag_bias_est_nt = est.mag_bias_nt.into();
            record.mag_bias_sigma_nt =
                sigmas(&est.covariance.fixed_view::<3, 3>(6, 6).into_owned());
            record.attitude_nees = ukf::nees(&error, &p_att).unwrap_or(f64::NAN);
        }
        if let Some(est) = orbit_estimate {
            let mut error = nalgebra::SVector::<f64, 6>::zeros();
            error
                .fixed_rows_mut::<3>(0)
                .copy_from(&(est.r_eci_m - truth.r_eci_m));
            error
                .fixed_rows_mut::<3>(3)
                .copy_from(&(est.v_eci_m_s - truth.v_eci_m_s));
            record.r_est_m = est.r_eci_m.into();
            record.v_est_m_s = est.v_eci_m_s.into();
            record.r_sigma_m = sigmas(&est.covariance.fixed_view::<3, 3>(0, 0).into_owned());
            record.v_sigma_m_s = sigmas(&est.covariance.fixed_view::<3, 3>(3, 3).into_owned());
            record.position_error_m = vector_error_norm(&est.r_eci_m, &truth.r_eci_m);
            record.velocity_error_m_s = vector_error_norm(&est.v_eci_m_s, &truth.v_eci_m_s);
            record.orbit_nees = ukf::nees(&error, &est.covariance).unwrap_or(f64::NAN);
        }
        Ok((record, report))
    }

    fn count_prefilter(&mut self, before: &PrefilterCounters) {
        let now = self.prefilter.counters();
        let delta = |f: fn(&PrefilterCounters) -> u64| f(now) - f(before);
        self.counters.sun_vectors += delta(|c| c.sun_accepted);
        self.counters.sun_withheld += delta(|c| {
            c.sun_eclipse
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

    fn count_attitude(&mut self, report: &StepReport) {
        for outcome in [&report.sun, &report.magnetometer, &report.star_tracker]
            .into_iter()
            .flatten()
        {
            match outcome {
                Ok(UpdateOutcome::Accepted { .. }) => self.counters.attitude_updates_accepted += 1,
                Ok(UpdateOutcome::Gated { .. }) => self.counters.attitude_updates_gated += 1,
                Ok(UpdateOutcome::SkippedEclipse) => {}
                Err(_) => self.counters.attitude_updates_invalid += 1,
            }
        }
    }
}

fn quaternion_wxyz(q: &Quaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn measurements_used(report: &StepReport) -> u8 {
    let accepted = |o: &Option<Result<UpdateOutcome, attitude_ukf::AttitudeError>>| {
        matches!(o, Some(Ok(UpdateOutcome::Accepted { .. })))
    };
    u8::from(accepted(&report.sun))
        | u8::from(accepted(&report.magnetometer)) << 1
        | u8::from(accepted(&report.star_tracker)) << 2
}

/// Runs `spec` to the end, writing every step to `csv` if given and calling `progress` with
/// the fraction done (0..=1) after each step.
///
/// # Errors
/// A message from the stage that failed, or from the CSV writer.
pub fn run(
    spec: RunSpec,
    mut csv: Option<&mut CsvWriter>,
    progress: &mut dyn FnMut(f64),
) -> Result<Summary, String> {
    let convergence_s = spec.convergence_s;
    let mut engine = Engine::new(spec)?;
    let steps = engine.step_count();
    let mut collector = Collector::new(usize::try_from(steps).unwrap_or(0));
    for k in 0..steps {
        let (record, report) = engine.step(k)?;
        collector.add(&record, &report, record.t_s >= convergence_s);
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
        mag_bias_error_nt: collector.mag_bias.stats(),
        position_error_m: collector.position.stats(),
        velocity_error_m_s: collector.velocity.stats(),
        gps_duty: collector.gps_on_steps as f64 / steps as f64,
        attitude_nees: collector.attitude_nees,
        orbit_nees: collector.orbit_nees,
        attitude_nis: collector.nis,
        counters: engine.counters,
        stubs: vec![
            "world (sim)",
            "orbit filter (orbit-ukf)",
            "attitude reference vectors",
        ],
    })
}
