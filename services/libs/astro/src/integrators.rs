//! Embedded Runge-Kutta integrators of order 8 with a 7th-order error estimate.
//!
//! Two 13-stage tableaus:
//! - [`Tableau::Rkf78`]: Fehlberg 7(8), E. Fehlberg, "Classical fifth-, sixth-, seventh- and
//!   eighth-order Runge-Kutta formulas with stepsize control", NASA TR R-287 (1968), Table X
//!   (the tableau of Boost.odeint `runge_kutta_fehlberg78`). Its error estimate is
//!   `41/840 (k1 + k11 - k12 - k13) h`, identically zero when `f` depends on `t` only.
//! - [`Tableau::Dp87`]: Dormand-Prince 8(7) "RK8(7)13M", P. J. Prince and J. R. Dormand,
//!   "High order embedded Runge-Kutta formulae", J. Comput. Appl. Math. 7 (1981) 67-75
//!   (the rational approximations printed there, as in Hairer-Norsett-Wanner, Solving ODEs I).
//!
//! Both propagate the 8th-order solution (local extrapolation). Everything is generic over the
//! state size `N` through `SVector<f64, N>` and lives on the stack: no heap allocation per step
//! (13 stage vectors, 13 * N * 8 bytes: 8 KiB at N = 78).
//!
//! Time is `f64` seconds relative to an epoch chosen by the caller (`t_s`).

use crate::AstroError;
use nalgebra::SVector;

/// Number of stages of both tableaus.
const STAGES: usize = 13;

/// Which 13-stage embedded pair to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Tableau {
    /// Fehlberg 7(8), NASA TR R-287 (1968) Table X.
    Rkf78,
    /// Dormand-Prince 8(7) RK8(7)13M, Prince and Dormand (1981).
    Dp87,
}

/// A Butcher tableau: nodes `c`, strictly lower-triangular matrix `a`, 8th-order weights `b`
/// and error weights `e = b - b_hat` (b_hat the 7th-order weights).
#[derive(Debug)]
pub struct ButcherTableau {
    /// Nodes c_i (fraction of the step at which stage i is evaluated).
    pub c: [f64; STAGES],
    /// Stage coefficients a_ij (j < i; the rest are zero).
    pub a: [[f64; STAGES]; STAGES],
    /// Weights of the propagated 8th-order solution.
    pub b: [f64; STAGES],
    /// Weights of the 7th-order embedded solution.
    pub b_hat: [f64; STAGES],
}

