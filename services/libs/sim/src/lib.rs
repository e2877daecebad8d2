//! The simulated world of the AODS: truth orbit and attitude dynamics, and the SEAM sensor
//! models (9 coarse sun sensors, fluxgate magnetometer, two star trackers, GPS receiver).
//!
//! Pure library: time is passed in (no clock), every random stream is seeded from the scenario
//! seed and a per-sensor stream id ([`rng`]), so a run is reproducible and adding or removing
//! a sensor does not change another sensor's noise. The process wrapper lives in `main.rs`
//! (the bus shell).
//!
//! - [`scenario`]: the typed, validated TOML scenario (`deploy/scenarios/seam.toml` compiled in),
//!   re-exported from the `mission` crate (the flight side loads it without the truth).
//! - [`truth`]: the coupled 13-state truth (EGM96 to >= 36x36, VSOP87D Sun, Meeus Moon,
//!   Harris-Priester drag, conical-shadow SRP; Euler's equations with gravity-gradient,
//!   residual-dipole, aerodynamic and SRP torques ([`attitude`]); adaptive RK7(8)).
//! - [`sensors`]: the hardware models, each fed the truth it sees, with raw-frame outputs
//!   (sun-sensor currents in A, magnetometer nT, star-tracker quaternion + status, GPS ECEF fix
//!   with its GPS time tag).
//! - [`world`]: truth plus sensors, stepped by the caller: `World::step(t)` returns the samples
//!   that fell due, each taken at its own scheduled time.
//!
//! # Examples
//!
//! ```
//! use sim::{Scenario, SensorSample, World};
//! let scenario = Scenario::default_seam()?;
//! let mut world = World::new(&scenario)?;
//! let t0 = world.epoch();
//! let samples = world.step(t0)?; // the samples due at the epoch
//! assert!(samples.iter().any(|s| matches!(s, SensorSample::Magnetometer(_))));
//! let later = world.step(t0.plus_seconds(1.0))?;
//! assert!(later.iter().all(|s| s.t() == t0.plus_seconds(1.0)));
//! let truth = world.truth_snapshot()?; // for evaluation only
//! assert!(truth.r_eci_m.norm() > 6.9e6);
//! # Ok::<(), sim::SimError>(())
//! ```

pub mod attitude;
pub mod error;
pub mod rng;
pub mod schedule;
pub mod sensors;
pub mod truth;
pub mod wire;
pub mod world;

pub use error::SimError;
pub use mission::scenario;
pub use scenario::Scenario;
pub use truth::{Truth, TruthState};
pub use world::{SensorSample, StepSamples, TruthSnapshot, World};
