//! Shared parts of the fuzzed-input tests (`fuzz_inputs.rs`): the sample script (one service's
//! input, step by step, with every header and payload spelled out), its text form (the corpus
//! format, `tests/fuzz-corpus/README.md`), payloads from arbitrary bytes, and a recording of
//! valid inputs made by the real chain (`sim::World`, acquisition, prefilter, orbit stage) so
//! that the fuzzed streams also carry samples the filters can start and run on.

#![allow(dead_code)] // each test uses its part

use std::fmt::Write as _;
use std::sync::OnceLock;

use acquisition::Acquisition;
use astro::time::Epoch;
use ipc_types::{
    GpsFix, GpsPowerCommand, MagVector, OrbitEstimate, RawGpsFix, RawMagnetometer, RawReading,
    RawStarTracker, RawSunSensors, SampleHeader, SensorFrame, StarTrackerQuat, SunVector,
};
use mission::{OrbitStage, PrefilterStage, Scenario, wire};

// ---------------------------------------------------------------------------------------------
// Payloads from a field source (bytes or corpus tokens)
// ---------------------------------------------------------------------------------------------

/// Where a payload's fields come from, in declaration order.
pub trait Src {
    fn f64(&mut self) -> f64;
    fn u8(&mut self) -> u8;
}

/// Arbitrary bytes, read little-endian field by field (a `repr(C)` payload's every bit
/// pattern, padding aside: every field is an `f64`, an `i64`/`u64` or a `u8`, all of whose bit
/// patterns are valid values). Cycles when exhausted.
pub struct Bytes<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        assert!(!bytes.is_empty());
        Self { bytes, at: 0 }
    }
    fn byte(&mut self) -> u8 {
        let b = self.bytes[self.at % self.bytes.len()];
        self.at += 1;
        b
    }
}

impl Src for Bytes<'_> {
    fn f64(&mut self) -> f64 {
        let mut b = [0u8; 8];
        for x in &mut b {
            *x = self.byte();
        }
        f64::from_le_bytes(b)
    }
    fn u8(&mut self) -> u8 {
        self.byte()
    }
}

/// Corpus tokens (`write_f64` / decimal `u8`).
pub struct Tokens<'a, I: Iterator<Item = &'a str>> {
    pub tokens: I,
    pub error: Option<String>,
}

impl<'a, I: Iterator<Item = &'a str>> Tokens<'a, I> {
    fn next(&mut self) -> &'a str {
        match self.tokens.next() {
            Some(t) => t,
            None => {
                self.error.get_or_insert_with(|| "too few fields".into());
                "0"
            }
        }
    }
}

impl<'a, I: Iterator<Item = &'a str>> Src for Tokens<'a, I> {
    fn f64(&mut self) -> f64 {
        let t = self.next();
        match read_f64(t) {
            Some(v) => v,
            None => {
                self.error.get_or_insert_with(|| format!("bad f64 {t:?}"));
                0.0
            }
        }
    }
    fn u8(&mut self) -> u8 {
        let t = self.next();
        match t.parse() {
            Ok(v) => v,
            Err(_) => {
                self.error.get_or_insert_with(|| format!("bad u8 {t:?}"));
                0
            }
        }
    }
}

/// An `f64` as a corpus token: Rust's shortest round-trip form (`inf`, `-inf`, `-0.0`,
/// subnormals exact), NaN as `nan:<hex bits>` so that its sign and payload survive.
pub fn write_f64(v: f64) -> String {
    if v.is_nan() {
        format!("nan:{:016x}", v.to_bits())
    } else {
        format!("{v:?}")
    }
}

pub fn read_f64(t: &str) -> Option<f64> {
    if let Some(hex) = t.strip_prefix("nan:") {
        return u64::from_str_radix(hex, 16).ok().map(f64::from_bits);
    }
    t.parse().ok()
}

/// A field sink (the inverse of [`Src`]).
#[derive(Default)]
pub struct Sink(pub Vec<String>);

impl Sink {
    fn f(&mut self, v: f64) {
        self.0.push(write_f64(v));
    }
    fn fs(&mut self, v: &[f64]) {
        for x in v {
            self.f(*x);
        }
    }
    fn b(&mut self, v: u8) {
        self.0.push(v.to_string());
    }
}

fn arr<const N: usize>(src: &mut impl Src) -> [f64; N] {
    std::array::from_fn(|_| src.f64())
}

