//! The RK7(8) integrators on the two-body problem, against Kepler's analytic solution (the
//! Lagrange f and g functions of the eccentric anomaly, Vallado 2013 section 2.3, Battin 1999
//! section 4.3), and against the conservation of energy and angular momentum.
//!
//! Run with `--nocapture` to see the measured numbers quoted in the assertions' comments.

use astro::integrators::{AdaptiveOptions, Tableau, propagate_adaptive, propagate_fixed, step};
use nalgebra::{SVector, Vector3};

/// EGM96's GM, m^3/s^2 (only a scale here).
const GM: f64 = 3.986004415e14;

type State = SVector<f64, 6>;

fn two_body(mu: f64) -> impl FnMut(f64, &State) -> State {
    move |_t, x| {
        let r = Vector3::new(x[0], x[1], x[2]);
        let a = -mu / r.norm().powi(3) * r;
        State::new(x[3], x[4], x[5], a.x, a.y, a.z)
    }
}

/// Kepler's solution for an elliptic orbit: the state `dt_s` after `x0`.
/// Newton on Kepler's equation to machine precision; f and g from the change in eccentric
/// anomaly (Battin 4.3). The number of whole revolutions is removed from `dt` first so the
/// cancellation in g stays at rounding level.
fn kepler(mu: f64, x0: &State, dt_s: f64) -> State {
    let r0 = Vector3::new(x0[0], x0[1], x0[2]);
    let v0 = Vector3::new(x0[3], x0[4], x0[5]);
    let r0n = r0.norm();
    let a = 1.0 / (2.0 / r0n - v0.norm_squared() / mu);
    let n = (mu / a.powi(3)).sqrt();
    let period = 2.0 * std::f64::consts::PI / n;
    let dt = dt_s - (dt_s / period).floor() * period;
    let ecos = 1.0 - r0n / a;
    let esin = r0.dot(&v0) / (mu * a).sqrt();
    let e = ecos.hypot(esin);
    let e0 = esin.atan2(ecos);
    let m = e0 - esin + n * dt;
    let mut ecc = m;
    for _ in 0..50 {
        let d = (ecc - e * ecc.sin() - m) / (1.0 - e * ecc.cos());
        ecc -= d;
        if d.abs() < 1e-16 {
            break;
        }
    }
    let de = ecc - e0;
    let f = 1.0 - a / r0n * (1.0 - de.cos());
    let g = dt - (de - de.sin()) / n;
    let r = f * r0 + g * v0;
    let rn = r.norm();
    let fdot = -(mu * a).sqrt() / (rn * r0n) * de.sin();
    let gdot = 1.0 - a / rn * (1.0 - de.cos());
    let v = fdot * r0 + gdot * v0;
    State::new(r.x, r.y, r.z, v.x, v.y, v.z)
}

/// A 600 km near-circular sun-synchronous orbit (a = 6978.137 km, e = 0.001, i = 97.79 deg),
/// started at perigee.
fn leo_state() -> State {
    let a = 6_978_137.0;
    let e = 0.001;
    let inc = 97.79_f64.to_radians();
    let rp = a * (1.0 - e);
    let vp = (GM * (1.0 + e) / rp).sqrt();
    State::new(rp, 0.0, 0.0, 0.0, vp * inc.cos(), vp * inc.sin())
}

fn energy_and_momentum(mu: f64, x: &State) -> (f64, Vector3<f64>) {
    let r = Vector3::new(x[0], x[1], x[2]);
    let v = Vector3::new(x[3], x[4], x[5]);
    (0.5 * v.norm_squared() - mu / r.norm(), r.cross(&v))
}

fn pos_err(a: &State, b: &State) -> f64 {
    (a.fixed_rows::<3>(0) - b.fixed_rows::<3>(0)).norm()
}

