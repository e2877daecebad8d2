//! Truth dynamics: the coupled orbit and attitude of the spacecraft, richer than the filters'
//! models (no inverse crime).
//!
//! State (13): r (GCRF, m), v (GCRF, m/s), q_body_from_eci (in nalgebra's storage order
//! x, y, z, w; integrated unnormalised and renormalised after every `advance_to`), w (body rate w.r.t. GCRF, body
//! axes, rad/s). One adaptive RK7(8) (Fehlberg, astro integrators) propagates all 13 with the
//! scenario's tight tolerance.
//!
//! - Orbit: astro's force model with EGM96 of the scenario's degree and order (>= 36), the
//!   high-precision Sun (VSOP87D) and Moon (Meeus 47) as point masses, Harris-Priester drag
//!   (co-rotating atmosphere) and SRP with the conical shadow, on attitude-independent mean
//!   areas (a cannonball: a stated approximation, so the orbit does not depend on attitude).
//! - Attitude: Euler's equations with gravity-gradient, residual-dipole x IGRF-14 (degree 13),
//!   aerodynamic and SRP torques ([`crate::attitude`]), all evaluated at every integrator stage.

use astro::atmosphere::HarrisPriester;
use astro::constants::AU_M;
use astro::eclipse::lit_fraction_conical;
use astro::forces::{
    AtmosphereModel, Drag, Environment, EphemerisPrecision, ForceModel, ForceModelConfig,
    GravityModel, ShadowModel, Srp,
};
use astro::frames::ecef_to_geodetic;
use astro::gravity::EGM96_GM;
use astro::igrf::Igrf;
use astro::integrators::{AdaptiveOptions, AdaptiveStats, Tableau, propagate_adaptive};
use astro::time::Epoch;
use astro::{AstroError, sun};
use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};

use crate::attitude::{
    RigidBody, SOLAR_PRESSURE_1AU_N_M2, aerodynamic_torque, gravity_gradient_torque,
    magnetic_torque, quaternion_rate, srp_torque,
};
use crate::error::SimError;
use crate::scenario::Scenario;

/// Length of the truth state vector.
pub const TRUTH_STATE_LEN: usize = 13;
type State = SVector<f64, TRUTH_STATE_LEN>;

/// The true state at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthState {
    /// Time of the state.
    pub t: Epoch,
    /// Position, GCRF (m).
    pub r_eci_m: Vector3<f64>,
    /// Velocity, GCRF (m/s).
    pub v_eci_m_s: Vector3<f64>,
    /// Attitude.
    pub q_body_from_eci: UnitQuaternion<f64>,
    /// Body rate w.r.t. GCRF, body axes (rad/s).
    pub w_body_rad_s: Vector3<f64>,
}

/// Spacecraft properties the attitude torques need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeModel {
    /// Mass properties.
    pub body: RigidBody,
    /// Residual dipole, body axes (A m^2).
    pub dipole_a_m2: Vector3<f64>,
    /// Centre of pressure minus centre of mass, body axes (m).
    pub cp_offset_m: Vector3<f64>,
    /// Drag coefficient of the aerodynamic torque.
    pub cd: f64,
    /// Drag area (m^2).
    pub drag_area_m2: f64,
    /// Radiation-pressure coefficient of the SRP torque.
    pub cr: f64,
    /// SRP area (m^2).
    pub srp_area_m2: f64,
    /// Include the disturbance torques (false: torque-free).
    pub torques: bool,
}

impl AttitudeModel {
    /// The scenario's spacecraft and its `truth.disturbance_torques` switch.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] for a singular inertia.
    pub fn from_scenario(scenario: &Scenario) -> Result<Self, SimError> {
        let sc = &scenario.spacecraft;
        Ok(AttitudeModel {
            body: RigidBody::new(Matrix3::from_fn(|i, j| sc.inertia_kg_m2[i][j]))?,
            dipole_a_m2: Vector3::from(sc.residual_dipole_a_m2),
            cp_offset_m: Vector3::from(sc.cp_offset_m),
            cd: sc.cd,
            drag_area_m2: sc.drag_area_m2,
            cr: sc.cr,
            srp_area_m2: sc.srp_area_m2,
            torques: scenario.truth.disturbance_torques,
        })
    }
}