/// One payload of any topic a flight service subscribes to (by value: the scripts are small).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Payload {
    RawSun(RawSunSensors),
    RawMag(RawMagnetometer),
    RawStarTracker(RawStarTracker),
    RawGps(RawGpsFix),
    PowerCommand(GpsPowerCommand),
    Frame(SensorFrame),
    Fix(GpsFix),
    Sun(SunVector),
    Mag(MagVector),
    StarTracker(StarTrackerQuat),
    Orbit(OrbitEstimate),
}

/// The topics, by their corpus names (the `aods/v1/...` topic's last part).
pub const TOPICS: [&str; 11] = [
    "raw/sun_sensors",
    "raw/magnetometer",
    "raw/star_tracker",
    "raw/gps",
    "gps_power_command",
    "sensor_frame",
    "gps_fix",
    "sun_vector",
    "mag_vector",
    "star_tracker_quat",
    "orbit_estimate",
];

impl Payload {
    pub fn topic(&self) -> usize {
        match self {
            Payload::RawSun(_) => 0,
            Payload::RawMag(_) => 1,
            Payload::RawStarTracker(_) => 2,
            Payload::RawGps(_) => 3,
            Payload::PowerCommand(_) => 4,
            Payload::Frame(_) => 5,
            Payload::Fix(_) => 6,
            Payload::Sun(_) => 7,
            Payload::Mag(_) => 8,
            Payload::StarTracker(_) => 9,
            Payload::Orbit(_) => 10,
        }
    }

    /// A payload of `topic` with every field from `src`.
    pub fn read(topic: usize, src: &mut impl Src) -> Payload {
        match topic {
            0 => Payload::RawSun(RawSunSensors {
                currents_a: arr(src),
            }),
            1 => Payload::RawMag(RawMagnetometer {
                b_body_nT: arr(src),
            }),
            2 => Payload::RawStarTracker(RawStarTracker {
                tracker_index: src.u8(),
                valid: src.u8(),
                q_body_from_eci_wxyz: arr(src),
            }),
            3 => Payload::RawGps(RawGpsFix {
                valid: src.u8(),
                r_ecef_m: arr(src),
                v_ecef_m_s: arr(src),
                gps_time_s: src.f64(),
            }),
            4 => Payload::PowerCommand(GpsPowerCommand { power_on: src.u8() }),
            5 => Payload::Frame(SensorFrame {
                sun_fresh: src.u8(),
                mag_fresh: src.u8(),
                star_tracker_fresh: [src.u8(), src.u8()],
                sun_currents_a: arr(src),
                mag_body_nT: arr(src),
                star_tracker_q_wxyz: [arr(src), arr(src)],
            }),
            6 => Payload::Fix(GpsFix {
                r_ecef_m: arr(src),
                v_ecef_m_s: arr(src),
                gps_time_s: src.f64(),
            }),
            7 => Payload::Sun(SunVector {
                valid: src.u8(),
                s_body_unit: arr(src),
            }),
            8 => Payload::Mag(MagVector {
                b_body_nT: arr(src),
            }),
            9 => Payload::StarTracker(StarTrackerQuat {
                tracker_index: src.u8(),
                q_body_from_eci_wxyz: arr(src),
            }),
            _ => Payload::Orbit(OrbitEstimate {
                stale: src.u8(),
                gps_power_on: src.u8(),
                fix_used: src.u8(),
                fix_nis: src.f64(),
                fix_innovation_position_m: arr(src),
                r_eci_m: arr(src),
                v_eci_m_s: arr(src),
                covariance_rv: arr(src),
            }),
        }
    }

