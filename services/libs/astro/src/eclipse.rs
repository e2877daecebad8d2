//! Earth shadow on a satellite: the fraction of the solar disc visible (1 = full sun,
//! 0 = umbra). Spherical Earth of radius [`EARTH_SHADOW_RADIUS_M`], no atmosphere.
//!
//! - [`lit_fraction_conical`]: umbra and penumbra cones, the lit fraction being one minus the
//!   area of overlap of the apparent solar and terrestrial discs over the solar disc area
//!   (Montenbruck & Gill 2000, sec. 3.4.2, eqs. 3.85-3.89).
//! - [`lit_fraction_cylindrical`]: the shadow as a cylinder of the Earth's radius along the
//!   Sun-Earth line, 0 or 1 (Montenbruck & Gill 2000, sec. 3.4.1; Vallado 2013 Algorithm 34).
//!
//! Inputs are GCRF positions in metres of the satellite and of the Sun (both geocentric) and
//! must be finite; a satellite at or below the Earth's surface gets 0.

use crate::constants::{EARTH_SHADOW_RADIUS_M, SUN_RADIUS_M};
use nalgebra::Vector3;

/// Conical shadow model: fraction of the solar disc visible from `r_sat_eci`, in [0, 1].
pub fn lit_fraction_conical(r_sat_eci: &Vector3<f64>, r_sun_eci: &Vector3<f64>) -> f64 {
    let sat_dist = r_sat_eci.norm();
    if sat_dist <= EARTH_SHADOW_RADIUS_M {
        return 0.0;
    }
    let to_sun = r_sun_eci - r_sat_eci;
    let sun_dist = to_sun.norm();
    // Apparent radii of the Sun (a) and the Earth (b) and their separation (c), radians.
    let a = (SUN_RADIUS_M / sun_dist).asin();
    let b = (EARTH_SHADOW_RADIUS_M / sat_dist).asin();
    let c = (-r_sat_eci.dot(&to_sun) / (sat_dist * sun_dist))
        .clamp(-1.0, 1.0)
        .acos();
    disc_visible_fraction(a, b, c)
}

/// Fraction of a disc of angular radius `a` (the Sun) not covered by a disc of radius `b`
/// (the Earth) whose centre is `c` away (Montenbruck & Gill 2000 eqs. 3.87-3.89), radians.
fn disc_visible_fraction(a: f64, b: f64, c: f64) -> f64 {
    if c >= a + b {
        return 1.0; // discs apart
    }
    if c <= b - a {
        return 0.0; // Sun fully behind the Earth: umbra
    }
    if c <= a - b {
        return 1.0 - (b * b) / (a * a); // Earth disc inside the solar disc: annular
    }
    let x = (c * c + a * a - b * b) / (2.0 * c);
    let y = (a * a - x * x).max(0.0).sqrt();
    let overlap = a * a * (x / a).clamp(-1.0, 1.0).acos()
        + b * b * ((c - x) / b).clamp(-1.0, 1.0).acos()
        - c * y;
    (1.0 - overlap / (core::f64::consts::PI * a * a)).clamp(0.0, 1.0)
}

