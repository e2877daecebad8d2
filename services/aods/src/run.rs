//! `aods run`: the five services as separate processes over iceoryx2.
//!
//! 1. [`Plan::validate`]: loads and validates the scenario and the flags; an invalid one is
//!    refused (message naming the flag or the field) before anything starts.
//! 2. [`launch`]: opens its own node in a fresh domain (`run<pid>` unless `--domain`), as the
//!    lockstep recorder stage (truth and estimates, evaluation only), then spawns `aods-sim`,
//!    `aods-sensor-acquisition`, `aods-prefilter`, `aods-orbit-ukf` and `aods-attitude-ukf`
//!    from the directory of this executable.
//! 3. [`record`]: evaluates every step as it completes while the [`Supervisor`] restarts a
//!    child that dies, as systemd does on the OBC: at most [`START_LIMIT_BURST`] starts of a
//!    service within [`START_LIMIT_INTERVAL`] (the units' start limit), a crash loop slowed
//!    down by a back-off; the others keep running and pick up the new instance. A service
//!    past its start limit is left down and the run goes on without it (and fails at the
//!    end), except the simulator, without which nothing paces the run. After the final step: SIGTERM to every child, reap (SIGKILL after
//!    [`SHUTDOWN_GRACE`]), clean the domain, and check that no node and no file of the domain
//!    is left in `/dev/shm` or iceoryx2's directory.
//! 4. [`summarise`]: the summary (the `aods sim` keys; in real time also `latency_us`, each
//!    estimate's publication after the step's sensor samples, from the sample headers) on
//!    stdout, one JSON object with `--json` and otherwise a short human summary; progress on
//!    stderr.
//!
//! The recorder reads every payload through the conversions of `mission::wire` and
//! [`TruthAt::from_payload`], and evaluates with the engine's [`StepRecord::evaluate`] and
//! [`Collector`], so a lockstep run gives the numbers of `aods sim` bit for bit.

use anyhow::{Context as _, bail};
use astro::gravity::Geopotential;
use astro::time::Epoch;
use bus::process::{node_census, send_terminate, sibling_binary};
use bus::{BusError, Domain, ServiceArgs, StageShell, StepReport, Subscriber, Timing};
use engine::Collector;
use engine::record::{CsvWriter, FixUpdate, StepRecord, TruthAt};
use engine::stats::{ErrorSeries, ErrorStats};
use ipc_types::{AttitudeEstimate, Health, OrbitEstimate, Stage, Truth};
use mission::orbit::OrbitOutput;
use mission::telemetry::AcceptedUpdates;
use mission::wire::{self, OrbitReport};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::flags::{self, RunFlags};
use crate::summary::HumanSummary;

/// Time a child gets to exit after SIGTERM before it is SIGKILLed.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(5);
/// Interval at which the supervisor checks its children.
const SUPERVISION_PERIOD: Duration = Duration::from_millis(20);
/// The child processes, in start order (producers after consumers, so nobody misses step 0;
/// the simulator also waits for every consumer's ready report).
const SERVICES: [Stage; 5] = [
    Stage::Acquisition,
    Stage::Prefilter,
    Stage::OrbitUkf,
    Stage::AttitudeUkf,
    Stage::Sim,
];
/// How long the publication times of a step's samples are kept for the latency of the
/// estimates valid then, simulated ns (an estimate later than this is not counted).
const LATENCY_HORIZON_NS: i64 = 60_000_000_000;

/// Arguments of `aods run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub run: RunFlags,
    #[command(flatten)]
    pub pacing: flags::Pacing,
    /// iceoryx2 domain of the run (default: `run<pid>`, unique per run).
    #[arg(long)]
    pub domain: Option<String>,
    /// Lockstep: wall time after which a silent stage is declared absent, ms.
    #[arg(long, default_value_t = 2000)]
    pub stage_timeout_ms: u64,
    /// Where acquisition reads its devices: `emulated`, the device emulator's raw topics
    /// (hardware in the loop over shared memory; the only backend of a lockstep run), or
    /// `linux`, real Linux interfaces at the scenario's `[devices]` paths (serial lines, IIO,
    /// GPIO), which the simulator then emulates (needs `--realtime`; docs/devices.md).
    #[arg(long, value_enum, default_value_t = DevicesArg::Emulated)]
    pub devices: DevicesArg,
    /// Record every bus sample of the run, with its header, into this MCAP file (what
    /// `aods replay FILE` replays; docs/bus-contract.md "Recordings").
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
}

/// `aods run --devices`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DevicesArg {
    /// The device emulator's raw topics.
    Emulated,
    /// Linux serial lines, IIO and GPIO, emulated by the simulator.
    Linux,
}

impl DevicesArg {
    fn devices(self) -> bus::Devices {
        match self {
            DevicesArg::Emulated => bus::Devices::Emulated,
            DevicesArg::Linux => bus::Devices::Linux,
        }
    }
}

/// Entry point; returns a one-line error message on failure.
pub fn main(args: RunArgs) -> anyhow::Result<()> {
    let plan = Plan::validate(args)?;
    execute(&plan)
}

fn execute(plan: &Plan) -> anyhow::Result<()> {
    let recorder = Recorder::new(plan)?;
    let launched = launch(plan)?;
    let recorded = record(plan, launched, recorder)?;
    summarise(plan, &recorded)
}

/// Arguments of `aods replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The recording to replay (`aods run --record FILE`).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Scenario for the flight services (a changed filter parameter, say); default: the
    /// recording's own. Its epoch must be the recording's.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Statistics start this long after the epoch, s (default: the recording's).
    #[arg(long, value_name = "S", value_parser = flags::non_negative_number, allow_negative_numbers = true)]
    pub convergence_s: Option<f64>,
    /// Directory for timeseries.csv and summary.json (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub pacing: flags::Pacing,
    /// Replay at the recording's own pacing (real time at its speed).
    #[arg(long, conflicts_with = "realtime")]
    pub original_timing: bool,
    /// iceoryx2 domain of the replay (default: `replay<pid>`).
    #[arg(long)]
    pub domain: Option<String>,
    /// Lockstep: wall time after which a silent stage is declared absent, ms.
    #[arg(long, default_value_t = 2000)]
    pub stage_timeout_ms: u64,
}

/// `aods replay FILE`: the flight services driven by a recording instead of the simulated
/// world (the simulator process in its replay mode publishes the recorded raw samples and
/// truth, and simulates nothing), with the summary of `aods run` and how the estimates compare
/// with the recorded ones.
pub fn replay_main(args: ReplayArgs) -> anyhow::Result<()> {
    let recording = recording::Recording::read(&args.file)
        .with_context(|| format!("aods replay {}", args.file.display()))?;
    let info = &recording.info;
    let reference = Reference::of(&recording);
    let Some(last_t_ns) = reference.last_truth_ns else {
        bail!(
            "{}: no whole step recorded{}",
            args.file.display(),
            recording
                .damage
                .as_deref()
                .map_or(String::new(), |d| format!(" ({d})"))
        );
    };
    let recorded_steps = last_t_ns
        .checked_sub(info.epoch_ns)
        .filter(|d| *d >= 0)
        .map(|d| d / 1_000_000_000 + 1)
        .with_context(|| {
            format!(
                "{}: its last truth is dated before its epoch",
                args.file.display()
            )
        })?;
    if let Some(damage) = &recording.damage {
        eprintln!("aods replay: {damage}; replaying the {recorded_steps} whole steps before it");
    }
    let pacing = if args.original_timing {
        let Some(speed) = info.speed else {
            bail!(
                "--original-timing: {} was recorded in lockstep, which has no timing of its own; \
                 use --realtime --speed X",
                args.file.display()
            );
        };
        flags::Pacing {
            realtime: true,
            speed,
        }
    } else {
        args.pacing
    };
    // The recording's own scenario file, unless another is given.
    let scenario_file = match (&args.scenario, &info.scenario_toml) {
        (None, Some(text)) => {
            // A new file of this process's own (never one that already exists, a link
            // included), removed at the end.
            let path = std::env::temp_dir().join(format!(
                "aods-replay-{}-{}-scenario.toml",
                std::process::id(),
                bus::monotonic_ns()
            ));
            let written = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
                .and_then(|mut f| std::io::Write::write_all(&mut f, text.as_bytes()));
            written.with_context(|| path.display().to_string())?;
            Some(path)
        }
        _ => None,
    };
    let scenario = args.scenario.clone().unwrap_or_else(|| {
        scenario_file
            .as_ref()
            .map_or_else(|| info.scenario.clone(), |p| p.display().to_string())
    });
    let run_args = RunArgs {
        run: RunFlags {
            scenario,
            duration_orbits: None,
            seed: Some(info.seed),
            convergence_s: args.convergence_s.unwrap_or(info.convergence_s),
            out: args.out.clone(),
            json: args.json,
        },
        pacing,
        domain: Some(
            args.domain
                .clone()
                .unwrap_or_else(|| format!("replay{}", std::process::id())),
        ),
        stage_timeout_ms: args.stage_timeout_ms,
        devices: DevicesArg::Emulated,
        record: None,
    };
    let duration_s = info
        .duration_s
        .min((recorded_steps - 1) as f64 * mission::STEP_S);
    let planned = Plan::validate_with(run_args, Some(duration_s)).and_then(|mut plan| {
        if plan.epoch_ns != info.epoch_ns {
            bail!(
                "--scenario: its epoch ({} ns) is not the recording's ({} ns)",
                plan.epoch_ns,
                info.epoch_ns
            );
        }
        plan.service_args.recording = Some(args.file.clone());
        plan.replay = Some(ReplayOf {
            file: args.file.clone(),
            recorded_steps: recorded_steps as u64,
            damage: recording.damage.clone(),
            reference,
        });
        Ok(plan)
    });
    let result = planned.and_then(|plan| execute(&plan));
    if let Some(path) = scenario_file {
        let _ = std::fs::remove_file(path);
    }
    result
}