const fn rkf78_tableau() -> ButcherTableau {
    let mut a = [[0.0; STAGES]; STAGES];
    a[1][0] = 2.0 / 27.0;
    a[2][0] = 1.0 / 36.0;
    a[2][1] = 1.0 / 12.0;
    a[3][0] = 1.0 / 24.0;
    a[3][2] = 1.0 / 8.0;
    a[4][0] = 5.0 / 12.0;
    a[4][2] = -25.0 / 16.0;
    a[4][3] = 25.0 / 16.0;
    a[5][0] = 1.0 / 20.0;
    a[5][3] = 1.0 / 4.0;
    a[5][4] = 1.0 / 5.0;
    a[6][0] = -25.0 / 108.0;
    a[6][3] = 125.0 / 108.0;
    a[6][4] = -65.0 / 27.0;
    a[6][5] = 125.0 / 54.0;
    a[7][0] = 31.0 / 300.0;
    a[7][4] = 61.0 / 225.0;
    a[7][5] = -2.0 / 9.0;
    a[7][6] = 13.0 / 900.0;
    a[8][0] = 2.0;
    a[8][3] = -53.0 / 6.0;
    a[8][4] = 704.0 / 45.0;
    a[8][5] = -107.0 / 9.0;
    a[8][6] = 67.0 / 90.0;
    a[8][7] = 3.0;
    a[9][0] = -91.0 / 108.0;
    a[9][3] = 23.0 / 108.0;
    a[9][4] = -976.0 / 135.0;
    a[9][5] = 311.0 / 54.0;
    a[9][6] = -19.0 / 60.0;
    a[9][7] = 17.0 / 6.0;
    a[9][8] = -1.0 / 12.0;
    a[10][0] = 2383.0 / 4100.0;
    a[10][3] = -341.0 / 164.0;
    a[10][4] = 4496.0 / 1025.0;
    a[10][5] = -301.0 / 82.0;
    a[10][6] = 2133.0 / 4100.0;
    a[10][7] = 45.0 / 82.0;
    a[10][8] = 45.0 / 164.0;
    a[10][9] = 18.0 / 41.0;
    a[11][0] = 3.0 / 205.0;
    a[11][5] = -6.0 / 41.0;
    a[11][6] = -3.0 / 205.0;
    a[11][7] = -3.0 / 41.0;
    a[11][8] = 3.0 / 41.0;
    a[11][9] = 6.0 / 41.0;
    a[12][0] = -1777.0 / 4100.0;
    a[12][3] = -341.0 / 164.0;
    a[12][4] = 4496.0 / 1025.0;
    a[12][5] = -289.0 / 82.0;
    a[12][6] = 2193.0 / 4100.0;
    a[12][7] = 51.0 / 82.0;
    a[12][8] = 33.0 / 164.0;
    a[12][9] = 12.0 / 41.0;
    a[12][11] = 1.0;
    ButcherTableau {
        c: [
            0.0,
            2.0 / 27.0,
            1.0 / 9.0,
            1.0 / 6.0,
            5.0 / 12.0,
            1.0 / 2.0,
            5.0 / 6.0,
            1.0 / 6.0,
            2.0 / 3.0,
            1.0 / 3.0,
            1.0,
            0.0,
            1.0,
        ],
        a,
        b: [
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            34.0 / 105.0,
            9.0 / 35.0,
            9.0 / 35.0,
            9.0 / 280.0,
            9.0 / 280.0,
            0.0,
            41.0 / 840.0,
            41.0 / 840.0,
        ],
        b_hat: [
            41.0 / 840.0,
            0.0,
            0.0,
            0.0,
            0.0,
            34.0 / 105.0,
            9.0 / 35.0,
            9.0 / 35.0,
            9.0 / 280.0,
            9.0 / 280.0,
            41.0 / 840.0,
            0.0,
            0.0,
        ],
    }
}

