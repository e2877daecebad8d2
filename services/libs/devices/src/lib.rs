//! The device codecs of sensor acquisition's `linux` backend: bytes and text as the devices
//! give them in, the bus contract's raw readings out, and back (for the device emulator). Pure:
//! no bus, no clock, no I/O; every time is an argument. The formats are specified in
//! `docs/devices.md`.
//!
//! - [`nmea`]: the GPS receiver's NMEA 0183 sentences (GGA, RMC and our proprietary
//!   position-velocity sentence `$PAOD,PV`), checksums, and a streaming sentence reader that
//!   resynchronises after garbage;
//! - [`tracker`]: the star trackers' binary frame (sync, length, payload, CRC-16/CCITT-FALSE)
//!   and its streaming decoder;
//! - [`iio`]: Linux IIO sysfs values (`in_magn_*_raw`, `in_voltageN_raw`, the `*_scale`
//!   files) to nT and A, with the ADC's raw range checked;
//! - [`freeze`]: a device repeating one value for too long;
//! - [`rail`]: the GPS power rail's file-backed stand-in (`0` or `1`).
//!
//! Every decoder reports each refusal once, as an error value, so the caller counts exactly
//! what was rejected.
//!
//! # Examples
//!
//! ```
//! use device_codecs::nmea::{NmeaStream, Sentence};
//!
//! let mut stream = NmeaStream::new();
//! let mut sentences = Vec::new();
//! // Garbage, then a sentence in two pieces (a short read).
//! stream.push(b"\x00\xff$GPGGA,123519,4807.038,N,01131.000,E,", |s| sentences.push(s));
//! stream.push(b"1,08,0.9,545.4,M,46.9,M,,*47\r\n", |s| sentences.push(s));
//! assert_eq!(sentences.len(), 2);
//! assert!(sentences[0].is_err()); // the garbage, reported once
//! assert!(matches!(sentences[1], Ok(Sentence::Gga(g)) if g.fix_valid));
//! ```

#![allow(non_snake_case)] // unit suffixes such as `_nT` are part of the names (docs/bus-contract.md)

pub mod freeze;
pub mod iio;
pub mod nmea;
pub mod rail;
pub mod tracker;

pub use freeze::FreezeWatch;
pub use iio::{AdcRange, IioError};
pub use nmea::{NmeaError, NmeaStream, Sentence};
pub use tracker::{FrameError, TrackerStream};

/// Whether `text` is a plain decimal number as devices print them: an optional `-`, digits, an
/// optional `.` with digits; no exponent, no `inf` or `nan` (which Rust's `f64` parser would
/// take). Shared by the NMEA and IIO codecs.
pub(crate) fn decimal(text: &str) -> Option<f64> {
    let digits = text.strip_prefix('-').unwrap_or(text);
    let mut parts = digits.splitn(2, '.');
    let whole = parts.next().unwrap_or("");
    let fraction = parts.next();
    let all_digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    let well_formed = all_digits(whole)
        && fraction.is_none_or(|f| !f.is_empty() && all_digits(f))
        && !whole.is_empty();
    if !well_formed {
        return None;
    }
    text.parse::<f64>().ok().filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::decimal;

    #[test]
    fn only_plain_decimals_are_numbers() {
        assert_eq!(decimal("-12.500"), Some(-12.5));
        assert_eq!(decimal("7"), Some(7.0));
        for bad in [
            "", "-", ".5", "5.", "1e3", "inf", "NaN", "+1", "1.2.3", " 1", "0x10",
        ] {
            assert_eq!(decimal(bad), None, "{bad:?}");
        }
    }
}
