//! `aods campaign` (owner: helper "campaign", issue 6): Monte Carlo studies of the thesis's
//! chapters 4-5 on the in-process engine, parallel over runs (one engine per run,
//! `std::thread`), written to `--out` as `report.md`, SVG figures, CSV files of every number
//! and the exact command with its seeds.
//!
//! Studies (report order):
//! - `initial-state` (thesis Fig. 5.1): attitude convergence from initial attitude errors of 10,
//!   45, 90 and 180 deg (the filter started from the truth rotated by the offset,
//!   [`engine::InitialAttitudeOffset`]) and from initial body-rate errors;
//! - `sensors` (Table 5.1): sun + magnetometer, magnetometer only, frame star tracker only,
//!   boom star tracker only, both star trackers, all sensors; sunlit and eclipse apart;
//! - `st-rate`: frame star-tracker sampling at 1, 0.2, 0.1, 0.033 and 0.0167 Hz;
//! - `orbit-day` (Figs. 5.4-5.5): position and velocity error over a day;
//! - `gps-noise` (Fig. 5.6): GPS position noise 2, 10 and 50 m, with the pre-fit residuals
//!   (fix minus predicted position) and post-fit errors of the fixes the filter used;
//! - `gps-duty` (Table 5.2): filter geopotential J2-only (with its own process noise,
//!   [`J2_Q_ACCEL_M2_S3`]) and EGM96 18x18 (with Sun, Moon, drag, SRP) crossed with a GPS
//!   window every 1, 5, 15, 30, 60 and 90 min;
//! - `gps-scheduler`: the covariance-driven GPS scheduler over a sweep of sigma thresholds,
//!   and the least duty cycle keeping the error under 1 km and under 100 m;
//! - consistency: mean NEES and NIS of every case against the 95 % chi-square band.
//!
//! Run `i` of every case uses seed `seed + i` (common random numbers: the cases of a study see
//! the same noise draws, so their differences are the cases', not the draws'). Each run is
//! deterministic and results are collected by job index, so a rerun with the same arguments
//! reproduces every number (only the wall-clock time in `report.md` differs). Its cost is in
//! docs/results.md ("Monte Carlo campaign").

mod plots;
mod report;
mod trace;

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context as _, bail};
use engine::{self, RunSpec, SensorSet, Summary};
use sim::scenario::GpsPolicyMode;

/// Arguments of `aods campaign`.
#[derive(Debug, clap::Args)]
pub struct CampaignArgs {
    /// Study to run: initial-state, sensors, st-rate, orbit-day, gps-noise, gps-duty,
    /// gps-scheduler, or all.
    #[arg(long, default_value = "all")]
    pub study: String,
    /// Monte Carlo runs per case (default: per study, see report.md; --quick: 1 or 2).
    #[arg(long)]
    pub runs: Option<usize>,
    /// Seed of run 0 (run i uses seed + i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (created if missing).
    #[arg(long, default_value = "campaign-out")]
    pub out: PathBuf,
    /// Fewer and shorter runs (a smoke test, well under 2 minutes on 2 cores).
    #[arg(long)]
    pub quick: bool,
    /// Run length in orbital periods for every study, overriding the study's own.
    #[arg(long)]
    pub orbits: Option<f64>,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Compiled-in scenario name or a scenario TOML file.
    #[arg(long, default_value = mission::DEFAULT_SCENARIO)]
    pub scenario: String,
}

/// The sensor combinations of Table 5.1.
const SENSOR_CASES: [&str; 6] = ["sun,mag", "mag", "st1", "st2", "st1,st2", "sun,mag,st1,st2"];
/// Initial attitude error of the magnetometer-only case of the sensors study, deg. One field
/// vector cannot fix an attitude, so that filter cannot start by itself; it is started from
/// the true attitude rotated by this angle about the body diagonal, with zero rate (as the
/// initial-state study starts its offsets), well inside the 5 deg `coarse_attitude_sigma_rad`
/// below which a lone magnetometer sample is applied, like the thesis's given initial state.
const MAG_ONLY_START_ERROR_DEG: f64 = 2.0;
/// A filter force model of Table 5.2 with the process noise that goes with it.
#[derive(Clone, Copy, Debug)]
struct FilterModel {
    /// Label in the tables.
    label: &'static str,
    /// `filter.orbit.force_model`.
    forces: &'static str,
    /// `filter.orbit.q_accel_m2_s3` for this model, m^2/s^3 (`None`: the scenario's own,
    /// calibrated for the scenario's force model).
    q_accel_m2_s3: Option<f64>,
}

