//! Astrodynamics and environment models for the AODS: time scales, frames, Sun and Moon
//! ephemerides, eclipse, IGRF-14, EGM96 geopotential, atmosphere, forces and RK7(8) integrators.
//!
//! Pure: no bus, no clock, no allocation per call. Units are SI (metres, seconds, radians)
//! unless a name says otherwise. "ECI" means GCRF throughout.
//!
//! # Examples
//!
//! ```
//! use astro::constants::AU_M;
//! use astro::{eclipse, sun, time::Epoch};
//!
//! // The Earth passes perihelion on 3 January 2026 and aphelion on 6 July (0.9833 and
//! // 1.0167 AU).
//! let january = Epoch::from_utc_iso("2026-01-03T17:00:00Z")?;
//! let july = Epoch::from_utc_iso("2026-07-06T17:00:00Z")?;
//! assert!((sun::position_high(january).norm() / AU_M - 0.9833).abs() < 1e-4);
//! assert!((sun::position_high(july).norm() / AU_M - 1.0167).abs() < 1e-4);
//! // The low-precision series agrees with VSOP87 within its promised arcminute.
//! let low = sun::position_low(january);
//! assert!(low.angle(&sun::position_high(january)).to_degrees() < 1.0 / 60.0);
//! // A satellite 600 km up on the night side is in the Earth's full shadow.
//! let r_sat = -low.normalize() * 6_978_137.0;
//! assert_eq!(eclipse::lit_fraction_conical(&r_sat, &low), 0.0);
//! # Ok::<(), astro::AstroError>(())
//! ```

pub mod atmosphere;
pub mod constants;
pub mod eclipse;
pub mod error;
pub mod forces;
pub mod frames;
pub mod gravity;
pub mod igrf;
pub mod integrators;
mod interpolation;
pub mod moon;
pub mod sun;
pub mod time;

pub use error::AstroError;
