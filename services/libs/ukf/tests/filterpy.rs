//! The engine against an independent UKF: filterpy 2.0.0 `UnscentedKalmanFilter` on two
//! nonlinear problems, through services/libs/ukf/testdata/filterpy_ukf.json made by
//! scripts/gen_ukf_vectors.py (filterpy 2.0.0, numpy 2.4.6, scipy 1.17.1).
//!
//! The script redraws filterpy's points from the predicted (x, P) before every update, as the
//! thesis algorithm does (filterpy would otherwise reuse the propagated points).
//!
//! Simplex caveat: filterpy's `SimplexSigmaPoints` (Moireau and Chapelle) has n + 1 points,
//! no centre, all weights 1/(n + 1). That is Julier's set with W0 = 0 with rows 2..n negated
//! (a reflection: same moments, different points). The UKF comparison with the simplex set is
//! therefore run for n = 1, where the sets coincide; the relation for n = 2..6 is checked
//! point by point in `filterpy_simplex_is_julier_w0_zero_reflected`.

use nalgebra::{SMatrix, SVector};
use serde_json::Value;
use ukf::{Gate, SigmaPoints, Ukf, UkfError};

fn vectors() -> Value {
    serde_json::from_str(include_str!("../testdata/filterpy_ukf.json")).expect("valid JSON")
}

fn matrix<const R: usize, const C: usize>(v: &Value) -> SMatrix<f64, R, C> {
    let rows = v.as_array().expect("rows");
    SMatrix::from_fn(|i, j| match &rows[i] {
        Value::Array(row) => row[j].as_f64().expect("number"),
        scalar => scalar.as_f64().expect("number"),
    })
}

fn vector<const N: usize>(v: &Value) -> SVector<f64, N> {
    let a = v.as_array().expect("array");
    SVector::from_fn(|i, _| a[i].as_f64().expect("number"))
}

/// Same mean and covariance to 1e-9 relative (issue 3), relative to the largest entry.
/// Both sides evaluate identical formulas in f64; the only differences are summation order,
/// filterpy's explicit `inv(S)` versus our Cholesky solve, and libm's sin/cos/atan2, all at
/// the 1e-15 level, amplified by at most the conditioning of S over 15-20 steps.
fn assert_close<const R: usize, const C: usize>(
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
    what: &str,
) -> f64 {
    let error = (a - b).amax() / b.amax();
    assert!(error <= 1e-9, "{what}: relative error {error:e}");
    error
}

#[test]
fn merwe_points_on_bearing_range_problem_match_filterpy() {
    let v = vectors();
    let mut worst = 0.0f64;
    for case in v["bearing_range"].as_array().expect("cases") {
        let (alpha, beta, kappa) = (
            case["alpha"].as_f64().expect("a"),
            case["beta"].as_f64().expect("b"),
            case["kappa"].as_f64().expect("k"),
        );
        let dt = case["dt"].as_f64().expect("dt");
        let speed = case["speed"].as_f64().expect("speed");
        let q: SMatrix<f64, 3, 3> = matrix(&case["q"]);
        let r: SMatrix<f64, 2, 2> = matrix(&case["r"]);
        let points = SigmaPoints::<3, 7>::scaled_symmetric(alpha, beta, kappa).expect("valid");
        let mut filter = Ukf::new(points, vector(&case["x0"]), matrix(&case["p0"])).expect("valid");
        let gate = Gate::<2>::disabled();
        for step in case["steps"].as_array().expect("steps") {
            filter
                .predict(&q, |chi: &mut SMatrix<f64, 3, 7>| -> Result<(), UkfError> {
                    for mut c in chi.column_iter_mut() {
                        let (x, y, heading) = (c[0], c[1], c[2]);
                        c[0] = x + dt * speed * heading.cos();
                        c[1] = y + dt * speed * heading.sin();
                        c[2] = heading + dt * 0.3 * (x / 10.0).sin();
                    }
                    Ok(())
                })
                .expect("predict");
            worst = worst.max(assert_close(
                filter.state(),
                &vector(&step["x_pred"]),
                "x_pred",
            ));
            worst = worst.max(assert_close(
                filter.covariance(),
                &matrix(&step["p_pred"]),
                "p_pred",
            ));
            filter
                .update(&vector(&step["z"]), &r, &gate, |p| {
                    SVector::<f64, 2>::new(p[0].hypot(p[1]), p[1].atan2(p[0]))
                })
                .expect("update");
            worst = worst.max(assert_close(
                filter.state(),
                &vector(&step["x_upd"]),
                "x_upd",
            ));
            worst = worst.max(assert_close(
                filter.covariance(),
                &matrix(&step["p_upd"]),
                "p_upd",
            ));
        }
    }
    println!("Merwe sets vs filterpy, worst relative difference: {worst:e}");
}

