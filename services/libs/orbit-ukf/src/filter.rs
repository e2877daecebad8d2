//! The 6-state orbit UKF (thesis section 3.2): state `[r, v]` in GCRF (m, m/s), 13 scaled
//! symmetric sigma points with alpha = 1, beta = 2, kappa = 0 (docs/reference.md erratum 7: all
//! weights non-negative, Wc0 = 2, Wi = 1/12), Cowell propagation with the astro force model and
//! fixed-step RK7(8) landing exactly on the measurement times, and GPS navigation fixes
//! (ECEF position and velocity with a GPS time tag) converted to GCRF with the IAU 2006/2000B
//! frame chain of `astro::frames`.
//!
//! # Process noise
//!
//! Unmodelled accelerations (geopotential truncation, drag and SRP errors) are modelled as
//! continuous white acceleration noise of power spectral density `q` (m^2/s^3) on each GCRF
//! axis, integrated over a step of length `dt` through the double integrator (Bar-Shalom et
//! al. 2001, eq. 6.2.3-8, the "continuous white noise acceleration" model):
//!
//! ```text
//! Q(dt) = q [ |dt|^3/3 I3    dt|dt|/2 I3 ]
//!           [ dt|dt|/2 I3    |dt|     I3 ]
//! ```
//!
//! (the signed cross term makes backward propagation, used by [`OrbitUkf::estimate_at`] for
//! times before the epoch, consistent). The position sigma therefore grows as
//! `sqrt(q dt^3 / 3)` between fixes on top of the propagated velocity uncertainty.
//!
//! The SEAM value `q = 2e-9 m^2/s^3` ([`OrbitUkfConfig::seam`]) is calibrated against a truth
//! richer than the filter's model (EGM96 40x40, high-precision Sun and Moon, Harris-Priester
//! drag with Cd 2.5 and 15 % more area, SRP Cr 1.5 with a conical shadow; test
//! `orbit_nees_richer_truth.rs`), with GPS windows every 15 min (50 fixes at 1 Hz) and a
//! prediction at least every 60 s (`Q` is added per prediction, so a coarser prediction
//! cadence changes the covariance). Time-averaged 6-dof NEES over 40 runs of 4 h with random
//! orbit phases, after the first hour: 5.9-6.1 at every phase of the 15-min cycle for
//! q = 2e-9; 3.2-4.4 (pessimistic) for 1e-8, 8.8-9.4 (optimistic) for 1e-9; 5.3-5.7 for
//! 45-min windows of 10 fixes. The isotropic model is not exact per axis: the mean squared
//! position error over its variance is about 0.7 radial, 1.0 along-track and 1.2-1.5 normal
//! (0.4-0.7 / 0.7-0.9 / 1.2-1.8 with 45-min gaps), so a per-axis RTN PSD would fit better.
//!
//! # Measurement
//!
//! The receiver's ECEF (ITRF) fix `(r_e, v_e)` at GPS time `t` becomes
//! `r = A r_e`, `v = A (v_e + W [w x] W^T r_e)` (A = ITRF -> GCRF, W = polar motion,
//! w = Earth rate in TIRS; Vallado 2013 eq. 3-80, the chain of
//! `astro::frames::state_itrf_to_gcrf` with one full frame evaluation); `h(x) = x`. The ECEF
//! covariance `R_e = diag(sr^2 I3, sv^2 I3)` is mapped with the (exact, the map is linear)
//! Jacobian `J = [[A, 0], [A W [w x] W^T, A]]` to `R = J R_e J^T`.

use crate::OrbitError;
use astro::forces::{
    AtmosphereModel, DEFAULT_AREA_M2, DEFAULT_CD, DEFAULT_CR, DEFAULT_MASS_KG, Drag,
    EphemerisPrecision, ForceModel, ForceModelConfig, GravityModel, ShadowModel, Srp,
};
use astro::frames::{EARTH_ROTATION_RATE_RAD_S, EarthOrientation, itrf_to_gcrf, polar_motion};
use astro::integrators::{Tableau, propagate_fixed};
use astro::time::Epoch;
use nalgebra::{SMatrix, SVector, Vector3};
use ukf::{Gate, Repair, SigmaPoints, Ukf, UkfStats, UpdateReport};

