//! Fluxgate magnetometer: the truth field in body axes plus bias and white noise, quantised
//! and saturated at the measuring range (thesis sec. 3.1.2.2: +/-64000 nT).
//!
//! B_meas,i = clamp(round((B_i + b_i + n_i) / lsb) lsb, -range, +range), n_i ~ N(0, sigma^2).
//! The truth field (IGRF at full degree 13) is computed by the world and passed in.

use astro::time::Epoch;
use nalgebra::Vector3;

use crate::rng::{NoiseStream, StreamId, quantise_clamp};
use crate::scenario::MagnetometerConfig;

/// One magnetometer sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagnetometerFrame {
    /// Time the reading is valid for.
    pub t: Epoch,
    /// Measured flux density, body axes (nT): bias, noise, quantisation and saturation included.
    pub b_body_nt: [f64; 3],
    /// Axes clamped at the measuring range.
    pub saturated: [bool; 3],
}

/// The fluxgate model.
#[derive(Clone, Debug)]
pub struct Magnetometer {
    cfg: MagnetometerConfig,
    noise: NoiseStream,
}

impl Magnetometer {
    /// From a validated configuration and the scenario seed.
    pub fn new(cfg: &MagnetometerConfig, seed: u64) -> Self {
        Self {
            cfg: cfg.clone(),
            noise: NoiseStream::new(seed, StreamId::Magnetometer),
        }
    }

    /// One sample at `t` of the true field `b_body_nt` (body axes, nT).
    pub fn sample(&mut self, t: Epoch, b_body_nt: &Vector3<f64>) -> MagnetometerFrame {
        let mut out = [0.0; 3];
        let mut saturated = [false; 3];
        for i in 0..3 {
            let raw =
                b_body_nt[i] + self.cfg.bias_nt[i] + self.noise.normal(self.cfg.noise_sigma_nt);
            (out[i], saturated[i]) =
                quantise_clamp(raw, self.cfg.lsb_nt, -self.cfg.range_nt, self.cfg.range_nt);
        }
        MagnetometerFrame {
            t,
            b_body_nt: out,
            saturated,
        }
    }
}
