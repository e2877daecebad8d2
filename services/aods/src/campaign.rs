//! `aods campaign` (owner: helper "campaign", issue 6): Monte Carlo studies of the thesis's chapters 4-5 on the in-process engine,
//! parallel over runs (one engine per run, `std::thread`), written to `--out` as `report.md`,
//! CSV files of every number and the exact command with its seeds.
//!
//! Studies:
//! - `sensors` (thesis Table 5.1): attitude error for sun + magnetometer, magnetometer only,
//!   frame star tracker only, boom star tracker only, both star trackers, all sensors;
//! - `st-rate`: the frame star tracker at 1, 0.2, 0.1, 0.033 and 0.0167 Hz, with the sun
//!   sensors and the magnetometer;
//! - `gps-duty` (thesis Table 5.2): position error including convergence for the filter's
//!   geopotential J2-only and EGM96 18x18 (with Sun, Moon, drag, SRP), GPS windows every
//!   1, 5, 15, 30, 60 and 90 min;
//! - `gps-noise` (thesis Fig. 5.6): GPS position noise of 2, 10 and 50 m per axis.
//!
//! Not yet: the initial-state study (Fig. 5.1), the covariance-driven scheduler's least duty,
//! the one-day nominal orbit run, and plots.
//!
//! Run `i` of every case uses seed `seed + i` (common random numbers: the cases of a study see
//! the same noise draws, so their differences are the cases', not the draws'). Each run is
//! deterministic, and results are collected by job index, so a rerun with the same arguments
//! reproduces every number whatever the thread interleaving.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::engine::stats::ErrorStats;
use crate::engine::{self, RunSpec, SensorSet, Summary};

/// Arguments of `aods campaign`.
#[derive(Debug, clap::Args)]
pub struct CampaignArgs {
    /// Study to run: sensors, st-rate, gps-duty, gps-noise, or all.
    #[arg(long, default_value = "all")]
    pub study: String,
    /// Monte Carlo runs per case (default: 10 for attitude studies, 5 for orbit studies;
    /// --quick: 2 and 1).
    #[arg(long)]
    pub runs: Option<usize>,
    /// Seed of run 0 (run i uses seed + i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (created if missing).
    #[arg(long, default_value = "campaign-out")]
    pub out: PathBuf,
    /// Fewer runs and shorter runs (a smoke test, well under 2 minutes on 2 cores).
    #[arg(long)]
    pub quick: bool,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Compiled-in scenario name or a scenario TOML file.
    #[arg(long, default_value = "seam")]
    pub scenario: String,
}

/// Requirement lines of the thesis (section 1): position 1 km, attitude 10 deg (1 deg stretch).
const POSITION_REQUIREMENT_M: f64 = 1000.0;
/// Attitude requirement, deg.
const ATTITUDE_REQUIREMENT_DEG: f64 = 10.0;
/// Attitude stretch line, deg.
const ATTITUDE_STRETCH_DEG: f64 = 1.0;

/// The sensor combinations of Table 5.1.
const SENSOR_CASES: [&str; 6] = ["sun,mag", "mag", "st1", "st2", "st1,st2", "sun,mag,st1,st2"];
/// Filter force models of Table 5.2: label and force list.
const GRAVITY_CASES: [(&str, &str); 2] =
    [("J2", "j2"), ("EGM96 18x18", "egm96:18,sun,moon,drag,srp")];
/// GPS window intervals of Table 5.2, minutes.
const GPS_INTERVALS_MIN: [f64; 6] = [1.0, 5.0, 15.0, 30.0, 60.0, 90.0];
/// Longest receiver window (time to first fix plus fixes), s: the scenario's 90 s.
const MAX_WINDOW_S: f64 = 90.0;
/// Frame star-tracker sample periods of the sampling study, s (1, 0.2, 0.1, 0.033, 0.0167 Hz).
const ST_PERIODS_S: [f64; 5] = [1.0, 5.0, 10.0, 30.0, 60.0];
/// GPS position noise levels of the noise study (thesis Fig. 5.6), total 1-sigma per axis, m.
const GPS_NOISE_M: [f64; 3] = [2.0, 10.0, 50.0];
/// Every study, in report order.
const STUDIES: [&str; 4] = ["sensors", "st-rate", "gps-duty", "gps-noise"];

