//! What the campaign reports: one record per fault, the totals and the p50 / p99 / max of each
//! figure, as one JSON object, a table for a person, and CSV.

use serde::Serialize;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::FaultKind;

/// What one fault did, times in wall-clock ms from the injection.
#[derive(Debug, Clone, Default, Serialize)]
pub struct FaultRecord {
    /// 1-based index in the campaign.
    pub index: usize,
    /// The child `aods run` (segment) it was injected into, 1-based.
    pub segment: usize,
    pub kind: FaultKind,
    /// The service hit (`aods run` for the supervisor's SIGKILL).
    pub target: String,
    /// The pid signalled first.
    pub pid: u32,
    /// Wall-clock s from the campaign's start to the injection.
    pub injected_s: f64,
    /// SIGSTOP: how long the process was held stopped, ms.
    pub hold_ms: Option<f64>,
    /// Kill during start-up: ms from the restarted instance's spawn to its SIGKILL.
    pub startup_kill_after_spawn_ms: Option<f64>,
    /// Who noticed first: `supervisor` (the child's exit), `silence` (a consumer's input
    /// deadline), `health-gap` (no health report for 3 periods, seen by the campaign's
    /// observer), `services` (a dead supervisor's services, which left).
    pub detected_by: Option<String>,
    /// Injection to detection.
    pub detection_ms: Option<f64>,
    /// Injection to the service being back: the first health report of its new instance (or,
    /// after SIGCONT, of the resumed one).
    pub restart_ms: Option<f64>,
    /// The service back to the first valid attitude estimate (not stale, made with a
    /// measurement; from the new instance if the attitude filter was hit).
    pub next_valid_estimate_ms: Option<f64>,
    /// Injection to that estimate.
    pub outage_ms: Option<f64>,
    /// Orbit filter hit: the service back to the new instance's first fresh orbit estimate.
    pub next_valid_orbit_estimate_ms: Option<f64>,
    /// Error of that first valid attitude estimate against the truth at its valid time, deg.
    pub attitude_error_deg: Option<f64>,
    /// Error of the last attitude estimate before the injection, deg: what the filter had
    /// reached, so that `attitude_error_deg` minus it is what the fault cost.
    pub attitude_error_before_deg: Option<f64>,
    /// Error of the first orbit estimate after the restart (from the new instance if the
    /// orbit filter was hit, and fresh), m.
    pub position_error_m: Option<f64>,
    /// Steps without any attitude estimate between the last one before the fault and the
    /// first valid one after it.
    pub samples_lost: Option<u64>,
    /// Steps with a stale or measurement-less estimate in that interval.
    pub samples_invalid: Option<u64>,
    /// Restarts `aods run` made for this fault.
    pub restarts: u64,
    /// Processes of the domain that are not the run's current ones, after the recovery (or,
    /// for the supervisor's SIGKILL, 1 s after it).
    pub orphans: u64,
    /// Dead nodes (whose shared memory is left) after the recovery; for the supervisor's
    /// SIGKILL, files of the domain left 1 s after it.
    pub shm_leftover: u64,
    pub recovered: bool,
    /// Why not recovered, or what else happened.
    pub note: Option<String>,
}

/// p50, p99 and max of a set of figures (nearest rank), with their count.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Quantiles {
    pub count: usize,
    pub p50: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
}

impl Quantiles {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| -> Option<f64> {
            if v.is_empty() {
                return None;
            }
            let i = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
            Some(v[i])
        };
        Self {
            count: v.len(),
            p50: rank(0.5),
            p99: rank(0.99),
            max: v.last().copied(),
        }
    }

    fn cell(&self, decimals: usize) -> String {
        let f = |x: Option<f64>| x.map_or_else(|| "-".to_string(), |x| format!("{x:.decimals$}"));
        format!("{} / {} / {}", f(self.p50), f(self.p99), f(self.max))
    }
}

/// The campaign's outcome.
#[derive(Debug, Clone)]
pub struct Campaign {
    pub command: String,
    pub seed: u64,
    pub timing: String,
    pub services: Vec<String>,
    pub records: Vec<FaultRecord>,
    pub segments: usize,
    /// Processes of the campaign's domains left after each segment ended.
    pub orphans_at_end: u64,
    /// Files of the campaign's domains left after each segment ended.
    pub shm_leftover_at_end: u64,
    /// Segments whose `aods run` did not end as asked (status, lines of failure).
    pub segment_failures: Vec<String>,
    pub restarts_by_service: BTreeMap<String, u64>,
    pub wall_s: f64,
    pub cpu: String,
}

