//! The one error type of the attitude-ukf crate.

use core::fmt;

/// Why the attitude filter (or one of its models) refused an input or a step.
///
/// Every variant leaves the filter state unchanged: a rejected input is counted by the filter,
/// never propagated into the estimate.
#[derive(Debug, Clone, PartialEq)]
pub enum AttitudeError {
    /// An input was NaN or infinite; names the argument.
    NonFinite(&'static str),
    /// An input was finite but outside its physically plausible range; names it and the range.
    OutOfRange {
        /// Which input.
        what: &'static str,
        /// The offending value (a norm for vectors).
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// A configuration field is invalid; names the field and why.
    InvalidConfig {
        /// The field name as written in the TOML configuration.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Two observation vectors are too close to parallel to fix an attitude (TRIAD/QUEST).
    DegenerateGeometry {
        /// Angle between the two body vectors, degrees.
        separation_deg: f64,
        /// The configured minimum, degrees.
        min_deg: f64,
    },
    /// Initialisation needs a star-tracker quaternion or a sun + magnetometer pair.
    NoInitialisationData,
    /// A predict or update was asked of a filter that has not been initialised.
    NotInitialised,
    /// The requested time is earlier than the filter's time.
    TimeWentBackwards {
        /// Filter time, TAI ns since J2000.
        filter_tai_ns: i64,
        /// Requested time, TAI ns since J2000.
        requested_tai_ns: i64,
    },
    /// The requested time is further ahead than the configured maximum prediction interval.
    TimeJump {
        /// Requested interval, s.
        dt_s: f64,
        /// Configured maximum, s.
        max_s: f64,
    },
    /// A step produced a state outside the physically plausible range (a divergence, e.g. a
    /// body rate beyond `max_body_rate_rad_s` after an update on a non-Gaussian error); the
    /// step was rolled back to the last good state and counted.
    ImplausibleState {
        /// Which quantity, e.g. `"updated body rate (rad/s)"`.
        what: &'static str,
        /// Its value (a norm for vectors; NaN if not finite).
        value: f64,
        /// The largest accepted value.
        max: f64,
    },
    /// The unscented engine refused a step (covariance could not be factored or repaired,
    /// non-finite propagation, singular innovation covariance).
    Engine(ukf::UkfError),
    /// An environment model (Sun, IGRF, frames) refused its input.
    Astro(astro::AstroError),
}

impl fmt::Display for AttitudeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(what) => write!(f, "{what}: not a finite number"),
            Self::OutOfRange {
                what,
                value,
                min,
                max,
            } => {
                write!(f, "{what}: {value} is outside [{min}, {max}]")
            }
            Self::InvalidConfig { field, reason } => write!(f, "config field {field}: {reason}"),
            Self::DegenerateGeometry {
                separation_deg,
                min_deg,
            } => write!(
                f,
                "observation vectors {separation_deg:.3} deg apart, need at least {min_deg} deg"
            ),
            Self::NoInitialisationData => write!(
                f,
                "initialisation needs a star-tracker quaternion or a sun + magnetometer pair"
            ),
            Self::NotInitialised => write!(f, "attitude filter not initialised"),
            Self::TimeWentBackwards {
                filter_tai_ns,
                requested_tai_ns,
            } => write!(
                f,
                "time went backwards: filter at {filter_tai_ns} ns TAI, asked for {requested_tai_ns} ns"
            ),
            Self::TimeJump { dt_s, max_s } => {
                write!(
                    f,
                    "time jump of {dt_s} s exceeds the configured maximum {max_s} s"
                )
            }
            Self::ImplausibleState { what, value, max } => write!(
                f,
                "{what}: {value} exceeds the plausible {max}; step rolled back"
            ),
            Self::Engine(e) => write!(f, "unscented engine: {e}"),
            Self::Astro(e) => write!(f, "environment model: {e}"),
        }
    }
}

impl std::error::Error for AttitudeError {}

impl From<astro::AstroError> for AttitudeError {
    fn from(e: astro::AstroError) -> Self {
        Self::Astro(e)
    }
}

impl From<ukf::UkfError> for AttitudeError {
    fn from(e: ukf::UkfError) -> Self {
        Self::Engine(e)
    }
}
