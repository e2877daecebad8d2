//! Sigma-point sets: defining moments for L = 1..=12, the golden simplex matrix of
//! docs/reference.md section 3, weights, and parameter validation.

use nalgebra::{SMatrix, SVector};
use ukf::{SigmaKind, SigmaPoints, UkfError};

/// The moments of a unit point set: `sum Wm Z = 0`, `sum Wc Z Z^T = I`, `sum Wm = 1`.
/// Tolerance 1e-12 (issue 3): entries of Z are at most sqrt(L + lambda) <= 5 and the sums
/// have at most 25 terms, so rounding is below 1e-14; 1e-12 leaves margin yet would catch any
/// wrong denominator (W0 for W1, integer division), which errs by O(1).
fn check_moments<const L: usize, const P: usize>(set: &SigmaPoints<L, P>) {
    let z = set.unit_points();
    let mean: SVector<f64, L> = z * set.mean_weights();
    assert!(mean.amax() < 1e-12, "L = {L}: sum W Z = {mean}");
    let mut second = SMatrix::<f64, L, L>::zeros();
    for i in 0..P {
        second += set.covariance_weights()[i] * z.column(i) * z.column(i).transpose();
    }
    let deviation = (second - SMatrix::<f64, L, L>::identity()).amax();
    assert!(
        deviation < 1e-12,
        "L = {L}: sum W Z Z^T - I = {deviation:e}"
    );
    // sum Wm = 1 up to the rounding of the weights themselves, whose magnitude reaches 1e6
    // for alpha = 1e-3 (Wm0 = 1 - L/(alpha^2 L): the cancellation of erratum 7).
    let magnitude: f64 = set.mean_weights().iter().map(|w| w.abs()).sum();
    let bound = 2.0 * P as f64 * f64::EPSILON * magnitude;
    let sum_error = set.mean_weights().sum() - 1.0;
    assert!(
        sum_error.abs() <= bound,
        "L = {L}: sum Wm - 1 = {sum_error:e} > {bound:e}"
    );
}

macro_rules! moments_for {
    ($($l:literal),*) => {$({
        const L: usize = $l;
        for w0 in [0.0, 0.25, 0.5, 0.9] {
            let set = SigmaPoints::<L, { L + 2 }>::spherical_simplex(w0).expect("valid w0");
            check_moments(&set);
        }
        for (alpha, beta, kappa) in [(1.0, 2.0, 0.0), (0.5, 2.0, 1.0), (1e-3, 2.0, 0.0), (1.0, 0.0, 3.0)] {
            let set = SigmaPoints::<L, { 2 * L + 1 }>::scaled_symmetric(alpha, beta, kappa)
                .expect("valid alpha, beta, kappa");
            check_moments(&set);
        }
    })*};
}

#[test]
fn both_sets_have_zero_mean_and_identity_covariance_for_l_1_to_12() {
    moments_for!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12);
}

#[test]
fn simplex_golden_matrix_l3_w0_quarter() {
    // docs/reference.md section 3, printed to 4 decimals: tolerance 5e-5 is half the last digit.
    let golden = [
        [0.0, -1.6330, 1.6330, 0.0, 0.0],
        [0.0, -0.9428, -0.9428, 1.8856, 0.0],
        [0.0, -0.6667, -0.6667, -0.6667, 2.0],
    ];
    let set = SigmaPoints::<3, 5>::spherical_simplex(0.25).expect("valid w0");
    for (row, golden_row) in golden.iter().enumerate() {
        for (column, value) in golden_row.iter().enumerate() {
            let got = set.unit_points()[(row, column)];
            assert!(
                (got - value).abs() < 5e-5,
                "Z[{row},{column}] = {got}, golden {value}"
            );
        }
    }
    // Exact closed forms behind the printed digits: W1 = 0.75 / 4 = 0.1875.
    assert!((set.unit_points()[(0, 2)] - (1.0f64 / 0.375).sqrt()).abs() < 1e-15);
    assert_eq!(
        set.mean_weights().as_slice(),
        &[0.25, 0.1875, 0.1875, 0.1875, 0.1875]
    );
    assert_eq!(set.kind(), SigmaKind::SphericalSimplex { w0: 0.25 });
}

