//! What `aods top` computes from the samples it receives, without a bus or a clock: topic
//! rates over a refresh window, each service's latest health and restarts, the estimates'
//! latency quantiles, the run's pacing, and the signs that the run ended. Every time is passed
//! in (`now_ns`, `CLOCK_MONOTONIC` in the process part), so everything here is unit-tested.

use engine::stats::ErrorSeries;
use ipc_types::{Health, SampleHeader, Stage, StepDone};
use std::collections::BTreeMap;

/// The prefix every topic name carries (docs/bus-contract.md "Naming conventions").
pub const TOPIC_PREFIX: &str = "aods/v1/";
/// A run whose services sent no health report for this long has ended (every service reports
/// every 200 ms of wall clock).
pub const HEALTH_SILENCE_NS: i64 = 3_000_000_000;
/// How long the publication time of a step's truth is kept to match the estimates valid then,
/// simulated ns (as the recorder of `aods run` keeps it).
pub const LATENCY_HORIZON_NS: i64 = 60_000_000_000;

/// How the run is paced, read from the stamps: in lockstep `t_published_ns` is the step's
/// simulated time, so a sample valid at its step (truth, health) has both stamps equal; in real
/// time `t_published_ns` is the producer's `CLOCK_MONOTONIC`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// Deterministic lockstep: stamps are step times, latency means nothing.
    Lockstep,
    /// Real time: stamps are `CLOCK_MONOTONIC`, latency is their difference.
    RealTime,
}

impl Pacing {
    /// The pacing a truth or health sample (valid at its step) was published under.
    pub fn of(header: &SampleHeader) -> Pacing {
        if header.t_published_ns == header.t_valid_ns {
            Pacing::Lockstep
        } else {
            Pacing::RealTime
        }
    }

    /// Its name in the view and the JSON.
    pub fn name(self) -> &'static str {
        match self {
            Pacing::Lockstep => "lockstep",
            Pacing::RealTime => "real time",
        }
    }
}

/// Why `aods top` decided that the run it watches ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndReason {
    /// The simulator sent its final step's marker (`StepDone::final_step`).
    FinalStep,
    /// `aods run`'s recorder node (`aods`) left the domain.
    RecorderGone,
    /// The node census shows no live node but this viewer's.
    OnlyViewer,
    /// No service sent a health report for [`HEALTH_SILENCE_NS`].
    HealthSilent,
}

impl EndReason {
    /// The reason in the last line and the JSON.
    pub fn text(self) -> &'static str {
        match self {
            EndReason::FinalStep => "the simulator sent its final step",
            EndReason::RecorderGone => "the recorder of aods run left the domain",
            EndReason::OnlyViewer => "no live node is left in the domain but this viewer",
            EndReason::HealthSilent => "no health report for 3 s",
        }
    }
}

/// One topic's counters.
#[derive(Debug, Clone)]
struct TopicCounter {
    name: &'static str,
    /// Samples counted in the current window.
    window: u64,
    /// Samples counted since the counting began.
    total: u64,
    /// Samples this viewer missed: gaps in a producer's sequence numbers (its queue overflowed).
    lost: u64,
    /// When the last sample (counted or not) was received.
    last_heard_ns: Option<i64>,
    /// Last sequence number per producer instance.
    producers: Vec<(u64, u64)>,
}

impl TopicCounter {
    /// Notes `header`'s sequence number; returns the samples missed before it.
    fn gap(&mut self, header: &SampleHeader) -> u64 {
        let id = header.producer_instance_id;
        match self.producers.iter_mut().find(|(p, _)| *p == id) {
            Some((_, last)) => {
                let missed = header.sequence.saturating_sub(*last).saturating_sub(1);
                *last = (*last).max(header.sequence);
                missed
            }
            None => {
                self.producers.push((id, header.sequence));
                0
            }
        }
    }
}

/// One service, as its health reports show it.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceState {
    /// The latest report.
    pub health: Health,
    /// Producer instance ids seen in its reports, in order of appearance.
    pub instances: Vec<u64>,
    /// When its last report was received.
    pub last_heard_ns: i64,
}

impl ServiceState {
    /// Restarts seen by this viewer: every producer instance after the first is a new process.
    pub fn restarts(&self) -> u64 {
        self.instances.len().saturating_sub(1) as u64
    }
}

