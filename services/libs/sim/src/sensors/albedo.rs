//! Earth albedo irradiance on the spacecraft's faces: a uniform-albedo Lambertian Earth,
//! integrated numerically over the Earth disc as seen from the satellite.
//!
//! Model (Bhanderi 2005, "Spacecraft Attitude Determination with Earth Albedo Corrected Sun
//! Sensor Measurements", PhD thesis, Aalborg University, ch. 4, with the TOMS reflectivity map
//! replaced by one constant albedo `a`): the Earth point p seen along direction u from the
//! satellite, lit at incidence cos(theta_in) = p_hat . s_hat > 0, is a Lambertian reflector of
//! radiance L = a E_sun cos(theta_in) / pi, so a face of normal n receives
//! E = integral over the Earth disc of L max(0, n . u) dOmega.
//! The disc (nadir angle up to asin(R / |r|)) is divided into `RINGS` rings of equal nadir
//! angle and `SECTORS` azimuth sectors with exact solid angles; the midpoint of each cell is
//! traced to the sphere. Quadrature error: +0.1 % against the exact integral for a nadir face
//! at 600 km over the sub-solar point (0.82899 x a), +0.5 % in the far field (see the tests).
//! The Earth is a sphere of the IUGG mean radius.

use nalgebra::Vector3;

/// IUGG mean Earth radius R1 (m) (Moritz 2000, Geodetic Reference System 1980).
pub const EARTH_MEAN_RADIUS_M: f64 = 6_371_008.8;

/// Rings of the disc quadrature (equal steps of nadir angle).
const RINGS: usize = 16;
/// Azimuth sectors of the disc quadrature.
const SECTORS: usize = 32;

/// Albedo irradiance on each face, as a fraction of the solar irradiance at the Earth.
///
/// `r_sat_eci_m` satellite position; `sun_hat_eci` unit vector from the Earth to the Sun;
/// `normals_eci` outward unit face normals in the same frame; `albedo` in [0, 1].
/// The result is 0 for faces that do not see the Earth and for a satellite whose whole
/// visible Earth is in night.
pub fn albedo_irradiance_ratio<const N: usize>(
    r_sat_eci_m: &Vector3<f64>,
    sun_hat_eci: &Vector3<f64>,
    normals_eci: &[Vector3<f64>; N],
    albedo: f64,
) -> [f64; N] {
    let mut out = [0.0; N];
    let rho = r_sat_eci_m.norm();
    if albedo <= 0.0 || rho <= EARTH_MEAN_RADIUS_M {
        return out;
    }
    let nadir = -r_sat_eci_m / rho;
    // Any unit vector not parallel to nadir completes an orthonormal triad.
    let helper = if nadir.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = nadir.cross(&helper).normalize();
    let e2 = nadir.cross(&e1);
    let disc_radius = (EARTH_MEAN_RADIUS_M / rho).asin();
    let d_eta = disc_radius / RINGS as f64;
    let d_az = core::f64::consts::TAU / SECTORS as f64;
    let r2 = EARTH_MEAN_RADIUS_M * EARTH_MEAN_RADIUS_M;
    for ring in 0..RINGS {
        let eta0 = ring as f64 * d_eta;
        let eta = eta0 + 0.5 * d_eta;
        let (sin_e, cos_e) = eta.sin_cos();
        let solid_angle = (eta0.cos() - (eta0 + d_eta).cos()) * d_az;
        // Distance along the ray to the near intersection with the sphere.
        let range = rho * cos_e - (r2 - rho * rho * sin_e * sin_e).max(0.0).sqrt();
        for sector in 0..SECTORS {
            let (sin_a, cos_a) = ((sector as f64 + 0.5) * d_az).sin_cos();
            let u = nadir * cos_e + (e1 * cos_a + e2 * sin_a) * sin_e;
            let p_hat = (r_sat_eci_m + u * range) / EARTH_MEAN_RADIUS_M;
            let cos_in = p_hat.dot(sun_hat_eci);
            if cos_in <= 0.0 {
                continue;
            }
            let weight = albedo * cos_in / core::f64::consts::PI * solid_angle;
            for (e, n) in out.iter_mut().zip(normals_eci.iter()) {
                let cos_face = n.dot(&u);
                if cos_face > 0.0 {
                    *e += weight * cos_face;
                }
            }
        }
    }
    out
}
