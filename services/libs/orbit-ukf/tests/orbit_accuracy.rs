//! A day of orbit determination against a richer truth, with the GPS receiver powered by the
//! scheduler under policy (a) (a window every 15 min) and policy (b) (covariance-driven).
//! Thesis requirement: position known to < 1 km (docs/reference.md section 1).

use astro::forces::ForceModel;
use astro::time::Epoch;
use orbit_ukf::{
    GpsScheduler, OrbitUkf, OrbitUkfConfig, PowerCommand, PowerPolicy, ReceiverConfig,
    SchedulerConfig, position_sigma_3d_m,
};
use test_support::orbit::*;
use ukf::nees;

const DAY_S: f64 = 86_400.0;
/// Error statistics start after the filter has seen this much time (s).
const CONVERGENCE_S: f64 = 3_600.0;

struct DayResult {
    rms_m: f64,
    max_m: f64,
    duty: f64,
    energy_wh: f64,
    windows: u64,
    fixes: u64,
    max_sigma_m: f64,
    mean_nees: f64,
}

fn receiver_config() -> ReceiverConfig {
    ReceiverConfig {
        power_w: 1.0,
        ttff_s: 35.0,
        fix_interval_s: 1.0,
    }
}

/// Runs the filter for one day. Truth and receiver are simulated here; the filter starts
/// from one GPS fix at t0 (P0 = R). Errors are sampled on a 60 s grid, and at every fix.
fn run_day(policy: PowerPolicy, seed: u64) -> DayResult {
    let t0 = t0();
    let x_true = seam_initial_state();
    let mut truth = Truth::new(
        ForceModel::new(&truth_forces()).expect("truth forces"),
        t0,
        x_true,
    );
    let mut receiver = Receiver::new(seed, GPS_SIGMA_POSITION_M, GPS_SIGMA_VELOCITY_M_S);
    // The flight configuration unchanged: its process noise is calibrated against this truth
    // (orbit_nees_richer_truth.rs asserts the consistency; the time-mean NEES printed here is
    // one correlated run, for information).
    let config = OrbitUkfConfig::seam(eop());
    let mut filter =
        OrbitUkf::from_first_fix(&config, &receiver.fix(t0, &truth.state), 1.0).expect("filter");
    let scheduler_config = SchedulerConfig {
        receiver: receiver_config(),
        policy,
        duty_budget: 0.10,
        orbit_period_s: 5802.0,
    };
    let mut scheduler = GpsScheduler::new(scheduler_config, t0).expect("scheduler");
    let fixes_per_window = match policy {
        PowerPolicy::FixedInterval {
            fixes_per_window, ..
        }
        | PowerPolicy::CovarianceDriven {
            fixes_per_window, ..
        } => fixes_per_window,
    };

    let end = t0.plus_seconds(DAY_S);
    let mut t = t0;
    let mut next_grid = t0.plus_seconds(60.0);
    let mut window_fixes: Vec<Epoch> = Vec::new();
    let mut nees_sum = 0.0;
    let (mut sum_sq, mut samples, mut max_m, mut max_sigma_m, mut fixes) =
        (0.0, 0usize, 0.0f64, 0.0f64, 0u64);
    while t < end {
        // Scheduler decision at t; policy (b) is given the predicted sigma at t + lookahead.
        let sigma =
            (scheduler.command() == PowerCommand::Off && t >= scheduler.next_event()).then(|| {
                let (_, p) = filter
                    .estimate_at(t.plus_seconds(scheduler.lookahead_s()))
                    .expect("estimate");
                position_sigma_3d_m(&p)
            });
        let was_on = scheduler.command() == PowerCommand::On;
        if scheduler.step(t, sigma).expect("scheduler step") == PowerCommand::On && !was_on {
            let first_fix = t.plus_seconds(receiver_config().ttff_s);
            window_fixes = (0..fixes_per_window)
                .map(|k| first_fix.plus_seconds(f64::from(k)))
                .collect();
            window_fixes.reverse();
        }
        let next_fix = window_fixes.last().copied();
        let t_next = [
            Some(next_grid),
            Some(scheduler.next_event()),
            next_fix,
            Some(end),
        ]
        .into_iter()
        .flatten()
        .filter(|&e| e > t)
        .min()
        .expect("a next event");
        t = t_next;
        truth.advance_to(t);
        if next_fix == Some(t) {
            window_fixes.pop();
            filter
                .update_gps(&receiver.fix(t, &truth.state))
                .expect("fix accepted");
            fixes += 1;
        } else {
            filter.predict_to(t).expect("prediction");
        }
        if t == next_grid {
            next_grid = next_grid.plus_seconds(60.0);
        }
        if t.seconds_since(t0) >= CONVERGENCE_S {
            let error = position_error_m(filter.state(), &truth.state);
            sum_sq += error * error;
            samples += 1;
            max_m = max_m.max(error);
            max_sigma_m = max_sigma_m.max(position_sigma_3d_m(filter.covariance()));
            nees_sum += nees(&(filter.state() - truth.state), filter.covariance())
                .expect("positive definite");
        }
    }
    scheduler
        .step(end, Some(0.0))
        .expect("final scheduler step");
    let report = scheduler.report();
    DayResult {
        rms_m: (sum_sq / samples as f64).sqrt(),
        max_m,
        duty: report.duty_cycle,
        energy_wh: report.energy_per_orbit_wh,
        windows: report.windows,
        fixes,
        max_sigma_m,
        mean_nees: nees_sum / samples as f64,
    }
}