/// The executable name of the service reporting as stage `code` (`aods` for the recorder).
pub fn service_name(code: u8) -> String {
    Stage::from_code(code).map_or_else(
        || format!("stage {code}"),
        |stage| stage.binary_name().to_string(),
    )
}

/// The estimates of one kind received in a window.
#[derive(Debug, Clone, Default)]
struct EstimateWindow {
    count: u64,
    stale: u64,
    latency_us: ErrorSeries,
}

impl EstimateWindow {
    fn row(&self) -> EstimateRow {
        let [p50, p99, max] = self.latency_us.quantiles([0.5, 0.99, 1.0]);
        EstimateRow {
            count: self.count,
            stale: self.stale,
            latency_count: self.latency_us.len(),
            p50_us: p50,
            p99_us: p99,
            max_us: max,
        }
    }
}

/// One topic in a snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicRow {
    /// Topic name without the `aods/v1/` prefix.
    pub name: &'static str,
    /// Samples received in the window.
    pub samples: u64,
    /// `samples` per second of the window.
    pub rate_hz: f64,
    /// Samples received since the counting began.
    pub total: u64,
    /// Samples this viewer missed (sequence gaps) since the counting began.
    pub lost: u64,
    /// Seconds since its last sample, if one came.
    pub age_s: Option<f64>,
}

/// One service in a snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceRow {
    /// Executable name (`aods` for the recorder).
    pub name: String,
    /// Its latest health report.
    pub health: Health,
    /// Restarts seen by this viewer (new producer instance ids).
    pub restarts: u64,
    /// The current producer instance id.
    pub instance: u64,
    /// Seconds since its last report.
    pub age_s: f64,
}

/// One kind of estimate in a snapshot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateRow {
    /// Estimates received in the window.
    pub count: u64,
    /// Of which flagged stale.
    pub stale: u64,
    /// Estimates whose truth sample was seen (the latency samples).
    pub latency_count: usize,
    /// Latency quantiles, us (nearest rank); `None` without a sample.
    pub p50_us: Option<f64>,
    /// 99th percentile, us.
    pub p99_us: Option<f64>,
    /// Largest, us.
    pub max_us: Option<f64>,
}

/// What one refresh shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Length of the window, s of wall clock.
    pub window_s: f64,
    /// The run's pacing, once a truth or health sample told it.
    pub pacing: Option<Pacing>,
    /// Every topic, in the order given to [`Collector::new`].
    pub topics: Vec<TopicRow>,
    /// Every service heard, by stage code.
    pub services: Vec<ServiceRow>,
    /// Attitude estimates of the window.
    pub attitude: EstimateRow,
    /// Orbit estimates of the window.
    pub orbit: EstimateRow,
    /// The simulator's latest step marker: (step, final).
    pub step: Option<(u64, bool)>,
}

impl Snapshot {
    /// Whether latency is meaningful: real time only (in lockstep the stamps are step times).
    pub fn shows_latency(&self) -> bool {
        self.pacing == Some(Pacing::RealTime)
    }
}

/// Everything `aods top` accumulates between refreshes.
#[derive(Debug, Clone)]
pub struct Collector {
    topics: Vec<TopicCounter>,
    services: BTreeMap<u8, ServiceState>,
    /// Publication time of each step's truth, by its valid time.
    truth_published_ns: BTreeMap<i64, i64>,
    attitude: EstimateWindow,
    orbit: EstimateWindow,
    pacing: Option<Pacing>,
    attach_ns: i64,
    window_start_ns: i64,
    counting: bool,
    step: Option<(u64, bool)>,
    last_health_ns: Option<i64>,
}

