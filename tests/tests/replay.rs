//! Record and replay (issue 17 item 1): `aods run --record FILE` writes every bus sample with
//! its header to an MCAP file; `aods replay FILE` drives the flight services from it, the
//! simulator process publishing the recording instead of simulating a world.

use aods_system_tests::{assert_domain_clean, bin_dir, serial, unique_domain};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `aods ARGS`; returns the exit code, stdout and stderr.
fn aods(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(bin_dir().join("aods"))
        .args(args)
        .output()
        .expect("aods runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn json(stdout: &str) -> Value {
    serde_json::from_str(stdout.trim()).expect("one JSON summary")
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aods-replay-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temporary directory");
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Records a 0.1-orbit lockstep run (statistics from the start) into `dir/run.mcap`, its
/// results in `dir/recorded/`; returns the summary.
fn record(dir: &Path) -> Value {
    let domain = unique_domain("rec");
    let (code, stdout, stderr) = aods(&[
        "run",
        "--duration-orbits",
        "0.1",
        "--convergence-s",
        "0",
        "--json",
        "--out",
        &s(&dir.join("recorded")),
        "--record",
        &s(&dir.join("run.mcap")),
        "--domain",
        &domain,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_domain_clean(&domain);
    json(&stdout)
}

/// A lockstep replay reproduces the recorded run bit for bit: every estimate identical to the
/// recorded one, the same time series byte for byte, the same statistics.
#[test]
fn a_lockstep_replay_reproduces_the_recorded_estimates_bit_for_bit() {
    let _serial = serial();
    let dir = dir("bit");
    let recorded = record(&dir);
    let samples = recorded["recording"]["samples"].as_u64().expect("samples");
    // Lockstep: the recorder reads every step before the next, so no queue overwrote any.
    assert_eq!(recorded["recording"]["lost"].as_u64(), Some(0));
    // 581 steps; per step at least the 4 raw readings, the truth, both filters' outputs and
    // markers: thousands of samples.
    assert!(samples > 5_000, "{samples} samples recorded");
    let domain = unique_domain("replay");
    let (code, stdout, stderr) = aods(&[
        "replay",
        &s(&dir.join("run.mcap")),
        "--json",
        "--out",
        &s(&dir.join("replayed")),
        "--domain",
        &domain,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let replayed = json(&stdout);
    let replay = &replayed["replay"];
    assert_eq!(replay["damage"], Value::Null);
    assert_eq!(
        replay["recorded_steps"].as_u64(),
        recorded["steps"].as_u64()
    );
    for (filter, difference) in [
        ("attitude", "difference_deg"),
        ("orbit", "position_difference_m"),
    ] {
        let compared = replay[filter]["compared"].as_u64().expect("compared");
        assert!(compared > 50, "{filter}: {compared} compared");
        assert_eq!(
            replay[filter]["recorded"].as_u64(),
            Some(compared),
            "{replay}"
        );
        assert_eq!(
            replay[filter]["identical"].as_u64(),
            Some(compared),
            "{replay}"
        );
        assert_eq!(replay[filter][difference]["max"].as_f64(), Some(0.0));
    }
    let csv = |d: &str| std::fs::read(dir.join(d).join("timeseries.csv")).expect("timeseries");
    assert!(csv("recorded") == csv("replayed"), "the time series differ");
    for key in [
        "attitude_error_deg",
        "position_error_m",
        "attitude_nees",
        "orbit_nees",
        "gps_duty",
        "steps",
    ] {
        assert_eq!(replayed[key], recorded[key], "{key}");
    }
    assert_domain_clean(&domain);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// A replay into a filter with a changed parameter runs and reports how far its estimates are
/// from the recorded ones; a cut-short recording is replayed up to the damage, with a message
/// naming it; a file that is no recording, and `--original-timing` of a lockstep recording, are
/// refused with one clear line.
#[test]
fn a_changed_filter_and_a_damaged_recording_replay_and_say_so() {
    let _serial = serial();
    let dir = dir("changed");
    record(&dir);
    let recording = dir.join("run.mcap");
    // The attitude filter's rate process noise, 100 times the default.
    let seam = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/scenarios/seam.toml");
    let text = std::fs::read_to_string(&seam).expect("default scenario");
    let line = "q_rate_rad2_s3 = 1.6e-13";
    assert!(text.contains(line), "the scenario still has {line}");
    let changed = dir.join("changed.toml");
    std::fs::write(&changed, text.replace(line, "q_rate_rad2_s3 = 1.6e-11")).expect("scenario");
    let domain = unique_domain("chg");
    let (code, stdout, stderr) = aods(&[
        "replay",
        &s(&recording),
        "--scenario",
        &s(&changed),
        "--json",
        "--domain",
        &domain,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let replay = &json(&stdout)["replay"];
    let compared = replay["attitude"]["compared"].as_u64().expect("compared");
    let identical = replay["attitude"]["identical"].as_u64().expect("identical");
    let max = replay["attitude"]["difference_deg"]["max"]
        .as_f64()
        .expect("max");
    println!("changed filter: {identical} of {compared} identical, max {max} deg");
    assert!(identical < compared && max > 0.0, "{replay}");
    // The orbit filter was not changed.
    assert_eq!(
        replay["orbit"]["identical"], replay["orbit"]["compared"],
        "{replay}"
    );
    assert_domain_clean(&domain);

    // Cut at half, as a recorder killed mid-run leaves it.
    let whole = std::fs::read(&recording).expect("recording");
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &whole[..whole.len() / 2]).expect("cut");
    let domain = unique_domain("cut");
    let (code, stdout, stderr) = aods(&["replay", &s(&cut), "--json", "--domain", &domain]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr.contains("read up to message") && stderr.contains("whole steps before it"),
        "{stderr}"
    );
    let summary = json(&stdout);
    let replay = &summary["replay"];
    let steps = replay["recorded_steps"].as_u64().expect("steps");
    assert_eq!(
        replay["attitude"]["recorded"], replay["attitude"]["compared"],
        "{replay}"
    );
    assert!((100..581).contains(&steps), "{steps} steps before the cut");
    assert_eq!(summary["steps"].as_u64(), Some(steps));
    assert_eq!(
        replay["attitude"]["identical"],
        replay["attitude"]["compared"]
    );
    assert!(
        replay["damage"]
            .as_str()
            .is_some_and(|d| d.contains("cut.mcap"))
    );
    assert_domain_clean(&domain);

    // One byte flipped in the records of the middle chunk: the chunk's CRC stops the reading
    // there, and nothing of the damaged chunk is replayed (every estimate compared is
    // identical). The byte is found from the file's chunk index: the middle of the file may
    // fall in a message index, which MCAP does not checksum, and where it falls depends on the
    // length of the run's names.
    let summary = mcap::Summary::read(&whole)
        .expect("a readable summary")
        .expect("a summary section");
    let chunk = &summary.chunk_indexes[summary.chunk_indexes.len() / 2];
    // Opcode, record length, start and end time, uncompressed size and CRC, the compression
    // string (empty: the recordings are not compressed) and the records' length.
    let records_start = chunk.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8;
    assert!(chunk.compression.is_empty(), "{}", chunk.compression);
    let at = chunk.chunk_start_offset + chunk.chunk_length / 2;
    assert!(at > records_start, "{chunk:?}");
    let mut flipped = whole.clone();
    flipped[usize::try_from(at).expect("an offset")] ^= 0x10;
    let corrupt = dir.join("corrupt.mcap");
    std::fs::write(&corrupt, &flipped).expect("corrupt");
    let domain = unique_domain("crc");
    let (code, stdout, stderr) = aods(&["replay", &s(&corrupt), "--json", "--domain", &domain]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains("CRC"), "{stderr}");
    let replay = &json(&stdout)["replay"];
    assert!(replay["recorded_steps"].as_u64() < Some(581), "{replay}");
    assert_eq!(
        replay["attitude"]["identical"], replay["attitude"]["compared"],
        "{replay}"
    );
    assert_domain_clean(&domain);

    // Not a recording; lockstep has no timing of its own.
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"not an mcap file").expect("garbage");
    let (code, stdout, stderr) = aods(&["replay", &s(&garbage)]);
    assert_eq!(code, Some(1));
    assert!(stdout.is_empty());
    assert!(stderr.contains("not an AODS recording"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    let (code, _, stderr) = aods(&["replay", &s(&recording), "--original-timing"]);
    assert_eq!(code, Some(1));
    assert!(stderr.contains("recorded in lockstep"), "{stderr}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// A real-time recording replayed with its original timing: real time at the recorded speed.
#[test]
fn a_real_time_recording_replays_at_its_original_timing() {
    let _serial = serial();
    let dir = dir("rt");
    let recording = dir.join("rt.mcap");
    let domain = unique_domain("rtrec");
    let (code, _, stderr) = aods(&[
        "run",
        "--realtime",
        "--speed",
        "50",
        "--duration-orbits",
        "0.02",
        "--json",
        "--record",
        &s(&recording),
        "--domain",
        &domain,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let domain = unique_domain("rtrep");
    let (code, stdout, stderr) = aods(&[
        "replay",
        &s(&recording),
        "--original-timing",
        "--json",
        "--domain",
        &domain,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let summary = json(&stdout);
    assert_eq!(summary["timing"].as_str(), Some("realtime x50"));
    // The wall time of the replay is that of the recorded pacing: 116 steps at x50.
    let wall_s = summary["wall_s"].as_f64().expect("wall_s");
    assert!(wall_s > 0.9 * 115.0 / 50.0, "{wall_s} s");
    let compared = summary["replay"]["attitude"]["compared"].as_u64();
    assert!(compared > Some(10), "{}", summary["replay"]);
    assert!(summary["latency_us"]["attitude"]["count"].as_u64() > Some(10));
    assert_domain_clean(&domain);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// Each service's own recording (`--record FILE`), as on a bench under systemd without
/// `aods run`: the five services started by hand in real time, each recording what it
/// publishes. The simulator's recording replays through `aods replay` (it holds the raw
/// samples and the truth); the attitude filter's holds its estimates and checkpoints.
#[test]
fn each_service_records_what_it_publishes_and_the_simulators_recording_replays() {
    let _serial = serial();
    let dir = dir("services");
    let domain = unique_domain("svcrec");
    let services = [
        "aods-sensor-acquisition",
        "aods-prefilter",
        "aods-orbit-ukf",
        "aods-attitude-ukf",
        "aods-sim",
    ];
    let mut children: Vec<(String, std::process::Child)> = services
        .iter()
        .map(|name| {
            let child = Command::new(bin_dir().join(name))
                .args(["--domain", &domain, "--realtime", "--speed", "50"])
                .args(["--duration-s", "120", "--record"])
                .arg(dir.join(format!("{name}.mcap")))
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .expect("service starts");
            (name.to_string(), child)
        })
        .collect();
    // 121 steps at x50 take 2.4 s after the services' start-up (well under a second here);
    // 8 s leaves a loaded machine room. Then SIGTERM, as systemd stops them. Started by hand,
    // the OBC time comes from the system clock and is known only once GPS sets it (the
    // receiver's first fixes, some 40 s in): the estimates start after that.
    std::thread::sleep(std::time::Duration::from_secs(8));
    for (name, child) in &mut children {
        if child.try_wait().expect("wait").is_none() {
            bus::process::send_terminate(child.id()).expect("SIGTERM");
        }
        let status = child.wait().expect("reaped");
        assert!(status.success(), "{name}: {status}");
    }
    let attitude = recording::Recording::read(&dir.join("aods-attitude-ukf.mcap"))
        .expect("the attitude filter's recording");
    assert_eq!(attitude.damage, None, "finished at the service's end");
    let estimates = attitude.samples::<ipc_types::AttitudeEstimate>().0.len();
    let checkpoints = attitude.samples::<ipc_types::AttitudeCheckpoint>().0.len();
    println!("attitude filter recorded {estimates} estimates, {checkpoints} checkpoints");
    assert!(
        estimates > 5 && checkpoints > 5,
        "{estimates} / {checkpoints}"
    );
    let replay_domain = unique_domain("svcrep");
    let (code, stdout, stderr) = aods(&[
        "replay",
        &s(&dir.join("aods-sim.mcap")),
        "--json",
        "--domain",
        &replay_domain,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let summary = json(&stdout);
    assert_eq!(
        summary["replay"]["recorded_steps"].as_u64(),
        Some(121),
        "{}",
        summary["replay"]
    );
    assert_eq!(summary["steps"].as_u64(), Some(121));
    assert!(
        summary["attitude_estimates"].as_u64() > Some(5),
        "{summary}"
    );
    assert_domain_clean(&replay_domain);
    // Services started by hand leave their domain to whoever retires it (the supervisor, or
    // systemd's stop of the target): retired here.
    let bench = bus::Domain::new(&domain).expect("domain");
    bench.retire().expect("retired");
    assert_domain_clean(&domain);
    std::fs::remove_dir_all(&dir).expect("clean up");
}
