//! The scenario: everything a run needs, as one typed and validated TOML document.
//!
//! `deploy/scenarios/seam.toml` is the default; it is compiled into the crate so a binary runs
//! without its deploy folder. Every struct rejects unknown fields, and [`Scenario::validate`]
//! checks every value: an invalid one yields [`MissionError::InvalidField`] naming its dotted TOML
//! path (for example `orbit.altitude_km: must be in (100, 2000]`), and nothing starts.
//!
//! Conventions: SI units unless the field name says otherwise (`_km`, `_deg`, `_nt`, `_ma`,
//! `_arcsec`); quaternions are scalar-first `[w, x, y, z]`; `q_body_from_eci` maps ECI (GCRF)
//! vectors into body axes, `q_sensor_from_body` maps body vectors into sensor axes.

use astro::constants::ARCSEC_TO_RAD;
use astro::frames::EarthOrientation;
use astro::time::Epoch;
use serde::Deserialize;

use crate::devices::DevicesConfig;
use crate::error::MissionError;

/// The compiled-in scenario flown when none is named: SEAM (`deploy/scenarios/seam.toml`).
pub const DEFAULT_SCENARIO: &str = "seam";

/// Compiled-in scenarios, by name: `Scenario::load("seam")` needs no file system.
const BUILTIN_SCENARIOS: &[(&str, &str)] = &[(
    DEFAULT_SCENARIO,
    include_str!("../../../../deploy/scenarios/seam.toml"),
)];

/// Earth's J2 (unnormalised, EGM96: -sqrt(5) * C20bar with C20bar = -0.484165371736e-3).
const J2_EGM96: f64 = 1.082_626_683_6e-3;
const GM_EARTH_EGM96: f64 = astro::gravity::EGM96_GM;
const R_EARTH_EGM96_M: f64 = astro::gravity::EGM96_RADIUS;
/// Mean motion of the mean Sun: 2 pi per tropical year of 365.242 19 days (rad/s);
/// the nodal rate a sun-synchronous orbit must match (Vallado 2013, sec. 11.4.2).
const SUN_MEAN_MOTION_RAD_S: f64 = core::f64::consts::TAU / (365.242_19 * 86_400.0);

/// A complete simulation scenario (see the module documentation for conventions).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, reported in outputs.
    pub name: String,
    /// Scenario start, UTC ISO-8601 (`2026-03-20T00:00:00Z`).
    pub epoch_utc: String,
    /// Run length (s).
    pub duration_s: f64,
    /// Master seed: every random stream (truth perturbations, each sensor) derives from it.
    pub seed: u64,
    /// Earth orientation parameters held constant over the run.
    pub earth_orientation: EarthOrientationConfig,
    /// Initial orbit.
    pub orbit: OrbitConfig,
    /// Mass properties and surface model.
    pub spacecraft: SpacecraftConfig,
    /// Initial attitude and body rate.
    pub initial_attitude: InitialAttitudeConfig,
    /// Truth propagation settings (the world's models, richer than the filters').
    pub truth: TruthConfig,
    /// Sensor models and mountings.
    pub sensors: SensorsConfig,
    /// Filter tuning (plain numbers; the filter crates map them into their own types).
    pub filter: FilterConfig,
    /// When the GPS receiver is powered.
    pub gps_policy: GpsPolicyConfig,
    /// Where acquisition's `linux` backend finds the devices (optional: absent, none is
    /// configured; docs/devices.md).
    #[serde(default)]
    pub devices: Option<DevicesConfig>,
}

/// Earth orientation parameters (IERS), constant over a run.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarthOrientationConfig {
    /// UT1 - UTC (s), |.| < 0.9 by definition of UTC.
    pub ut1_utc_s: f64,
    /// Polar motion x (arcsec).
    pub xp_arcsec: f64,
    /// Polar motion y (arcsec).
    pub yp_arcsec: f64,
}

/// Initial osculating Keplerian elements in GCRF.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitConfig {
    /// Altitude of the semi-major axis above the EGM96 equatorial radius (km): a = R + h.
    pub altitude_km: f64,
    /// Eccentricity, [0, 0.1).
    pub eccentricity: f64,
    /// Inclination (deg); when omitted, the sun-synchronous value from J2
    /// ([`Scenario::inclination_deg`]).
    pub inclination_deg: Option<f64>,
    /// Local time of the ascending node (hours, [0, 24)); the RAAN is derived from the Sun's
    /// right ascension at the epoch: RAAN = RA_sun + (LTAN - 12 h) * 15 deg/h.
    pub ltan_h: f64,
    /// Argument of perigee (deg).
    pub arg_perigee_deg: f64,
    /// True anomaly at the epoch (deg).
    pub true_anomaly_deg: f64,
}