impl Collector {
    /// A collector for the topics `names` (full iceoryx2 names), attached at `attach_ns`.
    /// Nothing is counted for the rates until [`Collector::start_counting`]: the first samples
    /// a new subscriber gets are the publishers' history, not the current rate.
    pub fn new(names: &[&'static str], attach_ns: i64) -> Collector {
        Collector {
            topics: names
                .iter()
                .map(|name| TopicCounter {
                    name: name.strip_prefix(TOPIC_PREFIX).unwrap_or(name),
                    window: 0,
                    total: 0,
                    lost: 0,
                    last_heard_ns: None,
                    producers: Vec::new(),
                })
                .collect(),
            services: BTreeMap::new(),
            truth_published_ns: BTreeMap::new(),
            attitude: EstimateWindow::default(),
            orbit: EstimateWindow::default(),
            pacing: None,
            attach_ns,
            window_start_ns: attach_ns,
            counting: false,
            step: None,
            last_health_ns: None,
        }
    }

    /// Starts the first window at `now_ns`.
    pub fn start_counting(&mut self, now_ns: i64) {
        self.counting = true;
        self.window_start_ns = now_ns;
        for topic in &mut self.topics {
            topic.window = 0;
            topic.total = 0;
            topic.lost = 0;
        }
        self.attitude = EstimateWindow::default();
        self.orbit = EstimateWindow::default();
    }

    /// Whether the counting began.
    pub fn counting(&self) -> bool {
        self.counting
    }

    /// How long the current window has been running at `now_ns`, ns.
    pub fn window_ns(&self, now_ns: i64) -> i64 {
        now_ns.saturating_sub(self.window_start_ns)
    }

    /// Whether a sample counts for the rates: after the counting began, and in real time not
    /// one published before this viewer attached (a publisher's history, delivered late).
    fn counts(&self, header: &SampleHeader) -> bool {
        self.counting
            && !(self.pacing == Some(Pacing::RealTime) && header.t_published_ns < self.attach_ns)
    }

    /// A sample of topic `topic` (index into the names) received at `now_ns`; returns whether
    /// it counted for the rates.
    pub fn sample(&mut self, topic: usize, header: &SampleHeader, now_ns: i64) -> bool {
        let counts = self.counts(header);
        let Some(counter) = self.topics.get_mut(topic) else {
            return false;
        };
        counter.last_heard_ns = Some(now_ns);
        let missed = counter.gap(header);
        if counts {
            counter.window += 1;
            counter.total += 1;
            counter.lost += missed;
        }
        counts
    }

    /// A truth sample: its publication time, for the latency of the estimates of its step.
    pub fn truth(&mut self, header: &SampleHeader) {
        self.pacing.get_or_insert(Pacing::of(header));
        self.truth_published_ns
            .insert(header.t_valid_ns, header.t_published_ns);
        let horizon = header.t_valid_ns.saturating_sub(LATENCY_HORIZON_NS);
        self.truth_published_ns = self.truth_published_ns.split_off(&horizon);
    }

    fn latency_us(&self, header: &SampleHeader) -> Option<f64> {
        let truth_ns = self.truth_published_ns.get(&header.t_valid_ns)?;
        Some((header.t_published_ns - truth_ns) as f64 / 1e3)
    }

    /// An attitude estimate that counted (see [`Collector::sample`]).
    pub fn attitude(&mut self, header: &SampleHeader, stale: bool) {
        let latency = self.latency_us(header);
        record_estimate(&mut self.attitude, latency, stale);
    }

    /// An orbit estimate that counted.
    pub fn orbit(&mut self, header: &SampleHeader, stale: bool) {
        let latency = self.latency_us(header);
        record_estimate(&mut self.orbit, latency, stale);
    }

    /// A health report received at `now_ns`.
    pub fn health(&mut self, header: &SampleHeader, health: &Health, now_ns: i64) {
        self.pacing.get_or_insert(Pacing::of(header));
        self.last_health_ns = Some(now_ns);
        let id = header.producer_instance_id;
        let service = self
            .services
            .entry(health.stage)
            .or_insert_with(|| ServiceState {
                health: *health,
                instances: Vec::new(),
                last_heard_ns: now_ns,
            });
        if !service.instances.contains(&id) {
            service.instances.push(id);
        }
        // The latest report of the current instance; a late report of a predecessor (its
        // history) does not move the counters back.
        if service.instances.last() == Some(&id) {
            service.health = *health;
        }
        service.last_heard_ns = now_ns;
    }

    /// A lockstep marker.
    pub fn step_done(&mut self, marker: &StepDone) {
        if marker.stage != Stage::Sim.code() {
            return;
        }
        let final_step = marker.final_step != 0;
        let seen_final = self.step.is_some_and(|(_, f)| f);
        if self.step.is_none_or(|(step, _)| marker.step >= step) || final_step {
            self.step = Some((marker.step, final_step || seen_final));
        }
    }

    /// Whether the samples say the run ended by `now_ns` (the final marker, or the health
    /// reports stopped); the node checks are the process part's.
    pub fn ended(&self, now_ns: i64) -> Option<EndReason> {
        if self.step.is_some_and(|(_, f)| f) {
            return Some(EndReason::FinalStep);
        }
        let heard = self.last_health_ns.unwrap_or(self.attach_ns);
        (now_ns.saturating_sub(heard) > HEALTH_SILENCE_NS).then_some(EndReason::HealthSilent)
    }

    /// The window that began at the last roll (or the counting's start), ended at `now_ns`;
    /// the next window begins.
    pub fn roll(&mut self, now_ns: i64) -> Snapshot {
        let snapshot = self.snapshot(now_ns);
        self.window_start_ns = now_ns;
        for topic in &mut self.topics {
            topic.window = 0;
        }
        self.attitude = EstimateWindow::default();
        self.orbit = EstimateWindow::default();
        snapshot
    }

    /// The current window as it stands at `now_ns`, without ending it.
    pub fn snapshot(&self, now_ns: i64) -> Snapshot {
        let window_s = now_ns.saturating_sub(self.window_start_ns) as f64 * 1e-9;
        let age = |t: i64| now_ns.saturating_sub(t).max(0) as f64 * 1e-9;
        Snapshot {
            window_s,
            pacing: self.pacing,
            topics: self
                .topics
                .iter()
                .map(|t| TopicRow {
                    name: t.name,
                    samples: t.window,
                    rate_hz: rate(t.window, window_s),
                    total: t.total,
                    lost: t.lost,
                    age_s: t.last_heard_ns.map(age),
                })
                .collect(),
            services: self
                .services
                .iter()
                .map(|(&code, s)| ServiceRow {
                    name: service_name(code),
                    health: s.health,
                    restarts: s.restarts(),
                    instance: s.instances.last().copied().unwrap_or_default(),
                    age_s: age(s.last_heard_ns),
                })
                .collect(),
            attitude: self.attitude.row(),
            orbit: self.orbit.row(),
            step: self.step,
        }
    }
}

fn record_estimate(window: &mut EstimateWindow, latency_us: Option<f64>, stale: bool) {
    window.count += 1;
    window.stale += u64::from(stale);
    if let Some(latency) = latency_us {
        window.latency_us.push(latency);
    }
}

/// `samples` per second over `window_s` (0 for an empty window).
pub fn rate(samples: u64, window_s: f64) -> f64 {
    if window_s > 0.0 {
        samples as f64 / window_s
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;
    /// A step time in TAI ns since J2000.0 (2026).
    const EPOCH: i64 = 827_000_000 * S;
    const NAMES: [&str; 3] = [
        "aods/v1/eval/truth",
        "aods/v1/attitude_estimate",
        "aods/v1/health",
    ];

    fn header(sequence: u64, t_valid_ns: i64, t_published_ns: i64, id: u64) -> SampleHeader {
        SampleHeader {
            sequence,
            t_valid_ns,
            t_published_ns,
            producer_instance_id: id,
        }
    }

    fn health(stage: Stage, accepted: u64) -> Health {
        Health {
            stage: stage.code(),
            accepted,
            ..Health::default()
        }
    }

    #[test]
    fn the_pacing_is_read_from_the_stamps_of_a_sample_valid_at_its_step() {
        assert_eq!(Pacing::of(&header(0, EPOCH, EPOCH, 1)), Pacing::Lockstep);
        assert_eq!(Pacing::of(&header(0, EPOCH, 5 * S, 1)), Pacing::RealTime);
        // Health before the first step: valid at 0, published at the monotonic clock.
        assert_eq!(Pacing::of(&header(0, 0, 5 * S, 1)), Pacing::RealTime);
    }

    #[test]
    fn rates_count_the_samples_of_the_window_per_second_of_it() {
        let attach = 100 * S;
        let mut c = Collector::new(&NAMES, attach);
        // Before the counting starts (the publishers' history): not counted.
        assert!(!c.sample(1, &header(7, EPOCH, attach - S, 1), attach));
        c.start_counting(attach + S / 2);
        for k in 0..20 {
            let t = attach + S / 2 + k * S / 10;
            assert!(c.sample(1, &header(8 + k as u64, EPOCH + k * S, t, 1), t));
        }
        let s = c.roll(attach + S / 2 + 2 * S);
        assert!((s.window_s - 2.0).abs() < 1e-12);
        assert_eq!(s.topics[1].name, "attitude_estimate");
        assert_eq!(s.topics[1].samples, 20);
        assert!((s.topics[1].rate_hz - 10.0).abs() < 1e-9);
        assert_eq!(s.topics[0].samples, 0);
        assert_eq!(s.topics[0].rate_hz, 0.0);
        assert_eq!(s.topics[0].age_s, None);
        // The next window starts empty; the total goes on.
        let t = attach + 3 * S;
        c.sample(1, &header(28, EPOCH + 20 * S, t, 1), t);
        let s = c.roll(attach + 3 * S + S / 2);
        assert_eq!((s.topics[1].samples, s.topics[1].total), (1, 21));
        assert!((s.topics[1].rate_hz - 1.0).abs() < 1e-9);
        assert!((s.topics[1].age_s.expect("heard") - 0.5).abs() < 1e-9);
    }

    #[test]
    fn in_real_time_history_published_before_the_attach_is_not_counted() {
        let attach = 100 * S;
        let mut c = Collector::new(&NAMES, attach);
        c.truth(&header(0, EPOCH, attach + 1, 1));
        assert_eq!(c.snapshot(attach).pacing, Some(Pacing::RealTime));
        c.start_counting(attach);
        // An orbit estimate's history arrives late, at the publisher's next send.
        assert!(!c.sample(1, &header(3, EPOCH, attach - 10 * S, 2), attach + S));
        assert!(c.sample(1, &header(4, EPOCH, attach + S, 2), attach + S));
        // In lockstep the stamps are step times and say nothing about the attach.
        let mut lockstep = Collector::new(&NAMES, attach);
        lockstep.truth(&header(0, EPOCH, EPOCH, 1));
        lockstep.start_counting(attach);
        assert!(lockstep.sample(1, &header(3, EPOCH, EPOCH, 2), attach + S));
    }

    #[test]
    fn sequence_gaps_count_as_samples_this_viewer_lost() {
        let mut c = Collector::new(&NAMES, 0);
        c.start_counting(0);
        for seq in [0, 1, 4, 5, 9] {
            c.sample(2, &header(seq, 0, 1, 1), 1);
        }
        // A new producer (a restart) starts its own sequence.
        c.sample(2, &header(0, 0, 1, 2), 1);
        let s = c.roll(S);
        assert_eq!((s.topics[2].samples, s.topics[2].lost), (6, 2 + 3));
    }

    #[test]
    fn latency_is_the_estimate_publication_minus_that_of_the_truth_of_its_step() {
        let attach = 100 * S;
        let mut c = Collector::new(&NAMES, attach);
        c.start_counting(attach);
        for k in 0..100 {
            let step = EPOCH + k * S;
            let published = attach + k * S / 10;
            c.truth(&header(k as u64, step, published, 1));
            // 1000 + 10 k us after the truth; every tenth is stale.
            c.attitude(
                &header(k as u64, step, published + 1_000_000 + k * 10_000, 2),
                k % 10 == 0,
            );
        }
        // An estimate of a step whose truth was not seen has no latency.
        c.attitude(&header(100, EPOCH - 5 * S, attach, 2), false);
        c.orbit(
            &header(0, EPOCH + 50 * S, attach + 5 * S + 2_000_000, 3),
            false,
        );
        let s = c.roll(attach + 10 * S);
        assert!(s.shows_latency());
        assert_eq!(s.attitude.count, 101);
        assert_eq!(s.attitude.stale, 10);
        assert_eq!(s.attitude.latency_count, 100);
        // Nearest rank: p50 is the 50th of 1000, 1010, ..., 1990 us; p99 the 99th.
        assert_eq!(s.attitude.p50_us, Some(1490.0));
        assert_eq!(s.attitude.p99_us, Some(1980.0));
        assert_eq!(s.attitude.max_us, Some(1990.0));
        assert_eq!(s.orbit.latency_count, 1);
        assert_eq!(s.orbit.p50_us, Some(2000.0));
        // The window is emptied by the roll.
        let s = c.roll(attach + 11 * S);
        assert_eq!((s.attitude.count, s.attitude.p50_us), (0, None));
    }

    #[test]
    fn truth_older_than_the_horizon_is_forgotten() {
        let mut c = Collector::new(&NAMES, 0);
        c.start_counting(0);
        c.truth(&header(0, EPOCH, 1, 1));
        c.truth(&header(1, EPOCH + LATENCY_HORIZON_NS + S, 2, 1));
        c.attitude(&header(0, EPOCH, 10, 2), false);
        assert_eq!(c.roll(S).attitude.latency_count, 0);
        assert_eq!(c.truth_published_ns.len(), 1);
    }

    #[test]
    fn lockstep_shows_no_latency() {
        let mut c = Collector::new(&NAMES, 0);
        c.truth(&header(0, EPOCH, EPOCH, 1));
        assert!(!c.snapshot(S).shows_latency());
        assert!(!Collector::new(&NAMES, 0).snapshot(S).shows_latency());
    }

    #[test]
    fn a_new_producer_instance_in_the_health_header_is_a_restart() {
        let mut c = Collector::new(&NAMES, 0);
        c.health(&header(0, 0, 1, 0xa), &health(Stage::OrbitUkf, 5), 1);
        c.health(&header(1, 0, 2, 0xa), &health(Stage::OrbitUkf, 9), 2);
        c.health(&header(0, 0, 3, 0xb), &health(Stage::Prefilter, 4), 3);
        let s = c.snapshot(4);
        assert_eq!(s.services.len(), 2);
        assert_eq!(s.services[0].name, "aods-prefilter");
        assert_eq!(s.services[1].name, "aods-orbit-ukf");
        assert_eq!(
            (s.services[1].restarts, s.services[1].health.accepted),
            (0, 9)
        );
        // The orbit filter restarted: a new id, counters from zero.
        c.health(&header(0, 0, 5, 0xc), &health(Stage::OrbitUkf, 1), 5);
        // A late report of the dead predecessor neither counts again nor moves the counters.
        c.health(&header(2, 0, 6, 0xa), &health(Stage::OrbitUkf, 10), 6);
        c.health(&header(1, 0, 7, 0xc), &health(Stage::OrbitUkf, 2), 7);
        let s = c.snapshot(8);
        let orbit = &s.services[1];
        assert_eq!(
            (orbit.restarts, orbit.health.accepted, orbit.instance),
            (1, 2, 0xc)
        );
        // Every name, the recorder's included.
        assert_eq!(service_name(Stage::Recorder.code()), "aods");
        assert_eq!(
            service_name(Stage::GpsPowerRelay.code()),
            "aods-sensor-acquisition"
        );
        assert_eq!(service_name(42), "stage 42");
    }

    #[test]
    fn the_run_ended_at_the_final_marker_or_after_three_silent_seconds() {
        let marker = |stage: Stage, step, final_step| StepDone {
            stage: stage.code(),
            final_step,
            step,
            t_ns: EPOCH + step as i64 * S,
        };
        let mut c = Collector::new(&NAMES, 0);
        assert_eq!(c.ended(3 * S), None);
        assert_eq!(c.ended(3 * S + 1), Some(EndReason::HealthSilent));
        c.health(&header(0, 0, 1, 1), &health(Stage::Sim, 0), 3 * S);
        assert_eq!(c.ended(5 * S), None);
        c.step_done(&marker(Stage::Sim, 10, 0));
        // A downstream stage's marker is not the simulator's.
        c.step_done(&marker(Stage::Recorder, 11, 1));
        // A history marker of an earlier step does not move the step back.
        c.step_done(&marker(Stage::Sim, 8, 0));
        assert_eq!(c.snapshot(5 * S).step, Some((10, false)));
        assert_eq!(c.ended(5 * S), None);
        c.step_done(&marker(Stage::Sim, 11, 1));
        assert_eq!(c.ended(5 * S), Some(EndReason::FinalStep));
        assert_eq!(c.snapshot(5 * S).step, Some((11, true)));
    }
}
