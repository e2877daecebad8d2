//! The attitude stage: the attitude UKF with everything around it that the engine and the
//! `aods-attitude-ukf` process must do identically. Per step at time `t`:
//!
//! 1. the latest orbit output ([`AttitudeStage::set_orbit`]) moved to `t` with
//!    [`OrbitOutput::extrapolate`] (one RKF7(8) step of the J2 field);
//! 2. the reference vectors there (`attitude_ukf::reference::ReferenceModel`, IGRF degree
//!    [`REFERENCE_IGRF_DEGREE`]);
//! 3. if the filter runs: one `AttitudeUkf::step` (frame tracker, magnetometer, Sun) under the
//!    known torque of [`KnownTorqueModel`] at the filter's own estimate, then the boom tracker
//!    with its own covariance ([`boom_tracker_covariance`]: its boresight, and so its weak roll
//!    axis, is body -Y); otherwise a start, from a given estimate if the caller has one (the
//!    campaign's initial-error study) or else from the measurements (either tracker's
//!    quaternion, or QUEST on the Sun and the field);
//! 4. the estimate's freshness: fresh while a measurement was accepted (or the filter
//!    (re)started) within [`STALE_AFTER_S`] and the orbit output is fresh and at most
//!    [`ORBIT_STALE_AFTER_S`] old.
//!
//! # Error policy
//!
//! A step never fails: what goes wrong is reported in [`AttitudeStep::refused`] and counted
//! ([`AttitudeStageCounters`]), and the filter keeps its last good state for the next step to
//! try again. No position yet is not an error (the filter waits for the orbit stage).

use astro::gravity::Geopotential;
use astro::time::Epoch;
use attitude_ukf::reference::ReferenceModel;
use attitude_ukf::{
    AttitudeEstimate, AttitudeUkf, FilterSnapshot, InitSource, Measurements, StepReport,
};
use ipc_types::{MagVector, OrbitEstimate, StarTrackerQuat, SunVector};
use nalgebra::{Matrix3, Quaternion, Vector3};

use crate::checkpoint::{self, Refusal};
use crate::config::{
    KnownTorqueModel, REFERENCE_IGRF_DEGREE, attitude_config, boom_tracker_covariance,
};
use crate::error::MissionError;
use crate::orbit::OrbitOutput;
use crate::scenario::Scenario;
use crate::telemetry::{AcceptedUpdates, AttitudeOutcome};
use crate::wire;

/// Without an accepted measurement for this long the estimate is stale, s (ten star-tracker
/// periods).
pub const STALE_AFTER_S: f64 = 10.0;
/// An orbit output older than this makes the estimate stale, s: the orbit estimate's own
/// deadline (three of the orbit stage's 10 s output intervals), so a dead or silent orbit
/// service shows within 30 s.
pub const ORBIT_STALE_AFTER_S: f64 = ipc_types::ORBIT_ESTIMATE_DEADLINE_NS as f64 * 1e-9;

/// The measurements of one step, gathered from the prefilter's payloads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AttitudeInputs {
    /// Sun, magnetometer and frame star tracker (the filter's step).
    pub measurements: Measurements,
    /// The boom star tracker (its own update after the step).
    pub boom_tracker: Option<Quaternion<f64>>,
}

impl AttitudeInputs {
    /// Takes a sun-vector payload (one marked invalid is no measurement).
    pub fn add_sun(&mut self, sun: &SunVector) {
        if sun.valid != 0 {
            self.measurements.sun_body_unit = Some(Vector3::from(sun.s_body_unit));
        }
    }

    /// Takes a magnetometer payload.
    pub fn add_mag(&mut self, mag: &MagVector) {
        self.measurements.mag_body_nt = Some(Vector3::from(mag.b_body_nT));
    }

    /// Takes a star-tracker payload: index 0 is the frame tracker, 1 the boom tracker.
    ///
    /// # Errors
    /// [`MissionError::UnknownStarTracker`] for another index (the sample is not used).
    pub fn add_star_tracker(&mut self, st: &StarTrackerQuat) -> Result<(), MissionError> {
        let q = Some(wire::quaternion(&st.q_body_from_eci_wxyz));
        match st.tracker_index {
            0 => self.measurements.star_tracker = q,
            1 => self.boom_tracker = q,
            index => return Err(MissionError::UnknownStarTracker(index)),
        }
        Ok(())
    }
}

/// What the stage has done since start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AttitudeStageCounters {
    /// Re-initialisations after the first start (a failed prediction, or a vector sensor
    /// gated repeatedly while its QUEST pair confirms it).
    pub reinitialisations: u64,
    /// Steps refused as a whole: the filter's prediction failed with nothing to re-initialise
    /// from, or a start from a given estimate was refused.
    pub steps_refused: u64,
    /// Steps without reference vectors although an orbit output was known (its extrapolation
    /// or the field model refused the position).
    pub steps_without_reference: u64,
    /// Steps whose estimate was stale (or that had no estimate).
    pub stale_steps: u64,
}

