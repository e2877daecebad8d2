//! The `linux` device backend ([`DeviceSet::linux`]: [`LinuxGps`], [`LinuxStarTrackers`],
//! [`LinuxMagnetometer`], [`LinuxSunSensors`]): the real Linux interfaces of the devices
//! (docs/devices.md), with the scenario's `[devices]` section for their paths.
//!
//! - the GPS receiver and the star trackers on serial lines (termios raw mode through
//!   `serialport`), read without blocking at every cycle; a sentence or frame that arrives in
//!   pieces is assembled across cycles (`device_codecs::NmeaStream`, `TrackerStream`);
//! - the magnetometer and the sun-sensor ADC through IIO sysfs files, read at each sensor's
//!   period from the scenario (on the grid `epoch + k * period`);
//! - the GPS power rail through the GPIO character device (v2 uAPI, `gpiocdev`) or the
//!   file-backed stand-in.
//!
//! Every reading is tagged with the cycle's OBC time `t_ns`, as a driver reading a device's
//! register tags it (a fix keeps its own GPS time tag, which acquisition checks against
//! `t_ns`). Nothing here blocks or fails the service: bad data is refused and counted in
//! [`bus::DeviceCounts::rejected`] (garbage, truncated or checksum-failed sentences and frames,
//! unreadable values, raw counts outside the ADC's range, EAGAIN from a sysfs file, a partial
//! sentence or frame lost when its line ends), a value
//! standing too long in `frozen`, and a device that is missing or goes away (ENOENT, EOF, EIO)
//! once in `errors` per loss, then tried again every `retry_interval_s`. Each device logs at
//! most one warning per second of OBC time, with the count of those it held back.

use crate::device_layer::{
    DeviceSet, GpsReceiver, LINUX_ORDER, Magnetometer, NoDevice, StarTrackers, SunSensors,
};
use crate::error::AcquisitionServiceError as Error;
use bus::{DeviceCounts, GuardCounts};
use device_codecs::{
    AdcRange, FreezeWatch, NmeaStream, Sentence, TrackerStream, iio, rail::rail_text,
};
use ipc_types::{RawReading, RawStarTracker, STAR_TRACKER_COUNT, SUN_SENSOR_COUNT};
use mission::{DevicesConfig, Scenario};
use serialport::{ClearBuffer, SerialPort, TTYPort};
use std::io::{ErrorKind, Read};
use std::path::{Path, PathBuf};
use std::time::Duration;

const NS_PER_S: f64 = 1e9;
/// Bytes read from a serial line per read call.
const READ_CHUNK: usize = 1024;
/// Read calls per line and cycle: at most 16 KiB a cycle, far above either device's rate.
const READS_PER_CYCLE: usize = 16;

#[cfg(test)]
mod tests;

/// Logs at most one warning per second of OBC time for one device, with the number it held
/// back since the last.
#[derive(Debug, Clone, Copy)]
struct LogGate {
    device: &'static str,
    next_ns: i64,
    held_back: u64,
}

impl LogGate {
    fn new(device: &'static str) -> LogGate {
        LogGate {
            device,
            next_ns: i64::MIN,
            held_back: 0,
        }
    }

    fn warn(&mut self, t_ns: i64, what: &dyn std::fmt::Display) {
        if t_ns < self.next_ns {
            self.held_back += 1;
            return;
        }
        tracing::warn!(device = self.device, held_back = self.held_back, "{what}");
        self.next_ns = t_ns.saturating_add(NS_PER_S as i64);
        self.held_back = 0;
    }
}

/// A device that can go away: whether it is up, and when to try it again.
#[derive(Debug, Clone, Copy)]
struct Presence {
    up: bool,
    next_try_ns: i64,
    retry_ns: i64,
}

impl Presence {
    fn new(retry_s: f64) -> Presence {
        Presence {
            up: true,
            next_try_ns: i64::MIN,
            retry_ns: (retry_s * NS_PER_S).round() as i64,
        }
    }

    /// Whether to try the device at `t_ns`: always while up, at the retry rate while down.
    fn may_try(&self, t_ns: i64) -> bool {
        self.up || t_ns >= self.next_try_ns
    }