/// White-acceleration PSD of the J2-only filter, m^2/s^3: what it does not model is the
/// geopotential beyond J2. Evaluated with astro's models (test
/// `j2_process_noise_is_the_unmodelled_geopotential`): EGM96 70x70 minus J2 along the SEAM
/// truth orbit (600 km, 97.8 deg; three orbits sampled every 10 s, GCRF axes) has RMS
/// `sigma_a` = 1.05e-4, 0.99e-4, 0.96e-4 m/s^2 per axis, with correlation times (integral of
/// the normalised autocorrelation up to its first zero) `tau` = 353, 315, 234 s. A first-order
/// Gauss-Markov acceleration of variance `sigma_a^2` and correlation time `tau` has the
/// low-frequency PSD `q = 2 sigma_a^2 tau` (the form of the SEAM value,
/// `orbit_ukf::OrbitUkfConfig::seam`): 7.8e-6, 6.2e-6, 4.3e-6, mean 6.1e-6, rounded to
/// 6e-6 (the filter's noise is isotropic). The other forces the J2 filter leaves out (Sun and
/// Moon about 1e-6 m/s^2, drag 1e-7, SRP 6e-8 at 600 km) add below 0.1 % to `sigma_a^2`. For
/// comparison the 18x18 filter's scenario value is 3.5e-9: with it the J2 filter's position
/// sigma grows by `sqrt(q T^3 / 3)` = 1 m over a 15-min gap while its error grows by tens of
/// metres, so the NIS gate refused most fixes; with 6e-6 the sigma grows by 38 m.
const J2_Q_ACCEL_M2_S3: f64 = 6e-6;

/// Filter force models of Table 5.2.
const GRAVITY_CASES: [FilterModel; 2] = [
    FilterModel {
        label: "J2",
        forces: "j2",
        q_accel_m2_s3: Some(J2_Q_ACCEL_M2_S3),
    },
    FilterModel {
        label: "EGM96 18x18",
        forces: "egm96:18,sun,moon,drag,srp",
        q_accel_m2_s3: None,
    },
];

impl FilterModel {
    /// Sets the scenario's orbit filter to this model.
    fn apply(&self, scenario: &mut sim::Scenario) {
        scenario.filter.orbit.force_model = self.forces.to_owned();
        if let Some(q) = self.q_accel_m2_s3 {
            scenario.filter.orbit.q_accel_m2_s3 = q;
        }
    }
}
/// GPS window intervals of Table 5.2, minutes.
const GPS_INTERVALS_MIN: [f64; 6] = [1.0, 5.0, 15.0, 30.0, 60.0, 90.0];
/// Longest receiver window (time to first fix plus fixes), s: the scenario's 90 s.
const MAX_WINDOW_S: f64 = 90.0;
/// Frame star-tracker sample periods of the sampling study, s (1, 0.2, 0.1, 0.033, 0.0167 Hz).
const ST_PERIODS_S: [f64; 5] = [1.0, 5.0, 10.0, 30.0, 60.0];
/// GPS position noise levels of the noise study (thesis Fig. 5.6), total 1-sigma per axis, m.
const GPS_NOISE_M: [f64; 3] = [2.0, 10.0, 50.0];
/// Initial body-rate magnitudes of the initial-state study, deg/s, along the scenario's initial
/// rate direction. The filter starts with zero rate, so each is the initial rate error; the
/// frame star tracker stops above 3 deg/s and the boom tracker above 1 deg/s.
const INITIAL_RATES_DEG_S: [f64; 4] = [0.1, 0.5, 1.0, 2.0];
/// Initial attitude errors of the initial-state study (thesis Fig. 5.1), deg.
const INITIAL_ATTITUDE_ERRORS_DEG: [f64; 4] = [10.0, 45.0, 90.0, 180.0];
/// Sensor sets the initial attitude errors are flown with, and the label suffix of each: all
/// sensors (a star tracker resets the error within seconds: recovery), and the sun sensors and
/// magnetometer alone (two vector measurements: the gradual convergence of Fig. 5.1).
const INITIAL_ATTITUDE_SENSORS: [(&str, &str); 2] =
    [("sun,mag,st1,st2", ""), ("sun,mag", ", sun+mag")];
