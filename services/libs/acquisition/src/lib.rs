//! Sensor acquisition, the pure step: every raw reading of one cycle is checked against the
//! instruments' ranges and assembled into one [`SensorFrame`] (the attitude sensors) and the
//! accepted [`GpsFix`]. No bus, no clock, no device: the `aods-sensor-acquisition` process
//! reads the devices and calls [`Acquisition::assemble`], and so does the in-process engine,
//! with the readings the simulated world latched.
//!
//! Time tags: a reading is valid at the hardware latch time carried with it
//! ([`RawReading`], TAI ns since J2000.0); a GPS fix is additionally checked against its own
//! GPS time tag (IS-GPS-200: GPS time = TAI - 19 s), which must agree within
//! [`RangeLimits::gps_time_tag_tolerance_s`].
//!
//! # Examples
//!
//! ```
//! use acquisition::{Acquisition, RangeLimits};
//! use ipc_types::{RawMagnetometer, RawReading};
//!
//! let limits = RangeLimits {
//!     sun_current_full_scale_a: 2e-3,
//!     mag_range_nT: 64_000.0,
//!     quaternion_norm_tolerance: 1e-3,
//!     gps_radius_min_m: 6_378_137.0,
//!     gps_radius_max_m: 42_164_000.0,
//!     gps_speed_max_m_s: 11_200.0,
//!     gps_time_tag_tolerance_s: 1.0,
//! };
//! let mut acquisition = Acquisition::new(limits)?;
//! let in_range = RawReading::Mag(0, RawMagnetometer { b_body_nT: [2e4, -1e4, 3e4] });
//! let saturated = RawReading::Mag(1, RawMagnetometer { b_body_nT: [1e6, 0.0, 0.0] });
//! let cycle = acquisition.assemble(&[in_range, saturated]);
//! assert_eq!(cycle.frame.map(|f| f.mag_body_nT), Some([2e4, -1e4, 3e4]));
//! assert_eq!(acquisition.rejected().mag, 1);
//! # Ok::<(), acquisition::AcquisitionError>(())
//! ```
#![allow(non_snake_case)] // unit suffixes such as `_nT` are part of the names (docs/bus-contract.md)

use astro::time::Epoch;
pub use ipc_types::RawReading;
use ipc_types::{GpsFix, RawGpsFix, STAR_TRACKER_COUNT, SensorFrame};

/// The crate's error.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AcquisitionError {
    /// A range limit is not a positive finite number (or the radius band is empty); names the
    /// field.
    #[error(
        "range limit {0} must be positive and finite (and gps_radius_min_m below gps_radius_max_m)"
    )]
    InvalidLimit(&'static str),
}

/// Instrument ranges: a reading outside them is rejected and counted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeLimits {
    /// Full-scale photocurrent of a sun sensor, A: readings must lie in
    /// `[-sun_current_full_scale_a, sun_current_full_scale_a]` (a small negative offset is
    /// possible; the prefilter applies the finer validity checks).
    pub sun_current_full_scale_a: f64,
    /// Magnetometer range per axis, nT: `|B_i| <= mag_range_nT`.
    pub mag_range_nT: f64,
    /// Largest accepted `| |q| - 1 |` of a star-tracker quaternion, 1.
    pub quaternion_norm_tolerance: f64,
    /// Accepted GPS position radius interval, m (LEO: above the Earth, below GEO).
    pub gps_radius_min_m: f64,
    /// Upper end of the accepted GPS position radius, m.
    pub gps_radius_max_m: f64,
    /// Largest accepted GPS speed relative to the rotating Earth, m/s.
    pub gps_speed_max_m_s: f64,
    /// Largest accepted difference between a fix's GPS time tag and its latch time, s.
    pub gps_time_tag_tolerance_s: f64,
}

impl RangeLimits {
    /// Checks that every limit is positive and finite.
    pub fn validate(&self) -> Result<(), AcquisitionError> {
        let fields = [
            (self.sun_current_full_scale_a, "sun_current_full_scale_a"),
            (self.mag_range_nT, "mag_range_nT"),
            (self.quaternion_norm_tolerance, "quaternion_norm_tolerance"),
            (self.gps_radius_min_m, "gps_radius_min_m"),
            (self.gps_radius_max_m, "gps_radius_max_m"),
            (self.gps_speed_max_m_s, "gps_speed_max_m_s"),
            (self.gps_time_tag_tolerance_s, "gps_time_tag_tolerance_s"),
        ];
        for (value, name) in fields {
            if !(value.is_finite() && value > 0.0) {
                return Err(AcquisitionError::InvalidLimit(name));
            }
        }
        if self.gps_radius_min_m >= self.gps_radius_max_m {
            return Err(AcquisitionError::InvalidLimit("gps_radius_min_m"));
        }
        Ok(())
    }
}