    /// The device failed at `t_ns`: counts the loss once (not each failed retry).
    fn lost(&mut self, t_ns: i64, counts: &mut DeviceCounts, log: &mut LogGate, why: &str) {
        if self.up {
            counts.errors += 1;
            log.warn(t_ns, &format_args!("device lost: {why}"));
        } else {
            log.warn(t_ns, &format_args!("device still missing: {why}"));
        }
        self.up = false;
        self.next_try_ns = t_ns.saturating_add(self.retry_ns);
    }

    /// The device worked at `t_ns`.
    fn found(&mut self, log: &LogGate) {
        if !self.up {
            tracing::info!(device = log.device, "device back");
        }
        self.up = true;
    }
}

/// One serial line: its path, and the open port while it is there.
#[derive(Debug)]
struct SerialLine {
    path: PathBuf,
    baud: u32,
    port: Option<TTYPort>,
    presence: Presence,
    log: LogGate,
}

impl SerialLine {
    /// Opens the line if it is there (a missing one counts one error and is retried).
    fn open(
        device: &'static str,
        path: &Path,
        baud: u32,
        retry_s: f64,
        counts: &mut DeviceCounts,
    ) -> SerialLine {
        let mut line = SerialLine {
            path: path.to_path_buf(),
            baud,
            port: None,
            presence: Presence::new(retry_s),
            log: LogGate::new(device),
        };
        line.connect(i64::MIN, counts);
        line
    }

    /// Opens the tty in raw mode, exclusively, with reads that never wait, and discards what
    /// was queued before (stale data from before this driver). `true` when it is open.
    fn connect(&mut self, t_ns: i64, counts: &mut DeviceCounts) -> bool {
        let opened = serialport::new(self.path.to_string_lossy(), self.baud)
            .timeout(Duration::ZERO)
            .open_native()
            .and_then(|port| port.clear(ClearBuffer::Input).map(|()| port));
        match opened {
            Ok(port) => {
                self.port = Some(port);
                self.presence.found(&self.log);
                tracing::info!(device = self.log.device, path = %self.path.display(), "serial line open");
                true
            }
            Err(e) => {
                let why = format!("{}: {e}", self.path.display());
                self.presence.lost(t_ns, counts, &mut self.log, &why);
                false
            }
        }
    }

    /// Reads what the line holds now, handing each chunk to `on_bytes`; `true` when the line
    /// ended or failed in this call (the caller forgets its partial sentence or frame).
    fn poll(
        &mut self,
        t_ns: i64,
        counts: &mut DeviceCounts,
        mut on_bytes: impl FnMut(&[u8]),
    ) -> bool {
        if self.port.is_none() && !(self.presence.may_try(t_ns) && self.connect(t_ns, counts)) {
            return false;
        }
        let mut buf = [0u8; READ_CHUNK];
        for _ in 0..READS_PER_CYCLE {
            let Some(port) = self.port.as_mut() else {
                return false;
            };
            match port.read(&mut buf) {
                Ok(0) => return self.ended(t_ns, counts, "end of file"),
                Ok(n) => on_bytes(&buf[..n]),
                // No data now (EAGAIN, or poll's zero timeout), or a signal: next cycle.
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    return false;
                }
                Err(e) => return self.ended(t_ns, counts, &e.to_string()),
            }
        }
        false
    }

    fn ended(&mut self, t_ns: i64, counts: &mut DeviceCounts, why: &str) -> bool {
        self.port = None;
        self.presence.lost(t_ns, counts, &mut self.log, why);
        true
    }
}

/// The grid `epoch + k * period` on which a sampled device is read.
#[derive(Debug, Clone, Copy)]
struct Schedule {
    epoch_ns: i64,
    period_ns: i64,
    next_ns: i64,
}

impl Schedule {
    fn new(epoch_ns: i64, period_s: f64) -> Schedule {
        Schedule {
            epoch_ns,
            period_ns: ((period_s * NS_PER_S).round() as i64).max(1),
            next_ns: i64::MIN,
        }
    }

    /// Whether a read is due at `t_ns`; if so the next one is the first grid time after it.
    fn due(&mut self, t_ns: i64) -> bool {
        if t_ns < self.next_ns {
            return false;
        }
        let k = (t_ns - self.epoch_ns).div_euclid(self.period_ns) + 1;
        self.next_ns = self.epoch_ns + k * self.period_ns;
        true
    }
}

