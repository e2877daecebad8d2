//! Gradient of an exterior spherical-harmonic series in Cartesian coordinates, shared by the
//! geopotential and the geomagnetic field (IGRF).
//!
//! For a series `Phi = sum_n (a/r)^(n+1) sum_m Pbar_nm(sin phi) (c_nm cos m lambda +
//! s_nm sin m lambda)` with fully normalised `Pbar_nm` (geodesy 4-pi normalisation) and
//! reference radius `a`, [`Harmonics::gradient`] returns `a * grad Phi` in the frame of the
//! position (dimensionless series units). It is the Cunningham V/W method (Montenbruck & Gill,
//! *Satellite Orbits*, 2000, sec. 3.2, recursions for V/W and acceleration eq. 3.33) rewritten for fully normalised
//! `Vbar_nm = Nbar_nm V_nm`, `Wbar_nm = Nbar_nm W_nm`,
//! `Nbar_nm = sqrt((2 - delta_m0)(2n + 1)(n - m)!/(n + m)!)`; the V/W recursion is then the
//! standard forward column recursion of the fully normalised Legendre functions (Holmes &
//! Featherstone 2002, J. Geodesy 76, sec. 2), stable in f64 far beyond degree 70, unlike
//! the unnormalised form (docs/reference.md erratum 8; Kuga & Carrara 2013). Cartesian, so there
//! is no singularity at the poles.
//!
//! All factors are precomputed at construction. A call walks the degrees once, keeping a ring
//! of three stack rows of V/W; every inner loop runs over the orders m and is element-wise.

use nalgebra::Vector3;

/// Highest degree the engine supports (the EGM96 table's maximum).
pub(crate) const MAX_DEGREE: usize = 70;
/// Length of a V/W row (orders 0..=MAX_DEGREE + 1: the gradient of order m needs m + 1).
const ROWS: usize = MAX_DEGREE + 2;

/// Number of (n, m) terms, n = 0..=degree, m = 0..=min(n, order), in row-major order.
pub(crate) fn term_count(degree: usize, order: usize) -> usize {
    (0..=degree).map(|n| n.min(order) + 1).sum()
}

/// Degree- and order-dependent factors of the gradient of a truncated series.
#[derive(Clone, Debug)]
pub(crate) struct Harmonics {
    degree: usize,
    order: usize,
    /// Gradient factors of term (n, m), row-major (n outer, m = 0..=min(n, order) inner).
    /// With `fp = Nbar_nm/Nbar_{n+1,m+1}`, `fm = (n-m+2)(n-m+1) Nbar_nm/Nbar_{n+1,m-1}` and
    /// `fz = (n-m+1) Nbar_nm/Nbar_{n+1,m}`, M&G eq. 3.33 reads, for m >= 1,
    /// `x += 1/2 [fm (c V- + s W-) - fp (c V+ + s W+)]`, and so on; the 1/2 is folded into
    /// `fp`, `fm` for m >= 1. For m = 0 (M&G's first branch) `fp` has no 1/2 and `fm = 0`.
    fp: Vec<f64>,
    fm: Vec<f64>,
    fz: Vec<f64>,
    /// Vertical recursion factors a_nm, b_nm (Holmes & Featherstone 2002, sec. 2) of rows
    /// n = 1..=degree + 1, m = 0..=min(n - 1, order + 1).
    vert_a: Vec<f64>,
    vert_b: Vec<f64>,
    /// Sectoral factors s_n = (2n - 1) Nbar_nn/Nbar_{n-1,n-1}, index n = 0..=order + 1
    /// (s_1 = sqrt 3, s_n = sqrt((2n + 1)/(2n)) for n >= 2; s_0 unused).
    sectoral: Vec<f64>,
}

