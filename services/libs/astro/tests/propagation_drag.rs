//! Drag against an independent propagator with matched models: one day of the SEAM geometry
//! (sun-synchronous i = 97.79 deg, LTAN 21:00, from 2026-03-20T00:00:00Z) at 400 km and
//! 600 km, EGM96 18x18 with and without US76 drag.
//!
//! Vectors: `testdata/prop_drag_scipy.json`, written by
//! `scripts/gen_drag_propagation_vectors.py` with satkit 0.24.1, satkit-data 0.9.0,
//! ussa1976 0.3.4, scipy 1.17.1, numpy 2.4.6: scipy's DOP853 (rtol 1e-13, atol 1e-7)
//! integrating satkit's EGM96 18x18 gravity on ITRF positions, satkit's IAU 2006/2000A
//! GCRF <-> ITRF rotation (with its EOP table) and WGS-84 height, and drag
//! -1/2 rho Cd A/m |v_rel| v_rel in a co-rotating atmosphere with the US76 density of
//! ussa1976 (atomic oxygen's eq. 36 molar mass read as in the 1976 document, the reading of
//! our us76.rs; see the script), Cd 2.2, A 0.039 m^2, m 4 kg.
//! The same script checks its propagator against satkit's own RKV9(8) on the no-drag 600 km
//! case: 0.15 mm after a day (stored in the file).
//!
//! Matched: the force models, initial states, UT1-UTC and polar motion at the epoch.
//! ussa1976's own integration grid (3-28 km steps above 150 km, 6.4e-4 low at 400 km) is
//! refined 170x by the script, so its density is converged to about 3e-6.
//! Not matched: the frame model (2000B vs 2000A, < 1 mas; the EOP held constant vs
//! interpolated: 0.9 ms of UT1 over the day) and the density's numerics (two independent
//! integrations of the US76 equations, 3e-6 apart at 400 km).

use astro::forces::{AtmosphereModel, Drag, ForceModel, ForceModelConfig, GravityModel};
use astro::frames::EarthOrientation;
use astro::integrators::{AdaptiveOptions, Tableau, propagate_adaptive, propagate_fixed};
use astro::time::Epoch;
use nalgebra::{SVector, Vector3};
use serde_json::Value;

const VECTORS: &str = include_str!("../testdata/prop_drag_scipy.json");

fn vec3(v: &Value) -> Vector3<f64> {
    let c = |i: usize| v[i].as_f64().expect("number");
    Vector3::new(c(0), c(1), c(2))
}

fn case<'a>(doc: &'a Value, name: &str) -> &'a Value {
    doc["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .find(|c| c["name"] == name)
        .expect("case in the vector file")
}

/// EGM96 18x18, plus US76 drag with the case's Cd, area and mass when `drag` is set.
fn config(doc: &Value, case: &Value, drag: bool) -> ForceModelConfig {
    let eop = &doc["eop_at_epoch"];
    let number = |v: &Value| v.as_f64().expect("number");
    let d = &case["drag"];
    ForceModelConfig {
        gravity: GravityModel::Egm96 {
            degree: 18,
            order: 18,
        },
        sun: None,
        moon: None,
        drag: drag.then(|| {
            assert_eq!(d["atmosphere"].as_str(), Some("us76"));
            Drag {
                cd: number(&d["cd"]),
                area_m2: number(&d["area_m2"]),
                atmosphere: AtmosphereModel::Us76,
            }
        }),
        srp: None,
        mass_kg: if d.is_null() {
            4.0
        } else {
            number(&d["mass_kg"])
        },
        eop: EarthOrientation {
            ut1_utc_s: number(&eop["ut1_utc_s"]),
            xp_rad: number(&eop["xp_rad"]),
            yp_rad: number(&eop["yp_rad"]),
        },
    }
}

/// Our propagation of the case's initial state with `cfg`, compared at every output time:
/// the largest position difference, m. `adaptive` selects DP8(7) at rel_tol 1e-13 (the
/// truth's setting) instead of the filters' fixed 30 s step.
fn max_difference(doc: &Value, case: &Value, cfg: &ForceModelConfig, adaptive: bool) -> f64 {
    let t0 = Epoch::from_utc_iso(doc["epoch_utc"].as_str().expect("epoch")).expect("valid epoch");
    let model = ForceModel::new(cfg).expect("valid model");
    let mut rhs = |t_s: f64, x: &SVector<f64, 6>| {
        let env = model.environment(t0.plus_seconds(t_s));
        let r = x.fixed_rows::<3>(0).into_owned();
        let v = x.fixed_rows::<3>(3).into_owned();
        let a = model.accel_eci(&env, &r, &v);
        SVector::<f64, 6>::new(v.x, v.y, v.z, a.x, a.y, a.z)
    };
    let r0 = vec3(&case["initial"]["eci_m"]);
    let v0 = vec3(&case["initial"]["eci_m_s"]);
    let mut x = SVector::<f64, 6>::new(r0.x, r0.y, r0.z, v0.x, v0.y, v0.z);
    let mut t = 0.0;
    let mut dr_max = 0.0_f64;
    for s in case["states"].as_array().expect("states") {
        let t1 = s["t_s"].as_f64().expect("t_s");
        x = if adaptive {
            let opts = AdaptiveOptions {
                rel_tol: 1e-13,
                abs_tol: 0.0,
                ..AdaptiveOptions::default()
            };
            propagate_adaptive(Tableau::Dp87, &mut rhs, t, &x, t1, &opts)
                .expect("propagation")
                .0
        } else {
            propagate_fixed(Tableau::Dp87, &mut rhs, t, &x, t1, 30.0).expect("propagation")
        };
        t = t1;
        dr_max = dr_max.max((x.fixed_rows::<3>(0).into_owned() - vec3(&s["eci_m"])).norm());
    }
    dr_max
}

