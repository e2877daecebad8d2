//! A step of the wall clock during a real-time run (issue 13 item 6): NTP correcting the clock
//! or a GPS time-set on the OBC steps `CLOCK_REALTIME`, possibly backwards. The run is put
//! under libfaketime (Debian's `faketime` package: an `LD_PRELOAD` library that offsets
//! `CLOCK_REALTIME` for the processes it is loaded in, and here leaves `CLOCK_MONOTONIC` alone),
//! and the test steps the clock of every process of the run, the supervisor and its five
//! services, an hour back, then back and forth by a day every 2 ms for 3 s, and then a day
//! forward, mid-run. Nothing of the system may notice:
//! the pacing, the time-outs and the latency stamps are all on `CLOCK_MONOTONIC`
//! (`bus::monotonic_ns`). With the latency stamped on the wall clock, as before, the latency
//! figures hold the steps themselves (a day, or less than zero). Every service sees the steps
//! and reports them (`Health::wall_clock_steps`, a warning in its log).

use aods_system_tests::{AodsRun, assert_domain_clean, serial, unique_domain};
use std::path::Path;
use std::time::Duration;

/// Debian's libfaketime (package `faketime`, which `.ci/run` installs).
const LIBFAKETIME: &str = "/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1";

#[test]
fn a_wall_clock_step_back_and_forward_mid_run_changes_nothing() {
    assert!(
        Path::new(LIBFAKETIME).is_file(),
        "{LIBFAKETIME} missing: install Debian's package faketime (.ci/run does)"
    );
    let _serial = serial();
    let domain = unique_domain("clockstep");
    let offset_file = std::env::temp_dir().join(format!("{domain}.faketime"));
    std::fs::write(&offset_file, "+0\n").expect("offset file");
    let env = [
        ("LD_PRELOAD", LIBFAKETIME.to_string()),
        // The offset is read from this file at every clock read (no cache), so writing it
        // steps the clock of every process of the run at once.
        ("FAKETIME_TIMESTAMP_FILE", offset_file.display().to_string()),
        ("FAKETIME_NO_CACHE", "1".to_string()),
        ("FAKETIME_DONT_FAKE_MONOTONIC", "1".to_string()),
        // The services' start and stop lines, stamped with the wall clock by tracing.
        ("RUST_LOG", "info".to_string()),
    ];
    let mut run = AodsRun::start_with_env(
        &[
            "--realtime",
            "--speed",
            "10",
            "--duration-orbits",
            "0.02",
            "--json",
            "--domain",
            &domain,
        ],
        &env,
    );
    run.wait_for_line("%", Duration::from_secs(30))
        .expect("the run progresses");
    // Written whole (a temporary file renamed over it), so no clock read sees half a line.
    let set = |offset: &str| {
        let tmp = offset_file.with_extension("tmp");
        std::fs::write(&tmp, format!("{offset}\n")).expect("offset written");
        std::fs::rename(&tmp, &offset_file).expect("offset in place");
    };
    std::thread::sleep(Duration::from_secs(1));
    set("-3600");
    std::thread::sleep(Duration::from_secs(2));
    // Then a clock that steps a day forward and back every 2 ms for 3 s: most samples are
    // stamped on one side of a step and their estimates on the other, so a latency stamped on
    // the wall clock would show a day, or less than zero, for most estimates of these steps.
    let start = std::time::Instant::now();
    let mut k = 0u32;
    while start.elapsed() < Duration::from_secs(3) {
        set(if k.is_multiple_of(2) {
            "+86400"
        } else {
            "-3600"
        });
        k += 1;
        std::thread::sleep(Duration::from_millis(2));
    }
    set("+86400");
    let (status, stdout, stderr) = run.finish(Duration::from_secs(60));
    std::fs::remove_file(&offset_file).expect("offset file removed");
    assert!(status.success(), "aods run failed: {status}; {stderr:#?}");
    let s: serde_json::Value = serde_json::from_str(stdout.trim()).expect("summary JSON");
    // The clock really stepped for the run's processes: the services' log lines carry the
    // wall-clock time (tracing's default format): their stop lines are dated a day after
    // their start lines.
    let dates: Vec<&str> = stderr
        .iter()
        .filter_map(|l| l.get(..13))
        .filter(|d| d.len() == 13 && d.as_bytes()[10] == b'T')
        .collect();
    let (first, last) = (dates.first().copied(), dates.last().copied());
    let (first_day, last_day) = (first.map(|d| &d[..10]), last.map(|d| &d[..10]));
    assert!(
        first.is_some() && first < last && first_day != last_day,
        "the log's dates did not move a day: {first:?} .. {last:?}"
    );
    let steps = s["steps"].as_u64().expect("steps");
    assert!(s["attitude_estimates"].as_u64() > Some(steps / 2), "{s}");
    assert_eq!(s["restarts"].as_u64(), Some(0), "{stderr:#?}");
    let silences: Vec<&String> = stderr
        .iter()
        .filter(|l| l.contains("silent past its deadline"))
        .collect();
    assert!(silences.is_empty(), "false alarms: {silences:#?}");
    // Latency stays what the machine gives (p50 about 1 ms here, max a few tens of ms on a
    // loaded machine): 1 s bounds it 3600 times below the step it would otherwise show.
    for stream in ["attitude", "orbit"] {
        let latency = &s["latency_us"][stream];
        let [p50, max] = ["p50", "max"].map(|k| latency[k].as_f64().expect(k));
        println!("{stream} latency across the steps: p50 {p50} us, max {max} us");
        assert!(0.0 < p50 && max < 1e6, "{stream}: {latency}");
    }
    // Seen and reported, by every service at its health reports: at least the hour back and
    // the day forward (the 2 ms toggling adds more, as many as reports fell in it).
    for service in [
        "aods-sim",
        "aods-sensor-acquisition",
        "aods-prefilter",
        "aods-attitude-ukf",
        "aods-orbit-ukf",
    ] {
        let steps = s["health"][service]["wall_clock_steps"].as_u64();
        println!("{service}: {steps:?} wall-clock steps reported");
        assert!(steps >= Some(2), "{service}: {}", s["health"]);
    }
    assert!(
        stderr.iter().any(|l| l.contains("the wall clock stepped")),
        "no service logged the step"
    );
    for service in [
        "aods-sensor-acquisition",
        "aods-prefilter",
        "aods-attitude-ukf",
        "aods-orbit-ukf",
    ] {
        for c in [
            "rejected_time_backwards",
            "rejected_time_ahead",
            "input_lost",
        ] {
            assert_eq!(
                s["health"][service][c].as_u64(),
                Some(0),
                "{service} {c}: {}",
                s["health"]
            );
        }
    }
    assert_domain_clean(&domain);
}
