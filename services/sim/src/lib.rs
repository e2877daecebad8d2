//! The simulated world of the AODS: truth orbit and attitude dynamics, and the SEAM sensor
//! models (9 coarse sun sensors, fluxgate magnetometer, two star trackers, GPS receiver).
//!
//! Pure library: time is passed in (no clock), every random stream is seeded from the scenario
//! seed and a per-sensor stream id, so a run is reproducible and adding a sensor does not change
//! another sensor's noise. The process wrapper lives in `main.rs` (the bus shell).

pub mod attitude;
pub mod error;
pub mod rng;
pub mod scenario;
pub mod schedule;
pub mod sensors;
pub mod truth;
pub mod world;

pub use error::SimError;
pub use scenario::Scenario;
pub use truth::{Truth, TruthState};
pub use world::{SensorSample, StepSamples, TruthSnapshot, World};
