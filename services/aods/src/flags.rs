//! The command-line flags `aods sim` and `aods run` share, and the value parsers that check
//! numbers while clap parses them: a refused value is reported by clap as one line naming the
//! flag (`invalid value '-1' for '--duration-orbits <ORBITS>': -1 must be a positive number`),
//! which `main.rs` prints as `aods: <message>` with exit status 1.

use std::path::PathBuf;

/// Flags of one run, the same for `aods sim` (in process) and `aods run` (over the bus).
#[derive(Debug, Clone, clap::Args)]
pub struct RunFlags {
    /// Compiled-in scenario name or a scenario TOML file.
    #[arg(long, default_value = mission::DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Run length in orbital periods (default: the scenario's duration).
    #[arg(long, value_name = "ORBITS", value_parser = positive_number, allow_negative_numbers = true)]
    pub duration_orbits: Option<f64>,
    /// Noise seed (default: the scenario's seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Statistics start this long after the epoch, s (filter convergence).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1800.0,
        value_parser = non_negative_number,
        allow_negative_numbers = true
    )]
    pub convergence_s: f64,
    /// Directory for timeseries.csv and summary.json (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

impl RunFlags {
    /// The run length in s: `--duration-orbits` periods of the scenario's orbit, if given.
    pub fn duration_s(&self, scenario: &sim::Scenario) -> Option<f64> {
        self.duration_orbits
            .map(|orbits| orbits * engine::orbital_period_s(scenario))
    }
}

/// A number on the command line that its flag refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NumberError {
    /// Not a decimal number.
    #[error("'{0}' is not a number")]
    NotANumber(String),
    /// Zero, negative, infinite or NaN where a positive number is needed.
    #[error("{0} must be a positive number")]
    NotPositive(String),
    /// Negative, infinite or NaN where a number >= 0 is needed.
    #[error("{0} must be >= 0")]
    Negative(String),
}

fn number(text: &str) -> Result<f64, NumberError> {
    text.trim()
        .parse()
        .map_err(|_| NumberError::NotANumber(text.to_owned()))
}

/// A finite number > 0 (`--duration-orbits`, `--speed`).
///
/// # Errors
/// [`NumberError`] for anything else.
pub fn positive_number(text: &str) -> Result<f64, NumberError> {
    let value = number(text)?;
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(NumberError::NotPositive(text.trim().to_owned()))
    }
}

/// A finite number >= 0 (`--convergence-s`).
///
/// # Errors
/// [`NumberError`] for anything else.
pub fn non_negative_number(text: &str) -> Result<f64, NumberError> {
    let value = number(text)?;
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(NumberError::Negative(text.trim().to_owned()))
    }
}

/// A list of attitude sensors (`--sensors`), as [`engine::SensorSet::parse`] reads it.
///
/// # Errors
/// [`engine::SensorSetError`] naming the unknown or repeated sensor.
pub fn sensor_set(text: &str) -> Result<engine::SensorSet, engine::SensorSetError> {
    engine::SensorSet::parse(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_checked_as_they_are_parsed() {
        assert_eq!(positive_number("0.05"), Ok(0.05));
        assert_eq!(positive_number(" 2 "), Ok(2.0));
        for bad in ["0", "-1", "inf", "NaN"] {
            assert_eq!(
                positive_number(bad),
                Err(NumberError::NotPositive(bad.to_owned()))
            );
        }
        assert_eq!(
            positive_number("ten"),
            Err(NumberError::NotANumber("ten".to_owned()))
        );
        assert_eq!(non_negative_number("0"), Ok(0.0));
        assert_eq!(
            non_negative_number("-0.5")
                .expect_err("negative")
                .to_string(),
            "-0.5 must be >= 0"
        );
        assert!(sensor_set("sun,gyro").is_err());
        assert_eq!(sensor_set("sun,mag,st1,st2"), Ok(engine::SensorSet::ALL));
    }
}

/// Pacing flags of the commands that run the processes (`run`, `chaos`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct Pacing {
    /// Real-time pacing instead of the deterministic lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Speed-up of real time (simulated seconds per wall-clock second).
    #[arg(
        long,
        requires = "realtime",
        default_value_t = 1.0,
        value_parser = positive_number,
        allow_negative_numbers = true
    )]
    pub speed: f64,
}
