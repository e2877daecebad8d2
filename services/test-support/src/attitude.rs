//! The closed-loop truth of the attitude-filter tests and bench (`attitude-ukf`'s `tests/` and
//! `benches/step.rs`), independent of the simulator crate: the true attitude propagated with
//! the same RK7(8) rigid-body model under a known torque plus a random disturbance torque, a
//! circular orbit, an axial dipole field, a Sun direction fixed in ECI over the few minutes of
//! a run, and noisy sensors drawn from a seeded ChaCha RNG.
//! Optionally ([`Truth::use_environment`]) the Sun, eclipse and IGRF field come from the flight
//! reference model instead, and in eclipse the sun sensor sees the Earth's albedo (nadir).

use astro::time::Epoch;
use attitude_ukf::dynamics::{RigidBody, pack_body_state, unpack_body_state};
use attitude_ukf::reference::ReferenceModel;
use attitude_ukf::{AttitudeConfig, AttitudeUkf, Measurements, ReferenceVectors, StepReport};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The true start of the closed-loop tests: an arbitrary attitude (`q_body_from_eci`) and a
/// slow tumble (0.1-0.2 deg/s per axis, rad/s), unknown to the filter.
pub fn slow_tumble_start() -> (UnitQuaternion<f64>, Vector3<f64>) {
    (
        UnitQuaternion::from_euler_angles(0.5, -0.3, 1.2),
        Vector3::new(0.003, -0.002, 0.0035),
    )
}

/// Earth's GM, m^3/s^2 (EGM96 value, docs/reference.md section 6).
const GM_EARTH: f64 = 3.986004415e14;
/// IGRF reference radius, m.
const R_REF_M: f64 = 6_371_200.0;
/// Equatorial dipole field at the reference radius, nT (IGRF g10 ~ -29 400 nT, rounded).
const DIPOLE_B0_NT: f64 = 30_000.0;

/// The known (commanded) body torque given to both the truth and the filter, N m: a slowly
/// varying magnetorquer-like profile of a few micro-N m.
pub fn known_torque(t_s: f64) -> Vector3<f64> {
    Vector3::new((0.01 * t_s).sin(), (0.013 * t_s).cos(), 0.5) * 2e-6
}

/// Sensor noise and bias of the truth.
#[derive(Clone, Copy, Debug)]
pub struct SensorTruth {
    /// Magnetometer bias, body, nT.
    pub mag_bias_nt: Vector3<f64>,
    /// Per-axis noise sigmas as in the filter configuration.
    pub sun_sigma_rad: f64,
    pub mag_sigma_nt: f64,
    pub star_tracker_sigma_rad: [f64; 3],
    /// White disturbance torque density, N m / sqrt(Hz) (unknown to the filter).
    pub torque_noise_nm_per_sqrt_hz: f64,
}

impl SensorTruth {
    /// Noise levels exactly as configured in the filter, and a bias of (400, -300, 250) nT.
    pub fn matching(config: &AttitudeConfig) -> Self {
        Self {
            mag_bias_nt: Vector3::new(400.0, -300.0, 250.0),
            sun_sigma_rad: config.sun_sigma_rad,
            mag_sigma_nt: config.mag_sigma_nt,
            star_tracker_sigma_rad: config.star_tracker_sigma_rad,
            torque_noise_nm_per_sqrt_hz: config.torque_noise_nm_per_sqrt_hz,
        }
    }
}

/// The truth: attitude, rate, orbit, environment and sensors.
#[derive(Debug)]
pub struct Truth {
    body: RigidBody,
    pub q: UnitQuaternion<f64>,
    pub w: Vector3<f64>,
    pub t_s: f64,
    pub t0: Epoch,
    sensors: SensorTruth,
    rng: ChaCha8Rng,
    orbit_radius_m: f64,
    inclination_rad: f64,
    sun_eci_unit: Vector3<f64>,
    environment: Option<ReferenceModel>,
}

impl Truth {
    pub fn new(
        config: &AttitudeConfig,
        sensors: SensorTruth,
        q0: UnitQuaternion<f64>,
        w0: Vector3<f64>,
        seed: u64,
    ) -> Self {
        let body = RigidBody::new(
            Matrix3::from_fn(|i, j| config.inertia_kg_m2[i][j]),
            config.integrator,
            config.integrator_max_step_s,
        )
        .expect("test inertia is valid");
        Self {
            body,
            q: q0,
            w: w0,
            t_s: 0.0,
            t0: Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid epoch"),
            sensors,
            rng: ChaCha8Rng::seed_from_u64(seed),
            orbit_radius_m: 6_971_000.0,
            inclination_rad: 97.79f64.to_radians(),
            sun_eci_unit: Vector3::new(0.9, 0.4, 0.17).normalize(),
            environment: None,
        }
    }

    pub fn epoch(&self) -> Epoch {
        self.t0.plus_seconds(self.t_s)
    }

    fn gaussian3(&mut self) -> Vector3<f64> {
        Vector3::from_fn(|_, _| StandardNormal.sample(&mut self.rng))
    }

