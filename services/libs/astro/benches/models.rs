//! Cost of the astro models on this machine (issue 2): one EGM96 18x18 acceleration, one full
//! force-model evaluation (environment + acceleration), one IGRF-13 evaluation, one GCRF ->
//! ITRF rotation (full IAU 2006/2000B and cached), one RK7(8) step of the orbit, and a one-day
//! propagation (EGM96 18x18, Sun, Moon; DP8(7) at 30 s, and adaptive at rel_tol 1e-11 and 1e-13).
//!
//! Run: `cargo bench -p astro --bench models` (add `-- --quick` for a short run).

use astro::forces::{ForceModel, parse_force_list};
use astro::frames::{self, EarthOrientation, FrameCache};
use astro::gravity::Geopotential;
use astro::igrf::Igrf;
use astro::integrators::{AdaptiveOptions, Tableau, propagate_adaptive, propagate_fixed, step};
use astro::time::Epoch;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{SVector, Vector3};
use std::hint::black_box;

fn epoch() -> Epoch {
    Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid epoch")
}

/// The SEAM orbit's initial state (see tests/propagation_satkit.rs).
fn seam_state() -> SVector<f64, 6> {
    SVector::<f64, 6>::new(
        -4_856_314.565,
        5_011_048.277,
        0.0,
        735.638,
        712.923,
        7488.118,
    )
}

fn models(c: &mut Criterion) {
    let t = epoch();
    let eop = EarthOrientation {
        ut1_utc_s: 0.0594,
        xp_rad: 2.9e-7,
        yp_rad: 1.88e-6,
    };
    let r_ecef = Vector3::new(4_000_000.0, 3_000_000.0, 4_500_000.0);

    let g18 = Geopotential::egm96(18, 18).expect("table");
    c.bench_function("egm96 18x18 acceleration", |b| {
        b.iter(|| g18.accel_ecef(black_box(&r_ecef)))
    });

    let cfg = parse_force_list("egm96:18,sun,moon,drag,srp").expect("valid list");
    let full_model = ForceModel::new(&cfg).expect("valid model");
    let x = seam_state();
    let (r, v) = (
        x.fixed_rows::<3>(0).into_owned(),
        x.fixed_rows::<3>(3).into_owned(),
    );
    let mut k = 0.0;
    c.bench_function(
        "force model: environment + accel (18x18, sun, moon, drag, srp)",
        |b| {
            b.iter(|| {
                k += 1.0;
                let env = full_model.environment(t.plus_seconds(black_box(k * 1e-3)));
                full_model.accel_eci(&env, black_box(&r), black_box(&v))
            })
        },
    );
    let env = full_model.environment(t);
    c.bench_function("force model: accel only, shared environment", |b| {
        b.iter(|| full_model.accel_eci(&env, black_box(&r), black_box(&v)))
    });

    let igrf = Igrf::new(13).expect("degree 13");
    c.bench_function("igrf-14 degree 13, geodetic NED", |b| {
        b.iter(|| {
            igrf.field_ned_geodetic(
                black_box(t),
                black_box(0.7),
                black_box(0.2),
                black_box(600e3),
            )
        })
    });

    c.bench_function("gcrf->itrf full IAU 2006/2000B", |b| {
        b.iter(|| frames::gcrf_to_itrf(black_box(t), &eop))
    });
    let cache = FrameCache::new(t, eop);
    c.bench_function("gcrf->itrf cached", |b| {
        b.iter(|| cache.gcrf_to_itrf(black_box(t.plus_seconds(600.0))))
    });

    let orbit_cfg = parse_force_list("egm96:18,sun,moon").expect("valid list");
    let orbit_model = ForceModel::new(&orbit_cfg).expect("valid model");
    let mut rhs = |t_s: f64, x: &SVector<f64, 6>| {
        let env = orbit_model.environment(t.plus_seconds(t_s));
        let a = orbit_model.accel_eci(
            &env,
            &x.fixed_rows::<3>(0).into_owned(),
            &x.fixed_rows::<3>(3).into_owned(),
        );
        SVector::<f64, 6>::new(x[3], x[4], x[5], a.x, a.y, a.z)
    };
    c.bench_function("rk7(8) fehlberg step, 30 s (18x18, sun, moon)", |b| {
        b.iter(|| step(Tableau::Rkf78, &mut rhs, 0.0, black_box(&x), 30.0))
    });
    let mut group = c.benchmark_group("propagation");
    group.sample_size(10);
    group.bench_function("1 day dp8(7) 30 s (18x18, sun, moon)", |b| {
        b.iter(|| propagate_fixed(Tableau::Dp87, &mut rhs, 0.0, black_box(&x), 86_400.0, 30.0))
    });
    // Adaptive: at rel_tol 1e-11 the final state is 2 mm from satkit's rel 1e-14 run (about
    // 820 steps), at 1e-13 (the truth's setting in tests/propagation_satkit.rs) 2.7 mm, model
    // limited (about 1480 steps). Measured once with a scratch run of both tolerances.
    for rel_tol in [1e-11, 1e-13] {
        let opts = AdaptiveOptions {
            rel_tol,
            abs_tol: 0.0,
            ..AdaptiveOptions::default()
        };
        group.bench_function(
            format!("1 day dp8(7) adaptive rel_tol {rel_tol:e} (18x18, sun, moon)"),
            |b| {
                b.iter(|| {
                    propagate_adaptive(Tableau::Dp87, &mut rhs, 0.0, black_box(&x), 86_400.0, &opts)
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, models);
criterion_main!(benches);
