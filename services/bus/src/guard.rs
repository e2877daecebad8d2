//! Input checks every receiving service applies to every sample before it touches any state
//! (docs/design.md "bad input is rejected and counted, never propagated into the state").

use ipc_types::{AllFinite, SampleHeader};

/// Why a sample was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// A floating-point field is NaN or infinite.
    NonFinite,
    /// The sequence number repeats or goes backwards for the same producer instance.
    DuplicateSequence,
    /// The valid time is earlier than that of the last accepted sample.
    TimeBackwards,
    /// The valid time is more than [`InputGuard::MAX_AHEAD_NS`] after the receiver's own time:
    /// a corrupt or mis-set time tag, which would otherwise move the guard's time forward and
    /// make every later genuine sample "time backwards".
    TimeAhead,
}

/// Counters of one [`InputGuard`] since start.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GuardCounts {
    /// Samples accepted.
    pub accepted: u64,
    /// Samples refused as [`Rejection::NonFinite`].
    pub non_finite: u64,
    /// Samples refused as [`Rejection::DuplicateSequence`].
    pub duplicate: u64,
    /// Samples refused as [`Rejection::TimeBackwards`].
    pub time_backwards: u64,
    /// Samples refused as [`Rejection::TimeAhead`].
    pub time_ahead: u64,
    /// Producer restarts seen: a sample from an instance id not seen before (after the first).
    pub restarts: u64,
}

impl GuardCounts {
    /// Element-wise sum, for a service's health total over its inputs.
    pub fn plus(self, other: GuardCounts) -> GuardCounts {
        GuardCounts {
            accepted: self.accepted + other.accepted,
            non_finite: self.non_finite + other.non_finite,
            duplicate: self.duplicate + other.duplicate,
            time_backwards: self.time_backwards + other.time_backwards,
            time_ahead: self.time_ahead + other.time_ahead,
            restarts: self.restarts + other.restarts,
        }
    }
}

/// Producers tracked at once per input: the live one, a restarted one whose predecessor may
/// still have samples queued, and a fault injector or test tool.
const TRACKED_PRODUCERS: usize = 4;

/// Per-input check of the sample header and values, in this order:
/// 1. duplicates and reordering: the sequence number must grow per producer instance;
/// 2. non-finite values;
/// 3. a time tag too far ahead: later than the receiver's own time by more than
///    [`InputGuard::MAX_AHEAD_NS`];
/// 4. time going backwards: earlier than the last accepted sample (equal times are allowed for
///    samples of one epoch); a producer instance none of whose samples was accepted yet (a
///    restart) may start again from an earlier time, so the time reference restarts with its
///    first accepted sample.
///
/// A rejected sample leaves the guard's state unchanged (its time and the producer's sequence
/// number), so one bad sample cannot poison the next: not a time tag far ahead, not a
/// corrupted sequence number.
#[derive(Debug, Clone, Default)]
pub struct InputGuard {
    /// `(producer instance id, sequence number of its last accepted sample)`, most recently
    /// seen first.
    producers: [Option<(u64, Option<u64>)>; TRACKED_PRODUCERS],
    last_t_valid_ns: Option<i64>,
    counts: GuardCounts,
}

impl InputGuard {
    /// How far a sample's valid time may lie after the receiver's own time, ns: one lockstep
    /// step (1 s), which also covers the scheduling jitter between a producer and its consumer
    /// in real time. Samples of a step are never valid after it.
    pub const MAX_AHEAD_NS: i64 = 1_000_000_000;

    /// A guard that has seen nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Moves the producer's entry to the front (inserting it, and evicting the least recently
    /// seen one, if new) and returns the sequence number of its last accepted sample, `None`
    /// for a producer none of whose samples was accepted (whose first accepted sample restarts
    /// the time reference).
    fn producer_entry(&mut self, producer: u64) -> Option<u64> {
        let found = self
            .producers
            .iter()
            .position(|p| p.is_some_and(|(id, _)| id == producer));
        match found {
            Some(i) => {
                self.producers[..=i].rotate_right(1);
                self.producers[0].and_then(|(_, seq)| seq)
            }
            None => {
                if self.producers[0].is_some() {
                    self.counts.restarts += 1;
                }
                self.producers.rotate_right(1);
                self.producers[0] = Some((producer, None));
                None
            }
        }
    }