    /// Advances the truth by `dt_s` under the known torque at the interval start (held, as the
    /// filter holds it) plus a disturbance torque constant over the interval with variance
    /// `sigma_L^2 / dt` per axis (the white-noise density sampled at `dt`).
    pub fn advance(&mut self, dt_s: f64) {
        self.advance_under(dt_s, &known_torque(self.t_s));
    }

    /// As [`Truth::advance`] with the known torque `known_nm` (N m) instead of the profile.
    pub fn advance_under(&mut self, dt_s: f64, known_nm: &Vector3<f64>) {
        let disturbance =
            self.gaussian3() * (self.sensors.torque_noise_nm_per_sqrt_hz / dt_s.sqrt());
        let torque = known_nm + disturbance;
        let x = self
            .body
            .propagate(&pack_body_state(&self.q, &self.w), &torque, dt_s)
            .expect("truth propagation");
        (self.q, self.w) = unpack_body_state(&x);
        self.t_s += dt_s;
    }

    pub fn position_eci_m(&self) -> Vector3<f64> {
        let n = (GM_EARTH / self.orbit_radius_m.powi(3)).sqrt();
        let u = n * self.t_s;
        let (si, ci) = self.inclination_rad.sin_cos();
        Vector3::new(u.cos(), u.sin() * ci, u.sin() * si) * self.orbit_radius_m
    }

    /// Axial dipole `B0 (R/r)^3 [3 (m.r) r - m]`, `m = -z` (Wertz 1978, appendix H).
    pub fn field_eci_nt(&self) -> Vector3<f64> {
        let r = self.position_eci_m();
        let r_hat = r.normalize();
        let m = Vector3::new(0.0, 0.0, -1.0);
        (r_hat * (3.0 * m.dot(&r_hat)) - m) * (DIPOLE_B0_NT * (R_REF_M / r.norm()).powi(3))
    }

    /// Takes the Sun, eclipse and field from `model` (IGRF at the true position) from now on.
    pub fn use_environment(&mut self, model: ReferenceModel) {
        self.environment = Some(model);
    }

    pub fn refs(&self) -> ReferenceVectors {
        match &self.environment {
            Some(model) => model
                .evaluate(self.epoch(), &self.position_eci_m())
                .expect("environment"),
            None => ReferenceVectors {
                sun_eci_unit: self.sun_eci_unit,
                field_eci_nt: self.field_eci_nt(),
                lit_fraction: 1.0,
            },
        }
    }

    pub fn star_tracker(&mut self) -> Quaternion<f64> {
        let s = self.sensors.star_tracker_sigma_rad;
        let g = self.gaussian3();
        let noise = Vector3::new(g.x * s[0], g.y * s[1], g.z * s[2]);
        (UnitQuaternion::from_scaled_axis(noise) * self.q).into_inner()
    }

    pub fn magnetometer(&mut self) -> Vector3<f64> {
        let noise = self.gaussian3() * self.sensors.mag_sigma_nt;
        self.q * self.refs().field_eci_nt + self.sensors.mag_bias_nt + noise
    }

    /// Sun sensor: the Sun direction when lit; in eclipse (lit fraction < 0.5) the photodiodes
    /// see only the Earth's albedo, so the prefilter's vector points to nadir.
    pub fn sun(&mut self) -> Vector3<f64> {
        let noise = self.gaussian3() * self.sensors.sun_sigma_rad;
        let refs = self.refs();
        let seen = if refs.lit_fraction < 0.5 {
            -self.position_eci_m().normalize()
        } else {
            refs.sun_eci_unit
        };
        (self.q * seen + noise).normalize()
    }

    /// One closed-loop step: advances the truth by `dt_s` under [`known_torque`], takes the
    /// step-`k` measurements of `periods`, lets `edit` change them (a failed sensor), and
    /// steps `filter` with them. Panics if the filter refuses the step.
    pub fn step_filter(
        &mut self,
        filter: &mut AttitudeUkf,
        k: u64,
        periods: &SensorPeriods,
        dt_s: f64,
        edit: impl FnOnce(&mut Measurements),
    ) -> StepReport {
        let torque = known_torque(self.t_s);
        self.advance(dt_s);
        let mut meas = self.measurements(k, periods);
        edit(&mut meas);
        filter
            .step(self.epoch(), &torque, &meas, &self.refs())
            .expect("step")
    }

    /// The samples due at step `k` of a run with sensor periods given in steps (0 = never).
    pub fn measurements(&mut self, k: u64, periods: &SensorPeriods) -> Measurements {
        let due = |p: u64| p != 0 && k.is_multiple_of(p);
        Measurements {
            star_tracker: due(periods.star_tracker).then(|| self.star_tracker()),
            mag_body_nt: due(periods.magnetometer).then(|| self.magnetometer()),
            sun_body_unit: due(periods.sun).then(|| self.sun()),
        }
    }
}

/// Sensor periods in filter steps (0 = sensor absent).
#[derive(Clone, Copy, Debug)]
pub struct SensorPeriods {
    pub star_tracker: u64,
    pub magnetometer: u64,
    pub sun: u64,
}