/// One run to do.
#[derive(Clone, Debug)]
struct Job {
    study: &'static str,
    case: String,
    run: usize,
    spec: RunSpec,
}

/// Study settings (quick or full).
#[derive(Clone, Copy, Debug)]
struct StudySettings {
    runs: usize,
    duration_orbits: f64,
    convergence_s: f64,
}

/// Attitude studies report attitude errors after convergence; orbit studies report position
/// errors including convergence (thesis Table 5.2).
fn is_attitude_study(study: &str) -> bool {
    matches!(study, "sensors" | "st-rate")
}

fn settings(study: &str, quick: bool, runs: Option<usize>) -> StudySettings {
    let (default_runs, duration_orbits, convergence_s) = match (is_attitude_study(study), quick) {
        (true, false) => (10, 3.0, 1800.0),
        (true, true) => (2, 1.0, 1800.0),
        (false, false) => (5, 6.0, 0.0),
        (false, true) => (1, 2.0, 0.0),
    };
    StudySettings {
        runs: runs.unwrap_or(default_runs),
        duration_orbits,
        convergence_s,
    }
}

/// One case of a study: its label, scenario and sensors.
struct Case {
    label: String,
    scenario: sim::Scenario,
    sensors: SensorSet,
}

/// The cases of each study.
fn study_cases(study: &str, base: &sim::Scenario) -> Result<Vec<Case>, String> {
    let with = |label: String, sensors: &str, edit: &dyn Fn(&mut sim::Scenario)| {
        let mut scenario = base.clone();
        edit(&mut scenario);
        SensorSet::parse(sensors).map(|sensors| Case {
            label,
            scenario,
            sensors,
        })
    };
    // The attitude sensors do not influence the orbit: orbit studies fly the magnetometer only.
    let orbit_sensors = "mag";
    let mut cases = Vec::new();
    match study {
        "sensors" => {
            for combination in SENSOR_CASES {
                cases.push(with(combination.to_owned(), combination, &|_| {})?);
            }
        }
        "st-rate" => {
            for period_s in ST_PERIODS_S {
                let label = format!("{:.4} Hz", 1.0 / period_s);
                cases.push(with(label, "sun,mag,st1", &|sc: &mut sim::Scenario| {
                    sc.sensors.star_tracker_frame.period_s = period_s;
                })?);
            }
        }
        "gps-duty" => {
            for (gravity, forces) in GRAVITY_CASES {
                for interval_min in GPS_INTERVALS_MIN {
                    let label = format!("{gravity} @ {interval_min} min");
                    cases.push(with(label, orbit_sensors, &|sc: &mut sim::Scenario| {
                        let period_s = interval_min * 60.0;
                        let window_s = MAX_WINDOW_S.min(period_s);
                        sc.filter.orbit.force_model = forces.to_owned();
                        sc.gps_policy.mode = sim::scenario::GpsPolicyMode::FixedInterval;
                        sc.gps_policy.period_s = period_s;
                        sc.gps_policy.on_duration_s = window_s;
                        sc.gps_policy.max_duty_cycle = window_s / period_s;
                    })?);
                }
            }
        }
        "gps-noise" => {
            for sigma_m in GPS_NOISE_M {
                let label = format!("{sigma_m} m");
                cases.push(with(label, orbit_sensors, &|sc: &mut sim::Scenario| {
                    // Half the variance white, half Gauss-Markov, as the default scenario; the
                    // filter is told the total per-axis sigma.
                    let part = sigma_m / std::f64::consts::SQRT_2;
                    sc.sensors.gps.position_white_sigma_m = part;
                    sc.sensors.gps.position_gm_sigma_m = part;
                    sc.filter.orbit.r_position_m = sigma_m;
                })?);
            }
        }
        other => return Err(format!("--study: unknown study {other:?}")),
    }
    Ok(cases)
}

