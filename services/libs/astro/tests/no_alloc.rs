//! Zero heap allocations per call: the counting global allocator of `test-support` wraps the
//! system allocator and counts, on the calling thread only, every allocation made while a
//! probe is armed.
//! Covered: EGM96 gravity, the full force model (environment + acceleration), IGRF, the
//! frame rotations (full and cached), one RK7(8) step of a 6-state and of a 78-state (13
//! stacked sigma points) system, and a fixed-step propagation.
//!
//! Each probe first runs the call once unarmed (so that any lazy one-time initialisation
//! outside the call's own work is not charged), then counts over 10 calls.

use astro::forces::{ForceModel, parse_force_list};
use astro::frames::{self, EarthOrientation, FrameCache};
use astro::gravity::Geopotential;
use astro::igrf::Igrf;
use astro::integrators::{Tableau, propagate_fixed, step};
use astro::time::Epoch;
use nalgebra::{SVector, Vector3};
use std::hint::black_box;
use test_support::CountingAllocator;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator::new();

/// Allocations made by 10 calls of `f` on this thread (after one warm-up call).
fn allocations(mut f: impl FnMut()) -> u64 {
    f();
    ALLOCATOR.count(|| {
        for _ in 0..10 {
            f();
        }
    })
}

fn epoch() -> Epoch {
    Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid epoch")
}

fn r_eci() -> Vector3<f64> {
    Vector3::new(-4_856_314.6, 5_011_048.3, 0.0)
}

fn v_eci() -> Vector3<f64> {
    Vector3::new(735.6, 712.9, 7488.1)
}

/// The probe itself must see allocations, or a zero below proves nothing.
#[test]
fn probe_detects_an_allocation() {
    let n = allocations(|| {
        black_box(vec![1.0_f64; 8]);
    });
    assert_eq!(n, 10);
}

#[test]
fn gravity_does_not_allocate() {
    let g = Geopotential::egm96(70, 70).expect("table");
    let r = Vector3::new(4_000_000.0, 3_000_000.0, 4_500_000.0);
    assert_eq!(
        allocations(|| {
            black_box(g.accel_ecef(black_box(&r)));
        }),
        0
    );
}

#[test]
fn force_model_does_not_allocate() {
    let cfg = parse_force_list("egm96:18,sun,moon,drag,srp").expect("valid list");
    let model = ForceModel::new(&cfg).expect("valid model");
    let t0 = epoch();
    let mut k = 0.0;
    // Walks 7 h per call, so the frame cache is rebuilt inside the counted calls too.
    let n = allocations(|| {
        k += 1.0;
        let env = model.environment(t0.plus_seconds(25_200.0 * k));
        black_box(model.accel_eci(&env, black_box(&r_eci()), &v_eci()));
    });
    assert_eq!(n, 0);
}

#[test]
fn igrf_does_not_allocate() {
    let igrf = Igrf::new(13).expect("degree 13");
    let t = epoch();
    let n = allocations(|| {
        black_box(igrf.field_ned_geodetic(t, 0.5, 1.0, 600e3).ok());
        black_box(igrf.field_ecef(t, &Vector3::new(6.9e6, 1e5, 2e5)).ok());
    });
    assert_eq!(n, 0);
}

#[test]
fn frames_do_not_allocate() {
    let t = epoch();
    let eop = EarthOrientation {
        ut1_utc_s: 0.06,
        xp_rad: 3e-7,
        yp_rad: 1.9e-6,
    };
    let cache = FrameCache::new(t, eop);
    let n = allocations(|| {
        black_box(frames::gcrf_to_itrf(black_box(t), &eop));
        black_box(frames::state_gcrf_to_itrf(t, &eop, &r_eci(), &v_eci()));
        black_box(cache.gcrf_to_itrf(black_box(t.plus_seconds(600.0))));
        black_box(frames::ecef_to_geodetic(&r_eci()));
    });
    assert_eq!(n, 0);
}

#[test]
fn integrator_steps_do_not_allocate() {
    let cfg = parse_force_list("egm96:18,sun,moon").expect("valid list");
    let model = ForceModel::new(&cfg).expect("valid model");
    let t0 = epoch();
    let mut rhs6 = |t_s: f64, x: &SVector<f64, 6>| {
        let env = model.environment(t0.plus_seconds(t_s));
        let a = model.accel_eci(
            &env,
            &x.fixed_rows::<3>(0).into_owned(),
            &x.fixed_rows::<3>(3).into_owned(),
        );
        SVector::<f64, 6>::new(x[3], x[4], x[5], a.x, a.y, a.z)
    };
    let r = r_eci();
    let v = v_eci();
    let x6 = SVector::<f64, 6>::new(r.x, r.y, r.z, v.x, v.y, v.z);
    assert_eq!(
        allocations(|| {
            black_box(step(Tableau::Rkf78, &mut rhs6, 0.0, &x6, 30.0));
        }),
        0
    );
    assert_eq!(
        allocations(|| {
            black_box(propagate_fixed(Tableau::Dp87, &mut rhs6, 0.0, &x6, 95.0, 30.0).ok());
        }),
        0
    );
    // 13 sigma points stacked into one 78-state sharing one environment per stage.
    let mut rhs78 = |t_s: f64, x: &SVector<f64, 78>| {
        let env = model.environment(t0.plus_seconds(t_s));
        let mut d = SVector::<f64, 78>::zeros();
        for p in 0..13 {
            let a = model.accel_eci(
                &env,
                &x.fixed_rows::<3>(6 * p).into_owned(),
                &x.fixed_rows::<3>(6 * p + 3).into_owned(),
            );
            d.fixed_rows_mut::<3>(6 * p)
                .copy_from(&x.fixed_rows::<3>(6 * p + 3));
            d.fixed_rows_mut::<3>(6 * p + 3).copy_from(&a);
        }
        d
    };
    let mut x78 = SVector::<f64, 78>::zeros();
    for p in 0..13 {
        x78.fixed_rows_mut::<6>(6 * p).copy_from(&x6);
        x78[6 * p] += 100.0 * p as f64;
    }
    assert_eq!(
        allocations(|| {
            black_box(step(Tableau::Dp87, &mut rhs78, 0.0, &x78, 60.0));
        }),
        0
    );
}
