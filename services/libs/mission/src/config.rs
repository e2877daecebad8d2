//! The scenario-to-configuration mappings of the flight libraries, and the attitude filter's
//! known torque: one place, used by the in-process engine (`aods sim`) and by every bus service
//! alike, so that both build bit-identical filters from the same scenario.

use astro::forces::parse_force_list;
use astro::gravity::EGM96_GM;
use attitude_ukf::AttitudeConfig;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use orbit_ukf::{OrbitUkfConfig, PowerPolicy, ReceiverConfig, SchedulerConfig};
use prefilter::{PrefilterConfig, SensorFigures};

use crate::error::MissionError;
use crate::scenario::{GpsPolicyMode, SUN_SENSOR_COUNT, Scenario};

/// Interval between the covariance-driven scheduler's decisions while the receiver is off, s.
const DECISION_INTERVAL_S: f64 = 60.0;
/// IGRF degree of the attitude filter's reference field model (thesis 3.1.1: 13th order).
pub const REFERENCE_IGRF_DEGREE: usize = 13;
/// Radians per arcsecond.
const ARCSEC_RAD: f64 = std::f64::consts::PI / (180.0 * 3600.0);

/// Keplerian period `2 pi sqrt(a^3 / mu)` of the scenario's initial orbit, s (Vallado 2013,
/// eq. 2-82; `mu` of EGM96).
pub fn orbital_period_s(scenario: &Scenario) -> f64 {
    std::f64::consts::TAU * (scenario.semi_major_axis_m().powi(3) / EGM96_GM).sqrt()
}

/// The prefilter configuration of a scenario: its sun-sensor mounting and instrument figures
/// (mA converted to A) through [`PrefilterConfig::from_figures`].
pub fn prefilter_config(scenario: &Scenario) -> PrefilterConfig<SUN_SENSOR_COUNT> {
    let sun = &scenario.sensors.sun;
    PrefilterConfig::from_figures(&SensorFigures {
        sun_normals_body: sun.faces.clone().map(|face| Vector3::from(face.normal)),
        sun_max_current_a: sun.i_max_ma * 1e-3,
        sun_noise_sigma_a: sun.noise_sigma_ma * 1e-3,
        sun_offset_a: sun.bias_ma * 1e-3,
        sun_full_scale_a: sun.full_scale_ma * 1e-3,
        mag_range_nt: scenario.sensors.magnetometer.range_nt,
    })
}

/// The attitude filter configuration of a scenario (its `[filter.attitude]` tuning and the
/// spacecraft inertia; the rest from [`AttitudeConfig::seam`]).
///
/// The scenario gives the angular-acceleration noise PSD `q_rate` (rad^2/s^3); the filter wants
/// a torque noise density, `sqrt(q_rate) * I_mean` (N m / sqrt(Hz)) with `I_mean` the mean
/// principal moment. The frame star tracker's sigmas are used (its axes are the body axes).
pub fn attitude_config(scenario: &Scenario) -> AttitudeConfig {
    let f = &scenario.filter.attitude;
    let inertia = scenario.spacecraft.inertia_kg_m2;
    let mean_moment = (inertia[0][0] + inertia[1][1] + inertia[2][2]) / 3.0;
    AttitudeConfig {
        inertia_kg_m2: inertia,
        torque_noise_nm_per_sqrt_hz: f.q_rate_rad2_s3.sqrt() * mean_moment,
        mag_bias_random_walk_nt_per_sqrt_s: f.q_mag_bias_nt2_s.sqrt(),
        sun_sigma_rad: f.r_sun_rad,
        mag_sigma_nt: f.r_mag_nt,
        star_tracker_sigma_rad: f.r_star_tracker_frame_arcsec.map(|s| s * ARCSEC_RAD),
        gate_probability: f.gate_probability,
        initial_attitude_sigma_rad: f.initial_sigma_attitude_deg.to_radians(),
        initial_rate_sigma_rad_s: f.initial_sigma_rate_deg_s.to_radians(),
        initial_mag_bias_sigma_nt: f.initial_sigma_mag_bias_nt,
        mag_axis_range_nt: scenario.sensors.magnetometer.range_nt,
        ..AttitudeConfig::seam()
    }
}

/// The spacecraft inertia tensor of a scenario as a matrix, kg m^2 (the TOML rows are rows).
pub fn inertia_matrix(scenario: &Scenario) -> Matrix3<f64> {
    Matrix3::from(scenario.spacecraft.inertia_kg_m2).transpose()
}

