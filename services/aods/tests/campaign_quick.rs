//! `aods campaign` through the real binary: the quick campaign as a smoke test with the
//! requirement-level bounds of issue 6 (thesis abstract: position under 1 km with a GPS window
//! every 15 min; attitude under 1 deg with a star tracker), and reproducibility by seed.
//!
//! No timing is asserted (CI machines differ); the quick campaign took 41 s on this
//! machine's 2 cores (shared with other builds), both tests together 51 s.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `aods campaign ARGS --out DIR` (DIR emptied first) and returns DIR.
fn campaign(name: &str, args: &[&str]) -> PathBuf {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(env!("CARGO_BIN_EXE_aods"))
        .arg("campaign")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("aods runs");
    assert!(
        output.status.success(),
        "aods campaign {args:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    out
}

/// The value of `column` in the CSV row whose first field is `case` (quoted).
fn csv_value(file: &Path, case: &str, column: &str) -> f64 {
    let text = std::fs::read_to_string(file).expect("study CSV written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let index = header
        .iter()
        .position(|h| *h == column)
        .unwrap_or_else(|| panic!("{column} not in {header:?}"));
    let prefix = format!("\"{case}\",");
    let row = lines
        .find_map(|l| l.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("case {case} not in {}", file.display()));
    // The quoted case label (which may hold commas) is the first column; no other field is
    // quoted, so the rest splits plainly.
    row.split(',')
        .nth(index - 1)
        .expect("column present")
        .parse()
        .expect("a number")
}

#[test]
fn quick_campaign_meets_the_requirement_lines() {
    let out = campaign("campaign_quick", &["--quick"]);
    // Requirement (docs/reference.md sec. 1): position known within 1 km, here at the thesis's
    // 15-min GPS sampling with the flight filter (EGM96 18x18), largest error of the run
    // including convergence.
    let position_max_m = csv_value(
        &out.join("gps_duty.csv"),
        "EGM96 18x18 @ 15 min",
        "position_max_m",
    );
    // Stretch line 1 deg for the attitude with the star trackers (all sensors), RMS after the
    // 1800 s convergence time.
    let attitude_rms_deg = csv_value(&out.join("sensors.csv"), "sun,mag,st1,st2", "rms_deg");
    let st1_rms_deg = csv_value(&out.join("sensors.csv"), "st1", "rms_deg");
    println!(
        "quick campaign: position max {position_max_m:.1} m at 15 min; attitude RMS \
         {attitude_rms_deg:.4} deg (all sensors), {st1_rms_deg:.4} deg (frame tracker alone)"
    );
    // The requirement lines are 1 km and 1 deg; the bounds below are regression bounds at 2x what
    // the quick campaign measured (`cargo test -p aods --test campaign_quick -- --nocapture`;
    // seeded, so every run gives the same figures): position max 104.7 m, attitude RMS 0.0231 deg
    // with all sensors and 0.1592 deg with the frame tracker alone. A 9x regression of the position
    // or a 40x one of the attitude would still meet the requirement lines.
    assert!(
        position_max_m < 210.0,
        "position max {position_max_m} m at 15-min GPS sampling (measured 104.7)"
    );
    assert!(
        attitude_rms_deg < 0.047,
        "attitude RMS {attitude_rms_deg} deg with all sensors (measured 0.0231)"
    );
    assert!(
        st1_rms_deg < 0.32,
        "attitude RMS {st1_rms_deg} deg with the frame tracker alone (measured 0.1592)"
    );
    // Thesis Fig. 5.1: from every initial attitude error, up to 180 deg, the filter gets below the
    // 1 deg stretch line and stays there to the end of the run, with all sensors and with the sun
    // sensors and magnetometer alone (the QUEST pair of the coarse attitude, from the first sunlit
    // step). The settling time is held to 2x the latest the quick campaign measured (`cargo test -p
    // aods --test campaign_quick -- --nocapture`): 47 s with all sensors (180 deg), 788 s with the
    // sun sensors and magnetometer alone (90 deg).
    let initial_state = out.join("initial_state.csv");
    let offsets = ["10 deg", "45 deg", "90 deg", "180 deg"];
    let vector_only = offsets.map(|case| format!("{case}, sun+mag"));
    for case in offsets
        .iter()
        .copied()
        .chain(vector_only.iter().map(String::as_str))
    {
        let settled_s = csv_value(&initial_state, case, "settled_1deg_worst_s");
        let settled_runs = csv_value(&initial_state, case, "settled_1deg_runs");
        let runs = csv_value(&initial_state, case, "runs");
        println!("initial attitude error {case}: below 1 deg from {settled_s} s");
        assert!(
            runs >= 1.0 && settled_runs == runs,
            "{case}: {settled_runs} of {runs} runs settle below 1 deg"
        );
        let settle_bound_s = if case.ends_with("sun+mag") {
            1580.0
        } else {
            94.0
        };
        assert!(
            settled_s < settle_bound_s,
            "{case}: below 1 deg only from {settled_s} s (bound {settle_bound_s} s)"
        );
    }
    let report = std::fs::read_to_string(out.join("report.md")).expect("report written");
    for figure in [
        "fig_initial_state",
        "fig_st_rate",
        "fig_orbit_day_position",
        "fig_orbit_day_velocity",
        "fig_gps_noise_position",
        "fig_gps_duty",
        "fig_gps_scheduler",
    ] {
        let svg = std::fs::read_to_string(out.join(format!("{figure}.svg"))).expect("figure");
        assert!(
            svg.starts_with("<svg") && svg.contains("<polyline"),
            "{figure}.svg has no curve"
        );
        assert!(
            report.contains(&format!("({figure}.svg)")),
            "{figure} not linked"
        );
    }
    assert!(report.contains("Command: `") && report.contains("seeds 1 to"));
}

/// Runs `study` twice with seed 7 and once with seed 8 over `orbits` orbits, one run per case;
/// `files` must be byte-identical between the first two and `study_csv` differ in the third.
fn check_reproducible(study: &str, orbits: &str, files: &[&str], study_csv: &str) {
    let run = |name: &str, seed: &str| {
        campaign(
            &format!("campaign_{study}_{name}"),
            &[
                "--study", study, "--quick", "--runs", "1", "--orbits", orbits, "--seed", seed,
            ],
        )
    };
    let (first, second, other) = (run("a", "7"), run("b", "7"), run("c", "8"));
    for file in files {
        let a = std::fs::read(first.join(file)).expect("written");
        let b = std::fs::read(second.join(file)).expect("written");
        assert!(
            a == b,
            "{study}: {file} differs between two runs with seed 7"
        );
    }
    // The seed matters: another one draws other noise.
    let a = std::fs::read_to_string(first.join(study_csv)).expect("written");
    let c = std::fs::read_to_string(other.join(study_csv)).expect("written");
    assert_ne!(a, c, "{study}: seeds 7 and 8 gave the same numbers");
}

#[test]
fn same_seed_gives_the_same_numbers() {
    // A trace study (engine stepped by the campaign) over 0.3 orbits from the epoch ...
    check_reproducible(
        "gps-noise",
        "0.3",
        &[
            "gps_noise.csv",
            "runs.csv",
            "consistency.csv",
            "fig_gps_noise_position.csv",
        ],
        "gps_noise.csv",
    );
    // ... and a summary study (engine::run), just past its 1800 s convergence time.
    check_reproducible(
        "st-rate",
        "0.35",
        &[
            "st_rate.csv",
            "runs.csv",
            "consistency.csv",
            "fig_st_rate.csv",
        ],
        "st_rate.csv",
    );
}