    /// Every field, in the order of [`Payload::read`].
    pub fn write(&self, s: &mut Sink) {
        match self {
            Payload::RawSun(p) => s.fs(&p.currents_a),
            Payload::RawMag(p) => s.fs(&p.b_body_nT),
            Payload::RawStarTracker(p) => {
                s.b(p.tracker_index);
                s.b(p.valid);
                s.fs(&p.q_body_from_eci_wxyz);
            }
            Payload::RawGps(p) => {
                s.b(p.valid);
                s.fs(&p.r_ecef_m);
                s.fs(&p.v_ecef_m_s);
                s.f(p.gps_time_s);
            }
            Payload::PowerCommand(p) => s.b(p.power_on),
            Payload::Frame(p) => {
                s.b(p.sun_fresh);
                s.b(p.mag_fresh);
                s.b(p.star_tracker_fresh[0]);
                s.b(p.star_tracker_fresh[1]);
                s.fs(&p.sun_currents_a);
                s.fs(&p.mag_body_nT);
                s.fs(&p.star_tracker_q_wxyz[0]);
                s.fs(&p.star_tracker_q_wxyz[1]);
            }
            Payload::Fix(p) => {
                s.fs(&p.r_ecef_m);
                s.fs(&p.v_ecef_m_s);
                s.f(p.gps_time_s);
            }
            Payload::Sun(p) => {
                s.b(p.valid);
                s.fs(&p.s_body_unit);
            }
            Payload::Mag(p) => s.fs(&p.b_body_nT),
            Payload::StarTracker(p) => {
                s.b(p.tracker_index);
                s.fs(&p.q_body_from_eci_wxyz);
            }
            Payload::Orbit(p) => {
                s.b(p.stale);
                s.b(p.gps_power_on);
                s.b(p.fix_used);
                s.f(p.fix_nis);
                s.fs(&p.fix_innovation_position_m);
                s.fs(&p.r_eci_m);
                s.fs(&p.v_eci_m_s);
                s.fs(&p.covariance_rv);
            }
        }
    }

    /// The fields as tokens (u8 fields first where the type has them).
    pub fn tokens(&self) -> Vec<String> {
        let mut s = Sink::default();
        self.write(&mut s);
        s.0
    }

    /// Number of `u8` fields (they come first in the field order) and of `f64` fields.
    pub fn shape(topic: usize) -> (usize, usize) {
        match topic {
            0 => (0, 9),
            1 => (0, 3),
            2 => (2, 4),
            3 => (1, 7),
            4 => (1, 0),
            5 => (4, 20),
            6 => (0, 7),
            7 => (1, 3),
            8 => (0, 3),
            9 => (1, 4),
            _ => (3, 46),
        }
    }

    /// The payload with its token list edited by `edit` (used by the mutations).
    pub fn edited(&self, edit: impl FnOnce(&mut Vec<String>)) -> Payload {
        let mut tokens = self.tokens();
        edit(&mut tokens);
        let mut src = Tokens {
            tokens: tokens.iter().map(String::as_str),
            error: None,
        };
        let p = Payload::read(self.topic(), &mut src);
        assert_eq!(src.error, None, "mutation kept the shape");
        p
    }
}

// ---------------------------------------------------------------------------------------------
// The script: one service's inputs, step by step
// ---------------------------------------------------------------------------------------------

/// One sample as the service's subscriber delivers it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub header: SampleHeader,
    pub payload: Payload,
}

/// One lockstep step: the receiver's time and the samples queued for it, in arrival order
/// (the service drains its topics in its own order; within a topic, this order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Step {
    pub t_ns: i64,
    pub samples: Vec<Sample>,
}

/// A whole input of one service.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Script {
    /// `seam`, or `seam` with `filter.orbit.min_fix_spacing_s` set to 0 (`seam-every-fix`),
    /// so the orbit filter's update runs on many fixes in a short script.
    pub scenario: String,
    pub steps: Vec<Step>,
}

impl Script {
    /// The corpus text (format: `tests/fuzz-corpus/README.md`).
    pub fn to_text(&self, service: &str, comment: &str) -> String {
        let mut out = String::new();
        for line in comment.lines() {
            let _ = writeln!(out, "# {line}");
        }
        let _ = writeln!(out, "service {service}");
        let _ = writeln!(out, "scenario {}", self.scenario);
        for step in &self.steps {
            let _ = writeln!(out, "step {}", step.t_ns);
            for s in &step.samples {
                let h = &s.header;
                let _ = writeln!(
                    out,
                    "{} {} {} {} {} {}",
                    TOPICS[s.payload.topic()],
                    h.producer_instance_id,
                    h.sequence,
                    h.t_valid_ns,
                    h.t_published_ns,
                    s.payload.tokens().join(" ")
                );
            }
        }
        out
    }

