//! Fuzzed inputs of every flight service (issue 13 item 5): each service's input path driven,
//! exactly as its `main.rs` drives it, with sequences of samples whose payloads are arbitrary
//! bit patterns, adversarial values (NaN, +-Inf, subnormals, 1e300, -0.0, vectors of norm 0,
//! 1e-12, 2, 1e6, quaternions that are not unit) and arbitrary headers (times ahead, behind
//! and repeated, sequence numbers repeated and corrupted, other and restarted producers),
//! mixed with the valid samples the real chain makes (`fuzz::recording`), so that the filters
//! start and run.
//!
//! The paths, in the order of the processes' `main.rs`:
//! - `aods-sensor-acquisition`: raw sun, magnetometer, star-tracker and GPS topics, each
//!   through its `InputGuard` and the latch-time cut of the emulated devices
//!   (`EmulatedTopic`, devices.rs), then `Acquisition::assemble`; the GPS power commands through their guard (relay phase);
//! - `aods-prefilter`: sensor frames through the guard, then `PrefilterStage::step` each;
//! - `aods-orbit-ukf`: GPS fixes through the guard, the latest of a step through
//!   `wire::gps_measurement` into `OrbitStage::step`;
//! - `aods-attitude-ukf`: sun, magnetometer, star-tracker and orbit-estimate topics through
//!   their guards into `AttitudeInputs::add_*` and `AttitudeStage::set_orbit_estimate`, then
//!   `AttitudeStage::step`.
//!
//! Checked after every step: no panic (a panic fails the case), every filter state, estimate
//! and covariance finite (the attitude estimate, the orbit output, the payloads a service
//! would publish), and the accounting: every sample offered ends in exactly one bucket of a
//! [`Ledger`] (accepted, or a rejection counted by a guard or stage counter, or a named path
//! that no counter sees), and the library counters agree with the buckets. Buckets named
//! `uncounted: ...` are the paths on which a sample disappears without any counter (findings,
//! listed in docs/results.md "Fuzzed inputs").
//!
//! Case counts: `PROPTEST_CASES` (default [`DEFAULT_CASES`] per service); the committed corpus
//! (`tests/fuzz-corpus/`, format in its README) is replayed by `corpus_replays_cleanly`. A
//! failing case is written to `$CARGO_TARGET_TMPDIR/fuzz-failures/` for the corpus.

mod fuzz;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use acquisition::Acquisition;
use attitude_ukf::{AttitudeError, UpdateOutcome};
use bus::{GuardCounts, InputGuard, Rejection};
use fuzz::{Payload, RecordedStep, Sample, Script, Step};
use ipc_types::{AllFinite, RawReading, SampleHeader};
use mission::{AttitudeInputs, AttitudeStage, OrbitStage, PrefilterStage, wire};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestError, TestRunner};

/// Cases per service without `PROPTEST_CASES` (CI-sized).
const DEFAULT_CASES: u32 = 48;

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES)
}

// ---------------------------------------------------------------------------------------------
// The ledger
// ---------------------------------------------------------------------------------------------

/// Where each offered sample ended, by named bucket; `offered` is the number of samples.
#[derive(Clone, Debug, Default)]
struct Ledger {
    offered: u64,
    buckets: BTreeMap<String, u64>,
    /// Counts that are not sample fates (steps, sub-readings of a frame), for the report.
    info: BTreeMap<String, u64>,
}

impl Ledger {
    fn put(&mut self, bucket: &str) {
        *self.buckets.entry(bucket.to_owned()).or_default() += 1;
    }
    fn note(&mut self, what: &str, n: u64) {
        *self.info.entry(what.to_owned()).or_default() += n;
    }
    fn total(&self) -> u64 {
        self.buckets.values().sum()
    }
    fn bucket(&self, prefix: &str) -> u64 {
        self.buckets
            .iter()
            .filter(|(k, _)| k.starts_with(prefix))
            .map(|(_, v)| v)
            .sum()
    }
    fn add(&mut self, other: &Ledger) {
        self.offered += other.offered;
        for (k, v) in &other.buckets {
            *self.buckets.entry(k.clone()).or_default() += v;
        }
        for (k, v) in &other.info {
            *self.info.entry(k.clone()).or_default() += v;
        }
    }
    /// The accounting identity: every offered sample in exactly one bucket.
    fn closed(&self) -> Result<(), String> {
        if self.total() == self.offered {
            Ok(())
        } else {
            Err(format!(
                "accounting: {} offered, {} in buckets: {:?}",
                self.offered,
                self.total(),
                self.buckets
            ))
        }
    }
}

fn rejection_bucket(topic: &str, r: Rejection) -> String {
    let why = match r {
        Rejection::NonFinite => "non_finite",
        Rejection::DuplicateSequence => "duplicate",
        Rejection::TimeBackwards => "time_backwards",
        Rejection::TimeAhead => "time_ahead",
        Rejection::SecondProducer => "second_producer",
    };
    format!("counted: {topic} guard {why}")
}

/// The guards' own counters agree with the ledger's guard buckets of `topic`.
fn check_guard(ledger: &Ledger, topic: &str, g: &GuardCounts, accepted: u64) -> Result<(), String> {
    let expect = [
        ("non_finite", g.non_finite),
        ("duplicate", g.duplicate),
        ("time_backwards", g.time_backwards),
        ("time_ahead", g.time_ahead),
        ("second_producer", g.second_producer),
    ];
    for (why, n) in expect {
        let got = ledger
            .buckets
            .get(&format!("counted: {topic} guard {why}"))
            .copied()
            .unwrap_or(0);
        if got != n {
            return Err(format!("{topic}: guard counts {why} = {n}, ledger {got}"));
        }
    }
    if g.accepted != accepted {
        return Err(format!(
            "{topic}: guard accepted {}, handed on {accepted}",
            g.accepted
        ));
    }
    Ok(())
}

/// An error's message without its numbers (for counting refusals by kind).
fn reason(e: &impl std::fmt::Display) -> String {
    let text = e.to_string();
    let words: Vec<&str> = text
        .split_whitespace()
        .take_while(|w| !w.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '['))
        .collect();
    words.join(" ")
}

fn finite(values: impl IntoIterator<Item = f64>) -> bool {
    values.into_iter().all(f64::is_finite)
}

// ---------------------------------------------------------------------------------------------
// aods-sensor-acquisition
// ---------------------------------------------------------------------------------------------

const RAW_TOPICS: [&str; 4] = [
    "raw/sun_sensors",
    "raw/magnetometer",
    "raw/star_tracker",
    "raw/gps",
];

/// The slot of the cycle a reading fills (sun, mag, tracker 0, tracker 1, GPS).
fn slot(r: &RawReading) -> usize {
    match r {
        RawReading::Sun(..) => 0,
        RawReading::Mag(..) => 1,
        RawReading::StarTracker(_, st) => 2 + usize::from(st.tracker_index.min(1)),
        RawReading::Gps(..) => 4,
    }
}

fn range_total(c: &acquisition::RangeCounts) -> u64 {
    c.sun + c.mag + c.star_tracker + c.gps
}

