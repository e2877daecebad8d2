//! Linux IIO sysfs values (docs/devices.md "IIO"): the magnetometer's `in_magn_{x,y,z}_raw`
//! with `in_magn_scale` (Gauss per count, the IIO unit of magnetic field; 1 G = 1e5 nT) and
//! the sun-sensor ADC's `in_voltage{0..8}_raw` with `in_voltage_scale` (mV per count), the
//! photocurrent being the voltage over the transimpedance. Each file holds one decimal value
//! and a line feed.
//!
//! The raw counts round-trip exactly; the physical value is `raw * scale` (times the unit
//! factors), so it matches a value computed another way to within an ulp or two, not
//! necessarily bit for bit.

use ipc_types::{RawMagnetometer, RawSunSensors, SUN_SENSOR_COUNT};

/// nT per Gauss.
pub const NT_PER_GAUSS: f64 = 1e5;
/// The magnetometer's raw files, x, y, z.
pub const MAG_RAW_FILES: [&str; 3] = ["in_magn_x_raw", "in_magn_y_raw", "in_magn_z_raw"];
/// The magnetometer's shared scale file, Gauss per count.
pub const MAG_SCALE_FILE: &str = "in_magn_scale";
/// The sun-sensor ADC's raw files, one per sensor in the scenario's mounting order.
pub const SUN_RAW_FILES: [&str; SUN_SENSOR_COUNT] = [
    "in_voltage0_raw",
    "in_voltage1_raw",
    "in_voltage2_raw",
    "in_voltage3_raw",
    "in_voltage4_raw",
    "in_voltage5_raw",
    "in_voltage6_raw",
    "in_voltage7_raw",
    "in_voltage8_raw",
];
/// The sun-sensor ADC's shared scale file, mV per count.
pub const SUN_SCALE_FILE: &str = "in_voltage_scale";
/// Longest sysfs value accepted, bytes (an `i64` and its line feed fit in 21).
pub const VALUE_MAX: usize = 32;

/// Why an IIO value was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum IioError {
    /// Not a decimal number and a line feed (garbled, or a short read without its line end).
    #[error("not a decimal value and a line feed")]
    NotANumber,
    /// A scale that is not a positive finite number.
    #[error("scale must be positive")]
    BadScale,
    /// A raw count outside the ADC's range.
    #[error("raw count {raw} outside [{min}, {max}]")]
    OutOfRange {
        /// The count read.
        raw: i64,
        /// The ADC's smallest count.
        min: i64,
        /// The ADC's largest count.
        max: i64,
    },
}

/// The counts an ADC can give, inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AdcRange {
    /// Smallest count.
    pub min: i64,
    /// Largest count.
    pub max: i64,
}

impl AdcRange {
    /// `raw` if it is in range.
    ///
    /// # Errors
    /// [`IioError::OutOfRange`].
    pub fn check(self, raw: i64) -> Result<i64, IioError> {
        if (self.min..=self.max).contains(&raw) {
            Ok(raw)
        } else {
            Err(IioError::OutOfRange {
                raw,
                min: self.min,
                max: self.max,
            })
        }
    }

    /// The count of `value / lsb`, rounded and saturated at the range (what the ADC gives).
    pub fn quantise(self, value: f64, lsb: f64) -> i64 {
        let counts = (value / lsb).round();
        if counts.is_nan() {
            return 0;
        }
        (counts.clamp(self.min as f64, self.max as f64)) as i64
    }
}

/// The text of a sysfs value without its line feed, or [`IioError::NotANumber`].
fn value_text(bytes: &[u8]) -> Result<&str, IioError> {
    let text = std::str::from_utf8(bytes).map_err(|_| IioError::NotANumber)?;
    text.strip_suffix('\n').ok_or(IioError::NotANumber)
}

/// A raw count file's content: an optional `-`, digits, a line feed.
///
/// # Errors
/// [`IioError::NotANumber`].
pub fn parse_raw(bytes: &[u8]) -> Result<i64, IioError> {
    let text = value_text(bytes)?;
    let digits = text.strip_prefix('-').unwrap_or(text);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(IioError::NotANumber);
    }
    text.parse().map_err(|_| IioError::NotANumber)
}

/// A scale file's content: a positive decimal, a line feed.
///
/// # Errors
/// [`IioError::NotANumber`] or [`IioError::BadScale`].
pub fn parse_scale(bytes: &[u8]) -> Result<f64, IioError> {
    let scale = crate::decimal(value_text(bytes)?).ok_or(IioError::NotANumber)?;
    if scale > 0.0 {
        Ok(scale)
    } else {
        Err(IioError::BadScale)
    }
}

/// The text of a raw count file.
pub fn format_raw(raw: i64) -> String {
    format!("{raw}\n")
}

/// The text of a scale file: the shortest decimal that reads back as the same `f64`.
pub fn format_scale(scale: f64) -> String {
    format!("{scale}\n")
}

/// The magnetometer reading of three raw counts, nT: `raw * scale_gauss * 1e5`.
///
/// # Errors
/// [`IioError::OutOfRange`] for a count outside `range`.
pub fn magnetometer(
    raw: [i64; 3],
    scale_gauss: f64,
    range: AdcRange,
) -> Result<RawMagnetometer, IioError> {
    let lsb_nt = scale_gauss * NT_PER_GAUSS;
    let mut b_body_nT = [0.0; 3];
    for (b, r) in b_body_nT.iter_mut().zip(raw) {
        *b = range.check(r)? as f64 * lsb_nt;
    }
    Ok(RawMagnetometer { b_body_nT })
}

