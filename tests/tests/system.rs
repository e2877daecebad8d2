//! System tests of `aods run`: the real binaries as separate processes over iceoryx2.
//!
//! Each test runs in its own iceoryx2 domain, the tests run one at a time ([`serial`]), every
//! child is reaped by `aods run` (checked: no pid survives) and nothing of the domain is left
//! in `/dev/shm` or iceoryx2's directory (checked).

use aods_system_tests::{
    AodsRun, assert_domain_clean, pid_in, process_exists, processes_mentioning, serial,
    unique_domain,
};
use bus::{Bus, Domain, Publisher, Subscriber};
use ipc_types::{RawMagnetometer, SampleHeader, Stage, Truth};
use serde_json::Value;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

/// Bound on a whole 1-orbit lockstep run: it takes 3.4 to 5.5 s here (measured, kill runs
/// included); 60 s leaves room for a 2-core machine busy with other builds, and a run that
/// stalls fails the test instead of hanging it.
const RUN_TIMEOUT: Duration = Duration::from_secs(60);
/// Bound on each event a test waits for within a run (a service started or restarted, the
/// first progress line, the simulator's first steps): each comes within about a second of the
/// previous one here (a service is ready some 100 ms after its start); 20 s covers a loaded
/// machine.
const EVENT_TIMEOUT: Duration = Duration::from_secs(20);

fn summary(stdout: &str) -> Value {
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("summary JSON ({e}): {stdout}"))
}

fn started_pids(stderr: &[String]) -> Vec<u32> {
    stderr
        .iter()
        .filter(|l| l.contains(" started ") || l.contains(" restarted "))
        .filter_map(|l| pid_in(l))
        .collect()
}

/// Every step from the attitude filter's first estimate to the last has one estimate (1 s
/// steps from the epoch): `estimates + initialised_s == steps`.
fn assert_attitude_published_every_step(s: &Value) {
    let steps = s["steps"].as_u64().expect("steps");
    let first_s = s["attitude_initialised_s"]
        .as_f64()
        .expect("the attitude filter started");
    let estimates = s["attitude_estimates"]
        .as_u64()
        .expect("attitude_estimates");
    assert_eq!(estimates + first_s.round() as u64, steps, "{s}");
}

fn health<'a>(s: &'a Value, service: &str, counter: &str) -> &'a Value {
    &s["health"][service][counter]
}