/// Orbit state `[r (m), v (m/s)]` in GCRF.
pub type OrbitState = SVector<f64, 6>;
/// Orbit covariance (m^2, m^2/s, m^2/s^2).
pub type OrbitCovariance = SMatrix<f64, 6, 6>;
/// The 13 sigma points, column `i` = point `i`.
type SigmaMatrix = SMatrix<f64, 6, 13>;
/// The 13 sigma points stacked into one vector for the integrator (6 i .. 6 i + 6 = point i).
type StackedPoints = SVector<f64, 78>;

/// Smallest accepted integration step `max_step_s` (s). With [`MAX_STEPS_PER_PREDICTION`] it
/// bounds the work of one prediction, so a mistyped tiny step cannot hang the service.
pub const MIN_STEP_S: f64 = 1.0;
/// Largest accepted integration step `max_step_s` (s): twice the upper end of the 30-60 s that
/// docs/reference.md section 5 recommends for RK7(8) in a LEO filter.
pub const MAX_STEP_S: f64 = 120.0;
/// Largest number of integration steps one prediction may take,
/// `max_time_jump_s / max_step_s`: 21 600 (6 h at 1 s), about 3.7 s of work at the 172 us a
/// 13-point RK7(8) step with 18x18 gravity, Sun, Moon, drag and SRP takes on this project's
/// machine (orbit bench); the SEAM configuration needs 360.
pub const MAX_STEPS_PER_PREDICTION: f64 = 21_600.0;

/// Configuration of the orbit filter. Every field is validated by [`OrbitUkf::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct OrbitUkfConfig {
    /// The filter's force model (thesis: EGM96 18x18, Sun, Moon, US76 drag, SRP).
    pub forces: ForceModelConfig,
    /// Integrator tableau (RK7(8), docs/reference.md section 5).
    pub tableau: Tableau,
    /// Largest fixed integration step (s); docs/reference.md section 5: 30-60 s. Within
    /// [`MIN_STEP_S`] ..= [`MAX_STEP_S`].
    pub max_step_s: f64,
    /// Process-noise PSD `q` of the white acceleration noise, per axis (m^2/s^3).
    pub process_noise_psd_m2_s3: f64,
    /// GPS position noise, 1 sigma per ECEF axis (m); LEO kinematic fix about 10 m.
    pub gps_sigma_position_m: f64,
    /// GPS velocity noise, 1 sigma per ECEF axis (m/s).
    pub gps_sigma_velocity_m_s: f64,
    /// NIS gate probability for the 6-dof GPS innovation, e.g. 0.9999.
    pub gate_probability: f64,
    /// Largest accepted time step between the filter epoch and a fix or request (s); at most
    /// [`MAX_STEPS_PER_PREDICTION`] integration steps.
    pub max_time_jump_s: f64,
    /// Plausible geocentric radius of a fix, `[min, max]` (m).
    pub fix_radius_range_m: [f64; 2],
    /// Largest plausible inertial speed of a fix (m/s).
    pub fix_max_speed_m_s: f64,
}

impl OrbitUkfConfig {
    /// The SEAM configuration (thesis section 3.2 with docs/reference.md sections 1 and 5):
    /// EGM96 18x18, low-precision Sun and Moon, US76 drag (Cd 2.2) and SRP (Cr 1.3, cylindrical
    /// shadow) on a 4 kg 3U of 0.039 m^2 mean cross-section; RKF7(8) at 60 s; process-noise
    /// PSD 2e-9 m^2/s^3 (calibrated for consistency, see the module docs: an unmodelled
    /// acceleration of about 1.8e-6 m/s^2 correlated over ~300 s, q ~ sigma_a^2 * 2 tau);
    /// GPS 10 m and 0.05 m/s per axis (LEO kinematic fix); gate at 0.9999; at most 6 h between
    /// fixes or requests; plausible fixes between 6300 and 8000 km radius and below 9 km/s.
    pub fn seam(eop: EarthOrientation) -> Self {
        Self {
            forces: ForceModelConfig {
                gravity: GravityModel::Egm96 {
                    degree: 18,
                    order: 18,
                },
                sun: Some(EphemerisPrecision::Low),
                moon: Some(EphemerisPrecision::Low),
                drag: Some(Drag {
                    cd: DEFAULT_CD,
                    area_m2: DEFAULT_AREA_M2,
                    atmosphere: AtmosphereModel::Us76,
                }),
                srp: Some(Srp {
                    cr: DEFAULT_CR,
                    area_m2: DEFAULT_AREA_M2,
                    shadow: ShadowModel::Cylindrical,
                }),
                mass_kg: DEFAULT_MASS_KG,
                eop,
            },
            tableau: Tableau::Rkf78,
            max_step_s: 60.0,
            process_noise_psd_m2_s3: 2e-9,
            gps_sigma_position_m: 10.0,
            gps_sigma_velocity_m_s: 0.05,
            gate_probability: 0.9999,
            max_time_jump_s: 6.0 * 3600.0,
            fix_radius_range_m: [6.3e6, 8.0e6],
            fix_max_speed_m_s: 9_000.0,
        }
    }