fn drive_acquisition(script: &Script) -> Result<Ledger, String> {
    let scenario = fuzz::scenario(&script.scenario);
    let mut acquisition =
        Acquisition::new(mission::range_limits(&scenario)).map_err(|e| e.to_string())?;
    let mut guards: [InputGuard; 4] = Default::default();
    let mut command_guard = InputGuard::new();
    let mut l = Ledger::default();
    let mut handed = [0u64; 4];
    let mut commands_taken = 0u64;
    let mut readings = Vec::new();
    for step in &script.steps {
        let t_ns = step.t_ns;
        // Acquisition phase: the emulated devices, topic by topic (devices.rs `EmulatedTopic`).
        readings.clear();
        for (i, topic) in RAW_TOPICS.iter().enumerate() {
            for s in step.samples.iter().filter(|s| s.payload.topic() == i) {
                l.offered += 1;
                let reading = match s.payload {
                    Payload::RawSun(p) => RawReading::Sun(s.header.t_valid_ns, p),
                    Payload::RawMag(p) => RawReading::Mag(s.header.t_valid_ns, p),
                    Payload::RawStarTracker(p) => RawReading::StarTracker(s.header.t_valid_ns, p),
                    Payload::RawGps(p) => RawReading::Gps(s.header.t_valid_ns, p),
                    _ => unreachable!(),
                };
                let checked = match &s.payload {
                    Payload::RawSun(p) => guards[i].check(&s.header, p, t_ns),
                    Payload::RawMag(p) => guards[i].check(&s.header, p, t_ns),
                    Payload::RawStarTracker(p) => guards[i].check(&s.header, p, t_ns),
                    Payload::RawGps(p) => guards[i].check(&s.header, p, t_ns),
                    _ => unreachable!(),
                };
                match checked {
                    Ok(()) if s.header.t_valid_ns <= t_ns => {
                        handed[i] += 1;
                        readings.push(reading);
                    }
                    Ok(()) => {
                        handed[i] += 1;
                        l.put("uncounted: raw reading from a later cycle left out (devices.rs drain_guarded, debug log only)");
                    }
                    Err(r) => l.put(&rejection_bucket(topic, r)),
                }
            }
        }
        // The fate of each reading, from the library's own check of that reading alone
        // (`assemble` is stateless but for its counters).
        let mut last_in_slot: [Option<usize>; 5] = [None; 5];
        let mut fates = vec![""; readings.len()];
        let mut expected_range = 0u64;
        for (n, r) in readings.iter().enumerate() {
            let mut shadow = acquisition.clone();
            let before = range_total(&shadow.rejected());
            let alone = shadow.assemble(std::slice::from_ref(r));
            if range_total(&shadow.rejected()) > before {
                expected_range += 1;
                fates[n] = match r {
                    RawReading::Sun(..) => "counted: acquisition rejected.sun",
                    RawReading::Mag(..) => "counted: acquisition rejected.mag",
                    RawReading::StarTracker(..) => "counted: acquisition rejected.star_tracker",
                    RawReading::Gps(..) => "counted: acquisition rejected.gps",
                };
            } else if alone.frame.is_some() || alone.gps.is_some() {
                if let Some(earlier) = last_in_slot[slot(r)].replace(n) {
                    fates[earlier] = "uncounted: reading superseded by a later one of the same sensor in the cycle (acquisition/src/lib.rs assemble)";
                }
                fates[n] = "accepted: in the cycle's frame or fix";
            } else {
                fates[n] = match r {
                    RawReading::StarTracker(_, st) if st.valid == 0 => {
                        "not a reading: star tracker valid = 0"
                    }
                    RawReading::Gps(_, g) if g.valid == 0 => "not a reading: GPS valid = 0",
                    _ => return Err(format!("reading without fate: {r:?}")),
                };
            }
        }
        for f in &fates {
            l.put(f);
        }
        let before = acquisition.rejected();
        let cycle = acquisition.assemble(&readings);
        let after = acquisition.rejected();
        if range_total(&after) - range_total(&before) != expected_range {
            return Err(format!(
                "range counters rose by {}, expected {expected_range}",
                range_total(&after) - range_total(&before)
            ));
        }
        // The cycle carries exactly the slots with an accepted reading, each the last one.
        let frame = cycle.frame.unwrap_or_default();
        let fresh = [
            frame.sun_fresh,
            frame.mag_fresh,
            frame.star_tracker_fresh[0],
            frame.star_tracker_fresh[1],
            u8::from(cycle.gps.is_some()),
        ];
        for (s, (f, last)) in fresh.iter().zip(&last_in_slot).enumerate() {
            if (*f != 0) != last.is_some() {
                return Err(format!("slot {s}: fresh {f}, accepted reading {last:?}"));
            }
        }
        if let Some(f) = cycle.frame {
            let used = finite(
                (f.sun_fresh != 0)
                    .then_some(f.sun_currents_a)
                    .into_iter()
                    .flatten()
                    .chain(
                        (f.mag_fresh != 0)
                            .then_some(f.mag_body_nT)
                            .into_iter()
                            .flatten(),
                    )
                    .chain((0..2).flat_map(|i| {
                        (f.star_tracker_fresh[i] != 0)
                            .then_some(f.star_tracker_q_wxyz[i])
                            .into_iter()
                            .flatten()
                    })),
            );
            if !used || !f.all_finite() {
                return Err(format!("frame not finite: {f:?}"));
            }
        } else {
            l.note("acquisition stale steps (no frame)", 1);
        }
        if let Some((_, fix)) = cycle.gps
            && !fix.all_finite()
        {
            return Err(format!("fix not finite: {fix:?}"));
        }
        // Relay phase: the power commands (main.rs), the last accepted one relayed.
        let mut commanded = false;
        for s in step.samples.iter().filter(|s| s.payload.topic() == 4) {
            l.offered += 1;
            let Payload::PowerCommand(p) = &s.payload else {
                unreachable!()
            };
            match command_guard.check(&s.header, p, t_ns) {
                Ok(()) => {
                    commands_taken += 1;
                    if commanded {
                        l.put("uncounted: power command superseded by a later one in the step (aods-sensor-acquisition main.rs)");
                    } else {
                        commanded = true;
                    }
                }
                Err(r) => l.put(&rejection_bucket("gps_power_command", r)),
            }
        }
        if commanded {
            l.put("accepted: power command relayed");
        }
    }
    for (i, topic) in RAW_TOPICS.iter().enumerate() {
        check_guard(&l, topic, &guards[i].counts(), handed[i])?;
    }
    check_guard(
        &l,
        "gps_power_command",
        &command_guard.counts(),
        commands_taken,
    )?;
    let r = acquisition.rejected();
    for (name, n) in [
        ("sun", r.sun),
        ("mag", r.mag),
        ("star_tracker", r.star_tracker),
        ("gps", r.gps),
    ] {
        let got = l.bucket(&format!("counted: acquisition rejected.{name}"));
        if got != n {
            return Err(format!("acquisition rejected.{name} = {n}, ledger {got}"));
        }
    }
    l.closed()?;
    Ok(l)
}

