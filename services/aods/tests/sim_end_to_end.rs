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
    // convergence time), 3 orbits, all sensors. The bounds are regression bounds at 2x what this
    // seeded run measured (`cargo test -p aods --test sim_end_to_end -- --nocapture`): attitude RMS
    // 0.0231 deg and max 0.1431 deg, position RMS 12.6 m (the requirement lines would let the
    // attitude regress 4x and the position 80x unnoticed).
    let attitude_max = number(&summary, &["attitude_error_deg", "max"]);
    assert!(
        attitude_max < 0.29,
        "attitude max {attitude_max} deg (measured 0.1431)"
    );
    assert!(
        attitude_rms < 0.047,
        "attitude RMS {attitude_rms} deg (sunlit {} deg, eclipse {} deg; Max Current sun-vector \
         error RMS {} deg against the scenario's r_sun_rad)",
        number(&summary, &["attitude_error_sunlit_deg", "rms"]),
        number(&summary, &["attitude_error_eclipse_deg", "rms"]),
        number(&summary, &["sun_vector_error_deg", "rms"]),
    );
    assert!(
        position_rms < 25.0,
        "position RMS {position_rms} m (measured 12.6)"
    );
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

/// The number `"field":<number>` inside the JSON object `"object":{...}` of `text` (an object
/// without nested objects), parsed by `str::parse::<f64>` (correctly rounded).
fn exact_number(text: &str, object: &str, field: &str) -> f64 {
    let start = text
        .find(&format!("\"{object}\":{{"))
        .unwrap_or_else(|| panic!("{object} in {text}"));
    let body = &text[start..start + text[start..].find('}').expect("object closed")];
    let value_start = body
        .find(&format!("\"{field}\":"))
        .unwrap_or_else(|| panic!("{object}.{field} in {text}"))
        + field.len()
        + 3;
    let value = &body[value_start..];
    let end = value.find(',').unwrap_or(value.len());
    value[..end].parse().expect("a JSON number")
}

#[test]
fn csv_time_series_and_json_summary_agree() {
    let out = std::env::temp_dir().join(format!("aods-sim-csv-{}", std::process::id()));
    let out_arg = out.to_str().expect("UTF-8 temp path").to_owned();
    let convergence_s = 300.0;
    let summary = aods_sim(&[
        "--duration-orbits",
        "0.2",
        "--convergence-s",
        "300",
        "--seed",
        "3",
        "--out",
        &out_arg,
    ]);
    let text = std::fs::read_to_string(out.join("timeseries.csv")).expect("CSV written");
    let written_text = std::fs::read_to_string(out.join("summary.json")).expect("summary written");
    let written: serde_json::Value =
        serde_json::from_str(&written_text).expect("summary.json is JSON");
    std::fs::remove_dir_all(&out).expect("temp dir removed");
    assert_eq!(written, summary, "summary.json is what --json printed");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .expect("column present")
    };
    let (t, error, position) = (
        column("t_s"),
        column("attitude_error_deg"),
        column("position_error_m"),
    );
    let mut attitude = Vec::new();
    let mut positions = Vec::new();
    for line in lines {
        let fields: Vec<f64> = line
            .split(',')
            .map(|f| f.parse().expect("a number"))
            .collect();
        assert_eq!(fields.len(), header.len());
        if fields[t] >= convergence_s {
            attitude.extend([fields[error]].into_iter().filter(|e| e.is_finite()));
            positions.extend([fields[position]].into_iter().filter(|e| e.is_finite()));
        }
    }
    let rms = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt();
    let json = |path: [&str; 2]| summary[path[0]][path[1]].as_f64().expect("a number");
    // The CSV holds every value with round-trip precision and the statistics use the same
    // samples in the same order, so the RMS agree to the last bit. The RMS is read from the
    // JSON text with the standard library's correctly rounded parser: serde_json without its
    // `float_roundtrip` feature may parse a 17-digit number one ulp off.
    assert_eq!(
        rms(&attitude),
        exact_number(&written_text, "attitude_error_deg", "rms")
    );
    assert_eq!(
        rms(&positions),
        exact_number(&written_text, "position_error_m", "rms")
    );
    assert_eq!(attitude.len() as f64, json(["attitude_error_deg", "count"]));
}
