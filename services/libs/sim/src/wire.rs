//! The simulated hardware's output in the bus contract's terms, in one place: the raw device
//! reading each sensor sample is ([`SensorSample::raw_reading`]) and the evaluation-only truth
//! payload ([`TruthSnapshot::payload`]). The `aods-sim` process publishes these; the
//! in-process engine hands the same values to the same acquisition step.

use ipc_types::{RawGpsFix, RawMagnetometer, RawReading, RawStarTracker, RawSunSensors, Truth};

use crate::world::{SensorSample, TruthSnapshot};

impl SensorSample {
    /// The raw device reading of this sample, latched at its own sample time.
    pub fn raw_reading(&self) -> RawReading {
        let t_ns = self.t().tai_ns();
        match self {
            SensorSample::Sun(f) => RawReading::Sun(
                t_ns,
                RawSunSensors {
                    currents_a: f.currents_a,
                },
            ),
            SensorSample::Magnetometer(f) => RawReading::Mag(
                t_ns,
                RawMagnetometer {
                    b_body_nT: f.b_body_nt,
                },
            ),
            SensorSample::StarTracker(f) => RawReading::StarTracker(
                t_ns,
                RawStarTracker {
                    // `StarTrackerId`'s discriminants are the bus indices (frame 0, boom 1).
                    tracker_index: f.tracker as u8,
                    valid: u8::from(f.valid()),
                    q_body_from_eci_wxyz: f.q_body_from_eci_wxyz,
                },
            ),
            SensorSample::Gps(f) => RawReading::Gps(
                t_ns,
                RawGpsFix {
                    valid: 1,
                    r_ecef_m: f.r_ecef_m,
                    v_ecef_m_s: f.v_ecef_m_s,
                    gps_time_s: f.gps_time_s,
                },
            ),
        }
    }
}

impl TruthSnapshot {
    /// The evaluation-only truth payload (never read by flight code).
    pub fn payload(&self) -> Truth {
        let q = self.q_body_from_eci.quaternion();
        Truth {
            lit_fraction: self.lit_fraction,
            gps_power_on: u8::from(self.gps_powered),
            r_eci_m: self.r_eci_m.into(),
            v_eci_m_s: self.v_eci_m_s.into(),
            q_body_from_eci_wxyz: [q.w, q.i, q.j, q.k],
            omega_body_rad_s: self.w_body_rad_s.into(),
            mag_bias_body_nT: self.mag_bias_nt.into(),
        }
    }
}