// ---------------------------------------------------------------------------------------------
// aods-prefilter
// ---------------------------------------------------------------------------------------------

fn drive_prefilter(script: &Script) -> Result<Ledger, String> {
    let scenario = fuzz::scenario(&script.scenario);
    let mut stage = PrefilterStage::new(&scenario).map_err(|e| e.to_string())?;
    let mut guard = InputGuard::new();
    let mut l = Ledger::default();
    let mut accepted = Vec::new();
    let mut handed = 0u64;
    for step in &script.steps {
        accepted.clear();
        for s in &step.samples {
            l.offered += 1;
            let Payload::Frame(f) = s.payload else {
                unreachable!()
            };
            match guard.check(&s.header, &f, step.t_ns) {
                Ok(()) => accepted.push(f),
                Err(r) => l.put(&rejection_bucket("sensor_frame", r)),
            }
        }
        if accepted.is_empty() {
            l.note("prefilter stale steps", 1);
        }
        for frame in &accepted {
            handed += 1;
            l.put("accepted: frame run through the prefilter");
            let before = *stage.counters();
            let out = stage.step(frame);
            let after = *stage.counters();
            // Each fresh part of the frame is counted by exactly one prefilter counter.
            let sun = [
                after.sun_accepted - before.sun_accepted,
                after.sun_eclipse - before.sun_eclipse,
                after.sun_albedo_detected - before.sun_albedo_detected,
                after.sun_too_little_current - before.sun_too_little_current,
                after.sun_degenerate_geometry - before.sun_degenerate_geometry,
                after.sun_no_valid_sensor - before.sun_no_valid_sensor,
            ];
            let mag = [
                after.mag_accepted - before.mag_accepted,
                after.mag_non_finite - before.mag_non_finite,
                after.mag_out_of_range - before.mag_out_of_range,
                after.mag_too_weak - before.mag_too_weak,
            ];
            let st = [
                after.star_tracker_accepted - before.star_tracker_accepted,
                after.star_tracker_non_finite - before.star_tracker_non_finite,
                after.star_tracker_not_unit - before.star_tracker_not_unit,
            ];
            let sun_fresh = u64::from(frame.sun_fresh != 0);
            let mag_fresh = u64::from(frame.mag_fresh != 0);
            let st_fresh: u64 = frame
                .star_tracker_fresh
                .iter()
                .map(|f| u64::from(*f != 0))
                .sum();
            if sun.iter().sum::<u64>() != sun_fresh
                || mag.iter().sum::<u64>() != mag_fresh
                || st.iter().sum::<u64>() != st_fresh
            {
                return Err(format!(
                    "prefilter counters {sun:?} {mag:?} {st:?} for fresh {sun_fresh} {mag_fresh} {st_fresh}"
                ));
            }
            let names = [
                (
                    "sun",
                    &[
                        "accepted",
                        "eclipse",
                        "albedo",
                        "too_little_current",
                        "degenerate",
                        "no_valid_sensor",
                    ][..],
                    &sun[..],
                ),
                (
                    "mag",
                    &["accepted", "non_finite", "out_of_range", "too_weak"][..],
                    &mag[..],
                ),
                (
                    "star_tracker",
                    &["accepted", "non_finite", "not_unit"][..],
                    &st[..],
                ),
            ];
            for (sensor, labels, deltas) in names {
                for (label, d) in labels.iter().zip(deltas) {
                    l.note(&format!("prefilter {sensor} readings: {label}"), *d);
                }
            }
            if out.sun.is_some() != (sun_fresh == 1)
                || out.mag.is_some() != (mag.first() == Some(&1))
                || out.star_trackers.iter().flatten().count() as u64 != st[0]
            {
                return Err(format!("prefilter outputs {out:?} for frame {frame:?}"));
            }
            // What it publishes is finite, unit where it says so.
            if let Some(s) = &out.sun {
                let n = s.s_body_unit.iter().map(|c| c * c).sum::<f64>().sqrt();
                if !s.all_finite() || (s.valid != 0 && (n - 1.0).abs() > 1e-9) {
                    return Err(format!("sun vector {s:?}"));
                }
            }
            if let Some(m) = &out.mag
                && !m.all_finite()
            {
                return Err(format!("mag vector {m:?}"));
            }
            for q in out.star_trackers.iter().flatten() {
                let n = q
                    .q_body_from_eci_wxyz
                    .iter()
                    .map(|c| c * c)
                    .sum::<f64>()
                    .sqrt();
                if !q.all_finite() || (n - 1.0).abs() > 1e-9 || q.q_body_from_eci_wxyz[0] < 0.0 {
                    return Err(format!("star-tracker quaternion {q:?}"));
                }
            }
        }
    }
    check_guard(&l, "sensor_frame", &guard.counts(), handed)?;
    l.closed()?;
    Ok(l)
}

// ---------------------------------------------------------------------------------------------
// aods-orbit-ukf
// ---------------------------------------------------------------------------------------------

fn orbit_output_finite(o: &mission::OrbitOutput) -> bool {
    finite(o.r_eci_m.iter().copied())
        && finite(o.v_eci_m_s.iter().copied())
        && finite(o.covariance.iter().copied())
}

fn drive_orbit(script: &Script) -> Result<Ledger, String> {
    let scenario = fuzz::scenario(&script.scenario);
    let epoch = scenario.epoch().map_err(|e| e.to_string())?;
    let mut stage = OrbitStage::new(&scenario, epoch).map_err(|e| e.to_string())?;
    let mut guard = InputGuard::new();
    let mut l = Ledger::default();
    let mut handed = 0u64;
    for step in &script.steps {
        let mut fix = None;
        for s in &step.samples {
            l.offered += 1;
            let Payload::Fix(f) = s.payload else {
                unreachable!()
            };
            match guard.check(&s.header, &f, step.t_ns) {
                Ok(()) => {
                    handed += 1;
                    if fix.is_some() {
                        l.put("counted: fix dropped for a later one in the step (main.rs fixes_dropped, logged at exit)");
                    }
                    fix = Some(wire::gps_measurement(&f));
                }
                Err(r) => l.put(&rejection_bucket("gps_fix", r)),
            }
        }
        let before = stage.fixes();
        let refused_before = stage.steps_refused();
        let result = stage.step(fuzz::step_epoch(step.t_ns), fix.as_ref());
        let after = stage.fixes();
        let deltas = [
            ("accepted: fix used", after.used - before.used),
            ("counted: orbit fixes.gated", after.gated - before.gated),
            (
                "counted: orbit fixes.refused",
                after.refused - before.refused,
            ),
            (
                "counted: orbit fixes.skipped",
                after.skipped - before.skipped,
            ),
        ];
        let total: u64 = deltas.iter().map(|(_, d)| d).sum();
        if total != u64::from(fix.is_some()) {
            return Err(format!("fix counts rose by {deltas:?} for fix {fix:?}"));
        }
        for (bucket, d) in deltas {
            if d == 1 {
                l.put(bucket);
            }
        }
        if (stage.steps_refused() - refused_before) != u64::from(result.refused.is_some()) {
            return Err(format!("steps_refused vs {:?}", result.refused));
        }
        if let Some(e) = &result.refused {
            l.note(&format!("orbit steps refused: {}", reason(e)), 1);
        }
        if let Some(o) = &result.output
            && !orbit_output_finite(o)
        {
            return Err(format!("orbit output not finite: {o:?}"));
        }
        if let Some(o) = stage.last_output()
            && !orbit_output_finite(o)
        {
            return Err(format!("orbit state not finite: {o:?}"));
        }
        if let Some((_, payload)) = wire::orbit_estimate(&result) {
            if !payload.all_finite() {
                return Err(format!("published orbit estimate not finite: {payload:?}"));
            }
            l.note("orbit estimates published", 1);
        }
        if result.nis.is_some_and(|n| !n.is_finite()) {
            return Err(format!("fix NIS {:?}", result.nis));
        }
    }
    check_guard(&l, "gps_fix", &guard.counts(), handed)?;
    l.closed()?;
    Ok(l)
}

