//! Allocation-free unscented Kalman filter engine, const-generic over the state size `L`, the
//! measurement size `M` and the sigma-point count `P`.
//!
//! Thesis chapter 2.3 (Haykin 2001 weights, additive noise, points redrawn after the
//! prediction) with the errata of docs/reference.md section 2 (sums over all `P` points, not to
//! `2L`; alpha = 1, beta = 2, kappa = 0 keeps symmetric weights non-negative).
//!
//! # Examples
//!
//! A constant-velocity model (position m, velocity m/s) observed in position once a second:
//! the filter learns the 2 m/s it was not told.
//!
//! ```
//! use nalgebra::{Matrix1, Matrix2, SMatrix, Vector1, Vector2};
//! use ukf::{Gate, SigmaPoints, Ukf, UkfError};
//!
//! let points = SigmaPoints::<2, 4>::spherical_simplex(0.25)?;
//! let mut filter = Ukf::new(points, Vector2::new(0.0, 1.0), Matrix2::identity())?;
//! let q = Matrix2::identity() * 1e-4;
//! let r = Matrix1::new(0.01);
//! let gate = Gate::<1>::chi_square(0.999)?;
//! for k in 1..=20 {
//!     // Every point moves 1 s along its own velocity.
//!     filter.predict(&q, |chi: &mut SMatrix<f64, 2, 4>| -> Result<(), UkfError> {
//!         for mut x in chi.column_iter_mut() {
//!             x[0] += x[1];
//!         }
//!         Ok(())
//!     })?;
//!     let z = Vector1::new(2.0 * f64::from(k));
//!     filter.update(&z, &r, &gate, |x| Vector1::new(x[0]))?;
//! }
//! assert!((filter.state()[1] - 2.0).abs() < 0.05);
//! assert_eq!(filter.stats().accepted, 20);
//! # Ok::<(), UkfError>(())
//! ```
//!
//! # Public API
//!
//! ```text
//! // sigma.rs: both sets are written as chi_i = x + S Z_i with S the lower Cholesky factor of P
//! // and Z the "unit" points (sum_i W_i Z_i = 0, sum_i Wc_i Z_i Z_i^T = I).
//! pub enum SigmaKind { SphericalSimplex { w0 }, ScaledSymmetric { alpha, beta, kappa } }
//! pub struct SigmaPoints<const L: usize, const P: usize>;
//! impl<const L: usize, const P: usize> SigmaPoints<L, P> {
//!     pub fn spherical_simplex(w0: f64) -> Result<Self, UkfError>;           // P == L + 2 (compile-time check)
//!     pub fn scaled_symmetric(alpha: f64, beta: f64, kappa: f64) -> Result<Self, UkfError>; // P == 2L + 1
//!     pub fn kind(&self) -> SigmaKind;
//!     pub fn unit_points(&self) -> &SMatrix<f64, L, P>;                      // Z, column i = point i
//!     pub fn mean_weights(&self) -> &SVector<f64, P>;                        // Wm
//!     pub fn covariance_weights(&self) -> &SVector<f64, P>;                  // Wc
//!     pub fn draw(&self, x: &SVector<f64, L>, p: &SMatrix<f64, L, L>) -> Result<SMatrix<f64, L, P>, UkfError>;
//!     pub fn transform<const N: usize>(&self, y: &SMatrix<f64, N, P>) -> (SVector<f64, N>, SMatrix<f64, N, N>); // mean, cov
//!     pub fn cross_covariance<const A: usize, const B: usize>(&self, a: &SMatrix<f64, A, P>, a_mean: &SVector<f64, A>,
//!                                             b: &SMatrix<f64, B, P>, b_mean: &SVector<f64, B>) -> SMatrix<f64, A, B>;
//! }
//!
//! // filter.rs
//! pub struct Ukf<const L: usize, const P: usize>;
//! impl<const L: usize, const P: usize> Ukf<L, P> {
//!     pub fn new(points: SigmaPoints<L, P>, x0: SVector<f64, L>, p0: SMatrix<f64, L, L>) -> Result<Self, UkfError>;
//!     pub fn state(&self) -> &SVector<f64, L>;
//!     pub fn covariance(&self) -> &SMatrix<f64, L, L>;
//!     pub fn sigma_points(&self) -> &SigmaPoints<L, P>;
//!     pub fn stats(&self) -> &UkfStats;
//!     pub fn set_state(&mut self, x: SVector<f64, L>, p: SMatrix<f64, L, L>) -> Result<Repair, UkfError>;
//!     pub fn draw(&self) -> Result<SMatrix<f64, L, P>, UkfError>;             // points of the current (x, P)
//!     // propagate receives ALL points at once (column i = point i) and overwrites them in place.
//!     pub fn predict<E: From<UkfError>>(&mut self, q: &SMatrix<f64, L, L>,
//!         propagate: impl FnOnce(&mut SMatrix<f64, L, P>) -> Result<(), E>) -> Result<Repair, E>;
//!     // points are REDRAWN from the predicted (x, P) before h is applied.
//!     pub fn update<const M: usize>(&mut self, z: &SVector<f64, M>, r: &SMatrix<f64, M, M>, gate: &Gate<M>,
//!         h: impl FnMut(&SVector<f64, L>) -> SVector<f64, M>) -> Result<UpdateReport<M>, UkfError>;
//!     // lower level: chi = self.draw()?, z_points = h(chi) computed by the caller.
//!     pub fn update_with_points<const M: usize>(&mut self, chi: &SMatrix<f64, L, P>, z_points: &SMatrix<f64, M, P>,
//!         z: &SVector<f64, M>, r: &SMatrix<f64, M, M>, gate: &Gate<M>) -> Result<UpdateReport<M>, UkfError>;
//! }
//! pub struct UpdateReport<const M: usize> { pub innovation: SVector<f64, M>, pub innovation_covariance: SMatrix<f64, M, M>, pub nis: f64, pub repair: Repair }
//! pub struct UkfStats { pub predictions, pub accepted, pub rejected_gate, pub rejected_non_finite,
//!                       pub rejected_singular_innovation, pub jitter_repairs, pub rollbacks: u64 }
//!
//! // gate.rs
//! pub struct Gate<const M: usize>;   // NIS threshold for an M-dimensional measurement
//! impl<const M: usize> Gate<M> {
//!     pub fn chi_square(probability: f64) -> Result<Self, UkfError>;  // threshold = chi2_quantile(M, probability)
//!     pub fn disabled() -> Self;
//!     pub fn threshold(&self) -> f64;
//! }
//!
//! // chi2.rs
//! pub fn chi2_cdf(dof: usize, x: f64) -> Result<f64, UkfError>;
//! pub fn chi2_quantile(dof: usize, p: f64) -> Result<f64, UkfError>;   // dof 1..=100_000, 0 < p < 1
//! pub fn nees_band(dim: usize, runs: usize, confidence: f64) -> Result<(f64, f64), UkfError>; // two-sided band of the mean NEES
//!
//! // covariance.rs
//! pub enum Repair { None, Symmetrised, Jitter { relative: f64 } }
//! pub fn symmetrise<const N: usize>(m: &mut SMatrix<f64, N, N>);
//! pub fn cholesky_lower<const N: usize>(m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>>;
//! pub fn repair_covariance<const N: usize>(m: &mut SMatrix<f64, N, N>) -> Result<Repair, UkfError>;
//! pub fn nis<const M: usize>(innovation: &SVector<f64, M>, s: &SMatrix<f64, M, M>) -> Result<f64, UkfError>;
//! pub fn nees<const L: usize>(error: &SVector<f64, L>, p: &SMatrix<f64, L, L>) -> Result<f64, UkfError>;
//!
//! pub enum Step { Predict, Update }
//! pub enum UkfError { InvalidParameter { name, value }, NonFiniteInput { what }, NonFiniteMeasurement,
//!     NonFinitePropagation, CovarianceNotPositiveDefinite, InnovationCovarianceNotPositiveDefinite,
//!     InnovationGated { nis, threshold }, RolledBack { step: Step }, Chi2Domain }
//! ```
//!
//! # Failure ladder
//!
//! Every step ends with a covariance that has a Cholesky factor, or it is discarded:
//! 1. the covariance is always symmetrised, `(P + P^T) / 2`;
//! 2. if Cholesky still fails, relative jitter `eps * |P_ii|` is added to the diagonal with
//!    `eps` = 1e-12, 1e-10, 1e-8, 1e-6 in turn (reported as [`Repair::Jitter`]);
//! 3. if that fails too the step is rolled back: the filter keeps the last good state (the one
//!    before the step), `UkfStats::rollbacks` counts it and [`UkfError::RolledBack`] reports it.
//!
//! Bad input (NaN, Inf, a non-positive-definite innovation covariance, an innovation that fails
//! the NIS gate) is rejected with an error, counted, and leaves the state unchanged. No step
//! allocates on the heap and nothing panics on a data path.

mod chi2;
mod covariance;
mod error;
mod filter;
mod gate;
mod sigma;

pub use chi2::{chi2_cdf, chi2_quantile, nees_band};
pub use covariance::{Repair, cholesky_lower, nees, nis, repair_covariance, symmetrise};
pub use error::UkfError;
pub use filter::{Step, Ukf, UkfStats, UpdateReport};
pub use gate::Gate;
pub use sigma::{SigmaKind, SigmaPoints};
