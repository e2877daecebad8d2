//! The orbit stage of the engine: `orbit-ukf`'s filter on the GPS fixes and its GPS power
//! scheduler, configured from the scenario's `[filter.orbit]` and `[gps_policy]`.
//!
//! The filter starts from the first fix (covariance: the fix's own, inflated by
//! [`FIRST_FIX_INFLATION`]), takes every later fix (prediction to its time tag and update), and
//! outputs its estimate at each fix and otherwise every [`OUTPUT_INTERVAL_S`]; consumers between
//! outputs extrapolate it with [`OrbitOutput::extrapolate`] (the attitude filter's reference
//! vectors, the evaluation). This bounds the cost to one 13-point propagation per output.

use astro::forces::parse_force_list;
use astro::time::Epoch;
use nalgebra::{Matrix6, Vector3};
use orbit_ukf::{
    GpsMeasurement, GpsScheduler, OrbitError, OrbitUkf, OrbitUkfConfig, PowerCommand, PowerPolicy,
    ReceiverConfig, SchedulerConfig, position_sigma_3d_m,
};
use sim::Scenario;
use sim::scenario::GpsPolicyMode;

/// Earth's gravitational parameter of the extrapolation, m^3/s^2 (EGM96).
const GM_EARTH: f64 = 3.986_004_415e14;
/// Interval between orbit outputs without a fix, s.
pub const OUTPUT_INTERVAL_S: f64 = 10.0;
/// Inflation of the first fix's covariance for the initial filter covariance: the first fix is
/// as good as any, the factor only keeps the next fixes from being over-weighted.
pub const FIRST_FIX_INFLATION: f64 = 10.0;
/// Interval between the covariance-driven scheduler's decisions while the receiver is off, s.
const DECISION_INTERVAL_S: f64 = 60.0;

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
    /// Position and velocity at `t` by a second-order two-body Taylor step from the output:
    /// the error over the 10 s between outputs is the neglected J2 and jerk terms, below 1 m.
    pub fn extrapolate(&self, t: Epoch) -> (Vector3<f64>, Vector3<f64>) {
        let dt = t.seconds_since(self.t);
        let r = self.r_eci_m;
        let a = r * (-GM_EARTH / r.norm().powi(3));
        (
            r + self.v_eci_m_s * dt + a * (0.5 * dt * dt),
            self.v_eci_m_s + a * dt,
        )
    }
}

/// The orbit filter configuration of a scenario: its `[filter.orbit]` tuning, the force list
/// with the spacecraft's mass, areas, Cd and Cr, and the scenario's Earth orientation; the rest
/// from [`OrbitUkfConfig::seam`].
///
/// # Errors
/// A message if the force list does not parse.
pub fn orbit_config(scenario: &Scenario) -> Result<OrbitUkfConfig, String> {
    let f = &scenario.filter.orbit;
    let sc = &scenario.spacecraft;
    let mut forces =
        parse_force_list(&f.force_model).map_err(|e| format!("filter.orbit.force_model: {e:?}"))?;
    forces.mass_kg = sc.mass_kg;
    if let Some(drag) = forces.drag.as_mut() {
        drag.cd = sc.cd;
        drag.area_m2 = sc.drag_area_m2;
    }
    if let Some(srp) = forces.srp.as_mut() {
        srp.cr = sc.cr;
        srp.area_m2 = sc.srp_area_m2;
    }
    let eop = scenario.earth_orientation();
    forces.eop = eop;
    // The integrator, the time-jump limit and the fix plausibility bounds are orbit-ukf's
    // documented SEAM defaults; the tuning is the scenario's.
    Ok(OrbitUkfConfig {
        forces,
        max_step_s: f.step_s,
        process_noise_psd_m2_s3: f.q_accel_m2_s3,
        gps_sigma_position_m: f.r_position_m,
        gps_sigma_velocity_m_s: f.r_velocity_m_s,
        gate_probability: f.gate_probability,
        ..OrbitUkfConfig::seam(eop)
    })
}