/// The result of one step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AttitudeStep {
    /// What the filter's step did with each measurement (empty unless the filter ran).
    pub report: StepReport,
    /// The boom tracker's update, if its sample was applied.
    pub boom: Option<AttitudeOutcome>,
    /// How the filter started in this step (its first start; re-initialisations are in
    /// `report.reinitialised`). `None` for a start from a given estimate.
    pub started: Option<InitSource>,
    /// The filter was restored from the caller's estimate in this step.
    pub restored: bool,
    /// Why the step did nothing, when it was refused (see the module's error policy).
    pub refused: Option<MissionError>,
    /// The step's time was not after the stage's last step: the step had been done already
    /// (a warm restart from the checkpoint made after it), so nothing was done again and
    /// nothing is to be published.
    pub repeated: bool,
    /// The latest orbit output moved to the step's time, with that output's covariance (`None`
    /// before the first orbit output or when the extrapolation failed).
    pub orbit_now: Option<OrbitOutput>,
    /// The accepted updates, in the bus's bit order.
    pub updates: AcceptedUpdates,
    /// The estimate is fresh (see the module documentation).
    pub fresh: bool,
}

/// What the attitude stage carries over a warm restart ([`AttitudeStage::checkpoint`],
/// [`AttitudeStage::resume`]): the filter's state, the latest orbit output (so that the
/// restarted stage has its reference vectors at once, without waiting up to 10 s for the
/// next orbit estimate), the time of the last accepted update and the stage's counters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeStageState {
    /// The filter.
    pub filter: FilterSnapshot,
    /// The latest orbit output and whether its producer called it fresh.
    pub last_orbit: Option<(OrbitOutput, bool)>,
    /// Time of the last step with an accepted update (or a start).
    pub last_update: Option<Epoch>,
    /// Time of the stage's last step.
    pub last_step: Option<Epoch>,
    /// The stage's counters.
    pub counters: AttitudeStageCounters,
}

/// The attitude stage (see the module documentation).
#[derive(Debug)]
pub struct AttitudeStage {
    filter: AttitudeUkf,
    references: ReferenceModel,
    torque_model: KnownTorqueModel,
    boom_tracker_r_body_rad2: Matrix3<f64>,
    extrapolation_gravity: Geopotential,
    last_orbit: Option<(OrbitOutput, bool)>,
    last_update: Option<Epoch>,
    last_step: Option<Epoch>,
    counters: AttitudeStageCounters,
}

impl AttitudeStage {
    /// The stage of `scenario`: [`attitude_config`], the reference models, the known torque
    /// and the boom tracker's covariance.
    ///
    /// # Errors
    /// [`MissionError::Attitude`] if the filter or the reference models refuse the scenario.
    pub fn new(scenario: &Scenario) -> Result<Self, MissionError> {
        Ok(Self {
            filter: AttitudeUkf::new(&attitude_config(scenario)).map_err(|error| {
                MissionError::Attitude {
                    stage: "attitude filter",
                    error,
                }
            })?,
            references: ReferenceModel::new(REFERENCE_IGRF_DEGREE, scenario.earth_orientation())
                .map_err(|error| MissionError::Attitude {
                    stage: "attitude reference models",
                    error,
                })?,
            torque_model: KnownTorqueModel::from_scenario(scenario),
            boom_tracker_r_body_rad2: boom_tracker_covariance(scenario),
            extrapolation_gravity: Geopotential::j2_only(),
            last_orbit: None,
            last_update: None,
            last_step: None,
            counters: AttitudeStageCounters::default(),
        })
    }

    /// The filter.
    pub fn filter(&self) -> &AttitudeUkf {
        &self.filter
    }

    /// The filter's current estimate (`None` before its start).
    pub fn estimate(&self) -> Option<AttitudeEstimate> {
        self.filter.estimate()
    }

    /// What the stage has done since start.
    pub fn counters(&self) -> &AttitudeStageCounters {
        &self.counters
    }

    /// The state a warm restart needs, after a step (`None` before the filter started: then
    /// there is nothing to carry over). [`AttitudeStage::resume`] on a stage of the same
    /// scenario continues from it to the bit.
    pub fn checkpoint(&self) -> Option<AttitudeStageState> {
        Some(AttitudeStageState {
            filter: self.filter.snapshot()?,
            last_orbit: self.last_orbit,
            last_update: self.last_update,
            last_step: self.last_step,
            counters: self.counters,
        })
    }

    /// Continues from `state` (a warm restart) if it passes its checks at the restart's first
    /// step `now`: at most `max_predict_interval_s` old (one prediction bridges it), not
    /// from the future, every covariance symmetric positive definite, and accepted by the
    /// filter. The next [`AttitudeStage::step`] propagates it to its time. Returns the
    /// checkpoint's age, s.
    ///
    /// # Errors
    /// The [`Refusal`]; the stage is left as it was.
    pub fn resume(&mut self, state: &AttitudeStageState, now: Epoch) -> Result<f64, Refusal> {
        let age = checkpoint::age_s(
            state.filter.t,
            now,
            self.filter.config().max_predict_interval_s,
        )?;
        checkpoint::positive_definite(&state.filter.covariance, "attitude error-state")?;
        if let Some((orbit, _)) = &state.last_orbit {
            checkpoint::positive_definite(&orbit.covariance, "orbit output")?;
        }
        self.filter
            .resume(&state.filter)
            .map_err(Refusal::Attitude)?;
        self.last_orbit = state.last_orbit;
        self.last_update = state.last_update;
        self.last_step = state.last_step;
        self.counters = state.counters;
        Ok(age)
    }

