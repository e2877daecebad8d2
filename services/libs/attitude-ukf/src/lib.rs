//! The 9-state attitude unscented Kalman filter of the AODS (thesis chapter 3.1, with the
//! errata of docs/reference.md section 2), USQUE style (Crassidis and Markley 2003): see
//! [`filter`] for the state, the process-noise model and the update scheme.
//!
//! Pure: no bus, no clock, no heap allocation per step.
//!
//! - [`quaternion`]: conventions (`v_body = q_body_from_eci * v_eci`), kinematics, GRP.
//! - [`dynamics`]: Euler's equations and their RK7(8) propagation.
//! - [`determination`]: TRIAD and QUEST.
//! - [`measurement`]: sensor models and plausibility checks.
//! - [`reference`](mod@reference): Sun direction and IGRF field in ECI for the models.
//! - [`config`]: the validated configuration.

pub mod config;
pub mod determination;
pub mod dynamics;
pub mod error;
pub mod filter;
pub mod measurement;
pub mod quaternion;
pub mod reference;

pub use config::AttitudeConfig;
pub use error::AttitudeError;
pub use filter::{
    AttitudeEstimate, AttitudeUkf, FilterCounters, InitSource, Measurements, Sensor,
    SensorCounters, StepReport, UpdateOutcome,
};
pub use reference::{ReferenceModel, ReferenceVectors};
