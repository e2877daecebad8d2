//! The filter: predict with additive process noise, update with redrawn points, gating,
//! counters and the repair ladder (thesis section 2.3; Wan and van der Merwe 2000).

use crate::{Gate, Repair, SigmaPoints, UkfError, cholesky_lower, repair_covariance, symmetrise};
use nalgebra::{SMatrix, SVector};

/// Which kind of step an error or report refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// Time update.
    Predict,
    /// Measurement update.
    Update,
}

/// Counters of what the filter did, for health telemetry. All start at zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UkfStats {
    /// Completed predictions.
    pub predictions: u64,
    /// Measurements accepted and applied.
    pub accepted: u64,
    /// Measurements rejected by the NIS gate.
    pub rejected_gate: u64,
    /// Measurements (or propagations) rejected for NaN/Inf.
    pub rejected_non_finite: u64,
    /// Measurements rejected because `S = P_zz + R` had no Cholesky factor.
    pub rejected_singular_innovation: u64,
    /// Steps whose covariance needed diagonal jitter.
    pub jitter_repairs: u64,
    /// Steps discarded because the ladder could not repair the covariance.
    pub rollbacks: u64,
}

/// Result of an accepted measurement update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateReport<const M: usize> {
    /// Innovation `nu = z - z_pred` (measurement units).
    pub innovation: SVector<f64, M>,
    /// Innovation covariance `S = P_zz + R` (measurement units squared).
    pub innovation_covariance: SMatrix<f64, M, M>,
    /// Normalised innovation squared `nu^T S^-1 nu` (dimensionless).
    pub nis: f64,
    /// What the repair ladder did to the updated covariance.
    pub repair: Repair,
}

/// An unscented Kalman filter over an `L`-dimensional vector state with `P` sigma points.
///
/// Invariant: `covariance()` always has a Cholesky factor, because every step either ends with
/// a repaired covariance or is discarded (rolled back), and `new`/`set_state` refuse a
/// covariance the ladder cannot repair.
#[derive(Clone, Debug)]
pub struct Ukf<const L: usize, const P: usize> {
    points: SigmaPoints<L, P>,
    x: SVector<f64, L>,
    p: SMatrix<f64, L, L>,
    stats: UkfStats,
}

fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

impl<const L: usize, const P: usize> Ukf<L, P> {
    /// A filter with the given point set and initial state `x0` and covariance `p0` (state
    /// units). Errors: non-finite input, or `p0` not repairable to positive definite.
    pub fn new(
        points: SigmaPoints<L, P>,
        x0: SVector<f64, L>,
        p0: SMatrix<f64, L, L>,
    ) -> Result<Self, UkfError> {
        let mut filter = Self {
            points,
            x: x0,
            p: p0,
            stats: UkfStats::default(),
        };
        filter.set_state(x0, p0)?;
        Ok(filter)
    }

    /// Current state estimate.
    pub fn state(&self) -> &SVector<f64, L> {
        &self.x
    }

    /// Current covariance (symmetric positive definite).
    pub fn covariance(&self) -> &SMatrix<f64, L, L> {
        &self.p
    }

    /// The sigma-point set in use.
    pub fn sigma_points(&self) -> &SigmaPoints<L, P> {
        &self.points
    }

    /// Health counters.
    pub fn stats(&self) -> &UkfStats {
        &self.stats
    }

    /// Replaces state and covariance (re-initialisation, or a reset of an error state).
    /// The covariance goes through the repair ladder; on error nothing changes.
    pub fn set_state(
        &mut self,
        x: SVector<f64, L>,
        p: SMatrix<f64, L, L>,
    ) -> Result<Repair, UkfError> {
        if !all_finite(&x) {
            return Err(UkfError::NonFiniteInput { what: "state" });
        }
        let mut p = p;
        let repair = repair_covariance(&mut p)?;
        self.x = x;
        self.p = p;
        Ok(repair)
    }

    /// Continues from a state and covariance that a filter of this point set had (a warm
    /// restart from a checkpoint), taken as they are, bit for bit, so that this filter goes on
    /// exactly as that one would have. Unlike [`Ukf::set_state`] nothing is repaired: a
    /// covariance without a Cholesky factor is refused. Errors (nothing changes): non-finite
    /// input, [`UkfError::CovarianceNotPositiveDefinite`].
    pub fn resume(&mut self, x: SVector<f64, L>, p: SMatrix<f64, L, L>) -> Result<(), UkfError> {
        if !all_finite(&x) {
            return Err(UkfError::NonFiniteInput { what: "state" });
        }
        if !all_finite(&p) {
            return Err(UkfError::NonFiniteInput { what: "covariance" });
        }
        if cholesky_lower(&p).is_none() {
            return Err(UkfError::CovarianceNotPositiveDefinite);
        }
        self.x = x;
        self.p = p;
        Ok(())
    }

    /// Sigma points of the current `(x, P)`, column `i` = point `i`.
    pub fn draw(&self) -> Result<SMatrix<f64, L, P>, UkfError> {
        self.points.draw(&self.x, &self.p)
    }

