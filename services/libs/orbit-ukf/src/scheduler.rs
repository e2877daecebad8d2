//! GPS power-duty scheduler: a pure state machine that decides when the receiver is powered.
//!
//! The thesis (section 3.2.2) runs the NovAtel OEM615 at about 10 % duty for the power budget
//! and finds that a fix every 15 min or less keeps the position error below 1 km. Two policies:
//!
//! - [`PowerPolicy::FixedInterval`]: a window every `period_s`, long enough for the
//!   time-to-first-fix plus the wanted fixes (`window = ttff_s + fixes_per_window * fix_interval_s`);
//!   refused at construction if `window / period_s` exceeds the duty budget.
//! - [`PowerPolicy::CovarianceDriven`]: at every decision tick, power on if the predicted 3D
//!   position sigma at `t + lookahead_s()` exceeds the threshold, where the look-ahead covers
//!   the wait for the next tick plus a whole window (the fixes arrive only after the TTFF).
//!
//! Both are held to the duty budget by a token bucket (Tanenbaum, "Computer Networks", 5.4):
//! on-time credit accrues at `duty_budget` seconds per second up to one window and a window
//! starts only when a whole window of credit is available, so over any interval of length `T`
//! the receiver is on at most `window + duty_budget * T`.
//!
//! Time is an argument (no clock); the caller drives [`GpsScheduler::step`] at least at every
//! [`GpsScheduler::next_event`] so that windows end exactly on time.

use crate::OrbitError;
use astro::time::Epoch;

/// The receiver's power and acquisition figures (configuration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReceiverConfig {
    /// Electrical power when on (W); OEM615 datasheet: about 1 W.
    pub power_w: f64,
    /// Time to first fix after power-on (s); docs/reference.md section 5: hot about 35 s.
    pub ttff_s: f64,
    /// Interval between fixes once locked (s), typically 1 s.
    pub fix_interval_s: f64,
}

/// When to power the receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PowerPolicy {
    /// Policy (a): a window every `period_s` seconds.
    FixedInterval {
        /// Window repetition period (s), e.g. 900 s.
        period_s: f64,
        /// Fixes wanted per window after the TTFF.
        fixes_per_window: u32,
    },
    /// Policy (b): power on when the predicted 3D position sigma would exceed the threshold.
    CovarianceDriven {
        /// 3D position standard deviation that must not be exceeded (m).
        sigma_threshold_m: f64,
        /// Fixes wanted per window after the TTFF.
        fixes_per_window: u32,
        /// Interval between decisions while off (s), e.g. 60 s.
        decision_interval_s: f64,
    },
}

/// Scheduler configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SchedulerConfig {
    /// Receiver figures.
    pub receiver: ReceiverConfig,
    /// Policy.
    pub policy: PowerPolicy,
    /// Largest long-run fraction of time the receiver may be on (thesis: about 0.10).
    pub duty_budget: f64,
    /// Orbit period used for the energy-per-orbit figure (s); 5802 s at 600 km.
    pub orbit_period_s: f64,
}

/// The power command for the interval from the current call to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PowerCommand {
    /// Receiver powered.
    On,
    /// Receiver unpowered.
    Off,
}

/// Duty figures since the scheduler started.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DutyReport {
    /// Time elapsed since construction (s).
    pub elapsed_s: f64,
    /// Time the receiver was commanded on (s).
    pub on_time_s: f64,
    /// `on_time_s / elapsed_s` (0 before any time has elapsed).
    pub duty_cycle: f64,
    /// Mean receiver energy per orbit, `duty * power_w * orbit_period_s / 3600` (W h).
    pub energy_per_orbit_wh: f64,
    /// Number of windows started.
    pub windows: u64,
}

/// Everything the scheduler's future depends on besides its configuration: what a warm
/// restart carries over (a checkpoint), so the duty accounting and the window timing resume
/// where they were. Times are epochs, durations seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SchedulerState {
    /// Time of construction (the duty figures count from it).
    pub start: Epoch,
    /// Time of the last [`GpsScheduler::step`].
    pub last: Epoch,
    /// Start of the current window, while the receiver is on.
    pub on_since: Option<Epoch>,
    /// Policy (a): start of the next window; policy (b): time of the next decision.
    pub next_decision: Epoch,
    /// On-time credit of the token bucket (s, 0 to one window).
    pub credit_s: f64,
    /// Time the receiver was commanded on since `start` (s).
    pub on_time_s: f64,
    /// Windows started since `start`.
    pub windows: u64,
}

/// The scheduler state machine. Allocation-free; every method is O(1).
#[derive(Clone, Debug)]
pub struct GpsScheduler {
    config: SchedulerConfig,
    window_s: f64,
    start: Epoch,
    last: Epoch,
    /// Start of the current window while on.
    on_since: Option<Epoch>,
    /// Policy (a): start of the next window; policy (b): time of the next decision.
    next_decision: Epoch,
    credit_s: f64,
    on_time_s: f64,
    windows: u64,
}