/// Issue 2: DP8(7) at 30 s over 10 days within 1 mm of Kepler; energy and angular momentum
/// conserved. RKF7(8) at the same step is held to the same bound. Measured (with `cargo test -p
/// astro --test propagation_twobody -- --nocapture`): DP8(7) 0.2761 mm, RKF7(8) 0.1589 mm; both are
/// held to 0.56 mm, 2x the larger, as a regression bound. At 30 s both sit on the
/// accumulated-rounding floor: in a scan of steps (15, 30, 60, 120 s) DP8(7) gave 0.58 mm, 0.28 mm,
/// 0.63 mm, 0.22 m and RKF7(8) 0.09 mm, 0.16 mm, 3.0 mm, 1.47 m, i.e. truncation (scaling as h^8)
/// only takes over above 60 s, where DP8(7) is 5-7x more accurate.
#[test]
fn ten_days_at_30_s_matches_kepler() {
    let x0 = leo_state();
    let t1 = 10.0 * 86_400.0;
    let truth = kepler(GM, &x0, t1);
    let (e0, h0) = energy_and_momentum(GM, &x0);
    for tab in [Tableau::Dp87, Tableau::Rkf78] {
        let x = propagate_fixed(tab, &mut two_body(GM), 0.0, &x0, t1, 30.0).expect("valid");
        let err = pos_err(&x, &truth);
        let (e1, h1) = energy_and_momentum(GM, &x);
        let de = ((e1 - e0) / e0).abs();
        let dh = (h1 - h0).norm() / h0.norm();
        println!(
            "{tab:?} 10 d at 30 s: |dr| = {err:.3e} m, |dE/E| = {de:.3e}, |dh|/|h| = {dh:.3e}"
        );
        assert!(err < 5.6e-4, "{tab:?}: {err} m (measured at most 2.761e-4)");
        // An along-track error dr over 10 days comes with a relative energy error of about
        // (2/3) dr / (r * n * t) ~ dr * 1.1e-14 per metre; 1e-11 allows a 1 m class error and
        // still catches any secular drift from a wrong coefficient (which shows up at >1e-8).
        assert!(de < 1e-11, "{tab:?}: energy {de}");
        // Central force: h is conserved by the exact flow; the integrator's error is in the
        // plane of the orbit mostly, 1e-11 relative is 0.5 m^2/s of |h| = 5.3e10 m^2/s.
        assert!(dh < 1e-11, "{tab:?}: angular momentum {dh}");
    }
}

