//! The orbit stage (the in-process engine's and the `aods-orbit-ukf` service's one implementation): `orbit-ukf`'s filter on the GPS fixes and its GPS power
//! scheduler, configured from the scenario's `[filter.orbit]` and `[gps_policy]`.
//!
//! The filter starts from the first fix (covariance: the fix's own, inflated by
//! [`FIRST_FIX_INFLATION`]), takes every later fix that is at least the scenario's
//! `filter.orbit.min_fix_spacing_s` after the last one it took (prediction to its time tag and
//! update), and outputs its estimate at each fix it takes and otherwise every
//! [`OUTPUT_INTERVAL_S`]; consumers between outputs extrapolate it with
//! [`OrbitOutput::extrapolate`] (the attitude filter's reference vectors, the evaluation). This
//! bounds the cost to one 13-point propagation per output.
//!
//! # Why fixes are skipped
//!
//! The receiver's error is white noise plus a first-order Gauss-Markov process (SEAM: 6 m white
//! and 6 m Gauss-Markov per axis, 300 s correlation time), while `orbit-ukf` models the fix
//! error as white with covariance `R`. The 40 to 55 fixes of one 90 s power-on window share
//! nearly all of their Gauss-Markov error (correlation `exp(-55/300) = 0.83` or more), so
//! feeding them all as independent would shrink the filter's position sigma by about
//! `sqrt(40)` below its real error (mean orbit NEES in the hundreds, measured). With fixes at
//! least one correlation time apart (one per SEAM window, windows 900 s apart: correlation
//! `exp(-3) = 0.05`) and `R` per axis the root-sum-square of the white and Gauss-Markov sigmas
//! (`filter.orbit.r_position_m`, `r_velocity_m_s`), the white model is honest. The cost is the
//! white-noise averaging within a window (6 m / sqrt(40) = 0.9 m) that a filter with
//! Gauss-Markov states would keep; `orbit-ukf` has no such states.

use astro::gravity::Geopotential;
use astro::integrators::{Tableau, propagate_fixed};
use astro::time::Epoch;
use nalgebra::{Matrix6, SVector, Vector3};
use orbit_ukf::{
    GpsMeasurement, GpsScheduler, OrbitCovariance, OrbitError, OrbitState, OrbitUkf,
    OrbitUkfConfig, PowerCommand, PowerPolicy, SchedulerState, position_sigma_3d_m,
};

use crate::checkpoint::{self, Refusal};
use crate::config::{orbit_config, scheduler_config};
use crate::error::MissionError;
use crate::scenario::Scenario;

/// Interval between orbit outputs without a fix, s.
pub const OUTPUT_INTERVAL_S: f64 = 10.0;
/// How far a fix's GPS time tag may lie after the step that delivers it, s: the bus's own
/// bound on a time tag ahead (`bus::InputGuard::MAX_AHEAD_NS`, one step).
pub const FIX_AHEAD_TOLERANCE_S: f64 = 1.0;
/// Inflation of the first fix's covariance for the initial filter covariance: the first fix is
/// as good as any, the factor only keeps the next fixes from being over-weighted.
pub const FIRST_FIX_INFLATION: f64 = 10.0;

/// An orbit output: GCRF state at `t` and its covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitOutput {
    /// Time of the estimate.
    pub t: Epoch,
    /// Position, GCRF, m.
    pub r_eci_m: Vector3<f64>,
    /// Velocity, GCRF, m/s.
    pub v_eci_m_s: Vector3<f64>,
    /// Covariance of [r, v] (m^2, m^2/s, m^2/s^2 blocks).
    pub covariance: Matrix6<f64>,
}

impl OrbitOutput {
    /// This output moved to `t` by [`OrbitOutput::extrapolate`], with this output's
    /// covariance: what every consumer of the orbit stage (the attitude stage, the recorder of
    /// `aods run`) uses between two outputs.
    ///
    /// # Errors
    /// [`MissionError::Extrapolation`] if the integrator refuses the state.
    pub fn moved_to(&self, t: Epoch, gravity: &Geopotential) -> Result<OrbitOutput, MissionError> {
        let (r_eci_m, v_eci_m_s) = self.extrapolate(t, gravity)?;
        Ok(OrbitOutput {
            t,
            r_eci_m,
            v_eci_m_s,
            covariance: self.covariance,
        })
    }

