//! Cost of one attitude-filter step: predict 0.5 s (11 simplex points, DP8(7) RK) plus the
//! star-tracker, magnetometer and Sun updates; of the prediction alone; and of the reference
//! vectors (low-precision Sun, conical eclipse, full GCRF->ITRF, IGRF degree 13).
//! Reference for scale (issue 3): filterpy takes about 8.5 ms for a 9-state simplex step.

use std::hint::black_box;

use astro::frames::EarthOrientation;
use attitude_ukf::reference::ReferenceModel;
use attitude_ukf::{AttitudeConfig, AttitudeUkf};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::{UnitQuaternion, Vector3};
use test_support::attitude::{SensorPeriods, SensorTruth, Truth, known_torque};

fn bench_step(c: &mut Criterion) {
    let cfg = AttitudeConfig::seam();
    let q0 = UnitQuaternion::from_euler_angles(0.5, -0.3, 1.2);
    let mut truth = Truth::new(
        &cfg,
        SensorTruth::matching(&cfg),
        q0,
        Vector3::new(0.003, -0.002, 0.0035),
        11,
    );
    let mut filter = AttitudeUkf::new(&cfg).expect("valid config");
    filter
        .initialise_from_star_tracker(truth.epoch(), &truth.star_tracker())
        .expect("init");
    let all = SensorPeriods {
        star_tracker: 1,
        magnetometer: 1,
        sun: 1,
    };
    // Converge first so the benchmark measures the steady state.
    for k in 1..=100 {
        let torque = known_torque(truth.t_s);
        truth.advance(0.5);
        let meas = truth.measurements(k, &all);
        filter
            .step(truth.epoch(), &torque, &meas, &truth.refs())
            .expect("step");
    }
    let torque = known_torque(truth.t_s);
    truth.advance(0.5);
    let (t, meas, refs) = (truth.epoch(), truth.measurements(0, &all), truth.refs());
    c.bench_function(
        "attitude step: predict 0.5 s + star tracker + magnetometer + sun",
        |b| {
            b.iter_batched_ref(
                || filter.clone(),
                |f| black_box(f.step(t, &torque, &meas, &refs)),
                BatchSize::SmallInput,
            )
        },
    );
    c.bench_function("attitude predict 0.5 s only", |b| {
        b.iter_batched_ref(
            || filter.clone(),
            |f| black_box(f.predict(t, &torque)),
            BatchSize::SmallInput,
        )
    });
    let model = ReferenceModel::new(13, EarthOrientation::default()).expect("igrf");
    let r_eci = truth.position_eci_m();
    c.bench_function("reference vectors (sun, eclipse, IGRF 13 in GCRF)", |b| {
        b.iter(|| black_box(model.evaluate(black_box(t), black_box(&r_eci))))
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