fn positive_finite(value: f64, field: &'static str) -> Result<f64, OrbitError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(OrbitError::InvalidConfig { field })
    }
}

/// The first of the slots `start + k period` (k = 1, 2, ...) strictly after `t >= start`, in
/// O(1) and exact integer nanoseconds: `k = floor((t - start) / period) + 1` with the period
/// rounded to whole nanoseconds, as stepping slot by slot with `Epoch::plus_seconds` would
/// (saturating at the end of the `Epoch` range).
fn first_slot_after(start: Epoch, period_s: f64, t: Epoch) -> Epoch {
    let period_ns = ((period_s * 1e9).round() as i128).max(1);
    let start_ns = i128::from(start.tai_ns());
    let k = (i128::from(t.tai_ns()) - start_ns).div_euclid(period_ns) + 1;
    Epoch::from_tai_ns(i64::try_from(start_ns + k * period_ns).unwrap_or(i64::MAX))
}

impl GpsScheduler {
    /// Validates `config` and starts at `t0` with the receiver off and a full window of credit
    /// (policy (a) opens its first window at `t0`). Errors: [`OrbitError::InvalidConfig`]
    /// naming the field, [`OrbitError::DutyBudgetExceeded`] if policy (a) cannot fit its
    /// window in the budget.
    pub fn new(config: SchedulerConfig, t0: Epoch) -> Result<Self, OrbitError> {
        positive_finite(config.receiver.power_w, "receiver.power_w")?;
        positive_finite(config.receiver.ttff_s, "receiver.ttff_s")?;
        positive_finite(config.receiver.fix_interval_s, "receiver.fix_interval_s")?;
        positive_finite(config.orbit_period_s, "orbit_period_s")?;
        if !(config.duty_budget > 0.0 && config.duty_budget <= 1.0) {
            return Err(OrbitError::InvalidConfig {
                field: "duty_budget",
            });
        }
        let fixes = match config.policy {
            PowerPolicy::FixedInterval {
                period_s,
                fixes_per_window,
            } => {
                positive_finite(period_s, "policy.period_s")?;
                fixes_per_window
            }
            PowerPolicy::CovarianceDriven {
                sigma_threshold_m,
                fixes_per_window,
                decision_interval_s,
            } => {
                positive_finite(sigma_threshold_m, "policy.sigma_threshold_m")?;
                positive_finite(decision_interval_s, "policy.decision_interval_s")?;
                fixes_per_window
            }
        };
        if fixes == 0 {
            return Err(OrbitError::InvalidConfig {
                field: "policy.fixes_per_window",
            });
        }
        let window_s = config.receiver.ttff_s + f64::from(fixes) * config.receiver.fix_interval_s;
        if let PowerPolicy::FixedInterval { period_s, .. } = config.policy {
            let duty = window_s / period_s;
            if duty > config.duty_budget {
                return Err(OrbitError::DutyBudgetExceeded {
                    duty,
                    budget: config.duty_budget,
                });
            }
        }
        Ok(Self {
            config,
            window_s,
            start: t0,
            last: t0,
            on_since: None,
            next_decision: t0,
            credit_s: window_s,
            on_time_s: 0.0,
            windows: 0,
        })
    }

    /// The state a warm restart needs ([`GpsScheduler::resume`] continues from it exactly).
    pub fn state(&self) -> SchedulerState {
        SchedulerState {
            start: self.start,
            last: self.last,
            on_since: self.on_since,
            next_decision: self.next_decision,
            credit_s: self.credit_s,
            on_time_s: self.on_time_s,
            windows: self.windows,
        }
    }

    /// A scheduler with `config` (validated as by [`GpsScheduler::new`]) continuing from
    /// `state`: the same commands, duty figures and window times as the scheduler that made
    /// `state` would give from then on. Errors: the configuration's, or
    /// [`OrbitError::InvalidState`] naming the first field that no scheduler of this
    /// configuration can have (times out of order, a credit outside `0..=window`, an on-time
    /// longer than the time elapsed, non-finite numbers).
    pub fn resume(config: SchedulerConfig, state: &SchedulerState) -> Result<Self, OrbitError> {
        let mut scheduler = Self::new(config, state.start)?;
        let invalid = |what| Err(OrbitError::InvalidState { what });
        let elapsed_s = state.last.seconds_since(state.start);
        if elapsed_s < 0.0 {
            return invalid("scheduler last step before its start");
        }
        if let Some(since) = state.on_since
            && !(since >= state.start && since <= state.last)
        {
            return invalid("scheduler window start outside its life");
        }
        if state.next_decision < state.start {
            return invalid("scheduler next decision before its start");
        }
        if !(state.credit_s >= 0.0 && state.credit_s <= scheduler.window_s) {
            return invalid("scheduler credit outside 0..=window");
        }
        // On-time is a sum of the same differences as `elapsed_s`: allow its rounding.
        if !(state.on_time_s >= 0.0 && state.on_time_s <= elapsed_s + 1e-6) {
            return invalid("scheduler on-time outside 0..=elapsed");
        }
        scheduler.last = state.last;
        scheduler.on_since = state.on_since;
        scheduler.next_decision = state.next_decision;
        scheduler.credit_s = state.credit_s;
        scheduler.on_time_s = state.on_time_s;
        scheduler.windows = state.windows;
        Ok(scheduler)
    }