const fn dp87_tableau() -> ButcherTableau {
    let mut a = [[0.0; STAGES]; STAGES];
    a[1][0] = 1.0 / 18.0;
    a[2][0] = 1.0 / 48.0;
    a[2][1] = 1.0 / 16.0;
    a[3][0] = 1.0 / 32.0;
    a[3][2] = 3.0 / 32.0;
    a[4][0] = 5.0 / 16.0;
    a[4][2] = -75.0 / 64.0;
    a[4][3] = 75.0 / 64.0;
    a[5][0] = 3.0 / 80.0;
    a[5][3] = 3.0 / 16.0;
    a[5][4] = 3.0 / 20.0;
    a[6][0] = 29443841.0 / 614563906.0;
    a[6][3] = 77736538.0 / 692538347.0;
    a[6][4] = -28693883.0 / 1125000000.0;
    a[6][5] = 23124283.0 / 1800000000.0;
    a[7][0] = 16016141.0 / 946692911.0;
    a[7][3] = 61564180.0 / 158732637.0;
    a[7][4] = 22789713.0 / 633445777.0;
    a[7][5] = 545815736.0 / 2771057229.0;
    a[7][6] = -180193667.0 / 1043307555.0;
    a[8][0] = 39632708.0 / 573591083.0;
    a[8][3] = -433636366.0 / 683701615.0;
    a[8][4] = -421739975.0 / 2616292301.0;
    a[8][5] = 100302831.0 / 723423059.0;
    a[8][6] = 790204164.0 / 839813087.0;
    a[8][7] = 800635310.0 / 3783071287.0;
    a[9][0] = 246121993.0 / 1340847787.0;
    a[9][3] = -37695042795.0 / 15268766246.0;
    a[9][4] = -309121744.0 / 1061227803.0;
    a[9][5] = -12992083.0 / 490766935.0;
    a[9][6] = 6005943493.0 / 2108947869.0;
    a[9][7] = 393006217.0 / 1396673457.0;
    a[9][8] = 123872331.0 / 1001029789.0;
    a[10][0] = -1028468189.0 / 846180014.0;
    a[10][3] = 8478235783.0 / 508512852.0;
    a[10][4] = 1311729495.0 / 1432422823.0;
    a[10][5] = -10304129995.0 / 1701304382.0;
    a[10][6] = -48777925059.0 / 3047939560.0;
    a[10][7] = 15336726248.0 / 1032824649.0;
    a[10][8] = -45442868181.0 / 3398467696.0;
    a[10][9] = 3065993473.0 / 597172653.0;
    a[11][0] = 185892177.0 / 718116043.0;
    a[11][3] = -3185094517.0 / 667107341.0;
    a[11][4] = -477755414.0 / 1098053517.0;
    a[11][5] = -703635378.0 / 230739211.0;
    a[11][6] = 5731566787.0 / 1027545527.0;
    a[11][7] = 5232866602.0 / 850066563.0;
    a[11][8] = -4093664535.0 / 808688257.0;
    a[11][9] = 3962137247.0 / 1805957418.0;
    a[11][10] = 65686358.0 / 487910083.0;
    a[12][0] = 403863854.0 / 491063109.0;
    a[12][3] = -5068492393.0 / 434740067.0;
    a[12][4] = -411421997.0 / 543043805.0;
    a[12][5] = 652783627.0 / 914296604.0;
    a[12][6] = 11173962825.0 / 925320556.0;
    a[12][7] = -13158990841.0 / 6184727034.0;
    a[12][8] = 3936647629.0 / 1978049680.0;
    a[12][9] = -160528059.0 / 685178525.0;
    a[12][10] = 248638103.0 / 1413531060.0;
    ButcherTableau {
        c: [
            0.0,
            1.0 / 18.0,
            1.0 / 12.0,
            1.0 / 8.0,
            5.0 / 16.0,
            3.0 / 8.0,
            59.0 / 400.0,
            93.0 / 200.0,
            5490023248.0 / 9719169821.0,
            13.0 / 20.0,
            1201146811.0 / 1299019798.0,
            1.0,
            1.0,
        ],
        a,
        b: [
            14005451.0 / 335480064.0,
            0.0,
            0.0,
            0.0,
            0.0,
            -59238493.0 / 1068277825.0,
            181606767.0 / 758867731.0,
            561292985.0 / 797845732.0,
            -1041891430.0 / 1371343529.0,
            760417239.0 / 1151165299.0,
            118820643.0 / 751138087.0,
            -528747749.0 / 2220607170.0,
            1.0 / 4.0,
        ],
        b_hat: [
            13451932.0 / 455176623.0,
            0.0,
            0.0,
            0.0,
            0.0,
            -808719846.0 / 976000145.0,
            1757004468.0 / 5645159321.0,
            656045339.0 / 265891186.0,
            -3867574721.0 / 1518517206.0,
            465885868.0 / 322736535.0,
            53011238.0 / 667516719.0,
            2.0 / 45.0,
            0.0,
        ],
    }
}

static RKF78: ButcherTableau = rkf78_tableau();
static DP87: ButcherTableau = dp87_tableau();

impl Tableau {
    /// The coefficients of this pair.
    pub fn coefficients(self) -> &'static ButcherTableau {
        match self {
            Self::Rkf78 => &RKF78,
            Self::Dp87 => &DP87,
        }
    }
}

