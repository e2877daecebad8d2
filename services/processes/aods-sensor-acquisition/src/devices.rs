//! The `emulated` and `replay` backends of sensor acquisition's device layer
//! (`device_layer.rs`), and [`SensorDriver`], the hardware interface the acquisition step's
//! shell reads (implemented by [`DeviceSet`]).
//!
//! - `emulated` ([`DeviceSet::emulated`]): one device per raw topic the simulator publishes as
//!   the hardware would ([`EmulatedSun`], [`EmulatedMag`], [`EmulatedStarTrackers`],
//!   [`EmulatedGps`], which also switches the simulated receiver's power rail), sharing the
//!   device clock of the emulator's step markers ([`EmulatorClock`]);
//! - `replay` ([`DeviceSet::replay`]): raw readings from a CSV file ([`ReplayFile`]), one
//!   [`ReplayDevice`] per kind on the file's shared cursor.
//!
//! The pure step (`acquisition::Acquisition`) knows neither.

use crate::device_layer::{
    DeviceKind, DeviceSet, EMULATED_ORDER, GpsReceiver, Magnetometer, StarTrackers, SunSensors,
};
use crate::error::AcquisitionServiceError as Error;
use bus::{Bus, DeviceCounts, GuardCounts, InputGuard, Publisher, Subscriber, WakeSource};
use ipc_types::{
    GpsPowerRail, RawGpsFix, RawMagnetometer, RawReading, RawStarTracker, RawSunSensors, Stage,
    StepDone,
};
use std::cell::{Cell, RefCell};
use std::path::Path;
use std::rc::Rc;

/// The hardware interface of acquisition.
pub trait SensorDriver {
    /// Appends to `out` every reading latched up to and including `t_ns`, oldest first.
    ///
    /// # Errors
    /// The bus failed (a backend over iceoryx2).
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error>;
    /// Switches the GPS receiver's power rail.
    ///
    /// # Errors
    /// The bus failed (a backend over iceoryx2).
    fn set_gps_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error>;
    /// Counters of the driver's own input checks (bus drivers: duplicates, time, NaN).
    fn input_counts(&self) -> GuardCounts;
    /// Counters of the device layer's own checks (real devices: garbled or frozen data, I/O
    /// faults); none for a bus or replay driver.
    fn device_counts(&self) -> DeviceCounts {
        DeviceCounts::default()
    }
}

/// The simulator's raw hardware topics (the hardware stand-in), subscribed once at start-up.
#[derive(Debug)]
pub struct SimRawPorts {
    sun: Subscriber<RawSunSensors>,
    mag: Subscriber<RawMagnetometer>,
    star_tracker: Subscriber<RawStarTracker>,
    gps: Subscriber<RawGpsFix>,
    /// The emulator's step markers: its world time, the time the raw samples' tags are
    /// checked against under flight timing.
    emulator_steps: Subscriber<StepDone>,
}

impl SimRawPorts {
    /// Subscribes to the raw topics on `bus`.
    pub fn open(bus: &Bus) -> Result<SimRawPorts, Error> {
        Ok(SimRawPorts {
            sun: bus.subscriber()?,
            mag: bus.subscriber()?,
            star_tracker: bus.subscriber()?,
            gps: bus.subscriber()?,
            emulator_steps: bus.subscriber()?,
        })
    }

    /// The subscribers, for the run loop's wake-ups.
    pub fn wake_sources(&self) -> [&dyn WakeSource; 4] {
        [&self.sun, &self.mag, &self.star_tracker, &self.gps]
    }
}