// ---------------------------------------------------------------------------------------------
// aods-attitude-ukf
// ---------------------------------------------------------------------------------------------

fn outcome_bucket(o: &Result<UpdateOutcome, AttitudeError>) -> &'static str {
    match o {
        Ok(UpdateOutcome::Accepted { .. }) => "accepted: measurement update",
        Ok(UpdateOutcome::Gated { .. }) => "counted: filter gated",
        Ok(UpdateOutcome::SkippedEclipse) => "counted: filter skipped_eclipse",
        Ok(UpdateOutcome::SkippedCoarse) => "counted: filter skipped_coarse",
        Err(AttitudeError::ImplausibleState { .. }) => "counted: filter rolled_back",
        Err(_) => "counted: filter invalid",
    }
}

fn sensor_total(c: &attitude_ukf::filter::SensorCounters) -> u64 {
    c.accepted + c.gated + c.invalid + c.rolled_back + c.skipped_eclipse + c.skipped_coarse
}

/// Measurement slots of one attitude step: sun, magnetometer, frame tracker, boom tracker.
const SLOTS: [&str; 4] = ["sun", "magnetometer", "star tracker 0", "star tracker 1"];

fn drive_attitude(script: &Script) -> Result<Ledger, String> {
    let scenario = fuzz::scenario(&script.scenario);
    let mut stage = AttitudeStage::new(&scenario).map_err(|e| e.to_string())?;
    let mut guards: [InputGuard; 4] = Default::default();
    let mut handed = [0u64; 4];
    let mut l = Ledger::default();
    let mut have_orbit = false;
    for step in &script.steps {
        let t_ns = step.t_ns;
        let mut inputs = AttitudeInputs::default();
        // Which measurement slots hold a sample of this step (the latest one wins).
        let mut pending = [false; 4];
        let supersede = |l: &mut Ledger, pending: &mut [bool; 4], i: usize| {
            if pending[i] {
                l.put(&format!(
                    "uncounted: {} sample superseded by a later one in the step (mission/src/attitude.rs AttitudeInputs::add_*)",
                    SLOTS[i]
                ));
            }
            pending[i] = true;
        };
        // main.rs: sun, mag, star tracker, orbit, each drained through its guard.
        for (g, topic) in [(0, 7), (1, 8), (2, 9), (3, 10)] {
            for s in step.samples.iter().filter(|s| s.payload.topic() == topic) {
                l.offered += 1;
                let checked = match &s.payload {
                    Payload::Sun(p) => guards[g].check(&s.header, p, t_ns),
                    Payload::Mag(p) => guards[g].check(&s.header, p, t_ns),
                    Payload::StarTracker(p) => guards[g].check(&s.header, p, t_ns),
                    Payload::Orbit(p) => guards[g].check(&s.header, p, t_ns),
                    _ => unreachable!(),
                };
                if let Err(r) = checked {
                    l.put(&rejection_bucket(fuzz::TOPICS[topic], r));
                    continue;
                }
                handed[g] += 1;
                match &s.payload {
                    Payload::Sun(p) => {
                        inputs.add_sun(p);
                        if p.valid != 0 {
                            supersede(&mut l, &mut pending, 0);
                        } else {
                            l.put("not a measurement: sun vector marked invalid (eclipse beat)");
                        }
                    }
                    Payload::Mag(p) => {
                        inputs.add_mag(p);
                        supersede(&mut l, &mut pending, 1);
                    }
                    Payload::StarTracker(p) => match inputs.add_star_tracker(p) {
                        Ok(()) => supersede(&mut l, &mut pending, 2 + usize::from(p.tracker_index)),
                        Err(_) => l.put(
                            "counted: star-tracker quaternion not used (unknown index, logged)",
                        ),
                    },
                    Payload::Orbit(p) => {
                        stage.set_orbit_estimate(s.header.t_valid_ns, p);
                        l.put("accepted: orbit estimate taken (the latest is used)");
                        have_orbit = true;
                    }
                    _ => unreachable!(),
                }
            }
        }
        let counters_before = *stage.counters();
        let filter_before = *stage.filter().counters();
        let was_initialised = stage.filter().is_initialised();
        let result = stage.step(fuzz::step_epoch(t_ns), &inputs, None);
        let counters_after = *stage.counters();
        let filter_after = *stage.filter().counters();
        let without_reference =
            counters_after.steps_without_reference - counters_before.steps_without_reference;
        let refused = counters_after.steps_refused - counters_before.steps_refused;
        if result.refused.is_some() != (without_reference + refused == 1) {
            return Err(format!(
                "refused {:?} but counters rose by {without_reference} + {refused}",
                result.refused
            ));
        }
        // The fate of each pending measurement.
        let report = &result.report;
        let mut fates: [Option<&str>; 4] = [None; 4];
        let n_pending = pending.iter().filter(|p| **p).count() as u64;
        if !have_orbit {
            for (i, p) in pending.iter().enumerate() {
                if *p {
                    fates[i] = Some(
                        "uncounted: measurement before any orbit estimate (mission/src/attitude.rs step: no position, nothing counted)",
                    );
                }
            }
        } else if without_reference == 1 {
            fates = pending.map(|p| p.then_some("counted (per step): steps_without_reference"));
        } else if refused == 1 {
            fates = pending.map(|p| p.then_some("counted (per step): attitude steps_refused"));
        } else if !was_initialised {
            let started = result.started;
            for (i, p) in pending.iter().enumerate() {
                if !*p {
                    continue;
                }
                let used = match started {
                    Some(attitude_ukf::InitSource::StarTracker) => {
                        // The frame tracker's sample if there was one, else the boom's.
                        (i == 2) || (i == 3 && !pending[2])
                    }
                    Some(attitude_ukf::InitSource::Quest) => i < 2,
                    None => false,
                };
                fates[i] = Some(if used {
                    "accepted: used to start the filter"
                } else if started.is_some() {
                    "uncounted: measurement not used by the filter's start (mission/src/attitude.rs filter_step, initialise)"
                } else {
                    "uncounted: filter not started from this step's measurements (mission/src/attitude.rs filter_step: waits, nothing counted)"
                });
            }
        } else {
            // The filter ran.
            let reinit_all = report.reinitialised.is_some()
                && report.sun.is_none()
                && report.magnetometer.is_none()
                && report.star_tracker.is_none()
                && report.vector_pair.is_none();
            let outcomes = [
                report.sun.as_ref(),
                report.magnetometer.as_ref(),
                report.star_tracker.as_ref(),
                result.boom.as_ref(),
            ];
            for (i, p) in pending.iter().enumerate() {
                if !*p {
                    if outcomes[i].is_some() {
                        return Err(format!("outcome for an absent {}", SLOTS[i]));
                    }
                    continue;
                }
                fates[i] = Some(match (outcomes[i], &report.vector_pair) {
                    (Some(o), _) => outcome_bucket(o),
                    (None, Some(o)) if i < 2 => match o {
                        Ok(UpdateOutcome::Accepted { .. }) => {
                            "accepted: update as a sun-magnetometer pair"
                        }
                        other => outcome_bucket(other),
                    },
                    (None, _) if i < 2 && report.reinitialised.is_some() => {
                        "accepted: used to re-initialise the filter"
                    }
                    (None, _) if reinit_all => {
                        "uncounted: measurement dropped at a re-initialisation after a failed prediction (attitude-ukf filter.rs step)"
                    }
                    (None, _) => {
                        return Err(format!("{} without an outcome: {report:?}", SLOTS[i]));
                    }
                });
            }
            // The filter's counters agree with the outcomes reported.
            let counted = [
                (
                    sensor_total(&filter_after.sun) - sensor_total(&filter_before.sun),
                    u64::from(report.sun.is_some()),
                ),
                (
                    sensor_total(&filter_after.magnetometer)
                        - sensor_total(&filter_before.magnetometer),
                    u64::from(report.magnetometer.is_some()),
                ),
                (
                    sensor_total(&filter_after.star_tracker)
                        - sensor_total(&filter_before.star_tracker),
                    u64::from(report.star_tracker.is_some()) + u64::from(result.boom.is_some()),
                ),
                (
                    sensor_total(&filter_after.vector_pair)
                        - sensor_total(&filter_before.vector_pair),
                    u64::from(report.vector_pair.is_some()),
                ),
            ];
            for (n, (got, want)) in counted.iter().enumerate() {
                // A sun-magnetometer pair that is gated and then re-initialises the filter is
                // counted as gated (`vector_pair.gated`) and not reported (the step returns
                // the re-initialisation): the same two samples under two names.
                let pair_then_reinit = n == 3
                    && (*got, *want) == (1, 0)
                    && report.reinitialised == Some(attitude_ukf::InitSource::Quest)
                    && filter_after.vector_reinitialisations
                        == filter_before.vector_reinitialisations + 1;
                if pair_then_reinit {
                    l.note("sun-magnetometer pair counted as gated, then used to re-initialise (two counters, attitude-ukf filter.rs step)", 1);
                } else if got != want {
                    return Err(format!(
                        "filter counters of sensor {n} rose by {got}, outcomes reported {want}: {report:?}"
                    ));
                }
            }
        }
        let mut placed = 0u64;
        for f in fates.iter().flatten() {
            l.put(f);
            placed += 1;
        }
        if placed != n_pending {
            return Err(format!("{n_pending} measurements, {placed} fates"));
        }
        // Every state and everything published is finite.
        if let Some(e) = stage.estimate() {
            let ok = finite(e.q_body_from_eci.coords.iter().copied())
                && finite(e.omega_body_rad_s.iter().copied())
                && finite(e.mag_bias_nt.iter().copied())
                && finite(e.covariance.iter().copied());
            if !ok {
                return Err(format!("attitude estimate not finite: {e:?}"));
            }
            let payload = wire::attitude_estimate(&e, &result.updates, result.fresh);
            if !payload.all_finite() {
                return Err(format!(
                    "published attitude estimate not finite: {payload:?}"
                ));
            }
            l.note("attitude estimates published", 1);
        }
        if let Some(o) = &result.orbit_now
            && !orbit_output_finite(o)
        {
            return Err(format!("orbit moved to the step not finite: {o:?}"));
        }
        if let Some(e) = &result.refused {
            l.note(&format!("attitude steps refused: {}", reason(e)), 1);
        }
        l.note("attitude steps", 1);
    }
    for (g, topic) in [(0, 7), (1, 8), (2, 9), (3, 10)] {
        check_guard(&l, fuzz::TOPICS[topic], &guards[g].counts(), handed[g])?;
    }
    l.closed()?;
    Ok(l)
}

