//! The 9 coarse sun sensors: photodiodes in short-circuit mode on the solar panels.
//!
//! Current of sensor k (thesis sec. 3.1.2.1; Bhanderi 2005 ch. 3):
//! I_k = I_max [ f_lit (AU / d)^2 max(0, n_k . s_hat) + A_k ] + bias + noise,
//! quantised to the ADC step and clamped to [0, full scale], where f_lit is the lit fraction
//! (1 in sunlight, 0 in umbra, conical penumbra in between), d the satellite-Sun distance and
//! A_k the Earth-albedo irradiance ratio of face k ([`super::albedo`]). Over the night side the
//! reading is bias and noise only; near the terminator in umbra a face may still see sunlit
//! Earth, as a real photodiode would.

use astro::constants::AU_M;
use astro::time::Epoch;
use nalgebra::{UnitQuaternion, Vector3};

use super::albedo::albedo_irradiance_ratio;
use crate::rng::{NoiseStream, StreamId, quantise_clamp};
use crate::scenario::{SUN_SENSOR_COUNT, SunSensorConfig};

/// What the sun sensors see at one instant (truth, from the world).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunSensorScene {
    /// Satellite attitude.
    pub q_body_from_eci: UnitQuaternion<f64>,
    /// Satellite position, GCRF (m).
    pub r_sat_eci_m: Vector3<f64>,
    /// Sun position, GCRF (m).
    pub r_sun_eci_m: Vector3<f64>,
    /// Fraction of the solar disc visible from the satellite, [0, 1].
    pub lit_fraction: f64,
}

/// One sample of all 9 photocurrents, as the ADC reports them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunSensorFrame {
    /// Time the currents are valid for.
    pub t: Epoch,
    /// Photocurrent of each sensor (A), in the order of `sensors.sun.faces`.
    pub currents_a: [f64; SUN_SENSOR_COUNT],
    /// Channels clamped at 0 or at full scale.
    pub saturated: [bool; SUN_SENSOR_COUNT],
}

/// The coarse-sun-sensor array model.
#[derive(Clone, Debug)]
pub struct SunSensors {
    cfg: SunSensorConfig,
    normals_body: [Vector3<f64>; SUN_SENSOR_COUNT],
    noise: NoiseStream,
}

impl SunSensors {
    /// From a validated configuration and the scenario seed.
    pub fn new(cfg: &SunSensorConfig, seed: u64) -> Self {
        let normals_body = core::array::from_fn(|k| Vector3::from(cfg.faces[k].normal).normalize());
        Self {
            cfg: cfg.clone(),
            normals_body,
            noise: NoiseStream::new(seed, StreamId::SunSensors),
        }
    }

    /// Outward unit normals of the sensors in body axes (the mounting table).
    pub fn normals_body(&self) -> &[Vector3<f64>; SUN_SENSOR_COUNT] {
        &self.normals_body
    }

    /// Noise-free currents (mA) for a scene: the cosine law plus albedo, before bias, noise,
    /// quantisation and clamping.
    pub fn ideal_currents_ma(&self, scene: &SunSensorScene) -> [f64; SUN_SENSOR_COUNT] {
        let to_sun = scene.r_sun_eci_m - scene.r_sat_eci_m;
        let d = to_sun.norm();
        let sun_body = scene.q_body_from_eci * (to_sun / d);
        let direct = scene.lit_fraction * (AU_M / d).powi(2);
        let q_eci_from_body = scene.q_body_from_eci.inverse();
        let normals_eci = self.normals_body.map(|n| q_eci_from_body * n);
        let albedo = albedo_irradiance_ratio(
            &scene.r_sat_eci_m,
            &scene.r_sun_eci_m.normalize(),
            &normals_eci,
            self.cfg.albedo,
        );
        core::array::from_fn(|k| {
            let cosine = self.normals_body[k].dot(&sun_body).max(0.0);
            self.cfg.i_max_ma * (direct * cosine + albedo[k])
        })
    }

    /// One sample at `t`: ideal currents plus bias and noise, quantised and clamped.
    pub fn sample(&mut self, t: Epoch, scene: &SunSensorScene) -> SunSensorFrame {
        let ideal = self.ideal_currents_ma(scene);
        let mut currents_a = [0.0; SUN_SENSOR_COUNT];
        let mut saturated = [false; SUN_SENSOR_COUNT];
        for k in 0..SUN_SENSOR_COUNT {
            let raw = ideal[k] + self.cfg.bias_ma + self.noise.normal(self.cfg.noise_sigma_ma);
            let (ma, clamped) = quantise_clamp(raw, self.cfg.lsb_ma, 0.0, self.cfg.full_scale_ma);
            currents_a[k] = ma * 1e-3;
            saturated[k] = clamped;
        }
        SunSensorFrame {
            t,
            currents_a,
            saturated,
        }
    }
}