/// Readings refused by the range checks, per sensor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RangeCounts {
    /// Sun-sensor readings out of range.
    pub sun: u64,
    /// Magnetometer readings out of range.
    pub mag: u64,
    /// Star-tracker quaternions not unit (or non-finite), or from a tracker index that does
    /// not exist.
    pub star_tracker: u64,
    /// GPS fixes out of range or with an inconsistent time tag.
    pub gps: u64,
}

/// What one acquisition cycle produced.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Cycle {
    /// The attitude-sensor frame, `None` when no attitude sensor delivered anything valid.
    pub frame: Option<SensorFrame>,
    /// The last accepted GPS fix of the cycle with its latch time, TAI ns since J2000.0.
    pub gps: Option<(i64, GpsFix)>,
}

/// Range checks and assembly of a cycle (pure: no bus, no clock).
#[derive(Debug, Clone)]
pub struct Acquisition {
    limits: RangeLimits,
    rejected: RangeCounts,
}

impl Acquisition {
    /// Acquisition with validated limits.
    pub fn new(limits: RangeLimits) -> Result<Acquisition, AcquisitionError> {
        limits.validate()?;
        Ok(Acquisition {
            limits,
            rejected: RangeCounts::default(),
        })
    }

    /// Readings refused by the range checks since start.
    pub fn rejected(&self) -> RangeCounts {
        self.rejected
    }

    /// Checks every reading and assembles the cycle; a later reading of the same sensor in
    /// one cycle replaces an earlier one (the newest measurement wins).
    pub fn assemble(&mut self, readings: &[RawReading]) -> Cycle {
        let mut frame = SensorFrame::default();
        let mut any = false;
        let mut gps = None;
        for reading in readings {
            match *reading {
                RawReading::Sun(_, raw) => {
                    let full = self.limits.sun_current_full_scale_a;
                    if raw
                        .currents_a
                        .iter()
                        .all(|c| c.is_finite() && c.abs() <= full)
                    {
                        frame.sun_currents_a = raw.currents_a;
                        frame.sun_fresh = 1;
                        any = true;
                    } else {
                        self.rejected.sun += 1;
                    }
                }
                RawReading::Mag(_, raw) => {
                    let range = self.limits.mag_range_nT;
                    if raw
                        .b_body_nT
                        .iter()
                        .all(|b| b.is_finite() && b.abs() <= range)
                    {
                        frame.mag_body_nT = raw.b_body_nT;
                        frame.mag_fresh = 1;
                        any = true;
                    } else {
                        self.rejected.mag += 1;
                    }
                }
                RawReading::StarTracker(_, raw) => {
                    let i = usize::from(raw.tracker_index);
                    if raw.valid == 0 {
                        continue;
                    }
                    // A solution from a tracker that does not exist is a corrupt reading.
                    if i >= STAR_TRACKER_COUNT {
                        self.rejected.star_tracker += 1;
                        continue;
                    }
                    let q = raw.q_body_from_eci_wxyz;
                    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
                    if norm.is_finite()
                        && (norm - 1.0).abs() <= self.limits.quaternion_norm_tolerance
                    {
                        frame.star_tracker_q_wxyz[i] = q;
                        frame.star_tracker_fresh[i] = 1;
                        any = true;
                    } else {
                        self.rejected.star_tracker += 1;
                    }
                }
                RawReading::Gps(t_ns, raw) => {
                    if raw.valid == 0 {
                        continue;
                    }
                    if self.gps_in_range(t_ns, &raw) {
                        gps = Some((
                            t_ns,
                            GpsFix {
                                r_ecef_m: raw.r_ecef_m,
                                v_ecef_m_s: raw.v_ecef_m_s,
                                gps_time_s: raw.gps_time_s,
                            },
                        ));
                    } else {
                        self.rejected.gps += 1;
                    }
                }
            }
        }
        Cycle {
            frame: any.then_some(frame),
            gps,
        }
    }