fn drive(service: &str, script: &Script) -> Result<Ledger, String> {
    match service {
        "sensor-acquisition" => drive_acquisition(script),
        "prefilter" => drive_prefilter(script),
        "orbit-ukf" => drive_orbit(script),
        "attitude-ukf" => drive_attitude(script),
        other => Err(format!("unknown service {other}")),
    }
}

// ---------------------------------------------------------------------------------------------
// The generator: a plan over the recording, resolved into a script
// ---------------------------------------------------------------------------------------------

const SPECIALS: [f64; 18] = [
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    5e-324,
    -2.225e-308,
    f64::MIN_POSITIVE,
    1e300,
    -1e300,
    f64::MAX,
    f64::MIN,
    -0.0,
    0.0,
    1e-12,
    1.0,
    -1.0,
    1e6,
    65_536.0,
];

/// Factors applied to a whole vector (unit vectors and quaternions that are not unit).
const SCALES: [f64; 10] = [
    0.0,
    1e-12,
    0.5,
    1.0005,
    2.0,
    1e6,
    -1.0,
    1e300,
    1e-300,
    1.0 + 1e-3,
];

#[derive(Clone, Debug)]
enum HeaderMut {
    /// Another producer: one of a few fixed instance ids (a restart, a second publisher), or
    /// an arbitrary one.
    Producer(u64),
    /// The previous sequence number again (a duplicate).
    SeqRepeat,
    /// An earlier sequence number.
    SeqBack(u64),
    /// An arbitrary sequence number (corruption).
    SeqAny(u64),
    /// The valid time shifted by this many ns.
    Shift(i64),
    /// An arbitrary valid time.
    TimeAny(i64),
}

#[derive(Clone, Debug)]
enum PayloadMut {
    /// Every byte arbitrary (a splitmix64 stream from this seed).
    Bits(u64),
    /// One `f64` field (index modulo their number) replaced.
    Field(usize, f64),
    /// One `u8` field (index modulo their number) replaced.
    Flag(usize, u8),
    /// A run of 3 or 4 `f64` fields (a vector or quaternion, index modulo) scaled.
    Scale(usize, f64),
}

#[derive(Clone, Debug)]
enum Op {
    Keep,
    Drop,
    Duplicate,
    Header(HeaderMut),
    Payload(PayloadMut),
    Both(HeaderMut, PayloadMut),
}

/// An extra sample: a topic of the service (index modulo), the payload of another recorded
/// step (`base`) or arbitrary bytes, mutated, with a mutated header.
#[derive(Clone, Debug)]
struct Injection {
    topic: usize,
    base: usize,
    header: Option<HeaderMut>,
    payload: PayloadMut,
}