/// The ring-buffer rows (n - 2, n - 1, n) used at degree n: slot `k % 3` holds degree k.
fn ring_rows(
    rows: &mut [[f64; ROWS]; 3],
    n: usize,
) -> (&[f64; ROWS], &[f64; ROWS], &mut [f64; ROWS]) {
    let [s0, s1, s2] = rows;
    match n % 3 {
        0 => (s1, s2, s0),
        1 => (s2, s0, s1),
        _ => (s0, s1, s2),
    }
}

impl Harmonics {
    /// Factors for `order <= degree <= MAX_DEGREE` (callers validate; larger values are
    /// clamped so that this never indexes out of the stack rows).
    pub(crate) fn new(degree: usize, order: usize) -> Harmonics {
        let degree = degree.min(MAX_DEGREE);
        let order = order.min(degree);
        let count = term_count(degree, order);
        let (mut fp, mut fm, mut fz) = (
            Vec::with_capacity(count),
            Vec::with_capacity(count),
            Vec::with_capacity(count),
        );
        for n in 0..=degree {
            for m in 0..=n.min(order) {
                let (nf, mf) = (n as f64, m as f64);
                let q = (2.0 * nf + 1.0) / (2.0 * nf + 3.0);
                fz.push((q * (nf + mf + 1.0) * (nf - mf + 1.0)).sqrt());
                if m == 0 {
                    fp.push((0.5 * q * (nf + 2.0) * (nf + 1.0)).sqrt());
                    fm.push(0.0);
                } else {
                    let to_zonal = if m == 1 { 2.0 } else { 1.0 };
                    fp.push(0.5 * (q * (nf + mf + 2.0) * (nf + mf + 1.0)).sqrt());
                    fm.push(0.5 * (to_zonal * q * (nf - mf + 2.0) * (nf - mf + 1.0)).sqrt());
                }
            }
        }
        let (mut vert_a, mut vert_b) = (Vec::new(), Vec::new());
        for n in 1..=degree + 1 {
            for m in 0..=(n - 1).min(order + 1) {
                let (nf, mf) = (n as f64, m as f64);
                vert_a.push(((2.0 * nf + 1.0) * (2.0 * nf - 1.0) / ((nf - mf) * (nf + mf))).sqrt());
                vert_b.push(if n == m + 1 {
                    0.0
                } else {
                    ((2.0 * nf + 1.0) * (nf + mf - 1.0) * (nf - mf - 1.0)
                        / ((2.0 * nf - 3.0) * (nf + mf) * (nf - mf)))
                        .sqrt()
                });
            }
        }
        let sectoral = (0..=order + 1)
            .map(|n| match n {
                0 => 0.0,
                1 => 3.0_f64.sqrt(),
                _ => ((2.0 * n as f64 + 1.0) / (2.0 * n as f64)).sqrt(),
            })
            .collect();
        Harmonics {
            degree,
            order,
            fp,
            fm,
            fz,
            vert_a,
            vert_b,
            sectoral,
        }
    }

    /// Truncation degree.
    pub(crate) fn degree(&self) -> usize {
        self.degree
    }

    /// Truncation order.
    pub(crate) fn order(&self) -> usize {
        self.order
    }

