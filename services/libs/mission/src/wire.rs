//! Every conversion between the bus contract's payloads (`ipc_types`) and the flight libraries'
//! types, in one place. The processes convert what they receive and what they publish with
//! these functions, and the in-process engine passes its samples through the very same ones,
//! so that a lockstep run over iceoryx2 and the engine compute with identical numbers.
//!
//! Every conversion is a plain copy of `f64`s (arrays to nalgebra and back, row-major
//! matrices), so a round trip is exact; quaternions that crossed the bus are taken as they are
//! (not normalised again).

use astro::time::Epoch;
use attitude_ukf::filter::{ErrorState, StateCovariance};
use attitude_ukf::{FilterSnapshot, GatedRuns, TrackerSample};
use bytemuck::Zeroable as _;
use ipc_types::{
    ATTITUDE_STATE_DIM, AllFinite as _, AttitudeCheckpoint, CHECKPOINT_FORMAT_VERSION,
    CheckpointOrbitOutput, GpsFix, MagVector, ORBIT_STATE_DIM, OrbitCheckpoint, OrbitEstimate,
    SensorFrame, StarTrackerQuat, SunVector,
};
use nalgebra::{Matrix3, Matrix6, Quaternion, UnitQuaternion, Vector3};
use orbit_ukf::{GpsMeasurement, OrbitCovariance, OrbitState, SchedulerState};
use prefilter::{AttitudeSamples, PrefilterError};

use crate::attitude::{AttitudeStageCounters, AttitudeStageState};
use crate::checkpoint::Refusal;
use crate::orbit::{FixCounts, OrbitFilterState, OrbitOutput, OrbitStageState, OrbitStep};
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

// ---------------------------------------------------------------------------------------------
// Checkpoints (warm restart): exact copies both ways, so a resumed stage continues to the bit.

fn row_major<const R: usize, const C: usize, const N: usize>(
    m: &nalgebra::SMatrix<f64, R, C>,
) -> [f64; N] {
    let mut out = [0.0; N];
    for (i, v) in out.iter_mut().enumerate() {
        *v = m[(i / C, i % C)];
    }
    out
}

fn checkpoint_orbit_output(o: &OrbitOutput) -> CheckpointOrbitOutput {
    CheckpointOrbitOutput {
        t_ns: o.t.tai_ns(),
        r_eci_m: o.r_eci_m.into(),
        v_eci_m_s: o.v_eci_m_s.into(),
        covariance_rv: row_major(&o.covariance),
    }
}

fn orbit_output_of(c: &CheckpointOrbitOutput) -> OrbitOutput {
    OrbitOutput {
        t: Epoch::from_tai_ns(c.t_ns),
        r_eci_m: Vector3::from(c.r_eci_m),
        v_eci_m_s: Vector3::from(c.v_eci_m_s),
        covariance: Matrix6::from_row_slice(&c.covariance_rv),
    }
}

/// Checks what every checkpoint payload must pass before its contents are read: the format
/// version, finite numbers and only the flag bits of `known_flags`.
fn check_payload(version: u64, flags: u64, known_flags: u64, finite: bool) -> Result<(), Refusal> {
    if version != CHECKPOINT_FORMAT_VERSION {
        return Err(Refusal::Version {
            found: version,
            expected: CHECKPOINT_FORMAT_VERSION,
        });
    }
    if flags & !known_flags != 0 {
        return Err(Refusal::Invalid("checkpoint flags"));
    }
    if !finite {
        return Err(Refusal::Invalid("non-finite number in the checkpoint"));
    }
    Ok(())
}