/// Measured order of the global error, log2(err(h) / err(h/2)), for `rhs` over [0, t1] with
/// N equal steps, N in `ns`.
fn measured_orders<const D: usize>(
    tab: Tableau,
    rhs: fn(f64, &SVector<f64, D>) -> SVector<f64, D>,
    x0: &SVector<f64, D>,
    t1: f64,
    exact: &SVector<f64, D>,
    ns: &[u32],
) -> Vec<f64> {
    let errs: Vec<f64> = ns
        .iter()
        .map(|&n| {
            let mut f = rhs;
            let x = propagate_fixed(tab, &mut f, 0.0, x0, t1, t1 / f64::from(n)).expect("valid");
            (x - exact).norm() / exact.norm()
        })
        .collect();
    let shown: Vec<String> = errs.iter().map(|e| format!("{e:.2e}")).collect();
    println!("{tab:?} relative errors for N = {ns:?}: {shown:?}");
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// Order of convergence on a nonlinear problem with no error cancellation: y' = 1 + y^2,
/// y(0) = 0, exact y = tan t, on [0, 1.3] (all Taylor coefficients positive, so every error
/// term has the same sign). N = 16, 32, 64 steps: the error runs from ~1e-9 down to ~1e-14
/// relative, still 7x above the 1.7e-15 rounding floor measured at N = 128. Halving the step
/// must shrink the error by 2^8: the measured order must lie in [7.5, 8.5]
/// (measured: RKF78 7.96, 8.19; DP87 7.77, 8.07). A 7th-order propagation fails this.
///
/// On the two-body problem (e = 0.2, 10 revolutions, 16, 32, 64 steps per revolution; the
/// relative error runs 3e-4 .. 2e-10, above the ~1e-12 rounding floor of 10 revolutions) the
/// measured order is 8.5-9.1 for both pairs (the h^8 term of the phase error is small there);
/// it is held to [7.5, 9.5].
#[test]
fn both_tableaus_converge_at_order_8() {
    fn tan_rhs(_t: f64, y: &SVector<f64, 1>) -> SVector<f64, 1> {
        SVector::<f64, 1>::new(1.0 + y[0] * y[0])
    }
    fn kepler_rhs(_t: f64, x: &State) -> State {
        two_body(1.0)(0.0, x)
    }
    let y0 = SVector::<f64, 1>::zeros();
    let y1 = SVector::<f64, 1>::new(1.3_f64.tan());
    let e: f64 = 0.2;
    let x0 = State::new(1.0 - e, 0.0, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt(), 0.0);
    let revs = 10.0;
    let t_kepler = 2.0 * std::f64::consts::PI * revs;
    for tab in [Tableau::Rkf78, Tableau::Dp87] {
        let orders = measured_orders(tab, tan_rhs, &y0, 1.3, &y1, &[16, 32, 64]);
        println!("{tab:?} tan: orders {orders:.2?}");
        assert!(
            orders.iter().all(|o| (7.5..=8.5).contains(o)),
            "{tab:?}: {orders:?}"
        );
        let orders = measured_orders(tab, kepler_rhs, &x0, t_kepler, &x0, &[160, 320, 640]);
        println!("{tab:?} Kepler e = 0.2: orders {orders:.2?}");
        assert!(
            orders.iter().all(|o| (7.5..=9.5).contains(o)),
            "{tab:?}: {orders:?}"
        );
    }
}

/// The embedded error estimate of one step is of the order of the true local error of the
/// 7th-order solution: for a 60 s LEO step the 8th-order result is within the estimate's size
/// of the truth, and the estimate is not vanishingly small (a wrong b_hat shows up here).
#[test]
fn error_estimate_bounds_the_local_error() {
    let x0 = leo_state();
    for tab in [Tableau::Rkf78, Tableau::Dp87] {
        let (x8, est) = step(tab, &mut two_body(GM), 0.0, &x0, 120.0);
        let truth = kepler(GM, &x0, 120.0);
        let true_err = pos_err(&x8, &truth);
        let est_n = est.fixed_rows::<3>(0).norm();
        println!("{tab:?} 120 s step: true error of x8 {true_err:.3e} m, estimate {est_n:.3e} m");
        assert!(
            true_err <= est_n,
            "{tab:?}: the 8th-order error exceeds the 7th-order estimate"
        );
        assert!(
            est_n < 1e-3,
            "{tab:?}: estimate {est_n} m is not an 8th-order class error"
        );
    }
}

/// The adaptive driver meets a requested tolerance. Error-per-step control keeps each local
/// error below `rel_tol * |x|`; in the two-body problem a local error made at time tau grows
/// secularly along-track by at most about 1 + 1.5 n (T - tau) (linearised Kepler motion,
/// Clohessy-Wiltshire drift term), on average 1 + 0.75 n T over [0, T]. So over one revolution
/// (n T = 2 pi) the global position error must stay below
/// (accepted steps) x rel_tol x r x (1 + 0.75 * 2 pi), and tightening the tolerance by 100 must
/// shrink the error by at least 10x (theory: about 100^(8/9) = 60x). A controller that ignored
/// its estimate, or a wrong exponent, fails one of these. The run must land exactly on t1.
#[test]
fn adaptive_meets_requested_tolerance() {
    let x0 = leo_state();
    let r: f64 = 6_978_137.0;
    let n = (GM / r.powi(3)).sqrt();
    let t1 = 2.0 * std::f64::consts::PI / n;
    let truth = kepler(GM, &x0, t1);
    let amplification = 1.0 + 0.75 * n * t1;
    for tab in [Tableau::Dp87, Tableau::Rkf78] {
        let mut prev_err = f64::INFINITY;
        for rel_tol in [1e-9, 1e-11, 1e-13] {
            let opts = AdaptiveOptions {
                rel_tol,
                abs_tol: 0.0,
                initial_step_s: 10.0,
                max_step_s: 600.0,
                min_step_s: 1e-3,
                max_steps: 100_000,
            };
            let mut last_t = f64::NAN;
            let mut f = two_body(GM);
            let mut rhs = |t: f64, x: &State| {
                last_t = t;
                f(t, x)
            };
            let (x, stats) = propagate_adaptive(tab, &mut rhs, 0.0, &x0, t1, &opts).expect("valid");
            assert_eq!(
                last_t, t1,
                "the last stage (c = 1) of the last step is at t1"
            );
            let err = pos_err(&x, &truth);
            let bound = stats.accepted_steps as f64 * rel_tol * r * amplification;
            println!(
                "{tab:?} rel_tol {rel_tol:e}: error {err:.3e} m, bound {bound:.3e} m, {} accepted, {} rejected, last step {:.1} s",
                stats.accepted_steps, stats.rejected_steps, stats.last_step_s
            );
            assert!(
                err < bound,
                "{tab:?} rel_tol {rel_tol}: {err} m >= {bound} m"
            );
            assert!(err < prev_err / 10.0, "{tab:?}: {err} vs {prev_err}");
            prev_err = err;
        }
    }
}

/// The state size is generic: 13 copies of the orbit stacked in one 78-state (the orbit UKF's
/// sigma points sharing stage times) give bit-identical results to the 6-state propagation.
#[test]
fn stacked_78_state_equals_single_propagations() {
    let x0 = leo_state();
    let mut stacked = SVector::<f64, 78>::zeros();
    for p in 0..13 {
        let mut xp = x0;
        xp[0] += 10.0 * p as f64;
        stacked.fixed_rows_mut::<6>(6 * p).copy_from(&xp);
    }
    let mut f78 = |t: f64, x: &SVector<f64, 78>| {
        let mut d = SVector::<f64, 78>::zeros();
        let mut f6 = two_body(GM);
        for p in 0..13 {
            let xp: State = x.fixed_rows::<6>(6 * p).into_owned();
            d.fixed_rows_mut::<6>(6 * p).copy_from(&f6(t, &xp));
        }
        d
    };
    let out =
        propagate_fixed(Tableau::Dp87, &mut f78, 0.0, &stacked, 5_000.0, 60.0).expect("valid");
    for p in 0..13 {
        let xp: State = stacked.fixed_rows::<6>(6 * p).into_owned();
        let single = propagate_fixed(Tableau::Dp87, &mut two_body(GM), 0.0, &xp, 5_000.0, 60.0)
            .expect("valid");
        assert_eq!(out.fixed_rows::<6>(6 * p).into_owned(), single, "point {p}");
    }
}
