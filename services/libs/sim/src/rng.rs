//! Seeded random streams: one independent ChaCha20 stream per consumer.
//!
//! Every stream is `ChaCha20Rng::seed_from_u64(seed)` with its own stream number
//! (`set_stream`, the ChaCha nonce), so the streams are independent and reproducible, and
//! adding a sensor (a new stream id) leaves every other sensor's noise unchanged
//! (Bernstein 2008, "ChaCha, a variant of Salsa20": the 64-bit nonce selects the stream).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;

/// Which consumer a random stream belongs to; the discriminant is the ChaCha stream number.
/// Never renumber: a new consumer takes a new number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum StreamId {
    /// The coarse sun sensors.
    SunSensors = 1,
    /// The fluxgate magnetometer.
    Magnetometer = 2,
    /// The frame-mounted star tracker.
    StarTrackerFrame = 3,
    /// The boom-mounted star tracker.
    StarTrackerBoom = 4,
    /// The GPS receiver.
    Gps = 5,
}

/// A reproducible normal-variate source for one consumer.
#[derive(Clone, Debug)]
pub struct NoiseStream {
    rng: ChaCha20Rng,
}

impl NoiseStream {
    /// The stream of `id` under the scenario's master `seed`.
    pub fn new(seed: u64, id: StreamId) -> Self {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        rng.set_stream(id as u64);
        Self { rng }
    }

    /// A standard normal variate N(0, 1) (ziggurat, rand_distr).
    pub fn standard_normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }

    /// A normal variate N(0, sigma^2).
    pub fn normal(&mut self, sigma: f64) -> f64 {
        sigma * self.standard_normal()
    }

    /// A uniform variate in [lo, hi) (returns `lo` when `hi <= lo`).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        if hi <= lo {
            lo
        } else {
            self.rng.random_range(lo..hi)
        }
    }
}

/// A first-order Gauss-Markov process x' = -x / tau + w with stationary standard deviation
/// `sigma`, sampled exactly: x(t + dt) = phi x(t) + sigma sqrt(1 - phi^2) n, phi = exp(-dt/tau)
/// (Brown and Hwang 2012, "Introduction to Random Signals and Applied Kalman Filtering",
/// 4th ed., sec. 2.9 and eq. 3.9.13).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussMarkov {
    sigma: f64,
    tau_s: f64,
    x: f64,
}

impl GaussMarkov {
    /// A process with stationary sigma `sigma` and correlation time `tau_s` (> 0), at rest.
    pub fn new(sigma: f64, tau_s: f64) -> Self {
        Self {
            sigma,
            tau_s,
            x: 0.0,
        }
    }

    /// Draws the state from the stationary distribution N(0, sigma^2).
    pub fn restart(&mut self, noise: &mut NoiseStream) {
        self.x = noise.normal(self.sigma);
    }

    /// Advances by `dt_s` (>= 0) and returns the new value.
    pub fn advance(&mut self, dt_s: f64, noise: &mut NoiseStream) -> f64 {
        let phi = (-dt_s / self.tau_s).exp();
        self.x = phi * self.x + self.sigma * (1.0 - phi * phi).sqrt() * noise.standard_normal();
        self.x
    }

    /// The current value.
    pub fn value(&self) -> f64 {
        self.x
    }
}

/// Rounds `x` to the nearest multiple of `lsb` and clamps it to [lo, hi]; returns the
/// quantised value and whether it was clamped (a saturated reading).
pub fn quantise_clamp(x: f64, lsb: f64, lo: f64, hi: f64) -> (f64, bool) {
    let q = (x / lsb).round() * lsb;
    if q > hi {
        (hi, true)
    } else if q < lo {
        (lo, true)
    } else {
        (q, false)
    }
}
