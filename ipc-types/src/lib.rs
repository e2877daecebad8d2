//! The bus contract of AODS: every payload exchanged between the services over iceoryx2,
//! the one sample header they all carry, the service (topic) names and their quality of
//! service. Nothing else in the workspace defines a payload or a service name.
//!
//! Rules (docs/design.md "One contract crate", docs/reference.md section 7):
//! - every payload is `#[repr(C)]`, self-contained (no pointers), derives `ZeroCopySend` and has
//!   a versioned `type_name` (`aods::<Name>V<n>`): iceoryx2 identifies a type by that name, so a
//!   layout change must bump the version, which makes old and new processes refuse to connect
//!   instead of misreading each other's memory;
//! - fields are plain arrays and scalars with units in their names (SI unless the name says
//!   `_nT`, `_deg`, ...); quaternions are scalar-first `[w, x, y, z]` arrays of
//!   `q_body_from_eci` (`v_body = q * v_eci`, docs/bus-contract.md);
//! - time is TAI nanoseconds since J2000.0 (`astro::time::Epoch::tai_ns`), `i64`;
//! - boolean flags are `u8` (0 or 1), so every bit pattern of a payload is a valid value.
//!
//! QoS is defined once, here, per topic ([`Topic`]): iceoryx2 treats QoS given when opening as a
//! minimum, except `enable_safe_overflow`, which must match between all openers.
//!
//! # Examples
//!
//! ```
//! use ipc_types::{AllFinite, MagVector, SampleHeader, TopicPayload};
//!
//! // What a magnetometer sample carries: the header every payload has (in lockstep the
//! // publication time is the step's simulated time), and the field.
//! let header = SampleHeader {
//!     sequence: 0,
//!     t_valid_ns: 827_000_000_000_000_000,
//!     t_published_ns: 827_000_000_000_000_000,
//!     producer_instance_id: 0x5eed,
//! };
//! let sample = MagVector { b_body_nT: [20_000.0, -3_000.0, 41_000.0] };
//! assert!(sample.all_finite());
//! assert!(!MagVector { b_body_nT: [f64::NAN, 0.0, 0.0] }.all_finite());
//! // The payload type names its one topic and the QoS every opener uses.
//! assert_eq!(MagVector::TOPIC.name, "aods/v1/mag_vector");
//! assert!(MagVector::TOPIC.qos.safe_overflow);
//! assert_eq!(header.t_valid_ns, header.t_published_ns);
//! ```
#![allow(non_snake_case)] // unit suffixes such as `_nT` are part of the field names (docs/bus-contract.md)
#![allow(unsafe_code)] // only the `unsafe impl ZeroCopySend` that `#[derive(ZeroCopySend)]` emits

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;

/// What a payload needs to cross iceoryx2: `ZeroCopySend` when the bus is built (feature
/// `iceoryx2`, enabled by the `bus` crate); nothing otherwise, so that the pure libraries and
/// the in-process engine use the contract's types without linking iceoryx2.
#[cfg(feature = "iceoryx2")]
pub trait Transport: ZeroCopySend {}
#[cfg(feature = "iceoryx2")]
impl<T: ZeroCopySend> Transport for T {}
/// What a payload needs to cross iceoryx2: nothing in a build without the bus.
#[cfg(not(feature = "iceoryx2"))]
pub trait Transport {}
#[cfg(not(feature = "iceoryx2"))]
impl<T> Transport for T {}

/// The user header every sample on every AODS service carries (docs/design.md "Every sample carries
/// a header"). Staleness, restarts and latency are read from it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::SampleHeaderV1")
)]
#[repr(C)]
pub struct SampleHeader {
    /// Per-publisher sequence number, starting at 0 for a new producer instance and
    /// incremented by one for every sample sent on this service.
    pub sequence: u64,
    /// Time the data is valid for (measurement or estimate epoch), TAI ns since J2000.0
    /// (= `astro::time::Epoch::tai_ns`).
    pub t_valid_ns: i64,
    /// Time the sample was published. In real-time mode: the producer host's `CLOCK_MONOTONIC`
    /// in ns (a clock that never steps; latency is the difference of two such stamps on one
    /// machine); in lockstep mode: equal to the simulated time of the step, so a run is
    /// reproducible.
    pub t_published_ns: i64,
    /// Random id of the producing process instance, drawn at start-up: a restarted producer
    /// has a new id, which tells consumers to restart their sequence tracking.
    pub producer_instance_id: u64,
}

// ---------------------------------------------------------------------------------------------
// Raw hardware frames (published by `aods-sim` as the hardware would, read by acquisition)
// ---------------------------------------------------------------------------------------------

/// Number of coarse sun sensors (photodiodes on the panels, thesis Figure 3.1).
pub const SUN_SENSOR_COUNT: usize = 9;
/// Number of star trackers (one on the frame, one on the boom).
pub const STAR_TRACKER_COUNT: usize = 2;

/// Raw coarse-sun-sensor output: one photocurrent per sensor, as read by the ADC.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::RawSunSensorsV1")
)]
#[repr(C)]
pub struct RawSunSensors {
    /// Photocurrent of each of the 9 sun sensors, A (index order = the sim's mounting table).
    pub currents_a: [f64; SUN_SENSOR_COUNT],
}

/// Raw fluxgate magnetometer sample, in the magnetometer's (= body) axes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::RawMagnetometerV1")
)]
#[repr(C)]
pub struct RawMagnetometer {
    /// Measured magnetic flux density, body axes, nT (bias and noise included).
    pub b_body_nT: [f64; 3],
}

