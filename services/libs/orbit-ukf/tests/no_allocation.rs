//! A counting global allocator proves that an orbit step (60 s prediction with EGM96 18x18,
//! Sun, Moon, drag, SRP, plus a GPS update with the full frame conversion), a rejected fix
//! `estimate_at` and `restore` do not touch the heap once the filter is built, with a control allocation
//! proving that the counter counts.
#![allow(unsafe_code)] // the GlobalAlloc impl below; it only forwards to the system allocator

mod common;

use astro::forces::ForceModel;
use common::*;
use orbit_ukf::{GpsMeasurement, OrbitUkf};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// Counts the allocations of the current thread while it is armed (the harness's own threads
/// cannot disturb the count). `realloc` and `alloc_zeroed` keep their default methods, which
/// go through `alloc` and so are counted too.
struct Counting;

// SAFETY: every call forwards unchanged to `System`; the bookkeeping touches only
// const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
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
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Heap allocations made by `work` on this thread.
fn count_allocations(work: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    ARMED.with(|a| a.set(true));
    work();
    ARMED.with(|a| a.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn orbit_steps_do_not_allocate() {
    let t0 = t0();
    let mut truth = Truth::new(
        ForceModel::new(&filter_forces()).expect("forces"),
        t0,
        seam_initial_state(),
    );
    let mut receiver = Receiver::new(3, GPS_SIGMA_POSITION_M, GPS_SIGMA_VELOCITY_M_S);
    // Fixes are made before counting (the test's truth is not under test).
    let fixes: Vec<GpsMeasurement> = (1..=30)
        .map(|k| {
            let t = t0.plus_seconds(60.0 * f64::from(k));
            truth.advance_to(t);
            receiver.fix(t, &truth.state)
        })
        .collect();
    let mut filter = OrbitUkf::from_first_fix(
        &filter_config(filter_forces(), 1e-8),
        &receiver.fix(t0, &seam_initial_state()),
        1.0,
    )
    .expect("filter");
    let nan_fix = GpsMeasurement {
        gps_time_s: f64::NAN,
        ..fixes[0]
    };

    let mut accepted_all = true;
    let allocations = count_allocations(|| {
        for fix in &fixes {
            accepted_all &= filter.update_gps(fix).is_ok();
            let _ = filter.update_gps(&nan_fix);
            let _ = filter.estimate_at(filter.epoch().plus_seconds(120.0));
            let (epoch, x, p) = (filter.epoch(), *filter.state(), *filter.covariance());
            accepted_all &= filter.restore(epoch, &x, &p).is_ok();
        }
    });
    // Control: one box made while armed is seen, so the zero below is a measurement.
    let control = count_allocations(|| drop(std::hint::black_box(Box::new(42u64))));
    assert_eq!(control, 1, "the counting allocator is not counting");
    assert_eq!(allocations, 0, "heap allocations in 30 orbit steps");
    assert!(accepted_all);
    assert_eq!(filter.engine_stats().accepted, 30);
    assert_eq!(filter.stats().rejected_non_finite, 30);
}
