//! Cost of one checkpoint save (publish on the checkpoint topic + the store's temp-file write
//! and rename), what every filter step pays for its warm restart, against one publish alone.
//! `cargo bench -p bus --bench checkpoint`; the store is iceoryx2's root directory (`/tmp`).

use bus::{Bus, Checkpoints, Domain, Publisher};
use criterion::{Criterion, criterion_group, criterion_main};
use ipc_types::{AttitudeCheckpoint, OrbitCheckpoint, Stage};
use std::hint::black_box;

fn checkpoint(c: &mut Criterion) {
    let domain = Domain::new(&format!("ckptbench{}", std::process::id())).expect("domain");
    let bus = Bus::open("aods-checkpoint-bench", &domain).expect("node");
    let dir = bus::checkpoint::store_dir(None, &domain).expect("store");
    let mut attitude: Checkpoints<AttitudeCheckpoint> =
        Checkpoints::open(&bus, Stage::AttitudeUkf, &dir).expect("checkpoints");
    let mut orbit: Checkpoints<OrbitCheckpoint> =
        Checkpoints::open(&bus, Stage::OrbitUkf, &dir).expect("checkpoints");
    let mut plain: Publisher<ipc_types::AttitudeEstimate> = bus.publisher().expect("publisher");
    let (a, o) = (AttitudeCheckpoint::default(), OrbitCheckpoint::default());
    let mut t = 0i64;
    c.bench_function("publish an attitude estimate (reference)", |b| {
        b.iter(|| {
            t += 1;
            plain
                .send(t, t, black_box(&ipc_types::AttitudeEstimate::default()))
                .expect("send")
        })
    });
    c.bench_function("save an attitude checkpoint (publish + store)", |b| {
        b.iter(|| {
            t += 1;
            attitude.save(t, t, black_box(&a)).expect("save")
        })
    });
    c.bench_function("save an orbit checkpoint (publish + store)", |b| {
        b.iter(|| {
            t += 1;
            orbit.save(t, t, black_box(&o)).expect("save")
        })
    });
    assert_eq!(attitude.report().checkpoint_failures, 0);
    drop((attitude, orbit, plain, bus));
    let _ = domain.retire();
}

criterion_group!(benches, checkpoint);
criterion_main!(benches);
