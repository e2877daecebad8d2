//! `aods sim`: one run of the in-process engine (world, sensors, prefilter, both filters).
//!
//! Progress goes to stderr; `--json` prints the summary as one JSON object on stdout (otherwise
//! a short human-readable summary); `--out DIR` writes `DIR/timeseries.csv` (truth, estimates,
//! 1-sigma and errors at every step) and `DIR/summary.json`.

use anyhow::Context as _;
use engine::record::CsvWriter;
use engine::{self, RunSpec, SensorSet, Summary};

use crate::flags::{self, RunFlags};
use crate::summary::HumanSummary;

/// Arguments of `aods sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub run: RunFlags,
    /// Attitude sensors used, comma-separated from sun, mag, st1 (frame), st2 (boom).
    #[arg(long, default_value = "sun,mag,st1,st2", value_parser = flags::sensor_set)]
    pub sensors: SensorSet,
    /// Start the attitude filter from the true attitude rotated by this angle (deg, 0-180)
    /// about the body diagonal (1, 1, 1), with an honest covariance, instead of from its
    /// first measurements (the campaign's initial-state study).
    #[arg(long)]
    pub initial_attitude_error_deg: Option<f64>,
    /// Scale the scenario's initial body rate to this magnitude, deg/s, its direction kept (the
    /// campaign's initial-rate study; e.g. 0.1 for a slow tumble).
    #[arg(long)]
    pub tumble_deg_s: Option<f64>,
}

/// Builds the run described by the arguments.
///
/// # Errors
/// A message naming the bad argument or scenario field.
fn spec_from_args(args: &SimArgs) -> anyhow::Result<RunSpec> {
    let mut scenario = sim::Scenario::load(&args.run.scenario).context("--scenario")?;
    if let Some(rate) = args.tumble_deg_s {
        scenario = scenario.with_tumble_rate(rate).context("--tumble-deg-s")?;
    }
    let duration_s = args.run.duration_s(&scenario);
    let mut spec = RunSpec::new(
        scenario,
        args.run.seed,
        duration_s,
        args.sensors,
        args.run.convergence_s,
    );
    spec.initial_attitude_offset =
        args.initial_attitude_error_deg
            .map(|angle_deg| engine::InitialAttitudeOffset {
                angle_deg,
                axis_body: engine::InitialAttitudeOffset::DIAGONAL_AXIS,
            });
    Ok(spec)
}

/// The short summary of an engine run that took `wall_s`.
fn human(summary: &Summary, wall_s: f64) -> HumanSummary {
    HumanSummary {
        command: "aods sim",
        scenario: summary.scenario.clone(),
        seed: summary.seed,
        duration_s: summary.duration_s,
        convergence_s: summary.convergence_s,
        mode: format!("sensors {}", summary.sensors),
        attitude_error_deg: summary.attitude_error_deg,
        position_error_m: summary.position_error_m,
        gps_duty: summary.gps_duty,
        attitude_nees: summary.attitude_nees,
        orbit_nees: summary.orbit_nees,
        steps: summary.counters.steps,
        wall_s,
        extra: Vec::new(),
    }
}

/// Progress on stderr, every 5 %.
fn progress_printer() -> impl FnMut(f64) {
    let mut last_percent = u32::MAX;
    move |fraction: f64| {
        let percent = (fraction * 100.0).floor() as u32;
        if percent / 5 != last_percent / 5 {
            last_percent = percent;
            eprint!("\raods sim: {percent:3}%");
        }
    }
}

/// Entry point; returns a one-line error message on failure.
pub fn main(args: SimArgs) -> anyhow::Result<()> {
    let spec = spec_from_args(&args)?;
    let out = args.run.out.as_deref();
    let mut csv = match out {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("--out {}", dir.display()))?;
            Some(CsvWriter::create(&dir.join("timeseries.csv"))?)
        }
        None => None,
    };
    let started = std::time::Instant::now();
    let summary = engine::run(spec, csv.as_mut(), &mut progress_printer())?;
    let wall_s = started.elapsed().as_secs_f64();
    eprintln!("\raods sim: done in {wall_s:.1} s");
    let json = serde_json::to_string(&summary).context("summary JSON")?;
    if let (Some(dir), Some(writer)) = (out, csv) {
        writer.finish()?;
        std::fs::write(dir.join("summary.json"), format!("{json}\n"))
            .with_context(|| format!("--out {}", dir.display()))?;
    }
    if args.run.json {
        println!("{json}");
    } else {
        print!("{}", human(&summary, wall_s));
    }
    Ok(())
}
