//! The event-driven run loop of a service: a WaitSet on the wake-up listeners of its inputs,
//! an optional periodic tick on absolute deadlines, and clean exit on SIGTERM or SIGINT.

use crate::BusError;
use crate::node::{WakeSource, is_notifier_dead};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::cell::Cell;
use std::time::{Duration, Instant};

/// Why the handler is called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// At least one input was notified (or the loop just started): drain the inputs.
    Inputs,
    /// The periodic tick fired; `missed` ticks were skipped because the process fell behind
    /// (a rate-group slip, reported instead of catching up in a burst).
    Tick {
        /// Tick deadlines that passed without being served.
        missed: u64,
    },
    /// An input stayed silent past its topic's deadline (real-time mode): its producer hangs.
    /// Reported once per silence, from the input's first notification on.
    MissedDeadline {
        /// Service name of the silent topic.
        service: &'static str,
    },
    /// An input reported by [`Wake::MissedDeadline`] was notified again.
    Resumed {
        /// Service name of the topic.
        service: &'static str,
        /// How long it had been silent.
        silent_for: Duration,
    },
    /// The producer of an input died (iceoryx2's notifier-dead event after a clean-up).
    ProducerDied {
        /// Service name of the topic.
        service: &'static str,
    },
    /// The cycle timer ([`crate::flight::CycleTimer`]) fired `expirations` times since the
    /// last call (more than once: deadlines passed while the process was busy or stopped).
    Cycle {
        /// Timer expirations read.
        expirations: u64,
    },
}

/// What the handler wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep running.
    Continue,
    /// Leave the loop.
    Stop,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopExit {
    /// SIGTERM or SIGINT was received (any other signal, and a stop and resume, is not an
    /// exit).
    Signal,
    /// The handler returned [`Flow::Stop`].
    Stopped,
    /// The supervisor named by `--supervisor-pid` died ([`crate::supervision`]).
    SupervisorGone,
}

/// Periodic deadlines on an absolute time grid `start + k * period`: a late wake-up does not
/// shift later ticks (no drift); deadlines passed while busy are counted, not replayed.
#[derive(Debug, Clone, Copy)]
pub struct TickGrid {
    period: Duration,
    next: Instant,
}

impl TickGrid {
    /// A grid whose first tick is at `start + period`; `period` must be non-zero.
    pub fn new(start: Instant, period: Duration) -> TickGrid {
        TickGrid {
            period: period.max(Duration::from_nanos(1)),
            next: start + period,
        }
    }

    /// Time left until the next tick (zero if due).
    pub fn until_next(&self, now: Instant) -> Duration {
        self.next.saturating_duration_since(now)
    }

    /// If a tick is due at `now`: advances to the first deadline after `now` and returns how
    /// many deadlines were skipped (0 when on time).
    pub fn poll(&mut self, now: Instant) -> Option<u64> {
        if now < self.next {
            return None;
        }
        let behind = now.duration_since(self.next);
        let skipped = (behind.as_nanos() / self.period.as_nanos()) as u64;
        self.next += self.period * u32::try_from(skipped + 1).unwrap_or(u32::MAX);
        Some(skipped)
    }
}

/// Longest the loop sleeps without sweeping its listeners (see [`run`]). A lost wake-up costs
/// at most this much; the sweep is one atomic exchange and one non-blocking `recv` per input.
pub const SWEEP_PERIOD: Duration = Duration::from_millis(20);

/// Counters of one run loop, readable while it runs (the health report carries them).
#[derive(Debug, Default)]
pub struct LoopStats {
    swept: Cell<u64>,
}

impl LoopStats {
    /// Notifications the WaitSet did not report and the loop's sweep found (lost wake-ups,
    /// and notifications that arrived between the WaitSet's return and the sweep).
    pub fn swept_notifications(&self) -> u64 {
        self.swept.get()
    }
}