    fn gps_in_range(&self, t_ns: i64, raw: &RawGpsFix) -> bool {
        let norm = |v: &[f64; 3]| v.iter().map(|c| c * c).sum::<f64>().sqrt();
        let r = norm(&raw.r_ecef_m);
        let v = norm(&raw.v_ecef_m_s);
        let tag_ok = raw.gps_time_s.is_finite() && {
            let tagged = Epoch::from_gps_seconds(raw.gps_time_s);
            (tagged.seconds_since(Epoch::from_tai_ns(t_ns))).abs()
                <= self.limits.gps_time_tag_tolerance_s
        };
        r.is_finite()
            && v.is_finite()
            && (self.limits.gps_radius_min_m..=self.limits.gps_radius_max_m).contains(&r)
            && v <= self.limits.gps_speed_max_m_s
            && tag_ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{RawMagnetometer, RawStarTracker, RawSunSensors};

    fn limits() -> RangeLimits {
        RangeLimits {
            sun_current_full_scale_a: 2e-3,
            mag_range_nT: 64_000.0,
            quaternion_norm_tolerance: 1e-3,
            gps_radius_min_m: 6_378_137.0,
            gps_radius_max_m: 42_164_000.0,
            gps_speed_max_m_s: 11_200.0,
            gps_time_tag_tolerance_s: 1.0,
        }
    }

    const T0: i64 = 826_848_069_184_000_000; // 2026-03-15 (about), TAI ns since J2000

    fn gps_fix(t_ns: i64, r_m: f64) -> RawGpsFix {
        RawGpsFix {
            valid: 1,
            r_ecef_m: [r_m, 0.0, 0.0],
            v_ecef_m_s: [0.0, 7_000.0, 0.0],
            gps_time_s: Epoch::from_tai_ns(t_ns).gps_seconds(),
        }
    }

    #[test]
    fn in_range_readings_make_a_frame_and_a_fix() {
        let mut acq = Acquisition::new(limits()).expect("valid limits");
        let readings = [
            RawReading::Sun(
                T0,
                RawSunSensors {
                    currents_a: [1e-3; 9],
                },
            ),
            RawReading::Mag(
                T0,
                RawMagnetometer {
                    b_body_nT: [30_000.0, -5_000.0, 12_000.0],
                },
            ),
            RawReading::StarTracker(
                T0,
                RawStarTracker {
                    tracker_index: 1,
                    valid: 1,
                    q_body_from_eci_wxyz: [0.0, 0.6, 0.8, 0.0],
                },
            ),
            RawReading::Gps(T0, gps_fix(T0, 6_978_137.0)),
        ];
        let cycle = acq.assemble(&readings);
        let frame = cycle.frame.expect("a frame");
        assert_eq!((frame.sun_fresh, frame.mag_fresh), (1, 1));
        assert_eq!(frame.star_tracker_fresh, [0, 1]);
        assert_eq!(frame.star_tracker_q_wxyz[1], [0.0, 0.6, 0.8, 0.0]);
        let (t, fix) = cycle.gps.expect("a fix");
        assert_eq!(t, T0);
        assert_eq!(fix.r_ecef_m[0], 6_978_137.0);
        assert_eq!(acq.rejected(), RangeCounts::default());
    }

    #[test]
    fn out_of_range_readings_are_rejected_and_counted() {
        let mut acq = Acquisition::new(limits()).expect("valid limits");
        let readings = [
            RawReading::Sun(
                T0,
                RawSunSensors {
                    currents_a: [3e-3; 9],
                },
            ),
            RawReading::Mag(
                T0,
                RawMagnetometer {
                    b_body_nT: [64_001.0, 0.0, 0.0],
                },
            ),
            RawReading::Mag(
                T0,
                RawMagnetometer {
                    b_body_nT: [f64::NAN, 0.0, 0.0],
                },
            ),
            RawReading::StarTracker(
                T0,
                RawStarTracker {
                    tracker_index: 0,
                    valid: 1,
                    q_body_from_eci_wxyz: [1.1, 0.0, 0.0, 0.0],
                },
            ),
            // Inside the Earth, and a fix whose GPS tag is 5 s off its latch time.
            RawReading::Gps(T0, gps_fix(T0, 6_000_000.0)),
            RawReading::Gps(T0, gps_fix(T0 + 5_000_000_000, 6_978_137.0)),
        ];
        let cycle = acq.assemble(&readings);
        assert_eq!(cycle.frame, None);
        assert_eq!(cycle.gps, None);
        assert_eq!(
            acq.rejected(),
            RangeCounts {
                sun: 1,
                mag: 2,
                star_tracker: 1,
                gps: 2
            }
        );
    }

    #[test]
    fn invalid_star_tracker_and_gps_outputs_are_ignored_not_counted() {
        let mut acq = Acquisition::new(limits()).expect("valid limits");
        let mut fix = gps_fix(T0, 6_978_137.0);
        fix.valid = 0;
        let cycle = acq.assemble(&[
            RawReading::StarTracker(T0, RawStarTracker::default()),
            RawReading::Gps(T0, fix),
        ]);
        assert_eq!(cycle, Cycle::default());
        assert_eq!(acq.rejected(), RangeCounts::default());
    }

    /// Found by the fuzzed-input test (services/bus/tests/fuzz_inputs.rs): a valid solution
    /// from a tracker index >= 2 used to vanish without any counter.
    #[test]
    fn a_solution_from_an_unknown_tracker_is_rejected_and_counted() {
        let mut acq = Acquisition::new(limits()).expect("valid limits");
        let cycle = acq.assemble(&[RawReading::StarTracker(
            T0,
            RawStarTracker {
                tracker_index: 2,
                valid: 1,
                q_body_from_eci_wxyz: [1.0, 0.0, 0.0, 0.0],
            },
        )]);
        assert_eq!(cycle, Cycle::default());
        assert_eq!(acq.rejected().star_tracker, 1);
    }

    #[test]
    fn limits_are_validated() {
        let mut l = limits();
        l.mag_range_nT = f64::NAN;
        assert_eq!(
            Acquisition::new(l).err(),
            Some(AcquisitionError::InvalidLimit("mag_range_nT"))
        );
    }
}
