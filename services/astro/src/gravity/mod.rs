//! Earth geopotential: EGM96 spherical harmonics to degree and order 70, with J2-only and
//! point-mass degenerate cases.
//!
//! The acceleration is the gradient of
//! `U = GM/r * sum_n (R/r)^n sum_m Pbar_nm(sin phi) (Cbar_nm cos m lambda + Sbar_nm sin m lambda)`
//! evaluated with the Cunningham V/W recursion (Montenbruck & Gill, *Satellite Orbits*, 2000,
//! sec. 3.2.4-3.2.5, eqs. 3.27-3.33) rewritten for fully normalised quantities
//! `Vbar_nm = Nbar_nm V_nm`, `Wbar_nm = Nbar_nm W_nm` with
//! `Nbar_nm = sqrt((2 - delta_m0)(2n + 1)(n - m)!/(n + m)!)`. The normalised recursion is the
//! column-wise (fixed m, increasing n) three-term recursion of the fully normalised Legendre
//! functions (Holmes & Featherstone 2002, J. Geodesy 76, eqs. 11-13, "standard forward column
//! method"), which is stable in f64 far beyond degree 70, unlike the unnormalised form
//! (REFERENCE.md erratum 8; Kuga & Carrara 2013). All recursion and gradient factors are
//! precomputed at construction; a call only uses a ring of three stack rows of 72 values.
//!
//! Tide system: tide-free, as the EGM96 file states (C20 is used unchanged).

mod egm96_coeffs;

use crate::error::AstroError;
use egm96_coeffs::{EGM96_CS, EGM96_GM_M3_S2, EGM96_MAX_DEGREE, EGM96_RADIUS_M};
use nalgebra::Vector3;

/// EGM96 gravitational parameter GM, m^3/s^2 (Lemoine et al. 1998, from the `.gfc` header).
pub const EGM96_GM: f64 = EGM96_GM_M3_S2;
/// EGM96 reference radius R, m (Lemoine et al. 1998, from the `.gfc` header).
pub const EGM96_RADIUS: f64 = EGM96_RADIUS_M;
/// Highest degree and order available from the shipped EGM96 table.
pub const MAX_DEGREE: usize = EGM96_MAX_DEGREE;
/// Smallest geocentric radius, m, accepted by [`Geopotential::try_accel_ecef`]: 6300 km lies
/// more than 50 km below the WGS-84 polar radius (6356.75 km), i.e. inside the solid Earth
/// where the exterior series is not meant to be evaluated.
pub const MIN_RADIUS_M: f64 = 6.3e6;

/// Length of a V/W row (orders 0..=MAX_DEGREE + 1: the gradient of order m needs m + 1).
const ROWS: usize = MAX_DEGREE + 2;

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

/// A spherical-harmonic model of the Earth's gravitational potential, truncated to a chosen
/// degree and order, evaluated in ECEF (ITRF).
///
/// All tables are laid out row by row (degree n outer, order m inner), so that one call walks
/// the degrees once and every inner loop over m is element-wise (independent across m).
#[derive(Clone, Debug)]
pub struct Geopotential {
    gm: f64,
    radius_m: f64,
    degree: usize,
    order: usize,
    /// Gradient factors of term (n, m), n = 0..=degree, m = 0..=min(n, order), with the
    /// coefficients multiplied in. With `fp = Nbar_nm/Nbar_{n+1,m+1}`,
    /// `fm = (n-m+2)(n-m+1) Nbar_nm/Nbar_{n+1,m-1}`, `fz = (n-m+1) Nbar_nm/Nbar_{n+1,m}`,
    /// M&G eq. 3.33 becomes, for m >= 1,
    /// `ax += 1/2 [-fp (C V+ + S W+) + fm (C V- + S W-)]` and so on: `cp = C fp/2`,
    /// `sp = S fp/2`, `cm = C fm/2`, `sm = S fm/2`, `cz = C fz`, `sz = S fz`.
    /// For m = 0 (M&G's first branch) `cp = C fp` without the 1/2, and the others are 0.
    cp: Vec<f64>,
    sp: Vec<f64>,
    cm: Vec<f64>,
    sm: Vec<f64>,
    cz: Vec<f64>,
    sz: Vec<f64>,
    /// Vertical recursion factors a_nm, b_nm (Holmes & Featherstone 2002, eq. 12) of rows
    /// n = 1..=degree + 1, m = 0..=min(n - 1, order + 1).
    vert_a: Vec<f64>,
    vert_b: Vec<f64>,
    /// Sectoral factors s_n = (2n - 1) Nbar_nn/Nbar_{n-1,n-1}, index n = 0..=order + 1
    /// (s_1 = sqrt 3, s_n = sqrt((2n + 1)/(2n)) for n >= 2; s_0 unused).
    sectoral: Vec<f64>,
}