#[test]
fn one_orbit_lockstep_run_in_separate_processes_leaves_nothing_behind() {
    let _serial = serial();
    let domain = unique_domain("orbit");
    let run = AodsRun::start(&["--duration-orbits", "1", "--json", "--domain", &domain]);
    let aods_pid = run.pid();
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:?}"
    );
    let s = summary(&stdout);

    // Five services, each its own OS process, none of them `aods` itself.
    let pids: BTreeSet<u64> = s["processes"]
        .as_object()
        .expect("processes map")
        .values()
        .filter_map(Value::as_u64)
        .collect();
    assert_eq!(pids.len(), 5, "{}", s["processes"]);
    assert!(!pids.contains(&u64::from(aods_pid)));
    // Every step of the orbit reached the recorder: floor(T / 1 s) + 1 steps.
    let duration_s = s["duration_s"].as_f64().expect("duration_s");
    assert_eq!(s["steps"].as_u64(), Some(duration_s.floor() as u64 + 1));
    assert_attitude_published_every_step(&s);
    assert_eq!(s["restarts"].as_u64(), Some(0));
    // Every stamp is a simulated time in lockstep: no latency to report.
    assert!(s["latency_us"].is_null(), "{}", s["latency_us"]);
    // The requirement lines of `aods sim` (issue 4) are attitude RMS < 0.1 deg and position RMS < 1
    // km, after the default 1800 s convergence time; the bounds below are regression bounds at 2x
    // what this run measured, the same in three runs (lockstep is reproducible) with `cargo test -p
    // aods-system-tests --test system one_orbit_lockstep -- --nocapture`: attitude RMS 0.0250 deg,
    // position RMS 16.48 m. No service is a stub any more.
    assert_eq!(
        s["stubs"].as_array().map(Vec::len),
        Some(0),
        "{}",
        s["stubs"]
    );
    let attitude_rms = s["attitude_error_deg"]["rms"]
        .as_f64()
        .expect("attitude rms");
    let position_rms = s["position_error_m"]["rms"].as_f64().expect("position rms");
    println!(
        "1 orbit in lockstep: attitude RMS {attitude_rms:.4} deg, position RMS {position_rms:.2} m"
    );
    assert!(
        attitude_rms < 0.05,
        "attitude RMS {attitude_rms} deg (measured 0.0250)"
    );
    assert!(
        position_rms < 33.0,
        "position RMS {position_rms} m (measured 16.48)"
    );
    // No input was rejected on a clean run.
    for service in [
        "aods-sensor-acquisition",
        "aods-prefilter",
        "aods-attitude-ukf",
        "aods-orbit-ukf",
    ] {
        // And nothing was lost on the way: lockstep waits for every sample.
        for counter in [
            "rejected_non_finite",
            "rejected_duplicate",
            "rejected_time_backwards",
            "rejected_time_ahead",
            "rejected_second_producer",
            "input_lost",
        ] {
            assert_eq!(
                health(&s, service, counter).as_u64(),
                Some(0),
                "{service} {counter}"
            );
        }
    }
    for pid in started_pids(&stderr) {
        assert!(!process_exists(pid), "service pid {pid} survived the run");
    }
    assert_domain_clean(&domain);
}

/// SIGKILLs `victim` mid-run in a 1-orbit lockstep run and checks what every restart must
/// give: `aods run` restarts it exactly once (a new pid), the run completes with exit 0, no
/// process of the run survives and nothing of the domain is left. Then every stage in
/// `consumers` must have seen a new producer instance on its inputs (`upstream_restarts`).
/// Returns the summary.
///
/// The run keeps the default 2 s lockstep stage timeout: a consumer declares a dead upstream
/// absent only once it has waited that long *and* no live node of that name exists, and the
/// restarted process's node was open 83 to 177 ms after the SIGKILL (measured for the four
/// services), so no stage is declared absent (none logged "upstream silent past the lockstep
/// timeout" in 24 kill runs read). A 300 ms timeout (tried) made no run faster and would leave
/// a loaded machine only some 120 ms of margin.
fn run_killing(victim: Stage, consumers: &[Stage]) -> Value {
    let domain = unique_domain(&format!("kill{}", victim.code()));
    let name = victim.binary_name();
    let mut run = AodsRun::start(&["--duration-orbits", "1", "--json", "--domain", &domain]);
    let line = run
        .wait_for_line(&format!("started {name}"), EVENT_TIMEOUT)
        .unwrap_or_else(|| panic!("{name} starts"));
    let first = pid_in(&line).expect("a pid in the start line");
    // Mid-run: progress is printed once a wall-clock second and a line is delivered when the
    // next one starts, so the kill lands at about half the run (measured: 48 to 55 %).
    run.wait_for_line("%", EVENT_TIMEOUT)
        .expect("the run progresses");
    bus::process::send_kill(first).unwrap_or_else(|e| panic!("SIGKILL {name}: {e}"));
    let restarted = run
        .wait_for_line(&format!("restarted {name}"), EVENT_TIMEOUT)
        .unwrap_or_else(|| panic!("aods run restarts {name}"));
    assert_ne!(pid_in(&restarted), Some(first), "{restarted}");
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:#?}"
    );
    // The one restart is of the process killed here, for that kill.
    let death = format!("{name} (pid {first}) exited (signal: 9");
    assert!(
        stderr.iter().any(|l| l.contains(&death)),
        "no {death:?} in {stderr:#?}"
    );
    let s = summary(&stdout);
    assert_eq!(s["restarts"].as_u64(), Some(1), "{stderr:#?}");
    for pid in started_pids(&stderr) {
        assert!(!process_exists(pid), "pid {pid} survived the run");
    }
    assert_domain_clean(&domain);
    for consumer in consumers {
        let seen = health(&s, consumer.binary_name(), "upstream_restarts").as_u64();
        assert!(
            seen.is_some_and(|n| n >= 1),
            "{consumer:?} did not see the new {name}: {}",
            s["health"]
        );
    }
    s
}

