//! The one error type of the mission crate.

use core::fmt;

use astro::AstroError;
use orbit_ukf::OrbitError;

/// Why a scenario was refused, or why the orbit stage could not go on.
#[derive(Debug, Clone, PartialEq)]
pub enum MissionError {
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
    /// The orbit filter or the GPS scheduler refused a configuration, a fix or a time;
    /// `stage` names the call.
    Orbit {
        /// What was being done (e.g. `orbit filter prediction`).
        stage: &'static str,
        /// The orbit-ukf error.
        error: OrbitError,
    },
    /// The orbit output extrapolation's integrator refused the state (non-finite numbers).
    Extrapolation(AstroError),
}

impl fmt::Display for MissionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ScenarioSyntax(msg) => write!(f, "scenario: {msg}"),
            Self::InvalidField { field, reason } => write!(f, "{field}: {reason}"),
            Self::UnknownScenario(name) => write!(
                f,
                "scenario {name:?}: neither a compiled-in scenario name nor a readable file"
            ),
            Self::Orbit { stage, error } => write!(f, "{stage}: {error}"),
            Self::Extrapolation(e) => write!(f, "orbit output extrapolation: {e}"),
        }
    }
}

impl std::error::Error for MissionError {}
