//! U.S. Standard Atmosphere 1976 (NOAA/NASA/USAF, NOAA-S/T 76-1562, 1976), mass density
//! 0-1000 km geometric altitude: the full model, not a fit. Equation, table and section
//! numbers below are those of NOAA-S/T 76-1562.
//!
//! - 0-86 km: the seven geopotential layers of linear molecular-scale temperature
//!   (section 1.2.1, eqs. 23 and 33a/33b), `rho = P M0/(R* T_M)` (eq. 42).
//! - 86-1000 km: temperature segments of eqs. 25-31, number densities of N2, O, O2, Ar, He by
//!   integrating the diffusion equations (eqs. 32-37, with eddy diffusion eq. 7 and the vertical
//!   transport terms of eq. 37) and of H with the flux equation (eqs. 38-40); `rho` from eq. 41.
//!   The integrals are computed once (trapezoid rule, 10 m steps below 150 km and 50 m above)
//!   into a table of ln rho every 100 m to 150 km and every 1 km above, which a call
//!   interpolates linearly in ln rho. Halving the integration steps changes the table by
//!   1.3e-5 relative (tested), so the trapezoid error, O(h^2), is about 1.7e-5; the interpolation error is below the 0.2 % agreement with
//!   ussa1976 at 400 random altitudes (tested).
//!
//! One deliberate reading: in eq. 36 the mean molar mass `M` is M0 up to 100 km and M(N2) above
//! for every diffusing species, including atomic oxygen (ussa1976 0.3.4 uses M(N2) for O
//! throughout and so is up to 6.7 % above the 1976 tables at 300-700 km; with this reading
//! the published tables are reproduced to 0.1 %).

use crate::error::AstroError;
use std::sync::OnceLock;

/// Universal gas constant R*, J/(mol K) (US76 table 2).
const R_GAS: f64 = 8.314_32;
/// Sea-level gravity g0, m/s^2 (US76 table 2).
const G0: f64 = 9.806_65;
/// Effective Earth radius r0 for gravity and geopotential height, m (US76 table 2).
const R0: f64 = 6.356_766e6;
/// Sea-level mean molar mass M0, kg/mol (US76 table 2).
const M0: f64 = 28.9644e-3;
/// Avogadro constant, 1/mol (US76 table 2).
const AVOGADRO: f64 = 6.022_169e23;
/// Top of the low-altitude (layered) region, geometric m (Z7).
const Z7: f64 = 86e3;
/// Top of the model, geometric m.
const Z_TOP: f64 = 1000e3;
/// Base geopotential heights (m') of the seven layers and the top H7 = 84.852 km'.
const LAYER_BASE_H: [f64; 8] = [0.0, 11e3, 20e3, 32e3, 47e3, 51e3, 71e3, 84_852.0];
/// Molecular-scale temperature gradients of the seven layers, K/m' (US76 table 4).
const LAYER_LAPSE: [f64; 7] = [-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3];
/// Sea-level temperature (K) and pressure (Pa).
const T_SEA: f64 = 288.15;
const P_SEA: f64 = 101_325.0;

/// Diffusion constants of a species above 86 km (US76 tables 6 and 7, converted to SI).
struct Species {
    /// Molar mass, kg/mol.
    molar_mass: f64,
    /// Number density at 86 km, 1/m^3.
    n_86km: f64,
    /// Thermal diffusion factor alpha.
    alpha: f64,
    /// Molecular diffusion constants: D = a/n (T/273.15)^b, a in 1/(m s).
    a: f64,
    b: f64,
    /// Vertical transport term (eq. 37) Q (1/m^3), U (m), W (1/m^3); q, u, w for O's hump.
    q1: f64,
    u1: f64,
    w1: f64,
}

