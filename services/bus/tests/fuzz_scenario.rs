//! Fuzzed scenario text (issue 13 item 5): `mission::Scenario::from_toml_str` on arbitrary
//! strings, on arbitrary bytes, and on mutations of the shipped scenario
//! (`deploy/scenarios/seam.toml`: numbers replaced by NaN, infinities, 1e300, -0.0, zero,
//! negative and huge values, lines deleted, duplicated, swapped, truncated, characters
//! inserted). Every text must give `Ok` or an `Err` with a message, never a panic; every `Ok`
//! scenario must then build every stage (`Acquisition`, `PrefilterStage`, `AttitudeStage`,
//! `OrbitStage`, `sim::World`) or have it refused with an error, and the stages that build
//! run a few engine steps without a panic and with finite estimates.
//!
//! In this crate (not `mission`) because the stages' check needs `sim`, which depends on
//! `mission`. Case count: `PROPTEST_CASES` (default [`DEFAULT_CASES`]); the corpus in
//! `tests/fuzz-corpus/scenario/` is replayed by `scenario_corpus_replays_cleanly`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use acquisition::Acquisition;
use mission::{AttitudeInputs, AttitudeStage, MissionError, OrbitStage, PrefilterStage, Scenario};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestError, TestRunner};

const SEAM_TOML: &str = include_str!("../../../deploy/scenarios/seam.toml");

const DEFAULT_CASES: u32 = 256;

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES)
}

/// Byte spans of the numeric literals of a TOML text (outside strings and comments).
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    for (line_start, line) in line_starts(text) {
        let mut in_string = false;
        let bytes = line.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            let c = bytes[i];
            if c == b'"' {
                in_string = !in_string;
            } else if !in_string && c == b'#' {
                break;
            } else if !in_string
                && (c.is_ascii_digit() || c == b'-' || c == b'+')
                && (i == 0 || b" =[,{".contains(&bytes[i - 1]))
            {
                let start = i;
                while i < bytes.len()
                    && (bytes[i].is_ascii_alphanumeric() || b"+-._".contains(&bytes[i]))
                {
                    i += 1;
                }
                if line[start..i].bytes().any(|b| b.is_ascii_digit()) {
                    spans.push((line_start + start, line_start + i));
                }
                continue;
            }
            i += 1;
        }
    }
    spans
}

fn line_starts(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        out.push((at, line));
        at += line.len();
    }
    out
}

const NUMBERS: [&str; 22] = [
    "nan",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "1e300",
    "-1e300",
    "1e-320",
    "-0.0",
    "0",
    "0.0",
    "-1",
    "1",
    "2",
    "1e6",
    "99999999999999999999",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "0x10",
    "1_000",
    "1.7976931348623157e308",
];

#[derive(Clone, Debug)]
enum Mutation {
    /// The numeric literal (index modulo their number) replaced by one of [`NUMBERS`] or by an
    /// arbitrary float.
    Number(usize, usize),
    NumberAny(usize, f64),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    /// Cut the text at this fraction of its length (on a character boundary).
    Truncate(usize),
    /// Insert a character at a position (modulo the length, on a character boundary).
    Insert(usize, char),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<usize>(), 0..NUMBERS.len()).prop_map(|(i, n)| Mutation::Number(i, n)),
        2 => (any::<usize>(), any::<f64>()).prop_map(|(i, v)| Mutation::NumberAny(i, v)),
        2 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), prop_oneof![
            Just('"'), Just('['), Just(']'), Just('='), Just('\n'), Just('#'), Just('.'), Just('\0'),
            any::<char>()
        ])
        .prop_map(|(i, c)| Mutation::Insert(i, c)),
    ]
}

fn floor_boundary(text: &str, mut i: usize) -> usize {
    i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &str, m: &Mutation) -> String {
    let spans = number_spans(text);
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let replace = |i: usize, with: &str| {
        if spans.is_empty() {
            return text.to_owned();
        }
        let (a, b) = spans[i % spans.len()];
        format!("{}{with}{}", &text[..a], &text[b..])
    };
    match m {
        Mutation::Number(i, n) => replace(*i, NUMBERS[*n]),
        Mutation::NumberAny(i, v) => replace(*i, &format!("{v:?}")),
        Mutation::DeleteLine(i) if !lines.is_empty() => {
            let k = i % lines.len();
            lines
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, l)| *l)
                .collect()
        }
        Mutation::DuplicateLine(i) if !lines.is_empty() => {
            let k = i % lines.len();
            let mut out: Vec<&str> = lines.clone();
            out.insert(k, lines[k]);
            out.concat()
        }
        Mutation::SwapLines(a, b) if !lines.is_empty() => {
            let mut out = lines.clone();
            out.swap(a % lines.len(), b % lines.len());
            out.concat()
        }
        Mutation::Truncate(i) => text[..floor_boundary(text, i % (text.len() + 1))].to_owned(),
        Mutation::Insert(i, c) => {
            let at = floor_boundary(text, i % (text.len() + 1));
            format!("{}{c}{}", &text[..at], &text[at..])
        }
        _ => text.to_owned(),
    }
}