/// The attitude filter published at every step through the outage, as one instance (it was
/// not the one killed). Its upstream restarts within the stage timeout, so it waits for the
/// new instance instead of propagating without it (its `stale_steps` stayed at the 39 of a
/// run without a kill, read in the prefilter and acquisition kill runs).
fn assert_attitude_published_every_step_as_one_instance(s: &Value) {
    assert_attitude_published_every_step(s);
    assert_eq!(s["attitude_producer_instances"].as_u64(), Some(1), "{s}");
}

/// Issue 5, restart tolerance: acquisition's consumers are the prefilter (a sensor frame every
/// step) and the orbit UKF (GPS fixes, only while the receiver is powered, so not asserted).
#[test]
fn killed_acquisition_is_restarted_and_the_prefilter_picks_up_the_new_instance() {
    let _serial = serial();
    let s = run_killing(Stage::Acquisition, &[Stage::Prefilter]);
    assert_attitude_published_every_step_as_one_instance(&s);
}

/// Issue 5: the prefilter's consumer is the attitude UKF (sun, magnetometer, star tracker).
#[test]
fn killed_prefilter_is_restarted_and_the_attitude_filter_keeps_going() {
    let _serial = serial();
    let s = run_killing(Stage::Prefilter, &[Stage::AttitudeUkf]);
    assert_attitude_published_every_step_as_one_instance(&s);
}

/// Issue 5: the orbit UKF's consumers are the attitude UKF (orbit estimate) and acquisition
/// (GPS power command, every step); the new filter starts from its first fix again.
#[test]
fn killed_orbit_filter_is_restarted_and_both_consumers_pick_up_the_new_instance() {
    let _serial = serial();
    let s = run_killing(Stage::OrbitUkf, &[Stage::AttitudeUkf, Stage::Acquisition]);
    assert_attitude_published_every_step_as_one_instance(&s);
}

/// Issue 5: the attitude UKF's consumer is the recorder in `aods run`, which counts the
/// producer instances of the attitude estimates it received: the first and the restarted one.
#[test]
fn killed_attitude_filter_is_restarted_and_the_recorder_receives_the_new_instance() {
    let _serial = serial();
    let s = run_killing(Stage::AttitudeUkf, &[]);
    assert_eq!(s["attitude_producer_instances"].as_u64(), Some(2), "{s}");
}

/// Stage timeout of the hung-upstream test, ms: a living flight stage that stays behind is
/// declared hung after ten of these (1 s), by the simulator and the recorder after thirty (3 s;
/// `bus::lockstep::HUNG_FACTOR_AT_THE_ENDS`). A normal lockstep step takes under 1 ms.
const HUNG_TEST_STAGE_TIMEOUT_MS: &str = "100";
/// How long the prefilter stays stopped after it has been declared absent: long enough
/// (about a thousand simulated seconds at full speed) to pass the attitude filter's 10 s
/// without a measurement, after which it flags its estimate stale.
const HUNG_PREFILTER_EXTRA_STOP: Duration = Duration::from_millis(1_500);

