//! The one error type of the sim crate.

use core::fmt;

use astro::AstroError;

/// Why the simulator refused a scenario, an input or a step.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The scenario text is not valid TOML or does not match the schema (unknown field, wrong
    /// type, missing field); the message is the TOML parser's and names the place.
    ScenarioSyntax(String),
    /// A scenario value is out of its allowed range; `field` is the dotted TOML path
    /// (e.g. `orbit.altitude_km`) and `reason` says what is allowed.
    InvalidField {
        /// Dotted TOML path of the offending value.
        field: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// `Scenario::load` found neither a compiled-in scenario of that name nor a readable file.
    UnknownScenario(String),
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
            Self::ScenarioSyntax(msg) => write!(f, "scenario: {msg}"),
            Self::InvalidField { field, reason } => write!(f, "{field}: {reason}"),
            Self::UnknownScenario(name) => write!(
                f,
                "scenario {name:?}: neither a compiled-in scenario name nor a readable file"
            ),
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