/// The attitude-checkpoint payload of the attitude stage's state.
pub fn attitude_checkpoint(state: &AttitudeStageState) -> AttitudeCheckpoint {
    use ipc_types::attitude_checkpoint_flags as bit;
    let f = &state.filter;
    let mut flags = 0;
    let mut set = |on: bool, b: u64| flags |= if on { b } else { 0 };
    set(f.rate_acquired, bit::RATE_ACQUIRED);
    set(f.last_tracker.is_some(), bit::HAS_TRACKER);
    set(
        f.last_tracker.is_some_and(|s| s.accepted),
        bit::TRACKER_ACCEPTED,
    );
    set(
        f.last_tracker.is_some_and(|s| s.r.is_some()),
        bit::TRACKER_HAS_R,
    );
    set(state.last_orbit.is_some(), bit::HAS_ORBIT);
    set(
        state.last_orbit.is_some_and(|(_, fresh)| fresh),
        bit::ORBIT_FRESH,
    );
    set(state.last_update.is_some(), bit::HAS_LAST_UPDATE);
    set(state.last_step.is_some(), bit::HAS_LAST_STEP);
    let tracker = f.last_tracker;
    let c = &state.counters;
    AttitudeCheckpoint {
        format_version: CHECKPOINT_FORMAT_VERSION,
        flags,
        t_ns: f.t.tai_ns(),
        q_ref_wxyz: wxyz(f.q_ref.quaternion()),
        error_state: f.error_state.into(),
        covariance: row_major(&f.covariance),
        torque_body_nm: f.torque_body_nm.into(),
        tracker_t_ns: tracker.map_or(0, |s| s.t.tai_ns()),
        tracker_q_wxyz: tracker.map_or([0.0; 4], |s| wxyz(s.q.quaternion())),
        tracker_r: tracker
            .and_then(|s| s.r)
            .map_or([0.0; 9], |r| row_major(&r)),
        gated_runs: [
            f.gated_runs.sun,
            f.gated_runs.magnetometer,
            f.gated_runs.star_tracker,
            f.gated_runs.vector_pair,
        ],
        last_update_ns: state.last_update.map_or(0, Epoch::tai_ns),
        last_step_ns: state.last_step.map_or(0, Epoch::tai_ns),
        counters: [
            c.reinitialisations,
            c.steps_refused,
            c.steps_without_reference,
            c.stale_steps,
        ],
        orbit: state
            .last_orbit
            .map_or(CheckpointOrbitOutput::zeroed(), |(o, _)| {
                checkpoint_orbit_output(&o)
            }),
    }
}

/// The inverse of [`attitude_checkpoint`], after the payload's own checks (version, flags,
/// finite numbers; the stage's [`crate::AttitudeStage::resume`] checks the rest).
///
/// # Errors
/// [`Refusal::Version`] or [`Refusal::Invalid`].
pub fn attitude_stage_state(c: &AttitudeCheckpoint) -> Result<AttitudeStageState, Refusal> {
    use ipc_types::attitude_checkpoint_flags as bit;
    check_payload(c.format_version, c.flags, 0xff, c.all_finite())?;
    let has = |b: u64| c.flags & b != 0;
    let tracker = has(bit::HAS_TRACKER).then(|| TrackerSample {
        t: Epoch::from_tai_ns(c.tracker_t_ns),
        q: unit_quaternion(&c.tracker_q_wxyz),
        r: has(bit::TRACKER_HAS_R).then(|| Matrix3::from_row_slice(&c.tracker_r)),
        accepted: has(bit::TRACKER_ACCEPTED),
    });
    let [
        reinitialisations,
        steps_refused,
        steps_without_reference,
        stale_steps,
    ] = c.counters;
    let [sun, magnetometer, star_tracker, vector_pair] = c.gated_runs;
    Ok(AttitudeStageState {
        filter: FilterSnapshot {
            t: Epoch::from_tai_ns(c.t_ns),
            q_ref: unit_quaternion(&c.q_ref_wxyz),
            error_state: ErrorState::from(c.error_state),
            covariance: StateCovariance::from_row_slice(&c.covariance),
            torque_body_nm: Vector3::from(c.torque_body_nm),
            rate_acquired: has(bit::RATE_ACQUIRED),
            last_tracker: tracker,
            gated_runs: GatedRuns {
                sun,
                magnetometer,
                star_tracker,
                vector_pair,
            },
        },
        last_orbit: has(bit::HAS_ORBIT).then(|| (orbit_output_of(&c.orbit), has(bit::ORBIT_FRESH))),
        last_update: has(bit::HAS_LAST_UPDATE).then(|| Epoch::from_tai_ns(c.last_update_ns)),
        last_step: has(bit::HAS_LAST_STEP).then(|| Epoch::from_tai_ns(c.last_step_ns)),
        counters: AttitudeStageCounters {
            reinitialisations,
            steps_refused,
            steps_without_reference,
            stale_steps,
        },
    })
}

