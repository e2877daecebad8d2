//! The campaign's outputs: `report.md` (tables, requirement lines, figure links), one CSV per
//! study with every table number at full precision, `runs.csv` with every run, `consistency.csv`,
//! the SVG figures with the CSV of their curves, and `command.txt`.
//!
//! Pooling over the runs of a case: RMS is the root of the mean of the squared per-run RMS
//! values (the runs have equal lengths, so this is the RMS over all their samples), p95 is the
//! mean of the per-run 95th percentiles and max the largest per-run maximum.

use std::fmt::Write as _;
use std::path::Path;

use super::plots::{Curve, Figure, Line};
use super::trace::{FixResidual, SETTLING_LINES_DEG, Trace, TracePoint};
use super::{Kind, Outcome};
use anyhow::Context as _;
use engine::RunCounters;
use engine::stats::ErrorStats;

/// Requirement line of the thesis (docs/reference.md section 1): position known within 1 km.
const POSITION_REQUIREMENT_M: f64 = 1000.0;
/// The tighter orbit line of the scheduler study, m.
const POSITION_TIGHT_M: f64 = 100.0;
/// Attitude requirement, deg (the thesis's "10" with its degree sign lost).
const ATTITUDE_REQUIREMENT_DEG: f64 = 10.0;
/// Attitude stretch line, deg.
const ATTITUDE_STRETCH_DEG: f64 = 1.0;

/// One study's run settings, for the report header.
#[derive(Clone, Copy, Debug)]
pub struct StudySettings {
    /// Study name.
    pub name: &'static str,
    /// Runs per case.
    pub runs: usize,
    /// Run length, s.
    pub duration_s: f64,
    /// Statistics start at this time, s since the epoch.
    pub convergence_s: f64,
}

/// The campaign as a whole.
#[derive(Clone, Debug)]
pub struct Context {
    /// The command line.
    pub command: String,
    /// Scenario name.
    pub scenario: String,
    /// Seed of run 0.
    pub seed: u64,
    /// Worker threads.
    pub threads: usize,
    /// Wall-clock time of the runs, s.
    pub elapsed_s: f64,
    /// Per-study settings, in report order.
    pub settings: Vec<StudySettings>,
}

/// One finished run with its place in the campaign.
#[derive(Clone, Copy, Debug)]
pub struct Run<'a> {
    /// Study name.
    pub study: &'static str,
    /// Study kind.
    pub kind: Kind,
    /// Study title.
    pub title: &'static str,
    /// Case label.
    pub case: &'a str,
    /// Run index within the case.
    pub run: usize,
    /// Noise seed.
    pub seed: u64,
    /// What the run gave.
    pub outcome: &'a Outcome,
}

/// The numbers every run has, whatever its kind.
struct Metrics<'a> {
    attitude: &'a ErrorStats,
    position: &'a ErrorStats,
    velocity: &'a ErrorStats,
    attitude_nees: Option<f64>,
    orbit_nees: Option<f64>,
    orbit_nis: Option<f64>,
    /// Mean NIS of the sun, magnetometer, frame and boom star-tracker updates (summary runs
    /// only).
    attitude_nis: [Option<f64>; 4],
    gps_duty: f64,
    counters: &'a RunCounters,
}

fn metrics(outcome: &Outcome) -> Option<Metrics<'_>> {
    match outcome {
        Outcome::Summary(s) => Some(Metrics {
            attitude: &s.attitude_error_deg,
            position: &s.position_error_m,
            velocity: &s.velocity_error_m_s,
            attitude_nees: s.attitude_nees.mean,
            orbit_nees: s.orbit_nees.mean,
            orbit_nis: s.orbit_nis.mean,
            attitude_nis: [
                s.attitude_nis.sun.mean,
                s.attitude_nis.mag.mean,
                s.attitude_nis.star_tracker_frame.mean,
                s.attitude_nis.star_tracker_boom.mean,
            ],
            gps_duty: s.gps_duty,
            counters: &s.counters,
        }),
        Outcome::Trace(t) => Some(Metrics {
            attitude: &t.attitude_error_deg,
            position: &t.position_error_m,
            velocity: &t.velocity_error_m_s,
            attitude_nees: t.attitude_nees.mean,
            orbit_nees: t.orbit_nees.mean,
            orbit_nis: t.orbit_nis.mean,
            attitude_nis: [None; 4],
            gps_duty: t.gps_duty,
            counters: &t.counters,
        }),
        Outcome::Failed(_) => None,
    }
}

/// Statistics of a case pooled over its runs (see the module documentation).
#[derive(Clone, Copy, Debug)]
struct Pooled {
    rms: f64,
    p95: f64,
    max: f64,
}

fn pool<'a>(stats: impl Iterator<Item = &'a ErrorStats>) -> Pooled {
    let (mut sum_sq, mut sum_p95, mut max, mut n) = (0.0, 0.0, 0.0f64, 0usize);
    for s in stats {
        if let (Some(rms), Some(p95), Some(m)) = (s.rms, s.p95, s.max) {
            sum_sq += rms * rms;
            sum_p95 += p95;
            max = max.max(m);
            n += 1;
        }
    }
    if n == 0 {
        return Pooled {
            rms: f64::NAN,
            p95: f64::NAN,
            max: f64::NAN,
        };
    }
    Pooled {
        rms: (sum_sq / n as f64).sqrt(),
        p95: sum_p95 / n as f64,
        max,
    }
}

