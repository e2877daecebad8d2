//! Property tests (proptest) of the two numerical foundations of the filter:
//!
//! 1. the sigma-point sets with the unscented transform reproduce the mean and covariance of
//!    the distribution they were drawn from (`transform(draw(x, P)) = (x, P)`), for random
//!    states, random covariances spanning six decades of scale per axis, and random set
//!    parameters;
//! 2. the repair ladder (`repair_covariance`): whatever it is given, it hands back a symmetric
//!    matrix with a Cholesky factor or refuses an input that is genuinely indefinite, it never
//!    refuses a matrix that its own top rung provably repairs, and it changes nothing but the
//!    diagonal, by at most the top rung.
//!
//! Tolerances are rounding-error bounds derived from the operations performed (Higham 2002,
//! "Accuracy and Stability of Numerical Algorithms", sections 3.1 and 10.1: a sum of `n`
//! products errs by at most `n eps` times the sum of the magnitudes of its terms; Cholesky's
//! backward error is `(n + 1) eps |S| |S^T|`), each stated where it is used. They scale with
//! the magnitudes actually involved, so they stay tight for well-conditioned cases and honest
//! for the cancellation of small `alpha` (docs/reference.md erratum 7), where weights reach 1e6.

use nalgebra::{SMatrix, SVector, SymmetricEigen};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use ukf::{Repair, SigmaPoints, UkfError, cholesky_lower, repair_covariance};

/// proptest's defaults (256 cases, `PROPTEST_CASES` overrides), with failing cases saved next
/// to this file (`*.proptest-regressions`, replayed first on the next run): the default
/// location needs a `lib.rs` or `main.rs` above the test and warns for integration tests.
fn proptest_config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

const EPS: f64 = f64::EPSILON;

/// A covariance `P = (D C)(D C)^T`: `C` lower triangular with entries in [-1, 1] and
/// diagonal magnitude >= 0.1 (so correlations are arbitrary but `P` is positive definite),
/// `D = diag(10^e_i)` with `e_i` in [-3, 3] (standard deviations from 1e-3 to 1e3 in one
/// matrix, like the orbit filter's metres next to metres per second).
fn covariance<const L: usize>(lower: &[f64], log10_scale: &[f64]) -> SMatrix<f64, L, L> {
    let mut c = SMatrix::<f64, L, L>::zeros();
    for i in 0..L {
        for j in 0..i {
            c[(i, j)] = lower[i * L + j];
        }
        c[(i, i)] = 0.1 + lower[i * L + i].abs();
    }
    let d =
        SMatrix::<f64, L, L>::from_diagonal(&SVector::from_fn(|i, _| 10f64.powf(log10_scale[i])));
    let s = d * c;
    s * s.transpose()
}

/// Draws the sigma points of `(x, p)` with `set`, runs the unscented transform on them
/// unchanged (the identity map) and checks that it returns `x` and `p`.
///
/// Tolerance, per row `r` of the state, from the rounding of the operations involved (no
/// extra safety factor beyond the 2 in `2 n eps`): with `d_r = max_i (|S| |Z|)_ri` (the
/// largest offset of a point from the mean in that row, `S` the Cholesky factor, `Z` the unit
/// points), `m_r = |x_r| + d_r` (the largest point coordinate) and `n = P + L`:
/// - the mean is a `P`-term weighted sum of points each computed with `L + 1` roundings, so
///   `|mean_r - x_r| <= 2 n eps sum|Wm| m_r`;
/// - each deviation `chi_i - mean` then errs by `delta_r = tol_mean_r + 2 n eps m_r`, and the
///   covariance entry `(r, c)`, a `P`-term sum of `Wc_i dev_ir dev_ic` equal to `S S^T` in
///   exact arithmetic, errs by `sum|Wc| (d_r delta_c + delta_r d_c + 3 n eps d_r d_c)` plus
///   Cholesky's backward error `(L + 1) eps (|S| |S^T|)_rc`.
///
/// Any wrong weight or point (the errors this would catch err by O(1) of `P`) exceeds this by
/// orders of magnitude except where `sum|W|` is huge; there the bound is what double precision
/// can promise (erratum 7).
fn check_reproduces<const L: usize, const P: usize>(
    set: &SigmaPoints<L, P>,
    x: &SVector<f64, L>,
    p: &SMatrix<f64, L, L>,
) -> Result<(), TestCaseError> {
    let chi = set
        .draw(x, p)
        .expect("P is positive definite by construction");
    let (mean, cov) = set.transform(&chi);
    let s = cholesky_lower(p).expect("positive definite");
    let abs_s = s.abs();
    let offsets = abs_s * set.unit_points().abs();
    let chol_backward = abs_s * abs_s.transpose();
    let n = (P + L) as f64;
    let wm_abs: f64 = set.mean_weights().abs().sum();
    let wc_abs: f64 = set.covariance_weights().abs().sum();
    let d = SVector::<f64, L>::from_fn(|r, _| offsets.row(r).max());
    let m = SVector::<f64, L>::from_fn(|r, _| x[r].abs() + d[r]);
    let tol_mean = m * (2.0 * n * EPS * wm_abs);
    let delta = tol_mean + m * (2.0 * n * EPS);
    for r in 0..L {
        prop_assert!(
            (mean[r] - x[r]).abs() <= tol_mean[r],
            "mean[{r}] = {} vs x = {}: error {:e} > {:e} ({:?})",
            mean[r],
            x[r],
            (mean[r] - x[r]).abs(),
            tol_mean[r],
            set.kind()
        );
        for c in 0..L {
            let tol = wc_abs * (d[r] * delta[c] + delta[r] * d[c] + 3.0 * n * EPS * d[r] * d[c])
                + (L as f64 + 1.0) * EPS * chol_backward[(r, c)];
            let error = (cov[(r, c)] - p[(r, c)]).abs();
            prop_assert!(
                error <= tol,
                "cov[{r},{c}] = {:e} vs P = {:e}: error {error:e} > {tol:e} ({:?})",
                cov[(r, c)],
                p[(r, c)],
                set.kind()
            );
        }
    }
    Ok(())
}