    /// Parses corpus text; returns the service name and the script.
    pub fn from_text(text: &str) -> Result<(String, Script), String> {
        let mut service = None;
        let mut script = Script {
            scenario: "seam".into(),
            steps: Vec::new(),
        };
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let bad = |what: &str| format!("line {}: {what}: {line:?}", n + 1);
            let mut tokens = line.split_whitespace();
            let Some(first) = tokens.next() else { continue };
            match first {
                "service" => service = tokens.next().map(str::to_owned),
                "scenario" => script.scenario = tokens.next().ok_or(bad("no name"))?.to_owned(),
                "step" => script.steps.push(Step {
                    t_ns: tokens
                        .next()
                        .and_then(|t| t.parse().ok())
                        .ok_or(bad("bad step time"))?,
                    samples: Vec::new(),
                }),
                topic_name => {
                    let topic = TOPICS
                        .iter()
                        .position(|t| *t == topic_name)
                        .ok_or(bad("unknown topic"))?;
                    let mut int = || -> Result<i128, String> {
                        tokens
                            .next()
                            .and_then(|t| t.parse::<i128>().ok())
                            .ok_or(bad("bad header"))
                    };
                    let producer = int()?;
                    let sequence = int()?;
                    let t_valid = int()?;
                    let t_published = int()?;
                    let header = SampleHeader {
                        sequence: u64::try_from(sequence).map_err(|_| bad("sequence"))?,
                        t_valid_ns: i64::try_from(t_valid).map_err(|_| bad("t_valid"))?,
                        t_published_ns: i64::try_from(t_published).map_err(|_| bad("t_pub"))?,
                        producer_instance_id: u64::try_from(producer)
                            .map_err(|_| bad("producer"))?,
                    };
                    let mut src = Tokens {
                        tokens: tokens.by_ref(),
                        error: None,
                    };
                    let payload = Payload::read(topic, &mut src);
                    if let Some(e) = src.error {
                        return Err(bad(&e));
                    }
                    if src.tokens.next().is_some() {
                        return Err(bad("too many fields"));
                    }
                    script
                        .steps
                        .last_mut()
                        .ok_or(bad("sample before the first step"))?
                        .samples
                        .push(Sample { header, payload });
                }
            }
        }
        Ok((service.ok_or("no service line")?, script))
    }
}

// ---------------------------------------------------------------------------------------------
// Scenarios and the recording of valid inputs
// ---------------------------------------------------------------------------------------------

const SEAM_TOML: &str = include_str!("../../../../deploy/scenarios/seam.toml");

/// The scenario a script names.
pub fn scenario(name: &str) -> Scenario {
    match name {
        "seam" => Scenario::from_toml_str(SEAM_TOML).expect("seam"),
        "seam-every-fix" => {
            let text = SEAM_TOML.replace("min_fix_spacing_s = 300.0", "min_fix_spacing_s = 0.0");
            assert_ne!(text, SEAM_TOML);
            Scenario::from_toml_str(&text).expect("seam-every-fix")
        }
        other => panic!("unknown script scenario {other:?}"),
    }
}

/// Producer instance ids of the recording's publishers.
pub const SIM_ID: u64 = 0x5151;
pub const ACQ_ID: u64 = 0xACC0;
pub const PRE_ID: u64 = 0x9E0F;
pub const ORBIT_ID: u64 = 0x0B17;

/// What the real chain delivered to each service at one step (valid inputs).
#[derive(Clone, Debug, Default)]
pub struct RecordedStep {
    pub t_ns: i64,
    /// aods-sensor-acquisition: the raw readings (with their latch times) and the orbit
    /// stage's power command of this step.
    pub raw: Vec<RawReading>,
    pub command: GpsPowerCommand,
    /// aods-prefilter: the sensor frame.
    pub frame: Option<SensorFrame>,
    /// aods-orbit-ukf: the GPS fix and its latch time.
    pub fix: Option<(i64, GpsFix)>,
    /// aods-attitude-ukf: the prefilter's payloads (valid at the step time) and the orbit
    /// estimate with its valid time.
    pub sun: Option<SunVector>,
    pub mag: Option<MagVector>,
    pub star_trackers: Vec<StarTrackerQuat>,
    pub orbit: Option<(i64, OrbitEstimate)>,
}

/// Steps recorded: the first GPS window (the orbit filter starts at its first fix) and beyond.
pub const RECORDED_STEPS: usize = 2000;