/// Runs two orbits with the stage timeout of the hung-upstream tests, stops the service
/// `binary` (SIGSTOP: alive, silent) once the run progresses, resumes it (SIGCONT) `extra`
/// after the simulator has declared `stage` absent, and checks what every hang must leave: the run
/// completes, nothing is restarted, every service stops on SIGTERM, no pid survives and the
/// domain is clean. Returns the summary and the stderr lines.
fn run_hanging(
    binary: &str,
    stage: &str,
    domain_tag: &str,
    extra: Duration,
) -> (Value, Vec<String>) {
    let domain = unique_domain(domain_tag);
    // Two orbits: the stop lands some way into the run (the progress line it waits for is
    // read with a lag of up to a few thousand steps), leaving steps to run after the resume.
    let mut run = AodsRun::start(&[
        "--duration-orbits",
        "2",
        "--json",
        "--domain",
        &domain,
        "--stage-timeout-ms",
        HUNG_TEST_STAGE_TIMEOUT_MS,
    ]);
    let line = run
        .wait_for_line(&format!("started {binary}"), EVENT_TIMEOUT)
        .unwrap_or_else(|| panic!("{binary} starts"));
    let victim = pid_in(&line).expect("a pid in the start line");
    run.wait_for_line("%", EVENT_TIMEOUT)
        .expect("the run progresses");
    bus::process::send_stop(victim).expect("SIGSTOP");
    let declared = run.wait_for_line(&format!("stage=Sim upstream={stage} "), EVENT_TIMEOUT);
    std::thread::sleep(extra);
    bus::process::send_continue(victim).expect("SIGCONT");
    assert!(
        declared.is_some(),
        "{binary} stopped, but the simulator did not go on without it"
    );
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:#?}"
    );
    let s = summary(&stdout);
    assert_eq!(
        s["restarts"].as_u64(),
        Some(0),
        "a hung process is not restarted"
    );
    assert_eq!(
        s["killed_at_shutdown"].as_array().map(Vec::len),
        Some(0),
        "every service stopped on SIGTERM"
    );
    for pid in started_pids(&stderr) {
        assert!(!process_exists(pid), "pid {pid} survived the run");
    }
    assert_domain_clean(&domain);
    (s, stderr)
}

/// The last step each line declaring `upstream` absent ("continuing without it") saw from it.
fn declared_absent(stderr: &[String], upstream: &str) -> Vec<u64> {
    let needle = format!("upstream={upstream} last_step=Some(");
    stderr
        .iter()
        .filter(|l| l.contains("continuing without it"))
        .filter_map(|l| {
            let rest = &l[l.find(&needle)? + needle.len()..];
            rest[..rest.find(')')?].parse().ok()
        })
        .collect()
}

/// Issue 5, missing and late samples: a prefilter that hangs is declared absent after ten
/// stage timeouts; the simulator and the attitude filter go on without it, the attitude
/// filter propagating without sun, magnetometer and star-tracker measurements and flagging
/// its estimates stale; when it resumes it rejoins and the run completes with nothing
/// restarted.
#[test]
fn hung_prefilter_is_declared_absent_and_the_attitude_filter_propagates_and_flags_stale() {
    let _serial = serial();
    let (s, stderr) = run_hanging(
        "aods-prefilter",
        "Prefilter",
        "hung",
        HUNG_PREFILTER_EXTRA_STOP,
    );
    assert!(
        !declared_absent(&stderr, "Prefilter").is_empty(),
        "nobody declared the prefilter absent: {stderr:#?}"
    );
    // The attitude filter published every step, through the outage, and flagged the ones
    // without measurements (a run without a hang has none: see the one-orbit test).
    assert_attitude_published_every_step_as_one_instance(&s);
    let stale = s["attitude_estimates_stale"].as_u64().expect("stale count");
    assert!(stale > 0, "no stale estimate: {s}");
    // The prefilter came back: it processed frames after the outage, but not all of them.
    let steps = s["steps"].as_u64().expect("steps");
    let accepted = health(&s, "aods-prefilter", "accepted")
        .as_u64()
        .expect("accepted");
    assert!(
        accepted < steps,
        "the prefilter missed no frame: {accepted} of {steps}"
    );
}