/// One step of size `h_s` from `(t_s, x)`.
///
/// Returns `(x_8, err)`: the 8th-order solution at `t_s + h_s` and the embedded error estimate
/// `x_8 - x_7`. 13 evaluations of `f(t, x) = dx/dt`. Allocation-free. The caller checks the
/// result for finiteness ([`propagate_fixed`] and [`propagate_adaptive`] do).
pub fn step<const N: usize>(
    tab: Tableau,
    f: &mut impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t_s: f64,
    x: &SVector<f64, N>,
    h_s: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let coef = tab.coefficients();
    let mut k = [SVector::<f64, N>::zeros(); STAGES];
    for i in 0..STAGES {
        let mut xi = *x;
        for (kj, &aij) in k.iter().zip(coef.a[i].iter()).take(i) {
            if aij != 0.0 {
                xi.axpy(h_s * aij, kj, 1.0);
            }
        }
        k[i] = f(t_s + coef.c[i] * h_s, &xi);
    }
    let mut x8 = *x;
    let mut err = SVector::<f64, N>::zeros();
    for (ki, (&bi, &bhi)) in k.iter().zip(coef.b.iter().zip(coef.b_hat.iter())) {
        if bi != 0.0 {
            x8.axpy(h_s * bi, ki, 1.0);
        }
        let ei = bi - bhi;
        if ei != 0.0 {
            err.axpy(h_s * ei, ki, 1.0);
        }
    }
    (x8, err)
}

/// Most steps one [`propagate_fixed`] call may take: 10^6 (30 days at 2.6 s, a day at
/// 0.0864 s; 1.3e7 force evaluations, about 20 s at the 1.5 us of one 18x18 acceleration).
/// A larger count is refused up front instead of running for hours (e.g. a 1 us step over a
/// day would be 8.6e10 steps).
pub const MAX_FIXED_STEPS: u64 = 1_000_000;

/// Fixed-step propagation from `(t0_s, x0)` to exactly `t1_s` (either direction).
///
/// Steps of `max_step_s` measured from `t0_s` (step k starts at `t0_s + k h`, so no drift
/// accumulates), the last one shortened to land on `t1_s` exactly; a remainder shorter than
/// 1e-9 of a step is merged into the previous step instead of making a tiny step. This is the
/// filters' propagation: every sigma point sees the same stage times.
///
/// Errors: non-finite times, `max_step_s` not finite and positive, more than
/// [`MAX_FIXED_STEPS`] steps ([`AstroError::TooManySteps`], refused before any step), a
/// non-finite state in or out (the loop stops at the first non-finite step).
pub fn propagate_fixed<const N: usize>(
    tab: Tableau,
    f: &mut impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t0_s: f64,
    x0: &SVector<f64, N>,
    t1_s: f64,
    max_step_s: f64,
) -> Result<SVector<f64, N>, AstroError> {
    check_common(t0_s, x0, t1_s, max_step_s)?;
    let span = t1_s - t0_s;
    let h = max_step_s.copysign(span);
    // Number of steps: the smallest n with n |h| >= |span|, minus one if the last would be tiny.
    let ratio = span / h;
    let mut n = ratio.ceil();
    if n - ratio > 1.0 - 1e-9 {
        n -= 1.0;
    }
    let n = n.max(if span == 0.0 { 0.0 } else { 1.0 });
    if n > MAX_FIXED_STEPS as f64 {
        return Err(AstroError::TooManySteps {
            required: n,
            max_steps: MAX_FIXED_STEPS,
        });
    }
    let n = n as u64;
    let mut x = *x0;
    for k in 0..n {
        let t_start = if k == 0 { t0_s } else { t0_s + k as f64 * h };
        let t_end = if k + 1 == n {
            t1_s
        } else {
            t0_s + (k + 1) as f64 * h
        };
        x = step(tab, f, t_start, &x, t_end - t_start).0;
        if !x.iter().all(|v| v.is_finite()) {
            return Err(AstroError::NonFinite("propagated state"));
        }
    }
    Ok(x)
}

/// Tolerances and limits of [`propagate_adaptive`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveOptions {
    /// Relative tolerance per component (of max(|x_i|, |x_i new|)).
    pub rel_tol: f64,
    /// Absolute tolerance per component, state units.
    pub abs_tol: f64,
    /// First trial step, s (magnitude; the sign follows the direction).
    pub initial_step_s: f64,
    /// Largest step magnitude, s.
    pub max_step_s: f64,
    /// Smallest step magnitude, s: a step that must shrink below it fails
    /// with [`AstroError::StepSizeTooSmall`] (the last step onto `t1` may be shorter).
    pub min_step_s: f64,
    /// Accepted plus rejected steps allowed before [`AstroError::MaxStepsExceeded`].
    pub max_steps: usize,
}

