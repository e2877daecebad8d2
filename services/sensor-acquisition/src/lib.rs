//! Sensor acquisition: reads the attitude sensors and the GPS receiver through a
//! [`SensorDriver`], checks every reading against the instruments' ranges, time-tags it, and
//! assembles one [`SensorFrame`] per acquisition cycle plus the accepted [`GpsFix`]es.
//!
//! Two drivers: [`SimBusDriver`] reads the raw frames the simulator publishes as the hardware
//! would (and switches the simulated receiver's power rail); [`ReplayDriver`] replays raw
//! readings from a CSV file. [`Acquisition`] (the checks and the assembly) knows neither.
//!
//! Time tags: a reading is valid at the hardware latch time carried by the raw sample
//! (`t_valid_ns`, TAI ns since J2000.0); a GPS fix is additionally checked against its own
//! GPS time tag (IS-GPS-200: GPS time = TAI - 19 s), which must agree within
//! [`RangeLimits::gps_time_tag_tolerance_s`].
#![allow(non_snake_case)] // unit suffixes such as `_nT` are part of the names (CONTRACTS.md)

use astro::time::Epoch;
use bus::{Bus, BusError, GuardCounts, InputGuard, Publisher, Subscriber, WakeSource};
use ipc_types::{
    GpsFix, GpsPowerRail, RawGpsFix, RawMagnetometer, RawStarTracker, RawSunSensors,
    STAR_TRACKER_COUNT, SensorFrame,
};
use std::fmt;
use std::path::Path;