    /// Validates the numeric fields; names the first bad one.
    fn validate(&self) -> Result<(), OrbitError> {
        if !(MIN_STEP_S..=MAX_STEP_S).contains(&self.max_step_s) {
            return Err(OrbitError::StepOutOfRange {
                field: "max_step_s",
                value_s: self.max_step_s,
                min_s: MIN_STEP_S,
                max_s: MAX_STEP_S,
            });
        }
        let positive = [
            (self.process_noise_psd_m2_s3, "process_noise_psd_m2_s3"),
            (self.gps_sigma_position_m, "gps_sigma_position_m"),
            (self.gps_sigma_velocity_m_s, "gps_sigma_velocity_m_s"),
            (self.max_time_jump_s, "max_time_jump_s"),
            (self.fix_max_speed_m_s, "fix_max_speed_m_s"),
        ];
        for (value, field) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(OrbitError::InvalidConfig { field });
            }
        }
        let longest_s = MAX_STEPS_PER_PREDICTION * self.max_step_s;
        if self.max_time_jump_s > longest_s {
            return Err(OrbitError::StepOutOfRange {
                field: "max_time_jump_s",
                value_s: self.max_time_jump_s,
                min_s: 0.0,
                max_s: longest_s,
            });
        }
        let [r_min, r_max] = self.fix_radius_range_m;
        if !(r_min.is_finite() && r_max.is_finite() && 0.0 < r_min && r_min < r_max) {
            return Err(OrbitError::InvalidConfig {
                field: "fix_radius_range_m",
            });
        }
        if !(self.gate_probability > 0.0 && self.gate_probability < 1.0) {
            return Err(OrbitError::InvalidConfig {
                field: "gate_probability",
            });
        }
        Ok(())
    }
}

/// A GPS navigation fix as the receiver reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsMeasurement {
    /// Receiver time tag, GPS seconds since 1980-01-06T00:00:00 GPS.
    pub gps_time_s: f64,
    /// Position in ITRF (ECEF), m.
    pub r_ecef_m: Vector3<f64>,
    /// Velocity in ITRF (ECEF, relative to the rotating Earth), m/s.
    pub v_ecef_m_s: Vector3<f64>,
}

/// Rejection counters of checks done before the engine sees a fix (the engine's own counters
/// are in [`UkfStats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OrbitStats {
    /// Fixes with NaN/Inf fields.
    pub rejected_non_finite: u64,
    /// Fixes outside the plausible radius/speed range.
    pub rejected_implausible: u64,
    /// Fixes (or requests) earlier than the epoch or beyond the maximum jump.
    pub rejected_time: u64,
}

/// The orbit filter. Construction allocates nothing beyond the force model; no step allocates.
#[derive(Debug)]
pub struct OrbitUkf {
    config: OrbitUkfConfig,
    forces: ForceModel,
    filter: Ukf<6, 13>,
    epoch: Epoch,
    gate: Gate<6>,
    eop: EarthOrientation,
    stats: OrbitStats,
}

/// Continuous-white-acceleration process noise over `dt_s` (see the module docs).
pub fn process_noise(psd_m2_s3: f64, dt_s: f64) -> OrbitCovariance {
    let a = dt_s.abs();
    let (pp, pv, vv) = (
        psd_m2_s3 * a * a * a / 3.0,
        psd_m2_s3 * dt_s * a / 2.0,
        psd_m2_s3 * a,
    );
    let mut q = OrbitCovariance::zeros();
    for i in 0..3 {
        q[(i, i)] = pp;
        q[(i, i + 3)] = pv;
        q[(i + 3, i)] = pv;
        q[(i + 3, i + 3)] = vv;
    }
    q
}

/// 3D position standard deviation `sqrt(trace P_rr)` (m).
pub fn position_sigma_3d_m(p: &OrbitCovariance) -> f64 {
    (p[(0, 0)] + p[(1, 1)] + p[(2, 2)]).max(0.0).sqrt()
}

