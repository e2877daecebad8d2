//! Zero heap allocations per filter step (predict + star tracker, magnetometer and Sun
//! updates, and a restore of the estimate), counted by a global allocator wrapper. The
//! counter is per thread, so the test harness's own threads cannot disturb it; only the
//! filter calls run while it is armed.
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only forwards to System

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use attitude_ukf::{AttitudeConfig, AttitudeUkf, UpdateOutcome};
use common::{SensorPeriods, SensorTruth, Truth, known_torque};
use nalgebra::{UnitQuaternion, Vector3};

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

struct CountingAllocator;

// SAFETY: every call forwards unchanged to the system allocator; the bookkeeping touches only
// const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(Cell::get) {
            ALLOCATIONS.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.with(Cell::get) {
            ALLOCATIONS.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn a_filter_step_with_all_sensors_allocates_nothing() {
    let cfg = AttitudeConfig::seam();
    let q0 = UnitQuaternion::from_euler_angles(0.5, -0.3, 1.2);
    let mut truth = Truth::new(
        &cfg,
        SensorTruth::matching(&cfg),
        q0,
        Vector3::new(0.003, -0.002, 0.0035),
        7,
    );
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    filter
        .initialise_from_star_tracker(truth.epoch(), &truth.star_tracker())
        .expect("init");
    // Every sensor at every step; inputs prepared before counting.
    let periods = SensorPeriods {
        star_tracker: 1,
        magnetometer: 1,
        sun: 1,
    };
    let steps: Vec<_> = (1..=200)
        .map(|k| {
            let torque = known_torque(truth.t_s);
            truth.advance(0.5);
            (
                truth.epoch(),
                torque,
                truth.measurements(k, &periods),
                truth.refs(),
            )
        })
        .collect();
    let mut accepted = 0;
    let mut restored = true;
    ARMED.with(|a| a.set(true));
    for (t, torque, meas, refs) in &steps {
        let report = filter.step(*t, torque, meas, refs);
        if let Some(estimate) = filter.estimate() {
            restored &= filter.restore(&estimate).is_ok();
        }
        if let Ok(r) = report {
            accepted += [r.star_tracker, r.magnetometer, r.sun]
                .iter()
                .filter(|u| matches!(u, Some(Ok(UpdateOutcome::Accepted { .. }))))
                .count();
        }
    }
    ARMED.with(|a| a.set(false));
    let allocations = ALLOCATIONS.with(Cell::get);
    // Control: the counter does see an allocation made while armed.
    ARMED.with(|a| a.set(true));
    drop(std::hint::black_box(Box::new(42u64)));
    ARMED.with(|a| a.set(false));
    assert_eq!(
        ALLOCATIONS.with(Cell::get),
        allocations + 1,
        "the counting allocator is not counting"
    );
    // The counted work really ran the full update path: 3 accepted updates per step, and a
    // restore of the estimate (critical data store round trip) after each.
    assert!(restored);
    assert_eq!(accepted, 3 * steps.len());
    assert_eq!(
        allocations,
        0,
        "{allocations} heap allocations in {} steps",
        steps.len()
    );
}