/// Why a sampled read gave nothing.
#[derive(Debug)]
enum ReadFault {
    /// The device is not there or failed (ENOENT, EIO, ...): an error.
    Device(std::io::Error),
    /// The value is unusable (EAGAIN, garbled, out of range): a rejection.
    Value(String),
}

/// One IIO device of `N` raw channels with a shared scale file.
#[derive(Debug)]
struct IioChannels<const N: usize> {
    dir: PathBuf,
    raw_files: [&'static str; N],
    scale_file: &'static str,
    range: AdcRange,
    schedule: Schedule,
    presence: Presence,
    log: LogGate,
}

/// Reads a sysfs value whole into `buf` (at most `iio::VALUE_MAX` bytes; a longer one is
/// refused as garbled).
fn read_value<'a>(
    path: &Path,
    buf: &'a mut [u8; iio::VALUE_MAX + 1],
) -> Result<&'a [u8], ReadFault> {
    let mut file = std::fs::File::open(path).map_err(ReadFault::Device)?;
    let mut len = 0;
    while len < buf.len() {
        match file.read(&mut buf[len..]) {
            Ok(0) => break,
            Ok(n) => len += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::ResourceBusy) => {
                return Err(ReadFault::Value(format!("{}: {e}", path.display())));
            }
            Err(e) => return Err(ReadFault::Device(e)),
        }
    }
    if len > iio::VALUE_MAX {
        return Err(ReadFault::Value(format!(
            "{}: value too long",
            path.display()
        )));
    }
    Ok(&buf[..len])
}

impl<const N: usize> IioChannels<N> {
    fn new(
        device: &'static str,
        dir: &Path,
        (raw_files, scale_file): ([&'static str; N], &'static str),
        [min, max]: [i64; 2],
        schedule: Schedule,
        retry_s: f64,
        counts: &mut DeviceCounts,
    ) -> IioChannels<N> {
        let mut channels = IioChannels {
            dir: dir.to_path_buf(),
            raw_files,
            scale_file,
            range: AdcRange { min, max },
            schedule,
            presence: Presence::new(retry_s),
            log: LogGate::new(device),
        };
        if !dir.is_dir() {
            let why = format!("{}: no such IIO device directory", dir.display());
            channels
                .presence
                .lost(i64::MIN, counts, &mut channels.log, &why);
        }
        channels
    }

    /// The raw counts and the scale, when a read is due at `t_ns` (and the device may be tried).
    fn sample(&mut self, t_ns: i64) -> Option<Result<([i64; N], f64), ReadFault>> {
        if !(self.schedule.due(t_ns) && self.presence.may_try(t_ns)) {
            return None;
        }
        Some(self.read_all())
    }

    fn read_all(&self) -> Result<([i64; N], f64), ReadFault> {
        let mut buf = [0u8; iio::VALUE_MAX + 1];
        let value = |e: iio::IioError, file: &str| ReadFault::Value(format!("{file}: {e}"));
        let text = read_value(&self.dir.join(self.scale_file), &mut buf)?;
        let scale = iio::parse_scale(text).map_err(|e| value(e, self.scale_file))?;
        let mut raw = [0i64; N];
        for (r, file) in raw.iter_mut().zip(self.raw_files) {
            let text = read_value(&self.dir.join(file), &mut buf)?;
            *r = iio::parse_raw(text).map_err(|e| value(e, file))?;
        }
        Ok((raw, scale))
    }

    /// Counts a failed sample.
    fn refuse(&mut self, t_ns: i64, fault: ReadFault, counts: &mut DeviceCounts) {
        match fault {
            ReadFault::Device(e) => {
                let why = format!("{}: {e}", self.dir.display());
                self.presence.lost(t_ns, counts, &mut self.log, &why);
            }
            ReadFault::Value(why) => {
                // The device answered: it is there, its value is not usable.
                self.presence.found(&self.log);
                counts.rejected += 1;
                self.log
                    .warn(t_ns, &format_args!("reading rejected: {why}"));
            }
        }
    }
}

/// Where the GPS power switch is.
#[derive(Debug)]
enum RailOutput {
    /// A GPIO line (v2 uAPI), requested as an output at the first command.
    Gpio {
        chip: PathBuf,
        line: u32,
        request: Option<gpiocdev::Request>,
    },
    /// The file-backed stand-in: `0` or `1`.
    File(PathBuf),
}

/// The GPS receiver's power switch.
#[derive(Debug)]
struct PowerRail {
    output: RailOutput,
    written: Option<bool>,
    presence: Presence,
    log: LogGate,
}

impl PowerRail {
    fn open(config: &DevicesConfig, counts: &mut DeviceCounts) -> Option<PowerRail> {
        let output = match (
            &config.gps_power_gpio_chip,
            config.gps_power_gpio_line,
            &config.gps_power_file,
        ) {
            (Some(chip), Some(line), _) => RailOutput::Gpio {
                chip: chip.clone(),
                line,
                request: None,
            },
            (_, _, Some(file)) => RailOutput::File(file.clone()),
            _ => return None,
        };
        let mut rail = PowerRail {
            output,
            written: None,
            presence: Presence::new(config.retry_interval_s),
            log: LogGate::new("gps_power"),
        };
        let there = match &rail.output {
            RailOutput::Gpio { chip, .. } => chip.exists(),
            RailOutput::File(file) => file.parent().is_none_or(Path::is_dir),
        };
        if !there {
            let why = format!("{}: not there", rail.target().display());
            rail.presence.lost(i64::MIN, counts, &mut rail.log, &why);
        }
        Some(rail)
    }

