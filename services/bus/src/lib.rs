//! `bus`: the only crate that touches iceoryx2 and process plumbing (docs/design.md).
//!
//! - [`Domain`], [`Bus`]: the process's node in an isolated iceoryx2 domain (its own file
//!   prefix), created with bounded retry, dead nodes cleaned at start;
//! - [`Publisher`], [`Subscriber`]: typed ports over the topics of `ipc-types`, stamping and
//!   reading the [`ipc_types::SampleHeader`];
//! - [`runloop::run`]: the WaitSet run loop with absolute-deadline ticks, the real-time
//!   silence watch of each input and clean exit on SIGTERM / SIGINT;
//! - [`InputGuard`]: duplicate, time-backwards and non-finite checks on every input;
//! - [`LockstepGate`]: the deterministic lockstep handshake;
//! - [`ServiceArgs`]: the common command line; [`init_tracing`]; [`process`] helpers.
//!
//! Reference: iceoryx2 0.10 notes, docs/reference.md section 7.
//!
//! # Examples
//!
//! The input guard every receiver applies before a sample touches any state (no running
//! iceoryx2 needed):
//!
//! ```
//! use bus::{InputGuard, Rejection};
//! use ipc_types::{MagVector, SampleHeader};
//!
//! let header = |sequence, t_valid_ns| SampleHeader {
//!     sequence, t_valid_ns, t_published_ns: t_valid_ns, producer_instance_id: 7,
//! };
//! let field = MagVector { b_body_nT: [20_000.0, -3_000.0, 41_000.0] };
//! let now_ns = 5_000; // the receiver's time (the step's, in lockstep)
//! let mut guard = InputGuard::new();
//! assert_eq!(guard.check(&header(0, 1_000), &field, now_ns), Ok(()));
//! assert_eq!(guard.check(&header(0, 2_000), &field, now_ns), Err(Rejection::DuplicateSequence));
//! assert_eq!(guard.check(&header(1, 500), &field, now_ns), Err(Rejection::TimeBackwards));
//! let a_day_ahead = 86_400_000_000_000;
//! assert_eq!(guard.check(&header(2, a_day_ahead), &field, now_ns), Err(Rejection::TimeAhead));
//! let nan = MagVector { b_body_nT: [f64::NAN, 0.0, 0.0] };
//! assert_eq!(guard.check(&header(3, 3_000), &nan, now_ns), Err(Rejection::NonFinite));
//! assert_eq!(guard.check(&header(4, 3_000), &field, now_ns), Ok(()));
//! assert_eq!(guard.counts().accepted, 2);
//! ```

mod args;
pub mod checkpoint;
mod error;
pub mod flight;
mod guard;
mod lockstep;
mod node;
pub mod process;
pub mod realtime;
pub mod runloop;
pub mod stage;
pub mod supervision;
pub mod systemd;

pub use args::{DEFAULT_STAGE_TIMEOUT, Devices, ServiceArgs, Timing};
pub use checkpoint::{Checkpoints, StateReport, StoreError, Stored};
pub use error::BusError;
pub use guard::{GuardCounts, InputGuard, Rejection, Source};
pub use lockstep::{DeclaredAbsent, LockstepGate};
pub use node::{Bus, Domain, Publisher, Received, SHM_NEEDED_BYTES, Subscriber, WakeSource};
pub use runloop::{Flow, LoopExit, Wake};
pub use stage::{DeviceCounts, FlightSchedule, Phase, StageShell, StepReport};

/// Sets up `tracing` for the process: human-readable lines on stderr, filtered by `RUST_LOG`
/// (default `info`), coloured only when stderr is a terminal (plain text for journald, a log
/// file or a supervising `aods run`). iceoryx2's own log reaches the same subscriber through its `tracing`
/// logger feature; its level is set from `IOX2_LOG_LEVEL` (default `Warn`) so its start-up
/// chatter stays out of the run's output. Calling it twice is harmless.
pub fn init_tracing(process_name: &str) {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let installed = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init()
        .is_ok();
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Warn);
    if installed {
        tracing::debug!(process = process_name, "tracing initialised");
    }
}

