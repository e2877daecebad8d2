//! The mission: the scenario (typed, validated TOML), the one mapping from a scenario to each
//! flight library's configuration, and the flight stages built on them. The in-process engine
//! (`aods sim`, the campaign) and the processes (`aods run`, the OBC) call the same stages with
//! the same conversions, so a lockstep run over the bus reproduces the engine bit for bit
//! because it is the same code. Pure library: no clock, no bus, and no link to the truth
//! simulator (`sim` depends on this crate, not the other way round).
//!
//! - [`scenario`]: the scenario types (`deploy/scenarios/seam.toml` compiled in), with
//!   [`devices`], its optional `[devices]` section (acquisition's `linux` backend);
//! - [`config`]: scenario to [`prefilter::PrefilterConfig`], [`attitude_ukf::AttitudeConfig`]
//!   (and the boom tracker's covariance), [`orbit_ukf::OrbitUkfConfig`],
//!   [`orbit_ukf::SchedulerConfig`], [`acquisition::RangeLimits`]; the gravity-gradient and
//!   residual-dipole torques (truth and filter) and the attitude filter's
//!   [`config::KnownTorqueModel`];
//! - the stages: sensor acquisition is [`acquisition::Acquisition`] itself; [`measurements`]
//!   (the prefilter stage), [`attitude`] (the attitude stage), [`orbit`] (the orbit stage with
//!   its GPS power scheduler and the output cadence and extrapolation its consumers use);
//! - [`wire`]: every conversion between the bus payloads and the libraries' types.
//!
//! # Examples
//!
//! ```
//! use mission::{OrbitStage, Scenario};
//!
//! let scenario = Scenario::default_seam()?;
//! let epoch = scenario.epoch()?;
//! let mut orbit = OrbitStage::new(&scenario, epoch)?;
//! // No fix yet: no estimate, and the scheduler's command for the first window.
//! let step = orbit.step(epoch, None);
//! assert!(step.output.is_none() && step.refused.is_none());
//! # Ok::<(), mission::MissionError>(())
//! ```

pub mod attitude;
pub mod checkpoint;
pub mod config;
pub mod devices;
pub mod error;
pub mod measurements;
pub mod orbit;
pub mod scenario;
pub mod telemetry;
pub mod wire;

pub use attitude::{AttitudeInputs, AttitudeStage, AttitudeStageState, AttitudeStep};
pub use checkpoint::Refusal;
pub use config::{
    KnownTorqueModel, REFERENCE_IGRF_DEGREE, attitude_config, boom_tracker_covariance,
    gravity_gradient_torque, inertia_matrix, known_torque_nm, magnetic_torque, orbit_config,
    orbital_period_s, prefilter_config, range_limits, scheduler_config,
};
pub use devices::{DeviceFaultsConfig, DevicesConfig};
pub use error::MissionError;
pub use measurements::{PrefilterOutputs, PrefilterStage};
pub use orbit::{OrbitFilterState, OrbitOutput, OrbitStage, OrbitStageState, OrbitStep};
pub use scenario::{DEFAULT_SCENARIO, Scenario};

/// The step of both runs, s: step k is at `t_k = epoch + k * STEP_S`, in the in-process engine
/// and in the bus run's simulator alike (the lockstep contract that makes them bit-identical).
pub const STEP_S: f64 = 1.0;