/// The boom star tracker's measurement covariance in body axes, rad^2:
/// `R_body = M diag(s_x^2, s_y^2, s_roll^2) M^T` with `M` the tracker-to-body rotation (the
/// inverse of its `q_sensor_from_body`) and the sigmas of `[filter.attitude]`
/// `r_star_tracker_boom_arcsec` about the tracker's x, y and boresight z axes (the covariance
/// transformation of a rotated vector, Bar-Shalom et al. 2001, eq. 1.4.15-5).
pub fn boom_tracker_covariance(scenario: &Scenario) -> Matrix3<f64> {
    let [w, x, y, z] = scenario.sensors.star_tracker_boom.q_sensor_from_body;
    let body_from_sensor = UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z))
        .inverse()
        .to_rotation_matrix();
    let sigma = Vector3::from(scenario.filter.attitude.r_star_tracker_boom_arcsec) * ARCSEC_RAD;
    let m = body_from_sensor.matrix();
    m * Matrix3::from_diagonal(&sigma.component_mul(&sigma)) * m.transpose()
}

/// Gravity-gradient torque on a rigid body, N m: `3 mu / |r|^3 (r_hat x I r_hat)` with `r_body`
/// the position of the spacecraft in body axes (m), `gm` the Earth's gravitational parameter
/// (m^3/s^2) and `inertia` the inertia tensor (kg m^2); point-mass Earth (Wertz 1978,
/// eq. 17-32). The truth simulator's and the attitude filter's one formula.
pub fn gravity_gradient_torque(
    gm: f64,
    r_body: &Vector3<f64>,
    inertia: &Matrix3<f64>,
) -> Vector3<f64> {
    let r = r_body.norm();
    let r_hat = r_body / r;
    r_hat.cross(&(inertia * r_hat)) * (3.0 * gm / (r * r * r))
}

/// Residual-dipole torque, N m: `m x B` with `m` the spacecraft's residual magnetic dipole
/// (A m^2) and `B` the geomagnetic field (T), both in body axes (Wertz 1978, sec. 17.2,
/// "magnetic disturbance torque"). The truth simulator's and the attitude filter's one formula.
pub fn magnetic_torque(dipole_a_m2: &Vector3<f64>, b_body_t: &Vector3<f64>) -> Vector3<f64> {
    dipole_a_m2.cross(b_body_t)
}

/// Tesla per nanotesla.
const TESLA_PER_NT: f64 = 1e-9;

/// The gravity-gradient part of the attitude filter's known torque, body axes, N m:
/// [`gravity_gradient_torque`] with EGM96's `mu` at the attitude `q_body_from_eci` and the
/// position `r_eci_m` (GCRF, m). Along the SEAM truth it is 3.6e-8, 1.0e-7 and 1.3e-7 N m RMS
/// about body x, y and z (the booms).
/// [`KnownTorqueModel::torque_nm`] adds the residual dipole.
pub fn known_torque_nm(
    q_body_from_eci: &UnitQuaternion<f64>,
    r_eci_m: &Vector3<f64>,
    inertia_kg_m2: &Matrix3<f64>,
) -> Vector3<f64> {
    gravity_gradient_torque(EGM96_GM, &(q_body_from_eci * r_eci_m), inertia_kg_m2)
}

/// What the attitude filter knows of the torques on the spacecraft: the gravity gradient of
/// its inertia and the torque of its residual magnetic dipole in the reference field, both
/// spacecraft properties measured on the ground and taken from the scenario's `[spacecraft]`
/// (as the orbit filter takes the mass, areas, Cd and Cr). Not modelled: aerodynamic and SRP
/// torques (their centre of pressure is not known well enough in flight), which the process
/// noise `filter.attitude.q_rate_rad2_s3` stands for.
///
/// Why the dipole must be modelled: in SEAM's 600 km field (18 to 46 uT) the residual dipole
/// of 1.16e-3 A m^2 gives 2.7e-8 N m RMS about body x along the truth, correlated over minutes
/// (autocorrelation 0.65 at 250 s), i.e. 6.7e-7 rad/s^2 on the 0.040 kg m^2 axis. Propagated
/// from true states with the gravity gradient alone, the filter's dynamics miss the truth's
/// attitude about x by 1.3 deg RMS after 300 s and 6.0 deg after 1900 s (the boom tracker's
/// Earth-blocked gaps, once per orbit); with the dipole, by 0.29 and 1.3 deg (sim test
/// `attitude_process_noise`). No white torque noise covers the first and keeps the filter
/// consistent with samples every second.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnownTorqueModel {
    /// Inertia tensor, body axes, kg m^2.
    pub inertia_kg_m2: Matrix3<f64>,
    /// Residual magnetic dipole, body axes, A m^2.
    pub residual_dipole_a_m2: Vector3<f64>,
}

impl KnownTorqueModel {
    /// The scenario's inertia ([`inertia_matrix`]) and `spacecraft.residual_dipole_a_m2`.
    pub fn from_scenario(scenario: &Scenario) -> Self {
        Self {
            inertia_kg_m2: inertia_matrix(scenario),
            residual_dipole_a_m2: Vector3::from(scenario.spacecraft.residual_dipole_a_m2),
        }
    }