/// 3D position sigma thresholds of the covariance-driven GPS scheduler, m.
const SCHEDULER_THRESHOLDS_M: [f64; 6] = [25.0, 50.0, 100.0, 200.0, 400.0, 800.0];
/// One day, s.
const DAY_S: f64 = 86_400.0;

/// How a study's runs are made and reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Attitude statistics from [`engine::run`]'s summary.
    AttitudeSummary,
    /// Orbit statistics from the summary.
    OrbitSummary,
    /// Attitude history and statistics from a traced run.
    AttitudeTrace,
    /// Orbit history and statistics from a traced run.
    OrbitTrace,
}

/// A study: its name on the command line, title, kind, and run settings.
#[derive(Clone, Copy, Debug)]
struct Study {
    name: &'static str,
    title: &'static str,
    kind: Kind,
    /// Runs per case, full and quick.
    runs: [usize; 2],
    /// Run length in orbits, full and quick (`None`: one day).
    orbits: [Option<f64>; 2],
    /// Statistics start at this time, s since the epoch.
    convergence_s: f64,
    /// Interval of the traced points, s (trace studies).
    trace_interval_s: f64,
}

/// Every study, in report order.
const STUDIES: [Study; 7] = [
    Study {
        name: "initial-state",
        title: "Initial state: convergence from initial attitude errors (all sensors, and sun \
                sensors with magnetometer) and from body-rate errors (thesis Fig. 5.1)",
        kind: Kind::AttitudeTrace,
        runs: [10, 1],
        orbits: [Some(2.0), Some(0.5)],
        convergence_s: 1800.0,
        trace_interval_s: 10.0,
    },
    Study {
        name: "sensors",
        title: "Sensor combinations (thesis Table 5.1)",
        kind: Kind::AttitudeSummary,
        runs: [10, 2],
        orbits: [Some(3.0), Some(1.0)],
        convergence_s: 1800.0,
        trace_interval_s: 0.0,
    },
    Study {
        name: "st-rate",
        title: "Frame star-tracker sampling rate, with sun sensors and magnetometer",
        kind: Kind::AttitudeSummary,
        runs: [10, 2],
        orbits: [Some(3.0), Some(1.0)],
        convergence_s: 1800.0,
        trace_interval_s: 0.0,
    },
    Study {
        name: "orbit-day",
        title: "Orbit, nominal: EGM96 18x18 filter, a GPS window every 15 min \
                (thesis Figs. 5.4-5.5)",
        kind: Kind::OrbitTrace,
        runs: [4, 1],
        orbits: [None, Some(3.0)],
        convergence_s: 0.0,
        trace_interval_s: 60.0,
    },
    Study {
        name: "gps-noise",
        title: "GPS noise: EGM96 18x18 filter, a GPS window every 15 min (thesis Fig. 5.6)",
        kind: Kind::OrbitTrace,
        runs: [5, 1],
        orbits: [Some(6.0), Some(2.0)],
        convergence_s: 0.0,
        trace_interval_s: 60.0,
    },
    Study {
        name: "gps-duty",
        title: "GPS duty cycle and filter geopotential (thesis Table 5.2)",
        kind: Kind::OrbitSummary,
        runs: [5, 1],
        orbits: [Some(6.0), Some(2.0)],
        convergence_s: 0.0,
        trace_interval_s: 0.0,
    },
    Study {
        name: "gps-scheduler",
        title: "Covariance-driven GPS scheduler: EGM96 18x18 filter, 3D sigma threshold sweep",
        kind: Kind::OrbitSummary,
        runs: [5, 1],
        orbits: [Some(6.0), Some(2.0)],
        convergence_s: 0.0,
        trace_interval_s: 0.0,
    },
];