/// Mass properties and the surface model used for drag, SRP and their torques.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpacecraftConfig {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Mean drag cross-section (m^2), attitude-independent (cannonball) for the orbit force.
    pub drag_area_m2: f64,
    /// Mean SRP cross-section (m^2), attitude-independent for the orbit force.
    pub srp_area_m2: f64,
    /// Drag coefficient (flat plate in free-molecular flow: about 2.2).
    pub cd: f64,
    /// Radiation-pressure coefficient, [1, 2].
    pub cr: f64,
    /// Inertia tensor about the centre of mass in body axes (kg m^2), row-major, symmetric.
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Residual magnetic dipole in body axes (A m^2).
    pub residual_dipole_a_m2: [f64; 3],
    /// Centre of pressure minus centre of mass, body axes (m); the aerodynamic and SRP forces
    /// act there (one fixed point for both: a stated approximation, Wertz 1978 sec. 17.2).
    pub cp_offset_m: [f64; 3],
}

/// Initial attitude and body rate.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialAttitudeConfig {
    /// `q_body_from_eci`, scalar-first, unit norm (within 1e-6).
    pub q_body_from_eci: [f64; 4],
    /// Body rate w.r.t. ECI in body axes (deg/s).
    pub w_body_deg_s: [f64; 3],
}

/// Truth propagation settings.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthConfig {
    /// EGM96 degree and order of the truth geopotential (>= 36, richer than the filter's).
    pub gravity_degree: usize,
    /// F10.7 solar flux for the Harris-Priester atmosphere (solar flux units).
    pub f107_sfu: f64,
    /// Relative tolerance of the adaptive RK7(8) integrator.
    pub rel_tol: f64,
    /// Absolute tolerance of the adaptive RK7(8) integrator (mixed units: m, m/s, -, rad/s).
    pub abs_tol: f64,
    /// Largest step the adaptive integrator may take (s).
    pub max_step_s: f64,
    /// Include the disturbance torques (false: torque-free rigid body, for checks).
    pub disturbance_torques: bool,
}

/// All sensors.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsConfig {
    /// The 9 coarse sun sensors.
    pub sun: SunSensorConfig,
    /// The fluxgate magnetometer.
    pub magnetometer: MagnetometerConfig,
    /// The star tracker on the CubeSat frame (faster, more accurate).
    pub star_tracker_frame: StarTrackerConfig,
    /// The star tracker on the boom tip (slower, less rate-tolerant).
    pub star_tracker_boom: StarTrackerConfig,
    /// The GPS receiver.
    pub gps: GpsConfig,
}

/// Number of coarse sun sensors on SEAM (thesis sec. 3.1.2.1).
pub const SUN_SENSOR_COUNT: usize = 9;

/// Shortest sensor sampling period and truth step accepted, s. The simulator's schedules
/// count samples on the nanosecond grid of `Epoch`, so a period that rounds to 0 ns (anything
/// below 0.5 ns was accepted before) never advances and `sim::World::step` never returned
/// (found by `services/bus/tests/fuzz_scenario.rs`); 1 ms (1 kHz) is far beyond any sensor of
/// the mission.
pub const MIN_PERIOD_S: f64 = 1e-3;

/// Coarse sun sensors: photodiodes in short-circuit mode, cosine law plus Earth albedo.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SunSensorConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample period (s).
    pub period_s: f64,
    /// Short-circuit current at normal incidence at 1 AU (mA).
    pub i_max_ma: f64,
    /// White noise standard deviation per channel (mA).
    pub noise_sigma_ma: f64,
    /// Constant offset added to every channel (dark current and ADC offset, mA).
    pub bias_ma: f64,
    /// ADC step (mA).
    pub lsb_ma: f64,
    /// ADC full scale: readings saturate at this current (mA).
    pub full_scale_ma: f64,
    /// Uniform Earth albedo (Bond) on the sunlit cap, [0, 1].
    pub albedo: f64,
    /// Mountings, one per sensor.
    pub faces: [SunSensorFace; SUN_SENSOR_COUNT],
}

/// One coarse sun sensor's mounting.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SunSensorFace {
    /// Panel name (for logs).
    pub name: String,
    /// Outward normal in body axes (unit within 1e-3; normalised on use).
    pub normal: [f64; 3],
}

/// Fluxgate magnetometer, aligned with the body axes.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagnetometerConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample period (s).
    pub period_s: f64,
    /// White noise standard deviation per axis (nT).
    pub noise_sigma_nt: f64,
    /// Constant bias per axis (nT).
    pub bias_nt: [f64; 3],
    /// Measuring range: each axis saturates at +/- this (nT).
    pub range_nt: f64,
    /// ADC step (nT).
    pub lsb_nt: f64,
    /// IGRF degree of the truth field (13 = full main field).
    pub igrf_degree: usize,
}