const N2_MOLAR_MASS: f64 = 28.0134e-3;
const N2_86KM: f64 = 1.129_794e20;
const H_MOLAR_MASS: f64 = 1.007_97e-3;
/// Atomic hydrogen at 500 km, 1/m^3, and its flux phi, 1/(m^2 s) (US76 eq. 38-40 constants).
const H_500KM: f64 = 8.0e10;
const H_FLUX: f64 = 7.2e11;
const H_ALPHA: f64 = -0.25;
const H_A: f64 = 3.305e21;
const H_B: f64 = 0.5;
/// O's second transport term (eq. 37) applies below 97 km.
const O_Q2: f64 = -3.416_248e-12;
const O_U2: f64 = 97e3;
const O_W2: f64 = 5.008_765e-13;

const O: Species = Species {
    molar_mass: 15.9994e-3,
    n_86km: 8.6e16,
    alpha: 0.0,
    a: 6.986e20,
    b: 0.75,
    q1: -5.809_644e-13,
    u1: 56.903_11e3,
    w1: 2.706_240e-14,
};
const O2: Species = Species {
    molar_mass: 31.9988e-3,
    n_86km: 3.030_898e19,
    alpha: 0.0,
    a: 4.863e20,
    b: 0.75,
    q1: 1.366_212e-13,
    u1: 86e3,
    w1: 8.333_333e-14,
};
const AR: Species = Species {
    molar_mass: 39.948e-3,
    n_86km: 1.351_400e18,
    alpha: 0.0,
    a: 4.487e20,
    b: 0.87,
    q1: 9.434_079e-14,
    u1: 86e3,
    w1: 8.333_333e-14,
};
const HE: Species = Species {
    molar_mass: 4.0026e-3,
    n_86km: 7.5817e14,
    alpha: -0.4,
    a: 1.7e21,
    b: 0.691,
    q1: -2.457_369e-13,
    u1: 86e3,
    w1: 6.666_667e-13,
};

/// Table nodes: 86-150 km every 100 m, then 151-1000 km every 1 km.
const FINE_STEP: f64 = 100.0;
const FINE_NODES: usize = 641;
const Z_FINE_TOP: f64 = 150e3;
const COARSE_STEP: f64 = 1000.0;
const NODES: usize = FINE_NODES + 850;
/// Trapezoid substeps per table interval (10 m below 150 km, 50 m above).
const FINE_SUBSTEPS: usize = 10;
const COARSE_SUBSTEPS: usize = 20;

/// US76 mass density, kg/m^3, at geometric altitude `alt_m` (m) in [0, 1000 km].
///
/// Errors: [`AstroError::NonFinite`] for NaN/Inf, [`AstroError::OutOfRange`] outside
/// [0, 1 000 000] m. Above 86 km it reads a 12 kB static table that is integrated once per
/// process (a few milliseconds, no heap allocation): by [`us76_prepare`], which
/// `ForceModel::new` calls for a US76 drag model so that no filter step pays it, or else by
/// the first call above 86 km.
pub fn us76_density(alt_m: f64) -> Result<f64, AstroError> {
    if !alt_m.is_finite() {
        return Err(AstroError::NonFinite("altitude"));
    }
    if !(0.0..=Z_TOP).contains(&alt_m) {
        return Err(AstroError::OutOfRange {
            what: "US76 geometric altitude (m)",
            value: alt_m,
            min: 0.0,
            max: Z_TOP,
        });
    }
    if alt_m <= Z7 {
        return Ok(low_altitude_density(alt_m));
    }
    let table = table();
    let x = if alt_m <= Z_FINE_TOP {
        (alt_m - Z7) / FINE_STEP
    } else {
        (FINE_NODES - 1) as f64 + (alt_m - Z_FINE_TOP) / COARSE_STEP
    };
    let i = (x.floor() as usize).min(NODES - 2);
    let frac = x - i as f64;
    Ok((table[i] + frac * (table[i + 1] - table[i])).exp())
}

