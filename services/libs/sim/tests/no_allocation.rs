//! The counting global allocator of `test-support` proves that stepping the world (truth
//! propagation, every sensor, the GPS power command and truth snapshots) does not touch the
//! heap.

use sim::{Scenario, World};
use test_support::CountingAllocator;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator::new();

/// 600 s of 1 s steps with a GPS power cycle and a snapshot at every step, after
/// construction (which may allocate): zero allocations.
#[test]
fn stepping_the_world_does_not_allocate() {
    let scenario = Scenario::default_seam().expect("valid");
    let mut world = World::new(&scenario).expect("world");
    let t0 = world.epoch();
    // Control: the counter sees an allocation made inside a count.
    assert_eq!(
        ALLOCATOR.count(|| drop(std::hint::black_box(Box::new(1_u64)))),
        1,
        "the counter counts"
    );
    let mut samples = 0;
    let allocations = ALLOCATOR.count(|| {
        for k in 0..=600 {
            if k == 200 {
                world.set_gps_power(false);
            }
            if k == 400 {
                world.set_gps_power(true);
            }
            samples += world
                .step(t0.plus_seconds(f64::from(k) + 0.5))
                .expect("step")
                .len();
            world.truth_snapshot().expect("snapshot");
        }
    });
    assert!(samples > 2000, "the loop did work: {samples} samples");
    assert_eq!(allocations, 0, "allocations while stepping");
}
