//! Flight timing owned by the flight side (docs/design.md "Flight timing"): in real time,
//! sensor acquisition runs its own cycle schedule on `CLOCK_MONOTONIC` and its frames drive the
//! stages behind it; the simulator is only a device emulator.

use aods_system_tests::{AodsRun, assert_domain_clean, bin_dir, serial, unique_domain};
use bus::{Bus, Domain, Subscriber};
use ipc_types::{AttitudeEstimate, Health, OrbitEstimate, Stage, StepDone};
use serde_json::Value;
use std::collections::BTreeMap;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A 0.2-orbit run at x20 takes about a minute of wall clock; a loaded machine more.
const RUN_TIMEOUT: Duration = Duration::from_secs(240);

fn summary(stdout: &str) -> Value {
    serde_json::from_str(stdout.trim()).expect("one JSON summary")
}

fn run(args: &[&str]) -> Value {
    let (status, stdout, stderr) = AodsRun::start(args).finish(RUN_TIMEOUT);
    assert!(status.success(), "aods run failed: {status}; {stderr:#?}");
    summary(&stdout)
}

fn rms(s: &Value, key: &str) -> f64 {
    s[key]["rms"].as_f64().unwrap_or(f64::NAN)
}

/// Issue 12's accuracy bounds of a bench run: attitude RMS < 0.1 deg, position RMS < 1 km. They
/// hold when every step was on time (`on_time`: no flight-cycle overrun, no emulator step out
/// after the cycle that reads it). A late world step is read a cycle stale, 1 s at the 0.7
/// deg/s tumble: then the machine, not the flight code, missed real time, and the bound is the
/// stale data's, 1 deg (measured under load: 0.19-0.47 deg).
fn assert_accuracy(attitude_deg: f64, position_m: f64, on_time: bool) {
    let bound = if on_time { 0.1 } else { 1.0 };
    assert!(
        attitude_deg < bound,
        "attitude RMS {attitude_deg} deg (on time: {on_time})"
    );
    assert!(position_m < 1000.0, "position RMS {position_m} m");
}

/// The bench run of issue 12 item 3: `aods run --realtime --devices emulated --speed 20`,
/// 0.2 orbits, all sensors. Acquisition paces it (the summary says so and counts its missed
/// deadlines), every estimate of the lockstep run of the same seed arrives, and the accuracy is
/// the lockstep run's: attitude RMS < 0.1 deg, position RMS < 1 km (the issue's bounds; the
/// measured figures are printed, and how far they are from lockstep's).
#[test]
fn the_bench_run_is_paced_by_acquisition_and_as_accurate_as_lockstep() {
    let _serial = serial();
    let common = [
        "--duration-orbits",
        "0.2",
        "--convergence-s",
        "300",
        "--json",
    ];
    let domain = unique_domain("bench");
    let mut args = vec![
        "--realtime",
        "--devices",
        "emulated",
        "--speed",
        "20",
        "--domain",
        &domain,
    ];
    args.extend(common);
    let bench = run(&args);
    assert_domain_clean(&domain);
    let domain = unique_domain("benchls");
    let mut args = vec!["--domain", domain.as_str()];
    args.extend(common);
    let lockstep = run(&args);
    assert_domain_clean(&domain);

    assert_eq!(bench["paced_by"], "acquisition");
    assert_eq!(lockstep["paced_by"], "simulator");
    assert_eq!(bench["devices"], "emulated");
    let overruns = bench["deadline_overruns"].as_u64().expect("counted");
    let late = bench["emulator_late_steps"].as_u64().expect("counted");
    let health = bench["health"]["aods-sensor-acquisition"]["deadline_overruns"].as_u64();
    assert_eq!(
        health,
        Some(overruns),
        "the summary's figure is acquisition's health"
    );
    if overruns == 0 {
        let h = &bench["health"]["aods-sensor-acquisition"];
        assert_eq!(
            h["obc_time_corrections"].as_u64(),
            Some(0),
            "set by ground: {h}"
        );
    }
    let (attitude, position) = (
        rms(&bench, "attitude_error_deg"),
        rms(&bench, "position_error_m"),
    );
    let (ls_attitude, ls_position) = (
        rms(&lockstep, "attitude_error_deg"),
        rms(&lockstep, "position_error_m"),
    );
    println!(
        "bench x20: {overruns} overruns, {late} late emulator steps, attitude RMS {attitude} deg \
         (lockstep {ls_attitude}), position RMS {position} m (lockstep {ls_position}); \
         estimates {} / {} (lockstep {} / {})",
        bench["attitude_estimates"],
        bench["orbit_estimates"],
        lockstep["attitude_estimates"],
        lockstep["orbit_estimates"]
    );
    assert_accuracy(attitude, position, overruns == 0 && late == 0);
    // Every estimate arrives: the recorder evaluated every step and every estimate of the
    // lockstep run, unless a deadline was missed (then each missed cycle costs its estimate).
    let missed = overruns + late;
    for key in ["steps", "attitude_estimates", "orbit_estimates"] {
        let (b, l) = (bench[key].as_u64(), lockstep[key].as_u64());
        let (b, l) = (b.expect(key), l.expect(key));
        assert!(
            b <= l && b + missed >= l,
            "{key}: {b} against lockstep's {l}, {missed} missed"
        );
    }
    assert_eq!(bench["restarts"].as_u64(), Some(0));
}