#[test]
fn one_day_under_fixed_and_covariance_driven_duty() {
    // (a) thesis set-up: a window every 15 min, 35 s TTFF + 50 fixes at 1 Hz = 85 s (9.4 %).
    let a = run_day(
        PowerPolicy::FixedInterval {
            period_s: 900.0,
            fixes_per_window: 50,
        },
        1,
    );
    println!(
        "policy (a) 15 min: RMS {:.1} m, max {:.1} m, max 3D sigma {:.1} m, time-mean NEES {:.2}, duty {:.4}, {:.4} W h/orbit, {} windows, {} fixes",
        a.rms_m, a.max_m, a.max_sigma_m, a.mean_nees, a.duty, a.energy_wh, a.windows, a.fixes
    );
    // (b) power on when the predicted 3D sigma would exceed 200 m; 10 fixes per window.
    let b = run_day(
        PowerPolicy::CovarianceDriven {
            sigma_threshold_m: 200.0,
            fixes_per_window: 10,
            decision_interval_s: 60.0,
        },
        2,
    );
    println!(
        "policy (b) 200 m: RMS {:.1} m, max {:.1} m, max 3D sigma {:.1} m, time-mean NEES {:.2}, duty {:.4}, {:.4} W h/orbit, {} windows, {} fixes",
        b.rms_m, b.max_m, b.max_sigma_m, b.mean_nees, b.duty, b.energy_wh, b.windows, b.fixes
    );
    // The requirement is 1 km after convergence, for both policies. Regression bounds, 2x what
    // these seeded runs measured (`cargo test -p orbit-ukf --test orbit_accuracy -- --nocapture`):
    // policy (a) max 10.7 m, RMS 2.7 m; policy (b) max 103.8 m, RMS 25.6 m (a 10x regression of (a)
    // would still meet the requirement).
    assert!(
        a.max_m < 22.0,
        "policy (a) max error {} m (measured 10.7)",
        a.max_m
    );
    assert!(a.rms_m < 5.4, "policy (a) RMS {} m (measured 2.7)", a.rms_m);
    assert!(
        b.max_m < 210.0,
        "policy (b) max error {} m (measured 103.8)",
        b.max_m
    );
    assert!(
        b.rms_m < 52.0,
        "policy (b) RMS {} m (measured 25.6)",
        b.rms_m
    );
    // Policy (a) within its budget; (b) meets the requirement with less duty than (a).
    assert!(a.duty <= 0.10);
    assert!(
        b.duty < a.duty,
        "policy (b) duty {} not below (a) {}",
        b.duty,
        a.duty
    );
}