/// A star tracker.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StarTrackerConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample period (s).
    pub period_s: f64,
    /// Mounting `q_sensor_from_body`, scalar-first, unit (within 1e-6); the boresight is the
    /// sensor +Z axis.
    pub q_sensor_from_body: [f64; 4],
    /// Noise standard deviation about the sensor x and y axes (cross-boresight, arcsec).
    pub cross_sigma_arcsec: f64,
    /// Noise standard deviation about the boresight (roll, arcsec).
    pub roll_sigma_arcsec: f64,
    /// Fixed error rotation about sensor x, y, z (residual misalignment, arcsec).
    pub bias_arcsec: [f64; 3],
    /// Output quantum of each quaternion component.
    pub quaternion_lsb: f64,
    /// Largest body-rate magnitude at which it still tracks (deg/s).
    pub max_rate_deg_s: f64,
    /// Sun exclusion half-angle about the boresight (deg).
    pub sun_exclusion_deg: f64,
    /// Earth exclusion: smallest allowed angle between the boresight and the Earth's limb (deg).
    pub earth_limb_exclusion_deg: f64,
    /// Moon exclusion half-angle about the boresight (deg).
    pub moon_exclusion_deg: f64,
}

/// GPS receiver (NovAtel OEM615-like): ECEF navigation solution.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsConfig {
    /// Whether the receiver exists (if false, it never produces fixes).
    pub enabled: bool,
    /// Fix period (s); fixes are tagged on whole multiples of it in GPS time.
    pub period_s: f64,
    /// Smallest time-to-first-fix after power-on (s).
    pub ttff_min_s: f64,
    /// Largest time-to-first-fix after power-on (s); each power-on draws uniformly between.
    pub ttff_max_s: f64,
    /// White position noise per ECEF axis (m).
    pub position_white_sigma_m: f64,
    /// White velocity noise per ECEF axis (m/s).
    pub velocity_white_sigma_m_s: f64,
    /// Stationary sigma of the first-order Gauss-Markov position error per axis (m).
    pub position_gm_sigma_m: f64,
    /// Stationary sigma of the first-order Gauss-Markov velocity error per axis (m/s).
    pub velocity_gm_sigma_m_s: f64,
    /// Correlation time of the Gauss-Markov errors (s).
    pub gm_tau_s: f64,
    /// Powered at the scenario start.
    pub initially_powered: bool,
}

/// Filter tuning for both filters.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterConfig {
    /// Attitude UKF.
    pub attitude: AttitudeFilterConfig,
    /// Orbit UKF.
    pub orbit: OrbitFilterConfig,
}

/// Attitude UKF tuning (plain numbers).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttitudeFilterConfig {
    /// Process noise PSD on the body rate, i.e. of the unmodelled angular acceleration
    /// ((rad/s^2)^2 / Hz = rad^2/s^3).
    pub q_rate_rad2_s3: f64,
    /// Process noise PSD on the attitude error angle (rad^2/s).
    pub q_attitude_rad2_s: f64,
    /// Process noise PSD on the magnetometer bias (nT^2/s).
    pub q_mag_bias_nt2_s: f64,
    /// Sun-vector measurement sigma per axis (rad, on the unit vector).
    pub r_sun_rad: f64,
    /// Magnetometer measurement sigma per axis (nT).
    pub r_mag_nt: f64,
    /// Frame star tracker sigma about sensor x, y, z (arcsec).
    pub r_star_tracker_frame_arcsec: [f64; 3],
    /// Boom star tracker sigma about sensor x, y, z (arcsec).
    pub r_star_tracker_boom_arcsec: [f64; 3],
    /// Initial attitude sigma per axis (deg).
    pub initial_sigma_attitude_deg: f64,
    /// Initial body-rate sigma per axis (deg/s).
    pub initial_sigma_rate_deg_s: f64,
    /// Initial magnetometer-bias sigma per axis (nT).
    pub initial_sigma_mag_bias_nt: f64,
    /// NIS gate: probability of accepting a consistent measurement, (0, 1).
    pub gate_probability: f64,
}

/// Orbit UKF tuning (plain numbers).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitFilterConfig {
    /// Force-model list, as `astro::forces::parse_force_list` reads it
    /// (e.g. `"egm96:18,sun,moon,drag,srp"`).
    pub force_model: String,
    /// Fixed integration step (s).
    pub step_s: f64,
    /// Process noise PSD of the unmodelled acceleration per axis (m^2/s^3).
    pub q_accel_m2_s3: f64,
    /// GPS position measurement sigma per axis (m).
    pub r_position_m: f64,
    /// GPS velocity measurement sigma per axis (m/s).
    pub r_velocity_m_s: f64,
    /// Least time between two GPS fixes the orbit filter uses (s): fixes closer to the last
    /// used one are skipped. The receiver's error is white plus a first-order Gauss-Markov
    /// process; fixes closer than its correlation time share most of the Gauss-Markov error,
    /// so a filter with white measurement noise may only use about one fix per correlation
    /// time, with `r_position_m`, `r_velocity_m_s` the root-sum-square of both parts.
    pub min_fix_spacing_s: f64,
    /// Initial position sigma per axis (m).
    pub initial_sigma_position_m: f64,
    /// Initial velocity sigma per axis (m/s).
    pub initial_sigma_velocity_m_s: f64,
    /// NIS gate: probability of accepting a consistent measurement, (0, 1).
    pub gate_probability: f64,
}

/// How the GPS receiver is duty-cycled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GpsPolicyMode {
    /// Power on every `period_s` for `on_duration_s`.
    FixedInterval,
    /// Power on when the orbit filter's position sigma exceeds `sigma_threshold_m`.
    Covariance,
}

