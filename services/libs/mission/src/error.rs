//! The one error type of the mission crate.

use astro::AstroError;
use attitude_ukf::AttitudeError;
use orbit_ukf::OrbitError;
use prefilter::PrefilterError;

/// Why a scenario was refused, or what a stage could not do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// The scenario text is not valid TOML or does not match the schema (unknown field, wrong
    /// type, missing field); the message is the TOML parser's and names the place.
    #[error("scenario: {0}")]
    ScenarioSyntax(String),
    /// A scenario value is out of its allowed range; `field` is the dotted TOML path
    /// (e.g. `orbit.altitude_km`) and `reason` says what is allowed.
    #[error("{field}: {reason}")]
    InvalidField {
        /// Dotted TOML path of the offending value.
        field: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// `Scenario::load` found neither a compiled-in scenario of that name nor a readable file.
    #[error("scenario {0:?}: neither a compiled-in scenario name nor a readable file")]
    UnknownScenario(String),
    /// The prefilter refused the scenario's sensor figures.
    #[error("prefilter: {0}")]
    Prefilter(#[from] PrefilterError),
    /// The attitude filter or its reference models refused a configuration, a measurement or
    /// a time; `stage` names the call.
    #[error("{stage}: {error}")]
    Attitude {
        /// What was being done (e.g. `attitude step`).
        stage: &'static str,
        /// The attitude-ukf error.
        error: AttitudeError,
    },
    /// The orbit filter or the GPS scheduler refused a configuration, a fix or a time;
    /// `stage` names the call.
    #[error("{stage}: {error}")]
    Orbit {
        /// What was being done (e.g. `orbit filter prediction`).
        stage: &'static str,
        /// The orbit-ukf error.
        error: OrbitError,
    },
    /// The orbit output extrapolation's integrator refused the state (non-finite numbers).
    #[error("orbit output extrapolation: {0}")]
    Extrapolation(AstroError),
    /// A star-tracker sample named a tracker that does not exist (0 frame, 1 boom).
    #[error("unknown star tracker index {0} (0 frame, 1 boom)")]
    UnknownStarTracker(u8),
}