/// Drains `subscriber` through `guard` (samples checked against `check_ns`) into `out`: in
/// lockstep (`tag_ns` = `None`) the readings up to `t_ns` with their own time, under flight
/// timing every reading, tagged `tag_ns`.
fn drain_guarded<T: ipc_types::TopicPayload>(
    subscriber: &Subscriber<T>,
    guard: &mut InputGuard,
    (t_ns, check_ns, tag_ns): (i64, i64, Option<i64>),
    out: &mut Vec<RawReading>,
    wrap: impl Fn(i64, T) -> RawReading,
) -> Result<(), Error> {
    subscriber.drain_checked(guard, check_ns, |r, verdict| match (verdict, tag_ns) {
        (Ok(()), Some(tag)) => out.push(wrap(tag, r.payload)),
        (Ok(()), None) if r.header.t_valid_ns <= t_ns => {
            out.push(wrap(r.header.t_valid_ns, r.payload));
        }
        (Ok(()), None) => tracing::debug!(
            t = r.header.t_valid_ns,
            "reading from a later cycle left out"
        ),
        (Err(reason), _) => tracing::warn!(
            service = T::TOPIC.name,
            ?reason,
            sequence = r.header.sequence,
            "raw sample rejected"
        ),
    })?;
    Ok(())
}

/// The device clock of the emulated devices: the emulator's latest step time (`i64::MIN`
/// before its first marker), shared by the devices of one set; `flight`: under acquisition's
/// flight schedule.
#[derive(Debug, Clone)]
pub struct EmulatedTiming {
    flight: bool,
    emulator_t_ns: Rc<Cell<i64>>,
}

impl EmulatedTiming {
    /// The times a raw sample of the cycle at `t_ns` is read with: the cycle's time, the time
    /// its tag is checked against, the tag it is given (`None`: its own).
    fn times(&self, t_ns: i64) -> (i64, i64, Option<i64>) {
        if self.flight {
            // Before the emulator's first marker, the OBC's own time stands in for its clock.
            let device_t = match self.emulator_t_ns.get() {
                i64::MIN => t_ns,
                emulator_t => emulator_t,
            };
            (t_ns, device_t, Some(t_ns))
        } else {
            (t_ns, t_ns, None)
        }
    }
}

/// The emulator's step markers, drained once per cycle (by [`DeviceSet`], before its devices
/// are read) into the device clock of the emulated devices.
#[derive(Debug)]
pub struct EmulatorClock<'a> {
    steps: &'a Subscriber<StepDone>,
    emulator_t_ns: Rc<Cell<i64>>,
}

impl EmulatorClock<'_> {
    /// Takes the markers that arrived since the last cycle.
    ///
    /// # Errors
    /// The bus failed.
    pub fn update(&self) -> Result<(), Error> {
        let mut emulator_t = self.emulator_t_ns.get();
        self.steps.drain(|m| {
            if m.payload.stage == Stage::Sim.code() {
                emulator_t = emulator_t.max(m.payload.t_ns);
            }
        })?;
        self.emulator_t_ns.set(emulator_t);
        Ok(())
    }
}

/// One emulated device: a raw topic of [`SimRawPorts`] and its [`InputGuard`]. Every raw
/// sample passes the guard (duplicate sequence, time too far ahead or backwards, NaN) before
/// it is handed on.
///
/// In lockstep a reading latched after the cycle's time (a simulator that ran ahead during a
/// stall of acquisition) is left out of the cycle and logged (docs/limitations.md). Under
/// flight timing the emulator's time tags are its world's, not the OBC's: they are checked
/// against the emulator's own step time (its markers, the device clock), and every reading
/// that arrived by the cycle's deadline belongs to the cycle and is tagged with the cycle's
/// OBC time, as a driver reading a real device's register would tag it.
#[derive(Debug)]
pub struct EmulatedTopic<'a, T: ipc_types::TopicPayload> {
    subscriber: &'a Subscriber<T>,
    guard: InputGuard,
    timing: EmulatedTiming,
}

impl<'a, T: ipc_types::TopicPayload> EmulatedTopic<'a, T> {
    fn new(subscriber: &'a Subscriber<T>, timing: &EmulatedTiming) -> EmulatedTopic<'a, T> {
        EmulatedTopic {
            subscriber,
            guard: InputGuard::new(),
            timing: timing.clone(),
        }
    }

    fn drain(
        &mut self,
        t_ns: i64,
        out: &mut Vec<RawReading>,
        wrap: impl Fn(i64, T) -> RawReading,
    ) -> Result<(), Error> {
        let times = self.timing.times(t_ns);
        drain_guarded(self.subscriber, &mut self.guard, times, out, wrap)
    }
}

/// The emulated sun sensors.
pub type EmulatedSun<'a> = EmulatedTopic<'a, RawSunSensors>;
/// The emulated magnetometer.
pub type EmulatedMag<'a> = EmulatedTopic<'a, RawMagnetometer>;
/// The emulated star trackers.
pub type EmulatedStarTrackers<'a> = EmulatedTopic<'a, RawStarTracker>;

impl SunSensors for EmulatedSun<'_> {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.drain(t_ns, out, RawReading::Sun)
    }
    fn input_counts(&self) -> GuardCounts {
        self.guard.counts()
    }
}

