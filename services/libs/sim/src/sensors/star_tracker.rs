//! Star trackers: attitude quaternion with anisotropic noise, invalid at high body rate or with
//! the Sun, the Earth's limb or the Moon inside the exclusion cones (thesis sec. 3.1.2.3: the
//! boom unit is slower and less rate-tolerant than the frame unit).
//!
//! Error model, in sensor axes (boresight = sensor +Z): the measured sensor attitude is
//! q_sensor_from_eci,meas = exp(dtheta) (x) q_sensor_from_eci, with
//! dtheta = bias + (sigma_c n_x, sigma_c n_y, sigma_r n_z), n ~ N(0, I): roll about the
//! boresight is the noisy axis (Liebe 2002, "Accuracy performance of star trackers - a
//! tutorial", IEEE TAES 38(2)). The unit reports the body attitude
//! q_body_from_eci = q_sensor_from_body^-1 (x) q_sensor_from_eci,meas (its mounting is
//! configured in the unit, as the bus payload `RawStarTracker` expects), scalar first with
//! w >= 0, each component quantised to `quaternion_lsb`.

use astro::constants::{ARCSEC_TO_RAD, WGS84_A_M};
use astro::time::Epoch;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::rng::{NoiseStream, StreamId};
use crate::scenario::StarTrackerConfig;

/// Which tracker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StarTrackerId {
    /// On the CubeSat frame (index 0 on the bus).
    Frame = 0,
    /// At the boom tip (index 1 on the bus).
    Boom = 1,
}

/// Why a solution is (in)valid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StarTrackerStatus {
    /// A valid attitude solution.
    Valid,
    /// Body rate above the tracker's tolerance (star images smear).
    RateTooHigh,
    /// The Sun is inside the exclusion cone.
    SunInExclusion,
    /// The Earth's limb is closer to the boresight than the exclusion angle.
    EarthInExclusion,
    /// The Moon is inside the exclusion cone.
    MoonInExclusion,
}

/// What the tracker sees at one instant (truth, from the world).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StarTrackerScene {
    /// True attitude.
    pub q_body_from_eci: UnitQuaternion<f64>,
    /// True body rate w.r.t. ECI, body axes (rad/s).
    pub w_body_rad_s: Vector3<f64>,
    /// Satellite position, GCRF (m).
    pub r_sat_eci_m: Vector3<f64>,
    /// Sun position, GCRF (m).
    pub r_sun_eci_m: Vector3<f64>,
    /// Moon position, GCRF (m).
    pub r_moon_eci_m: Vector3<f64>,
}

/// One star-tracker output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StarTrackerFrame {
    /// Time the solution is valid for.
    pub t: Epoch,
    /// Which tracker.
    pub tracker: StarTrackerId,
    /// Validity and its reason.
    pub status: StarTrackerStatus,
    /// Measured `q_body_from_eci`, scalar first `[w, x, y, z]`, w >= 0; all zeros when invalid.
    pub q_body_from_eci_wxyz: [f64; 4],
}

impl StarTrackerFrame {
    /// Whether the solution is valid.
    pub fn valid(&self) -> bool {
        self.status == StarTrackerStatus::Valid
    }
}

/// One star-tracker model.
#[derive(Clone, Debug)]
pub struct StarTracker {
    id: StarTrackerId,
    cfg: StarTrackerConfig,
    q_sensor_from_body: UnitQuaternion<f64>,
    noise: NoiseStream,
}

impl StarTracker {
    /// From a validated configuration and the scenario seed.
    pub fn new(id: StarTrackerId, cfg: &StarTrackerConfig, seed: u64) -> Self {
        let [w, x, y, z] = cfg.q_sensor_from_body;
        let stream = match id {
            StarTrackerId::Frame => StreamId::StarTrackerFrame,
            StarTrackerId::Boom => StreamId::StarTrackerBoom,
        };
        Self {
            id,
            cfg: cfg.clone(),
            q_sensor_from_body: UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            noise: NoiseStream::new(seed, stream),
        }
    }

    /// The mounting `q_sensor_from_body`.
    pub fn q_sensor_from_body(&self) -> UnitQuaternion<f64> {
        self.q_sensor_from_body
    }

    /// Boresight (sensor +Z) in GCRF for attitude `q_body_from_eci`.
    pub fn boresight_eci(&self, q_body_from_eci: &UnitQuaternion<f64>) -> Vector3<f64> {
        (self.q_sensor_from_body * q_body_from_eci).inverse() * Vector3::z()
    }

    /// The validity decision for a scene: rate first, then Sun, Earth limb, Moon.
    pub fn status(&self, scene: &StarTrackerScene) -> StarTrackerStatus {
        if scene.w_body_rad_s.norm() > self.cfg.max_rate_deg_s.to_radians() {
            return StarTrackerStatus::RateTooHigh;
        }
        let bore = self.boresight_eci(&scene.q_body_from_eci);
        let angle_to = |target: &Vector3<f64>| bore.angle(&(target - scene.r_sat_eci_m));
        if angle_to(&scene.r_sun_eci_m) < self.cfg.sun_exclusion_deg.to_radians() {
            return StarTrackerStatus::SunInExclusion;
        }
        let rho = scene.r_sat_eci_m.norm();
        // The WGS-84 equatorial radius: a conservative Earth disc for the limb exclusion.
        let earth_angular_radius = (WGS84_A_M / rho).min(1.0).asin();
        let to_limb = bore.angle(&-scene.r_sat_eci_m) - earth_angular_radius;
        if to_limb < self.cfg.earth_limb_exclusion_deg.to_radians() {
            return StarTrackerStatus::EarthInExclusion;
        }
        if angle_to(&scene.r_moon_eci_m) < self.cfg.moon_exclusion_deg.to_radians() {
            return StarTrackerStatus::MoonInExclusion;
        }
        StarTrackerStatus::Valid
    }

    /// One output at `t`. Noise is drawn for every sample, valid or not, so the stream stays
    /// aligned with the sample count whatever the geometry.
    pub fn sample(&mut self, t: Epoch, scene: &StarTrackerScene) -> StarTrackerFrame {
        let c = self.cfg.cross_sigma_arcsec * ARCSEC_TO_RAD;
        let r = self.cfg.roll_sigma_arcsec * ARCSEC_TO_RAD;
        let [bx, by, bz] = self.cfg.bias_arcsec.map(|b| b * ARCSEC_TO_RAD);
        let dtheta = Vector3::new(
            bx + self.noise.normal(c),
            by + self.noise.normal(c),
            bz + self.noise.normal(r),
        );
        let status = self.status(scene);
        let q_body_from_eci_wxyz = if status == StarTrackerStatus::Valid {
            let q_sensor = UnitQuaternion::from_scaled_axis(dtheta)
                * self.q_sensor_from_body
                * scene.q_body_from_eci;
            let q = (self.q_sensor_from_body.inverse() * q_sensor).into_inner();
            let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
            let lsb = self.cfg.quaternion_lsb;
            [q.w, q.i, q.j, q.k].map(|v| (sign * v / lsb).round() * lsb)
        } else {
            [0.0; 4]
        };
        StarTrackerFrame {
            t,
            tracker: self.id,
            status,
            q_body_from_eci_wxyz,
        }
    }
}
