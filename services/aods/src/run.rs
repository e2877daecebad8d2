//! `aods run`: the five services as separate processes over iceoryx2.
//!
//! 1. Loads and validates the scenario: an invalid one is refused (message naming the field)
//!    before anything starts.
//! 2. Opens its own node in a fresh domain (`run<pid>` unless `--domain`), as the lockstep
//!    recorder stage (truth and estimates, evaluation only), then spawns `aods-sim`,
//!    `aods-sensor-acquisition`, `aods-prefilter`, `aods-orbit-ukf` and `aods-attitude-ukf`
//!    from the directory of this executable.
//! 3. Supervises them: a child that dies is restarted (at most [`MAX_RESTARTS`] times in all),
//!    as systemd's `Restart=on-failure` does on the OBC; the others keep running and pick up the
//!    new instance.
//! 4. After the final step: SIGTERM to every child, reap (SIGKILL after
//!    [`SHUTDOWN_GRACE`]), clean the domain, and check that no node and no file of the domain
//!    is left in `/dev/shm` or iceoryx2's directory.
//! 5. Prints the summary (the `aods sim` keys; in real time also `latency_us`, each
//!    estimate's publication after the step's sensor samples, from the sample headers) on
//!    stdout, as JSON with `--json`; progress on stderr.

use engine::Collector;
use engine::record::{CsvWriter, FixUpdate, StepRecord, TruthAt};
use engine::stats::{ErrorSeries, ErrorStats};
use astro::gravity::Geopotential;
use astro::time::Epoch;
use bus::process::{node_census, send_terminate, sibling_binary};
use bus::{Domain, ServiceArgs, StageShell, StepReport, Subscriber, Timing};
use ipc_types::{AttitudeEstimate, Health, OrbitEstimate, Stage, Truth};
use mission::orbit::OrbitOutput;
use mission::telemetry::AcceptedUpdates;
use nalgebra::{SMatrix, UnitQuaternion, Vector3};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Restarts of crashed children allowed per run before the run is abandoned.
pub const MAX_RESTARTS: u64 = 5;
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

/// Arguments of `aods run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Compiled-in scenario name or a scenario TOML file.
    #[arg(long, default_value = mission::DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Run length in orbital periods (default: the scenario's duration).
    #[arg(long)]
    pub duration_orbits: Option<f64>,
    /// Noise seed (default: the scenario's seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Real-time pacing instead of the deterministic lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Speed-up of real time (simulated seconds per wall-clock second).
    #[arg(long, requires = "realtime", default_value_t = 1.0)]
    pub speed: f64,
    /// Statistics start this long after the epoch, s (filter convergence).
    #[arg(long, default_value_t = 1800.0)]
    pub convergence_s: f64,
    /// Directory for summary.json (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// iceoryx2 domain of the run (default: `run<pid>`, unique per run).
    #[arg(long)]
    pub domain: Option<String>,
    /// Lockstep: wall time after which a silent stage is declared absent, ms.
    #[arg(long, default_value_t = 2000)]
    pub stage_timeout_ms: u64,
}

/// One child process and how it is restarted.
#[derive(Debug)]
struct Service {
    stage: Stage,
    binary: PathBuf,
    child: Child,
}

/// The supervised children, shared between the recorder (main thread) and the supervisor.
#[derive(Debug)]
struct Supervisor {
    services: Mutex<Vec<Service>>,
    stopping: AtomicBool,
    restarts: AtomicU64,
    failed: Mutex<Option<String>>,
    args: Vec<String>,
}

impl Supervisor {
    fn spawn(binary: &PathBuf, args: &[String]) -> anyhow::Result<Child> {
        let mut command = Command::new(binary);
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
            .map_err(|e| anyhow::anyhow!("starting {}: {e}", binary.display()))
    }

    /// Checks every child once; restarts the dead ones while the run is not stopping.
    fn supervise(&self) {
        let Ok(mut services) = self.services.lock() else {
            return;
        };
        for service in services.iter_mut() {
            let Ok(Some(status)) = service.child.try_wait() else {
                continue;
            };
            if self.stopping.load(Ordering::SeqCst) {
                continue;
            }
            let restarts = self.restarts.fetch_add(1, Ordering::SeqCst) + 1;
            eprintln!(
                "aods run: {} (pid {}) exited ({status}); restarting ({restarts}/{MAX_RESTARTS})",
                service.stage.binary_name(),
                service.child.id()
            );
            let respawned = if restarts <= MAX_RESTARTS {
                Self::spawn(&service.binary, &self.args)
            } else {
                Err(anyhow::anyhow!("more than {MAX_RESTARTS} restarts"))
            };
            match respawned {
                Ok(child) => {
                    eprintln!(
                        "aods run: restarted {} pid {}",
                        service.stage.binary_name(),
                        child.id()
                    );
                    service.child = child;
                }
                Err(e) => {
                    if let Ok(mut failed) = self.failed.lock() {
                        failed.get_or_insert(e);
                    }
                    // Wake the recorder's run loop, which then shuts the run down.
                    let _ = send_terminate(std::process::id());
                    return;
                }
            }
        }
    }