/// GPS power policy.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsPolicyConfig {
    /// Fixed interval or covariance-driven.
    pub mode: GpsPolicyMode,
    /// Interval between power-ons in fixed-interval mode (s).
    pub period_s: f64,
    /// Time kept powered per power-on, including the time to first fix (s).
    pub on_duration_s: f64,
    /// Largest allowed fraction of time powered, (0, 1].
    pub max_duty_cycle: f64,
    /// Covariance mode: power on when the 1-sigma position error (largest axis) exceeds this (m).
    pub sigma_threshold_m: f64,
    /// Receiver power draw while on (W), for the energy budget.
    pub receiver_power_w: f64,
}

impl Scenario {
    /// Parses and validates a scenario from TOML text.
    ///
    /// # Errors
    /// [`MissionError::ScenarioSyntax`] for malformed TOML, unknown or missing fields and wrong
    /// types; [`MissionError::InvalidField`] naming the first out-of-range value.
    pub fn from_toml_str(text: &str) -> Result<Scenario, MissionError> {
        let scenario: Scenario =
            toml::from_str(text).map_err(|e| MissionError::ScenarioSyntax(e.to_string()))?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// The default SEAM scenario (`deploy/scenarios/seam.toml`, compiled in).
    ///
    /// # Errors
    /// Only if the compiled-in file is invalid, which the crate's tests rule out.
    pub fn default_seam() -> Result<Scenario, MissionError> {
        Self::load("seam")
    }

    /// Loads a compiled-in scenario by name (`"seam"` = `deploy/scenarios/seam.toml`) or, if
    /// `name_or_path` is not such a name, reads and validates that TOML file.
    ///
    /// # Errors
    /// [`MissionError::UnknownScenario`] if it is neither; otherwise as [`Self::from_toml_str`].
    pub fn load(name_or_path: &str) -> Result<Scenario, MissionError> {
        if let Some((_, text)) = BUILTIN_SCENARIOS.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml_str(text);
        }
        let text = std::fs::read_to_string(name_or_path)
            .map_err(|_| MissionError::UnknownScenario(name_or_path.to_owned()))?;
        let mut scenario = Self::from_toml_str(&text)?;
        // Device paths are relative to the scenario file's directory.
        if let Some(devices) = scenario.devices.as_mut() {
            let dir = std::path::Path::new(name_or_path).parent();
            devices.resolve_relative_to(dir.unwrap_or(std::path::Path::new("")));
        }
        Ok(scenario)
    }

    /// The TOML text [`Self::load`] reads for `name_or_path`: the compiled-in text of a name, or
    /// the file's; `None` if it is neither.
    pub fn text(name_or_path: &str) -> Option<String> {
        BUILTIN_SCENARIOS
            .iter()
            .find(|(n, _)| *n == name_or_path)
            .map(|(_, text)| (*text).to_string())
            .or_else(|| std::fs::read_to_string(name_or_path).ok())
    }

    /// [`Self::load`] of a service's `--scenario` (a name or a TOML file), or of
    /// [`DEFAULT_SCENARIO`] when it was given none.
    ///
    /// # Errors
    /// As [`Self::load`].
    pub fn load_or_default(
        name_or_path: Option<&std::path::Path>,
    ) -> Result<Scenario, MissionError> {
        match name_or_path {
            Some(path) => Self::load(&path.display().to_string()),
            None => Self::load(DEFAULT_SCENARIO),
        }
    }