fn study_jobs(
    study: &'static str,
    base: &sim::Scenario,
    s: StudySettings,
    seed: u64,
) -> Result<Vec<Job>, String> {
    let duration_s = s.duration_orbits * engine::orbital_period_s(base);
    let mut jobs = Vec::new();
    for case in study_cases(study, base)? {
        for run in 0..s.runs {
            let spec = RunSpec::new(
                case.scenario.clone(),
                Some(seed + run as u64),
                Some(duration_s),
                case.sensors,
                s.convergence_s,
            );
            jobs.push(Job {
                study,
                case: case.label.clone(),
                run,
                spec,
            });
        }
    }
    Ok(jobs)
}

/// Report heading of a study.
fn study_title(study: &str) -> &'static str {
    match study {
        "sensors" => "Sensor combinations (thesis Table 5.1)",
        "st-rate" => "Frame star-tracker sampling rate, with sun sensors and magnetometer",
        "gps-duty" => "GPS duty cycle and filter geopotential (thesis Table 5.2)",
        _ => "GPS noise (thesis Fig. 5.6): EGM96 18x18 filter, a GPS window every 15 min",
    }
}

/// Runs every job on `threads` workers; results in job order.
fn run_jobs(jobs: &[Job], threads: usize) -> Vec<Result<Summary, String>> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Summary, String>>>> = Mutex::new(vec![None; jobs.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| {
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(index) else { break };
                    let result = engine::run(job.spec.clone(), None, &mut |_| {});
                    if let Ok(mut slots) = results.lock() {
                        slots[index] = Some(result);
                    }
                    let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
                    eprint!("\raods campaign: {finished}/{} runs", jobs.len());
                }
            });
        }
    });
    eprintln!();
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .map(|slot| slot.unwrap_or_else(|| Err("worker did not finish".to_owned())))
        .collect()
}

/// Statistics of a case pooled over its runs: RMS pooled (root of the mean of the squared
/// per-run RMS values), p95 averaged, max the largest.
#[derive(Clone, Copy, Debug, Default)]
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

fn mean(values: impl Iterator<Item = Option<f64>>) -> f64 {
    let (sum, n) = values
        .flatten()
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// The cases of a study in job order, each with its runs' summaries.
fn cases<'a>(
    jobs: &'a [Job],
    results: &'a [Summary],
    study: &str,
) -> Vec<(&'a str, Vec<&'a Summary>)> {
    let mut out: Vec<(&str, Vec<&Summary>)> = Vec::new();
    for (job, summary) in jobs.iter().zip(results) {
        if job.study != study {
            continue;
        }
        match out.last_mut() {
            Some((case, runs)) if *case == job.case => runs.push(summary),
            _ => out.push((&job.case, vec![summary])),
        }
    }
    out
}

fn yes_no(ok: bool) -> &'static str {
    if ok { "yes" } else { "no" }
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn nees_band_text(dof: usize, runs: usize) -> String {
    match ukf::nees_band(dof, runs, 0.95) {
        Ok((lo, hi)) => format!("[{lo:.3}, {hi:.3}]"),
        Err(_) => "-".to_owned(),
    }
}