#[test]
fn simplex_points_on_growth_model_match_filterpy_n1() {
    let v = vectors();
    let case = &v["growth_model"];
    let q: SMatrix<f64, 1, 1> = matrix(&case["q"]);
    let r: SMatrix<f64, 1, 1> = matrix(&case["r"]);
    // Julier W0 = 0: the zero-weight centre contributes nothing; the other two points are
    // filterpy's two points.
    let points = SigmaPoints::<1, 3>::spherical_simplex(0.0).expect("valid");
    let mut filter = Ukf::new(points, vector(&case["x0"]), matrix(&case["p0"])).expect("valid");
    let gate = Gate::<1>::disabled();
    let mut worst = 0.0f64;
    for step in case["steps"].as_array().expect("steps") {
        let k = step["k"].as_f64().expect("k");
        filter
            .predict(&q, |chi: &mut SMatrix<f64, 1, 3>| -> Result<(), UkfError> {
                chi.apply(|x| *x = 0.5 * *x + 25.0 * *x / (1.0 + *x * *x) + 8.0 * (1.2 * k).cos());
                Ok(())
            })
            .expect("predict");
        worst = worst.max(assert_close(
            filter.state(),
            &vector(&step["x_pred"]),
            "x_pred",
        ));
        worst = worst.max(assert_close(
            filter.covariance(),
            &matrix(&step["p_pred"]),
            "p_pred",
        ));
        filter
            .update(&vector(&step["z"]), &r, &gate, |p| p * p / 20.0)
            .expect("update");
        worst = worst.max(assert_close(
            filter.state(),
            &vector(&step["x_upd"]),
            "x_upd",
        ));
        worst = worst.max(assert_close(
            filter.covariance(),
            &matrix(&step["p_upd"]),
            "p_upd",
        ));
    }
    println!("simplex n = 1 vs filterpy, worst relative difference: {worst:e}");
}

fn check_reflection<const L: usize, const P: usize>(v: &Value) {
    let theirs = &v["filterpy_simplex_unit_points"][L.to_string()];
    let julier = SigmaPoints::<L, P>::spherical_simplex(0.0).expect("valid");
    for row in 0..L {
        let sign = if row == 0 { 1.0 } else { -1.0 };
        for point in 0..=L {
            let expected = theirs[row][point].as_f64().expect("number");
            // Julier column 0 is the zero-weight centre; filterpy's point k is Julier's k + 1.
            let ours = sign * julier.unit_points()[(row, point + 1)];
            // 1e-14 absolute: entries are O(1) closed forms evaluated two ways.
            assert!(
                (ours - expected).abs() < 1e-14,
                "n {L} row {row} point {point}: {ours} vs {expected}"
            );
        }
    }
}

#[test]
fn filterpy_simplex_is_julier_w0_zero_reflected() {
    let v = vectors();
    check_reflection::<1, 3>(&v);
    check_reflection::<2, 4>(&v);
    check_reflection::<3, 5>(&v);
    check_reflection::<4, 6>(&v);
    check_reflection::<5, 7>(&v);
    check_reflection::<6, 8>(&v);
}