/// One run to do.
#[derive(Clone, Debug)]
struct Job {
    study: &'static Study,
    case: String,
    run: usize,
    spec: RunSpec,
}

/// What a run gave.
#[derive(Clone, Debug)]
enum Outcome {
    /// A summary study's run.
    Summary(Box<Summary>),
    /// A trace study's run.
    Trace(Box<trace::Trace>),
    /// A run the engine stopped with this message (reported, not fatal to the campaign).
    Failed(String),
}

/// One case of a study: its label, scenario, sensors and initial attitude error.
struct Case {
    label: String,
    scenario: sim::Scenario,
    sensors: SensorSet,
    attitude_offset: Option<engine::InitialAttitudeOffset>,
}

/// The attitude sensors do not influence the orbit: orbit studies fly the magnetometer only
/// (the attitude filter cannot start on it, which saves its cost).
const ORBIT_SENSORS: &str = "mag";

/// A fixed-interval GPS policy with a window every `period_s`.
fn fixed_gps_interval(scenario: &mut sim::Scenario, period_s: f64) {
    let window_s = MAX_WINDOW_S.min(period_s);
    scenario.gps_policy.mode = GpsPolicyMode::FixedInterval;
    scenario.gps_policy.period_s = period_s;
    scenario.gps_policy.on_duration_s = window_s;
    scenario.gps_policy.max_duty_cycle = window_s / period_s;
}

