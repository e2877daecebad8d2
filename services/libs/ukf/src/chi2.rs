//! Chi-square distribution: CDF through the regularised incomplete gamma function and the
//! quantile by safeguarded Newton iteration (Press et al., Numerical Recipes 3rd ed., 6.1-6.2;
//! Lanczos 1964 log-gamma with g = 7, n = 9 coefficients as in Godfrey 2001).

use crate::UkfError;

/// Largest accepted number of degrees of freedom (enough for a mean-NEES band of 1000 runs of a
/// 100-state filter).
const MAX_DOF: usize = 100_000;
/// Iteration cap of the gamma series / continued fraction; for `a <= MAX_DOF / 2` the series
/// needs about `sqrt(80 a)` terms (< 2000), so the cap is never the limiting factor.
const MAX_TERMS: usize = 10_000;
/// Relative convergence criterion of the series, continued fraction and Newton iteration.
const EPS: f64 = 1e-16;

/// `ln Gamma(x)` for `x >= 0.5` (Lanczos, g = 7, 9 terms; relative error below 1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let z = x - 1.0;
    let t = z + G + 0.5;
    let series = C[0] + (1..9).map(|i| C[i] / (z + i as f64)).sum::<f64>();
    0.5 * (2.0 * core::f64::consts::PI).ln() + (z + 0.5) * t.ln() - t + series.ln()
}

/// Regularised incomplete gamma functions `(P(a, x), Q(a, x))`, `P + Q = 1`, each computed
/// directly where it is the accurate one (series for `x < a + 1`, Lentz continued fraction
/// otherwise; Numerical Recipes 3rd ed. eqs. 6.2.5 and 6.2.7).
fn gamma_p_q(a: f64, x: f64) -> (f64, f64) {
    if x <= 0.0 {
        return (0.0, 1.0);
    }
    let prefactor = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let mut term = 1.0 / a;
        let mut sum = term;
        let mut ap = a;
        for _ in 0..MAX_TERMS {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * EPS {
                break;
            }
        }
        let p = sum * prefactor;
        (p, 1.0 - p)
    } else {
        const TINY: f64 = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..MAX_TERMS {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < EPS {
                break;
            }
        }
        let q = prefactor * h;
        (1.0 - q, q)
    }
}

/// Probability density of the chi-square distribution with `k` dof at `x > 0`.
fn chi2_pdf(k: f64, x: f64) -> f64 {
    let a = 0.5 * k;
    ((a - 1.0) * x.ln() - 0.5 * x - a * core::f64::consts::LN_2 - ln_gamma(a)).exp()
}

fn check_dof(dof: usize) -> Result<f64, UkfError> {
    if (1..=MAX_DOF).contains(&dof) {
        Ok(dof as f64)
    } else {
        Err(UkfError::Chi2Domain)
    }
}

/// Chi-square cumulative distribution `P(X <= x)` for `dof` degrees of freedom
/// (`P(dof/2, x/2)`, Abramowitz and Stegun 26.4.19). Errors: `dof` outside `1..=100_000`,
/// `x` NaN.
pub fn chi2_cdf(dof: usize, x: f64) -> Result<f64, UkfError> {
    let k = check_dof(dof)?;
    if x.is_nan() {
        return Err(UkfError::Chi2Domain);
    }
    Ok(gamma_p_q(0.5 * k, 0.5 * x).0)
}

/// Chi-square quantile: the `x` with `P(X <= x) = p` for `dof` degrees of freedom, relative
/// accuracy about 1e-13. Newton's method on the CDF (or on the upper tail for `p > 0.5`, so
/// `1 - p` keeps its digits), falling back to bisection whenever a step would leave the
/// current bracket. Errors: `dof` outside `1..=100_000`, `p` not in the open interval (0, 1).
pub fn chi2_quantile(dof: usize, p: f64) -> Result<f64, UkfError> {
    let k = check_dof(dof)?;
    if !(p > 0.0 && p < 1.0) {
        return Err(UkfError::Chi2Domain);
    }
    let upper = 1.0 - p;
    // Increasing in x, zero at the quantile.
    let residual = |x: f64| {
        let (lower_tail, upper_tail) = gamma_p_q(0.5 * k, 0.5 * x);
        if p <= 0.5 {
            lower_tail - p
        } else {
            upper - upper_tail
        }
    };
    let mut lo = 0.0;
    let mut hi = k.max(1.0);
    while residual(hi) < 0.0 {
        lo = hi;
        hi *= 2.0;
    }
    let mut x = 0.5 * (lo + hi);
    for _ in 0..200 {
        let r = residual(x);
        if r == 0.0 {
            return Ok(x);
        }
        if r < 0.0 {
            lo = x
        } else {
            hi = x
        }
        let newton = x - r / chi2_pdf(k, x);
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - x).abs() <= 4.0 * f64::EPSILON * x || hi - lo <= 4.0 * f64::EPSILON * hi {
            return Ok(next);
        }
        x = next;
    }
    Ok(x)
}

/// Two-sided acceptance band of the mean NEES (or mean NIS) over `runs` independent runs of a
/// `dim`-dimensional consistent estimator: `[chi2_{runs dim}((1 - c)/2), chi2_{runs dim}((1 + c)/2)] / runs`
/// (Bar-Shalom et al. 2001, section 5.4.2; docs/reference.md section 8). Errors as
/// [`chi2_quantile`], plus `runs == 0` or `confidence` outside (0, 1).
pub fn nees_band(dim: usize, runs: usize, confidence: f64) -> Result<(f64, f64), UkfError> {
    if runs == 0 || !(confidence > 0.0 && confidence < 1.0) {
        return Err(UkfError::Chi2Domain);
    }
    let dof = dim.checked_mul(runs).ok_or(UkfError::Chi2Domain)?;
    let n = runs as f64;
    let low = chi2_quantile(dof, 0.5 * (1.0 - confidence))? / n;
    let high = chi2_quantile(dof, 0.5 * (1.0 + confidence))? / n;
    Ok((low, high))
}
