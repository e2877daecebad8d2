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
    /// The sample came from a second live producer: another node than the one whose samples
    /// the input accepts (its *owner*), while the owner's process is alive. Every AODS data
    /// topic has one producer; a second one (a stray test tool, a mis-started duplicate
    /// service) is refused whatever it sends, and never becomes the owner. When the owner's
    /// process is dead, a node not refused before (a restarted producer is a new node) takes
    /// the input over: that is a restart.
    SecondProducer,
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
    /// Samples refused as [`Rejection::SecondProducer`].
    pub second_producer: u64,
    /// Producer restarts seen: a sample from an instance id not seen before (after the first).
    pub restarts: u64,
    /// Samples lost before they reached the guard: gaps in a producer's sequence numbers
    /// (overwritten in a full queue, iceoryx2's safe overflow, when the receiver fell behind or
    /// the producer flooded the topic).
    pub lost: u64,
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
            second_producer: self.second_producer + other.second_producer,
            restarts: self.restarts + other.restarts,
            lost: self.lost.saturating_add(other.lost),
        }
    }
}

/// Producers tracked at once per input: the live one, a restarted one whose predecessor may
/// still have samples queued, and a fault injector or test tool.
const TRACKED_PRODUCERS: usize = 4;

/// One producer instance as the guard remembers it.
#[derive(Debug, Clone, Copy)]
struct Producer {
    /// Its instance id (`SampleHeader::producer_instance_id`).
    id: u64,
    /// Sequence number of its last accepted sample; `None` before the first.
    last_accepted: Option<u64>,
    /// Highest sequence number of its samples that were not duplicates, accepted or not: a
    /// sample numbered further on shows the ones in between were lost.
    last_seen: Option<u64>,
}

/// Which process sent a sample, as the transport knows it: iceoryx2's id of the sending node,
/// written by iceoryx2 into its own header of the sample, not by the producer into ours.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Source {
    /// `UniqueNodeId::value` of the sending node.
    pub node: u128,
}

/// Per-input check of the sample header and values, in this order:
/// 1. duplicates and reordering: the sequence number must grow per producer instance;
/// 2. non-finite values;
/// 3. a time tag too far ahead: later than the receiver's own time by more than
///    [`InputGuard::MAX_AHEAD_NS`];
/// 4. a second live producer ([`InputGuard::check_from`] only): a sample from another node
///    than the input's owner while the owner's process lives;
/// 5. time going backwards: earlier than the last accepted sample (equal times are allowed for
///    samples of one epoch); a producer instance none of whose samples was accepted yet (a
///    restart) may start again from an earlier time, so the time reference restarts with its
///    first accepted sample.
///
/// A rejected sample leaves the guard's time, the producer's accepted sequence number and the
/// input's owner as they were, so one bad sample cannot poison the next: not a time tag far
/// ahead, not a corrupted sequence number, not a stray producer. A sample that is not a
/// duplicate and whose sequence number skips some (by at most [`InputGuard::MAX_GAP`]) counts
/// the skipped ones as [`GuardCounts::lost`], whoever sent it, strays included.
#[derive(Debug, Clone, Default)]
pub struct InputGuard {
    /// The producers seen, most recently seen first.
    producers: [Option<Producer>; TRACKED_PRODUCERS],
    last_t_valid_ns: Option<i64>,
    /// The node whose samples the input accepts ([`InputGuard::check_from`]).
    owner: Option<u128>,
    /// Nodes refused as second producers while the owner lived, most recent first: their
    /// samples are refused without asking again (a flooding stray costs one liveness query in
    /// all), and none of them ever becomes the owner, so that a stray cannot take the input
    /// over when the genuine producer restarts.
    refused: [Option<u128>; TRACKED_PRODUCERS],
    counts: GuardCounts,
}

impl InputGuard {
    /// How far a sample's valid time may lie after the receiver's own time, ns: one lockstep
    /// step (1 s), which also covers the scheduling jitter between a producer and its consumer
    /// in real time. Samples of a step are never valid after it.
    pub const MAX_AHEAD_NS: i64 = 1_000_000_000;

    /// A jump of a producer's sequence number larger than this is taken for a corrupted
    /// number, not for lost samples: it is neither counted as lost nor remembered (a million
    /// samples is a day of a 10 Hz topic).
    pub const MAX_GAP: u64 = 1 << 20;

