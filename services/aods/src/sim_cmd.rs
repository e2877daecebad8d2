//! `aods sim`: one run of the in-process engine (world, sensors, prefilter, both filters).
//!
//! Progress goes to stderr; `--json` prints the summary as one JSON object on stdout (otherwise
//! a short human-readable summary); `--out DIR` writes `DIR/timeseries.csv` (truth, estimates,
//! 1-sigma and errors at every step) and `DIR/summary.json`.

use std::path::PathBuf;

use engine::record::CsvWriter;
use engine::{self, RunSpec, SensorSet, Summary};

/// Arguments of `aods sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Compiled-in scenario name or a scenario TOML file.
    #[arg(long, default_value = mission::DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Run length in orbital periods (default: the scenario's duration).
    #[arg(long)]
    pub duration_orbits: Option<f64>,
    /// Noise seed (default: the scenario's seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Attitude sensors used, comma-separated from sun, mag, st1 (frame), st2 (boom).
    #[arg(long, default_value = "sun,mag,st1,st2")]
    pub sensors: String,
    /// Statistics start this long after the epoch, s (filter convergence).
    #[arg(long, default_value_t = 1800.0)]
    pub convergence_s: f64,
    /// Start the attitude filter from the true attitude rotated by this angle (deg, 0-180)
    /// about the body diagonal (1, 1, 1), with an honest covariance, instead of from its
    /// first measurements (the campaign's initial-state study).
    #[arg(long)]
    pub initial_attitude_error_deg: Option<f64>,
    /// Scale the scenario's initial body rate to this magnitude, deg/s, its direction kept (the
    /// campaign's initial-rate study; e.g. 0.1 for a slow tumble).
    #[arg(long)]
    pub tumble_deg_s: Option<f64>,
    /// Directory for timeseries.csv and summary.json (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Builds the run described by the arguments.
///
/// # Errors
/// A message naming the bad argument or scenario field.
pub fn spec_from_args(args: &SimArgs) -> anyhow::Result<RunSpec> {
    let mut scenario =
        sim::Scenario::load(&args.scenario).map_err(|e| anyhow::anyhow!("--scenario: {e}"))?;
    if let Some(rate) = args.tumble_deg_s {
        scenario = scenario
            .with_tumble_rate(rate)
            .map_err(|e| anyhow::anyhow!("--tumble-deg-s: {e}"))?;
    }
    let sensors = SensorSet::parse(&args.sensors)?;
    let duration_s = match args.duration_orbits {
        Some(n) if n.is_finite() && n > 0.0 => Some(n * engine::orbital_period_s(&scenario)),
        Some(n) => return Err(anyhow::anyhow!("--duration-orbits: {n} must be a positive number")),
        None => None,
    };
    if !(args.convergence_s.is_finite() && args.convergence_s >= 0.0) {
        return Err(anyhow::anyhow!(
            "--convergence-s: {} must be >= 0",
            args.convergence_s
        ));
    }
    let mut spec = RunSpec::new(scenario, args.seed, duration_s, sensors, args.convergence_s);
    spec.initial_attitude_offset =
        args.initial_attitude_error_deg
            .map(|angle_deg| engine::InitialAttitudeOffset {
                angle_deg,
                axis_body: engine::InitialAttitudeOffset::DIAGONAL_AXIS,
            });
    Ok(spec)
}

fn print_human(summary: &Summary) {
    let line = |name: &str, s: &engine::stats::ErrorStats, unit: &str| {
        let f = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.4}"));
        println!(
            "{name:<24} rms {} p95 {} max {} {unit}",
            f(s.rms),
            f(s.p95),
            f(s.max)
        );
    };
    println!(
        "scenario {} seed {} duration {} s sensors {} (statistics after {} s)",
        summary.scenario, summary.seed, summary.duration_s, summary.sensors, summary.convergence_s
    );
    line("attitude error", &summary.attitude_error_deg, "deg");
    line("  sunlit", &summary.attitude_error_sunlit_deg, "deg");
    line("  eclipse", &summary.attitude_error_eclipse_deg, "deg");
    line("rate error", &summary.rate_error_deg_s, "deg/s");
    line("mag bias error", &summary.mag_bias_error_nt, "nT");
    line("position error", &summary.position_error_m, "m");
    line("velocity error", &summary.velocity_error_m_s, "m/s");
    println!("gps duty {:.4}", summary.gps_duty);
}

/// Entry point; returns a one-line error message on failure.
pub fn main(args: SimArgs) -> anyhow::Result<()> {
    let spec = spec_from_args(&args)?;
    let mut csv = match &args.out {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("--out {}: {e}", dir.display()))?;
            Some(CsvWriter::create(&dir.join("timeseries.csv"))?)
        }
        None => None,
    };
    let started = std::time::Instant::now();
    let mut last_percent = u32::MAX;
    let mut progress = |fraction: f64| {
        let percent = (fraction * 100.0).floor() as u32;
        if percent / 5 != last_percent / 5 {
            last_percent = percent;
            eprint!("\raods sim: {percent:3}%");
        }
    };
    let summary = engine::run(spec, csv.as_mut(), &mut progress)?;
    eprintln!(
        "\raods sim: done in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let json = serde_json::to_string(&summary).map_err(|e| anyhow::anyhow!("summary JSON: {e}"))?;
    if let (Some(dir), Some(writer)) = (&args.out, csv) {
        writer.finish()?;
        std::fs::write(dir.join("summary.json"), format!("{json}\n"))
            .map_err(|e| anyhow::anyhow!("--out {}: {e}", dir.display()))?;
    }
    if args.json {
        println!("{json}");
    } else {
        print_human(&summary);
    }
    Ok(())
}
