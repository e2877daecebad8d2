//! The scenario's optional `[devices]` section: where acquisition's `linux` backend finds its
//! devices, and what the device emulator makes for it (docs/devices.md). Absent means no
//! device is configured. Paths are absolute or relative to the scenario file's directory
//! ([`DevicesConfig::resolve_relative_to`], applied by `Scenario::load`).
//!
//! `[devices.faults]` asks the device emulator to inject faults, each of which acquisition
//! must refuse and count (docs/devices.md "Fault injection").

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::MissionError;
use crate::scenario::{Scenario, check, closed, open_closed};

/// Where the devices are, and how to read them.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DevicesConfig {
    /// The GPS receiver's serial line (NMEA 0183), e.g. `/dev/ttyS1`.
    pub gps_serial: Option<PathBuf>,
    /// Its baud rate.
    #[serde(default = "default_baud")]
    pub gps_baud: u32,
    /// The star trackers' serial line (both trackers, framed binary).
    pub tracker_serial: Option<PathBuf>,
    /// Its baud rate.
    #[serde(default = "default_baud")]
    pub tracker_baud: u32,
    /// The magnetometer's IIO device directory, e.g. `/sys/bus/iio/devices/iio:device0`.
    pub iio_magnetometer: Option<PathBuf>,
    /// The magnetometer ADC's raw counts `[min, max]` (a 16-bit signed ADC by default).
    #[serde(default = "default_magnetometer_raw_range")]
    pub magnetometer_raw_range: [i64; 2],
    /// The sun-sensor ADC's IIO device directory (9 channels).
    pub iio_sun_adc: Option<PathBuf>,
    /// The sun-sensor ADC's raw counts `[min, max]` (12-bit unsigned by default).
    #[serde(default = "default_sun_raw_range")]
    pub sun_adc_raw_range: [i64; 2],
    /// The photodiode amplifiers' transimpedance, ohm: current = voltage / transimpedance.
    #[serde(default = "default_transimpedance")]
    pub sun_transimpedance_ohm: f64,
    /// The GPIO chip of the GPS receiver's power switch, e.g. `/dev/gpiochip0`.
    pub gps_power_gpio_chip: Option<PathBuf>,
    /// The line offset on that chip.
    pub gps_power_gpio_line: Option<u32>,
    /// The file-backed stand-in for the power switch (`0` or `1`), where there is no chip.
    pub gps_power_file: Option<PathBuf>,
    /// A device whose value stands this long (s) is frozen: its readings are refused.
    #[serde(default = "default_frozen_after_s")]
    pub frozen_after_s: f64,
    /// How often a missing or unplugged device is tried again (s).
    #[serde(default = "default_retry_interval_s")]
    pub retry_interval_s: f64,
    /// Faults the device emulator injects (none by default).
    #[serde(default)]
    pub faults: DeviceFaultsConfig,
}

/// Faults the device emulator injects, each refused and counted by acquisition. Times are
/// seconds since the scenario epoch; an `*_every` of N hits the N-th, 2N-th, ... item.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceFaultsConfig {
    /// Change one character of every N-th GPS sentence (a checksum error).
    pub gps_garble_every: Option<u64>,
    /// Cut every N-th GPS sentence short before its checksum (the next one follows).
    pub gps_truncate_every: Option<u64>,
    /// Flip a bit of the CRC of every N-th star-tracker frame.
    pub tracker_corrupt_crc_every: Option<u64>,
    /// Send a burst of line noise before every N-th star-tracker frame.
    pub tracker_noise_every: Option<u64>,
    /// Stop updating the magnetometer from this time ...
    pub mag_freeze_at_s: Option<f64>,
    /// ... for this long (longer than `frozen_after_s` plus one period, or nothing shows).
    pub mag_freeze_for_s: Option<f64>,
    /// Give one magnetometer reading with a raw count beyond the ADC's range at this time.
    pub mag_out_of_range_at_s: Option<f64>,
    /// Close the GPS line (the receiver unplugged) at this time ...
    pub gps_unplug_at_s: Option<f64>,
    /// ... for this long.
    pub gps_unplug_for_s: Option<f64>,
}

fn default_baud() -> u32 {
    115_200
}

fn default_magnetometer_raw_range() -> [i64; 2] {
    [-32_768, 32_767]
}

fn default_sun_raw_range() -> [i64; 2] {
    [0, 4_095]
}

fn default_transimpedance() -> f64 {
    2_000.0
}

fn default_frozen_after_s() -> f64 {
    5.0
}

fn default_retry_interval_s() -> f64 {
    1.0
}

/// Largest raw range accepted: a 32-bit ADC.
const RAW_LIMIT: i64 = 1 << 32;