/// Runs the loop until a signal or [`Flow::Stop`]. `handler` is called with
/// [`Wake::Inputs`] once at start (to drain samples queued before the loop began) and after
/// every notification; with [`Wake::Tick`] on `tick_period`'s absolute grid; with
/// [`Wake::MissedDeadline`] when an input with a deadline falls silent and [`Wake::Resumed`]
/// when it speaks again. `deadline_speed` is the real-time mode's speed: a topic's deadline
/// (simulated time, `Qos::deadline_ns`) is watched on the wall clock divided by it (at least
/// `MIN_WALL_DEADLINE`); `None` (lockstep) watches none. Only a sample's notification
/// counts as the input speaking, not its producer's death. Errors from the handler end the
/// loop and are returned.
///
/// The loop measures each silence itself, from the last notification it found for the input
/// (reported by the WaitSet or found by the sweep below). iceoryx2's own WaitSet deadline is
/// restarted only when the WaitSet reports the attachment, so a notification found by the
/// sweep left it running and it fired while samples flowed (measured before: 68 false alarms
/// on `raw/star_tracker` in a 290 s run at 1 Hz), and it fired again every period of a
/// silence.
///
/// Every wake-up, and at least every [`SWEEP_PERIOD`], the loop also empties the listener of
/// every input, not only of those the WaitSet reported. iceoryx2 0.10 coalesces notifications
/// (`iceoryx2-cal` `event/common.rs`): a notifier that finds the listener `NOTIFIED` sends no
/// datagram, and a listener that drains while a notifier moves it from `PENDING` to `NOTIFIED`
/// is left `NOTIFIED` with an empty socket, so the WaitSet never reports it again. Emptying the
/// listener resets that state; without the sweep a consumer went deaf to the lockstep markers
/// and `aods run` stalled (measured: a 3-orbit run stuck after 13 875 steps). Found
/// notifications are counted in `stats`.
pub fn run<E: From<BusError>>(
    inputs: &[&dyn WakeSource],
    tick_period: Option<Duration>,
    deadline_speed: Option<f64>,
    stats: &LoopStats,
    handler: impl FnMut(Wake) -> Result<Flow, E>,
) -> Result<LoopExit, E> {
    run_timed(inputs, None, tick_period, deadline_speed, stats, handler)
}