impl Magnetometer for EmulatedMag<'_> {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.drain(t_ns, out, RawReading::Mag)
    }
    fn input_counts(&self) -> GuardCounts {
        self.guard.counts()
    }
}

impl StarTrackers for EmulatedStarTrackers<'_> {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.drain(t_ns, out, RawReading::StarTracker)
    }
    fn input_counts(&self) -> GuardCounts {
        self.guard.counts()
    }
}

/// The emulated GPS receiver: its raw fixes, and its power rail (a raw topic too).
#[derive(Debug)]
pub struct EmulatedGps<'a> {
    fixes: EmulatedTopic<'a, RawGpsFix>,
    power_rail: Publisher<GpsPowerRail>,
}

impl GpsReceiver for EmulatedGps<'_> {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.fixes.drain(t_ns, out, RawReading::Gps)
    }

    fn set_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error> {
        let rail = GpsPowerRail {
            power_on: u8::from(on),
        };
        // Under flight timing the rail is a line of the emulated hardware: its command is
        // stamped with the device clock (the emulator's step time), which the emulator checks
        // it against, not with the OBC's time (which may be off until GPS sets it).
        // Before the emulator's first step there is no device clock, and no device to command.
        let timing = &self.fixes.timing;
        let t = match (timing.flight, timing.emulator_t_ns.get()) {
            (false, _) => t_ns,
            (true, i64::MIN) => {
                tracing::debug!(on, "no device emulator heard yet: rail command not sent");
                return Ok(());
            }
            (true, device_t) => device_t,
        };
        self.power_rail.send(t, t, &rail)?;
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        self.fixes.guard.counts()
    }
}

impl<'a> DeviceSet<'a> {
    /// The `emulated` backend: the devices over `ports`, the rail commanded through a
    /// publisher on `bus`; `flight`: under acquisition's flight schedule. Read in
    /// [`EMULATED_ORDER`].
    ///
    /// # Errors
    /// The bus failed.
    pub fn emulated(
        bus: &Bus,
        ports: &'a SimRawPorts,
        flight: bool,
    ) -> Result<DeviceSet<'a>, Error> {
        let emulator_t_ns = Rc::new(Cell::new(i64::MIN));
        let timing = EmulatedTiming {
            flight,
            emulator_t_ns: Rc::clone(&emulator_t_ns),
        };
        Ok(DeviceSet {
            sun: Box::new(EmulatedSun::new(&ports.sun, &timing)),
            mag: Box::new(EmulatedMag::new(&ports.mag, &timing)),
            star_trackers: Box::new(EmulatedStarTrackers::new(&ports.star_tracker, &timing)),
            gps: Box::new(EmulatedGps {
                fixes: EmulatedTopic::new(&ports.gps, &timing),
                power_rail: bus.publisher()?,
            }),
            order: EMULATED_ORDER,
            emulator_clock: Some(EmulatorClock {
                steps: &ports.emulator_steps,
                emulator_t_ns,
            }),
        })
    }
}

/// A replay file: raw readings, one per line, parsed whole at start-up:
///
/// ```text
/// # t_tai_ns,kind,values...
/// 826848069184000000,sun,i0_a,...,i8_a
/// 826848069184000000,mag,bx_nT,by_nT,bz_nT
/// 826848069184000000,st,tracker_index,valid,qw,qx,qy,qz
/// 826848069184000000,gps,valid,rx_m,ry_m,rz_m,vx_m_s,vy_m_s,vz_m_s,gps_time_s
/// ```
///
/// Lines must be in time order; blank lines and lines starting with `#` are skipped.
///
/// Its devices ([`ReplayDevice`], one per kind) share one cursor: the first of them read in a
/// cycle delivers every reading of the file's devices up to the cycle's time, in the file's
/// order, and the others find them delivered (so the readings keep the file's order across
/// kinds). Readings of a kind with no device on the file are passed over.
#[derive(Debug, Clone)]
pub struct ReplayFile {
    readings: Vec<RawReading>,
    next: usize,
    /// Per [`DeviceKind`]: whether a device replays it, and its readings delivered.
    replayed: [bool; 4],
    delivered: [u64; 4],
}

