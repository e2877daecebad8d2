//! The services speak systemd's notify protocol (`Type=notify`, `WatchdogSec=` in
//! `deploy/systemd/`): a real service binary started with `NOTIFY_SOCKET` pointing at a socket
//! of this test reports `READY=1`, then `WATCHDOG=1` from its healthy run loop every health
//! period; a stopped (hung) service stops petting, so systemd's watchdog would restart it; on
//! SIGTERM it reports `STOPPING=1` and exits cleanly.

use aods_system_tests::{assert_domain_clean, bin_dir, serial, unique_domain};
use std::os::unix::net::UnixDatagram;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Start-up of one service on a loaded 2-core machine: generous.
const START_TIMEOUT: Duration = Duration::from_secs(30);

/// Starts a real `aods-prefilter` in real time in `domain` with `extra` flags and a notify
/// socket of this test (its stderr log piped, at level info); returns the socket's path, the
/// socket and the child.
fn start_notifying(domain: &str, extra: &[&str]) -> (std::path::PathBuf, UnixDatagram, Child) {
    let path = std::env::temp_dir().join(format!("{domain}.notify"));
    let _ = std::fs::remove_file(&path);
    let socket = UnixDatagram::bind(&path).expect("notify socket");
    let child = Command::new(bin_dir().join("aods-prefilter"))
        .args(["--domain", domain, "--realtime"])
        .args(extra)
        .env("NOTIFY_SOCKET", &path)
        .env("RUST_LOG", "info")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("aods-prefilter starts");
    (path, socket, child)
}

/// Receives the next notification within `timeout`.
fn next(socket: &UnixDatagram, timeout: Duration) -> Option<String> {
    socket.set_read_timeout(Some(timeout)).expect("timeout");
    let mut buf = [0u8; 256];
    let n = socket.recv(&mut buf).ok()?;
    Some(String::from_utf8_lossy(&buf[..n]).into_owned())
}

/// Every notification that arrives within `window`.
fn collect(socket: &UnixDatagram, window: Duration) -> Vec<String> {
    let end = Instant::now() + window;
    let mut seen = Vec::new();
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        match next(socket, left.max(Duration::from_millis(1))) {
            Some(m) => seen.push(m),
            None => break,
        }
    }
    seen
}

#[test]
fn a_service_reports_ready_pets_the_watchdog_while_alive_and_reports_stopping() {
    let _serial = serial();
    let domain = unique_domain("sdnotify");
    let (path, socket, child) = start_notifying(&domain, &[]);
    let pid = child.id();

    assert_eq!(next(&socket, START_TIMEOUT).as_deref(), Some("READY=1"));
    // Health period 200 ms: about 5 pets a second (at least 3 on a loaded machine).
    let alive = collect(&socket, Duration::from_secs(1));
    let pets = alive.iter().filter(|m| *m == "WATCHDOG=1").count();
    eprintln!("pets in 1 s while alive: {pets}");
    assert!(pets >= 3, "{alive:?}");

    // A hung service (stopped) pets no more.
    bus::process::send_stop(pid).expect("SIGSTOP");
    let _ = collect(&socket, Duration::from_millis(100)); // any pet already in flight
    let hung = collect(&socket, Duration::from_secs(1));
    assert!(hung.is_empty(), "pets while stopped: {hung:?}");
    bus::process::send_continue(pid).expect("SIGCONT");
    assert_eq!(
        next(&socket, Duration::from_secs(2)).as_deref(),
        Some("WATCHDOG=1"),
        "pets again after SIGCONT"
    );

    bus::process::send_terminate(pid).expect("SIGTERM");
    let rest = collect(&socket, Duration::from_secs(5));
    assert!(rest.iter().any(|m| m == "STOPPING=1"), "{rest:?}");
    let status = child.wait_with_output().expect("exit status").status;
    assert!(status.success(), "{status:?}");
    let _ = std::fs::remove_file(&path);
    // The service retires nothing itself (it has no supervisor): remove the domain's counter
    // as `aods run` does, then nothing of the domain is left.
    bus::Domain::new(&domain)
        .expect("domain")
        .retire()
        .expect("no node left");
    assert_domain_clean(&domain);
}

