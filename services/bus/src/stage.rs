//! The shell every AODS service process runs in: its node, the lockstep markers, health
//! reports and the run loop, so a service's `main.rs` is only "open ports, then per step:
//! drain inputs -> step -> publish".

use crate::flight::{CycleGrid, CycleTimer, ObcClock};
use crate::lockstep::{HUNG_FACTOR, HUNG_FACTOR_AT_THE_ENDS};
use crate::runloop::{self, Flow, LoopExit, LoopStats, Wake};
use crate::{
    Bus, BusError, DeclaredAbsent, Domain, GuardCounts, LockstepGate, Publisher, ServiceArgs,
    StateReport, Subscriber, Timing, WakeSource,
};
use ipc_types::{Health, Stage, StepDone};
use std::cell::Cell;
use std::time::{Duration, Instant};

/// How far ahead of a flight cycle's deadline the device emulator publishes the world's step
/// for it, as a fraction of the cycle period: a sensor's conversion is ready before the OBC
/// reads it (docs/design.md "Flight timing").
pub const EMULATOR_LEAD: f64 = 0.25;

/// Period of the health report and of the lockstep time-out check, wall clock.
pub const HEALTH_PERIOD: Duration = Duration::from_millis(200);

/// What a service's step reports back to the shell for its health counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepReport {
    /// Totals of the service's input guards since start.
    pub inputs: GuardCounts,
    /// Steps processed so far with a needed input missing or stale.
    pub stale_steps: u64,
    /// A filter's start and checkpoints ([`crate::Checkpoints::report`]).
    pub state: StateReport,
    /// Acquisition's device layer: data refused, frozen devices, I/O faults, since start.
    pub devices: DeviceCounts,
    /// Leave the run loop once this step is marked (the recorder after the final step; flight
    /// services never set it and run until SIGTERM).
    pub finished: bool,
}

/// Counters of acquisition's device layer since start (`Health::device_*`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeviceCounts {
    /// Device data refused: a garbled, truncated or checksum-failed sentence or frame, an
    /// out-of-range raw count.
    pub rejected: u64,
    /// Readings refused because a device repeated one value for too long.
    pub frozen: u64,
    /// I/O faults: a line that ended (EOF, EIO), a read that failed.
    pub errors: u64,
}

impl DeviceCounts {
    /// Element-wise sum over devices.
    pub fn plus(self, other: DeviceCounts) -> DeviceCounts {
        DeviceCounts {
            rejected: self.rejected + other.rejected,
            frozen: self.frozen + other.frozen,
            errors: self.errors + other.errors,
        }
    }
}

/// Acquisition's flight schedule in real time (docs/design.md "Flight timing"): its cycles on
/// `grid`, each marked as `marks_as` at the OBC time `clock` gives it; the cycle `last` (if
/// any) is the run's final step.
#[derive(Debug, Clone, Copy)]
pub struct FlightSchedule {
    /// The cycle deadlines on `CLOCK_MONOTONIC`.
    pub grid: CycleGrid,
    /// The OBC's TAI clock, one time per cycle.
    pub clock: ObcClock,
    /// The final cycle (`--duration-s`); `None`: the service runs until stopped.
    pub last: Option<u64>,
    /// The stage code the cycles' markers carry.
    pub marks_as: Stage,
}

/// One lockstep phase of a consumer: when every present stage of `upstream` marked a step,
/// the service's step function runs for this phase and the step is marked as `marks_as`.
/// Most services have one phase (marked as themselves); acquisition has a second one, the
/// GPS power relay, gated on the orbit UKF.
#[derive(Debug, Clone, Copy)]
pub struct Phase<'a> {
    /// Stages whose markers gate this phase.
    pub upstream: &'a [Stage],
    /// The stage code the phase's markers carry.
    pub marks_as: Stage,
}