/// The truth propagator (see the module documentation).
#[derive(Debug)]
pub struct Truth {
    forces_config: ForceModelConfig,
    epoch: Epoch,
    t_s: f64,
    x: State,
    forces: ForceModel,
    attitude: AttitudeModel,
    igrf: Igrf,
    atmosphere: HarrisPriester,
    options: AdaptiveOptions,
}

impl Truth {
    /// The truth of a (validated) scenario at its epoch: the orbit from its elements (RAAN
    /// from the LTAN and the Sun's right ascension at the epoch), the attitude as configured.
    ///
    /// # Errors
    /// Model construction failures ([`SimError::Astro`]) and an invalid inertia.
    pub fn new(scenario: &Scenario) -> Result<Truth, SimError> {
        let epoch = scenario.epoch()?;
        let sc = &scenario.spacecraft;
        let tr = &scenario.truth;
        let (r, v) = initial_orbit(scenario, epoch);
        let [w, x, y, z] = scenario.initial_attitude.q_body_from_eci;
        let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let w_body = Vector3::from(scenario.initial_attitude.w_body_deg_s.map(f64::to_radians));
        let forces = ForceModelConfig {
            gravity: GravityModel::Egm96 {
                degree: tr.gravity_degree,
                order: tr.gravity_degree,
            },
            sun: Some(EphemerisPrecision::High),
            moon: Some(EphemerisPrecision::High),
            drag: Some(Drag {
                cd: sc.cd,
                area_m2: sc.drag_area_m2,
                atmosphere: AtmosphereModel::HarrisPriester {
                    f107_sfu: tr.f107_sfu,
                },
            }),
            srp: Some(Srp {
                cr: sc.cr,
                area_m2: sc.srp_area_m2,
                shadow: ShadowModel::Conical,
            }),
            mass_kg: sc.mass_kg,
            eop: scenario.earth_orientation(),
        };
        let attitude = AttitudeModel::from_scenario(scenario)?;
        let options = AdaptiveOptions {
            rel_tol: tr.rel_tol,
            abs_tol: tr.abs_tol,
            initial_step_s: tr.max_step_s,
            max_step_s: tr.max_step_s,
            ..AdaptiveOptions::default()
        };
        let initial = TruthState {
            t: epoch,
            r_eci_m: r,
            v_eci_m_s: v,
            q_body_from_eci: q,
            w_body_rad_s: w_body,
        };
        Self::from_parts(initial, &forces, attitude, tr.f107_sfu, options)
    }