/// As [`run`], with a cycle timer attached to the WaitSet: the handler is called with
/// [`Wake::Cycle`] when it fires (after the inputs of the same wake-up were handled).
pub fn run_timed<E: From<BusError>>(
    inputs: &[&dyn WakeSource],
    timer: Option<&crate::flight::CycleTimer>,
    tick_period: Option<Duration>,
    deadline_speed: Option<f64>,
    stats: &LoopStats,
    mut handler: impl FnMut(Wake) -> Result<Flow, E>,
) -> Result<LoopExit, E> {
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(BusError::WaitSetCreate)?;
    let mut guards = Vec::with_capacity(inputs.len());
    for input in inputs {
        let guard = waitset
            .attach_notification(input.listener())
            .map_err(|source| BusError::WaitSetAttach {
                what: input.topic().name,
                source,
            })?;
        guards.push(guard);
    }
    let mut silences: Vec<Silence> = inputs
        .iter()
        .map(|input| {
            let deadline_s = Duration::from_nanos(input.topic().qos.deadline_ns).as_secs_f64();
            Silence::new(
                deadline_speed
                    .filter(|_| deadline_s > 0.0)
                    .map(|speed| wall_deadline(deadline_s, speed)),
            )
        })
        .collect();
    let _timer_guard = match timer {
        Some(t) => {
            Some(
                waitset
                    .attach_notification(t)
                    .map_err(|source| BusError::WaitSetAttach {
                        what: "cycle timer",
                        source,
                    })?,
            )
        }
        None => None,
    };
    // A WaitSet needs at least one attachment; a loop with only a tick (e.g. the simulator in
    // real time) gets it from an interval far longer than any run.
    let _keepalive = if guards.is_empty() && timer.is_none() {
        Some(
            waitset
                .attach_interval(Duration::from_secs(3600))
                .map_err(|source| BusError::WaitSetAttach {
                    what: "interval",
                    source,
                })?,
        )
    } else {
        None
    };
    let mut grid = tick_period.map(|p| TickGrid::new(Instant::now(), p));
    if handler(Wake::Inputs)? == Flow::Stop {
        return Ok(LoopExit::Stopped);
    }
    let mut reported = vec![false; inputs.len()];
    loop {
        let timeout = grid.as_ref().map_or(SWEEP_PERIOD, |g| {
            g.until_next(Instant::now()).min(SWEEP_PERIOD)
        });
        reported.fill(false);
        let result = waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    for (i, guard) in guards.iter().enumerate() {
                        reported[i] |= id.has_event_from(guard);
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map_err(BusError::WaitSetRun)?;
        // `Interrupt` is any EINTR of the wait, not only SIGINT: a process stopped (SIGSTOP,
        // a debugger) and resumed gets one (signal(7), "interruption of system calls ... by
        // stop signals"). A SIGINT or SIGTERM makes the next wait return `TerminationRequest`.
        if result == WaitSetRunResult::TerminationRequest {
            return Ok(LoopExit::Signal);
        }
        if crate::supervision::supervisor_gone() {
            tracing::warn!("the supervisor died; leaving the run loop");
            return Ok(LoopExit::SupervisorGone);
        }
        let mut any_notified = false;
        for (i, input) in inputs.iter().enumerate() {
            let service = input.topic().name;
            let mut found = false;
            let mut died = false;
            let mut heard = false;
            // Consume every pending notification (or the WaitSet wakes again at once).
            let consumed = input.listener().try_wait(|event| {
                found = true;
                let dead = is_notifier_dead(event.id);
                died |= dead;
                heard |= !dead;
            });
            if let Err(e) = consumed {
                tracing::warn!(service, error = ?e, "listener try_wait failed");
            }
            if found && !reported[i] {
                stats.swept.set(stats.swept.get() + 1);
                tracing::debug!(service, "notification found by the sweep");
            }
            any_notified |= found || reported[i];
            if died && handler(Wake::ProducerDied { service })? == Flow::Stop {
                return Ok(LoopExit::Stopped);
            }
            // Only a sample's notification is heard: a producer's death is not its voice.
            let wake = match silences[i].observe(heard, Instant::now()) {
                Some(SilenceChange::Began) => Some(Wake::MissedDeadline { service }),
                Some(SilenceChange::Ended { silent_for }) => Some(Wake::Resumed {
                    service,
                    silent_for,
                }),
                None => None,
            };
            if let Some(wake) = wake
                && handler(wake)? == Flow::Stop
            {
                return Ok(LoopExit::Stopped);
            }
        }
        if any_notified && handler(Wake::Inputs)? == Flow::Stop {
            return Ok(LoopExit::Stopped);
        }
        // Read every wake-up, not only when the WaitSet reported the timer: a pending
        // expiration is never left behind (the read is one non-blocking syscall).
        if let Some(expirations) = timer.map(|t| t.take_expirations()).filter(|n| *n > 0)
            && handler(Wake::Cycle { expirations })? == Flow::Stop
        {
            return Ok(LoopExit::Stopped);
        }
        if let Some(skipped) = grid.as_mut().and_then(|g| g.poll(Instant::now()))
            && handler(Wake::Tick { missed: skipped })? == Flow::Stop
        {
            return Ok(LoopExit::Stopped);
        }
    }
}

/// Shortest wall-clock deadline: a topic's deadline at a high speed would otherwise come
/// within a few sweeps and report a loaded machine's scheduling as a hang.
const MIN_WALL_DEADLINE: Duration = Duration::from_millis(500);

/// The wall-clock deadline of a topic's `deadline_s` (simulated s) at `speed`: at least
/// [`MIN_WALL_DEADLINE`], at most [`Duration::MAX`] (a speed so low that it overflows).
fn wall_deadline(deadline_s: f64, speed: f64) -> Duration {
    Duration::try_from_secs_f64(deadline_s / speed)
        .unwrap_or(Duration::MAX)
        .max(MIN_WALL_DEADLINE)
}

/// The silence watch of one input with a deadline: armed by its first notification, it
/// reports once when the input has been silent for longer than the deadline, and once when it
/// is heard again.
#[derive(Debug, Clone, Copy)]
struct Silence {
    deadline: Option<Duration>,
    last_heard: Option<Instant>,
    reported: bool,
}

/// A change of an input's silence, from [`Silence::observe`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SilenceChange {
    /// Silent past the deadline.
    Began,
    /// Heard again after a reported silence of `silent_for`.
    Ended { silent_for: Duration },
}