/// Raw output of one star tracker: its attitude solution expressed for the body.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::RawStarTrackerV1")
)]
#[repr(C)]
pub struct RawStarTracker {
    /// Which tracker: 0 = frame-mounted, 1 = boom-mounted.
    pub tracker_index: u8,
    /// 1 when the tracker reports a valid solution, 0 otherwise (rate too high, Sun or Earth in
    /// the exclusion cone, not yet acquired).
    pub valid: u8,
    /// Measured `q_body_from_eci`, scalar first `[w, x, y, z]`, unit norm when valid.
    pub q_body_from_eci_wxyz: [f64; 4],
}

/// Raw GPS receiver fix, as the receiver gives it (ECEF = ITRF).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::RawGpsFixV1")
)]
#[repr(C)]
pub struct RawGpsFix {
    /// 1 when the receiver is powered, locked and reports a fix; 0 otherwise.
    pub valid: u8,
    /// Position, ECEF (ITRF), m.
    pub r_ecef_m: [f64; 3],
    /// Velocity relative to the rotating Earth, ECEF (ITRF), m/s.
    pub v_ecef_m_s: [f64; 3],
    /// Receiver time tag, GPS seconds since 1980-01-06T00:00:00 GPS.
    pub gps_time_s: f64,
}

/// The GPS receiver's power-rail state as commanded to the hardware (acquisition -> sim).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::GpsPowerRailV1")
)]
#[repr(C)]
pub struct GpsPowerRail {
    /// 1 = rail on, 0 = rail off.
    pub power_on: u8,
}

// ---------------------------------------------------------------------------------------------
// Flight data (acquisition -> prefilter -> filters)
// ---------------------------------------------------------------------------------------------

/// One acquisition cycle of the attitude sensors, range-checked and time-tagged by
/// `aods-sensor-acquisition`. Sensors run at different rates: a `*_fresh` flag of 0 means the
/// sensor produced nothing new in this cycle and its field must be ignored.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::SensorFrameV1")
)]
#[repr(C)]
pub struct SensorFrame {
    /// 1 when `sun_currents_a` holds a new in-range reading.
    pub sun_fresh: u8,
    /// 1 when `mag_body_nT` holds a new in-range reading.
    pub mag_fresh: u8,
    /// Per tracker: 1 when `star_tracker_q_wxyz[i]` is a new valid solution.
    pub star_tracker_fresh: [u8; STAR_TRACKER_COUNT],
    /// Sun-sensor photocurrents, A.
    pub sun_currents_a: [f64; SUN_SENSOR_COUNT],
    /// Magnetometer reading, body axes, nT.
    pub mag_body_nT: [f64; 3],
    /// Star-tracker solutions `q_body_from_eci`, scalar first.
    pub star_tracker_q_wxyz: [[f64; 4]; STAR_TRACKER_COUNT],
}

/// A GPS fix accepted by acquisition (range-checked, time-tagged), for the orbit UKF.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::GpsFixV1")
)]
#[repr(C)]
pub struct GpsFix {
    /// Position, ECEF (ITRF), m.
    pub r_ecef_m: [f64; 3],
    /// Velocity relative to the rotating Earth, ECEF (ITRF), m/s.
    pub v_ecef_m_s: [f64; 3],
    /// Receiver time tag, GPS seconds since 1980-01-06T00:00:00 GPS.
    pub gps_time_s: f64,
}

/// The orbit UKF's GPS power-duty scheduler's decision (orbit-ukf -> acquisition).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::GpsPowerCommandV1")
)]
#[repr(C)]
pub struct GpsPowerCommand {
    /// 1 = power the receiver, 0 = switch it off.
    pub power_on: u8,
}

/// Prefiltered body sun direction (Max Current over the 9 sensors, normalised).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::SunVectorV1")
)]
#[repr(C)]
pub struct SunVector {
    /// 1 when the vector may be used (sunlit, enough current, good geometry).
    pub valid: u8,
    /// Unit sun direction in body axes (dimensionless); zero when invalid.
    pub s_body_unit: [f64; 3],
}

/// Prefiltered magnetometer vector.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::MagVectorV1")
)]
#[repr(C)]
pub struct MagVector {
    /// Magnetic flux density, body axes, nT (magnitude kept, not normalised).
    pub b_body_nT: [f64; 3],
}

/// Prefiltered star-tracker quaternion (sign-continuous, renormalised).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::StarTrackerQuatV1")
)]
#[repr(C)]
pub struct StarTrackerQuat {
    /// Which tracker: 0 = frame-mounted, 1 = boom-mounted.
    pub tracker_index: u8,
    /// Measured `q_body_from_eci`, scalar first, unit norm.
    pub q_body_from_eci_wxyz: [f64; 4],
}

/// Size of the orbit state [r (3), v (3)].
pub const ORBIT_STATE_DIM: usize = 6;
/// Size of the attitude error state [dtheta (3), omega (3), mag bias (3)].
pub const ATTITUDE_STATE_DIM: usize = 9;

