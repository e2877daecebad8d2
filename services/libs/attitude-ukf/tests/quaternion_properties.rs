//! Property tests (proptest) of the error-attitude parametrisation in
//! `attitude_ukf::quaternion`: the quaternion <-> GRP maps (`a = 1`, `f = 4`) are inverse to
//! each other on the shortest rotations, and the star-tracker residual is consistent with
//! them: it returns exactly the GRP error that produced the measurement (the measurement is
//! linear in the error state, which the filter relies on), it ignores the quaternions' signs,
//! and swapping measurement and prediction negates it.
//!
//! Tolerances: every map here is a handful of flops on numbers of magnitude <= 4 (`|dp| <= 4`,
//! unit quaternions), each rounding by at most half an ulp (1.1e-16 relative). `EXACT` =
//! 1e-14 allows ~45 ulps of 1 for the maps themselves; `COMPOSED` = 3e-14 covers the residual,
//! which first multiplies two quaternions (16 products, error ~8 ulps per component) and then
//! applies `dp = 4 v / (1 + w)`, whose derivatives are bounded by 4 for `w >= 0`: ~8 x 8 ulps
//! = 1.4e-14 in the worst case, times 2. Measured over 200 000 cases of each property
//! (`PROPTEST_CASES=200000`): largest errors 1.8e-15 (maps) and 2.7e-15 (residual). A wrong
//! constant (`f = 2` for 4, `a = 0` for 1) errs by O(|dp|), ten orders of magnitude above.

use attitude_ukf::quaternion::{attitude_residual, grp_from_quaternion, quaternion_from_grp};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// proptest's defaults (256 cases, `PROPTEST_CASES` overrides), with failing cases saved next
/// to this file (`*.proptest-regressions`, replayed first on the next run): the default
/// location needs a `lib.rs` or `main.rs` above the test and warns for integration tests.
fn proptest_config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

const EXACT: f64 = 1e-14;
const COMPOSED: f64 = 3e-14;

/// Largest rotation tested through the residual, rad: 179 deg. At exactly 180 deg the error
/// rotation has two equally short representations, `dq` and `-dq` with `dq_w = 0`, and the
/// residual may return either (`+dp` or `-dp`, both of norm 4) depending on the last bit of
/// the product; at 179 deg `dq_w = cos(89.5 deg) = 8.7e-3`, far above any rounding.
const MAX_ANGLE_RAD: f64 = 179.0 * std::f64::consts::PI / 180.0;

/// A rotation axis (unit vector) from a point in the cube, away from the origin.
fn axis() -> impl Strategy<Value = Vector3<f64>> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
        .prop_map(|(x, y, z)| Vector3::new(x, y, z))
        .prop_filter("axis away from zero", |v| v.norm() > 0.1)
        .prop_map(|v| v.normalize())
}

/// A rotation angle in [0, max], half the time log-uniform from 1e-9 rad (so that the small
/// angles the filter lives at are covered), half the time uniform.
fn angle(max: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        (-9.0f64..max.log10()).prop_map(|e| 10f64.powf(e)),
        0.0..=max,
    ]
}

/// Any unit quaternion, either sign: a rotation of up to 180 deg about any axis, negated
/// half the time (`q` and `-q` are the same attitude).
fn unit_quaternion() -> impl Strategy<Value = UnitQuaternion<f64>> {
    (axis(), angle(std::f64::consts::PI), any::<bool>()).prop_map(|(axis, angle, negate)| {
        let q = UnitQuaternion::from_scaled_axis(axis * angle);
        if negate {
            UnitQuaternion::new_unchecked(-q.into_inner())
        } else {
            q
        }
    })
}

/// The GRP of a rotation of up to `max` rad: `4 tan(theta/4) e`.
fn grp_within(max: f64) -> impl Strategy<Value = Vector3<f64>> {
    (axis(), angle(max)).prop_map(|(axis, theta)| axis * (4.0 * (theta / 4.0).tan()))
}

/// Rotation angle of `q` in [0, pi], `2 atan2(|q_v|, |q_w|)`: accurate at every angle, unlike
/// `acos(|q_w|)` (`UnitQuaternion::angle`), which loses half the digits near 0.
fn rotation_angle(q: &UnitQuaternion<f64>) -> f64 {
    2.0 * q.imag().norm().atan2(q.w.abs())
}