    /// A guard that has seen nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Moves the producer's entry to the front (inserting it, and evicting the least recently
    /// seen one, if new) and returns it.
    fn producer_entry(&mut self, producer: u64) -> Producer {
        let found = self
            .producers
            .iter()
            .position(|p| p.is_some_and(|p| p.id == producer));
        match found {
            Some(i) => self.producers[..=i].rotate_right(1),
            None => {
                if self.producers[0].is_some() {
                    self.counts.restarts += 1;
                }
                self.producers.rotate_right(1);
                self.producers[0] = Some(Producer {
                    id: producer,
                    last_accepted: None,
                    last_seen: None,
                });
            }
        }
        self.producers[0].expect("the entry was just put in front")
    }

    /// Checks one sample received at the receiver's time `now_ns` (TAI ns since J2000.0: the
    /// step's time in lockstep, the receiver's clock in real time), without knowing which
    /// process sent it (rules 1, 2, 3 and 5); on `Ok` the caller may use it.
    pub fn check<T: AllFinite>(
        &mut self,
        header: &SampleHeader,
        payload: &T,
        now_ns: i64,
    ) -> Result<(), Rejection> {
        self.check_inner(header, payload, now_ns, None::<(Source, fn(u128) -> bool)>)
    }

    /// [`InputGuard::check`] with the one-live-producer rule (4): `source` is the node that
    /// sent the sample, and `alive(node)` says whether a node's process lives (asked only
    /// when a sample comes from another node than the owner). The first accepted sample makes
    /// its node the owner; a sample from another node is refused as
    /// [`Rejection::SecondProducer`] while the owner lives, and makes its node the owner once
    /// the owner is dead (a restarted producer).
    pub fn check_from<T: AllFinite>(
        &mut self,
        header: &SampleHeader,
        payload: &T,
        source: Source,
        now_ns: i64,
        alive: impl FnOnce(u128) -> bool,
    ) -> Result<(), Rejection> {
        self.check_inner(header, payload, now_ns, Some((source, alive)))
    }

    fn check_inner<T: AllFinite>(
        &mut self,
        header: &SampleHeader,
        payload: &T,
        now_ns: i64,
        source: Option<(Source, impl FnOnce(u128) -> bool)>,
    ) -> Result<(), Rejection> {
        let producer = self.producer_entry(header.producer_instance_id);
        if producer
            .last_accepted
            .is_some_and(|last| header.sequence <= last)
        {
            self.counts.duplicate += 1;
            return Err(Rejection::DuplicateSequence);
        }
        let seen = match producer.last_seen {
            None => Some(header.sequence),
            Some(seen) if header.sequence <= seen => Some(seen),
            Some(seen) if header.sequence - seen - 1 <= Self::MAX_GAP => {
                self.counts.lost += header.sequence - seen - 1;
                Some(header.sequence)
            }
            // A corrupted sequence number: the gap is not believed.
            Some(seen) => Some(seen),
        };
        let verdict = self.judge(header, payload, now_ns, producer, source);
        let entry = self.producers[0]
            .as_mut()
            .expect("producer_entry put it in front");
        entry.last_seen = seen;
        let node = verdict?;
        entry.last_accepted = Some(header.sequence);
        if node.is_some() {
            self.owner = node;
        }
        self.last_t_valid_ns = Some(header.t_valid_ns);
        self.counts.accepted += 1;
        Ok(())
    }

    /// Rules 2 to 5 for a sample that is not a duplicate; on acceptance, the node that becomes
    /// (or stays) the owner.
    fn judge<T: AllFinite>(
        &mut self,
        header: &SampleHeader,
        payload: &T,
        now_ns: i64,
        producer: Producer,
        source: Option<(Source, impl FnOnce(u128) -> bool)>,
    ) -> Result<Option<u128>, Rejection> {
        // A non-finite value is named as such whatever its time tag says.
        if !payload.all_finite() {
            self.counts.non_finite += 1;
            return Err(Rejection::NonFinite);
        }
        if header.t_valid_ns > now_ns.saturating_add(Self::MAX_AHEAD_NS) {
            self.counts.time_ahead += 1;
            return Err(Rejection::TimeAhead);
        }
        let node = match source {
            None => None,
            Some((source, alive)) => {
                if self.second_live_producer(source.node, alive) {
                    self.counts.second_producer += 1;
                    return Err(Rejection::SecondProducer);
                }
                Some(source.node)
            }
        };
        // A producer none of whose samples was accepted yet may start from an earlier time.
        let restarting = producer.last_accepted.is_none();
        if !restarting
            && self
                .last_t_valid_ns
                .is_some_and(|last| header.t_valid_ns < last)
        {
            self.counts.time_backwards += 1;
            return Err(Rejection::TimeBackwards);
        }
        Ok(node)
    }

