//! The 9-state attitude UKF (thesis chapter 3.1 with the errata of docs/reference.md section 2),
//! in the USQUE form of Crassidis and Markley, "Unscented Filtering for Spacecraft Attitude
//! Estimation", JGCD 26(4), 2003. The design note, with the derivations and the reasons for
//! each choice, is docs/attitude-filter.md.
//!
//! # Contract
//! - Error state `x = [dp (3), w (3), b_mag (3)]`: GRP attitude error (`a = 1`, `f = 4`) of
//!   `q_true = dq(dp) (x) q_ref` in body axes, body rate w.r.t. ECI in body axes (rad/s),
//!   magnetometer bias in body axes (nT, erratum 4); `q_ref` (`q_body_from_eci`) is kept
//!   outside the state. 11 spherical-simplex sigma points, additive noise.
//! - [`AttitudeUkf::step`] predicts to the step's time (Euler's equations and the quaternion
//!   kinematics, RK7(8), the known torque held constant) and applies one sequential 3-dof
//!   update per sensor that arrived (star tracker, magnetometer, Sun), each behind its own NIS
//!   gate; while the attitude is coarse the sun and magnetometer pair enters as one QUEST
//!   attitude.
//! - Time comes only from the caller; no bus, no clock, no allocation in a step.
//! - A rejected input (NaN, absurd values, time backwards) leaves the state unchanged and is
//!   counted ([`FilterCounters`]); a prediction that fails for the filter's own reasons is
//!   rolled back and re-initialises from the step's measurements, reported in
//!   [`StepReport::reinitialised`].

use astro::time::Epoch;
use nalgebra::{Matrix3, Quaternion, SMatrix, SVector, UnitQuaternion, Vector3};
use ukf::{Gate, Repair, SigmaPoints, Ukf, UkfError};

use crate::config::AttitudeConfig;
use crate::determination::{VectorObservation, quest, vector_observation_covariance};
use crate::dynamics::{BodyState, RigidBody, pack_body_state, unpack_body_state};
use crate::error::AttitudeError;
use crate::measurement::{
    check_magnetometer, check_star_tracker, check_sun, predict_magnetometer, predict_sun,
};
use crate::quaternion::{attitude_residual, grp_from_quaternion, quaternion_from_grp};
use crate::reference::ReferenceVectors;

/// Error-state dimension `L = 9`: `[dp (3), w (3), b_mag (3)]`.
pub const STATE_DIM: usize = 9;
/// Number of spherical simplex sigma points, `L + 2`.
pub const SIGMA_POINTS: usize = STATE_DIM + 2;

/// Error-state vector.
pub type ErrorState = SVector<f64, STATE_DIM>;
/// Error-state covariance (rad^2, (rad/s)^2, nT^2 blocks).
pub type StateCovariance = SMatrix<f64, STATE_DIM, STATE_DIM>;

/// Which sensor an update came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// Body sun unit vector.
    Sun,
    /// Magnetometer field vector, nT.
    Magnetometer,
    /// Star-tracker quaternion.
    StarTracker,
    /// Sun vector and magnetometer together, as one QUEST attitude (coarse attitude).
    VectorPair,
}

/// What happened to one measurement that passed the plausibility checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UpdateOutcome {
    /// Applied; NIS of the innovation (dimensionless, chi-square with 3 dof if consistent).
    Accepted {
        /// Normalised innovation squared.
        nis: f64,
    },
    /// Rejected by the NIS gate; state unchanged.
    Gated {
        /// Normalised innovation squared.
        nis: f64,
        /// Gate threshold (chi-square quantile, 3 dof).
        threshold: f64,
    },
    /// Sun sample not used because the spacecraft is in (partial) eclipse.
    SkippedEclipse,
    /// Vector sample not used because it came alone (without its partner for a QUEST pair)
    /// while the attitude spread across it was coarse (see [`crate::filter`], "Coarse
    /// attitude").
    SkippedCoarse,
}

/// Per-sensor counters for health telemetry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SensorCounters {
    /// Updates applied.
    pub accepted: u64,
    /// Updates rejected by the NIS gate.
    pub gated: u64,
    /// Gate rejections since the last accepted update of this sensor (or, for the vector
    /// sensors, since the last accepted QUEST pair or (re-)initialisation): a long run of them
    /// means the estimate has lost the sensor. For the star tracker the filter re-acquires by
    /// itself after `star_tracker_reacquire_after_gated` of them; for the vector sensors after
    /// `vector_reinitialise_after_gated` of them it checks the estimate against their QUEST
    /// pair (see [`crate::filter`]). Both reset this count.
    pub consecutive_gated: u64,
    /// Samples rejected as NaN/Inf/absurd, or refused by the engine; state unchanged.
    pub invalid: u64,
    /// Updates that passed the gate but left an implausible state (a body rate beyond
    /// `max_body_rate_rad_s`, the mark of a divergence) and were rolled back to the state
    /// before the update ([`AttitudeError::ImplausibleState`]).
    pub rolled_back: u64,
    /// Sun samples skipped in eclipse.
    pub skipped_eclipse: u64,
    /// Vector samples skipped because they came alone while the attitude was coarse.
    pub skipped_coarse: u64,
}

/// All counters of the attitude filter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FilterCounters {
    /// Completed predictions.
    pub predictions: u64,
    /// Predictions refused (time backwards, time jump, bad torque, propagation failure, or an
    /// implausible predicted rate, rolled back).
    pub rejected_predictions: u64,
    /// Sun sensor.
    pub sun: SensorCounters,
    /// Magnetometer.
    pub magnetometer: SensorCounters,
    /// Star tracker.
    pub star_tracker: SensorCounters,
    /// Body rates acquired from a pair of star-tracker samples (see [`crate::filter`]).
    pub tracker_rate_acquisitions: u64,
    /// Re-acquisitions from the star tracker after consecutive gate rejections.
    pub tracker_reacquisitions: u64,
    /// Sun and magnetometer pairs applied as one QUEST attitude measurement (coarse attitude,
    /// or the check of a vector sensor gated `vector_reinitialise_after_gated` times).
    pub vector_pair: SensorCounters,
    /// Re-initialisations by QUEST after consecutive gate rejections of a vector sensor (or of
    /// the coarse pair) confirmed by a gated QUEST pair.
    pub vector_reinitialisations: u64,
    /// Re-initialisations after a prediction failed for the filter's own reasons.
    pub prediction_reinitialisations: u64,
}

impl FilterCounters {
    fn sensor_mut(&mut self, sensor: Sensor) -> &mut SensorCounters {
        match sensor {
            Sensor::Sun => &mut self.sun,
            Sensor::Magnetometer => &mut self.magnetometer,
            Sensor::StarTracker => &mut self.star_tracker,
            Sensor::VectorPair => &mut self.vector_pair,
        }
    }
}

