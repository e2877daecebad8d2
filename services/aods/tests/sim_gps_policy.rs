//! `aods sim` with both GPS power policies: the simulated receiver's power rail, as the truth
//! records it, obeys the orbit stage's scheduler within its duty budget.

use std::process::Command;

/// The default scenario's text (the file compiled into the binary).
const SEAM: &str = include_str!("../../../deploy/scenarios/seam.toml");
/// Receiver window of the default scenario (`gps_policy.on_duration_s`), s.
const WINDOW_S: f64 = 90.0;
/// Duty budget of the default scenario (`gps_policy.max_duty_cycle`).
const BUDGET: f64 = 0.1;

fn run_with_policy(mode: &str, name: &str) -> serde_json::Value {
    let scenario = SEAM.replace("mode = \"fixed_interval\"", &format!("mode = \"{mode}\""));
    assert!(
        scenario.contains(&format!("mode = \"{mode}\"")),
        "policy line found"
    );
    let path = std::env::temp_dir().join(format!("aods-{name}-{}.toml", std::process::id()));
    std::fs::write(&path, scenario).expect("temp scenario written");
    let output = Command::new(env!("CARGO_BIN_EXE_aods"))
        .args([
            "sim",
            "--duration-orbits",
            "1",
            "--sensors",
            "mag",
            "--json",
            "--scenario",
        ])
        .arg(&path)
        .output()
        .expect("aods runs");
    std::fs::remove_file(&path).expect("temp scenario removed");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("one JSON object")
}

fn duty_and_position(summary: &serde_json::Value) -> (f64, f64, f64) {
    let number = |v: &serde_json::Value| v.as_f64().expect("a number");
    (
        number(&summary["gps_duty"]),
        number(&summary["duration_s"]),
        number(&summary["position_error_m"]["max"]),
    )
}

#[test]
fn fixed_interval_policy_powers_the_receiver_ninety_seconds_every_fifteen_minutes() {
    let summary = run_with_policy("fixed_interval", "fixed");
    let (duty, duration_s, position_max_m) = duty_and_position(&summary);
    println!("fixed interval: duty {duty:.4}, position max {position_max_m:.1} m");
    // 90 s every 900 s is 0.1; the run's ends cut at most one window short or long.
    assert!(
        (duty - WINDOW_S / 900.0).abs() <= WINDOW_S / duration_s,
        "duty {duty}"
    );
    // The thesis's requirement line at 15-min sampling (issue 6) is 1 km; held to 61 m, 2x the 30.2
    // m this seeded run measured (`cargo test -p aods --test sim_gps_policy -- --nocapture`), as a
    // regression bound.
    assert!(
        position_max_m < 61.0,
        "position max {position_max_m} m (measured 30.2)"
    );
}

#[test]
fn covariance_policy_stays_within_the_duty_budget() {
    let summary = run_with_policy("covariance", "covariance");
    let (duty, duration_s, position_max_m) = duty_and_position(&summary);
    println!("covariance-driven: duty {duty:.4}, position max {position_max_m:.1} m");
    // The scheduler's token bucket bounds the on-time over any span T by window + budget * T
    // (orbit-ukf scheduler documentation), so the duty is at most budget + window / T.
    assert!(duty <= BUDGET + WINDOW_S / duration_s, "duty {duty}");
    assert!(duty > 0.0, "the first window is always taken");
    // Regression bound, 2x the 39.0 m this seeded run measured (`cargo test -p aods --test
    // sim_gps_policy -- --nocapture`).
    assert!(
        position_max_m < 78.0,
        "position max {position_max_m} m (measured 39.0)"
    );
}