/// The counts the magnetometer's ADC gives for `b_nt` (the device emulator's side).
pub fn magnetometer_counts(b_nt: &[f64; 3], scale_gauss: f64, range: AdcRange) -> [i64; 3] {
    b_nt.map(|b| range.quantise(b, scale_gauss * NT_PER_GAUSS))
}

/// The photocurrents of nine raw counts, A: `raw * scale_mv * 1e-3 / transimpedance_ohm`.
///
/// # Errors
/// [`IioError::OutOfRange`] for a count outside `range`.
pub fn sun_currents(
    raw: [i64; SUN_SENSOR_COUNT],
    scale_mv: f64,
    transimpedance_ohm: f64,
    range: AdcRange,
) -> Result<RawSunSensors, IioError> {
    let lsb_a = scale_mv * 1e-3 / transimpedance_ohm;
    let mut currents_a = [0.0; SUN_SENSOR_COUNT];
    for (i, r) in currents_a.iter_mut().zip(raw) {
        *i = range.check(r)? as f64 * lsb_a;
    }
    Ok(RawSunSensors { currents_a })
}

/// The counts the sun-sensor ADC gives for `currents_a` (the device emulator's side).
pub fn sun_counts(
    currents_a: &[f64; SUN_SENSOR_COUNT],
    scale_mv: f64,
    transimpedance_ohm: f64,
    range: AdcRange,
) -> [i64; SUN_SENSOR_COUNT] {
    let lsb_a = scale_mv * 1e-3 / transimpedance_ohm;
    currents_a.map(|i| range.quantise(i, lsb_a))
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::*;

    const S16: AdcRange = AdcRange {
        min: -32768,
        max: 32767,
    };
    const U12: AdcRange = AdcRange { min: 0, max: 4095 };

    #[test]
    fn sysfs_values_parse_only_with_their_line_feed() {
        assert_eq!(parse_raw(b"-1234\n"), Ok(-1234));
        assert_eq!(parse_raw(b"0\n"), Ok(0));
        for bad in [
            &b"12"[..],
            b"",
            b"\n",
            b"1 2\n",
            b"+5\n",
            b"0x10\n",
            b"1\n\n",
        ] {
            assert_eq!(parse_raw(bad), Err(IioError::NotANumber), "{bad:?}");
        }
        // Kernel formats of a scale (IIO_VAL_INT_PLUS_MICRO / _NANO) and ours.
        assert_eq!(parse_scale(b"0.732421875\n"), Ok(0.732421875));
        assert_eq!(parse_scale(b"0.000019531\n"), Ok(0.000019531));
        assert_eq!(parse_scale(b"0\n"), Err(IioError::BadScale));
        assert_eq!(parse_scale(b"-0.1\n"), Err(IioError::BadScale));
        assert_eq!(parse_scale(b"1e-5\n"), Err(IioError::NotANumber));
    }

    /// A 16-bit magnetometer over +/-64000 nT: 1.953125 nT = 1.953125e-5 G per count.
    #[test]
    fn magnetometer_counts_round_trip_and_convert_to_nt() {
        let scale = 1.953125e-5;
        let text = format_scale(scale);
        assert_eq!(text, "0.00001953125\n");
        let scale_back = parse_scale(text.as_bytes()).expect("scale");
        let b = [20_000.0, -12_345.6, 64_000.0];
        let counts = magnetometer_counts(&b, scale_back, S16);
        assert_eq!(counts, [10240, -6321, 32767], "saturated at the ADC's top");
        let raw = counts.map(|c| parse_raw(format_raw(c).as_bytes()).expect("raw"));
        let m = magnetometer(raw, scale_back, S16).expect("in range");
        assert_eq!(m.b_body_nT[0], 20_000.0);
        assert!((m.b_body_nT[1] - -12_345.6).abs() <= 1.953125 / 2.0);
        assert_eq!(
            magnetometer([0, 32768, 0], scale, S16),
            Err(IioError::OutOfRange {
                raw: 32768,
                min: -32768,
                max: 32767
            })
        );
    }

    /// 12-bit ADC over 3000 mV (0.732421875 mV per count) behind 2 kOhm: 0.3662 uA per count,
    /// 1.5 mA at 3 V.
    #[test]
    fn sun_counts_convert_through_the_transimpedance() {
        let scale_mv = 3000.0 / 4096.0;
        let mut currents = [0.0; 9];
        currents[0] = 1e-3;
        currents[4] = 1.6e-3; // above the ADC's range: saturates
        currents[8] = -1e-5; // below zero: reads 0
        let counts = sun_counts(&currents, scale_mv, 2000.0, U12);
        assert_eq!(counts[0], 2731);
        assert_eq!((counts[4], counts[8]), (4095, 0));
        let s = sun_currents(counts, scale_mv, 2000.0, U12).expect("in range");
        assert!((s.currents_a[0] - 1e-3).abs() <= 3.67e-7 / 2.0);
        let mut bad = counts;
        bad[3] = -1;
        assert!(matches!(
            sun_currents(bad, scale_mv, 2000.0, U12),
            Err(IioError::OutOfRange { raw: -1, .. })
        ));
    }
}
