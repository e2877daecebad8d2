//! Sample schedules: sensor sample times as exact multiples of a period from a start epoch.

use astro::time::Epoch;

/// Samples at `start + k * period` for k = 0, 1, 2, ... (computed from k each time, so
/// rounding does not accumulate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicSchedule {
    start: Epoch,
    period_s: f64,
    k: u64,
}

impl PeriodicSchedule {
    /// First sample at `start`, then every `period_s` seconds.
    pub fn new(start: Epoch, period_s: f64) -> Self {
        Self {
            start,
            period_s,
            k: 0,
        }
    }

    /// The time of the next sample.
    pub fn next(&self) -> Epoch {
        self.start.plus_seconds(self.k as f64 * self.period_s)
    }

    /// Marks the next sample as taken.
    pub fn advance(&mut self) {
        self.k += 1;
    }

    /// How many samples (not yet taken) fall at or before `t`.
    pub fn count_due_by(&self, t: Epoch) -> u64 {
        let at = |k: u64| self.start.plus_seconds(k as f64 * self.period_s);
        if at(self.k) > t {
            return 0;
        }
        // The estimate from the elapsed time, corrected for the ns rounding of sample times.
        let mut last = (t.seconds_since(self.start) / self.period_s)
            .floor()
            .max(0.0) as u64;
        last = last.max(self.k);
        while at(last + 1) <= t {
            last += 1;
        }
        while last > self.k && at(last) > t {
            last -= 1;
        }
        last - self.k + 1
    }
}