    fn target(&self) -> &Path {
        match &self.output {
            RailOutput::Gpio { chip, .. } => chip,
            RailOutput::File(file) => file,
        }
    }

    /// Switches the rail to `on` unless it already is; a failure is counted and tried again
    /// at the retry rate.
    fn set(&mut self, t_ns: i64, on: bool, counts: &mut DeviceCounts) {
        if self.written == Some(on) || !self.presence.may_try(t_ns) {
            return;
        }
        match self.write(on) {
            Ok(()) => {
                self.written = Some(on);
                self.presence.found(&self.log);
            }
            Err(why) => {
                self.written = None;
                self.presence.lost(t_ns, counts, &mut self.log, &why);
            }
        }
    }

    fn write(&mut self, on: bool) -> Result<(), String> {
        match &mut self.output {
            RailOutput::Gpio {
                chip,
                line,
                request,
            } => {
                let value = if on {
                    gpiocdev::line::Value::Active
                } else {
                    gpiocdev::line::Value::Inactive
                };
                let result = match request.as_ref() {
                    Some(r) => r.set_value(*line, value).map(|_| ()),
                    None => gpiocdev::Request::builder()
                        .on_chip(chip.as_path())
                        .with_consumer("aods-gps-power")
                        .with_line(*line)
                        .as_output(value)
                        .request()
                        .map(|r| *request = Some(r)),
                };
                result.map_err(|e| {
                    *request = None;
                    format!("{} line {line}: {e}", chip.display())
                })
            }
            RailOutput::File(file) => {
                write_atomic(file, rail_text(on)).map_err(|e| format!("{}: {e}", file.display()))
            }
        }
    }
}

/// Writes `text` to a staging file beside `path` and renames it over `path`.
fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let staging = path.with_file_name(format!(".{name}.tmp"));
    std::fs::write(&staging, text)?;
    std::fs::rename(&staging, path)
}

/// A serial device: its line, its stream decoder, the log gate of its data.
#[derive(Debug)]
struct SerialDevice<D> {
    line: SerialLine,
    decoder: D,
    log: LogGate,
}

impl<D> SerialDevice<D> {
    fn open(
        device: &'static str,
        (path, baud): (&Path, u32),
        decoder: D,
        retry_s: f64,
        counts: &mut DeviceCounts,
    ) -> SerialDevice<D> {
        SerialDevice {
            line: SerialLine::open(device, path, baud, retry_s, counts),
            decoder,
            log: LogGate::new(device),
        }
    }
}

/// What one cycle of a serial device gave, added to the device's counts at its end.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    rejected: u64,
    frozen: u64,
    delivered: u64,
}

/// Position and velocity of a fix, the value a frozen receiver repeats.
type FixValue = ([f64; 3], [f64; 3]);

