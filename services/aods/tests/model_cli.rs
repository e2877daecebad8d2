//! `aods model ...` from the outside: the printed JSON equals the astro library's own result,
//! and bad input exits non-zero with one line naming the bad argument.
//!
//! serde_json prints f64 in shortest round-trip form, but its default parser (without the
//! `float_roundtrip` feature) may land 1 ulp off: "equal" below means within 2 ulp.

use astro::frames::{self, EarthOrientation};
use astro::gravity::Geopotential;
use astro::time::Epoch;
use astro::{atmosphere, sun};
use nalgebra::Vector3;
use serde_json::Value;
use std::process::Command;

const UTC: &str = "2026-03-20T00:00:00Z";

fn aods(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_aods"))
        .arg("model")
        .args(args)
        .output()
        .expect("aods runs")
}

/// Runs a good command: exit 0, exactly one line of JSON on stdout.
fn json(args: &[&str]) -> Value {
    let out = aods(args);
    let stdout = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.lines().count(), 1, "{args:?}: {stdout}");
    serde_json::from_str(&stdout).expect("one JSON object")
}

fn vec3(v: &Value) -> Vector3<f64> {
    let c = |i: usize| v[i].as_f64().expect("number");
    Vector3::new(c(0), c(1), c(2))
}

/// Equal to within 2 ulp per component (see the module documentation).
fn assert_same(got: Vector3<f64>, expected: Vector3<f64>) {
    for (g, e) in got.iter().zip(expected.iter()) {
        assert!(
            (g - e).abs() <= 2.0 * f64::EPSILON * e.abs(),
            "{got} vs {expected}"
        );
    }
}

fn epoch() -> Epoch {
    Epoch::from_utc_iso(UTC).expect("valid epoch")
}

#[test]
fn gravity_equals_the_library() {
    let out = json(&[
        "gravity", "--ecef-m", "4000000", "-3000000", "4500000", "--degree", "18", "--order", "18",
    ]);
    let expected = Geopotential::egm96(18, 18)
        .expect("table")
        .accel_ecef(&Vector3::new(4e6, -3e6, 4.5e6));
    assert_same(vec3(&out["accel_ecef_m_s2"]), expected);
}

/// Without `--order` the order is the degree: `--degree 2` alone is the 2x2 field (it used to
/// be refused, the order defaulting to 18).
#[test]
fn gravity_order_defaults_to_the_degree() {
    let r = Vector3::new(4e6, -3e6, 4.5e6);
    for degree in [0, 2, 70] {
        let text = degree.to_string();
        let out = json(&[
            "gravity", "--ecef-m", "4000000", "-3000000", "4500000", "--degree", &text,
        ]);
        let expected = Geopotential::egm96(degree, degree)
            .expect("table")
            .accel_ecef(&r);
        assert_same(vec3(&out["accel_ecef_m_s2"]), expected);
    }
    // An explicit order still counts (and differs from the full degree's).
    let out = json(&[
        "gravity", "--ecef-m", "4000000", "-3000000", "4500000", "--degree", "2", "--order", "0",
    ]);
    let zonal = Geopotential::egm96(2, 0).expect("table").accel_ecef(&r);
    assert_same(vec3(&out["accel_ecef_m_s2"]), zonal);
}

#[test]
fn frame_equals_the_library_both_ways() {
    let eop = EarthOrientation {
        ut1_utc_s: -0.2,
        ..EarthOrientation::default()
    };
    let r = Vector3::new(7e6, -1e6, 2e5);
    let out = json(&[
        "frame",
        "--utc",
        UTC,
        "--eci-m",
        "7000000",
        "-1000000",
        "200000",
        "--ut1-utc-s",
        "-0.2",
    ]);
    let ecef = vec3(&out["ecef_m"]);
    assert_same(ecef, frames::gcrf_to_itrf(epoch(), &eop) * r);
    let x = ecef.map(|c| c.to_string());
    let back = json(&[
        "frame",
        "--utc",
        UTC,
        "--ecef-m",
        &x[0],
        &x[1],
        &x[2],
        "--ut1-utc-s",
        "-0.2",
    ]);
    // The round trip through a rotation and its transpose: rounding only, 1e-8 m at 7000 km.
    assert!((vec3(&back["eci_m"]) - r).norm() < 1e-8);
}

