//! Flight timing (docs/design.md "Flight timing"): in real time, sensor acquisition runs its
//! own cycle schedule on `CLOCK_MONOTONIC` and its frames drive every stage behind it; the
//! device emulator, when there is one, steps its world on the same grid and never paces
//! flight code.
//!
//! - [`CycleGrid`]: the cycle grid, `anchor + k * period` on `CLOCK_MONOTONIC`, and the cycle
//!   index of an instant (pure arithmetic).
//! - [`CycleTimer`]: a Linux `timerfd` armed on that grid with absolute deadlines
//!   (`TFD_TIMER_ABSTIME`: the kernel fires at each deadline, whatever the process did before;
//!   no drift), attached to the run loop's WaitSet like any other input.
//! - [`ObcClock`]: the OBC's TAI clock, one TAI time per cycle, set by ground (the run's time
//!   anchor) or from the system clock, and corrected from GPS time (pure; docs/design.md
//!   "Time on the OBC").

use crate::BusError;
use iceoryx2_bb_posix::file_descriptor::{FileDescriptor, FileDescriptorBased};
use iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing;
use std::time::Duration;

/// The cycle grid: cycle `k` is due at `anchor_ns + k * period_ns` (`CLOCK_MONOTONIC`, ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleGrid {
    /// `CLOCK_MONOTONIC` instant of cycle 0, ns.
    pub anchor_ns: i64,
    /// Wall time between cycles, ns (> 0).
    pub period_ns: i64,
}

impl CycleGrid {
    /// A grid of `period` (at least 1 ns) from `anchor_ns`.
    pub fn new(anchor_ns: i64, period: Duration) -> CycleGrid {
        CycleGrid {
            anchor_ns,
            period_ns: i64::try_from(period.as_nanos()).unwrap_or(i64::MAX).max(1),
        }
    }

    /// The deadline of cycle `k`, ns.
    pub fn deadline_ns(&self, k: u64) -> i64 {
        let k = i64::try_from(k).unwrap_or(i64::MAX);
        self.anchor_ns
            .saturating_add(k.saturating_mul(self.period_ns))
    }

    /// The last cycle due at `mono_ns` (`None` before cycle 0).
    pub fn due_at(&self, mono_ns: i64) -> Option<u64> {
        let since = mono_ns.checked_sub(self.anchor_ns).filter(|d| *d >= 0)?;
        u64::try_from(since / self.period_ns).ok()
    }

    /// The first cycle due at or after `mono_ns` (0 before the anchor).
    pub fn first_at_or_after(&self, mono_ns: i64) -> u64 {
        match self.due_at(mono_ns) {
            Some(k) if self.deadline_ns(k) == mono_ns => k,
            Some(k) => k + 1,
            None => 0,
        }
    }
}

/// A `timerfd` on `CLOCK_MONOTONIC` firing at every deadline of a [`CycleGrid`] from a given
/// cycle on. Readable (for the WaitSet) while an expiration is pending.
#[derive(Debug)]
pub struct CycleTimer {
    fd: FileDescriptor,
    raw: i32,
    grid: CycleGrid,
}

fn timespec(ns: i64) -> libc::timespec {
    libc::timespec {
        tv_sec: ns.div_euclid(1_000_000_000) as libc::time_t,
        tv_nsec: ns.rem_euclid(1_000_000_000) as libc::c_long,
    }
}