/// `path` if the scenario enables its sensor (`on`); a configured device of a disabled
/// sensor is not read.
fn enabled<'a>(path: &'a Option<PathBuf>, on: bool, name: &str) -> Option<&'a Path> {
    if path.is_some() && !on {
        tracing::info!(
            device = name,
            "configured but disabled in the scenario: not read"
        );
    }
    path.as_deref().filter(|_| on)
}

/// What a device handed on and refused since start.
#[derive(Debug, Clone, Copy, Default)]
struct Counters {
    counts: DeviceCounts,
    delivered: u64,
}

impl Counters {
    fn add(&mut self, tally: Tally) {
        self.counts.rejected += tally.rejected;
        self.counts.frozen += tally.frozen;
        self.delivered += tally.delivered;
    }

    /// Readings handed on (the device layer's refusals are in `counts`).
    fn input_counts(&self) -> GuardCounts {
        GuardCounts {
            accepted: self.delivered,
            ..GuardCounts::default()
        }
    }
}

/// The GPS receiver on its serial line (NMEA), and its power rail.
#[derive(Debug)]
pub struct LinuxGps {
    receiver: Option<SerialDevice<NmeaStream>>,
    rail: Option<PowerRail>,
    watch: FreezeWatch<FixValue>,
    counters: Counters,
}

/// The star trackers on their serial line (binary frames).
#[derive(Debug)]
pub struct LinuxStarTrackers {
    line: SerialDevice<TrackerStream>,
    watches: [FreezeWatch<[u64; 4]>; STAR_TRACKER_COUNT],
    counters: Counters,
}

/// The magnetometer through IIO.
#[derive(Debug)]
pub struct LinuxMagnetometer {
    adc: IioChannels<3>,
    watch: FreezeWatch<[i64; 3]>,
    counters: Counters,
}

/// The sun-sensor ADC through IIO, with the photodiode amplifiers' transimpedance.
#[derive(Debug)]
pub struct LinuxSunSensors {
    adc: IioChannels<SUN_SENSOR_COUNT>,
    transimpedance_ohm: f64,
    watch: FreezeWatch<[i64; SUN_SENSOR_COUNT]>,
    counters: Counters,
}

