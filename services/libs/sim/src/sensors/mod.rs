//! Sensor models: each has noise, bias, quantisation, saturation, a sample rate, a validity
//! decision and its own seeded random stream ([`crate::rng`]). They take the truth they see as
//! arguments, so each is testable alone; the [`crate::world::World`] computes those scenes.
//! Their inputs are the world's truth, finite by construction (the truth integrator and the
//! environment models reject non-finite states with an error before any sensor sees them).

pub mod albedo;
pub mod gps;
pub mod magnetometer;
pub mod star_tracker;
pub mod sun_sensors;

pub use gps::{GpsFrame, GpsReceiver, GpsState};
pub use magnetometer::{Magnetometer, MagnetometerFrame};
pub use star_tracker::{
    StarTracker, StarTrackerFrame, StarTrackerId, StarTrackerScene, StarTrackerStatus,
};
pub use sun_sensors::{SunSensorFrame, SunSensorScene, SunSensors};