    fn pids(&self) -> BTreeMap<String, u32> {
        self.services
            .lock()
            .map(|s| {
                s.iter()
                    .map(|s| (s.stage.binary_name().to_string(), s.child.id()))
                    .collect()
            })
            .unwrap_or_default()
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
                        killed.push(service.stage.binary_name().to_string());
                        break;
                    }
                    Ok(None) => std::thread::sleep(SUPERVISION_PERIOD),
                }
            }
        }
        killed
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
    /// Orbit outputs with the update by the fix used in the step that made them.
    orbit_outputs: BTreeMap<i64, (OrbitOutput, FixUpdate)>,
    /// When the simulator published the sensor samples of each recent step (its truth
    /// sample's header, TAI ns), by valid time; kept for [`LATENCY_HORIZON_NS`].
    samples_published_ns: BTreeMap<i64, i64>,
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
    /// evaluated: its publication minus the simulator's publication of the step's sensor
    /// samples (both header `t_published_ns`, the wall clock in real time; zero in lockstep,
    /// where they are the step time).
    attitude_latency_us: ErrorSeries,
    /// The same for each orbit estimate.
    orbit_latency_us: ErrorSeries,
}

/// How long the publication times of a step's samples are kept for the latency of the
/// estimates valid then, simulated ns (an estimate later than this is not counted).
const LATENCY_HORIZON_NS: i64 = 60_000_000_000;

/// A failure of the recorder: of the bus, or of the evaluation or its CSV file.
#[derive(Debug)]
struct RecordFailure(String);

impl From<bus::BusError> for RecordFailure {
    fn from(e: bus::BusError) -> Self {
        RecordFailure(e.to_string())
    }
}

/// A unit quaternion as it crossed the bus, taken as it is (not normalised again), so that the
/// errors are computed from the very numbers `aods sim` uses.
fn quaternion(wxyz: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
        wxyz[0], wxyz[1], wxyz[2], wxyz[3],
    ))
}

impl Recorder {
    /// The latency of an estimate valid at `t_ns` and published at `published_ns`, us, if the
    /// publication of that step's samples is known.
    fn latency_us(&self, t_ns: i64, published_ns: i64) -> Option<f64> {
        let samples_ns = self.samples_published_ns.get(&t_ns)?;
        Some((published_ns - samples_ns) as f64 * 1e-3)
    }

    fn attitude(&mut self, t_ns: i64, published_ns: i64, producer: u64, est: &AttitudeEstimate) {
        if let Some(latency) = self.latency_us(t_ns, published_ns) {
            self.attitude_latency_us.push(latency);
        }
        self.attitude_estimates += 1;
        self.attitude_first_t_ns.get_or_insert(t_ns);
        self.attitude_stale += u64::from(est.stale != 0);
        if !self.attitude_publishers.contains(&producer) {
            self.attitude_publishers.push(producer);
        }
        let estimate = attitude_ukf::AttitudeEstimate {
            t: Epoch::from_tai_ns(t_ns),
            q_body_from_eci: quaternion(&est.q_body_from_eci_wxyz),
            omega_body_rad_s: Vector3::from(est.omega_body_rad_s),
            mag_bias_nt: Vector3::from(est.mag_bias_body_nT),
            covariance: SMatrix::from_row_slice(&est.covariance),
        };
        let updates = AcceptedUpdates {
            measurements_used: est.measurements_used,
            nis: est.nis,
        };
        self.attitude.insert(t_ns, (estimate, updates));
    }

    fn orbit(&mut self, t_ns: i64, published_ns: i64, est: &OrbitEstimate) {
        if let Some(latency) = self.latency_us(t_ns, published_ns) {
            self.orbit_latency_us.push(latency);
        }
        self.orbit_estimates += 1;
        self.orbit_stale += u64::from(est.stale != 0);
        let output = OrbitOutput::from_arrays(t_ns, est.r_eci_m, est.v_eci_m_s, &est.covariance_rv);
        let update = FixUpdate {
            nis: (est.fix_used != 0).then_some(est.fix_nis),
            innovation_position_m: (est.fix_used != 0)
                .then(|| Vector3::from(est.fix_innovation_position_m)),
        };
        self.orbit_outputs.insert(t_ns, (output, update));
    }

