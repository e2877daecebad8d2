//! The device layer of sensor acquisition: one trait per device kind ([`GpsReceiver`],
//! [`Magnetometer`], [`SunSensors`], [`StarTrackers`]) and [`DeviceSet`], one device of each
//! kind behind the acquisition step's [`SensorDriver`].
//!
//! Each backend gives the four devices: `emulated` (the device emulator's raw topics,
//! `devices.rs`), `replay` (a recorded file, `devices.rs`), `linux` (serial lines, IIO, GPIO,
//! `linux.rs`). A backend's constructor returns the whole set ([`DeviceSet::emulated`],
//! [`DeviceSet::replay`], [`DeviceSet::linux`]); the set's fields are its devices, so that a
//! bench can mix backends per device (a real magnetometer beside emulated trackers, say).
//!
//! The set reads its devices in a fixed order, its backend's ([`EMULATED_ORDER`] for the
//! emulated and replay sets, [`LINUX_ORDER`] for the `linux` set: the orders of the drivers
//! before the split), and the readings land in `out` in that order (the replay devices share
//! one cursor and keep the file's order). A device never blocks: it hands on what is latched
//! for the cycle at OBC time `t_ns` and returns. Its counts are its own input checks
//! ([`GuardCounts`]: bus checks, and the readings handed on) and device checks
//! ([`DeviceCounts`]: garbled or frozen data, I/O faults); the set reports their sums.

use crate::devices::{EmulatorClock, SensorDriver};
use crate::error::AcquisitionServiceError as Error;
use bus::{DeviceCounts, GuardCounts};
use ipc_types::RawReading;
use std::fmt::Debug;

/// The GPS receiver: its fixes and its power rail.
pub trait GpsReceiver: Debug {
    /// Appends the fixes latched for the cycle at `t_ns` to `out`, oldest first.
    ///
    /// # Errors
    /// The bus failed (a backend over iceoryx2).
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error>;
    /// Switches the receiver's power rail.
    ///
    /// # Errors
    /// The bus failed (a backend over iceoryx2).
    fn set_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error>;
    /// Counters of the device's input checks.
    fn input_counts(&self) -> GuardCounts {
        GuardCounts::default()
    }
    /// Counters of the device's own checks.
    fn device_counts(&self) -> DeviceCounts {
        DeviceCounts::default()
    }
}

/// Declares a sensor trait: readings into `out`, and the device's counts.
macro_rules! sensor_trait {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        pub trait $name: Debug {
            /// Appends the readings latched for the cycle at `t_ns` to `out`, oldest first.
            ///
            /// # Errors
            /// The bus failed (a backend over iceoryx2).
            fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error>;
            /// Counters of the device's input checks.
            fn input_counts(&self) -> GuardCounts {
                GuardCounts::default()
            }
            /// Counters of the device's own checks.
            fn device_counts(&self) -> DeviceCounts {
                DeviceCounts::default()
            }
        }
    };
}

sensor_trait!(
    /// The three-axis magnetometer.
    Magnetometer
);
sensor_trait!(
    /// The sun sensors (one ADC).
    SunSensors
);
sensor_trait!(
    /// The star trackers (both).
    StarTrackers
);

/// A device kind, for a set's read order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceKind {
    /// [`SunSensors`].
    Sun,
    /// [`Magnetometer`].
    Mag,
    /// [`StarTrackers`].
    StarTrackers,
    /// [`GpsReceiver`].
    Gps,
}

/// The order the emulated and replay sets read their devices in (the emulated backend's
/// readings come in this order; lockstep's bit-identity with `aods sim` rests on it).
pub const EMULATED_ORDER: [DeviceKind; 4] = [
    DeviceKind::Sun,
    DeviceKind::Mag,
    DeviceKind::StarTrackers,
    DeviceKind::Gps,
];

/// The order the `linux` set reads its devices in: the serial lines first, then the IIO files.
pub const LINUX_ORDER: [DeviceKind; 4] = [
    DeviceKind::Gps,
    DeviceKind::StarTrackers,
    DeviceKind::Mag,
    DeviceKind::Sun,
];

/// A device that is not there: reads nothing, switches nothing, counts nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoDevice;

impl GpsReceiver for NoDevice {
    fn read(&mut self, _t_ns: i64, _out: &mut Vec<RawReading>) -> Result<(), Error> {
        Ok(())
    }
    fn set_power(&mut self, _t_ns: i64, _on: bool) -> Result<(), Error> {
        Ok(())
    }
}

impl Magnetometer for NoDevice {
    fn read(&mut self, _t_ns: i64, _out: &mut Vec<RawReading>) -> Result<(), Error> {
        Ok(())
    }
}

impl SunSensors for NoDevice {
    fn read(&mut self, _t_ns: i64, _out: &mut Vec<RawReading>) -> Result<(), Error> {
        Ok(())
    }
}

impl StarTrackers for NoDevice {
    fn read(&mut self, _t_ns: i64, _out: &mut Vec<RawReading>) -> Result<(), Error> {
        Ok(())
    }
}

/// One device of each kind, read in `order` at every cycle.
#[derive(Debug)]
pub struct DeviceSet<'a> {
    /// The sun sensors.
    pub sun: Box<dyn SunSensors + 'a>,
    /// The magnetometer.
    pub mag: Box<dyn Magnetometer + 'a>,
    /// The star trackers.
    pub star_trackers: Box<dyn StarTrackers + 'a>,
    /// The GPS receiver.
    pub gps: Box<dyn GpsReceiver + 'a>,
    /// The order the devices are read in, and their readings appended to `out`.
    pub order: [DeviceKind; 4],
    /// The emulator's step markers, drained once per cycle before the devices are read (the
    /// device clock of the emulated devices); `None` without emulated devices.
    pub emulator_clock: Option<EmulatorClock<'a>>,
}

impl SensorDriver for DeviceSet<'_> {
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        if let Some(clock) = &self.emulator_clock {
            clock.update()?;
        }
        for kind in self.order {
            match kind {
                DeviceKind::Sun => self.sun.read(t_ns, out)?,
                DeviceKind::Mag => self.mag.read(t_ns, out)?,
                DeviceKind::StarTrackers => self.star_trackers.read(t_ns, out)?,
                DeviceKind::Gps => self.gps.read(t_ns, out)?,
            }
        }
        Ok(())
    }

    fn set_gps_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error> {
        self.gps.set_power(t_ns, on)
    }

    fn input_counts(&self) -> GuardCounts {
        self.sun
            .input_counts()
            .plus(self.mag.input_counts())
            .plus(self.star_trackers.input_counts())
            .plus(self.gps.input_counts())
    }

    fn device_counts(&self) -> DeviceCounts {
        self.sun
            .device_counts()
            .plus(self.mag.device_counts())
            .plus(self.star_trackers.device_counts())
            .plus(self.gps.device_counts())
    }
}
