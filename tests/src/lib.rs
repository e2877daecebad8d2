//! System tests: spawn the real binaries (`aods` and the five services) from the cargo target
//! directory, each run in an iceoryx2 domain of its own, one at a time; every child is reaped
//! and every test checks that nothing of its domain is left behind.
//!
//! This library is the harness; the tests are in `tests/system.rs`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

/// The binaries a run needs.
pub const BINARIES: [&str; 6] = [
    "aods",
    "aods-sim",
    "aods-sensor-acquisition",
    "aods-prefilter",
    "aods-attitude-ukf",
    "aods-orbit-ukf",
];

/// How long stderr may stay open after `aods run` exited. `aods run` reaps every service
/// before it exits (SIGKILL after its 5 s `SHUTDOWN_GRACE`), so the pipe normally closes at
/// once; a service it did not reap would hold it open, and 5 s bounds the wait for that.
const STDERR_DRAIN_TIMEOUT: Duration = Duration::from_secs(5);

/// How long a run that is stopped by the harness gets to shut down after SIGTERM before it and
/// its services are killed: `aods run` gives its services 5 s (`SHUTDOWN_GRACE`) and then
/// cleans the domain, which takes milliseconds; 10 s is twice that.
const STOP_GRACE: Duration = Duration::from_secs(10);

/// Serialises the system tests (they share two CPU cores and measure process counts).
pub fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The directory holding the binaries (`target/<profile>/`, the parent of this test's `deps/`).
/// `cargo test` builds only the binaries of the packages it tests for integration tests, and
/// these belong to other packages, so the first call runs `cargo build --workspace --bins` for
/// the same profile (a no-op when they are up to date, and never a stale binary); it panics
/// with the reason if that fails.
pub fn bin_dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let exe = std::env::current_exe().expect("the test knows its own path");
        let dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("tests run from target/<profile>/deps")
            .to_path_buf();
        let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .expect("the tests package sits in the workspace root")
            .join("Cargo.toml");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
        let mut build = Command::new(cargo);
        build.arg("build").arg("--manifest-path").arg(&workspace);
        build.args(["--workspace", "--bins"]);
        if dir.file_name().is_some_and(|n| n == "release") {
            build.arg("--release");
        }
        let status = build.status().expect("cargo can be started");
        assert!(
            status.success(),
            "`cargo build --workspace --bins` failed: {status}"
        );
        let missing: Vec<_> = BINARIES.iter().filter(|b| !dir.join(b).is_file()).collect();
        assert!(
            missing.is_empty(),
            "binaries {missing:?} missing in {} after `cargo build --workspace --bins`",
            dir.display()
        );
        dir
    })
    .clone()
}

/// A domain name unique to this test process and tag.
pub fn unique_domain(tag: &str) -> String {
    format!("st{tag}{}", std::process::id())
}

/// A running `aods run` whose stderr lines are collected as they arrive.
#[derive(Debug)]
pub struct AodsRun {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl AodsRun {
    /// Starts `aods run ARGS` with stdout and stderr captured.
    pub fn start(args: &[&str]) -> AodsRun {
        Self::start_with_env(args, &[])
    }