/// The samples that arrived for one step; `None` for a sensor that gave nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    /// Body sun unit vector from the prefilter.
    pub sun_body_unit: Option<Vector3<f64>>,
    /// Magnetometer field in body axes, nT (unit vector times the kept magnitude).
    pub mag_body_nt: Option<Vector3<f64>>,
    /// Star-tracker `q_body_from_eci`, any sign, norm 1 within 1e-3 (from the bus's
    /// scalar-first array `[w, x, y, z]`: `Quaternion::new(w, x, y, z)`).
    pub star_tracker: Option<Quaternion<f64>>,
}

/// What [`AttitudeUkf::step`] did with each sensor; `None` where no sample arrived or where
/// the sample went into a joint update or a re-initialisation instead.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepReport {
    /// Sun update.
    pub sun: Option<Result<UpdateOutcome, AttitudeError>>,
    /// Magnetometer update.
    pub magnetometer: Option<Result<UpdateOutcome, AttitudeError>>,
    /// Star-tracker update.
    pub star_tracker: Option<Result<UpdateOutcome, AttitudeError>>,
    /// Sun and magnetometer as one QUEST attitude measurement (coarse attitude, or the check
    /// of a suspect vector sensor). When it was applied or gated, `sun` and `magnetometer` are
    /// `None`; when the pair was refused (degenerate geometry, a bad sample) they are tried
    /// one by one.
    pub vector_pair: Option<Result<UpdateOutcome, AttitudeError>>,
    /// Set when the step re-initialised the filter (see [`crate::filter`], "Coarse attitude and
    /// recovery without a star tracker") from the source named; the samples it used are not
    /// reported as updates.
    pub reinitialised: Option<InitSource>,
}

/// How the filter was initialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitSource {
    /// From the first star-tracker quaternion.
    StarTracker,
    /// From QUEST on the sun and magnetometer vectors.
    Quest,
}

/// The estimate at the filter time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeEstimate {
    /// Time of the estimate.
    pub t: Epoch,
    /// `q_body_from_eci`.
    pub q_body_from_eci: UnitQuaternion<f64>,
    /// Body rate w.r.t. ECI in body axes, rad/s.
    pub omega_body_rad_s: Vector3<f64>,
    /// Magnetometer bias, body axes, nT.
    pub mag_bias_nt: Vector3<f64>,
    /// Error-state covariance: attitude (rad^2, body axes), rate ((rad/s)^2), bias (nT^2).
    pub covariance: StateCovariance,
}

#[derive(Clone, Debug)]
struct Running {
    engine: Ukf<STATE_DIM, SIGMA_POINTS>,
    q_ref: UnitQuaternion<f64>,
    t: Epoch,
    /// Known torque of the last prediction, N m (held for the pair shooting).
    torque_body_nm: Vector3<f64>,
    /// Whether the rate has been acquired (false after a single-sample tracker start).
    rate_acquired: bool,
}

/// The last plausible star-tracker sample, for the pair acquisition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerSample {
    /// Its time.
    pub t: Epoch,
    /// Its quaternion, `q_body_from_eci`.
    pub q: UnitQuaternion<f64>,
    /// Its covariance, rad^2 (`None` for the sample of [`AttitudeUkf::initialise`]).
    pub r: Option<Matrix3<f64>>,
    /// Whether it was used (initialisation or an accepted update); a gated sample may be an
    /// outlier and pairs only for a recovery, where consecutive gated samples are trusted.
    pub accepted: bool,
}

/// Gate rejections in a row per sensor ([`SensorCounters::consecutive_gated`]): they decide
/// the re-acquisitions and re-initialisations, so a warm restart carries them over.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GatedRuns {
    /// Sun sensor.
    pub sun: u64,
    /// Magnetometer.
    pub magnetometer: u64,
    /// Star tracker.
    pub star_tracker: u64,
    /// Sun and magnetometer pair.
    pub vector_pair: u64,
}

/// Everything the filter's estimates from now on depend on besides its configuration: what a
/// warm restart carries over ([`AttitudeUkf::snapshot`], [`AttitudeUkf::resume`]). The
/// telemetry counters are not part of it (they count since the process started).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterSnapshot {
    /// Filter time.
    pub t: Epoch,
    /// Reference attitude of the error state, `q_body_from_eci`.
    pub q_ref: UnitQuaternion<f64>,
    /// Error state: attitude error (GRP, not yet folded into `q_ref`), rate, bias.
    pub error_state: ErrorState,
    /// Its covariance.
    pub covariance: StateCovariance,
    /// Known torque of the last prediction, N m.
    pub torque_body_nm: Vector3<f64>,
    /// Whether the rate has been acquired.
    pub rate_acquired: bool,
    /// The last plausible star-tracker sample (the pair acquisition's first half).
    pub last_tracker: Option<TrackerSample>,
    /// Gate rejections in a row.
    pub gated_runs: GatedRuns,
}

/// Shooting iterations of the pair acquisition: each one divides the miss by about the
/// relative change of the rate over the interval (< 0.1 for 30 s at 0.7 deg/s), so three
/// bring it far below the tracker noise.
const PAIR_SHOOTING_ITERATIONS: usize = 3;

/// The attitude UKF. Construct with [`AttitudeUkf::new`], initialise once with
/// [`AttitudeUkf::initialise`] (or one of its two explicit forms), then call
/// [`AttitudeUkf::step`] for every batch of samples.
#[derive(Clone, Debug)]
pub struct AttitudeUkf {
    config: AttitudeConfig,
    body: RigidBody,
    points: SigmaPoints<STATE_DIM, SIGMA_POINTS>,
    gate: Gate<3>,
    r_sun: Matrix3<f64>,
    r_mag: Matrix3<f64>,
    r_star: Matrix3<f64>,
    accel_noise_psd: Matrix3<f64>,
    running: Option<Running>,
    last_tracker: Option<TrackerSample>,
    counters: FilterCounters,
}

