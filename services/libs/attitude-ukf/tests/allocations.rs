//! Zero heap allocations per filter step (predict + star tracker, magnetometer and Sun
//! updates, and a restore of the estimate), counted by the global allocator wrapper of
//! `test-support`. The counter is per thread, so the test harness's own threads cannot disturb
//! it; only the filter calls run while it is armed.

use attitude_ukf::{AttitudeConfig, AttitudeUkf, UpdateOutcome};
use nalgebra::{UnitQuaternion, Vector3};
use test_support::CountingAllocator;
use test_support::attitude::{SensorPeriods, SensorTruth, Truth, known_torque};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator::new();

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
    let allocations = ALLOCATOR.count(|| {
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
    });
    // Control: the counter does see an allocation made while armed.
    assert_eq!(
        ALLOCATOR.count(|| drop(std::hint::black_box(Box::new(42u64)))),
        1,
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
