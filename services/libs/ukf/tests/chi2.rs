//! Chi-square CDF/quantile against published values (docs/reference.md section 8) and scipy
//! (services/libs/ukf/testdata/filterpy_ukf.json, made by scripts/gen_ukf_vectors.py with scipy 1.17.1).

use ukf::{Gate, UkfError, chi2_cdf, chi2_quantile, nees_band};

fn vectors() -> serde_json::Value {
    serde_json::from_str(include_str!("../testdata/filterpy_ukf.json")).expect("valid JSON")
}

#[test]
fn quantiles_match_reference_section_8() {
    // Printed to 3 decimals: tolerance 5e-4 is half the last digit.
    let published = [
        (1, [3.841, 6.635, 10.828]),
        (3, [7.815, 11.345, 16.266]),
        (6, [12.592, 16.812, 22.458]),
    ];
    for (dof, values) in published {
        for (p, expected) in [0.95, 0.99, 0.999].into_iter().zip(values) {
            let x = chi2_quantile(dof, p).expect("in domain");
            assert!(
                (x - expected).abs() < 5e-4,
                "chi2_{dof}({p}) = {x}, published {expected}"
            );
        }
    }
}

#[test]
fn quantiles_match_scipy_for_dof_1_to_12() {
    // Relative 1e-10: our quantile iterates to a few ulps on a CDF accurate to ~1e-15; scipy's
    // (Cephes) is accurate to ~1e-14. 1e-10 catches any formula error by many orders.
    let v = vectors();
    let table = v["chi2_ppf"].as_array().expect("array");
    assert_eq!(table.len(), 36);
    for row in table {
        let dof = row["dof"].as_u64().expect("dof") as usize;
        let p = row["p"].as_f64().expect("p");
        let expected = row["x"].as_f64().expect("x");
        let x = chi2_quantile(dof, p).expect("in domain");
        assert!(
            (x - expected).abs() <= 1e-10 * expected,
            "dof {dof} p {p}: {x} vs scipy {expected}"
        );
        let back = chi2_cdf(dof, x).expect("in domain");
        assert!(
            (back - p).abs() < 1e-13,
            "cdf(quantile) = {back} for p = {p}"
        );
    }
}

#[test]
fn nees_bands_match_reference_and_scipy() {
    // docs/reference.md section 8, 3 decimals (tolerance 5e-4).
    for (dim, runs, low, high) in [
        (3, 25, 2.118, 4.034),
        (3, 50, 2.360, 3.716),
        (6, 25, 4.719, 7.432),
        (6, 50, 5.078, 6.997),
    ] {
        let (l, h) = nees_band(dim, runs, 0.95).expect("in domain");
        assert!(
            (l - low).abs() < 5e-4 && (h - high).abs() < 5e-4,
            "n {dim} N {runs}: [{l}, {h}]"
        );
    }
    for row in vectors()["nees_band_95"].as_array().expect("array") {
        let dim = row["dim"].as_u64().expect("dim") as usize;
        let runs = row["runs"].as_u64().expect("runs") as usize;
        let (l, h) = nees_band(dim, runs, 0.95).expect("in domain");
        let (el, eh) = (
            row["low"].as_f64().expect("low"),
            row["high"].as_f64().expect("high"),
        );
        assert!(
            (l - el).abs() <= 1e-10 * el && (h - eh).abs() <= 1e-10 * eh,
            "n {dim} N {runs}"
        );
    }
}

#[test]
fn gate_threshold_uses_the_measurement_dimension() {
    let g3 = Gate::<3>::chi_square(0.99).expect("valid");
    let g6 = Gate::<6>::chi_square(0.99).expect("valid");
    assert!((g3.threshold() - 11.345).abs() < 5e-4);
    assert!((g6.threshold() - 16.812).abs() < 5e-4);
    assert_eq!(Gate::<2>::disabled().threshold(), f64::INFINITY);
}

#[test]
fn domain_errors() {
    assert_eq!(chi2_quantile(0, 0.5), Err(UkfError::Chi2Domain));
    assert_eq!(chi2_quantile(3, 1.0), Err(UkfError::Chi2Domain));
    assert_eq!(chi2_quantile(3, f64::NAN), Err(UkfError::Chi2Domain));
    assert_eq!(chi2_cdf(3, f64::NAN), Err(UkfError::Chi2Domain));
    assert_eq!(chi2_cdf(2, 0.0), Ok(0.0));
    assert!(Gate::<0>::chi_square(0.99).is_err());
    assert!(nees_band(6, 0, 0.95).is_err());
}
