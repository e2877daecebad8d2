//! The short human-readable summary that `aods sim` and `aods run` print on stdout without
//! `--json` (the JSON object has every statistic; this is the handful a person reads first).

use std::fmt;

use engine::stats::{ErrorStats, MeanStat};

/// What both commands report of a run, plus lines of their own (`extra`).
#[derive(Debug, Clone)]
pub struct HumanSummary {
    /// The command, e.g. `aods sim`.
    pub command: &'static str,
    /// Scenario name.
    pub scenario: String,
    /// Noise seed.
    pub seed: u64,
    /// Run length, s.
    pub duration_s: f64,
    /// Statistics start at this time, s since the epoch.
    pub convergence_s: f64,
    /// How the run was made (sensors, timing), shown after the set-up.
    pub mode: String,
    /// Attitude error angle, deg.
    pub attitude_error_deg: ErrorStats,
    /// Position error magnitude, m.
    pub position_error_m: ErrorStats,
    /// Fraction of the steps with the GPS receiver powered.
    pub gps_duty: f64,
    /// Mean attitude NEES (3 dof).
    pub attitude_nees: MeanStat,
    /// Mean orbit NEES (6 dof).
    pub orbit_nees: MeanStat,
    /// Steps run (evaluated, for `aods run`).
    pub steps: u64,
    /// Wall-clock time of the run, s.
    pub wall_s: f64,
    /// Further `label, value` lines of one command.
    pub extra: Vec<(&'static str, String)>,
}

/// Width of the label column.
const LABEL: usize = 20;

fn value(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.decimals$}"))
}

fn samples(count: u64) -> String {
    if count == 1 {
        "1 sample".to_owned()
    } else {
        format!("{count} samples")
    }
}

fn nees(stat: &MeanStat) -> String {
    format!(
        "{} ({} dof, {})",
        value(stat.mean, 2),
        stat.dof,
        samples(stat.count)
    )
}

impl fmt::Display for HumanSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = &self.attitude_error_deg;
        let p = &self.position_error_m;
        let rows = [
            (
                "attitude error",
                format!(
                    "rms {} p95 {} max {} deg ({})",
                    value(a.rms, 4),
                    value(a.p95, 4),
                    value(a.max, 4),
                    samples(a.count as u64)
                ),
            ),
            (
                "position error",
                format!(
                    "rms {} max {} m ({})",
                    value(p.rms, 2),
                    value(p.max, 2),
                    samples(p.count as u64)
                ),
            ),
            ("GPS duty", format!("{:.1} %", 100.0 * self.gps_duty)),
            ("mean NEES attitude", nees(&self.attitude_nees)),
            ("mean NEES orbit", nees(&self.orbit_nees)),
            ("steps", self.steps.to_string()),
            ("wall time", format!("{:.1} s", self.wall_s)),
        ];
        writeln!(
            f,
            "{}: scenario {}, seed {}, {:.1} s, statistics after {} s, {}",
            self.command, self.scenario, self.seed, self.duration_s, self.convergence_s, self.mode
        )?;
        let extra = self
            .extra
            .iter()
            .map(|(label, text)| (*label, text.clone()));
        for (label, text) in rows.into_iter().chain(extra) {
            writeln!(f, "{label:<LABEL$}{text}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_is_a_few_labelled_lines() {
        let mut nees = MeanStat::new(3);
        nees.push(2.5);
        let summary = HumanSummary {
            command: "aods sim",
            scenario: "seam".to_owned(),
            seed: 7,
            duration_s: 100.0,
            convergence_s: 0.0,
            mode: "sensors sun".to_owned(),
            attitude_error_deg: ErrorStats {
                count: 2,
                rms: Some(0.012_34),
                p95: Some(0.02),
                max: Some(0.03),
            },
            position_error_m: ErrorStats::default(),
            gps_duty: 0.125,
            attitude_nees: nees,
            orbit_nees: MeanStat::new(6),
            steps: 101,
            wall_s: 1.25,
            extra: vec![("restarts", "0".to_owned())],
        };
        let text = summary.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 9, "{text}");
        assert_eq!(
            lines[0],
            "aods sim: scenario seam, seed 7, 100.0 s, statistics after 0 s, sensors sun"
        );
        assert_eq!(
            lines[1],
            "attitude error      rms 0.0123 p95 0.0200 max 0.0300 deg (2 samples)"
        );
        assert_eq!(lines[2], "position error      rms - max - m (0 samples)");
        assert_eq!(lines[3], "GPS duty            12.5 %");
        assert_eq!(lines[4], "mean NEES attitude  2.50 (3 dof, 1 sample)");
        assert_eq!(lines[5], "mean NEES orbit     - (6 dof, 0 samples)");
        assert_eq!(lines[8], "restarts            0");
    }
}