/// What happened to one text.
#[derive(Clone, Debug, Default)]
struct Tally(BTreeMap<String, u64>);

impl Tally {
    fn put(&mut self, what: String) {
        *self.0.entry(what).or_default() += 1;
    }
    fn add(&mut self, other: &Tally) {
        for (k, v) in &other.0 {
            *self.0.entry(k.clone()).or_default() += v;
        }
    }
}

fn kind(e: &MissionError) -> String {
    match e {
        MissionError::ScenarioSyntax(_) => "ScenarioSyntax".into(),
        MissionError::InvalidField { field, .. } => {
            // The table, not the exact field, to keep the report short.
            let table = field.split(['.', '[']).next().unwrap_or("");
            format!("InvalidField {table}")
        }
        other => format!("{other:?}")
            .split([' ', '(', '{'])
            .next()
            .unwrap_or("")
            .to_owned(),
    }
}

fn finite(values: impl IntoIterator<Item = f64>) -> bool {
    values.into_iter().all(f64::is_finite)
}

/// Loads `text`; an `Ok` scenario builds every stage or is refused, and runs 5 steps.
fn check_text(text: &str) -> Result<Tally, String> {
    let mut t = Tally::default();
    let scenario = match Scenario::from_toml_str(text) {
        Ok(s) => s,
        Err(e) => {
            if e.to_string().trim().is_empty() {
                return Err(format!("an error without a message: {e:?}"));
            }
            if let MissionError::InvalidField { field, reason } = &e
                && (field.is_empty() || reason.is_empty())
            {
                return Err(format!("an InvalidField without field or reason: {e:?}"));
            }
            t.put(format!("refused: {}", kind(&e)));
            return Ok(t);
        }
    };
    t.put("loaded".into());
    let refused = |t: &mut Tally, stage: &str, e: String| {
        if e.trim().is_empty() {
            return Err(format!("{stage} refused without a message"));
        }
        t.put(format!("loaded, then {stage} refused"));
        Ok(())
    };
    let epoch = match scenario.epoch() {
        Ok(e) => e,
        Err(e) => {
            refused(&mut t, "epoch", e.to_string())?;
            return Ok(t);
        }
    };
    let acquisition = Acquisition::new(mission::range_limits(&scenario));
    let prefilter = PrefilterStage::new(&scenario);
    let attitude = AttitudeStage::new(&scenario);
    let orbit = OrbitStage::new(&scenario, epoch);
    let world = sim::World::new(&scenario);
    let (mut acquisition, mut prefilter, mut attitude, mut orbit, mut world) =
        match (acquisition, prefilter, attitude, orbit, world) {
            (Ok(a), Ok(p), Ok(at), Ok(o), Ok(w)) => (a, p, at, o, w),
            (a, p, at, o, w) => {
                for (stage, e) in [
                    ("acquisition", a.err().map(|e| e.to_string())),
                    ("prefilter", p.err().map(|e| e.to_string())),
                    ("attitude stage", at.err().map(|e| e.to_string())),
                    ("orbit stage", o.err().map(|e| e.to_string())),
                    ("world", w.err().map(|e| e.to_string())),
                ] {
                    if let Some(e) = e {
                        refused(&mut t, stage, e)?;
                    }
                }
                return Ok(t);
            }
        };
    // Five engine steps (engine::Engine::step's order) on the scenario's own world.
    for k in 0..5 {
        let t_k = epoch.plus_seconds(f64::from(k) * mission::STEP_S);
        let raw: Vec<_> = match world.step(t_k) {
            Ok(samples) => samples.iter().map(sim::SensorSample::raw_reading).collect(),
            Err(e) => {
                refused(&mut t, "world step", e.to_string())?;
                return Ok(t);
            }
        };
        let cycle = acquisition.assemble(&raw);
        let pre = cycle.frame.map(|f| prefilter.step(&f)).unwrap_or_default();
        let fix = cycle.gps.map(|(_, f)| mission::wire::gps_measurement(&f));
        let step = orbit.step(t_k, fix.as_ref());
        world.set_gps_power(step.power_on);
        if let Some(o) = &step.output
            && !(finite(o.r_eci_m.iter().copied()) && finite(o.covariance.iter().copied()))
        {
            return Err(format!("orbit output not finite: {o:?}"));
        }
        if let Some((t_valid, e)) = mission::wire::orbit_estimate(&step) {
            attitude.set_orbit_estimate(t_valid, &e);
        }
        let mut inputs = AttitudeInputs::default();
        if let Some(s) = &pre.sun {
            inputs.add_sun(s);
        }
        if let Some(m) = &pre.mag {
            inputs.add_mag(m);
        }
        for q in pre.star_trackers.iter().flatten() {
            inputs
                .add_star_tracker(q)
                .map_err(|e| format!("prefilter made an unknown tracker: {e}"))?;
        }
        attitude.step(t_k, &inputs, None);
        if let Some(e) = attitude.estimate()
            && !(finite(e.q_body_from_eci.coords.iter().copied())
                && finite(e.omega_body_rad_s.iter().copied())
                && finite(e.covariance.iter().copied()))
        {
            return Err(format!("attitude estimate not finite: {e:?}"));
        }
    }
    t.put("loaded, built every stage and ran 5 steps".into());
    Ok(t)
}

