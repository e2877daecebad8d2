//! The device backends of sensor acquisition, behind one trait ([`SensorDriver`]):
//! [`SimBusDriver`] reads the raw frames the simulator publishes as the hardware would (and
//! switches the simulated receiver's power rail); [`ReplayDriver`] replays raw readings from a
//! CSV file. The pure step (`acquisition::Acquisition`) knows neither.

use crate::error::AcquisitionServiceError as Error;
use bus::{Bus, DeviceCounts, GuardCounts, InputGuard, Publisher, Subscriber, WakeSource};
use ipc_types::{
    GpsPowerRail, RawGpsFix, RawMagnetometer, RawReading, RawStarTracker, RawSunSensors, Stage,
    StepDone,
};
use std::path::Path;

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

/// Driver over [`SimRawPorts`]. Every raw sample passes an [`InputGuard`] (duplicate
/// sequence, time too far ahead or backwards, NaN) before it is handed on.
///
/// In lockstep a reading latched after the cycle's time (a simulator that ran ahead during a
/// stall of acquisition) is left out of the cycle and logged (docs/limitations.md). Under
/// flight timing (`flight`) the emulator's time tags are its world's, not the OBC's: they are
/// checked against the emulator's own step time (its markers, the device clock), and every
/// reading that arrived by the cycle's deadline belongs to the cycle and is tagged with the
/// cycle's OBC time, as a driver reading a real device's register would tag it. The power
/// rail is a raw topic too.
#[derive(Debug)]
pub struct SimBusDriver<'a> {
    ports: &'a SimRawPorts,
    power_rail: Publisher<GpsPowerRail>,
    guards: [InputGuard; 4],
    flight: bool,
    emulator_t_ns: i64,
}

impl<'a> SimBusDriver<'a> {
    /// A driver reading `ports` and commanding the rail through a publisher on `bus`; `flight`:
    /// under acquisition's flight schedule.
    pub fn new(bus: &Bus, ports: &'a SimRawPorts, flight: bool) -> Result<SimBusDriver<'a>, Error> {
        Ok(SimBusDriver {
            ports,
            power_rail: bus.publisher()?,
            guards: Default::default(),
            flight,
            emulator_t_ns: i64::MIN,
        })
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

impl SensorDriver for SimBusDriver<'_> {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        let p = self.ports;
        let mut emulator_t = self.emulator_t_ns;
        p.emulator_steps.drain(|m| {
            if m.payload.stage == Stage::Sim.code() {
                emulator_t = emulator_t.max(m.payload.t_ns);
            }
        })?;
        self.emulator_t_ns = emulator_t;
        let times = if self.flight {
            // Before the emulator's first marker, the OBC's own time stands in for its clock.
            let device_t = if emulator_t == i64::MIN {
                t_ns
            } else {
                emulator_t
            };
            (t_ns, device_t, Some(t_ns))
        } else {
            (t_ns, t_ns, None)
        };
        let [g_sun, g_mag, g_st, g_gps] = &mut self.guards;
        drain_guarded(&p.sun, g_sun, times, out, RawReading::Sun)?;
        drain_guarded(&p.mag, g_mag, times, out, RawReading::Mag)?;
        drain_guarded(&p.star_tracker, g_st, times, out, RawReading::StarTracker)?;
        drain_guarded(&p.gps, g_gps, times, out, RawReading::Gps)?;
        Ok(())
    }

    fn set_gps_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error> {
        let rail = GpsPowerRail {
            power_on: u8::from(on),
        };
        // Under flight timing the rail is a line of the emulated hardware: its command is
        // stamped with the device clock (the emulator's step time), which the emulator checks
        // it against, not with the OBC's time (which may be off until GPS sets it).
        // Before the emulator's first step there is no device clock, and no device to command.
        let t = match (self.flight, self.emulator_t_ns) {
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
    pub fn from_file(path: &Path) -> Result<ReplayDriver, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
        Self::parse(&text)
    }

    /// Parses replay text.
    pub fn parse(text: &str) -> Result<ReplayDriver, Error> {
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
        Ok(ReplayDriver { readings, next: 0 })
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

impl SensorDriver for ReplayDriver {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        while let Some(reading) = self.readings.get(self.next) {
            if reading.t_valid_ns() > t_ns {
                break;
            }
            out.push(*reading);
            self.next += 1;
        }
        Ok(())
    }

    fn set_gps_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error> {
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

    const T0: i64 = 826_848_069_184_000_000; // 2026-03-15 (about), TAI ns since J2000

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
                Err(Error::Replay { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
                other => panic!("{text:?}: expected a replay error, got {other:?}"),
            }
        }
    }
}