#[derive(Clone, Debug)]
struct Plan {
    every_fix: bool,
    start: usize,
    steps: Vec<(Vec<Op>, Vec<Injection>)>,
}

fn special() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => (0..SPECIALS.len()).prop_map(|i| SPECIALS[i]),
        1 => any::<u64>().prop_map(f64::from_bits),
        1 => -1e7f64..1e7,
    ]
}

fn header_mut() -> impl Strategy<Value = HeaderMut> {
    let s = 1_000_000_000i64;
    prop_oneof![
        3 => prop_oneof![Just(1u64), Just(2), Just(3), Just(fuzz::SIM_ID + 1), any::<u64>()]
            .prop_map(HeaderMut::Producer),
        2 => Just(HeaderMut::SeqRepeat),
        2 => (1u64..5).prop_map(HeaderMut::SeqBack),
        // Rare: a corrupted sequence number of the live producer silences its input (a
        // finding, see docs/results.md), which would hide the rest of the case.
        1 => prop_oneof![Just(u64::MAX), Just(0u64), any::<u64>()].prop_map(HeaderMut::SeqAny),
        4 => prop_oneof![
            Just(-s),
            Just(-1),
            Just(1),
            Just(s - 1),
            Just(s),
            Just(s + 1),
            Just(-3600 * s),
            Just(3600 * s),
            (-5 * s..5 * s)
        ]
        .prop_map(HeaderMut::Shift),
        1 => prop_oneof![Just(i64::MIN), Just(i64::MAX), Just(0i64), any::<i64>()]
            .prop_map(HeaderMut::TimeAny),
    ]
}

fn payload_mut() -> impl Strategy<Value = PayloadMut> {
    prop_oneof![
        2 => any::<u64>().prop_map(PayloadMut::Bits),
        4 => (any::<usize>(), special()).prop_map(|(i, v)| PayloadMut::Field(i, v)),
        1 => (any::<usize>(), prop_oneof![Just(0u8), Just(1), Just(2), Just(255), any::<u8>()])
            .prop_map(|(i, v)| PayloadMut::Flag(i, v)),
        3 => (any::<usize>(), (0..SCALES.len()).prop_map(|i| SCALES[i]))
            .prop_map(|(i, f)| PayloadMut::Scale(i, f)),
    ]
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        24 => Just(Op::Keep),
        1 => Just(Op::Drop),
        1 => Just(Op::Duplicate),
        2 => header_mut().prop_map(Op::Header),
        4 => payload_mut().prop_map(Op::Payload),
        1 => (header_mut(), payload_mut()).prop_map(|(h, p)| Op::Both(h, p)),
    ]
}

fn injection() -> impl Strategy<Value = Injection> {
    (
        any::<usize>(),
        any::<usize>(),
        prop::option::weighted(0.5, header_mut()),
        payload_mut(),
    )
        .prop_map(|(topic, base, header, payload)| Injection {
            topic,
            base,
            header,
            payload,
        })
}

/// Where a case starts in the recording: anywhere, or (`near_fixes`) a little before one of
/// the recording's GPS windows (steps 39-90, 945-990 and 1842-1890), so that the orbit
/// filter starts and takes fixes within the case.
fn start(max_steps: usize, near_fixes: bool) -> BoxedStrategy<usize> {
    if near_fixes {
        prop_oneof![25usize..80, 930usize..985, 1830usize..1885].boxed()
    } else {
        (30..fuzz::RECORDED_STEPS - max_steps).boxed()
    }
}

fn plan(max_steps: usize, near_fixes: bool) -> impl Strategy<Value = Plan> {
    (
        any::<bool>(),
        start(max_steps, near_fixes),
        prop::collection::vec(
            (
                prop::collection::vec(op(), 0..6),
                prop::collection::vec(injection(), 0..3),
            ),
            1..max_steps,
        ),
    )
        .prop_map(|(every_fix, start, steps)| Plan {
            every_fix,
            start,
            steps,
        })
}

fn splitmix(seed: u64, n: usize) -> Vec<u8> {
    let mut x = seed;
    let mut out = Vec::with_capacity(n + 8);
    while out.len() < n {
        x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        out.extend_from_slice(&z.to_le_bytes());
    }
    out
}

fn mutate_payload(p: &Payload, m: &PayloadMut) -> Payload {
    let topic = p.topic();
    let (n_u8, n_f64) = Payload::shape(topic);
    match m {
        PayloadMut::Bits(seed) => {
            let bytes = splitmix(*seed, 8 * n_f64 + n_u8 + 8);
            Payload::read(topic, &mut fuzz::Bytes::new(&bytes))
        }
        PayloadMut::Field(i, v) if n_f64 > 0 => {
            p.edited(|t| t[n_u8 + i % n_f64] = fuzz::write_f64(*v))
        }
        PayloadMut::Flag(i, v) if n_u8 > 0 => p.edited(|t| t[i % n_u8] = v.to_string()),
        PayloadMut::Scale(i, f) if n_f64 > 0 => p.edited(|t| {
            // Runs aligned on the payload's vectors: 4 for quaternions, 3 otherwise.
            let run = if matches!(topic, 2 | 9) { 4 } else { 3 };
            let start = n_u8 + (i % n_f64.div_ceil(run)) * run;
            for tok in t
                .iter_mut()
                .skip(start)
                .take(run)
                .take(n_u8 + n_f64 - start)
            {
                let v = fuzz::read_f64(tok).unwrap_or(0.0) * f;
                *tok = fuzz::write_f64(v);
            }
        }),
        _ => *p,
    }
}

/// The sequence counters of the producers, per topic and producer instance.
#[derive(Default)]
struct Producers(BTreeMap<(usize, u64), u64>);

impl Producers {
    fn next(&mut self, topic: usize, producer: u64) -> u64 {
        let c = self.0.entry((topic, producer)).or_default();
        *c += 1;
        *c - 1
    }
    fn last(&self, topic: usize, producer: u64) -> u64 {
        self.0
            .get(&(topic, producer))
            .map_or(0, |c| c.saturating_sub(1))
    }
    fn header(
        &mut self,
        topic: usize,
        producer: u64,
        t_valid_ns: i64,
        t_ns: i64,
        m: Option<&HeaderMut>,
    ) -> SampleHeader {
        let mut h = SampleHeader {
            sequence: 0,
            t_valid_ns,
            t_published_ns: t_ns,
            producer_instance_id: producer,
        };
        match m {
            Some(HeaderMut::Producer(p)) => {
                h.producer_instance_id = *p;
                h.sequence = self.next(topic, *p);
            }
            Some(HeaderMut::SeqRepeat) => h.sequence = self.last(topic, producer),
            Some(HeaderMut::SeqBack(d)) => {
                h.sequence = self.last(topic, producer).saturating_sub(*d)
            }
            Some(HeaderMut::SeqAny(s)) => h.sequence = *s,
            Some(HeaderMut::Shift(d)) => {
                h.sequence = self.next(topic, producer);
                h.t_valid_ns = t_valid_ns.saturating_add(*d);
            }
            Some(HeaderMut::TimeAny(t)) => {
                h.sequence = self.next(topic, producer);
                h.t_valid_ns = *t;
            }
            None => h.sequence = self.next(topic, producer),
        }
        h
    }
}