/// A hung sensor acquisition, the head of the flight pipeline: every flight stage waits
/// behind it (their steps come from its frames), so the simulator, after thirty stage
/// timeouts, goes on without all five (within one step); when acquisition resumes, it and
/// every stage behind it rejoin: the prefilter takes frames and the attitude filter publishes
/// estimates again after the outage. (What the simulator published while acquisition was
/// stopped waits in acquisition's subscriber buffers, up to their depth: resumed at once, as
/// here, it usually loses nothing.)
#[test]
fn hung_acquisition_stalls_the_stages_behind_it_which_all_rejoin_when_it_resumes() {
    let _serial = serial();
    let (s, stderr) = run_hanging(
        "aods-sensor-acquisition",
        "Acquisition",
        "hungacq",
        Duration::ZERO,
    );
    let at = declared_absent(&stderr, "Acquisition");
    assert_eq!(at.len(), 1, "acquisition declared absent once: {stderr:#?}");
    // Each stage behind it is dropped once, in the same wait or (if it was still a step
    // behind when acquisition stopped: measured for the GPS power relay) in the one before.
    for behind in ["Prefilter", "AttitudeUkf", "OrbitUkf", "GpsPowerRelay"] {
        let steps = declared_absent(&stderr, behind);
        assert!(
            steps.len() == 1 && steps[0] + 1 >= at[0] && steps[0] <= at[0],
            "{behind} dropped at {steps:?}, acquisition at {at:?}: {stderr:#?}"
        );
    }
    // Published after the outage: more frames and estimates than steps before it (the
    // attitude filter starts at the first orbit output, some 40 steps in).
    let estimates = s["attitude_estimates"]
        .as_u64()
        .expect("attitude_estimates");
    let first_s = s["attitude_initialised_s"].as_f64().expect("started") as u64;
    assert!(
        estimates + first_s > at[0] + 100,
        "{estimates} estimates, stalled at step {}",
        at[0]
    );
    let steps = s["steps"].as_u64().expect("steps");
    let frames = health(&s, "aods-prefilter", "accepted")
        .as_u64()
        .expect("accepted");
    assert!(
        frames > at[0] + 100 && frames <= steps,
        "{frames} frames of {steps}, stalled at step {}",
        at[0]
    );
    assert_eq!(
        health(&s, "aods-attitude-ukf", "upstream_restarts").as_u64(),
        Some(0)
    );
}