    /// Evaluates step `step` (valid at `t_ns`) once every sample of it arrived: the truth,
    /// the attitude estimate and the orbit output valid then (if any), and the latest orbit
    /// output moved to the step, as the attitude service and `aods sim` do. Samples of earlier
    /// steps still queued (steps skipped while a stage was absent) are dropped, their orbit
    /// outputs still count as the latest.
    fn step(&mut self, step: u64, t_ns: i64) -> anyhow::Result<()> {
        let later = self.orbit_outputs.split_off(&(t_ns + 1));
        let due = std::mem::replace(&mut self.orbit_outputs, later);
        let orbit_output = due.get(&t_ns).copied();
        if let Some((latest, _)) = due.values().next_back() {
            self.last_orbit = Some(*latest);
        }
        let truth = self.truth.remove(&t_ns);
        let attitude = self.attitude.remove(&t_ns);
        self.truth = self.truth.split_off(&t_ns);
        self.attitude = self.attitude.split_off(&t_ns);
        self.samples_published_ns = self
            .samples_published_ns
            .split_off(&(t_ns - LATENCY_HORIZON_NS));
        let Some(truth) = truth else {
            return Ok(());
        };
        self.steps += 1;
        let t = Epoch::from_tai_ns(t_ns);
        let orbit_now = self
            .last_orbit
            .map(|o| {
                o.extrapolate(t, &self.extrapolation_gravity)
                    .map(|(r_eci_m, v_eci_m_s)| OrbitOutput {
                        t,
                        r_eci_m,
                        v_eci_m_s,
                        covariance: o.covariance,
                    })
            })
            .transpose()
            .map_err(|e| anyhow::anyhow!("orbit output not extrapolated to {t_ns} ns: {e}"))?;
        let truth_at = TruthAt {
            lit_fraction: truth.lit_fraction,
            gps_power_on: truth.gps_power_on != 0,
            q_body_from_eci: quaternion(&truth.q_body_from_eci_wxyz),
            omega_body_rad_s: Vector3::from(truth.omega_body_rad_s),
            mag_bias_nt: Vector3::from(truth.mag_bias_body_nT),
            r_eci_m: Vector3::from(truth.r_eci_m),
            v_eci_m_s: Vector3::from(truth.v_eci_m_s),
        };
        // As the engine: the step's time from its index, not from the nanoseconds.
        let t_s = step as f64 * mission::STEP_S;
        let record = StepRecord::evaluate(
            t_s,
            &truth_at,
            attitude.as_ref().map(|(estimate, _)| estimate),
            &attitude.map_or_else(AcceptedUpdates::default, |(_, updates)| updates),
            orbit_now.as_ref(),
            orbit_output.as_ref().map(|(output, _)| output),
            &orbit_output.map_or_else(FixUpdate::default, |(_, update)| update),
        );
        self.collector.add(&record, t_s >= self.convergence_s);
        if let Some(csv) = self.csv.as_mut() {
            csv.write(&record)?;
        }
        Ok(())
    }
}

fn stats_json(s: ErrorStats) -> serde_json::Value {
    serde_json::json!({ "count": s.count, "rms": s.rms, "p95": s.p95, "max": s.max })
}

fn latency_json(s: &ErrorSeries) -> serde_json::Value {
    let [p50, p99, max] = s.quantiles([0.5, 0.99, 1.0]);
    serde_json::json!({ "count": s.len(), "p50": p50, "p99": p99, "max": max })
}

fn health_json(h: &Health) -> serde_json::Value {
    serde_json::json!({
        "accepted": h.accepted,
        "rejected_non_finite": h.rejected_non_finite,
        "rejected_duplicate": h.rejected_duplicate,
        "rejected_time_backwards": h.rejected_time_backwards,
        "upstream_restarts": h.upstream_restarts,
        "stale_steps": h.stale_steps,
        "swept_notifications": h.swept_notifications,
    })
}