/// Distance between two quaternions as attitudes (`q` and `-q` are the same).
fn attitude_distance(a: &Quaternion<f64>, b: &Quaternion<f64>) -> f64 {
    (a - b).norm().min((a + b).norm())
}

proptest! {
    #![proptest_config(proptest_config())]

    /// Quaternion -> GRP -> quaternion returns the same attitude for any unit quaternion of
    /// either sign; the GRP takes the short way (`|dp| = 4 tan(theta/4) <= 4` for the rotation
    /// angle `theta` in [0, pi]), and the way back is a unit quaternion.
    #[test]
    fn quaternion_to_grp_and_back_is_the_same_attitude(q in unit_quaternion()) {
        let dp = grp_from_quaternion(&q);
        let theta = rotation_angle(&q);
        prop_assert!(dp.norm() <= 4.0 * (1.0 + EXACT), "|dp| = {}", dp.norm());
        prop_assert!(
            (dp.norm() - 4.0 * (theta / 4.0).tan()).abs() <= EXACT,
            "|dp| = {} for theta = {theta}",
            dp.norm()
        );
        let back = quaternion_from_grp(&dp);
        prop_assert!((back.into_inner().norm() - 1.0).abs() <= EXACT);
        let distance = attitude_distance(&back.into_inner(), &q.into_inner());
        prop_assert!(distance <= EXACT, "round trip moved the attitude by {distance:e}");
    }

    /// GRP -> quaternion -> GRP is the identity on the ball `|dp| <= 4` (rotations up to
    /// 180 deg, the map's image); outside it, `quaternion_from_grp` still gives a unit
    /// quaternion, of the same attitude, whose GRP is the shadow `-16 dp / |dp|^2` (the same
    /// rotation the short way).
    #[test]
    fn grp_to_quaternion_and_back_is_the_identity_on_the_short_rotations(
        dp in grp_within(std::f64::consts::PI),
        outside in (axis(), 4.0f64..1e3).prop_map(|(axis, norm)| axis * norm),
    ) {
        let q = quaternion_from_grp(&dp);
        prop_assert!((q.into_inner().norm() - 1.0).abs() <= EXACT);
        let back = grp_from_quaternion(&q);
        prop_assert!((back - dp).norm() <= EXACT, "{back} vs {dp}");

        let q = quaternion_from_grp(&outside);
        prop_assert!((q.into_inner().norm() - 1.0).abs() <= EXACT);
        let shadow = -outside * (16.0 / outside.norm_squared());
        let back = grp_from_quaternion(&q);
        prop_assert!(
            (back - shadow).norm() <= EXACT * (1.0 + shadow.norm()),
            "{back} vs shadow {shadow}"
        );
        let same = quaternion_from_grp(&shadow);
        prop_assert!(attitude_distance(&same.into_inner(), &q.into_inner()) <= EXACT);
    }

    /// A star-tracker measurement made by applying the GRP error `dp` (up to 179 deg) on the
    /// left of any predicted attitude, `q_meas = q(dp) (x) q_pred`, has residual `dp` whatever
    /// the signs of the two quaternions, and swapping them negates it.
    #[test]
    fn residual_returns_the_error_that_made_the_measurement(
        q_pred in unit_quaternion(),
        dp in grp_within(MAX_ANGLE_RAD),
        negate_measurement in any::<bool>(),
        negate_prediction in any::<bool>(),
    ) {
        let q_meas = quaternion_from_grp(&dp) * q_pred;
        let sign = |q: UnitQuaternion<f64>, negate: bool| {
            if negate { UnitQuaternion::new_unchecked(-q.into_inner()) } else { q }
        };
        let meas = sign(q_meas, negate_measurement);
        let pred = sign(q_pred, negate_prediction);
        let residual = attitude_residual(&meas, &pred);
        prop_assert!((residual - dp).norm() <= COMPOSED, "residual {residual} vs dp {dp}");
        let swapped = attitude_residual(&pred, &meas);
        prop_assert!((swapped + residual).norm() <= COMPOSED, "{swapped} vs -{residual}");
        // Its norm is 4 tan(theta/4) of the angle between the two attitudes.
        let theta = rotation_angle(&(meas * pred.inverse()));
        prop_assert!((residual.norm() - 4.0 * (theta / 4.0).tan()).abs() <= COMPOSED);
    }
}