#[test]
fn symmetric_weights_alpha1_beta2_kappa0_are_non_negative() {
    // Erratum 7: Wm0 = 0, Wc0 = 2, Wi = 1/(2L) for L = 6.
    let set = SigmaPoints::<6, 13>::scaled_symmetric(1.0, 2.0, 0.0).expect("valid");
    assert_eq!(set.mean_weights()[0], 0.0);
    assert_eq!(set.covariance_weights()[0], 2.0);
    for i in 1..13 {
        assert!((set.mean_weights()[i] - 1.0 / 12.0).abs() < 1e-16);
        assert!((set.covariance_weights()[i] - 1.0 / 12.0).abs() < 1e-16);
    }
    // Haykin kappa = 3 - L gives Wm0 = -1 for L = 6 (erratum 7).
    let haykin = SigmaPoints::<6, 13>::scaled_symmetric(1.0, 2.0, -3.0).expect("valid");
    assert!((haykin.mean_weights()[0] + 1.0).abs() < 1e-15);
}

#[test]
fn draw_reproduces_mean_and_covariance() {
    // The transform of unpropagated points chi = x + S Z must return (x, P) up to rounding.
    // With orbit-sized means (7e6 m) each deviation chi_i - x carries an absolute rounding
    // error delta of a few ulps of |x| (ulp(7e6) = 9.3e-10), so the mean is held to
    // 1e-14 |x|max (about 10 ulps) and the covariance to 4 delta sigma_max with
    // delta = 1e-14 |x|max: the first-order error of sum W (d + e)(d + e)^T.
    let x = SVector::<f64, 6>::from_column_slice(&[7.0e6, -1.0e5, 3.0e3, 1.0, -7.5e3, 2.0]);
    let a = SMatrix::<f64, 6, 6>::from_fn(|i, j| {
        ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 5.0 } else { 0.0 }
    });
    let p = a * a.transpose();
    let delta = 1e-14 * x.amax();
    let cov_tolerance = 4.0 * delta * p.amax().sqrt();
    fn check<const P: usize>(
        set: &SigmaPoints<6, P>,
        x: &SVector<f64, 6>,
        p: &SMatrix<f64, 6, 6>,
        delta: f64,
        cov_tolerance: f64,
    ) {
        let (m, c) = set.transform(&set.draw(x, p).expect("PD"));
        assert!(
            (m - x).amax() < delta,
            "{:?}: mean error {:e}",
            set.kind(),
            (m - x).amax()
        );
        assert!(
            (c - p).amax() < cov_tolerance,
            "{:?}: cov error {:e}",
            set.kind(),
            (c - p).amax()
        );
    }
    check(
        &SigmaPoints::<6, 13>::scaled_symmetric(1.0, 2.0, 0.0).expect("valid"),
        &x,
        &p,
        delta,
        cov_tolerance,
    );
    check(
        &SigmaPoints::<6, 8>::spherical_simplex(0.1).expect("valid"),
        &x,
        &p,
        delta,
        cov_tolerance,
    );
}

#[test]
fn invalid_parameters_are_rejected() {
    for w0 in [-0.1, 1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            SigmaPoints::<3, 5>::spherical_simplex(w0),
            Err(UkfError::InvalidParameter { name: "w0", .. })
        ));
    }
    assert!(SigmaPoints::<3, 7>::scaled_symmetric(0.0, 2.0, 0.0).is_err());
    assert!(SigmaPoints::<3, 7>::scaled_symmetric(1.0, 2.0, -3.0).is_err()); // L + lambda = 0
    assert!(SigmaPoints::<3, 7>::scaled_symmetric(1.0, f64::NAN, 0.0).is_err());
    let set = SigmaPoints::<2, 4>::spherical_simplex(0.2).expect("valid");
    let not_pd = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0);
    assert_eq!(
        set.draw(&SVector::zeros(), &not_pd),
        Err(UkfError::CovarianceNotPositiveDefinite)
    );
}
