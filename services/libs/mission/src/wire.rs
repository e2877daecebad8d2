//! Every conversion between the bus contract's payloads (`ipc_types`) and the flight libraries'
//! types, in one place. The processes convert what they receive and what they publish with
//! these functions, and the in-process engine passes its samples through the very same ones,
//! so that a lockstep run over iceoryx2 and the engine compute with identical numbers.
//!
//! Every conversion is a plain copy of `f64`s (arrays to nalgebra and back, row-major
//! matrices), so a round trip is exact; quaternions that crossed the bus are taken as they are
//! (not normalised again).

use astro::time::Epoch;
use attitude_ukf::filter::StateCovariance;
use ipc_types::{
    ATTITUDE_STATE_DIM, GpsFix, MagVector, ORBIT_STATE_DIM, OrbitEstimate, SensorFrame,
    StarTrackerQuat, SunVector,
};
use nalgebra::{Matrix6, Quaternion, UnitQuaternion, Vector3};
use orbit_ukf::GpsMeasurement;
use prefilter::{AttitudeSamples, PrefilterError};

use crate::orbit::{OrbitOutput, OrbitStep};
use crate::scenario::SUN_SENSOR_COUNT;
use crate::telemetry::AcceptedUpdates;

/// A scalar-first `[w, x, y, z]` quaternion from the bus, taken as it is (not normalised
/// again: the producer normalised it, and re-normalising would change its last bits).
pub fn unit_quaternion(wxyz: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(quaternion(wxyz))
}

/// A scalar-first `[w, x, y, z]` array as a quaternion.
pub fn quaternion(wxyz: &[f64; 4]) -> Quaternion<f64> {
    Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3])
}

/// A quaternion as the bus's scalar-first array.
pub fn wxyz(q: &Quaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// The prefilter's input from an acquisition frame (fields with a fresh flag of 0 are absent).
pub fn attitude_samples(frame: &SensorFrame) -> AttitudeSamples<SUN_SENSOR_COUNT> {
    let fresh = |flag: u8| flag != 0;
    AttitudeSamples {
        sun_currents_a: fresh(frame.sun_fresh).then_some(frame.sun_currents_a),
        mag_body_nt: fresh(frame.mag_fresh).then_some(frame.mag_body_nT),
        star_tracker_q_wxyz: [0, 1]
            .map(|i| fresh(frame.star_tracker_fresh[i]).then_some(frame.star_tracker_q_wxyz[i])),
    }
}

/// The orbit filter's measurement from an acquisition GPS fix.
pub fn gps_measurement(fix: &GpsFix) -> GpsMeasurement {
    GpsMeasurement {
        gps_time_s: fix.gps_time_s,
        r_ecef_m: Vector3::from(fix.r_ecef_m),
        v_ecef_m_s: Vector3::from(fix.v_ecef_m_s),
    }
}

/// The sun-vector payload of a prefilter result: the Max Current direction, or a sample
/// marked invalid when the prefilter withheld the Sun (eclipse, albedo, too little current),
/// which keeps the topic's 1 Hz beat through eclipse.
pub fn sun_vector(result: &Result<prefilter::SunVector, PrefilterError>) -> SunVector {
    match result {
        Ok(s) => {
            let d = s.direction_body;
            SunVector {
                valid: 1,
                s_body_unit: [d.x, d.y, d.z],
            }
        }
        Err(_) => SunVector::default(),
    }
}

/// The magnetometer-vector payload of an accepted prefilter result.
pub fn mag_vector(mag: &prefilter::MagVector) -> MagVector {
    let b = mag.field_body_nt;
    MagVector {
        b_body_nT: [b.x, b.y, b.z],
    }
}

/// The star-tracker payload of an accepted quaternion of tracker `index` (0 frame, 1 boom).
pub fn star_tracker_quat(index: u8, q: &UnitQuaternion<f64>) -> StarTrackerQuat {
    StarTrackerQuat {
        tracker_index: index,
        q_body_from_eci_wxyz: wxyz(q.quaternion()),
    }
}

/// The orbit-estimate payload of an orbit step that made an output, with its validity time
/// (TAI ns since J2000.0, the output's own time); `None` in a step without an output.
pub fn orbit_estimate(step: &OrbitStep) -> Option<(i64, OrbitEstimate)> {
    let o = step.output.as_ref()?;
    let mut covariance_rv = [0.0; ORBIT_STATE_DIM * ORBIT_STATE_DIM];
    for (i, c) in covariance_rv.iter_mut().enumerate() {
        *c = o.covariance[(i / ORBIT_STATE_DIM, i % ORBIT_STATE_DIM)];
    }
    let update = step.nis.zip(step.innovation_position_m);
    Some((
        o.t.tai_ns(),
        OrbitEstimate {
            stale: u8::from(!step.fresh),
            gps_power_on: u8::from(step.power_on),
            fix_used: u8::from(update.is_some()),
            fix_nis: update.map_or(0.0, |(nis, _)| nis),
            fix_innovation_position_m: update.map_or([0.0; 3], |(_, r)| r.into()),
            r_eci_m: o.r_eci_m.into(),
            v_eci_m_s: o.v_eci_m_s.into(),
            covariance_rv,
        },
    ))
}

/// What an orbit-estimate payload valid at `t_valid_ns` carries, in the flight libraries'
/// types.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitReport {
    /// The output (state and covariance at its validity time).
    pub output: OrbitOutput,
    /// The producer had taken a fix recently enough (the payload's `stale` flag clear).
    pub fresh: bool,
    /// NIS of the fix used at this output (6 dof), if one was.
    pub fix_nis: Option<f64>,
    /// Pre-fit position residual of that fix, GCRF, m.
    pub fix_innovation_position_m: Option<Vector3<f64>>,
}

