//! Property tests (proptest) of the input guard, `bus::InputGuard::check`, over arbitrary
//! streams of sample headers and payloads (no iceoryx2 involved): repeated, reordered and
//! skipped sequence numbers, interleaved and restarting producers, time going back and
//! standing still, NaN and infinite values.
//!
//! For any stream from at most 4 producer instances (the number the guard tracks at once, the
//! private `TRACKED_PRODUCERS`; a stream with more evicts the least recently seen producer,
//! which is then taken for a new one):
//! - the accepted samples have strictly increasing sequence numbers per producer and
//!   non-decreasing valid times from one restart (a producer instance never seen before, which
//!   may start from an earlier time) to the next;
//! - no accepted sample is dated more than `InputGuard::MAX_AHEAD_NS` after the receiver's
//!   time, and a sample dated further ahead never moves the guard's time;
//! - a sample with a non-finite value is never accepted;
//! - the counters add up: every sample is counted exactly once, as accepted or under its
//!   rejection, `restarts` is the number of producers after the first, and `lost` is the sum,
//!   over each producer's samples other than duplicates, of the sequence numbers skipped since
//!   the highest one before, a skip of more than `InputGuard::MAX_GAP` being no loss;
//! - every decision is the one of a reference model with unbounded memory (last sequence per
//!   producer, moved on by every sample that is not a duplicate; last accepted time; the new
//!   producer none of whose samples was accepted yet).
//!
//! The checks are exact (integers and booleans): there is no tolerance.

use std::collections::HashMap;

use bus::{GuardCounts, InputGuard, Rejection};
use ipc_types::{MagVector, SampleHeader};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// proptest's defaults (256 cases, `PROPTEST_CASES` overrides), with failing cases saved next
/// to this file (`*.proptest-regressions`, replayed first on the next run): the default
/// location needs a `lib.rs` or `main.rs` above the test and warns for integration tests.
fn proptest_config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

/// Producers tracked at once by the guard (`TRACKED_PRODUCERS` in `guard.rs`).
const TRACKED_PRODUCERS: usize = 4;

/// Instance ids: random 64-bit numbers in flight; here a few fixed ones including the
/// extremes.
const PRODUCER_IDS: [u64; TRACKED_PRODUCERS] = [0, 7, 0x9e37_79b9_7f4a_7c15, u64::MAX];

/// One sample of a generated stream, as steps relative to the stream so far.
#[derive(Debug, Clone)]
struct Step {
    /// Index into [`PRODUCER_IDS`].
    producer: usize,
    /// Change of this producer's sequence number from its previous sample (saturating at 0 and
    /// `u64::MAX`): mostly +1, often a repeat or a step back, sometimes a skip.
    sequence_step: i64,
    /// Change of the valid time from the previous sample of any producer, ns: mostly forward,
    /// often equal or backwards.
    time_step_ns: i64,
    /// The payload's three values; any may be NaN or infinite.
    payload: [f64; 3],
    /// The receiver's time minus the sample's valid time, ns: mostly behind the receiver,
    /// sometimes ahead of it by less or more than `InputGuard::MAX_AHEAD_NS` (1 s).
    receiver_lead_ns: i64,
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => -1e5f64..1e5,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

fn step(producers: usize) -> impl Strategy<Value = Step> {
    (
        0..producers,
        prop_oneof![6 => Just(1i64), 2 => -3i64..=0, 1 => 2i64..=1_000, 1 => Just(i64::MAX)],
        prop_oneof![6 => 1i64..=1_000_000, 2 => Just(0i64), 2 => -1_000_000i64..0],
        [value(), value(), value()],
        prop_oneof![8 => 0i64..=2_000_000_000, 2 => -3_000_000_000i64..0],
    )
        .prop_map(
            |(producer, sequence_step, time_step_ns, payload, receiver_lead_ns)| Step {
                producer,
                sequence_step,
                time_step_ns,
                payload,
                receiver_lead_ns,
            },
        )
}

/// Streams of up to 300 samples from 1 to [`TRACKED_PRODUCERS`] producers.
fn stream() -> impl Strategy<Value = Vec<Step>> {
    (1..=TRACKED_PRODUCERS)
        .prop_flat_map(|producers| prop::collection::vec(step(producers), 0..300))
}

/// The headers and payloads of a stream: each producer's first sample starts at a random
/// sequence number (a producer already running when the consumer starts) and time starts at
/// an arbitrary TAI instant.
fn samples(steps: &[Step], first_sequence: u64) -> Vec<(SampleHeader, MagVector, i64)> {
    let mut sequences: [Option<u64>; TRACKED_PRODUCERS] = [None; TRACKED_PRODUCERS];
    let mut t_valid_ns: i64 = 830_000_000_000_000_000;
    steps
        .iter()
        .map(|s| {
            let sequence = match sequences[s.producer] {
                None => first_sequence,
                Some(last) => last.saturating_add_signed(s.sequence_step),
            };
            sequences[s.producer] = Some(sequence);
            t_valid_ns += s.time_step_ns;
            let header = SampleHeader {
                sequence,
                t_valid_ns,
                t_published_ns: t_valid_ns,
                producer_instance_id: PRODUCER_IDS[s.producer],
            };
            (
                header,
                MagVector {
                    b_body_nT: s.payload,
                },
                t_valid_ns + s.receiver_lead_ns,
            )
        })
        .collect()
}

/// The guard's documented rules with unbounded memory.
#[derive(Default)]
struct Model {
    /// Sequence number of each producer's last accepted sample.
    last_sequence: HashMap<u64, u64>,
    last_accepted_t_valid_ns: Option<i64>,
    /// Each producer's highest sequence number of a sample that was not a duplicate.
    last_seen: HashMap<u64, u64>,
    /// Sequence numbers skipped.
    lost: u64,
}

impl Model {
    fn check(&mut self, header: &SampleHeader, finite: bool, now_ns: i64) -> Result<(), Rejection> {
        let producer = header.producer_instance_id;
        let last = self.last_sequence.get(&producer).copied();
        if last.is_some_and(|last| header.sequence <= last) {
            return Err(Rejection::DuplicateSequence);
        }
        match self.last_seen.get(&producer).copied() {
            Some(seen)
                if header.sequence > seen && header.sequence - seen - 1 <= InputGuard::MAX_GAP =>
            {
                self.lost += header.sequence - seen - 1;
                self.last_seen.insert(producer, header.sequence);
            }
            Some(_) => {}
            None => {
                self.last_seen.insert(producer, header.sequence);
            }
        }
        let decision = self.judge(header, finite, now_ns, last);
        if decision.is_ok() {
            self.last_sequence.insert(producer, header.sequence);
            self.last_accepted_t_valid_ns = Some(header.t_valid_ns);
        }
        decision
    }