impl Geopotential {
    /// EGM96 truncated to `degree` and `order` (`order <= degree <= 70`), tide-free,
    /// GM = 3.986004415e14 m^3/s^2, R = 6378136.3 m. `degree` 0 or 1 is the point mass.
    ///
    /// Errors: [`AstroError::DegreeTooHigh`] above 70, [`AstroError::OutOfRange`] if
    /// `order > degree`.
    pub fn egm96(degree: usize, order: usize) -> Result<Geopotential, AstroError> {
        if degree > MAX_DEGREE {
            return Err(AstroError::DegreeTooHigh {
                requested: degree,
                max: MAX_DEGREE,
            });
        }
        if order > degree {
            return Err(AstroError::OutOfRange {
                what: "gravity order",
                value: order as f64,
                min: 0.0,
                max: degree as f64,
            });
        }
        Ok(Self::build(degree, order))
    }

    /// J2-only field: EGM96's GM, R and Cbar_20 (J2 = -sqrt(5) Cbar_20 = 1.08263e-3), i.e.
    /// EGM96 truncated to degree 2, order 0 (degree 1 is zero for a geocentric model).
    pub fn j2_only() -> Geopotential {
        Self::build(2, 0)
    }

    /// Point-mass field `-GM r / |r|^3` with EGM96's GM.
    pub fn point_mass() -> Geopotential {
        Self::build(0, 0)
    }

    /// Gravitational parameter, m^3/s^2.
    pub fn gm(&self) -> f64 {
        self.gm
    }