impl AttitudeUkf {
    /// Validates the configuration and builds an uninitialised filter.
    pub fn new(config: &AttitudeConfig) -> Result<Self, AttitudeError> {
        config.validate()?;
        let body = RigidBody::new(
            Matrix3::from_fn(|i, j| config.inertia_kg_m2[i][j]),
            config.integrator,
            config.integrator_max_step_s,
        )?;
        let points: SigmaPoints<STATE_DIM, SIGMA_POINTS> =
            SigmaPoints::spherical_simplex(config.simplex_w0)?;
        // The prediction takes point 0 as the new reference: it must be the centre point.
        if points.unit_points().column(0).amax() != 0.0 {
            return Err(AttitudeError::InvalidConfig {
                field: "simplex_w0",
                reason: "engine's simplex point 0 is not the centre",
            });
        }
        let gate = Gate::chi_square(config.gate_probability)?;
        let s = config.star_tracker_sigma_rad;
        let inv = body.inertia_inv();
        let sigma_l2 = config.torque_noise_nm_per_sqrt_hz.powi(2);
        Ok(Self {
            config: *config,
            body,
            points,
            gate,
            r_sun: Matrix3::identity() * config.sun_sigma_rad.powi(2),
            r_mag: Matrix3::identity() * config.mag_sigma_nt.powi(2),
            r_star: Matrix3::from_diagonal(&Vector3::new(s[0] * s[0], s[1] * s[1], s[2] * s[2])),
            accel_noise_psd: inv * inv.transpose() * sigma_l2,
            running: None,
            last_tracker: None,
            counters: FilterCounters::default(),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &AttitudeConfig {
        &self.config
    }

    /// Whether the filter has been initialised.
    pub fn is_initialised(&self) -> bool {
        self.running.is_some()
    }

    /// Counters of accepted and rejected work.
    pub fn counters(&self) -> &FilterCounters {
        &self.counters
    }

    /// The engine's own counters (repairs, rollbacks), `None` before initialisation.
    pub fn engine_stats(&self) -> Option<&ukf::UkfStats> {
        self.running.as_ref().map(|r| r.engine.stats())
    }

    /// The current estimate, `None` before initialisation. The attitude includes any
    /// not-yet-folded error `dp` (non-zero between a prediction and the next update).
    pub fn estimate(&self) -> Option<AttitudeEstimate> {
        let r = self.running.as_ref()?;
        let x = r.engine.state();
        Some(AttitudeEstimate {
            t: r.t,
            q_body_from_eci: quaternion_from_grp(&x.fixed_rows::<3>(0).into_owned()) * r.q_ref,
            omega_body_rad_s: x.fixed_rows::<3>(3).into_owned(),
            mag_bias_nt: x.fixed_rows::<3>(6).into_owned(),
            covariance: *r.engine.covariance(),
        })
    }

    /// Initial covariance: `attitude_rad2` for the attitude block, the configured rate and
    /// bias sigmas on the diagonal of the others.
    fn initial_covariance(&self, attitude_rad2: &Matrix3<f64>) -> StateCovariance {
        let c = &self.config;
        let mut p = StateCovariance::zeros();
        p.fixed_view_mut::<3, 3>(0, 0).copy_from(attitude_rad2);
        for i in 3..6 {
            p[(i, i)] = c.initial_rate_sigma_rad_s.powi(2);
        }
        for i in 6..9 {
            p[(i, i)] = c.initial_mag_bias_sigma_nt.powi(2);
        }
        p
    }

    fn start(
        &mut self,
        t: Epoch,
        q: UnitQuaternion<f64>,
        attitude_rad2: &Matrix3<f64>,
        rate_acquired: bool,
    ) -> Result<(), AttitudeError> {
        let engine = Ukf::new(
            self.points.clone(),
            ErrorState::zeros(),
            self.initial_covariance(attitude_rad2),
        )?;
        self.clear_vector_gating();
        self.running = Some(Running {
            engine,
            q_ref: q,
            t,
            torque_body_nm: Vector3::zeros(),
            rate_acquired,
        });
        Ok(())
    }

    /// (Re-)initialises from a star-tracker quaternion at time `t`: rate and bias start at
    /// zero, the covariance from the configured initial sigmas. The rate is then acquired
    /// from the pair this sample makes with the next tracker sample (see [`crate::filter`]).
    pub fn initialise_from_star_tracker(
        &mut self,
        t: Epoch,
        q_meas: &Quaternion<f64>,
    ) -> Result<(), AttitudeError> {
        let q = check_star_tracker(q_meas)?;
        let attitude_rad2 = Matrix3::identity() * self.config.initial_attitude_sigma_rad.powi(2);
        self.start(t, q, &attitude_rad2, false)?;
        self.last_tracker = Some(TrackerSample {
            t,
            q,
            r: None,
            accepted: true,
        });
        Ok(())
    }

    /// (Re-)initialises by QUEST from a body sun unit vector and a magnetometer vector (nT)
    /// with their reference directions at `t`. The field direction's weight uses the angular
    /// noise `sqrt(mag_sigma^2 + initial_bias_sigma^2) / |B|` (the bias is still unknown); the
    /// initial attitude covariance is QUEST's, from the same sigmas and the geometry
    /// ([`vector_observation_covariance`]), not `initial_attitude_sigma_rad`.
    /// Errors: implausible samples, eclipse, degenerate geometry.
    pub fn initialise_from_vectors(
        &mut self,
        t: Epoch,
        sun_body_unit: &Vector3<f64>,
        mag_body_nt: &Vector3<f64>,
        refs: &ReferenceVectors,
    ) -> Result<(), AttitudeError> {
        let c = &self.config;
        let mag_sigma_nt = c.mag_sigma_nt.hypot(c.initial_mag_bias_sigma_nt);
        let (q, attitude_rad2) =
            self.quest_attitude(sun_body_unit, mag_body_nt, mag_sigma_nt, refs)?;
        self.start(t, q, &attitude_rad2, true)
    }

    /// QUEST attitude (`q_body_from_eci`) of a sun unit vector and a magnetometer vector (nT,
    /// bias already removed, per-axis sigma `mag_sigma_nt` including the bias uncertainty),
    /// with its covariance (rad^2, body axes) from the observation geometry (Shuster and Oh
    /// 1981). Errors: implausible samples, eclipse, degenerate geometry.
    fn quest_attitude(
        &self,
        sun_body_unit: &Vector3<f64>,
        mag_body_nt: &Vector3<f64>,
        mag_sigma_nt: f64,
        refs: &ReferenceVectors,
    ) -> Result<(UnitQuaternion<f64>, Matrix3<f64>), AttitudeError> {
        check_sun(sun_body_unit)?;
        check_magnetometer(mag_body_nt, self.config.mag_axis_range_nt)?;
        refs.check()?;
        let c = &self.config;
        if refs.lit_fraction < c.min_lit_fraction_for_sun {
            return Err(AttitudeError::OutOfRange {
                what: "lit fraction for a sun-based attitude",
                value: refs.lit_fraction,
                min: c.min_lit_fraction_for_sun,
                max: 1.0,
            });
        }
        let observations = [
            VectorObservation {
                body: *sun_body_unit,
                reference: refs.sun_eci_unit,
                sigma_rad: c.sun_sigma_rad,
            },
            VectorObservation {
                body: *mag_body_nt,
                reference: refs.field_eci_nt,
                sigma_rad: mag_sigma_nt / mag_body_nt.norm(),
            },
        ];
        let q = quest(&observations, c.min_vector_separation_deg)?;
        // The separation check of `quest` keeps the information matrix invertible.
        let attitude_rad2 = vector_observation_covariance(&observations).ok_or(
            AttitudeError::DegenerateGeometry {
                separation_deg: sun_body_unit.angle(mag_body_nt).to_degrees(),
                min_deg: c.min_vector_separation_deg,
            },
        )?;
        Ok((q, attitude_rad2))
    }

    /// Restores a stored estimate (e.g. read back from the critical data store after a reboot,
    /// or sent by ground), initialising the filter if it was not. The reference becomes
    /// `estimate.q_body_from_eci` with `dp = 0`, rate and bias are taken as given, and the
    /// covariance goes through the engine's repair ladder ([`ukf::repair_covariance`]:
    /// symmetrised, then diagonal jitter), so a slightly indefinite stored covariance is
    /// repaired and reported. Any time is accepted (the next prediction checks the step);
    /// counters are kept. `restore(&f.estimate()?)` reproduces the filter's estimate.
    ///
    /// Errors, with the filter unchanged: [`AttitudeError::NonFinite`] for NaN/Inf in the
    /// quaternion, rate or bias; [`AttitudeError::OutOfRange`] for a quaternion whose norm is
    /// not 1 within 1e-6; [`AttitudeError::Engine`] for a covariance the ladder cannot repair.
    /// Allocation-free.
    pub fn restore(&mut self, estimate: &AttitudeEstimate) -> Result<Repair, AttitudeError> {
        let q = estimate.q_body_from_eci;
        if !q.coords.iter().all(|v| v.is_finite()) {
            return Err(AttitudeError::NonFinite("restored quaternion"));
        }
        let norm = q.coords.norm();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(AttitudeError::OutOfRange {
                what: "restored quaternion norm",
                value: norm,
                min: 1.0 - 1e-6,
                max: 1.0 + 1e-6,
            });
        }
        let rates_and_bias = estimate
            .omega_body_rad_s
            .iter()
            .chain(estimate.mag_bias_nt.iter());
        if !rates_and_bias.into_iter().all(|v| v.is_finite()) {
            return Err(AttitudeError::NonFinite("restored rate or bias"));
        }
        let mut x = ErrorState::zeros();
        x.fixed_rows_mut::<3>(3)
            .copy_from(&estimate.omega_body_rad_s);
        x.fixed_rows_mut::<3>(6).copy_from(&estimate.mag_bias_nt);
        let mut engine = match &self.running {
            Some(running) => running.engine.clone(),
            None => Ukf::new(
                self.points.clone(),
                ErrorState::zeros(),
                StateCovariance::identity(),
            )?,
        };
        let repair = engine.set_state(x, estimate.covariance)?;
        self.clear_vector_gating();
        self.running = Some(Running {
            engine,
            q_ref: q,
            t: estimate.t,
            torque_body_nm: Vector3::zeros(),
            rate_acquired: true,
        });
        Ok(repair)
    }

    /// The filter's state for a warm restart (`None` before initialisation):
    /// [`AttitudeUkf::resume`] on a filter of the same configuration continues from it to
    /// the bit.
    pub fn snapshot(&self) -> Option<FilterSnapshot> {
        let r = self.running.as_ref()?;
        let c = &self.counters;
        Some(FilterSnapshot {
            t: r.t,
            q_ref: r.q_ref,
            error_state: *r.engine.state(),
            covariance: *r.engine.covariance(),
            torque_body_nm: r.torque_body_nm,
            rate_acquired: r.rate_acquired,
            last_tracker: self.last_tracker,
            gated_runs: GatedRuns {
                sun: c.sun.consecutive_gated,
                magnetometer: c.magnetometer.consecutive_gated,
                star_tracker: c.star_tracker.consecutive_gated,
                vector_pair: c.vector_pair.consecutive_gated,
            },
        })
    }

    /// Continues from `snapshot` (a warm restart), whether or not the filter was running: the
    /// state, covariance, reference, pair-acquisition sample and gate runs are taken as they
    /// are, bit for bit ([`ukf::Ukf::resume`]), so the estimates from now on are those the
    /// snapshotted filter would give.
    ///
    /// Errors, with the filter unchanged: [`AttitudeError::NonFinite`] for NaN/Inf anywhere,
    /// [`AttitudeError::OutOfRange`] for a reference quaternion whose norm is not 1 within
    /// 1e-9, [`AttitudeError::Engine`] for a covariance without a Cholesky factor (refused,
    /// not repaired).
    pub fn resume(&mut self, snapshot: &FilterSnapshot) -> Result<(), AttitudeError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let tracker_finite = snapshot.last_tracker.is_none_or(|s| {
            finite(s.q.coords.as_slice()) && s.r.is_none_or(|r| finite(r.as_slice()))
        });
        if !(finite(snapshot.q_ref.coords.as_slice())
            && finite(snapshot.error_state.as_slice())
            && finite(snapshot.torque_body_nm.as_slice())
            && tracker_finite)
        {
            return Err(AttitudeError::NonFinite("resumed filter state"));
        }
        let norm = snapshot.q_ref.coords.norm();
        if (norm - 1.0).abs() > 1e-9 {
            return Err(AttitudeError::OutOfRange {
                what: "resumed reference quaternion norm",
                value: norm,
                min: 1.0 - 1e-9,
                max: 1.0 + 1e-9,
            });
        }
        let mut engine = Ukf::new(
            self.points.clone(),
            ErrorState::zeros(),
            StateCovariance::identity(),
        )?;
        engine.resume(snapshot.error_state, snapshot.covariance)?;
        self.running = Some(Running {
            engine,
            q_ref: snapshot.q_ref,
            t: snapshot.t,
            torque_body_nm: snapshot.torque_body_nm,
            rate_acquired: snapshot.rate_acquired,
        });
        self.last_tracker = snapshot.last_tracker;
        let runs = snapshot.gated_runs;
        let c = &mut self.counters;
        c.sun.consecutive_gated = runs.sun;
        c.magnetometer.consecutive_gated = runs.magnetometer;
        c.star_tracker.consecutive_gated = runs.star_tracker;
        c.vector_pair.consecutive_gated = runs.vector_pair;
        Ok(())
    }

    /// Initialises from whatever is available: the star tracker if it gave a valid sample,
    /// otherwise QUEST on sun + magnetometer. Errors: the QUEST error, or (no sun + magnetometer
    /// pair) the star tracker's rejection or [`AttitudeError::NoInitialisationData`].
    pub fn initialise(
        &mut self,
        t: Epoch,
        measurements: &Measurements,
        refs: &ReferenceVectors,
    ) -> Result<InitSource, AttitudeError> {
        let star_tracker = measurements
            .star_tracker
            .map(|q| self.initialise_from_star_tracker(t, &q));
        if let Some(Ok(())) = star_tracker {
            return Ok(InitSource::StarTracker);
        }
        match (
            &measurements.sun_body_unit,
            &measurements.mag_body_nt,
            star_tracker,
        ) {
            (Some(s), Some(m), _) => {
                self.initialise_from_vectors(t, s, m, refs)?;
                Ok(InitSource::Quest)
            }
            (_, _, Some(Err(e))) => Err(e),
            _ => Err(AttitudeError::NoInitialisationData),
        }
    }

    /// Discrete process noise over `dt_s` (see the module documentation).
    fn process_noise(&self, dt_s: f64) -> StateCovariance {
        let sa = self.accel_noise_psd;
        let mut q = StateCovariance::zeros();
        q.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(sa * (dt_s.powi(3) / 3.0)));
        q.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(sa * (-dt_s * dt_s / 2.0)));
        q.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(sa * (-dt_s * dt_s / 2.0)));
        q.fixed_view_mut::<3, 3>(3, 3).copy_from(&(sa * dt_s));
        let qb = self.config.mag_bias_random_walk_nt_per_sqrt_s.powi(2) * dt_s;
        q.fixed_view_mut::<3, 3>(6, 6)
            .copy_from(&(Matrix3::identity() * qb));
        q
    }

    /// Time update to `t` under the known body torque `torque_body_nm` (N m, held constant).
    /// `t` equal to the filter time is a no-op. Errors (state unchanged, counted):
    /// [`AttitudeError::NotInitialised`], [`AttitudeError::TimeWentBackwards`],
    /// [`AttitudeError::TimeJump`] beyond `max_predict_interval_s`, a non-finite torque, or a
    /// propagation / covariance failure.
    pub fn predict(
        &mut self,
        t: Epoch,
        torque_body_nm: &Vector3<f64>,
    ) -> Result<(), AttitudeError> {
        let result = self.predict_inner(t, torque_body_nm);
        match result {
            Ok(()) => self.counters.predictions += 1,
            Err(AttitudeError::NotInitialised) => {}
            Err(_) => self.counters.rejected_predictions += 1,
        }
        result
    }

    fn predict_inner(
        &mut self,
        t: Epoch,
        torque_body_nm: &Vector3<f64>,
    ) -> Result<(), AttitudeError> {
        if !torque_body_nm.iter().all(|v| v.is_finite()) {
            return Err(AttitudeError::NonFinite("torque_body_nm"));
        }
        let running = self.running.as_ref().ok_or(AttitudeError::NotInitialised)?;
        if t < running.t {
            return Err(AttitudeError::TimeWentBackwards {
                filter_tai_ns: running.t.tai_ns(),
                requested_tai_ns: t.tai_ns(),
            });
        }
        let dt = t.seconds_since(running.t);
        if dt > self.config.max_predict_interval_s {
            return Err(AttitudeError::TimeJump {
                dt_s: dt,
                max_s: self.config.max_predict_interval_s,
            });
        }
        if dt == 0.0 {
            return Ok(());
        }
        let q_noise = self.process_noise(dt);
        let body = self.body;
        let Some(running) = self.running.as_mut() else {
            return Err(AttitudeError::NotInitialised);
        };
        let q_ref = running.q_ref;
        let mut new_ref = q_ref;
        // The last good state: restored if the predicted mean is implausible (a fixed-size
        // copy, no allocation).
        let before = running.engine.clone();
        running.engine.predict(
            &q_noise,
            |chi: &mut SMatrix<f64, STATE_DIM, SIGMA_POINTS>| {
                let mut propagated = [BodyState::zeros(); SIGMA_POINTS];
                for (i, out) in propagated.iter_mut().enumerate() {
                    let col = chi.column(i);
                    let q_i = quaternion_from_grp(&col.fixed_rows::<3>(0).into_owned()) * q_ref;
                    let x0 = pack_body_state(&q_i, &col.fixed_rows::<3>(3).into_owned());
                    *out = body.propagate(&x0, torque_body_nm, dt)?;
                }
                let (q_centre, _) = unpack_body_state(&propagated[0]);
                let centre_inv = q_centre.inverse();
                for (i, x) in propagated.iter().enumerate() {
                    let (q_i, w_i) = unpack_body_state(x);
                    let mut col = chi.column_mut(i);
                    col.fixed_rows_mut::<3>(0)
                        .copy_from(&grp_from_quaternion(&(q_i * centre_inv)));
                    col.fixed_rows_mut::<3>(3).copy_from(&w_i);
                }
                new_ref = q_centre;
                Ok::<(), AttitudeError>(())
            },
        )?;
        let rate = running.engine.state().fixed_rows::<3>(3).norm();
        let max = self.config.max_body_rate_rad_s;
        if !(rate <= max) {
            running.engine = before;
            return Err(AttitudeError::ImplausibleState {
                what: "predicted body rate (rad/s)",
                value: rate,
                max,
            });
        }
        running.q_ref = new_ref;
        running.t = t;
        running.torque_body_nm = *torque_body_nm;
        Ok(())
    }

    /// The pair solution (see [`crate::filter`]): reference quaternion, error state and
    /// covariance at `t2` from the samples `first` and (`t2`, `q2`, `r2`). Errors: a
    /// propagation failure, or an implausible rate (a bad sample), with nothing changed.
    fn pair_solution(
        &self,
        first: &TrackerSample,
        t2: Epoch,
        q2: &UnitQuaternion<f64>,
        r2: &Matrix3<f64>,
        running: &Running,
    ) -> Result<(ErrorState, StateCovariance), AttitudeError> {
        let dt = t2.seconds_since(first.t);
        let torque = running.torque_body_nm;
        let mut w1 = -(q2 * first.q.inverse()).scaled_axis() / dt;
        for _ in 0..PAIR_SHOOTING_ITERATIONS {
            let x = self
                .body
                .propagate(&pack_body_state(&first.q, &w1), &torque, dt)?;
            let (q_end, _) = unpack_body_state(&x);
            w1 -= (q2 * q_end.inverse()).scaled_axis() / dt;
        }
        let x = self
            .body
            .propagate(&pack_body_state(&first.q, &w1), &torque, dt)?;
        let (_, w2) = unpack_body_state(&x);
        let max = self.config.max_body_rate_rad_s;
        if !(w2.norm() <= max) {
            return Err(AttitudeError::ImplausibleState {
                what: "body rate from a star-tracker pair (rad/s)",
                value: w2.norm(),
                max,
            });
        }
        let c = (q2 * first.q.inverse()).to_rotation_matrix().into_inner();
        let r1 = first.r.unwrap_or(*r2);
        let mut p = self.process_noise(dt);
        let mut pp = p.fixed_view_mut::<3, 3>(0, 0);
        pp += r2;
        let mut pw = p.fixed_view_mut::<3, 3>(0, 3);
        pw -= r2 / dt;
        let mut wp = p.fixed_view_mut::<3, 3>(3, 0);
        wp -= r2 / dt;
        let mut ww = p.fixed_view_mut::<3, 3>(3, 3);
        ww += (r2 + c * r1 * c.transpose()) / (dt * dt);
        let prior = running.engine.covariance();
        p.fixed_view_mut::<3, 3>(6, 6)
            .copy_from(&prior.fixed_view::<3, 3>(6, 6));
        let mut x = *running.engine.state();
        x.fixed_rows_mut::<3>(0).fill(0.0);
        x.fixed_rows_mut::<3>(3).copy_from(&w2);
        Ok((x, p))
    }

    /// `previous` if it was taken before the filter time and within
    /// `star_tracker_pair_max_interval_s` of it (a pair for the rate acquisition).
    fn recent(&self, previous: Option<TrackerSample>) -> Option<TrackerSample> {
        let t = self.running.as_ref()?.t;
        let max_dt = self.config.star_tracker_pair_max_interval_s;
        previous.filter(|p| {
            let dt = t.seconds_since(p.t);
            dt > 0.0 && dt <= max_dt
        })
    }

    /// Acquisition from the star-tracker sample (`q`, `r`) at the filter time: the pair
    /// solution with `pair` if given, otherwise the attitude alone with the rate kept at sigma
    /// `initial_rate_sigma_rad_s`. Returns whether the rate was acquired.
    fn acquire_from_tracker(
        &mut self,
        pair: Option<&TrackerSample>,
        q: &UnitQuaternion<f64>,
        r: &Matrix3<f64>,
    ) -> Result<bool, AttitudeError> {
        let Some(running) = self.running.as_ref() else {
            return Err(AttitudeError::NotInitialised);
        };
        let t = running.t;
        let (x, p, acquired) = match pair {
            Some(first) => {
                let (x, p) = self.pair_solution(first, t, q, r, running)?;
                (x, p, true)
            }
            None => {
                let mut x = *running.engine.state();
                x.fixed_rows_mut::<3>(0).fill(0.0);
                let mut p = *running.engine.covariance();
                p.fixed_view_mut::<6, 3>(0, 6).fill(0.0);
                p.fixed_view_mut::<3, 6>(6, 0).fill(0.0);
                p.fixed_view_mut::<6, 6>(0, 0)
                    .copy_from(&self.initial_covariance(r).fixed_view::<6, 6>(0, 0));
                (x, p, false)
            }
        };
        let Some(running) = self.running.as_mut() else {
            return Err(AttitudeError::NotInitialised);
        };
        running.engine.set_state(x, p)?;
        running.q_ref = *q;
        running.rate_acquired = acquired;
        Ok(acquired)
    }

    /// One 3-dimensional update through the engine, then the multiplicative reset. `h` maps a
    /// sigma point and the reference quaternion to the predicted measurement.
    fn update3(
        &mut self,
        sensor: Sensor,
        z: &Vector3<f64>,
        r: &Matrix3<f64>,
        h: impl Fn(&ErrorState, &UnitQuaternion<f64>) -> Vector3<f64>,
    ) -> Result<UpdateOutcome, AttitudeError> {
        let gate = self.gate;
        let max_rate = self.config.max_body_rate_rad_s;
        let running = self.running.as_mut().ok_or(AttitudeError::NotInitialised)?;
        let q_ref = running.q_ref;
        // The last good state, restored if the update leaves an implausible one.
        let before = running.engine.clone();
        let report = running.engine.update(z, r, &gate, |chi| h(chi, &q_ref));
        let counters = self.counters.sensor_mut(sensor);
        match report {
            Ok(report) => {
                // A gain built on a strongly non-Gaussian prior (e.g. the first sample after
                // a long outage, through a large attitude-rate correlation) can pass the gate
                // and still throw the rate far beyond anything physical; left in the state it
                // makes every later propagation fail. Such an update is undone.
                let rate = running.engine.state().fixed_rows::<3>(3).norm();
                if !(rate <= max_rate) {
                    running.engine = before;
                    counters.rolled_back += 1;
                    return Err(AttitudeError::ImplausibleState {
                        what: "updated body rate (rad/s)",
                        value: rate,
                        max: max_rate,
                    });
                }
                counters.accepted += 1;
                counters.consecutive_gated = 0;
                // Multiplicative reset: fold dp into q_ref, keep P. On the (unreachable in
                // practice: P was just repaired by the engine) failure of set_state, dp stays
                // in the state, consistent with the unchanged q_ref.
                let mut x = *running.engine.state();
                let dp = x.fixed_rows::<3>(0).into_owned();
                let new_ref = quaternion_from_grp(&dp) * running.q_ref;
                x.fixed_rows_mut::<3>(0).fill(0.0);
                let p = *running.engine.covariance();
                running.engine.set_state(x, p)?;
                running.q_ref = new_ref;
                Ok(UpdateOutcome::Accepted { nis: report.nis })
            }
            Err(UkfError::InnovationGated { nis, threshold }) => {
                counters.gated += 1;
                counters.consecutive_gated += 1;
                Ok(UpdateOutcome::Gated { nis, threshold })
            }
            Err(e) => {
                counters.invalid += 1;
                Err(e.into())
            }
        }
    }

    fn reject(&mut self, sensor: Sensor, e: AttitudeError) -> Result<UpdateOutcome, AttitudeError> {
        if e != AttitudeError::NotInitialised {
            self.counters.sensor_mut(sensor).invalid += 1;
        }
        Err(e)
    }

    /// Sun update with a body sun unit vector; skipped (not an error) when the reference lit
    /// fraction is below `min_lit_fraction_for_sun`.
    pub fn update_sun(
        &mut self,
        sun_body_unit: &Vector3<f64>,
        refs: &ReferenceVectors,
    ) -> Result<UpdateOutcome, AttitudeError> {
        if let Err(e) = check_sun(sun_body_unit).and_then(|()| refs.check()) {
            return self.reject(Sensor::Sun, e);
        }
        if self.running.is_none() {
            return Err(AttitudeError::NotInitialised);
        }
        if refs.lit_fraction < self.config.min_lit_fraction_for_sun {
            self.counters.sun.skipped_eclipse += 1;
            return Ok(UpdateOutcome::SkippedEclipse);
        }
        let s_eci = refs.sun_eci_unit;
        let r = self.r_sun;
        self.update3(Sensor::Sun, sun_body_unit, &r, |chi, q_ref| {
            predict_sun(
                &(quaternion_from_grp(&chi.fixed_rows::<3>(0).into_owned()) * q_ref),
                &s_eci,
            )
        })
    }

    /// Magnetometer update with the body field vector in nT (bias included in the model).
    pub fn update_magnetometer(
        &mut self,
        mag_body_nt: &Vector3<f64>,
        refs: &ReferenceVectors,
    ) -> Result<UpdateOutcome, AttitudeError> {
        if let Err(e) = check_magnetometer(mag_body_nt, self.config.mag_axis_range_nt)
            .and_then(|()| refs.check())
        {
            return self.reject(Sensor::Magnetometer, e);
        }
        let b_eci = refs.field_eci_nt;
        let r = self.r_mag;
        self.update3(Sensor::Magnetometer, mag_body_nt, &r, |chi, q_ref| {
            let q = quaternion_from_grp(&chi.fixed_rows::<3>(0).into_owned()) * q_ref;
            predict_magnetometer(&q, &b_eci, &chi.fixed_rows::<3>(6).into_owned())
        })
    }

    /// Sun and magnetometer together as one QUEST attitude measurement (the coarse attitude
    /// update of [`crate::filter`]): the pair's QUEST attitude with the magnetometer corrected
    /// by the bias estimate and its sigma widened by the bias sigma (the largest of the bias
    /// block's diagonal), applied like a star-tracker sample with the QUEST covariance. The
    /// correlation of that measurement with the bias estimate is neglected (the bias enters
    /// only the noise), which a coarse attitude can afford: the pair's attitude error is
    /// degrees, the bias's share of it a fraction of one. Errors (counted under
    /// [`Sensor::VectorPair`], state unchanged): implausible samples, eclipse, degenerate
    /// geometry, and those of the update.
    pub fn update_vector_pair(
        &mut self,
        sun_body_unit: &Vector3<f64>,
        mag_body_nt: &Vector3<f64>,
        refs: &ReferenceVectors,
    ) -> Result<UpdateOutcome, AttitudeError> {
        if let Err(e) = check_magnetometer(mag_body_nt, self.config.mag_axis_range_nt) {
            return self.reject(Sensor::VectorPair, e);
        }
        let Some(running) = self.running.as_ref() else {
            return Err(AttitudeError::NotInitialised);
        };
        let x = running.engine.state();
        let p = running.engine.covariance();
        let bias_sigma_nt = p.fixed_view::<3, 3>(6, 6).diagonal().max().max(0.0).sqrt();
        let mag_sigma_nt = self.config.mag_sigma_nt.hypot(bias_sigma_nt);
        let mag_corrected = mag_body_nt - x.fixed_rows::<3>(6);
        let q_ref = running.q_ref;
        let (q, r) = match self.quest_attitude(sun_body_unit, &mag_corrected, mag_sigma_nt, refs) {
            Ok(solution) => solution,
            Err(e) => return self.reject(Sensor::VectorPair, e),
        };
        let z = attitude_residual(&q, &q_ref);
        self.update3(Sensor::VectorPair, &z, &r, |chi, _| {
            chi.fixed_rows::<3>(0).into_owned()
        })
    }

    /// The attitude sigma across the body direction `v` (any non-zero length), rad: the square
    /// root of the largest eigenvalue of `M P_pp M`, `M = I - v v^T` (`None` before
    /// initialisation or for a zero `v`). A rotation about `v` does not move `v`: this is the
    /// spread a unit-vector measurement along `v` sees.
    pub fn attitude_sigma_across_rad(&self, v: &Vector3<f64>) -> Option<f64> {
        let v = v.try_normalize(f64::MIN_POSITIVE)?;
        self.attitude_sigma_projected(&(Matrix3::identity() - v * v.transpose()))
    }

    /// A lone vector sample that waits while the attitude is coarse across it, after its
    /// plausibility `check` (a bad sample is rejected and counted as such).
    fn skip_coarse(
        &mut self,
        sensor: Sensor,
        check: Result<(), AttitudeError>,
    ) -> Result<UpdateOutcome, AttitudeError> {
        if let Err(e) = check {
            return self.reject(sensor, e);
        }
        self.counters.sensor_mut(sensor).skipped_coarse += 1;
        Ok(UpdateOutcome::SkippedCoarse)
    }

    /// Forgets the vector sensors' runs of gate rejections (a new start, or a pair that
    /// settled them).
    fn clear_vector_gating(&mut self) {
        let c = &mut self.counters;
        for counters in [&mut c.sun, &mut c.magnetometer, &mut c.vector_pair] {
            counters.consecutive_gated = 0;
        }
    }

    /// Whether an accepted star-tracker sample vouches for the estimate at `t` (see
    /// `star_tracker_vouches_for_s`).
    fn tracker_vouches(&self, t: Epoch) -> bool {
        self.last_tracker.is_some_and(|sample| {
            sample.accepted && t.seconds_since(sample.t) <= self.config.star_tracker_vouches_for_s
        })
    }

    /// The attitude sigma of the current covariance, rad: the square root of the largest
    /// eigenvalue of its attitude block (`None` before initialisation).
    pub fn attitude_sigma_rad(&self) -> Option<f64> {
        self.attitude_sigma_projected(&Matrix3::identity())
    }

    /// The square root of the largest eigenvalue of `M P_pp M`, rad.
    fn attitude_sigma_projected(&self, m: &Matrix3<f64>) -> Option<f64> {
        let p = self.running.as_ref()?.engine.covariance();
        let projected = m * p.fixed_view::<3, 3>(0, 0) * m;
        Some(projected.symmetric_eigenvalues().max().max(0.0).sqrt())
    }

    /// Star-tracker update with the configured noise `star_tracker_sigma_rad` (body axes):
    /// the measurement is `attitude_residual(q_meas, q_ref)` (GRP, rad) and each sigma point
    /// predicts `attitude_residual(q_i, q_ref)`, which is exactly its own `dp`: the update is
    /// linear in the state (see [`attitude_residual`]).
    pub fn update_star_tracker(
        &mut self,
        q_meas: &Quaternion<f64>,
    ) -> Result<UpdateOutcome, AttitudeError> {
        let r = self.r_star;
        self.update_star_tracker_with_covariance(q_meas, &r)
    }

    /// Star-tracker update with an explicit noise covariance `r_body_rad2` (rad^2, body axes),
    /// for a second tracker whose boresight (and so its weak roll axis) is not body z:
    /// `R_body = M diag(s_x^2, s_y^2, s_roll^2) M^T` with `M` the tracker-to-body rotation.
    /// Errors: non-finite, asymmetric (1e-9 relative) or non-positive-diagonal `r_body_rad2`,
    /// and those of [`AttitudeUkf::update_star_tracker`].
    pub fn update_star_tracker_with_covariance(
        &mut self,
        q_meas: &Quaternion<f64>,
        r_body_rad2: &Matrix3<f64>,
    ) -> Result<UpdateOutcome, AttitudeError> {
        let checked = check_star_tracker(q_meas).and_then(|q| {
            let scale = r_body_rad2.amax();
            let valid = r_body_rad2.iter().all(|v| v.is_finite())
                && r_body_rad2.diagonal().min() > 0.0
                && (r_body_rad2 - r_body_rad2.transpose()).amax() <= 1e-9 * scale;
            if valid {
                Ok(q)
            } else {
                Err(AttitudeError::OutOfRange {
                    what: "star-tracker covariance (finite, symmetric, positive diagonal)",
                    value: r_body_rad2.diagonal().min(),
                    min: f64::MIN_POSITIVE,
                    max: f64::MAX,
                })
            }
        });
        let q_meas = match checked {
            Ok(q) => q,
            Err(e) => return self.reject(Sensor::StarTracker, e),
        };
        let Some(running) = self.running.as_ref() else {
            return Err(AttitudeError::NotInitialised);
        };
        let z = attitude_residual(&q_meas, &running.q_ref);
        let (t, rate_acquired) = (running.t, running.rate_acquired);
        let outcome = self.update3(Sensor::StarTracker, &z, r_body_rad2, |chi, _| {
            chi.fixed_rows::<3>(0).into_owned()
        })?;
        let accepted = matches!(outcome, UpdateOutcome::Accepted { .. });
        let previous = self.last_tracker.replace(TrackerSample {
            t,
            q: q_meas,
            r: Some(*r_body_rad2),
            accepted,
        });
        let pair = self.recent(previous);
        let reacquire = self.counters.star_tracker.consecutive_gated
            >= u64::from(self.config.star_tracker_reacquire_after_gated);
        match outcome {
            // Only a pair acquires the rate; a lone sample has just updated normally.
            UpdateOutcome::Accepted { .. } if !rate_acquired => {
                if let Some(first) = pair.filter(|p| p.accepted) {
                    // A pair that fails (implausible rate, propagation) leaves the accepted
                    // update standing and the rate still to be acquired by the next pair.
                    if self
                        .acquire_from_tracker(Some(&first), &q_meas, r_body_rad2)
                        .is_ok()
                    {
                        self.counters.tracker_rate_acquisitions += 1;
                    }
                }
            }
            UpdateOutcome::Gated { .. } if reacquire => {
                if self.acquire_from_tracker(pair.as_ref(), &q_meas, r_body_rad2)? {
                    self.counters.tracker_rate_acquisitions += 1;
                }
                self.counters.tracker_reacquisitions += 1;
                self.counters.star_tracker.consecutive_gated = 0;
            }
            _ => {}
        }
        Ok(outcome)
    }

    /// One filter cycle: predict to `t` under the known torque, then update sequentially with
    /// whatever arrived (star tracker, magnetometer, Sun; or, while the attitude is coarse, the
    /// sun and magnetometer pair as one QUEST attitude). `refs` must be the reference vectors
    /// at `t` ([`crate::reference::ReferenceModel::evaluate`]). A prediction that fails for the
    /// filter's own reasons re-initialises it from the step's measurements, as do repeated gate
    /// rejections of a vector sensor that their QUEST pair confirms, unless a star-tracker
    /// sample vouches for the estimate (see [`crate::filter`], "Coarse attitude and recovery
    /// without a star tracker"); a refused prediction that cannot be recovered, or a bad input,
    /// is returned as the error and no update is tried. A refused measurement is reported in
    /// the [`StepReport`] and does not stop the others.
    pub fn step(
        &mut self,
        t: Epoch,
        torque_body_nm: &Vector3<f64>,
        measurements: &Measurements,
        refs: &ReferenceVectors,
    ) -> Result<StepReport, AttitudeError> {
        if let Err(e) = self.predict(t, torque_body_nm) {
            if !is_filter_failure(&e) {
                return Err(e);
            }
            let source = self.initialise(t, measurements, refs).map_err(|_| e)?;
            self.counters.prediction_reinitialisations += 1;
            return Ok(StepReport {
                reinitialised: Some(source),
                ..StepReport::default()
            });
        }
        let mut report = StepReport {
            star_tracker: measurements
                .star_tracker
                .map(|q| self.update_star_tracker(&q)),
            ..StepReport::default()
        };
        let lit = refs.lit_fraction >= self.config.min_lit_fraction_for_sun;
        let coarse = self
            .attitude_sigma_rad()
            .is_some_and(|sigma| sigma > self.config.coarse_attitude_sigma_rad);
        if let (Some(sun), Some(mag), true) =
            (measurements.sun_body_unit, measurements.mag_body_nt, lit)
        {
            let after = u64::from(self.config.vector_reinitialise_after_gated);
            let vouched = self.tracker_vouches(t);
            let c = &self.counters;
            let suspect = !vouched
                && (c.sun.consecutive_gated >= after || c.magnetometer.consecutive_gated >= after);
            if coarse || suspect {
                let outcome = self.update_vector_pair(&sun, &mag, refs);
                let gated = matches!(outcome, Ok(UpdateOutcome::Gated { .. }));
                let lost = gated
                    && !vouched
                    && (suspect || self.counters.vector_pair.consecutive_gated >= after);
                if lost && self.initialise_from_vectors(t, &sun, &mag, refs).is_ok() {
                    self.counters.vector_reinitialisations += 1;
                    report.reinitialised = Some(InitSource::Quest);
                    return Ok(report);
                }
                let refused = outcome.is_err();
                if matches!(outcome, Ok(UpdateOutcome::Accepted { .. })) {
                    self.clear_vector_gating();
                }
                report.vector_pair = Some(outcome);
                if !refused {
                    return Ok(report);
                }
            }
        }
        // One by one (magnetometer, then Sun); while the attitude is coarse, a sample whose
        // vector sees a coarse spread across it waits.
        let threshold = self.config.coarse_attitude_sigma_rad;
        let waits = |filter: &Self, v: &Vector3<f64>| {
            coarse
                && !filter
                    .attitude_sigma_across_rad(v)
                    .is_some_and(|sigma| sigma <= threshold)
        };
        let mag_range = self.config.mag_axis_range_nt;
        report.magnetometer = measurements.mag_body_nt.map(|m| {
            if waits(self, &m) {
                self.skip_coarse(Sensor::Magnetometer, check_magnetometer(&m, mag_range))
            } else {
                self.update_magnetometer(&m, refs)
            }
        });
        report.sun = measurements.sun_body_unit.map(|s| {
            if lit && waits(self, &s) {
                self.skip_coarse(Sensor::Sun, check_sun(&s))
            } else {
                self.update_sun(&s, refs)
            }
        });
        Ok(report)
    }
}

/// Whether a refused prediction is the filter's own failure (an implausible predicted rate, a
/// covariance or propagation failure, an outage beyond `max_predict_interval_s`), after which
/// [`AttitudeUkf::step`] re-initialises, rather than a bad input (time backwards, a
/// non-finite torque) or an uninitialised filter.
fn is_filter_failure(e: &AttitudeError) -> bool {
    !matches!(
        e,
        AttitudeError::TimeWentBackwards { .. }
            | AttitudeError::NonFinite(_)
            | AttitudeError::NotInitialised
    )
}