    /// The known torque, body axes, N m, at the attitude `q_body_from_eci`, the position
    /// `r_eci_m` (GCRF, m) and the reference field `field_eci_nt` (GCRF, nT; the attitude
    /// filter's `ReferenceVectors::field_eci_nt` at that position): [`known_torque_nm`] plus
    /// [`magnetic_torque`] of the residual dipole in the field rotated into body axes.
    pub fn torque_nm(
        &self,
        q_body_from_eci: &UnitQuaternion<f64>,
        r_eci_m: &Vector3<f64>,
        field_eci_nt: &Vector3<f64>,
    ) -> Vector3<f64> {
        let b_body_t = q_body_from_eci * field_eci_nt * TESLA_PER_NT;
        known_torque_nm(q_body_from_eci, r_eci_m, &self.inertia_kg_m2)
            + magnetic_torque(&self.residual_dipole_a_m2, &b_body_t)
    }
}

/// The orbit filter configuration of a scenario: its `[filter.orbit]` tuning, the force list
/// with the spacecraft's mass, areas, Cd and Cr, and the scenario's Earth orientation; the rest
/// (integrator, time-jump limit, fix plausibility bounds) from [`OrbitUkfConfig::seam`].
///
/// # Errors
/// [`MissionError::InvalidField`] (`filter.orbit.force_model`) if the force list does not parse.
pub fn orbit_config(scenario: &Scenario) -> Result<OrbitUkfConfig, MissionError> {
    let f = &scenario.filter.orbit;
    let sc = &scenario.spacecraft;
    let mut forces = parse_force_list(&f.force_model).map_err(|e| MissionError::InvalidField {
        field: "filter.orbit.force_model".into(),
        reason: e.to_string(),
    })?;
    forces.mass_kg = sc.mass_kg;
    if let Some(drag) = forces.drag.as_mut() {
        drag.cd = sc.cd;
        drag.area_m2 = sc.drag_area_m2;
    }
    if let Some(srp) = forces.srp.as_mut() {
        srp.cr = sc.cr;
        srp.area_m2 = sc.srp_area_m2;
    }
    let eop = scenario.earth_orientation();
    forces.eop = eop;
    Ok(OrbitUkfConfig {
        forces,
        max_step_s: f.step_s,
        process_noise_psd_m2_s3: f.q_accel_m2_s3,
        gps_sigma_position_m: f.r_position_m,
        gps_sigma_velocity_m_s: f.r_velocity_m_s,
        gate_probability: f.gate_probability,
        ..OrbitUkfConfig::seam(eop)
    })
}

/// The GPS scheduler configuration of a scenario: the window is the worst-case time to first
/// fix plus as many fix intervals as fit in `gps_policy.on_duration_s` (at least one).
pub fn scheduler_config(scenario: &Scenario) -> SchedulerConfig {
    let gps = &scenario.sensors.gps;
    let policy = &scenario.gps_policy;
    let fixes = ((policy.on_duration_s - gps.ttff_max_s) / gps.period_s)
        .floor()
        .max(1.0) as u32;
    SchedulerConfig {
        receiver: ReceiverConfig {
            power_w: policy.receiver_power_w,
            ttff_s: gps.ttff_max_s,
            fix_interval_s: gps.period_s,
        },
        policy: match policy.mode {
            GpsPolicyMode::FixedInterval => PowerPolicy::FixedInterval {
                period_s: policy.period_s,
                fixes_per_window: fixes,
            },
            GpsPolicyMode::Covariance => PowerPolicy::CovarianceDriven {
                sigma_threshold_m: policy.sigma_threshold_m,
                fixes_per_window: fixes,
                decision_interval_s: DECISION_INTERVAL_S,
            },
        },
        duty_budget: policy.max_duty_cycle,
        orbit_period_s: orbital_period_s(scenario),
    }
}

/// The acquisition step's instrument ranges for the scenario: the sun sensors' ADC full scale,
/// the magnetometer's range, a LEO radius band (6 378 km to 42 164 km, i.e. surface to GEO),
/// 11.2 km/s (escape speed at the surface bounds any orbit), quaternions unit to 1e-3 (a
/// 16-bit quantised output is unit to ~1e-4), and 1 s between GPS tag and latch time.
pub fn range_limits(scenario: &Scenario) -> acquisition::RangeLimits {
    acquisition::RangeLimits {
        sun_current_full_scale_a: scenario.sensors.sun.full_scale_ma * 1e-3,
        mag_range_nT: scenario.sensors.magnetometer.range_nt,
        quaternion_norm_tolerance: 1e-3,
        gps_radius_min_m: 6_378_137.0,
        gps_radius_max_m: 42_164_000.0,
        gps_speed_max_m_s: 11_200.0,
        gps_time_tag_tolerance_s: 1.0,
    }
}