/// The cases of each study.
fn study_cases(study: &Study, base: &sim::Scenario) -> anyhow::Result<Vec<Case>> {
    let with = |label: String, sensors: &str, edit: &dyn Fn(&mut sim::Scenario)| {
        let mut scenario = base.clone();
        edit(&mut scenario);
        SensorSet::parse(sensors).map(|sensors| Case {
            label,
            scenario,
            sensors,
            attitude_offset: None,
        })
    };
    let mut cases = Vec::new();
    match study.name {
        "initial-state" => {
            for (sensors, suffix) in INITIAL_ATTITUDE_SENSORS {
                for angle_deg in INITIAL_ATTITUDE_ERRORS_DEG {
                    let mut case = with(format!("{angle_deg} deg{suffix}"), sensors, &|_| {})?;
                    case.attitude_offset = Some(engine::InitialAttitudeOffset {
                        angle_deg,
                        axis_body: engine::InitialAttitudeOffset::DIAGONAL_AXIS,
                    });
                    cases.push(case);
                }
            }
            for rate in INITIAL_RATES_DEG_S {
                let tumbling = base.with_tumble_rate(rate)?;
                cases.push(with(
                    format!("{rate} deg/s"),
                    "sun,mag,st1,st2",
                    &|sc: &mut sim::Scenario| *sc = tumbling.clone(),
                )?);
            }
        }
        "sensors" => {
            for combination in SENSOR_CASES {
                if combination == "mag" {
                    let label = format!("mag (started {MAG_ONLY_START_ERROR_DEG} deg off)");
                    let mut case = with(label, combination, &|_| {})?;
                    case.attitude_offset = Some(engine::InitialAttitudeOffset {
                        angle_deg: MAG_ONLY_START_ERROR_DEG,
                        axis_body: engine::InitialAttitudeOffset::DIAGONAL_AXIS,
                    });
                    cases.push(case);
                } else {
                    cases.push(with(combination.to_owned(), combination, &|_| {})?);
                }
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
        "orbit-day" => {
            cases.push(with(
                "EGM96 18x18 @ 15 min".to_owned(),
                ORBIT_SENSORS,
                &|sc| {
                    GRAVITY_CASES[1].apply(sc);
                    fixed_gps_interval(sc, 900.0);
                },
            )?);
        }
        "gps-noise" => {
            for sigma_m in GPS_NOISE_M {
                let label = format!("{sigma_m} m");
                cases.push(with(label, ORBIT_SENSORS, &|sc: &mut sim::Scenario| {
                    // Half the variance white, half Gauss-Markov, as the default scenario; the
                    // filter is told the total per-axis sigma.
                    let part = sigma_m / std::f64::consts::SQRT_2;
                    sc.sensors.gps.position_white_sigma_m = part;
                    sc.sensors.gps.position_gm_sigma_m = part;
                    sc.filter.orbit.r_position_m = sigma_m;
                    GRAVITY_CASES[1].apply(sc);
                    fixed_gps_interval(sc, 900.0);
                })?);
            }
        }
        "gps-duty" => {
            for model in GRAVITY_CASES {
                for interval_min in GPS_INTERVALS_MIN {
                    let label = format!("{} @ {interval_min} min", model.label);
                    cases.push(with(label, ORBIT_SENSORS, &|sc: &mut sim::Scenario| {
                        model.apply(sc);
                        fixed_gps_interval(sc, interval_min * 60.0);
                    })?);
                }
            }
        }
        "gps-scheduler" => {
            for threshold_m in SCHEDULER_THRESHOLDS_M {
                let label = format!("sigma > {threshold_m} m");
                cases.push(with(label, ORBIT_SENSORS, &|sc: &mut sim::Scenario| {
                    GRAVITY_CASES[1].apply(sc);
                    sc.gps_policy.mode = GpsPolicyMode::Covariance;
                    sc.gps_policy.sigma_threshold_m = threshold_m;
                    // The threshold, not the budget, decides the duty cycle here.
                    sc.gps_policy.max_duty_cycle = 1.0;
                })?);
            }
        }
        other => bail!("--study: unknown study {other:?}"),
    }
    Ok(cases)
}

/// Run settings of a study: runs per case, duration (s).
fn study_settings(
    study: &Study,
    args: &CampaignArgs,
    base: &sim::Scenario,
) -> anyhow::Result<(usize, f64)> {
    let mode = usize::from(args.quick);
    let runs = args.runs.unwrap_or(study.runs[mode]);
    if runs == 0 {
        bail!("--runs: at least 1");
    }
    let period_s = engine::orbital_period_s(base);
    let duration_s = match (args.orbits, study.orbits[mode]) {
        (Some(n), _) if n.is_finite() && n > 0.0 => n * period_s,
        (Some(n), _) => bail!("--orbits: {n} must be a positive number"),
        (None, Some(n)) => n * period_s,
        (None, None) => DAY_S,
    };
    Ok((runs, duration_s))
}

fn study_jobs(
    study: &'static Study,
    base: &sim::Scenario,
    runs: usize,
    duration_s: f64,
    seed: u64,
) -> anyhow::Result<Vec<Job>> {
    let mut jobs = Vec::new();
    for case in study_cases(study, base)? {
        for run in 0..runs {
            let mut spec = RunSpec::new(
                case.scenario.clone(),
                Some(seed + run as u64),
                Some(duration_s),
                case.sensors,
                study.convergence_s,
            );
            spec.initial_attitude_offset = case.attitude_offset;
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

fn run_job(job: &Job) -> Outcome {
    let spec = job.spec.clone();
    let result = match job.study.kind {
        Kind::AttitudeSummary | Kind::OrbitSummary => {
            engine::run(spec, None, &mut |_| {}).map(|s| Outcome::Summary(Box::new(s)))
        }
        Kind::AttitudeTrace | Kind::OrbitTrace => {
            trace::run(spec, job.study.trace_interval_s).map(|t| Outcome::Trace(Box::new(t)))
        }
    };
    // The engine's message goes into the report; a failed run does not stop the campaign.
    result.unwrap_or_else(|e| Outcome::Failed(e.to_string()))
}

/// Progress on stderr: a bar, runs done, elapsed time.
fn show_progress(done: usize, total: usize, started: std::time::Instant) {
    const WIDTH: usize = 30;
    let filled = done * WIDTH / total.max(1);
    let mut err = std::io::stderr().lock();
    let _ = write!(
        err,
        "\raods campaign [{}{}] {done}/{total} runs, {:.0} s",
        "#".repeat(filled),
        ".".repeat(WIDTH - filled),
        started.elapsed().as_secs_f64()
    );
    let _ = err.flush();
}

/// Runs every job on `threads` workers; results in job order.
fn run_jobs(jobs: &[Job], threads: usize) -> Vec<Outcome> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Outcome>>> = Mutex::new(vec![None; jobs.len()]);
    let started = std::time::Instant::now();
    show_progress(0, jobs.len(), started);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| {
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(index) else { break };
                    let result = run_job(job);
                    if let Ok(mut slots) = results.lock() {
                        slots[index] = Some(result);
                    }
                    let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
                    show_progress(finished, jobs.len(), started);
                }
            });
        }
    });
    eprintln!();
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .map(|slot| slot.unwrap_or_else(|| Outcome::Failed("worker did not finish".to_owned())))
        .collect()
}