impl DevicesConfig {
    /// Makes every relative path absolute against `dir` (the scenario file's directory).
    pub fn resolve_relative_to(&mut self, dir: &Path) {
        for path in [
            &mut self.gps_serial,
            &mut self.tracker_serial,
            &mut self.iio_magnetometer,
            &mut self.iio_sun_adc,
            &mut self.gps_power_gpio_chip,
            &mut self.gps_power_file,
        ]
        .into_iter()
        .flatten()
        {
            if path.is_relative() {
                *path = dir.join(&*path);
            }
        }
    }

    /// Checks every value; the error names the field (`devices.gps_baud`, ...).
    ///
    /// # Errors
    /// [`MissionError::InvalidField`].
    pub fn validate(&self, scenario: &Scenario) -> Result<(), MissionError> {
        let baud_ok = |b: u32| b > 0 && b <= 4_000_000;
        check(
            baud_ok(self.gps_baud),
            "devices.gps_baud",
            "must be in [1, 4000000]",
        )?;
        check(
            baud_ok(self.tracker_baud),
            "devices.tracker_baud",
            "must be in [1, 4000000]",
        )?;
        raw_range(
            "devices.magnetometer_raw_range",
            self.magnetometer_raw_range,
        )?;
        raw_range("devices.sun_adc_raw_range", self.sun_adc_raw_range)?;
        open_closed(
            "devices.sun_transimpedance_ohm",
            self.sun_transimpedance_ohm,
            0.0,
            1e9,
        )?;
        self.validate_power()?;
        open_closed("devices.frozen_after_s", self.frozen_after_s, 0.0, 3_600.0)?;
        closed(
            "devices.retry_interval_s",
            self.retry_interval_s,
            0.01,
            60.0,
        )?;
        self.validate_faults(scenario)
    }

    fn validate_power(&self) -> Result<(), MissionError> {
        check(
            self.gps_power_gpio_chip.is_some() == self.gps_power_gpio_line.is_some(),
            "devices.gps_power_gpio_line",
            "gps_power_gpio_chip and gps_power_gpio_line go together",
        )?;
        check(
            !(self.gps_power_gpio_chip.is_some() && self.gps_power_file.is_some()),
            "devices.gps_power_file",
            "give either a GPIO chip and line or a file, not both",
        )
    }

    fn validate_faults(&self, scenario: &Scenario) -> Result<(), MissionError> {
        let f = &self.faults;
        let p = "devices.faults";
        for (name, every) in [
            ("gps_garble_every", f.gps_garble_every),
            ("gps_truncate_every", f.gps_truncate_every),
            ("tracker_corrupt_crc_every", f.tracker_corrupt_crc_every),
            ("tracker_noise_every", f.tracker_noise_every),
        ] {
            check(
                every.is_none_or(|n| n >= 1),
                &format!("{p}.{name}"),
                "must be at least 1",
            )?;
        }
        let needs = |on: bool, device: &Option<PathBuf>, field: &str, what: &str| {
            check(
                !on || device.is_some(),
                &format!("{p}.{field}"),
                &format!("needs devices.{what}"),
            )
        };
        let gps_faults = f.gps_garble_every.is_some()
            || f.gps_truncate_every.is_some()
            || f.gps_unplug_at_s.is_some();
        needs(gps_faults, &self.gps_serial, "gps_*", "gps_serial")?;
        let tracker_faults =
            f.tracker_corrupt_crc_every.is_some() || f.tracker_noise_every.is_some();
        needs(
            tracker_faults,
            &self.tracker_serial,
            "tracker_*",
            "tracker_serial",
        )?;
        let mag_faults = f.mag_freeze_at_s.is_some() || f.mag_out_of_range_at_s.is_some();
        needs(
            mag_faults,
            &self.iio_magnetometer,
            "mag_*",
            "iio_magnetometer",
        )?;
        let duration = scenario.duration_s;
        for (name, t) in [
            ("mag_freeze_at_s", f.mag_freeze_at_s),
            ("mag_out_of_range_at_s", f.mag_out_of_range_at_s),
            ("gps_unplug_at_s", f.gps_unplug_at_s),
        ] {
            if let Some(t) = t {
                closed(&format!("{p}.{name}"), t, 0.0, duration)?;
            }
        }
        let period = scenario.sensors.magnetometer.period_s;
        window(
            (f.mag_freeze_at_s, f.mag_freeze_for_s),
            "mag_freeze_for_s",
            self.frozen_after_s + period,
        )?;
        window(
            (f.gps_unplug_at_s, f.gps_unplug_for_s),
            "gps_unplug_for_s",
            0.0,
        )
    }
}

