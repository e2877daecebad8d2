//! The one error type of the astro crate.

use core::fmt;

/// Why a model refused its input.
#[derive(Debug, Clone, PartialEq)]
pub enum AstroError {
    /// An input was NaN or infinite; names the argument.
    NonFinite(&'static str),
    /// An input was outside the model's validity range; names the argument and the range.
    OutOfRange {
        what: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    /// A requested spherical-harmonic degree/order exceeds the table.
    DegreeTooHigh { requested: usize, max: usize },
    /// A date/time string could not be parsed.
    BadTimeString(String),
    /// An adaptive integration needed more steps than allowed; `t_s` is where it stopped.
    MaxStepsExceeded { max_steps: usize, t_s: f64 },
    /// A fixed-step integration would need `required` steps, more than `max_steps`
    /// ([`crate::integrators::MAX_FIXED_STEPS`]); refused before any step.
    TooManySteps { required: f64, max_steps: u64 },
    /// An adaptive integration had to shrink its step below the minimum at `t_s`.
    StepSizeTooSmall { t_s: f64, step_s: f64 },
    /// A force-model list such as "egm96:18,sun,moon" could not be parsed; names the item.
    BadForceList(String),
}

impl fmt::Display for AstroError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(what) => write!(f, "{what}: not a finite number"),
            Self::OutOfRange {
                what,
                value,
                min,
                max,
            } => {
                let (value, min, max) = (readable(*value), readable(*min), readable(*max));
                write!(f, "{what}: {value} is outside [{min}, {max}]")
            }
            Self::TooManySteps {
                required,
                max_steps,
            } => write!(
                f,
                "fixed-step integration would need {} steps, more than the {max_steps} allowed",
                readable(*required)
            ),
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

/// A number for a one-line message: plain decimal (shortest round-trip form) between 1e-4
/// and 1e15 in magnitude, scientific notation otherwise, so that `f64::MIN_POSITIVE` prints
/// as `2.2250738585072014e-308`, not as 300 digits.
pub fn readable(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bounds print readably: no message longer than a line for extreme bounds.
    #[test]
    fn extreme_bounds_print_in_scientific_notation() {
        let e = AstroError::OutOfRange {
            what: "step",
            value: 0.0,
            min: f64::MIN_POSITIVE,
            max: f64::MAX,
        };
        assert_eq!(
            e.to_string(),
            "step: 0 is outside [2.2250738585072014e-308, 1.7976931348623157e308]"
        );
        assert_eq!(readable(600.0), "600");
        assert_eq!(readable(0.25), "0.25");
        assert_eq!(readable(-1e-6), "-1e-6");
        assert_eq!(readable(8.64e10), "86400000000");
    }
}