#[test]
fn sun_and_density_equal_the_library() {
    let out = json(&["sun", "--utc", UTC, "--precision", "high"]);
    assert_same(vec3(&out["eci_m"]), sun::position_high(epoch()));
    let out = json(&["density", "--alt-km", "600"]);
    let rho = atmosphere::us76_density(600e3).expect("in range");
    let got = out["density_kg_m3"].as_f64().expect("number");
    assert!(
        (got - rho).abs() <= 2.0 * f64::EPSILON * rho,
        "{got} vs {rho}"
    );
}

/// A propagation with a point-mass Earth over one period of a circular orbit returns to its
/// start (Kepler; DP8(7) at 30 s is good to far below a millimetre, tests/propagation_twobody.rs
/// in astro): within 1 mm.
#[test]
fn propagate_closes_a_kepler_orbit() {
    let gm = Geopotential::point_mass().gm();
    let r: f64 = 7_000_000.0;
    let v = (gm / r).sqrt();
    let period = 2.0 * std::f64::consts::PI * (r.powi(3) / gm).sqrt();
    let (v_s, p_s) = (v.to_string(), period.to_string());
    let out = json(&[
        "propagate",
        "--utc",
        UTC,
        "--eci-m",
        "7000000",
        "0",
        "0",
        "--eci-m-s",
        "0",
        &v_s,
        "0",
        "--duration-s",
        &p_s,
        "--forces",
        "point",
        "--integrator",
        "dp87",
        "--step-s",
        "30",
    ]);
    assert!((vec3(&out["eci_m"]) - Vector3::new(r, 0.0, 0.0)).norm() < 1e-3);
    assert!((vec3(&out["eci_m_s"]) - Vector3::new(0.0, v, 0.0)).norm() < 1e-6);
}