/// Inputs for one sigma-point case of dimension `L`: a state with entries up to 10^7 in
/// magnitude (an orbit position in metres), the two parts of [`covariance`].
fn distribution<const L: usize>() -> impl Strategy<Value = (SVector<f64, L>, SMatrix<f64, L, L>)> {
    (
        prop::collection::vec(-1.0f64..1.0, L),
        0.0f64..7.0,
        prop::collection::vec(-1.0f64..1.0, L * L),
        prop::collection::vec(-3.0f64..3.0, L),
    )
        .prop_map(|(unit, log10_offset, lower, scale)| {
            let x = SVector::<f64, L>::from_iterator(unit) * 10f64.powf(log10_offset);
            (x, covariance::<L>(&lower, &scale))
        })
}

/// Scaled symmetric parameters: `alpha` log-uniform in [1e-3, 2] (the thesis's 1e-3 to the
/// common 1), `beta` in [0, 4] (2 is optimal for a Gaussian), `kappa` in [0, 3].
fn symmetric_parameters() -> impl Strategy<Value = (f64, f64, f64)> {
    (-3.0f64..std::f64::consts::LOG10_2, 0.0f64..4.0, 0.0f64..3.0)
        .prop_map(|(log10_alpha, beta, kappa)| (10f64.powf(log10_alpha), beta, kappa))
}

proptest! {
    #![proptest_config(proptest_config())]

    /// The spherical simplex (the attitude filter's set, L = 9 there) for any centre weight
    /// in [0, 1).
    #[test]
    fn simplex_points_reproduce_mean_and_covariance(
        w0 in 0.0f64..0.999,
        (x3, p3) in distribution::<3>(),
        (x6, p6) in distribution::<6>(),
        (x9, p9) in distribution::<9>(),
    ) {
        check_reproduces(&SigmaPoints::<3, 5>::spherical_simplex(w0).expect("valid"), &x3, &p3)?;
        check_reproduces(&SigmaPoints::<6, 8>::spherical_simplex(w0).expect("valid"), &x6, &p6)?;
        check_reproduces(&SigmaPoints::<9, 11>::spherical_simplex(w0).expect("valid"), &x9, &p9)?;
    }

    /// The scaled symmetric set (the orbit filter's, L = 6 there) for any parameters in the
    /// ranges of [`symmetric_parameters`].
    #[test]
    fn symmetric_points_reproduce_mean_and_covariance(
        (alpha, beta, kappa) in symmetric_parameters(),
        (x3, p3) in distribution::<3>(),
        (x6, p6) in distribution::<6>(),
        (x9, p9) in distribution::<9>(),
    ) {
        let set3 = SigmaPoints::<3, 7>::scaled_symmetric(alpha, beta, kappa).expect("valid");
        check_reproduces(&set3, &x3, &p3)?;
        let set6 = SigmaPoints::<6, 13>::scaled_symmetric(alpha, beta, kappa).expect("valid");
        check_reproduces(&set6, &x6, &p6)?;
        let set9 = SigmaPoints::<9, 19>::scaled_symmetric(alpha, beta, kappa).expect("valid");
        check_reproduces(&set9, &x9, &p9)?;
    }
}

