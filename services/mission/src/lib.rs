//! The mission: the scenario (typed, validated TOML) and the one mapping from a scenario to each
//! flight library's configuration, shared by the in-process engine (`aods sim`) and the bus
//! services (`aods run`), so that both build the same filters and reproduce each other bit for
//! bit. Pure library: no clock, no bus, and no link to the truth simulator (`sim` depends on
//! this crate, not the other way round).
//!
//! - [`scenario`]: the scenario types (`deploy/scenarios/seam.toml` compiled in);
//! - [`config`]: scenario to [`prefilter::PrefilterConfig`], [`attitude_ukf::AttitudeConfig`]
//!   (and the boom tracker's covariance), [`orbit_ukf::OrbitUkfConfig`],
//!   [`orbit_ukf::SchedulerConfig`]; the gravity-gradient and residual-dipole torques (truth
//!   and filter) and the attitude filter's [`config::KnownTorqueModel`];
//! - [`orbit`]: the orbit stage, `OrbitUkf` on the GPS fixes with its GPS power scheduler and
//!   the output cadence and extrapolation its consumers use.

pub mod config;
pub mod error;
pub mod orbit;
pub mod scenario;
pub mod telemetry;

pub use config::{
    KnownTorqueModel, REFERENCE_IGRF_DEGREE, attitude_config, boom_tracker_covariance,
    gravity_gradient_torque, inertia_matrix, known_torque_nm, magnetic_torque, orbit_config,
    orbital_period_s, prefilter_config, scheduler_config,
};
pub use error::MissionError;
pub use scenario::{DEFAULT_SCENARIO, Scenario};

/// The step of both runs, s: step k is at `t_k = epoch + k * STEP_S`, in the in-process engine
/// and in the bus run's simulator alike (the lockstep contract that makes them bit-identical).
pub const STEP_S: f64 = 1.0;