/// Layers 0-6 (US76 eqs. 18, 23, 33a, 33b, 42): geometric altitude to density.
fn low_altitude_density(z: f64) -> f64 {
    let h = R0 * z / (R0 + z); // geopotential height, m' (eq. 18)
    let (mut t_base, mut p_base) = (T_SEA, P_SEA);
    let mut result = 0.0;
    for (layer, &lapse) in LAYER_LAPSE.iter().enumerate() {
        let (h_base, h_top) = (LAYER_BASE_H[layer], LAYER_BASE_H[layer + 1]);
        let dh = h.min(h_top) - h_base;
        let t = t_base + lapse * dh;
        let p = if lapse == 0.0 {
            p_base * (-G0 * M0 * dh / (R_GAS * t_base)).exp()
        } else {
            p_base * (t_base / t).powf(G0 * M0 / (R_GAS * lapse))
        };
        result = p * M0 / (R_GAS * t);
        if h <= h_top {
            break;
        }
        (t_base, p_base) = (t, p);
    }
    result
}

/// Kinetic temperature (K) and its gradient (K/m) above 86 km (US76 eqs. 25-31).
fn temperature_high(z: f64) -> (f64, f64) {
    const Z8: f64 = 91e3;
    const Z9: f64 = 110e3;
    const Z10: f64 = 120e3;
    const T7: f64 = 186.8673;
    const TC: f64 = 263.1905;
    const A: f64 = -76.3232;
    const SMALL_A: f64 = -19.9429e3;
    const T9: f64 = 240.0;
    const LK9: f64 = 12.0e-3;
    const T10: f64 = 360.0;
    const T_INF: f64 = 1000.0;
    const LAMBDA: f64 = LK9 / (T_INF - T10);
    if z <= Z8 {
        (T7, 0.0)
    } else if z <= Z9 {
        let u = (z - Z8) / SMALL_A;
        let root = (1.0 - u * u).sqrt();
        (TC + A * root, -A / SMALL_A * u / root)
    } else if z <= Z10 {
        (T9 + LK9 * (z - Z9), LK9)
    } else {
        let ratio = (R0 + Z10) / (R0 + z);
        let decay = (-LAMBDA * (z - Z10) * ratio).exp();
        (
            T_INF - (T_INF - T10) * decay,
            LAMBDA * (T_INF - T10) * ratio * ratio * decay,
        )
    }
}

/// Gravity, m/s^2, at geometric altitude z (US76 eq. 17).
fn gravity(z: f64) -> f64 {
    let ratio = R0 / (R0 + z);
    G0 * ratio * ratio
}

/// Eddy diffusion coefficient K, m^2/s (US76 eq. 7a-7c).
fn eddy_diffusion(z: f64) -> f64 {
    const K7: f64 = 1.2e2;
    if z < 95e3 {
        K7
    } else if z < 115e3 {
        let d = z - 95e3;
        K7 * (1.0 - 4.0e8 / (4.0e8 - d * d)).exp()
    } else {
        0.0
    }
}

/// Atmospheric state at one altitude used by the integrands.
struct Point {
    z: f64,
    t: f64,
    dt_dz: f64,
    g: f64,
    eddy: f64,
}

impl Point {
    fn at(z: f64) -> Point {
        let (t, dt_dz) = temperature_high(z);
        Point {
            z,
            t,
            dt_dz,
            g: gravity(z),
            eddy: eddy_diffusion(z),
        }
    }

    /// Mean molar mass used in eq. 33 and 36: M0 up to 100 km, M(N2) above (section 1.3.1).
    fn mean_molar_mass(&self) -> f64 {
        if self.z <= 100e3 { M0 } else { N2_MOLAR_MASS }
    }

    /// Integrand of N2 (eq. 33): M g/(R* T), 1/m.
    fn y_n2(&self) -> f64 {
        self.mean_molar_mass() * self.g / (R_GAS * self.t)
    }