/// A fault window: start and length both given or both absent, the length above `shortest`.
fn window(
    (at, length): (Option<f64>, Option<f64>),
    field: &str,
    shortest: f64,
) -> Result<(), MissionError> {
    let field = format!("devices.faults.{field}");
    check(
        at.is_some() == length.is_some(),
        &field,
        "a fault window needs its start and its length",
    )?;
    match length {
        Some(d) => open_closed(&field, d, shortest, 86_400.0),
        None => Ok(()),
    }
}

fn raw_range(field: &str, [min, max]: [i64; 2]) -> Result<(), MissionError> {
    check(
        min < max && min >= -RAW_LIMIT && max <= RAW_LIMIT,
        field,
        "must be [min, max] with min < max, within a 32-bit ADC",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
        gps_serial = "dev/gps"
        tracker_serial = "/dev/ttyS2"
        iio_magnetometer = "iio/iio:device0"
        iio_sun_adc = "iio/iio:device1"
        gps_power_file = "gpio/gps_power"
        [faults]
        gps_garble_every = 10
        mag_freeze_at_s = 100.0
        mag_freeze_for_s = 20.0
    "#;

    fn example() -> DevicesConfig {
        toml::from_str(EXAMPLE).expect("example parses")
    }

    #[test]
    fn the_example_is_valid_and_its_relative_paths_resolve() {
        let scenario = Scenario::default_seam().expect("seam");
        let mut d = example();
        d.validate(&scenario).expect("valid");
        assert_eq!(d.gps_baud, 115_200);
        assert_eq!(d.sun_adc_raw_range, [0, 4_095]);
        d.resolve_relative_to(Path::new("/etc/aods"));
        assert_eq!(d.gps_serial, Some(PathBuf::from("/etc/aods/dev/gps")));
        assert_eq!(d.tracker_serial, Some(PathBuf::from("/dev/ttyS2")));
        assert_eq!(
            d.iio_magnetometer,
            Some(PathBuf::from("/etc/aods/iio/iio:device0"))
        );
    }

    #[test]
    fn a_scenario_file_with_devices_loads_with_paths_relative_to_it() {
        let dir = std::env::temp_dir().join(format!("aods-mission-devices-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let seam = Scenario::text("seam").expect("compiled in");
        let text = format!(
            "{seam}\n[devices]\n{}",
            EXAMPLE.replace("[faults]", "[devices.faults]")
        );
        let file = dir.join("bench.toml");
        std::fs::write(&file, text).expect("write");
        let scenario = Scenario::load(&file.display().to_string()).expect("loads");
        let devices = scenario.devices.expect("configured");
        assert_eq!(devices.gps_serial, Some(dir.join("dev/gps")));
        assert_eq!(devices.faults.gps_garble_every, Some(10));
        assert_eq!(Scenario::default_seam().expect("seam").devices, None);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The commented example at the end of deploy/scenarios/seam.toml, uncommented, is a valid
    /// `[devices]` section.
    #[test]
    fn the_commented_example_in_seam_toml_is_valid() {
        let seam = Scenario::text("seam").expect("compiled in");
        let start = seam.find("# [devices]").expect("the example");
        let example: String = seam[start..]
            .lines()
            .map(|l| l.strip_prefix("# ").unwrap_or(l))
            .map(|l| format!("{l}\n"))
            .collect();
        let scenario = Scenario::from_toml_str(&format!("{seam}\n{example}")).expect("valid");
        let devices = scenario.devices.expect("configured");
        assert_eq!(devices.faults.gps_unplug_for_s, Some(10.0));
        assert_eq!(devices.sun_transimpedance_ohm, 2_000.0);
    }

    #[test]
    fn invalid_values_name_their_field() {
        let scenario = Scenario::default_seam().expect("seam");
        type Spoil = fn(&mut DevicesConfig);
        let cases: [(Spoil, &str); 8] = [
            (|d| d.gps_baud = 0, "devices.gps_baud"),
            (
                |d| d.sun_adc_raw_range = [10, 10],
                "devices.sun_adc_raw_range",
            ),
            (
                |d| d.sun_transimpedance_ohm = -1.0,
                "devices.sun_transimpedance_ohm",
            ),
            (
                |d| d.gps_power_gpio_line = Some(3),
                "devices.gps_power_gpio_line",
            ),
            (|d| d.frozen_after_s = f64::NAN, "devices.frozen_after_s"),
            (
                |d| d.faults.gps_garble_every = Some(0),
                "devices.faults.gps_garble_every",
            ),
            // 20 s is detectable after 5 s + 1 s; 5.5 s is not.
            (
                |d| d.faults.mag_freeze_for_s = Some(5.5),
                "devices.faults.mag_freeze_for_s",
            ),
            (
                |d| {
                    d.gps_serial = None;
                },
                "devices.faults.gps_*",
            ),
        ];
        for (spoil, field) in cases {
            let mut d = example();
            spoil(&mut d);
            match d.validate(&scenario) {
                Err(MissionError::InvalidField { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