/// The orbit UKF's estimate (GCRF).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::OrbitEstimateV2")
)]
#[repr(C)]
pub struct OrbitEstimate {
    /// 1 when no GPS fix was used for longer than the configured staleness limit (the estimate
    /// is a pure prediction).
    pub stale: u8,
    /// 1 when the scheduler currently keeps the receiver powered.
    pub gps_power_on: u8,
    /// 1 when a GPS fix was used in the step that made this estimate.
    pub fix_used: u8,
    /// Normalised innovation squared of that fix (6 dof); 0 when `fix_used` is 0.
    pub fix_nis: f64,
    /// Its pre-fit position residual (fix minus predicted position), GCRF, m; 0 when
    /// `fix_used` is 0.
    pub fix_innovation_position_m: [f64; 3],
    /// Position, GCRF, m.
    pub r_eci_m: [f64; 3],
    /// Velocity, GCRF, m/s.
    pub v_eci_m_s: [f64; 3],
    /// Covariance of [r, v], row-major 6x6; units m^2, m^2/s, m^2/s^2 by block.
    pub covariance_rv: [f64; ORBIT_STATE_DIM * ORBIT_STATE_DIM],
}

impl Default for OrbitEstimate {
    fn default() -> Self {
        Self {
            stale: 1,
            gps_power_on: 0,
            fix_used: 0,
            fix_nis: 0.0,
            fix_innovation_position_m: [0.0; 3],
            r_eci_m: [0.0; 3],
            v_eci_m_s: [0.0; 3],
            covariance_rv: [0.0; ORBIT_STATE_DIM * ORBIT_STATE_DIM],
        }
    }
}

/// The attitude UKF's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::AttitudeEstimateV2")
)]
#[repr(C)]
pub struct AttitudeEstimate {
    /// 1 when no measurement update happened for longer than the staleness limit (pure
    /// propagation), or when a needed input (orbit estimate) is stale.
    pub stale: u8,
    /// Bit set of the measurements used in this step: 1 = sun, 2 = magnetometer,
    /// 4 = star tracker 0, 8 = star tracker 1.
    pub measurements_used: u8,
    /// Normalised innovation squared of each accepted update (3 dof), in the bit order of
    /// `measurements_used`; 0 where the bit is clear.
    pub nis: [f64; 4],
    /// Estimated `q_body_from_eci`, scalar first `[w, x, y, z]`.
    pub q_body_from_eci_wxyz: [f64; 4],
    /// Body rate w.r.t. ECI in body axes, rad/s.
    pub omega_body_rad_s: [f64; 3],
    /// Magnetometer bias, body axes, nT.
    pub mag_bias_body_nT: [f64; 3],
    /// Covariance of the error state [dtheta (rad), omega (rad/s), bias (nT)], row-major 9x9.
    pub covariance: [f64; ATTITUDE_STATE_DIM * ATTITUDE_STATE_DIM],
}

impl Default for AttitudeEstimate {
    fn default() -> Self {
        Self {
            stale: 1,
            measurements_used: 0,
            nis: [0.0; 4],
            q_body_from_eci_wxyz: [1.0, 0.0, 0.0, 0.0],
            omega_body_rad_s: [0.0; 3],
            mag_bias_body_nT: [0.0; 3],
            covariance: [0.0; ATTITUDE_STATE_DIM * ATTITUDE_STATE_DIM],
        }
    }
}

/// The simulator's truth, for evaluation only: no flight service subscribes to it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("aods::TruthV1"))]
#[repr(C)]
pub struct Truth {
    /// Fraction of the solar disc visible (1 = full sun, 0 = umbra).
    pub lit_fraction: f64,
    /// GPS receiver power rail state, 1 = on.
    pub gps_power_on: u8,
    /// Position, GCRF, m.
    pub r_eci_m: [f64; 3],
    /// Velocity, GCRF, m/s.
    pub v_eci_m_s: [f64; 3],
    /// True `q_body_from_eci`, scalar first.
    pub q_body_from_eci_wxyz: [f64; 4],
    /// True body rate w.r.t. ECI in body axes, rad/s.
    pub omega_body_rad_s: [f64; 3],
    /// True magnetometer bias, body axes, nT.
    pub mag_bias_body_nT: [f64; 3],
}

impl Default for Truth {
    fn default() -> Self {
        Self {
            lit_fraction: 1.0,
            gps_power_on: 0,
            r_eci_m: [0.0; 3],
            v_eci_m_s: [0.0; 3],
            q_body_from_eci_wxyz: [1.0, 0.0, 0.0, 0.0],
            omega_body_rad_s: [0.0; 3],
            mag_bias_body_nT: [0.0; 3],
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Lockstep handshake and health
// ---------------------------------------------------------------------------------------------

/// The stages of the pipeline, used in [`StepDone`] and health reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Stage {
    /// `aods-sim`: world and hardware stand-in.
    Sim = 0,
    /// `aods-sensor-acquisition`.
    Acquisition = 1,
    /// `aods-prefilter`.
    Prefilter = 2,
    /// `aods-attitude-ukf`.
    AttitudeUkf = 3,
    /// `aods-orbit-ukf`.
    OrbitUkf = 4,
    /// The recorder inside `aods run` (truth and estimates, for evaluation only).
    Recorder = 5,
    /// The GPS power relay inside `aods-sensor-acquisition`: marks a step once the orbit
    /// UKF's power command of that step reached the receiver's rail.
    GpsPowerRelay = 6,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 7] = [
        Stage::Sim,
        Stage::Acquisition,
        Stage::Prefilter,
        Stage::AttitudeUkf,
        Stage::OrbitUkf,
        Stage::Recorder,
        Stage::GpsPowerRelay,
    ];

    /// The stage's code as carried in [`StepDone::stage`].
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The stage for a code read from the bus; `None` for an unknown code.
    pub fn from_code(code: u8) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.code() == code)
    }

    /// The stage whose process hosts this one and reports its health (the GPS power relay
    /// lives in acquisition; every other stage is its own process).
    pub const fn host(self) -> Stage {
        match self {
            Stage::GpsPowerRelay => Stage::Acquisition,
            other => other,
        }
    }

    /// The executable name of the stage's process (the recorder runs inside `aods`).
    pub const fn binary_name(self) -> &'static str {
        match self {
            Stage::Recorder => "aods",
            Stage::Sim => "aods-sim",
            Stage::Acquisition | Stage::GpsPowerRelay => "aods-sensor-acquisition",
            Stage::Prefilter => "aods-prefilter",
            Stage::AttitudeUkf => "aods-attitude-ukf",
            Stage::OrbitUkf => "aods-orbit-ukf",
        }
    }
}