fn attitude_section(
    study: &str,
    title: &str,
    jobs: &[Job],
    results: &[Summary],
    report: &mut String,
    csv: &mut String,
) {
    let _ = writeln!(
        report,
        "## {title}\n\n\
         Attitude error after the convergence time, pooled over the runs (RMS: root mean square \
         of the per-run RMS; p95: mean of the per-run 95th percentiles; max: largest).\n\n\
         | case | runs initialised | RMS deg | p95 deg | max deg | sunlit RMS deg | \
         eclipse RMS deg | mean NEES (3 dof) | 95 % band | updates gated | < 10 deg | < 1 deg |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(
        csv,
        "case,runs,runs_initialised,rms_deg,p95_deg,max_deg,sunlit_rms_deg,eclipse_rms_deg,mean_nees,updates_gated_fraction,max_below_10deg,max_below_1deg"
    );
    for (case, runs) in cases(jobs, results, study) {
        let all = pool(runs.iter().map(|s| &s.attitude_error_deg));
        let sunlit = pool(runs.iter().map(|s| &s.attitude_error_sunlit_deg));
        let eclipse = pool(runs.iter().map(|s| &s.attitude_error_eclipse_deg));
        let nees = mean(runs.iter().map(|s| s.attitude_nees.mean));
        let initialised = runs
            .iter()
            .filter(|s| s.attitude_initialised_s.is_some())
            .count();
        let gated = mean(runs.iter().map(|s| {
            let c = &s.counters;
            let total = c.attitude_updates_accepted + c.attitude_updates_gated;
            (total > 0).then(|| c.attitude_updates_gated as f64 / total as f64)
        }));
        let _ = writeln!(
            report,
            "| {case} | {initialised}/{} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {nees:.2} | {} | \
             {gated:.3} | {} | {} |",
            runs.len(),
            all.rms,
            all.p95,
            all.max,
            sunlit.rms,
            eclipse.rms,
            nees_band_text(3, runs.len()),
            yes_no(all.max < ATTITUDE_REQUIREMENT_DEG),
            yes_no(all.max < ATTITUDE_STRETCH_DEG),
        );
        let _ = writeln!(
            csv,
            "\"{case}\",{},{initialised},{},{},{},{},{},{nees},{gated},{},{}",
            runs.len(),
            all.rms,
            all.p95,
            all.max,
            sunlit.rms,
            eclipse.rms,
            all.max < ATTITUDE_REQUIREMENT_DEG,
            all.max < ATTITUDE_STRETCH_DEG
        );
    }
    let _ = writeln!(
        report,
        "\nRequirement: attitude knowledge within {ATTITUDE_REQUIREMENT_DEG} deg (stretch line \
         {ATTITUDE_STRETCH_DEG} deg); the yes/no columns judge the maximum. \
         A filter that never initialised (the magnetometer alone cannot: it needs a star-tracker \
         quaternion or a sun + magnetometer pair) shows NaN and fails both lines. The NEES band is the \
         two-sided 95 % chi-square band of a mean over the runs (REFERENCE.md section 8); the \
         NEES here is each run's time mean, so the band is a guide, not a test.\n"
    );
}

fn orbit_section(
    study: &str,
    title: &str,
    jobs: &[Job],
    results: &[Summary],
    report: &mut String,
    csv: &mut String,
) {
    let _ = writeln!(
        report,
        "## {title}\n\n\
         Position error including convergence (statistics from the epoch), pooled over the runs. \
         Window: time to first fix plus fixes, at most {MAX_WINDOW_S} s per interval. \
         Fixes counted per run (mean over runs); a gated fix failed the filter's NIS gate.\n\n\
         | case | duty | position RMS m | p95 m | max m | \
         velocity RMS m/s | mean NEES (6 dof) | fixes used | fixes gated | max < 1 km |\n\
         |---|---|---|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(
        csv,
        "case,runs,duty,position_rms_m,position_p95_m,position_max_m,velocity_rms_m_s,mean_nees,fixes_used,fixes_gated,max_below_1km"
    );
    for (case, runs) in cases(jobs, results, study) {
        let position = pool(runs.iter().map(|s| &s.position_error_m));
        let velocity = pool(runs.iter().map(|s| &s.velocity_error_m_s));
        let duty = mean(runs.iter().map(|s| Some(s.gps_duty)));
        let nees = mean(runs.iter().map(|s| s.orbit_nees.mean));
        let ok = position.max < POSITION_REQUIREMENT_M;
        let used = mean(runs.iter().map(|s| Some(s.counters.gps_fixes_used as f64)));
        let gated = mean(runs.iter().map(|s| Some(s.counters.gps_fixes_gated as f64)));
        let _ = writeln!(
            report,
            "| {case} | {duty:.3} | {:.1} | {:.1} | {:.1} | {:.3} | {nees:.1} | \
             {used:.0} | {gated:.0} | {} |",
            position.rms,
            position.p95,
            position.max,
            velocity.rms,
            yes_no(ok)
        );
        let _ = writeln!(
            csv,
            "\"{case}\",{},{duty},{},{},{},{},{nees},{used},{gated},{ok}",
            runs.len(),
            position.rms,
            position.p95,
            position.max,
            velocity.rms
        );
    }
    let _ = writeln!(
        report,
        "\nRequirement: position known to within {POSITION_REQUIREMENT_M} m.\n"
    );
}