/// The first bytes of an MCAP file (a bus recording) rather than a CSV replay file.
const MCAP_MAGIC: &[u8] = b"\x89MCAP";

/// The kind of device a reading comes from.
fn kind_of(reading: &RawReading) -> DeviceKind {
    match reading {
        RawReading::Sun(..) => DeviceKind::Sun,
        RawReading::Mag(..) => DeviceKind::Mag,
        RawReading::StarTracker(..) => DeviceKind::StarTrackers,
        RawReading::Gps(..) => DeviceKind::Gps,
    }
}

impl ReplayFile {
    /// Reads and parses the whole file at start-up.
    ///
    /// # Errors
    /// The file cannot be read ([`Error::Io`]) or a line is invalid ([`Error::Replay`]).
    pub fn from_file(path: &Path) -> Result<ReplayFile, Error> {
        let bytes =
            std::fs::read(path).map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
        if bytes.starts_with(MCAP_MAGIC) {
            return Self::from_recording(path);
        }
        let text = String::from_utf8(bytes)
            .map_err(|e| Error::Io(format!("{}: not text: {e}", path.display())))?;
        Self::parse(&text)
    }

    /// The raw device readings of a bus recording (`aods run --record FILE`, or the
    /// simulator's own `--record`), in time order: what the devices delivered in that run,
    /// replayed with no simulator. A damaged recording is replayed up to its damage (logged).
    ///
    /// # Errors
    /// The file is no readable recording ([`Error::Io`]).
    pub fn from_recording(path: &Path) -> Result<ReplayFile, Error> {
        let recording = recording::Recording::read(path)
            .map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
        if let Some(damage) = &recording.damage {
            tracing::warn!(%damage, "recording damaged: replaying what precedes the damage");
        }
        let (mut readings, undecodable) = recording.raw_readings();
        if undecodable > 0 {
            tracing::warn!(undecodable, "recorded readings of a wrong length left out");
        }
        // Stable: the readings of one time keep their device order.
        readings.sort_by_key(RawReading::t_valid_ns);
        tracing::info!(readings = readings.len(), file = %path.display(), "replaying a recording");
        Ok(ReplayFile {
            readings,
            next: 0,
            replayed: [false; 4],
            delivered: [0; 4],
        })
    }

    /// Parses replay text.
    ///
    /// # Errors
    /// A line is invalid ([`Error::Replay`], naming it).
    pub fn parse(text: &str) -> Result<ReplayFile, Error> {
        let mut readings = Vec::new();
        let mut last_t = i64::MIN;
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let bad = |reason: String| Error::Replay {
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
            let numbers = |count: usize| -> Result<Vec<f64>, Error> {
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
        Ok(ReplayFile {
            readings,
            next: 0,
            replayed: [false; 4],
            delivered: [0; 4],
        })
    }

    /// Delivers into `out` the readings up to `t_ns` not yet delivered, in the file's order.
    fn deliver(&mut self, t_ns: i64, out: &mut Vec<RawReading>) {
        while let Some(reading) = self.readings.get(self.next) {
            if reading.t_valid_ns() > t_ns {
                break;
            }
            let kind = kind_of(reading) as usize;
            if self.replayed[kind] {
                out.push(*reading);
                self.delivered[kind] += 1;
            }
            self.next += 1;
        }
    }

    /// Readings not yet delivered.
    #[cfg(test)]
    pub fn remaining(&self) -> usize {
        self.readings.len() - self.next
    }
}

fn flag(value: f64) -> Option<u8> {
    ((0.0..=255.0).contains(&value) && value.fract() == 0.0).then_some(value as u8)
}

/// The device of one kind of a [`ReplayFile`]. The GPS power command has no receiver to act
/// on and is only logged.
#[derive(Debug, Clone)]
pub struct ReplayDevice {
    file: Rc<RefCell<ReplayFile>>,
    kind: DeviceKind,
}

impl ReplayDevice {
    /// The device of `kind` on `file`.
    pub fn new(file: &Rc<RefCell<ReplayFile>>, kind: DeviceKind) -> ReplayDevice {
        file.borrow_mut().replayed[kind as usize] = true;
        ReplayDevice {
            file: Rc::clone(file),
            kind,
        }
    }

    fn deliver(&self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.file.borrow_mut().deliver(t_ns, out);
        Ok(())
    }

    /// Its readings handed on.
    fn counts(&self) -> GuardCounts {
        GuardCounts {
            accepted: self.file.borrow().delivered[self.kind as usize],
            ..GuardCounts::default()
        }
    }
}

impl SunSensors for ReplayDevice {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.deliver(t_ns, out)
    }
    fn input_counts(&self) -> GuardCounts {
        self.counts()
    }
}

impl Magnetometer for ReplayDevice {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.deliver(t_ns, out)
    }
    fn input_counts(&self) -> GuardCounts {
        self.counts()
    }
}

