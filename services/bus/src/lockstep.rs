//! The deterministic lockstep handshake (see [`ipc_types::StepDone`]).
//!
//! A [`LockstepGate`] collects the step markers of a stage's upstream stages and says when the
//! stage may process a step. An upstream that stays behind for longer than the gate's timeout
//! *and* whose process is not alive (the caller's `alive` check: iceoryx2's node list) is
//! declared absent and no longer waited for, so the pipeline keeps running without it (its
//! consumers propagate without its data and flag it stale); it becomes present again with its
//! next marker (a restarted process, a new instance). A live but slow stage (a loaded machine)
//! is waited for up to ten timeouts, so a lockstep run stays deterministic unless a stage
//! really hangs.

use ipc_types::{Stage, StepDone};
use std::time::{Duration, Instant};

const STAGES: usize = Stage::ALL.len();
/// A stage whose process lives but that stays behind for this many timeouts is declared
/// absent anyway (it hangs), so a lockstep run can never deadlock.
pub const HUNG_FACTOR: u32 = 10;
/// The same for the stages at the ends of the pipeline (the simulator, which drives it, and
/// the recorder): three times longer, so that the flight stages stuck behind a hung upstream
/// drop it first and catch up, and only the hung stage itself is declared absent (with one
/// threshold for all, the simulator also dropped the attitude filter that was waiting for a
/// hung prefilter, which then skipped a step: measured in the hung-prefilter system test).
pub const HUNG_FACTOR_AT_THE_ENDS: u32 = 3 * HUNG_FACTOR;

/// Marker bookkeeping for the upstream stages of one stage.
#[derive(Debug, Clone)]
pub struct LockstepGate {
    upstream: [bool; STAGES],
    latest: [Option<StepDone>; STAGES],
    absent: [bool; STAGES],
    waiting_since: Option<Instant>,
    timeout: Duration,
    hung_factor: u32,
    processed: Option<u64>,
}

/// What a gate decided about one upstream that it stopped waiting for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeclaredAbsent {
    /// The upstream stage.
    pub stage: Stage,
    /// The last step it marked, if any.
    pub last_step: Option<u64>,
}

impl LockstepGate {
    /// A gate waiting for the markers of `upstream`; an upstream behind for longer than
    /// `timeout` (wall clock) is declared absent if its process died, after `hung_factor`
    /// timeouts if it lives (`HUNG_FACTOR`, or `HUNG_FACTOR_AT_THE_ENDS`).
    pub fn new(upstream: &[Stage], timeout: Duration, hung_factor: u32) -> Self {
        let mut is_upstream = [false; STAGES];
        for stage in upstream {
            is_upstream[usize::from(stage.code())] = true;
        }
        Self {
            upstream: is_upstream,
            latest: [None; STAGES],
            absent: [false; STAGES],
            waiting_since: None,
            timeout,
            hung_factor,
            processed: None,
        }
    }

    /// Records one marker read from the bus; markers of non-upstream stages are ignored.
    /// A marker from an absent stage makes it present again.
    pub fn observe(&mut self, marker: StepDone) {
        let Some(stage) = Stage::from_code(marker.stage) else {
            return;
        };
        let i = usize::from(stage.code());
        if !self.upstream[i] {
            return;
        }
        self.absent[i] = false;
        if self.latest[i].is_none_or(|latest| marker.step >= latest.step) {
            self.latest[i] = Some(marker);
        }
    }

    /// The step a restarted driver resumes at: one after the least advanced upstream stage
    /// that has marked any step (0 when none has: a first start).
    pub fn resume_step(&self) -> u64 {
        (0..STAGES)
            .filter(|&i| self.upstream[i])
            .filter_map(|i| self.latest[i])
            .map(|m| m.step + 1)
            .min()
            .unwrap_or(0)
    }