fn runs_csv(jobs: &[Job], results: &[Summary]) -> String {
    let mut csv = String::from(
        "study,case,run,seed,duration_s,attitude_rms_deg,attitude_p95_deg,attitude_max_deg,\
         attitude_sunlit_rms_deg,attitude_eclipse_rms_deg,sun_vector_rms_deg,mag_bias_rms_nT,\
         position_rms_m,position_p95_m,position_max_m,velocity_rms_m_s,gps_duty,attitude_nees,\
         orbit_nees,orbit_nis\n",
    );
    let f = |v: Option<f64>| v.map_or_else(|| "NaN".to_owned(), |v| v.to_string());
    for (job, s) in jobs.iter().zip(results) {
        let _ = writeln!(
            csv,
            "{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            job.study,
            job.case,
            job.run,
            s.seed,
            s.duration_s,
            f(s.attitude_error_deg.rms),
            f(s.attitude_error_deg.p95),
            f(s.attitude_error_deg.max),
            f(s.attitude_error_sunlit_deg.rms),
            f(s.attitude_error_eclipse_deg.rms),
            f(s.sun_vector_error_deg.rms),
            f(s.mag_bias_error_nt.rms),
            f(s.position_error_m.rms),
            f(s.position_error_m.p95),
            f(s.position_error_m.max),
            f(s.velocity_error_m_s.rms),
            s.gps_duty,
            f(s.attitude_nees.mean),
            f(s.orbit_nees.mean),
            f(s.orbit_nis.mean),
        );
    }
    csv
}

/// Entry point; returns a one-line error message on failure.
pub fn main(args: CampaignArgs) -> Result<(), String> {
    let studies: Vec<&'static str> = match STUDIES.iter().find(|s| **s == args.study) {
        Some(study) => vec![*study],
        None if args.study == "all" => STUDIES.to_vec(),
        None => {
            return Err(format!(
                "--study: unknown study {:?} ({}, all)",
                args.study,
                STUDIES.join(", ")
            ));
        }
    };
    let base = sim::Scenario::load(&args.scenario).map_err(|e| format!("--scenario: {e}"))?;
    let mut jobs = Vec::new();
    let mut settings_text = String::new();
    for study in &studies {
        let s = settings(study, args.quick, args.runs);
        let _ = writeln!(
            settings_text,
            "- {study}: {} runs per case, {} orbits per run, statistics from {} s",
            s.runs, s.duration_orbits, s.convergence_s
        );
        jobs.extend(study_jobs(study, &base, s, args.seed)?);
    }
    std::fs::create_dir_all(&args.out).map_err(|e| format!("--out {}: {e}", args.out.display()))?;
    let started = std::time::Instant::now();
    let results = run_jobs(&jobs, args.threads)
        .into_iter()
        .zip(&jobs)
        .map(|(r, job)| {
            r.map_err(|e| format!("{} / {} / run {}: {e}", job.study, job.case, job.run))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let elapsed_s = started.elapsed().as_secs_f64();
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let max_seed = args.seed + jobs.iter().map(|j| j.run as u64).max().unwrap_or(0);
    let mut report = format!(
        "# AODS Monte Carlo campaign\n\nCommand: `{command}`\n\nScenario `{}`; seeds {} to \
         {max_seed} (run i of every case uses seed {} + i); {} runs in {elapsed_s:.0} s on {} \
         threads.\n\n{settings_text}\n",
        base.name,
        args.seed,
        args.seed,
        jobs.len(),
        args.threads
    );
    for study in &studies {
        let mut csv = String::new();
        let title = study_title(study);
        if is_attitude_study(study) {
            attitude_section(study, title, &jobs, &results, &mut report, &mut csv);
        } else {
            orbit_section(study, title, &jobs, &results, &mut report, &mut csv);
        }
        write_file(
            &args.out.join(format!("{}.csv", study.replace('-', "_"))),
            &csv,
        )?;
    }
    write_file(&args.out.join("runs.csv"), &runs_csv(&jobs, &results))?;
    write_file(&args.out.join("command.txt"), &format!("{command}\n"))?;
    write_file(&args.out.join("report.md"), &report)?;
    eprintln!(
        "aods campaign: {} runs in {elapsed_s:.1} s, report in {}",
        jobs.len(),
        args.out.display()
    );
    Ok(())
}
