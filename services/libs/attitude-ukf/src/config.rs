//! Configuration of the attitude filter: plain fields (arrays and scalars with units in their
//! names, so a TOML loader maps them one to one through the serde derive), checked by
//! [`AttitudeConfig::validate`] with an error naming the field.

use astro::integrators::Tableau;
use serde::{Deserialize, Serialize};

use crate::dynamics::{MAX_STEPS_PER_PREDICTION, check_integrator_step};
use crate::error::AttitudeError;

/// Serde form of `astro::integrators::Tableau` (the astro crate has no serde dependency):
/// `"rkf78"` or `"dp87"` (serde's remote derive; a variant added to `Tableau` fails to compile
/// here until it is added too).
#[derive(Serialize, Deserialize)]
#[serde(remote = "Tableau", rename_all = "snake_case")]
enum TableauDef {
    Rkf78,
    Dp87,
}

/// Everything the attitude filter needs to know about the spacecraft, its sensors and the
/// filter tuning. Angles in radians unless the name says `_deg`; sigmas are 1-sigma.
///
/// Serialisable (serde, e.g. a TOML `[attitude]` table with exactly these field names, the
/// tableau as `"rkf78"`/`"dp87"`); unknown fields are refused. A deserialised configuration is
/// checked like any other by [`AttitudeConfig::validate`] (called by
/// [`crate::AttitudeUkf::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttitudeConfig {
    /// Inertia tensor in body axes, kg m^2 (rows).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// RK7(8) tableau used to propagate every sigma point (thesis: RK7(8)).
    #[serde(with = "TableauDef")]
    pub integrator: Tableau,
    /// Largest integrator step, s (the last step of an interval is shortened to land exactly),
    /// within [`crate::dynamics::MIN_INTEGRATOR_STEP_S`, `MAX_INTEGRATOR_STEP_S`].
    pub integrator_max_step_s: f64,
    /// White torque noise density per body axis, N m / sqrt(Hz): the disturbance torques the
    /// caller's known torque leaves out (for SEAM: drag and solar radiation pressure, and the
    /// error of the modelled gravity gradient and residual dipole). Sets the process noise;
    /// see [`crate::filter`] for the discrete model.
    pub torque_noise_nm_per_sqrt_hz: f64,
    /// Magnetometer bias random walk, nT / sqrt(s) (0 for a constant bias).
    pub mag_bias_random_walk_nt_per_sqrt_s: f64,
    /// Sun-vector noise, rad (per axis of the unit vector).
    pub sun_sigma_rad: f64,
    /// Magnetometer noise per axis, nT, including the reference-field model error.
    pub mag_sigma_nt: f64,
    /// Star-tracker noise about body x, y, z, rad (roll about the boresight is typically
    /// 5-10 times worse, docs/reference.md section 4).
    pub star_tracker_sigma_rad: [f64; 3],
    /// Probability of the chi-square NIS gate (e.g. 0.9999): innovations beyond its quantile
    /// for the measurement's dimension are rejected.
    pub gate_probability: f64,
    /// Centre weight W0 of the spherical simplex sigma points, in [0, 1).
    pub simplex_w0: f64,
    /// Initial attitude sigma per axis, rad, after a star-tracker initialisation (a QUEST
    /// initialisation takes its covariance from the observation geometry instead).
    pub initial_attitude_sigma_rad: f64,
    /// Initial body-rate sigma per axis, rad/s (the rate starts at zero: no gyro).
    pub initial_rate_sigma_rad_s: f64,
    /// Initial magnetometer-bias sigma per axis, nT (the bias starts at zero).
    pub initial_mag_bias_sigma_nt: f64,
    /// Largest accepted prediction interval, s; a longer jump is rejected with
    /// [`AttitudeError::TimeJump`]. At most [`crate::dynamics::MAX_STEPS_PER_PREDICTION`]
    /// integrator steps.
    pub max_predict_interval_s: f64,
    /// Smallest lit fraction (1 = full Sun, 0 = umbra) at which a sun vector is used.
    pub min_lit_fraction_for_sun: f64,
    /// Magnetometer range per axis, nT (+/-64 000 nT for SEAM's fluxgate, thesis 3.1.2.2).
    pub mag_axis_range_nt: f64,
    /// Smallest angle between the sun and field directions for TRIAD/QUEST, deg.
    pub min_vector_separation_deg: f64,
    /// Largest plausible body rate magnitude, rad/s. An update or prediction whose mean rate
    /// exceeds it (or is not finite) is rolled back with
    /// [`AttitudeError::ImplausibleState`]: such a rate is a divergence of the filter, not a
    /// spacecraft motion (a CubeSat's tip-off rate is a few deg/s), and left in the state it
    /// would make every later sigma-point propagation fail.
    pub max_body_rate_rad_s: f64,
    /// Longest interval between two star-tracker samples from which the body rate is
    /// acquired (no gyro: the rate comes from the quaternion sequence), s; see
    /// [`crate::filter`], "Rate acquisition and recovery".
    pub star_tracker_pair_max_interval_s: f64,
    /// Consecutive gate rejections of star-tracker samples after which the filter, which
    /// trusts the tracker, re-acquires from it (attitude, and the rate from the last pair).
    pub star_tracker_reacquire_after_gated: u32,
    /// Attitude sigma (the square root of the largest eigenvalue of the attitude covariance),
    /// rad, above which the sun and magnetometer samples of a step are applied together as one
    /// QUEST attitude measurement, linear in the state like a star tracker's, instead of two
    /// vector updates whose sigma points would straddle tens of degrees of a curved model
    /// (see [`crate::filter`], "Coarse attitude and recovery without a star tracker").
    pub coarse_attitude_sigma_rad: f64,
    /// Consecutive gate rejections of either vector sensor (or, while the attitude is coarse,
    /// of the QUEST pair) after which the next step with both checks the estimate against
    /// their QUEST pair and, if the pair is gated too, re-initialises by QUEST (see
    /// [`crate::filter`]).
    pub vector_reinitialise_after_gated: u32,
    /// How long an accepted star-tracker sample vouches for the estimate, s: within it, vector
    /// samples that contradict the estimate are gated as usual but never re-initialise the
    /// filter (a bad vector sensor must not replace a tracker attitude).
    pub star_tracker_vouches_for_s: f64,
}