/// Moves all 13 points from `epoch` by `dt_s` in one integration of the stacked 78-vector, so
/// each RK stage evaluates `ForceModel::environment` (frame rotation, Sun, Moon) once for all
/// points.
fn propagate_points(
    forces: &ForceModel,
    tableau: Tableau,
    max_step_s: f64,
    epoch: Epoch,
    dt_s: f64,
    chi: &mut SigmaMatrix,
) -> Result<(), OrbitError> {
    let x0 = StackedPoints::from_column_slice(chi.as_slice());
    let mut derivative = |t_s: f64, x: &StackedPoints| {
        let env = forces.environment(epoch.plus_seconds(t_s));
        let mut dx = StackedPoints::zeros();
        for i in 0..13 {
            let r = x.fixed_rows::<3>(6 * i).into_owned();
            let v = x.fixed_rows::<3>(6 * i + 3).into_owned();
            let a = forces.accel_eci(&env, &r, &v);
            dx.fixed_rows_mut::<3>(6 * i).copy_from(&v);
            dx.fixed_rows_mut::<3>(6 * i + 3).copy_from(&a);
        }
        dx
    };
    let x1 = propagate_fixed(tableau, &mut derivative, 0.0, &x0, dt_s, max_step_s)?;
    chi.copy_from_slice(x1.as_slice());
    Ok(())
}

/// Unscented prediction of `filter` from `epoch` by `dt_s` (either sign) with the process
/// noise of the configuration.
fn predict_engine(
    filter: &mut Ukf<6, 13>,
    forces: &ForceModel,
    config: &OrbitUkfConfig,
    epoch: Epoch,
    dt_s: f64,
) -> Result<(), OrbitError> {
    if dt_s == 0.0 {
        return Ok(());
    }
    let q = process_noise(config.process_noise_psd_m2_s3, dt_s);
    filter.predict(&q, |chi: &mut SigmaMatrix| {
        propagate_points(forces, config.tableau, config.max_step_s, epoch, dt_s, chi)
    })?;
    Ok(())
}

impl OrbitUkf {
    /// A filter at `epoch` with state `x0` and covariance `p0` (GCRF). Errors: invalid
    /// configuration (named field), a force model astro refuses, non-finite or non-positive-
    /// definite initial values.
    pub fn new(
        config: &OrbitUkfConfig,
        epoch: Epoch,
        x0: OrbitState,
        p0: OrbitCovariance,
    ) -> Result<Self, OrbitError> {
        config.validate()?;
        let forces = ForceModel::new(&config.forces)?;
        let points = SigmaPoints::<6, 13>::scaled_symmetric(1.0, 2.0, 0.0)?;
        Ok(Self {
            config: config.clone(),
            forces,
            filter: Ukf::new(points, x0, p0)?,
            epoch,
            gate: Gate::chi_square(config.gate_probability)?,
            eop: config.forces.eop,
            stats: OrbitStats::default(),
        })
    }

    /// A filter continuing from the epoch, state and covariance of a filter of `config` (a
    /// warm restart from a checkpoint): they are taken bit for bit, so the new filter goes on
    /// exactly as that one would have. Errors: those of [`OrbitUkf::new`],
    /// [`OrbitError::ImplausibleFix`] for an implausible state, and
    /// `OrbitError::Ukf(UkfError::CovarianceNotPositiveDefinite)` for a covariance without a
    /// Cholesky factor (refused, not repaired).
    pub fn resume(
        config: &OrbitUkfConfig,
        epoch: Epoch,
        x: &OrbitState,
        p: &OrbitCovariance,
    ) -> Result<Self, OrbitError> {
        let mut filter = Self::new(config, epoch, *x, *p)?;
        check_plausible(
            config,
            &x.fixed_rows::<3>(0).into_owned(),
            &x.fixed_rows::<3>(3).into_owned(),
        )?;
        filter.filter.resume(*x, *p)?;
        Ok(filter)
    }

