//! The world stage of the engine: truth and raw sensor samples at each step.
//!
//! **STUB** (until `sim`'s truth world lands): a two-body circular orbit, a constant body rate
//! about the body Z axis, a Sun fixed in ECI with a cylindrical shadow, a centred-dipole field,
//! cosine-law sun sensors without albedo, and white noise from a splitmix64 / Box-Muller stream
//! seeded by the run seed. It exists only so that the engine's loop, statistics, CSV, JSON and
//! reproducibility can be built and tested; it is replaced by `sim`'s world and sensors, and the
//! reference vectors it hands out are then computed by the attitude filter's own models.

use astro::time::Epoch;
use attitude_ukf::ReferenceVectors;
use nalgebra::{UnitQuaternion, Vector3};
use prefilter::AttitudeSamples;
use sim::Scenario;
use sim::scenario::SUN_SENSOR_COUNT;

/// Earth's gravitational parameter used by the stub orbit, m^3/s^2 (EGM96).
const GM_EARTH: f64 = 3.986_004_415e14;
/// Earth radius of the stub's shadow and dipole, m.
const EARTH_RADIUS_M: f64 = 6_378_136.3;
/// Equatorial surface field of the stub's centred dipole, nT (IGRF 2025 g10 magnitude order).
const DIPOLE_SURFACE_NT: f64 = 29_400.0;

/// The true state at one step (evaluation only: no flight stage reads it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Position, GCRF, m.
    pub r_eci_m: Vector3<f64>,
    /// Velocity, GCRF, m/s.
    pub v_eci_m_s: Vector3<f64>,
    /// `q_body_from_eci`.
    pub q_body_from_eci: UnitQuaternion<f64>,
    /// Body rate w.r.t. ECI, body axes, rad/s.
    pub omega_body_rad_s: Vector3<f64>,
    /// Magnetometer bias, body axes, nT.
    pub mag_bias_nt: Vector3<f64>,
    /// Fraction of the solar disc visible.
    pub lit_fraction: f64,
    /// GPS receiver powered.
    pub gps_power_on: bool,
}

/// A GPS navigation solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsSample {
    /// Position, m (**STUB**: GCRF; the receiver gives ECEF).
    pub r_m: Vector3<f64>,
    /// Velocity, m/s (**STUB**: GCRF).
    pub v_m_s: Vector3<f64>,
}

/// What the world gives the flight pipeline at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldSample {
    /// Truth, for evaluation.
    pub truth: Truth,
    /// Raw attitude-sensor samples (the prefilter's input).
    pub attitude: AttitudeSamples<SUN_SENSOR_COUNT>,
    /// GPS fix, if the receiver is powered and produced one.
    pub gps: Option<GpsSample>,
    /// **STUB**: reference vectors from the truth (the attitude filter computes its own from
    /// the orbit estimate once the astro models land).
    pub references: ReferenceVectors,
}

/// splitmix64 (Steele, Lea and Flood 2014) with Box-Muller normals: a stub noise stream.
#[derive(Clone, Debug)]
struct StubNoise(u64);

impl StubNoise {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn uniform_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self, sigma: f64) -> f64 {
        let (u1, u2) = (self.uniform_open(), self.uniform_open());
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    fn vector(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.normal(sigma), self.normal(sigma), self.normal(sigma))
    }
}

/// The stub world (see the module documentation).
#[derive(Clone, Debug)]
pub struct World {
    scenario: Scenario,
    epoch: Epoch,
    q0: UnitQuaternion<f64>,
    omega_body_rad_s: Vector3<f64>,
    orbit_p: Vector3<f64>,
    orbit_q: Vector3<f64>,
    semi_major_axis_m: f64,
    mean_motion_rad_s: f64,
    sun_eci_unit: Vector3<f64>,
    noise: StubNoise,
}

