//! Static attitude determination from two vector observations: TRIAD and QUEST.
//!
//! Both return `q_body_from_eci` such that `b_i ~ q * r_i` for body observations `b_i` and
//! reference (ECI) directions `r_i`; they seed the filter (docs/reference.md section 4: initialise
//! from TRIAD or QUEST rather than from an arbitrary quaternion). Both are evaluated once, at
//! initialisation, and allocate nothing.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

use crate::error::AttitudeError;

/// One unit-vector observation pair for QUEST: body direction, reference (ECI) direction and
/// its measurement standard deviation (rad), which sets the weight `1/sigma^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VectorObservation {
    /// Measured direction in body axes (any non-zero length; normalised here).
    pub body: Vector3<f64>,
    /// Model direction in ECI axes (any non-zero length; normalised here).
    pub reference: Vector3<f64>,
    /// Angular standard deviation of the observation, rad (> 0).
    pub sigma_rad: f64,
}

fn unit(v: &Vector3<f64>, what: &'static str) -> Result<Vector3<f64>, AttitudeError> {
    if !v.iter().all(|c| c.is_finite()) {
        return Err(AttitudeError::NonFinite(what));
    }
    let n = v.norm();
    if n <= f64::MIN_POSITIVE {
        return Err(AttitudeError::OutOfRange {
            what,
            value: n,
            min: f64::MIN_POSITIVE,
            max: f64::MAX,
        });
    }
    Ok(v / n)
}

fn check_separation(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    min_separation_deg: f64,
) -> Result<(), AttitudeError> {
    let separation_deg = a.angle(b).to_degrees();
    // Parallel and anti-parallel pairs are equally useless.
    if separation_deg.min(180.0 - separation_deg) < min_separation_deg {
        return Err(AttitudeError::DegenerateGeometry {
            separation_deg,
            min_deg: min_separation_deg,
        });
    }
    Ok(())
}

/// TRIAD (Black 1964; Shuster and Oh, "Three-axis attitude determination from vector
/// observations", JGC 4(1), 1981). `b1`/`r1` is the more accurate pair (it is
/// matched exactly: the Sun), `b2`/`r2` fixes the rotation about it (the magnetic field).
/// Rejects pairs closer than `min_separation_deg` to parallel or anti-parallel.
pub fn triad(
    b1: &Vector3<f64>,
    b2: &Vector3<f64>,
    r1: &Vector3<f64>,
    r2: &Vector3<f64>,
    min_separation_deg: f64,
) -> Result<UnitQuaternion<f64>, AttitudeError> {
    let (b1, b2) = (unit(b1, "triad b1")?, unit(b2, "triad b2")?);
    let (r1, r2) = (unit(r1, "triad r1")?, unit(r2, "triad r2")?);
    check_separation(&b1, &b2, min_separation_deg)?;
    check_separation(&r1, &r2, min_separation_deg)?;
    let frame = |v1: Vector3<f64>, v2: Vector3<f64>| {
        let t2 = v1.cross(&v2).normalize();
        Matrix3::from_columns(&[v1, t2, v1.cross(&t2)])
    };
    let a = frame(b1, b2) * frame(r1, r2).transpose();
    Ok(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(a),
    ))
}

