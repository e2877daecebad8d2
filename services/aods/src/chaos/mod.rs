//! `aods chaos`: a fault-injection campaign against the real system, as a command.
//!
//! The system under test is a child `aods run` (a *segment*), started from this executable
//! in a domain of its own, exactly as an operator starts it. The campaign watches it from the
//! outside: the child's stderr (the supervisor's `exited` / `restarted` lines, the services'
//! silence warnings) and a node of its own in the run's domain (`aods-chaos`: the truth, both
//! estimates and every health report), every event stamped on arrival on `CLOCK_MONOTONIC`.
//!
//! Faults, one at a time, at random (seeded) gaps after the previous one recovered, into random
//! services, the simulator included: SIGKILL; SIGTERM; SIGSTOP held 0.5-3 s, then SIGCONT; a
//! kill during start-up (the restarted instance SIGKILLed as soon as its spawn is reported);
//! a crash loop (the restarted instance SIGKILLed as soon as it is ready); and the SIGKILL of
//! the supervisor itself, which ends its segment (its services must be gone, and every file of
//! its domain, within 1 s). A fault that does not recover within `--recovery-timeout-s` ends
//! its segment too; the campaign goes on in a new one. The start limit of `aods run` (5 starts
//! in 60 s) is respected: a fault that would pass it goes to a service that has room.
//!
//! Per fault: detection, restart (the new instance's first health report), the next valid
//! attitude estimate (not stale and made with a measurement, from the new instance if the
//! attitude filter was hit) and, for the orbit filter, the new instance's first fresh orbit
//! estimate; their errors against the truth; the steps lost; the processes and dead nodes
//! left. Exit status 1 if any fault is unrecovered or anything is left behind.

mod child;
mod report;

use anyhow::{Context as _, bail};
use bus::Domain;
use bus::process::{node_census, send_continue, send_kill, send_stop, send_terminate};
use ipc_types::Stage;
use rand::seq::SliceRandom as _;
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::Duration;

use crate::flags;
use crate::run::{START_LIMIT_BURST, START_LIMIT_INTERVAL};
use child::{ChildRun, Line, Observer, Seen, domain_processes, now_ns};
use report::{Campaign, FaultRecord};

/// Arguments of `aods chaos`.
#[derive(Debug, clap::Args)]
pub struct ChaosArgs {
    /// Faults to inject.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub faults: u64,
    /// Seed of the fault schedule (kinds, targets, gaps, hold times).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub pacing: flags::Pacing,
    /// Services that may be hit, comma-separated binary names (default: all five).
    #[arg(long, value_delimiter = ',')]
    pub services: Option<Vec<String>>,
    /// Wall-clock s each segment runs before its first fault (after its first valid
    /// estimates).
    #[arg(long, default_value_t = 5.0, value_parser = flags::non_negative_number)]
    pub warmup_s: f64,
    /// Wall-clock s within which a fault must be recovered (the service back, and a valid
    /// attitude estimate after it).
    #[arg(long, default_value_t = 10.0, value_parser = flags::positive_number)]
    pub recovery_timeout_s: f64,
    /// Scenario of the runs (compiled-in name or TOML file).
    #[arg(long, default_value = mission::DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Directory for faults.csv, chaos.json and each segment's stderr (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// The kinds of fault.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    #[default]
    Sigkill,
    Sigterm,
    SigstopSigcont,
    StartupKill,
    CrashLoop,
    SupervisorKill,
}

impl FaultKind {
    pub const ALL: [FaultKind; 6] = [
        FaultKind::Sigkill,
        FaultKind::Sigterm,
        FaultKind::SigstopSigcont,
        FaultKind::StartupKill,
        FaultKind::CrashLoop,
        FaultKind::SupervisorKill,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Sigkill => "sigkill",
            FaultKind::Sigterm => "sigterm",
            FaultKind::SigstopSigcont => "sigstop-sigcont",
            FaultKind::StartupKill => "startup-kill",
            FaultKind::CrashLoop => "crash-loop",
            FaultKind::SupervisorKill => "supervisor-kill",
        }
    }

    /// Starts of the target this fault makes `aods run` do.
    fn starts(self) -> usize {
        match self {
            FaultKind::Sigkill | FaultKind::Sigterm => 1,
            FaultKind::StartupKill | FaultKind::CrashLoop => 2,
            FaultKind::SigstopSigcont | FaultKind::SupervisorKill => 0,
        }
    }
}

/// The services, as `aods run` starts them.
const SERVICES: [Stage; 5] = [
    Stage::Acquisition,
    Stage::Prefilter,
    Stage::OrbitUkf,
    Stage::AttitudeUkf,
    Stage::Sim,
];
/// A service's health comes every 200 ms; three missed reports are a gap.
const HEALTH_GAP_NS: i64 = 600_000_000;
/// The bound of the issue for a dead supervisor's services and files.
const SUPERVISOR_CLEAN_BOUND_NS: i64 = 1_000_000_000;
/// How long the campaign waits for the processes and dead nodes of a fault to go.
const SETTLE: Duration = Duration::from_millis(300);
/// Gap between a fault's end and the next fault, wall s.
const GAP_S: (f64, f64) = (1.0, 3.0);
/// SIGSTOP hold, wall s.
const HOLD_S: (f64, f64) = (0.5, 3.0);
/// Steps, ns.
const STEP_NS: i64 = 1_000_000_000;
/// Start-up of a segment (five services, a loaded machine): generous.
const START_TIMEOUT: Duration = Duration::from_secs(60);