    fn present(&self) -> impl Iterator<Item = usize> + '_ {
        (0..STAGES).filter(|&i| self.upstream[i] && !self.absent[i])
    }

    /// The most advanced marker of any upstream stage (present or not).
    fn leader(&self) -> Option<StepDone> {
        (0..STAGES)
            .filter(|&i| self.upstream[i])
            .filter_map(|i| self.latest[i])
            .max_by_key(|m| m.step)
    }

    /// Declares absent the present upstreams whose latest step is below `step` and that are
    /// not `alive`, once the gate has waited `timeout` for them.
    fn expire_laggards(
        &mut self,
        step: u64,
        now: Instant,
        alive: &dyn Fn(Stage) -> bool,
    ) -> Vec<DeclaredAbsent> {
        let since = *self.waiting_since.get_or_insert(now);
        let waited = now.duration_since(since);
        if waited < self.timeout {
            return Vec::new();
        }
        // A living stage is waited for up to `hung_factor` timeouts (it hangs beyond that).
        let hung = waited >= self.timeout * self.hung_factor;
        let laggards: Vec<usize> = self
            .present()
            .filter(|&i| self.latest[i].is_none_or(|m| m.step < step))
            .filter(|&i| hung || Stage::from_code(i as u8).is_some_and(|s| !alive(s)))
            .collect();
        if !laggards.is_empty() {
            self.waiting_since = None;
        }
        laggards
            .into_iter()
            .filter_map(|i| {
                self.absent[i] = true;
                Stage::from_code(i as u8).map(|stage| DeclaredAbsent {
                    stage,
                    last_step: self.latest[i].map(|m| m.step),
                })
            })
            .collect()
    }

    /// For a consumer (`alive` tells whether a stage's process lives): the next step every
    /// present upstream has marked and that this stage has
    /// not processed yet, with the marker that defines it (its time and final flag). Steps
    /// an upstream skipped are skipped too (their samples are still drained). `absent`
    /// receives the upstreams declared absent by this call.
    pub fn next_ready(
        &mut self,
        now: Instant,
        alive: &dyn Fn(Stage) -> bool,
        absent: &mut Vec<DeclaredAbsent>,
    ) -> Option<StepDone> {
        let leader = self.leader()?;
        if self.processed.is_some_and(|p| leader.step <= p) {
            self.waiting_since = None;
            return None;
        }
        loop {
            let slowest =
                self.present()
                    .map(|i| self.latest[i])
                    .try_fold(None::<StepDone>, |acc, m| {
                        let m = m?;
                        Some(Some(match acc {
                            Some(a) if a.step <= m.step => a,
                            _ => m,
                        }))
                    });
            match slowest {
                Some(Some(marker)) if self.processed.is_none_or(|p| marker.step > p) => {
                    self.processed = Some(marker.step);
                    self.waiting_since = None;
                    return Some(marker);
                }
                Some(None) => {
                    // Every upstream is absent: follow the leader alone.
                    self.processed = Some(leader.step);
                    self.waiting_since = None;
                    return Some(leader);
                }
                _ => {
                    let expired = self.expire_laggards(leader.step, now, alive);
                    if expired.is_empty() {
                        return None;
                    }
                    absent.extend(expired);
                }
            }
        }
    }

    /// For the simulator: whether every present upstream has marked `step` (or later).
    /// `absent` receives the upstreams declared absent by this call.
    pub fn all_reached(
        &mut self,
        step: u64,
        now: Instant,
        alive: &dyn Fn(Stage) -> bool,
        absent: &mut Vec<DeclaredAbsent>,
    ) -> bool {
        loop {
            let reached = self
                .present()
                .all(|i| self.latest[i].is_some_and(|m| m.step >= step));
            if reached {
                self.waiting_since = None;
                return true;
            }
            let expired = self.expire_laggards(step, now, alive);
            if expired.is_empty() {
                return false;
            }
            absent.extend(expired);
        }
    }

    /// The upstream stages currently declared absent.
    pub fn absent_stages(&self) -> Vec<Stage> {
        (0..STAGES)
            .filter(|&i| self.upstream[i] && self.absent[i])
            .filter_map(|i| Stage::from_code(i as u8))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn marker(stage: Stage, step: u64) -> StepDone {
        StepDone {
            stage: stage.code(),
            final_step: 0,
            step,
            t_ns: step as i64 * 1_000_000_000,
        }
    }

    const TIMEOUT: Duration = Duration::from_millis(100);

    fn dead(_: Stage) -> bool {
        false
    }

    fn living(_: Stage) -> bool {
        true
    }

    #[test]
    fn consumer_waits_for_every_upstream_then_processes_each_step_once() {
        let t0 = Instant::now();
        let mut absent = Vec::new();
        let mut gate =
            LockstepGate::new(&[Stage::Prefilter, Stage::OrbitUkf], TIMEOUT, HUNG_FACTOR);
        assert_eq!(gate.next_ready(t0, &dead, &mut absent), None);
        gate.observe(marker(Stage::Prefilter, 0));
        assert_eq!(gate.next_ready(t0, &dead, &mut absent), None);
        gate.observe(marker(Stage::OrbitUkf, 0));
        assert_eq!(
            gate.next_ready(t0, &dead, &mut absent).map(|m| m.step),
            Some(0)
        );
        assert_eq!(
            gate.next_ready(t0, &dead, &mut absent),
            None,
            "processed once"
        );
        // Markers of other stages do not count.
        gate.observe(marker(Stage::Sim, 1));
        assert_eq!(gate.next_ready(t0, &dead, &mut absent), None);
        assert!(absent.is_empty());
    }

    #[test]
    fn a_silent_upstream_is_dropped_after_the_timeout_and_rejoins_with_its_next_marker() {
        let t0 = Instant::now();
        let mut absent = Vec::new();
        let mut gate =
            LockstepGate::new(&[Stage::Prefilter, Stage::OrbitUkf], TIMEOUT, HUNG_FACTOR);
        gate.observe(marker(Stage::Prefilter, 0));
        gate.observe(marker(Stage::OrbitUkf, 0));
        assert!(gate.next_ready(t0, &dead, &mut absent).is_some());
        // The prefilter dies: only the orbit UKF marks step 1.
        gate.observe(marker(Stage::OrbitUkf, 1));
        assert_eq!(gate.next_ready(t0, &dead, &mut absent), None);
        let later = t0 + TIMEOUT + Duration::from_millis(1);
        assert_eq!(
            gate.next_ready(later, &dead, &mut absent).map(|m| m.step),
            Some(1)
        );
        assert_eq!(
            absent,
            vec![DeclaredAbsent {
                stage: Stage::Prefilter,
                last_step: Some(0)
            }]
        );
        assert_eq!(gate.absent_stages(), vec![Stage::Prefilter]);
        // While absent it is not waited for.
        gate.observe(marker(Stage::OrbitUkf, 2));
        assert_eq!(
            gate.next_ready(later, &dead, &mut absent).map(|m| m.step),
            Some(2)
        );
        // A restarted prefilter marks step 3: present again, waited for from now on.
        gate.observe(marker(Stage::Prefilter, 3));
        assert!(gate.absent_stages().is_empty());
        assert_eq!(gate.next_ready(later, &dead, &mut absent), None);
        gate.observe(marker(Stage::OrbitUkf, 3));
        assert_eq!(
            gate.next_ready(later, &dead, &mut absent).map(|m| m.step),
            Some(3)
        );
    }

    #[test]
    fn a_slow_but_living_upstream_is_waited_for_past_the_timeout() {
        let t0 = Instant::now();
        let mut absent = Vec::new();
        let mut gate =
            LockstepGate::new(&[Stage::Prefilter, Stage::OrbitUkf], TIMEOUT, HUNG_FACTOR);
        gate.observe(marker(Stage::OrbitUkf, 0));
        let much_later = t0 + 9 * TIMEOUT;
        assert_eq!(gate.next_ready(t0, &living, &mut absent), None);
        assert_eq!(gate.next_ready(much_later, &living, &mut absent), None);
        assert!(absent.is_empty());
        gate.observe(marker(Stage::Prefilter, 0));
        assert_eq!(
            gate.next_ready(much_later, &living, &mut absent)
                .map(|m| m.step),
            Some(0)
        );
    }

    #[test]
    fn a_living_upstream_that_hangs_is_dropped_after_ten_timeouts() {
        let t0 = Instant::now();
        let mut absent = Vec::new();
        let mut gate =
            LockstepGate::new(&[Stage::Prefilter, Stage::OrbitUkf], TIMEOUT, HUNG_FACTOR);
        gate.observe(marker(Stage::OrbitUkf, 0));
        assert_eq!(gate.next_ready(t0, &living, &mut absent), None);
        let hung = t0 + 10 * TIMEOUT;
        assert_eq!(
            gate.next_ready(hung, &living, &mut absent).map(|m| m.step),
            Some(0)
        );
        assert_eq!(absent.len(), 1);
    }

    #[test]
    fn simulator_waits_for_all_consumers_and_drops_a_dead_one() {
        let t0 = Instant::now();
        let mut absent = Vec::new();
        let consumers = [Stage::Acquisition, Stage::Prefilter];
        let mut gate = LockstepGate::new(&consumers, TIMEOUT, HUNG_FACTOR);
        gate.observe(marker(Stage::Acquisition, 0));
        assert!(!gate.all_reached(0, t0, &dead, &mut absent));
        gate.observe(marker(Stage::Prefilter, 0));
        assert!(gate.all_reached(0, t0, &dead, &mut absent));
        gate.observe(marker(Stage::Acquisition, 1));
        assert!(!gate.all_reached(1, t0, &dead, &mut absent));
        assert!(gate.all_reached(1, t0 + 2 * TIMEOUT, &dead, &mut absent));
        assert_eq!(absent.len(), 1);
        assert_eq!(absent[0].stage, Stage::Prefilter);
    }
}
