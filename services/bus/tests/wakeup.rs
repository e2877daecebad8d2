//! The run loop must never sleep on a sample that was sent. Producer processes play the
//! lockstep's ping-pong with one consumer: each sends a sample and waits (polling, not on a
//! notification) for the consumer's acknowledgement before it sends the next, so the
//! consumer's one listener is notified by several processes while it drains and sleeps
//! thousands of times. A consumer that misses one wake-up never acknowledges again.
//!
//! The producers are separate processes (this test binary, re-run with `AODS_WAKEUP_PRODUCER`
//! set), as the services are. The lost wake-up of iceoryx2 0.10 that stalled `aods run` (see
//! `bus::runloop::run`) did not occur in this two-party pattern here (the sweep found nothing
//! in 80 000 round trips); it needs the full pipeline, where the system tests exercise it.

use bus::runloop::{self, Flow, LoopExit, LoopStats};
use bus::{Bus, Domain};
use ipc_types::{Health, StepDone};
use std::collections::BTreeMap;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// Producer processes notifying the one listener concurrently (the marker topic has six).
const PRODUCERS: usize = 4;
/// Round trips per producer; in the failing `aods run` a listener went deaf after some 10^4.
const SAMPLES: u64 = 20_000;
/// The consumer must have seen every producer's last sample this long after they exited
/// (a notification found by the sweep costs at most one sweep period, 20 ms).
const STALL_LIMIT: Duration = Duration::from_secs(20);
/// Environment variable that turns a run of this binary into a producer: `domain,index`.
const PRODUCER_ENV: &str = "AODS_WAKEUP_PRODUCER";
/// Pause of a producer between two looks for its acknowledgement (it polls, so its own
/// wake-ups are not under test).
const ACK_POLL: Duration = Duration::from_micros(20);

/// The producer side (a no-op unless this binary was started as a producer).
#[test]
fn producer_process() {
    let Ok(spec) = std::env::var(PRODUCER_ENV) else {
        return;
    };
    let (domain, index) = spec.split_once(',').expect("domain,index");
    let domain = Domain::new(domain).expect("valid domain");
    let bus = Bus::open(&format!("producer{index}"), &domain).expect("node");
    let index: u8 = index.parse().expect("index");
    let mut publisher = bus.publisher::<StepDone>().expect("publisher");
    let acks = bus.subscriber::<Health>().expect("subscriber");
    for k in 0..SAMPLES {
        let t = k as i64;
        let sample = StepDone {
            stage: index,
            final_step: 0,
            step: k,
            t_ns: t,
        };
        publisher.send(t, t, &sample).expect("send");
        let mut acknowledged = false;
        while !acknowledged {
            acks.drain(|a| acknowledged |= acknowledged_step(&a.payload, index) == Some(k))
                .expect("receive");
            std::thread::sleep(ACK_POLL);
        }
    }
}

/// The consumer's acknowledgement is cumulative, one [`Health`] sample carrying the last step
/// seen from each producer in its first four counters (plus one, 0 for none), so an
/// acknowledgement overwritten in a producer's queue by later ones is never lost.
fn acknowledgement(last: &BTreeMap<u8, u64>) -> Health {
    let count = |i: u8| last.get(&i).map_or(0, |k| k + 1);
    Health {
        accepted: count(0),
        rejected_non_finite: count(1),
        rejected_duplicate: count(2),
        rejected_time_backwards: count(3),
        ..Health::default()
    }
}

/// The last step of producer `index` that `ack` acknowledges.
fn acknowledged_step(ack: &Health, index: u8) -> Option<u64> {
    let count = match index {
        0 => ack.accepted,
        1 => ack.rejected_non_finite,
        2 => ack.rejected_duplicate,
        _ => ack.rejected_time_backwards,
    };
    count.checked_sub(1)
}

#[test]
fn a_consumer_never_sleeps_on_a_sent_sample() {
    if std::env::var(PRODUCER_ENV).is_ok() {
        return;
    }
    let domain = Domain::new(&format!("twk{}", std::process::id())).expect("valid domain");
    let consumer = Bus::open("consumer", &domain).expect("consumer node");
    let subscriber = consumer.subscriber::<StepDone>().expect("subscriber");
    let mut acks = consumer.publisher::<Health>().expect("publisher");
    let exe = std::env::current_exe().expect("test binary");
    let children: Vec<_> = (0..PRODUCERS)
        .map(|i| {
            Command::new(&exe)
                .args([
                    "--exact",
                    "producer_process",
                    "--nocapture",
                    "--test-threads=1",
                ])
                .env(PRODUCER_ENV, format!("{},{i}", domain.name()))
                .stdout(Stdio::null())
                .spawn()
                .expect("producer starts")
        })
        .collect();
    let (done_tx, done_rx) = mpsc::channel();
    let (seen_tx, seen_rx) = mpsc::channel::<()>();
    // A consumer asleep on a sent sample never returns to this test: the watchdog ends the
    // test process with a message instead of letting it hang.
    std::thread::spawn(move || {
        for mut child in children {
            assert!(child.wait().expect("producer exits").success());
        }
        done_tx.send(()).expect("consumer waits");
        if seen_rx.recv_timeout(STALL_LIMIT).is_err() {
            eprintln!(
                "FAILED: the consumer is still asleep {STALL_LIMIT:?} after the producers sent \
                 their last sample (a lost wake-up)"
            );
            std::process::exit(1);
        }
    });
    let mut last: BTreeMap<u8, u64> = BTreeMap::new();
    let stats = LoopStats::default();
    let exit = runloop::run::<bus::BusError>(&[&subscriber], None, None, &stats, |_| {
        let received = subscriber.drain(|r| {
            last.insert(r.payload.stage, r.payload.step);
        })?;
        if received > 0 {
            acks.send(0, 0, &acknowledgement(&last))?;
        }
        let finished = last.len() == PRODUCERS && last.values().all(|&k| k == SAMPLES - 1);
        Ok(if finished { Flow::Stop } else { Flow::Continue })
    })
    .expect("loop runs");
    assert_eq!(exit, LoopExit::Stopped);
    seen_tx.send(()).expect("watchdog waits");
    done_rx.recv().expect("producers exited");
    eprintln!(
        "notifications found by the sweep: {}",
        stats.swept_notifications()
    );
    drop((subscriber, acks, consumer));
    domain.retire().expect("retire");
}