    /// Position and velocity at `t` by one RKF7(8) step of the J2 field `gravity`
    /// ([`Geopotential::j2_only`]) evaluated with the GCRF position as if it were ECEF: J2 is
    /// symmetric about the pole, so only the GCRF-to-ITRF pole offset (precession and nutation
    /// since J2000, about 0.15 deg in 2026) is neglected, about 3e-5 m/s^2 of the 1.1e-2 m/s^2
    /// J2 term, plus the higher harmonics, drag and the third bodies (below 1e-4 m/s^2 at
    /// 600 km). Over the 10 s between outputs that is below 1 mm/s and 5 mm, far under the
    /// filter's own error. (A second-order two-body Taylor step misses the J2 term and the jerk:
    /// 0.18 m/s and about 1.5 m, measured over 3 orbits.)
    ///
    /// # Errors
    /// [`MissionError::Extrapolation`] if the integrator refuses the state (non-finite numbers).
    pub fn extrapolate(
        &self,
        t: Epoch,
        gravity: &Geopotential,
    ) -> Result<(Vector3<f64>, Vector3<f64>), MissionError> {
        let dt = t.seconds_since(self.t);
        let mut x0 = SVector::<f64, 6>::zeros();
        x0.fixed_rows_mut::<3>(0).copy_from(&self.r_eci_m);
        x0.fixed_rows_mut::<3>(3).copy_from(&self.v_eci_m_s);
        let mut derivative = |_t: f64, x: &SVector<f64, 6>| {
            let r = x.fixed_rows::<3>(0).into_owned();
            let mut dx = SVector::<f64, 6>::zeros();
            dx.fixed_rows_mut::<3>(0).copy_from(&x.fixed_rows::<3>(3));
            dx.fixed_rows_mut::<3>(3).copy_from(&gravity.accel_ecef(&r));
            dx
        };
        let x = propagate_fixed(
            Tableau::Rkf78,
            &mut derivative,
            0.0,
            &x0,
            dt,
            OUTPUT_INTERVAL_S,
        )
        .map_err(MissionError::Extrapolation)?;
        Ok((
            x.fixed_rows::<3>(0).into_owned(),
            x.fixed_rows::<3>(3).into_owned(),
        ))
    }
}

/// What happened to the GPS fixes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FixCounts {
    /// Fixes used (the first one initialises the filter).
    pub used: u64,
    /// Fixes rejected by the NIS gate.
    pub gated: u64,
    /// Fixes refused for another reason (implausible, time order).
    pub refused: u64,
    /// Fixes skipped because they came less than `min_fix_spacing_s` after the last used one.
    pub skipped: u64,
}

/// The orbit filter's state in a checkpoint: its epoch, state and covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitFilterState {
    /// Filter epoch.
    pub epoch: Epoch,
    /// State [r, v], GCRF.
    pub x: OrbitState,
    /// Its covariance.
    pub p: OrbitCovariance,
}

/// What the orbit stage carries over a warm restart ([`OrbitStage::checkpoint`],
/// [`OrbitStage::resume`]): the filter, the GPS scheduler's duty accounting and window
/// timing, the latest output, the fix spacing and the counters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitStageState {
    /// Time of the stage's last step (the checkpoint's epoch; the scheduler's start before
    /// the first step).
    pub t: Epoch,
    /// Whether a step was made at `t`.
    pub stepped: bool,
    /// The filter (`None` before the first fix).
    pub filter: Option<OrbitFilterState>,
    /// The scheduler.
    pub scheduler: SchedulerState,
    /// The latest output.
    pub last_output: Option<OrbitOutput>,
    /// Fix counts.
    pub fixes: FixCounts,
    /// GPS time tag of the last fix taken.
    pub last_fix_taken: Option<Epoch>,
    /// Steps refused.
    pub steps_refused: u64,
    /// Stale steps.
    pub stale_steps: u64,
}

/// The orbit stage (see the module documentation).
#[derive(Debug)]
pub struct OrbitStage {
    config: OrbitUkfConfig,
    filter: Option<OrbitUkf>,
    scheduler: GpsScheduler,
    scheduler_config: orbit_ukf::SchedulerConfig,
    covariance_policy: bool,
    last_output: Option<OrbitOutput>,
    fixes: FixCounts,
    min_fix_spacing_s: f64,
    last_fix_taken: Option<Epoch>,
    last_step: Option<Epoch>,
    steps_refused: u64,
    stale_steps: u64,
}

/// Without a fix taken into the filter for this long its output is stale, s: two SEAM GPS
/// windows (`gps_policy.period_s` = 900 s), so one missed window is not yet stale.
pub const STALE_AFTER_S: f64 = 1_800.0;