    /// Takes a new orbit output (the latest one is used) and whether its producer called it
    /// fresh.
    pub fn set_orbit(&mut self, output: OrbitOutput, fresh: bool) {
        self.last_orbit = Some((output, fresh));
    }

    /// Takes an orbit-estimate payload valid at `t_valid_ns`.
    pub fn set_orbit_estimate(&mut self, t_valid_ns: i64, estimate: &OrbitEstimate) {
        let report = wire::orbit_report(t_valid_ns, estimate);
        self.set_orbit(report.output, report.fresh);
    }

    /// One step at `t` with `inputs`; `start` (if given) is the estimate to start from instead
    /// of the measurements while the filter has not started. A step at or before the last
    /// step's time does nothing ([`AttitudeStep::repeated`]).
    pub fn step(
        &mut self,
        t: Epoch,
        inputs: &AttitudeInputs,
        start: Option<&AttitudeEstimate>,
    ) -> AttitudeStep {
        let mut out = AttitudeStep::default();
        if self.last_step.is_some_and(|last| t <= last) {
            out.repeated = true;
            return out;
        }
        self.last_step = Some(t);
        let mut restarted = false;
        if let Some((orbit, _)) = self.last_orbit {
            match orbit.moved_to(t, &self.extrapolation_gravity) {
                Ok(now) => {
                    out.orbit_now = Some(now);
                    restarted = self.filter_step(t, &now.r_eci_m, inputs, start, &mut out);
                }
                Err(e) => {
                    self.counters.steps_without_reference += 1;
                    out.refused = Some(e);
                }
            }
        }
        if restarted || out.updates.measurements_used != 0 {
            self.last_update = Some(t);
        }
        out.fresh =
            self.last_update
                .is_some_and(|u| t.seconds_since(u) <= STALE_AFTER_S)
                && self.last_orbit.as_ref().is_some_and(|(o, fresh)| {
                    *fresh && t.seconds_since(o.t) <= ORBIT_STALE_AFTER_S
                });
        if !out.fresh {
            self.counters.stale_steps += 1;
        }
        out
    }

    /// Steps 2 and 3 at the position `r_eci_m`; returns whether the filter (re)started.
    fn filter_step(
        &mut self,
        t: Epoch,
        r_eci_m: &Vector3<f64>,
        inputs: &AttitudeInputs,
        start: Option<&AttitudeEstimate>,
        out: &mut AttitudeStep,
    ) -> bool {
        let refs = match self.references.evaluate(t, r_eci_m) {
            Ok(refs) => refs,
            Err(error) => {
                self.counters.steps_without_reference += 1;
                out.refused = Some(MissionError::Attitude {
                    stage: "attitude reference vectors",
                    error,
                });
                return false;
            }
        };
        let m = &inputs.measurements;
        if self.filter.is_initialised() {
            let torque = self.filter.estimate().map_or_else(Vector3::zeros, |est| {
                self.torque_model
                    .torque_nm(&est.q_body_from_eci, r_eci_m, &refs.field_eci_nt)
            });
            match self.filter.step(t, &torque, m, &refs) {
                Ok(report) => {
                    out.boom = inputs.boom_tracker.map(|q| {
                        self.filter
                            .update_star_tracker_with_covariance(&q, &self.boom_tracker_r_body_rad2)
                    });
                    out.updates = AcceptedUpdates::of(&report, out.boom.as_ref());
                    let reinitialised = report.reinitialised.is_some();
                    self.counters.reinitialisations += u64::from(reinitialised);
                    out.report = report;
                    reinitialised
                }
                Err(error) => {
                    self.counters.steps_refused += 1;
                    out.refused = Some(MissionError::Attitude {
                        stage: "attitude step",
                        error,
                    });
                    false
                }
            }
        } else if let Some(start) = start {
            match self.filter.restore(start) {
                Ok(_) => {
                    out.restored = true;
                    true
                }
                Err(error) => {
                    self.counters.steps_refused += 1;
                    out.refused = Some(MissionError::Attitude {
                        stage: "attitude start from the given estimate",
                        error,
                    });
                    false
                }
            }
        } else {
            // Either tracker's quaternion can start the filter; until the sensors allow a
            // start the filter waits (not an error).
            let first = Measurements {
                star_tracker: m.star_tracker.or(inputs.boom_tracker),
                ..*m
            };
            out.started = self.filter.initialise(t, &first, &refs).ok();
            out.started.is_some()
        }
    }
}