    /// A filter initialised from a first GPS fix: `x0` is the fix in GCRF and `P0` its own
    /// covariance `R` scaled by `inflation` (>= 1, e.g. 10) so the first fixes still count.
    pub fn from_first_fix(
        config: &OrbitUkfConfig,
        fix: &GpsMeasurement,
        inflation: f64,
    ) -> Result<Self, OrbitError> {
        config.validate()?;
        if !(inflation.is_finite() && inflation >= 1.0) {
            return Err(OrbitError::InvalidConfig { field: "inflation" });
        }
        let eop = config.forces.eop;
        let (epoch, z, r) = measurement_in_gcrf(config, &eop, fix)?;
        Self::new(config, epoch, z, r * inflation)
    }

    /// Filter epoch: the time of `state()` and `covariance()`.
    pub fn epoch(&self) -> Epoch {
        self.epoch
    }

    /// State `[r, v]` in GCRF at `epoch()`.
    pub fn state(&self) -> &OrbitState {
        self.filter.state()
    }

    /// Covariance at `epoch()`.
    pub fn covariance(&self) -> &OrbitCovariance {
        self.filter.covariance()
    }

    /// Engine counters (accepted, gated, repaired, rolled back ...).
    pub fn engine_stats(&self) -> &UkfStats {
        self.filter.stats()
    }

    /// Counters of the checks made before the engine.
    pub fn stats(&self) -> &OrbitStats {
        &self.stats
    }

    /// The configuration in use.
    pub fn config(&self) -> &OrbitUkfConfig {
        &self.config
    }

    /// Replaces the filter's epoch, state and covariance by a stored estimate, e.g. one read
    /// back from the critical data store after a reboot or restored by ground command. The
    /// state must be finite and plausible (the radius and speed bounds of a GPS fix); the
    /// covariance goes through the engine's repair ladder ([`ukf::repair_covariance`]:
    /// symmetrised, then diagonal jitter), so a slightly indefinite stored covariance (rounding
    /// in storage) is repaired and reported. Any epoch is accepted (the next prediction checks
    /// the time step). Errors, with the filter unchanged: [`OrbitError::NonFiniteInput`],
    /// [`OrbitError::ImplausibleFix`] for an implausible state,
    /// `OrbitError::Ukf(UkfError::NonFiniteInput | UkfError::CovarianceNotPositiveDefinite)`
    /// for a covariance the ladder cannot repair. Allocation-free.
    pub fn restore(
        &mut self,
        epoch: Epoch,
        x: &OrbitState,
        p: &OrbitCovariance,
    ) -> Result<Repair, OrbitError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(OrbitError::NonFiniteInput {
                what: "restored state",
            });
        }
        check_plausible(
            &self.config,
            &x.fixed_rows::<3>(0).into_owned(),
            &x.fixed_rows::<3>(3).into_owned(),
        )?;
        let repair = self.filter.set_state(*x, *p)?;
        self.epoch = epoch;
        Ok(repair)
    }

    fn check_time(&mut self, t: Epoch, allow_backwards: bool) -> Result<f64, OrbitError> {
        let dt_s = t.seconds_since(self.epoch);
        if !allow_backwards && dt_s < 0.0 {
            self.stats.rejected_time += 1;
            return Err(OrbitError::TimeBackwards { dt_s });
        }
        if dt_s.abs() > self.config.max_time_jump_s {
            self.stats.rejected_time += 1;
            return Err(OrbitError::TimeJump {
                dt_s,
                max_s: self.config.max_time_jump_s,
            });
        }
        Ok(dt_s)
    }

    /// Advances the filter to `t >= epoch()` (prediction only). Errors (state unchanged):
    /// [`OrbitError::TimeBackwards`], [`OrbitError::TimeJump`], propagation or engine errors.
    pub fn predict_to(&mut self, t: Epoch) -> Result<(), OrbitError> {
        let dt_s = self.check_time(t, false)?;
        self.predict_by(dt_s)?;
        self.epoch = t;
        Ok(())
    }

    fn predict_by(&mut self, dt_s: f64) -> Result<(), OrbitError> {
        predict_engine(
            &mut self.filter,
            &self.forces,
            &self.config,
            self.epoch,
            dt_s,
        )
    }

    /// State and covariance at any time `t` within `max_time_jump_s` of the epoch, before or
    /// after it, without changing the filter (an unscented prediction of a copy).
    pub fn estimate_at(&self, t: Epoch) -> Result<(OrbitState, OrbitCovariance), OrbitError> {
        let dt_s = t.seconds_since(self.epoch);
        if dt_s.abs() > self.config.max_time_jump_s {
            return Err(OrbitError::TimeJump {
                dt_s,
                max_s: self.config.max_time_jump_s,
            });
        }
        let mut copy = self.filter.clone();
        predict_engine(&mut copy, &self.forces, &self.config, self.epoch, dt_s)?;
        Ok((*copy.state(), *copy.covariance()))
    }

    /// Processes one GPS fix: checks it (finite, plausible, time order and jump), predicts to
    /// its time tag, and updates with `h(x) = x` under the NIS gate.
    ///
    /// Errors: [`OrbitError::NonFiniteInput`], [`OrbitError::ImplausibleFix`],
    /// [`OrbitError::TimeBackwards`], [`OrbitError::TimeJump`] leave the filter unchanged;
    /// [`OrbitError::Gated`] (an outlier) leaves it predicted to the fix time but not updated,
    /// as a pure prediction.
    pub fn update_gps(&mut self, fix: &GpsMeasurement) -> Result<UpdateReport<6>, OrbitError> {
        let (t, z, r) = match measurement_in_gcrf(&self.config, &self.eop, fix) {
            Ok(converted) => converted,
            Err(e) => {
                match e {
                    OrbitError::NonFiniteInput { .. } => self.stats.rejected_non_finite += 1,
                    OrbitError::ImplausibleFix { .. } => self.stats.rejected_implausible += 1,
                    _ => {}
                }
                return Err(e);
            }
        };
        self.predict_to(t)?;
        Ok(self.filter.update(&z, &r, &self.gate, |x| *x)?)
    }
}