/// The script a plan makes for `service`.
fn resolve(service: &str, plan: &Plan) -> Script {
    let recording = fuzz::recording();
    let topics = fuzz::service_topics(service);
    let mut producers = Producers::default();
    let mut steps = Vec::new();
    for (k, (ops, injections)) in plan.steps.iter().enumerate() {
        let rec: &RecordedStep = &recording[plan.start + k];
        let t_ns = rec.t_ns;
        let mut samples = Vec::new();
        for (n, (producer, t_valid, payload)) in
            fuzz::valid_samples(service, rec).iter().enumerate()
        {
            let topic = payload.topic();
            let op = ops.get(n).unwrap_or(&Op::Keep);
            let (hm, pm) = match op {
                Op::Keep => (None, None),
                Op::Drop => continue,
                Op::Duplicate => {
                    let header = producers.header(topic, *producer, *t_valid, t_ns, None);
                    samples.push(Sample {
                        header,
                        payload: *payload,
                    });
                    samples.push(Sample {
                        header,
                        payload: *payload,
                    });
                    continue;
                }
                Op::Header(h) => (Some(h), None),
                Op::Payload(p) => (None, Some(p)),
                Op::Both(h, p) => (Some(h), Some(p)),
            };
            let header = producers.header(topic, *producer, *t_valid, t_ns, hm);
            let payload = pm.map_or(*payload, |m| mutate_payload(payload, m));
            samples.push(Sample { header, payload });
        }
        for inj in injections {
            let topic = topics[inj.topic % topics.len()];
            // A valid payload of that topic from another step, else arbitrary bytes.
            let base_rec = &recording[inj.base % recording.len()];
            let base = fuzz::valid_samples(service, base_rec)
                .into_iter()
                .find(|(_, _, p)| p.topic() == topic);
            let (producer, payload) = match base {
                Some((producer, _, p)) => (producer, mutate_payload(&p, &inj.payload)),
                None => {
                    let seed = match inj.payload {
                        PayloadMut::Bits(s) => s,
                        _ => inj.base as u64,
                    };
                    let bytes = splitmix(seed, 400);
                    let producer = fuzz::valid_samples(service, rec)
                        .first()
                        .map_or(1, |(p, _, _)| *p);
                    (
                        producer,
                        Payload::read(topic, &mut fuzz::Bytes::new(&bytes)),
                    )
                }
            };
            let header = producers.header(topic, producer, t_ns, t_ns, inj.header.as_ref());
            samples.push(Sample { header, payload });
        }
        steps.push(Step { t_ns, samples });
    }
    Script {
        scenario: if plan.every_fix {
            "seam-every-fix"
        } else {
            "seam"
        }
        .into(),
        steps,
    }
}

// ---------------------------------------------------------------------------------------------
// Runs
// ---------------------------------------------------------------------------------------------

fn failure_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures")
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus")
}

/// Runs `cases` generated scripts of `service` (at most `max_steps` steps each); returns the
/// summed ledger. A failure is shrunk by proptest, saved as a corpus file and reported.
fn run_service(service: &'static str, max_steps: usize, near_fixes: bool) -> Ledger {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        max_shrink_iters: 2_000,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let totals = std::cell::RefCell::new(Ledger::default());
    let result = runner.run(&plan(max_steps, near_fixes), |plan| {
        let script = resolve(service, &plan);
        let ledger = drive(service, &script).map_err(TestCaseError::fail)?;
        totals.borrow_mut().add(&ledger);
        Ok(())
    });
    if let Err(e) = result {
        let detail = match &e {
            TestError::Fail(reason, plan) => {
                let script = resolve(service, plan);
                let dir = failure_dir();
                let _ = std::fs::create_dir_all(&dir);
                let path = dir.join(format!("{service}-{}.txt", std::process::id()));
                let text = script.to_text(service, &format!("failed: {reason}"));
                let _ = std::fs::write(&path, text);
                format!("{reason}; script written to {}", path.display())
            }
            TestError::Abort(reason) => format!("aborted: {reason}"),
        };
        panic!("{service}: {detail}");
    }
    let totals = totals.into_inner();
    report(service, &totals);
    totals
}

fn report(service: &str, l: &Ledger) {
    let mut text = format!(
        "{service}: {} cases, {} samples offered\n",
        cases(),
        l.offered
    );
    for (k, v) in &l.buckets {
        text += &format!("  {v:>10}  {k}\n");
    }
    for (k, v) in &l.info {
        text += &format!("  {v:>10}  ({k})\n");
    }
    println!("{text}");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-report");
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join(format!("{service}.txt")), text);
}

#[test]
fn sensor_acquisition_inputs_fuzzed() {
    run_service("sensor-acquisition", 30, false);
}

#[test]
fn prefilter_inputs_fuzzed() {
    run_service("prefilter", 30, false);
}

#[test]
fn orbit_ukf_inputs_fuzzed() {
    run_service("orbit-ukf", 60, true);
}

#[test]
fn attitude_ukf_inputs_fuzzed() {
    run_service("attitude-ukf", 40, false);
}

/// Every committed corpus file replays without a panic, with finite states and the ledger
/// closed.
#[test]
fn corpus_replays_cleanly() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("corpus directory")
        .flat_map(|service_dir| {
            std::fs::read_dir(service_dir.expect("entry").path())
                .into_iter()
                .flatten()
                .map(|e| e.expect("entry").path())
        })
        .filter(|p| p.extension().is_some_and(|e| e == "txt"))
        .collect();
    files.sort();
    assert!(files.len() >= 8, "corpus has {} files", files.len());
    for path in &files {
        let text = std::fs::read_to_string(path).expect("readable");
        let (service, script) =
            Script::from_text(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        // The text form is exact: parse(write(script)) == script.
        let again = Script::from_text(&script.to_text(&service, ""))
            .expect("round trip")
            .1;
        assert!(
            format!("{again:?}") == format!("{script:?}"),
            "{}: text round trip",
            path.display()
        );
        let ledger = drive(&service, &script).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(ledger.offered > 0, "{}: empty", path.display());
    }
}