/// A second live producer on a flight topic and its bad samples (issue 13 items 3 and 6): a
/// fault injector next to the simulator publishes on `raw/magnetometer`. Each of its samples
/// is refused and counted under its own fault when it has one (a NaN, a time tag far ahead)
/// and as a second producer otherwise (a plausible reading, a repeat of it, a time going
/// back), so none reaches a filter and none moves the guard's time; the genuine magnetometer
/// samples go on being used.
#[test]
fn bad_bus_input_and_a_second_producer_are_rejected_and_counted() {
    let _serial = serial();
    let domain_name = unique_domain("bad");
    let mut run = AodsRun::start(&["--duration-orbits", "1", "--json", "--domain", &domain_name]);
    run.wait_for_line("started aods-sim", EVENT_TIMEOUT)
        .expect("the simulator starts");
    {
        // A fault injector on the raw magnetometer topic, next to the simulator.
        let domain = Domain::new(&domain_name).expect("valid domain");
        let injector = Bus::open("fault-injector", &domain).expect("injector node");
        let truth: Subscriber<Truth> = injector.subscriber().expect("truth subscriber");
        let mut raw: Publisher<RawMagnetometer> = injector.publisher().expect("raw publisher");
        // The third truth sample: the simulator published step 2, so acquisition has
        // accepted magnetometer samples (steps 0 and 1) from the simulator's node, the owner
        // of the input.
        let mut truths = 0;
        let deadline = Instant::now() + EVENT_TIMEOUT;
        let now_ns = loop {
            assert!(
                Instant::now() < deadline,
                "the injector received {truths} truth samples in {EVENT_TIMEOUT:?}"
            );
            if let Some(t) = truth.try_receive().expect("receive truth") {
                truths += 1;
                if truths == 3 {
                    break t.header.t_valid_ns;
                }
            } else {
                std::thread::sleep(Duration::from_millis(1));
            }
        };
        let nan = RawMagnetometer {
            b_body_nT: [f64::NAN, 0.0, 0.0],
        };
        let good = RawMagnetometer {
            b_body_nT: [20_000.0, 0.0, 30_000.0],
        };
        // A plausible reading at the current step, and the same sample again.
        let header = SampleHeader {
            sequence: 4,
            t_valid_ns: now_ns,
            t_published_ns: now_ns,
            producer_instance_id: injector.instance_id(),
        };
        raw.send_with_header(header, &good)
            .expect("plausible frame");
        raw.send_with_header(header, &good).expect("repeated frame");
        let nan_header = SampleHeader {
            sequence: 5,
            ..header
        };
        raw.send_with_header(nan_header, &nan).expect("NaN frame");
        // A finite sample dated 11.6 days ahead: before the guard bounded the time ahead, it
        // was accepted and every later genuine sample was refused as time backwards, which
        // silenced the magnetometer for the rest of the run.
        let ahead = SampleHeader {
            sequence: 6,
            t_valid_ns: now_ns + 1_000_000_000_000_000,
            ..header
        };
        raw.send_with_header(ahead, &good)
            .expect("future-dated frame");
        let backwards = SampleHeader {
            sequence: 7,
            t_valid_ns: 0,
            ..header
        };
        raw.send_with_header(backwards, &good)
            .expect("time going backwards");
    }
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:?}"
    );
    let s = summary(&stdout);
    let counter = |c: &str| health(&s, "aods-sensor-acquisition", c).as_u64();
    assert_eq!(counter("rejected_non_finite"), Some(1), "{}", s["health"]);
    assert_eq!(counter("rejected_time_ahead"), Some(1), "{}", s["health"]);
    assert_eq!(
        counter("rejected_second_producer"),
        Some(3),
        "{}",
        s["health"]
    );
    // The injector's samples were never accepted, so neither its repeat is a duplicate nor its
    // time going back measured against its own; the simulator's samples were all in order.
    assert_eq!(counter("rejected_duplicate"), Some(0), "{}", s["health"]);
    assert_eq!(
        counter("rejected_time_backwards"),
        Some(0),
        "{}",
        s["health"]
    );
    assert_eq!(counter("input_lost"), Some(0), "{}", s["health"]);
    assert_eq!(
        counter("upstream_restarts"),
        Some(1),
        "the injector's instance"
    );
    // The receiver kept running: every step was processed downstream, and the genuine
    // magnetometer samples after the future-dated one still reached the attitude filter (its
    // magnetometer NIS is averaged over the steps after the 1800 s convergence time: measured
    // 4002, one per step; a silenced magnetometer gives 0, so half of it is the bound).
    assert_attitude_published_every_step(&s);
    let mag_updates = s["attitude_nis"]["mag"]["count"].as_u64();
    eprintln!("magnetometer updates after convergence: {mag_updates:?}");
    assert!(
        mag_updates.is_some_and(|n| n > 2000),
        "magnetometer updates after convergence: {mag_updates:?}"
    );
    assert_domain_clean(&domain_name);
}