impl Campaign {
    pub fn unrecovered(&self) -> usize {
        self.records.iter().filter(|r| !r.recovered).count()
    }

    pub fn orphans(&self) -> u64 {
        self.records.iter().map(|r| r.orphans).sum::<u64>() + self.orphans_at_end
    }

    pub fn shm_leftover(&self) -> u64 {
        self.records.iter().map(|r| r.shm_leftover).sum::<u64>() + self.shm_leftover_at_end
    }

    fn of(&self, f: impl Fn(&FaultRecord) -> Option<f64>) -> Quantiles {
        Quantiles::of(self.records.iter().filter_map(f))
    }

    /// Whether the run passes: every fault recovered, nothing left behind, every segment
    /// ended as asked.
    pub fn passed(&self) -> bool {
        self.unrecovered() == 0
            && self.orphans() == 0
            && self.shm_leftover() == 0
            && self.segment_failures.is_empty()
    }

    pub fn json(&self) -> Value {
        let mut by_kind: BTreeMap<String, Value> = BTreeMap::new();
        for kind in FaultKind::ALL {
            let of_kind: Vec<&FaultRecord> =
                self.records.iter().filter(|r| r.kind == kind).collect();
            by_kind.insert(
                kind.name().to_string(),
                json!({
                    "count": of_kind.len(),
                    "unrecovered": of_kind.iter().filter(|r| !r.recovered).count(),
                }),
            );
        }
        let mut by_target: BTreeMap<String, Value> = BTreeMap::new();
        for r in &self.records {
            let entry = by_target
                .entry(r.target.clone())
                .or_insert_with(|| json!({"count": 0, "unrecovered": 0}));
            entry["count"] = json!(entry["count"].as_u64().unwrap_or(0) + 1);
            if !r.recovered {
                entry["unrecovered"] = json!(entry["unrecovered"].as_u64().unwrap_or(0) + 1);
            }
        }
        let lost: u64 = self.records.iter().filter_map(|r| r.samples_lost).sum();
        json!({
            "command": self.command,
            "seed": self.seed,
            "timing": self.timing,
            "cpu": self.cpu,
            "services": self.services,
            "faults": self.records.len(),
            "unrecovered": self.unrecovered(),
            "orphans": self.orphans(),
            "shm_leftover": self.shm_leftover(),
            "segments": self.segments,
            "segment_failures": self.segment_failures,
            "orphans_at_segment_end": self.orphans_at_end,
            "shm_leftover_at_segment_end": self.shm_leftover_at_end,
            "passed": self.passed(),
            "wall_s": self.wall_s,
            "detection_ms": self.of(|r| r.detection_ms),
            "restart_ms": self.of(|r| r.restart_ms),
            "next_valid_estimate_ms": self.of(|r| r.next_valid_estimate_ms),
            "outage_ms": self.of(|r| r.outage_ms),
            "next_valid_orbit_estimate_ms": self.of(|r| r.next_valid_orbit_estimate_ms),
            "first_estimate_after_restart_attitude_error_deg":
                self.of(|r| r.attitude_error_deg),
            "first_estimate_after_restart_attitude_error_deg_attitude_filter_hit": self.of(|r| {
                (r.target == "aods-attitude-ukf").then_some(r.attitude_error_deg).flatten()
            }),
            "last_estimate_before_fault_attitude_error_deg": self.of(|r| r.attitude_error_before_deg),
            "first_estimate_after_restart_attitude_error_increase_deg": self.of(|r| {
                Some(r.attitude_error_deg? - r.attitude_error_before_deg?)
            }),
            "first_estimate_after_restart_position_error_m": self.of(|r| r.position_error_m),
            "samples_lost": {
                "total": lost,
                "per_fault": self.of(|r| r.samples_lost.map(|n| n as f64)),
            },
            "restarts_by_service": self.restarts_by_service,
            "by_kind": by_kind,
            "by_target": by_target,
            "records": self.records,
        })
    }

