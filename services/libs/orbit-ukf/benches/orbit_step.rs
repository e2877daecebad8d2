//! One orbit-filter step: a 60 s prediction of the 13 sigma points (EGM96 18x18, Sun, Moon,
//! US76 drag, SRP; RK7(8) at 60 s; one environment evaluation per RK stage for all points)
//! followed by a GPS update (ECEF -> GCRF with the full IAU 2006/2000B chain, R mapping,
//! Cholesky gain). Fixes come from a precomputed truth.
//!
//! Run: `cargo bench -p orbit-ukf --bench orbit_step`.

use astro::forces::ForceModel;
use astro::frames::{EarthOrientation, state_gcrf_to_itrf};
use astro::integrators::{Tableau, propagate_fixed};
use astro::time::Epoch;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::SVector;
use orbit_ukf::{GpsMeasurement, OrbitUkf, OrbitUkfConfig};
use std::hint::black_box;
use std::time::{Duration, Instant};

const STEPS: usize = 1440; // one day of 60 s steps

fn config() -> OrbitUkfConfig {
    OrbitUkfConfig::seam(EarthOrientation {
        ut1_utc_s: 0.05,
        xp_rad: 1e-6,
        yp_rad: 2e-6,
    })
}

/// Noise-free fixes every 60 s along the filter's own force model (a circular 600 km polar
/// orbit), so every update is accepted.
fn fixes(t0: Epoch) -> Vec<GpsMeasurement> {
    let model = ForceModel::new(&config().forces).expect("forces");
    let eop = config().forces.eop;
    let v = (3.986_004_418e14f64 / 6_978_137.0).sqrt();
    let mut x = SVector::<f64, 6>::new(6_978_137.0, 0.0, 0.0, 0.0, v * 0.1, v * 0.995);
    let mut f = |t: f64, s: &SVector<f64, 6>| {
        let env = model.environment(t0.plus_seconds(t));
        let (r, vel) = (
            s.fixed_rows::<3>(0).into_owned(),
            s.fixed_rows::<3>(3).into_owned(),
        );
        let a = model.accel_eci(&env, &r, &vel);
        SVector::<f64, 6>::new(vel.x, vel.y, vel.z, a.x, a.y, a.z)
    };
    let mut out = Vec::with_capacity(STEPS + 1);
    for k in 0..=STEPS {
        let t_s = 60.0 * k as f64;
        if k > 0 {
            x = propagate_fixed(Tableau::Rkf78, &mut f, t_s - 60.0, &x, t_s, 60.0)
                .expect("propagation");
        }
        let t = t0.plus_seconds(t_s);
        let (r, vel) = state_gcrf_to_itrf(
            t,
            &eop,
            &x.fixed_rows::<3>(0).into_owned(),
            &x.fixed_rows::<3>(3).into_owned(),
        );
        out.push(GpsMeasurement {
            gps_time_s: t.gps_seconds(),
            r_ecef_m: r,
            v_ecef_m_s: vel,
        });
    }
    out
}

fn orbit_step(c: &mut Criterion) {
    let t0 = Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid date");
    let fixes = fixes(t0);
    let config = config();
    c.bench_function(
        "orbit step: 60 s predict + GPS update (18x18, Sun, Moon, drag, SRP)",
        |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut filter = OrbitUkf::from_first_fix(&config, &fixes[0], 1.0).expect("filter");
                let mut next = 1;
                for _ in 0..iters {
                    if next == fixes.len() {
                        filter = OrbitUkf::from_first_fix(&config, &fixes[0], 1.0).expect("filter");
                        next = 1;
                    }
                    let start = Instant::now();
                    black_box(
                        filter
                            .update_gps(black_box(&fixes[next]))
                            .expect("accepted"),
                    );
                    total += start.elapsed();
                    next += 1;
                }
                total
            })
        },
    );
}

/// The prediction alone: `estimate_at(epoch + 60 s)` (a copy of the engine, 13 points through
/// one 60 s RK7(8) step). The update's share is the difference to `orbit_step`.
fn orbit_predict(c: &mut Criterion) {
    let t0 = Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid date");
    let fixes = fixes(t0);
    let filter = OrbitUkf::from_first_fix(&config(), &fixes[0], 1.0).expect("filter");
    let t = t0.plus_seconds(60.0);
    c.bench_function(
        "orbit predict: 60 s, 13 points (18x18, Sun, Moon, drag, SRP)",
        |b| b.iter(|| black_box(filter.estimate_at(black_box(t)).expect("estimate"))),
    );
}

criterion_group!(benches, orbit_step, orbit_predict);
criterion_main!(benches);