impl DeviceSet<'static> {
    /// The `linux` backend: the devices `config` names, for the sensors `scenario` enables
    /// (their periods from its `sensors` sections), read in [`LINUX_ORDER`]; a device not
    /// configured or disabled is a [`NoDevice`]. A device that is not there yet counts one
    /// error and is tried again at the retry rate: this never fails for a missing device.
    ///
    /// # Errors
    /// [`Error::Scenario`] if `config` or the scenario's epoch is invalid;
    /// [`Error::Devices`] if `config` names no device at all.
    pub fn linux(config: &DevicesConfig, scenario: &Scenario) -> Result<DeviceSet<'static>, Error> {
        config.validate(scenario)?;
        let epoch_ns = scenario.epoch()?.tai_ns();
        let sensors = &scenario.sensors;
        let retry = config.retry_interval_s;
        let frozen = config.frozen_after_s;
        let mut gps_counters = Counters::default();
        let receiver = enabled(&config.gps_serial, sensors.gps.enabled, "gps").map(|p| {
            let line = (p, config.gps_baud);
            let counts = &mut gps_counters.counts;
            SerialDevice::open("gps", line, NmeaStream::new(), retry, counts)
        });
        let trackers_on = sensors.star_tracker_frame.enabled || sensors.star_tracker_boom.enabled;
        let trackers = enabled(&config.tracker_serial, trackers_on, "star_trackers").map(|p| {
            let line = (p, config.tracker_baud);
            let mut counters = Counters::default();
            let line = SerialDevice::open(
                "star_trackers",
                line,
                TrackerStream::new(),
                retry,
                &mut counters.counts,
            );
            LinuxStarTrackers {
                line,
                watches: [FreezeWatch::new(frozen); STAR_TRACKER_COUNT],
                counters,
            }
        });
        let mag = enabled(
            &config.iio_magnetometer,
            sensors.magnetometer.enabled,
            "magnetometer",
        )
        .map(|dir| {
            let schedule = Schedule::new(epoch_ns, sensors.magnetometer.period_s);
            let files = (iio::MAG_RAW_FILES, iio::MAG_SCALE_FILE);
            let mut counters = Counters::default();
            let adc = IioChannels::new(
                "magnetometer",
                dir,
                files,
                config.magnetometer_raw_range,
                schedule,
                retry,
                &mut counters.counts,
            );
            LinuxMagnetometer {
                adc,
                watch: FreezeWatch::new(frozen),
                counters,
            }
        });
        let sun = enabled(&config.iio_sun_adc, sensors.sun.enabled, "sun_adc").map(|dir| {
            let schedule = Schedule::new(epoch_ns, sensors.sun.period_s);
            let files = (iio::SUN_RAW_FILES, iio::SUN_SCALE_FILE);
            let mut counters = Counters::default();
            let adc = IioChannels::new(
                "sun_adc",
                dir,
                files,
                config.sun_adc_raw_range,
                schedule,
                retry,
                &mut counters.counts,
            );
            LinuxSunSensors {
                adc,
                transimpedance_ohm: config.sun_transimpedance_ohm,
                watch: FreezeWatch::new(frozen),
                counters,
            }
        });
        let rail = PowerRail::open(config, &mut gps_counters.counts);
        if receiver.is_none()
            && trackers.is_none()
            && mag.is_none()
            && sun.is_none()
            && rail.is_none()
        {
            return Err(Error::Devices(
                "no enabled device configured in [devices]".to_string(),
            ));
        }
        let gps = LinuxGps {
            receiver,
            rail,
            watch: FreezeWatch::new(frozen),
            counters: gps_counters,
        };
        Ok(DeviceSet {
            sun: sun.map_or_else(
                || Box::new(NoDevice) as Box<dyn SunSensors>,
                |d| Box::new(d),
            ),
            mag: mag.map_or_else(
                || Box::new(NoDevice) as Box<dyn Magnetometer>,
                |d| Box::new(d),
            ),
            star_trackers: trackers.map_or_else(
                || Box::new(NoDevice) as Box<dyn StarTrackers>,
                |d| Box::new(d),
            ),
            gps: Box::new(gps),
            order: LINUX_ORDER,
            emulator_clock: None,
        })
    }
}

/// Never blocks and never fails: what the device has at `t_ns`, tagged `t_ns`.
impl GpsReceiver for LinuxGps {
    /// Sentences of the GPS line up to now; fixes into `out`.
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        let Some(gps) = self.receiver.as_mut() else {
            return Ok(());
        };
        let watch = &mut self.watch;
        let (stream, log) = (&mut gps.decoder, &mut gps.log);
        let mut tally = Tally::default();
        let ended = gps.line.poll(t_ns, &mut self.counters.counts, |bytes| {
            stream.push(bytes, |sentence| match sentence {
                Ok(Sentence::Pv(fix)) => {
                    let value = (fix.r_ecef_m, fix.v_ecef_m_s);
                    if fix.valid == 1 && watch.is_frozen(value, t_ns) {
                        tally.frozen += 1;
                        log.warn(t_ns, &"fix frozen: the same position and velocity too long");
                    } else {
                        out.push(RawReading::Gps(t_ns, fix));
                        tally.delivered += 1;
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    tally.rejected += 1;
                    log.warn(t_ns, &format_args!("sentence rejected: {e}"));
                }
            });
        });
        if ended && stream.reset() {
            tally.rejected += 1;
            log.warn(t_ns, &"partial data lost with the line");
        }
        self.counters.add(tally);
        Ok(())
    }

    /// Switches the rail when the command changes (a failure is counted, never returned).
    fn set_power(&mut self, t_ns: i64, on: bool) -> Result<(), Error> {
        if let Some(rail) = self.rail.as_mut() {
            rail.set(t_ns, on, &mut self.counters.counts);
        }
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        self.counters.input_counts()
    }

    fn device_counts(&self) -> DeviceCounts {
        self.counters.counts
    }
}

