//! A counting global allocator proves that an orbit step (60 s prediction with EGM96 18x18,
//! Sun, Moon, drag, SRP, plus a GPS update with the full frame conversion), a rejected fix
//! and `estimate_at` do not touch the heap once the filter is built.
#![allow(unsafe_code)] // the GlobalAlloc impl below; it only forwards to the system allocator

mod common;

use astro::forces::ForceModel;
use common::*;
use orbit_ukf::{GpsMeasurement, OrbitUkf};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call unchanged to `System`, only counting allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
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

    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for fix in &fixes {
        filter.update_gps(fix).expect("fix accepted");
        let _ = filter.update_gps(&nan_fix);
        let _ = filter
            .estimate_at(filter.epoch().plus_seconds(120.0))
            .expect("estimate");
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(allocations, 0, "heap allocations in 30 orbit steps");
    assert_eq!(filter.engine_stats().accepted, 30);
}