impl AttitudeConfig {
    /// SEAM-like defaults: 3U inertia (0.03, 0.03, 0.01 kg m^2 order, booms ignored), sensor
    /// numbers from docs/reference.md section 4 (coarse sun sensors 1 deg, magnetometer 100 nT
    /// noise + model error, star tracker 10/10/60 arcsec), a 99.99 % gate.
    pub fn seam() -> Self {
        let arcsec = std::f64::consts::PI / (180.0 * 3600.0);
        Self {
            inertia_kg_m2: [[0.035, 0.0, 0.0], [0.0, 0.033, 0.0], [0.0, 0.0, 0.008]],
            integrator: Tableau::Dp87,
            integrator_max_step_s: 1.0,
            torque_noise_nm_per_sqrt_hz: 1e-8,
            mag_bias_random_walk_nt_per_sqrt_s: 0.0,
            sun_sigma_rad: 1f64.to_radians(),
            mag_sigma_nt: 150.0,
            star_tracker_sigma_rad: [10.0 * arcsec, 10.0 * arcsec, 60.0 * arcsec],
            gate_probability: 0.9999,
            simplex_w0: 0.5,
            initial_attitude_sigma_rad: 5f64.to_radians(),
            initial_rate_sigma_rad_s: 0.01,
            initial_mag_bias_sigma_nt: 500.0,
            max_predict_interval_s: 60.0,
            min_lit_fraction_for_sun: 0.99,
            mag_axis_range_nt: 64_000.0,
            min_vector_separation_deg: 5.0,
            // 1 rad/s = 57 deg/s, ten times a pessimistic CubeSat tip-off rate (a few deg/s),
            // and one radian per default 1 s step is still resolved by RK7(8).
            max_body_rate_rad_s: 1.0,
            // Two samples of the 0.1-0.25 Hz boom tracker; over 30 s the gyroscopic change of
            // the rate is followed by the RK7(8) shooting of the pair, not assumed constant.
            star_tracker_pair_max_interval_s: 30.0,
            // Three samples in a row beyond the 99.99 % gate: chance probability 1e-12.
            star_tracker_reacquire_after_gated: 3,
            // The outermost simplex point (4.24 sigma for L = 9, W0 = 0.5) of a 5 deg prior
            // sits at 21 deg, where a unit vector's rotation departs from its linearisation
            // by theta^3/6 = 0.49 deg, half the sun sensor's 1 deg noise. (So the 5 deg
            // `initial_attitude_sigma_rad` above is coarse until the first tracker update.)
            coarse_attitude_sigma_rad: 5f64.to_radians(),
            // Three samples in a row beyond the gate, then the pair beyond it too: chance
            // probability (1 - p)^4 for a consistent filter, 1e-12 at a 99.9 % gate.
            vector_reinitialise_after_gated: 3,
            // After a tracker fix the attitude drifts by the rate error (a pair acquisition
            // leaves about 1e-5 rad/s) and the torque noise: under 0.05 deg in 60 s, far
            // inside what 1 deg sun and 0.2 deg field directions can contradict.
            star_tracker_vouches_for_s: 60.0,
        }
    }