const N: usize = 6;
type Matrix = SMatrix<f64, N, N>;

/// The top rung of the ladder (crate docs, "Failure ladder"): `P_ii += 1e-6 |P_ii|`.
const TOP_RUNG: f64 = 1e-6;

/// What the ladder scales rung `i` by: `|P_ii|` if positive, else the mean `|P_jj|` (or the
/// smallest normal number), as documented in `repair_covariance`.
fn jitter_scale(m: &Matrix) -> SVector<f64, N> {
    let floor = ((0..N).map(|i| m[(i, i)].abs()).sum::<f64>() / N as f64).max(f64::MIN_POSITIVE);
    SVector::from_fn(|i, _| if m[(i, i)] > 0.0 { m[(i, i)] } else { floor })
}

/// Checks what every successful repair must hand back: a matrix that is exactly symmetric and
/// positive definite in the only sense floating point offers, a Cholesky factor `S` with a
/// strictly positive diagonal that reproduces it to within Cholesky's backward error,
/// `|S S^T - m|_rc <= (N + 1) eps (|S| |S^T|)_rc` (Higham 2002, theorem 10.3; the 2 is margin
/// for the rounding of the check's own product).
fn check_symmetric_positive_definite(m: &Matrix) -> Result<(), TestCaseError> {
    prop_assert!(m == &m.transpose(), "not exactly symmetric: {m}");
    let s = cholesky_lower(m);
    prop_assert!(s.is_some(), "no Cholesky factor: {m}");
    let s = s.expect("checked");
    prop_assert!((0..N).all(|i| s[(i, i)] > 0.0));
    let residual = s * s.transpose() - m;
    let bound = s.abs() * s.abs().transpose() * (2.0 * (N as f64 + 1.0) * EPS);
    for r in 0..N {
        for c in 0..N {
            prop_assert!(
                residual[(r, c)].abs() <= bound[(r, c)],
                "S S^T - m = {:e} at ({r},{c}) > {:e}",
                residual[(r, c)],
                bound[(r, c)]
            );
        }
    }
    Ok(())
}

/// A symmetric matrix, a quarter of the time with independent entries up to 10^e in magnitude
/// (`e` in [-6, 6]; mostly clearly indefinite), otherwise `Q diag(lambda) Q^T` with a random
/// rotation `Q` and eigenvalues each drawn from: positive over six decades, zero, slightly
/// negative (-1e-14 to -1e-8 of the scale: the ladder's jitter territory) or clearly negative
/// (so every branch of the ladder is exercised: no repair, jitter, refusal).
fn any_symmetric() -> impl Strategy<Value = Matrix> {
    let entries = (prop::collection::vec(-1.0f64..1.0, N * N), -6.0f64..6.0).prop_map(|(v, e)| {
        let a = Matrix::from_iterator(v) * 10f64.powf(e);
        (a + a.transpose()) * 0.5
    });
    // Weighted so that 70 % of the spectral matrices have no clearly negative eigenvalue:
    // 5000 cases of the mixture gave 9 % accepted as they were, 38 % jittered, 53 % refused.
    let eigenvalue = prop_oneof![
        12 => (-6.0f64..0.0).prop_map(|e| 10f64.powf(e)),
        2 => Just(0.0),
        3 => (-14.0f64..-8.0).prop_map(|e| -(10f64.powf(e))),
        1 => (-3.0f64..0.0).prop_map(|e| -(10f64.powf(e))),
    ];
    let spectral = (
        prop::collection::vec(-1.0f64..1.0, N * N),
        prop::collection::vec(eigenvalue, N),
        -6.0f64..6.0,
    )
        .prop_map(|(v, lambda, e)| {
            let q = Matrix::from_iterator(v).qr().q();
            let lambda = SVector::<f64, N>::from_iterator(lambda) * 10f64.powf(e);
            let a = q * Matrix::from_diagonal(&lambda) * q.transpose();
            (a + a.transpose()) * 0.5
        });
    prop_oneof![1 => entries, 3 => spectral]
}