impl Default for AdaptiveOptions {
    /// rel 1e-12, abs 1e-6 (a micrometre for metres), first step 60 s, max step 300 s,
    /// min step 1e-6 s, 1 000 000 steps: truth-grade settings for a LEO orbit in SI units.
    fn default() -> Self {
        Self {
            rel_tol: 1e-12,
            abs_tol: 1e-6,
            initial_step_s: 60.0,
            max_step_s: 300.0,
            min_step_s: 1e-6,
            max_steps: 1_000_000,
        }
    }
}

/// What [`propagate_adaptive`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AdaptiveStats {
    /// Steps whose error was within tolerance.
    pub accepted_steps: usize,
    /// Steps retried with a smaller size.
    pub rejected_steps: usize,
    /// Evaluations of `f` (13 per tried step).
    pub evaluations: usize,
    /// Size of the last accepted step that was not cut short to land on `t1`, s.
    pub last_step_s: f64,
}

/// Safety factor of the step-size controller (Hairer-Norsett-Wanner I, II.4: 0.8-0.9).
const SAFETY: f64 = 0.9;
/// Largest shrink and growth of one step-size change (HNW I, II.4, facmin/facmax).
const SHRINK_LIMIT: f64 = 0.2;
const GROW_LIMIT: f64 = 5.0;
/// Exponents of the PI step-size controller for a local error of order 8 (Gustafsson 1991;
/// HNW II, IV.2: alpha = 0.7/k, beta = 0.4/k with k = 8).
const PI_ALPHA: f64 = 0.7 / 8.0;
const PI_BETA: f64 = 0.4 / 8.0;
/// Floor of the scaled error in the controller (a zero estimate means "grow at most").
const MIN_SCALED_ERROR: f64 = 1e-10;