    fn judge(
        &self,
        header: &SampleHeader,
        finite: bool,
        now_ns: i64,
        last: Option<u64>,
    ) -> Result<(), Rejection> {
        if !finite {
            return Err(Rejection::NonFinite);
        }
        if header.t_valid_ns > now_ns.saturating_add(InputGuard::MAX_AHEAD_NS) {
            return Err(Rejection::TimeAhead);
        }
        // A producer none of whose samples was accepted may start from an earlier time.
        let restarting = last.is_none();
        if !restarting
            && self
                .last_accepted_t_valid_ns
                .is_some_and(|last| header.t_valid_ns < last)
        {
            return Err(Rejection::TimeBackwards);
        }
        Ok(())
    }
}

proptest! {
    #![proptest_config(proptest_config())]

    #[test]
    fn accepted_samples_are_ordered_finite_and_counted(
        steps in stream(),
        first_sequence in prop_oneof![Just(0u64), any::<u64>()],
    ) {
        let samples = samples(&steps, first_sequence);
        let mut guard = InputGuard::new();
        let mut model = Model::default();
        let mut expected = GuardCounts::default();
        let mut last_accepted_sequence: HashMap<u64, u64> = HashMap::new();
        let mut last_accepted_t_valid_ns: Option<i64> = None;
        let mut producers_accepted: Vec<u64> = Vec::new();
        let mut producers_seen: Vec<u64> = Vec::new();
        for (k, (header, payload, now_ns)) in samples.iter().enumerate() {
            if !producers_seen.contains(&header.producer_instance_id) {
                producers_seen.push(header.producer_instance_id);
            }
            let finite = payload.b_body_nT.iter().all(|v| v.is_finite());
            let before = guard.last_accepted_t_valid_ns();
            let decision = guard.check(header, payload, *now_ns);
            prop_assert_eq!(
                decision,
                model.check(header, finite, *now_ns),
                "sample {}: {:?} at {}", k, header, now_ns
            );
            match decision {
                Ok(()) => {
                    expected.accepted += 1;
                    prop_assert!(finite, "sample {k}: a non-finite payload was accepted");
                    let producer = header.producer_instance_id;
                    if let Some(&last) = last_accepted_sequence.get(&producer) {
                        prop_assert!(header.sequence > last, "sample {k}: sequence not increasing");
                    }
                    last_accepted_sequence.insert(producer, header.sequence);
                    prop_assert!(
                        header.t_valid_ns <= now_ns.saturating_add(InputGuard::MAX_AHEAD_NS),
                        "sample {k}: accepted too far ahead of the receiver"
                    );
                    // Time may go back only with the first accepted sample of a new producer.
                    let first_of_producer = !producers_accepted.contains(&producer);
                    if let Some(last) = last_accepted_t_valid_ns
                        && !first_of_producer
                    {
                        prop_assert!(header.t_valid_ns >= last, "sample {k}: time went back");
                    }
                    if first_of_producer {
                        producers_accepted.push(producer);
                    }
                    last_accepted_t_valid_ns = Some(header.t_valid_ns);
                }
                Err(Rejection::NonFinite) => {
                    prop_assert!(!finite);
                    expected.non_finite += 1;
                }
                Err(Rejection::DuplicateSequence) => expected.duplicate += 1,
                Err(Rejection::TimeBackwards) => expected.time_backwards += 1,
                Err(Rejection::TimeAhead) => {
                    prop_assert_eq!(guard.last_accepted_t_valid_ns(), before, "moved by a sample ahead");
                    expected.time_ahead += 1;
                }
                Err(Rejection::SecondProducer) => {
                    prop_assert!(false, "sample {k}: a transport-blind check knows no producer node");
                }
            }
            prop_assert_eq!(guard.last_accepted_t_valid_ns(), last_accepted_t_valid_ns);
        }
        // A restart is counted when a new instance id is first seen, accepted or not.
        expected.restarts = (producers_seen.len() as u64).saturating_sub(1);
        expected.lost = model.lost;
        let counts = guard.counts();
        prop_assert_eq!(counts, expected);
        prop_assert_eq!(
            counts.accepted
                + counts.non_finite
                + counts.duplicate
                + counts.time_backwards
                + counts.time_ahead,
            samples.len() as u64
        );
    }
}