/// Bad input: non-zero exit, nothing on stdout, one line on stderr naming the argument.
#[test]
fn bad_input_fails_with_one_line_naming_the_argument() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["density", "--alt-km", "600", "--model", "msis"],
            "--model",
        ),
        (
            &[
                "eclipse", "--utc", UTC, "--eci-m", "7e6", "0", "0", "--model", "round",
            ],
            "--model",
        ),
        // Inside the Earth: used to print a lit fraction of 0 with exit 0.
        (
            &["eclipse", "--utc", UTC, "--eci-m", "1000", "0", "0"],
            "--eci-m",
        ),
        (
            &["eclipse", "--utc", UTC, "--eci-m", "0", "0", "6350000"],
            "inside the Earth",
        ),
        (&["density", "--alt-km", "1200"], "--alt-km"),
        (&["density", "--alt-km", "-5"], "--alt-km"),
        (&["sun", "--utc", "2026-02-30T00:00:00Z"], "--utc"),
        (&["sun", "--utc", "yesterday"], "--utc"),
        (
            &["sun", "--utc", UTC, "--precision", "medium"],
            "--precision",
        ),
        (&["gravity", "--ecef-m", "7e6", "NaN", "0"], "--ecef-m"),
        (&["gravity", "--ecef-m", "7e6", "0", "inf"], "--ecef-m"),
        (
            &["gravity", "--ecef-m", "7e6", "0", "0", "--degree", "71"],
            "--degree",
        ),
        (
            &["gravity", "--ecef-m", "7e6", "0", "0", "--degree", "ten"],
            "--degree",
        ),
        (
            &[
                "gravity", "--ecef-m", "7e6", "0", "0", "--degree", "2", "--order", "3",
            ],
            "--order",
        ),
        (
            &[
                "igrf",
                "--utc",
                UTC,
                "--lat-deg",
                "95",
                "--lon-deg",
                "0",
                "--alt-km",
                "600",
            ],
            "--lat-deg",
        ),
        (
            &[
                "igrf",
                "--utc",
                UTC,
                "--lat-deg",
                "45",
                "--lon-deg",
                "0",
                "--alt-km",
                "2500",
            ],
            "--alt-km",
        ),
        (
            &[
                "igrf",
                "--utc",
                "1890-01-01T00:00:00Z",
                "--lat-deg",
                "45",
                "--lon-deg",
                "0",
                "--alt-km",
                "600",
            ],
            "--utc",
        ),
        (
            &[
                "igrf",
                "--utc",
                UTC,
                "--lat-deg",
                "45",
                "--lon-deg",
                "0",
                "--alt-km",
                "600",
                "--degree",
                "14",
            ],
            "--degree",
        ),
        (
            &[
                "frame",
                "--utc",
                UTC,
                "--eci-m",
                "7e6",
                "0",
                "0",
                "--ut1-utc-s",
                "2",
            ],
            "--ut1-utc-s",
        ),
        (&["frame", "--utc", UTC], "--eci-m"),
        (
            &[
                "propagate",
                "--utc",
                UTC,
                "--eci-m",
                "7e6",
                "0",
                "0",
                "--eci-m-s",
                "0",
                "7500",
                "0",
                "--duration-s",
                "60",
                "--forces",
                "egm96:99",
            ],
            "--forces",
        ),
        (
            &[
                "propagate",
                "--utc",
                UTC,
                "--eci-m",
                "7e6",
                "0",
                "0",
                "--eci-m-s",
                "0",
                "7500",
                "0",
                "--duration-s",
                "60",
                "--integrator",
                "euler",
            ],
            "--integrator",
        ),
        (
            &[
                "propagate",
                "--utc",
                UTC,
                "--eci-m",
                "7e6",
                "0",
                "0",
                "--eci-m-s",
                "0",
                "7500",
                "0",
                "--duration-s",
                "NaN",
            ],
            "--duration-s",
        ),
    ];
    let propagate = |duration: &'static str, step: &'static str| -> Vec<&'static str> {
        vec![
            "propagate",
            "--utc",
            UTC,
            "--eci-m",
            "7e6",
            "0",
            "0",
            "--eci-m-s",
            "0",
            "7500",
            "0",
            "--duration-s",
            duration,
            "--step-s",
            step,
        ]
    };
    // A tiny step used to hang for hours (8.6e10 steps); 0 printed a 300-digit bound.
    let step_cases = [
        propagate("86400", "1e-6"),
        propagate("86400", "0"),
        propagate("86400", "0.01"),
        propagate("60", "601"),
    ];
    // A re-entry (6400 km at 100 m/s, 22 km high) used to print 1e13 m with exit 0.
    let re_entry = |forces: &'static str| -> Vec<&'static str> {
        vec![
            "propagate",
            "--utc",
            UTC,
            "--eci-m",
            "6400000",
            "0",
            "0",
            "--eci-m-s",
            "0",
            "100",
            "0",
            "--duration-s",
            "86400",
            "--forces",
            forces,
        ]
    };
    let re_entries = [
        (re_entry("egm96:18,drag"), "drag: geodetic height"),
        (re_entry("egm96:18"), "geocentric radius"),
    ];
    let cases: Vec<(&[&str], &str)> = cases
        .iter()
        .copied()
        .chain(step_cases.iter().map(|c| (c.as_slice(), "--step-s")))
        .chain(re_entries.iter().map(|(c, name)| (c.as_slice(), *name)))
        .collect();
    for (args, name) in &cases {
        let out = aods(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            out.stdout.is_empty(),
            "{args:?} printed {}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("aods: ") && stderr.contains(name),
            "{args:?}: {stderr}"
        );
        // Bounds print readably (no 300-digit f64::MIN_POSITIVE).
        assert!(stderr.len() < 200, "{args:?}: {stderr}");
    }
    // Command-line errors found by the parser (unknown model, missing argument, wrong count of
    // numbers) follow the same rule: exit 1 with one line naming the bad argument.
    let parser_cases: [(&[&str], &str); 3] = [
        (&["wind"], "wind"),
        (&["sun"], "--utc"),
        (&["frame", "--utc", UTC, "--ecef-m", "1", "2"], "--ecef-m"),
    ];
    for (args, name) in parser_cases {
        let out = aods(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("aods: ") && stderr.contains(name),
            "{args:?}: {stderr}"
        );
    }
}

/// Just above the pole (6360 km from the centre, 3.2 km above the WGS-84 polar radius, far
/// below the equatorial one) is outside the Earth: accepted, a fraction in [0, 1], equal to
/// the library's. The inside-the-Earth check is geodetic, not spherical.
#[test]
fn eclipse_above_the_pole_is_accepted() {
    let out = json(&["eclipse", "--utc", UTC, "--eci-m", "0", "0", "6360000"]);
    let lit = out["lit_fraction"].as_f64().expect("number");
    let expected = astro::eclipse::lit_fraction_conical(
        &Vector3::new(0.0, 0.0, 6.36e6),
        &sun::position_high(epoch()),
    );
    assert_eq!(lit, expected);
    assert!((0.0..=1.0).contains(&lit));
}