impl StarTrackers for ReplayDevice {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.deliver(t_ns, out)
    }
    fn input_counts(&self) -> GuardCounts {
        self.counts()
    }
}

impl GpsReceiver for ReplayDevice {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        self.deliver(t_ns, out)
    }

    fn set_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error> {
        tracing::info!(
            t_ns,
            on,
            "replay: GPS power command has no receiver to act on"
        );
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        self.counts()
    }
}

impl DeviceSet<'static> {
    /// The `replay` backend: every device from the file at `path`.
    ///
    /// # Errors
    /// As [`ReplayFile::from_file`].
    pub fn replay(path: &Path) -> Result<DeviceSet<'static>, Error> {
        Ok(Self::replay_of(ReplayFile::from_file(path)?))
    }

    /// Every device from `file`.
    pub fn replay_of(file: ReplayFile) -> DeviceSet<'static> {
        let file = Rc::new(RefCell::new(file));
        DeviceSet {
            sun: Box::new(ReplayDevice::new(&file, DeviceKind::Sun)),
            mag: Box::new(ReplayDevice::new(&file, DeviceKind::Mag)),
            star_trackers: Box::new(ReplayDevice::new(&file, DeviceKind::StarTrackers)),
            gps: Box::new(ReplayDevice::new(&file, DeviceKind::Gps)),
            order: EMULATED_ORDER,
            emulator_clock: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T0: i64 = 826_848_069_184_000_000; // 2026-03-15 (about), TAI ns since J2000

    #[test]
    fn replay_delivers_readings_up_to_the_cycle_time_in_order() {
        let text = format!(
            "# header\n{T0},mag,1,2,3\n{},sun,0,0,0,0,0,0,0,0,1e-3\n\n{},st,0,1,1,0,0,0\n",
            T0 + 1,
            T0 + 2
        );
        let file = ReplayFile::parse(&text).expect("valid replay");
        assert_eq!(file.remaining(), 3);
        let mut replay = DeviceSet::replay_of(file);
        let mut out = Vec::new();
        replay.read(T0 + 1, &mut out).expect("read");
        // In the file's order across kinds (the set reads its sun sensors first).
        assert_eq!(out.len(), 2);
        assert!(matches!(out[0], RawReading::Mag(t, _) if t == T0));
        assert!(matches!(out[1], RawReading::Sun(t, _) if t == T0 + 1));
        assert_eq!(replay.input_counts().accepted, 2);
        out.clear();
        replay.read(T0 + 10, &mut out).expect("read");
        assert_eq!(out.len(), 1);
        assert!(matches!(out[0], RawReading::StarTracker(_, st) if st.valid == 1));
        assert_eq!(replay.input_counts().accepted, 3);
        assert_eq!(replay.star_trackers.input_counts().accepted, 1);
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
            match ReplayFile::parse(text) {
                Err(Error::Replay { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
                other => panic!("{text:?}: expected a replay error, got {other:?}"),
            }
        }
    }
}
