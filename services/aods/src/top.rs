//! `aods top`: a live view of a running domain, attached read-only by name (`--domain NAME`,
//! the name `aods run --domain` takes): each topic's rate, each service's health counters and
//! restarts, stale steps, and the latency of the estimates, refreshed every second
//! (docs/top.md).
//!
//! It never disturbs the run: its node (`aods-top`) opens one subscriber per topic and no
//! publisher, and it leaves the domain as soon as the run ends (the simulator's final marker,
//! the recorder of `aods run` gone, no other live node, or 3 s without a health report), since
//! `aods run` checks at its end that no node of its domain is left. What it computes is in
//! [`collect`] (pure), what it shows in [`view`] (pure); this file is the bus and the terminal.

mod collect;
mod view;

use anyhow::{Context as _, bail};
use bus::runloop::{self, Flow, LoopExit, LoopStats, Wake};
use bus::{Bus, BusError, Domain, Subscriber, WakeSource};
use collect::{Collector, EndReason, Snapshot};
use ipc_types::{
    AttitudeCheckpoint, AttitudeEstimate, GpsFix, GpsPowerCommand, GpsPowerRail, Health, MagVector,
    OrbitCheckpoint, OrbitEstimate, RawGpsFix, RawMagnetometer, RawStarTracker, RawSunSensors,
    SensorFrame, Stage, StarTrackerQuat, StepDone, SunVector, Topic, TopicPayload, Truth,
};
use std::time::Duration;
use view::Header;

/// The node name of the viewer.
const NODE_NAME: &str = "aods-top";
/// The interactive view's refresh period.
const REFRESH: Duration = Duration::from_secs(1);
/// The samples of the first moments after the attach are the publishers' history, not the
/// current rate: the counting starts this long after the attach.
const SETTLE: Duration = Duration::from_millis(300);
/// Period of the node checks and of the keyboard poll.
const TICK: Duration = Duration::from_millis(50);

/// Arguments of `aods top`.
#[derive(Debug, clap::Args)]
pub struct TopArgs {
    /// iceoryx2 domain of the run to watch (the name given to `aods run --domain`).
    #[arg(long)]
    pub domain: String,
    /// Collect one window, print it and exit, instead of the full-screen view.
    #[arg(long)]
    pub once: bool,
    /// With --once: print the window as one JSON object.
    #[arg(long, requires = "once")]
    pub json: bool,
    /// With --once: the window's length, s of wall clock (the full-screen view refreshes every
    /// second).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1.0,
        value_parser = crate::flags::positive_number,
        allow_negative_numbers = true
    )]
    pub window_s: f64,
}

/// Every topic of the bus contract, in the order of the view (docs/bus-contract.md).
const TOPICS: [Topic; 18] = ipc_types::ALL_TOPICS;

/// The index of `T`'s topic in [`TOPICS`].
fn index_of<T: TopicPayload>() -> usize {
    TOPICS
        .iter()
        .position(|t| t.name == T::TOPIC.name)
        .unwrap_or(usize::MAX)
}

/// One subscriber per topic: the viewer's only ports.
#[derive(Debug)]
struct Ports {
    raw_sun: Subscriber<RawSunSensors>,
    raw_mag: Subscriber<RawMagnetometer>,
    raw_star: Subscriber<RawStarTracker>,
    raw_gps: Subscriber<RawGpsFix>,
    rail: Subscriber<GpsPowerRail>,
    frame: Subscriber<SensorFrame>,
    fix: Subscriber<GpsFix>,
    power: Subscriber<GpsPowerCommand>,
    sun: Subscriber<SunVector>,
    mag: Subscriber<MagVector>,
    star: Subscriber<StarTrackerQuat>,
    orbit: Subscriber<OrbitEstimate>,
    attitude: Subscriber<AttitudeEstimate>,
    truth: Subscriber<Truth>,
    markers: Subscriber<StepDone>,
    health: Subscriber<Health>,
    attitude_checkpoint: Subscriber<AttitudeCheckpoint>,
    orbit_checkpoint: Subscriber<OrbitCheckpoint>,
}

