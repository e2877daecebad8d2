//! The device emulator: the simulator's side of acquisition's `linux` backend
//! (docs/devices.md). Given the scenario's `[devices]` section it makes what the real devices
//! would be: a pseudo-terminal pair per serial line, with a symlink at the configured path to
//! its slave; an IIO-shaped directory per ADC; the GPS power rail's stand-in file. Each raw
//! reading of the world is then written as the device would give it: NMEA sentences or a
//! star-tracker frame to the line's master, raw counts to the sysfs files (each written whole
//! and renamed into place, so a reader never sees half a value).
//!
//! `[devices.faults]` injects faults into what it writes; [`DeviceEmulator::injected`] counts
//! them. A line nobody has open (acquisition not started, or restarting) loses what is written
//! to it, as a UART does (the pty master reports a hang-up): those writes are counted in
//! [`DeviceEmulator::unheard_writes`], and the faults they carried are not counted as injected.
//!
//! Only external crates are used here, so acquisition's tests compile this file as it is.

use device_codecs::{AdcRange, iio, nmea, rail, tracker};
use ipc_types::{RawGpsFix, RawMagnetometer, RawReading, RawStarTracker, RawSunSensors};
use mission::{DeviceFaultsConfig, DevicesConfig, Scenario};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Why the emulator could not make or update a device.
#[derive(Debug, thiserror::Error)]
pub enum DeviceEmulatorError {
    /// A file, directory or symlink could not be made or written.
    #[error("{device}: {path}: {source}")]
    Io {
        /// Which device.
        device: &'static str,
        /// The path concerned.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// No pseudo-terminal pair could be opened.
    #[error("{device}: pseudo-terminal: {source}")]
    Pty {
        /// Which device.
        device: &'static str,
        /// The error.
        source: serialport::Error,
    },
    /// The scenario's epoch is invalid.
    #[error("scenario: {0}")]
    Scenario(#[from] mission::MissionError),
}

type Result<T> = std::result::Result<T, DeviceEmulatorError>;

/// Faults injected since start, by kind (docs/devices.md "Fault injection").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InjectedFaults {
    /// GPS sentences with one character changed (each a checksum error).
    pub gps_garbled: u64,
    /// GPS sentences cut short (each a truncated sentence).
    pub gps_truncated: u64,
    /// Star-tracker frames with a CRC bit flipped.
    pub tracker_crc: u64,
    /// Bursts of line noise before a star-tracker frame.
    pub tracker_noise: u64,
    /// Magnetometer updates withheld inside the freeze window.
    pub mag_frozen_updates: u64,
    /// Magnetometer readings with a raw count beyond the ADC's range.
    pub mag_out_of_range: u64,
    /// Times the GPS line was closed.
    pub gps_unplugs: u64,
}

/// A burst of line noise: no byte of it can start a tracker frame.
const NOISE: &[u8] = b"\x00\x11\x7f noise \x55\xaa";

/// One emulated serial line: a pty pair, the symlink to its slave.
#[derive(Debug)]
struct EmulatedLine {
    device: &'static str,
    link: PathBuf,
    master: Option<TTYPort>,
}

impl EmulatedLine {
    fn new(device: &'static str, link: &Path) -> Result<EmulatedLine> {
        let mut line = EmulatedLine {
            device,
            link: link.to_path_buf(),
            master: None,
        };
        line.plug()?;
        Ok(line)
    }

    /// Opens a new pty pair and points the link at its slave, replacing a stale link. The
    /// slave is closed again: acquisition opens it through the link.
    fn plug(&mut self) -> Result<()> {
        let device = self.device;
        let (mut master, slave) =
            TTYPort::pair().map_err(|source| DeviceEmulatorError::Pty { device, source })?;
        let slave_name = slave.name().unwrap_or_default();
        drop(slave);
        master
            .set_timeout(Duration::ZERO)
            .map_err(|source| DeviceEmulatorError::Pty { device, source })?;
        replace_symlink(device, Path::new(&slave_name), &self.link)?;
        self.master = Some(master);
        Ok(())
    }

    /// Closes the master (the reader sees the line end) and removes the link.
    fn unplug(&mut self) {
        self.master = None;
        let _ = std::fs::remove_file(&self.link);
    }