    /// Reference radius of the harmonic coefficients, m.
    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }

    /// Truncation degree.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Truncation order.
    pub fn order(&self) -> usize {
        self.order
    }

    fn build(degree: usize, order: usize) -> Geopotential {
        let mut model = Geopotential {
            gm: EGM96_GM,
            radius_m: EGM96_RADIUS,
            degree,
            order,
            cp: Vec::new(),
            sp: Vec::new(),
            cm: Vec::new(),
            sm: Vec::new(),
            cz: Vec::new(),
            sz: Vec::new(),
            vert_a: Vec::new(),
            vert_b: Vec::new(),
            sectoral: Vec::new(),
        };
        for n in 0..=degree {
            for m in 0..=n.min(order) {
                let (c, s) = EGM96_CS[n * (n + 1) / 2 + m];
                let (nf, mf) = (n as f64, m as f64);
                let q = (2.0 * nf + 1.0) / (2.0 * nf + 3.0);
                let fz = (q * (nf + mf + 1.0) * (nf - mf + 1.0)).sqrt();
                if m == 0 {
                    let fp = (0.5 * q * (nf + 2.0) * (nf + 1.0)).sqrt();
                    model.cp.push(c * fp);
                    model.sp.push(0.0);
                    model.cm.push(0.0);
                    model.sm.push(0.0);
                    model.cz.push(c * fz);
                    model.sz.push(0.0);
                } else {
                    let fp = (q * (nf + mf + 2.0) * (nf + mf + 1.0)).sqrt();
                    let to_zonal = if m == 1 { 2.0 } else { 1.0 };
                    let fm = (to_zonal * q * (nf - mf + 2.0) * (nf - mf + 1.0)).sqrt();
                    model.cp.push(0.5 * c * fp);
                    model.sp.push(0.5 * s * fp);
                    model.cm.push(0.5 * c * fm);
                    model.sm.push(0.5 * s * fm);
                    model.cz.push(c * fz);
                    model.sz.push(s * fz);
                }
            }
        }
        for n in 1..=degree + 1 {
            for m in 0..=(n - 1).min(order + 1) {
                let (nf, mf) = (n as f64, m as f64);
                let a = ((2.0 * nf + 1.0) * (2.0 * nf - 1.0) / ((nf - mf) * (nf + mf))).sqrt();
                let b = if n == m + 1 {
                    0.0
                } else {
                    ((2.0 * nf + 1.0) * (nf + mf - 1.0) * (nf - mf - 1.0)
                        / ((2.0 * nf - 3.0) * (nf + mf) * (nf - mf)))
                        .sqrt()
                };
                model.vert_a.push(a);
                model.vert_b.push(b);
            }
        }
        model.sectoral = (0..=order + 1)
            .map(|n| match n {
                0 => 0.0,
                1 => 3.0_f64.sqrt(),
                _ => ((2.0 * n as f64 + 1.0) / (2.0 * n as f64)).sqrt(),
            })
            .collect();
        model
    }

    /// Gravitational acceleration, m/s^2, in ECEF (ITRF) at `r_ecef_m` (m): the full truncated
    /// series including the central term `-GM r/|r|^3`; no centrifugal term.
    /// Montenbruck & Gill (2000) eq. 3.33 in normalised form (see the module docs).
    ///
    /// No input checks (hot path of the force model, which validates its state): a
    /// non-finite or zero `r_ecef_m` gives a non-finite result. Use
    /// [`Geopotential::try_accel_ecef`] for unchecked input.
    pub fn accel_ecef(&self, r_ecef_m: &Vector3<f64>) -> Vector3<f64> {
        let (x, y, z) = (r_ecef_m.x, r_ecef_m.y, r_ecef_m.z);
        let r2 = x * x + y * y + z * z;
        let rho = self.radius_m / r2;
        let (x0, y0, z0) = (x * rho, y * rho, z * rho);
        let rr = self.radius_m * rho;

        // Ring of three rows of Vbar/Wbar: slot n % 3 holds degree n, orders 0..=order + 1.
        let mut v = [[0.0_f64; ROWS]; 3];
        let mut w = [[0.0_f64; ROWS]; 3];
        v[0][0] = self.radius_m / r2.sqrt();
        // Per-order partial sums of the m >= 1 terms (summed over n), and the m = 0 sums.
        let mut acc_x = [0.0_f64; ROWS];
        let mut acc_y = [0.0_f64; ROWS];
        let mut acc_z = [0.0_f64; ROWS];
        let (mut zonal_x, mut zonal_y, mut zonal_z) = (0.0, 0.0, 0.0);

        let (mut vert, mut term) = (0, 0);
        for n in 1..=self.degree + 1 {
            let (prev2, prev1, cur) = ring_rows(&mut v, n);
            let (wprev2, wprev1, wcur) = ring_rows(&mut w, n);
            // Row n from rows n - 1 and n - 2, orders 0..=min(n - 1, order + 1).
            let width = n.min(self.order + 2);
            let a = &self.vert_a[vert..vert + width];
            let b = &self.vert_b[vert..vert + width];
            vert += width;
            let az0: f64 = z0;
            let inputs = a.iter().zip(b).zip(prev1.iter().zip(prev2.iter()));
            let winputs = wprev1.iter().zip(wprev2.iter());
            let outputs = cur[..width].iter_mut().zip(wcur[..width].iter_mut());
            for ((((&a, &b), (&v1, &v2)), (&w1, &w2)), (vn, wn)) in inputs.zip(winputs).zip(outputs)
            {
                *vn = a * az0 * v1 - b * rr * v2;
                *wn = a * az0 * w1 - b * rr * w2;
            }
            if n <= self.order + 1 {
                // Sectoral step (Holmes & Featherstone eq. 13, in V/W form: M&G eq. 3.29).
                let (vd, wd) = (prev1[n - 1], wprev1[n - 1]);
                let s = self.sectoral[n];
                cur[n] = s * (x0 * vd - y0 * wd);
                wcur[n] = s * (x0 * wd + y0 * vd);
            }
            // Terms of degree n - 1 read row n.
            let (vr, wr) = (&*cur, &*wcur);
            zonal_x -= self.cp[term] * vr[1];
            zonal_y -= self.cp[term] * wr[1];
            zonal_z -= self.cz[term] * vr[0];
            let count = (n - 1).min(self.order);
            let range = term + 1..term + 1 + count;
            term += 1 + count;
            let coeffs = self.cp[range.clone()]
                .iter()
                .zip(&self.sp[range.clone()])
                .zip(self.cm[range.clone()].iter().zip(&self.sm[range.clone()]))
                .zip(self.cz[range.clone()].iter().zip(&self.sz[range]));
            let plus = vr[2..].iter().zip(&wr[2..]);
            let minus = vr.iter().zip(wr.iter());
            let same = vr[1..].iter().zip(&wr[1..]);
            let sums = acc_x[1..]
                .iter_mut()
                .zip(acc_y[1..].iter_mut().zip(acc_z[1..].iter_mut()));
            let rows = plus.zip(minus).zip(same);
            for (
                ((((&cp, &sp), (&cm, &sm)), (&cz, &sz)), (((&vp, &wp), (&vm, &wm)), (&vz, &wz))),
                (sx, (sy, sz_)),
            ) in coeffs.zip(rows).zip(sums)
            {
                *sx += (cm * vm + sm * wm) - (cp * vp + sp * wp);
                *sy += (sm * vm - cm * wm) + (sp * vp - cp * wp);
                *sz_ -= cz * vz + sz * wz;
            }
        }
        let orders = 1..=self.order;
        let ax = zonal_x + acc_x[orders.clone()].iter().sum::<f64>();
        let ay = zonal_y + acc_y[orders.clone()].iter().sum::<f64>();
        let az = zonal_z + acc_z[orders].iter().sum::<f64>();
        let scale = self.gm / (self.radius_m * self.radius_m);
        Vector3::new(ax * scale, ay * scale, az * scale)
    }

    /// [`Geopotential::accel_ecef`] with input checks: rejects non-finite components
    /// ([`AstroError::NonFinite`]) and geocentric radii below [`MIN_RADIUS_M`]
    /// ([`AstroError::OutOfRange`]).
    pub fn try_accel_ecef(&self, r_ecef_m: &Vector3<f64>) -> Result<Vector3<f64>, AstroError> {
        if !r_ecef_m.iter().all(|c| c.is_finite()) {
            return Err(AstroError::NonFinite("ECEF position"));
        }
        let r = r_ecef_m.norm();
        if r < MIN_RADIUS_M {
            return Err(AstroError::OutOfRange {
                what: "geocentric radius (m)",
                value: r,
                min: MIN_RADIUS_M,
                max: f64::INFINITY,
            });
        }
        Ok(self.accel_ecef(r_ecef_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of a committed CSV vector file (skipping `#` comments and the header line).
    fn csv_rows(text: &str) -> impl Iterator<Item = Vec<f64>> + '_ {
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|f| f.parse::<f64>().expect("numeric CSV field"))
                    .collect()
            })
    }

    /// 138 points from scripts/gen_fields_vectors.py (satkit 0.24.1 + satkit-data 0.9.0,
    /// offline): 200-2000 km altitude, random directions plus both poles and the equator,
    /// degrees 2..=70 twice, once with order = degree and once with a random order <= degree.
    #[test]
    fn matches_satkit_egm96_degrees_2_to_70() {
        let rows: Vec<Vec<f64>> =
            csv_rows(include_str!("../../testdata/fields_gravity_satkit.csv")).collect();
        assert_eq!(rows.len(), 138);
        let mut worst_total = 0.0_f64;
        let mut worst_perturbation = 0.0_f64;
        for row in &rows {
            let r = Vector3::new(row[0], row[1], row[2]);
            let (degree, order) = (row[3] as usize, row[4] as usize);
            let expected = Vector3::new(row[5], row[6], row[7]);
            let model = Geopotential::egm96(degree, order).expect("valid degree/order");
            let got = model.accel_ecef(&r);
            worst_total = worst_total.max((got - expected).norm() / expected.norm());
            let central = -EGM96_GM * r / r.norm().powi(3);
            worst_perturbation =
                worst_perturbation.max((got - expected).norm() / (expected - central).norm());
        }
        eprintln!(
            "EGM96 vs satkit: max |da|/|a| = {worst_total:.3e}, \
             max |da|/|a - a_central| = {worst_perturbation:.3e}"
        );
        // Issue 2 requirement: relative difference of the total acceleration <= 1e-12.
        assert!(worst_total <= 1e-12, "total: {worst_total:e}");
        // Much stricter, to catch any wrong coefficient or factor: 64 eps (1.4e-14). satkit
        // adds each of up to 2556 terms straight onto the running total (its m = 0 sum
        // starts with the central term), so its rounding alone is a random walk of about
        // sqrt(2556)/2 = 25 ulp of |a|; ours sums per order first. Measured: 3.8e-15 = 17 eps,
        // which is 3.6e-12 of the non-central part at the worst point (degree-70 points).
        assert!(worst_total <= 64.0 * f64::EPSILON, "total: {worst_total:e}");
    }

    /// The degenerate point mass is exactly Newton's field (to rounding, 4 ulps).
    #[test]
    fn point_mass_is_newtonian() {
        let model = Geopotential::point_mass();
        for r in [
            Vector3::new(7.0e6, -1.2e6, 3.3e6),
            Vector3::new(0.0, 0.0, -6.9e6),
            Vector3::new(-4.2e7, 1.0, 0.0),
        ] {
            let expected = -EGM96_GM * r / r.norm().powi(3);
            let got = model.accel_ecef(&r);
            assert!((got - expected).norm() <= 4.0 * f64::EPSILON * expected.norm());
        }
    }

    /// J2-only against the closed-form J2 acceleration (Vallado, Fundamentals of
    /// Astrodynamics, 4th ed., eq. 8-30 / Montenbruck & Gill eq. 3.29 expanded), with
    /// J2 = -sqrt(5) Cbar_20. Tolerance 1e-14 relative: both are a handful of roundings.
    #[test]
    fn j2_only_matches_closed_form() {
        let model = Geopotential::j2_only();
        let j2 = -(5.0_f64).sqrt() * EGM96_CS[3].0;
        assert!((j2 - 1.082_626_7e-3).abs() < 1e-10);
        for r in [
            Vector3::new(7.0e6, -1.2e6, 3.3e6),
            Vector3::new(100.0, 0.0, 6.9e6),
            Vector3::new(-5.2e6, 4.1e6, -1.0e5),
        ] {
            let rn: f64 = r.norm();
            let zr2: f64 = (r.z / rn).powi(2);
            let k = -1.5 * j2 * EGM96_GM * EGM96_RADIUS.powi(2) / rn.powi(5);
            let expected = -EGM96_GM * r / rn.powi(3)
                + k * Vector3::new(
                    r.x * (1.0 - 5.0 * zr2),
                    r.y * (1.0 - 5.0 * zr2),
                    r.z * (3.0 - 5.0 * zr2),
                );
            let got = model.accel_ecef(&r);
            assert!(
                (got - expected).norm() <= 1e-14 * expected.norm(),
                "{got} vs {expected}"
            );
        }
    }

    #[test]
    fn rejects_bad_truncation_and_input() {
        assert!(matches!(
            Geopotential::egm96(71, 0),
            Err(AstroError::DegreeTooHigh {
                requested: 71,
                max: 70
            })
        ));
        assert!(matches!(
            Geopotential::egm96(10, 11),
            Err(AstroError::OutOfRange {
                what: "gravity order",
                ..
            })
        ));
        let model = Geopotential::egm96(18, 18).expect("valid");
        assert_eq!(model.degree(), 18);
        assert_eq!(model.order(), 18);
        assert!(matches!(
            model.try_accel_ecef(&Vector3::new(f64::NAN, 0.0, 7e6)),
            Err(AstroError::NonFinite(_))
        ));
        assert!(matches!(
            model.try_accel_ecef(&Vector3::new(1.0e6, 0.0, 0.0)),
            Err(AstroError::OutOfRange { .. })
        ));
        let r = Vector3::new(7.0e6, 1.0e5, 2.0e5);
        assert_eq!(model.try_accel_ecef(&r), Ok(model.accel_ecef(&r)));
    }
}
