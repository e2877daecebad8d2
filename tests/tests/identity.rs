//! With the same seed, scenario and duration, `aods run` in lockstep (five processes over
//! iceoryx2) and `aods sim` (one process) produce the same estimate series, step by step and
//! bit for bit, because both run the same stage code (`acquisition::Acquisition`,
//! `mission::{PrefilterStage, OrbitStage, AttitudeStage}`) on the same payloads, converted by
//! the one `mission::wire`.
//!
//! Both write `timeseries.csv` with `--out` through the same writer, which prints every f64 in
//! Rust's shortest round-trip form, so equal text is equal bits. Compared: every row (one per
//! 1 s step) and every column that the bus carries: the truth, the attitude and orbit
//! estimates with their 1-sigma, every error, NEES, the accepted measurements and their NIS,
//! the GPS fixes' NIS and pre-fit residuals.
//! The one column left out is the prefilter's sun-vector error, which needs the true Sun
//! direction (not on the bus: `aods run` writes NaN there, checked). Then the summaries'
//! statistics, which both compute from those rows.

use aods_system_tests::{AodsRun, assert_domain_clean, bin_dir, serial, unique_domain};
use serde_json::Value;
use std::path::Path;
use std::time::Duration;

/// A 1-orbit lockstep run takes about 4 s here; generous for a loaded 2-core machine.
const RUN_TIMEOUT: Duration = Duration::from_secs(90);
/// The engine-only column (see the module documentation).
const ENGINE_ONLY_COLUMN: &str = "sun_vector_error_deg";

fn read_csv(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{} unreadable: {e}", path.display()));
    text.lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn lockstep_run_is_bit_identical_to_the_in_process_engine_step_by_step() {
    let _serial = serial();
    let domain = unique_domain("identity");
    let out = std::env::temp_dir().join(&domain);
    let (bus_dir, engine_dir) = (out.join("run"), out.join("sim"));
    let (bus_text, engine_text) = (
        bus_dir.display().to_string(),
        engine_dir.display().to_string(),
    );
    let common = ["--duration-orbits", "1", "--seed", "11", "--json"];

    let mut run_args = common.to_vec();
    run_args.extend(["--domain", &domain, "--out", &bus_text]);
    let (status, bus_json, stderr) = AodsRun::start(&run_args).finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:?}"
    );
    let sim = std::process::Command::new(bin_dir().join("aods"))
        .arg("sim")
        .args(common)
        .args(["--out", &engine_text])
        .output()
        .expect("aods sim runs");
    assert!(sim.status.success(), "aods sim failed: {sim:?}");

    let bus = read_csv(&bus_dir.join("timeseries.csv"));
    let engine = read_csv(&engine_dir.join("timeseries.csv"));
    let header = &engine[0];
    assert_eq!(&bus[0], header, "same columns");
    assert_eq!(bus.len(), engine.len(), "same number of steps");
    // One orbit of 1 s steps, and the run was not trivial: estimates converged in it.
    assert!(engine.len() > 5_000, "{} rows", engine.len());
    let column = |name: &str| header.iter().position(|h| h == name).expect("column");
    let skipped = column(ENGINE_ONLY_COLUMN);
    let mut compared = 0usize;
    for (row, (b, e)) in bus.iter().zip(&engine).enumerate().skip(1) {
        assert_eq!(b.len(), header.len(), "row {row} of aods run");
        for (i, name) in header.iter().enumerate() {
            if i == skipped {
                assert_eq!(b[i], "NaN", "row {row}: {name} is not on the bus");
                continue;
            }
            assert_eq!(
                b[i], e[i],
                "row {row} (t = {} s), column {name}: aods run {}, aods sim {}",
                e[0], b[i], e[i]
            );
            compared += 1;
        }
    }
    assert_eq!(compared, (engine.len() - 1) * (header.len() - 1));
    // Estimates and consistency samples really are in the compared columns.
    let finite_in = |name: &str| {
        let i = column(name);
        engine[1..].iter().filter(|r| r[i] != "NaN").count()
    };
    for name in [
        "attitude_error_deg",
        "position_error_m",
        "attitude_nees",
        "orbit_nees",
    ] {
        assert!(finite_in(name) > 100, "{name}: {} values", finite_in(name));
    }
    assert!(finite_in("nis_mag") > 100 && finite_in("orbit_nis") > 0);

    // The summaries: every statistic both programs print, equal as numbers.
    let parse = |text: &str| -> Value {
        serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("summary ({e}): {text}"))
    };
    let (b, e) = (
        parse(&bus_json),
        parse(&String::from_utf8_lossy(&sim.stdout)),
    );
    for key in [
        "attitude_error_deg",
        "attitude_error_sunlit_deg",
        "attitude_error_eclipse_deg",
        "rate_error_deg_s",
        "mag_bias_error_nT",
        "position_error_m",
        "velocity_error_m_s",
        "attitude_nees",
        "orbit_nees",
        "attitude_nis",
        "orbit_nis",
        "gps_duty",
        "attitude_initialised_s",
    ] {
        assert_eq!(b[key], e[key], "summary key {key}");
    }
    for key in e.as_object().expect("sim summary object").keys() {
        assert!(b.get(key).is_some(), "aods run lacks the key {key}");
    }
    let _ = std::fs::remove_dir_all(&out);
    assert_domain_clean(&domain);
}