    /// Integrand f_i + v_i of a diffusing species (eqs. 36, 37), 1/m, given the number density
    /// of the background gas it diffuses through, 1/m^3.
    fn y_diffusing(&self, s: &Species, is_oxygen: bool, n_background: f64) -> f64 {
        let thermal = s.molar_mass + s.alpha * R_GAS * self.dt_dz / self.g;
        let f = if self.eddy > 0.0 {
            let d = s.a / n_background * (self.t / 273.15).powf(s.b);
            self.g * d / ((d + self.eddy) * R_GAS * self.t)
                * (thermal + self.mean_molar_mass() * self.eddy / d)
        } else {
            self.g / (R_GAS * self.t) * thermal
        };
        let mut v = 0.0;
        if self.z <= 150e3 {
            let du = self.z - s.u1;
            v = s.q1 * du * du * (-s.w1 * du * du * du).exp();
            if is_oxygen && self.z <= O_U2 {
                let du2 = O_U2 - self.z;
                v += O_Q2 * du2 * du2 * (-O_W2 * du2 * du2 * du2).exp();
            }
        }
        f + v
    }
}

static TABLE: OnceLock<[f64; NODES]> = OnceLock::new();

fn table() -> &'static [f64; NODES] {
    TABLE.get_or_init(|| build_table(FINE_SUBSTEPS, COARSE_SUBSTEPS))
}

/// Integrates the 86-1000 km table of [`us76_density`] now, if it is not built yet (a few
/// milliseconds once per process; later calls return at once). Call it at construction time
/// (`ForceModel::new` does) so that no density evaluation inside a time-critical step builds it.
pub fn us76_prepare() {
    table();
}

/// Whether the table of [`us76_density`] has been built in this process.
pub fn us76_is_prepared() -> bool {
    TABLE.get().is_some()
}

/// Altitude of table node `i`, m.
fn node_altitude(i: usize) -> f64 {
    if i < FINE_NODES {
        Z7 + i as f64 * FINE_STEP
    } else {
        Z_FINE_TOP + (i - (FINE_NODES - 1)) as f64 * COARSE_STEP
    }
}

/// Index of the 150 km node and number of 1-km nodes from 150 to 500 km (hydrogen region).
const H_FIRST_NODE: usize = FINE_NODES - 1;
const H_NODES: usize = 351;

/// Species integrated from 86 km, in integration order: each one's background gas consists of
/// species before it (O and O2 diffuse through N2; Ar and He through N2 + O + O2).
const N2_INDEX: usize = 0;
const DIFFUSING: [&Species; 4] = [&O, &O2, &AR, &HE];
const N_86KM: [f64; 5] = [N2_86KM, O.n_86km, O2.n_86km, AR.n_86km, HE.n_86km];
const MOLAR_MASS: [f64; 5] = [
    N2_MOLAR_MASS,
    O.molar_mass,
    O2.molar_mass,
    AR.molar_mass,
    HE.molar_mass,
];

/// Integrand of species `k` at `p`; `n` must hold the densities at `p` of species 0..k.
fn integrand(k: usize, p: &Point, n: &[f64; 5]) -> f64 {
    match k {
        N2_INDEX => p.y_n2(),
        1 | 2 => p.y_diffusing(DIFFUSING[k - 1], k == 1, n[0]),
        _ => p.y_diffusing(DIFFUSING[k - 1], false, n[0] + n[1] + n[2]),
    }
}

/// Integrate eqs. 33-37 upward from 86 km and eqs. 38-40 for H; returns ln rho at the nodes.
/// `fine_substeps`/`coarse_substeps`: trapezoid steps per 100 m / 1 km table interval.
fn build_table(fine_substeps: usize, coarse_substeps: usize) -> [f64; NODES] {
    const T7: f64 = 186.8673;
    // n_i(z) = n_i(86 km) T7/T(z) exp(-integral of y_i from 86 km to z)   (eqs. 33, 34)
    let mut integral = [0.0_f64; 5];
    let start = Point::at(Z7);
    let mut n = N_86KM;
    let mut y: [f64; 5] = core::array::from_fn(|k| integrand(k, &start, &n));
    let mut rho = [0.0_f64; NODES];
    let mut h_background = [0.0_f64; H_NODES];
    for node in 0..NODES {
        if node > 0 {
            let (z0, z1) = (node_altitude(node - 1), node_altitude(node));
            let substeps = if node < FINE_NODES {
                fine_substeps
            } else {
                coarse_substeps
            };
            let h = (z1 - z0) / substeps as f64;
            for s in 1..=substeps {
                let next = Point::at(z0 + s as f64 * h);
                for k in 0..5 {
                    let yk = integrand(k, &next, &n);
                    integral[k] += 0.5 * h * (y[k] + yk);
                    y[k] = yk;
                    // n[k] now moves to `next`; species after k read it as background.
                    n[k] = N_86KM[k] * T7 / next.t * (-integral[k]).exp();
                }
            }
        }
        rho[node] = n.iter().zip(&MOLAR_MASS).map(|(n, m)| n * m).sum::<f64>() / AVOGADRO;
        if (H_FIRST_NODE..H_FIRST_NODE + H_NODES).contains(&node) {
            h_background[node - H_FIRST_NODE] = n.iter().sum();
        }
    }
    add_hydrogen(&mut rho, &h_background);
    rho.map(f64::ln)
}

