//! System tests of `aods top`: the live view attached to a running `aods run`, through its
//! non-interactive `--once --json` mode. The run must not notice it: it still finishes with
//! exit status 0 and leaves its domain clean (`aods run` itself fails when a node of its domain
//! is left at its end, so a viewer that stayed would fail the run).

use aods_system_tests::{AodsRun, assert_domain_clean, bin_dir, serial, unique_domain};
use serde_json::Value;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Bound on a whole run of these tests: 0.05 orbits at x10 is 29 s of wall clock, a 1-orbit
/// lockstep run 4-7 s here; 120 s covers a loaded 2-core machine.
const RUN_TIMEOUT: Duration = Duration::from_secs(120);
/// Bound on the first progress line of a run (its services start within about a second).
const EVENT_TIMEOUT: Duration = Duration::from_secs(20);
/// Bound on one `aods top` (its window is at most 2 s, or it waits for the run's end).
const TOP_TIMEOUT: Duration = Duration::from_secs(90);

/// Every topic of the bus contract, as `aods top` names them.
const TOPICS: [&str; 18] = [
    "raw/sun_sensors",
    "raw/magnetometer",
    "raw/star_tracker",
    "raw/gps",
    "raw/gps_power_rail",
    "sensor_frame",
    "gps_fix",
    "gps_power_command",
    "sun_vector",
    "mag_vector",
    "star_tracker_quat",
    "orbit_estimate",
    "attitude_estimate",
    "eval/truth",
    "lockstep/step_done",
    "health",
    "checkpoint/attitude",
    "checkpoint/orbit",
];
/// The topics with exactly one sample per step: 10 per second of wall clock at x10.
const PER_STEP: [&str; 11] = [
    "raw/sun_sensors",
    "raw/magnetometer",
    "raw/gps_power_rail",
    "sensor_frame",
    "gps_power_command",
    "sun_vector",
    "mag_vector",
    "attitude_estimate",
    "eval/truth",
    "checkpoint/attitude",
    "checkpoint/orbit",
];
/// The five services.
const SERVICES: [&str; 5] = [
    "aods-sim",
    "aods-sensor-acquisition",
    "aods-prefilter",
    "aods-orbit-ukf",
    "aods-attitude-ukf",
];

/// Runs `aods top ARGS`, killed after [`TOP_TIMEOUT`].
fn top(args: &[&str]) -> Output {
    let mut child = Command::new(bin_dir().join("aods"))
        .arg("top")
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("aods top can be started");
    let deadline = Instant::now() + TOP_TIMEOUT;
    while matches!(child.try_wait(), Ok(None)) {
        if Instant::now() > deadline {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("aods top's output")
}

/// The one JSON object `aods top --once --json` printed.
fn report(out: &Output) -> Value {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "aods top failed: {}; stdout {stdout}; stderr {stderr}",
        out.status
    );
    serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("aods top JSON ({e}): {stdout}; stderr {stderr}"))
}

fn rate(v: &Value, topic: &str) -> f64 {
    v["topics"]
        .as_array()
        .expect("topics")
        .iter()
        .find(|t| t["name"] == topic)
        .unwrap_or_else(|| panic!("topic {topic} in {v}"))["rate_hz"]
        .as_f64()
        .expect("rate_hz")
}

/// The run finishes as if nobody had watched it: exit 0, its summary, its domain clean.
fn assert_run_undisturbed(run: AodsRun, domain: &str) -> Value {
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:?}"
    );
    assert_domain_clean(domain);
    let summary: Value = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("summary JSON ({e}): {stdout}"));
    assert_eq!(summary["restarts"].as_u64(), Some(0), "{summary}");
    summary
}

