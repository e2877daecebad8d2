//! The recorded form of a sample (docs/bus-contract.md "Recordings"): its header and payload,
//! field by field, little-endian, in declaration order, with no padding. Exact (an `f64` is its
//! bits) and complete: [`LeBytes`] is implemented by a macro that names every field, and the
//! struct literal it builds refuses a missing one, so a new field cannot be forgotten.
//!
//! The payloads' own memory cannot be copied out as bytes: `#[repr(C)]` puts padding after
//! their `u8` flags, and padding bytes have no defined value.
//!
//! ```
//! use ipc_types::record::{decode_sample, encode_sample};
//! use ipc_types::{MagVector, SampleHeader};
//!
//! let header = SampleHeader { sequence: 7, t_valid_ns: 1, t_published_ns: 2, producer_instance_id: 3 };
//! let field = MagVector { b_body_nT: [20_000.0, -3_000.0, f64::from_bits(1)] };
//! let bytes = encode_sample(&header, &field);
//! assert_eq!(bytes.len(), 32 + 24);
//! assert_eq!(decode_sample::<MagVector>(&bytes), Some((header, field)));
//! assert_eq!(decode_sample::<MagVector>(&bytes[..40]), None, "too short");
//! ```

use crate::*;

/// A value written as little-endian bytes, field by field.
pub trait LeBytes: Sized {
    /// Appends the value's bytes to `out`.
    fn put(&self, out: &mut Vec<u8>);
    /// Reads a value from the front of `input` and advances it; `None` if too short.
    fn take(input: &mut &[u8]) -> Option<Self>;
}

macro_rules! le_number {
    ($($ty:ty),*) => {$(
        impl LeBytes for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn take(input: &mut &[u8]) -> Option<Self> {
                let (bytes, rest) = input.split_first_chunk()?;
                *input = rest;
                Some(<$ty>::from_le_bytes(*bytes))
            }
        }
    )*};
}

le_number!(u8, u64, i64, f64);

impl<T: LeBytes + Copy + Default, const N: usize> LeBytes for [T; N] {
    fn put(&self, out: &mut Vec<u8>) {
        for x in self {
            x.put(out);
        }
    }
    fn take(input: &mut &[u8]) -> Option<Self> {
        let mut array = [T::default(); N];
        for x in &mut array {
            *x = T::take(input)?;
        }
        Some(array)
    }
}

macro_rules! le_struct {
    ($($ty:ident { $($field:ident),* $(,)? })*) => {$(
        impl LeBytes for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                $(LeBytes::put(&self.$field, out);)*
            }
            fn take(input: &mut &[u8]) -> Option<Self> {
                Some($ty { $($field: LeBytes::take(input)?,)* })
            }
        }
    )*};
}

le_struct! {
    SampleHeader { sequence, t_valid_ns, t_published_ns, producer_instance_id }
    RawSunSensors { currents_a }
    RawMagnetometer { b_body_nT }
    RawStarTracker { tracker_index, valid, q_body_from_eci_wxyz }
    RawGpsFix { valid, r_ecef_m, v_ecef_m_s, gps_time_s }
    GpsPowerRail { power_on }
    SensorFrame {
        sun_fresh, mag_fresh, star_tracker_fresh, sun_currents_a, mag_body_nT,
        star_tracker_q_wxyz,
    }
    GpsFix { r_ecef_m, v_ecef_m_s, gps_time_s }
    GpsPowerCommand { power_on }
    SunVector { valid, s_body_unit }
    MagVector { b_body_nT }
    StarTrackerQuat { tracker_index, q_body_from_eci_wxyz }
    OrbitEstimate {
        stale, gps_power_on, fix_used, fix_nis, fix_innovation_position_m, r_eci_m, v_eci_m_s,
        covariance_rv,
    }
    AttitudeEstimate {
        stale, measurements_used, nis, q_body_from_eci_wxyz, omega_body_rad_s, mag_bias_body_nT,
        covariance,
    }
    Truth {
        lit_fraction, gps_power_on, r_eci_m, v_eci_m_s, q_body_from_eci_wxyz, omega_body_rad_s,
        mag_bias_body_nT,
    }
    StepDone { stage, final_step, step, t_ns }
    Health {
        stage, accepted, rejected_non_finite, rejected_duplicate, rejected_time_backwards,
        rejected_time_ahead, rejected_second_producer, input_lost, upstream_restarts,
        stale_steps, swept_notifications, start, checkpoints_saved, checkpoint_failures,
        wall_clock_steps, deadline_overruns, device_rejected, device_frozen, device_errors,
        obc_time_corrections, obc_time_offset_ns,
    }
}