/// Entry point; returns a one-line error message on failure.
pub fn main(args: RunArgs) -> anyhow::Result<()> {
    // 1. Validate everything before anything starts.
    let scenario = sim::Scenario::load(&args.scenario).map_err(|e| anyhow::anyhow!("--scenario: {e}"))?;
    let epoch = scenario.epoch().map_err(|e| anyhow::anyhow!("--scenario: {e}"))?;
    let duration_s = match args.duration_orbits {
        Some(n) if n.is_finite() && n > 0.0 => n * engine::orbital_period_s(&scenario),
        Some(n) => return Err(anyhow::anyhow!("--duration-orbits: {n} must be a positive number")),
        None => scenario.duration_s,
    };
    if !(args.speed.is_finite() && args.speed > 0.0) {
        return Err(anyhow::anyhow!("--speed: {} must be a positive number", args.speed));
    }
    if !(args.convergence_s.is_finite() && args.convergence_s >= 0.0) {
        return Err(anyhow::anyhow!(
            "--convergence-s: {} must be >= 0",
            args.convergence_s
        ));
    }
    let seed = args.seed.unwrap_or(scenario.seed);
    let domain_name = args
        .domain
        .clone()
        .unwrap_or_else(|| format!("run{}", std::process::id()));
    let domain = Domain::new(&domain_name)?;
    let binaries = SERVICES
        .iter()
        .map(|s| sibling_binary(s.binary_name()).map(|b| (*s, b)))
        .collect::<Result<Vec<_>, _>>()
        ?;
    let service_args = ServiceArgs {
        domain: domain_name.clone(),
        timing: if args.realtime {
            Timing::Realtime { speed: args.speed }
        } else {
            Timing::Lockstep {
                stage_timeout: Duration::from_millis(args.stage_timeout_ms),
            }
        },
        scenario: Some(PathBuf::from(&args.scenario)),
        seed: Some(seed),
        duration_s: Some(duration_s),
        replay: None,
    };
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("--out {}: {e}", dir.display()))?;
    }

    // 2. The recorder's node first, then the children.
    let shell = StageShell::open(Stage::Recorder, &service_args)?;
    let truth_in: Subscriber<Truth> = shell.bus().subscriber()?;
    let attitude_in: Subscriber<AttitudeEstimate> =
        shell.bus().subscriber()?;
    let orbit_in: Subscriber<OrbitEstimate> =
        shell.bus().subscriber()?;
    let health_in: Subscriber<Health> = shell.bus().subscriber()?;
    let child_args = service_args.to_args();
    let mut services: Vec<Service> = Vec::new();
    for (stage, binary) in binaries {
        let child = match Supervisor::spawn(&binary, &child_args) {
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
        services.push(Service {
            stage,
            binary,
            child,
        });
    }
    let supervisor = Arc::new(Supervisor {
        services: Mutex::new(services),
        stopping: AtomicBool::new(false),
        restarts: AtomicU64::new(0),
        failed: Mutex::new(None),
        args: child_args,
    });
    let watcher = {
        let supervisor = Arc::clone(&supervisor);
        std::thread::spawn(move || {
            while !supervisor.stopping.load(Ordering::SeqCst) {
                supervisor.supervise();
                std::thread::sleep(SUPERVISION_PERIOD);
            }
        })
    };
    let pids = supervisor.pids();
    eprintln!(
        "aods run: domain {domain_name}, {} s, {} ({})",
        duration_s,
        if args.realtime {
            "real time"
        } else {
            "lockstep"
        },
        scenario.name
    );

    // 3. Record until the final step.
    let steps = (duration_s / mission::STEP_S).floor() as usize + 1;
    let csv = match &args.out {
        Some(dir) => Some(CsvWriter::create(&dir.join("timeseries.csv"))?),
        None => None,
    };
    let mut recorder = Recorder {
        epoch_ns: epoch.tai_ns(),
        convergence_s: args.convergence_s,
        truth: BTreeMap::new(),
        attitude: BTreeMap::new(),
        orbit_outputs: BTreeMap::new(),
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
        samples_published_ns: BTreeMap::new(),
        attitude_latency_us: ErrorSeries::with_capacity(steps),
        orbit_latency_us: ErrorSeries::with_capacity(steps),
    };
    let started = Instant::now();
    let mut last_progress = Instant::now();
    let mut completed = false;
    let result = shell.run_consumer::<RecordFailure>(
        &[Stage::Sim, Stage::AttitudeUkf, Stage::OrbitUkf],
        &[&truth_in, &attitude_in, &orbit_in, &health_in],
        |_, step| {
            truth_in.drain(|r| {
                recorder
                    .samples_published_ns
                    .insert(r.header.t_valid_ns, r.header.t_published_ns);
                recorder.truth.insert(r.header.t_valid_ns, r.payload);
            })?;
            attitude_in.drain(|r| {
                recorder.attitude(
                    r.header.t_valid_ns,
                    r.header.t_published_ns,
                    r.header.producer_instance_id,
                    &r.payload,
                );
            })?;
            orbit_in.drain(|r| {
                recorder.orbit(r.header.t_valid_ns, r.header.t_published_ns, &r.payload);
            })?;
            health_in.drain(|r| {
                recorder.health.insert(r.payload.stage, r.payload);
            })?;
            recorder.step(step.step, step.t_ns).map_err(RecordFailure)?;
            if last_progress.elapsed() > Duration::from_secs(1) || step.final_step != 0 {
                last_progress = Instant::now();
                let done_s = (step.t_ns - recorder.epoch_ns) as f64 * 1e-9;
                eprint!(
                    "\raods run: {:5.1} % ({done_s:.0} / {duration_s:.0} s)",
                    100.0 * done_s / duration_s
                );
            }
            completed = step.final_step != 0;
            Ok(StepReport {
                finished: completed,
                ..StepReport::default()
            })
        },
    );
    eprintln!();
    let wall_s = started.elapsed().as_secs_f64();

    // 4. Shut down, reap, clean up, check for leaks.
    let killed = supervisor.shut_down();
    let _ = watcher.join();
    let restarts = supervisor.restarts.load(Ordering::SeqCst);
    let failure = supervisor.failed.lock().ok().and_then(|f| f.clone());
    drop((truth_in, attitude_in, orbit_in, health_in));
    let leftovers = clean_domain(&domain);
    result.map_err(|e| e.0)?;
    if let Some(csv) = recorder.csv.take() {
        csv.finish()?;
    }
    if let Some(f) = failure {
        return Err(anyhow::anyhow!("a service could not be kept running: {f}"));
    }
    if !completed {
        return Err("interrupted before the final step".to_string());
    }
    let leaks = leftovers?;

    // 5. Summary.
    let collected = &recorder.collector;
    let summary = serde_json::json!({
        "scenario": scenario.name,
        "seed": seed,
        "duration_s": duration_s,
        "step_s": mission::STEP_S,
        "convergence_s": args.convergence_s,
        "sensors": engine::SensorSet::ALL.label(),
        "timing": if args.realtime { format!("realtime x{}", args.speed) } else { "lockstep".to_string() },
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
        "gps_duty": if recorder.steps > 0 { collected.gps_on_steps as f64 / recorder.steps as f64 } else { 0.0 },
        "steps": recorder.steps,
        "wall_s": wall_s,
        // Real time only: in lockstep every stamp is the step's simulated time.
        "latency_us": args.realtime.then(|| serde_json::json!({
            "attitude": latency_json(&recorder.attitude_latency_us),
            "orbit": latency_json(&recorder.orbit_latency_us),
        })),
        "domain": domain_name,
        "processes": pids,
        "restarts": restarts,
        "killed_at_shutdown": killed,
        "leftover_files": leaks,
        "attitude_initialised_s": recorder.attitude_first_t_ns.map(|t| (t - recorder.epoch_ns) as f64 * 1e-9),
        "attitude_estimates": recorder.attitude_estimates,
        "attitude_estimates_stale": recorder.attitude_stale,
        "attitude_producer_instances": recorder.attitude_publishers.len(),
        "orbit_estimates": recorder.orbit_estimates,
        "orbit_estimates_stale": recorder.orbit_stale,
        "health": recorder.health.iter().filter_map(|(code, h)| {
            Stage::from_code(*code).map(|s| (s.binary_name().to_string(), health_json(h)))
        }).collect::<BTreeMap<_, _>>(),
        "stubs": [],
    });
    let text = serde_json::to_string_pretty(&summary)?;
    if let Some(dir) = &args.out {
        let path = dir.join("summary.json");
        std::fs::write(&path, &text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary)?
        );
    } else {
        println!("{text}");
    }
    if !leaks.is_empty() {
        return Err(anyhow::anyhow!("files left in the domain: {leaks:?}"));
    }
    Ok(())
}

/// Removes the resources of dead nodes, retires the domain, and lists what is left.
fn clean_domain(domain: &Domain) -> anyhow::Result<Vec<String>> {
    bus::Bus::open("aods-run-cleanup", domain)
        .map(|b| b.cleanup_dead_nodes())
        ?;
    let census = node_census(domain)?;
    if census != bus::process::NodeCensus::default() {
        return Err(anyhow::anyhow!("nodes left in the domain: {census:?}"));
    }
    domain.retire()?;
    Ok(domain
        .leftover_files()
        ?
        .into_iter()
        .map(|p| p.display().to_string())
        .collect())
}