/// The step's result.
#[derive(Clone, Debug, PartialEq)]
pub struct OrbitStep {
    /// A new output, if one was made in this step.
    pub output: Option<OrbitOutput>,
    /// NIS of the fix used in this step (6 dof).
    pub nis: Option<f64>,
    /// Pre-fit position residual of the fix used in this step: the fix position minus the
    /// filter's position predicted to the fix time, GCRF, m (the position rows of the
    /// innovation `z - h(x_pred)` of the update, `ukf::UpdateReport::innovation`).
    pub innovation_position_m: Option<Vector3<f64>>,
    /// Receiver power from now to the next step.
    pub power_on: bool,
    /// A fix was taken into the filter within [`STALE_AFTER_S`].
    pub fresh: bool,
    /// Why the step was refused, if it was: the filter or the scheduler failed. The filter is
    /// left as it was, no output is made, and the receiver is powered so that fixes can bring
    /// the estimate back.
    pub refused: Option<MissionError>,
    /// The step's time was not after the stage's last step: it had been done already (a warm
    /// restart from the checkpoint made after it), so nothing was done again; `power_on` is
    /// the scheduler's current command.
    pub repeated: bool,
}

impl OrbitStage {
    /// The stage for `scenario`, starting at `epoch`.
    ///
    /// # Errors
    /// [`MissionError::InvalidField`] for a bad force list, [`MissionError::Orbit`] if the
    /// scheduler refuses the scenario's policy.
    pub fn new(scenario: &Scenario, epoch: Epoch) -> Result<Self, MissionError> {
        let config = orbit_config(scenario)?;
        let scheduler_config = scheduler_config(scenario);
        Ok(Self {
            config,
            filter: None,
            scheduler: GpsScheduler::new(scheduler_config, epoch).map_err(|error| {
                MissionError::Orbit {
                    stage: "gps_policy",
                    error,
                }
            })?,
            scheduler_config,
            covariance_policy: matches!(
                scheduler_config.policy,
                PowerPolicy::CovarianceDriven { .. }
            ),
            last_output: None,
            fixes: FixCounts::default(),
            min_fix_spacing_s: scenario.filter.orbit.min_fix_spacing_s,
            last_fix_taken: None,
            last_step: None,
            steps_refused: 0,
            stale_steps: 0,
        })
    }

    /// The state a warm restart needs, after a step: [`OrbitStage::resume`] on a stage of the
    /// same scenario continues from it to the bit.
    pub fn checkpoint(&self) -> OrbitStageState {
        let scheduler = self.scheduler.state();
        OrbitStageState {
            t: self.last_step.unwrap_or(scheduler.start),
            stepped: self.last_step.is_some(),
            filter: self.filter.as_ref().map(|f| OrbitFilterState {
                epoch: f.epoch(),
                x: *f.state(),
                p: *f.covariance(),
            }),
            scheduler,
            last_output: self.last_output,
            fixes: self.fixes,
            last_fix_taken: self.last_fix_taken,
            steps_refused: self.steps_refused,
            stale_steps: self.stale_steps,
        }
    }

    /// Continues from `state` (a warm restart) if it passes its checks at the restart's first
    /// step `now`: at most the filter's `max_time_jump_s` old, not from the future, every
    /// covariance symmetric positive definite, a plausible filter state and a scheduler state
    /// that the scenario's scheduler can be in. The scheduler resumes its duty accounting;
    /// the next [`OrbitStage::step`] propagates the filter to its time. Returns the
    /// checkpoint's age, s.
    ///
    /// # Errors
    /// The [`Refusal`]; the stage is left as it was.
    pub fn resume(&mut self, state: &OrbitStageState, now: Epoch) -> Result<f64, Refusal> {
        let age = checkpoint::age_s(state.t, now, self.config.max_time_jump_s)?;
        let filter = match &state.filter {
            Some(f) => {
                checkpoint::positive_definite(&f.p, "orbit filter")?;
                Some(OrbitUkf::resume(&self.config, f.epoch, &f.x, &f.p).map_err(Refusal::Orbit)?)
            }
            None => None,
        };
        if let Some(output) = &state.last_output {
            checkpoint::positive_definite(&output.covariance, "orbit output")?;
        }
        let scheduler = GpsScheduler::resume(self.scheduler_config, &state.scheduler)
            .map_err(Refusal::Orbit)?;
        self.filter = filter;
        self.scheduler = scheduler;
        self.last_output = state.last_output;
        self.fixes = state.fixes;
        self.last_fix_taken = state.last_fix_taken;
        self.last_step = state.stepped.then_some(state.t);
        self.steps_refused = state.steps_refused;
        self.stale_steps = state.stale_steps;
        Ok(age)
    }

