//! Astrodynamics and environment models for the AODS: time scales, frames, Sun and Moon
//! ephemerides, eclipse, IGRF-14, EGM96 geopotential, atmosphere, forces and RK7(8) integrators.
//!
//! Pure: no bus, no clock, no allocation per call. Units are SI (metres, seconds, radians)
//! unless a name says otherwise. "ECI" means GCRF throughout.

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
