//! The centred three-point (quadratic) interpolation shared by the time caches of the frame
//! rotation ([`crate::frames::FrameCache`]) and of the Sun and Moon positions
//! (`crate::forces::TimeCache`).
//!
//! Through samples f(-H), f(0), f(+H) of a matrix- or vector-valued function:
//! p(dt) = c0 + c1 dt + c2 dt^2 with c0 = f(0), c1 = (f(H) - f(-H)) / 2H and
//! c2 = (f(H) - 2 f(0) + f(-H)) / 2H^2 (Abramowitz and Stegun 25.2.6, Lagrange three-point).
//! For |dt| <= H the error is bounded by max|f'''| H^3 / (9 sqrt 3) (the nodal polynomial
//! dt (dt^2 - H^2) / 6 peaks at dt = H / sqrt 3). Fixed-size, `Copy`, allocation-free.

use nalgebra::SMatrix;

/// The quadratic through three equally spaced samples of an `R x C` matrix (a vector when
/// `C = 1`), centred on the middle one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Quadratic<const R: usize, const C: usize> {
    c0: SMatrix<f64, R, C>,
    c1: SMatrix<f64, R, C>,
    c2: SMatrix<f64, R, C>,
}

impl<const R: usize, const C: usize> Quadratic<R, C> {
    /// Through `minus` = f(-h), `centre` = f(0) and `plus` = f(+h); `h` in the unit of `dt`.
    pub(crate) fn through(
        minus: SMatrix<f64, R, C>,
        centre: SMatrix<f64, R, C>,
        plus: SMatrix<f64, R, C>,
        h: f64,
    ) -> Self {
        Quadratic {
            c0: centre,
            c1: (plus - minus) / (2.0 * h),
            c2: (plus - 2.0 * centre + minus) / (2.0 * h * h),
        }
    }

    /// The value at `dt` from the centre sample (Horner form).
    pub(crate) fn at(&self, dt: f64) -> SMatrix<f64, R, C> {
        self.c0 + (self.c1 + self.c2 * dt) * dt
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    /// A quadratic is reproduced to rounding (tolerance 8 ulp of the largest value, 1e3), and
    /// for the cubic f = t^3 the error at the documented worst point dt = H / sqrt 3 equals
    /// the bound max|f'''| H^3 / (9 sqrt 3) = 2 H^3 / (3 sqrt 3) to 1e-12 relative, and is
    /// below it elsewhere on [-H, H].
    #[test]
    fn exact_for_quadratics_and_meets_its_error_bound() {
        let h = 10.0;
        let f = |t: f64| Vector3::new(3.0 + 2.0 * t - 0.5 * t * t, -t * t, 7.0);
        let q = Quadratic::through(f(-h), f(0.0), f(h), h);
        for k in -20..=20 {
            let t = 0.7 * f64::from(k);
            assert!((q.at(t) - f(t)).amax() <= 8.0 * f64::EPSILON * 1e3, "{t}");
        }
        let cube = |t: f64| Matrix3::from_element(t * t * t);
        let q = Quadratic::through(cube(-h), cube(0.0), cube(h), h);
        let bound = 2.0 * h * h * h / (3.0 * 3.0_f64.sqrt());
        let worst = (q.at(h / 3.0_f64.sqrt()) - cube(h / 3.0_f64.sqrt())).amax();
        assert!((worst - bound).abs() <= 1e-12 * bound, "{worst} vs {bound}");
        for k in -100..=100 {
            let t = h * f64::from(k) / 100.0;
            assert!((q.at(t) - cube(t)).amax() <= bound * (1.0 + 1e-12), "{t}");
        }
    }
}