    /// Names of the compiled-in scenarios.
    pub fn builtin_names() -> impl Iterator<Item = &'static str> {
        BUILTIN_SCENARIOS.iter().map(|(n, _)| *n)
    }

    /// The scenario epoch.
    ///
    /// # Errors
    /// [`MissionError::InvalidField`] (`epoch_utc`) if the string is not a valid UTC time.
    pub fn epoch(&self) -> Result<Epoch, MissionError> {
        Epoch::from_utc_iso(self.epoch_utc.trim()).map_err(|e| MissionError::InvalidField {
            field: "epoch_utc".into(),
            reason: format!("must be a UTC ISO-8601 time such as 2026-03-20T00:00:00Z ({e})"),
        })
    }

    /// The Earth orientation parameters, in the astro crate's units (s, rad).
    pub fn earth_orientation(&self) -> EarthOrientation {
        let e = &self.earth_orientation;
        EarthOrientation {
            ut1_utc_s: e.ut1_utc_s,
            xp_rad: e.xp_arcsec * ARCSEC_TO_RAD,
            yp_rad: e.yp_arcsec * ARCSEC_TO_RAD,
        }
    }

    /// Semi-major axis (m): EGM96 equatorial radius plus `orbit.altitude_km`.
    pub fn semi_major_axis_m(&self) -> f64 {
        R_EARTH_EGM96_M + self.orbit.altitude_km * 1e3
    }

    /// Inclination (deg): `orbit.inclination_deg` if given, else the sun-synchronous value
    /// from the J2 nodal regression, cos i = -2 n_sun a^(7/2) (1 - e^2)^2 / (3 J2 R^2 sqrt(mu))
    /// (Vallado 2013, eq. 11-17 solved for i). 600 km circular gives 97.79 deg.
    pub fn inclination_deg(&self) -> f64 {
        match self.orbit.inclination_deg {
            Some(i) => i,
            None => {
                sun_synchronous_inclination_deg(self.semi_major_axis_m(), self.orbit.eccentricity)
            }
        }
    }

    /// The same scenario with its initial body rate scaled to `rate_deg_s` (deg/s), its
    /// direction in body axes kept (body x if the scenario's rate is zero): the campaign's
    /// initial-rate study and `aods sim --tumble-deg-s`.
    ///
    /// # Errors
    /// [`MissionError::InvalidField`] (`initial_attitude.w_body_deg_s`) if `rate_deg_s` is
    /// negative or not finite, or if the scaled rate fails [`Self::validate`].
    pub fn with_tumble_rate(&self, rate_deg_s: f64) -> Result<Scenario, MissionError> {
        check(
            rate_deg_s.is_finite() && rate_deg_s >= 0.0,
            "initial_attitude.w_body_deg_s",
            &format!("a tumble rate of {rate_deg_s} deg/s must be finite and >= 0"),
        )?;
        let w = nalgebra::Vector3::from(self.initial_attitude.w_body_deg_s);
        let direction = w.try_normalize(0.0).unwrap_or_else(nalgebra::Vector3::x);
        let mut scaled = self.clone();
        scaled.initial_attitude.w_body_deg_s = (direction * rate_deg_s).into();
        scaled.validate()?;
        Ok(scaled)
    }

    /// Checks every value; the error names the first offending field by its TOML path.
    ///
    /// # Errors
    /// [`MissionError::InvalidField`].
    pub fn validate(&self) -> Result<(), MissionError> {
        check(!self.name.trim().is_empty(), "name", "must not be empty")?;
        let epoch = self.epoch()?;
        open_closed("duration_s", self.duration_s, 0.0, 30.0 * 86_400.0)?;
        // The run must stay inside IGRF-14's span (secular variation to 2030.0) and after
        // 2000 (the leap-second table and the EGM96/IAU 2006 models are meant for it).
        let start_year = epoch.decimal_year_utc();
        let end_year = epoch.plus_seconds(self.duration_s).decimal_year_utc();
        check(
            start_year >= 2000.0 && end_year < 2030.0,
            "epoch_utc",
            "the run must lie within 2000.0 .. 2030.0 (IGRF-14 secular variation ends 2030)",
        )?;
        self.validate_earth_orientation()?;
        self.validate_orbit()?;
        self.validate_spacecraft()?;
        self.validate_initial_attitude()?;
        self.validate_truth()?;
        self.validate_sensors()?;
        self.validate_filter()?;
        self.validate_gps_policy()?;
        match &self.devices {
            Some(devices) => devices.validate(self),
            None => Ok(()),
        }
    }

    fn validate_earth_orientation(&self) -> Result<(), MissionError> {
        let e = &self.earth_orientation;
        closed("earth_orientation.ut1_utc_s", e.ut1_utc_s, -0.9, 0.9)?;
        closed("earth_orientation.xp_arcsec", e.xp_arcsec, -1.0, 1.0)?;
        closed("earth_orientation.yp_arcsec", e.yp_arcsec, -1.0, 1.0)
    }

    fn validate_orbit(&self) -> Result<(), MissionError> {
        let o = &self.orbit;
        open_closed("orbit.altitude_km", o.altitude_km, 100.0, 2000.0)?;
        closed_open("orbit.eccentricity", o.eccentricity, 0.0, 0.1)?;
        let perigee_alt_km =
            (self.semi_major_axis_m() * (1.0 - o.eccentricity) - R_EARTH_EGM96_M) / 1e3;
        check(
            perigee_alt_km > 100.0,
            "orbit.eccentricity",
            "perigee must stay above 100 km altitude",
        )?;
        if let Some(i) = o.inclination_deg {
            closed("orbit.inclination_deg", i, 0.0, 180.0)?;
        } else {
            check(
                self.inclination_deg().is_finite(),
                "orbit.inclination_deg",
                "omitted, but no sun-synchronous inclination exists for this orbit",
            )?;
        }
        closed_open("orbit.ltan_h", o.ltan_h, 0.0, 24.0)?;
        closed_open("orbit.arg_perigee_deg", o.arg_perigee_deg, 0.0, 360.0)?;
        closed_open("orbit.true_anomaly_deg", o.true_anomaly_deg, 0.0, 360.0)
    }

    fn validate_spacecraft(&self) -> Result<(), MissionError> {
        let s = &self.spacecraft;
        open_closed("spacecraft.mass_kg", s.mass_kg, 0.0, 100.0)?;
        open_closed("spacecraft.drag_area_m2", s.drag_area_m2, 0.0, 10.0)?;
        open_closed("spacecraft.srp_area_m2", s.srp_area_m2, 0.0, 10.0)?;
        closed("spacecraft.cd", s.cd, 1.0, 4.0)?;
        closed("spacecraft.cr", s.cr, 1.0, 2.0)?;
        validate_inertia("spacecraft.inertia_kg_m2", &s.inertia_kg_m2)?;
        vector_within(
            "spacecraft.residual_dipole_a_m2",
            &s.residual_dipole_a_m2,
            1.0,
        )?;
        vector_within("spacecraft.cp_offset_m", &s.cp_offset_m, 1.0)
    }

    fn validate_initial_attitude(&self) -> Result<(), MissionError> {
        let a = &self.initial_attitude;
        unit_quaternion("initial_attitude.q_body_from_eci", &a.q_body_from_eci)?;
        vector_within("initial_attitude.w_body_deg_s", &a.w_body_deg_s, 30.0)
    }

    fn validate_truth(&self) -> Result<(), MissionError> {
        let t = &self.truth;
        let max = astro::gravity::MAX_DEGREE;
        check(
            (36..=max).contains(&t.gravity_degree),
            "truth.gravity_degree",
            &format!("must be in [36, {max}] (the truth must be richer than the filter's 18x18)"),
        )?;
        closed("truth.f107_sfu", t.f107_sfu, 65.0, 300.0)?;
        open_closed("truth.rel_tol", t.rel_tol, 1e-15, 1e-6)?;
        open_closed("truth.abs_tol", t.abs_tol, 1e-15, 1e-3)?;
        closed("truth.max_step_s", t.max_step_s, MIN_PERIOD_S, 300.0)
    }

    fn validate_sensors(&self) -> Result<(), MissionError> {
        let s = &self.sensors;
        validate_sun_sensors(&s.sun)?;
        validate_magnetometer(&s.magnetometer)?;
        validate_star_tracker("sensors.star_tracker_frame", &s.star_tracker_frame)?;
        validate_star_tracker("sensors.star_tracker_boom", &s.star_tracker_boom)?;
        validate_gps(&s.gps)
    }

    fn validate_filter(&self) -> Result<(), MissionError> {
        let a = &self.filter.attitude;
        let p = "filter.attitude";
        non_negative(&format!("{p}.q_rate_rad2_s3"), a.q_rate_rad2_s3)?;
        non_negative(&format!("{p}.q_attitude_rad2_s"), a.q_attitude_rad2_s)?;
        non_negative(&format!("{p}.q_mag_bias_nt2_s"), a.q_mag_bias_nt2_s)?;
        open_closed(&format!("{p}.r_sun_rad"), a.r_sun_rad, 0.0, 1.0)?;
        open_closed(&format!("{p}.r_mag_nt"), a.r_mag_nt, 0.0, 10_000.0)?;
        for (name, r) in [
            (
                "r_star_tracker_frame_arcsec",
                &a.r_star_tracker_frame_arcsec,
            ),
            ("r_star_tracker_boom_arcsec", &a.r_star_tracker_boom_arcsec),
        ] {
            for (axis, v) in r.iter().enumerate() {
                open_closed(&format!("{p}.{name}[{axis}]"), *v, 0.0, 36_000.0)?;
            }
        }
        open_closed(
            &format!("{p}.initial_sigma_attitude_deg"),
            a.initial_sigma_attitude_deg,
            0.0,
            180.0,
        )?;
        open_closed(
            &format!("{p}.initial_sigma_rate_deg_s"),
            a.initial_sigma_rate_deg_s,
            0.0,
            30.0,
        )?;
        open_closed(
            &format!("{p}.initial_sigma_mag_bias_nt"),
            a.initial_sigma_mag_bias_nt,
            0.0,
            64_000.0,
        )?;
        probability(&format!("{p}.gate_probability"), a.gate_probability)?;

        let o = &self.filter.orbit;
        let p = "filter.orbit";
        if let Err(e) = astro::forces::parse_force_list(&o.force_model) {
            return Err(MissionError::InvalidField {
                field: format!("{p}.force_model"),
                reason: format!("{e} (expected e.g. \"egm96:18,sun,moon,drag,srp\")"),
            });
        }
        open_closed(&format!("{p}.step_s"), o.step_s, 0.0, 600.0)?;
        non_negative(&format!("{p}.q_accel_m2_s3"), o.q_accel_m2_s3)?;
        open_closed(&format!("{p}.r_position_m"), o.r_position_m, 0.0, 10_000.0)?;
        open_closed(&format!("{p}.r_velocity_m_s"), o.r_velocity_m_s, 0.0, 100.0)?;
        closed(
            &format!("{p}.min_fix_spacing_s"),
            o.min_fix_spacing_s,
            0.0,
            86_400.0,
        )?;
        open_closed(
            &format!("{p}.initial_sigma_position_m"),
            o.initial_sigma_position_m,
            0.0,
            1e6,
        )?;
        open_closed(
            &format!("{p}.initial_sigma_velocity_m_s"),
            o.initial_sigma_velocity_m_s,
            0.0,
            1e3,
        )?;
        probability(&format!("{p}.gate_probability"), o.gate_probability)
    }

    fn validate_gps_policy(&self) -> Result<(), MissionError> {
        let g = &self.gps_policy;
        open_closed("gps_policy.period_s", g.period_s, 0.0, 86_400.0)?;
        open_closed("gps_policy.on_duration_s", g.on_duration_s, 0.0, 86_400.0)?;
        open_closed("gps_policy.max_duty_cycle", g.max_duty_cycle, 0.0, 1.0)?;
        if g.mode == GpsPolicyMode::FixedInterval {
            check(
                g.on_duration_s <= g.period_s,
                "gps_policy.on_duration_s",
                "must not exceed gps_policy.period_s",
            )?;
            check(
                g.on_duration_s / g.period_s <= g.max_duty_cycle,
                "gps_policy.on_duration_s",
                "on_duration_s / period_s exceeds gps_policy.max_duty_cycle",
            )?;
        }
        check(
            g.on_duration_s > self.sensors.gps.ttff_max_s,
            "gps_policy.on_duration_s",
            "must exceed sensors.gps.ttff_max_s, or a power-on may never get a fix",
        )?;
        open_closed(
            "gps_policy.sigma_threshold_m",
            g.sigma_threshold_m,
            0.0,
            1e6,
        )?;
        open_closed("gps_policy.receiver_power_w", g.receiver_power_w, 0.0, 20.0)
    }
}

