//! The scaffolding of the orbit-filter tests (`orbit-ukf`'s `tests/`): the SEAM orbit, a truth
//! propagator with its own (richer) force model, a seeded GPS receiver, and the filter
//! configuration under test.

use astro::forces::{
    AtmosphereModel, Drag, EphemerisPrecision, ForceModel, ForceModelConfig, GravityModel,
    ShadowModel, Srp,
};
use astro::frames::{EarthOrientation, state_gcrf_to_itrf};
use astro::integrators::{Tableau, propagate_fixed};
use astro::time::Epoch;
use nalgebra::{SMatrix, SVector, Vector3};
use orbit_ukf::{GpsMeasurement, OrbitState, OrbitUkfConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, Normal, StandardNormal};

pub const GM: f64 = 3.986_004_418e14;

/// Earth orientation used by truth, receiver and filter alike (a plausible 2026 value: the
/// filter is not tested on EOP errors here).
pub fn eop() -> EarthOrientation {
    EarthOrientation {
        ut1_utc_s: 0.05,
        xp_rad: 1.0e-6,
        yp_rad: 2.0e-6,
    }
}

pub fn t0() -> Epoch {
    Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid date")
}

/// GCRF state from Keplerian elements (a m, e, i, RAAN, argp, mean anomaly rad); Vallado
/// 2013 algorithm 10 with Kepler's equation solved by Newton's method.
pub fn keplerian_to_state(a: f64, e: f64, i: f64, raan: f64, argp: f64, m: f64) -> OrbitState {
    let mut ea = m;
    for _ in 0..30 {
        ea -= (ea - e * ea.sin() - m) / (1.0 - e * ea.cos());
    }
    let nu = 2.0 * ((1.0 + e).sqrt() * (ea / 2.0).sin()).atan2((1.0 - e).sqrt() * (ea / 2.0).cos());
    let p = a * (1.0 - e * e);
    let r_pf = Vector3::new(nu.cos(), nu.sin(), 0.0) * (p / (1.0 + e * nu.cos()));
    let v_pf = Vector3::new(-nu.sin(), e + nu.cos(), 0.0) * (GM / p).sqrt();
    let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), raan)
        * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), i)
        * nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), argp);
    let (r, v) = (rot * r_pf, rot * v_pf);
    OrbitState::new(r.x, r.y, r.z, v.x, v.y, v.z)
}

/// SEAM: 600 km sun-synchronous, i = 97.79 deg (docs/reference.md section 1).
pub fn seam_initial_state() -> OrbitState {
    keplerian_to_state(6_978_137.0, 0.001, 97.79f64.to_radians(), 1.2, 0.3, 0.1)
}

/// A deterministic truth trajectory with its own force model and fixed 20 s RK8 steps.
#[derive(Debug)]
pub struct Truth {
    pub forces: ForceModel,
    pub epoch: Epoch,
    pub state: OrbitState,
}

impl Truth {
    pub fn new(forces: ForceModel, epoch: Epoch, state: OrbitState) -> Self {
        Self {
            forces,
            epoch,
            state,
        }
    }

    pub fn advance_to(&mut self, t: Epoch) {
        let dt = t.seconds_since(self.epoch);
        if dt == 0.0 {
            return;
        }
        let (forces, epoch) = (&self.forces, self.epoch);
        let mut f = |ts: f64, x: &SVector<f64, 6>| {
            let env = forces.environment(epoch.plus_seconds(ts));
            let r = x.fixed_rows::<3>(0).into_owned();
            let v = x.fixed_rows::<3>(3).into_owned();
            let a = forces.accel_eci(&env, &r, &v);
            SVector::<f64, 6>::new(v.x, v.y, v.z, a.x, a.y, a.z)
        };
        self.state = propagate_fixed(Tableau::Dp87, &mut f, 0.0, &self.state, dt, 20.0)
            .expect("truth propagation");
        self.epoch = t;
    }
}