/// Cylindrical shadow model: 0 if the satellite is behind the Earth inside the cylinder of
/// radius [`EARTH_SHADOW_RADIUS_M`] along the Sun direction, else 1.
pub fn lit_fraction_cylindrical(r_sat_eci: &Vector3<f64>, r_sun_eci: &Vector3<f64>) -> f64 {
    let sun_dir = r_sun_eci.normalize();
    let along = r_sat_eci.dot(&sun_dir);
    if along >= 0.0 {
        return 1.0;
    }
    let perpendicular = (r_sat_eci - along * sun_dir).norm();
    if perpendicular < EARTH_SHADOW_RADIUS_M {
        0.0
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::AU_M;

    const R_LEO: f64 = 6_978_137.0; // 600 km altitude

    fn sun() -> Vector3<f64> {
        Vector3::new(AU_M, 0.0, 0.0)
    }

    /// Satellite in the x-y plane at `angle` from the anti-Sun direction.
    fn sat_at(angle: f64) -> Vector3<f64> {
        Vector3::new(-R_LEO * angle.cos(), R_LEO * angle.sin(), 0.0)
    }

    #[test]
    fn behind_is_dark_and_sunward_is_lit() {
        assert_eq!(lit_fraction_conical(&sat_at(0.0), &sun()), 0.0);
        assert_eq!(lit_fraction_cylindrical(&sat_at(0.0), &sun()), 0.0);
        let sunward = Vector3::new(R_LEO, 0.0, 0.0);
        assert_eq!(lit_fraction_conical(&sunward, &sun()), 1.0);
        assert_eq!(lit_fraction_cylindrical(&sunward, &sun()), 1.0);
        // Inside the Earth: dark by definition.
        assert_eq!(
            lit_fraction_conical(&Vector3::new(1.0, 0.0, 0.0), &sun()),
            0.0
        );
    }

    #[test]
    fn penumbra_is_monotonic_and_brackets_the_cylinder_edge() {
        // Sweep outwards across the shadow edge (at asin(R_E / r) = 1.152 rad from the anti-Sun
        // point for 600 km) from 1.10 to 1.20 rad in 1e-5 rad steps (70 m along track): the
        // lit fraction never decreases, passes through the penumbra (strictly between 0 and 1
        // at some samples), and the cylinder edge lies inside the penumbra: conical is 0
        // (umbra) or 1 only where cylindrical agrees.
        let mut previous = 0.0;
        let mut penumbra_samples = 0;
        assert_eq!(lit_fraction_conical(&sat_at(1.10), &sun()), 0.0);
        for i in 0..=10_000 {
            let angle = 1.10 + f64::from(i) * 1e-5;
            let r = sat_at(angle);
            let conical = lit_fraction_conical(&r, &sun());
            assert!(
                conical >= previous,
                "decreases at {angle}: {previous} -> {conical}"
            );
            previous = conical;
            if conical > 0.0 && conical < 1.0 {
                penumbra_samples += 1;
            } else {
                assert_eq!(lit_fraction_cylindrical(&r, &sun()), conical, "at {angle}");
            }
        }
        assert_eq!(previous, 1.0);
        // Penumbra width at 600 km: about 2 x Sun radius (0.00465 rad) x distance to the limb
        // (2.8e6 m) / R / sin(elevation) ~ 1e-3 rad of orbit angle, i.e. ~100 samples or more.
        assert!(penumbra_samples > 50, "{penumbra_samples}");
    }

    #[test]
    fn overlap_area_matches_numerical_integration() {
        // Independent check of eqs. 3.87-3.89: count grid points of the solar disc outside
        // the Earth disc (2000 x 2000 grid: area error ~ perimeter/grid ~ 2e-3).
        let a = 1.0;
        for &(b, c) in &[
            (3.0, 2.5),
            (3.0, 3.2),
            (3.0, 3.9),
            (0.5, 0.8),
            (0.5, 0.2),
            (1.5, 1.0),
        ] {
            let n = 2_000;
            let (mut inside_sun, mut visible) = (0u32, 0u32);
            for i in 0..n {
                for j in 0..n {
                    let x = -a + 2.0 * a * (f64::from(i) + 0.5) / f64::from(n);
                    let y = -a + 2.0 * a * (f64::from(j) + 0.5) / f64::from(n);
                    if x * x + y * y <= a * a {
                        inside_sun += 1;
                        if (x - c) * (x - c) + y * y > b * b {
                            visible += 1;
                        }
                    }
                }
            }
            let numeric = f64::from(visible) / f64::from(inside_sun);
            let analytic = disc_visible_fraction(a, b, c);
            assert!(
                (numeric - analytic).abs() < 2e-3,
                "b {b} c {c}: {numeric} vs {analytic}"
            );
        }
    }
}