/// The `main` of every service process: tracing set-up, then `run`; an error is logged
/// with the process name and becomes exit status 1 (systemd logs the failure and restarts it).
pub fn service_main<E: std::fmt::Display>(
    process_name: &str,
    run: impl FnOnce() -> Result<(), E>,
) -> std::process::ExitCode {
    init_tracing(process_name);
    let result = run();
    systemd::stopping();
    // Every port and the node were dropped with `run`'s locals.
    if supervision::clean_up_after_supervisor() {
        tracing::info!("supervisor gone: retired the domain");
    }
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{process_name}: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// `CLOCK_MONOTONIC`, ns: the stamp `t_published_ns` carries in real time, and the clock of
/// every latency and wall-clock difference the system reports (the latency of an estimate is
/// the difference of two such stamps on one machine). Unlike the wall clock
/// (`CLOCK_REALTIME`), it never steps: an NTP correction or a GPS time-set during a run moves
/// neither the stamps nor the figures (tests/tests/clock.rs). Its origin (the boot) means
/// nothing outside this machine.
#[allow(unsafe_code)]
pub fn monotonic_ns() -> i64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `clock_gettime` writes one `timespec` into the valid, exclusively borrowed `ts`;
    // CLOCK_MONOTONIC exists on every Linux, so it cannot fail (EINVAL/EFAULT are excluded).
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC)");
    ts.tv_sec
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec)
}

/// Watches the wall clock for steps: the offset `CLOCK_REALTIME - CLOCK_MONOTONIC` moves only
/// when the wall clock is set (a slewing NTP moves it by parts per million, microseconds per
/// health period). Checked at every health report.
#[derive(Debug, Clone)]
pub struct WallClockWatch {
    offset_ns: i64,
    steps: u64,
}

impl WallClockWatch {
    /// A change of the offset larger than this between two checks is a step: far above the
    /// few microseconds between the two clock reads and an NTP slew, far below a time-set.
    pub const STEP_THRESHOLD_NS: i64 = 10_000_000;

    /// Starts watching from the clocks' offset now.
    pub fn new() -> WallClockWatch {
        WallClockWatch {
            offset_ns: Self::offset_now(),
            steps: 0,
        }
    }

    fn offset_now() -> i64 {
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        wall.saturating_sub(monotonic_ns())
    }

    /// The step since the last check, ns, if the offset moved by more than
    /// [`WallClockWatch::STEP_THRESHOLD_NS`] (then counted).
    pub fn check(&mut self) -> Option<i64> {
        self.observe(Self::offset_now())
    }

    fn observe(&mut self, offset_ns: i64) -> Option<i64> {
        let step = offset_ns.saturating_sub(self.offset_ns);
        self.offset_ns = offset_ns;
        (step.saturating_abs() > Self::STEP_THRESHOLD_NS).then(|| {
            self.steps += 1;
            step
        })
    }

    /// Steps seen since start.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

impl Default for WallClockWatch {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_of_the_wall_clock_is_seen_and_a_slew_is_not() {
        let mut watch = WallClockWatch::new();
        let base = watch.offset_ns;
        assert_eq!(watch.observe(base + 2_000), None, "a 2 us slew");
        assert_eq!(
            watch.observe(base - 3_600_000_000_000),
            Some(-3_600_000_002_000)
        );
        assert_eq!(
            watch.observe(base - 3_600_000_000_000),
            None,
            "no further step"
        );
        assert_eq!(
            watch.observe(base + 86_400_000_000_000),
            Some(90_000_000_000_000)
        );
        assert_eq!(watch.steps(), 2);
        // On a machine whose clock nobody sets, two checks 10 ms apart see no step.
        let mut live = WallClockWatch::new();
        std::thread::sleep(std::time::Duration::from_millis(10));
        assert_eq!(live.check(), None);
    }

    #[test]
    fn the_monotonic_clock_agrees_with_std_instant_and_never_goes_back() {
        let (a, start) = (monotonic_ns(), std::time::Instant::now());
        std::thread::sleep(std::time::Duration::from_millis(20));
        let (b, elapsed) = (monotonic_ns(), start.elapsed());
        assert!(a > 0 && b >= a);
        // std's Instant is CLOCK_MONOTONIC on Linux: the two differences agree to the time
        // between the two reads of each pair (well under 5 ms here).
        let diff = (b - a) - i64::try_from(elapsed.as_nanos()).expect("20 ms");
        assert!(diff.abs() < 5_000_000, "{diff} ns");
    }
}
