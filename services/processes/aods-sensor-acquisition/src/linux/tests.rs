//! The `linux` backend against the device emulator (`aods-sim`'s `src/devices.rs`, compiled
//! here as it is): real pseudo-terminals, a real IIO-shaped tree in a temporary directory,
//! the rail file. No network, no root.

use super::*;
use crate::devices::SensorDriver;
use astro::time::Epoch;
use ipc_types::{RawGpsFix, RawMagnetometer, RawSunSensors};
use mission::DeviceFaultsConfig;
use std::time::Instant;

#[path = "../../../aods-sim/src/devices.rs"]
mod emulator;

use emulator::{DeviceEmulator, InjectedFaults};

/// A directory removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("aods-linux-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn config(dir: &Path) -> DevicesConfig {
    DevicesConfig {
        gps_serial: Some(dir.join("dev/gps")),
        gps_baud: 115_200,
        tracker_serial: Some(dir.join("dev/star_trackers")),
        tracker_baud: 115_200,
        iio_magnetometer: Some(dir.join("iio/iio:device0")),
        magnetometer_raw_range: [-32_768, 32_767],
        iio_sun_adc: Some(dir.join("iio/iio:device1")),
        sun_adc_raw_range: [0, 4_095],
        sun_transimpedance_ohm: 2_000.0,
        gps_power_gpio_chip: None,
        gps_power_gpio_line: None,
        gps_power_file: Some(dir.join("gpio/gps_power")),
        frozen_after_s: 3.0,
        retry_interval_s: 1.0,
        faults: DeviceFaultsConfig::default(),
    }
}

fn scenario() -> Scenario {
    Scenario::default_seam().expect("seam")
}

/// What the simulated devices latch at step `k` (1 s steps from the epoch), quantised as the
/// simulator's sensor models quantise (mag 1.953125 nT, sun 0.3662 uA, quaternions 1e-9) and
/// the fix on the millimetre grid its sentence prints.
fn readings(epoch: Epoch, k: i64) -> Vec<RawReading> {
    let t = epoch.plus_seconds(k as f64);
    let t_ns = t.tai_ns();
    let x = k as f64;
    let q = |v: f64| (v / 1.953125).round() * 1.953125;
    let mag = RawMagnetometer {
        b_body_nT: [
            q(21_000.0 + 97.0 * x),
            q(-8_000.0 - 13.3 * x),
            q(35_500.0 + 5.1 * x),
        ],
    };
    let lsb_ma = 0.000_366_210_937_5;
    let mut currents_a = [0.0; SUN_SENSOR_COUNT];
    for (i, c) in currents_a.iter_mut().enumerate() {
        let ma = (0.1 * i as f64 + 0.01 * x).min(1.4);
        *c = (ma / lsb_ma).round() * lsb_ma * 1e-3;
    }
    let angle = 0.01 * x;
    let quat =
        [angle.cos(), angle.sin() * 0.6, angle.sin() * 0.8, 0.0].map(|c| (c / 1e-9).round() * 1e-9);
    let tracker = |index: u8| RawStarTracker {
        tracker_index: index,
        valid: 1,
        q_body_from_eci_wxyz: quat,
    };
    let mm = |v: f64| (v * 1e3).round() / 1e3;
    let fix = RawGpsFix {
        valid: 1,
        r_ecef_m: [
            mm(6_978_137.0 - 3.1 * x),
            mm(12_345.678 + 7_500.2 * x),
            mm(-1_000.0 + 0.5 * x),
        ],
        v_ecef_m_s: [0.125 - 0.002 * x, 7_500.25, -0.375].map(|v| (v * 1e4).round() / 1e4),
        gps_time_s: t.gps_seconds(),
    };
    let mut out = vec![
        RawReading::Mag(t_ns, mag),
        RawReading::Sun(t_ns, RawSunSensors { currents_a }),
        RawReading::StarTracker(t_ns, tracker(0)),
        RawReading::Gps(t_ns, fix),
    ];
    if k % 4 == 0 {
        out.push(RawReading::StarTracker(t_ns, tracker(1)));
    }
    out
}