/// Issue 5, clean shutdown: SIGTERM to `aods run` mid-run stops every service, and nothing of
/// the run is left (no process, no node, no file). An interrupted run is a failure (exit
/// non-zero, no summary), not a short run.
#[test]
fn sigterm_mid_run_stops_every_service_and_leaves_nothing_behind() {
    let _serial = serial();
    let domain = unique_domain("term");
    // Two orbits (about 7 s) so that the run is still going when the first progress line
    // (delivered about 2 s in, when the second one starts) is seen.
    let mut run = AodsRun::start(&["--duration-orbits", "2", "--json", "--domain", &domain]);
    let progress = run
        .wait_for_line("%", EVENT_TIMEOUT)
        .expect("the run progresses");
    assert!(!progress.contains("100.0 %"), "already done: {progress}");
    let (status, stdout, stderr) = run.terminate(RUN_TIMEOUT);
    assert!(
        !status.success(),
        "an interrupted run must fail: {stderr:#?}"
    );
    assert!(
        stderr
            .iter()
            .any(|l| l.contains("interrupted before the final step")),
        "{stderr:#?}"
    );
    assert!(stdout.trim().is_empty(), "no summary: {stdout}");
    let pids = started_pids(&stderr);
    assert_eq!(pids.len(), 5, "{stderr:#?}");
    for pid in pids {
        assert!(!process_exists(pid), "service pid {pid} survived the run");
    }
    assert!(processes_mentioning(&domain).is_empty());
    assert_domain_clean(&domain);
}

/// Speed-up of the real-time test: 50 simulated seconds per wall-clock second.
const REAL_TIME_SPEED: f64 = 50.0;

/// Issue 5, the real-time mode: the simulator paces the steps by the wall clock (sped up), the
/// services follow their inputs instead of the lockstep markers, and the run ends as cleanly as
/// a lockstep one. Asserted: the pacing (a lockstep run of these 290 steps takes about 0.2 s),
/// not the speed of the machine.
#[test]
fn real_time_run_is_paced_by_the_wall_clock() {
    let _serial = serial();
    let domain = unique_domain("realtime");
    let speed = REAL_TIME_SPEED.to_string();
    let run = AodsRun::start(&[
        "--realtime",
        "--speed",
        &speed,
        "--duration-orbits",
        "0.05",
        "--json",
        "--domain",
        &domain,
    ]);
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:#?}"
    );
    let s = summary(&stdout);
    assert_eq!(s["timing"].as_str(), Some("realtime x50"));
    let duration_s = s["duration_s"].as_f64().expect("duration_s");
    let steps = s["steps"].as_u64().expect("steps");
    // In real time a step that comes too late is skipped rather than waited for (the loaded
    // machine's share), so not every step need reach the recorder; most must.
    let expected = duration_s.floor() as u64 + 1;
    assert!(
        steps <= expected && steps > expected / 2,
        "{steps} of {expected} steps recorded"
    );
    // Steps 0 to N - 1 on the absolute grid of 1 s / speed: at least (N - 1) / speed of wall
    // time (less 10 % for the grid's start and the measurement's end).
    let wall_s = s["wall_s"].as_f64().expect("wall_s");
    let paced_s = (expected - 1) as f64 / REAL_TIME_SPEED;
    assert!(
        wall_s >= 0.9 * paced_s,
        "{wall_s} s for {steps} steps at x{speed}"
    );
    // The filters ran: the attitude filter published from its start on.
    assert!(s["attitude_estimates"].as_u64() > Some(steps / 2), "{s}");
    // Nothing hung, so no input was reported silent (deadlines of at least 0.5 s of wall
    // clock at this speed: `bus::runloop`).
    let silences: Vec<&String> = stderr
        .iter()
        .filter(|l| l.contains("silent past its deadline"))
        .collect();
    assert!(silences.is_empty(), "false alarms: {silences:#?}");
    // Each recorded estimate has its latency from the step's sensor samples, read from the
    // headers' wall-clock stamps: positive (published after the samples it was made from) and
    // ordered. No bound on the figures: they measure the machine.
    for (stream, least) in [("attitude", steps / 2), ("orbit", 1)] {
        let latency = &s["latency_us"][stream];
        assert!(
            latency["count"].as_u64() >= Some(least),
            "{stream}: {latency}"
        );
        let [p50, p99, max] = ["p50", "p99", "max"].map(|k| latency[k].as_f64().expect(k));
        assert!(0.0 < p50 && p50 <= p99 && p99 <= max, "{stream}: {latency}");
    }
    assert_eq!(s["restarts"].as_u64(), Some(0));
    for pid in started_pids(&stderr) {
        assert!(!process_exists(pid), "pid {pid} survived the run");
    }
    assert_domain_clean(&domain);
}