/// Adds the mass density of atomic hydrogen (US76 eqs. 38-40) to `rho` at the nodes from
/// 150 km up; `background` is the total number density of the other species at 150-500 km.
fn add_hydrogen(rho: &mut [f64; NODES], background: &[f64; H_NODES]) {
    let z_of = |k: usize| Z_FINE_TOP + k as f64 * COARSE_STEP;
    let t11 = temperature_high(500e3).0;
    let y_tau = |z: f64| H_MOLAR_MASS * gravity(z) / (R_GAS * temperature_high(z).0);
    // Below 500 km: integrate downward from 500 km.
    let mut tau = 0.0; // integral from 500 km to z of y_tau (negative below 500 km)
    let mut flux_integral = 0.0; // integral from z to 500 km of (phi/D)(T/T11)^(1+alpha) e^tau
    let flux_integrand = |k: usize, tau: f64| {
        let t = temperature_high(z_of(k)).0;
        let d = H_A / background[k] * (t / 273.15).powf(H_B);
        H_FLUX / d * (t / t11).powf(1.0 + H_ALPHA) * tau.exp()
    };
    let mut previous = flux_integrand(H_NODES - 1, 0.0);
    for k in (0..H_NODES).rev() {
        if k < H_NODES - 1 {
            tau -= 0.5 * COARSE_STEP * (y_tau(z_of(k)) + y_tau(z_of(k + 1)));
            let current = flux_integrand(k, tau);
            flux_integral += 0.5 * COARSE_STEP * (previous + current);
            previous = current;
        }
        let t = temperature_high(z_of(k)).0;
        let n_h = (H_500KM - flux_integral) * (t11 / t).powf(1.0 + H_ALPHA) * (-tau).exp();
        rho[H_FIRST_NODE + k] += n_h * H_MOLAR_MASS / AVOGADRO;
    }
    // Above 500 km: diffusive equilibrium (eq. 39 with zero flux term).
    tau = 0.0;
    for (node, rho_node) in rho.iter_mut().enumerate().skip(H_FIRST_NODE + H_NODES) {
        let (z0, z1) = (node_altitude(node - 1), node_altitude(node));
        tau += 0.5 * (z1 - z0) * (y_tau(z0) + y_tau(z1));
        let t = temperature_high(z1).0;
        let n_h = H_500KM * (t11 / t).powf(1.0 + H_ALPHA) * (-tau).exp();
        *rho_node += n_h * H_MOLAR_MASS / AVOGADRO;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// US76 tables (NOAA-S/T 76-1562, table I), as quoted in docs/reference.md section 6, plus
    /// the sea-level density 1.2250 kg/m^3. Requirement: within 1 %.
    #[test]
    fn reproduces_published_table() {
        let table = [
            (0.0, 1.2250),
            (100.0, 5.604e-7),
            (150.0, 2.076e-9),
            (200.0, 2.541e-10),
            (300.0, 1.916e-11),
            (400.0, 2.803e-12),
            (500.0, 5.215e-13),
            (600.0, 1.137e-13),
            (700.0, 3.070e-14),
            (800.0, 1.136e-14),
            (900.0, 5.759e-15),
            (1000.0, 3.561e-15),
        ];
        let mut worst = 0.0_f64;
        for (alt_km, expected) in table {
            let rho = us76_density(alt_km * 1e3).expect("in range");
            worst = worst.max((rho / expected - 1.0).abs());
        }
        eprintln!("US76 vs published table: max relative difference {worst:.2e}");
        assert!(worst <= 0.01, "{worst}");
    }

    /// Against ussa1976 0.3.4 (scripts/gen_fields_vectors.py): 401 altitudes, 0-1000 km
    /// (5 km grid + 200 random). Below 86 km both evaluate the same closed forms, except that
    /// ussa1976 uses M0 = 28.964425 g/mol against the document's 28.9644 (ratio - 1 = 8.7e-7),
    /// which enters the pressure exponent g0 M0 dh/(R* T) (<= 12.6 at 86 km): <= 1.2e-5, so
    /// 1.5e-5. Above 86 km we compare with ussa1976 run with atomic oxygen's mean molar mass
    /// as in the document (the
    /// shipped package differs by up to 6.7 %, see the module docs): 0.2 % covers ussa1976's
    /// coarse integration grid (100 m to 150 km, then 100 geometric steps of 3-19 km).
    #[test]
    fn matches_ussa1976() {
        let rows: Vec<Vec<f64>> = include_str!("../../testdata/fields_us76_ussa1976.csv")
            .lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|f| f.parse().expect("numeric CSV field"))
                    .collect()
            })
            .collect();
        assert!(rows.len() >= 400);
        let (mut worst_low, mut worst_high, mut worst_shipped) = (0.0_f64, 0.0_f64, 0.0_f64);
        for row in &rows {
            let (alt, shipped, document) = (row[0], row[1], row[2]);
            let rho = us76_density(alt).expect("in range");
            if alt <= Z7 {
                worst_low = worst_low.max((rho / shipped - 1.0).abs());
            } else {
                worst_high = worst_high.max((rho / document - 1.0).abs());
                worst_shipped = worst_shipped.max((rho / shipped - 1.0).abs());
            }
        }
        eprintln!(
            "US76 vs ussa1976: <= 86 km {worst_low:.2e}; > 86 km {worst_high:.2e} \
             (document O), {worst_shipped:.2e} (shipped)"
        );
        assert!(worst_low <= 1.5e-5, "{worst_low}");
        assert!(worst_high <= 2e-3, "{worst_high}");
    }

    /// Halving every trapezoid step changes ln rho by at most 5e-5 anywhere (measured 1.3e-5;
    /// for an O(h^2) rule the shipped table's own error is then 4/3 of that): the integration
    /// error is negligible against the model's 1 % requirement.
    #[test]
    fn integration_is_converged() {
        let coarse = build_table(FINE_SUBSTEPS, COARSE_SUBSTEPS);
        let fine = build_table(2 * FINE_SUBSTEPS, 2 * COARSE_SUBSTEPS);
        let worst = coarse
            .iter()
            .zip(&fine)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("US76 step halving: max |d ln rho| = {worst:.2e}");
        assert!(worst <= 5e-5, "{worst}");
    }

    /// The two regions meet at 86 km: the species sum there (eq. 41) against the layered
    /// pressure/temperature form (eq. 42). The 1976 document's own 86 km values differ by
    /// its 4-5 digit rounding of the 86 km number densities, so 1e-3.
    #[test]
    fn continuous_at_86_km() {
        let below = us76_density(Z7).expect("in range");
        let above = us76_density(Z7 + 1e-3).expect("in range");
        eprintln!("US76 at 86 km: layered {below:e}, species {above:e}");
        assert!((above / below - 1.0).abs() <= 1e-3);
    }

    #[test]
    fn rejects_bad_altitudes() {
        assert!(matches!(
            us76_density(f64::NAN),
            Err(AstroError::NonFinite(_))
        ));
        assert!(matches!(
            us76_density(-1.0),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(matches!(
            us76_density(1000.001e3),
            Err(AstroError::OutOfRange { .. })
        ));
        assert!(us76_density(1000e3).is_ok());
    }
}