/// The bus shell of one stage.
#[derive(Debug)]
pub struct StageShell {
    stage: Stage,
    bus: Bus,
    timing: Timing,
    markers_out: Publisher<StepDone>,
    health_out: Publisher<Health>,
    health: Health,
    last_step: Option<StepDone>,
    notified_ready: bool,
    rt: bool,
    wall_clock: crate::WallClockWatch,
    /// The OBC clock of a flight schedule ([`StageShell::run_flight`]).
    obc_clock: Cell<Option<ObcClock>>,
    /// `--time-anchor-ns`: the `CLOCK_MONOTONIC` instant of the scenario's epoch.
    time_anchor_ns: Option<i64>,
}

/// The shell's end is its recording's end: the MCAP summary is written when the run loop that
/// consumed the shell returns (a SIGKILLed service leaves its recording readable up to its last
/// whole step).
impl Drop for StageShell {
    fn drop(&mut self) {
        self.bus.finish_recording();
    }
}

impl StageShell {
    /// Opens the stage's node in the domain of `args` and its marker and health ports.
    pub fn open(stage: Stage, args: &ServiceArgs) -> Result<StageShell, BusError> {
        let domain = Domain::new(&args.domain)?;
        crate::supervision::watch(args.supervisor_pid, &domain);
        if crate::supervision::supervisor_gone() {
            return Err(BusError::InvalidArgument {
                argument: "--supervisor-pid".to_string(),
                reason: "the supervisor is not this process's parent (it died before the start)"
                    .to_string(),
            });
        }
        let bus = Bus::open(stage.binary_name(), &domain)?;
        let markers_out = bus.publisher::<StepDone>()?;
        let health_out = bus.publisher::<Health>()?;
        Ok(StageShell {
            stage,
            bus,
            timing: args.timing,
            markers_out,
            health_out,
            health: Health {
                stage: stage.code(),
                ..Health::default()
            },
            last_step: None,
            notified_ready: false,
            rt: args.rt,
            wall_clock: crate::WallClockWatch::new(),
            obc_clock: Cell::new(None),
            time_anchor_ns: args.time_anchor_ns,
        })
    }

    /// With `--record FILE`: records every sample this service publishes from now on (its
    /// ports, markers and health), one MCAP chunk per step, described by `scenario` and the
    /// service's arguments (docs/bus-contract.md "Recordings"). A recording of the simulator is
    /// what `aods replay` replays. Without `--record`, nothing.
    pub fn record(&self, args: &ServiceArgs, scenario: &mission::Scenario) -> Result<(), BusError> {
        let Some(path) = &args.record else {
            return Ok(());
        };
        let argument = args.scenario.as_ref().map_or_else(
            || mission::DEFAULT_SCENARIO.to_string(),
            |p| p.display().to_string(),
        );
        let epoch_ns = scenario.epoch().map_or(0, |e| e.tai_ns());
        let (timing, speed) = match self.timing {
            Timing::Lockstep { .. } => ("lockstep".to_string(), None),
            Timing::Realtime { speed } => (format!("realtime x{speed}"), Some(speed)),
        };
        let info = recording::RunInfo {
            format_version: recording::FORMAT_VERSION,
            scenario_toml: mission::Scenario::text(&argument),
            scenario: argument,
            seed: args.seed.unwrap_or(scenario.seed),
            epoch_ns,
            duration_s: args.duration_s.unwrap_or(scenario.duration_s),
            convergence_s: 1800.0,
            timing,
            speed,
            aods_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        let writer = recording::RecordingWriter::create(path, &info)
            .map_err(|e| BusError::Recording(e.to_string()))?;
        self.bus.record_into(writer);
        tracing::info!(file = %path.display(), "recording what this service publishes");
        Ok(())
    }

    /// The node, to open the service's own ports.
    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    /// The pacing of this run.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    fn stage_timeout(&self) -> Duration {
        match self.timing {
            Timing::Lockstep { stage_timeout } => stage_timeout,
            // In real time a missing upstream is never waited for beyond one health period.
            Timing::Realtime { .. } => HEALTH_PERIOD,
        }
    }

    fn publication_time(&self, step_t_ns: i64) -> i64 {
        match self.timing {
            Timing::Lockstep { .. } => step_t_ns,
            Timing::Realtime { .. } => crate::monotonic_ns(),
        }
    }

