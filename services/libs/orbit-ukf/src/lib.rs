//! Orbit determination for the SEAM 3U CubeSat: a 6-state unscented Kalman filter on GPS
//! navigation fixes (thesis section 3.2) and the GPS power-duty scheduler (issue 3 item 4).
//!
//! Pure library: no bus, no clock, no heap allocation per step (allocation only when the force
//! model is built). The service shell is `main.rs`.
//!
//! # API
//!
//! ```text
//! // filter.rs
//! pub struct OrbitUkfConfig { forces: ForceModelConfig, tableau: Tableau, max_step_s, process_noise_psd_m2_s3,
//!     gps_sigma_position_m, gps_sigma_velocity_m_s, gate_probability, max_time_jump_s,
//!     fix_radius_range_m: [f64; 2], fix_max_speed_m_s }
//! impl OrbitUkfConfig { pub fn seam(eop: EarthOrientation) -> Self; }        // the thesis set-up
//! pub const MIN_STEP_S: f64 = 1.0; pub const MAX_STEP_S: f64 = 120.0;          // max_step_s bounds
//! pub const MAX_STEPS_PER_PREDICTION: f64 = 21_600.0;                          // max_time_jump_s / max_step_s
//! pub struct GpsMeasurement { gps_time_s: f64, r_ecef_m: Vector3<f64>, v_ecef_m_s: Vector3<f64> }
//! pub struct OrbitUkf;
//! impl OrbitUkf {
//!     pub fn new(cfg: &OrbitUkfConfig, epoch: Epoch, x0: OrbitState, p0: OrbitCovariance) -> Result<Self, OrbitError>;
//!     pub fn from_first_fix(cfg: &OrbitUkfConfig, fix: &GpsMeasurement, inflation: f64) -> Result<Self, OrbitError>;
//!     pub fn epoch(&self) -> Epoch;  pub fn state(&self) -> &OrbitState;  pub fn covariance(&self) -> &OrbitCovariance;
//!     pub fn predict_to(&mut self, t: Epoch) -> Result<(), OrbitError>;
//!     pub fn update_gps(&mut self, fix: &GpsMeasurement) -> Result<UpdateReport<6>, OrbitError>;
//!     pub fn estimate_at(&self, t: Epoch) -> Result<(OrbitState, OrbitCovariance), OrbitError>;
//!     pub fn restore(&mut self, epoch: Epoch, x: &OrbitState, p: &OrbitCovariance) -> Result<Repair, OrbitError>;
//!     pub fn engine_stats(&self) -> &UkfStats;  pub fn stats(&self) -> &OrbitStats;  pub fn config(&self) -> &OrbitUkfConfig;
//! }
//! pub fn process_noise(psd_m2_s3: f64, dt_s: f64) -> OrbitCovariance;
//! pub fn position_sigma_3d_m(p: &OrbitCovariance) -> f64;
//!
//! // scheduler.rs
//! pub struct GpsScheduler;
//! impl GpsScheduler {
//!     pub fn new(cfg: SchedulerConfig, t0: Epoch) -> Result<Self, OrbitError>;
//!     pub fn step(&mut self, t: Epoch, predicted_sigma_m: Option<f64>) -> Result<PowerCommand, OrbitError>;
//!     pub fn next_event(&self) -> Epoch;  pub fn lookahead_s(&self) -> f64;  pub fn window_s(&self) -> f64;
//!     pub fn command(&self) -> PowerCommand;  pub fn report(&self) -> DutyReport;
//! }
//! ```
//!
//! # Examples
//!
//! ```
//! use astro::frames::{EarthOrientation, state_gcrf_to_itrf};
//! use nalgebra::Vector3;
//! use orbit_ukf::{GpsMeasurement, OrbitUkf, OrbitUkfConfig, position_sigma_3d_m};
//!
//! let config = OrbitUkfConfig::seam(EarthOrientation::default());
//! // A first fix over the equator at 600 km on a sun-synchronous pass (ECEF, m and m/s).
//! let first = GpsMeasurement {
//!     gps_time_s: 1_458_000_000.0,
//!     r_ecef_m: Vector3::new(6_978_137.0, 0.0, 0.0),
//!     v_ecef_m_s: Vector3::new(0.0, -1_534.0, 7_488.0),
//! };
//! let mut filter = OrbitUkf::from_first_fix(&config, &first, 1.0)?;
//! // A minute later the prediction has spread, and a fix that agrees with it is accepted.
//! let t1 = filter.epoch().plus_seconds(60.0);
//! let (x1, p1) = filter.estimate_at(t1)?;
//! assert!(position_sigma_3d_m(&p1) > position_sigma_3d_m(filter.covariance()));
//! let (r, v) = state_gcrf_to_itrf(
//!     t1,
//!     &config.forces.eop,
//!     &x1.fixed_rows::<3>(0).into_owned(),
//!     &x1.fixed_rows::<3>(3).into_owned(),
//! );
//! let fix = GpsMeasurement { gps_time_s: t1.gps_seconds(), r_ecef_m: r, v_ecef_m_s: v };
//! let report = filter.update_gps(&fix)?;
//! assert!(report.nis < 1e-6);
//! assert_eq!(filter.epoch(), t1);
//! # Ok::<(), orbit_ukf::OrbitError>(())
//! ```

mod error;
mod filter;
pub mod scheduler;

pub use error::OrbitError;
pub use filter::{
    GpsMeasurement, MAX_STEP_S, MAX_STEPS_PER_PREDICTION, MIN_STEP_S, OrbitCovariance, OrbitState,
    OrbitStats, OrbitUkf, OrbitUkfConfig, position_sigma_3d_m, process_noise,
};
pub use scheduler::{
    DutyReport, GpsScheduler, PowerCommand, PowerPolicy, ReceiverConfig, SchedulerConfig,
    SchedulerState,
};