/// One planned fault.
#[derive(Debug, Clone, Copy)]
struct Planned {
    kind: FaultKind,
    /// `None` for the supervisor's SIGKILL.
    target: Option<Stage>,
    hold_s: f64,
    gap_s: f64,
}

/// The seeded schedule: every kind at least once when there are at least six faults (the
/// supervisor's SIGKILL always, one per 50 faults), every service hit in turn, the rest at
/// random, in random order.
fn plan(faults: usize, seed: u64, services: &[Stage]) -> Vec<Planned> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let supervisor_kills = (faults / 50).max(1).min(faults);
    let mut kinds: Vec<FaultKind> = vec![FaultKind::SupervisorKill; supervisor_kills];
    let service_kinds = &FaultKind::ALL[..5];
    if faults >= FaultKind::ALL.len() {
        kinds.extend_from_slice(service_kinds);
    }
    // Weights of the rest: SIGKILL 3, SIGTERM 2, SIGSTOP 2, start-up kill 1, crash loop 1.
    let weighted = [
        FaultKind::Sigkill,
        FaultKind::Sigkill,
        FaultKind::Sigkill,
        FaultKind::Sigterm,
        FaultKind::Sigterm,
        FaultKind::SigstopSigcont,
        FaultKind::SigstopSigcont,
        FaultKind::StartupKill,
        FaultKind::CrashLoop,
    ];
    while kinds.len() < faults {
        kinds.push(weighted[rng.random_range(0..weighted.len())]);
    }
    kinds.shuffle(&mut rng);
    let mut targets: Vec<Stage> = Vec::new();
    let service_faults = kinds
        .iter()
        .filter(|k| **k != FaultKind::SupervisorKill)
        .count();
    while targets.len() < service_faults {
        let mut round = services.to_vec();
        round.shuffle(&mut rng);
        targets.extend(round);
    }
    targets.truncate(service_faults);
    targets.shuffle(&mut rng);
    let mut targets = targets.into_iter();
    kinds
        .into_iter()
        .map(|kind| Planned {
            kind,
            target: if kind == FaultKind::SupervisorKill {
                None
            } else {
                targets.next()
            },
            hold_s: rng.random_range(HOLD_S.0..HOLD_S.1),
            gap_s: rng.random_range(GAP_S.0..GAP_S.1),
        })
        .collect()
}

fn parse_services(names: Option<&Vec<String>>) -> anyhow::Result<Vec<Stage>> {
    let Some(names) = names else {
        return Ok(SERVICES.to_vec());
    };
    let mut out = Vec::new();
    for name in names {
        let name = name.trim();
        let stage = SERVICES
            .iter()
            .find(|s| {
                s.binary_name() == name || s.binary_name().trim_start_matches("aods-") == name
            })
            .with_context(|| {
                format!(
                    "--services: unknown service {name:?} (one of {})",
                    SERVICES.map(Stage::binary_name).join(", ")
                )
            })?;
        if !out.contains(stage) {
            out.push(*stage);
        }
    }
    if out.is_empty() {
        bail!("--services: no service named");
    }
    Ok(out)
}

/// Entry point.
pub fn main(args: ChaosArgs) -> anyhow::Result<()> {
    let services = parse_services(args.services.as_ref())?;
    let scenario = sim::Scenario::load(&args.scenario).context("--scenario")?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("--out {}", dir.display()))?;
    }
    let faults = usize::try_from(args.faults).context("--faults")?;
    let planned = plan(faults, args.seed, &services);
    let mut campaign = Chaos {
        period_s: engine::orbital_period_s(&scenario),
        args: &args,
        started_ns: now_ns(),
        segment: None,
        segments: 0,
        outcome: Campaign {
            command: std::env::args().collect::<Vec<_>>().join(" "),
            seed: args.seed,
            timing: if args.pacing.realtime {
                format!("realtime x{}", args.pacing.speed)
            } else {
                "lockstep".to_string()
            },
            services: services
                .iter()
                .map(|s| s.binary_name().to_string())
                .collect(),
            records: Vec::new(),
            segments: 0,
            orphans_at_end: 0,
            shm_leftover_at_end: 0,
            segment_failures: Vec::new(),
            restarts_by_service: BTreeMap::new(),
            wall_s: 0.0,
            cpu: cpu_model(),
        },
    };
    let result = campaign.run(planned);
    // Whatever happened, the last segment is ended and checked.
    let ended = campaign.end_segment();
    result?;
    ended?;
    let mut outcome = campaign.outcome;
    outcome.wall_s = (now_ns() - campaign.started_ns) as f64 * 1e-9;
    outcome.segments = campaign.segments;
    let json = outcome.json();
    if let Some(dir) = &args.out {
        let path = dir.join("chaos.json");
        std::fs::write(&path, serde_json::to_string_pretty(&json)?)
            .with_context(|| path.display().to_string())?;
        let path = dir.join("faults.csv");
        std::fs::write(&path, outcome.csv()).with_context(|| path.display().to_string())?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&json)?);
    } else {
        print!("{}", outcome.human());
    }
    if !outcome.passed() {
        bail!(
            "{} of {} faults unrecovered, {} orphans, {} shared-memory leftovers{}",
            outcome.unrecovered(),
            outcome.records.len(),
            outcome.orphans(),
            outcome.shm_leftover(),
            if outcome.segment_failures.is_empty() {
                String::new()
            } else {
                format!(
                    ", segment failures: {}",
                    outcome.segment_failures.join("; ")
                )
            }
        );
    }
    Ok(())
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_default()
}