    /// [`AodsRun::start`] with `env` added to the environment (which the services inherit).
    pub fn start_with_env(args: &[&str], env: &[(&str, String)]) -> AodsRun {
        let mut child = Command::new(bin_dir().join("aods"))
            .arg("run")
            .args(args)
            .envs(env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("aods can be started");
        let stderr = child.stderr.take().expect("stderr is piped");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            // Progress lines end in '\r', the others in '\n': a line ends at either.
            let mut reader = BufReader::new(stderr);
            let mut line = Vec::new();
            loop {
                let Ok(chunk) = reader.fill_buf() else { return };
                if chunk.is_empty() {
                    return;
                }
                let n = chunk.len();
                for &byte in chunk {
                    if byte == b'\r' || byte == b'\n' {
                        let text = String::from_utf8_lossy(&line).trim().to_string();
                        line.clear();
                        if !text.is_empty() && tx.send(text).is_err() {
                            return;
                        }
                    } else {
                        line.push(byte);
                    }
                }
                reader.consume(n);
            }
        });
        AodsRun {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// The pid of `aods run` itself.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Waits (at most `timeout`) for a stderr line containing `needle`; returns it.
    pub fn wait_for_line(&mut self, needle: &str, timeout: Duration) -> Option<String> {
        if let Some(l) = self.seen.iter().find(|l| l.contains(needle)) {
            return Some(l.clone());
        }
        let deadline = Instant::now() + timeout;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(needle) {
                        return Some(line);
                    }
                }
                Err(_) => return None,
            }
        }
        None
    }

    /// Moves the stderr lines that have arrived so far into `seen`, without waiting.
    fn take_arrived(&mut self) {
        while let Ok(line) = self.lines.try_recv() {
            self.seen.push(line);
        }
    }

    /// Moves every remaining stderr line into `seen`: until the pipe is closed (every writer,
    /// `aods run` and each service it started, has exited) or `STDERR_DRAIN_TIMEOUT` passed.
    fn drain_to_end(&mut self) {
        let deadline = Instant::now() + STDERR_DRAIN_TIMEOUT;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(line) => self.seen.push(line),
                Err(RecvTimeoutError::Disconnected) => return,
                Err(RecvTimeoutError::Timeout) => break,
            }
        }
        self.seen.push(format!(
            "(system test: stderr still open {STDERR_DRAIN_TIMEOUT:?} after aods run exited)"
        ));
    }

    /// Stops a run that is still going: SIGTERM to `aods` (it stops its services, cleans the
    /// domain and exits); if it has not exited after `STOP_GRACE`, SIGTERM to every service it
    /// reported started (they are in their own process groups, so killing `aods` alone would
    /// leave them) and SIGKILL to `aods`. Reaps it and reads stderr to the end.
    fn stop(&mut self) -> Option<ExitStatus> {
        if !matches!(self.child.try_wait(), Ok(None)) {
            return None;
        }
        let _ = bus::process::send_terminate(self.pid());
        let deadline = Instant::now() + STOP_GRACE;
        while Instant::now() < deadline {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.drain_to_end();
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.take_arrived();
        for pid in self.seen.iter().filter_map(|l| pid_in(l)) {
            let _ = bus::process::send_terminate(pid);
        }
        let _ = self.child.kill();
        let status = self.child.wait().ok();
        self.drain_to_end();
        status
    }

    /// Sends SIGTERM to `aods run` and waits for its exit as [`AodsRun::finish`] does.
    pub fn terminate(self, timeout: Duration) -> (ExitStatus, String, Vec<String>) {
        let _ = bus::process::send_terminate(self.pid());
        self.finish(timeout)
    }

    /// Waits for the exit (stopping the run after `timeout`); returns the status, stdout and
    /// every stderr line of the run, read to the end of the pipe. On timeout it panics with
    /// every stderr line.
    pub fn finish(mut self, timeout: Duration) -> (ExitStatus, String, Vec<String>) {
        let deadline = Instant::now() + timeout;
        let status = loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                break status;
            }
            if Instant::now() > deadline {
                let status = self.stop();
                panic!(
                    "aods run did not finish within {timeout:?} ({status:?}); stderr: {:#?}",
                    self.seen
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut stdout = String::new();
        if let Some(mut out) = self.child.stdout.take() {
            let _ = std::io::Read::read_to_string(&mut out, &mut stdout);
        }
        self.drain_to_end();
        (status, stdout, std::mem::take(&mut self.seen))
    }
}

impl Drop for AodsRun {
    /// A test that panics before [`AodsRun::finish`] (or a run that timed out) leaves no
    /// process behind for the next test.
    fn drop(&mut self) {
        self.stop();
    }
}

/// The pid in a line `aods run: started|restarted NAME pid N`.
pub fn pid_in(line: &str) -> Option<u32> {
    line.rsplit_once("pid ")
        .and_then(|(_, p)| p.trim().parse().ok())
}

/// Whether process `pid` exists (zombies included: they are not reaped).
pub fn process_exists(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Asserts that no file and no node of `domain` is left.
pub fn assert_domain_clean(domain: &str) {
    let domain = bus::Domain::new(domain).expect("valid domain");
    let files = domain
        .leftover_files()
        .expect("scan of /dev/shm and the iceoryx2 directory");
    assert!(files.is_empty(), "files left by the run: {files:?}");
    let census = bus::process::node_census(&domain).expect("node census");
    assert_eq!(
        census,
        bus::process::NodeCensus::default(),
        "nodes left by the run"
    );
}

/// Processes whose command line mentions `needle` (e.g. a domain name).
pub fn processes_mentioning(needle: &str) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()))
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains(needle))
        })
        .collect()
}