    /// The table and the totals for a person.
    pub fn human(&self) -> String {
        let mut out = String::new();
        let f =
            |x: Option<f64>, d: usize| x.map_or_else(|| "-".to_string(), |x| format!("{x:.d$}"));
        let _ = writeln!(
            out,
            "aods chaos: {} faults, seed {}, {}, {} segment(s), {:.0} s",
            self.records.len(),
            self.seed,
            self.timing,
            self.segments,
            self.wall_s
        );
        let _ = writeln!(
            out,
            "{:>3} {:<15} {:<23} {:>7} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>4} {:>3}  ok",
            "#",
            "fault",
            "target",
            "at_s",
            "detect",
            "restart",
            "valid",
            "err_deg",
            "err_m",
            "lost",
            "rst",
            "orp"
        );
        for r in &self.records {
            let _ = writeln!(
                out,
                "{:>3} {:<15} {:<23} {:>7.1} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>4} {:>3}  {}",
                r.index,
                r.kind.name(),
                r.target,
                r.injected_s,
                f(r.detection_ms, 0),
                f(r.restart_ms, 0),
                f(r.next_valid_estimate_ms, 0),
                f(r.attitude_error_deg, 4),
                f(r.position_error_m, 1),
                r.samples_lost
                    .map_or_else(|| "-".to_string(), |n| n.to_string()),
                r.restarts,
                r.orphans + r.shm_leftover,
                if r.recovered {
                    "yes".to_string()
                } else {
                    format!("NO: {}", r.note.as_deref().unwrap_or("?"))
                }
            );
        }
        let _ = writeln!(
            out,
            "faults {}, unrecovered {}, orphans {}, shm leftover {}{}",
            self.records.len(),
            self.unrecovered(),
            self.orphans(),
            self.shm_leftover(),
            if self.segment_failures.is_empty() {
                String::new()
            } else {
                format!(", segment failures: {}", self.segment_failures.join("; "))
            }
        );
        for (label, q, decimals) in [
            ("detection ms", self.of(|r| r.detection_ms), 0),
            ("restart ms", self.of(|r| r.restart_ms), 0),
            ("next valid ms", self.of(|r| r.next_valid_estimate_ms), 0),
            ("outage ms", self.of(|r| r.outage_ms), 0),
            (
                "next orbit ms",
                self.of(|r| r.next_valid_orbit_estimate_ms),
                0,
            ),
            ("attitude err deg", self.of(|r| r.attitude_error_deg), 4),
            ("position err m", self.of(|r| r.position_error_m), 1),
            (
                "samples lost",
                self.of(|r| r.samples_lost.map(|n| n as f64)),
                0,
            ),
        ] {
            let _ = writeln!(
                out,
                "{label:<17} p50 / p99 / max {} ({})",
                q.cell(decimals),
                q.count
            );
        }
        out
    }

    /// The per-fault records as CSV.
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "index,segment,kind,target,pid,injected_s,hold_ms,startup_kill_after_spawn_ms,\
             detected_by,detection_ms,restart_ms,next_valid_estimate_ms,outage_ms,\
             next_valid_orbit_estimate_ms,attitude_error_deg,attitude_error_before_deg,\
             position_error_m,samples_lost,\
             samples_invalid,restarts,orphans,shm_leftover,recovered,note\n",
        );
        let f = |x: Option<f64>| x.map_or_else(String::new, |x| format!("{x}"));
        let u = |x: Option<u64>| x.map_or_else(String::new, |x| x.to_string());
        for r in &self.records {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
                r.index,
                r.segment,
                r.kind.name(),
                r.target,
                r.pid,
                r.injected_s,
                f(r.hold_ms),
                f(r.startup_kill_after_spawn_ms),
                r.detected_by.as_deref().unwrap_or(""),
                f(r.detection_ms),
                f(r.restart_ms),
                f(r.next_valid_estimate_ms),
                f(r.outage_ms),
                f(r.next_valid_orbit_estimate_ms),
                f(r.attitude_error_deg),
                f(r.attitude_error_before_deg),
                f(r.position_error_m),
                u(r.samples_lost),
                u(r.samples_invalid),
                r.restarts,
                r.orphans,
                r.shm_leftover,
                r.recovered,
                r.note.as_deref().unwrap_or("").replace('"', "'")
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::Quantiles;

    #[test]
    fn quantiles_are_nearest_rank() {
        let q = Quantiles::of((1..=100).map(f64::from));
        assert_eq!(
            (q.count, q.p50, q.p99, q.max),
            (100, Some(50.0), Some(99.0), Some(100.0))
        );
        let few = Quantiles::of([3.0, 1.0, f64::NAN, 2.0]);
        assert_eq!(
            (few.count, few.p50, few.p99, few.max),
            (3, Some(2.0), Some(3.0), Some(3.0))
        );
        assert_eq!(Quantiles::of([]).max, None);
    }
}