impl StarTrackers for LinuxStarTrackers {
    /// Frames of the tracker line up to now; solutions into `out`.
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        let watches = &mut self.watches;
        let (stream, log) = (&mut self.line.decoder, &mut self.line.log);
        let mut tally = Tally::default();
        let ended = self
            .line
            .line
            .poll(t_ns, &mut self.counters.counts, |bytes| {
                stream.push(bytes, |frame| match frame {
                    Ok(st) if frozen_solution(watches, &st, t_ns) => {
                        tally.frozen += 1;
                        log.warn(t_ns, &format_args!("tracker {} frozen", st.tracker_index));
                    }
                    Ok(st) => {
                        out.push(RawReading::StarTracker(t_ns, st));
                        tally.delivered += 1;
                    }
                    Err(e) => {
                        tally.rejected += 1;
                        log.warn(t_ns, &format_args!("frame rejected: {e}"));
                    }
                });
            });
        if ended && stream.reset() {
            tally.rejected += 1;
            log.warn(t_ns, &"partial data lost with the line");
        }
        self.counters.add(tally);
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        self.counters.input_counts()
    }

    fn device_counts(&self) -> DeviceCounts {
        self.counters.counts
    }
}

impl Magnetometer for LinuxMagnetometer {
    /// The magnetometer, if its read is due: nT, range-checked, freeze-checked.
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        let mag = &mut self.adc;
        let Some(sample) = mag.sample(t_ns) else {
            return Ok(());
        };
        let reading = sample.and_then(|(raw, scale)| {
            let m = iio::magnetometer(raw, scale, mag.range)
                .map_err(|e| ReadFault::Value(e.to_string()))?;
            Ok((raw, m))
        });
        match reading {
            Ok((raw, m)) => {
                mag.presence.found(&mag.log);
                if self.watch.is_frozen(raw, t_ns) {
                    self.counters.counts.frozen += 1;
                    mag.log
                        .warn(t_ns, &"magnetometer frozen: the same counts for too long");
                } else {
                    out.push(RawReading::Mag(t_ns, m));
                    self.counters.delivered += 1;
                }
            }
            Err(fault) => mag.refuse(t_ns, fault, &mut self.counters.counts),
        }
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        self.counters.input_counts()
    }

    fn device_counts(&self) -> DeviceCounts {
        self.counters.counts
    }
}

impl SunSensors for LinuxSunSensors {
    /// The sun-sensor ADC, if its read is due: A, range-checked, freeze-checked unless dark.
    fn read(&mut self, t_ns: i64, out: &mut Vec<RawReading>) -> Result<(), Error> {
        let adc = &mut self.adc;
        let Some(sample) = adc.sample(t_ns) else {
            return Ok(());
        };
        let reading = sample.and_then(|(raw, scale)| {
            let s = iio::sun_currents(raw, scale, self.transimpedance_ohm, adc.range)
                .map_err(|e| ReadFault::Value(e.to_string()))?;
            Ok((raw, s))
        });
        match reading {
            Ok((raw, s)) => {
                adc.presence.found(&adc.log);
                // In eclipse every channel reads zero for half an hour: that is not frozen.
                let dark = raw.iter().all(|&c| c == 0);
                if !dark && self.watch.is_frozen(raw, t_ns) {
                    self.counters.counts.frozen += 1;
                    adc.log
                        .warn(t_ns, &"sun-sensor ADC frozen: the same counts for too long");
                } else {
                    out.push(RawReading::Sun(t_ns, s));
                    self.counters.delivered += 1;
                }
            }
            Err(fault) => adc.refuse(t_ns, fault, &mut self.counters.counts),
        }
        Ok(())
    }

    fn input_counts(&self) -> GuardCounts {
        self.counters.input_counts()
    }

    fn device_counts(&self) -> DeviceCounts {
        self.counters.counts
    }
}

/// Whether a valid solution of tracker 0 or 1 repeats its quaternion bit for bit for too long
/// (an invalid one, or one of an unknown tracker, goes on to acquisition's checks).
fn frozen_solution(
    watches: &mut [FreezeWatch<[u64; 4]>; STAR_TRACKER_COUNT],
    st: &RawStarTracker,
    t_ns: i64,
) -> bool {
    let Some(watch) = watches.get_mut(usize::from(st.tracker_index)) else {
        return false;
    };
    st.valid == 1 && watch.is_frozen(st.q_body_from_eci_wxyz.map(f64::to_bits), t_ns)
}