/// Sun-synchronous inclination (deg) for semi-major axis `a_m` and eccentricity `e` from the
/// J2 nodal regression rate (Vallado 2013, eq. 11-17); NaN if none exists (a too large).
pub fn sun_synchronous_inclination_deg(a_m: f64, e: f64) -> f64 {
    let p = a_m * (1.0 - e * e);
    // dRAAN/dt = -3/2 n J2 (R/p)^2 cos i  must equal the Sun's mean motion.
    let n = (GM_EARTH_EGM96 / (a_m * a_m * a_m)).sqrt();
    let cos_i = -SUN_MEAN_MOTION_RAD_S / (1.5 * n * J2_EGM96 * (R_EARTH_EGM96_M / p).powi(2));
    cos_i.acos().to_degrees()
}

fn validate_sun_sensors(s: &SunSensorConfig) -> Result<(), MissionError> {
    let p = "sensors.sun";
    closed(&format!("{p}.period_s"), s.period_s, MIN_PERIOD_S, 3600.0)?;
    open_closed(&format!("{p}.i_max_ma"), s.i_max_ma, 0.0, 1000.0)?;
    non_negative(&format!("{p}.noise_sigma_ma"), s.noise_sigma_ma)?;
    closed(&format!("{p}.bias_ma"), s.bias_ma, -s.i_max_ma, s.i_max_ma)?;
    open_closed(&format!("{p}.lsb_ma"), s.lsb_ma, 0.0, s.i_max_ma)?;
    check(
        s.full_scale_ma.is_finite() && s.full_scale_ma >= s.i_max_ma,
        &format!("{p}.full_scale_ma"),
        "must be finite and at least sensors.sun.i_max_ma",
    )?;
    closed(&format!("{p}.albedo"), s.albedo, 0.0, 1.0)?;
    for (k, face) in s.faces.iter().enumerate() {
        check(
            !face.name.trim().is_empty(),
            &format!("{p}.faces[{k}].name"),
            "must not be empty",
        )?;
        unit_vector(&format!("{p}.faces[{k}].normal"), &face.normal)?;
    }
    Ok(())
}