#[test]
fn top_once_json_reports_a_live_real_time_run_and_does_not_disturb_it() {
    let _serial = serial();
    let domain = unique_domain("top");
    let mut run = AodsRun::start(&[
        "--realtime",
        "--speed",
        "10",
        "--duration-orbits",
        "0.05",
        "--json",
        "--domain",
        &domain,
    ]);
    run.wait_for_line("%", EVENT_TIMEOUT)
        .expect("the run's first progress line");
    // The steady state: the GPS receiver's first fix comes 35-50 s of simulated time after
    // the start (the scenario's time to first fix), and the attitude filter's first estimate
    // needs the orbit estimate it brings. Short looks with `aods top` itself (each attaches and
    // leaves, which must not disturb the run either) tell when the estimates flow.
    let deadline = Instant::now() + EVENT_TIMEOUT;
    let mut looks = 0;
    loop {
        looks += 1;
        let look = report(&top(&[
            "--domain",
            &domain,
            "--once",
            "--json",
            "--window-s",
            "0.5",
        ]));
        if rate(&look, "attitude_estimate") > 0.0 {
            println!("estimates flow at step {} ({looks} looks)", look["step"]);
            break;
        }
        assert!(Instant::now() < deadline, "no attitude estimate: {look}");
    }
    let v = report(&top(&[
        "--domain",
        &domain,
        "--once",
        "--json",
        "--window-s",
        "2",
    ]));
    let rates: Vec<String> = TOPICS
        .iter()
        .map(|t| format!("{t} {:.1}", rate(&v, t)))
        .collect();
    println!("aods top, 2 s window of a run at x10: {}", rates.join(", "));
    println!("latency_us {}", v["latency_us"]);
    assert_eq!(v["domain"], domain.as_str());
    assert_eq!(v["pacing"], "real time");
    assert_eq!(v["ended"], Value::Null, "{v}");
    let window_s = v["window_s"].as_f64().expect("window_s");
    // Windows begin and end on the viewer's 50 ms ticks: 2 s give or take a wake-up's delay.
    assert!((1.95..2.5).contains(&window_s), "window {window_s} s");
    // Every topic is heard. The GPS receiver stays powered for a while after the orbit
    // filter's first fixes (its power scheduler switches it off at about 90 s of simulated
    // time in this scenario), so `raw/gps` and `gps_fix` have samples in this early window.
    for topic in TOPICS {
        assert!(rate(&v, topic) > 0.0, "{topic}: {v}");
    }
    // One sample per step at x10: 10 per second of wall clock (20 in the window, give or take
    // the step that straddles an end of it).
    for topic in PER_STEP {
        let hz = rate(&v, topic);
        assert!((5.0..15.0).contains(&hz), "{topic} at {hz} Hz: {v}");
    }
    // The orbit estimate comes every 10 s of simulated time: 1 Hz at x10.
    let orbit_hz = rate(&v, "orbit_estimate");
    assert!((0.3..3.0).contains(&orbit_hz), "orbit_estimate {orbit_hz}");
    // Every service reports; the simulator guards no input of its own in its health report
    // (its `accepted` stays 0), every other service has accepted samples.
    for service in SERVICES {
        let h = &v["services"][service];
        assert!(h.is_object(), "{service} missing: {}", v["services"]);
        assert_eq!(h["restarts"].as_u64(), Some(0), "{service}: {h}");
        assert!(
            h["last_s"].as_f64().expect("last_s") < 1.0,
            "{service}: {h}"
        );
        if service != "aods-sim" {
            assert!(h["accepted"].as_u64() > Some(0), "{service}: {h}");
        }
    }
    for estimate in ["attitude", "orbit"] {
        let l = &v["latency_us"][estimate];
        let count = l["count"].as_u64().expect("latency count");
        let (p50, p99) = (
            l["p50"].as_f64().expect("p50"),
            l["p99"].as_f64().expect("p99"),
        );
        assert!(count > 0, "{estimate}: {l}");
        assert!(0.0 < p50 && p50 <= p99, "{estimate}: {l}");
    }
    let summary = assert_run_undisturbed(run, &domain);
    println!("the run's own latency_us {}", summary["latency_us"]);
}

#[test]
fn top_leaves_the_domain_when_the_run_ends() {
    let _serial = serial();
    let domain = unique_domain("topend");
    let mut run = AodsRun::start(&[
        "--realtime",
        "--speed",
        "10",
        "--duration-orbits",
        "0.02",
        "--json",
        "--domain",
        &domain,
    ]);
    run.wait_for_line("%", EVENT_TIMEOUT)
        .expect("the run's first progress line");
    // A window far longer than the run: the viewer must leave at the run's end, before
    // `aods run` checks that its domain is empty.
    let out = top(&["--domain", &domain, "--once", "--json", "--window-s", "600"]);
    let v = report(&out);
    assert_eq!(v["ended"], "the simulator sent its final step", "{v}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        stderr.lines().last(),
        Some(
            format!("aods top: domain {domain}: the run ended (the simulator sent its final step)")
                .as_str()
        ),
        "{stderr}"
    );
    assert_run_undisturbed(run, &domain);
}

#[test]
fn top_shows_no_latency_in_lockstep() {
    let _serial = serial();
    let domain = unique_domain("toplock");
    let mut run = AodsRun::start(&["--duration-orbits", "1", "--json", "--domain", &domain]);
    run.wait_for_line("%", EVENT_TIMEOUT)
        .expect("the run's first progress line");
    let v = report(&top(&[
        "--domain",
        &domain,
        "--once",
        "--json",
        "--window-s",
        "0.5",
    ]));
    assert_eq!(v["pacing"], "lockstep", "{v}");
    assert_eq!(v["latency_us"], Value::Null, "{v}");
    assert!(rate(&v, "attitude_estimate") > 0.0, "{v}");
    assert_run_undisturbed(run, &domain);
}

#[test]
fn top_refuses_a_domain_without_a_live_node_in_one_line() {
    let out = top(&["--domain", "nosuchdomain", "--once", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(out.stdout.is_empty());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert_eq!(
        stderr.trim(),
        "aods: --domain nosuchdomain: no live process in the domain \
         (start `aods run --domain nosuchdomain` first)"
    );
}