/// Lockstep marker: "stage `stage` has published everything it will publish for step `step`".
/// The simulator's marker starts a step; every other stage sends its marker after its outputs
/// for that step. A stage processes step k once it holds step k's marker from each of its
/// upstream stages; the simulator starts step k + 1 once every consumer has marked step k.
/// In real-time mode the markers are still sent (they mark cycle boundaries) but nobody waits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::StepDoneV1")
)]
#[repr(C)]
pub struct StepDone {
    /// [`Stage::code`] of the sender.
    pub stage: u8,
    /// 1 on the simulator's last step: consumers finish that step and exit.
    pub final_step: u8,
    /// Step index, 0 at the scenario epoch.
    pub step: u64,
    /// Simulated time of the step, TAI ns since J2000.0.
    pub t_ns: i64,
}

/// Periodic health counters of one service (for the orchestrator and the tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::HealthV7")
)]
#[repr(C)]
pub struct Health {
    /// [`Stage::code`] of the sender.
    pub stage: u8,
    /// Samples accepted from the bus since start.
    pub accepted: u64,
    /// Samples rejected because a value was NaN, infinite or out of range.
    pub rejected_non_finite: u64,
    /// Samples rejected because their sequence number repeated or went backwards.
    pub rejected_duplicate: u64,
    /// Samples rejected because their valid time went backwards.
    pub rejected_time_backwards: u64,
    /// Samples rejected because their valid time was too far ahead of the receiver's.
    pub rejected_time_ahead: u64,
    /// Samples rejected because they came from a second live producer of a one-producer topic.
    pub rejected_second_producer: u64,
    /// Samples that never reached the service: gaps in a producer's sequence numbers, refused
    /// producers included (overwritten in a full queue when the service fell behind or a
    /// producer flooded).
    pub input_lost: u64,
    /// Upstream producer restarts seen (new instance id on an input).
    pub upstream_restarts: u64,
    /// Steps processed with a needed input missing or stale.
    pub stale_steps: u64,
    /// Notifications the service's run loop found by its sweep rather than by the WaitSet
    /// (lost wake-ups; see `bus::runloop::run`).
    pub swept_notifications: u64,
    /// How a filter service started ([`StartKind::code`]; 0 for a service without state, and
    /// for a filter until its first step decides).
    pub start: u8,
    /// Checkpoints stored since start.
    pub checkpoints_saved: u64,
    /// Checkpoints that could not be stored (the service went on).
    pub checkpoint_failures: u64,
    /// Steps of the wall clock (`CLOCK_REALTIME` against `CLOCK_MONOTONIC`) the service saw:
    /// an NTP or GPS time-set. Nothing of the system runs on the wall clock; this reports it.
    pub wall_clock_steps: u64,
    /// Cycle deadlines missed since start: acquisition's flight schedule (a cycle served after
    /// its successor's deadline, or skipped), the device emulator's step grid.
    pub deadline_overruns: u64,
    /// Device data refused by acquisition's device layer: a garbled, truncated or
    /// checksum-failed sentence or frame, an out-of-range raw count.
    pub device_rejected: u64,
    /// Device readings refused because the device repeated the same value for too long.
    pub device_frozen: u64,
    /// Device I/O faults: a line that ended (EOF, EIO: unplugged), a read that failed.
    pub device_errors: u64,
    /// Corrections of the OBC's TAI clock from GPS time (acquisition; docs/design.md
    /// "Time on the OBC").
    pub obc_time_corrections: u64,
    /// The last GPS time minus the OBC's TAI clock, ns, when a fix was heard (0 before).
    pub obc_time_offset_ns: i64,
}

/// How a service with state started: what its health reports and its log says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartKind {
    /// A service without state (nothing to restore), or a filter before its first step.
    Stateless,
    /// No checkpoint was found: a first start, or the store is empty.
    ColdNoCheckpoint,
    /// A checkpoint was found but refused (too old, corrupt, another format, not positive
    /// definite, ...): the filter starts from its sensors.
    ColdCheckpointRefused,
    /// The filter continued from its checkpoint.
    Warm,
}

impl StartKind {
    /// Its code in [`Health::start`].
    pub const fn code(self) -> u8 {
        match self {
            StartKind::Stateless => 0,
            StartKind::ColdNoCheckpoint => 1,
            StartKind::ColdCheckpointRefused => 2,
            StartKind::Warm => 3,
        }
    }

    /// The kind of a code (`None` for an unknown one).
    pub const fn from_code(code: u8) -> Option<StartKind> {
        match code {
            0 => Some(StartKind::Stateless),
            1 => Some(StartKind::ColdNoCheckpoint),
            2 => Some(StartKind::ColdCheckpointRefused),
            3 => Some(StartKind::Warm),
            _ => None,
        }
    }