/// Longest a text may take (parse, build the stages, 5 steps; about 10 ms normally): a text
/// that takes longer has found a hang, and is reported (its thread is left behind).
const TIME_LIMIT: std::time::Duration = std::time::Duration::from_secs(20);

fn check_text_in_time(text: &str) -> Result<Tally, String> {
    let (tx, rx) = std::sync::mpsc::channel();
    let owned = text.to_owned();
    std::thread::spawn(move || {
        let result = std::panic::catch_unwind(|| check_text(&owned));
        let _ = tx.send(result);
    });
    match rx.recv_timeout(TIME_LIMIT) {
        Ok(Ok(result)) => result,
        Ok(Err(panic)) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_default();
            Err(format!("panic: {what}"))
        }
        Err(_) => Err(format!("no result within {TIME_LIMIT:?} (a hang)")),
    }
}

fn run(name: &str, strategy: impl Strategy<Value = String>) {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        // A hang costs TIME_LIMIT per shrinking step.
        max_shrink_iters: 20,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let totals = std::cell::RefCell::new(Tally::default());
    let result = runner.run(&strategy, |text| {
        let tally = check_text_in_time(&text).map_err(TestCaseError::fail)?;
        totals.borrow_mut().add(&tally);
        Ok(())
    });
    if let Err(e) = result {
        let detail = match &e {
            TestError::Fail(reason, text) => {
                let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
                let _ = std::fs::create_dir_all(&dir);
                let path = dir.join(format!("scenario-{name}-{}.toml", std::process::id()));
                let _ = std::fs::write(&path, text);
                format!("{reason}; text written to {}", path.display())
            }
            TestError::Abort(reason) => format!("aborted: {reason}"),
        };
        panic!("scenario {name}: {detail}");
    }
    let totals = totals.into_inner();
    let mut text = format!("scenario {name}: {} texts\n", cases());
    for (k, v) in &totals.0 {
        text += &format!("  {v:>10}  {k}\n");
    }
    println!("{text}");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-report");
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join(format!("scenario-{name}.txt")), text);
}

#[test]
fn arbitrary_text_is_loaded_or_refused() {
    run(
        "arbitrary-text",
        prop_oneof![
            "\\PC*".prop_map(|s: String| s),
            prop::collection::vec(any::<u8>(), 0..400)
                .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
            // TOML-shaped: lines of the shipped file's keys with arbitrary values.
            prop::collection::vec(
                (
                    prop::sample::select(
                        SEAM_TOML
                            .lines()
                            .filter_map(|l| l.split('=').next())
                            .collect::<Vec<_>>()
                    ),
                    "\\PC{0,20}"
                ),
                0..40
            )
            .prop_map(|kv| kv.iter().map(|(k, v)| format!("{k}= {v}\n")).collect()),
        ],
    );
}