impl CycleTimer {
    /// Arms a timer whose first expiration is the deadline of cycle `first` of `grid` and then
    /// every period (absolute deadlines: `TFD_TIMER_ABSTIME`).
    pub fn arm(grid: CycleGrid, first: u64) -> Result<CycleTimer, BusError> {
        let failed =
            |what: &str| BusError::Clock(format!("{what}: {}", std::io::Error::last_os_error()));
        // SAFETY: timerfd_create takes no pointers; the result is checked below.
        #[allow(unsafe_code)]
        let raw = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_NONBLOCK | libc::TFD_CLOEXEC,
            )
        };
        if raw < 0 {
            return Err(failed("timerfd_create"));
        }
        let fd = FileDescriptor::new(raw).ok_or_else(|| failed("timerfd descriptor"))?;
        let spec = libc::itimerspec {
            it_interval: timespec(grid.period_ns),
            it_value: timespec(grid.deadline_ns(first).max(1)),
        };
        // SAFETY: `raw` is the timerfd just created and owned by `fd`; `spec` lives across
        // the call and the old value is not asked for (null).
        #[allow(unsafe_code)]
        let set = unsafe {
            libc::timerfd_settime(raw, libc::TFD_TIMER_ABSTIME, &spec, std::ptr::null_mut())
        };
        if set < 0 {
            return Err(failed("timerfd_settime"));
        }
        Ok(CycleTimer { fd, raw, grid })
    }

    /// The grid it fires on.
    pub fn grid(&self) -> CycleGrid {
        self.grid
    }

    /// Expirations since the last call (0 if none is pending); never blocks.
    pub fn take_expirations(&self) -> u64 {
        let mut count: u64 = 0;
        // SAFETY: reads at most 8 bytes into `count`, a live u64; the descriptor is the
        // non-blocking timerfd `self.raw`, owned (and closed) by `self.fd`.
        #[allow(unsafe_code)]
        let n = unsafe {
            libc::read(
                self.raw,
                (&raw mut count).cast::<libc::c_void>(),
                std::mem::size_of::<u64>(),
            )
        };
        if n == 8 { count } else { 0 }
    }
}

impl FileDescriptorBased for CycleTimer {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for CycleTimer {}

/// Where the OBC's TAI time came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeSource {
    /// Set by ground before the run: the run's time anchor (`--time-anchor-ns`).
    Ground,
    /// The system clock (`CLOCK_REALTIME`, UTC) converted to TAI with the leap-second table,
    /// read once at start: an RTC or NTP on a real OBC.
    SystemClock,
    /// Corrected from a GPS fix's time.
    Gps,
}

/// Two consecutive fixes must agree on a correction, so a single bad time tag cannot move the
/// clock.
const CONFIRMATIONS: u8 = 2;

/// The OBC's TAI clock, one time per flight cycle: cycle `k` is at
/// `base_tai_ns + (k - base_cycle) * step_ns`, so every cycle time lies on the step grid.
///
/// GPS time checks it at cycle resolution (a fix is attributed to the cycle it is read in, its
/// own or, arriving late, the next; there is no PPS line): a fix whose time is half a step or
/// more after its cycle's, or a step and a half or more before it, confirmed by the next fix,
/// corrects the clock by the whole number of steps between them.
/// A clock behind is stepped forward (the stages behind see a longer step and propagate over
/// it); a clock ahead is held, its next cycles publishing nothing, until GPS time has caught
/// up: the OBC's time never runs backwards, so no input guard downstream refuses a sample as
/// "time backwards" after a correction. A time read from the system clock is not known until
/// a fix confirms it (within that resolution) or sets it (two fixes agreeing, either way: nothing
/// was time-tagged before).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObcClock {
    base_tai_ns: i64,
    base_cycle: u64,
    step_ns: i64,
    held_until: u64,
    source: TimeSource,
    known: bool,
    corrections: u64,
    last_offset_ns: i64,
    pending: Option<(i64, u8)>,
}

impl ObcClock {
    /// A clock at `tai_ns` at cycle `cycle`, stepping `step_ns` (> 0) per cycle.
    pub fn new(tai_ns: i64, cycle: u64, step_ns: i64, source: TimeSource) -> ObcClock {
        ObcClock {
            base_tai_ns: tai_ns,
            base_cycle: cycle,
            step_ns: step_ns.max(1),
            held_until: 0,
            source,
            known: source != TimeSource::SystemClock,
            corrections: 0,
            last_offset_ns: 0,
            pending: None,
        }
    }

    /// The TAI time of cycle `k`, ns; `None` while the clock is held after a backward
    /// correction (the cycle publishes nothing).
    pub fn time_of(&self, k: u64) -> Option<i64> {
        if k < self.held_until {
            return None;
        }
        let steps = i64::try_from(k).ok()? - i64::try_from(self.base_cycle).ok()?;
        Some(self.base_tai_ns + steps * self.step_ns)
    }

    /// Where the time came from.
    pub fn source(&self) -> TimeSource {
        self.source
    }