/// Entry point; returns a one-line error message on failure.
pub fn main(args: CampaignArgs) -> anyhow::Result<()> {
    let studies: Vec<&'static Study> = match STUDIES.iter().find(|s| s.name == args.study) {
        Some(study) => vec![study],
        None if args.study == "all" => STUDIES.iter().collect(),
        None => {
            let names: Vec<&str> = STUDIES.iter().map(|s| s.name).collect();
            bail!(
                "--study: unknown study {:?} ({}, all)",
                args.study,
                names.join(", ")
            );
        }
    };
    if args.threads == 0 {
        bail!("--threads: at least 1");
    }
    let base = sim::Scenario::load(&args.scenario).context("--scenario")?;
    let mut jobs = Vec::new();
    let mut settings = Vec::new();
    for study in &studies {
        let (runs, duration_s) = study_settings(study, &args, &base)?;
        settings.push(report::StudySettings {
            name: study.name,
            runs,
            duration_s,
            convergence_s: study.convergence_s,
        });
        jobs.extend(study_jobs(study, &base, runs, duration_s, args.seed)?);
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    let started = std::time::Instant::now();
    let outcomes = run_jobs(&jobs, args.threads);
    let elapsed_s = started.elapsed().as_secs_f64();
    let runs: Vec<report::Run> = jobs
        .iter()
        .zip(&outcomes)
        .map(|(job, outcome)| report::Run {
            study: job.study.name,
            kind: job.study.kind,
            title: job.study.title,
            case: &job.case,
            run: job.run,
            seed: job.spec.seed,
            outcome,
        })
        .collect();
    let context = report::Context {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        scenario: base.name.clone(),
        seed: args.seed,
        threads: args.threads,
        elapsed_s,
        settings,
    };
    report::write_all(&args.out, &context, &runs)?;
    let failed = outcomes
        .iter()
        .filter(|o| matches!(o, Outcome::Failed(_)))
        .count();
    eprintln!(
        "aods campaign: {} runs ({failed} failed, listed in the report) in {elapsed_s:.1} s, \
         report in {}",
        jobs.len(),
        args.out.join("report.md").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use astro::frames::{gcrf_to_itrf, itrf_to_gcrf};
    use astro::gravity::{Geopotential, MAX_DEGREE};
    use sim::truth::Truth;

    /// Recomputes [`J2_Q_ACCEL_M2_S3`] from astro's models as its documentation states: the
    /// acceleration EGM96 (full degree and order) adds to J2 along the SEAM truth orbit, its
    /// RMS `sigma_i` and correlation time `tau_i` per GCRF axis, and `q = mean 2 sigma_i^2
    /// tau_i`. The constant is that value rounded to one significant figure, at most 0.5/6 =
    /// 8.3 % off for a value of 6.x, so it must be within 10 % of the recomputed one. Also
    /// checks the magnitude the campaign's remark rests on: the unmodelled acceleration is
    /// between 1e-5 and 1e-3 m/s^2 per axis, and orders above the 18x18 filter's q.
    #[test]
    fn j2_process_noise_is_the_unmodelled_geopotential() {
        let scenario = sim::Scenario::default_seam().expect("built-in scenario");
        let epoch = scenario.epoch().expect("epoch");
        let eop = scenario.earth_orientation();
        let mut truth = Truth::new(&scenario).expect("truth");
        let full = Geopotential::egm96(MAX_DEGREE, MAX_DEGREE).expect("EGM96");
        let j2 = Geopotential::j2_only();
        const STEP_S: f64 = 10.0;
        let samples = (3.0 * engine::orbital_period_s(&scenario) / STEP_S) as usize;
        // The unmodelled acceleration per GCRF axis, m/s^2.
        let mut residual: [Vec<f64>; 3] = Default::default();
        for k in 0..samples {
            let t = epoch.plus_seconds(k as f64 * STEP_S);
            truth.advance_to(t).expect("truth propagation");
            let r_ecef = gcrf_to_itrf(t, &eop) * truth.state().r_eci_m;
            let a = itrf_to_gcrf(t, &eop) * (full.accel_ecef(&r_ecef) - j2.accel_ecef(&r_ecef));
            for (series, value) in residual.iter_mut().zip(a.iter()) {
                series.push(*value);
            }
        }
        let mut q_sum = 0.0;
        for (axis, series) in residual.iter().enumerate() {
            let mean_product = |lag: usize| {
                let products = series.iter().zip(&series[lag..]).map(|(a, b)| a * b);
                products.sum::<f64>() / (samples - lag) as f64
            };
            let variance = mean_product(0);
            let sigma = variance.sqrt();
            assert!(
                (1e-5..1e-3).contains(&sigma),
                "axis {axis}: sigma {sigma:e}"
            );
            let tau_s: f64 = (0..samples / 2)
                .map(|lag| mean_product(lag) / variance)
                .take_while(|c| *c > 0.0)
                .sum::<f64>()
                * STEP_S;
            println!("axis {axis}: sigma_a {sigma:.3e} m/s^2, tau {tau_s:.0} s");
            q_sum += 2.0 * variance * tau_s;
        }
        let q = q_sum / 3.0;
        println!("q = {q:.3e} m^2/s^3, constant {J2_Q_ACCEL_M2_S3:e}");
        assert!((J2_Q_ACCEL_M2_S3 - q).abs() < 0.1 * q, "derived q {q:e}");
        let scenario_q = scenario.filter.orbit.q_accel_m2_s3;
        assert!(J2_Q_ACCEL_M2_S3 > 100.0 * scenario_q);
    }

    /// The J2 cases of the duty study fly the J2 force list with the J2 process noise, the
    /// 18x18 cases the scenario's own force list and process noise.
    #[test]
    fn gps_duty_cases_pair_each_force_model_with_its_process_noise() {
        let base = sim::Scenario::default_seam().expect("built-in scenario");
        let study = STUDIES
            .iter()
            .find(|s| s.name == "gps-duty")
            .expect("study");
        let cases = study_cases(study, &base).expect("cases");
        assert_eq!(cases.len(), GRAVITY_CASES.len() * GPS_INTERVALS_MIN.len());
        for case in &cases {
            let orbit = &case.scenario.filter.orbit;
            if case.label.starts_with("J2 @") {
                assert_eq!(orbit.force_model, "j2");
                assert_eq!(orbit.q_accel_m2_s3, J2_Q_ACCEL_M2_S3);
            } else {
                assert_eq!(orbit.force_model, base.filter.orbit.force_model);
                assert_eq!(orbit.q_accel_m2_s3, base.filter.orbit.q_accel_m2_s3);
            }
        }
    }
}