    /// Length of one on-window, `ttff_s + fixes_per_window * fix_interval_s` (s).
    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// How far ahead of the current time policy (b) needs the predicted position sigma (s):
    /// one decision interval plus one window. 0 for policy (a), which ignores the sigma.
    pub fn lookahead_s(&self) -> f64 {
        match self.config.policy {
            PowerPolicy::FixedInterval { .. } => 0.0,
            PowerPolicy::CovarianceDriven {
                decision_interval_s,
                ..
            } => decision_interval_s + self.window_s,
        }
    }

    /// The next time at which the command may change: the end of the current window, or the
    /// next window start (a) / decision tick (b).
    pub fn next_event(&self) -> Epoch {
        match self.on_since {
            Some(since) => since.plus_seconds(self.window_s),
            None => self.next_decision,
        }
    }

    /// Current command (the one returned by the last [`GpsScheduler::step`]).
    pub fn command(&self) -> PowerCommand {
        if self.on_since.is_some() {
            PowerCommand::On
        } else {
            PowerCommand::Off
        }
    }

    /// Advances to `t` and returns the command from `t` until the next call.
    /// `predicted_sigma_m` is the predicted 3D position sigma at `t + lookahead_s()` (m); policy
    /// (b) needs it at its decision ticks, policy (a) ignores it. Errors (state unchanged):
    /// [`OrbitError::TimeBackwards`]; [`OrbitError::NonFiniteInput`] for a NaN/negative sigma
    /// when policy (b) needs it; [`OrbitError::MissingPrediction`] when it needs it and got `None`.
    pub fn step(
        &mut self,
        t: Epoch,
        predicted_sigma_m: Option<f64>,
    ) -> Result<PowerCommand, OrbitError> {
        if t < self.last {
            return Err(OrbitError::TimeBackwards {
                dt_s: t.seconds_since(self.last),
            });
        }
        let window_over = self
            .on_since
            .is_none_or(|since| t >= since.plus_seconds(self.window_s));
        if let PowerPolicy::CovarianceDriven { .. } = self.config.policy
            && window_over
            && t >= self.next_decision
        {
            match predicted_sigma_m {
                None => return Err(OrbitError::MissingPrediction),
                Some(sigma) if !(sigma.is_finite() && sigma >= 0.0) => {
                    return Err(OrbitError::NonFiniteInput {
                        what: "predicted sigma",
                    });
                }
                Some(_) => {}
            }
        }
        if let Some(since) = self.on_since {
            let window_end = since.plus_seconds(self.window_s);
            if t >= window_end {
                self.on_time_s += window_end.seconds_since(self.last.max(since));
                self.on_since = None;
            } else {
                self.on_time_s += t.seconds_since(self.last);
            }
        }
        // Credit accrues at the budget rate, capped at one window.
        self.credit_s = (self.credit_s + self.config.duty_budget * t.seconds_since(self.last))
            .min(self.window_s);
        self.last = t;
        if self.on_since.is_none() && t >= self.next_decision {
            let wanted = match self.config.policy {
                PowerPolicy::FixedInterval { period_s, .. } => {
                    // Windows at t0 + k period; the next slot after t is computed directly,
                    // however many periods the caller skipped.
                    self.next_decision = first_slot_after(self.start, period_s, t);
                    true
                }
                PowerPolicy::CovarianceDriven {
                    sigma_threshold_m,
                    decision_interval_s,
                    ..
                } => {
                    self.next_decision = t.plus_seconds(decision_interval_s);
                    // Validated above: Some, finite and non-negative.
                    predicted_sigma_m.is_some_and(|sigma| sigma > sigma_threshold_m)
                }
            };
            // Credit is compared with a tolerance of 1 us of on-time for rounding of epochs.
            if wanted && self.credit_s >= self.window_s - 1e-6 {
                self.credit_s -= self.window_s;
                self.on_since = Some(t);
                self.windows += 1;
            }
        }
        Ok(self.command())
    }

    /// Duty figures up to the last call.
    pub fn report(&self) -> DutyReport {
        let elapsed_s = self.last.seconds_since(self.start);
        let duty_cycle = if elapsed_s > 0.0 {
            self.on_time_s / elapsed_s
        } else {
            0.0
        };
        DutyReport {
            elapsed_s,
            on_time_s: self.on_time_s,
            duty_cycle,
            energy_per_orbit_wh: duty_cycle
                * self.config.receiver.power_w
                * self.config.orbit_period_s
                / 3600.0,
            windows: self.windows,
        }
    }
}
