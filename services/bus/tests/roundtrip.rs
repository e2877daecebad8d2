//! Bus round trip through real iceoryx2 shared memory, in a domain of its own.

use bus::runloop::{self, Flow, LoopExit, LoopStats, Wake};
use bus::{Bus, Domain, InputGuard, Rejection};
use ipc_types::MagVector;

fn unique_domain(tag: &str) -> Domain {
    Domain::new(&format!("t{}{}", tag, std::process::id())).expect("valid domain name")
}

#[test]
fn samples_carry_the_header_wake_the_loop_and_leave_no_files() {
    let domain = unique_domain("rt");
    {
        let producer = Bus::open("producer", &domain).expect("producer node");
        let consumer = Bus::open("consumer", &domain).expect("consumer node");
        let subscriber = consumer.subscriber::<MagVector>().expect("subscriber");
        let mut publisher = producer.publisher::<MagVector>().expect("publisher");
        let sent = MagVector {
            b_body_nT: [1.0, -2.0, 3.0],
        };
        for k in 0..3 {
            publisher
                .send(1_000 * k, 1_000 * k + 5, &sent)
                .expect("send");
        }
        // A duplicate sequence number, injected on purpose.
        let dup = publisher.send(3_000, 3_005, &sent).expect("send");
        publisher
            .send_with_header(dup, &sent)
            .expect("send duplicate");

        let mut guard = InputGuard::new();
        let mut received = Vec::new();
        let mut rejected = Vec::new();
        let stats = LoopStats::default();
        let exit = runloop::run::<bus::BusError>(&[&subscriber], None, None, &stats, |wake| {
            assert_eq!(wake, Wake::Inputs);
            subscriber.drain(|r| match guard.check(&r.header, &r.payload, i64::MAX) {
                Ok(()) => received.push(r),
                Err(e) => rejected.push(e),
            })?;
            Ok(if received.len() + rejected.len() == 5 {
                Flow::Stop
            } else {
                Flow::Continue
            })
        })
        .expect("loop runs");
        assert_eq!(exit, LoopExit::Stopped);
        assert_eq!(received.len(), 4);
        assert_eq!(rejected, vec![Rejection::DuplicateSequence]);
        for (k, r) in received.iter().enumerate() {
            assert_eq!(r.payload, sent);
            assert_eq!(r.header.sequence, k as u64);
            assert_eq!(r.header.t_valid_ns, 1_000 * k as i64);
            assert_eq!(r.header.t_published_ns, 1_000 * k as i64 + 5);
            assert_eq!(r.header.producer_instance_id, producer.instance_id());
        }
        assert_ne!(producer.instance_id(), consumer.instance_id());
        let census = bus::process::node_census(&domain).expect("census");
        assert_eq!(census.alive, 2);
    }
    assert!(domain.retire().expect("retire"), "the node counter existed");
    let left = domain.leftover_files().expect("scan");
    assert!(left.is_empty(), "files left behind: {left:?}");
}

#[test]
fn domains_are_isolated() {
    let a = unique_domain("ia");
    let b = unique_domain("ib");
    let bus_a = Bus::open("a", &a).expect("node a");
    let bus_b = Bus::open("b", &b).expect("node b");
    let subscriber = bus_b.subscriber::<MagVector>().expect("subscriber");
    let mut publisher = bus_a.publisher::<MagVector>().expect("publisher");
    publisher.send(0, 0, &MagVector::default()).expect("send");
    assert_eq!(subscriber.try_receive().expect("receive"), None);
    drop((publisher, subscriber, bus_a, bus_b));
    for domain in [a, b] {
        domain.retire().expect("retire");
        assert!(domain.leftover_files().expect("scan").is_empty());
    }
}