/// Hands every queued sample of `sub` to `collector` (`then` sees the counted ones too).
fn drain<T: TopicPayload>(
    sub: &Subscriber<T>,
    collector: &mut Collector,
    now_ns: i64,
    mut then: impl FnMut(&mut Collector, &bus::Received<T>, bool),
) -> Result<usize, BusError> {
    let topic = index_of::<T>();
    sub.drain(|r| {
        let counted = collector.sample(topic, &r.header, now_ns);
        then(collector, &r, counted);
    })
}

fn plain<T>(_: &mut Collector, _: &bus::Received<T>, _: bool) {}

impl Ports {
    fn subscribe(bus: &Bus) -> Result<Ports, BusError> {
        Ok(Ports {
            raw_sun: bus.subscriber()?,
            raw_mag: bus.subscriber()?,
            raw_star: bus.subscriber()?,
            raw_gps: bus.subscriber()?,
            rail: bus.subscriber()?,
            frame: bus.subscriber()?,
            fix: bus.subscriber()?,
            power: bus.subscriber()?,
            sun: bus.subscriber()?,
            mag: bus.subscriber()?,
            star: bus.subscriber()?,
            orbit: bus.subscriber()?,
            attitude: bus.subscriber()?,
            truth: bus.subscriber()?,
            markers: bus.subscriber()?,
            health: bus.subscriber()?,
            attitude_checkpoint: bus.subscriber()?,
            orbit_checkpoint: bus.subscriber()?,
        })
    }

    fn wake_sources(&self) -> [&dyn WakeSource; 18] {
        [
            &self.raw_sun,
            &self.raw_mag,
            &self.raw_star,
            &self.raw_gps,
            &self.rail,
            &self.frame,
            &self.fix,
            &self.power,
            &self.sun,
            &self.mag,
            &self.star,
            &self.orbit,
            &self.attitude,
            &self.truth,
            &self.markers,
            &self.health,
            &self.attitude_checkpoint,
            &self.orbit_checkpoint,
        ]
    }

    /// Drains every topic into `collector`: the markers first (the final one ends the view at
    /// once), the truth before the estimates (an estimate's truth was published before it).
    fn drain_into(&self, c: &mut Collector, now_ns: i64) -> Result<(), BusError> {
        drain(&self.markers, c, now_ns, |c, r, _| c.step_done(&r.payload))?;
        drain(&self.truth, c, now_ns, |c, r, _| c.truth(&r.header))?;
        drain(&self.health, c, now_ns, |c, r, _| {
            c.health(&r.header, &r.payload, now_ns)
        })?;
        drain(&self.attitude, c, now_ns, |c, r, counted| {
            if counted {
                c.attitude(&r.header, r.payload.stale != 0);
            }
        })?;
        drain(&self.orbit, c, now_ns, |c, r, counted| {
            if counted {
                c.orbit(&r.header, r.payload.stale != 0);
            }
        })?;
        drain(&self.raw_sun, c, now_ns, plain)?;
        drain(&self.raw_mag, c, now_ns, plain)?;
        drain(&self.raw_star, c, now_ns, plain)?;
        drain(&self.raw_gps, c, now_ns, plain)?;
        drain(&self.rail, c, now_ns, plain)?;
        drain(&self.frame, c, now_ns, plain)?;
        drain(&self.fix, c, now_ns, plain)?;
        drain(&self.power, c, now_ns, plain)?;
        drain(&self.sun, c, now_ns, plain)?;
        drain(&self.mag, c, now_ns, plain)?;
        drain(&self.star, c, now_ns, plain)?;
        drain(&self.attitude_checkpoint, c, now_ns, plain)?;
        drain(&self.orbit_checkpoint, c, now_ns, plain)?;
        Ok(())
    }
}