/// Mean of the present values (`NaN` if none).
fn mean(values: impl Iterator<Item = Option<f64>>) -> f64 {
    let (sum, n) = values
        .flatten()
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// The cases of a study in job order, each with its runs.
fn cases<'a, 'r>(runs: &'r [Run<'a>], study: &str) -> Vec<(&'a str, Vec<&'r Run<'a>>)> {
    let mut out: Vec<(&'a str, Vec<&'r Run<'a>>)> = Vec::new();
    for run in runs.iter().filter(|r| r.study == study) {
        match out.last_mut() {
            Some((case, members)) if *case == run.case => members.push(run),
            _ => out.push((run.case, vec![run])),
        }
    }
    out
}

fn summaries<'a>(members: &[&'a Run<'_>]) -> Vec<&'a engine::Summary> {
    members
        .iter()
        .filter_map(|r| match r.outcome {
            Outcome::Summary(s) => Some(s.as_ref()),
            Outcome::Trace(_) | Outcome::Failed(_) => None,
        })
        .collect()
}

fn traces<'a>(members: &[&'a Run<'_>]) -> Vec<&'a Trace> {
    members
        .iter()
        .filter_map(|r| match r.outcome {
            Outcome::Trace(t) => Some(t.as_ref()),
            Outcome::Summary(_) | Outcome::Failed(_) => None,
        })
        .collect()
}

fn yes_no(ok: bool) -> &'static str {
    if ok { "yes" } else { "no" }
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| path.display().to_string())
}

/// The two-sided 95 % band of a mean of `runs` independent chi-square(`dof`) samples
/// (docs/reference.md section 8), as text.
fn band(dof: usize, runs: usize) -> Option<(f64, f64)> {
    ukf::nees_band(dof, runs, 0.95).ok()
}

fn band_text(dof: usize, runs: usize) -> String {
    band(dof, runs).map_or_else(|| "-".to_owned(), |(lo, hi)| format!("[{lo:.2}, {hi:.2}]"))
}

/// CSV text of a case label (quoted).
fn quoted(label: &str) -> String {
    format!("\"{}\"", label.replace('"', "\"\""))
}

/// Ensemble RMS over the runs at each traced time (points are aligned: same interval and
/// length within a case); `NaN` where no run has a value.
fn ensemble_rms(traces: &[&Trace], value: fn(&TracePoint) -> f64) -> Vec<(f64, f64)> {
    let len = traces.iter().map(|t| t.points.len()).min().unwrap_or(0);
    (0..len)
        .map(|i| {
            let (sum_sq, n) = traces
                .iter()
                .map(|t| value(&t.points[i]))
                .filter(|v| v.is_finite())
                .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
            let t_s = traces[0].points[i].t_s;
            (
                t_s,
                if n == 0 {
                    f64::NAN
                } else {
                    (sum_sq / n as f64).sqrt()
                },
            )
        })
        .collect()
}

/// Writes a figure as `NAME.svg` and its curves as `NAME.csv` (`curve,x,y`), and links it in
/// the report.
fn figure(out: &Path, name: &str, fig: &Figure, report: &mut String) -> anyhow::Result<()> {
    fig.write_svg(&out.join(format!("{name}.svg")))?;
    let mut csv = String::from("curve,x,y\n");
    for curve in &fig.curves {
        for (x, y) in &curve.points {
            let _ = writeln!(csv, "{},{x},{y}", quoted(&curve.label));
        }
    }
    write_file(&out.join(format!("{name}.csv")), &csv)?;
    let _ = writeln!(
        report,
        "![{}]({name}.svg)\n\n(curve data: `{name}.csv`)\n",
        fig.title
    );
    Ok(())
}

fn attitude_lines() -> Vec<Line> {
    vec![
        Line {
            label: format!("requirement {ATTITUDE_REQUIREMENT_DEG} deg"),
            y: ATTITUDE_REQUIREMENT_DEG,
        },
        Line {
            label: format!("stretch {ATTITUDE_STRETCH_DEG} deg"),
            y: ATTITUDE_STRETCH_DEG,
        },
    ]
}

fn position_line() -> Line {
    Line {
        label: "requirement 1 km".to_owned(),
        y: POSITION_REQUIREMENT_M,
    }
}