fn serial(readings: &[RawReading]) -> usize {
    readings
        .iter()
        .filter(|r| matches!(r, RawReading::Gps(..) | RawReading::StarTracker(..)))
        .count()
}

/// One cycle: the emulator writes the step's readings, the driver reads at `t_ns` until the
/// serial readings are in (the pty hands bytes over asynchronously) or, where faults were
/// injected, until the lines stay quiet for 100 ms.
fn cycle(
    emulator: &mut DeviceEmulator,
    driver: &mut DeviceSet<'static>,
    emitted: &[RawReading],
) -> Vec<RawReading> {
    let t_ns = emitted[0].t_valid_ns();
    let before = emulator.injected();
    for r in emitted {
        emulator.emit(r).expect("emit");
    }
    let clean = emulator.injected() == before;
    let mut out = Vec::new();
    let (start, mut last_change) = (Instant::now(), Instant::now());
    let mut seen = (0, driver.device_counts());
    loop {
        driver.read(t_ns, &mut out).expect("never fails");
        let now = (out.len(), driver.device_counts());
        if now != seen {
            seen = now;
            last_change = Instant::now();
        }
        if clean && serial(&out) >= serial(emitted) {
            return out;
        }
        if last_change.elapsed() > Duration::from_millis(100)
            || start.elapsed() > Duration::from_secs(3)
        {
            return out;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn ulps(a: f64, b: f64) -> u64 {
    (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
}

#[test]
fn readings_round_trip_through_a_pty_and_an_iio_tree() {
    let dir = TempDir::new("roundtrip");
    let (config, scenario) = (config(&dir.0), scenario());
    let epoch = scenario.epoch().expect("epoch");
    let mut emulator = DeviceEmulator::create(&config, &scenario).expect("emulator");
    // The IIO files appear with the first readings, before the driver starts.
    for r in &readings(epoch, 0) {
        emulator.emit(r).expect("emit");
    }
    let mut driver = DeviceSet::linux(&config, &scenario).expect("driver");
    let (mut worst_sun_ulps, mut worst_mag_ulps) = (0, 0);
    for k in 1..=12 {
        let emitted = readings(epoch, k);
        let got = cycle(&mut emulator, &mut driver, &emitted);
        assert_eq!(got.len(), emitted.len(), "step {k}: {got:?}");
        for r in &got {
            assert_eq!(
                r.t_valid_ns(),
                emitted[0].t_valid_ns(),
                "tagged with the cycle's time"
            );
            match (
                r,
                emitted
                    .iter()
                    .find(|e| std::mem::discriminant(*e) == std::mem::discriminant(r)),
            ) {
                // Binary f64 on the tracker line, and the fix on its printed grid: bit for bit.
                (RawReading::StarTracker(_, st), _) => {
                    let sent = emitted.iter().find_map(|e| match e {
                        RawReading::StarTracker(_, s) if s.tracker_index == st.tracker_index => {
                            Some(s)
                        }
                        _ => None,
                    });
                    assert_eq!(Some(st), sent);
                }
                (RawReading::Gps(_, fix), Some(RawReading::Gps(_, sent))) => assert_eq!(fix, sent),
                // Integer counts and a decimal scale: within a few ulps of the simulator's value.
                (RawReading::Mag(_, m), Some(RawReading::Mag(_, sent))) => {
                    for (a, b) in m.b_body_nT.iter().zip(sent.b_body_nT) {
                        worst_mag_ulps = worst_mag_ulps.max(ulps(*a, b));
                    }
                }
                (RawReading::Sun(_, s), Some(RawReading::Sun(_, sent))) => {
                    for (a, b) in s.currents_a.iter().zip(sent.currents_a) {
                        worst_sun_ulps = worst_sun_ulps.max(ulps(*a, b));
                    }
                }
                other => panic!("unexpected {other:?}"),
            }
        }
    }
    // With SEAM's ADC steps (1.953125 nT; 0.732421875 mV over 2 kOhm) the counts times the
    // scale give the simulator's quantised values back bit for bit.
    assert_eq!((worst_mag_ulps, worst_sun_ulps), (0, 0));
    eprintln!(
        "IIO round trip: magnetometer within {worst_mag_ulps} ulp, sun within {worst_sun_ulps} ulp"
    );
    assert_eq!(driver.device_counts(), DeviceCounts::default());
    assert_eq!(driver.input_counts().accepted, 12 * 4 + 3);
    assert_eq!(
        emulator.unheard_writes(),
        3,
        "step 0's fix and two frames, before the driver"
    );

    // The power rail: written on change only, read back by the emulator.
    assert_eq!(emulator.gps_power(), None, "not written yet");
    for (t, on) in [(1, true), (2, true), (3, false)] {
        driver.set_gps_power(t, on).expect("never fails");
        assert_eq!(emulator.gps_power(), Some(on));
    }
}

#[test]
fn injected_faults_are_rejected_and_counted_exactly_and_the_driver_lives() {
    let dir = TempDir::new("faults");
    let mut config = config(&dir.0);
    config.faults = DeviceFaultsConfig {
        gps_garble_every: Some(5),
        gps_truncate_every: Some(7),
        tracker_corrupt_crc_every: Some(3),
        tracker_noise_every: Some(4),
        mag_freeze_at_s: Some(20.0),
        mag_freeze_for_s: Some(10.0),
        mag_out_of_range_at_s: Some(35.0),
        gps_unplug_at_s: Some(40.0),
        gps_unplug_for_s: Some(5.0),
    };
    let scenario = scenario();
    config.validate(&scenario).expect("valid faults");
    let epoch = scenario.epoch().expect("epoch");
    let mut emulator = DeviceEmulator::create(&config, &scenario).expect("emulator");
    for r in &readings(epoch, 0) {
        emulator.emit(r).expect("emit");
    }
    let mut driver = DeviceSet::linux(&config, &scenario).expect("driver");
    let mut delivered = Vec::new();
    // A sentence cut short is known to be cut when the next `$` arrives: step 60 ends with a
    // cut PV sentence (the 168th), found by step 61's first one; step 61 ends clean.
    for k in 1..=61 {
        let emitted = readings(epoch, k);
        let got = cycle(&mut emulator, &mut driver, &emitted);
        // Whatever reaches acquisition is what a device sent at this step, never a bad value.
        for r in &got {
            assert!(
                emitted.contains(r) || matches!(r, RawReading::Mag(..) | RawReading::Sun(..)),
                "{r:?}"
            );
            if let RawReading::Mag(_, m) = r {
                assert!(m.b_body_nT.iter().all(|b| b.abs() <= 64_000.0));
            }
        }
        delivered.extend(got);
    }
    let injected = emulator.injected();
    eprintln!(
        "injected {injected:?}, counted {:?}",
        driver.device_counts()
    );
    let InjectedFaults {
        gps_garbled,
        gps_truncated,
        tracker_crc,
        tracker_noise,
        mag_frozen_updates,
        mag_out_of_range,
        gps_unplugs,
    } = injected;
    assert!(gps_garbled > 0 && gps_truncated > 0 && tracker_crc > 0 && tracker_noise > 0);
    assert_eq!(
        (mag_frozen_updates, mag_out_of_range, gps_unplugs),
        (10, 1, 1)
    );
    // Frozen: the value of step 19 stands through step 29; with 3 s allowed the reads of
    // steps 23..=29 are refused: 10 - 3 = 7.
    let expected = DeviceCounts {
        rejected: gps_garbled + gps_truncated + tracker_crc + tracker_noise + mag_out_of_range,
        frozen: 7,
        errors: gps_unplugs,
    };
    assert_eq!(driver.device_counts(), expected);
    // The GPS line came back after its unplug: fixes after step 45 were read.
    let late_fixes = delivered
        .iter()
        .filter(|r| matches!(r, RawReading::Gps(t, _) if *t > epoch.plus_seconds(46.0).tai_ns()))
        .count();
    assert!(late_fixes >= 10, "{late_fixes}");
}

#[test]
fn missing_unplugged_and_garbled_devices_are_counted_and_retried() {
    let dir = TempDir::new("missing");
    let (config, scenario) = (config(&dir.0), scenario());
    let epoch = scenario.epoch().expect("epoch");
    let t = |k: i64| epoch.plus_seconds(k as f64).tai_ns();
    // Nothing exists yet: two lines, two IIO directories and the rail file's directory are
    // missing at start; the driver opens all the same.
    let mut driver = DeviceSet::linux(&config, &scenario).expect("driver");
    assert_eq!(
        driver.device_counts().errors,
        5,
        "{:?}",
        driver.device_counts()
    );
    let mut out = Vec::new();
    for k in 0..3 {
        driver.read(t(k), &mut out).expect("never fails");
    }
    assert!(out.is_empty());
    assert_eq!(
        driver.device_counts().errors,
        5,
        "retries are not counted again"
    );

    // The devices appear: the driver finds them at its next retry.
    let mut emulator = DeviceEmulator::create(&config, &scenario).expect("emulator");
    let got = cycle(&mut emulator, &mut driver, &readings(epoch, 3));
    assert_eq!(
        got.len(),
        2,
        "IIO at once; the lines connect after this cycle's writes: {got:?}"
    );
    let got = cycle(&mut emulator, &mut driver, &readings(epoch, 4));
    assert_eq!(got.len(), 5, "{got:?}");

    // Garbled and out-of-range sysfs values, an IIO device removed, then back.
    let mag_dir = config.iio_magnetometer.clone().expect("configured");
    let sun_dir = config.iio_sun_adc.clone().expect("configured");
    let before = driver.device_counts();
    let mut out = Vec::new();
    std::fs::write(mag_dir.join("in_magn_y_raw"), "12a\n").expect("write");
    std::fs::write(sun_dir.join("in_voltage4_raw"), "4096\n").expect("write");
    driver.read(t(5), &mut out).expect("never fails");
    std::fs::write(mag_dir.join("in_magn_y_raw"), "77").expect("write"); // no line feed: short
    std::fs::write(sun_dir.join("in_voltage4_raw"), "-1\n").expect("write");
    driver.read(t(6), &mut out).expect("never fails");
    std::fs::write(sun_dir.join("in_voltage4_raw"), "100\n").expect("write");
    std::fs::remove_dir_all(&mag_dir).expect("unplug");
    driver.read(t(7), &mut out).expect("never fails");
    driver.read(t(8), &mut out).expect("never fails");
    let after = driver.device_counts();
    assert_eq!(after.rejected - before.rejected, 4, "{after:?}");
    assert_eq!(
        after.errors - before.errors,
        1,
        "one loss, its retries not counted"
    );
    assert!(
        out.iter().all(|r| !matches!(r, RawReading::Mag(..))),
        "{out:?}"
    );
    let suns = out
        .iter()
        .filter(|r| matches!(r, RawReading::Sun(..)))
        .count();
    assert_eq!(
        (out.len(), suns),
        (2, 2),
        "the sun ADC at steps 7 and 8 only: {out:?}"
    );
    drop(emulator);
    let mut emulator = DeviceEmulator::create(&config, &scenario).expect("emulator again");
    for k in 9..=10 {
        let _ = cycle(&mut emulator, &mut driver, &readings(epoch, k));
    }
    let got = cycle(&mut emulator, &mut driver, &readings(epoch, 11));
    assert_eq!(
        got.len(),
        4,
        "all devices back (no boom tracker at step 11): {got:?}"
    );
    // The first emulator's lines were closed when it was dropped: two more losses.
    assert_eq!(driver.device_counts().errors - after.errors, 2);
}