    /// A truth from explicit parts (for checks against other propagators with matched
    /// settings): initial state, orbit force model, attitude model, the F10.7 of the torque
    /// atmosphere and the integrator options.
    ///
    /// # Errors
    /// Model construction failures.
    pub fn from_parts(
        initial: TruthState,
        forces: &ForceModelConfig,
        attitude: AttitudeModel,
        f107_sfu: f64,
        options: AdaptiveOptions,
    ) -> Result<Truth, SimError> {
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&initial.r_eci_m);
        x.fixed_rows_mut::<3>(3).copy_from(&initial.v_eci_m_s);
        x.fixed_rows_mut::<4>(6)
            .copy_from(&initial.q_body_from_eci.coords);
        x.fixed_rows_mut::<3>(10).copy_from(&initial.w_body_rad_s);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(SimError::NonFinite("initial truth state"));
        }
        Ok(Truth {
            forces_config: *forces,
            epoch: initial.t,
            t_s: 0.0,
            x,
            forces: ForceModel::new(forces)?,
            attitude,
            igrf: Igrf::new(astro::igrf::IGRF_MAX_DEGREE)?,
            atmosphere: HarrisPriester::new(f107_sfu)?,
            options,
        })
    }

    /// The orbit force model's configuration.
    pub fn force_model_config(&self) -> ForceModelConfig {
        self.forces_config
    }

    /// The current time.
    pub fn time(&self) -> Epoch {
        self.epoch.plus_seconds(self.t_s)
    }

    /// The current state.
    pub fn state(&self) -> TruthState {
        state_of(self.time(), &self.x)
    }

    /// Propagates to `t` (not before the current time).
    ///
    /// # Errors
    /// [`SimError::TimeWentBackwards`]; integration failures and environment failures (e.g.
    /// the orbit decayed below the atmosphere table) as [`SimError::Astro`].
    pub fn advance_to(&mut self, t: Epoch) -> Result<(), SimError> {
        let Some((x, stats)) = self.propagate(t)? else {
            return Ok(());
        };
        self.x = x;
        self.t_s = t.seconds_since(self.epoch);
        if stats.last_step_s > 0.0 {
            self.options.initial_step_s = stats.last_step_s.min(self.options.max_step_s);
        }
        Ok(())
    }

    /// The state at `t` (not before the current time) without moving the truth: the next
    /// [`Self::advance_to`] continues from the current state as if this was never called, so
    /// looking at the truth between sample times does not perturb the trajectory.
    ///
    /// # Errors
    /// As [`Self::advance_to`].
    pub fn state_at(&self, t: Epoch) -> Result<TruthState, SimError> {
        Ok(match self.propagate(t)? {
            None => self.state(),
            Some((x, _)) => state_of(t, &x),
        })
    }

    /// Adaptive RK7(8) from the current state to `t`, quaternion renormalised; `None` if `t`
    /// is the current time.
    fn propagate(&self, t: Epoch) -> Result<Option<(State, AdaptiveStats)>, SimError> {
        let t1_s = t.seconds_since(self.epoch);
        if t1_s < self.t_s {
            return Err(SimError::TimeWentBackwards {
                now_s: self.t_s,
                requested_s: t1_s,
            });
        }
        if t1_s == self.t_s {
            return Ok(None);
        }
        let mut failure: Option<AstroError> = None;
        let epoch = self.epoch;
        let mut f = |t_s: f64, x: &State| -> State {
            let t = epoch.plus_seconds(t_s);
            match derivative(
                &self.forces,
                &self.attitude,
                &self.igrf,
                &self.atmosphere,
                t,
                x,
            ) {
                Ok(d) => d,
                Err(e) => {
                    failure.get_or_insert(e);
                    State::repeat(f64::NAN)
                }
            }
        };
        let result = propagate_adaptive(
            Tableau::Rkf78,
            &mut f,
            self.t_s,
            &self.x,
            t1_s,
            &self.options,
        );
        if let Some(e) = failure {
            return Err(SimError::Astro(e));
        }
        let (mut x, stats) = result?;
        let qn = x.fixed_rows::<4>(6).norm();
        x.fixed_rows_mut::<4>(6).unscale_mut(qn);
        Ok(Some((x, stats)))
    }
}

/// The [`TruthState`] of a state vector at `t`.
fn state_of(t: Epoch, x: &State) -> TruthState {
    TruthState {
        t,
        r_eci_m: x.fixed_rows::<3>(0).into_owned(),
        v_eci_m_s: x.fixed_rows::<3>(3).into_owned(),
        q_body_from_eci: UnitQuaternion::from_quaternion(Quaternion::from(
            x.fixed_rows::<4>(6).into_owned(),
        )),
        w_body_rad_s: x.fixed_rows::<3>(10).into_owned(),
    }
}

/// Derivative of the 13-state at `t`.
fn derivative(
    forces: &ForceModel,
    model: &AttitudeModel,
    igrf: &Igrf,
    atmosphere: &HarrisPriester,
    t: Epoch,
    x: &State,
) -> Result<State, AstroError> {
    let r: Vector3<f64> = x.fixed_rows::<3>(0).into_owned();
    let v: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
    let q = Quaternion::from(x.fixed_rows::<4>(6).into_owned());
    let w: Vector3<f64> = x.fixed_rows::<3>(10).into_owned();
    let env = forces.environment(t);
    let accel = forces.accel_eci(&env, &r, &v);
    let torque = if model.torques {
        disturbance_torque(
            model,
            igrf,
            atmosphere,
            t,
            &env,
            &UnitQuaternion::from_quaternion(q),
            &r,
            &v,
        )?
    } else {
        Vector3::zeros()
    };
    let mut d = State::zeros();
    d.fixed_rows_mut::<3>(0).copy_from(&v);
    d.fixed_rows_mut::<3>(3).copy_from(&accel);
    d.fixed_rows_mut::<4>(6)
        .copy_from(&quaternion_rate(&q, &w).coords);
    d.fixed_rows_mut::<3>(10)
        .copy_from(&model.body.angular_acceleration(&w, &torque));
    Ok(d)
}

