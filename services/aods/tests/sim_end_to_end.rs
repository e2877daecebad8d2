//! `aods sim` end to end through the real binary: the default scenario with all sensors, the
//! requirement-level bounds, and reproducibility by seed.

use std::process::Command;

fn aods_sim(args: &[&str]) -> serde_json::Value {
    let output = Command::new(env!("CARGO_BIN_EXE_aods"))
        .arg("sim")
        .args(args)
        .arg("--json")
        .output()
        .expect("aods runs");
    assert!(
        output.status.success(),
        "aods sim failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("one JSON object on stdout")
}

fn number(summary: &serde_json::Value, path: &[&str]) -> f64 {
    let mut value = summary;
    for key in path {
        value = &value[*key];
    }
    value
        .as_f64()
        .unwrap_or_else(|| panic!("{path:?} is not a number in {summary}"))
}

#[test]
fn default_scenario_all_sensors_meets_the_requirement_lines() {
    let summary = aods_sim(&["--duration-orbits", "3", "--seed", "1"]);
    let attitude_rms = number(&summary, &["attitude_error_deg", "rms"]);
    let position_rms = number(&summary, &["position_error_m", "rms"]);
    println!(
        "3 orbits, all sensors: attitude RMS {attitude_rms:.4} deg, p95 {:.4}, max {:.4}; \
         position RMS {position_rms:.1} m; summary {summary}",
        number(&summary, &["attitude_error_deg", "p95"]),
        number(&summary, &["attitude_error_deg", "max"]),
    );
    // Issue 4: attitude error RMS under 0.1 deg and position RMS under 1 km (after the stated
    // convergence time), 3 orbits, all sensors.
    assert!(
        attitude_rms < 0.1,
        "attitude RMS {attitude_rms} deg (sunlit {} deg, eclipse {} deg; Max Current sun-vector \
         error RMS {} deg against the scenario's r_sun_rad)",
        number(&summary, &["attitude_error_sunlit_deg", "rms"]),
        number(&summary, &["attitude_error_eclipse_deg", "rms"]),
        number(&summary, &["sun_vector_error_deg", "rms"]),
    );
    assert!(position_rms < 1000.0, "position RMS {position_rms} m");
    for key in [
        "seed",
        "duration_s",
        "attitude_error_sunlit_deg",
        "attitude_error_eclipse_deg",
        "velocity_error_m_s",
        "mag_bias_error_nT",
        "gps_duty",
    ] {
        assert!(!summary[key].is_null(), "{key} missing in {summary}");
    }
}

#[test]
fn same_seed_same_output_different_seed_different_noise() {
    let base = std::env::temp_dir().join(format!("aods-sim-seed-{}", std::process::id()));
    let run = |seed: &str, dir: &str| {
        let out = base.join(dir);
        let out_arg = out.to_str().expect("UTF-8 temp path").to_owned();
        let summary = aods_sim(&[
            "--duration-orbits",
            "0.1",
            "--convergence-s",
            "0",
            "--seed",
            seed,
            "--out",
            &out_arg,
        ]);
        let csv = std::fs::read(out.join("timeseries.csv")).expect("CSV written");
        (summary, csv)
    };
    let (first, first_csv) = run("7", "a");
    let (again, again_csv) = run("7", "b");
    let (other, other_csv) = run("8", "c");
    std::fs::remove_dir_all(&base).expect("temp dir removed");
    assert_eq!(first, again, "same seed, same summary");
    assert!(
        first_csv == again_csv,
        "same seed, byte-identical time series"
    );
    assert_ne!(
        first["attitude_error_deg"], other["attitude_error_deg"],
        "different noise"
    );
    assert!(
        first_csv != other_csv,
        "a different seed draws different noise"
    );
}
