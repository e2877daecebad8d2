//! Quaternion conventions, kinematics and the error-attitude parametrisation.
//!
//! Convention (workspace contract): `q_body_from_eci` is a Hamilton unit quaternion
//! (`nalgebra::UnitQuaternion`) with `v_body = q_body_from_eci * v_eci`, so its rotation matrix
//! is the attitude matrix A of Markley and Crassidis, *Fundamentals of Spacecraft Attitude
//! Determination and Control* (2014), chapter 2, and `dA/dt = -[w x] A` (ibid. chapter 3)
//! with `w` the body rate with respect to ECI in body axes, rad/s. On the bus and in CSV files
//! quaternions are scalar-first `[w, x, y, z]` (this also settles erratum 1 of docs/reference.md).
//!
//! The attitude error is multiplicative and taken on the left, in body axes:
//! `q_true = dq (x) q_ref`, i.e. `A_true = A(dq) A_ref`. The filter carries `dq` as generalised
//! Rodrigues parameters (GRP) with `a = 1`, `f = 4` (Crassidis and Markley, "Unscented Filtering
//! for Spacecraft Attitude Estimation", JGCD 26(4), 2003): `dp = 4 tan(theta/4) e`,
//! which equals the rotation angle vector `theta e` in radians to first order. The covariance is
//! therefore in rad^2 and not a quarter of it (erratum 5), and GRP need no guard up to 180 deg.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// GRP parameter `a` (Crassidis and Markley 2003).
pub const GRP_A: f64 = 1.0;
/// GRP parameter `f = 2 (a + 1)`, which makes `dp` equal to the rotation angle vector to first
/// order (Crassidis and Markley 2003).
pub const GRP_F: f64 = 2.0 * (GRP_A + 1.0);

/// Cross-product matrix `[v x]`, so that `skew(v) * u = v x u`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Time derivative of an (unnormalised) `q_body_from_eci` for the body rate `w_body_rad_s`:
/// `dq/dt = -1/2 (0, w) (x) q`, the Hamilton form of `dA/dt = -[w x] A`
/// (Markley and Crassidis 2014, chapter 3, written for the conjugate of their scalar-last
/// quaternion). Returns a quaternion per second.
pub fn quaternion_rate(q: &Quaternion<f64>, w_body_rad_s: &Vector3<f64>) -> Quaternion<f64> {
    Quaternion::from_parts(0.0, *w_body_rad_s) * *q * -0.5
}

/// Generalised Rodrigues parameters (`a = 1`, `f = 4`) of an error quaternion:
/// `dp = f dq_v / (a + dq_w)` (Crassidis and Markley 2003). The sign of `dq` is chosen
/// with `dq_w >= 0` (shortest rotation), so `|dp| <= 4` and the map never divides by zero.
pub fn grp_from_quaternion(dq: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = if dq.w >= 0.0 {
        (dq.w, dq.imag())
    } else {
        (-dq.w, -dq.imag())
    };
    v * (GRP_F / (GRP_A + w))
}

/// Error quaternion from generalised Rodrigues parameters (`a = 1`, `f = 4`), the inverse of
/// [`grp_from_quaternion`] (Crassidis and Markley 2003; with `a = 1` it reduces to
/// `dq_w = (f^2 - |dp|^2) / (f^2 + |dp|^2)`, `dq_v = 2 f dp / (f^2 + |dp|^2)`), exactly unit.
pub fn quaternion_from_grp(dp: &Vector3<f64>) -> UnitQuaternion<f64> {
    let p2 = dp.norm_squared();
    let f2 = GRP_F * GRP_F;
    let denom = f2 + p2;
    UnitQuaternion::new_unchecked(Quaternion::from_parts(
        (f2 - p2) / denom,
        dp * (2.0 * GRP_F / denom),
    ))
}

/// The star-tracker residual: the GRP 3-vector of `q_meas (x) q_pred^-1`, i.e.
/// `4 tan(theta/4) e` for the rotation `theta e` between them, in radians to first order.
///
/// docs/reference.md section 4 names twice the vector part, `2 sin(theta/2) e`; both equal
/// `theta e` to first order (so R is in rad^2, erratum 5), but the GRP is the filter's own
/// attitude coordinate, so the star-tracker measurement is *linear* in the error state:
/// `h(x) = dp`. With `2 sin(theta/2)` the map bends across the simplex spread (points sit
/// ~4.5 sigma out) and, measured on a 30 deg initial error, the first update left 7 deg with a
/// collapsed covariance and the filter diverged; with the GRP one update lands on the
/// measurement. Never a 4-vector difference; independent of both quaternions' signs.
pub fn attitude_residual(
    q_meas: &UnitQuaternion<f64>,
    q_pred: &UnitQuaternion<f64>,
) -> Vector3<f64> {
    grp_from_quaternion(&(q_meas * q_pred.inverse()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tolerance for identities that hold in exact arithmetic: a few ulps of O(1) numbers.
    const EXACT: f64 = 1e-14;

    #[test]
    fn skew_is_cross_product() {
        let v = Vector3::new(0.3, -1.2, 2.5);
        let u = Vector3::new(-0.7, 0.4, 1.1);
        assert!((skew(&v) * u - v.cross(&u)).norm() < EXACT);
    }

    #[test]
    fn grp_round_trip_and_small_angle_equals_rotation_vector() {
        for (axis, angle) in [
            (Vector3::new(1.0, 2.0, -0.5), 1e-6),
            (Vector3::new(-0.3, 0.2, 0.9), 0.5),
            (Vector3::new(0.0, 0.0, 1.0), 3.0),
        ] {
            let q = UnitQuaternion::from_scaled_axis(axis.normalize() * angle);
            let dp = grp_from_quaternion(&q);
            // dp = 4 tan(theta/4) e (Crassidis and Markley 2003): checks the constants a, f.
            let expected = axis.normalize() * (4.0 * (angle / 4.0).tan());
            assert!((dp - expected).norm() < EXACT * 4.0, "{dp} vs {expected}");
            let back = quaternion_from_grp(&dp);
            assert!(back.angle_to(&q) < 1e-12);
            assert!((back.norm() - 1.0).abs() < EXACT);
        }
    }

    #[test]
    fn grp_takes_the_short_way_for_negated_quaternions() {
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.2, 0.3));
        let neg = UnitQuaternion::new_unchecked(-q.into_inner());
        assert!((grp_from_quaternion(&q) - grp_from_quaternion(&neg)).norm() < EXACT);
    }

    #[test]
    fn residual_is_the_rotation_vector_to_first_order_and_sign_invariant() {
        let q_pred = UnitQuaternion::from_euler_angles(0.3, -0.4, 1.2);
        let small = Vector3::new(1e-4, -2e-4, 3e-4);
        let q_meas = UnitQuaternion::from_scaled_axis(small) * q_pred;
        // For a rotation of theta the residual is 4 tan(theta/4) e: equal to theta e within
        // theta^3/48 = 1.1e-12 here (|theta| = 3.7e-4 rad), so 1e-11.
        assert!((attitude_residual(&q_meas, &q_pred) - small).norm() < 1e-11);
        let neg = UnitQuaternion::new_unchecked(-q_meas.into_inner());
        assert!((attitude_residual(&neg, &q_pred) - small).norm() < 1e-11);
    }
}