/// An attitude estimate as the observer saw it.
#[derive(Debug, Clone, Copy)]
struct AttitudeSeen {
    at_ns: i64,
    t_valid_ns: i64,
    instance: u64,
    valid: bool,
    q_wxyz: [f64; 4],
}

/// An orbit estimate as the observer saw it.
#[derive(Debug, Clone, Copy)]
struct OrbitSeen {
    at_ns: i64,
    t_valid_ns: i64,
    instance: u64,
    fresh: bool,
    r_eci_m: [f64; 3],
}

/// One segment: a child `aods run` and everything seen of it.
#[derive(Debug)]
struct Segment {
    index: usize,
    run: ChildRun,
    observer: Option<Observer>,
    lines: Vec<Line>,
    /// Current pid of each service.
    pids: BTreeMap<&'static str, u32>,
    /// Start times of each service (wall ns).
    starts: BTreeMap<&'static str, Vec<i64>>,
    /// Health reports: per stage code, each instance with its first and last report.
    health: BTreeMap<u8, Vec<(u64, i64, i64)>>,
    attitude: Vec<AttitudeSeen>,
    orbit: Vec<OrbitSeen>,
    truth: BTreeMap<i64, ([f64; 4], [f64; 3])>,
}

impl Segment {
    /// Moves what arrived into the segment.
    fn pump(&mut self) {
        while let Ok(line) = self.run.lines.try_recv() {
            // A supervisor line may follow a progress line (which ends in nothing until the
            // next '\r') on the same line.
            for word in ["aods run: started ", "aods run: restarted "] {
                if let Some(at) = line.text.find(word)
                    && let Some((name, pid)) = line.text[at + word.len()..].split_once(" pid ")
                    && let Some(stage) = SERVICES.iter().find(|s| s.binary_name() == name)
                    && let Ok(pid) = pid.trim().parse()
                {
                    self.pids.insert(stage.binary_name(), pid);
                    self.starts
                        .entry(stage.binary_name())
                        .or_default()
                        .push(line.at_ns);
                }
            }
            self.lines.push(line);
        }
        let Some(observer) = &self.observer else {
            return;
        };
        while let Ok(seen) = observer.seen.try_recv() {
            match seen {
                Seen::Truth {
                    t_valid_ns,
                    q_wxyz,
                    r_eci_m,
                } => {
                    self.truth.insert(t_valid_ns, (q_wxyz, r_eci_m));
                    if self.truth.len() > 4000
                        && let Some(first) = self.truth.keys().next().copied()
                    {
                        self.truth.remove(&first);
                    }
                }
                Seen::Attitude {
                    at_ns,
                    t_valid_ns,
                    instance,
                    stale,
                    measurements_used,
                    q_wxyz,
                } => self.attitude.push(AttitudeSeen {
                    at_ns,
                    t_valid_ns,
                    instance,
                    valid: !stale && measurements_used != 0,
                    q_wxyz,
                }),
                Seen::Orbit {
                    at_ns,
                    t_valid_ns,
                    instance,
                    stale,
                    r_eci_m,
                } => self.orbit.push(OrbitSeen {
                    at_ns,
                    t_valid_ns,
                    instance,
                    fresh: !stale,
                    r_eci_m,
                }),
                Seen::Health {
                    at_ns,
                    stage,
                    instance,
                } => {
                    let instances = self.health.entry(stage).or_default();
                    match instances.iter_mut().find(|(i, _, _)| *i == instance) {
                        Some(entry) => entry.2 = at_ns,
                        None => instances.push((instance, at_ns, at_ns)),
                    }
                }
            }
        }
    }