/// What `aods replay` compares the replayed estimates with.
#[derive(Debug)]
struct ReplayOf {
    file: PathBuf,
    recorded_steps: u64,
    damage: Option<String>,
    reference: Reference,
}

/// The recorded estimates, by valid time.
#[derive(Debug, Clone, Default)]
struct Reference {
    attitude: BTreeMap<i64, AttitudeEstimate>,
    orbit: BTreeMap<i64, OrbitEstimate>,
    last_truth_ns: Option<i64>,
}

impl Reference {
    fn of(recording: &recording::Recording) -> Reference {
        let mut reference = Reference::default();
        for (h, p) in recording.samples::<AttitudeEstimate>().0 {
            reference.attitude.entry(h.t_valid_ns).or_insert(p);
        }
        for (h, p) in recording.samples::<OrbitEstimate>().0 {
            reference.orbit.entry(h.t_valid_ns).or_insert(p);
        }
        reference.last_truth_ns = recording
            .samples::<Truth>()
            .0
            .iter()
            .map(|(h, _)| h.t_valid_ns)
            .max();
        reference
    }
}

/// How the replayed estimates compare with the recorded ones.
#[derive(Debug, Default)]
struct Comparison {
    attitude_compared: u64,
    attitude_identical: u64,
    attitude_difference_deg: ErrorSeries,
    orbit_compared: u64,
    orbit_identical: u64,
    position_difference_m: ErrorSeries,
}

impl Comparison {
    fn attitude(&mut self, replayed: &AttitudeEstimate, recorded: &AttitudeEstimate) {
        self.attitude_compared += 1;
        self.attitude_identical += u64::from(replayed == recorded);
        let (a, b) = (replayed.q_body_from_eci_wxyz, recorded.q_body_from_eci_wxyz);
        // The rotation between the two, from the vector part of conj(a) * b: exactly 0 for
        // equal quaternions (no arccos of a rounded 1).
        let w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
        // Each term paired with its mirror, so that equal inputs cancel exactly.
        let x = (a[0] * b[1] - a[1] * b[0]) + (a[3] * b[2] - a[2] * b[3]);
        let y = (a[0] * b[2] - a[2] * b[0]) + (a[1] * b[3] - a[3] * b[1]);
        let z = (a[0] * b[3] - a[3] * b[0]) + (a[2] * b[1] - a[1] * b[2]);
        let angle = 2.0 * (x * x + y * y + z * z).sqrt().atan2(w.abs());
        self.attitude_difference_deg.push(angle.to_degrees());
    }