fn validate_magnetometer(m: &MagnetometerConfig) -> Result<(), MissionError> {
    let p = "sensors.magnetometer";
    closed(&format!("{p}.period_s"), m.period_s, MIN_PERIOD_S, 3600.0)?;
    non_negative(&format!("{p}.noise_sigma_nt"), m.noise_sigma_nt)?;
    vector_within(&format!("{p}.bias_nt"), &m.bias_nt, 10_000.0)?;
    open_closed(&format!("{p}.range_nt"), m.range_nt, 0.0, 1e6)?;
    open_closed(&format!("{p}.lsb_nt"), m.lsb_nt, 0.0, m.range_nt)?;
    check(
        (1..=13).contains(&m.igrf_degree),
        &format!("{p}.igrf_degree"),
        "must be in [1, 13]",
    )
}

fn validate_star_tracker(p: &str, s: &StarTrackerConfig) -> Result<(), MissionError> {
    closed(&format!("{p}.period_s"), s.period_s, MIN_PERIOD_S, 3600.0)?;
    unit_quaternion(&format!("{p}.q_sensor_from_body"), &s.q_sensor_from_body)?;
    non_negative(&format!("{p}.cross_sigma_arcsec"), s.cross_sigma_arcsec)?;
    non_negative(&format!("{p}.roll_sigma_arcsec"), s.roll_sigma_arcsec)?;
    vector_within(&format!("{p}.bias_arcsec"), &s.bias_arcsec, 3600.0)?;
    open_closed(&format!("{p}.quaternion_lsb"), s.quaternion_lsb, 0.0, 1e-3)?;
    open_closed(&format!("{p}.max_rate_deg_s"), s.max_rate_deg_s, 0.0, 30.0)?;
    closed(
        &format!("{p}.sun_exclusion_deg"),
        s.sun_exclusion_deg,
        0.0,
        90.0,
    )?;
    closed(
        &format!("{p}.earth_limb_exclusion_deg"),
        s.earth_limb_exclusion_deg,
        0.0,
        90.0,
    )?;
    closed(
        &format!("{p}.moon_exclusion_deg"),
        s.moon_exclusion_deg,
        0.0,
        90.0,
    )
}