    /// Writes `bytes` whole; `false` when nobody reads the line (or its buffer is full).
    fn write(&mut self, bytes: &[u8]) -> bool {
        match self.master.as_mut() {
            Some(master) => matches!(master.write(bytes), Ok(n) if n == bytes.len()),
            None => false,
        }
    }
}

/// Points `link` at `target`, atomically replacing whatever `link` was.
fn replace_symlink(device: &'static str, target: &Path, link: &Path) -> Result<()> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| DeviceEmulatorError::Io {
            device,
            path,
            source,
        }
    };
    if let Some(dir) = link.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    let staging = sibling(link, "link");
    let _ = std::fs::remove_file(&staging);
    std::os::unix::fs::symlink(target, &staging).map_err(io(&staging))?;
    std::fs::rename(&staging, link).map_err(io(link))
}

/// `dir/.name.suffix`, a staging name beside `path`.
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{suffix}"))
}

/// Writes `text` to `path` whole: to a staging file beside it, renamed over it.
fn write_atomic(device: &'static str, path: &Path, text: &str) -> Result<()> {
    let staging = sibling(path, "tmp");
    let io = |p: &Path| {
        let path = p.to_path_buf();
        move |source| DeviceEmulatorError::Io {
            device,
            path,
            source,
        }
    };
    std::fs::write(&staging, text).map_err(io(&staging))?;
    std::fs::rename(&staging, path).map_err(io(path))
}

/// One emulated IIO device: its directory, ADC range and scale.
#[derive(Debug)]
struct IioTree {
    device: &'static str,
    dir: PathBuf,
    range: AdcRange,
    scale: f64,
}

impl IioTree {
    /// Makes the directory with its `name` and scale file; the raw files appear with the
    /// first reading.
    fn new(
        device: &'static str,
        dir: &Path,
        range: [i64; 2],
        (scale_file, scale): (&str, f64),
    ) -> Result<IioTree> {
        std::fs::create_dir_all(dir).map_err(|source| DeviceEmulatorError::Io {
            device,
            path: dir.to_path_buf(),
            source,
        })?;
        write_atomic(
            device,
            &dir.join("name"),
            &format!("aods-emulated-{device}\n"),
        )?;
        write_atomic(device, &dir.join(scale_file), &iio::format_scale(scale))?;
        Ok(IioTree {
            device,
            dir: dir.to_path_buf(),
            range: AdcRange {
                min: range[0],
                max: range[1],
            },
            scale,
        })
    }

    fn write_counts(&self, files: &[&str], counts: &[i64]) -> Result<()> {
        for (file, count) in files.iter().zip(counts) {
            write_atomic(self.device, &self.dir.join(file), &iio::format_raw(*count))?;
        }
        Ok(())
    }
}

/// Where the GPS line is in its unplug window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unplug {
    Before,
    Unplugged,
    After,
}

/// The device emulator (see the module documentation).
#[derive(Debug)]
pub struct DeviceEmulator {
    gps: Option<EmulatedLine>,
    trackers: Option<EmulatedLine>,
    mag: Option<IioTree>,
    sun: Option<IioTree>,
    rail_file: Option<PathBuf>,
    transimpedance_ohm: f64,
    faults: DeviceFaultsConfig,
    epoch_ns: i64,
    gps_sentences: u64,
    tracker_frames: u64,
    unplug: Unplug,
    out_of_range_done: bool,
    injected: InjectedFaults,
    unheard_writes: u64,
}