/// Adaptive propagation from `(t0_s, x0)` to exactly `t1_s` with error control.
///
/// The scaled error is `err = max_i |err_i| / (abs_tol + rel_tol max(|x_i|, |x_new_i|))`
/// (infinity norm; the estimate is that of the 7th-order solution, whose local error is
/// O(h^8)). A step is accepted when `err <= 1`; the next size is then the PI controller's
/// `h * clamp(0.9 err^(-0.7/8) err_prev^(0.4/8), 0.2, 5)` (Gustafsson 1991; Hairer and Wanner,
/// Solving ODEs II, IV.2 eq. 2.43c), with no growth right after a rejection. A rejected step is
/// retried with `h * clamp(0.9 err^(-1/8), 0.2, 1)` (HNW I, II.4 eq. 4.13). Steps are bounded by
/// `max_step_s`; the last one is cut to land on `t1_s`. On the SEAM orbit (18x18, Sun, Moon)
/// the PI controller removed the 18 % rejected DP8(7) steps of the plain controller. Returns
/// the state at `t1_s` and statistics. Errors name the failure: bad options or input, step size below
/// `min_step_s`, more than `max_steps` steps, a non-finite state.
pub fn propagate_adaptive<const N: usize>(
    tab: Tableau,
    f: &mut impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t0_s: f64,
    x0: &SVector<f64, N>,
    t1_s: f64,
    opts: &AdaptiveOptions,
) -> Result<(SVector<f64, N>, AdaptiveStats), AstroError> {
    check_common(t0_s, x0, t1_s, opts.max_step_s)?;
    positive_finite(opts.initial_step_s, "initial_step_s")?;
    positive_finite(opts.min_step_s, "min_step_s")?;
    let tolerances_valid = opts.rel_tol.is_finite()
        && opts.abs_tol.is_finite()
        && opts.rel_tol >= 0.0
        && opts.abs_tol >= 0.0
        && opts.rel_tol + opts.abs_tol > 0.0;
    if !tolerances_valid {
        return Err(AstroError::OutOfRange {
            what: "rel_tol + abs_tol",
            value: opts.rel_tol + opts.abs_tol,
            min: f64::MIN_POSITIVE,
            max: f64::MAX,
        });
    }
    let direction = if t1_s >= t0_s { 1.0 } else { -1.0 };
    let mut stats = AdaptiveStats::default();
    let mut t = t0_s;
    let mut x = *x0;
    let mut h_mag = opts.initial_step_s.min(opts.max_step_s);
    let mut prev_scaled = 1.0_f64;
    let mut just_rejected = false;
    while t != t1_s {
        if stats.accepted_steps + stats.rejected_steps >= opts.max_steps {
            return Err(AstroError::MaxStepsExceeded {
                max_steps: opts.max_steps,
                t_s: t,
            });
        }
        let remaining = (t1_s - t).abs();
        let lands = h_mag >= remaining;
        let h = if lands { remaining } else { h_mag } * direction;
        let (x_new, err) = step(tab, f, t, &x, h);
        stats.evaluations += STAGES;
        let mut scaled = 0.0_f64;
        for i in 0..N {
            let scale = opts.abs_tol + opts.rel_tol * x[i].abs().max(x_new[i].abs());
            scaled = scaled.max((err[i] / scale).abs());
        }
        if !scaled.is_finite() || !x_new.iter().all(|v| v.is_finite()) {
            return Err(AstroError::NonFinite("propagated state"));
        }
        if scaled <= 1.0 {
            // PI control on accepted steps (Gustafsson 1991; HNW II, IV.2 eq. 2.43c) with
            // alpha = 0.7/8, beta = 0.4/8; no growth right after a rejection (HNW I, II.4).
            let err = scaled.max(MIN_SCALED_ERROR);
            let mut factor = SAFETY * err.powf(-PI_ALPHA) * prev_scaled.powf(PI_BETA);
            factor = factor.clamp(SHRINK_LIMIT, if just_rejected { 1.0 } else { GROW_LIMIT });
            prev_scaled = err;
            just_rejected = false;
            stats.accepted_steps += 1;
            t = if lands { t1_s } else { t + h };
            x = x_new;
            if !lands {
                stats.last_step_s = h_mag;
            }
            h_mag = (h.abs() * factor).min(opts.max_step_s);
        } else {
            stats.rejected_steps += 1;
            just_rejected = true;
            let factor = (SAFETY * scaled.powf(-1.0 / 8.0)).clamp(SHRINK_LIMIT, 1.0);
            h_mag = h.abs() * factor;
            if h_mag < opts.min_step_s {
                return Err(AstroError::StepSizeTooSmall {
                    t_s: t,
                    step_s: h_mag,
                });
            }
        }
    }
    Ok((x, stats))
}

fn positive_finite(v: f64, what: &'static str) -> Result<(), AstroError> {
    if !v.is_finite() {
        return Err(AstroError::NonFinite(what));
    }
    if v <= 0.0 {
        return Err(AstroError::OutOfRange {
            what,
            value: v,
            min: f64::MIN_POSITIVE,
            max: f64::MAX,
        });
    }
    Ok(())
}

