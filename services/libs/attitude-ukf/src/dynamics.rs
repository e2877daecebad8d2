//! Rigid-body attitude dynamics: Euler's equations and quaternion kinematics.
//!
//! Euler's equations in body axes, `I dw/dt = -w x (I w) + L` (Markley and Crassidis 2014,
//! eq. 3.81; the thesis eqs. 3.4/3.8 print the wrong sign, erratum 3 of docs/reference.md, the
//! component form 3.5-3.7 is right), with a full (not necessarily principal) inertia tensor
//! and a known body torque `L` held constant over a propagation interval (zero-order hold).
//! Kinematics as in [`crate::quaternion::quaternion_rate`]. The propagated state is
//! `[q_w, q_x, q_y, q_z, w_x, w_y, w_z]` (scalar-first `q_body_from_eci`, rad/s), integrated
//! with the RK7(8) fixed-step integrators of the astro crate; the quaternion is renormalised
//! once at the end of each interval.

use astro::integrators::{self, Tableau};
use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};

use crate::error::AttitudeError;
use crate::quaternion::quaternion_rate;

/// Size of the propagated rigid-body state `[q (4, scalar first), w (3)]`.
pub const BODY_STATE_DIM: usize = 7;

/// The propagated rigid-body state `[q_w, q_x, q_y, q_z, w_x, w_y, w_z]`.
pub type BodyState = SVector<f64, BODY_STATE_DIM>;

/// Packs `q_body_from_eci` and the body rate (rad/s) into a [`BodyState`].
pub fn pack_body_state(q: &UnitQuaternion<f64>, w_body_rad_s: &Vector3<f64>) -> BodyState {
    BodyState::from([
        q.w,
        q.i,
        q.j,
        q.k,
        w_body_rad_s.x,
        w_body_rad_s.y,
        w_body_rad_s.z,
    ])
}

/// Unpacks a [`BodyState`], renormalising the quaternion.
pub fn unpack_body_state(x: &BodyState) -> (UnitQuaternion<f64>, Vector3<f64>) {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(x[0], x[1], x[2], x[3]));
    (q, Vector3::new(x[4], x[5], x[6]))
}

/// A rigid spacecraft: inertia tensor in body axes and the integrator settings used to
/// propagate it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    inertia_kg_m2: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    tableau: Tableau,
    max_step_s: f64,
}

/// Smallest accepted RK7(8) step, s. A smaller step would make a prediction of the longest
/// accepted interval take too long (see [`MAX_STEPS_PER_PREDICTION`]); a step costs about
/// 6 us for the 11 sigma points on this project's machine (attitude bench).
pub const MIN_INTEGRATOR_STEP_S: f64 = 1e-3;
/// Largest accepted RK7(8) step, s: ten times the SEAM default of 1 s, beyond which the
/// fixed-step propagation of a tumbling CubeSat is no longer the RK7(8) of thesis 3.1.
pub const MAX_INTEGRATOR_STEP_S: f64 = 10.0;
/// Largest number of integrator steps one prediction may need,
/// `max_predict_interval_s / integrator_max_step_s` (checked by
/// [`crate::AttitudeConfig::validate`]): 60 000 steps, about 0.4 s at 6 us a step, bounds the
/// time a step of the flight service can take (60 s at the smallest step).
pub const MAX_STEPS_PER_PREDICTION: f64 = 60_000.0;

/// Checks an integrator step against [`MIN_INTEGRATOR_STEP_S`] and [`MAX_INTEGRATOR_STEP_S`];
/// NaN is out of range too. Error: [`AttitudeError::OutOfRange`] naming the field.
pub fn check_integrator_step(field: &'static str, step_s: f64) -> Result<(), AttitudeError> {
    if (MIN_INTEGRATOR_STEP_S..=MAX_INTEGRATOR_STEP_S).contains(&step_s) {
        Ok(())
    } else {
        Err(AttitudeError::OutOfRange {
            what: field,
            value: step_s,
            min: MIN_INTEGRATOR_STEP_S,
            max: MAX_INTEGRATOR_STEP_S,
        })
    }
}

