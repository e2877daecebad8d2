//! Warm restart over the bus: a filter process SIGKILLed mid-run is restarted by `aods run`,
//! resumes from its stored checkpoint at its first step (log and health say "warm"), and
//! carries on where its predecessor was, compared with an uninterrupted run of the same seed
//! step by step (`--out DIR/timeseries.csv`).
//!
//! Where the kill lands decides what the restarted process can know:
//! - after the step's checkpoint was stored (and before its marker): the restarted stage does
//!   not do that step again (`repeated`), and the whole run equals the uninterrupted one bit
//!   for bit (seen in two of three trial kills);
//! - before: the restarted stage does the step from the checkpoint of the step before, but
//!   the samples its predecessor had received for that step are gone with it (iceoryx2's
//!   history reaches a new subscriber only at its publisher's next send), so that one step
//!   propagates without measurements: measured 0.0047 against 0.0033 deg of error.
//!
//! Either way the restarted estimate must stay within [`FIRST_ESTIMATE_BOUND_DEG`] of the
//! uninterrupted one at every step; a cold start (from one frame-tracker sample, 70 arcsec =
//! 0.019 deg of roll noise) would not.

use aods_system_tests::{AodsRun, assert_domain_clean, pid_in, serial, unique_domain};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Run length, orbits: 5802 simulated s, 3.4 to 5.5 s of wall time here (tests/system.rs),
/// so that the kill at the first progress line (after one wall second) lands mid-run on an
/// idle machine too (with 0.3 orbit the run had ended before the kill in a clean-clone CI).
const ORBITS: &str = "1";
/// Bound on a whole run (see tests/system.rs: 1 orbit takes 3.4 to 5.5 s here).
const RUN_TIMEOUT: Duration = Duration::from_secs(60);
/// Bound on each event a test waits for (see tests/system.rs).
const EVENT_TIMEOUT: Duration = Duration::from_secs(20);
/// Largest difference of attitude error between the restarted and the uninterrupted run at
/// any step, deg: measured 0.0014 deg (one step without its measurements); 0.005 deg is
/// about 3.5 times that and a quarter of a cold start's 0.019 deg.
const FIRST_ESTIMATE_BOUND_DEG: f64 = 0.005;

/// A scratch directory for one run's `--out`.
fn out_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("aods-warm-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The run's time series: `t_s` -> the row's columns.
fn timeseries(dir: &Path) -> BTreeMap<String, BTreeMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    lines
        .map(|line| {
            let row: BTreeMap<String, String> = header
                .iter()
                .zip(line.split(','))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            (row["t_s"].clone(), row)
        })
        .collect()
}

/// Runs `aods run` to the end, SIGKILLing `victim` once the run progresses (if given).
/// Returns the summary and the stderr lines.
fn run(tag: &str, out: &Path, victim: Option<&str>) -> (Value, Vec<String>) {
    let domain = unique_domain(tag);
    let out_arg = out.display().to_string();
    let args = [
        "--duration-orbits",
        ORBITS,
        "--json",
        "--domain",
        &domain,
        "--out",
        &out_arg,
    ];
    let mut run = AodsRun::start(&args);
    if let Some(name) = victim {
        let line = run
            .wait_for_line(&format!("started {name}"), EVENT_TIMEOUT)
            .unwrap_or_else(|| panic!("{name} starts"));
        let pid = pid_in(&line).expect("a pid in the start line");
        run.wait_for_line("%", EVENT_TIMEOUT)
            .expect("the run progresses");
        bus::process::send_kill(pid).unwrap_or_else(|e| panic!("SIGKILL {name}: {e}"));
        run.wait_for_line(&format!("restarted {name}"), EVENT_TIMEOUT)
            .unwrap_or_else(|| panic!("aods run restarts {name}"));
    }
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(status.success(), "aods run: {status}; {stderr:#?}");
    assert_domain_clean(&domain);
    let summary = serde_json::from_str(stdout.trim()).expect("summary JSON");
    (summary, stderr)
}

