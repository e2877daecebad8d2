//! The one error enum of the orbit-ukf library.

use astro::AstroError;
use core::fmt;
use ukf::UkfError;

/// Everything the orbit filter and the GPS scheduler can refuse; each variant names it.
#[derive(Clone, Debug, PartialEq)]
pub enum OrbitError {
    /// A configuration field is out of range (the dotted field name).
    InvalidConfig {
        /// Field name, e.g. `"gps_sigma_position_m"`.
        field: &'static str,
    },
    /// An integration step, or the longest prediction it implies, is outside its bounds
    /// (`MIN_STEP_S`..=`MAX_STEP_S`, `MAX_STEPS_PER_PREDICTION` steps): a tiny step would
    /// make a prediction take hours.
    StepOutOfRange {
        /// Field name, `"max_step_s"` or `"max_time_jump_s"`.
        field: &'static str,
        /// The rejected value (s).
        value_s: f64,
        /// Smallest accepted value (s).
        min_s: f64,
        /// Largest accepted value (s).
        max_s: f64,
    },
    /// An input contains NaN or Inf (named); state unchanged.
    NonFiniteInput {
        /// Which input.
        what: &'static str,
    },
    /// A GPS position or velocity (or a restored state) outside the physically possible range
    /// for this orbit (radius or speed), rejected before the filter sees it.
    ImplausibleFix {
        /// Geocentric radius of the fix (m).
        radius_m: f64,
        /// Inertial speed of the fix (m/s).
        speed_m_s: f64,
    },
    /// A measurement or request is earlier than the filter epoch (s, negative).
    TimeBackwards {
        /// Requested time minus filter epoch (s).
        dt_s: f64,
    },
    /// A measurement or request is further ahead than the configured maximum.
    TimeJump {
        /// Requested time minus filter epoch (s).
        dt_s: f64,
        /// Configured maximum (s).
        max_s: f64,
    },
    /// The GPS fix failed the NIS gate (an outlier); state unchanged.
    Gated {
        /// Normalised innovation squared (dimensionless, 6 dof).
        nis: f64,
        /// Gate threshold.
        threshold: f64,
    },
    /// Policy (a) needs a larger duty cycle than the budget allows.
    DutyBudgetExceeded {
        /// Duty cycle the policy would use.
        duty: f64,
        /// Configured budget.
        budget: f64,
    },
    /// A state handed to a constructor (a checkpoint to resume from) that no filter or
    /// scheduler of this configuration can be in; nothing was built.
    InvalidState {
        /// What is wrong.
        what: &'static str,
    },
    /// Policy (b) needed the predicted position sigma at a decision tick and got none.
    MissingPrediction,
    /// The engine refused or rolled back a step.
    Ukf(UkfError),
    /// The astro models refused their input (force model construction or propagation).
    Astro(AstroError),
}

impl From<UkfError> for OrbitError {
    fn from(e: UkfError) -> Self {
        match e {
            UkfError::InnovationGated { nis, threshold } => OrbitError::Gated { nis, threshold },
            other => OrbitError::Ukf(other),
        }
    }
}

impl From<AstroError> for OrbitError {
    fn from(e: AstroError) -> Self {
        OrbitError::Astro(e)
    }
}

impl fmt::Display for OrbitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidConfig { field } => write!(f, "invalid configuration: {field}"),
            Self::StepOutOfRange {
                field,
                value_s,
                min_s,
                max_s,
            } => write!(f, "{field} = {value_s} s outside [{min_s}, {max_s}] s"),
            Self::NonFiniteInput { what } => write!(f, "non-finite {what} rejected"),
            Self::ImplausibleFix {
                radius_m,
                speed_m_s,
            } => {
                write!(
                    f,
                    "implausible GPS fix: radius {radius_m} m, speed {speed_m_s} m/s"
                )
            }
            Self::TimeBackwards { dt_s } => write!(f, "time goes backwards by {} s", -dt_s),
            Self::TimeJump { dt_s, max_s } => write!(f, "time jump of {dt_s} s exceeds {max_s} s"),
            Self::Gated { nis, threshold } => {
                write!(f, "GPS fix gated: NIS {nis:.1} > {threshold:.1}")
            }
            Self::DutyBudgetExceeded { duty, budget } => {
                write!(f, "GPS duty {duty:.4} exceeds the budget {budget:.4}")
            }
            Self::MissingPrediction => write!(f, "scheduler needs the predicted position sigma"),
            Self::InvalidState { what } => write!(f, "invalid state to resume from: {what}"),
            Self::Ukf(e) => write!(f, "filter: {e}"),
            Self::Astro(e) => write!(f, "astro: {e}"),
        }
    }
}

impl std::error::Error for OrbitError {}