/// A GPS receiver: truth GCRF state -> ITRF with the full frame chain, white Gaussian noise.
#[derive(Debug)]
pub struct Receiver {
    rng: ChaCha20Rng,
    position: Normal<f64>,
    velocity: Normal<f64>,
}

impl Receiver {
    pub fn new(seed: u64, sigma_position_m: f64, sigma_velocity_m_s: f64) -> Self {
        Self {
            rng: ChaCha20Rng::seed_from_u64(seed),
            position: Normal::new(0.0, sigma_position_m).expect("valid sigma"),
            velocity: Normal::new(0.0, sigma_velocity_m_s).expect("valid sigma"),
        }
    }

    pub fn fix(&mut self, t: Epoch, truth: &OrbitState) -> GpsMeasurement {
        let r = truth.fixed_rows::<3>(0).into_owned();
        let v = truth.fixed_rows::<3>(3).into_owned();
        let (r_e, v_e) = state_gcrf_to_itrf(t, &eop(), &r, &v);
        let noise_r = Vector3::from_fn(|_, _| self.position.sample(&mut self.rng));
        let noise_v = Vector3::from_fn(|_, _| self.velocity.sample(&mut self.rng));
        GpsMeasurement {
            gps_time_s: t.gps_seconds(),
            r_ecef_m: r_e + noise_r,
            v_ecef_m_s: v_e + noise_v,
        }
    }
}

/// A zero-mean Gaussian 6-vector with the given covariance (drawn through its Cholesky factor).
pub fn gaussian6(rng: &mut ChaCha20Rng, covariance: &SMatrix<f64, 6, 6>) -> SVector<f64, 6> {
    let lower = covariance.cholesky().expect("positive definite").l();
    lower * SVector::<f64, 6>::from_fn(|_, _| StandardNormal.sample(rng))
}

/// 3D position error (m).
pub fn position_error_m(estimate: &OrbitState, truth: &OrbitState) -> f64 {
    (estimate.fixed_rows::<3>(0) - truth.fixed_rows::<3>(0)).norm()
}

/// The thesis's filter force model (`OrbitUkfConfig::seam`): EGM96 18x18, Sun and Moon
/// (low-precision series), US76 drag and SRP with a cylindrical shadow.
pub fn filter_forces() -> ForceModelConfig {
    OrbitUkfConfig::seam(eop()).forces
}

/// A richer truth than the filter's: EGM96 40x40, high-precision Sun and Moon, Harris-Priester
/// drag (F10.7 = 150 sfu) with a different Cd, SRP with a conical shadow and a different Cr.
pub fn truth_forces() -> ForceModelConfig {
    ForceModelConfig {
        gravity: GravityModel::Egm96 {
            degree: 40,
            order: 40,
        },
        sun: Some(EphemerisPrecision::High),
        moon: Some(EphemerisPrecision::High),
        drag: Some(Drag {
            cd: 2.5,
            area_m2: 0.045,
            atmosphere: AtmosphereModel::HarrisPriester { f107_sfu: 150.0 },
        }),
        srp: Some(Srp {
            cr: 1.5,
            area_m2: 0.045,
            shadow: ShadowModel::Conical,
        }),
        mass_kg: 4.0,
        eop: eop(),
    }
}

/// GPS noise of the simulated receiver, equal to the filter's R in `OrbitUkfConfig::seam`:
/// 10 m and 0.05 m/s per axis.
pub const GPS_SIGMA_POSITION_M: f64 = 10.0;
pub const GPS_SIGMA_VELOCITY_M_S: f64 = 0.05;

/// The filter configuration under test: `OrbitUkfConfig::seam` with the given force model and
/// process noise.
pub fn filter_config(forces: ForceModelConfig, process_noise_psd_m2_s3: f64) -> OrbitUkfConfig {
    OrbitUkfConfig {
        forces,
        process_noise_psd_m2_s3,
        ..OrbitUkfConfig::seam(eop())
    }
}
