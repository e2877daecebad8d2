//! The one error type of the sim crate.

use core::fmt;

use astro::AstroError;
use mission::MissionError;

/// Why the simulator refused a scenario, an input or a step.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The scenario was refused (syntax, a field out of range, or not found); see
    /// [`MissionError`].
    Scenario(MissionError),
    /// A scenario value passed the scenario's own checks but the simulator cannot use it (a
    /// singular inertia); `field` is the dotted TOML path and `reason` says what is needed.
    InvalidField {
        /// Dotted TOML path of the offending value.
        field: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// A time argument went backwards: the world only moves forward.
    TimeWentBackwards {
        /// Current world time, seconds since the scenario epoch.
        now_s: f64,
        /// Requested time, seconds since the scenario epoch.
        requested_s: f64,
    },
    /// More sensor samples fell due inside one `World::step` than its output buffer holds;
    /// step in smaller increments.
    TooManySamples {
        /// Capacity of the step output buffer.
        capacity: usize,
    },
    /// A truth state became non-finite (NaN or infinite); names the quantity.
    NonFinite(&'static str),
    /// An environment model (astro crate) refused its input.
    Astro(AstroError),
    /// An internal invariant of the simulator failed (a bug, reported rather than panicking).
    Internal(&'static str),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Scenario(e) => write!(f, "{e}"),
            Self::InvalidField { field, reason } => write!(f, "{field}: {reason}"),
            Self::TimeWentBackwards { now_s, requested_s } => write!(
                f,
                "time went backwards: world is at {now_s} s, asked for {requested_s} s"
            ),
            Self::TooManySamples { capacity } => write!(
                f,
                "more than {capacity} sensor samples fell due in one step: step more often"
            ),
            Self::NonFinite(what) => write!(f, "{what}: became non-finite"),
            Self::Astro(e) => write!(f, "environment model: {e}"),
            Self::Internal(what) => write!(f, "internal error: {what}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<AstroError> for SimError {
    fn from(e: AstroError) -> Self {
        Self::Astro(e)
    }
}

impl From<MissionError> for SimError {
    fn from(e: MissionError) -> Self {
        Self::Scenario(e)
    }
}
