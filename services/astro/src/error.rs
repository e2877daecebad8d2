//! The one error type of the astro crate.

use core::fmt;

/// Why a model refused its input.
#[derive(Debug, Clone, PartialEq)]
pub enum AstroError {
    /// An input was NaN or infinite; names the argument.
    NonFinite(&'static str),
    /// An input was outside the model's validity range; names the argument and the range.
    OutOfRange { what: &'static str, value: f64, min: f64, max: f64 },
    /// A requested spherical-harmonic degree/order exceeds the table.
    DegreeTooHigh { requested: usize, max: usize },
    /// A date/time string could not be parsed.
    BadTimeString(String),
    /// An adaptive integration needed more steps than allowed; `t_s` is where it stopped.
    MaxStepsExceeded { max_steps: usize, t_s: f64 },
    /// An adaptive integration had to shrink its step below the minimum at `t_s`.
    StepSizeTooSmall { t_s: f64, step_s: f64 },
    /// A force-model list such as "egm96:18,sun,moon" could not be parsed; names the item.
    BadForceList(String),
}

impl fmt::Display for AstroError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(what) => write!(f, "{what}: not a finite number"),
            Self::OutOfRange { what, value, min, max } => {
                write!(f, "{what}: {value} is outside [{min}, {max}]")
            }
            Self::DegreeTooHigh { requested, max } => {
                write!(f, "degree {requested} exceeds the table's maximum {max}")
            }
            Self::BadTimeString(s) => write!(f, "malformed UTC time: {s}"),
            Self::MaxStepsExceeded { max_steps, t_s } => {
                write!(f, "integration exceeded {max_steps} steps at t = {t_s} s")
            }
            Self::StepSizeTooSmall { t_s, step_s } => {
                write!(f, "integration step shrank to {step_s} s at t = {t_s} s")
            }
            Self::BadForceList(item) => write!(f, "bad force-model list item: {item}"),
        }
    }
}

impl std::error::Error for AstroError {}