fn check_common<const N: usize>(
    t0_s: f64,
    x0: &SVector<f64, N>,
    t1_s: f64,
    max_step_s: f64,
) -> Result<(), AstroError> {
    if !t0_s.is_finite() {
        return Err(AstroError::NonFinite("t0_s"));
    }
    if !t1_s.is_finite() {
        return Err(AstroError::NonFinite("t1_s"));
    }
    if !x0.iter().all(|v| v.is_finite()) {
        return Err(AstroError::NonFinite("initial state"));
    }
    positive_finite(max_step_s, "max_step_s")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step count above the cap is refused before any evaluation (a 1 us step over a day,
    /// 8.64e10 steps, used to run for hours), and the cap itself is still allowed.
    #[test]
    fn fixed_step_count_is_capped() {
        let calls = core::cell::Cell::new(0_u64);
        let mut f = |_t: f64, x: &SVector<f64, 1>| {
            calls.set(calls.get() + 1);
            -x
        };
        let x0 = SVector::<f64, 1>::new(1.0);
        let r = propagate_fixed(Tableau::Dp87, &mut f, 0.0, &x0, 86_400.0, 1e-6);
        assert_eq!(
            r,
            Err(AstroError::TooManySteps {
                required: 8.64e10,
                max_steps: MAX_FIXED_STEPS
            })
        );
        assert_eq!(calls.get(), 0);
        let at_cap = propagate_fixed(Tableau::Dp87, &mut f, 0.0, &x0, 1.0, 1e-6);
        assert!(at_cap.is_ok());
        assert_eq!(calls.get(), 13 * MAX_FIXED_STEPS);
        // Backwards the same.
        assert!(matches!(
            propagate_fixed(Tableau::Dp87, &mut f, 0.0, &x0, -86_400.0, 1e-6),
            Err(AstroError::TooManySteps { .. })
        ));
    }

    /// A right-hand side that blows up stops the loop at the first non-finite step.
    #[test]
    fn fixed_propagation_stops_at_the_first_non_finite_step() {
        let calls = core::cell::Cell::new(0_u64);
        let mut f = |_t: f64, _x: &SVector<f64, 1>| {
            calls.set(calls.get() + 1);
            SVector::<f64, 1>::new(f64::NAN)
        };
        let x0 = SVector::<f64, 1>::new(1.0);
        let r = propagate_fixed(Tableau::Rkf78, &mut f, 0.0, &x0, 1000.0, 1.0);
        assert_eq!(r, Err(AstroError::NonFinite("propagated state")));
        assert_eq!(calls.get(), 13);
    }

    /// Tableau consistency: each row of `a` sums to its node `c_i`, and both weight vectors sum
    /// to 1. RKF78's coefficients are exact small rationals (tolerance 4 ulp of the largest
    /// term); DP87's printed coefficients are rational approximations good to about 1e-18
    /// (checked with exact fractions while writing this), so f64 rounding of the
    /// partial sums (terms up to 16 in magnitude) dominates: tolerance 1e-14.
    #[test]
    fn row_sums_equal_nodes_and_weights_sum_to_one() {
        for (tab, tol) in [
            (Tableau::Rkf78, 4.0 * f64::EPSILON * 16.0),
            (Tableau::Dp87, 1e-14),
        ] {
            let c = tab.coefficients();
            for i in 0..STAGES {
                let row: f64 = c.a[i].iter().sum();
                assert!(
                    (row - c.c[i]).abs() <= tol,
                    "{tab:?} row {i}: {row} vs {}",
                    c.c[i]
                );
                assert!(
                    c.a[i][i..].iter().all(|&v| v == 0.0),
                    "{tab:?} row {i} not explicit"
                );
            }
            let b: f64 = c.b.iter().sum();
            let bh: f64 = c.b_hat.iter().sum();
            assert!((b - 1.0).abs() <= tol, "{tab:?} sum b = {b}");
            assert!((bh - 1.0).abs() <= tol, "{tab:?} sum b_hat = {bh}");
        }
    }

    /// Quadrature order: for f = f(t) a step integrates t^k exactly for k <= 7 (8th order:
    /// sum b_i c_i^k = 1/(k+1)); the 7th-order weights for k <= 6. RKF78's error estimate is
    /// identically zero for quadrature (docs/reference.md 5), DP87's is not.
    #[test]
    fn quadrature_conditions_hold() {
        for tab in [Tableau::Rkf78, Tableau::Dp87] {
            let c = tab.coefficients();
            for k in 0..8 {
                let s: f64 =
                    c.b.iter()
                        .zip(c.c.iter())
                        .map(|(b, ci)| b * ci.powi(k))
                        .sum();
                assert!(
                    (s - 1.0 / f64::from(k + 1)).abs() < 1e-14,
                    "{tab:?} b, k = {k}: {s}"
                );
            }
            for k in 0..7 {
                let s: f64 = c
                    .b_hat
                    .iter()
                    .zip(c.c.iter())
                    .map(|(b, ci)| b * ci.powi(k))
                    .sum();
                assert!(
                    (s - 1.0 / f64::from(k + 1)).abs() < 1e-14,
                    "{tab:?} b_hat, k = {k}: {s}"
                );
            }
        }
        let mut f = |t: f64, _x: &SVector<f64, 1>| SVector::<f64, 1>::new(t.powi(8));
        let (_, err) = step(
            Tableau::Rkf78,
            &mut f,
            0.0,
            &SVector::<f64, 1>::zeros(),
            1.0,
        );
        assert_eq!(err[0], 0.0);
        let (_, err) = step(Tableau::Dp87, &mut f, 0.0, &SVector::<f64, 1>::zeros(), 1.0);
        assert!(err[0] != 0.0);
    }

    /// Landing: the fixed-step driver ends exactly at t1 (compared bit for bit through the
    /// time argument of f), forwards and backwards, and with a span that is not a multiple of
    /// the step; x' = 1 integrates to x = t1 - t0 to rounding (5 ulp of the span).
    #[test]
    fn fixed_step_lands_exactly_on_t1() {
        for (t0, t1, h) in [(0.0, 100.0, 30.0), (10.0, -77.7, 30.0), (0.0, 90.0, 30.0)] {
            let mut last_t = f64::NAN;
            let mut f = |t: f64, _x: &SVector<f64, 1>| {
                last_t = t;
                SVector::<f64, 1>::new(1.0)
            };
            let x = propagate_fixed(
                Tableau::Dp87,
                &mut f,
                t0,
                &SVector::<f64, 1>::zeros(),
                t1,
                h,
            )
            .expect("valid input");
            assert_eq!(last_t, t1, "last stage (c = 1) at t1");
            let span: f64 = t1 - t0;
            assert!((x[0] - span).abs() <= 5.0 * f64::EPSILON * span.abs());
        }
    }

    /// Bad input is refused with a named error, never integrated.
    #[test]
    fn bad_input_is_rejected() {
        let mut f = |_t: f64, x: &SVector<f64, 1>| *x;
        let x0 = SVector::<f64, 1>::new(1.0);
        let nan = SVector::<f64, 1>::new(f64::NAN);
        assert_eq!(
            propagate_fixed(Tableau::Rkf78, &mut f, 0.0, &x0, 1.0, 0.0),
            Err(AstroError::OutOfRange {
                what: "max_step_s",
                value: 0.0,
                min: f64::MIN_POSITIVE,
                max: f64::MAX
            })
        );
        assert_eq!(
            propagate_fixed(Tableau::Rkf78, &mut f, 0.0, &nan, 1.0, 1.0),
            Err(AstroError::NonFinite("initial state"))
        );
        assert_eq!(
            propagate_fixed(Tableau::Rkf78, &mut f, f64::INFINITY, &x0, 1.0, 1.0),
            Err(AstroError::NonFinite("t0_s"))
        );
        let mut blow_up = |_t: f64, x: &SVector<f64, 1>| x * 1e300;
        assert_eq!(
            propagate_fixed(Tableau::Rkf78, &mut blow_up, 0.0, &x0, 10.0, 1.0),
            Err(AstroError::NonFinite("propagated state"))
        );
        let opts = AdaptiveOptions {
            max_steps: 3,
            ..AdaptiveOptions::default()
        };
        assert!(matches!(
            propagate_adaptive(Tableau::Dp87, &mut f, 0.0, &x0, 1e6, &opts),
            Err(AstroError::MaxStepsExceeded { max_steps: 3, .. })
        ));
        // x' = x^2 from x = 1 blows up at t = 1: the step size must collapse before t = 1.
        let mut singular = |_t: f64, x: &SVector<f64, 1>| x.component_mul(x);
        let opts = AdaptiveOptions {
            initial_step_s: 0.1,
            min_step_s: 1e-9,
            ..AdaptiveOptions::default()
        };
        assert!(matches!(
            propagate_adaptive(Tableau::Dp87, &mut singular, 0.0, &x0, 2.0, &opts),
            Err(AstroError::StepSizeTooSmall { .. }) | Err(AstroError::NonFinite(_))
        ));
    }
}