impl Silence {
    /// A watch with `deadline`, or none (`None`: never reports).
    fn new(deadline: Option<Duration>) -> Self {
        Self {
            deadline,
            last_heard: None,
            reported: false,
        }
    }

    /// Records whether the input was `heard` (notified) at `now`; returns the change, if any.
    fn observe(&mut self, heard: bool, now: Instant) -> Option<SilenceChange> {
        let deadline = self.deadline?;
        if heard {
            let since = self.last_heard.replace(now);
            let ended = std::mem::take(&mut self.reported);
            return ended.then(|| SilenceChange::Ended {
                silent_for: since.map_or(Duration::ZERO, |t| now.duration_since(t)),
            });
        }
        let silent = self
            .last_heard
            .is_some_and(|t| now.duration_since(t) > deadline);
        (silent && !std::mem::replace(&mut self.reported, true)).then_some(SilenceChange::Began)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_grid_keeps_absolute_deadlines_and_counts_slips() {
        let t0 = Instant::now();
        let period = Duration::from_millis(10);
        let mut grid = TickGrid::new(t0, period);
        assert_eq!(grid.poll(t0 + Duration::from_millis(9)), None);
        // Served 3 ms late: the next deadline is still t0 + 20 ms, not t0 + 23 ms.
        assert_eq!(grid.poll(t0 + Duration::from_millis(13)), Some(0));
        assert_eq!(
            grid.until_next(t0 + Duration::from_millis(13)),
            Duration::from_millis(7)
        );
        // 35 ms late: deadlines at 20, 30, 40, 50 passed; served once, 3 counted as missed.
        assert_eq!(grid.poll(t0 + Duration::from_millis(55)), Some(3));
        assert_eq!(
            grid.until_next(t0 + Duration::from_millis(55)),
            Duration::from_millis(5)
        );
    }

    #[test]
    fn wall_deadline_scales_with_the_speed_within_bounds() {
        assert_eq!(wall_deadline(2.0, 1.0), Duration::from_secs(2));
        assert_eq!(wall_deadline(2.0, 0.5), Duration::from_secs(4));
        assert_eq!(wall_deadline(30.0, 10.0), Duration::from_secs(3));
        assert_eq!(wall_deadline(2.0, 50.0), MIN_WALL_DEADLINE, "40 ms floored");
        assert_eq!(wall_deadline(2.0, 1e-300), Duration::MAX);
    }

    #[test]
    fn silence_is_reported_once_after_the_first_sample_and_its_end_once() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut watch = Silence::new(Some(Duration::from_millis(100)));
        // Not armed before the first notification, however long the wait.
        assert_eq!(watch.observe(false, ms(500)), None);
        assert_eq!(watch.observe(true, ms(600)), None);
        assert_eq!(watch.observe(false, ms(700)), None, "exactly the deadline");
        assert_eq!(watch.observe(false, ms(701)), Some(SilenceChange::Began));
        assert_eq!(watch.observe(false, ms(900)), None, "reported once");
        assert_eq!(
            watch.observe(true, ms(950)),
            Some(SilenceChange::Ended {
                silent_for: Duration::from_millis(350)
            })
        );
        assert_eq!(watch.observe(true, ms(1000)), None);
        assert_eq!(watch.observe(false, ms(1101)), Some(SilenceChange::Began));
        // Without a deadline nothing is ever reported.
        let mut none = Silence::new(None);
        assert_eq!(none.observe(true, ms(0)), None);
        assert_eq!(none.observe(false, ms(10_000)), None);
    }
}