impl DeviceEmulator {
    /// Makes every device `config` names: pty pairs and their links, the IIO trees (scales
    /// from the scenario's ADC steps: Gauss per count = `lsb_nt * 1e-5`, mV per count =
    /// `lsb_ma * transimpedance_ohm`), the rail file's directory.
    ///
    /// # Errors
    /// A pty, directory, file or link could not be made; the scenario's epoch is invalid.
    pub fn create(config: &DevicesConfig, scenario: &Scenario) -> Result<DeviceEmulator> {
        let line = |device, path: &Option<PathBuf>| {
            path.as_deref()
                .map(|p| EmulatedLine::new(device, p))
                .transpose()
        };
        let mag = config
            .iio_magnetometer
            .as_deref()
            .map(|dir| {
                let scale = scenario.sensors.magnetometer.lsb_nt / iio::NT_PER_GAUSS;
                let range = config.magnetometer_raw_range;
                IioTree::new("magnetometer", dir, range, (iio::MAG_SCALE_FILE, scale))
            })
            .transpose()?;
        let sun = config
            .iio_sun_adc
            .as_deref()
            .map(|dir| {
                let scale = scenario.sensors.sun.lsb_ma * config.sun_transimpedance_ohm;
                let range = config.sun_adc_raw_range;
                IioTree::new("sun_adc", dir, range, (iio::SUN_SCALE_FILE, scale))
            })
            .transpose()?;
        if let Some(dir) = config.gps_power_file.as_deref().and_then(Path::parent) {
            std::fs::create_dir_all(dir).map_err(|source| DeviceEmulatorError::Io {
                device: "gps_power",
                path: dir.to_path_buf(),
                source,
            })?;
        }
        Ok(DeviceEmulator {
            gps: line("gps", &config.gps_serial)?,
            trackers: line("star_trackers", &config.tracker_serial)?,
            mag,
            sun,
            rail_file: config.gps_power_file.clone(),
            transimpedance_ohm: config.sun_transimpedance_ohm,
            faults: config.faults.clone(),
            epoch_ns: scenario.epoch()?.tai_ns(),
            gps_sentences: 0,
            tracker_frames: 0,
            unplug: Unplug::Before,
            out_of_range_done: false,
            injected: InjectedFaults::default(),
            unheard_writes: 0,
        })
    }

    /// Writes `reading` as its device gives it; a reading of a device that is not
    /// configured is ignored.
    ///
    /// # Errors
    /// An IIO file could not be written or a pty pair not reopened (a line nobody reads is
    /// not an error: [`Self::unheard_writes`]).
    pub fn emit(&mut self, reading: &RawReading) -> Result<()> {
        match *reading {
            RawReading::Gps(t, fix) => self.emit_gps(t, &fix),
            RawReading::StarTracker(_, st) => {
                self.emit_tracker(&st);
                Ok(())
            }
            RawReading::Mag(t, m) => self.emit_mag(t, &m),
            RawReading::Sun(_, s) => self.emit_sun(&s),
        }
    }

    /// The GPS power rail as acquisition last switched it: the stand-in file's `0` or `1`;
    /// `None` without a rail file (a real GPIO line cannot be read back here), before
    /// acquisition wrote it, or when it holds anything else.
    pub fn gps_power(&self) -> Option<bool> {
        let text = std::fs::read(self.rail_file.as_deref()?).ok()?;
        rail::parse_rail(&text)
    }

    /// Faults injected since start.
    pub fn injected(&self) -> InjectedFaults {
        self.injected
    }

    /// Writes to a serial line that nobody read (acquisition not connected, or its buffer
    /// full): the data is lost, as on a UART.
    pub fn unheard_writes(&self) -> u64 {
        self.unheard_writes
    }

    /// Seconds since the scenario epoch at `t_ns`.
    fn since_epoch_s(&self, t_ns: i64) -> f64 {
        (t_ns - self.epoch_ns) as f64 * 1e-9
    }

    /// Whether the GPS line is unplugged at `t_ns`: closes it when its window opens, plugs a
    /// new pair when it ends.
    fn gps_unplugged(&mut self, t_ns: i64) -> Result<bool> {
        let (Some(at), Some(length)) = (self.faults.gps_unplug_at_s, self.faults.gps_unplug_for_s)
        else {
            return Ok(false);
        };
        let t = self.since_epoch_s(t_ns);
        let Some(line) = self.gps.as_mut() else {
            return Ok(false);
        };
        if self.unplug == Unplug::Before && t >= at {
            line.unplug();
            self.unplug = Unplug::Unplugged;
            self.injected.gps_unplugs += 1;
        }
        if self.unplug == Unplug::Unplugged && t >= at + length {
            line.plug()?;
            self.unplug = Unplug::After;
        }
        Ok(self.unplug == Unplug::Unplugged)
    }