/// Real-time hang detection: a prefilter stopped (SIGSTOP) for 1.5 s of wall clock (75 s of
/// simulated time at x50, past the deadlines of its outputs: 2 s of simulated time, at least
/// 0.5 s of wall clock) is reported by the attitude filter as silent and, after SIGCONT, as
/// heard again after a silence of at least 1 s, for the magnetometer vectors and for the sun
/// vectors, which keep their beat through the eclipse the run starts in (marked invalid).
/// (Once per silence: `bus::runloop`'s unit test.)
#[test]
fn real_time_silence_of_an_input_is_reported_and_so_is_its_end() {
    let _serial = serial();
    let domain = unique_domain("rt_silence");
    let speed = REAL_TIME_SPEED.to_string();
    let mut run = AodsRun::start(&[
        "--realtime",
        "--speed",
        &speed,
        "--duration-orbits",
        "0.1",
        "--json",
        "--domain",
        &domain,
    ]);
    let line = run
        .wait_for_line("started aods-prefilter", EVENT_TIMEOUT)
        .expect("the prefilter starts");
    let victim = pid_in(&line).expect("a pid in the start line");
    run.wait_for_line("%", EVENT_TIMEOUT)
        .expect("the run progresses");
    bus::process::send_stop(victim).expect("SIGSTOP");
    std::thread::sleep(Duration::from_millis(1_500));
    bus::process::send_continue(victim).expect("SIGCONT");
    let (status, _stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(
        status.success(),
        "aods run failed: {status}; stderr: {stderr:#?}"
    );
    for topic in ["aods/v1/mag_vector", "aods/v1/sun_vector"] {
        let of_topic = |needle: &str| {
            stderr
                .iter()
                .filter(|l| l.contains(needle) && l.contains(topic))
                .cloned()
                .collect::<Vec<_>>()
        };
        assert!(
            !of_topic("silent past its deadline").is_empty(),
            "{topic}: no silence reported: {stderr:#?}"
        );
        let longest_s = of_topic("input heard again")
            .iter()
            .filter_map(|l| {
                let rest = &l[l.find("silent_s=")? + "silent_s=".len()..];
                rest.split_whitespace().next()?.parse::<f64>().ok()
            })
            .fold(0.0, f64::max);
        assert!(
            longest_s >= 1.0,
            "{topic}: heard again after at most {longest_s} s: {stderr:#?}"
        );
    }
    assert_domain_clean(&domain);
}

#[test]
fn invalid_scenario_file_is_refused_before_anything_starts() {
    let _serial = serial();
    let domain = unique_domain("bad_scenario");
    let seam =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios/seam.toml");
    let text = std::fs::read_to_string(&seam).expect("the default scenario is readable");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("altitude_km"))
        .expect("the default scenario sets orbit.altitude_km");
    let bad = text.replace(line, "altitude_km = -5.0");
    let path = std::env::temp_dir().join(format!("{domain}.toml"));
    std::fs::write(&path, bad).expect("temporary scenario written");
    let path_text = path.display().to_string();
    let run = AodsRun::start(&["--scenario", &path_text, "--domain", &domain, "--json"]);
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    let _ = std::fs::remove_file(&path);
    assert!(!status.success(), "an invalid scenario must fail");
    assert!(
        stderr.iter().any(|l| l.contains("orbit.altitude_km")),
        "the message names the field: {stderr:?}"
    );
    assert!(stdout.trim().is_empty(), "no summary: {stdout}");
    assert!(
        started_pids(&stderr).is_empty(),
        "nothing started: {stderr:?}"
    );
    assert!(processes_mentioning(&domain).is_empty());
    assert_domain_clean(&domain);
}