    fn orbit(&mut self, replayed: &OrbitEstimate, recorded: &OrbitEstimate) {
        self.orbit_compared += 1;
        self.orbit_identical += u64::from(replayed == recorded);
        let d: f64 = (0..3)
            .map(|i| (replayed.r_eci_m[i] - recorded.r_eci_m[i]).powi(2))
            .sum();
        self.position_difference_m.push(d.sqrt());
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Validate

/// A run whose every argument was checked: nothing has started yet.
#[derive(Debug)]
struct Plan {
    args: RunArgs,
    scenario_name: String,
    /// The scenario's epoch, TAI ns.
    epoch_ns: i64,
    seed: u64,
    duration_s: f64,
    domain: Domain,
    /// The arguments of every child.
    service_args: ServiceArgs,
    binaries: Vec<(Stage, PathBuf)>,
    /// `aods replay`: the recording replayed and what it is compared with.
    replay: Option<ReplayOf>,
}

impl Plan {
    fn validate(args: RunArgs) -> anyhow::Result<Plan> {
        Self::validate_with(args, None)
    }

    /// [`Plan::validate`] with the run's length given (`aods replay`: the recording's).
    fn validate_with(args: RunArgs, duration_s: Option<f64>) -> anyhow::Result<Plan> {
        let scenario = sim::Scenario::load(&args.run.scenario).context("--scenario")?;
        if args.devices == DevicesArg::Linux {
            if !args.pacing.realtime {
                bail!(
                    "--devices linux needs --realtime: real devices are read on acquisition's own \
                     schedule, and lockstep is led by the simulator"
                );
            }
            if scenario.devices.is_none() {
                bail!("--devices linux: the scenario has no [devices] section (docs/devices.md)");
            }
        }
        let epoch = scenario.epoch().context("--scenario")?;
        let duration_s = duration_s
            .or_else(|| args.run.duration_s(&scenario))
            .unwrap_or(scenario.duration_s);
        let seed = args.run.seed.unwrap_or(scenario.seed);
        let domain_name = args
            .domain
            .clone()
            .unwrap_or_else(|| format!("run{}", std::process::id()));
        let domain = Domain::new(&domain_name)?;
        let binaries = SERVICES
            .iter()
            .map(|stage| Ok((*stage, sibling_binary(stage.binary_name())?)))
            .collect::<Result<Vec<_>, BusError>>()?;
        let timing = if args.pacing.realtime {
            Timing::Realtime {
                speed: args.pacing.speed,
            }
        } else {
            Timing::Lockstep {
                stage_timeout: Duration::from_millis(args.stage_timeout_ms),
            }
        };
        // The services' defaults (no replay, no --rt, ...), then what this run sets.
        let mut service_args = ServiceArgs::parse(&[], None, None)?;
        service_args.domain = domain_name;
        service_args.timing = timing;
        service_args.scenario = Some(PathBuf::from(&args.run.scenario));
        service_args.seed = Some(seed);
        service_args.duration_s = Some(duration_s);
        // The services die with this process, even when it is SIGKILLed.
        service_args.supervisor_pid = Some(std::process::id());
        service_args.devices = args.devices.devices();
        if args.pacing.realtime {
            // The OBC clock as set by ground, and the device emulator's world, on one grid:
            // the scenario's epoch a start-up allowance from now (docs/design.md "Flight
            // timing").
            let allowance = i64::try_from(START_ALLOWANCE.as_nanos()).unwrap_or(i64::MAX);
            service_args.time_anchor_ns = Some(bus::monotonic_ns() + allowance);
        }
        if let Some(dir) = &args.run.out {
            prepare_out_dir(dir)?;
        }
        Ok(Plan {
            scenario_name: scenario.name,
            epoch_ns: epoch.tai_ns(),
            seed,
            duration_s,
            domain,
            service_args,
            binaries,
            replay: None,
            args,
        })
    }

    /// Steps of the run: the last lands on or before the duration.
    fn steps(&self) -> usize {
        (self.duration_s / mission::STEP_S).floor() as usize + 1
    }

    /// What a recording of this run says of it.
    fn run_info(&self) -> recording::RunInfo {
        let scenario = &self.args.run.scenario;
        recording::RunInfo {
            format_version: recording::FORMAT_VERSION,
            scenario: scenario.clone(),
            scenario_toml: sim::Scenario::text(scenario),
            aods_version: env!("CARGO_PKG_VERSION").to_string(),
            seed: self.seed,
            epoch_ns: self.epoch_ns,
            duration_s: self.duration_s,
            convergence_s: self.args.run.convergence_s,
            timing: self.timing_label(),
            speed: self.args.pacing.realtime.then_some(self.args.pacing.speed),
        }
    }

    fn timing_label(&self) -> String {
        if self.args.pacing.realtime {
            format!("realtime x{}", self.args.pacing.speed)
        } else {
            "lockstep".to_owned()
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Spawn

/// The recorder's subscriptions.
#[derive(Debug)]
struct Inputs {
    truth: Subscriber<Truth>,
    attitude: Subscriber<AttitudeEstimate>,
    orbit: Subscriber<OrbitEstimate>,
    health: Subscriber<Health>,
    /// With `--record`: every other topic, recorded and not evaluated.
    taps: Option<Taps>,
}

/// The topics the recorder only records.
#[derive(Debug)]
struct Taps {
    sun: Subscriber<ipc_types::RawSunSensors>,
    mag: Subscriber<ipc_types::RawMagnetometer>,
    star_tracker: Subscriber<ipc_types::RawStarTracker>,
    gps: Subscriber<ipc_types::RawGpsFix>,
    rail: Subscriber<ipc_types::GpsPowerRail>,
    frame: Subscriber<ipc_types::SensorFrame>,
    fix: Subscriber<ipc_types::GpsFix>,
    command: Subscriber<ipc_types::GpsPowerCommand>,
    sun_vector: Subscriber<ipc_types::SunVector>,
    mag_vector: Subscriber<ipc_types::MagVector>,
    quaternion: Subscriber<ipc_types::StarTrackerQuat>,
    attitude_checkpoint: Subscriber<ipc_types::AttitudeCheckpoint>,
    orbit_checkpoint: Subscriber<ipc_types::OrbitCheckpoint>,
    markers: Subscriber<ipc_types::StepDone>,
}

impl Taps {
    fn subscribe(bus: &bus::Bus) -> Result<Taps, BusError> {
        Ok(Taps {
            sun: bus.subscriber()?,
            mag: bus.subscriber()?,
            star_tracker: bus.subscriber()?,
            gps: bus.subscriber()?,
            rail: bus.subscriber()?,
            frame: bus.subscriber()?,
            fix: bus.subscriber()?,
            command: bus.subscriber()?,
            sun_vector: bus.subscriber()?,
            mag_vector: bus.subscriber()?,
            quaternion: bus.subscriber()?,
            attitude_checkpoint: bus.subscriber()?,
            orbit_checkpoint: bus.subscriber()?,
            markers: bus.subscriber()?,
        })
    }

    /// Records everything received since the last call, the raw topics first.
    fn drain_into(&self, recorder: &mut Recorder) -> anyhow::Result<()> {
        tap(&self.sun, 0, recorder)?;
        tap(&self.mag, 1, recorder)?;
        tap(&self.star_tracker, 2, recorder)?;
        tap(&self.gps, 3, recorder)?;
        tap(&self.rail, 4, recorder)?;
        tap(&self.frame, 5, recorder)?;
        tap(&self.fix, 6, recorder)?;
        tap(&self.command, 7, recorder)?;
        tap(&self.sun_vector, 8, recorder)?;
        tap(&self.mag_vector, 9, recorder)?;
        tap(&self.quaternion, 10, recorder)?;
        tap(&self.attitude_checkpoint, 11, recorder)?;
        tap(&self.orbit_checkpoint, 12, recorder)?;
        tap(&self.markers, 13, recorder)
    }
}

/// Recorded-only topics ([`Taps`]); the evaluated ones follow, the truth first.
const TAPS: usize = 14;
const TRUTH_TAP: usize = TAPS;

/// Records every sample queued on `subscriber`, the topic's `index`-th.
fn tap<T: ipc_types::TopicPayload + ipc_types::record::LeBytes>(
    subscriber: &Subscriber<T>,
    index: usize,
    recorder: &mut Recorder,
) -> anyhow::Result<()> {
    let mut failed = None;
    subscriber.drain(|r| {
        if failed.is_none() {
            failed = recorder.record(index, &r.header, &r.payload).err();
        }
    })?;
    failed.map_or(Ok(()), Err)
}

impl Inputs {
    fn subscribe(shell: &StageShell, recording: bool) -> Result<Inputs, BusError> {
        let bus = shell.bus();
        Ok(Inputs {
            truth: bus.subscriber()?,
            attitude: bus.subscriber()?,
            orbit: bus.subscriber()?,
            health: bus.subscriber()?,
            taps: recording.then(|| Taps::subscribe(bus)).transpose()?,
        })
    }

    /// Hands everything received since the last call to `recorder`: the truth first, then
    /// (with `--record`) the recorded-only topics, so that the raw samples of a step, which the
    /// simulator published before its truth, are recorded in the same chunk as that truth or
    /// an earlier one: a recording cut short never holds a step's truth without its raw
    /// samples.
    fn drain_into(&self, recorder: &mut Recorder) -> anyhow::Result<()> {
        let mut failed: Option<anyhow::Error> = None;
        let mut keep = |result: anyhow::Result<()>| {
            if let Err(e) = result
                && failed.is_none()
            {
                failed = Some(e);
            }
        };
        self.truth.drain(|r| {
            keep(recorder.record(TRUTH_TAP, &r.header, &r.payload));
            recorder.truth(r.header.t_valid_ns, r.header.t_published_ns, r.payload);
        })?;
        if let Some(taps) = &self.taps {
            taps.drain_into(recorder)?;
        }
        self.attitude.drain(|r| {
            keep(recorder.record(TAPS + 1, &r.header, &r.payload));
            let h = r.header;
            recorder.attitude(
                h.t_valid_ns,
                h.t_published_ns,
                h.producer_instance_id,
                &r.payload,
            );
        })?;
        self.orbit.drain(|r| {
            keep(recorder.record(TAPS + 2, &r.header, &r.payload));
            recorder.orbit(r.header.t_valid_ns, r.header.t_published_ns, &r.payload);
        })?;
        self.health.drain(|r| {
            keep(recorder.record(TAPS + 3, &r.header, &r.payload));
            recorder.health.insert(r.payload.stage, r.payload);
        })?;
        failed.map_or(Ok(()), Err)
    }
}

/// A started run: the recorder's node and the supervised children.
#[derive(Debug)]
struct Launched {
    shell: StageShell,
    inputs: Inputs,
    supervisor: Arc<Supervisor>,
    watcher: JoinHandle<()>,
    /// The children's pids at the start, by binary name.
    pids: BTreeMap<String, u32>,
}

/// Opens the recorder's node first (so that it misses no sample), then starts the children
/// and their supervisor.
fn launch(plan: &Plan) -> anyhow::Result<Launched> {
    // Two runs in one domain would mix their samples: a domain with a live node is refused
    // (the dead nodes of an earlier, killed run are cleaned up by the first node to open).
    let census = node_census(&plan.domain)?;
    if census.alive > 0 {
        bail!(
            "--domain {}: in use by {} live process(es); stop them or choose another domain",
            plan.domain.name(),
            census.alive
        );
    }
    let shell = StageShell::open(Stage::Recorder, &plan.service_args)?;
    let inputs = Inputs::subscribe(&shell, plan.args.record.is_some())?;
    let child_args = plan.service_args.to_args();
    let services = start_services(&plan.binaries, &child_args)?;
    let supervisor = Arc::new(Supervisor::new(services, child_args));
    let watcher = Supervisor::watch(&supervisor);
    let pids = supervisor.pids();
    eprintln!(
        "aods run: domain {}, {} s, {} ({})",
        plan.domain.name(),
        plan.duration_s,
        if plan.args.pacing.realtime {
            "real time"
        } else {
            "lockstep"
        },
        plan.scenario_name
    );
    Ok(Launched {
        shell,
        inputs,
        supervisor,
        watcher,
        pids,
    })
}

/// Real time: how long after the services are spawned the run's first step is due (the
/// time anchor). Start-up (process, node and ports) takes 0.1-0.3 s per service here; a
/// service still starting at the anchor joins at the cycle then due.
const START_ALLOWANCE: Duration = Duration::from_millis(1500);

/// Starts every child in order; if one cannot be started, kills those already started.
fn start_services(binaries: &[(Stage, PathBuf)], args: &[String]) -> anyhow::Result<Vec<Service>> {
    let mut services: Vec<Service> = Vec::new();
    for (stage, binary) in binaries {
        let child = match Supervisor::spawn(binary, args) {
            Ok(child) => child,
            Err(e) => {
                for started in &mut services {
                    let _ = started.child.kill();
                    let _ = started.child.wait();
                }
                return Err(e);
            }
        };
        eprintln!(
            "aods run: started {} pid {}",
            stage.binary_name(),
            child.id()
        );
        services.push(Service::new(*stage, binary.clone(), child));
    }
    Ok(services)
}

/// The restart policy of `aods run`, that of the systemd units in `deploy/systemd/`: a service
/// that exits while the run goes on is restarted (whatever its exit status: the run asked
/// nothing of it), at most [`START_LIMIT_BURST`] starts of one service within any
/// [`START_LIMIT_INTERVAL`] (the first start included, as systemd counts them); one that dies
/// again sooner than that has failed for good and is left down, as systemd leaves a unit that
/// hit its start limit. A crash loop is slowed down: the first restart of an instance that ran
/// is immediate, a restarted instance that dies within [`STABLE_RUN`] is restarted after
/// [`RESTART_BACKOFF_FIRST`], doubled for each further one up to [`RESTART_BACKOFF_MAX`].
pub const START_LIMIT_BURST: usize = 5;
/// See [`START_LIMIT_BURST`] (`StartLimitIntervalSec=60` in the units).
pub const START_LIMIT_INTERVAL: Duration = Duration::from_secs(60);
/// A restarted instance that lived less than this before it died is part of a crash loop.
pub const STABLE_RUN: Duration = Duration::from_secs(10);
/// Delay before the restart of the first instance of a crash loop.
pub const RESTART_BACKOFF_FIRST: Duration = Duration::from_millis(100);
/// Longest delay before a restart (the units' `RestartSec=1`).
pub const RESTART_BACKOFF_MAX: Duration = Duration::from_secs(1);

/// What the supervisor decides when a child exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Decision {
    /// Start a new instance after this delay (zero: at once).
    RestartAfter(Duration),
    /// The start limit is reached: the service is left down.
    GiveUp,
}

/// The start history of one service under [`START_LIMIT_BURST`].
#[derive(Debug, Clone, Default)]
struct StartLimit {
    /// Start times of the service within the last [`START_LIMIT_INTERVAL`].
    starts: std::collections::VecDeque<Instant>,
    /// Consecutive restarted instances that died within [`STABLE_RUN`].
    crash_loop: u32,
}

impl StartLimit {
    fn started(&mut self, at: Instant) {
        self.starts.push_back(at);
    }

    /// Starts within the interval before `now`.
    fn recent(&mut self, now: Instant) -> usize {
        while self
            .starts
            .front()
            .is_some_and(|s| now.duration_since(*s) >= START_LIMIT_INTERVAL)
        {
            self.starts.pop_front();
        }
        self.starts.len()
    }

    /// The decision for an instance started at `started` (a restart if `restarted`) that
    /// exited at `now`.
    fn decide(&mut self, started: Instant, restarted: bool, now: Instant) -> Decision {
        if self.recent(now) >= START_LIMIT_BURST {
            return Decision::GiveUp;
        }
        if restarted && now.duration_since(started) < STABLE_RUN {
            self.crash_loop += 1;
        } else {
            self.crash_loop = 0;
        }
        let delay = match self.crash_loop {
            0 => Duration::ZERO,
            n => RESTART_BACKOFF_FIRST
                .saturating_mul(1 << (n - 1).min(16))
                .min(RESTART_BACKOFF_MAX),
        };
        Decision::RestartAfter(delay)
    }
}

/// Where a supervised service is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ServiceState {
    /// Its current instance runs (or has exited and is about to be seen).
    Running,
    /// Its instance exited; a new one starts at `due` (crash-loop back-off).
    Restarting { due: Instant },
    /// It hit its start limit and is left down.
    Failed,
}

/// One child process and how it is restarted.
#[derive(Debug)]
struct Service {
    stage: Stage,
    binary: PathBuf,
    child: Child,
    /// When the current instance was started.
    started: Instant,
    state: ServiceState,
    limit: StartLimit,
    restarts: u64,
}

impl Service {
    fn new(stage: Stage, binary: PathBuf, child: Child) -> Self {
        let started = Instant::now();
        let mut limit = StartLimit::default();
        limit.started(started);
        Self {
            stage,
            binary,
            child,
            started,
            state: ServiceState::Running,
            limit,
            restarts: 0,
        }
    }

    fn name(&self) -> &'static str {
        self.stage.binary_name()
    }
}

/// The supervised children, shared between the recorder (main thread) and the watcher.
#[derive(Debug)]
struct Supervisor {
    services: Mutex<Vec<Service>>,
    stopping: AtomicBool,
    /// Why the run cannot go on (a child that could not be started, or a simulator that hit
    /// its start limit: nothing paces the run without it); the run is then shut down.
    failed: Mutex<Option<anyhow::Error>>,
    /// The children's command-line arguments.
    args: Vec<String>,
}

/// What the supervisor reports after the shutdown.
#[derive(Debug)]
struct Stopped {
    /// Children that had to be SIGKILLed.
    killed: Vec<String>,
    /// Restarts of each service.
    restarts: BTreeMap<String, u64>,
    /// Services left down after they hit their start limit.
    failed_services: Vec<String>,
    failure: Option<anyhow::Error>,
}

impl Stopped {
    fn restarts(&self) -> u64 {
        self.restarts.values().sum()
    }
}

impl Supervisor {
    fn new(services: Vec<Service>, args: Vec<String>) -> Self {
        Self {
            services: Mutex::new(services),
            stopping: AtomicBool::new(false),
            failed: Mutex::new(None),
            args,
        }
    }

    /// Starts `binary args`; with `AODS_SERVICE_WRAPPER` set (e.g. `qemu-aarch64-static -L
    /// /usr/aarch64-linux-gnu`, to run the OBC's binaries on a bench machine, or `valgrind`),
    /// as `WRAPPER... binary args`. The wrapper must run the service in its own process (as
    /// qemu-user and valgrind do), so that the service's parent stays this process.
    fn spawn(binary: &PathBuf, args: &[String]) -> anyhow::Result<Child> {
        let wrapper = std::env::var("AODS_SERVICE_WRAPPER").unwrap_or_default();
        let mut words = wrapper.split_whitespace();
        let mut command = match words.next() {
            Some(program) => {
                let mut c = Command::new(program);
                c.args(words).arg(binary);
                c
            }
            None => Command::new(binary),
        };
        // Own process group: a Ctrl-C at the terminal reaches `aods run` only, which then
        // shuts the children down in order instead of racing their restarts.
        command
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .process_group(0);
        if std::env::var_os("RUST_LOG").is_none() {
            command.env("RUST_LOG", "warn");
        }
        command
            .spawn()
            .with_context(|| format!("starting {}", binary.display()))
    }

    /// The watcher thread: checks the children every [`SUPERVISION_PERIOD`] until the
    /// shutdown.
    fn watch(supervisor: &Arc<Supervisor>) -> JoinHandle<()> {
        let supervisor = Arc::clone(supervisor);
        std::thread::spawn(move || {
            while !supervisor.stopping.load(Ordering::SeqCst) {
                supervisor.supervise();
                std::thread::sleep(SUPERVISION_PERIOD);
            }
        })
    }

    /// Ends the run: records why and wakes the recorder's run loop, which then shuts the run
    /// down.
    fn abandon(&self, error: anyhow::Error) {
        if let Ok(mut failed) = self.failed.lock() {
            failed.get_or_insert(error);
        }
        let _ = send_terminate(std::process::id());
    }

    /// Checks every child once; restarts the dead ones (when due) while the run is not
    /// stopping.
    fn supervise(&self) {
        let Ok(mut services) = self.services.lock() else {
            return;
        };
        for service in services.iter_mut() {
            if self.stopping.load(Ordering::SeqCst) {
                return;
            }
            let now = Instant::now();
            match service.state {
                ServiceState::Failed => {}
                ServiceState::Restarting { due } => {
                    if now >= due
                        && let Err(e) = self.start_again(service)
                    {
                        return self.abandon(e);
                    }
                }
                ServiceState::Running => {
                    let Ok(Some(status)) = service.child.try_wait() else {
                        continue;
                    };
                    if let Err(e) = self.exited(service, &status, now) {
                        return self.abandon(e);
                    }
                }
            }
        }
    }

    /// Decides what follows the exit of `service` with `status` seen at `now`, and starts it
    /// again if that is at once.
    fn exited(
        &self,
        service: &mut Service,
        status: &std::process::ExitStatus,
        now: Instant,
    ) -> anyhow::Result<()> {
        let name = service.name();
        let pid = service.child.id();
        let decision = service
            .limit
            .decide(service.started, service.restarts > 0, now);
        let starts = service.limit.recent(now);
        match decision {
            Decision::GiveUp => {
                eprintln!(
                    "aods run: {name} (pid {pid}) exited ({status}); not restarted: {starts} \
                     starts within {} s (start limit {START_LIMIT_BURST}); {name} failed",
                    START_LIMIT_INTERVAL.as_secs()
                );
                service.state = ServiceState::Failed;
                if service.stage == Stage::Sim {
                    bail!("{name} failed (start limit): nothing paces the run without it");
                }
                Ok(())
            }
            Decision::RestartAfter(delay) => {
                let when = if delay.is_zero() {
                    String::new()
                } else {
                    format!(" in {} ms (crash loop)", delay.as_millis())
                };
                eprintln!(
                    "aods run: {name} (pid {pid}) exited ({status}); restarting{when} \
                     (restart {} of {name}, {starts} of {START_LIMIT_BURST} starts in {} s)",
                    service.restarts + 1,
                    START_LIMIT_INTERVAL.as_secs()
                );
                service.state = ServiceState::Restarting { due: now + delay };
                if delay.is_zero() {
                    self.start_again(service)?;
                }
                Ok(())
            }
        }
    }

    /// Starts a new instance of `service`.
    fn start_again(&self, service: &mut Service) -> anyhow::Result<()> {
        let child = Self::spawn(&service.binary, &self.args)?;
        let now = Instant::now();
        eprintln!("aods run: restarted {} pid {}", service.name(), child.id());
        service.child = child;
        service.started = now;
        service.limit.started(now);
        service.restarts += 1;
        service.state = ServiceState::Running;
        Ok(())
    }

    fn pids(&self) -> BTreeMap<String, u32> {
        self.services
            .lock()
            .map(|s| {
                s.iter()
                    .map(|s| (s.name().to_string(), s.child.id()))
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Stops the watcher, shuts every child down and reports.
    fn stop(&self, watcher: JoinHandle<()>) -> Stopped {
        let killed = self.shut_down();
        let _ = watcher.join();
        let (restarts, failed_services) = self
            .services
            .lock()
            .map(|services| {
                (
                    services
                        .iter()
                        .map(|s| (s.name().to_string(), s.restarts))
                        .collect(),
                    services
                        .iter()
                        .filter(|s| s.state == ServiceState::Failed)
                        .map(|s| s.name().to_string())
                        .collect(),
                )
            })
            .unwrap_or_default();
        Stopped {
            killed,
            restarts,
            failed_services,
            failure: self.failed.lock().ok().and_then(|mut f| f.take()),
        }
    }

    /// SIGTERM to every child, wait, SIGKILL what is left, reap all. Returns the children
    /// that had to be killed.
    fn shut_down(&self) -> Vec<String> {
        self.stopping.store(true, Ordering::SeqCst);
        let Ok(mut services) = self.services.lock() else {
            return vec!["supervisor lock poisoned".to_string()];
        };
        for service in services.iter_mut() {
            if matches!(service.child.try_wait(), Ok(None)) {
                let _ = send_terminate(service.child.id());
            }
        }
        let deadline = Instant::now() + SHUTDOWN_GRACE;
        let mut killed = Vec::new();
        for service in services.iter_mut() {
            loop {
                match service.child.try_wait() {
                    Ok(Some(_)) | Err(_) => break,
                    Ok(None) if Instant::now() >= deadline => {
                        let _ = service.child.kill();
                        let _ = service.child.wait();
                        killed.push(service.name().to_string());
                        break;
                    }
                    Ok(None) => std::thread::sleep(SUPERVISION_PERIOD),
                }
            }
        }
        killed
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Record

/// What the recording gave, after the shutdown.
#[derive(Debug)]
struct Recorded {
    recorder: Recorder,
    wall_s: f64,
    pids: BTreeMap<String, u32>,
    restarts: u64,
    restarts_by_service: BTreeMap<String, u64>,
    failed_services: Vec<String>,
    killed: Vec<String>,
    leftover_files: Vec<String>,
}

/// Records until the final step, then shuts the run down and cleans its domain (also when
/// the recording failed).
fn record(plan: &Plan, launched: Launched, mut recorder: Recorder) -> anyhow::Result<Recorded> {
    let Launched {
        shell,
        inputs,
        supervisor,
        watcher,
        pids,
    } = launched;
    let started = Instant::now();
    let completed = record_steps(plan, shell, &inputs, &mut recorder);
    eprintln!();
    let wall_s = started.elapsed().as_secs_f64();
    let stopped = supervisor.stop(watcher);
    drop(inputs);
    let leftovers = clean_domain(&plan.domain);
    let completed = completed?;
    recorder.finish_csv()?;
    if let Some(failure) = stopped.failure {
        return Err(failure.context("a service could not be kept running"));
    }
    if !completed {
        bail!("interrupted before the final step");
    }
    Ok(Recorded {
        recorder,
        wall_s,
        pids,
        restarts: stopped.restarts(),
        restarts_by_service: stopped.restarts,
        failed_services: stopped.failed_services,
        killed: stopped.killed,
        leftover_files: leftovers?,
    })
}

/// Runs the recorder's lockstep loop; returns whether the final step was recorded (and not
/// a signal ending the run first).
fn record_steps(
    plan: &Plan,
    shell: StageShell,
    inputs: &Inputs,
    recorder: &mut Recorder,
) -> anyhow::Result<bool> {
    let mut progress = Progress::new(plan.epoch_ns, plan.duration_s);
    let mut completed = false;
    shell.run_consumer::<anyhow::Error>(
        &[Stage::Sim, Stage::AttitudeUkf, Stage::OrbitUkf],
        &[
            &inputs.truth,
            &inputs.attitude,
            &inputs.orbit,
            &inputs.health,
        ],
        |_, step| {
            inputs.drain_into(recorder)?;
            if let Some(recording) = recorder.recording.as_mut() {
                recording.end_step().context("--record")?;
            }
            recorder.step(step.step, step.t_ns)?;
            completed = step.final_step != 0;
            progress.show(step.t_ns, completed);
            Ok(StepReport {
                finished: completed,
                ..StepReport::default()
            })
        },
    )?;
    Ok(completed)
}

/// Progress on stderr, once a wall-clock second and at the final step.
#[derive(Debug)]
struct Progress {
    epoch_ns: i64,
    duration_s: f64,
    last: Instant,
}

impl Progress {
    fn new(epoch_ns: i64, duration_s: f64) -> Self {
        Self {
            epoch_ns,
            duration_s,
            last: Instant::now(),
        }
    }

    fn show(&mut self, t_ns: i64, final_step: bool) {
        if self.last.elapsed() > Duration::from_secs(1) || final_step {
            self.last = Instant::now();
            let done_s = (t_ns - self.epoch_ns) as f64 * 1e-9;
            eprint!(
                "\raods run: {:5.1} % ({done_s:.0} / {:.0} s)",
                100.0 * done_s / self.duration_s,
                self.duration_s
            );
        }
    }
}

/// Evaluation of the estimates against the truth, step by step, with the engine's own
/// evaluation ([`StepRecord::evaluate`]) and statistics ([`Collector`]).
#[derive(Debug)]
struct Recorder {
    epoch_ns: i64,
    convergence_s: f64,
    /// Samples of the steps not yet evaluated, by valid time (TAI ns).
    truth: BTreeMap<i64, Truth>,
    attitude: BTreeMap<i64, (attitude_ukf::AttitudeEstimate, AcceptedUpdates)>,
    /// Orbit estimates, with what each reports of the fix used in the step that made it.
    orbit: BTreeMap<i64, OrbitReport>,
    /// When each recent step's sensor samples were read, by valid time, kept for
    /// [`LATENCY_HORIZON_NS`]: in real time the flight cycle's deadline (acquisition reads its
    /// devices then), in lockstep the simulator's publication (its truth sample's header).
    samples_published_ns: BTreeMap<i64, i64>,
    /// Real time: the flight cycles' grid, (time anchor, speed).
    flight_grid: Option<(i64, f64)>,
    last_orbit: Option<OrbitOutput>,
    extrapolation_gravity: Geopotential,
    collector: Collector,
    csv: Option<CsvWriter>,
    steps: u64,
    attitude_estimates: u64,
    attitude_stale: u64,
    orbit_estimates: u64,
    orbit_stale: u64,
    attitude_publishers: Vec<u64>,
    attitude_first_t_ns: Option<i64>,
    health: BTreeMap<u8, Health>,
    /// Wall-clock latency of each attitude estimate received, us, whether or not its step is
    /// evaluated: its publication (header `t_published_ns`, `CLOCK_MONOTONIC` in real time)
    /// minus the step's flight-cycle deadline (real time; zero in lockstep, where both are
    /// the step time).
    attitude_latency_us: ErrorSeries,
    /// The same for each orbit estimate.
    orbit_latency_us: ErrorSeries,
    /// `--record`: the recording being written.
    recording: Option<recording::RecordingWriter>,
    /// Samples recorded.
    recorded_samples: u64,
    /// Per recorded topic, the gaps in its producers' sequence numbers: samples a queue
    /// overwrote before the recorder read them, which the recording lacks.
    recording_gaps: Vec<bus::InputGuard>,
    /// `aods replay`: the recorded estimates, and how the replayed ones compare.
    reference: Option<Reference>,
    comparison: Comparison,
}

/// The samples of one step, taken out of the recorder.
#[derive(Debug)]
struct Due {
    truth: Option<Truth>,
    attitude: Option<(attitude_ukf::AttitudeEstimate, AcceptedUpdates)>,
    orbit: Option<OrbitReport>,
}

impl Recorder {
    /// An empty recorder for `plan`, writing `timeseries.csv` with `--out`.
    fn new(plan: &Plan) -> anyhow::Result<Self> {
        let steps = plan.steps();
        let csv = match &plan.args.run.out {
            Some(dir) => Some(CsvWriter::create(&dir.join("timeseries.csv"))?),
            None => None,
        };
        Ok(Self {
            epoch_ns: plan.epoch_ns,
            convergence_s: plan.args.run.convergence_s,
            truth: BTreeMap::new(),
            attitude: BTreeMap::new(),
            orbit: BTreeMap::new(),
            samples_published_ns: BTreeMap::new(),
            flight_grid: plan
                .service_args
                .time_anchor_ns
                .map(|anchor| (anchor, plan.args.pacing.speed)),
            last_orbit: None,
            extrapolation_gravity: Geopotential::j2_only(),
            collector: Collector::new(steps),
            csv,
            steps: 0,
            attitude_estimates: 0,
            attitude_stale: 0,
            orbit_estimates: 0,
            orbit_stale: 0,
            attitude_publishers: Vec::new(),
            attitude_first_t_ns: None,
            health: BTreeMap::new(),
            attitude_latency_us: ErrorSeries::with_capacity(steps),
            orbit_latency_us: ErrorSeries::with_capacity(steps),
            recording: plan
                .args
                .record
                .as_deref()
                .map(|path| recording::RecordingWriter::create(path, &plan.run_info()))
                .transpose()
                .context("--record")?,
            recorded_samples: 0,
            recording_gaps: vec![bus::InputGuard::new(); TAPS + 4],
            reference: plan.replay.as_ref().map(|r| r.reference.clone()),
            comparison: Comparison::default(),
        })
    }

    /// With `--record`, appends one sample of the `index`-th recorded topic to the
    /// recording, and counts the samples of the topic it missed.
    fn record<T: ipc_types::TopicPayload + ipc_types::record::LeBytes>(
        &mut self,
        index: usize,
        header: &ipc_types::SampleHeader,
        payload: &T,
    ) -> anyhow::Result<()> {
        if let Some(recording) = self.recording.as_mut() {
            recording.write(header, payload).context("--record")?;
            self.recorded_samples += 1;
            if let Some(gaps) = self.recording_gaps.get_mut(index) {
                // Only the gap count is used: every sample is recorded, whatever it holds.
                let _ = gaps.check(header, payload, i64::MAX);
            }
        }
        Ok(())
    }

    /// Samples the recording lacks (overwritten in a queue before the recorder read them).
    fn recording_lost(&self) -> u64 {
        self.recording_gaps.iter().map(|g| g.counts().lost).sum()
    }

    /// The latency of an estimate valid at `t_ns` and published at `published_ns`, us, if the
    /// publication of that step's samples is known.
    fn latency_us(&self, t_ns: i64, published_ns: i64) -> Option<f64> {
        let samples_ns = self.samples_published_ns.get(&t_ns)?;
        Some((published_ns - samples_ns) as f64 * 1e-3)
    }

    fn truth(&mut self, t_ns: i64, published_ns: i64, truth: Truth) {
        let read_ns = match self.flight_grid {
            Some((anchor, speed)) => anchor + ((t_ns - self.epoch_ns) as f64 / speed) as i64,
            None => published_ns,
        };
        self.samples_published_ns.insert(t_ns, read_ns);
        self.truth.insert(t_ns, truth);
    }

    fn attitude(
        &mut self,
        t_ns: i64,
        published_ns: i64,
        producer: u64,
        payload: &AttitudeEstimate,
    ) {
        if let Some(latency) = self.latency_us(t_ns, published_ns) {
            self.attitude_latency_us.push(latency);
        }
        if let Some(recorded) = self.reference.as_ref().and_then(|r| r.attitude.get(&t_ns)) {
            self.comparison.attitude(payload, recorded);
        }
        self.attitude_estimates += 1;
        self.attitude_first_t_ns.get_or_insert(t_ns);
        self.attitude_stale += u64::from(payload.stale != 0);
        if !self.attitude_publishers.contains(&producer) {
            self.attitude_publishers.push(producer);
        }
        self.attitude
            .insert(t_ns, wire::attitude_report(t_ns, payload));
    }

    fn orbit(&mut self, t_ns: i64, published_ns: i64, payload: &OrbitEstimate) {
        if let Some(latency) = self.latency_us(t_ns, published_ns) {
            self.orbit_latency_us.push(latency);
        }
        if let Some(recorded) = self.reference.as_ref().and_then(|r| r.orbit.get(&t_ns)) {
            self.comparison.orbit(payload, recorded);
        }
        let report = wire::orbit_report(t_ns, payload);
        self.orbit_estimates += 1;
        self.orbit_stale += u64::from(!report.fresh);
        self.orbit.insert(t_ns, report);
    }

    /// Takes the samples valid at `t_ns` out, and drops those of earlier steps still queued
    /// (steps skipped while a stage was absent); their orbit estimates still count as the
    /// latest.
    fn take_due(&mut self, t_ns: i64) -> Due {
        let later = self.orbit.split_off(&(t_ns + 1));
        let due = std::mem::replace(&mut self.orbit, later);
        if let Some(latest) = due.values().next_back() {
            self.last_orbit = Some(latest.output);
        }
        let truth = self.truth.remove(&t_ns);
        let attitude = self.attitude.remove(&t_ns);
        self.truth = self.truth.split_off(&t_ns);
        self.attitude = self.attitude.split_off(&t_ns);
        self.samples_published_ns = self
            .samples_published_ns
            .split_off(&(t_ns - LATENCY_HORIZON_NS));
        Due {
            truth,
            attitude,
            orbit: due.get(&t_ns).copied(),
        }
    }

    /// The latest orbit output moved to `t_ns`, with that output's covariance, as the
    /// attitude stage moves it.
    fn orbit_now(&self, t_ns: i64) -> anyhow::Result<Option<OrbitOutput>> {
        let Some(latest) = self.last_orbit else {
            return Ok(None);
        };
        let now = latest
            .moved_to(Epoch::from_tai_ns(t_ns), &self.extrapolation_gravity)
            .with_context(|| format!("orbit output not extrapolated to {t_ns} ns"))?;
        Ok(Some(now))
    }

    /// Evaluates step `step` (valid at `t_ns`) once every sample of it arrived: the truth,
    /// the attitude estimate and the orbit estimate valid then (if any), and the latest orbit
    /// output moved to the step, as the attitude service and `aods sim` do. A step whose
    /// truth did not arrive is not evaluated.
    fn step(&mut self, step: u64, t_ns: i64) -> anyhow::Result<()> {
        let due = self.take_due(t_ns);
        let Some(truth) = due.truth else {
            return Ok(());
        };
        self.steps += 1;
        let orbit_now = self.orbit_now(t_ns)?;
        let (attitude, updates) = due
            .attitude
            .map_or((None, AcceptedUpdates::default()), |(estimate, updates)| {
                (Some(estimate), updates)
            });
        // As the engine: the step's time from its index, not from the nanoseconds.
        let t_s = step as f64 * mission::STEP_S;
        let record = StepRecord::evaluate(
            t_s,
            &TruthAt::from_payload(&truth),
            attitude.as_ref(),
            &updates,
            orbit_now.as_ref(),
            due.orbit.as_ref().map(|report| &report.output),
            &due.orbit
                .as_ref()
                .map_or_else(FixUpdate::default, FixUpdate::of_report),
        );
        self.collector.add(&record, t_s >= self.convergence_s);
        if let Some(csv) = self.csv.as_mut() {
            csv.write(&record)?;
        }
        Ok(())
    }

    fn finish_csv(&mut self) -> anyhow::Result<()> {
        if let Some(csv) = self.csv.take() {
            csv.finish()?;
        }
        if let Some(recording) = self.recording.take() {
            recording.finish().context("--record")?;
        }
        Ok(())
    }

    /// Fraction of the evaluated steps with the GPS receiver powered.
    fn gps_duty(&self) -> f64 {
        if self.steps > 0 {
            self.collector.gps_on_steps as f64 / self.steps as f64
        } else {
            0.0
        }
    }

    fn attitude_initialised_s(&self) -> Option<f64> {
        self.attitude_first_t_ns
            .map(|t| (t - self.epoch_ns) as f64 * 1e-9)
    }
}

/// Removes the resources of dead nodes, retires the domain, and lists what is left.
fn clean_domain(domain: &Domain) -> anyhow::Result<Vec<String>> {
    bus::Bus::open("aods-run-cleanup", domain)?.cleanup_dead_nodes();
    let census = node_census(domain)?;
    if census != bus::process::NodeCensus::default() {
        bail!("nodes left in the domain: {census:?}");
    }
    domain.retire()?;
    Ok(domain
        .leftover_files()?
        .into_iter()
        .map(|p| p.display().to_string())
        .collect())
}

// ---------------------------------------------------------------------------------------------
// 4. Summarise

/// Writes `summary.json` with `--out`, prints the summary, and fails if files of the domain
/// were left behind.
fn summarise(plan: &Plan, recorded: &Recorded) -> anyhow::Result<()> {
    let summary = summary_json(plan, recorded);
    if let Some(dir) = &plan.args.run.out {
        write_whole(
            &dir.join("summary.json"),
            &serde_json::to_string_pretty(&summary)?,
        )?;
    }
    if plan.args.run.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print!("{}", human_summary(plan, recorded));
    }
    if !recorded.leftover_files.is_empty() {
        bail!("files left in the domain: {:?}", recorded.leftover_files);
    }
    if !recorded.failed_services.is_empty() {
        bail!(
            "services left down after their start limit: {}",
            recorded.failed_services.join(", ")
        );
    }
    Ok(())
}

/// `1 (aods-prefilter 1; start limit 5 in 60 s)`.
fn restarts_line(recorded: &Recorded) -> String {
    let each: Vec<String> = recorded
        .restarts_by_service
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(name, n)| format!("{name} {n}"))
        .collect();
    let limit = format!(
        "start limit {START_LIMIT_BURST} in {} s",
        START_LIMIT_INTERVAL.as_secs()
    );
    if each.is_empty() {
        format!("0 ({limit})")
    } else {
        format!("{} ({}; {limit})", recorded.restarts, each.join(", "))
    }
}

/// Makes `--out DIR` ready before anything starts: creates it, proves it writable (a probe
/// file, created and removed), and removes a previous run's `summary.json`, so a run that
/// fails leaves no result that could be taken for its own.
fn prepare_out_dir(dir: &std::path::Path) -> anyhow::Result<()> {
    let flag = || format!("--out {}", dir.display());
    std::fs::create_dir_all(dir).with_context(flag)?;
    let probe = dir.join(".aods-write-probe");
    std::fs::write(&probe, b"").with_context(|| format!("{}: not writable", flag()))?;
    std::fs::remove_file(&probe).with_context(flag)?;
    match std::fs::remove_file(dir.join("summary.json")) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(e).with_context(|| format!("{}: an old summary.json", flag()))
        }
        _ => Ok(()),
    }
}

/// Writes `text` to `path` whole or not at all: to `<path>.partial`, synced, renamed over
/// `path` (a full or read-only file system leaves no half-written result; the partial file is
/// removed).
fn write_whole(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    use std::io::Write as _;
    let mut partial = path.as_os_str().to_owned();
    partial.push(".partial");
    let partial = PathBuf::from(partial);
    let written = std::fs::File::create(&partial)
        .and_then(|mut f| f.write_all(text.as_bytes()).and_then(|()| f.sync_all()))
        .with_context(|| partial.display().to_string())
        .and_then(|()| std::fs::rename(&partial, path).with_context(|| path.display().to_string()));
    if written.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    written
}

/// The short summary without `--json`.
fn human_summary(plan: &Plan, recorded: &Recorded) -> HumanSummary {
    let recorder = &recorded.recorder;
    let collected = &recorder.collector;
    let processes: Vec<String> = recorded
        .pids
        .iter()
        .map(|(name, pid)| format!("{name} {pid}"))
        .collect();
    let mut extra = vec![
        (
            "processes",
            format!("{}: {}", processes.len(), processes.join(", ")),
        ),
        ("restarts", restarts_line(recorded)),
    ];
    if !recorded.failed_services.is_empty() {
        extra.push(("failed (start limit)", recorded.failed_services.join(", ")));
    }
    if !recorded.killed.is_empty() {
        extra.push(("killed at shutdown", recorded.killed.join(", ")));
    }
    if let Some(path) = &plan.args.record {
        extra.push((
            "recorded",
            format!(
                "{} samples to {} ({} missed)",
                recorder.recorded_samples,
                path.display(),
                recorder.recording_lost()
            ),
        ));
    }
    if let Some(replay) = &plan.replay {
        let c = &recorder.comparison;
        let max =
            |q: [Option<f64>; 1]| q[0].map_or_else(|| "-".to_string(), |m| format!("{m:.3e}"));
        let att_max = max(c.attitude_difference_deg.quantiles([1.0]));
        let pos_max = max(c.position_difference_m.quantiles([1.0]));
        extra.push((
            "replayed",
            format!(
                "{} ({} recorded steps{})",
                replay.file.display(),
                replay.recorded_steps,
                replay
                    .damage
                    .as_deref()
                    .map_or(String::new(), |d| format!("; damaged: {d}"))
            ),
        ));
        extra.push((
            "vs recording",
            format!(
                "attitude {} of {} identical, max {} deg; orbit {} of {} identical, max {} m",
                c.attitude_identical,
                c.attitude_compared,
                att_max,
                c.orbit_identical,
                c.orbit_compared,
                pos_max
            ),
        ));
    }
    HumanSummary {
        command: if plan.replay.is_some() {
            "aods replay"
        } else {
            "aods run"
        },
        scenario: plan.scenario_name.clone(),
        seed: plan.seed,
        duration_s: plan.duration_s,
        convergence_s: plan.args.run.convergence_s,
        mode: plan.timing_label(),
        attitude_error_deg: collected.attitude.stats(),
        position_error_m: collected.position.stats(),
        gps_duty: recorder.gps_duty(),
        attitude_nees: collected.attitude_nees,
        orbit_nees: collected.orbit_nees,
        steps: recorder.steps,
        wall_s: recorded.wall_s,
        extra,
    }
}

/// The JSON summary: the keys of `aods sim --json`, and those of the processes and the bus.
fn summary_json(plan: &Plan, recorded: &Recorded) -> Value {
    let mut summary = statistics_json(plan, &recorded.recorder);
    if let (Value::Object(keys), Value::Object(more)) = (&mut summary, bus_json(plan, recorded)) {
        keys.extend(more);
    }
    summary
}

/// The keys `aods sim --json` has.
fn statistics_json(plan: &Plan, recorder: &Recorder) -> Value {
    let collected = &recorder.collector;
    json!({
        "scenario": plan.scenario_name,
        "seed": plan.seed,
        "duration_s": plan.duration_s,
        "step_s": mission::STEP_S,
        "convergence_s": plan.args.run.convergence_s,
        "sensors": engine::SensorSet::ALL.label(),
        "attitude_initialised_s": recorder.attitude_initialised_s(),
        "attitude_error_deg": stats_json(collected.attitude.stats()),
        "attitude_error_sunlit_deg": stats_json(collected.attitude_sunlit.stats()),
        "attitude_error_eclipse_deg": stats_json(collected.attitude_eclipse.stats()),
        "rate_error_deg_s": stats_json(collected.rate.stats()),
        "mag_bias_error_nT": stats_json(collected.mag_bias.stats()),
        "position_error_m": stats_json(collected.position.stats()),
        "velocity_error_m_s": stats_json(collected.velocity.stats()),
        "attitude_nees": collected.attitude_nees,
        "orbit_nees": collected.orbit_nees,
        "attitude_nis": collected.nis,
        "orbit_nis": collected.orbit_nis,
        // `aods sim` keys the bus does not carry (the prefilter's sun-vector error against the
        // true Sun, the stages' internal counters and the scheduler's own duty figure):
        // present, and null.
        "sun_vector_error_deg": null,
        "gps_scheduler_duty": null,
        "counters": null,
        "gps_duty": recorder.gps_duty(),
        "steps": recorder.steps,
    })
}

/// The keys of the processes, the bus and the timing.
fn bus_json(plan: &Plan, recorded: &Recorded) -> Value {
    let recorder = &recorded.recorder;
    let health: BTreeMap<String, Value> = recorder
        .health
        .iter()
        .filter_map(|(code, h)| {
            Stage::from_code(*code).map(|s| (s.binary_name().to_string(), health_json(h)))
        })
        .collect();
    let overruns = |stage: Stage| {
        recorder
            .health
            .get(&stage.code())
            .map_or(0, |h| h.deadline_overruns)
    };
    json!({
        "timing": plan.timing_label(),
        // Who owns the steps: the simulator's markers in lockstep, acquisition's flight
        // schedule in real time (docs/design.md "Flight timing").
        "paced_by": if plan.args.pacing.realtime { "acquisition" } else { "simulator" },
        "devices": plan.service_args.devices.name(),
        // Flight-cycle deadlines acquisition missed; world steps the device emulator put out
        // after the deadline of the cycle that reads them (that cycle read the step before).
        "deadline_overruns": overruns(Stage::Acquisition),
        "emulator_late_steps": overruns(Stage::Sim),
        "wall_s": recorded.wall_s,
        // Real time only: in lockstep every stamp is the step's simulated time.
        "latency_us": plan.args.pacing.realtime.then(|| json!({
            "attitude": latency_json(&recorder.attitude_latency_us),
            "orbit": latency_json(&recorder.orbit_latency_us),
        })),
        "domain": plan.domain.name(),
        "recording": plan.args.record.as_ref().map(|path| json!({
            "file": path.display().to_string(),
            "samples": recorder.recorded_samples,
            "lost": recorder.recording_lost(),
        })),
        "replay": plan.replay.as_ref().map(|r| replay_json(plan, r, &recorder.comparison)),
        "processes": recorded.pids,
        "restarts": recorded.restarts,
        "restarts_by_service": recorded.restarts_by_service,
        "failed_services": recorded.failed_services,
        "start_limit": {
            "burst": START_LIMIT_BURST,
            "interval_s": START_LIMIT_INTERVAL.as_secs(),
        },
        "killed_at_shutdown": recorded.killed,
        "leftover_files": recorded.leftover_files,
        "attitude_estimates": recorder.attitude_estimates,
        "attitude_estimates_stale": recorder.attitude_stale,
        "attitude_producer_instances": recorder.attitude_publishers.len(),
        "orbit_estimates": recorder.orbit_estimates,
        "orbit_estimates_stale": recorder.orbit_stale,
        "health": health,
        "stubs": [],
    })
}

/// How a replay compared with its recording: `recorded` estimates of the replayed steps,
/// `compared` (replayed ones with a recorded one at their time; a replayed filter that stopped
/// publishing shows as `compared` < `recorded`), `identical` of those, and the differences.
fn replay_json(plan: &Plan, replay: &ReplayOf, c: &Comparison) -> Value {
    let [p50, max] = c.attitude_difference_deg.quantiles([0.5, 1.0]);
    let [pos_p50, pos_max] = c.position_difference_m.quantiles([0.5, 1.0]);
    let last_t_ns = plan.epoch_ns + replay.recorded_steps.saturating_sub(1) as i64 * 1_000_000_000;
    let reference = &replay.reference;
    json!({
        "file": replay.file.display().to_string(),
        "recorded_steps": replay.recorded_steps,
        "damage": replay.damage,
        "attitude": {
            "recorded": reference.attitude.range(..=last_t_ns).count(),
            "compared": c.attitude_compared,
            "identical": c.attitude_identical,
            "difference_deg": { "p50": p50, "max": max },
        },
        "orbit": {
            "recorded": reference.orbit.range(..=last_t_ns).count(),
            "compared": c.orbit_compared,
            "identical": c.orbit_identical,
            "position_difference_m": { "p50": pos_p50, "max": pos_max },
        },
    })
}

fn stats_json(s: ErrorStats) -> Value {
    json!({ "count": s.count, "rms": s.rms, "p95": s.p95, "max": s.max })
}

fn latency_json(s: &ErrorSeries) -> Value {
    let [p50, p99, max] = s.quantiles([0.5, 0.99, 1.0]);
    json!({ "count": s.len(), "p50": p50, "p99": p99, "max": max })
}

/// A health report's counters as the summaries show them (`aods run --json`, `aods top`).
pub(crate) fn health_json(h: &Health) -> Value {
    json!({
        "accepted": h.accepted,
        "rejected_non_finite": h.rejected_non_finite,
        "rejected_duplicate": h.rejected_duplicate,
        "rejected_time_backwards": h.rejected_time_backwards,
        "rejected_time_ahead": h.rejected_time_ahead,
        "rejected_second_producer": h.rejected_second_producer,
        "input_lost": h.input_lost,
        "upstream_restarts": h.upstream_restarts,
        "stale_steps": h.stale_steps,
        "swept_notifications": h.swept_notifications,
        "start": ipc_types::StartKind::from_code(h.start).map(ipc_types::StartKind::name),
        "checkpoints_saved": h.checkpoints_saved,
        "checkpoint_failures": h.checkpoint_failures,
        "wall_clock_steps": h.wall_clock_steps,
        "deadline_overruns": h.deadline_overruns,
        "device_rejected": h.device_rejected,
        "device_frozen": h.device_frozen,
        "device_errors": h.device_errors,
        "obc_time_corrections": h.obc_time_corrections,
        "obc_time_offset_ns": h.obc_time_offset_ns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crash_loop_is_backed_off_and_stopped_at_the_start_limit() {
        let t0 = Instant::now();
        let mut limit = StartLimit::default();
        limit.started(t0);
        // The initial instance dies after 2 s: restarted at once.
        let died = t0 + Duration::from_secs(2);
        assert_eq!(
            limit.decide(t0, false, died),
            Decision::RestartAfter(Duration::ZERO)
        );
        limit.started(died);
        // Each restarted instance dies 100 ms later: 100, 200, 400 ms of back-off, then the
        // fifth start within 60 s is the last allowed.
        let mut started = died;
        for expected_ms in [100, 200, 400] {
            let at = started + Duration::from_millis(100);
            assert_eq!(
                limit.decide(started, true, at),
                Decision::RestartAfter(Duration::from_millis(expected_ms))
            );
            started = at + Duration::from_millis(expected_ms);
            limit.started(started);
        }
        assert_eq!(limit.recent(started), START_LIMIT_BURST);
        assert_eq!(
            limit.decide(started, true, started + Duration::from_millis(100)),
            Decision::GiveUp
        );
    }

    #[test]
    fn isolated_crashes_are_restarted_at_once_without_limit() {
        let t0 = Instant::now();
        let mut limit = StartLimit::default();
        limit.started(t0);
        let mut started = t0;
        // A crash every 20 s for 10 minutes: never more than 3 starts within 60 s.
        for _ in 0..30 {
            let at = started + Duration::from_secs(20);
            assert_eq!(
                limit.decide(started, true, at),
                Decision::RestartAfter(Duration::ZERO)
            );
            limit.started(at);
            started = at;
        }
        // The back-off is capped at the units' RestartSec.
        let mut looping = StartLimit {
            crash_loop: 20,
            ..StartLimit::default()
        };
        assert_eq!(
            looping.decide(t0, true, t0 + Duration::from_millis(1)),
            Decision::RestartAfter(RESTART_BACKOFF_MAX)
        );
    }
}