    /// Whether a sample from `node` comes from a second live producer.
    fn second_live_producer(&mut self, node: u128, alive: impl FnOnce(u128) -> bool) -> bool {
        let Some(owner) = self.owner else {
            return false;
        };
        if owner == node {
            return false;
        }
        if self.refused.contains(&Some(node)) {
            return true;
        }
        if alive(owner) {
            self.refused.rotate_right(1);
            self.refused[0] = Some(node);
            true
        } else {
            false
        }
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

    const LEGIT: Source = Source { node: 0xa };
    const STRAY: Source = Source { node: 0xb };
    const RESTARTED: Source = Source { node: 0xc };

    #[test]
    fn a_second_live_producer_is_refused_until_the_owner_dies() {
        let mut guard = InputGuard::new();
        let asked = std::cell::RefCell::new(Vec::new());
        let check = |guard: &mut InputGuard, src: Source, seq, t: i64, owner_alive: bool| {
            guard.check_from(&header(src.node as u64, seq, t), &GOOD, src, t, |n| {
                asked.borrow_mut().push(n);
                owner_alive
            })
        };
        assert_eq!(check(&mut guard, LEGIT, 0, 100, true), Ok(()));
        // The stray's samples are refused whatever they carry, and do not move the time.
        assert_eq!(
            check(&mut guard, STRAY, 0, 200, true),
            Err(Rejection::SecondProducer)
        );
        assert_eq!(
            check(&mut guard, STRAY, 1, 300, true),
            Err(Rejection::SecondProducer)
        );
        assert_eq!(guard.last_accepted_t_valid_ns(), Some(100));
        assert_eq!(
            check(&mut guard, LEGIT, 1, 150, true),
            Ok(()),
            "the owner goes on"
        );
        // The owner's liveness was asked once: the stray stays refused.
        assert_eq!(*asked.borrow(), vec![LEGIT.node]);
        // The owner died (its process was restarted): the stray, refused before, does not
        // take the input over; the restarted producer's new node does, at once, and the dead
        // one's late samples are now the second producer's.
        assert_eq!(
            check(&mut guard, STRAY, 2, 400, false),
            Err(Rejection::SecondProducer)
        );
        assert_eq!(check(&mut guard, RESTARTED, 0, 400, false), Ok(()));
        assert_eq!(
            check(&mut guard, LEGIT, 2, 500, true),
            Err(Rejection::SecondProducer)
        );
        assert_eq!(guard.counts().second_producer, 4);
        assert_eq!(guard.counts().accepted, 3);
    }

    #[test]
    fn a_flooding_stray_costs_one_liveness_query() {
        let mut guard = InputGuard::new();
        assert!(
            guard
                .check_from(&header(1, 0, 0), &GOOD, LEGIT, 0, |_| true)
                .is_ok()
        );
        let mut asked = 0;
        let mut alive = |_| {
            asked += 1;
            true
        };
        for k in 0..100 {
            let now = k * 20_000_000;
            let r = guard.check_from(&header(2, k as u64, now), &GOOD, STRAY, now, &mut alive);
            assert_eq!(r, Err(Rejection::SecondProducer));
        }
        assert_eq!(asked, 1, "once, whatever the rate");
    }

    #[test]
    fn gaps_in_a_producers_sequence_are_counted_as_lost() {
        let mut guard = InputGuard::new();
        assert!(guard.check(&header(1, 0, 100), &GOOD, NOW).is_ok());
        // Sequence 1 to 3 never arrived (overwritten in a full queue).
        assert!(guard.check(&header(1, 4, 200), &GOOD, NOW).is_ok());
        assert_eq!(guard.counts().lost, 3);
        // 5 arrives and is refused, 6 never arrives: one lost, not two.
        let nan = MagVector {
            b_body_nT: [f64::NAN, 0.0, 0.0],
        };
        assert!(guard.check(&header(1, 5, 300), &nan, NOW).is_err());
        assert!(guard.check(&header(1, 7, 400), &GOOD, NOW).is_ok());
        assert_eq!(guard.counts().lost, 4);
        // A duplicate explains nothing; a new producer starts without a gap.
        assert!(guard.check(&header(1, 7, 400), &GOOD, NOW).is_err());
        assert!(guard.check(&header(2, 1_000, 500), &GOOD, NOW).is_ok());
        assert!(guard.check(&header(1, 8, 600), &GOOD, NOW).is_ok());
        assert_eq!(guard.counts().lost, 4);
        // A refused sample with a corrupted sequence number is not taken for lost samples,
        // and the next genuine one counts from the last believable number.
        assert!(guard.check(&header(1, u64::MAX, 700), &nan, NOW).is_err());
        assert!(guard.check(&header(1, 10, 700), &GOOD, NOW).is_ok());
        assert_eq!(guard.counts().lost, 5, "only sequence 9");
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