    /// Pumps until `found` gives a value or `deadline_ns` passes.
    fn wait_for<T>(
        &mut self,
        deadline_ns: i64,
        mut found: impl FnMut(&Segment) -> Option<T>,
    ) -> Option<T> {
        loop {
            self.pump();
            if let Some(v) = found(self) {
                return Some(v);
            }
            if now_ns() >= deadline_ns {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Pumps for `wait`.
    fn idle(&mut self, wait: Duration) {
        let until = now_ns() + wait.as_nanos() as i64;
        let _ = self.wait_for(until, |_| None::<()>);
    }

    /// The first line from index `from` on that contains `needle`.
    fn line_after(&self, from: usize, needle: &str) -> Option<Line> {
        self.lines[from.min(self.lines.len())..]
            .iter()
            .find(|l| l.text.contains(needle))
            .cloned()
    }

    fn instances(&self, stage: Stage) -> BTreeSet<u64> {
        self.health
            .get(&stage.code())
            .map(|v| v.iter().map(|(i, _, _)| *i).collect())
            .unwrap_or_default()
    }

    /// The first health report of an instance of `stage` not in `known`, received at or after
    /// `from_ns`.
    fn new_instance(&self, stage: Stage, known: &BTreeSet<u64>) -> Option<(u64, i64)> {
        self.health
            .get(&stage.code())?
            .iter()
            .find(|(i, _, _)| !known.contains(i))
            .map(|(i, first, _)| (*i, *first))
    }

    fn starts_within_limit(&self, name: &str, now: i64) -> usize {
        let interval = START_LIMIT_INTERVAL.as_nanos() as i64;
        self.starts
            .get(name)
            .map_or(0, |s| s.iter().filter(|t| now - **t < interval).count())
    }

    /// Attitude error of `q` against the truth at `t_ns`, deg.
    fn attitude_error_deg(&self, t_ns: i64, q: [f64; 4]) -> Option<f64> {
        let (truth, _) = self.truth.get(&t_ns)?;
        let dot: f64 = truth.iter().zip(q).map(|(a, b)| a * b).sum();
        let norms = truth.iter().map(|a| a * a).sum::<f64>().sqrt()
            * q.iter().map(|a| a * a).sum::<f64>().sqrt();
        Some((2.0 * (dot.abs() / norms).min(1.0).acos()).to_degrees())
    }

    fn position_error_m(&self, t_ns: i64, r: [f64; 3]) -> Option<f64> {
        let (_, truth) = self.truth.get(&t_ns)?;
        Some(
            truth
                .iter()
                .zip(r)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt(),
        )
    }

    /// Processes of the domain that are neither the run nor its current services.
    fn orphans(&self) -> Vec<u32> {
        let current: BTreeSet<u32> = self.pids.values().copied().collect();
        domain_processes(&self.run.domain)
            .into_iter()
            .filter(|p| *p != self.run.pid() && !current.contains(p))
            .collect()
    }
}

/// The campaign.
#[derive(Debug)]
struct Chaos<'a> {
    args: &'a ChaosArgs,
    period_s: f64,
    started_ns: i64,
    segment: Option<Segment>,
    segments: usize,
    outcome: Campaign,
}

impl Chaos<'_> {
    fn run(&mut self, mut planned: Vec<Planned>) -> anyhow::Result<()> {
        let mut i = 0;
        while i < planned.len() {
            if self.segment.is_none() {
                self.start_segment(planned.len() - i)?;
            }
            self.make_room(&mut planned, i);
            let fault = planned[i];
            let index = i + 1;
            let lines_from = self.segment.as_ref().map_or(0, |s| s.lines.len());
            let mut record = match fault.target {
                None => self.supervisor_kill()?,
                Some(target) => self.service_fault(fault, target)?,
            };
            if let (Some(segment), Some(target)) = (self.segment.as_mut(), fault.target) {
                // Every restart the fault caused, recovered or not.
                segment.idle(Duration::from_millis(20));
                let restarted = format!("aods run: restarted {} ", target.binary_name());
                record.restarts = segment.lines[lines_from.min(segment.lines.len())..]
                    .iter()
                    .filter(|l| l.text.contains(&restarted))
                    .count() as u64;
            }
            record.index = index;
            record.kind = fault.kind;
            record.segment = self.segments;
            if !self.args.json {
                eprintln!(
                    "aods chaos: fault {index}/{}: {} of {}: {}",
                    planned.len(),
                    fault.kind.name(),
                    record.target,
                    if record.recovered {
                        "recovered".to_string()
                    } else {
                        format!("NOT recovered ({})", record.note.as_deref().unwrap_or("?"))
                    }
                );
            }
            let ends_segment = fault.kind == FaultKind::SupervisorKill || !record.recovered;
            self.outcome.records.push(record);
            if ends_segment {
                self.end_segment()?;
            } else if let Some(segment) = self.segment.as_mut() {
                segment.idle(Duration::from_secs_f64(fault.gap_s));
            }
            i += 1;
        }
        Ok(())
    }

    /// If the fault at `i` would take its target past the start limit (one start kept
    /// spare), swaps it with a later fault whose target has room, or waits for room.
    fn make_room(&mut self, planned: &mut [Planned], i: usize) {
        let Some(segment) = self.segment.as_mut() else {
            return;
        };
        let fits = |segment: &Segment, p: &Planned, now: i64| {
            p.target.is_none_or(|t| {
                segment.starts_within_limit(t.binary_name(), now) + p.kind.starts()
                    < START_LIMIT_BURST
            })
        };
        loop {
            segment.pump();
            let now = now_ns();
            if fits(segment, &planned[i], now) {
                return;
            }
            if let Some(j) = (i + 1..planned.len()).find(|&j| fits(segment, &planned[j], now)) {
                planned.swap(i, j);
                return;
            }
            segment.idle(Duration::from_millis(500));
        }
    }

    fn timing_args(&self, faults_left: usize) -> Vec<String> {
        // Long enough for the faults left (the campaign ends the run itself).
        let wall_s = 60.0 + self.args.warmup_s + 15.0 * faults_left as f64;
        let mut args = Vec::new();
        let sim_s = if self.args.pacing.realtime {
            args.extend(["--realtime".to_string(), "--speed".to_string()]);
            args.push(self.args.pacing.speed.to_string());
            wall_s * self.args.pacing.speed
        } else {
            // Lockstep runs as fast as the machine allows (about 1500 steps/s here); a run
            // that ends before the campaign is replaced by a new segment.
            (wall_s * 1500.0).min(50.0 * self.period_s)
        };
        args.push("--duration-orbits".to_string());
        args.push(format!("{:.4}", sim_s / self.period_s));
        args.push("--scenario".to_string());
        args.push(self.args.scenario.clone());
        args
    }

    fn start_segment(&mut self, faults_left: usize) -> anyhow::Result<()> {
        self.segments += 1;
        let index = self.segments;
        let domain = Domain::new(&format!("chaos{}s{index}", std::process::id()))?;
        let log = self
            .args
            .out
            .as_ref()
            .map(|d| d.join(format!("segment-{index}.log")));
        let run = ChildRun::start(&domain, &self.timing_args(faults_left), log.as_deref())?;
        let mut segment = Segment {
            index,
            run,
            observer: None,
            lines: Vec::new(),
            pids: BTreeMap::new(),
            starts: BTreeMap::new(),
            health: BTreeMap::new(),
            attitude: Vec::new(),
            orbit: Vec::new(),
            truth: BTreeMap::new(),
        };
        let deadline = now_ns() + START_TIMEOUT.as_nanos() as i64;
        let started = segment.wait_for(deadline, |s| {
            s.line_after(0, "aods run: domain")
                .map(|_| Ok(()))
                .or_else(|| {
                    s.line_after(0, "aods: ")
                        .map(|l| Err(anyhow::anyhow!("segment {index}: {}", l.text)))
                })
        });
        match started {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(e),
            None => bail!("segment {index}: aods run did not start within {START_TIMEOUT:?}"),
        }
        segment.observer = Some(Observer::start(&domain)?);
        // Warm-up: both filters have given a valid estimate, every service is known, then
        // `--warmup-s` more.
        let ready = segment.wait_for(deadline, |s| {
            (s.pids.len() == SERVICES.len()
                && s.attitude.iter().any(|a| a.valid)
                && s.orbit.iter().any(|o| o.fresh))
            .then_some(())
        });
        if ready.is_none() {
            self.segment = Some(segment);
            bail!(
                "segment {index}: no valid attitude and orbit estimates within {START_TIMEOUT:?}"
            );
        }
        segment.idle(Duration::from_secs_f64(self.args.warmup_s));
        if !self.args.json {
            eprintln!("aods chaos: segment {index}: domain {}", domain.name());
        }
        self.segment = Some(segment);
        Ok(())
    }

    /// Ends the current segment: closes the observer, SIGTERMs the run (unless it is dead),
    /// waits for it, and counts what its domain has left.
    fn end_segment(&mut self) -> anyhow::Result<()> {
        let Some(mut segment) = self.segment.take() else {
            return Ok(());
        };
        if let Some(mut observer) = segment.observer.take() {
            observer.stop()?;
        }
        segment.pump();
        let lines_from = segment.lines.len();
        if matches!(segment.run.child.try_wait(), Ok(None)) {
            let _ = send_terminate(segment.run.pid());
        }
        // aods run gives its services 5 s, then SIGKILLs them.
        let deadline = now_ns() + 15_000_000_000;
        let status = loop {
            match segment.run.child.try_wait() {
                Ok(Some(status)) => break Some(status),
                Ok(None) if now_ns() < deadline => {
                    segment.idle(Duration::from_millis(10));
                }
                _ => break None,
            }
        };
        segment.idle(Duration::from_millis(50));
        let restarted: Vec<(String, u64)> = SERVICES
            .iter()
            .map(|s| {
                let needle = format!("aods run: restarted {} ", s.binary_name());
                let n = segment
                    .lines
                    .iter()
                    .filter(|l| l.text.contains(&needle))
                    .count() as u64;
                (s.binary_name().to_string(), n)
            })
            .collect();
        for (name, n) in restarted {
            *self.outcome.restarts_by_service.entry(name).or_default() += n;
        }
        let index = segment.index;
        match status {
            None => {
                let _ = segment.run.child.kill();
                let _ = segment.run.child.wait();
                self.outcome.segment_failures.push(format!(
                    "segment {index}: aods run did not stop within 15 s"
                ));
            }
            Some(status) if status.code().is_none() => {
                // SIGKILLed by the supervisor fault: nothing more to read.
            }
            Some(_) => {
                // SIGTERM mid-run is an interruption (exit 1); anything else it complained
                // of is a failure of the segment.
                for line in &segment.lines[lines_from.min(segment.lines.len())..] {
                    if line.text.starts_with("aods: ")
                        && !line.text.contains("interrupted before the final step")
                    {
                        self.outcome
                            .segment_failures
                            .push(format!("segment {index}: {}", line.text));
                    }
                }
            }
        }
        let left = domain_processes(&segment.run.domain);
        self.outcome.orphans_at_end += left.len() as u64;
        for pid in left {
            let _ = send_kill(pid);
        }
        let files = segment.run.domain.leftover_files()?;
        self.outcome.shm_leftover_at_end += files.len() as u64;
        if !files.is_empty() {
            self.outcome.segment_failures.push(format!(
                "segment {index}: {} files left: {:?}",
                files.len(),
                files.iter().take(3).collect::<Vec<_>>()
            ));
        }
        Ok(())
    }

    fn segment(&mut self) -> anyhow::Result<&mut Segment> {
        self.segment.as_mut().context("no segment running")
    }

    /// SIGKILL of the segment's `aods run`: its services must leave, and every file of its
    /// domain go, within 1 s.
    fn supervisor_kill(&mut self) -> anyhow::Result<FaultRecord> {
        let started_ns = self.started_ns;
        let segment = self.segment()?;
        if let Some(mut observer) = segment.observer.take() {
            observer.stop()?;
        }
        segment.pump();
        let services: Vec<u32> = segment.pids.values().copied().collect();
        let supervisor = segment.run.pid();
        let t0 = now_ns();
        send_kill(supervisor)?;
        let _ = segment.run.child.wait();
        let gone = |pids: &[u32]| pids.iter().all(|p| !process_alive(*p));
        let mut all_gone_ns = None;
        let mut clean_ns = None;
        while now_ns() < t0 + 5 * SUPERVISOR_CLEAN_BOUND_NS {
            let now = now_ns();
            if all_gone_ns.is_none() && gone(&services) {
                all_gone_ns = Some(now);
            }
            if all_gone_ns.is_some()
                && clean_ns.is_none()
                && segment.run.domain.leftover_files()?.is_empty()
            {
                clean_ns = Some(now);
            }
            if clean_ns.is_some() || now > t0 + SUPERVISOR_CLEAN_BOUND_NS {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        // At the bound: what is left.
        let wait = (t0 + SUPERVISOR_CLEAN_BOUND_NS - now_ns()).max(0);
        std::thread::sleep(Duration::from_nanos(wait as u64));
        let orphans = domain_processes(&segment.run.domain);
        let files = segment.run.domain.leftover_files()?;
        let ms = |t: Option<i64>| t.map(|t| (t - t0) as f64 * 1e-6);
        let recovered = orphans.is_empty() && files.is_empty();
        let note = (!recovered).then(|| {
            format!(
                "{} processes and {} files of the domain left 1 s after the supervisor's SIGKILL",
                orphans.len(),
                files.len()
            )
        });
        Ok(FaultRecord {
            target: "aods run".to_string(),
            pid: supervisor,
            injected_s: (t0 - started_ns) as f64 * 1e-9,
            detected_by: all_gone_ns.map(|_| "services".to_string()),
            detection_ms: ms(all_gone_ns),
            // The domain clean: the services retired it.
            restart_ms: None,
            orphans: orphans.len() as u64,
            shm_leftover: files.len() as u64,
            recovered,
            note: note.or_else(|| {
                Some(format!(
                    "services gone after {:.0} ms, domain clean after {:.0} ms",
                    ms(all_gone_ns).unwrap_or(f64::NAN),
                    ms(clean_ns).unwrap_or(f64::NAN)
                ))
            }),
            ..FaultRecord::default()
        })
    }

    /// One fault of a service, followed to its recovery.
    fn service_fault(&mut self, fault: Planned, target: Stage) -> anyhow::Result<FaultRecord> {
        let recovery_ns = (self.args.recovery_timeout_s * 1e9) as i64;
        let started_ns = self.started_ns;
        let segment = self.segment()?;
        segment.pump();
        let name = target.binary_name();
        let pid = *segment.pids.get(name).context("the target's pid")?;
        let mut known = segment.instances(target);
        let lines_from = segment.lines.len();
        let last_estimate = segment.attitude.last().map(|a| a.t_valid_ns);
        let attitude_error_before_deg = segment
            .attitude
            .iter()
            .rev()
            .find(|a| a.valid)
            .and_then(|a| segment.attitude_error_deg(a.t_valid_ns, a.q_wxyz));
        let mut record = FaultRecord {
            target: name.to_string(),
            pid,
            attitude_error_before_deg,
            ..FaultRecord::default()
        };
        let t0 = now_ns();
        record.injected_s = (t0 - started_ns) as f64 * 1e-9;
        let ms = |t: i64, from: i64| (t - from) as f64 * 1e-6;
        let fail = |mut record: FaultRecord, note: String| {
            record.recovered = false;
            record.note = Some(note);
            record
        };
        // A signal that cannot be sent (the process is gone) is this fault's failure, not the
        // campaign's.
        let signalled = |sent: Result<(), bus::BusError>| sent.map_err(|e| format!("{e}"));
        // Inject.
        let mut resumed_ns = None;
        let injected = match fault.kind {
            FaultKind::Sigkill | FaultKind::StartupKill | FaultKind::CrashLoop => {
                signalled(send_kill(pid))
            }
            FaultKind::Sigterm => signalled(send_terminate(pid)),
            FaultKind::SigstopSigcont => signalled(send_stop(pid)),
            FaultKind::SupervisorKill => unreachable!("handled by supervisor_kill"),
        };
        if let Err(e) = injected {
            return Ok(fail(record, e));
        }
        if fault.kind == FaultKind::SigstopSigcont {
            record.hold_ms = Some(fault.hold_s * 1e3);
            segment.idle(Duration::from_secs_f64(fault.hold_s));
            let _ = send_continue(pid);
            resumed_ns = Some(now_ns());
        }
        let exited = format!("{name} (pid {pid}) exited");
        match fault.kind {
            FaultKind::StartupKill => {
                let restarted = format!("aods run: restarted {name} pid ");
                let Some(line) =
                    segment.wait_for(t0 + recovery_ns, |s| s.line_after(lines_from, &restarted))
                else {
                    return Ok(fail(record, "not restarted".to_string()));
                };
                let Some(new_pid) = line
                    .text
                    .rsplit_once("pid ")
                    .and_then(|(_, p)| p.trim().parse().ok())
                else {
                    return Ok(fail(record, format!("no pid in {:?}", line.text)));
                };
                if let Err(e) = signalled(send_kill(new_pid)) {
                    return Ok(fail(record, e));
                }
                record.startup_kill_after_spawn_ms = Some(ms(now_ns(), line.at_ns));
                // Should it have reported before the kill, that instance is not the one back.
                let second = format!("{name} (pid {new_pid}) exited");
                let _ = segment.wait_for(t0 + recovery_ns, |s| s.line_after(lines_from, &second));
                known.extend(segment.instances(target));
            }
            FaultKind::CrashLoop => {
                let Some((first, _)) =
                    segment.wait_for(t0 + recovery_ns, |s| s.new_instance(target, &known))
                else {
                    return Ok(fail(record, "not back after the first kill".to_string()));
                };
                known.insert(first);
                let new_pid = *segment.pids.get(name).context("the target's pid")?;
                if new_pid == pid {
                    return Ok(fail(record, "no new pid after the first kill".to_string()));
                }
                if let Err(e) = signalled(send_kill(new_pid)) {
                    return Ok(fail(record, e));
                }
            }
            _ => {}
        }
        // Detection.
        match fault.kind {
            FaultKind::SigstopSigcont => {
                let resumed = resumed_ns.unwrap_or(t0);
                let silence = segment
                    .line_after(lines_from, "silent past its deadline")
                    .filter(|l| l.at_ns <= resumed + 100_000_000)
                    .map(|l| l.at_ns);
                // The last health of the stopped instance before the stop, + 3 periods.
                let last = segment.health.get(&target.code()).and_then(|v| {
                    v.iter()
                        .map(|(_, _, last)| *last)
                        .filter(|t| *t <= t0)
                        .max()
                });
                let gap = last.map(|t| t + HEALTH_GAP_NS).filter(|t| *t <= resumed);
                let (by, at) = match (silence, gap) {
                    (Some(s), Some(g)) if g < s => ("health-gap", Some(g)),
                    (Some(s), _) => ("silence", Some(s)),
                    (None, Some(g)) => ("health-gap", Some(g)),
                    (None, None) => ("", None),
                };
                if let Some(at) = at {
                    record.detected_by = Some(by.to_string());
                    record.detection_ms = Some(ms(at, t0));
                } else {
                    record.note = Some("resumed before any deadline noticed it".to_string());
                }
            }
            _ => {
                let Some(line) =
                    segment.wait_for(t0 + recovery_ns, |s| s.line_after(lines_from, &exited))
                else {
                    return Ok(fail(
                        record,
                        "the supervisor did not see the exit".to_string(),
                    ));
                };
                record.detected_by = Some("supervisor".to_string());
                record.detection_ms = Some(ms(line.at_ns, t0));
            }
        }
        // Back: a new instance's first health report (after SIGCONT: the same one's first
        // after the resumption).
        let back = match fault.kind {
            FaultKind::SigstopSigcont => {
                let resumed = resumed_ns.unwrap_or(t0);
                // Polled every millisecond, the first report seen after the resumption is
                // the instance's latest.
                segment.wait_for(resumed + recovery_ns, |s| {
                    s.health
                        .get(&target.code())?
                        .iter()
                        .find(|(_, _, last)| *last >= resumed)
                        .map(|(i, _, last)| (*i, *last))
                })
            }
            _ => segment.wait_for(t0 + recovery_ns, |s| s.new_instance(target, &known)),
        };
        let gave_up = format!("{name} (pid ");
        let Some((instance, back_ns)) = back else {
            let note = if segment
                .line_after(lines_from, &gave_up)
                .is_some_and(|_| segment.line_after(lines_from, "start limit").is_some())
            {
                "start limit reached: left down".to_string()
            } else {
                format!("not back within {} s", self.args.recovery_timeout_s)
            };
            return Ok(fail(record, note));
        };
        record.restart_ms = Some(ms(back_ns, t0));
        // The next valid attitude estimate.
        let from_new = target == Stage::AttitudeUkf;
        let estimate = segment.wait_for(back_ns + recovery_ns, |s| {
            s.attitude
                .iter()
                .find(|a| a.at_ns >= back_ns && a.valid && (!from_new || a.instance == instance))
                .copied()
        });
        let Some(estimate) = estimate else {
            return Ok(fail(
                record,
                format!(
                    "no valid attitude estimate within {} s of the restart",
                    self.args.recovery_timeout_s
                ),
            ));
        };
        record.next_valid_estimate_ms = Some(ms(estimate.at_ns, back_ns));
        record.outage_ms = Some(ms(estimate.at_ns, t0));
        record.attitude_error_deg =
            segment.attitude_error_deg(estimate.t_valid_ns, estimate.q_wxyz);
        // Steps lost between the last estimate before the fault and this one.
        if let Some(before) = last_estimate {
            let between: BTreeSet<i64> = segment
                .attitude
                .iter()
                .filter(|a| a.t_valid_ns > before && a.t_valid_ns < estimate.t_valid_ns)
                .map(|a| a.t_valid_ns)
                .collect();
            let invalid: BTreeSet<i64> = segment
                .attitude
                .iter()
                .filter(|a| a.t_valid_ns > before && a.t_valid_ns < estimate.t_valid_ns && !a.valid)
                .map(|a| a.t_valid_ns)
                .collect();
            let steps = ((estimate.t_valid_ns - before) / STEP_NS - 1).max(0) as u64;
            record.samples_lost = Some(steps.saturating_sub(between.len() as u64));
            record.samples_invalid = Some(invalid.len() as u64);
        }
        // The orbit: the new filter's first fresh estimate (required); else the first
        // estimate after the restart, if one comes within 3 s.
        if target == Stage::OrbitUkf {
            let Some(orbit) = segment.wait_for(back_ns + recovery_ns, |s| {
                s.orbit
                    .iter()
                    .find(|o| o.at_ns >= back_ns && o.fresh && o.instance == instance)
                    .copied()
            }) else {
                return Ok(fail(
                    record,
                    format!(
                        "no fresh orbit estimate from the new filter within {} s",
                        self.args.recovery_timeout_s
                    ),
                ));
            };
            record.next_valid_orbit_estimate_ms = Some(ms(orbit.at_ns, back_ns));
            record.position_error_m = segment.position_error_m(orbit.t_valid_ns, orbit.r_eci_m);
        } else if let Some(orbit) = segment.wait_for(back_ns + 3_000_000_000, |s| {
            s.orbit.iter().find(|o| o.at_ns >= back_ns).copied()
        }) {
            record.position_error_m = segment.position_error_m(orbit.t_valid_ns, orbit.r_eci_m);
        }
        // What is left: processes that are not the run's, and dead nodes.
        segment.idle(SETTLE);
        let orphans = segment.orphans();
        record.orphans = orphans.len() as u64;
        let census = node_census(&segment.run.domain)?;
        record.shm_leftover = census.dead as u64;
        if !orphans.is_empty() || census.dead > 0 {
            record.note = Some(format!(
                "left: processes {orphans:?}, dead nodes {}",
                census.dead
            ));
        }
        record.recovered = true;
        Ok(record)
    }
}

/// Whether `pid` runs (a zombie, dead but not reaped, does not).
fn process_alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        stat.rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schedule_has_every_kind_and_every_service_and_is_reproducible() {
        let a = plan(10, 1, &SERVICES);
        let b = plan(10, 1, &SERVICES);
        assert_eq!(a.len(), 10);
        for kind in FaultKind::ALL {
            assert!(a.iter().any(|p| p.kind == kind), "{kind:?} missing");
        }
        for service in SERVICES {
            assert!(
                a.iter().any(|p| p.target == Some(service)),
                "{service:?} missing"
            );
        }
        assert!(
            a.iter()
                .zip(&b)
                .all(|(x, y)| x.kind == y.kind && x.target == y.target && x.gap_s == y.gap_s)
        );
        assert_eq!(
            plan(100, 7, &SERVICES)
                .iter()
                .filter(|p| p.kind == FaultKind::SupervisorKill)
                .count(),
            2
        );
        assert!(
            plan(3, 1, &SERVICES)
                .iter()
                .any(|p| p.kind == FaultKind::SupervisorKill)
        );
    }
}