/// QUEST (Shuster and Oh 1981; Markley and Crassidis 2014, chapter 5): the
/// quaternion minimising Wahba's loss with weights `1/sigma_i^2`. The maximum eigenvalue of
/// Davenport's K matrix is found by Newton-Raphson on the characteristic polynomial from
/// `lambda_0 = sum of weights`; the quaternion is Markley's adjoint form
/// `[adj(rho I - S) z, det(rho I - S)]`, `rho = lambda + tr B`, evaluated in the reference
/// frame and in the three frames rotated by 180 deg about x, y and z (Shuster and Oh's method
/// of sequential rotations), keeping the one with the largest `|det(rho I - S)|` (the frame
/// in which the attitude is furthest from 180 deg), so 180 deg attitudes are exact.
/// Both observations must be at least `min_separation_deg` from (anti-)parallel.
pub fn quest(
    observations: &[VectorObservation; 2],
    min_separation_deg: f64,
) -> Result<UnitQuaternion<f64>, AttitudeError> {
    let mut bodies = [Vector3::zeros(); 2];
    let mut refs = [Vector3::zeros(); 2];
    let mut weights = [0.0; 2];
    for (i, obs) in observations.iter().enumerate() {
        bodies[i] = unit(&obs.body, "quest body vector")?;
        refs[i] = unit(&obs.reference, "quest reference vector")?;
        if !(obs.sigma_rad.is_finite() && obs.sigma_rad > 0.0) {
            return Err(AttitudeError::OutOfRange {
                what: "quest sigma_rad",
                value: obs.sigma_rad,
                min: f64::MIN_POSITIVE,
                max: f64::MAX,
            });
        }
        weights[i] = 1.0 / (obs.sigma_rad * obs.sigma_rad);
    }
    check_separation(&bodies[0], &bodies[1], min_separation_deg)?;
    check_separation(&refs[0], &refs[1], min_separation_deg)?;
    // Normalise the weights to sum 1 so lambda_max is close to 1.
    let total: f64 = weights.iter().sum();
    let weights = weights.map(|w| w / total);

    // 180 deg rotations about no axis, x, y, z, as Hamilton quaternions and their action on
    // reference vectors.
    let flips = [
        UnitQuaternion::identity(),
        UnitQuaternion::new_unchecked(Quaternion::new(0.0, 1.0, 0.0, 0.0)),
        UnitQuaternion::new_unchecked(Quaternion::new(0.0, 0.0, 1.0, 0.0)),
        UnitQuaternion::new_unchecked(Quaternion::new(0.0, 0.0, 0.0, 1.0)),
    ];
    let mut best: Option<(f64, UnitQuaternion<f64>)> = None;
    let mut lambda = 1.0;
    for (k, flip) in flips.iter().enumerate() {
        // Observations of the reference vectors rotated by `flip`: b = A' (flip r), A = A' R(flip).
        let mut b_mat = Matrix3::zeros();
        let mut z = Vector3::zeros();
        for i in 0..2 {
            let r = flip * refs[i];
            b_mat += bodies[i] * r.transpose() * weights[i];
            z += bodies[i].cross(&r) * weights[i];
        }
        let sigma = b_mat.trace();
        let s = b_mat + b_mat.transpose();
        if k == 0 {
            lambda = max_eigenvalue(&s, &z, sigma);
        }
        let m = Matrix3::identity() * (lambda + sigma) - s;
        let det = m.determinant();
        let adj = adjugate(&m);
        // Shuster's scalar-last quaternion [adj z, det] parametrises A = R(q)^T in Hamilton
        // terms, so the Hamilton q_body_from_eci has the vector part negated.
        let v = -(adj * z);
        let norm = (v.norm_squared() + det * det).sqrt();
        if norm <= f64::MIN_POSITIVE {
            continue;
        }
        // [adj(rho I - S) z, det(rho I - S)] is the scalar column of adj(lambda I - K) =
        // c q q^T with c = prod (lambda - lambda_i) the same in every frame, so |det| = |c| q_w^2
        // ranks the frames by conditioning. (|det| / norm would not: at exactly 180 deg both
        // parts vanish for noise-free pairs and their ratio is rounding noise.)
        let conditioning = det.abs();
        if best.as_ref().is_none_or(|(c, _)| conditioning > *c) {
            let q_flipped = UnitQuaternion::new_normalize(Quaternion::from_parts(det, v));
            best = Some((conditioning, q_flipped * flip));
        }
    }
    best.map(|(_, q)| q)
        .ok_or(AttitudeError::DegenerateGeometry {
            separation_deg: bodies[0].angle(&bodies[1]).to_degrees(),
            min_deg: min_separation_deg,
        })
}

/// Largest root of Davenport's characteristic equation (Shuster and Oh 1981):
/// `l^4 - (a + b) l^2 - c l + (a b + c sigma - d) = 0` with `a = sigma^2 - kappa`,
/// `b = sigma^2 + z.z`, `c = det S + z.S z`, `d = z.S^2 z`, `kappa = tr adj S`, by Newton's method
/// from 1 (the sum of the normalised weights); 20 iterations bound the loop, convergence to
/// 1e-15 takes 2-4.
fn max_eigenvalue(s: &Matrix3<f64>, z: &Vector3<f64>, sigma: f64) -> f64 {
    let kappa = adjugate(s).trace();
    let a = sigma * sigma - kappa;
    let b = sigma * sigma + z.dot(z);
    let c = s.determinant() + z.dot(&(s * z));
    let d = z.dot(&(s * s * z));
    let mut l: f64 = 1.0;
    for _ in 0..20 {
        let f = l.powi(4) - (a + b) * l * l - c * l + (a * b + c * sigma - d);
        let df = 4.0 * l.powi(3) - 2.0 * (a + b) * l - c;
        if df.abs() <= f64::MIN_POSITIVE {
            break;
        }
        let step = f / df;
        l -= step;
        if step.abs() < 1e-15 {
            break;
        }
    }
    l
}