/// The orbit-checkpoint payload of the orbit stage's state.
pub fn orbit_checkpoint(state: &OrbitStageState) -> OrbitCheckpoint {
    use ipc_types::orbit_checkpoint_flags as bit;
    let mut flags = 0;
    let mut set = |on: bool, b: u64| flags |= if on { b } else { 0 };
    set(state.filter.is_some(), bit::HAS_FILTER);
    set(state.last_output.is_some(), bit::HAS_LAST_OUTPUT);
    set(state.last_fix_taken.is_some(), bit::HAS_LAST_FIX);
    set(state.scheduler.on_since.is_some(), bit::SCHEDULER_ON);
    set(state.stepped, bit::STEPPED);
    let s = &state.scheduler;
    let fx = &state.fixes;
    OrbitCheckpoint {
        format_version: CHECKPOINT_FORMAT_VERSION,
        flags,
        t_ns: state.t.tai_ns(),
        filter_t_ns: state.filter.map_or(0, |f| f.epoch.tai_ns()),
        filter_state: state.filter.map_or([0.0; ORBIT_STATE_DIM], |f| f.x.into()),
        filter_covariance: state
            .filter
            .map_or([0.0; ORBIT_STATE_DIM * ORBIT_STATE_DIM], |f| {
                row_major(&f.p)
            }),
        last_output: state
            .last_output
            .map_or(CheckpointOrbitOutput::zeroed(), |o| {
                checkpoint_orbit_output(&o)
            }),
        last_fix_taken_ns: state.last_fix_taken.map_or(0, Epoch::tai_ns),
        fixes: [fx.used, fx.gated, fx.refused, fx.skipped],
        counters: [state.steps_refused, state.stale_steps],
        scheduler_start_ns: s.start.tai_ns(),
        scheduler_last_ns: s.last.tai_ns(),
        scheduler_on_since_ns: s.on_since.map_or(0, Epoch::tai_ns),
        scheduler_next_decision_ns: s.next_decision.tai_ns(),
        scheduler_credit_s: s.credit_s,
        scheduler_on_time_s: s.on_time_s,
        scheduler_windows: s.windows,
    }
}

/// The inverse of [`orbit_checkpoint`], after the payload's own checks (version, flags,
/// finite numbers; the stage's [`crate::OrbitStage::resume`] checks the rest).
///
/// # Errors
/// [`Refusal::Version`] or [`Refusal::Invalid`].
pub fn orbit_stage_state(c: &OrbitCheckpoint) -> Result<OrbitStageState, Refusal> {
    use ipc_types::orbit_checkpoint_flags as bit;
    check_payload(c.format_version, c.flags, 0x1f, c.all_finite())?;
    let has = |b: u64| c.flags & b != 0;
    let [used, gated, refused, skipped] = c.fixes;
    let [steps_refused, stale_steps] = c.counters;
    Ok(OrbitStageState {
        t: Epoch::from_tai_ns(c.t_ns),
        stepped: has(bit::STEPPED),
        filter: has(bit::HAS_FILTER).then(|| OrbitFilterState {
            epoch: Epoch::from_tai_ns(c.filter_t_ns),
            x: OrbitState::from(c.filter_state),
            p: OrbitCovariance::from_row_slice(&c.filter_covariance),
        }),
        scheduler: SchedulerState {
            start: Epoch::from_tai_ns(c.scheduler_start_ns),
            last: Epoch::from_tai_ns(c.scheduler_last_ns),
            on_since: has(bit::SCHEDULER_ON).then(|| Epoch::from_tai_ns(c.scheduler_on_since_ns)),
            next_decision: Epoch::from_tai_ns(c.scheduler_next_decision_ns),
            credit_s: c.scheduler_credit_s,
            on_time_s: c.scheduler_on_time_s,
            windows: c.scheduler_windows,
        },
        last_output: has(bit::HAS_LAST_OUTPUT).then(|| orbit_output_of(&c.last_output)),
        fixes: FixCounts {
            used,
            gated,
            refused,
            skipped,
        },
        last_fix_taken: has(bit::HAS_LAST_FIX).then(|| Epoch::from_tai_ns(c.last_fix_taken_ns)),
        steps_refused,
        stale_steps,
    })
}