    /// The `t_published_ns` to stamp on a sample produced for a step at `step_t_ns`: the
    /// step's simulated time in lockstep (reproducible), `CLOCK_MONOTONIC` in real time
    /// ([`crate::monotonic_ns`]).
    pub fn published_ns(&self, step_t_ns: i64) -> i64 {
        self.publication_time(step_t_ns)
    }

    fn publish_health(
        &mut self,
        report: StepReport,
        loop_stats: &LoopStats,
    ) -> Result<(), BusError> {
        self.health.accepted = report.inputs.accepted;
        self.health.rejected_non_finite = report.inputs.non_finite;
        self.health.rejected_duplicate = report.inputs.duplicate;
        self.health.rejected_time_backwards = report.inputs.time_backwards;
        self.health.rejected_time_ahead = report.inputs.time_ahead;
        self.health.rejected_second_producer = report.inputs.second_producer;
        self.health.input_lost = report.inputs.lost;
        self.health.upstream_restarts = report.inputs.restarts;
        self.health.stale_steps = report.stale_steps;
        self.health.swept_notifications = loop_stats.swept_notifications();
        self.health.start = report.state.start.map_or(0, |kind| kind.code());
        self.health.checkpoints_saved = report.state.checkpoints_saved;
        self.health.checkpoint_failures = report.state.checkpoint_failures;
        if let Some(step_ns) = self.wall_clock.check() {
            tracing::warn!(
                step_s = step_ns as f64 * 1e-9,
                "the wall clock stepped (NTP or a time-set): no stamp, pacing or time-out of \
                 the system reads it"
            );
        }
        self.health.wall_clock_steps = self.wall_clock.steps();
        self.health.device_rejected = report.devices.rejected;
        self.health.device_frozen = report.devices.frozen;
        self.health.device_errors = report.devices.errors;
        if let Some(clock) = self.obc_clock.get() {
            self.health.obc_time_corrections = clock.corrections();
            self.health.obc_time_offset_ns = clock.last_offset_ns();
        }
        let t = self.last_step.map_or(0, |m| m.t_ns);
        let published = self.publication_time(t);
        let health = self.health;
        self.health_out.send(t, published, &health)?;
        // Marker history reaches a restarted consumer even while this stage waits.
        self.markers_out.update_connections()?;
        // Under systemd: the first report is the start-up's end, every report a watchdog pet
        // from a loop that is alive (a hung loop reports nothing and is restarted).
        if !self.notified_ready {
            self.notified_ready = true;
            // Start-up ends here: every port is open and the loop is about to run.
            if self.rt {
                crate::realtime::apply();
            }
            crate::systemd::ready();
        }
        crate::systemd::watchdog();
        Ok(())
    }

    fn publish_marker(&mut self, marks_as: Stage, processed: StepDone) -> Result<(), BusError> {
        let marker = StepDone {
            stage: marks_as.code(),
            ..processed
        };
        let published = self.publication_time(marker.t_ns);
        self.markers_out.send(marker.t_ns, published, &marker)?;
        self.bus.end_recorded_step();
        self.last_step = Some(marker);
        Ok(())
    }

    fn log_absent(&self, absent: &mut Vec<DeclaredAbsent>) {
        for a in absent.drain(..) {
            tracing::warn!(
                stage = ?self.stage,
                upstream = ?a.stage,
                last_step = ?a.last_step,
                "upstream silent past the lockstep timeout: continuing without it"
            );
        }
    }

    /// Runs a consumer stage until SIGTERM/SIGINT: whenever every present stage of `upstream`
    /// has marked a step, calls `on_step` (which drains the service's `inputs`, steps its
    /// logic and publishes), then marks the step done. Reports health every
    /// [`HEALTH_PERIOD`] and once at start (the "ready" report the simulator waits for).
    pub fn run_consumer<E: From<BusError>>(
        self,
        upstream: &[Stage],
        inputs: &[&dyn WakeSource],
        mut on_step: impl FnMut(&StageShell, &StepDone) -> Result<StepReport, E>,
    ) -> Result<LoopExit, E> {
        let stage = self.stage;
        let phases = [Phase {
            upstream,
            marks_as: stage,
        }];
        self.run_phases(&phases, inputs, |shell, _, step| on_step(shell, step))
    }