/// Adjugate (classical adjoint) of a 3x3 matrix: `adj(M) M = det(M) I`.
fn adjugate(m: &Matrix3<f64>) -> Matrix3<f64> {
    let c0 = m.column(0).into_owned();
    let c1 = m.column(1).into_owned();
    let c2 = m.column(2).into_owned();
    Matrix3::from_rows(&[
        c1.cross(&c2).transpose(),
        c2.cross(&c0).transpose(),
        c0.cross(&c1).transpose(),
    ])
}

/// Attitude error covariance (rad^2, body axes) of a vector-observation solution: the inverse
/// Fisher information `(sum_i sigma_i^-2 (I - b_i b_i^T))^-1` (Shuster and Oh 1981;
/// docs/reference.md section 4). `None` if the observations are parallel (singular information).
pub fn vector_observation_covariance(
    observations: &[VectorObservation; 2],
) -> Option<Matrix3<f64>> {
    let mut info = Matrix3::zeros();
    for obs in observations {
        let b = obs.body.try_normalize(f64::MIN_POSITIVE)?;
        info += (Matrix3::identity() - b * b.transpose()) / (obs.sigma_rad * obs.sigma_rad);
    }
    info.try_inverse()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn observations(q: &UnitQuaternion<f64>) -> [VectorObservation; 2] {
        let r1 = Vector3::new(0.2, -0.9, 0.4);
        let r2 = Vector3::new(-0.5, 0.1, 0.8);
        [
            VectorObservation {
                body: q * r1,
                reference: r1,
                sigma_rad: 0.01,
            },
            VectorObservation {
                body: q * r2,
                reference: r2,
                sigma_rad: 0.02,
            },
        ]
    }

    /// Noise-free observations must give the true attitude to rounding: 1e-9 rad leaves room
    /// for the Newton root (1e-15) and the conditioning of the adjoint near 180 deg.
    const EXACT_RAD: f64 = 1e-9;

    #[test]
    fn triad_and_quest_recover_attitudes_including_180_deg() {
        let cases = [
            UnitQuaternion::identity(),
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, std::f64::consts::PI)),
            UnitQuaternion::from_scaled_axis(
                Vector3::new(1.0, 2.0, -2.0).normalize() * std::f64::consts::PI,
            ),
        ];
        for q in cases {
            let obs = observations(&q);
            let t = triad(
                &obs[0].body,
                &obs[1].body,
                &obs[0].reference,
                &obs[1].reference,
                1.0,
            )
            .expect("triad");
            assert!(t.angle_to(&q) < EXACT_RAD, "triad {}", t.angle_to(&q));
            let qq = quest(&obs, 1.0).expect("quest");
            assert!(
                qq.angle_to(&q) < EXACT_RAD,
                "quest {} for {q:?}: {qq:?}",
                qq.angle_to(&q)
            );
        }
    }

    #[test]
    fn parallel_vectors_are_rejected() {
        let r = Vector3::new(0.0, 0.0, 1.0);
        let obs = [
            VectorObservation {
                body: r,
                reference: r,
                sigma_rad: 0.01,
            },
            VectorObservation {
                body: -r,
                reference: -r,
                sigma_rad: 0.01,
            },
        ];
        assert!(matches!(
            quest(&obs, 5.0),
            Err(AttitudeError::DegenerateGeometry { .. })
        ));
        assert!(matches!(
            triad(&r, &r, &r, &r, 5.0),
            Err(AttitudeError::DegenerateGeometry { .. })
        ));
    }

    #[test]
    fn covariance_of_orthogonal_observations_is_the_closed_form() {
        // b1 = x (sigma 0.01), b2 = y (sigma 0.02): information
        // diag(s2^-2, s1^-2, s1^-2 + s2^-2) (each vector leaves its own axis unobserved).
        let obs = [
            VectorObservation {
                body: Vector3::x(),
                reference: Vector3::x(),
                sigma_rad: 0.01,
            },
            VectorObservation {
                body: Vector3::y(),
                reference: Vector3::y(),
                sigma_rad: 0.02,
            },
        ];
        let p = vector_observation_covariance(&obs).expect("invertible");
        let expected = Matrix3::from_diagonal(&Vector3::new(
            0.02f64.powi(2),
            0.01f64.powi(2),
            1.0 / (1e4 + 2.5e3),
        ));
        // Inversion of a diagonal 3x3: rounding only.
        assert!((p - expected).norm() < 1e-18, "{p}");
    }

    #[test]
    fn nan_is_rejected() {
        let mut obs = observations(&UnitQuaternion::identity());
        obs[1].body.y = f64::NAN;
        assert!(matches!(quest(&obs, 1.0), Err(AttitudeError::NonFinite(_))));
    }
}
