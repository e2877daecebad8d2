//! Orbit determination for the SEAM 3U CubeSat: a 6-state unscented Kalman filter on GPS
//! navigation fixes (thesis section 3.2) and the GPS power-duty scheduler.
//!
//! Pure library: no bus, no clock, no heap allocation per step.

mod error;
mod filter;
pub mod scheduler;

pub use error::OrbitError;
pub use filter::{
    GpsMeasurement, OrbitCovariance, OrbitState, OrbitStats, OrbitUkf, OrbitUkfConfig,
    position_sigma_3d_m, process_noise,
};
pub use scheduler::{
    DutyReport, GpsScheduler, PowerCommand, PowerPolicy, ReceiverConfig, SchedulerConfig,
};