impl RigidBody {
    /// Builds a rigid body from its inertia tensor (kg m^2, body axes) and the RK7(8) tableau
    /// and maximum step (s, within [`MIN_INTEGRATOR_STEP_S`, `MAX_INTEGRATOR_STEP_S`]) used by
    /// [`RigidBody::propagate`].
    ///
    /// The tensor must be finite, symmetric (to 1e-9 relative), positive definite and obey the
    /// triangle inequality of principal moments (each at most the sum of the other two, with a
    /// 1e-9 relative margin), which every physical body satisfies (Markley and Crassidis 2014,
    /// chapter 3).
    pub fn new(
        inertia_kg_m2: Matrix3<f64>,
        tableau: Tableau,
        max_step_s: f64,
    ) -> Result<Self, AttitudeError> {
        const FIELD: &str = "inertia_kg_m2";
        if !inertia_kg_m2.iter().all(|v| v.is_finite()) {
            return Err(AttitudeError::NonFinite(FIELD));
        }
        let scale = inertia_kg_m2.abs().max();
        if (inertia_kg_m2 - inertia_kg_m2.transpose()).abs().max() > 1e-9 * scale {
            return Err(AttitudeError::InvalidConfig {
                field: FIELD,
                reason: "not symmetric",
            });
        }
        let moments = inertia_kg_m2.symmetric_eigenvalues();
        if moments.min() <= 0.0 {
            return Err(AttitudeError::InvalidConfig {
                field: FIELD,
                reason: "not positive definite",
            });
        }
        let sum = moments.sum();
        if moments.iter().any(|&m| m > (sum - m) * (1.0 + 1e-9)) {
            return Err(AttitudeError::InvalidConfig {
                field: FIELD,
                reason: "principal moments violate the triangle inequality",
            });
        }
        let Some(inertia_inv) = inertia_kg_m2.try_inverse() else {
            return Err(AttitudeError::InvalidConfig {
                field: FIELD,
                reason: "singular",
            });
        };
        check_integrator_step("max_step_s", max_step_s)?;
        Ok(Self {
            inertia_kg_m2,
            inertia_inv,
            tableau,
            max_step_s,
        })
    }

    /// Inertia tensor, kg m^2, body axes.
    pub fn inertia_kg_m2(&self) -> &Matrix3<f64> {
        &self.inertia_kg_m2
    }

    /// Inverse inertia tensor, 1/(kg m^2).
    pub fn inertia_inv(&self) -> &Matrix3<f64> {
        &self.inertia_inv
    }

    /// Angular acceleration `dw/dt = I^-1 (-w x (I w) + L)`, rad/s^2, for the body rate
    /// `w_body_rad_s` and body torque `torque_body_nm` (N m). Erratum 3 sign.
    pub fn angular_acceleration(
        &self,
        w_body_rad_s: &Vector3<f64>,
        torque_body_nm: &Vector3<f64>,
    ) -> Vector3<f64> {
        let h = self.inertia_kg_m2 * w_body_rad_s;
        self.inertia_inv * (torque_body_nm - w_body_rad_s.cross(&h))
    }

    /// Time derivative of a [`BodyState`] under the body torque `torque_body_nm` (N m).
    pub fn derivative(&self, x: &BodyState, torque_body_nm: &Vector3<f64>) -> BodyState {
        let q = Quaternion::new(x[0], x[1], x[2], x[3]);
        let w = Vector3::new(x[4], x[5], x[6]);
        let dq = quaternion_rate(&q, &w);
        let dw = self.angular_acceleration(&w, torque_body_nm);
        BodyState::from([dq.w, dq.i, dq.j, dq.k, dw.x, dw.y, dw.z])
    }

    /// Propagates a [`BodyState`] over `dt_s` seconds (>= 0) under a torque held constant, with
    /// the fixed-step RK7(8) of the astro crate (steps of at most `max_step_s`, the last one
    /// shortened to land exactly on `dt_s`). The returned quaternion part is renormalised.
    /// Errors: a non-finite input or result (from the integrator).
    pub fn propagate(
        &self,
        x0: &BodyState,
        torque_body_nm: &Vector3<f64>,
        dt_s: f64,
    ) -> Result<BodyState, AttitudeError> {
        let mut f = |_t: f64, x: &BodyState| self.derivative(x, torque_body_nm);
        let mut x =
            integrators::propagate_fixed(self.tableau, &mut f, 0.0, x0, dt_s, self.max_step_s)?;
        let norm = x.fixed_rows::<4>(0).norm();
        x.fixed_rows_mut::<4>(0).unscale_mut(norm);
        Ok(x)
    }

    /// Rotational kinetic energy `1/2 w . I w`, J.
    pub fn kinetic_energy_j(&self, w_body_rad_s: &Vector3<f64>) -> f64 {
        0.5 * w_body_rad_s.dot(&(self.inertia_kg_m2 * w_body_rad_s))
    }

    /// Angular momentum in ECI axes, `A^T I w`, N m s.
    pub fn angular_momentum_eci(
        &self,
        q_body_from_eci: &UnitQuaternion<f64>,
        w_body_rad_s: &Vector3<f64>,
    ) -> Vector3<f64> {
        q_body_from_eci.inverse_transform_vector(&(self.inertia_kg_m2 * w_body_rad_s))
    }
}