/// Why the viewer's loop ended.
#[derive(Debug)]
enum Outcome {
    /// `--once`: the window is complete.
    Window(Snapshot),
    /// The run ended; the window so far.
    Ended(EndReason, Snapshot),
    /// q or Ctrl-C in the view.
    Quit,
    /// SIGINT or SIGTERM.
    Signal,
}

/// Where the snapshots go.
enum Output {
    /// `--once`: one window of this length.
    Once { window_ns: i64 },
    /// The full-screen view.
    Screen(Box<ratatui::DefaultTerminal>),
}

impl std::fmt::Debug for Output {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Output::Once { window_ns } => write!(f, "Once({window_ns} ns)"),
            Output::Screen(_) => write!(f, "Screen"),
        }
    }
}

/// Whether q, Q or Ctrl-C was pressed (the terminal is in raw mode: Ctrl-C is a key).
fn quit_pressed() -> anyhow::Result<bool> {
    use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
    while event::poll(Duration::ZERO)? {
        if let Event::Key(key) = event::read()?
            && key.kind != KeyEventKind::Release
        {
            let ctrl_c =
                key.code == KeyCode::Char('c') && key.modifiers.contains(KeyModifiers::CONTROL);
            if ctrl_c || matches!(key.code, KeyCode::Char('q' | 'Q')) {
                return Ok(true);
            }
        }
    }
    Ok(false)
}

fn ns(d: Duration) -> i64 {
    i64::try_from(d.as_nanos()).unwrap_or(i64::MAX)
}

/// `aods top`.
pub fn main(args: TopArgs) -> anyhow::Result<()> {
    let domain = Domain::new(&args.domain)?;
    // A viewer must not be the first node of a domain: `aods run` refuses a domain with a live
    // node at its start.
    let census = bus::process::node_census(&domain)?;
    if census.alive == 0 {
        bail!(
            "--domain {}: no live process in the domain (start `aods run --domain {}` first)",
            domain.name(),
            domain.name()
        );
    }
    let mut output = if args.once {
        Output::Once {
            window_ns: ns(Duration::from_secs_f64(args.window_s)),
        }
    } else {
        if !std::io::IsTerminal::is_terminal(&std::io::stdout()) {
            bail!("the live view needs a terminal; use --once [--json] for a one-off report");
        }
        Output::Screen(Box::new(
            ratatui::try_init().context("starting the terminal view")?,
        ))
    };
    let watched = watch(&domain, &mut output);
    if let Output::Screen(_) = output {
        ratatui::restore();
    }
    let (outcome, header_nodes) = watched?;
    let header = Header {
        domain: domain.name(),
        nodes_alive: header_nodes,
    };
    let name = domain.name();
    match outcome {
        Outcome::Window(snapshot) => print_once(&args, &header, &snapshot, None),
        Outcome::Ended(reason, snapshot) => {
            if args.once {
                print_once(&args, &header, &snapshot, Some(reason));
            }
            eprintln!("aods top: domain {name}: the run ended ({})", reason.text());
        }
        Outcome::Quit => eprintln!("aods top: domain {name}: left the view"),
        Outcome::Signal if args.once => bail!("interrupted before the window was complete"),
        Outcome::Signal => eprintln!("aods top: domain {name}: interrupted"),
    }
    Ok(())
}

fn print_once(args: &TopArgs, header: &Header<'_>, s: &Snapshot, ended: Option<EndReason>) {
    if args.json {
        println!("{}", view::json(header, s, ended));
    } else {
        println!("{}", view::title_line(header, s));
        for t in &s.topics {
            println!(
                "{:<20} {:>9.1} /s {:>6} samples {:>4} lost",
                t.name, t.rate_hz, t.samples, t.lost
            );
        }
        for row in &s.services {
            let h = &row.health;
            println!(
                "{:<24} start {:<12} accepted {:>8} stale {:>6} lost {:>4} restarts {}",
                row.name,
                view::start_short(h.start),
                h.accepted,
                h.stale_steps,
                h.input_lost,
                row.restarts
            );
        }
        if s.shows_latency() {
            for (name, e) in [("attitude", &s.attitude), ("orbit", &s.orbit)] {
                println!(
                    "latency {name:<9} p50 {:?} us p99 {:?} us ({} samples)",
                    e.p50_us, e.p99_us, e.latency_count
                );
            }
        }
    }
}

