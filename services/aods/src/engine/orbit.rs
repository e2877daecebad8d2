//! The orbit stage of the engine: orbit estimate and GPS power command.
//!
//! **STUB** (until `orbit-ukf`'s filter and GPS scheduler land): the estimate is the latest GPS
//! fix, propagated two-body with DP8(7) at 60 s steps between fixes, with a fixed covariance
//! (the GPS sigma); the receiver is powered for `on_duration_s` every `period_s` of the
//! scenario's fixed-interval policy.

use astro::integrators::{Tableau, propagate_fixed};
use nalgebra::{Matrix6, SVector, Vector3};
use sim::Scenario;

use super::world::GpsSample;

/// Earth's gravitational parameter of the stub propagation, m^3/s^2 (EGM96).
const GM_EARTH: f64 = 3.986_004_415e14;
/// Step of the stub propagation, s.
const STEP_S: f64 = 60.0;

/// An orbit estimate: GCRF position and velocity and their covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitState {
    /// Position, GCRF, m.
    pub r_eci_m: Vector3<f64>,
    /// Velocity, GCRF, m/s.
    pub v_eci_m_s: Vector3<f64>,
    /// Covariance of [r, v] (m^2, m^2/s, m^2/s^2 blocks).
    pub covariance: Matrix6<f64>,
}

/// The stub orbit stage (see the module documentation).
#[derive(Clone, Debug)]
pub struct OrbitStage {
    estimate: Option<(f64, SVector<f64, 6>)>,
    covariance: Matrix6<f64>,
    period_s: f64,
    on_duration_s: f64,
}

impl OrbitStage {
    /// The stub stage for `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        let gps = &scenario.sensors.gps;
        let mut diag = SVector::<f64, 6>::zeros();
        diag.fixed_rows_mut::<3>(0)
            .fill(gps.position_white_sigma_m.powi(2));
        diag.fixed_rows_mut::<3>(3)
            .fill(gps.velocity_white_sigma_m_s.powi(2));
        Self {
            estimate: None,
            covariance: Matrix6::from_diagonal(&diag),
            period_s: scenario.gps_policy.period_s,
            on_duration_s: scenario.gps_policy.on_duration_s,
        }
    }

    /// Whether the receiver should be powered at `t_s` (seconds since the scenario epoch).
    pub fn gps_power_command(&self, t_s: f64) -> bool {
        t_s.rem_euclid(self.period_s) < self.on_duration_s
    }

    /// The estimate at `t_s` after using `gps` (if a fix arrived).
    ///
    /// # Errors
    /// A message if the propagation fails.
    pub fn step(
        &mut self,
        t_s: f64,
        gps: Option<&GpsSample>,
    ) -> Result<Option<OrbitState>, String> {
        if let Some(fix) = gps {
            let mut x = SVector::<f64, 6>::zeros();
            x.fixed_rows_mut::<3>(0).copy_from(&fix.r_m);
            x.fixed_rows_mut::<3>(3).copy_from(&fix.v_m_s);
            self.estimate = Some((t_s, x));
        }
        let Some((t0, x0)) = self.estimate else {
            return Ok(None);
        };
        let mut two_body = |_t: f64, x: &SVector<f64, 6>| {
            let r = x.fixed_rows::<3>(0).into_owned();
            let mut dx = SVector::<f64, 6>::zeros();
            dx.fixed_rows_mut::<3>(0).copy_from(&x.fixed_rows::<3>(3));
            dx.fixed_rows_mut::<3>(3)
                .copy_from(&(r * (-GM_EARTH / r.norm().powi(3))));
            dx
        };
        let x = propagate_fixed(Tableau::Dp87, &mut two_body, t0, &x0, t_s, STEP_S)
            .map_err(|e| format!("orbit stub propagation: {e:?}"))?;
        Ok(Some(OrbitState {
            r_eci_m: x.fixed_rows::<3>(0).into_owned(),
            v_eci_m_s: x.fixed_rows::<3>(3).into_owned(),
            covariance: self.covariance,
        }))
    }
}