    /// Checks one sample received at the receiver's time `now_ns` (TAI ns since J2000.0: the
    /// step's time in lockstep, the receiver's clock in real time); on `Ok` the caller may use
    /// it.
    pub fn check<T: AllFinite>(
        &mut self,
        header: &SampleHeader,
        payload: &T,
        now_ns: i64,
    ) -> Result<(), Rejection> {
        let last_sequence = self.producer_entry(header.producer_instance_id);
        if last_sequence.is_some_and(|last| header.sequence <= last) {
            self.counts.duplicate += 1;
            return Err(Rejection::DuplicateSequence);
        }
        // A producer none of whose samples was accepted yet may start from an earlier time.
        let restarting = last_sequence.is_none();
        // A non-finite value is named as such whatever its time tag says.
        if !payload.all_finite() {
            self.counts.non_finite += 1;
            return Err(Rejection::NonFinite);
        }
        if header.t_valid_ns > now_ns.saturating_add(Self::MAX_AHEAD_NS) {
            self.counts.time_ahead += 1;
            return Err(Rejection::TimeAhead);
        }
        if !restarting
            && self
                .last_t_valid_ns
                .is_some_and(|last| header.t_valid_ns < last)
        {
            self.counts.time_backwards += 1;
            return Err(Rejection::TimeBackwards);
        }
        self.producers[0] = Some((header.producer_instance_id, Some(header.sequence)));
        self.last_t_valid_ns = Some(header.t_valid_ns);
        self.counts.accepted += 1;
        Ok(())
    }

    /// Valid time of the last accepted sample, TAI ns since J2000.0.
    pub fn last_accepted_t_valid_ns(&self) -> Option<i64> {
        self.last_t_valid_ns
    }

    /// Counters since start.
    pub fn counts(&self) -> GuardCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::MagVector;

    fn header(producer: u64, sequence: u64, t_valid_ns: i64) -> SampleHeader {
        SampleHeader {
            sequence,
            t_valid_ns,
            t_published_ns: t_valid_ns,
            producer_instance_id: producer,
        }
    }

    /// A receiver time after every sample of the tests that do not test the time ahead.
    const NOW: i64 = 1_000_000;

    const GOOD: MagVector = MagVector {
        b_body_nT: [20_000.0, -3_000.0, 41_000.0],
    };

    #[test]
    fn accepts_an_ordered_stream() {
        let mut guard = InputGuard::new();
        for k in 0..10 {
            assert_eq!(
                guard.check(&header(7, k, 1_000 * k as i64), &GOOD, NOW),
                Ok(())
            );
        }
        assert_eq!(guard.counts().accepted, 10);
        assert_eq!(guard.last_accepted_t_valid_ns(), Some(9_000));
    }

    #[test]
    fn rejects_duplicate_and_reordered_sequence_numbers() {
        let mut guard = InputGuard::new();
        assert!(guard.check(&header(7, 5, 100), &GOOD, NOW).is_ok());
        assert_eq!(
            guard.check(&header(7, 5, 200), &GOOD, NOW),
            Err(Rejection::DuplicateSequence)
        );
        assert_eq!(
            guard.check(&header(7, 4, 300), &GOOD, NOW),
            Err(Rejection::DuplicateSequence)
        );
        assert!(guard.check(&header(7, 6, 300), &GOOD, NOW).is_ok());
        assert_eq!(guard.counts().duplicate, 2);
    }