fn validate_gps(g: &GpsConfig) -> Result<(), MissionError> {
    let p = "sensors.gps";
    closed(&format!("{p}.period_s"), g.period_s, MIN_PERIOD_S, 3600.0)?;
    closed(&format!("{p}.ttff_min_s"), g.ttff_min_s, 0.0, 3600.0)?;
    closed(
        &format!("{p}.ttff_max_s"),
        g.ttff_max_s,
        g.ttff_min_s,
        3600.0,
    )?;
    non_negative(
        &format!("{p}.position_white_sigma_m"),
        g.position_white_sigma_m,
    )?;
    non_negative(
        &format!("{p}.velocity_white_sigma_m_s"),
        g.velocity_white_sigma_m_s,
    )?;
    non_negative(&format!("{p}.position_gm_sigma_m"), g.position_gm_sigma_m)?;
    non_negative(
        &format!("{p}.velocity_gm_sigma_m_s"),
        g.velocity_gm_sigma_m_s,
    )?;
    open_closed(&format!("{p}.gm_tau_s"), g.gm_tau_s, 0.0, 1e6)
}

/// The inertia must be symmetric (to 1e-9 relative) and physical: positive principal moments
/// obeying the triangle inequality (each at most the sum of the other two).
fn validate_inertia(field: &str, j: &[[f64; 3]; 3]) -> Result<(), MissionError> {
    check(
        j.iter().flatten().all(|v| v.is_finite()),
        field,
        "must be finite",
    )?;
    let m = nalgebra::Matrix3::from_fn(|r, c| j[r][c]);
    let scale = m.abs().max();
    check(
        (m - m.transpose()).abs().max() <= 1e-9 * scale,
        field,
        "must be symmetric",
    )?;
    let eig = m.symmetric_eigenvalues();
    check(
        eig.iter().all(|&l| l > 0.0),
        field,
        "must be positive definite",
    )?;
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    // Triangle inequality with a relative slack of 1e-9 for thin rods/plates.
    check(
        a <= (b + c) * (1.0 + 1e-9) && b <= (a + c) * (1.0 + 1e-9) && c <= (a + b) * (1.0 + 1e-9),
        field,
        "principal moments violate the triangle inequality (not a physical body)",
    )
}

pub(crate) fn check(ok: bool, field: &str, reason: &str) -> Result<(), MissionError> {
    if ok {
        Ok(())
    } else {
        Err(MissionError::InvalidField {
            field: field.to_owned(),
            reason: reason.to_owned(),
        })
    }
}

/// `x` in the half-open interval (lo, hi].
pub(crate) fn open_closed(field: &str, x: f64, lo: f64, hi: f64) -> Result<(), MissionError> {
    check(
        x.is_finite() && x > lo && x <= hi,
        field,
        &format!("must be in ({lo}, {hi}]"),
    )
}

/// `x` in the half-open interval [lo, hi).
fn closed_open(field: &str, x: f64, lo: f64, hi: f64) -> Result<(), MissionError> {
    check(
        x.is_finite() && x >= lo && x < hi,
        field,
        &format!("must be in [{lo}, {hi})"),
    )
}

/// `x` in the closed interval [lo, hi].
pub(crate) fn closed(field: &str, x: f64, lo: f64, hi: f64) -> Result<(), MissionError> {
    check(
        x.is_finite() && x >= lo && x <= hi,
        field,
        &format!("must be in [{lo}, {hi}]"),
    )
}

fn non_negative(field: &str, x: f64) -> Result<(), MissionError> {
    check(x.is_finite() && x >= 0.0, field, "must be finite and >= 0")
}

fn probability(field: &str, x: f64) -> Result<(), MissionError> {
    check(
        x.is_finite() && x > 0.0 && x < 1.0,
        field,
        "must be in (0, 1)",
    )
}

fn vector_within(field: &str, v: &[f64; 3], bound: f64) -> Result<(), MissionError> {
    check(
        v.iter().all(|x| x.is_finite() && x.abs() <= bound),
        field,
        &format!("each component must be finite and within [-{bound}, {bound}]"),
    )
}

fn unit_vector(field: &str, v: &[f64; 3]) -> Result<(), MissionError> {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    check(
        n.is_finite() && (n - 1.0).abs() <= 1e-3,
        field,
        "must be a unit vector (norm within 1e-3 of 1)",
    )
}

fn unit_quaternion(field: &str, q: &[f64; 4]) -> Result<(), MissionError> {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    check(
        n.is_finite() && (n - 1.0).abs() <= 1e-6,
        field,
        "must be a unit quaternion [w, x, y, z] (norm within 1e-6 of 1)",
    )
}
