//! Covariance hygiene: symmetrisation, a strict Cholesky factor, the repair ladder, and the
//! NIS/NEES quadratic forms (Bar-Shalom, Li and Kirubarajan 2001, sections 5.4 and 11.2).

use crate::UkfError;
use nalgebra::{Cholesky, SMatrix, SVector};

/// Relative diagonal jitter tried in turn by [`repair_covariance`]: `P_ii += eps * |P_ii|`.
/// The first rung (1e-12) is a few hundred ulps, below any physical uncertainty; the last
/// (1e-6) still changes a standard deviation by only 5e-7 of itself.
const JITTER_LADDER: [f64; 4] = [1e-12, 1e-10, 1e-8, 1e-6];

/// What the repair ladder had to do to obtain a Cholesky factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Repair {
    /// The matrix was already symmetric positive definite.
    None,
    /// Symmetrising `(P + P^T) / 2` was enough.
    Symmetrised,
    /// Relative jitter `relative * |P_ii|` was added to every diagonal element.
    Jitter {
        /// The rung of the ladder that succeeded (dimensionless).
        relative: f64,
    },
}

/// Replaces `m` by its symmetric part `(m + m^T) / 2`.
pub fn symmetrise<const N: usize>(m: &mut SMatrix<f64, N, N>) {
    for i in 0..N {
        for j in (i + 1)..N {
            let mean = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = mean;
            m[(j, i)] = mean;
        }
    }
}

/// Lower Cholesky factor `S` with `S S^T = m`, or `None` if `m` (its lower triangle is read)
/// is not numerically positive definite: every diagonal element of `S` must be finite and
/// strictly positive and every element finite.
pub fn cholesky_lower<const N: usize>(m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let chol = Cholesky::new(*m)?;
    let s = chol.l();
    let diagonal_ok = (0..N).all(|i| s[(i, i)] > 0.0 && s[(i, i)].is_finite());
    (diagonal_ok && s.iter().all(|v| v.is_finite())).then_some(s)
}

/// The repair ladder (see the crate docs): non-finite input is refused at once; otherwise the
/// matrix is symmetrised, then jittered rung by rung until it has a Cholesky factor.
/// On success `m` holds the repaired matrix; on failure `m` is left symmetrised and
/// [`UkfError::CovarianceNotPositiveDefinite`] is returned.
pub fn repair_covariance<const N: usize>(m: &mut SMatrix<f64, N, N>) -> Result<Repair, UkfError> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(UkfError::NonFiniteInput { what: "covariance" });
    }
    let was_symmetric = (0..N).all(|i| (0..i).all(|j| m[(i, j)] == m[(j, i)]));
    if was_symmetric && cholesky_lower(m).is_some() {
        return Ok(Repair::None);
    }
    symmetrise(m);
    if cholesky_lower(m).is_some() {
        return Ok(Repair::Symmetrised);
    }
    // Floor for non-positive diagonal elements: the mean magnitude of the diagonal (or the
    // smallest normal number for an all-zero matrix) so that the jitter is never zero.
    let mean_abs_diagonal = (0..N).map(|i| m[(i, i)].abs()).sum::<f64>() / N.max(1) as f64;
    let floor = mean_abs_diagonal.max(f64::MIN_POSITIVE);
    for relative in JITTER_LADDER {
        let mut candidate = *m;
        for i in 0..N {
            let scale = if m[(i, i)] > 0.0 { m[(i, i)] } else { floor };
            candidate[(i, i)] += relative * scale;
        }
        if cholesky_lower(&candidate).is_some() {
            *m = candidate;
            return Ok(Repair::Jitter { relative });
        }
    }
    Err(UkfError::CovarianceNotPositiveDefinite)
}

/// `v^T C^-1 v` solved through the Cholesky factor of `c` (never an explicit inverse).
fn inverse_quadratic_form<const N: usize>(
    v: &SVector<f64, N>,
    c: &SMatrix<f64, N, N>,
    singular: UkfError,
) -> Result<f64, UkfError> {
    if !v.iter().chain(c.iter()).all(|x| x.is_finite()) {
        return Err(UkfError::NonFiniteInput {
            what: "quadratic form",
        });
    }
    let s = cholesky_lower(c).ok_or(singular)?;
    // S w = v  =>  v^T C^-1 v = |w|^2.
    let w = s.solve_lower_triangular(v).ok_or(singular)?;
    Ok(w.norm_squared())
}

/// Normalised innovation squared `nu^T S^-1 nu` (dimensionless; chi-square with `M` dof for
/// a consistent filter, Bar-Shalom et al. 2001 eq. 5.4.2-3). `s` is the innovation covariance.
pub fn nis<const M: usize>(
    innovation: &SVector<f64, M>,
    s: &SMatrix<f64, M, M>,
) -> Result<f64, UkfError> {
    inverse_quadratic_form(
        innovation,
        s,
        UkfError::InnovationCovarianceNotPositiveDefinite,
    )
}

/// Normalised estimation error squared `e^T P^-1 e` with `e = x_true - x_est` (dimensionless;
/// chi-square with `L` dof for a consistent filter, Bar-Shalom et al. 2001 eq. 5.4.2-1).
pub fn nees<const L: usize>(
    error: &SVector<f64, L>,
    p: &SMatrix<f64, L, L>,
) -> Result<f64, UkfError> {
    inverse_quadratic_form(error, p, UkfError::CovarianceNotPositiveDefinite)
}