    /// Checks every field; the error names the first bad one. Inertia checks (symmetric,
    /// positive definite, triangle inequality) are done by [`crate::dynamics::RigidBody::new`].
    pub fn validate(&self) -> Result<(), AttitudeError> {
        let positive = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(AttitudeError::InvalidConfig {
                    field,
                    reason: "must be finite and > 0",
                })
            }
        };
        let non_negative = |field: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(AttitudeError::InvalidConfig {
                    field,
                    reason: "must be finite and >= 0",
                })
            }
        };
        let in_unit_open = |field: &'static str, v: f64, reason: &'static str| {
            if v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(AttitudeError::InvalidConfig { field, reason })
            }
        };
        check_integrator_step("integrator_max_step_s", self.integrator_max_step_s)?;
        positive(
            "torque_noise_nm_per_sqrt_hz",
            self.torque_noise_nm_per_sqrt_hz,
        )?;
        non_negative(
            "mag_bias_random_walk_nt_per_sqrt_s",
            self.mag_bias_random_walk_nt_per_sqrt_s,
        )?;
        positive("sun_sigma_rad", self.sun_sigma_rad)?;
        positive("mag_sigma_nt", self.mag_sigma_nt)?;
        for &s in &self.star_tracker_sigma_rad {
            positive("star_tracker_sigma_rad", s)?;
        }
        in_unit_open(
            "gate_probability",
            self.gate_probability,
            "must be in (0, 1)",
        )?;
        if !(self.simplex_w0 >= 0.0 && self.simplex_w0 < 1.0) {
            return Err(AttitudeError::InvalidConfig {
                field: "simplex_w0",
                reason: "must be in [0, 1)",
            });
        }
        positive(
            "initial_attitude_sigma_rad",
            self.initial_attitude_sigma_rad,
        )?;
        positive("initial_rate_sigma_rad_s", self.initial_rate_sigma_rad_s)?;
        positive("initial_mag_bias_sigma_nt", self.initial_mag_bias_sigma_nt)?;
        positive("max_predict_interval_s", self.max_predict_interval_s)?;
        let steps = self.max_predict_interval_s / self.integrator_max_step_s;
        if steps > MAX_STEPS_PER_PREDICTION {
            return Err(AttitudeError::OutOfRange {
                what: "max_predict_interval_s",
                value: self.max_predict_interval_s,
                min: 0.0,
                max: MAX_STEPS_PER_PREDICTION * self.integrator_max_step_s,
            });
        }
        if !(0.0..=1.0).contains(&self.min_lit_fraction_for_sun) {
            return Err(AttitudeError::InvalidConfig {
                field: "min_lit_fraction_for_sun",
                reason: "must be in [0, 1]",
            });
        }
        positive("mag_axis_range_nt", self.mag_axis_range_nt)?;
        positive("max_body_rate_rad_s", self.max_body_rate_rad_s)?;
        positive(
            "star_tracker_pair_max_interval_s",
            self.star_tracker_pair_max_interval_s,
        )?;
        if self.star_tracker_reacquire_after_gated == 0 {
            return Err(AttitudeError::InvalidConfig {
                field: "star_tracker_reacquire_after_gated",
                reason: "must be at least 1",
            });
        }
        positive("coarse_attitude_sigma_rad", self.coarse_attitude_sigma_rad)?;
        non_negative(
            "star_tracker_vouches_for_s",
            self.star_tracker_vouches_for_s,
        )?;
        if self.vector_reinitialise_after_gated == 0 {
            return Err(AttitudeError::InvalidConfig {
                field: "vector_reinitialise_after_gated",
                reason: "must be at least 1",
            });
        }
        if !(self.min_vector_separation_deg > 0.0 && self.min_vector_separation_deg < 90.0) {
            return Err(AttitudeError::InvalidConfig {
                field: "min_vector_separation_deg",
                reason: "must be in (0, 90)",
            });
        }
        Ok(())
    }
}
