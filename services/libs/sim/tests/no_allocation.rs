//! A counting global allocator proves that stepping the world (truth propagation, every
//! sensor, the GPS power command and truth snapshots) does not touch the heap.
#![allow(unsafe_code)] // the GlobalAlloc impl below; it only forwards to the system allocator

use sim::{Scenario, World};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Counting is armed on the measuring thread only: the test harness's own threads (output
    /// capture, the "running for over 60 seconds" notice under load) allocate as they please.
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

// SAFETY: forwards every call unchanged to `System`, only counting allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// 600 s of 1 s steps with a GPS power cycle and a snapshot at every step, after
/// construction (which may allocate): zero allocations.
#[test]
fn stepping_the_world_does_not_allocate() {
    let scenario = Scenario::default_seam().expect("valid");
    let mut world = World::new(&scenario).expect("world");
    let t0 = world.epoch();
    // Control: the armed counter sees an allocation made on this thread.
    ARMED.with(|armed| armed.set(true));
    let control = ALLOCATIONS.load(Ordering::Relaxed);
    drop(std::hint::black_box(Box::new(1_u64)));
    assert_eq!(
        ALLOCATIONS.load(Ordering::Relaxed) - control,
        1,
        "the counter counts"
    );
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut samples = 0;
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
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    ARMED.with(|armed| armed.set(false));
    assert!(samples > 2000, "the loop did work: {samples} samples");
    assert_eq!(allocations, 0, "allocations while stepping");
}
