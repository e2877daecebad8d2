//! Traced runs of the campaign: the engine stepped here (not through [`engine::run`]) so that
//! the error history can be kept, decimated, for the figures, with the statistics the trace
//! studies report computed at full rate (every engine step after the convergence time).

use engine::stats::{ErrorSeries, ErrorStats, MeanStat};
use engine::{Engine, EngineError, RunCounters, RunSpec};

/// One decimated sample of a traced run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracePoint {
    /// Seconds since the scenario epoch.
    pub t_s: f64,
    /// Attitude error angle, deg (`NaN` before the attitude filter starts).
    pub attitude_error_deg: f64,
    /// Position error magnitude, m (`NaN` before the first fix).
    pub position_error_m: f64,
    /// Root of the trace of the position covariance (the 3D 1-sigma), m.
    pub position_sigma_m: f64,
    /// Velocity error magnitude, m/s.
    pub velocity_error_m_s: f64,
    /// Root of the trace of the velocity covariance, m/s.
    pub velocity_sigma_m_s: f64,
}

/// A GPS fix the orbit filter used (updated with) after the convergence time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixResidual {
    /// Seconds since the scenario epoch of the step that used the fix.
    pub t_s: f64,
    /// Pre-fit residual: fix position minus the filter's position predicted to the fix time,
    /// GCRF, m.
    pub innovation_m: [f64; 3],
    /// Post-fit error: magnitude of the error of the orbit output made at the fix (the updated
    /// estimate, moved from the fix's time tag to the step), against the truth, m.
    pub post_fit_error_m: f64,
}

/// What a traced run gives: the decimated history and full-rate statistics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// One point every `interval_s` (from the epoch).
    pub points: Vec<TracePoint>,
    /// Attitude error after the convergence time, deg.
    pub attitude_error_deg: ErrorStats,
    /// Position error after the convergence time, m.
    pub position_error_m: ErrorStats,
    /// Velocity error after the convergence time, m/s.
    pub velocity_error_m_s: ErrorStats,
    /// Mean attitude NEES after the convergence time (3 dof).
    pub attitude_nees: MeanStat,
    /// Mean orbit NEES after the convergence time (6 dof, at the orbit outputs).
    pub orbit_nees: MeanStat,
    /// Mean NIS of the used GPS fixes after the convergence time (6 dof).
    pub orbit_nis: MeanStat,
    /// Every GPS fix used after the convergence time, in time order.
    pub fixes: Vec<FixResidual>,
    /// Fraction of the steps with the GPS receiver powered.
    pub gps_duty: f64,
    /// For each line of [`SETTLING_LINES_DEG`]: the first time (s since the epoch) from which
    /// the attitude error stays below the line to the end of the run; `None` if it never does.
    pub attitude_settled_s: [Option<f64>; 2],
    /// The run's counters.
    pub counters: RunCounters,
}

/// Attitude error lines of the settling times, deg: the requirement and its stretch line.
pub const SETTLING_LINES_DEG: [f64; 2] = [10.0, 1.0];

/// Root of the sum of the squared per-axis sigmas (the 3D 1-sigma).
fn root_sum_square(sigmas: [f64; 3]) -> f64 {
    sigmas.iter().map(|s| s * s).sum::<f64>().sqrt()
}

/// Runs `spec` to the end, keeping a point every `interval_s`.
///
/// # Errors
/// [`EngineError`] if the run cannot be set up or the world fails.
pub fn run(spec: RunSpec, interval_s: f64) -> Result<Trace, EngineError> {
    let (convergence_s, step_s) = (spec.convergence_s, spec.step_s);
    let mut engine = Engine::new(spec)?;
    let steps = engine.step_count();
    let capacity = usize::try_from(steps).unwrap_or(0);
    let mut attitude = ErrorSeries::with_capacity(capacity);
    let mut position = ErrorSeries::with_capacity(capacity);
    let mut velocity = ErrorSeries::with_capacity(capacity);
    let mut attitude_nees = MeanStat::new(3);
    let mut orbit_nees = MeanStat::new(6);
    let mut orbit_nis = MeanStat::new(6);
    let mut points = Vec::new();
    let mut fixes = Vec::new();
    let mut next_point_s = 0.0;
    let mut gps_on_steps = 0u64;
    // Last time the attitude error was at or above each line (or missing).
    let mut last_above_s = [None::<f64>; 2];
    let mut last_t_s = 0.0;
    for k in 0..steps {
        let record = engine.step(k)?;
        last_t_s = record.t_s;
        gps_on_steps += u64::from(record.gps_power_on);
        for (line, last) in SETTLING_LINES_DEG.iter().zip(&mut last_above_s) {
            // A missing estimate (NaN) is not below the line.
            let below = record.attitude_error_deg < *line;
            if !below {
                *last = Some(record.t_s);
            }
        }
        if record.t_s >= next_point_s - 1e-9 {
            next_point_s += interval_s;
            points.push(TracePoint {
                t_s: record.t_s,
                attitude_error_deg: record.attitude_error_deg,
                position_error_m: record.position_error_m,
                position_sigma_m: root_sum_square(record.r_sigma_m),
                velocity_error_m_s: record.velocity_error_m_s,
                velocity_sigma_m_s: root_sum_square(record.v_sigma_m_s),
            });
        }
        if record.t_s >= convergence_s {
            attitude.push(record.attitude_error_deg);
            position.push(record.position_error_m);
            velocity.push(record.velocity_error_m_s);
            attitude_nees.push(record.attitude_nees);
            orbit_nees.push(record.orbit_nees);
            orbit_nis.push(record.orbit_nis);
            if record.orbit_innovation_m.iter().all(|v| v.is_finite()) {
                fixes.push(FixResidual {
                    t_s: record.t_s,
                    innovation_m: record.orbit_innovation_m,
                    post_fit_error_m: record.position_error_m,
                });
            }
        }
    }
    let attitude_settled_s = last_above_s.map(|last| match last {
        None => Some(0.0),
        Some(t) if t < last_t_s => Some(t + step_s),
        Some(_) => None,
    });
    Ok(Trace {
        points,
        attitude_error_deg: attitude.stats(),
        position_error_m: position.stats(),
        velocity_error_m_s: velocity.stats(),
        attitude_nees,
        orbit_nees,
        orbit_nis,
        fixes,
        gps_duty: gps_on_steps as f64 / steps.max(1) as f64,
        attitude_settled_s,
        counters: *engine.counters(),
    })
}