    /// As [`StageShell::run_consumer`] with several phases; `on_step` receives the index of
    /// the phase in `phases`. The health report is the one returned last.
    pub fn run_phases<E: From<BusError>>(
        self,
        phases: &[Phase<'_>],
        inputs: &[&dyn WakeSource],
        on_step: impl FnMut(&StageShell, usize, &StepDone) -> Result<StepReport, E>,
    ) -> Result<LoopExit, E> {
        self.run_loop(None, phases, inputs, on_step)
    }

    /// The OBC time of the flight schedule's clock (`None` outside [`StageShell::run_flight`]).
    pub fn obc_clock(&self) -> Option<ObcClock> {
        self.obc_clock.get()
    }

    /// Checks the flight schedule's OBC clock against a GPS fix read in cycle `cycle` and
    /// valid at `gps_tai_ns` ([`ObcClock::observe_gps`]); a correction is logged. Returns the
    /// correction, ns (0 outside a flight schedule).
    pub fn observe_gps_time(&self, cycle: u64, gps_tai_ns: i64) -> i64 {
        let Some(mut clock) = self.obc_clock.get() else {
            return 0;
        };
        let correction = clock.observe_gps(cycle, gps_tai_ns);
        self.obc_clock.set(Some(clock));
        if correction != 0 {
            tracing::warn!(
                cycle,
                correction_s = correction as f64 * 1e-9,
                "OBC clock corrected from GPS time (forward: stepped; backward: held)"
            );
        }
        correction
    }

    /// Runs acquisition's flight schedule until SIGTERM/SIGINT: at every deadline of
    /// `schedule.grid` (a `timerfd` with absolute deadlines, [`CycleTimer`]) calls `on_step`
    /// with phase index 0 and the cycle's marker (step = cycle index, time = the OBC clock's),
    /// then marks the cycle; deadlines missed since the last cycle served (the process was
    /// busy, stopped or descheduled) are skipped and counted in `Health::deadline_overruns`,
    /// never served late in a burst. A cycle the clock holds (a backward correction) is
    /// skipped, not counted; a cycle while the clock's time is not known yet runs but is not
    /// marked. The `phases` after it (e.g. the GPS power relay) are gated on
    /// their upstream markers as in [`StageShell::run_phases`], with phase index 1, 2, ...
    pub fn run_flight<E: From<BusError>>(
        self,
        schedule: FlightSchedule,
        phases: &[Phase<'_>],
        inputs: &[&dyn WakeSource],
        on_step: impl FnMut(&StageShell, usize, &StepDone) -> Result<StepReport, E>,
    ) -> Result<LoopExit, E> {
        self.obc_clock.set(Some(schedule.clock));
        self.run_loop(Some(schedule), phases, inputs, on_step)
    }

    fn run_loop<E: From<BusError>>(
        mut self,
        flight: Option<FlightSchedule>,
        phases: &[Phase<'_>],
        inputs: &[&dyn WakeSource],
        mut on_step: impl FnMut(&StageShell, usize, &StepDone) -> Result<StepReport, E>,
    ) -> Result<LoopExit, E> {
        // The cycle's phase comes first when there is a flight schedule.
        let first_gated = usize::from(flight.is_some());
        let timer = match flight {
            Some(f) => {
                let first = f.grid.first_at_or_after(crate::monotonic_ns());
                if first > 0 {
                    tracing::info!(
                        cycle = first,
                        "starting after the time anchor: the cycles before it are not served"
                    );
                }
                Some((CycleTimer::arm(f.grid, first)?, first))
            }
            None => None,
        };
        // The next cycle the schedule expects to serve.
        let mut next_cycle = timer.as_ref().map_or(0, |(_, first)| *first);
        let markers: Subscriber<StepDone> = self.bus.subscriber()?;
        let timeout = self.stage_timeout();
        let hung_factor = if self.stage == Stage::Recorder {
            HUNG_FACTOR_AT_THE_ENDS
        } else {
            HUNG_FACTOR
        };
        let mut gates: Vec<LockstepGate> = phases
            .iter()
            .map(|p| LockstepGate::new(p.upstream, timeout, hung_factor))
            .collect();
        let mut report = StepReport::default();
        let loop_stats = LoopStats::default();
        self.publish_health(report, &loop_stats)?;
        let mut absent = Vec::new();
        let mut wake_sources: Vec<&dyn WakeSource> = vec![&markers];
        wake_sources.extend_from_slice(inputs);
        let deadline_speed = match self.timing {
            Timing::Realtime { speed } => Some(speed),
            Timing::Lockstep { .. } => None,
        };
        // After the final step the inputs fall silent until SIGTERM: that is the run's end.
        let mut final_step_done = false;
        let exit = runloop::run_timed::<E>(
            &wake_sources,
            timer.as_ref().map(|(t, _)| t),
            Some(HEALTH_PERIOD),
            deadline_speed,
            &loop_stats,
            |wake| {
                markers.drain(|m| gates.iter_mut().for_each(|g| g.observe(m.payload)))?;
                match wake {
                    Wake::Inputs => {}
                    Wake::Cycle { .. } if final_step_done => {}
                    Wake::Cycle { .. } => {
                        let Some(f) = flight else {
                            return Ok(Flow::Continue);
                        };
                        // The cycle due now, whatever the timer's count says (a stopped
                        // process reads one count for many deadlines on resume).
                        let Some(due) = f.grid.due_at(crate::monotonic_ns()) else {
                            return Ok(Flow::Continue);
                        };
                        if due < next_cycle {
                            return Ok(Flow::Continue);
                        }
                        let skipped = due - next_cycle;
                        if skipped > 0 {
                            self.health.deadline_overruns += skipped;
                            tracing::warn!(cycle = due, skipped, "flight cycle deadlines missed");
                        }
                        next_cycle = due + 1;
                        let clock = self.obc_clock.get().unwrap_or(f.clock);
                        // Until the OBC time is known the cycle runs (its devices are read, a
                        // GPS fix can set the time) but is not marked: the stages behind would
                        // take its time for the time (docs/design.md "Time on the OBC").
                        let known = clock.is_known();
                        if let Some(t_ns) = clock.time_of(due) {
                            let last = f.last.is_some_and(|l| due >= l);
                            let step = StepDone {
                                stage: f.marks_as.code(),
                                final_step: u8::from(last),
                                step: due,
                                t_ns,
                            };
                            report = on_step(&self, 0, &step)?;
                            if last {
                                self.publish_health(report, &loop_stats)?;
                                final_step_done = true;
                            }
                            if known {
                                self.publish_marker(f.marks_as, step)?;
                            }
                        }
                    }
                    Wake::Tick { .. } => self.publish_health(report, &loop_stats)?,
                    Wake::MissedDeadline { service } if !final_step_done => {
                        tracing::warn!(service, "input silent past its deadline");
                    }
                    Wake::MissedDeadline { .. } => {}
                    Wake::Resumed {
                        service,
                        silent_for,
                    } => {
                        // At the warning's level, so that the default log closes what it
                        // opened.
                        tracing::warn!(
                            service,
                            silent_s = silent_for.as_secs_f64(),
                            "input heard again"
                        );
                    }
                    Wake::ProducerDied { service } => {
                        tracing::warn!(service, "an input's producer died");
                    }
                }
                for (i, (phase, gate)) in phases.iter().zip(gates.iter_mut()).enumerate() {
                    let index = first_gated + i;
                    loop {
                        let ready = {
                            let alive =
                                |stage: Stage| self.bus.node_alive(stage.host().binary_name());
                            gate.next_ready(Instant::now(), &alive, &mut absent)
                        };
                        let Some(step) = ready else { break };
                        self.log_absent(&mut absent);
                        report = on_step(&self, index, &step)?;
                        if step.final_step != 0 {
                            // Final counters reach the recorder before the final marker does.
                            self.publish_health(report, &loop_stats)?;
                            final_step_done = true;
                        }
                        self.publish_marker(phase.marks_as, step)?;
                        if report.finished {
                            return Ok(Flow::Stop);
                        }
                    }
                    self.log_absent(&mut absent);
                }
                Ok(Flow::Continue)
            },
        )?;
        self.publish_health(report, &loop_stats)?;
        Ok(exit)
    }

    /// Runs the simulator (the driver of the lockstep; `inputs` are its own subscribers, drained
    /// by `produce`): waits until every stage of `consumers` reported ready twice (bounded by
    /// `startup_timeout`; a stage still missing then is an error), then for step 0, 1, ... (or,
    /// for a restarted driver that finds a run in progress, from the step after the one every
    /// consumer has marked) calls `produce(step)` (which publishes the step's
    /// samples and returns the step's marker, `None` after the last step), marks it, and
    /// waits for every present consumer to mark it (lockstep) or for the next tick on the
    /// absolute grid of `step_period / speed` (real time). After the last step it idles until
    /// SIGTERM/SIGINT, so it is stopped like every other service.
    pub fn run_driver<E: From<BusError>>(
        mut self,
        consumers: &[Stage],
        inputs: &[&dyn WakeSource],
        startup_timeout: Duration,
        step_period: Duration,
        mut produce: impl FnMut(&StageShell, u64) -> Result<Option<StepDone>, E>,
    ) -> Result<LoopExit, E> {
        let markers: Subscriber<StepDone> = self.bus.subscriber()?;
        let health_in: Subscriber<Health> = self.bus.subscriber()?;
        // Two reports from each consumer: the second one comes after the consumer connected
        // this driver's marker subscriber, so its marker history (a run in progress, this
        // driver a restarted one) is in by then.
        let mut ready = vec![0u8; consumers.len()];
        let started = Instant::now();
        let loop_stats = LoopStats::default();
        let exit = runloop::run::<E>(
            &[&health_in],
            Some(HEALTH_PERIOD),
            None,
            &loop_stats,
            |_| {
                health_in.drain(|h| {
                    for (i, c) in consumers.iter().enumerate() {
                        if c.host().code() == h.payload.stage {
                            ready[i] = ready[i].saturating_add(1);
                        }
                    }
                })?;
                if ready.iter().all(|&r| r >= 2) {
                    return Ok(Flow::Stop);
                }
                if started.elapsed() > startup_timeout {
                    let missing: Vec<Stage> = consumers
                        .iter()
                        .zip(&ready)
                        .filter(|(_, r)| **r == 0)
                        .map(|(c, _)| *c)
                        .collect();
                    return Err(BusError::InvalidArgument {
                        argument: "startup".to_string(),
                        reason: format!("stages not ready after {startup_timeout:?}: {missing:?}"),
                    }
                    .into());
                }
                Ok(Flow::Continue)
            },
        )?;
        if exit == LoopExit::Signal {
            return Ok(exit);
        }
        drop(health_in);
        tracing::info!(stage = ?self.stage, "all consumers ready");

        let mut gate = LockstepGate::new(consumers, self.stage_timeout(), HUNG_FACTOR_AT_THE_ENDS);
        markers.drain(|m| gate.observe(m.payload))?;
        let lockstep = matches!(self.timing, Timing::Lockstep { .. });
        let tick = match self.timing {
            Timing::Lockstep { .. } => HEALTH_PERIOD,
            Timing::Realtime { speed } => step_period.div_f64(speed),
        };
        // Lockstep: a run in progress (this driver restarted) goes on after the step every
        // consumer has marked. Real time: the step the clock says (the flight side does not
        // wait for the world, so its markers say nothing of where the world stood): the one
        // due at the time anchor's grid now, or 0 without an anchor (the world starts now).
        // `produce` rebuilds its world up to there.
        let mut next_step = match (self.timing, self.time_anchor_ns) {
            (Timing::Lockstep { .. }, _) => gate.resume_step(),
            (Timing::Realtime { .. }, Some(anchor)) => CycleGrid::new(anchor, tick)
                .due_at(crate::monotonic_ns())
                .unwrap_or(0),
            (Timing::Realtime { .. }, None) => 0,
        };
        if next_step > 0 {
            tracing::warn!(
                step = next_step,
                "driver joining the run in progress at this step"
            );
        }
        let mut absent = Vec::new();
        let mut finished = false;
        let mut produce_step = |shell: &mut StageShell, step: u64| -> Result<bool, E> {
            match produce(shell, step)? {
                Some(marker) => {
                    shell.publish_marker(Stage::Sim, marker)?;
                    Ok(marker.final_step != 0)
                }
                None => Ok(true),
            }
        };
        let mut wake_sources: Vec<&dyn WakeSource> = vec![&markers];
        wake_sources.extend_from_slice(inputs);
        // Real time: the world's steps on the flight cycles' grid (the time anchor, or now),
        // each published `EMULATOR_LEAD` of a period before the cycle that reads it.
        let lead_ns = i64::try_from(tick.mul_f64(EMULATOR_LEAD).as_nanos()).unwrap_or(0);
        let timer = match self.timing {
            Timing::Lockstep { .. } => None,
            Timing::Realtime { .. } => {
                let anchor = self.time_anchor_ns.unwrap_or_else(crate::monotonic_ns);
                let grid = CycleGrid::new(anchor - lead_ns, tick);
                let first = grid.first_at_or_after(crate::monotonic_ns()).max(next_step);
                Some(CycleTimer::arm(grid, first)?)
            }
        };
        let health_tick = if lockstep { tick } else { HEALTH_PERIOD };
        let mut caught_up = false;
        let mut last_late_log: Option<Instant> = None;
        let exit = runloop::run_timed::<E>(
            &wake_sources,
            timer.as_ref(),
            Some(health_tick),
            None,
            &loop_stats,
            |wake| {
                markers.drain(|m| gate.observe(m.payload))?;
                if let Wake::Tick { .. } = wake {
                    self.publish_health(StepReport::default(), &loop_stats)?;
                }
                if lockstep {
                    // Advance as far as the consumers allow.
                    while !finished {
                        if next_step > 0 {
                            let alive =
                                |stage: Stage| self.bus.node_alive(stage.host().binary_name());
                            let reached = gate.all_reached(
                                next_step - 1,
                                Instant::now(),
                                &alive,
                                &mut absent,
                            );
                            self.log_absent(&mut absent);
                            if !reached {
                                break;
                            }
                        }
                        finished = produce_step(&mut self, next_step)?;
                        next_step += 1;
                    }
                } else if let (Wake::Cycle { .. }, Some(t)) = (wake, timer.as_ref())
                    && !finished
                {
                    let due = t.grid().due_at(crate::monotonic_ns()).unwrap_or(0);
                    // The world steps one at a time, in order. A step is late when it is out
                    // after the deadline of the flight cycle that reads it (its own deadline
                    // plus the lead): that cycle read the step before. Counted, and logged at
                    // most once a second of wall time (not at the start: a world joining a
                    // run after its anchor, or rebuilt after a restart, catches up first).
                    let mut late = 0u64;
                    while !finished && next_step <= due {
                        finished = produce_step(&mut self, next_step)?;
                        let read_at = t.grid().deadline_ns(next_step) + lead_ns;
                        if caught_up && crate::monotonic_ns() > read_at {
                            late += 1;
                        }
                        next_step += 1;
                    }
                    caught_up = true;
                    if late > 0 {
                        self.health.deadline_overruns += late;
                        let now = Instant::now();
                        if last_late_log.is_none_or(|at| now.duration_since(at).as_secs() >= 1) {
                            last_late_log = Some(now);
                            tracing::warn!(
                                late,
                                total = self.health.deadline_overruns,
                                "device emulator steps out after the flight cycle that reads them"
                            );
                        }
                    }
                }
                Ok(Flow::Continue)
            },
        )?;
        Ok(exit)
    }
}