/// The recording of the SEAM scenario, made once per test binary.
pub fn recording() -> &'static [RecordedStep] {
    static RECORDING: OnceLock<Vec<RecordedStep>> = OnceLock::new();
    RECORDING.get_or_init(|| {
        let scenario = scenario("seam");
        let epoch = scenario.epoch().expect("epoch");
        let mut world = sim::World::new(&scenario).expect("world");
        let mut acquisition = Acquisition::new(mission::range_limits(&scenario)).expect("acq");
        let mut prefilter = PrefilterStage::new(&scenario).expect("prefilter");
        let mut orbit = OrbitStage::new(&scenario, epoch).expect("orbit");
        let mut out = Vec::with_capacity(RECORDED_STEPS);
        for k in 0..RECORDED_STEPS {
            let t = epoch.plus_seconds(k as f64 * mission::STEP_S);
            let raw: Vec<RawReading> = world
                .step(t)
                .expect("world step")
                .iter()
                .map(sim::SensorSample::raw_reading)
                .collect();
            let cycle = acquisition.assemble(&raw);
            let pre = cycle.frame.map(|f| prefilter.step(&f)).unwrap_or_default();
            let fix = cycle.gps.map(|(_, f)| wire::gps_measurement(&f));
            let step = orbit.step(t, fix.as_ref());
            world.set_gps_power(step.power_on);
            out.push(RecordedStep {
                t_ns: t.tai_ns(),
                raw,
                command: GpsPowerCommand {
                    power_on: u8::from(step.power_on),
                },
                frame: cycle.frame,
                fix: cycle.gps,
                sun: pre.sun,
                mag: pre.mag,
                star_trackers: pre.star_trackers.iter().flatten().copied().collect(),
                orbit: wire::orbit_estimate(&step),
            });
        }
        out
    })
}

/// The epoch of step `k` of the recording.
pub fn step_epoch(t_ns: i64) -> Epoch {
    Epoch::from_tai_ns(t_ns)
}

/// The raw reading as its topic's sample payload, with its latch time.
pub fn raw_payload(r: &RawReading) -> (i64, Payload) {
    match *r {
        RawReading::Sun(t, p) => (t, Payload::RawSun(p)),
        RawReading::Mag(t, p) => (t, Payload::RawMag(p)),
        RawReading::StarTracker(t, p) => (t, Payload::RawStarTracker(p)),
        RawReading::Gps(t, p) => (t, Payload::RawGps(p)),
    }
}

/// The valid samples (topic payloads with their valid times and producers) that `service`
/// receives at recorded step `k`.
pub fn valid_samples(service: &str, r: &RecordedStep) -> Vec<(u64, i64, Payload)> {
    let mut out = Vec::new();
    match service {
        "sensor-acquisition" => {
            for reading in &r.raw {
                let (t, p) = raw_payload(reading);
                out.push((SIM_ID, t, p));
            }
            out.push((ORBIT_ID, r.t_ns, Payload::PowerCommand(r.command)));
        }
        "prefilter" => {
            if let Some(f) = r.frame {
                out.push((ACQ_ID, r.t_ns, Payload::Frame(f)));
            }
        }
        "orbit-ukf" => {
            if let Some((t, f)) = r.fix {
                out.push((ACQ_ID, t, Payload::Fix(f)));
            }
        }
        "attitude-ukf" => {
            if let Some(s) = r.sun {
                out.push((PRE_ID, r.t_ns, Payload::Sun(s)));
            }
            if let Some(m) = r.mag {
                out.push((PRE_ID, r.t_ns, Payload::Mag(m)));
            }
            for q in &r.star_trackers {
                out.push((PRE_ID, r.t_ns, Payload::StarTracker(*q)));
            }
            if let Some((t, o)) = r.orbit {
                out.push((ORBIT_ID, t, Payload::Orbit(o)));
            }
        }
        other => panic!("unknown service {other:?}"),
    }
    out
}

/// The topics each service subscribes to.
pub fn service_topics(service: &str) -> &'static [usize] {
    match service {
        "sensor-acquisition" => &[0, 1, 2, 3, 4],
        "prefilter" => &[5],
        "orbit-ukf" => &[6],
        "attitude-ukf" => &[7, 8, 9, 10],
        other => panic!("unknown service {other:?}"),
    }
}

pub const SERVICES: [&str; 4] = [
    "sensor-acquisition",
    "prefilter",
    "orbit-ukf",
    "attitude-ukf",
];