#[test]
fn mutated_seam_scenario_is_loaded_or_refused() {
    run(
        "mutated-seam",
        prop::collection::vec(mutation(), 1..6).prop_map(|ms| {
            ms.iter()
                .fold(SEAM_TOML.to_owned(), |text, m| apply(&text, m))
        }),
    );
}

/// Only numbers mutated (one to three of them), so that most texts still parse and reach the
/// validation and the stages.
#[test]
fn seam_scenario_with_adversarial_numbers_is_loaded_or_refused() {
    run(
        "seam-numbers",
        prop::collection::vec(
            prop_oneof![
                3 => (any::<usize>(), 0..NUMBERS.len()).prop_map(|(i, n)| Mutation::Number(i, n)),
                1 => (any::<usize>(), any::<f64>()).prop_map(|(i, v)| Mutation::NumberAny(i, v)),
            ],
            1..4,
        )
        .prop_map(|ms| {
            ms.iter()
                .fold(SEAM_TOML.to_owned(), |text, m| apply(&text, m))
        }),
    );
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus/scenario")
}

/// Every committed scenario text loads or is refused without a panic (and every `Ok` builds
/// or refuses the stages): the seeds and every text that ever failed.
#[test]
fn scenario_corpus_replays_cleanly() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("corpus directory")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 5,
        "scenario corpus has {} files",
        files.len()
    );
    let mut tally = Tally::default();
    for path in &files {
        let bytes = std::fs::read(path).expect("readable");
        let text = String::from_utf8_lossy(&bytes);
        let t = check_text_in_time(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        tally.add(&t);
    }
    println!("{tally:?}");
}

/// The seam scenario itself loads, builds every stage and runs (the mutations start from it).
#[test]
fn the_shipped_scenario_builds_every_stage() {
    let t = check_text(SEAM_TOML).expect("seam");
    assert_eq!(
        t.0.get("loaded, built every stage and ran 5 steps"),
        Some(&1),
        "{t:?}"
    );
    assert!(number_spans(SEAM_TOML).len() > 100);
}

/// Writes the seed texts of the scenario corpus (run by hand, `-- --ignored`).
#[test]
#[ignore = "writes tests/fuzz-corpus/scenario; run by hand when the seeds change"]
fn write_scenario_seeds() {
    let dir = corpus_dir();
    std::fs::create_dir_all(&dir).expect("dir");
    let altitude = SEAM_TOML.find("altitude_km = 600.0").expect("altitude");
    let seeds: Vec<(&str, String)> = vec![
        ("seam", SEAM_TOML.to_owned()),
        ("empty", String::new()),
        (
            "altitude-nan",
            SEAM_TOML.replacen("altitude_km = 600.0", "altitude_km = nan", 1),
        ),
        (
            "altitude-inf",
            SEAM_TOML.replacen("altitude_km = 600.0", "altitude_km = inf", 1),
        ),
        (
            "altitude-negative-zero",
            SEAM_TOML.replacen("altitude_km = 600.0", "altitude_km = -0.0", 1),
        ),
        (
            "altitude-1e300",
            SEAM_TOML.replacen("altitude_km = 600.0", "altitude_km = 1e300", 1),
        ),
        (
            "seed-huge-integer",
            SEAM_TOML.replacen("seed = 20140601", "seed = 99999999999999999999", 1),
        ),
        (
            "epoch-out-of-range",
            SEAM_TOML.replacen("2026-03-20T00:00:00Z", "9999-12-31T23:59:60Z", 1),
        ),
        (
            "quaternion-zero",
            SEAM_TOML.replacen(
                "q_body_from_eci = [0.8, 0.4, -0.2, 0.4]",
                "q_body_from_eci = [0.0, 0.0, 0.0, 0.0]",
                1,
            ),
        ),
        (
            "inertia-nan",
            SEAM_TOML.replacen("[[0.040, 0.0, 0.0]", "[[nan, 0.0, 0.0]", 1),
        ),
        ("truncated-mid-table", SEAM_TOML[..altitude + 5].to_owned()),
        (
            "duplicate-table",
            format!("{SEAM_TOML}\n[orbit]\naltitude_km = 700.0\n"),
        ),
        (
            "nul-byte",
            SEAM_TOML.replacen("name = \"seam\"", "name = \"se\0am\"", 1),
        ),
    ];
    for (name, text) in seeds {
        check_text(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        std::fs::write(dir.join(format!("{name}.toml")), text).expect("write");
    }
}