    /// Its name in summaries and logs.
    pub const fn name(self) -> &'static str {
        match self {
            StartKind::Stateless => "stateless",
            StartKind::ColdNoCheckpoint => "cold (no checkpoint)",
            StartKind::ColdCheckpointRefused => "cold (checkpoint refused)",
            StartKind::Warm => "warm",
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Checkpoints (warm restart of the two filters; docs/design.md "Warm restart")
// ---------------------------------------------------------------------------------------------

/// Format of the checkpoint payloads: a restarted filter restores only a checkpoint of its
/// own format (bumped with any change of their layout or meaning).
pub const CHECKPOINT_FORMAT_VERSION: u64 = 1;

/// An orbit output as a checkpoint carries it (GCRF state and covariance at `t_ns`).
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::CheckpointOrbitOutputV1")
)]
#[repr(C)]
pub struct CheckpointOrbitOutput {
    /// Time of the output, TAI ns since J2000.0.
    pub t_ns: i64,
    /// Position, GCRF, m.
    pub r_eci_m: [f64; 3],
    /// Velocity, GCRF, m/s.
    pub v_eci_m_s: [f64; 3],
    /// Covariance of [r, v], row-major 6x6.
    pub covariance_rv: [f64; ORBIT_STATE_DIM * ORBIT_STATE_DIM],
}

pub mod record;

/// Bits of [`AttitudeCheckpoint::flags`].
pub mod attitude_checkpoint_flags {
    /// The filter's rate has been acquired.
    pub const RATE_ACQUIRED: u64 = 1;
    /// `tracker_*` hold the last plausible star-tracker sample.
    pub const HAS_TRACKER: u64 = 2;
    /// That sample was used.
    pub const TRACKER_ACCEPTED: u64 = 4;
    /// `tracker_r` holds its covariance.
    pub const TRACKER_HAS_R: u64 = 8;
    /// `orbit` holds the latest orbit output the stage used.
    pub const HAS_ORBIT: u64 = 16;
    /// Its producer called it fresh.
    pub const ORBIT_FRESH: u64 = 32;
    /// `last_update_ns` is the time of the last accepted update.
    pub const HAS_LAST_UPDATE: u64 = 64;
    /// `last_step_ns` is the time of the stage's last step.
    pub const HAS_LAST_STEP: u64 = 128;
}

/// The attitude stage's checkpoint: everything its estimates from now on depend on
/// (`mission::attitude`), published after every step on its own topic and kept in the
/// service's checkpoint store. Only 8-byte fields: no padding, so it is also its own byte
/// format on disk.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::AttitudeCheckpointV1")
)]
#[repr(C)]
pub struct AttitudeCheckpoint {
    /// [`CHECKPOINT_FORMAT_VERSION`] of the writer.
    pub format_version: u64,
    /// [`attitude_checkpoint_flags`].
    pub flags: u64,
    /// Filter time, TAI ns since J2000.0 (the checkpoint's epoch).
    pub t_ns: i64,
    /// Reference attitude `q_body_from_eci`, `[w, x, y, z]`.
    pub q_ref_wxyz: [f64; 4],
    /// Error state [dtheta (GRP), omega (rad/s), bias (nT)].
    pub error_state: [f64; ATTITUDE_STATE_DIM],
    /// Its covariance, row-major 9x9.
    pub covariance: [f64; ATTITUDE_STATE_DIM * ATTITUDE_STATE_DIM],
    /// Known torque of the last prediction, body axes, N m.
    pub torque_body_nm: [f64; 3],
    /// Time of the last plausible star-tracker sample, TAI ns.
    pub tracker_t_ns: i64,
    /// Its quaternion, `[w, x, y, z]`.
    pub tracker_q_wxyz: [f64; 4],
    /// Its covariance, rad^2, row-major 3x3.
    pub tracker_r: [f64; 9],
    /// Gate rejections in a row: sun, magnetometer, star tracker, sun + magnetometer pair.
    pub gated_runs: [u64; 4],
    /// Time of the last accepted update, TAI ns.
    pub last_update_ns: i64,
    /// Time of the stage's last step, TAI ns (a restarted stage does not do it again).
    pub last_step_ns: i64,
    /// The stage's counters: re-initialisations, steps refused, steps without reference,
    /// stale steps.
    pub counters: [u64; 4],
    /// The latest orbit output the stage used.
    pub orbit: CheckpointOrbitOutput,
}

impl Default for AttitudeCheckpoint {
    fn default() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}

/// Bits of [`OrbitCheckpoint::flags`].
pub mod orbit_checkpoint_flags {
    /// `filter_*` hold the filter (it has started).
    pub const HAS_FILTER: u64 = 1;
    /// `last_output` holds the latest output.
    pub const HAS_LAST_OUTPUT: u64 = 2;
    /// `last_fix_taken_ns` is set.
    pub const HAS_LAST_FIX: u64 = 4;
    /// The receiver is on: `scheduler_on_since_ns` is its window's start.
    pub const SCHEDULER_ON: u64 = 8;
    /// The stage made a step at `t_ns` (a restarted stage does not do it again).
    pub const STEPPED: u64 = 16;
}

