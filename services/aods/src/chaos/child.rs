//! The system under test: one child `aods run` (a "segment" of the campaign), its stderr read
//! line by line as it comes, and an observer node of the campaign in the run's domain that
//! receives the truth, both estimates and every health report. Every event is stamped on
//! arrival on `CLOCK_MONOTONIC` ([`bus::monotonic_ns`]), so all the campaign's times are
//! differences on one clock that never steps, in lockstep as in real time.

use anyhow::Context as _;
use bus::{Bus, Domain, Subscriber};
use ipc_types::{AttitudeEstimate, Health, OrbitEstimate, Truth};
use std::io::{BufRead as _, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the observer empties its subscribers (the resolution of the bus-side times).
const OBSERVER_PERIOD: Duration = Duration::from_millis(2);

/// `CLOCK_MONOTONIC`, ns.
pub fn now_ns() -> i64 {
    bus::monotonic_ns()
}

/// One stderr line of the child run, with its arrival time.
#[derive(Debug, Clone)]
pub struct Line {
    pub at_ns: i64,
    pub text: String,
}

/// A running child `aods run`.
#[derive(Debug)]
pub struct ChildRun {
    pub child: Child,
    pub domain: Domain,
    pub lines: Receiver<Line>,
}

impl ChildRun {
    /// Starts `aods run ARGS --domain DOMAIN` (this executable), its stdout discarded and its
    /// stderr read by a thread (and copied to `log` if given).
    pub fn start(domain: &Domain, args: &[String], log: Option<&Path>) -> anyhow::Result<Self> {
        let exe = std::env::current_exe().context("the aods executable")?;
        let mut child = Command::new(exe)
            .arg("run")
            .args(args)
            .arg("--domain")
            .arg(domain.name())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .context("starting a child aods run")?;
        let stderr = child.stderr.take().context("the child's stderr")?;
        let mut log = match log {
            Some(path) => {
                Some(std::fs::File::create(path).with_context(|| format!("{}", path.display()))?)
            }
            None => None,
        };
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
                let at_ns = now_ns();
                for &byte in chunk {
                    if byte == b'\r' || byte == b'\n' {
                        let text = String::from_utf8_lossy(&line).trim().to_string();
                        line.clear();
                        if text.is_empty() {
                            continue;
                        }
                        if let Some(log) = log.as_mut() {
                            let _ = std::io::Write::write_all(log, format!("{text}\n").as_bytes());
                        }
                        if tx.send(Line { at_ns, text }).is_err() {
                            return;
                        }
                    } else {
                        line.push(byte);
                    }
                }
                reader.consume(n);
            }
        });
        Ok(Self {
            child,
            domain: domain.clone(),
            lines,
        })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}

/// One observation of the bus, stamped on arrival.
#[derive(Debug, Clone, Copy)]
pub enum Seen {
    Truth {
        t_valid_ns: i64,
        q_wxyz: [f64; 4],
        r_eci_m: [f64; 3],
    },
    Attitude {
        at_ns: i64,
        t_valid_ns: i64,
        instance: u64,
        stale: bool,
        measurements_used: u8,
        q_wxyz: [f64; 4],
    },
    Orbit {
        at_ns: i64,
        t_valid_ns: i64,
        instance: u64,
        stale: bool,
        r_eci_m: [f64; 3],
    },
    Health {
        at_ns: i64,
        stage: u8,
        instance: u64,
    },
}

/// The campaign's node in the run's domain, in a thread of its own (a node stays in the
/// thread that made it). It must be gone before the run ends: `aods run` refuses to finish
/// with a live node in its domain, and the services of a dead supervisor retire the domain
/// only once no node is left.
#[derive(Debug)]
pub struct Observer {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<anyhow::Result<()>>>,
    pub seen: Receiver<Seen>,
}

impl Observer {
    /// Opens the node `aods-chaos` in `domain` and starts receiving.
    pub fn start(domain: &Domain) -> anyhow::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, seen) = channel();
        let (opened_tx, opened) = channel();
        let domain = domain.clone();
        let stopping = Arc::clone(&stop);
        let thread = std::thread::spawn(move || observe(&domain, &stopping, &tx, &opened_tx));
        match opened.recv_timeout(Duration::from_secs(10)) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(anyhow::anyhow!("observer node: {e}"));
            }
            Err(_) => anyhow::bail!("the observer node did not open within 10 s"),
        }
        Ok(Self {
            stop,
            thread: Some(thread),
            seen,
        })
    }

    /// Closes the node and waits for the thread.
    pub fn stop(&mut self) -> anyhow::Result<()> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take() {
            Some(thread) => thread
                .join()
                .map_err(|_| anyhow::anyhow!("the observer thread panicked"))?,
            None => Ok(()),
        }
    }
}

impl Drop for Observer {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

fn observe(
    domain: &Domain,
    stop: &AtomicBool,
    tx: &Sender<Seen>,
    opened: &Sender<Result<(), String>>,
) -> anyhow::Result<()> {
    let ports = (|| -> Result<_, bus::BusError> {
        let bus = Bus::open("aods-chaos", domain)?;
        let truth: Subscriber<Truth> = bus.subscriber()?;
        let attitude: Subscriber<AttitudeEstimate> = bus.subscriber()?;
        let orbit: Subscriber<OrbitEstimate> = bus.subscriber()?;
        let health: Subscriber<Health> = bus.subscriber()?;
        Ok((bus, truth, attitude, orbit, health))
    })();
    let (bus, truth, attitude, orbit, health) = match ports {
        Ok(p) => {
            let _ = opened.send(Ok(()));
            p
        }
        Err(e) => {
            let _ = opened.send(Err(e.to_string()));
            return Err(e.into());
        }
    };
    while !stop.load(Ordering::SeqCst) {
        let at_ns = now_ns();
        truth.drain(|r| {
            let _ = tx.send(Seen::Truth {
                t_valid_ns: r.header.t_valid_ns,
                q_wxyz: r.payload.q_body_from_eci_wxyz,
                r_eci_m: r.payload.r_eci_m,
            });
        })?;
        attitude.drain(|r| {
            let _ = tx.send(Seen::Attitude {
                at_ns,
                t_valid_ns: r.header.t_valid_ns,
                instance: r.header.producer_instance_id,
                stale: r.payload.stale != 0,
                measurements_used: r.payload.measurements_used,
                q_wxyz: r.payload.q_body_from_eci_wxyz,
            });
        })?;
        orbit.drain(|r| {
            let _ = tx.send(Seen::Orbit {
                at_ns,
                t_valid_ns: r.header.t_valid_ns,
                instance: r.header.producer_instance_id,
                stale: r.payload.stale != 0,
                r_eci_m: r.payload.r_eci_m,
            });
        })?;
        health.drain(|r| {
            let _ = tx.send(Seen::Health {
                at_ns,
                stage: r.payload.stage,
                instance: r.header.producer_instance_id,
            });
        })?;
        std::thread::sleep(OBSERVER_PERIOD);
    }
    drop((truth, attitude, orbit, health));
    drop(bus);
    Ok(())
}

/// Processes whose command line holds `needle` (e.g. `--domain\0NAME\0`), this one excluded.
pub fn processes_mentioning(needle: &str) -> Vec<u32> {
    let me = std::process::id();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()))
        .filter(|pid| *pid != me)
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains(needle))
        })
        .collect()
}

/// The processes of `domain`: those started with `--domain NAME` (the child `aods run` and
/// its services).
pub fn domain_processes(domain: &Domain) -> Vec<u32> {
    processes_mentioning(&format!("--domain\0{}\0", domain.name()))
}
