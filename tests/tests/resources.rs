//! Resource faults (issue 13 item 6): what the system does when the machine runs short.

use aods_system_tests::{assert_domain_clean, bin_dir, serial, unique_domain};
use std::process::Command;

/// Runs `script` in a private mount namespace (`unshare -m`, and `-r` to map a user to root
/// when not root), so the file systems it mounts are seen by nothing else; returns the exit
/// code, stdout and stderr.
fn in_private_mounts(script: &str) -> (Option<i32>, String, String) {
    let as_root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout.starts_with(b"0\n"));
    let mut unshare = Command::new("unshare");
    if !as_root {
        unshare.arg("-r");
    }
    let out = unshare
        .args(["-m", "sh", "-c", script])
        .output()
        .expect("unshare (util-linux) runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `--out` on a read-only file system: refused before anything starts, naming the directory
/// and the reason.
#[test]
fn out_on_a_read_only_file_system_is_refused_before_anything_starts() {
    let _serial = serial();
    let domain = unique_domain("outro");
    let dir = std::env::temp_dir().join(&domain);
    std::fs::create_dir_all(&dir).expect("mount point");
    let script = format!(
        "mount -t tmpfs -o ro tmpfs {dir} && exec {aods} run --duration-orbits 0.01 --domain \
         {domain} --out {dir}",
        dir = dir.display(),
        aods = bin_dir().join("aods").display()
    );
    let (code, stdout, stderr) = in_private_mounts(&script);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("not writable"), "{stderr}");
    assert!(stderr.contains("Read-only file system"), "{stderr}");
    assert!(
        !stderr.contains(" started "),
        "a service was started: {stderr}"
    );
    assert!(stdout.is_empty());
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// `--out` on a file system that fills during the run: the run fails naming the file and the
/// reason, its services are stopped and its domain cleaned, and it leaves no result in the
/// directory (no `timeseries.csv`, no `summary.json`, no partial file).
#[test]
fn out_on_a_full_file_system_fails_the_run_and_leaves_no_half_written_result() {
    let _serial = serial();
    let domain = unique_domain("outfull");
    let dir = std::env::temp_dir().join(&domain);
    std::fs::create_dir_all(&dir).expect("mount point");
    // 16 KiB: the header and about a dozen rows of the time series (1.1 kB each).
    let script = format!(
        "mount -t tmpfs -o size=16k tmpfs {dir} && {aods} run --duration-orbits 0.05 --domain \
         {domain} --out {dir}; code=$?; echo \"left: [$(ls -A {dir})]\" >&2; exit $code",
        dir = dir.display(),
        aods = bin_dir().join("aods").display()
    );
    let (code, _stdout, stderr) = in_private_mounts(&script);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("timeseries.csv.partial") && stderr.contains("No space left on device"),
        "{stderr}"
    );
    assert!(stderr.contains("left: []"), "files left in --out: {stderr}");
    assert_domain_clean(&domain);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// `/dev/shm` full at start: without a check, iceoryx2's first touch of a segment that the
/// tmpfs cannot back kills the process with SIGBUS ("Bus error", exit 135, seen before the
/// check existed). With it every process refuses to start with a message naming the file
/// system and the figures. The test mounts a 64 KiB tmpfs over `/dev/shm` in a private mount
/// namespace (`unshare -m`, as root; `-r` maps a user to root otherwise), so nothing of the
/// machine's own `/dev/shm` is touched.
#[test]
fn a_full_dev_shm_is_refused_with_a_clear_error_before_anything_starts() {
    let _serial = serial();
    let domain = unique_domain("shmfull");
    let aods = bin_dir().join("aods");
    let script = format!(
        "mount -t tmpfs -o size=64k tmpfs /dev/shm && exec {} run --duration-orbits 0.01 \
         --domain {domain}",
        aods.display()
    );
    let (code, stdout, stderr) = in_private_mounts(&script);
    assert_eq!(code, Some(1), "exit status; stderr: {stderr}");
    assert!(
        stderr.contains("/dev/shm: 65536 bytes free, a service needs 8388608"),
        "{stderr}"
    );
    assert!(
        stdout.is_empty(),
        "no summary from a run that never started"
    );
}

/// A producer flooding a flight topic at 100x its rate during a real-time run (issue 13
/// item 6): next to the simulator, a stray publisher sends plausible magnetometer readings
/// at 1 kHz of wall clock for 4 s (the magnetometer's rate is 1 Hz of simulated time, 10 Hz
/// of wall clock at x10). Acquisition refuses each of them as a second producer (the topic
/// has one producer, the simulator), and what overflowed its queue for the stray is counted
/// as lost, so that every flooded sample is accounted for, exactly. (The stray first sends one
/// sample and waits until acquisition's health counts it: a gap is only seen after a first
/// sample, so samples overwritten before acquisition ever read one could not be counted.) The consumers keep their
/// deadlines (no input silent), lose none of the genuine samples, and the attitude filter
/// publishes as on a quiet run.
#[test]
fn a_producer_flooding_a_topic_at_100x_is_refused_and_counted_and_nothing_else_suffers() {
    use aods_system_tests::AodsRun;
    use bus::{Bus, Domain, Publisher, Subscriber};
    use ipc_types::{Health, RawMagnetometer, Stage, Truth};
    use std::time::{Duration, Instant};

    let _serial = serial();
    let domain_name = unique_domain("flood");
    let mut run = AodsRun::start(&[
        "--realtime",
        "--speed",
        "10",
        "--duration-orbits",
        "0.02",
        "--json",
        "--domain",
        &domain_name,
    ]);
    run.wait_for_line("%", Duration::from_secs(30))
        .expect("the run progresses");
    let sent = {
        let domain = Domain::new(&domain_name).expect("valid domain");
        let flooder = Bus::open("flooder", &domain).expect("flooder node");
        let truth: Subscriber<Truth> = flooder.subscriber().expect("truth subscriber");
        let mut raw: Publisher<RawMagnetometer> = flooder.publisher().expect("raw publisher");
        let reading = RawMagnetometer {
            b_body_nT: [20_000.0, 0.0, 30_000.0],
        };
        let health: Subscriber<Health> = flooder.subscriber().expect("health subscriber");
        let deadline = Instant::now() + Duration::from_secs(20);
        let now_ns = loop {
            assert!(Instant::now() < deadline, "no truth sample");
            if let Some(t) = truth.try_receive().expect("receive truth") {
                break t.header.t_valid_ns;
            }
            std::thread::sleep(Duration::from_millis(1));
        };
        raw.send(now_ns, now_ns, &reading).expect("first sample");
        let mut heard = false;
        while !heard {
            assert!(
                Instant::now() < deadline,
                "acquisition never counted the first sample"
            );
            health
                .drain(|h| {
                    heard |= h.payload.stage == Stage::Acquisition.code()
                        && h.payload.rejected_second_producer > 0
                })
                .expect("receive health");
            std::thread::sleep(Duration::from_millis(5));
        }
        let start = Instant::now();
        let mut now_ns = Some(now_ns);
        let mut sent = 1u64;
        while start.elapsed() < Duration::from_secs(4) {
            while let Some(t) = truth.try_receive().expect("receive truth") {
                now_ns = Some(t.header.t_valid_ns);
            }
            if let Some(t) = now_ns {
                raw.send(t, t, &reading).expect("flooded sample");
                sent += 1;
            }
            // 1 kHz on an absolute grid, so a late wake-up does not lower the rate.
            let next = start + Duration::from_millis(sent);
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
        sent
    };
    let (status, stdout, stderr) = run.finish(Duration::from_secs(60));
    assert!(status.success(), "aods run failed: {status}; {stderr:#?}");
    let s: serde_json::Value = serde_json::from_str(stdout.trim()).expect("summary JSON");
    let health = |service: &str, c: &str| s["health"][service][c].as_u64().unwrap_or(u64::MAX);
    let acq = "aods-sensor-acquisition";
    let refused = health(acq, "rejected_second_producer");
    let lost = health(acq, "input_lost");
    println!(
        "flood: {sent} sent, {refused} refused as a second producer, {lost} lost in the queue"
    );
    assert!(sent > 3_000, "the flood ran at {sent} samples in 4 s");
    assert_eq!(refused + lost, sent, "{}", s["health"]);
    assert!(refused > 0);
    for service in ["aods-prefilter", "aods-attitude-ukf", "aods-orbit-ukf"] {
        assert_eq!(
            health(service, "input_lost"),
            0,
            "{service}: {}",
            s["health"]
        );
        assert_eq!(health(service, "rejected_second_producer"), 0, "{service}");
    }
    for c in [
        "rejected_non_finite",
        "rejected_time_backwards",
        "rejected_time_ahead",
    ] {
        assert_eq!(health(acq, c), 0, "{c}: {}", s["health"]);
    }
    let silences: Vec<&String> = stderr
        .iter()
        .filter(|l| l.contains("silent past its deadline"))
        .collect();
    assert!(silences.is_empty(), "deadlines missed: {silences:#?}");
    let steps = s["steps"].as_u64().expect("steps");
    assert!(s["attitude_estimates"].as_u64() > Some(steps / 2), "{s}");
    assert_eq!(s["restarts"].as_u64(), Some(0));
    assert_domain_clean(&domain_name);
}