/// The checkpoints are `bytemuck::Pod` (8-byte fields only, no padding): their bytes are
/// their fields, little-endian on every target AODS builds for (x86_64, aarch64).
macro_rules! le_pod {
    ($($ty:ty),*) => {$(
        impl LeBytes for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(bytemuck::bytes_of(self));
            }
            fn take(input: &mut &[u8]) -> Option<Self> {
                let n = core::mem::size_of::<$ty>();
                let bytes = input.get(..n)?;
                *input = &input[n..];
                Some(bytemuck::pod_read_unaligned(bytes))
            }
        }
    )*};
}

le_pod!(AttitudeCheckpoint, OrbitCheckpoint);

/// The recorded bytes of one sample: its header, then its payload.
pub fn encode_sample<T: LeBytes>(header: &SampleHeader, payload: &T) -> Vec<u8> {
    let mut out = Vec::with_capacity(32 + core::mem::size_of::<T>());
    header.put(&mut out);
    payload.put(&mut out);
    out
}

/// The sample `bytes` hold, `None` unless they are exactly one header and one `T`.
pub fn decode_sample<T: LeBytes>(bytes: &[u8]) -> Option<(SampleHeader, T)> {
    let mut input = bytes;
    let header = SampleHeader::take(&mut input)?;
    let payload = T::take(&mut input)?;
    input.is_empty().then_some((header, payload))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every encoded field is read back bit for bit, and a byte more or less is refused.
    fn round_trip<T: LeBytes + PartialEq + core::fmt::Debug>(payload: T, encoded_len: usize) {
        let header = SampleHeader {
            sequence: u64::MAX,
            t_valid_ns: i64::MIN,
            t_published_ns: -1,
            producer_instance_id: 0x0123_4567_89ab_cdef,
        };
        let bytes = encode_sample(&header, &payload);
        assert_eq!(bytes.len(), 32 + encoded_len);
        assert_eq!(decode_sample::<T>(&bytes), Some((header, payload)));
        assert_eq!(decode_sample::<T>(&bytes[..bytes.len() - 1]), None);
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(decode_sample::<T>(&longer), None);
    }

    #[test]
    fn every_recorded_payload_round_trips_exactly() {
        // Values whose bits a text form could lose: a subnormal, -0.0, the largest f64.
        let odd = [f64::from_bits(1), -0.0, f64::MAX];
        round_trip(RawMagnetometer { b_body_nT: odd }, 24);
        round_trip(
            RawStarTracker {
                tracker_index: 1,
                valid: 255,
                q_body_from_eci_wxyz: [0.5, -0.5, 0.5, f64::MIN_POSITIVE],
            },
            2 + 32,
        );
        round_trip(
            RawGpsFix {
                valid: 1,
                r_ecef_m: odd,
                v_ecef_m_s: [1.0, 2.0, 3.0],
                gps_time_s: 1.4e9,
            },
            1 + 56,
        );
        let mut estimate = AttitudeEstimate::default();
        estimate.covariance[80] = f64::EPSILON;
        estimate.measurements_used = 0b1011;
        round_trip(estimate, 2 + 8 * (4 + 4 + 3 + 3 + 81));
        let orbit = OrbitEstimate {
            stale: 0,
            gps_power_on: 1,
            fix_used: 1,
            fix_nis: 2.5,
            fix_innovation_position_m: odd,
            r_eci_m: [7e6, 0.0, 0.0],
            v_eci_m_s: [0.0, 7.5e3, 0.0],
            covariance_rv: [1.0; ORBIT_STATE_DIM * ORBIT_STATE_DIM],
        };
        round_trip(orbit, 3 + 8 * (1 + 3 + 3 + 3 + 36));
        round_trip(Truth::default(), 1 + 8 * (1 + 3 + 3 + 4 + 3 + 3));
        round_trip(
            StepDone {
                stage: 0,
                final_step: 1,
                step: 42,
                t_ns: -5,
            },
            2 + 16,
        );
    }
}
