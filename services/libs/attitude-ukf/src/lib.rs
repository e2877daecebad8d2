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
//!
//! # Examples
//!
//! ```
//! use astro::time::Epoch;
//! use attitude_ukf::{AttitudeConfig, AttitudeUkf, Measurements, ReferenceVectors};
//! use nalgebra::{UnitQuaternion, Vector3};
//!
//! let mut filter = AttitudeUkf::new(&AttitudeConfig::seam())?;
//! let t0 = Epoch::from_utc_iso("2026-03-20T00:00:00Z")?;
//! // A spacecraft at rest in an attitude the filter learns from its first star-tracker fix.
//! let q_true = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.1);
//! filter.initialise_from_star_tracker(t0, &q_true.into_inner())?;
//! // One 0.5 s step with every sensor (noise-free here): the models' reference vectors in
//! // ECI and what the sensors see in body axes.
//! let refs = ReferenceVectors {
//!     sun_eci_unit: Vector3::new(0.9, 0.4, 0.17).normalize(),
//!     field_eci_nt: Vector3::new(12_000.0, -8_000.0, 25_000.0),
//!     lit_fraction: 1.0,
//! };
//! let measurements = Measurements {
//!     star_tracker: Some(q_true.into_inner()),
//!     mag_body_nt: Some(q_true * refs.field_eci_nt),
//!     sun_body_unit: Some(q_true * refs.sun_eci_unit),
//! };
//! filter.step(t0.plus_seconds(0.5), &Vector3::zeros(), &measurements, &refs)?;
//! let estimate = filter.estimate().expect("initialised");
//! assert!(estimate.q_body_from_eci.angle_to(&q_true).to_degrees() < 0.01);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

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
    AttitudeEstimate, AttitudeUkf, FilterCounters, FilterSnapshot, GatedRuns, InitSource,
    Measurements, Sensor, SensorCounters, StepReport, TrackerSample, UpdateOutcome,
};
pub use reference::{ReferenceModel, ReferenceVectors};