/// Checks a GCRF position (m) and velocity (m/s) against the configured plausible radius
/// range and maximum speed.
fn check_plausible(
    config: &OrbitUkfConfig,
    r: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Result<(), OrbitError> {
    let (radius_m, speed_m_s) = (r.norm(), v.norm());
    let [r_min, r_max] = config.fix_radius_range_m;
    if !(r_min..=r_max).contains(&radius_m) || speed_m_s > config.fix_max_speed_m_s {
        return Err(OrbitError::ImplausibleFix {
            radius_m,
            speed_m_s,
        });
    }
    Ok(())
}

/// Converts a fix to GCRF: `(epoch of the time tag, z = [r, v], R)`; checks finiteness and
/// plausibility.
fn measurement_in_gcrf(
    config: &OrbitUkfConfig,
    eop: &EarthOrientation,
    fix: &GpsMeasurement,
) -> Result<(Epoch, OrbitState, OrbitCovariance), OrbitError> {
    let finite = fix.gps_time_s.is_finite()
        && fix
            .r_ecef_m
            .iter()
            .chain(fix.v_ecef_m_s.iter())
            .all(|v| v.is_finite());
    if !finite {
        return Err(OrbitError::NonFiniteInput { what: "GPS fix" });
    }
    let t = Epoch::from_gps_seconds(fix.gps_time_s);
    // One full frame evaluation serves the state and its Jacobian: with A = ITRF -> GCRF and
    // W = polar motion (TIRS -> ITRF), r = A r_e and v = A (v_e + W (w x W^T r_e)), the same
    // chain as astro::frames::state_itrf_to_gcrf (Vallado 2013 eq. 3-80).
    let a = itrf_to_gcrf(t, eop);
    let w = polar_motion(t, eop);
    let omega = Vector3::new(0.0, 0.0, EARTH_ROTATION_RATE_RAD_S);
    let r = a * fix.r_ecef_m;
    let v = a * (fix.v_ecef_m_s + w * omega.cross(&(w.transpose() * fix.r_ecef_m)));
    check_plausible(config, &r, &v)?;
    let coupling = a * w * omega.cross_matrix() * w.transpose();
    let mut jacobian = OrbitCovariance::zeros();
    jacobian.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    jacobian.fixed_view_mut::<3, 3>(3, 3).copy_from(&a);
    jacobian.fixed_view_mut::<3, 3>(3, 0).copy_from(&coupling);
    let sr2 = config.gps_sigma_position_m.powi(2);
    let sv2 = config.gps_sigma_velocity_m_s.powi(2);
    let r_ecef = OrbitCovariance::from_diagonal(&OrbitState::new(sr2, sr2, sr2, sv2, sv2, sv2));
    let mut z = OrbitState::zeros();
    z.fixed_rows_mut::<3>(0).copy_from(&r);
    z.fixed_rows_mut::<3>(3).copy_from(&v);
    Ok((t, z, jacobian * r_ecef * jacobian.transpose()))
}