    /// Time update (thesis eqs. 2.7-2.9): draws the points, lets `propagate` move ALL of them
    /// in place (column `i` = point `i`; batching lets the caller share per-time work such as
    /// frame rotations), then `x = sum Wm chi_i`, `P = sum Wc (chi_i - x)(chi_i - x)^T + q`.
    /// `q` is the process-noise covariance over the step (state units squared).
    ///
    /// Errors (state unchanged): non-finite `q`; the caller's own error from `propagate`;
    /// [`UkfError::NonFinitePropagation`]; [`UkfError::RolledBack`] if the predicted covariance
    /// could not be repaired.
    pub fn predict<E: From<UkfError>>(
        &mut self,
        q: &SMatrix<f64, L, L>,
        propagate: impl FnOnce(&mut SMatrix<f64, L, P>) -> Result<(), E>,
    ) -> Result<Repair, E> {
        if !all_finite(q) {
            return Err(UkfError::NonFiniteInput {
                what: "process noise Q",
            }
            .into());
        }
        let mut chi = self.draw()?;
        propagate(&mut chi)?;
        if !all_finite(&chi) {
            self.stats.rejected_non_finite += 1;
            return Err(UkfError::NonFinitePropagation.into());
        }
        let (x, mut p) = self.points.transform(&chi);
        p += q;
        let repair = self.commit(Step::Predict, x, p)?;
        self.stats.predictions += 1;
        Ok(repair)
    }

    /// Measurement update with `z = h(x) + v`, `v ~ N(0, r)`. The points are redrawn from the
    /// current (predicted) `(x, P)` before `h` is applied to each of them (docs/reference.md
    /// section 3: only then does the UKF equal the Kalman filter on a linear model).
    /// Errors as [`Ukf::update_with_points`].
    pub fn update<const M: usize>(
        &mut self,
        z: &SVector<f64, M>,
        r: &SMatrix<f64, M, M>,
        gate: &Gate<M>,
        mut h: impl FnMut(&SVector<f64, L>) -> SVector<f64, M>,
    ) -> Result<UpdateReport<M>, UkfError> {
        if !(all_finite(z) && all_finite(r)) {
            self.stats.rejected_non_finite += 1;
            return Err(UkfError::NonFiniteMeasurement);
        }
        let chi = self.draw()?;
        let mut z_points = SMatrix::<f64, M, P>::zeros();
        for i in 0..P {
            let point: SVector<f64, L> = chi.column(i).into_owned();
            z_points.set_column(i, &h(&point));
        }
        self.update_with_points(&chi, &z_points, z, r, gate)
    }

    /// Measurement update from points the caller has mapped itself: `chi` must be
    /// [`Ukf::draw`] of the current state and `z_points` column `i` the predicted measurement
    /// of `chi` column `i`. Thesis eqs. 2.11-2.16 with `K = P_xz S^-1` solved through the
    /// Cholesky factor of `S = P_zz + r` and `P = P - K S K^T` (then symmetrised).
    ///
    /// Errors (state unchanged, the matching counter incremented):
    /// [`UkfError::NonFiniteMeasurement`] for NaN/Inf in `z`, `r` or `z_points`;
    /// [`UkfError::InnovationCovarianceNotPositiveDefinite`]; [`UkfError::InnovationGated`]
    /// when the NIS exceeds the gate; [`UkfError::RolledBack`] if the updated covariance
    /// could not be repaired.
    pub fn update_with_points<const M: usize>(
        &mut self,
        chi: &SMatrix<f64, L, P>,
        z_points: &SMatrix<f64, M, P>,
        z: &SVector<f64, M>,
        r: &SMatrix<f64, M, M>,
        gate: &Gate<M>,
    ) -> Result<UpdateReport<M>, UkfError> {
        if !(all_finite(z) && all_finite(r) && all_finite(z_points) && all_finite(chi)) {
            self.stats.rejected_non_finite += 1;
            return Err(UkfError::NonFiniteMeasurement);
        }
        let (z_pred, p_zz) = self.points.transform(z_points);
        let mut s = p_zz + r;
        symmetrise(&mut s);
        let p_xz = self
            .points
            .cross_covariance(chi, &self.x, z_points, &z_pred);
        let Some(s_lower) = cholesky_lower(&s) else {
            self.stats.rejected_singular_innovation += 1;
            return Err(UkfError::InnovationCovarianceNotPositiveDefinite);
        };
        let innovation = z - z_pred;
        let whitened = s_lower.solve_lower_triangular(&innovation);
        // K^T = S^-1 P_xz^T = S_L^-T (S_L^-1 P_xz^T).
        let gain_t = s_lower
            .solve_lower_triangular(&p_xz.transpose())
            .and_then(|y| s_lower.transpose().solve_upper_triangular(&y));
        let (Some(whitened), Some(gain_t)) = (whitened, gain_t) else {
            self.stats.rejected_singular_innovation += 1;
            return Err(UkfError::InnovationCovarianceNotPositiveDefinite);
        };
        let nis = whitened.norm_squared();
        if !nis.is_finite() || nis > gate.threshold() {
            self.stats.rejected_gate += 1;
            return Err(UkfError::InnovationGated {
                nis,
                threshold: gate.threshold(),
            });
        }
        let gain = gain_t.transpose();
        let x = self.x + gain * innovation;
        let p = self.p - gain * s * gain_t;
        let repair = self.commit(Step::Update, x, p)?;
        self.stats.accepted += 1;
        Ok(UpdateReport {
            innovation,
            innovation_covariance: s,
            nis,
            repair,
        })
    }

    /// Ends a step: symmetrise, run the ladder, and either store the result or roll back.
    fn commit(
        &mut self,
        step: Step,
        x: SVector<f64, L>,
        mut p: SMatrix<f64, L, L>,
    ) -> Result<Repair, UkfError> {
        symmetrise(&mut p);
        match (all_finite(&x), repair_covariance(&mut p)) {
            (true, Ok(repair)) => {
                // Routine symmetrisation is not a repair; only jitter is counted.
                if let Repair::Jitter { .. } = repair {
                    self.stats.jitter_repairs += 1;
                }
                self.x = x;
                self.p = p;
                Ok(repair)
            }
            _ => {
                self.stats.rollbacks += 1;
                Err(UkfError::RolledBack { step })
            }
        }
    }
}