fn attitude_summary_section(
    study: &str,
    runs: &[Run<'_>],
    report: &mut String,
    csv: &mut String,
) -> Vec<(String, Pooled)> {
    let _ = writeln!(
        report,
        "Attitude error after the convergence time, pooled over the runs.\n\n\
         | case | failed | runs initialised | runs with RMS < 1 deg | RMS deg | p95 deg | \
         max deg | sunlit RMS deg | eclipse RMS deg | updates gated | RMS < 10 deg | \
         RMS < 1 deg | max < 1 deg |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(
        csv,
        "case,runs,runs_failed,runs_initialised,runs_rms_below_1deg,rms_deg,p95_deg,max_deg,\
         sunlit_rms_deg,\
         sunlit_p95_deg,\
         sunlit_max_deg,eclipse_rms_deg,eclipse_p95_deg,eclipse_max_deg,updates_gated_fraction,\
         rms_below_10deg,rms_below_1deg,max_below_1deg"
    );
    let mut pooled_cases = Vec::new();
    for (case, members) in cases(runs, study) {
        let s = summaries(&members);
        let failed = members.len() - s.len();
        let all = pool(s.iter().map(|s| &s.attitude_error_deg));
        let sunlit = pool(s.iter().map(|s| &s.attitude_error_sunlit_deg));
        let eclipse = pool(s.iter().map(|s| &s.attitude_error_eclipse_deg));
        let initialised = s
            .iter()
            .filter(|s| s.attitude_initialised_s.is_some())
            .count();
        let fine_runs = s
            .iter()
            .filter(|s| {
                s.attitude_error_deg
                    .rms
                    .is_some_and(|rms| rms < ATTITUDE_STRETCH_DEG)
            })
            .count();
        let gated = mean(s.iter().map(|s| {
            let c = &s.counters;
            let total = c.attitude_updates_accepted + c.attitude_updates_gated;
            (total > 0).then(|| c.attitude_updates_gated as f64 / total as f64)
        }));
        let lines = [
            all.rms < ATTITUDE_REQUIREMENT_DEG,
            all.rms < ATTITUDE_STRETCH_DEG,
            all.max < ATTITUDE_STRETCH_DEG,
        ];
        let _ = writeln!(
            report,
            "| {case} | {failed} | {initialised}/{} | {fine_runs}/{} | {:.4} | {:.4} | {:.4} | \
             {:.4} | {:.4} | {gated:.3} | {} | {} | {} |",
            s.len(),
            s.len(),
            all.rms,
            all.p95,
            all.max,
            sunlit.rms,
            eclipse.rms,
            yes_no(lines[0]),
            yes_no(lines[1]),
            yes_no(lines[2]),
        );
        let _ = writeln!(
            csv,
            "{},{},{failed},{initialised},{fine_runs},{},{},{},{},{},{},{},{},{},{gated},{},{},{}",
            quoted(case),
            s.len(),
            all.rms,
            all.p95,
            all.max,
            sunlit.rms,
            sunlit.p95,
            sunlit.max,
            eclipse.rms,
            eclipse.p95,
            eclipse.max,
            lines[0],
            lines[1],
            lines[2],
        );
        pooled_cases.push((case.to_owned(), all));
    }
    let started_off = pooled_cases
        .iter()
        .any(|(case, _)| case.ends_with(" deg off)"));
    let start_note = if started_off {
        " except the magnetometer alone, which cannot (one vector does not fix an attitude): \
         it starts from the true attitude rotated by the angle named, with zero rate"
    } else {
        ""
    };
    let _ = writeln!(
        report,
        "\nRequirement: attitude knowledge within {ATTITUDE_REQUIREMENT_DEG} deg (stretch line \
         {ATTITUDE_STRETCH_DEG} deg). Every case starts from its first measurements\
         {start_note}; `runs.csv` has each run. A filter that never initialised shows NaN and \
         fails every line. Sunlit: lit fraction >= 0.99; eclipse: <= 0.01 (penumbra in \
         neither).\n"
    );
    pooled_cases
}

/// Orbit table rows of a summary study; returns (case, duty, pooled position) per case.
fn orbit_summary_section(
    study: &str,
    runs: &[Run<'_>],
    report: &mut String,
    csv: &mut String,
) -> Vec<(String, f64, Pooled)> {
    let _ = writeln!(
        report,
        "Position error including convergence (statistics from the first fix), pooled over the \
         runs. Fixed-interval cases power the receiver for a window of at most {} s (time to \
         first fix, then fixes) at each interval, so the 1-min case is always on. Duty: \
         fraction of the time the receiver is powered. Fixes: per run, mean over the runs; a \
         gated fix failed the filter's NIS gate.\n\n\
         | case | failed | duty | position RMS m | p95 m | max m | velocity RMS m/s | fixes used | \
         fixes gated | max < 1 km | max < 100 m |\n\
         |---|---|---|---|---|---|---|---|---|---|---|",
        super::MAX_WINDOW_S
    );
    let _ = writeln!(
        csv,
        "case,runs,runs_failed,duty,position_rms_m,position_p95_m,position_max_m,velocity_rms_m_s,\
         velocity_p95_m_s,velocity_max_m_s,fixes_used,fixes_gated,max_below_1km,max_below_100m"
    );
    let mut out = Vec::new();
    for (case, members) in cases(runs, study) {
        let s = summaries(&members);
        let failed = members.len() - s.len();
        let position = pool(s.iter().map(|s| &s.position_error_m));
        let velocity = pool(s.iter().map(|s| &s.velocity_error_m_s));
        let duty = mean(s.iter().map(|s| Some(s.gps_duty)));
        let used = mean(s.iter().map(|s| Some(s.counters.gps_fixes_used as f64)));
        let gated = mean(s.iter().map(|s| Some(s.counters.gps_fixes_gated as f64)));
        let ok = [
            position.max < POSITION_REQUIREMENT_M,
            position.max < POSITION_TIGHT_M,
        ];
        let _ = writeln!(
            report,
            "| {case} | {failed} | {duty:.3} | {:.1} | {:.1} | {:.1} | {:.3} | {used:.0} | \
             {gated:.0} | {} \
             | {} |",
            position.rms,
            position.p95,
            position.max,
            velocity.rms,
            yes_no(ok[0]),
            yes_no(ok[1]),
        );
        let _ = writeln!(
            csv,
            "{},{},{failed},{duty},{},{},{},{},{},{},{used},{gated},{},{}",
            quoted(case),
            s.len(),
            position.rms,
            position.p95,
            position.max,
            velocity.rms,
            velocity.p95,
            velocity.max,
            ok[0],
            ok[1],
        );
        out.push((case.to_owned(), duty, position));
    }
    let _ = writeln!(
        report,
        "\nRequirement: position known to within {POSITION_REQUIREMENT_M} m.\n"
    );
    out
}

fn settled_text(members: &[&Trace], line: usize) -> (String, f64, usize) {
    let times: Vec<f64> = members
        .iter()
        .filter_map(|t| t.attitude_settled_s[line])
        .collect();
    let settled = times.len();
    let worst = times.iter().copied().fold(f64::NAN, f64::max);
    let text = if settled == 0 {
        format!("never (0/{})", members.len())
    } else {
        format!("{worst:.0} s ({settled}/{})", members.len())
    };
    (text, worst, settled)
}

fn attitude_trace_section(
    study: &str,
    runs: &[Run<'_>],
    out: &Path,
    report: &mut String,
    csv: &mut String,
) -> anyhow::Result<()> {
    let _ = writeln!(
        report,
        "Cases in deg: the filter starts from the true attitude rotated by that angle about \
         the body axis (1, 1, 1), with zero rate and bias and an attitude sigma equal to the \
         error; the scenario's own initial rate; all sensors, or (\"sun+mag\") the sun sensors \
         and the magnetometer alone. Cases in deg/s: the filter starts from its \
         first measurements with zero body rate, so the initial rate is the initial rate error. \
         Either way the filter starts at the first orbit output (after the first GPS fix), \
         and times count from the epoch. Settled: the latest time, over the runs, from which the attitude error stays below the \
         line to the end of the run (runs that settle / runs). Re-initialised: the attitude \
         filter's re-initialisations during the runs (after repeated gating of the vector \
         sensors or a failed prediction; runs with any / runs). Error statistics after the \
         convergence time.\n\n\
         | case | runs | failed | settled < 10 deg | settled < 1 deg | re-initialised | \
         RMS deg | p95 deg | max deg |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(
        csv,
        "case,runs,runs_failed,settled_10deg_worst_s,settled_10deg_runs,settled_1deg_worst_s,\
         settled_1deg_runs,reinitialisations,runs_reinitialised,rms_deg,p95_deg,max_deg"
    );
    let mut curves = Vec::new();
    for (case, members) in cases(runs, study) {
        let t = traces(&members);
        let failed = members.len() - t.len();
        let stats = pool(t.iter().map(|t| &t.attitude_error_deg));
        let coarse = settled_text(&t, 0);
        let fine = settled_text(&t, 1);
        let reinitialisations: u64 = t
            .iter()
            .map(|t| t.counters.attitude_reinitialisations)
            .sum();
        let reinitialised = t
            .iter()
            .filter(|t| t.counters.attitude_reinitialisations > 0)
            .count();
        let _ = writeln!(
            report,
            "| {case} | {} | {failed} | {} | {} | {reinitialisations} ({reinitialised}/{}) | \
             {:.4} | {:.4} | {:.4} |",
            t.len(),
            coarse.0,
            fine.0,
            t.len(),
            stats.rms,
            stats.p95,
            stats.max
        );
        let _ = writeln!(
            csv,
            "{},{},{failed},{},{},{},{},{reinitialisations},{reinitialised},{},{},{}",
            quoted(case),
            t.len(),
            coarse.1,
            coarse.2,
            fine.1,
            fine.2,
            stats.rms,
            stats.p95,
            stats.max
        );
        let points = ensemble_rms(&t, |p| p.attitude_error_deg)
            .into_iter()
            .map(|(t_s, e)| (t_s / 60.0, e))
            .collect();
        curves.push(Curve {
            label: case.to_owned(),
            points,
        });
    }
    let _ = writeln!(
        report,
        "\nSettling lines: {} deg (requirement) and {} deg (stretch).\n",
        SETTLING_LINES_DEG[0], SETTLING_LINES_DEG[1]
    );
    figure(
        out,
        &format!("fig_{}", study.replace('-', "_")),
        &Figure {
            title:
                "Attitude error from initial attitude and rate errors (ensemble RMS over the runs)"
                    .into(),
            x_label: "time since the epoch, min".into(),
            y_label: "attitude error, deg".into(),
            curves,
            lines: attitude_lines(),
        },
        report,
    )
}

/// GPS residuals of a case, pooled over the used fixes of all its runs.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Residuals {
    /// Fixes pooled.
    fixes: usize,
    /// RMS of the pre-fit residual's GCRF components, m: `sqrt(sum |nu|^2 / (3 N))`.
    pre_fit_rms_per_axis_m: f64,
    /// Largest pre-fit residual magnitude, m.
    pre_fit_max_m: f64,
    /// RMS of the post-fit error magnitude, m.
    post_fit_rms_m: f64,
}

fn residuals(traces: &[&Trace]) -> Residuals {
    let fixes: Vec<&FixResidual> = traces.iter().flat_map(|t| &t.fixes).collect();
    let n = fixes.len();
    let magnitude = |f: &FixResidual| f.innovation_m.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mean_square = |sum: f64, count: usize| {
        if count == 0 {
            f64::NAN
        } else {
            sum / count as f64
        }
    };
    Residuals {
        fixes: n,
        pre_fit_rms_per_axis_m: mean_square(
            fixes.iter().map(|f| magnitude(f).powi(2)).sum(),
            3 * n,
        )
        .sqrt(),
        pre_fit_max_m: fixes.iter().map(|f| magnitude(f)).fold(f64::NAN, f64::max),
        post_fit_rms_m: mean_square(fixes.iter().map(|f| f.post_fit_error_m.powi(2)).sum(), n)
            .sqrt(),
    }
}

fn orbit_trace_section(
    study: &str,
    runs: &[Run<'_>],
    out: &Path,
    report: &mut String,
    csv: &mut String,
) -> anyhow::Result<()> {
    let _ = writeln!(
        report,
        "Errors including convergence (from the first fix), pooled over the runs; the figures \
         show the ensemble RMS over the runs at each minute with the filter's 3D 1-sigma (root \
         of the covariance trace) of run 0. GPS residuals, over the fixes the filter used \
         (one per window, the first fix only initialises it): pre-fit, the fix position minus \
         the filter's position predicted to the fix time (GCRF; its RMS per axis is about \
         the root of the GPS noise variance plus the predicted position variance per axis), \
         and post-fit, the error of the updated estimate against the truth (3D).\n\n\
         | case | runs | failed | duty | position RMS m | p95 m | max m | velocity RMS m/s | \
         p95 m/s | max m/s | max < 1 km | fixes | pre-fit RMS per axis m | pre-fit max m | \
         post-fit RMS m |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(
        csv,
        "case,runs,runs_failed,duty,position_rms_m,position_p95_m,position_max_m,velocity_rms_m_s,\
         velocity_p95_m_s,velocity_max_m_s,max_below_1km,fixes,pre_fit_rms_per_axis_m,\
         pre_fit_max_m,post_fit_rms_m"
    );
    let hours = |points: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        points.into_iter().map(|(t, v)| (t / 3600.0, v)).collect()
    };
    let (mut position_curves, mut velocity_curves) = (Vec::new(), Vec::new());
    let mut residual_curves = Vec::new();
    for (case, members) in cases(runs, study) {
        let t = traces(&members);
        let r = residuals(&t);
        let failed = members.len() - t.len();
        let position = pool(t.iter().map(|t| &t.position_error_m));
        let velocity = pool(t.iter().map(|t| &t.velocity_error_m_s));
        let duty = mean(t.iter().map(|t| Some(t.gps_duty)));
        let ok = position.max < POSITION_REQUIREMENT_M;
        let _ = writeln!(
            report,
            "| {case} | {} | {failed} | {duty:.3} | {:.1} | {:.1} | {:.1} | {:.4} | {:.4} | \
             {:.4} | {} | {} | {:.1} | {:.1} | {:.1} |",
            t.len(),
            position.rms,
            position.p95,
            position.max,
            velocity.rms,
            velocity.p95,
            velocity.max,
            yes_no(ok),
            r.fixes,
            r.pre_fit_rms_per_axis_m,
            r.pre_fit_max_m,
            r.post_fit_rms_m,
        );
        let _ = writeln!(
            csv,
            "{},{},{failed},{duty},{},{},{},{},{},{},{ok},{},{},{},{}",
            quoted(case),
            t.len(),
            position.rms,
            position.p95,
            position.max,
            velocity.rms,
            velocity.p95,
            velocity.max,
            r.fixes,
            r.pre_fit_rms_per_axis_m,
            r.pre_fit_max_m,
            r.post_fit_rms_m,
        );
        position_curves.push(Curve {
            label: format!("{case}: error"),
            points: hours(ensemble_rms(&t, |p| p.position_error_m)),
        });
        velocity_curves.push(Curve {
            label: format!("{case}: error"),
            points: hours(ensemble_rms(&t, |p| p.velocity_error_m_s)),
        });
        if let Some(first) = t.first() {
            let fix_curve = |f: fn(&FixResidual) -> f64| {
                first.fixes.iter().map(|x| (x.t_s / 3600.0, f(x))).collect()
            };
            residual_curves.push(Curve {
                label: format!("{case}: pre-fit |residual|"),
                points: fix_curve(|x| x.innovation_m.iter().map(|v| v * v).sum::<f64>().sqrt()),
            });
            residual_curves.push(Curve {
                label: format!("{case}: post-fit error"),
                points: fix_curve(|x| x.post_fit_error_m),
            });
            let sigma = |f: fn(&TracePoint) -> f64| {
                hours(first.points.iter().map(|p| (p.t_s, f(p))).collect())
            };
            position_curves.push(Curve {
                label: format!("{case}: 1-sigma"),
                points: sigma(|p| p.position_sigma_m),
            });
            velocity_curves.push(Curve {
                label: format!("{case}: 1-sigma"),
                points: sigma(|p| p.velocity_sigma_m_s),
            });
        }
    }
    let _ = writeln!(
        report,
        "\nRequirement: position known to within {POSITION_REQUIREMENT_M} m.\n"
    );
    let name = study.replace('-', "_");
    figure(
        out,
        &format!("fig_{name}_position"),
        &Figure {
            title: "Position error (ensemble RMS) and 3D 1-sigma".into(),
            x_label: "time since the epoch, h".into(),
            y_label: "position error, m".into(),
            curves: position_curves,
            lines: vec![position_line()],
        },
        report,
    )?;
    figure(
        out,
        &format!("fig_{name}_velocity"),
        &Figure {
            title: "Velocity error (ensemble RMS) and 3D 1-sigma".into(),
            x_label: "time since the epoch, h".into(),
            y_label: "velocity error, m/s".into(),
            curves: velocity_curves,
            lines: Vec::new(),
        },
        report,
    )?;
    figure(
        out,
        &format!("fig_{name}_residuals"),
        &Figure {
            title: "GPS residuals at the used fixes, run 0: pre-fit |fix - predicted| and \
                    post-fit error"
                .into(),
            x_label: "time since the epoch, h".into(),
            y_label: "position residual / error, m".into(),
            curves: residual_curves,
            lines: Vec::new(),
        },
        report,
    )
}

/// The Table 5.2 figure: pooled RMS and max against the GPS interval, per filter model.
fn gps_duty_figure(
    rows: &[(String, f64, Pooled)],
    out: &Path,
    report: &mut String,
) -> anyhow::Result<()> {
    let _ = writeln!(
        report,
        "The J2-only filter runs with its own process noise, q = {:e} m^2/s^3 (white \
         acceleration PSD from the geopotential beyond J2 it does not model, \
         `campaign.rs` `J2_Q_ACCEL_M2_S3`); the EGM96 18x18 filter with the scenario's.\n",
        super::J2_Q_ACCEL_M2_S3
    );
    let mut curves = Vec::new();
    for model in super::GRAVITY_CASES.map(|m| m.label) {
        let of_model: Vec<(f64, Pooled)> = rows
            .iter()
            .filter_map(|(case, _, p)| {
                let (m, interval) = case.split_once(" @ ")?;
                let minutes = interval.strip_suffix(" min")?.parse::<f64>().ok()?;
                (m == model).then_some((minutes, *p))
            })
            .collect();
        curves.push(Curve {
            label: format!("{model}: max"),
            points: of_model.iter().map(|(m, p)| (*m, p.max)).collect(),
        });
        curves.push(Curve {
            label: format!("{model}: RMS"),
            points: of_model.iter().map(|(m, p)| (*m, p.rms)).collect(),
        });
    }
    figure(
        out,
        "fig_gps_duty",
        &Figure {
            title: "Position error against the GPS interval (Table 5.2)".into(),
            x_label: "interval between GPS windows, min".into(),
            y_label: "position error, m".into(),
            curves,
            lines: vec![position_line()],
        },
        report,
    )
}

/// The scheduler's least duty cycles and its figure (max error against duty).
fn scheduler_summary(
    rows: &[(String, f64, Pooled)],
    out: &Path,
    report: &mut String,
) -> anyhow::Result<()> {
    for (line_m, name) in [
        (POSITION_REQUIREMENT_M, "1 km"),
        (POSITION_TIGHT_M, "100 m"),
    ] {
        let best = rows
            .iter()
            .filter(|(_, _, p)| p.max < line_m)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let _ = match best {
            Some((case, duty, p)) => writeln!(
                report,
                "- Least duty cycle keeping the position error under {name}: **{:.1} %** \
                 ({case}, max {:.1} m).",
                duty * 100.0,
                p.max
            ),
            None => writeln!(
                report,
                "- No threshold of the sweep kept the position error under {name}."
            ),
        };
    }
    let _ = writeln!(report);
    let mut points: Vec<(f64, f64)> = rows.iter().map(|(_, d, p)| (d * 100.0, p.max)).collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    figure(
        out,
        "fig_gps_scheduler",
        &Figure {
            title: "Covariance-driven GPS scheduler: largest position error against duty".into(),
            x_label: "GPS duty cycle, %".into(),
            y_label: "largest position error, m".into(),
            curves: vec![Curve {
                label: "threshold sweep".into(),
                points,
            }],
            lines: vec![
                position_line(),
                Line {
                    label: "100 m".into(),
                    y: POSITION_TIGHT_M,
                },
            ],
        },
        report,
    )
}

fn st_rate_figure(
    rows: &[(String, Pooled)],
    out: &Path,
    report: &mut String,
) -> anyhow::Result<()> {
    let periods = super::ST_PERIODS_S;
    let curve = |label: &str, f: fn(&Pooled) -> f64| Curve {
        label: label.to_owned(),
        points: periods
            .iter()
            .zip(rows)
            .map(|(period, (_, p))| (*period, f(p)))
            .collect(),
    };
    figure(
        out,
        "fig_st_rate",
        &Figure {
            title: "Attitude error against the frame star-tracker sample period".into(),
            x_label: "star-tracker sample period, s".into(),
            y_label: "attitude error, deg".into(),
            curves: vec![
                curve("RMS", |p| p.rms),
                curve("p95", |p| p.p95),
                curve("max", |p| p.max),
            ],
            lines: attitude_lines(),
        },
        report,
    )
}

/// Section 7: mean NEES and NIS of every case against the band of its run count.
fn consistency_section(runs: &[Run<'_>], studies: &[&'static str], report: &mut String) -> String {
    let _ = writeln!(
        report,
        "## Consistency: mean NEES and NIS against the 95 % chi-square band\n\n\
         Each run contributes its time mean over the statistics window (attitude NEES: 3 dof \
         at every step with an estimate; orbit NEES: 6 dof at the orbit outputs; orbit NIS: \
         6 dof at the used fixes; attitude NIS at the accepted sun, magnetometer and each \
         star tracker's updates, summary studies only: 3 dof, but 2 for the sun, a unit \
         vector whose error lies across it while its model noise is 3-D); the table gives the \
         mean over the \
         runs and the two-sided 95 % band of a mean of N independent chi-square samples, \
         N = runs (docs/reference.md section 8). The samples of a run are correlated in time, so \
         N = runs is the honest sample count and the band is wide; a mean far outside it is \
         an inconsistent filter all the same. `inside` judges the value against its band.\n\n\
         | study | case | runs | attitude NEES | NIS sun / mag / st1 / st2 | band (2) | \
         band (3) | orbit NEES | orbit NIS | band (6) | inside (att NEES / orbit NEES / \
         orbit NIS) | NIS inside (sun / mag / st1 / st2) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut csv = String::from(
        "study,case,runs,attitude_nees,nis_sun,nis_mag,nis_star_tracker_frame,\
         nis_star_tracker_boom,attitude_band_lo,attitude_band_hi,orbit_nees,orbit_nis,\
         orbit_band_lo,orbit_band_hi,attitude_inside,orbit_nees_inside,orbit_nis_inside,\
         nis_sun_inside,nis_mag_inside,nis_star_tracker_frame_inside,\
         nis_star_tracker_boom_inside\n",
    );
    for study in studies {
        for (case, members) in cases(runs, study) {
            let m: Vec<Metrics<'_>> = members.iter().filter_map(|r| metrics(r.outcome)).collect();
            let n = m.len();
            let att = mean(m.iter().map(|m| m.attitude_nees));
            let nees = mean(m.iter().map(|m| m.orbit_nees));
            let nis = mean(m.iter().map(|m| m.orbit_nis));
            let attitude_nis = [0, 1, 2, 3].map(|i| mean(m.iter().map(|m| m.attitude_nis[i])));
            let [nis_sun, nis_mag, nis_st1, nis_st2] = attitude_nis;
            let (b2, b3, b6) = (band(2, n), band(3, n), band(6, n));
            let inside = |v: f64, b: Option<(f64, f64)>| match b {
                Some((lo, hi)) if v.is_finite() => {
                    if (lo..=hi).contains(&v) {
                        "yes"
                    } else {
                        "no"
                    }
                }
                _ => "-",
            };
            let flags = [inside(att, b3), inside(nees, b6), inside(nis, b6)];
            let nis_flags = [
                inside(nis_sun, b2),
                inside(nis_mag, b3),
                inside(nis_st1, b3),
                inside(nis_st2, b3),
            ];
            let _ = writeln!(
                report,
                "| {study} | {case} | {n} | {att:.2} | {nis_sun:.2} / {nis_mag:.2} / \
                 {nis_st1:.2} / {nis_st2:.2} | {} | {} | {nees:.2} | {nis:.2} | {} | {} | {} |",
                band_text(2, n),
                band_text(3, n),
                band_text(6, n),
                flags.join(" / "),
                nis_flags.join(" / ")
            );
            let (lo3, hi3) = b3.unwrap_or((f64::NAN, f64::NAN));
            let (lo6, hi6) = b6.unwrap_or((f64::NAN, f64::NAN));
            let _ = writeln!(
                csv,
                "{study},{},{n},{att},{nis_sun},{nis_mag},{nis_st1},{nis_st2},{lo3},{hi3},{nees},\
                 {nis},{lo6},{hi6},{},{},{},{}",
                quoted(case),
                flags[0],
                flags[1],
                flags[2],
                nis_flags.join(",")
            );
        }
    }
    let _ = writeln!(report);
    csv
}

/// The runs that stopped on an error: a finding of the campaign, listed with the engine's
/// message (the tables pool the other runs and count these in their `failed` column).
fn failed_section(runs: &[Run<'_>], report: &mut String) {
    let failed: Vec<(&Run<'_>, &str)> = runs
        .iter()
        .filter_map(|r| match r.outcome {
            Outcome::Failed(e) => Some((r, e.as_str())),
            _ => None,
        })
        .collect();
    let _ = writeln!(report, "## Failed runs\n");
    if failed.is_empty() {
        let _ = writeln!(report, "None.\n");
        return;
    }
    let _ = writeln!(
        report,
        "| study | case | run | seed | error |\n|---|---|---|---|---|"
    );
    for (r, e) in failed {
        let _ = writeln!(
            report,
            "| {} | {} | {} | {} | {} |",
            r.study,
            r.case,
            r.run,
            r.seed,
            e.replace('|', "/")
        );
    }
    let _ = writeln!(report);
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "NaN".to_owned(), |v| v.to_string())
}

/// Every run's numbers.
fn runs_csv(runs: &[Run<'_>]) -> String {
    let mut csv = String::from(
        "study,case,run,seed,attitude_rms_deg,attitude_p95_deg,attitude_max_deg,\
         attitude_sunlit_rms_deg,attitude_eclipse_rms_deg,sun_vector_rms_deg,mag_bias_rms_nT,\
         position_rms_m,position_p95_m,position_max_m,velocity_rms_m_s,velocity_p95_m_s,\
         velocity_max_m_s,gps_duty,attitude_nees,orbit_nees,orbit_nis,gps_fixes_used,\
         gps_fixes_gated,attitude_reinitialisations,attitude_steps_refused,error\n",
    );
    for run in runs {
        let Some(m) = metrics(run.outcome) else {
            let message = match run.outcome {
                Outcome::Failed(e) => e.as_str(),
                _ => "",
            };
            // The 21 number columns between the seed and the error.
            let nan = ["NaN"; 21].join(",");
            let _ = writeln!(
                csv,
                "{},{},{},{},{nan},{}",
                run.study,
                quoted(run.case),
                run.run,
                run.seed,
                quoted(message)
            );
            continue;
        };
        let (sunlit, eclipse, sun_vector, mag_bias) = match run.outcome {
            Outcome::Summary(s) => (
                opt(s.attitude_error_sunlit_deg.rms),
                opt(s.attitude_error_eclipse_deg.rms),
                opt(s.sun_vector_error_deg.rms),
                opt(s.mag_bias_error_nt.rms),
            ),
            Outcome::Trace(_) | Outcome::Failed(_) => Default::default(),
        };
        let c = m.counters;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{sunlit},{eclipse},{sun_vector},{mag_bias},{},{},{},{},{},{},\
             {},{},{},{},{},{},{},{},",
            run.study,
            quoted(run.case),
            run.run,
            run.seed,
            opt(m.attitude.rms),
            opt(m.attitude.p95),
            opt(m.attitude.max),
            opt(m.position.rms),
            opt(m.position.p95),
            opt(m.position.max),
            opt(m.velocity.rms),
            opt(m.velocity.p95),
            opt(m.velocity.max),
            m.gps_duty,
            opt(m.attitude_nees),
            opt(m.orbit_nees),
            opt(m.orbit_nis),
            c.gps_fixes_used,
            c.gps_fixes_gated,
            c.attitude_reinitialisations,
            c.attitude_steps_refused,
        );
    }
    csv
}

/// Writes every output into `out`.
///
/// # Errors
/// A message naming the file that could not be written.
pub fn write_all(out: &Path, context: &Context, runs: &[Run<'_>]) -> anyhow::Result<()> {
    let seeds_max = runs.iter().map(|r| r.seed).max().unwrap_or(context.seed);
    let mut report = format!(
        "# AODS Monte Carlo campaign\n\nCommand: `{}`\n\nScenario `{}`; seeds {} to {seeds_max} \
         (run i of every case uses seed {} + i); {} runs in {:.0} s wall-clock on {} \
         threads.\n\n| study | runs per case | run length s | statistics from s |\n\
         |---|---|---|---|\n",
        context.command,
        context.scenario,
        context.seed,
        context.seed,
        runs.len(),
        context.elapsed_s,
        context.threads
    );
    for s in &context.settings {
        let _ = writeln!(
            report,
            "| {} | {} | {:.0} | {}{} |",
            s.name,
            s.runs,
            s.duration_s,
            s.convergence_s,
            if s.convergence_s >= s.duration_s {
                " (after the end: no statistics)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(report);
    let mut studies: Vec<&'static str> = Vec::new();
    for s in &context.settings {
        let Some(first) = runs.iter().find(|r| r.study == s.name) else {
            continue;
        };
        studies.push(s.name);
        let _ = writeln!(report, "## {}\n", first.title);
        let mut csv = String::new();
        match first.kind {
            Kind::AttitudeSummary => {
                let rows = attitude_summary_section(s.name, runs, &mut report, &mut csv);
                if s.name == "st-rate" {
                    st_rate_figure(&rows, out, &mut report)?;
                }
            }
            Kind::OrbitSummary => {
                let rows = orbit_summary_section(s.name, runs, &mut report, &mut csv);
                if s.name == "gps-scheduler" {
                    scheduler_summary(&rows, out, &mut report)?;
                } else {
                    gps_duty_figure(&rows, out, &mut report)?;
                }
            }
            Kind::AttitudeTrace => {
                attitude_trace_section(s.name, runs, out, &mut report, &mut csv)?;
            }
            Kind::OrbitTrace => orbit_trace_section(s.name, runs, out, &mut report, &mut csv)?,
        }
        write_file(&out.join(format!("{}.csv", s.name.replace('-', "_"))), &csv)?;
    }
    let consistency = consistency_section(runs, &studies, &mut report);
    failed_section(runs, &mut report);
    write_file(&out.join("consistency.csv"), &consistency)?;
    write_file(&out.join("runs.csv"), &runs_csv(runs))?;
    write_file(&out.join("command.txt"), &format!("{}\n", context.command))?;
    write_file(&out.join("report.md"), &report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(rms: f64, p95: f64, max: f64) -> ErrorStats {
        ErrorStats {
            count: 10,
            rms: Some(rms),
            p95: Some(p95),
            max: Some(max),
        }
    }

    #[test]
    fn pooling_over_runs_of_equal_length() {
        // Two runs with RMS 3 and 4 over equal sample counts: the RMS of all samples is
        // sqrt((9 + 16) / 2); a run without samples does not count.
        let runs = [
            stats(3.0, 5.0, 6.0),
            stats(4.0, 7.0, 9.0),
            ErrorStats::default(),
        ];
        let p = pool(runs.iter());
        assert_eq!(p.rms, 12.5f64.sqrt());
        assert_eq!((p.p95, p.max), (6.0, 9.0));
        assert!(pool([ErrorStats::default()].iter()).rms.is_nan());
    }

    #[test]
    fn residuals_pool_the_fixes_of_every_run() {
        let fix = |innovation_m: [f64; 3], post_fit_error_m: f64| FixResidual {
            t_s: 0.0,
            innovation_m,
            post_fit_error_m,
        };
        let trace = |fixes: Vec<FixResidual>| Trace {
            fixes,
            ..Trace::default()
        };
        // |(3, 4, 12)| = 13 and |(0, 0, 5)| = 5: per-axis RMS sqrt((169 + 25) / 6); post-fit
        // errors 1 and 7: RMS 5.
        let a = trace(vec![fix([3.0, 4.0, 12.0], 1.0)]);
        let b = trace(vec![fix([0.0, 0.0, -5.0], 7.0)]);
        let r = residuals(&[&a, &b]);
        assert_eq!(r.fixes, 2);
        assert_eq!(r.pre_fit_rms_per_axis_m, (194.0f64 / 6.0).sqrt());
        assert_eq!((r.pre_fit_max_m, r.post_fit_rms_m), (13.0, 5.0));
        let none = residuals(&[&trace(Vec::new())]);
        assert_eq!(none.fixes, 0);
        assert!(none.pre_fit_rms_per_axis_m.is_nan() && none.post_fit_rms_m.is_nan());
    }

    #[test]
    fn ensemble_rms_skips_missing_values() {
        let point = |t_s: f64, e: f64| TracePoint {
            t_s,
            attitude_error_deg: e,
            position_error_m: f64::NAN,
            position_sigma_m: f64::NAN,
            velocity_error_m_s: f64::NAN,
            velocity_sigma_m_s: f64::NAN,
        };
        let trace = |points: Vec<TracePoint>| Trace {
            points,
            ..Trace::default()
        };
        let a = trace(vec![
            point(0.0, f64::NAN),
            point(10.0, 3.0),
            point(20.0, 1.0),
        ]);
        let b = trace(vec![point(0.0, f64::NAN), point(10.0, 4.0)]);
        let curve = ensemble_rms(&[&a, &b], |p| p.attitude_error_deg);
        // Aligned to the shorter run; sqrt((9 + 16) / 2) at 10 s.
        assert_eq!(curve.len(), 2);
        assert!(curve[0].1.is_nan());
        assert_eq!(curve[1], (10.0, 12.5f64.sqrt()));
    }
}