/// Attaches, watches until the outcome, and leaves the domain (the node is dropped on
/// return, before the terminal is restored or anything is printed). Returns the outcome and
/// the last node count.
fn watch(domain: &Domain, output: &mut Output) -> anyhow::Result<(Outcome, Option<usize>)> {
    let bus = Bus::open(NODE_NAME, domain)?;
    let ports = Ports::subscribe(&bus)?;
    let recorder = Stage::Recorder.binary_name();
    let recorder_attached = bus.node_alive(recorder);
    let names: Vec<&'static str> = TOPICS.iter().map(|t| t.name).collect();
    let attach_ns = bus::monotonic_ns();
    let mut collector = Collector::new(&names, attach_ns);
    let mut nodes_alive = None;
    let mut last = collector.snapshot(attach_ns);
    let mut outcome = None;
    let stats = LoopStats::default();
    let sources = ports.wake_sources();
    let exit = runloop::run::<anyhow::Error>(&sources, Some(TICK), None, &stats, |wake| {
        let now = bus::monotonic_ns();
        match wake {
            Wake::Inputs => ports.drain_into(&mut collector, now)?,
            Wake::Tick { .. } => {
                ports.drain_into(&mut collector, now)?;
                nodes_alive = Some(bus::process::node_census(domain)?.alive);
                if let Output::Screen(_) = output
                    && quit_pressed()?
                {
                    outcome = Some(Outcome::Quit);
                    return Ok(Flow::Stop);
                }
            }
            _ => {}
        }
        // The run's end first: its nodes must find the domain empty of this viewer.
        let ended = collector.ended(now).or_else(|| match wake {
            Wake::Tick { .. } if recorder_attached && !bus.node_alive(recorder) => {
                Some(EndReason::RecorderGone)
            }
            Wake::Tick { .. } if nodes_alive.is_some_and(|n| n <= 1) => Some(EndReason::OnlyViewer),
            _ => None,
        });
        if let Some(reason) = ended {
            outcome = Some(Outcome::Ended(reason, collector.snapshot(now)));
            return Ok(Flow::Stop);
        }
        // Windows begin and end on the ticks (an absolute grid), so that they are whole
        // multiples of the tick, as long as they were meant to be.
        if !matches!(wake, Wake::Tick { .. }) || now - attach_ns < ns(SETTLE) {
            return Ok(Flow::Continue);
        }
        let elapsed_ns = collector.window_ns(now);
        let complete = |length_ns: i64| elapsed_ns >= length_ns - ns(TICK) / 2;
        match output {
            Output::Once { window_ns } => {
                if !collector.counting() {
                    collector.start_counting(now);
                } else if complete(*window_ns) {
                    outcome = Some(Outcome::Window(collector.roll(now)));
                    return Ok(Flow::Stop);
                }
            }
            Output::Screen(terminal) => {
                let started = collector.counting();
                if !started {
                    collector.start_counting(now);
                }
                let due = !started || complete(ns(REFRESH));
                if due {
                    if started {
                        last = collector.roll(now);
                    }
                    let header = Header {
                        domain: domain.name(),
                        nodes_alive,
                    };
                    terminal.draw(|frame| view::render(frame, &header, &last))?;
                }
            }
        }
        Ok(Flow::Continue)
    })?;
    drop(ports);
    drop(bus);
    let outcome = match exit {
        LoopExit::Signal | LoopExit::SupervisorGone => Outcome::Signal,
        LoopExit::Stopped => outcome.unwrap_or(Outcome::Signal),
    };
    Ok((outcome, nodes_alive))
}