    fn emit_gps(&mut self, t_ns: i64, fix: &RawGpsFix) -> Result<()> {
        if self.gps.is_none() || self.gps_unplugged(t_ns)? {
            return Ok(());
        }
        let before = self.injected;
        let mut bytes = Vec::with_capacity(3 * nmea::SENTENCE_MAX);
        let encoders: [fn(&RawGpsFix, &mut String); 3] =
            [nmea::encode_gga, nmea::encode_rmc, nmea::encode_pv];
        for encode in encoders {
            let mut sentence = String::new();
            encode(fix, &mut sentence);
            self.gps_sentences += 1;
            bytes.extend_from_slice(&self.gps_fault(sentence.into_bytes()));
        }
        let heard = self.gps.as_mut().is_some_and(|line| line.write(&bytes));
        self.unheard(heard, before);
        Ok(())
    }

    /// The sentence as sent: cut short before its checksum, or one character changed, when
    /// its number comes up (a cut wins over a change).
    fn gps_fault(&mut self, mut sentence: Vec<u8>) -> Vec<u8> {
        let n = self.gps_sentences;
        let hits = |every: Option<u64>| every.is_some_and(|e| n.is_multiple_of(e));
        if hits(self.faults.gps_truncate_every) {
            let star = sentence.iter().rposition(|&b| b == b'*').unwrap_or(1);
            sentence.truncate(star);
            self.injected.gps_truncated += 1;
        } else if hits(self.faults.gps_garble_every) {
            // The first character after the address: never `$`, `*` or a line end.
            let at = sentence.iter().position(|&b| b == b',').unwrap_or(0) + 1;
            sentence[at] ^= 0x01;
            self.injected.gps_garbled += 1;
        }
        sentence
    }

    fn emit_tracker(&mut self, st: &RawStarTracker) {
        if self.trackers.is_none() {
            return;
        }
        self.tracker_frames += 1;
        let n = self.tracker_frames;
        let hits = |every: Option<u64>| every.is_some_and(|e| n.is_multiple_of(e));
        let before = self.injected;
        let mut bytes = Vec::with_capacity(NOISE.len() + tracker::FRAME_LEN);
        if hits(self.faults.tracker_noise_every) {
            bytes.extend_from_slice(NOISE);
            self.injected.tracker_noise += 1;
        }
        let mut frame = tracker::encode(st);
        if hits(self.faults.tracker_corrupt_crc_every) {
            frame[tracker::FRAME_LEN - 1] ^= 0x01;
            self.injected.tracker_crc += 1;
        }
        bytes.extend_from_slice(&frame);
        let heard = self
            .trackers
            .as_mut()
            .is_some_and(|line| line.write(&bytes));
        self.unheard(heard, before);
    }

    /// After a line write: a write nobody heard is counted, and the faults it carried are
    /// not (they reached no one).
    fn unheard(&mut self, heard: bool, before: InjectedFaults) {
        if !heard {
            self.unheard_writes += 1;
            self.injected = before;
        }
    }

    fn emit_mag(&mut self, t_ns: i64, m: &RawMagnetometer) -> Result<()> {
        let t = self.since_epoch_s(t_ns);
        let f = &self.faults;
        let frozen = matches!((f.mag_freeze_at_s, f.mag_freeze_for_s),
            (Some(at), Some(length)) if t >= at && t < at + length);
        let out_of_range =
            !self.out_of_range_done && f.mag_out_of_range_at_s.is_some_and(|at| t >= at);
        let Some(tree) = self.mag.as_ref() else {
            return Ok(());
        };
        if frozen {
            self.injected.mag_frozen_updates += 1;
            return Ok(());
        }
        let mut counts = iio::magnetometer_counts(&m.b_body_nT, tree.scale, tree.range);
        if out_of_range {
            counts[0] = tree.range.max + 1;
            self.out_of_range_done = true;
            self.injected.mag_out_of_range += 1;
        }
        tree.write_counts(&iio::MAG_RAW_FILES, &counts)
    }

    fn emit_sun(&mut self, s: &RawSunSensors) -> Result<()> {
        let Some(tree) = self.sun.as_ref() else {
            return Ok(());
        };
        let counts = iio::sun_counts(
            &s.currents_a,
            tree.scale,
            self.transimpedance_ohm,
            tree.range,
        );
        tree.write_counts(&iio::SUN_RAW_FILES, &counts)
    }
}

impl Drop for DeviceEmulator {
    /// Removes the serial lines' links (they would point at ptys that no longer exist).
    fn drop(&mut self) {
        for line in [self.gps.as_mut(), self.trackers.as_mut()]
            .into_iter()
            .flatten()
        {
            line.unplug();
        }
    }
}