/// A positive semi-definite `B B^T` of rank `k` in 1..=N (rank deficient most of the time:
/// the filter's covariance after an update that pins a direction), `|B_ij|` in [0.3, 1] so
/// that no diagonal element is tiny, scaled by 10^e, `e` in [-6, 6], then shifted down by up
/// to half the top rung's smallest jitter (`shift` in [0, 1]) so that some inputs are
/// slightly indefinite, and given a random antisymmetric part up to 1e-9 of the scale (the
/// rounding asymmetry of `A P A^T`).
fn nearly_positive_semidefinite() -> impl Strategy<Value = Matrix> {
    (
        1..=N,
        prop::collection::vec((0.3f64..1.0, any::<bool>()), N * N),
        -6.0f64..6.0,
        0.0f64..1.0,
        prop::collection::vec(-1.0f64..1.0, N * N),
    )
        .prop_map(|(rank, b, e, shift, skew)| {
            let scale = 10f64.powf(e);
            let b = SMatrix::<f64, N, N>::from_fn(|i, j| {
                let (magnitude, negative) = b[i * N + j];
                if j < rank {
                    if negative { -magnitude } else { magnitude }
                } else {
                    0.0
                }
            }) * scale.sqrt();
            let a = b * b.transpose();
            let smallest_diagonal = (0..N).map(|i| a[(i, i)]).fold(f64::INFINITY, f64::min);
            let shifted = a - Matrix::identity() * (shift * 0.5 * TOP_RUNG * smallest_diagonal);
            let k = Matrix::from_iterator(skew) * (1e-9 * scale);
            shifted + (k - k.transpose()) * 0.5
        })
}

proptest! {
    #![proptest_config(proptest_config())]

    /// Any finite symmetric matrix, from clearly definite to clearly indefinite. Either the
    /// ladder succeeds, and then the result is symmetric positive definite, only the diagonal
    /// changed, each element by at most the top rung `1e-6 * scale_i` and never downwards,
    /// and `Repair::None` is reported exactly when the input already had a factor; or it
    /// refuses, leaves the input as it was, and the input is genuinely not positive definite:
    /// its smallest eigenvalue is at most `1e-12 |m|_F` (a refusal means even `m + D`, `D >= 0`
    /// diagonal, has no factor, so `lambda_min(m) <= lambda_min(m + D) <= ~N eps |m|`; 1e-12
    /// is that bound with margin for the eigensolver's own `N eps |m|` error).
    #[test]
    fn repair_of_any_symmetric_matrix_is_positive_definite_or_refused(m in any_symmetric()) {
        let mut repaired = m;
        let scale = jitter_scale(&m);
        match repair_covariance(&mut repaired) {
            Ok(repair) => {
                check_symmetric_positive_definite(&repaired)?;
                prop_assert_eq!(repair == Repair::None, cholesky_lower(&m).is_some());
                for r in 0..N {
                    for c in 0..N {
                        let change = repaired[(r, c)] - m[(r, c)];
                        if r == c {
                            // The top rung plus the rounding of the addition itself.
                            let jitter = TOP_RUNG * scale[r];
                            let most = jitter + 2.0 * EPS * (m[(r, r)].abs() + jitter);
                            prop_assert!(
                                (0.0..=most).contains(&change),
                                "diagonal {r} changed by {change:e} > {most:e}"
                            );
                        } else {
                            prop_assert_eq!(change, 0.0);
                        }
                    }
                }
            }
            Err(error) => {
                prop_assert_eq!(error, UkfError::CovarianceNotPositiveDefinite);
                prop_assert_eq!(repaired, m);
                let lambda_min = SymmetricEigen::new(m).eigenvalues.min();
                prop_assert!(
                    lambda_min <= 1e-12 * m.norm(),
                    "refused a matrix with lambda_min = {lambda_min:e}"
                );
            }
        }
    }

    /// Positive semi-definite matrices, rank deficient, slightly indefinite (by up to half
    /// the top rung) and slightly asymmetric: the ladder must always succeed, with a
    /// symmetric positive-definite result. By Weyl's inequality the top rung adds at least
    /// `1e-6 min_i scale_i` to every eigenvalue of the symmetric part while the shift removes
    /// at most half of that, so a refusal here would be a bug, not bad luck: the margin left,
    /// `0.5e-6 min_i P_ii >= 4.5e-8` of the scale (`P_ii >= 0.3^2`), is seven orders above
    /// the rounding of `B B^T` (~`N eps |B|^2`, 1e-14 of the scale).
    #[test]
    fn repair_of_a_nearly_semidefinite_matrix_always_succeeds(m in nearly_positive_semidefinite()) {
        let mut repaired = m;
        let outcome = repair_covariance(&mut repaired);
        prop_assert!(outcome.is_ok(), "refused {m}: {outcome:?}");
        check_symmetric_positive_definite(&repaired)?;
    }
}