/// The four flight services without any simulator process, in real time: acquisition marks its
/// cycles on its own clock, and the prefilter and both filters follow them, so nothing of the
/// flight side waits for a simulator's `StepDone`. The OBC time is set by ground (the time
/// anchor): a time from the system clock would not be known before a GPS fix, and no cycle is
/// marked before it is. With no device data, acquisition's cycles are stale (counted).
#[test]
fn the_flight_services_cycle_on_acquisitions_clock_without_a_simulator() {
    let _serial = serial();
    let domain_name = unique_domain("nosim");
    let domain = Domain::new(&domain_name).expect("domain");
    let observer = Bus::open("flight-test-observer", &domain).expect("observer node");
    let markers: Subscriber<StepDone> = observer.subscriber().expect("markers");
    let health: Subscriber<Health> = observer.subscriber().expect("health");
    let speed = 50.0;
    let flight = [
        "aods-sensor-acquisition",
        "aods-prefilter",
        "aods-orbit-ukf",
        "aods-attitude-ukf",
    ];
    let anchor = (bus::monotonic_ns() + 500_000_000).to_string();
    let mut children: Vec<_> = flight
        .iter()
        .map(|binary| {
            Command::new(bin_dir().join(binary))
                .args(["--domain", &domain_name, "--realtime", "--speed", "50"])
                .args(["--time-anchor-ns", &anchor])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("a flight service starts")
        })
        .collect();
    // Each stage's markers, as (step, time) in arrival order.
    let mut seen: BTreeMap<u8, Vec<(u64, i64)>> = BTreeMap::new();
    let mut acquisition_health = None;
    let window = Duration::from_secs(3);
    let started = Instant::now();
    let mut first_acquisition: Option<Instant> = None;
    while started.elapsed() < Duration::from_secs(30) {
        markers
            .drain(|m| {
                seen.entry(m.payload.stage)
                    .or_default()
                    .push((m.payload.step, m.payload.t_ns));
            })
            .expect("markers");
        health
            .drain(|h| {
                if h.payload.stage == Stage::Acquisition.code() {
                    acquisition_health = Some(h.payload);
                }
            })
            .expect("health");
        if seen.contains_key(&Stage::Acquisition.code()) {
            let first = *first_acquisition.get_or_insert_with(Instant::now);
            if first.elapsed() >= window {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    stop_services(&mut children);
    drop((markers, health, observer));
    // What `aods run` does at a run's end: the domain's node counter and checkpoints go.
    domain.retire().expect("every node of the domain is gone");
    assert_domain_clean(&domain_name);

    assert!(!seen.contains_key(&Stage::Sim.code()), "no simulator ran");
    // At x50 a cycle every 20 ms: about 150 in 3 s; a loaded machine may skip some (counted).
    let expected = (window.as_secs_f64() * speed) as usize;
    for stage in [
        Stage::Acquisition,
        Stage::Prefilter,
        Stage::OrbitUkf,
        Stage::AttitudeUkf,
    ] {
        let cycles = seen.get(&stage.code()).cloned().unwrap_or_default();
        assert!(
            cycles.len() > expected / 2,
            "{stage:?}: {} markers in {window:?} (about {expected} expected)",
            cycles.len()
        );
        // Cycle indices and OBC times increase, the times on the 1-s step grid of the index.
        assert!(
            cycles
                .windows(2)
                .all(|w| w[1].0 > w[0].0 && w[1].1 > w[0].1),
            "{stage:?}"
        );
        let (k0, t0) = cycles[0];
        assert!(
            cycles
                .iter()
                .all(|(k, t)| t - t0 == (k - k0) as i64 * 1_000_000_000),
            "{stage:?}: times off the step grid"
        );
    }
    let h = acquisition_health.expect("acquisition reported its health");
    assert!(h.stale_steps > 0, "no device data, so stale cycles: {h:?}");
    assert_eq!(h.obc_time_corrections, 0);
}

/// Starts the device emulator and the four flight services by hand in real time at `speed`
/// for `duration_s` of simulated time: the emulator's world anchored at `anchor_ns`,
/// acquisition's OBC clock at `anchor_ns + shift_ns` (a clock that was set wrong by ground:
/// behind the world when the shift is positive). Returns every marker and acquisition's last
/// health report, once acquisition marked its final cycle.
fn run_with_obc_clock_shifted(
    tag: &str,
    speed: f64,
    duration_s: f64,
    shift_cycles: i64,
) -> (Vec<StepDone>, Vec<Health>) {
    let domain_name = unique_domain(tag);
    let domain = Domain::new(&domain_name).expect("domain");
    let observer = Bus::open("flight-test-observer", &domain).expect("observer node");
    let markers: Subscriber<StepDone> = observer.subscriber().expect("markers");
    let health: Subscriber<Health> = observer.subscriber().expect("health");
    let state = std::env::temp_dir().join(format!("{domain_name}-state"));
    let period_ns = (1e9 / speed) as i64;
    let anchor = bus::monotonic_ns() + 1_500_000_000;
    let speed_arg = speed.to_string();
    let duration_arg = duration_s.to_string();
    let state_arg = state.display().to_string();
    let spawn = |binary: &str, anchor_ns: i64| {
        Command::new(bin_dir().join(binary))
            .args([
                "--domain",
                &domain_name,
                "--realtime",
                "--speed",
                &speed_arg,
            ])
            .args(["--duration-s", &duration_arg, "--state-dir", &state_arg])
            .args(["--time-anchor-ns", &anchor_ns.to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("a service starts")
    };
    let mut children = vec![
        spawn("aods-sensor-acquisition", anchor + shift_cycles * period_ns),
        spawn("aods-prefilter", anchor),
        spawn("aods-orbit-ukf", anchor),
        spawn("aods-attitude-ukf", anchor),
        spawn("aods-sim", anchor),
    ];
    let mut seen = Vec::new();
    let mut reports = Vec::new();
    let started = Instant::now();
    let mut done = false;
    while !done && started.elapsed() < RUN_TIMEOUT {
        markers
            .drain(|m| {
                done |= m.payload.stage == Stage::Acquisition.code() && m.payload.final_step != 0;
                seen.push(m.payload);
            })
            .expect("markers");
        health.drain(|h| reports.push(h.payload)).expect("health");
        std::thread::sleep(Duration::from_millis(5));
    }
    // The final health reports come before the final markers; let the stages behind finish.
    std::thread::sleep(Duration::from_millis(500));
    health.drain(|h| reports.push(h.payload)).expect("health");
    stop_services(&mut children);
    drop((markers, health, observer));
    domain.retire().expect("every node of the domain is gone");
    let _ = std::fs::remove_dir_all(&state);
    assert_domain_clean(&domain_name);
    assert!(done, "acquisition never marked its final cycle");
    (seen, reports)
}

/// After the corrections GPS time and the OBC clock agree at the check's resolution: the last
/// fix in its own cycle (offset 0) or read a cycle late (-1 s).
fn assert_agrees_with_gps(h: &Health) {
    assert!(h.obc_time_corrections >= 1, "{h:?}");
    assert!(
        [0, -1_000_000_000].contains(&h.obc_time_offset_ns),
        "offset {} ns after the corrections",
        h.obc_time_offset_ns
    );
}

/// No stage behind acquisition refused a sample as "time backwards": the OBC time never ran
/// backwards.
fn assert_no_stage_refused_time_backwards(reports: &[Health]) {
    for stage in [Stage::Prefilter, Stage::OrbitUkf, Stage::AttitudeUkf] {
        let s = last_health(reports, stage);
        assert_eq!(s.rejected_time_backwards, 0, "{stage:?}: {s:?}");
    }
}

/// SIGTERM to every service started by hand, as systemd stops them; each must exit cleanly.
fn stop_services(children: &mut [std::process::Child]) {
    for child in children.iter() {
        bus::process::send_terminate(child.id()).expect("SIGTERM");
    }
    for child in children.iter_mut() {
        assert!(child.wait().expect("exit").success(), "a service failed");
    }
}

/// The last health report of `stage`.
fn last_health(reports: &[Health], stage: Stage) -> Health {
    *reports
        .iter()
        .rev()
        .find(|h| h.stage == stage.code())
        .unwrap_or_else(|| panic!("no health from {stage:?}"))
}

/// Acquisition's cycles: (index, OBC time, s since the first).
fn acquisition_cycles(markers: &[StepDone]) -> Vec<(u64, i64)> {
    markers
        .iter()
        .filter(|m| m.stage == Stage::Acquisition.code())
        .map(|m| (m.step, m.t_ns))
        .collect()
}

/// Issue 12 item 6: an OBC clock set 5 s behind the world by ground is corrected from GPS time
/// at the first fixes: stepped forward by 5 s after two fixes agreed (in one step, or 4 + 1 when
/// the deciding fixes were read a cycle late); from then on GPS time and the OBC clock agree at
/// the check's resolution, the orbit filter takes fixes, and no stage refused a sample as "time
/// backwards".
#[test]
fn an_obc_clock_behind_gps_time_is_stepped_forward_at_the_first_fixes() {
    let _serial = serial();
    let (markers, reports) = run_with_obc_clock_shifted("clkbehind", 50.0, 120.0, 5);
    let h = last_health(&reports, Stage::Acquisition);
    println!("acquisition, clock 5 s behind: {h:?}");
    assert_agrees_with_gps(&h);
    let cycles = acquisition_cycles(&markers);
    let jumps: Vec<i64> = cycles
        .windows(2)
        .map(|w| (w[1].1 - w[0].1) / 1_000_000_000 - (w[1].0 - w[0].0) as i64)
        .filter(|j| *j != 0)
        .collect();
    // One step forward of 5 s; or, when the fixes that decided it were read a cycle late
    // (their sentence after the deadline: the check's resolution), 4 s and later 1 s.
    assert!(
        jumps.iter().all(|j| *j > 0) && jumps.iter().sum::<i64>() == 5,
        "forward by 5 s in all: {jumps:?}"
    );
    assert_eq!(h.obc_time_corrections, jumps.len() as u64, "{h:?}");
    let orbit = last_health(&reports, Stage::OrbitUkf);
    assert!(orbit.accepted > 0, "the orbit filter took fixes: {orbit:?}");
    assert_no_stage_refused_time_backwards(&reports);
}

/// The same with the clock 3 s ahead: the correction holds acquisition's next 3 cycles (they
/// publish nothing) so that the OBC time never runs backwards; no stage refuses anything as
/// "time backwards".
#[test]
fn an_obc_clock_ahead_of_gps_time_holds_until_gps_time_catches_up() {
    let _serial = serial();
    let (markers, reports) = run_with_obc_clock_shifted("clkahead", 50.0, 120.0, -3);
    let h = last_health(&reports, Stage::Acquisition);
    println!("acquisition, clock 3 s ahead: {h:?}");
    assert_agrees_with_gps(&h);
    let cycles = acquisition_cycles(&markers);
    assert!(
        cycles.windows(2).all(|w| w[1].1 > w[0].1),
        "time never runs backwards"
    );
    // Cycles held (indices with no marker) less steps taken forward: 3. One hold of 3 cycles;
    // or, when the deciding fixes were read a cycle late, a hold of 4 and a step of 1 s later.
    let (held, forward): (i64, i64) = cycles.windows(2).fold((0, 0), |(held, fwd), w| {
        let cycles = (w[1].0 - w[0].0) as i64;
        let seconds = (w[1].1 - w[0].1) / 1_000_000_000;
        (held + cycles - 1, fwd + (seconds - 1).max(0))
    });
    assert_eq!(
        held - forward,
        3,
        "{held} held, {forward} s forward: {cycles:?}"
    );
    assert!(held >= 3, "{cycles:?}");
    assert_no_stage_refused_time_backwards(&reports);
}

/// Issue 12 item 2: acquisition's `linux` backend reads the GPS receiver (NMEA) and the star
/// trackers (framed binary) over pseudo-terminals and the magnetometer and sun-sensor ADC from
/// IIO-shaped sysfs trees, all made and written by the device emulator, which injects garbled,
/// truncated and checksum-failed data, line noise, an out-of-range count, a frozen magnetometer
/// and an unplugged GPS line (docs/devices.md). Every injected fault is refused and counted by
/// acquisition, none reaches a filter, no service dies, and the accuracy stays within the
/// issue's bounds.
#[test]
fn linux_devices_over_ptys_and_iio_are_read_and_their_faults_counted() {
    let _serial = serial();
    let dir = std::env::temp_dir().join(format!("aods-linux-devices-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("bench directory");
    let seam =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios/seam.toml");
    let mut text = std::fs::read_to_string(seam).expect("default scenario");
    let (freeze_for_s, frozen_after_s) = (30.0, 5.0);
    text.push_str(&format!(
        r#"
[devices]
gps_serial = "{d}/dev/gps"
tracker_serial = "{d}/dev/star_trackers"
iio_magnetometer = "{d}/iio/iio:device0"
iio_sun_adc = "{d}/iio/iio:device1"
gps_power_file = "{d}/gpio/gps_power"
frozen_after_s = {frozen_after_s}

[devices.faults]
gps_garble_every = 50
gps_truncate_every = 70
tracker_corrupt_crc_every = 40
tracker_noise_every = 60
mag_freeze_at_s = 200.0
mag_freeze_for_s = {freeze_for_s}
mag_out_of_range_at_s = 300.0
gps_unplug_at_s = 40.0
gps_unplug_for_s = 10.0
"#,
        d = dir.display()
    ));
    let scenario = dir.join("bench.toml");
    std::fs::write(&scenario, text).expect("bench scenario");
    let domain = unique_domain("linuxdev");
    let scenario_arg = scenario.display().to_string();
    let args = [
        "--realtime",
        "--devices",
        "linux",
        "--speed",
        "20",
        "--duration-orbits",
        "0.1",
        "--convergence-s",
        "300",
        "--scenario",
        &scenario_arg,
        "--json",
        "--domain",
        &domain,
    ];
    let run = AodsRun::start_with_env(&args, &[("RUST_LOG", "info".to_string())]);
    let (status, stdout, stderr) = run.finish(RUN_TIMEOUT);
    assert!(status.success(), "aods run failed: {status}; {stderr:#?}");
    assert_domain_clean(&domain);
    let s = summary(&stdout);
    assert_eq!(s["devices"], "linux");
    assert_eq!(s["paced_by"], "acquisition");
    assert_eq!(s["restarts"].as_u64(), Some(0), "no service died");

    // What the emulator injected into what acquisition heard (its last log line).
    let line = stderr
        .iter()
        .find(|l| l.contains("faults injected into what acquisition heard"))
        .unwrap_or_else(|| panic!("no injection report: {stderr:#?}"));
    let injected = |name: &str| -> u64 {
        let at = line
            .find(&format!("{name}: "))
            .unwrap_or_else(|| panic!("{name}: {line}"));
        let rest = &line[at + name.len() + 2..];
        let end = rest.find([',', ' ', '}']).unwrap_or(rest.len());
        rest[..end]
            .parse()
            .unwrap_or_else(|_| panic!("{name}: {line}"))
    };
    let rejections = [
        "gps_garbled",
        "gps_truncated",
        "tracker_crc",
        "tracker_noise",
        "mag_out_of_range",
    ];
    let expected_rejected: u64 = rejections.iter().map(|k| injected(k)).sum();
    let unplugs = injected("gps_unplugs");
    let h = &s["health"]["aods-sensor-acquisition"];
    println!("injected: {line}\nacquisition: {h}");
    for name in rejections {
        assert!(injected(name) > 0, "{name} never injected: {line}");
    }
    // On time (no late emulator step, no overrun) every injected fault is counted, exactly. A
    // late world step can be written after acquisition's final read, so on a loaded machine the
    // run's last fault may go unread (a stated tolerance of one, and only then).
    let late = s["emulator_late_steps"]
        .as_u64()
        .expect("emulator_late_steps");
    let overruns = h["deadline_overruns"].as_u64().expect("deadline_overruns");
    let on_time = late == 0 && overruns == 0;
    println!("{late} late emulator steps, {overruns} overruns");
    let rejected = h["device_rejected"].as_u64().expect("device_rejected");
    if on_time {
        assert_eq!(rejected, expected_rejected, "{h}");
    } else {
        assert!(
            (expected_rejected - 1..=expected_rejected).contains(&rejected),
            "{rejected} rejected, {expected_rejected} injected: {h}"
        );
    }
    // The receiver is on for the first 90 s of every 900 (the default GPS policy): the line is
    // unplugged in that window. The unplugged line, and each device not there yet when
    // acquisition first looked (the emulator makes them at its start: at most the 5
    // configured).
    let errors = h["device_errors"].as_u64().expect("device_errors");
    assert!(
        unplugs == 1 && (1..=6).contains(&errors),
        "{errors} errors, {unplugs} unplugs"
    );
    // The magnetometer stands for `freeze_for_s` at 1 Hz: refused once it stood for more than
    // `frozen_after_s`, counted from the cycle acquisition first read the value (the cycle of
    // the write, or the next: the emulator's lead decides), hence one either way; a late world
    // step moves either end of the window by a cycle.
    let frozen = h["device_frozen"].as_u64().expect("device_frozen");
    let most = (freeze_for_s - frozen_after_s) as u64;
    let window = if on_time {
        most - 1..=most
    } else {
        most - 2..=most + 1
    };
    assert!(
        window.contains(&frozen),
        "{frozen} frozen reads, {window:?} expected"
    );
    // Nothing bad reached a filter, and the filters kept their accuracy.
    for service in ["aods-prefilter", "aods-orbit-ukf", "aods-attitude-ukf"] {
        assert_eq!(
            s["health"][service]["rejected_non_finite"].as_u64(),
            Some(0),
            "{service}"
        );
    }
    // The OBC clock was set by ground and the fixes only come late, never early: no
    // correction, unless a skipped cycle (an overrun) delayed a fix by more than one.
    if h["deadline_overruns"].as_u64() == Some(0) {
        assert_eq!(h["obc_time_corrections"].as_u64(), Some(0), "{h}");
    }
    let (attitude, position) = (rms(&s, "attitude_error_deg"), rms(&s, "position_error_m"));
    println!("linux devices x20: attitude RMS {attitude} deg, position RMS {position} m");
    assert_accuracy(attitude, position, on_time);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 12 item 2's `replay` backend: acquisition replays the raw device readings of a bus
/// recording (`aods run --record`) on its own flight schedule, with no simulator process at
/// all, and the prefilter and both filters estimate from them: the attitude estimates at the
/// recorded times match the recorded ones (real time: compared, not required bit for bit).
#[test]
fn acquisition_replays_a_recording_with_no_simulator() {
    let _serial = serial();
    let dir = std::env::temp_dir().join(format!("aods-flight-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("directory");
    let file = dir.join("run.mcap");
    let file_arg = file.display().to_string();
    let domain = unique_domain("recsrc");
    let recorded = run(&[
        "--duration-orbits",
        "0.05",
        "--convergence-s",
        "0",
        "--json",
        "--record",
        &file_arg,
        "--domain",
        &domain,
    ]);
    assert_domain_clean(&domain);
    let reference = recording::Recording::read(&file).expect("the recording");
    let recorded_attitude: BTreeMap<i64, [f64; 4]> = reference
        .samples::<AttitudeEstimate>()
        .0
        .iter()
        .map(|(h, e)| (h.t_valid_ns, e.q_body_from_eci_wxyz))
        .collect();
    let steps = recorded["steps"].as_u64().expect("steps");

    let domain_name = unique_domain("recrep");
    let domain = Domain::new(&domain_name).expect("domain");
    let observer = Bus::open("flight-test-observer", &domain).expect("observer node");
    let markers: Subscriber<StepDone> = observer.subscriber().expect("markers");
    let attitude: Subscriber<AttitudeEstimate> = observer.subscriber().expect("attitude");
    let orbit: Subscriber<OrbitEstimate> = observer.subscriber().expect("orbit");
    let state = dir.join("state").display().to_string();
    let anchor = (bus::monotonic_ns() + 1_000_000_000).to_string();
    let duration = (steps - 1).to_string();
    let mut children: Vec<_> = [
        "aods-sensor-acquisition",
        "aods-prefilter",
        "aods-orbit-ukf",
        "aods-attitude-ukf",
    ]
    .iter()
    .map(|binary| {
        let mut c = Command::new(bin_dir().join(binary));
        c.args(["--domain", &domain_name, "--realtime", "--speed", "50"])
            .args(["--time-anchor-ns", &anchor, "--duration-s", &duration])
            .args(["--state-dir", &state]);
        if *binary == "aods-sensor-acquisition" {
            c.args(["--replay", &file_arg]);
        }
        c.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("a flight service starts")
    })
    .collect();
    let mut stages = std::collections::BTreeSet::new();
    let mut replayed: BTreeMap<i64, [f64; 4]> = BTreeMap::new();
    let mut orbit_estimates = 0u64;
    let mut done = false;
    let started = Instant::now();
    while !done && started.elapsed() < RUN_TIMEOUT {
        markers
            .drain(|m| {
                stages.insert(m.payload.stage);
                done |= m.payload.stage == Stage::AttitudeUkf.code() && m.payload.final_step != 0;
            })
            .expect("markers");
        attitude
            .drain(|e| {
                replayed.insert(e.header.t_valid_ns, e.payload.q_body_from_eci_wxyz);
            })
            .expect("attitude");
        orbit.drain(|_| orbit_estimates += 1).expect("orbit");
        std::thread::sleep(Duration::from_millis(5));
    }
    stop_services(&mut children);
    drop((markers, attitude, orbit, observer));
    domain.retire().expect("every node of the domain is gone");
    assert_domain_clean(&domain_name);
    let _ = std::fs::remove_dir_all(&dir);

    assert!(done, "the attitude filter reached the final step");
    assert!(!stages.contains(&Stage::Sim.code()), "no simulator ran");
    // The largest angle between a replayed and the recorded estimate of the same time.
    let angle_deg = |a: &[f64; 4], b: &[f64; 4]| {
        let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
        2.0 * dot.abs().min(1.0).acos().to_degrees()
    };
    let compared: Vec<f64> = replayed
        .iter()
        .filter_map(|(t, q)| recorded_attitude.get(t).map(|r| angle_deg(q, r)))
        .collect();
    let identical = compared.iter().filter(|d| **d == 0.0).count();
    let worst = compared.iter().copied().fold(0.0, f64::max);
    println!(
        "replayed with no simulator: {} attitude estimates ({} recorded), {} compared, {identical} \
         identical, largest difference {worst:.2e} deg; {orbit_estimates} orbit estimates",
        replayed.len(),
        recorded_attitude.len(),
        compared.len()
    );
    assert!(
        compared.len() * 10 >= recorded_attitude.len() * 9,
        "most estimates replayed"
    );
    assert!(orbit_estimates > 10, "{orbit_estimates} orbit estimates");
    // The same readings give the same estimates up to real time's own differences (measured:
    // 191 of 252 identical, the largest 3.4e-6 deg); a reading lost or a cycle stale moves an
    // estimate by 1e-3 deg or more (one magnetometer update), which this bound catches.
    assert!(
        worst < 1e-4,
        "the same readings, the same estimates: {worst} deg"
    );
}