/// The restarted process's warm-start log line: its step time (TAI ns, exact: as an `f64` a
/// time of 8e17 ns is rounded to 128 ns, which moved the restart step across a whole step) and
/// the checkpoint's age, s.
fn warm_start(stderr: &[String]) -> (i64, f64) {
    let line = stderr
        .iter()
        .find(|l| l.contains("warm start from the checkpoint"))
        .unwrap_or_else(|| panic!("no warm start logged: {stderr:#?}"));
    let field = |name: &str| -> &str {
        let at = line.find(&format!("{name}=")).expect(name) + name.len() + 1;
        let rest = &line[at..];
        let end = rest.find(' ').unwrap_or(rest.len());
        &rest[..end]
    };
    (
        field("t_ns").parse().expect("t_ns"),
        field("age_s").parse().expect("age_s"),
    )
}

fn start_of(summary: &Value, service: &str) -> String {
    summary["health"][service]["start"]
        .as_str()
        .unwrap_or_else(|| panic!("{service} start: {}", summary["health"]))
        .to_string()
}

fn number(row: &BTreeMap<String, String>, column: &str) -> f64 {
    row[column].parse().unwrap_or(f64::NAN)
}

#[test]
fn a_killed_attitude_filter_restarts_warm_and_carries_on_where_it_was() {
    let _serial = serial();
    let (a_dir, b_dir) = (out_dir("a"), out_dir("b"));
    let (a, _) = run("warma", &a_dir, None);
    let (b, stderr) = run("warmb", &b_dir, Some("aods-attitude-ukf"));
    let (t_ns, age_s) = warm_start(&stderr);
    assert!((0.0..=1.0).contains(&age_s), "checkpoint age {age_s} s");
    assert_eq!(start_of(&b, "aods-attitude-ukf"), "warm");
    assert_eq!(start_of(&a, "aods-attitude-ukf"), "cold (no checkpoint)");
    assert_eq!(b["restarts"].as_u64(), Some(1));
    assert!(b["health"]["aods-attitude-ukf"]["checkpoints_saved"].as_u64() > Some(0));

    let (ta, tb) = (timeseries(&a_dir), timeseries(&b_dir));
    assert_eq!(ta.len(), tb.len(), "one row per step in both runs");
    let epoch = mission::Scenario::default_seam()
        .and_then(|s| s.epoch())
        .expect("the default scenario's epoch");
    // Whole steps of 1 s: the rows' `t_s` are whole seconds too.
    let restart_s = ((t_ns - epoch.tai_ns()) / 1_000_000_000) as f64;
    let mut worst: f64 = 0.0;
    for (t, row_a) in &ta {
        let row_b = &tb[t];
        let (ea, eb) = (
            number(row_a, "attitude_error_deg"),
            number(row_b, "attitude_error_deg"),
        );
        assert_eq!(
            ea.is_nan(),
            eb.is_nan(),
            "an estimate in one run only at {t} s"
        );
        if !ea.is_nan() {
            worst = worst.max((ea - eb).abs());
        }
    }
    eprintln!(
        "restart at {restart_s:.0} s of the run (checkpoint {age_s} s old): largest \
         attitude-error difference from the uninterrupted run {worst:.2e} deg"
    );
    assert!(worst <= FIRST_ESTIMATE_BOUND_DEG, "{worst} deg");
    // Before the restart the runs are the same run.
    for (t, row_a) in ta
        .iter()
        .filter(|(t, _)| number(&tb[*t], "t_s") < restart_s)
    {
        assert_eq!(row_a, &tb[t], "before the restart, at {t} s");
    }
    for dir in [a_dir, b_dir] {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn a_killed_orbit_filter_restarts_warm_and_its_scheduler_resumes_its_duty_accounting() {
    let _serial = serial();
    let (a_dir, b_dir) = (out_dir("oa"), out_dir("ob"));
    let (a, _) = run("warmoa", &a_dir, None);
    let (b, stderr) = run("warmob", &b_dir, Some("aods-orbit-ukf"));
    let (t_ns, age_s) = warm_start(&stderr);
    assert!((0.0..=1.0).contains(&age_s), "checkpoint age {age_s} s");
    assert_eq!(start_of(&b, "aods-orbit-ukf"), "warm");
    // The restarted filter steps the step its predecessor died in without that step's inputs
    // (docs/limitations.md, "Running on the OBC"). When that step used a GPS fix in the
    // uninterrupted run (its `orbit_nis` is a number), the runs differ from there on.
    let epoch = mission::Scenario::default_seam()
        .and_then(|s| s.epoch())
        .expect("the default scenario's epoch");
    let restart_s = ((t_ns - epoch.tai_ns()) / 1_000_000_000).to_string();
    let fix_lost = timeseries(&a_dir)
        .get(&restart_s)
        .is_some_and(|row| !number(row, "orbit_nis").is_nan());
    // The scheduler went on with its windows and its credit: the receiver was on exactly as
    // long as in the uninterrupted run (a cold scheduler would open a new window at once).
    assert_eq!(
        a["gps_duty"], b["gps_duty"],
        "{} vs {}",
        a["gps_duty"], b["gps_duty"]
    );
    // The filter carried on: an orbit estimate at every output time of the uninterrupted run,
    // none of them a cold start waiting for the next GPS window.
    assert_eq!(a["orbit_estimates"], b["orbit_estimates"]);
    let (pa, pb) = (&a["position_error_m"], &b["position_error_m"]);
    if fix_lost {
        // One fix of a window lost (measured: RMS 16.48 against 15.72 m, max 30.2 against
        // 32.8 m): the same filter within 10 % of its RMS, not a cold start's metres to km.
        let (ra, rb) = (
            pa["rms"].as_f64().expect("rms"),
            pb["rms"].as_f64().expect("rms"),
        );
        println!("restart at {restart_s} s lost that step's GPS fix: RMS {ra} m against {rb} m");
        assert!(
            (ra - rb).abs() <= 0.1 * ra,
            "position error statistics: {pa} vs {pb}"
        );
    } else {
        assert_eq!(pa, pb, "position error statistics: {pa} vs {pb}");
    }
    for dir in [a_dir, b_dir] {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Issue 13 item 3, the simulator restart end to end: a restarted simulator finds the run in
/// progress from the consumers' markers, rebuilds the same world from its rail journal (the
/// seed, the epoch and the power-rail command of every step) and drives on, and the flight
/// services take its samples (a new producer instance may start from any time): the run is the
/// uninterrupted run, bit for bit.
#[test]
fn a_killed_simulator_rebuilds_the_same_world_and_the_run_is_unchanged() {
    let _serial = serial();
    let (a_dir, b_dir) = (out_dir("sa"), out_dir("sb"));
    let (a, _) = run("warmsa", &a_dir, None);
    let (b, stderr) = run("warmsb", &b_dir, Some("aods-sim"));
    let resumed = stderr
        .iter()
        .find(|l| l.contains("world rebuilt from the rail journal"))
        .unwrap_or_else(|| panic!("no rebuilt world: {stderr:#?}"));
    eprintln!("{resumed}");
    assert_eq!(b["restarts"].as_u64(), Some(1));
    let read = |dir: &Path| std::fs::read(dir.join("timeseries.csv")).expect("timeseries.csv");
    assert!(
        read(&a_dir) == read(&b_dir),
        "the time series differ from the uninterrupted run's"
    );
    for key in [
        "attitude_error_deg",
        "position_error_m",
        "gps_duty",
        "attitude_nees",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    for dir in [a_dir, b_dir] {
        let _ = std::fs::remove_dir_all(dir);
    }
}