/// The crate's error.
#[derive(Debug, Clone, PartialEq)]
pub enum AcquisitionError {
    /// A replay file line could not be parsed.
    Replay {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The replay file could not be read.
    Io(String),
    /// A range limit is not a positive finite number; names the field.
    InvalidLimit(&'static str),
    /// Bus plumbing failed.
    Bus(BusError),
}

impl fmt::Display for AcquisitionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AcquisitionError::Replay { line, reason } => write!(f, "replay line {line}: {reason}"),
            AcquisitionError::Io(e) => write!(f, "replay file: {e}"),
            AcquisitionError::InvalidLimit(field) => {
                write!(f, "range limit {field} must be positive and finite")
            }
            AcquisitionError::Bus(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for AcquisitionError {}

impl From<BusError> for AcquisitionError {
    fn from(e: BusError) -> Self {
        AcquisitionError::Bus(e)
    }
}

/// One raw reading with its hardware latch time (TAI ns since J2000.0).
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

/// The hardware interface of acquisition.
pub trait SensorDriver {
    /// Appends to `out` every reading latched up to and including `t_ns`, oldest first.
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), AcquisitionError>;
    /// Switches the GPS receiver's power rail.
    fn set_gps_power(&mut self, t_ns: i64, on: bool) -> Result<(), AcquisitionError>;
    /// Counters of the driver's own input checks (bus drivers: duplicates, time, NaN).
    fn input_counts(&self) -> GuardCounts;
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

    /// The limits for the scenario's instruments: the sun sensors' ADC full scale, the
    /// magnetometer's range, a LEO radius band (6 378 km to 42 164 km, i.e. surface to GEO),
    /// 11.2 km/s (escape speed at the surface bounds any orbit), quaternions unit to 1e-3
    /// (a 16-bit quantised output is unit to ~1e-4), and 1 s between GPS tag and latch time.
    pub fn for_scenario(scenario: &mission::Scenario) -> RangeLimits {
        RangeLimits {
            sun_current_full_scale_a: scenario.sensors.sun.full_scale_ma * 1e-3,
            mag_range_nT: scenario.sensors.magnetometer.range_nt,
            quaternion_norm_tolerance: 1e-3,
            gps_radius_min_m: 6_378_137.0,
            gps_radius_max_m: 42_164_000.0,
            gps_speed_max_m_s: 11_200.0,
            gps_time_tag_tolerance_s: 1.0,
        }
    }
}

/// Readings refused by the range checks, per sensor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RangeCounts {
    /// Sun-sensor readings out of range.
    pub sun: u64,
    /// Magnetometer readings out of range.
    pub mag: u64,
    /// Star-tracker quaternions not unit (or non-finite).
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
                    if raw.valid == 0 || i >= STAR_TRACKER_COUNT {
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

/// The simulator's raw hardware topics (the hardware stand-in), subscribed once at start-up.
#[derive(Debug)]
pub struct SimRawPorts {
    sun: Subscriber<RawSunSensors>,
    mag: Subscriber<RawMagnetometer>,
    star_tracker: Subscriber<RawStarTracker>,
    gps: Subscriber<RawGpsFix>,
}

impl SimRawPorts {
    /// Subscribes to the raw topics on `bus`.
    pub fn open(bus: &Bus) -> Result<SimRawPorts, AcquisitionError> {
        Ok(SimRawPorts {
            sun: bus.subscriber()?,
            mag: bus.subscriber()?,
            star_tracker: bus.subscriber()?,
            gps: bus.subscriber()?,
        })
    }

    /// The subscribers, for the run loop's wake-ups.
    pub fn wake_sources(&self) -> [&dyn WakeSource; 4] {
        [&self.sun, &self.mag, &self.star_tracker, &self.gps]
    }
}

/// Driver over [`SimRawPorts`]. Every raw sample passes an [`InputGuard`] (duplicate
/// sequence, time backwards, NaN) before it is handed on; the power rail is a raw topic too.
#[derive(Debug)]
pub struct SimBusDriver<'a> {
    ports: &'a SimRawPorts,
    power_rail: Publisher<GpsPowerRail>,
    guards: [InputGuard; 4],
}

impl<'a> SimBusDriver<'a> {
    /// A driver reading `ports` and commanding the rail through a publisher on `bus`.
    pub fn new(bus: &Bus, ports: &'a SimRawPorts) -> Result<SimBusDriver<'a>, AcquisitionError> {
        Ok(SimBusDriver {
            ports,
            power_rail: bus.publisher()?,
            guards: Default::default(),
        })
    }
}

fn drain_guarded<T: ipc_types::TopicPayload>(
    subscriber: &Subscriber<T>,
    guard: &mut InputGuard,
    t_ns: i64,
    out: &mut Vec<RawReading>,
    wrap: impl Fn(i64, T) -> RawReading,
) -> Result<(), AcquisitionError> {
    subscriber.drain(|r| match guard.check(&r.header, &r.payload) {
        Ok(()) if r.header.t_valid_ns <= t_ns => out.push(wrap(r.header.t_valid_ns, r.payload)),
        Ok(()) => tracing::debug!(t = r.header.t_valid_ns, "reading from the future kept out"),
        Err(reason) => tracing::warn!(
            service = T::TOPIC.name,
            ?reason,
            sequence = r.header.sequence,
            "raw sample rejected"
        ),
    })?;
    Ok(())
}

impl SensorDriver for SimBusDriver<'_> {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), AcquisitionError> {
        let [g_sun, g_mag, g_st, g_gps] = &mut self.guards;
        let p = self.ports;
        drain_guarded(&p.sun, g_sun, t_ns, out, RawReading::Sun)?;
        drain_guarded(&p.mag, g_mag, t_ns, out, RawReading::Mag)?;
        drain_guarded(&p.star_tracker, g_st, t_ns, out, RawReading::StarTracker)?;
        drain_guarded(&p.gps, g_gps, t_ns, out, RawReading::Gps)?;
        Ok(())
    }

    fn set_gps_power(&mut self, t_ns: i64, on: bool) -> Result<(), AcquisitionError> {
        let rail = GpsPowerRail {
            power_on: u8::from(on),
        };
        self.power_rail.send(t_ns, t_ns, &rail)?;
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        self.guards
            .iter()
            .fold(GuardCounts::default(), |acc, g| acc.plus(g.counts()))
    }
}

/// Driver replaying raw readings from a CSV file, one reading per line:
///
/// ```text
/// # t_tai_ns,kind,values...
/// 826848069184000000,sun,i0_a,...,i8_a
/// 826848069184000000,mag,bx_nT,by_nT,bz_nT
/// 826848069184000000,st,tracker_index,valid,qw,qx,qy,qz
/// 826848069184000000,gps,valid,rx_m,ry_m,rz_m,vx_m_s,vy_m_s,vz_m_s,gps_time_s
/// ```
///
/// Lines must be in time order; blank lines and lines starting with `#` are skipped. The
/// power command has no receiver to act on and is only logged.
#[derive(Debug, Clone)]
pub struct ReplayDriver {
    readings: Vec<RawReading>,
    next: usize,
}

impl ReplayDriver {
    /// Reads and parses the whole file at start-up.
    pub fn from_file(path: &Path) -> Result<ReplayDriver, AcquisitionError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| AcquisitionError::Io(format!("{}: {e}", path.display())))?;
        Self::parse(&text)
    }

    /// Parses replay text.
    pub fn parse(text: &str) -> Result<ReplayDriver, AcquisitionError> {
        let mut readings = Vec::new();
        let mut last_t = i64::MIN;
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let bad = |reason: String| AcquisitionError::Replay {
                line: n + 1,
                reason,
            };
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let t: i64 = fields[0]
                .parse()
                .map_err(|_| bad(format!("time {:?} is not an integer", fields[0])))?;
            if t < last_t {
                return Err(bad("time goes backwards".to_string()));
            }
            last_t = t;
            let kind = fields.get(1).copied().unwrap_or("");
            let values = fields.get(2..).unwrap_or(&[]);
            let numbers = |count: usize| -> Result<Vec<f64>, AcquisitionError> {
                if values.len() != count {
                    return Err(bad(format!(
                        "{kind} needs {count} values, got {}",
                        values.len()
                    )));
                }
                values
                    .iter()
                    .map(|v| {
                        v.parse::<f64>()
                            .map_err(|_| bad(format!("{v:?} is not a number")))
                    })
                    .collect()
            };
            let reading = match kind {
                "sun" => {
                    let v = numbers(9)?;
                    let mut currents_a = [0.0; 9];
                    currents_a.copy_from_slice(&v);
                    RawReading::Sun(t, RawSunSensors { currents_a })
                }
                "mag" => {
                    let v = numbers(3)?;
                    RawReading::Mag(
                        t,
                        RawMagnetometer {
                            b_body_nT: [v[0], v[1], v[2]],
                        },
                    )
                }
                "st" => {
                    let v = numbers(6)?;
                    RawReading::StarTracker(
                        t,
                        RawStarTracker {
                            tracker_index: flag(v[0])
                                .ok_or_else(|| bad("bad tracker index".into()))?,
                            valid: flag(v[1]).ok_or_else(|| bad("valid must be 0 or 1".into()))?,
                            q_body_from_eci_wxyz: [v[2], v[3], v[4], v[5]],
                        },
                    )
                }
                "gps" => {
                    let v = numbers(8)?;
                    RawReading::Gps(
                        t,
                        RawGpsFix {
                            valid: flag(v[0]).ok_or_else(|| bad("valid must be 0 or 1".into()))?,
                            r_ecef_m: [v[1], v[2], v[3]],
                            v_ecef_m_s: [v[4], v[5], v[6]],
                            gps_time_s: v[7],
                        },
                    )
                }
                other => return Err(bad(format!("unknown kind {other:?}"))),
            };
            readings.push(reading);
        }
        Ok(ReplayDriver { readings, next: 0 })
    }

    /// Readings not yet delivered.
    pub fn remaining(&self) -> usize {
        self.readings.len() - self.next
    }
}

