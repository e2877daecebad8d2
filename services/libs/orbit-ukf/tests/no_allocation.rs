//! The counting global allocator of `test-support` proves that an orbit step (60 s prediction
//! with EGM96 18x18, Sun, Moon, drag, SRP, plus a GPS update with the full frame conversion), a
//! rejected fix, `estimate_at` and `restore` do not touch the heap once the filter is built,
//! with a control allocation proving that the counter counts.

use astro::forces::ForceModel;
use orbit_ukf::{GpsMeasurement, OrbitUkf};
use test_support::CountingAllocator;
use test_support::orbit::*;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator::new();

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
    let allocations = ALLOCATOR.count(|| {
        for fix in &fixes {
            accepted_all &= filter.update_gps(fix).is_ok();
            let _ = filter.update_gps(&nan_fix);
            let _ = filter.estimate_at(filter.epoch().plus_seconds(120.0));
            let (epoch, x, p) = (filter.epoch(), *filter.state(), *filter.covariance());
            accepted_all &= filter.restore(epoch, &x, &p).is_ok();
        }
    });
    // Control: one box made while armed is seen, so the zero below is a measurement.
    let control = ALLOCATOR.count(|| drop(std::hint::black_box(Box::new(42u64))));
    assert_eq!(control, 1, "the counting allocator is not counting");
    assert_eq!(allocations, 0, "heap allocations in 30 orbit steps");
    assert!(accepted_all);
    assert_eq!(filter.engine_stats().accepted, 30);
    assert_eq!(filter.stats().rejected_non_finite, 30);
}