/// The units in `deploy/systemd/` pass `systemd-analyze verify` (syntax, known directives,
/// executables; `.ci/run` installs Debian's systemd where it is missing), with `ExecStart`
/// pointed at this build's binaries, and every service unit asks for the notify protocol and
/// the watchdog this file tests, a failure unit and a memory limit.
#[test]
fn the_deploy_units_pass_systemd_analyze_verify() {
    let units = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/systemd");
    let scratch = std::env::temp_dir().join(unique_domain("units"));
    std::fs::create_dir_all(&scratch).expect("scratch directory");
    let bin = bin_dir();
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(&units).expect("deploy/systemd") {
        let path = entry.expect("unit").path();
        let name = path.file_name().expect("file name").to_owned();
        let text = std::fs::read_to_string(&path).expect("unit text");
        let template = name.to_string_lossy().contains('@');
        if path.extension().is_some_and(|e| e == "service") && !template {
            for directive in [
                "Type=notify",
                "NotifyAccess=main",
                "WatchdogSec=",
                "Restart=always",
                "OnFailure=aods-failure@%n.service",
                "MemoryMax=",
            ] {
                assert!(text.contains(directive), "{name:?} lacks {directive}");
            }
            assert!(
                text.contains("ReadWritePaths=-/dev/shm -/tmp/iceoryx2"),
                "{name:?}: the paths must be optional (a fresh boot has no /tmp/iceoryx2)"
            );
        }
        let local = text.replace("/usr/bin/aods", &format!("{}/aods", bin.display()));
        let copy = scratch.join(&name);
        std::fs::write(&copy, local).expect("unit copy");
        paths.push(copy);
    }
    assert_eq!(
        paths.len(),
        7,
        "five services, the failure logger and the target: {paths:?}"
    );
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .args(&paths)
        .output()
        .expect("systemd-analyze (Debian's systemd) is installed");
    let report =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{report}");
    // Warnings (an unknown key, a bad value) do not fail the command: nothing may be printed.
    assert!(report.trim().is_empty(), "systemd-analyze verify: {report}");
    let _ = std::fs::remove_dir_all(&scratch);
}

/// `--rt`: a service locks its memory and takes `SCHED_FIFO` at the end of start-up where the
/// machine permits it, and says clearly what it was refused otherwise; either way it runs.
#[test]
fn rt_locks_memory_and_asks_for_fifo_or_says_why_not() {
    let _serial = serial();
    let domain = unique_domain("rt");
    let (path, socket, child) = start_notifying(&domain, &["--rt"]);
    let pid = child.id();
    assert_eq!(next(&socket, START_TIMEOUT).as_deref(), Some("READY=1"));
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("status");
    let locked_kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmLck:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmLck");
    // Field 41 of /proc/PID/stat is the scheduling policy (1 = SCHED_FIFO); the fields after
    // the command name (in parentheses) start at field 3.
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("stat");
    let after_name = stat.rsplit_once(')').expect("stat format").1;
    let policy: u32 = after_name
        .split_whitespace()
        .nth(41 - 3)
        .and_then(|p| p.parse().ok())
        .expect("policy field");
    assert!(
        collect(&socket, Duration::from_millis(500))
            .iter()
            .any(|m| m == "WATCHDOG=1"),
        "the service runs"
    );
    bus::process::send_terminate(pid).expect("SIGTERM");
    let output = child.wait_with_output().expect("exit");
    assert!(output.status.success(), "{:?}", output.status);
    let log = String::from_utf8_lossy(&output.stderr);
    eprintln!("VmLck {locked_kb} kB, policy {policy}");
    if locked_kb > 0 {
        assert!(log.contains("--rt: memory locked"), "{log}");
    } else {
        assert!(
            log.contains("--rt: memory not locked (needs CAP_IPC_LOCK"),
            "{log}"
        );
    }
    if policy == 1 {
        assert!(log.contains("--rt: SCHED_FIFO"), "{log}");
    } else {
        assert!(log.contains("--rt: SCHED_FIFO not permitted"), "{log}");
    }
    let _ = std::fs::remove_file(&path);
    bus::Domain::new(&domain)
        .expect("domain")
        .retire()
        .expect("no node left");
    assert_domain_clean(&domain);
}