/// The inverse of [`orbit_estimate`].
pub fn orbit_report(t_valid_ns: i64, estimate: &OrbitEstimate) -> OrbitReport {
    let used = estimate.fix_used != 0;
    OrbitReport {
        output: OrbitOutput {
            t: Epoch::from_tai_ns(t_valid_ns),
            r_eci_m: Vector3::from(estimate.r_eci_m),
            v_eci_m_s: Vector3::from(estimate.v_eci_m_s),
            covariance: Matrix6::from_row_slice(&estimate.covariance_rv),
        },
        fresh: estimate.stale == 0,
        fix_nis: used.then_some(estimate.fix_nis),
        fix_innovation_position_m: used.then(|| Vector3::from(estimate.fix_innovation_position_m)),
    }
}

/// The attitude-estimate payload of a filter estimate, with the step's accepted updates and
/// whether the stage calls it fresh.
pub fn attitude_estimate(
    estimate: &attitude_ukf::AttitudeEstimate,
    updates: &AcceptedUpdates,
    fresh: bool,
) -> ipc_types::AttitudeEstimate {
    let mut covariance = [0.0; ATTITUDE_STATE_DIM * ATTITUDE_STATE_DIM];
    for (i, c) in covariance.iter_mut().enumerate() {
        *c = estimate.covariance[(i / ATTITUDE_STATE_DIM, i % ATTITUDE_STATE_DIM)];
    }
    ipc_types::AttitudeEstimate {
        stale: u8::from(!fresh),
        measurements_used: updates.measurements_used,
        nis: updates.nis,
        q_body_from_eci_wxyz: wxyz(estimate.q_body_from_eci.quaternion()),
        omega_body_rad_s: estimate.omega_body_rad_s.into(),
        mag_bias_body_nT: estimate.mag_bias_nt.into(),
        covariance,
    }
}

/// The inverse of [`attitude_estimate`] for a payload valid at `t_valid_ns`: the estimate and
/// the step's accepted updates.
pub fn attitude_report(
    t_valid_ns: i64,
    payload: &ipc_types::AttitudeEstimate,
) -> (attitude_ukf::AttitudeEstimate, AcceptedUpdates) {
    (
        attitude_ukf::AttitudeEstimate {
            t: Epoch::from_tai_ns(t_valid_ns),
            q_body_from_eci: unit_quaternion(&payload.q_body_from_eci_wxyz),
            omega_body_rad_s: Vector3::from(payload.omega_body_rad_s),
            mag_bias_nt: Vector3::from(payload.mag_bias_body_nT),
            covariance: StateCovariance::from_row_slice(&payload.covariance),
        },
        AcceptedUpdates {
            measurements_used: payload.measurements_used,
            nis: payload.nis,
        },
    )
}