    /// `a * grad Phi` at `r` (same length unit as `radius`), for the fully normalised
    /// coefficients `c`, `s` in row-major order (see [`term_count`]; longer slices are read
    /// only up to the term count; slices shorter than it give NaN, never a panic: crate callers
    /// always size them from [`term_count`]).
    pub(crate) fn gradient(
        &self,
        r: &Vector3<f64>,
        radius: f64,
        c: &[f64],
        s: &[f64],
    ) -> Vector3<f64> {
        let (x, y, z) = (r.x, r.y, r.z);
        let r2 = x * x + y * y + z * z;
        let rho = radius / r2;
        let (x0, y0, z0) = (x * rho, y * rho, z * rho);
        let rr = radius * rho;

        // Ring of three rows of Vbar/Wbar: slot n % 3 holds degree n, orders 0..=order + 1.
        let mut v = [[0.0_f64; ROWS]; 3];
        let mut w = [[0.0_f64; ROWS]; 3];
        v[0][0] = radius / r2.sqrt();
        // Per-order partial sums of the m >= 1 terms (summed over n), and the m = 0 sums.
        let mut acc_x = [0.0_f64; ROWS];
        let mut acc_y = [0.0_f64; ROWS];
        let mut acc_z = [0.0_f64; ROWS];
        let (mut zonal_x, mut zonal_y, mut zonal_z) = (0.0, 0.0, 0.0);

        if c.len() < self.fp.len() || s.len() < self.fp.len() {
            return Vector3::repeat(f64::NAN);
        }
        let (mut vert, mut term) = (0, 0);
        for n in 1..=self.degree + 1 {
            let (prev2, prev1, cur) = ring_rows(&mut v, n);
            let (wprev2, wprev1, wcur) = ring_rows(&mut w, n);
            // Row n from rows n - 1 and n - 2, orders 0..=min(n - 1, order + 1).
            let width = n.min(self.order + 2);
            let a = &self.vert_a[vert..vert + width];
            let b = &self.vert_b[vert..vert + width];
            vert += width;
            let inputs = a.iter().zip(b).zip(prev1.iter().zip(prev2.iter()));
            let winputs = wprev1.iter().zip(wprev2.iter());
            let outputs = cur[..width].iter_mut().zip(wcur[..width].iter_mut());
            for ((((&a, &b), (&v1, &v2)), (&w1, &w2)), (vn, wn)) in inputs.zip(winputs).zip(outputs)
            {
                *vn = a * z0 * v1 - b * rr * v2;
                *wn = a * z0 * w1 - b * rr * w2;
            }
            if n <= self.order + 1 {
                // Sectoral step (Holmes & Featherstone 2002, sec. 2, in V/W form).
                let (vd, wd) = (prev1[n - 1], wprev1[n - 1]);
                let sn = self.sectoral[n];
                cur[n] = sn * (x0 * vd - y0 * wd);
                wcur[n] = sn * (x0 * wd + y0 * vd);
            }
            // Terms of degree n - 1 read row n.
            let (vr, wr) = (&*cur, &*wcur);
            let c0 = c[term];
            zonal_x -= self.fp[term] * c0 * vr[1];
            zonal_y -= self.fp[term] * c0 * wr[1];
            zonal_z -= self.fz[term] * c0 * vr[0];
            let count = (n - 1).min(self.order);
            let range = term + 1..term + 1 + count;
            term += 1 + count;
            let coeffs = c[range.clone()].iter().zip(&s[range.clone()]);
            let factors = self.fp[range.clone()]
                .iter()
                .zip(&self.fm[range.clone()])
                .zip(&self.fz[range]);
            let plus = vr[2..].iter().zip(&wr[2..]);
            let minus = vr.iter().zip(wr.iter());
            let same = vr[1..].iter().zip(&wr[1..]);
            let sums = acc_x[1..]
                .iter_mut()
                .zip(acc_y[1..].iter_mut().zip(acc_z[1..].iter_mut()));
            let rows = plus.zip(minus).zip(same);
            for (
                (((&c, &s), ((&fp, &fm), &fz)), (((&vp, &wp), (&vm, &wm)), (&vz, &wz))),
                (sx, (sy, sz)),
            ) in coeffs.zip(factors).zip(rows).zip(sums)
            {
                *sx += fm * (c * vm + s * wm) - fp * (c * vp + s * wp);
                *sy += fm * (s * vm - c * wm) + fp * (s * vp - c * wp);
                *sz -= fz * (c * vz + s * wz);
            }
        }
        let orders = 1..=self.order;
        Vector3::new(
            zonal_x + acc_x[orders.clone()].iter().sum::<f64>(),
            zonal_y + acc_y[orders.clone()].iter().sum::<f64>(),
            zonal_z + acc_z[orders].iter().sum::<f64>(),
        )
    }
}
