//! `aods chaos`, the fault-injection campaign as a command (issue 13): a short campaign in
//! real time at x10 must recover from every fault, leave no process and no file behind, and
//! report every figure for every kind of fault.

use aods_system_tests::{bin_dir, processes_mentioning, serial};
use serde_json::Value;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Ten faults take about a minute here (each recovers within a second or two, then a gap of
/// 1-3 s; each segment starts five services and warms up for 5 s); 4 minutes covers a loaded
/// machine.
const CAMPAIGN_TIMEOUT: Duration = Duration::from_secs(240);

/// Every service is a target, the simulator included (a restarted simulator rebuilds its world
/// and the run goes on).
const SERVICES: &str =
    "aods-sensor-acquisition,aods-prefilter,aods-orbit-ukf,aods-attitude-ukf,aods-sim";

/// Runs `aods chaos ARGS`; returns its status, its JSON report, its stderr and its pid.
fn run_chaos(args: &[&str]) -> (std::process::ExitStatus, Value, String, u32) {
    let mut child = Command::new(bin_dir().join("aods"))
        .arg("chaos")
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("aods chaos starts");
    let pid = child.id();
    let started = Instant::now();
    loop {
        if let Ok(Some(_)) = child.try_wait() {
            break;
        }
        if started.elapsed() > CAMPAIGN_TIMEOUT {
            let _ = child.kill();
            let output = child.wait_with_output().expect("output");
            panic!(
                "aods chaos did not finish within {CAMPAIGN_TIMEOUT:?}; stderr: {}",
                String::from_utf8_lossy(&output.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let output = child.wait_with_output().expect("output");
    let stdout = String::from_utf8_lossy(&output.stdout).to_string();
    let stderr = String::from_utf8_lossy(&output.stderr).to_string();
    let report = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("one JSON object ({e}): {stdout}; stderr: {stderr}"));
    (output.status, report, stderr, pid)
}

fn finite(v: &Value) -> bool {
    v.as_f64().is_some_and(f64::is_finite)
}

#[test]
fn a_short_chaos_campaign_recovers_from_every_fault_and_leaves_nothing() {
    let _serial = serial();
    let (status, r, stderr, pid) = run_chaos(&[
        "--faults",
        "10",
        "--seed",
        "1",
        "--realtime",
        "--speed",
        "10",
        "--services",
        SERVICES,
        "--json",
    ]);
    let records = r["records"].as_array().expect("per-fault records");
    for record in records {
        eprintln!("{record}");
    }
    assert!(status.success(), "aods chaos failed: {status}; {stderr}");
    assert_eq!(r["faults"].as_u64(), Some(10), "{r}");
    assert_eq!(records.len(), 10);
    assert_eq!(r["unrecovered"].as_u64(), Some(0), "{r}");
    assert_eq!(r["orphans"].as_u64(), Some(0), "{r}");
    assert_eq!(r["shm_leftover"].as_u64(), Some(0), "{r}");
    for kind in [
        "sigkill",
        "sigterm",
        "sigstop-sigcont",
        "startup-kill",
        "crash-loop",
        "supervisor-kill",
    ] {
        assert!(
            records.iter().any(|f| f["kind"] == kind),
            "no {kind} fault: {r}"
        );
    }
    for service in SERVICES.split(',') {
        assert!(
            records.iter().any(|f| f["target"] == service),
            "{service} never hit: {r}"
        );
    }
    // The figures are there and finite: the totals, and each service fault's own.
    for key in ["p50", "p99", "max"] {
        assert!(finite(&r["next_valid_estimate_ms"][key]), "{r}");
    }
    assert!(
        finite(&r["first_estimate_after_restart_attitude_error_deg"]["max"]),
        "{r}"
    );
    for f in records.iter().filter(|f| f["kind"] != "supervisor-kill") {
        for key in [
            "restart_ms",
            "next_valid_estimate_ms",
            "attitude_error_deg",
            "samples_lost",
        ] {
            assert!(finite(&f[key]), "{key} of {f}");
        }
        if f["kind"] != "sigstop-sigcont" {
            assert!(finite(&f["detection_ms"]), "detection of {f}");
        }
        if f["target"] == "aods-orbit-ukf" {
            assert!(finite(&f["next_valid_orbit_estimate_ms"]), "{f}");
            assert!(finite(&f["position_error_m"]), "{f}");
        }
    }
    // The supervisor's SIGKILL: its services left, and its domain was clean, within 1 s.
    for f in records.iter().filter(|f| f["kind"] == "supervisor-kill") {
        assert!(
            f["detection_ms"].as_f64().is_some_and(|ms| ms < 1000.0),
            "{f}"
        );
    }
    // Nothing of any of the campaign's runs (domains `chaos<pid>s<segment>`) is left.
    let left = processes_mentioning(&format!("--domain\0chaos{pid}s"));
    assert!(left.is_empty(), "processes of the campaign left: {left:?}");
}
