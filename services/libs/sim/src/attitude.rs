//! Rigid-body attitude dynamics and the disturbance torques of the truth model.
//!
//! Conventions (docs/bus-contract.md): `q_body_from_eci` maps GCRF vectors into body axes, its rotation
//! matrix is the attitude matrix A, and dA/dt = -[w x] A with w the body rate w.r.t. GCRF in
//! body axes. With Hamilton products this gives q' = -1/2 (0, w) (x) q (Markley and Crassidis
//! 2014, "Fundamentals of Spacecraft Attitude Determination and Control", eq. 3.20 written for
//! the Hamilton, scalar-first convention). Euler's equations: I w' = L - w x (I w) (the
//! thesis's component form; docs/reference.md erratum 3).
//!
//! Disturbance torques, all in body axes (Wertz 1978, "Spacecraft Attitude Determination and
//! Control", sec. 17.2; Markley and Crassidis 2014, sec. 3.3.6):
//! - gravity gradient L = 3 mu / |r|^3 (r_hat x I r_hat), r_hat the body-axes unit position;
//! - residual dipole L = m x B;
//! - aerodynamic L = c x F, F = -1/2 rho Cd A |v_rel| v_rel, v_rel = v - w_E x r;
//! - solar radiation L = c x F, F = -P (AU/d)^2 Cr A f_lit s_hat, s_hat towards the Sun.
//!
//! The drag and SRP forces use the attitude-independent mean areas of the orbit model (a
//! cannonball) acting at one fixed centre of pressure c (relative to the centre of mass): a
//! stated approximation that gives torques of the right order (1e-9..1e-8 N m for SEAM)
//! without a panel model.

use nalgebra::{Matrix3, Quaternion, Vector3};

use crate::error::SimError;

/// Solar radiation pressure at 1 AU (N/m^2): total solar irradiance 1361 W/m^2 (Kopp and Lean
/// 2011, GRL 38, L01706) divided by the speed of light.
pub const SOLAR_PRESSURE_1AU_N_M2: f64 = 1361.0 / astro::constants::SPEED_OF_LIGHT_M_S;

/// A rigid body: inertia about the centre of mass, body axes (kg m^2), and its inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
}

impl RigidBody {
    /// From a symmetric positive-definite inertia tensor.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] (`spacecraft.inertia_kg_m2`) if it cannot be inverted.
    pub fn new(inertia: Matrix3<f64>) -> Result<Self, SimError> {
        let inertia_inv = inertia
            .try_inverse()
            .ok_or_else(|| SimError::InvalidField {
                field: "spacecraft.inertia_kg_m2".into(),
                reason: "must be invertible".into(),
            })?;
        Ok(Self {
            inertia,
            inertia_inv,
        })
    }

    /// The inertia tensor (kg m^2).
    pub fn inertia(&self) -> &Matrix3<f64> {
        &self.inertia
    }

    /// Angular acceleration (rad/s^2) from Euler's equations, w' = I^-1 (L - w x I w).
    pub fn angular_acceleration(&self, w: &Vector3<f64>, torque: &Vector3<f64>) -> Vector3<f64> {
        self.inertia_inv * (torque - w.cross(&(self.inertia * w)))
    }

    /// Rotational kinetic energy 1/2 w . I w (J).
    pub fn kinetic_energy(&self, w: &Vector3<f64>) -> f64 {
        0.5 * w.dot(&(self.inertia * w))
    }

    /// Angular momentum in body axes, I w (N m s).
    pub fn angular_momentum_body(&self, w: &Vector3<f64>) -> Vector3<f64> {
        self.inertia * w
    }
}

/// Time derivative of `q_body_from_eci` (not necessarily unit, as integrated):
/// q' = -1/2 (0, w) (x) q.
pub fn quaternion_rate(q: &Quaternion<f64>, w_body: &Vector3<f64>) -> Quaternion<f64> {
    Quaternion::from_imag(*w_body) * q * -0.5
}

/// Gravity-gradient torque (N m): the one formula the attitude filter uses too
/// (`mission::gravity_gradient_torque`, Wertz 1978, eq. 17-32).
pub use mission::gravity_gradient_torque;

/// Residual-dipole torque (N m): m x B, dipole in A m^2 and field in tesla, body axes; the one
/// formula the attitude filter's known torque uses too (`mission::magnetic_torque`).
pub use mission::magnetic_torque;

/// Aerodynamic torque (N m): c x F with F = -1/2 rho Cd A |v_rel| v_rel, body axes; `density`
/// in kg/m^3, `v_rel_body` the velocity relative to the co-rotating atmosphere (m/s).
pub fn aerodynamic_torque(
    cp_offset_m: &Vector3<f64>,
    density_kg_m3: f64,
    cd: f64,
    area_m2: f64,
    v_rel_body: &Vector3<f64>,
) -> Vector3<f64> {
    let force = v_rel_body * (-0.5 * density_kg_m3 * cd * area_m2 * v_rel_body.norm());
    cp_offset_m.cross(&force)
}

/// Solar-radiation-pressure torque (N m): c x F with F = -P Cr A s_hat, `pressure_n_m2` the
/// radiation pressure at the satellite (already scaled by (AU/d)^2 and the lit fraction) and
/// `sun_body_unit` the unit vector towards the Sun, body axes.
pub fn srp_torque(
    cp_offset_m: &Vector3<f64>,
    pressure_n_m2: f64,
    cr: f64,
    area_m2: f64,
    sun_body_unit: &Vector3<f64>,
) -> Vector3<f64> {
    cp_offset_m.cross(&(sun_body_unit * (-pressure_n_m2 * cr * area_m2)))
}