/// The GPS scheduler configuration of a scenario: the window is the worst-case time to first
/// fix plus as many fix intervals as fit in `on_duration_s`.
pub fn scheduler_config(scenario: &Scenario) -> SchedulerConfig {
    let gps = &scenario.sensors.gps;
    let policy = &scenario.gps_policy;
    let fixes = ((policy.on_duration_s - gps.ttff_max_s) / gps.period_s)
        .floor()
        .max(1.0) as u32;
    SchedulerConfig {
        receiver: ReceiverConfig {
            power_w: policy.receiver_power_w,
            ttff_s: gps.ttff_max_s,
            fix_interval_s: gps.period_s,
        },
        policy: match policy.mode {
            GpsPolicyMode::FixedInterval => PowerPolicy::FixedInterval {
                period_s: policy.period_s,
                fixes_per_window: fixes,
            },
            GpsPolicyMode::Covariance => PowerPolicy::CovarianceDriven {
                sigma_threshold_m: policy.sigma_threshold_m,
                fixes_per_window: fixes,
                decision_interval_s: DECISION_INTERVAL_S,
            },
        },
        duty_budget: policy.max_duty_cycle,
        orbit_period_s: super::orbital_period_s(scenario),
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
}

/// The orbit stage (see the module documentation).
#[derive(Debug)]
pub struct OrbitStage {
    config: OrbitUkfConfig,
    filter: Option<OrbitUkf>,
    scheduler: GpsScheduler,
    covariance_policy: bool,
    last_output: Option<OrbitOutput>,
    fixes: FixCounts,
}

/// The step's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitStep {
    /// A new output, if one was made in this step.
    pub output: Option<OrbitOutput>,
    /// NIS of the fix used in this step (6 dof).
    pub nis: Option<f64>,
    /// Receiver power from now to the next step.
    pub power_on: bool,
}

impl OrbitStage {
    /// The stage for `scenario`, starting at `epoch`.
    ///
    /// # Errors
    /// A message if the filter or the scheduler refuses the scenario.
    pub fn new(scenario: &Scenario, epoch: Epoch) -> Result<Self, String> {
        let config = orbit_config(scenario)?;
        let scheduler_config = scheduler_config(scenario);
        Ok(Self {
            config,
            filter: None,
            scheduler: GpsScheduler::new(scheduler_config, epoch)
                .map_err(|e| format!("gps_policy: {e:?}"))?,
            covariance_policy: matches!(
                scheduler_config.policy,
                PowerPolicy::CovarianceDriven { .. }
            ),
            last_output: None,
            fixes: FixCounts::default(),
        })
    }

    /// The scheduler's duty figures so far.
    pub fn duty(&self) -> orbit_ukf::DutyReport {
        self.scheduler.report()
    }

    /// Counts of the fixes so far.
    pub fn fixes(&self) -> FixCounts {
        self.fixes
    }

    /// The latest output.
    pub fn last_output(&self) -> Option<&OrbitOutput> {
        self.last_output.as_ref()
    }

    /// One step at `t`: the fix (if any) into the filter, an output if one is due, and the
    /// power command from `t` to the next step.
    ///
    /// # Errors
    /// A message if the filter cannot propagate or the scheduler refuses its input.
    pub fn step(&mut self, t: Epoch, fix: Option<&GpsMeasurement>) -> Result<OrbitStep, String> {
        let mut nis = None;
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
            filter
                .predict_to(t)
                .map_err(|e| format!("orbit filter at {}: {e:?}", t.to_utc_iso()))?;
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
                    let (_, p) = filter
                        .estimate_at(ahead)
                        .map_err(|e| format!("orbit prediction for the scheduler: {e:?}"))?;
                    position_sigma_3d_m(&p)
                }
            })
        } else {
            None
        };
        let command = self
            .scheduler
            .step(t, sigma)
            .map_err(|e| format!("GPS scheduler: {e:?}"))?;
        Ok(OrbitStep {
            output,
            nis,
            power_on: command == PowerCommand::On,
        })
    }
}
