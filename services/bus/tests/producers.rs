//! One producer per topic, and samples lost in a full queue, through real iceoryx2 shared
//! memory (docs/design.md "One producer per topic"): `Subscriber::drain_checked` with the
//! guard's one-live-producer rule, iceoryx2's node ids and its node listing.

use bus::{Bus, Domain, InputGuard, Rejection};
use ipc_types::{MagVector, TopicPayload};

fn unique_domain(tag: &str) -> Domain {
    Domain::new(&format!("t{}{}", tag, std::process::id())).expect("valid domain name")
}

const FIELD: MagVector = MagVector {
    b_body_nT: [20_000.0, -3_000.0, 41_000.0],
};

const STEP_NS: i64 = 1_000_000_000;

/// Drains `subscriber` through `guard` at `now_ns`; returns the verdicts with the producer
/// instance of each sample.
fn drain(
    subscriber: &bus::Subscriber<MagVector>,
    guard: &mut InputGuard,
    now_ns: i64,
) -> Vec<(u64, Result<(), Rejection>)> {
    let mut out = Vec::new();
    subscriber
        .drain_checked(guard, now_ns, |r, verdict| {
            out.push((r.header.producer_instance_id, verdict))
        })
        .expect("drain");
    out
}

#[test]
fn a_second_live_producer_is_refused_and_a_restarted_first_one_takes_over() {
    let domain = unique_domain("second");
    {
        let consumer = Bus::open("consumer", &domain).expect("consumer node");
        let subscriber = consumer.subscriber::<MagVector>().expect("subscriber");
        let first = Bus::open("first", &domain).expect("first producer node");
        let mut first_out = first.publisher::<MagVector>().expect("first publisher");
        let stray = Bus::open("stray", &domain).expect("stray producer node");
        let mut stray_out = stray.publisher::<MagVector>().expect("stray publisher");
        let (a, b) = (first.instance_id(), stray.instance_id());
        let mut guard = InputGuard::new();

        // Step 0: the first producer's sample makes its node the owner; the stray one's
        // plausible samples, at the same time and later, are refused.
        first_out.send(0, 0, &FIELD).expect("send");
        let mut got = drain(&subscriber, &mut guard, 0);
        stray_out.send(0, 0, &FIELD).expect("send");
        stray_out.send(STEP_NS / 2, 0, &FIELD).expect("send");
        got.extend(drain(&subscriber, &mut guard, 0));
        assert_eq!(
            got,
            vec![
                (a, Ok(())),
                (b, Err(Rejection::SecondProducer)),
                (b, Err(Rejection::SecondProducer)),
            ]
        );
        assert_eq!(
            guard.last_accepted_t_valid_ns(),
            Some(0),
            "the stray moved no time"
        );

        // Step 1: both send; the owner's sample is used, the stray's refused.
        first_out.send(STEP_NS, STEP_NS, &FIELD).expect("send");
        stray_out.send(STEP_NS, STEP_NS, &FIELD).expect("send");
        let mut got = drain(&subscriber, &mut guard, STEP_NS);
        got.sort_by_key(|(producer, _)| *producer != a);
        assert_eq!(got, vec![(a, Ok(())), (b, Err(Rejection::SecondProducer))]);

        // The first producer's node is gone (its process ended) and a new one starts (its
        // restart): the stray, refused before, does not take the input over; the new node does.
        drop(first_out);
        drop(first);
        stray_out
            .send(2 * STEP_NS, 2 * STEP_NS, &FIELD)
            .expect("send");
        assert_eq!(
            drain(&subscriber, &mut guard, 2 * STEP_NS),
            vec![(b, Err(Rejection::SecondProducer))]
        );
        let restarted = Bus::open("first", &domain).expect("restarted producer node");
        let mut restarted_out = restarted.publisher::<MagVector>().expect("publisher");
        let c = restarted.instance_id();
        restarted_out
            .send(2 * STEP_NS, 2 * STEP_NS, &FIELD)
            .expect("send");
        stray_out
            .send(3 * STEP_NS, 3 * STEP_NS, &FIELD)
            .expect("send");
        let mut got = drain(&subscriber, &mut guard, 3 * STEP_NS);
        got.sort_by_key(|(producer, _)| *producer != c);
        assert_eq!(got, vec![(c, Ok(())), (b, Err(Rejection::SecondProducer))]);
        let counts = guard.counts();
        assert_eq!(counts.accepted, 3);
        assert_eq!(counts.second_producer, 5);
        assert_eq!(counts.restarts, 2, "two new instances after the first");
        assert_eq!(counts.lost, 0);
    }
    domain.retire().expect("retire");
    assert!(domain.leftover_files().expect("scan").is_empty());
}

#[test]
fn samples_overwritten_in_a_full_queue_are_counted_as_lost() {
    let domain = unique_domain("lost");
    {
        let consumer = Bus::open("consumer", &domain).expect("consumer node");
        let subscriber = consumer.subscriber::<MagVector>().expect("subscriber");
        let producer = Bus::open("producer", &domain).expect("producer node");
        let mut out = producer.publisher::<MagVector>().expect("publisher");
        let mut guard = InputGuard::new();
        out.send(0, 0, &FIELD).expect("send");
        assert_eq!(drain(&subscriber, &mut guard, 0).len(), 1);
        // A flood of 100 samples while the consumer does not read: the queue keeps the
        // newest ones (iceoryx2's safe overflow), the others are lost and counted.
        let queue = MagVector::TOPIC.qos.subscriber_max_buffer_size;
        for k in 1..=100 {
            out.send(k, k, &FIELD).expect("send");
        }
        let got = drain(&subscriber, &mut guard, 100);
        assert_eq!(got.len(), queue);
        assert!(got.iter().all(|(_, verdict)| verdict.is_ok()));
        let counts = guard.counts();
        assert_eq!(counts.accepted, 1 + queue as u64);
        assert_eq!(counts.lost, 100 - queue as u64);
    }
    domain.retire().expect("retire");
    assert!(domain.leftover_files().expect("scan").is_empty());
}