/// The orbit stage's checkpoint: the filter, the GPS scheduler's duty accounting and the
/// stage's own state (`mission::orbit`), published after every step on its own topic and kept
/// in the service's checkpoint store. Only 8-byte fields, no padding.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("aods::OrbitCheckpointV1")
)]
#[repr(C)]
pub struct OrbitCheckpoint {
    /// [`CHECKPOINT_FORMAT_VERSION`] of the writer.
    pub format_version: u64,
    /// [`orbit_checkpoint_flags`].
    pub flags: u64,
    /// Time of the stage's last step, TAI ns (the checkpoint's epoch).
    pub t_ns: i64,
    /// Filter epoch, TAI ns.
    pub filter_t_ns: i64,
    /// Filter state [r (m), v (m/s)], GCRF.
    pub filter_state: [f64; ORBIT_STATE_DIM],
    /// Its covariance, row-major 6x6.
    pub filter_covariance: [f64; ORBIT_STATE_DIM * ORBIT_STATE_DIM],
    /// The latest output.
    pub last_output: CheckpointOrbitOutput,
    /// GPS time tag of the last fix taken, as TAI ns.
    pub last_fix_taken_ns: i64,
    /// Fixes used, gated, refused, skipped.
    pub fixes: [u64; 4],
    /// Steps refused, stale steps.
    pub counters: [u64; 2],
    /// Scheduler: start, TAI ns.
    pub scheduler_start_ns: i64,
    /// Scheduler: last step, TAI ns.
    pub scheduler_last_ns: i64,
    /// Scheduler: start of the current window (with [`orbit_checkpoint_flags::SCHEDULER_ON`]).
    pub scheduler_on_since_ns: i64,
    /// Scheduler: next window start or decision, TAI ns.
    pub scheduler_next_decision_ns: i64,
    /// Scheduler: on-time credit, s.
    pub scheduler_credit_s: f64,
    /// Scheduler: on-time since its start, s.
    pub scheduler_on_time_s: f64,
    /// Scheduler: windows started.
    pub scheduler_windows: u64,
}

impl Default for OrbitCheckpoint {
    fn default() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}

// ---------------------------------------------------------------------------------------------
// Finite-value check (used by the receivers' input guards)
// ---------------------------------------------------------------------------------------------

/// One raw device reading with its hardware latch time (TAI ns since J2000.0): what a device
/// backend of sensor acquisition delivers, and what the simulated world's sensors produce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RawReading {
    /// The 9 sun-sensor photocurrents.
    Sun(i64, RawSunSensors),
    /// The magnetometer.
    Mag(i64, RawMagnetometer),
    /// One star tracker.
    StarTracker(i64, RawStarTracker),
    /// The GPS receiver.
    Gps(i64, RawGpsFix),
}

impl RawReading {
    /// The latch time, TAI ns since J2000.0.
    pub fn t_valid_ns(&self) -> i64 {
        match self {
            RawReading::Sun(t, _)
            | RawReading::Mag(t, _)
            | RawReading::StarTracker(t, _)
            | RawReading::Gps(t, _) => *t,
        }
    }
}

/// Whether every floating-point field of a payload is finite (no NaN, no infinity): a
/// receiver rejects a sample that fails this before any value reaches its state.
pub trait AllFinite {
    /// `true` when no floating-point field is NaN or infinite.
    fn all_finite(&self) -> bool;
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

macro_rules! all_finite {
    ($ty:ty $(, $field:ident)*) => {
        impl AllFinite for $ty {
            fn all_finite(&self) -> bool {
                true $(&& finite(self.$field.as_ref()))*
            }
        }
    };
}

all_finite!(RawSunSensors, currents_a);
all_finite!(RawMagnetometer, b_body_nT);
all_finite!(RawStarTracker, q_body_from_eci_wxyz);
all_finite!(GpsPowerRail);
all_finite!(GpsPowerCommand);
all_finite!(SunVector, s_body_unit);
all_finite!(MagVector, b_body_nT);
all_finite!(StarTrackerQuat, q_body_from_eci_wxyz);
impl AllFinite for OrbitEstimate {
    fn all_finite(&self) -> bool {
        self.fix_nis.is_finite()
            && finite(&self.fix_innovation_position_m)
            && finite(&self.r_eci_m)
            && finite(&self.v_eci_m_s)
            && finite(&self.covariance_rv)
    }
}
all_finite!(
    AttitudeEstimate,
    nis,
    q_body_from_eci_wxyz,
    omega_body_rad_s,
    mag_bias_body_nT,
    covariance
);
all_finite!(StepDone);
impl AllFinite for CheckpointOrbitOutput {
    fn all_finite(&self) -> bool {
        finite(&self.r_eci_m) && finite(&self.v_eci_m_s) && finite(&self.covariance_rv)
    }
}
impl AllFinite for AttitudeCheckpoint {
    fn all_finite(&self) -> bool {
        finite(&self.q_ref_wxyz)
            && finite(&self.error_state)
            && finite(&self.covariance)
            && finite(&self.torque_body_nm)
            && finite(&self.tracker_q_wxyz)
            && finite(&self.tracker_r)
            && self.orbit.all_finite()
    }
}
impl AllFinite for OrbitCheckpoint {
    fn all_finite(&self) -> bool {
        finite(&self.filter_state)
            && finite(&self.filter_covariance)
            && self.last_output.all_finite()
            && self.scheduler_credit_s.is_finite()
            && self.scheduler_on_time_s.is_finite()
    }
}
all_finite!(Health);

impl AllFinite for SensorFrame {
    fn all_finite(&self) -> bool {
        finite(&self.sun_currents_a)
            && finite(&self.mag_body_nT)
            && self.star_tracker_q_wxyz.iter().all(|q| finite(q))
    }
}

impl AllFinite for GpsFix {
    fn all_finite(&self) -> bool {
        finite(&self.r_ecef_m) && finite(&self.v_ecef_m_s) && self.gps_time_s.is_finite()
    }
}

impl AllFinite for Truth {
    fn all_finite(&self) -> bool {
        self.lit_fraction.is_finite()
            && finite(&self.r_eci_m)
            && finite(&self.v_eci_m_s)
            && finite(&self.q_body_from_eci_wxyz)
            && finite(&self.omega_body_rad_s)
            && finite(&self.mag_bias_body_nT)
    }
}

impl AllFinite for RawGpsFix {
    fn all_finite(&self) -> bool {
        finite(&self.r_ecef_m) && finite(&self.v_ecef_m_s) && self.gps_time_s.is_finite()
    }
}

// ---------------------------------------------------------------------------------------------
// Topics (service names) and their QoS
// ---------------------------------------------------------------------------------------------

/// Quality of service of a publish-subscribe topic, defined once for every opener.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Samples a late-joining subscriber receives on connection (iceoryx2 history).
    pub history_size: usize,
    /// Samples queued per subscriber before the oldest is overwritten.
    pub subscriber_max_buffer_size: usize,
    /// Publishers allowed at once; at least 2 so a restarted producer can open the service
    /// while its dead predecessor is still registered (docs/reference.md section 7).
    pub max_publishers: usize,
    /// Subscribers allowed at once.
    pub max_subscribers: usize,
    /// Nodes allowed to hold the service at once.
    pub max_nodes: usize,
    /// Overwrite the oldest sample when a subscriber's queue is full, so a stalled consumer
    /// never blocks its producer. Always on in AODS; must match between openers.
    pub safe_overflow: bool,
    /// Longest expected silence of the topic in real-time mode, simulated ns; a consumer's run
    /// loop reports a longer one (hang detection, `bus::runloop::run`). 0 = no deadline.
    pub deadline_ns: u64,
}