/// Writes the seed corpus (run by hand: `cargo test -p bus --test fuzz_inputs -- --ignored
/// write_seed_corpus`): per service, a clean stretch of the recording, every special value in
/// every field, header pathologies, and arbitrary bytes.
#[test]
#[ignore = "writes tests/fuzz-corpus; run by hand when the seeds change"]
fn write_seed_corpus() {
    let recording = fuzz::recording();
    for service in fuzz::SERVICES {
        let dir = corpus_dir().join(service);
        std::fs::create_dir_all(&dir).expect("corpus dir");
        // Starts: the first GPS window (orbit filter start, attitude start in eclipse) and a
        // sunlit stretch.
        let seeds: Vec<(&str, &str, Plan)> = vec![
            (
                "clean-first-window",
                "the recording unchanged, steps 35-94 (the first GPS window)",
                Plan {
                    every_fix: false,
                    start: 35,
                    steps: vec![(vec![], vec![]); 60],
                },
            ),
            (
                "clean-sunlit",
                "the recording unchanged, steps 940-999 (sunlit, second GPS window)",
                Plan {
                    every_fix: true,
                    start: 940,
                    steps: vec![(vec![], vec![]); 60],
                },
            ),
            (
                "special-values",
                "each special value in each f64 field in turn, one valid sample mutated per step",
                Plan {
                    every_fix: true,
                    start: 38,
                    steps: (0..SPECIALS.len() * 4)
                        .map(|k| {
                            (
                                vec![Op::Payload(PayloadMut::Field(
                                    k / SPECIALS.len() + 7 * k,
                                    SPECIALS[k % SPECIALS.len()],
                                ))],
                                vec![],
                            )
                        })
                        .collect(),
                },
            ),
            (
                "not-unit",
                "every vector and quaternion scaled by each factor in turn",
                Plan {
                    every_fix: true,
                    start: 945,
                    steps: (0..SCALES.len() * 4)
                        .map(|k| {
                            (
                                vec![
                                    Op::Payload(PayloadMut::Scale(
                                        k / SCALES.len(),
                                        SCALES[k % SCALES.len()]
                                    ));
                                    4
                                ],
                                vec![],
                            )
                        })
                        .collect(),
                },
            ),
            (
                "headers",
                "duplicates, reordering, times ahead and behind, restarts and a corrupted sequence number",
                Plan {
                    every_fix: false,
                    start: 40,
                    steps: vec![
                        (vec![Op::Duplicate], vec![]),
                        (vec![Op::Header(HeaderMut::SeqRepeat)], vec![]),
                        (vec![Op::Header(HeaderMut::Shift(1_000_000_001))], vec![]),
                        (vec![Op::Header(HeaderMut::Shift(1_000_000_000))], vec![]),
                        (vec![Op::Header(HeaderMut::Shift(-1))], vec![]),
                        (vec![Op::Header(HeaderMut::TimeAny(i64::MIN))], vec![]),
                        (vec![Op::Header(HeaderMut::TimeAny(i64::MAX))], vec![]),
                        (vec![Op::Header(HeaderMut::Producer(2))], vec![]),
                        (vec![], vec![]),
                        (vec![Op::Header(HeaderMut::Producer(3))], vec![]),
                        (vec![Op::Header(HeaderMut::SeqBack(2))], vec![]),
                        (vec![], vec![]),
                        (vec![Op::Header(HeaderMut::SeqAny(u64::MAX))], vec![]),
                        (vec![], vec![]),
                        (vec![], vec![]),
                        (vec![Op::Header(HeaderMut::Producer(4))], vec![]),
                        (vec![], vec![]),
                        (vec![], vec![]),
                    ],
                },
            ),
            (
                "arbitrary-bytes",
                "every valid sample replaced by arbitrary bytes, plus two arbitrary injections per step",
                Plan {
                    every_fix: true,
                    start: 945,
                    steps: (0..40u64)
                        .map(|k| {
                            (
                                vec![Op::Payload(PayloadMut::Bits(k)); 6],
                                vec![
                                    Injection {
                                        topic: k as usize,
                                        base: 0,
                                        header: None,
                                        payload: PayloadMut::Bits(1000 + k),
                                    },
                                    Injection {
                                        topic: k as usize + 1,
                                        base: 945 + k as usize,
                                        header: None,
                                        payload: PayloadMut::Bits(2000 + k),
                                    },
                                ],
                            )
                        })
                        .collect(),
                },
            ),
        ];
        let mut seeds = seeds;
        seeds.push(("finding-corrupted-sequence", "finding: the first sample of step 2 has sequence u64::MAX and a NaN: rejected as non-finite, it still moves the guard's sequence, and every later sample of that producer is a duplicate (bus/src/guard.rs check)", Plan {
            every_fix: false,
            start: 40,
            steps: (0..20)
                .map(|k| {
                    let op = if k == 2 {
                        Op::Both(HeaderMut::SeqAny(u64::MAX), PayloadMut::Field(0, f64::NAN))
                    } else {
                        Op::Keep
                    };
                    (vec![op], vec![])
                })
                .collect(),
        }));
        if service == "orbit-ukf" {
            seeds.push(("finding-first-fix-dated-ahead", "finding: the first fix (step 39 of the recording) replaced by a valid fix of the next GPS window (tagged about 900 s ahead) with a header of the step: the orbit filter starts in the future and every later step is refused (mission/src/orbit.rs try_step; mission/tests/fuzz_findings.rs)", Plan {
                every_fix: false,
                start: 35,
                steps: (0..60)
                    .map(|k| {
                        if k == 4 {
                            (
                                vec![Op::Drop],
                                vec![Injection { topic: 0, base: 950, header: None, payload: PayloadMut::Flag(0, 0) }],
                            )
                        } else {
                            (vec![], vec![])
                        }
                    })
                    .collect(),
            }));
        }
        for (name, comment, plan) in seeds {
            let script = resolve(service, &plan);
            drive(service, &script).unwrap_or_else(|e| panic!("{service} {name}: {e}"));
            let text = script.to_text(
                service,
                &format!(
                    "seed {name}: {comment}\nwritten by write_seed_corpus (tests/fuzz_inputs.rs)"
                ),
            );
            std::fs::write(dir.join(format!("{name}.txt")), text).expect("write");
        }
    }
    let _ = recording;
}

/// Found by this fuzzing: the guard moved a producer's sequence number on with every sample
/// that was not a duplicate, rejected ones included, so one sample of the live producer with a
/// corrupted sequence number (here `u64::MAX`, with a NaN that gets it rejected) made every
/// later genuine sample a "duplicate" until the producer restarted. Now only an accepted
/// sample changes the guard's state (docs/bus-contract.md). An *accepted* sample with a
/// corrupted sequence number still silences the producer: no sequence-only rule can tell it
/// from a long gap (docs/limitations.md).
#[test]
fn a_rejected_sample_with_a_corrupted_sequence_number_does_not_silence_the_input() {
    let mut guard = InputGuard::new();
    let header = |sequence, t_valid_ns| SampleHeader {
        sequence,
        t_valid_ns,
        t_published_ns: t_valid_ns,
        producer_instance_id: 7,
    };
    let good = ipc_types::MagVector {
        b_body_nT: [20_000.0, -3_000.0, 41_000.0],
    };
    let nan = ipc_types::MagVector {
        b_body_nT: [f64::NAN, 0.0, 0.0],
    };
    let s = 1_000_000_000;
    assert_eq!(guard.check(&header(0, s), &good, s), Ok(()));
    assert_eq!(
        guard.check(&header(u64::MAX, 2 * s), &nan, 2 * s),
        Err(Rejection::NonFinite)
    );
    let later: Vec<_> = (1..10)
        .map(|k| guard.check(&header(k, (2 + k as i64) * s), &good, (2 + k as i64) * s))
        .collect();
    assert_eq!(
        later,
        vec![Ok(()); 9],
        "the genuine samples after the corrupted one"
    );
}