impl World {
    /// Builds the stub world of `scenario` with noise seed `seed`.
    ///
    /// # Errors
    /// A message if the scenario epoch does not parse.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Self, String> {
        let epoch =
            Epoch::from_utc_iso(&scenario.epoch_utc).map_err(|e| format!("epoch_utc: {e:?}"))?;
        let [w, x, y, z] = scenario.initial_attitude.q_body_from_eci;
        let q0 = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z));
        let rate = Vector3::from(scenario.initial_attitude.w_body_deg_s)
            .norm()
            .to_radians();
        let a = scenario.semi_major_axis_m();
        let inclination = scenario.inclination_deg().to_radians();
        Ok(Self {
            scenario: scenario.clone(),
            epoch,
            q0,
            omega_body_rad_s: Vector3::new(0.0, 0.0, rate),
            orbit_p: Vector3::x(),
            orbit_q: Vector3::new(0.0, inclination.cos(), inclination.sin()),
            semi_major_axis_m: a,
            mean_motion_rad_s: (GM_EARTH / a.powi(3)).sqrt(),
            sun_eci_unit: Vector3::new(0.3, 0.9, 0.3).normalize(),
            noise: StubNoise(seed ^ 0x5eed_0f57_0b0b_0001),
        })
    }

    /// Truth and samples at `t`, with the GPS receiver powered or not.
    pub fn step(&mut self, t: Epoch, gps_power_on: bool) -> WorldSample {
        let dt = t.seconds_since(self.epoch);
        let u = self.mean_motion_rad_s * dt;
        let a = self.semi_major_axis_m;
        let r = (self.orbit_p * u.cos() + self.orbit_q * u.sin()) * a;
        let v = (self.orbit_q * u.cos() - self.orbit_p * u.sin()) * (a * self.mean_motion_rad_s);
        // dA/dt = -[w x] A with w constant in body axes: A(t) = exp(-[w t x]) A0.
        let q = UnitQuaternion::from_scaled_axis(-self.omega_body_rad_s * dt) * self.q0;
        let along = r.dot(&self.sun_eci_unit);
        let shadowed = along < 0.0 && (r - self.sun_eci_unit * along).norm() < EARTH_RADIUS_M;
        let lit_fraction = if shadowed { 0.0 } else { 1.0 };
        let r_unit = r / r.norm();
        let dipole = -Vector3::z();
        let field_eci_nt = (r_unit * (3.0 * dipole.dot(&r_unit)) - dipole)
            * (DIPOLE_SURFACE_NT * (EARTH_RADIUS_M / r.norm()).powi(3));
        let sensors = &self.scenario.sensors;
        let bias = Vector3::from(sensors.magnetometer.bias_nt);
        let sun_body = q * self.sun_eci_unit;
        let i_max_a = sensors.sun.i_max_ma * 1e-3;
        let sun_sigma_a = sensors.sun.noise_sigma_ma * 1e-3;
        let mut currents = [0.0; SUN_SENSOR_COUNT];
        for (current, face) in currents.iter_mut().zip(&sensors.sun.faces) {
            let n = Vector3::from(face.normal).normalize();
            *current =
                i_max_a * lit_fraction * n.dot(&sun_body).max(0.0) + self.noise.normal(sun_sigma_a);
        }
        let mag = q * field_eci_nt + bias + self.noise.vector(sensors.magnetometer.noise_sigma_nt);
        let arcsec = std::f64::consts::PI / (180.0 * 3600.0);
        let mut star_tracker = |cfg: &sim::scenario::StarTrackerConfig| {
            let sigma = cfg.cross_sigma_arcsec * arcsec;
            let q_meas = UnitQuaternion::from_scaled_axis(self.noise.vector(sigma)) * q;
            cfg.enabled
                .then_some([q_meas.w, q_meas.i, q_meas.j, q_meas.k])
        };
        let star_tracker_q_wxyz = [
            star_tracker(&sensors.star_tracker_frame),
            star_tracker(&sensors.star_tracker_boom),
        ];
        let gps = (sensors.gps.enabled && gps_power_on).then(|| GpsSample {
            r_m: r + self.noise.vector(sensors.gps.position_white_sigma_m),
            v_m_s: v + self.noise.vector(sensors.gps.velocity_white_sigma_m_s),
        });
        WorldSample {
            truth: Truth {
                r_eci_m: r,
                v_eci_m_s: v,
                q_body_from_eci: q,
                omega_body_rad_s: self.omega_body_rad_s,
                mag_bias_nt: bias,
                lit_fraction,
                gps_power_on,
            },
            attitude: AttitudeSamples {
                sun_currents_a: sensors.sun.enabled.then_some(currents),
                mag_body_nt: sensors.magnetometer.enabled.then_some(mag.into()),
                star_tracker_q_wxyz,
            },
            gps,
            references: ReferenceVectors {
                sun_eci_unit: self.sun_eci_unit,
                field_eci_nt,
                lit_fraction,
            },
        }
    }
}
