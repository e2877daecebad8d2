//! Sigma-point sets and the unscented transform.
//!
//! Both sets are stored as unit points `Z` (column `i` = point `i`) with weights, and drawn as
//! `chi_i = x + S Z_i`, `S` the lower Cholesky factor of `P`. Their defining moments are
//! `sum_i Wm_i Z_i = 0` and `sum_i Wc_i Z_i Z_i^T = I`.

use crate::{UkfError, cholesky_lower};
use nalgebra::{SMatrix, SVector};

/// Which construction a [`SigmaPoints`] set uses, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SigmaKind {
    /// Julier's spherical simplex, `L + 2` points (Julier 2003, "The spherical simplex
    /// unscented transformation"; docs/reference.md section 3). `w0` is the centre weight.
    SphericalSimplex {
        /// Centre weight, `0 <= w0 < 1` (dimensionless).
        w0: f64,
    },
    /// Scaled symmetric set, `2L + 1` points (Julier 2002; van der Merwe 2004; thesis
    /// eqs. 2.2-2.5 with `lambda = alpha^2 (L + kappa) - L`).
    ScaledSymmetric {
        /// Spread, `alpha > 0`.
        alpha: f64,
        /// Prior-distribution term in the centre covariance weight (2 for a Gaussian).
        beta: f64,
        /// Secondary scaling, `alpha^2 (L + kappa) > 0`.
        kappa: f64,
    },
}

/// A sigma-point set for an `L`-dimensional state with `P` points: unit points and weights.
/// `P` must be `L + 2` for the simplex and `2L + 1` for the symmetric set; a mismatch is a
/// compile-time error when the constructor is instantiated.
#[derive(Clone, Debug, PartialEq)]
pub struct SigmaPoints<const L: usize, const P: usize> {
    kind: SigmaKind,
    unit: SMatrix<f64, L, P>,
    wm: SVector<f64, P>,
    wc: SVector<f64, P>,
}

impl<const L: usize, const P: usize> SigmaPoints<L, P> {
    /// Julier's spherical simplex set (docs/reference.md section 3): `W1 = (1 - w0)/(L + 1)` for
    /// every non-centre point; row `j` (1-based) holds `-1/sqrt(j (j+1) W1)` in the first `j`
    /// non-centre columns and `j/sqrt(j (j+1) W1)` in column `j + 1`. Mean and covariance
    /// weights are equal. Errors: `w0` outside `[0, 1)` or non-finite.
    pub fn spherical_simplex(w0: f64) -> Result<Self, UkfError> {
        const {
            assert!(
                L >= 1 && P == L + 2,
                "spherical simplex needs P == L + 2 points"
            )
        };
        if !(w0.is_finite() && (0.0..1.0).contains(&w0)) {
            return Err(UkfError::InvalidParameter {
                name: "w0",
                value: w0,
            });
        }
        let w1 = (1.0 - w0) / (L as f64 + 1.0);
        let mut unit = SMatrix::<f64, L, P>::zeros();
        for j in 1..=L {
            let jf = j as f64;
            let denominator = (jf * (jf + 1.0) * w1).sqrt();
            for column in 1..=j {
                unit[(j - 1, column)] = -1.0 / denominator;
            }
            unit[(j - 1, j + 1)] = jf / denominator;
        }
        let mut wm = SVector::<f64, P>::repeat(w1);
        wm[0] = w0;
        Ok(Self {
            kind: SigmaKind::SphericalSimplex { w0 },
            unit,
            wm,
            wc: wm,
        })
    }