    #[test]
    fn rejects_time_going_backwards_but_lets_a_restarted_producer_start_earlier() {
        let mut guard = InputGuard::new();
        assert!(guard.check(&header(1, 0, 5_000), &GOOD, NOW).is_ok());
        assert_eq!(
            guard.check(&header(1, 1, 4_999), &GOOD, NOW),
            Err(Rejection::TimeBackwards)
        );
        // A restarted producer (new instance, sequence from 0) starting from an earlier epoch
        // (a restarted simulator at step 0): its first good sample restarts the time.
        let nan = MagVector {
            b_body_nT: [f64::NAN, 0.0, 0.0],
        };
        assert_eq!(
            guard.check(&header(2, 0, 1_000), &nan, NOW),
            Err(Rejection::NonFinite)
        );
        assert!(guard.check(&header(2, 1, 1_000), &GOOD, NOW).is_ok());
        assert!(
            guard.check(&header(2, 2, 1_000), &GOOD, NOW).is_ok(),
            "equal time is allowed"
        );
        // From then on the old instance's late samples are behind the new time.
        assert_eq!(
            guard.check(&header(1, 2, 900), &GOOD, NOW),
            Err(Rejection::TimeBackwards)
        );
        assert_eq!(guard.counts().time_backwards, 2);
        assert_eq!(guard.counts().restarts, 1);
    }

    #[test]
    fn a_sample_dated_in_the_future_is_rejected_and_does_not_silence_the_input() {
        let mut guard = InputGuard::new();
        assert!(guard.check(&header(1, 0, 1_000), &GOOD, 1_000).is_ok());
        // A finite sample a day ahead of the receiver's time: before, it was accepted and
        // every later genuine sample was refused as time backwards.
        let day_ns = 86_400_000_000_000;
        assert_eq!(
            guard.check(&header(1, 1, 1_000 + day_ns), &GOOD, 1_000),
            Err(Rejection::TimeAhead)
        );
        assert_eq!(guard.last_accepted_t_valid_ns(), Some(1_000));
        for k in 2..10 {
            let t = 1_000 + k * 1_000_000_000;
            assert!(
                guard.check(&header(1, k as u64, t), &GOOD, t).is_ok(),
                "sample {k}"
            );
        }
        // Up to one step ahead of the receiver is tolerated, one nanosecond more is not.
        let now = 20_000_000_000;
        assert!(
            guard
                .check(&header(1, 20, now + InputGuard::MAX_AHEAD_NS), &GOOD, now)
                .is_ok()
        );
        assert_eq!(
            guard.check(
                &header(1, 21, now + InputGuard::MAX_AHEAD_NS + 1),
                &GOOD,
                now
            ),
            Err(Rejection::TimeAhead)
        );
        assert_eq!(guard.counts().time_ahead, 2);
        assert_eq!(guard.counts().accepted, 10);
    }

    #[test]
    fn tracks_sequences_per_producer_when_two_interleave() {
        let mut guard = InputGuard::new();
        assert!(guard.check(&header(1, 0, 100), &GOOD, NOW).is_ok());
        assert!(guard.check(&header(2, 0, 100), &GOOD, NOW).is_ok());
        assert!(guard.check(&header(1, 1, 200), &GOOD, NOW).is_ok());
        // Producer 2 repeats its sequence 0 after producer 1 sent in between.
        assert_eq!(
            guard.check(&header(2, 0, 200), &GOOD, NOW),
            Err(Rejection::DuplicateSequence)
        );
        assert!(guard.check(&header(2, 1, 200), &GOOD, NOW).is_ok());
        assert_eq!(
            guard.counts().restarts,
            1,
            "one new instance after the first"
        );
        assert_eq!(guard.counts().duplicate, 1);
    }

    #[test]
    fn rejects_non_finite_values_without_moving_time() {
        let mut guard = InputGuard::new();
        assert!(guard.check(&header(1, 0, 1_000), &GOOD, NOW).is_ok());
        let bad = MagVector {
            b_body_nT: [f64::NAN, 0.0, 0.0],
        };
        assert_eq!(
            guard.check(&header(1, 1, 9_000), &bad, NOW),
            Err(Rejection::NonFinite)
        );
        assert_eq!(guard.last_accepted_t_valid_ns(), Some(1_000));
        // The next good sample with a time between the two is still accepted.
        assert!(guard.check(&header(1, 2, 2_000), &GOOD, NOW).is_ok());
        assert_eq!(guard.counts().non_finite, 1);
        assert_eq!(guard.counts().accepted, 2);
    }
}