    /// The scheduler's duty figures so far.
    pub fn duty(&self) -> orbit_ukf::DutyReport {
        self.scheduler.report()
    }

    /// Counts of the fixes so far.
    pub fn fixes(&self) -> FixCounts {
        self.fixes
    }

    /// The latest output (`None` before the first fix): what the bus service publishes, and
    /// what its consumers extrapolate with [`OrbitOutput::extrapolate`].
    pub fn last_output(&self) -> Option<&OrbitOutput> {
        self.last_output.as_ref()
    }

    /// GPS time tag of the last fix taken into the filter (used, gated or refused; not the
    /// skipped ones), as an epoch.
    pub fn last_fix_taken(&self) -> Option<Epoch> {
        self.last_fix_taken
    }

    /// The fix if the filter is to take it at the step time `t`: none tagged more than
    /// [`FIX_AHEAD_TOLERANCE_S`] after `t` (refused and counted: a fix is latched before the
    /// step that delivers it, and one tagged ahead would move the filter into the future and
    /// wedge the stage until the clock caught up, found by the fuzzed-input tests), none
    /// closer than `min_fix_spacing_s` to the last fix taken (by GPS time tag; see the module
    /// documentation).
    fn spaced<'a>(
        &mut self,
        t: Epoch,
        fix: Option<&'a GpsMeasurement>,
    ) -> Option<&'a GpsMeasurement> {
        let fix = fix?;
        let tag = Epoch::from_gps_seconds(fix.gps_time_s);
        if !(tag.seconds_since(t) <= FIX_AHEAD_TOLERANCE_S) {
            self.fixes.refused += 1;
            return None;
        }
        if let Some(last) = self.last_fix_taken
            && tag.seconds_since(last) < self.min_fix_spacing_s
        {
            self.fixes.skipped += 1;
            return None;
        }
        self.last_fix_taken = Some(tag);
        Some(fix)
    }

    /// One step at `t`: the fix (if any, and if spaced enough from the last one taken) into
    /// the filter, an output if one is due, and the power command from `t` to the next step.
    /// A step never fails: a refusal is reported in [`OrbitStep::refused`] and counted in
    /// [`OrbitStage::steps_refused`]. A step at or before the last step's time does nothing
    /// ([`OrbitStep::repeated`]).
    pub fn step(&mut self, t: Epoch, fix: Option<&GpsMeasurement>) -> OrbitStep {
        if self.last_step.is_some_and(|last| t <= last) {
            return OrbitStep {
                output: None,
                nis: None,
                innovation_position_m: None,
                power_on: self.scheduler.command() == PowerCommand::On,
                fresh: self
                    .last_fix_taken
                    .is_some_and(|f| t.seconds_since(f) <= STALE_AFTER_S),
                refused: None,
                repeated: true,
            };
        }
        self.last_step = Some(t);
        let mut step = match self.try_step(t, fix) {
            Ok(step) => step,
            Err(error) => {
                self.steps_refused += 1;
                OrbitStep {
                    output: None,
                    nis: None,
                    innovation_position_m: None,
                    power_on: true,
                    fresh: false,
                    refused: Some(error),
                    repeated: false,
                }
            }
        };
        step.fresh = self
            .last_fix_taken
            .is_some_and(|f| t.seconds_since(f) <= STALE_AFTER_S);
        self.stale_steps += u64::from(!step.fresh);
        step
    }

    /// Steps whose output would be stale (no fix taken within [`STALE_AFTER_S`]) since start.
    pub fn stale_steps(&self) -> u64 {
        self.stale_steps
    }

    /// Steps refused since start.
    pub fn steps_refused(&self) -> u64 {
        self.steps_refused
    }

    fn try_step(
        &mut self,
        t: Epoch,
        fix: Option<&GpsMeasurement>,
    ) -> Result<OrbitStep, MissionError> {
        let mut nis = None;
        let mut innovation_position_m = None;
        let fix = self.spaced(t, fix);
        if let Some(fix) = fix {
            match self.filter.as_mut() {
                None => match OrbitUkf::from_first_fix(&self.config, fix, FIRST_FIX_INFLATION) {
                    Ok(filter) => {
                        self.filter = Some(filter);
                        self.fixes.used += 1;
                    }
                    Err(_) => self.fixes.refused += 1,
                },
                Some(filter) => match filter.update_gps(fix) {
                    Ok(report) => {
                        nis = Some(report.nis);
                        innovation_position_m =
                            Some(report.innovation.fixed_rows::<3>(0).into_owned());
                        self.fixes.used += 1;
                    }
                    Err(OrbitError::Gated { .. }) => self.fixes.gated += 1,
                    Err(_) => self.fixes.refused += 1,
                },
            }
        }
        let due = self
            .last_output
            .is_none_or(|o| fix.is_some() || t.seconds_since(o.t) >= OUTPUT_INTERVAL_S - 1e-9);
        let mut output = None;
        if let Some(filter) = self.filter.as_mut()
            && due
        {
            filter.predict_to(t).map_err(|error| MissionError::Orbit {
                stage: "orbit filter prediction",
                error,
            })?;
            let x = filter.state();
            let o = OrbitOutput {
                t,
                r_eci_m: x.fixed_rows::<3>(0).into_owned(),
                v_eci_m_s: x.fixed_rows::<3>(3).into_owned(),
                covariance: *filter.covariance(),
            };
            self.last_output = Some(o);
            output = Some(o);
        }
        let sigma = if self.covariance_policy && t >= self.scheduler.next_event() {
            Some(match &self.filter {
                // No estimate yet: as uncertain as can be, so the receiver is powered.
                None => f64::MAX,
                Some(filter) => {
                    let ahead = t.plus_seconds(self.scheduler.lookahead_s());
                    let (_, p) =
                        filter
                            .estimate_at(ahead)
                            .map_err(|error| MissionError::Orbit {
                                stage: "orbit prediction for the GPS scheduler",
                                error,
                            })?;
                    position_sigma_3d_m(&p)
                }
            })
        } else {
            None
        };
        let command = self
            .scheduler
            .step(t, sigma)
            .map_err(|error| MissionError::Orbit {
                stage: "GPS scheduler",
                error,
            })?;
        Ok(OrbitStep {
            output,
            nis,
            innovation_position_m,
            power_on: command == PowerCommand::On,
            fresh: false,
            refused: None,
            repeated: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use astro::frames::state_gcrf_to_itrf;

    /// The step reports the used fix's pre-fit residual as the fix position minus the
    /// filter's own prediction to the fix time, in GCRF: a second fix placed at the predicted
    /// state plus a known GCRF offset gives that offset back. The 1e-6 m tolerance covers the
    /// GCRF -> ITRF -> GCRF round trip of a 7000 km vector (1e-15 relative rounding per
    /// rotation, 7e-9 m) with a wide margin; a sign error or a residual left in ITRF (axes
    /// rotated by the Earth angle) would be metres off.
    #[test]
    fn step_reports_the_pre_fit_position_residual_in_gcrf() {
        let scenario = Scenario::default_seam().expect("built-in scenario");
        let epoch = scenario.epoch().expect("epoch");
        let eop = scenario.earth_orientation();
        let mut stage = OrbitStage::new(&scenario, epoch).expect("stage");
        let fix_at = |t: Epoch, r_gcrf: &Vector3<f64>, v_gcrf: &Vector3<f64>| {
            let (r_ecef_m, v_ecef_m_s) = state_gcrf_to_itrf(t, &eop, r_gcrf, v_gcrf);
            GpsMeasurement {
                gps_time_s: t.gps_seconds(),
                r_ecef_m,
                v_ecef_m_s,
            }
        };
        let t0 = epoch.plus_seconds(100.0);
        let first = fix_at(
            t0,
            &Vector3::new(6_978_137.0, 0.0, 0.0),
            &Vector3::new(0.0, -1_000.0, 7_490.0),
        );
        let step = stage.step(t0, Some(&first));
        // The first fix initialises the filter: no update, so no residual.
        assert_eq!((step.nis, step.innovation_position_m), (None, None));
        // Beyond the scenario's fix spacing, so the stage takes the second fix.
        let t1 = t0.plus_seconds(scenario.filter.orbit.min_fix_spacing_s + 1.0);
        let (predicted, _) = stage
            .filter
            .as_ref()
            .expect("initialised")
            .estimate_at(t1)
            .expect("prediction");
        let offset = Vector3::new(3.0, -4.0, 12.0);
        let second = fix_at(
            t1,
            &(predicted.fixed_rows::<3>(0) + offset),
            &predicted.fixed_rows::<3>(3).into_owned(),
        );
        let step = stage.step(t1, Some(&second));
        assert!(step.nis.is_some(), "the second fix is used");
        let residual = step
            .innovation_position_m
            .expect("residual of the used fix");
        assert!((residual - offset).norm() < 1e-6, "residual {residual:?}");
        // A step without a fix has no residual.
        let step = stage.step(t1.plus_seconds(1.0), None);
        assert_eq!(step.innovation_position_m, None);
    }
}