/// One publish-subscribe topic: payload type (by the generic of [`TopicPayload`]), service
/// name and QoS. Each topic also has an event service (`event_name`) used to wake subscribers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    /// iceoryx2 service name of the publish-subscribe service.
    pub name: &'static str,
    /// iceoryx2 service name of the companion event service.
    pub event_name: &'static str,
    /// Quality of service, identical for every opener.
    pub qos: Qos,
}

/// Binds a payload type to its one topic, so typed ports cannot open the wrong service.
pub trait TopicPayload:
    Transport + AllFinite + record::LeBytes + Copy + core::fmt::Debug + 'static
{
    /// The topic this payload travels on.
    const TOPIC: Topic;
}

const fn qos(subscriber_max_buffer_size: usize, max_publishers: usize, deadline_ns: u64) -> Qos {
    Qos {
        history_size: 1,
        subscriber_max_buffer_size,
        max_publishers,
        max_subscribers: 8,
        max_nodes: 16,
        safe_overflow: true,
        deadline_ns,
    }
}

/// Queue depth for data topics: enough for the samples of several steps in real time.
const DATA_QUEUE: usize = 32;
/// 2 s without a sample on a 1 Hz-or-faster topic means its producer hung.
const DATA_DEADLINE_NS: u64 = 2_000_000_000;
/// The orbit estimate comes at each GPS fix taken and otherwise every 10 s
/// (`mission::orbit::OUTPUT_INTERVAL_S`): three intervals without one mean its producer hung.
pub const ORBIT_ESTIMATE_DEADLINE_NS: u64 = 30_000_000_000;

macro_rules! topic {
    ($ty:ty, $name:literal, $qos:expr) => {
        impl TopicPayload for $ty {
            const TOPIC: Topic = Topic {
                name: concat!("aods/v1/", $name),
                event_name: concat!("aods/v1/", $name, "/event"),
                qos: $qos,
            };
        }
    };
}

topic!(
    RawSunSensors,
    "raw/sun_sensors",
    qos(DATA_QUEUE, 2, DATA_DEADLINE_NS)
);
topic!(
    RawMagnetometer,
    "raw/magnetometer",
    qos(DATA_QUEUE, 2, DATA_DEADLINE_NS)
);
topic!(
    RawStarTracker,
    "raw/star_tracker",
    qos(DATA_QUEUE, 2, DATA_DEADLINE_NS)
);
topic!(RawGpsFix, "raw/gps", qos(DATA_QUEUE, 2, 0));
topic!(GpsPowerRail, "raw/gps_power_rail", qos(DATA_QUEUE, 2, 0));
topic!(
    SensorFrame,
    "sensor_frame",
    qos(DATA_QUEUE, 2, DATA_DEADLINE_NS)
);
topic!(GpsFix, "gps_fix", qos(DATA_QUEUE, 2, 0));
topic!(GpsPowerCommand, "gps_power_command", qos(DATA_QUEUE, 2, 0));
topic!(
    SunVector,
    "sun_vector",
    qos(DATA_QUEUE, 2, DATA_DEADLINE_NS)
);
topic!(
    MagVector,
    "mag_vector",
    qos(DATA_QUEUE, 2, DATA_DEADLINE_NS)
);
topic!(StarTrackerQuat, "star_tracker_quat", qos(DATA_QUEUE, 2, 0));
topic!(
    OrbitEstimate,
    "orbit_estimate",
    qos(DATA_QUEUE, 2, ORBIT_ESTIMATE_DEADLINE_NS)
);
topic!(
    AttitudeEstimate,
    "attitude_estimate",
    qos(DATA_QUEUE, 2, DATA_DEADLINE_NS)
);
topic!(Truth, "eval/truth", qos(DATA_QUEUE, 2, 0));
// Every stage publishes markers and health: 6 stages, the 5 services possibly restarted once.
// A restarted stage must find the marker its upstream sent before it died, even when that
// upstream sent markers of other phases after it (acquisition: step k, then relay k): each
// publisher keeps its last 4 markers for late joiners.
topic!(
    StepDone,
    "lockstep/step_done",
    Qos {
        history_size: 4,
        ..qos(64, 12, 0)
    }
);
topic!(Health, "health", qos(64, 12, 0));
// One checkpoint per step of each filter; a late joiner (an observer) gets the newest. The
// restarted filter itself restores from its store, since iceoryx2's history dies with its
// publisher (docs/design.md "Warm restart").
topic!(
    AttitudeCheckpoint,
    "checkpoint/attitude",
    qos(DATA_QUEUE, 2, 0)
);
topic!(OrbitCheckpoint, "checkpoint/orbit", qos(DATA_QUEUE, 2, 0));