/// The drag effect in the oracle's own vectors: largest distance between its drag and
/// no-drag runs, m.
fn drag_effect(drag_case: &Value, nodrag_case: &Value) -> f64 {
    let a = drag_case["states"].as_array().expect("states");
    let b = nodrag_case["states"].as_array().expect("states");
    a.iter()
        .zip(b)
        .map(|(a, b)| (vec3(&a["eci_m"]) - vec3(&b["eci_m"])).norm())
        .fold(0.0, f64::max)
}

/// Issue 2 / audit: drag was never checked against an oracle. After one day, with matched
/// models, our propagation with drag agrees with the independent one far better than the
/// drag effect itself (measured, printed with --nocapture; fixed 30 s DP8(7) and adaptive
/// DP8(7) at rel_tol 1e-13 alike):
/// - 400 km: drag effect 18.39 km; agreement 0.163 m (no drag: 1.3 mm);
/// - 600 km: drag effect 734 m; agreement 6.8 mm (no drag: 1.2 mm).
///
/// Without drag what remains is the frame (2000B vs 2000A, constant vs interpolated EOP: the
/// same 1.2 mm as the satkit comparison). With drag the difference is 9e-6 of the drag effect
/// at both heights: the two US76 densities are independent numerical integrations of the same
/// equations (ours: trapezoids with an estimated error of 1.7e-5, us76.rs; the oracle's
/// refined ussa1976: about 3e-6, see the script), and they differ by 3e-6 at 400 km
/// (2.80256e-12 vs 2.80257e-12 kg/m^3). Held to 2.7 mm + 1.8e-5 of the drag effect (0.33 m at
/// 400 km, 1.6 cm at 600 km): a density off by 1e-4 (the 1976 table's own rounding), ussa1976's
/// shipped grid (6.4e-4: 12 m), its oxygen bug (6.7 %), a wrong Cd, area, mass or co-rotation
/// sign all fail. The no-drag cases are held to 2.7 mm.
///
/// Both are regression bounds at 2x what was measured with `cargo test -p astro --test
/// propagation_drag -- --nocapture`: without drag at most 1.331 mm (400 km, adaptive), and with
/// drag at most 8.8e-6 of the drag effect beyond that (400 km: 0.16302 m; 600 km: 6.868 mm,
/// 7.7e-6).
#[test]
fn one_day_with_drag_matches_independent_propagator() {
    let doc: Value = serde_json::from_str(VECTORS).expect("valid JSON");
    for alt in ["400km", "600km"] {
        let with = case(&doc, &format!("egm96_18x18_drag_{alt}"));
        let without = case(&doc, &format!("egm96_18x18_nodrag_{alt}"));
        let effect = drag_effect(with, without);
        for adaptive in [false, true] {
            let dr_drag = max_difference(&doc, with, &config(&doc, with, true), adaptive);
            let dr_nodrag = max_difference(&doc, without, &config(&doc, without, false), adaptive);
            println!(
                "{alt} (adaptive {adaptive}): drag effect {effect:.3} m; agreement with drag \
                 {dr_drag:.4e} m, without {dr_nodrag:.4e} m"
            );
            assert!(dr_nodrag < 2.7e-3, "{alt}: {dr_nodrag} m");
            assert!(
                dr_drag < 2.7e-3 + 1.8e-5 * effect,
                "{alt}: {dr_drag} m vs {effect} m"
            );
        }
    }
}

/// The comparison sees drag: leaving it out of our model puts the 400 km case as far from
/// the oracle's drag run as the drag effect (> 10 km; 18.39 km measured), and a 5 %
/// denser atmosphere (the size of ussa1976 0.3.4's atomic-oxygen bug at 400 km; emulated by
/// scaling Cd, which enters only through rho Cd) moves it by more than 500 m (921 m).
#[test]
fn comparison_is_sensitive_to_drag() {
    let doc: Value = serde_json::from_str(VECTORS).expect("valid JSON");
    let with = case(&doc, "egm96_18x18_drag_400km");
    let dr = max_difference(&doc, with, &config(&doc, with, false), false);
    println!("400 km without drag in our model: {dr:.2} m from the oracle's drag run");
    assert!(dr > 10e3, "{dr} m");
    let mut biased = config(&doc, with, true);
    if let Some(d) = biased.drag.as_mut() {
        d.cd *= 1.05;
    }
    let dr = max_difference(&doc, with, &biased, false);
    println!("400 km with a 5 % denser atmosphere: {dr:.3} m");
    assert!(dr > 500.0, "{dr} m");
}