    /// The scaled symmetric set (docs/reference.md section 3; thesis eqs. 2.2-2.5):
    /// `lambda = alpha^2 (L + kappa) - L`, `Wm0 = lambda/(L + lambda)`,
    /// `Wc0 = Wm0 + 1 - alpha^2 + beta`, `Wi = 1/(2 (L + lambda))`,
    /// `Z_i = +sqrt(L + lambda) e_i`, `Z_{L+i} = -sqrt(L + lambda) e_i`.
    /// Errors: non-finite parameters, `alpha <= 0`, or `L + lambda <= 0`.
    pub fn scaled_symmetric(alpha: f64, beta: f64, kappa: f64) -> Result<Self, UkfError> {
        const {
            assert!(
                L >= 1 && P == 2 * L + 1,
                "scaled symmetric set needs P == 2L + 1 points"
            )
        };
        for (name, value) in [("alpha", alpha), ("beta", beta), ("kappa", kappa)] {
            if !value.is_finite() {
                return Err(UkfError::InvalidParameter { name, value });
            }
        }
        if alpha <= 0.0 {
            return Err(UkfError::InvalidParameter {
                name: "alpha",
                value: alpha,
            });
        }
        let l = L as f64;
        let spread = alpha * alpha * (l + kappa); // = L + lambda
        if spread <= 0.0 {
            return Err(UkfError::InvalidParameter {
                name: "kappa",
                value: kappa,
            });
        }
        let lambda = spread - l;
        let radius = spread.sqrt();
        let mut unit = SMatrix::<f64, L, P>::zeros();
        for i in 0..L {
            unit[(i, 1 + i)] = radius;
            unit[(i, 1 + L + i)] = -radius;
        }
        let mut wm = SVector::<f64, P>::repeat(1.0 / (2.0 * spread));
        wm[0] = lambda / spread;
        let mut wc = wm;
        wc[0] = wm[0] + 1.0 - alpha * alpha + beta;
        Ok(Self {
            kind: SigmaKind::ScaledSymmetric { alpha, beta, kappa },
            unit,
            wm,
            wc,
        })
    }

    /// The construction and its parameters.
    pub fn kind(&self) -> SigmaKind {
        self.kind
    }

    /// Unit points `Z` (dimensionless), column `i` = point `i`, column 0 = centre.
    pub fn unit_points(&self) -> &SMatrix<f64, L, P> {
        &self.unit
    }

    /// Mean weights `Wm` (sum to 1).
    pub fn mean_weights(&self) -> &SVector<f64, P> {
        &self.wm
    }

    /// Covariance weights `Wc` (equal to `Wm` for the simplex set).
    pub fn covariance_weights(&self) -> &SVector<f64, P> {
        &self.wc
    }

    /// Sigma points `chi_i = x + S Z_i` of the distribution `(x, p)`, `S` the lower Cholesky
    /// factor of `p` (thesis eqs. 2.3-2.6). Errors: `p` not positive definite (no repair is
    /// attempted here: the filter keeps its covariance repaired).
    pub fn draw(
        &self,
        x: &SVector<f64, L>,
        p: &SMatrix<f64, L, L>,
    ) -> Result<SMatrix<f64, L, P>, UkfError> {
        let s = cholesky_lower(p).ok_or(UkfError::CovarianceNotPositiveDefinite)?;
        let mut chi = s * self.unit;
        for mut column in chi.column_iter_mut() {
            column += x;
        }
        Ok(chi)
    }

    /// Unscented transform of propagated points `y` (column `i` = point `i`): the weighted
    /// mean `sum Wm_i y_i` and covariance `sum Wc_i (y_i - mean)(y_i - mean)^T`
    /// (thesis eqs. 2.8-2.9 and 2.11-2.12 without the additive noise, sums over all `P`).
    pub fn transform<const N: usize>(
        &self,
        y: &SMatrix<f64, N, P>,
    ) -> (SVector<f64, N>, SMatrix<f64, N, N>) {
        let mean = y * self.wm;
        let covariance = self.cross_covariance(y, &mean, y, &mean);
        (mean, covariance)
    }

    /// Cross-covariance `sum Wc_i (a_i - a_mean)(b_i - b_mean)^T` of two point sets that are
    /// images of the same sigma points (thesis eq. 2.13 with `a = chi`, `b = Z`).
    pub fn cross_covariance<const A: usize, const B: usize>(
        &self,
        a: &SMatrix<f64, A, P>,
        a_mean: &SVector<f64, A>,
        b: &SMatrix<f64, B, P>,
        b_mean: &SVector<f64, B>,
    ) -> SMatrix<f64, A, B> {
        let mut sum = SMatrix::<f64, A, B>::zeros();
        for i in 0..P {
            let da = a.column(i) - a_mean;
            let db = b.column(i) - b_mean;
            sum += (da * self.wc[i]) * db.transpose();
        }
        sum
    }
}
