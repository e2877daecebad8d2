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
};