/// Every topic of the contract, in the order of docs/bus-contract.md.
pub const ALL_TOPICS: [Topic; 18] = [
    RawSunSensors::TOPIC,
    RawMagnetometer::TOPIC,
    RawStarTracker::TOPIC,
    RawGpsFix::TOPIC,
    GpsPowerRail::TOPIC,
    SensorFrame::TOPIC,
    GpsFix::TOPIC,
    GpsPowerCommand::TOPIC,
    SunVector::TOPIC,
    MagVector::TOPIC,
    StarTrackerQuat::TOPIC,
    OrbitEstimate::TOPIC,
    AttitudeEstimate::TOPIC,
    Truth::TOPIC,
    StepDone::TOPIC,
    Health::TOPIC,
    AttitudeCheckpoint::TOPIC,
    OrbitCheckpoint::TOPIC,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "iceoryx2")]
    fn type_name_of<T: ZeroCopySend>() -> &'static str {
        // SAFETY: `ZeroCopySend::type_name` has no precondition for the caller; it is `unsafe`
        // because implementors must keep the name unique for the layout.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    #[cfg(feature = "iceoryx2")]
    fn type_names_are_versioned_and_unique() {
        let names = [
            type_name_of::<SampleHeader>(),
            type_name_of::<RawSunSensors>(),
            type_name_of::<RawMagnetometer>(),
            type_name_of::<RawStarTracker>(),
            type_name_of::<RawGpsFix>(),
            type_name_of::<GpsPowerRail>(),
            type_name_of::<SensorFrame>(),
            type_name_of::<GpsFix>(),
            type_name_of::<GpsPowerCommand>(),
            type_name_of::<SunVector>(),
            type_name_of::<MagVector>(),
            type_name_of::<StarTrackerQuat>(),
            type_name_of::<OrbitEstimate>(),
            type_name_of::<AttitudeEstimate>(),
            type_name_of::<Truth>(),
            type_name_of::<StepDone>(),
            type_name_of::<Health>(),
            type_name_of::<CheckpointOrbitOutput>(),
            type_name_of::<AttitudeCheckpoint>(),
            type_name_of::<OrbitCheckpoint>(),
        ];
        for (i, a) in names.iter().enumerate() {
            assert!(a.starts_with("aods::"), "{a}");
            let version = a.rsplit_once('V').map(|(_, v)| v);
            assert!(
                version.is_some_and(|v| !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit())),
                "{a} lacks a version suffix"
            );
            for b in &names[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }

    #[test]
    fn topics_are_unique_and_restart_safe() {
        let topics = ALL_TOPICS;
        for (i, a) in topics.iter().enumerate() {
            assert!(
                a.qos.safe_overflow,
                "{}: a stalled consumer must not block",
                a.name
            );
            assert!(
                a.qos.max_publishers >= 2,
                "{}: a restarted producer must fit",
                a.name
            );
            assert!(a.qos.subscriber_max_buffer_size >= a.qos.history_size);
            for b in &topics[i + 1..] {
                assert_ne!(a.name, b.name);
                assert_ne!(a.event_name, b.event_name);
                assert_ne!(a.name, b.event_name);
            }
        }
    }

    #[test]
    fn non_finite_values_are_detected_in_every_float_field() {
        let mut frame = SensorFrame::default();
        assert!(frame.all_finite());
        frame.star_tracker_q_wxyz[1][3] = f64::NAN;
        assert!(!frame.all_finite());
        let fix = GpsFix {
            gps_time_s: f64::INFINITY,
            ..GpsFix::default()
        };
        assert!(!fix.all_finite());
        let mut raw = RawSunSensors::default();
        raw.currents_a[8] = f64::NEG_INFINITY;
        assert!(!raw.all_finite());
        let mut estimate = AttitudeEstimate::default();
        estimate.covariance[80] = f64::NAN;
        assert!(!estimate.all_finite());
    }

    #[test]
    fn start_kinds_round_trip() {
        for kind in [
            StartKind::Stateless,
            StartKind::ColdNoCheckpoint,
            StartKind::ColdCheckpointRefused,
            StartKind::Warm,
        ] {
            assert_eq!(StartKind::from_code(kind.code()), Some(kind));
        }
        assert_eq!(StartKind::from_code(4), None);
    }

    #[test]
    fn stage_codes_round_trip() {
        for stage in Stage::ALL {
            assert_eq!(Stage::from_code(stage.code()), Some(stage));
        }
        assert_eq!(Stage::from_code(200), None);
    }
}