fn flag(value: f64) -> Option<u8> {
    ((0.0..=255.0).contains(&value) && value.fract() == 0.0).then_some(value as u8)
}

fn reading_time(reading: &RawReading) -> i64 {
    match reading {
        RawReading::Sun(t, _)
        | RawReading::Mag(t, _)
        | RawReading::StarTracker(t, _)
        | RawReading::Gps(t, _) => *t,
    }
}

impl SensorDriver for ReplayDriver {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), AcquisitionError> {
        while let Some(reading) = self.readings.get(self.next) {
            if reading_time(reading) > t_ns {
                break;
            }
            out.push(*reading);
            self.next += 1;
        }
        Ok(())
    }

    fn set_gps_power(&mut self, t_ns: i64, on: bool) -> Result<(), AcquisitionError> {
        tracing::info!(
            t_ns,
            on,
            "replay: GPS power command has no receiver to act on"
        );
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        GuardCounts {
            accepted: self.next as u64,
            ..GuardCounts::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn replay_delivers_readings_up_to_the_cycle_time_in_order() {
        let text = format!(
            "# header\n{T0},mag,1,2,3\n{},sun,0,0,0,0,0,0,0,0,1e-3\n\n{},st,0,1,1,0,0,0\n",
            T0 + 1,
            T0 + 2
        );
        let mut replay = ReplayDriver::parse(&text).expect("valid replay");
        let mut out = Vec::new();
        replay.read(T0 + 1, &mut out).expect("read");
        assert_eq!(out.len(), 2);
        assert!(matches!(out[0], RawReading::Mag(t, _) if t == T0));
        assert_eq!(replay.remaining(), 1);
        out.clear();
        replay.read(T0 + 10, &mut out).expect("read");
        assert!(matches!(out[0], RawReading::StarTracker(_, st) if st.valid == 1));
    }

    #[test]
    fn replay_errors_name_the_line() {
        for (text, line) in [
            ("1,mag,1,2\n", 1),
            ("# c\n1,sun,1\n", 2),
            ("5,mag,1,2,3\n4,mag,1,2,3\n", 2),
            ("1,radar,1\n", 1),
            ("x,mag,1,2,3\n", 1),
        ] {
            match ReplayDriver::parse(text) {
                Err(AcquisitionError::Replay { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
                other => panic!("{text:?}: expected a replay error, got {other:?}"),
            }
        }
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