    /// Whether the time is known: set by ground, or confirmed by GPS time. A time read from
    /// the system clock is not (an RTC can be anything after a long power-off) until GPS
    /// confirms or sets it; until then acquisition time-tags nothing.
    pub fn is_known(&self) -> bool {
        self.known
    }

    /// Corrections made since start.
    pub fn corrections(&self) -> u64 {
        self.corrections
    }

    /// GPS time minus the clock at the last fix, ns (0 before the first).
    pub fn last_offset_ns(&self) -> i64 {
        self.last_offset_ns
    }

    /// Checks the clock against a GPS fix read in cycle `k` and valid at `gps_tai_ns`;
    /// returns the correction applied, ns (0 when none).
    pub fn observe_gps(&mut self, k: u64, gps_tai_ns: i64) -> i64 {
        let Some(t) = self.time_of(k) else {
            return 0;
        };
        let offset = gps_tai_ns - t;
        self.last_offset_ns = offset;
        // Whole steps, rounded to nearest: the resolution the clock can be checked at.
        let steps = (offset as f64 / self.step_ns as f64).round() as i64;
        // A fix is read in its own cycle or, when its sentence or sample arrives after the
        // cycle's deadline (a loaded machine, a slow line), in the next one: its time may then
        // be a step behind the cycle's. Within that resolution the clock is right.
        if steps == 0 || steps == -1 {
            // An independent clock agreeing with GPS time confirms it.
            self.known = true;
            self.pending = None;
            return 0;
        }
        let seen = match self.pending {
            Some((s, n)) if s == steps => n + 1,
            _ => 1,
        };
        if seen < CONFIRMATIONS {
            self.pending = Some((steps, seen));
            return 0;
        }
        self.pending = None;
        self.corrections += 1;
        self.source = TimeSource::Gps;
        let correction = steps * self.step_ns;
        if !self.known {
            // The first time-set: nothing was time-tagged before it, so it may go either way.
            self.known = true;
            self.base_tai_ns = t + correction;
            self.base_cycle = k;
        } else if steps > 0 {
            // Behind: the next cycle is `steps` later than it would have been.
            self.base_tai_ns = t + correction;
            self.base_cycle = k;
        } else {
            // Ahead: cycle k's time is reached again only `-steps` cycles later; hold until
            // then. The time of cycle k + 1 + held is t + step (never earlier than t).
            let held = steps.unsigned_abs();
            self.base_tai_ns = t + self.step_ns;
            self.base_cycle = k + 1 + held;
            self.held_until = k + 1 + held;
        }
        correction
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    #[test]
    fn the_grid_names_the_cycle_of_an_instant() {
        let g = CycleGrid::new(1_000, Duration::from_nanos(100));
        assert_eq!(g.due_at(999), None);
        assert_eq!(g.due_at(1_000), Some(0));
        assert_eq!(g.due_at(1_099), Some(0));
        assert_eq!(g.due_at(1_100), Some(1));
        assert_eq!(g.first_at_or_after(0), 0);
        assert_eq!(g.first_at_or_after(1_000), 0);
        assert_eq!(g.first_at_or_after(1_001), 1);
        assert_eq!(g.deadline_ns(3), 1_300);
    }

    #[test]
    fn the_timer_fires_on_absolute_deadlines_and_counts_missed_ones() {
        let now = crate::monotonic_ns();
        let grid = CycleGrid::new(now, Duration::from_millis(5));
        let timer = CycleTimer::arm(grid, 1).expect("timerfd");
        assert_eq!(timer.take_expirations(), 0, "nothing due yet");
        // Sleep past about three deadlines: one read reports every one passed (cycles 1 to
        // the cycle due at the read), however late the sleep returned.
        std::thread::sleep(Duration::from_millis(18));
        let before = grid.due_at(crate::monotonic_ns()).expect("past the anchor");
        let n = timer.take_expirations();
        let after = grid.due_at(crate::monotonic_ns()).expect("past the anchor");
        assert!(before >= 3, "{before}");
        assert!(
            (before..=after).contains(&n),
            "{n} expirations, {before}..={after} due"
        );
    }

    #[test]
    fn the_clock_gives_one_time_per_cycle_on_the_step_grid() {
        let c = ObcClock::new(100 * S, 10, S, TimeSource::Ground);
        assert_eq!(c.time_of(10), Some(100 * S));
        assert_eq!(c.time_of(13), Some(103 * S));
        assert_eq!(c.time_of(9), Some(99 * S));
    }

    #[test]
    fn gps_within_half_a_step_leaves_the_clock_alone() {
        let mut c = ObcClock::new(0, 0, S, TimeSource::Ground);
        for k in 0..5 {
            assert_eq!(c.observe_gps(k, k as i64 * S + 400_000_000), 0);
        }
        assert_eq!(c.corrections(), 0);
        assert_eq!(c.last_offset_ns(), 400_000_000);
        assert_eq!(c.source(), TimeSource::Ground);
    }

    #[test]
    fn a_clock_behind_gps_steps_forward_once_two_fixes_agree() {
        // The clock is 5 s behind GPS time.
        let mut c = ObcClock::new(0, 0, S, TimeSource::Ground);
        assert_eq!(c.observe_gps(3, 8 * S), 0, "one fix is not enough");
        assert_eq!(c.observe_gps(4, 9 * S), 5 * S);
        assert_eq!(c.time_of(4), Some(9 * S));
        assert_eq!(c.time_of(5), Some(10 * S));
        assert_eq!(c.corrections(), 1);
        assert_eq!(c.source(), TimeSource::Gps);
        assert_eq!(c.observe_gps(5, 10 * S), 0);
    }

    #[test]
    fn fixes_read_a_cycle_late_leave_the_clock_alone() {
        let mut c = ObcClock::new(0, 0, S, TimeSource::Ground);
        // Each fix of cycle k read in cycle k + 1 (its sentence came after the deadline).
        for k in 1..6 {
            assert_eq!(c.observe_gps(k, (k as i64 - 1) * S), 0);
        }
        assert_eq!(c.corrections(), 0);
        assert_eq!(c.last_offset_ns(), -S);
        // Two steps ahead is beyond that: corrected.
        assert_eq!(c.observe_gps(6, 4 * S), 0);
        assert_eq!(c.observe_gps(7, 5 * S), -2 * S);
    }

    #[test]
    fn one_bad_time_tag_does_not_move_the_clock() {
        let mut c = ObcClock::new(0, 0, S, TimeSource::Ground);
        assert_eq!(c.observe_gps(3, 900 * S), 0);
        assert_eq!(c.observe_gps(4, 4 * S), 0);
        assert_eq!(c.observe_gps(5, 905 * S), 0, "not two in a row");
        assert_eq!(c.corrections(), 0);
    }

    #[test]
    fn a_clock_ahead_of_gps_holds_and_never_runs_backwards() {
        // The clock is 3 s ahead of GPS time.
        let mut c = ObcClock::new(3 * S, 0, S, TimeSource::Ground);
        assert_eq!(c.observe_gps(0, 0), 0);
        assert_eq!(c.observe_gps(1, S), -3 * S);
        // Cycle 1 was at 4 s; cycles 2, 3, 4 are held; cycle 5 is at 5 s = GPS time.
        let times: Vec<Option<i64>> = (2..=6).map(|k| c.time_of(k)).collect();
        assert_eq!(times, vec![None, None, None, Some(5 * S), Some(6 * S)]);
        assert_eq!(c.observe_gps(5, 5 * S), 0);
    }

    #[test]
    fn a_system_clock_time_is_unknown_until_gps_sets_it_either_way() {
        // An RTC 200 days ahead of GPS time.
        let mut c = ObcClock::new(200 * 86_400 * S, 0, S, TimeSource::SystemClock);
        assert!(!c.is_known());
        assert_eq!(c.observe_gps(4, 4 * S), 0);
        assert!(!c.is_known(), "one fix is not enough");
        assert_eq!(c.observe_gps(5, 5 * S), -200 * 86_400 * S);
        assert!(c.is_known());
        // Set, not held: nothing was tagged before.
        assert_eq!(c.time_of(6), Some(6 * S));
        // A system clock that agrees with GPS time is known at the first fix.
        let mut right = ObcClock::new(0, 0, S, TimeSource::SystemClock);
        assert_eq!(right.observe_gps(3, 3 * S + 200_000_000), 0);
        assert!(right.is_known());
        assert_eq!(right.corrections(), 0);
    }
}