/// Sum of the disturbance torques (body axes, N m) at one instant.
#[allow(clippy::too_many_arguments)]
fn disturbance_torque(
    model: &AttitudeModel,
    igrf: &Igrf,
    atmosphere: &HarrisPriester,
    t: Epoch,
    env: &Environment,
    q: &UnitQuaternion<f64>,
    r: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Result<Vector3<f64>, AstroError> {
    let m_itrf = env.gcrf_to_itrf;
    // The force model of `Truth` always includes the Sun; fall back to the series if not.
    let r_sun = env.r_sun_eci.unwrap_or_else(|| sun::position_high(t));
    let r_ecef = m_itrf * r;
    // Gravity gradient.
    let mut torque = gravity_gradient_torque(EGM96_GM, &(q * r), model.body.inertia());
    // Residual dipole in the IGRF field.
    let b_eci_t = m_itrf.transpose() * igrf.field_ecef(t, &r_ecef)? * 1e-9; // nT -> T
    torque += magnetic_torque(&model.dipole_a_m2, &(q * b_eci_t));
    // Aerodynamic, relative to the atmosphere co-rotating about the Earth's axis.
    let (_, _, alt_m) = ecef_to_geodetic(&r_ecef);
    let density = atmosphere.density(r, &r_sun, alt_m)?;
    let v_rel = v - env.earth_rate_eci.cross(r);
    torque += aerodynamic_torque(
        &model.cp_offset_m,
        density,
        model.cd,
        model.drag_area_m2,
        &(q * v_rel),
    );
    // Solar radiation pressure.
    let to_sun = r_sun - r;
    let d = to_sun.norm();
    let pressure = SOLAR_PRESSURE_1AU_N_M2 * (AU_M / d).powi(2) * lit_fraction_conical(r, &r_sun);
    torque += srp_torque(
        &model.cp_offset_m,
        pressure,
        model.cr,
        model.srp_area_m2,
        &(q * (to_sun / d)),
    );
    Ok(torque)
}

/// Initial GCRF position and velocity from the scenario's osculating elements (Vallado 2013,
/// Algorithm 10, COE2RV), with RAAN = RA_sun + (LTAN - 12 h) * 15 deg/h, the Sun's right
/// ascension from the high-precision ephemeris at the epoch (the apparent, not the mean Sun:
/// the equation of time, up to 4 deg, is inside the LTAN convention's own spread).
pub fn initial_orbit(scenario: &Scenario, epoch: Epoch) -> (Vector3<f64>, Vector3<f64>) {
    let o = &scenario.orbit;
    let s = sun::position_high(epoch);
    let raan = s.y.atan2(s.x) + ((o.ltan_h - 12.0) * 15.0).to_radians();
    keplerian_to_cartesian(
        EGM96_GM,
        scenario.semi_major_axis_m(),
        o.eccentricity,
        scenario.inclination_deg().to_radians(),
        raan,
        o.arg_perigee_deg.to_radians(),
        o.true_anomaly_deg.to_radians(),
    )
}

/// Classical elements to position and velocity (Vallado 2013, Algorithm 10): `gm` (m^3/s^2),
/// semi-major axis (m), eccentricity, inclination, RAAN, argument of perigee, true anomaly
/// (rad). Returns (r, v) in the elements' inertial frame (m, m/s).
pub fn keplerian_to_cartesian(
    gm: f64,
    a_m: f64,
    e: f64,
    i: f64,
    raan: f64,
    argp: f64,
    nu: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let p = a_m * (1.0 - e * e);
    let (sn, cn) = nu.sin_cos();
    let r_pqw = Vector3::new(cn, sn, 0.0) * (p / (1.0 + e * cn));
    let v_pqw = Vector3::new(-sn, e + cn, 0.0) * (gm / p).sqrt();
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), raan)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), i)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), argp);
    (rot * r_pqw, rot * v_pqw)
}
