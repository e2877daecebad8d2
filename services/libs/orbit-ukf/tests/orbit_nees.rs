//! Statistical consistency (Bar-Shalom et al. 2001, section 5.4.2): over 50 seeded Monte Carlo
//! runs whose truth obeys the filter's own model (same force model plus white acceleration
//! noise of the filter's PSD, GPS noise of the filter's R), the mean NEES must lie in the 95 %
//! chi-square band of docs/reference.md section 8 (n = 6, N = 50: [5.078, 6.997]), and the mean NIS
//! of all accepted fixes in its own 95 % band (the innovation sequence of a consistent filter
//! is white, so K fixes give chi2(6K)/K).
//!
//! The force model is EGM96 8x8 with Sun and Moon (cheaper than 18x18; consistency is a
//! property of the filter's statistics, not of the force fidelity). Runs last 2 h with a GPS
//! window every 15 min (35 s TTFF + 10 fixes at 1 Hz); the NEES is taken at t0 + 2 h, after
//! 15 min of pure prediction, where the covariance is largest.

use astro::forces::{EphemerisPrecision, ForceModel, ForceModelConfig, GravityModel};
use astro::time::Epoch;
use nalgebra::{SMatrix, SVector};
use orbit_ukf::{OrbitError, OrbitUkf, process_noise};
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use test_support::orbit::*;
use ukf::{nees, nees_band};

const RUNS: usize = 50;
const Q_PSD: f64 = 1e-8;
const RUN_S: f64 = 7_200.0;

fn forces() -> ForceModelConfig {
    ForceModelConfig {
        gravity: GravityModel::Egm96 {
            degree: 8,
            order: 8,
        },
        sun: Some(EphemerisPrecision::Low),
        moon: Some(EphemerisPrecision::Low),
        drag: None,
        srp: None,
        mass_kg: 4.0,
        eop: eop(),
    }
}

/// One run: returns (NEES at the end, NIS of every accepted fix).
fn run(seed: u64) -> (f64, Vec<f64>) {
    let t0 = t0();
    let mut rng = ChaCha20Rng::seed_from_u64(1000 + seed);
    let p0 = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::new(
        100.0, 100.0, 100.0, 0.01, 0.01, 0.01,
    ));
    let x_true0 = seam_initial_state();
    let x_filter0 = x_true0 + gaussian6(&mut rng, &p0);
    let mut truth = Truth::new(ForceModel::new(&forces()).expect("forces"), t0, x_true0);
    let mut receiver = Receiver::new(seed, GPS_SIGMA_POSITION_M, GPS_SIGMA_VELOCITY_M_S);
    let mut filter =
        OrbitUkf::new(&filter_config(forces(), Q_PSD), t0, x_filter0, p0).expect("filter");

    // Time grid: every 60 s, plus 10 fixes at 1 Hz starting 35 s into each 15 min window.
    let mut times: Vec<f64> = (1..=(RUN_S / 60.0) as usize)
        .map(|k| 60.0 * k as f64)
        .collect();
    let fix_times: Vec<f64> = (0..(RUN_S / 900.0) as usize)
        .flat_map(|w| (0..10).map(move |k| 900.0 * w as f64 + 35.0 + k as f64))
        .collect();
    times.extend(&fix_times);
    times.sort_by(f64::total_cmp);

    let mut nis = Vec::new();
    let mut previous = 0.0;
    for &ts in &times {
        let t: Epoch = t0.plus_seconds(ts);
        // Truth: the filter's dynamics plus one draw of the filter's process noise.
        truth.advance_to(t);
        truth.state += gaussian6(&mut rng, &process_noise(Q_PSD, ts - previous));
        previous = ts;
        if fix_times.contains(&ts) {
            // A consistent filter's NIS is chi2(6): the 0.9999 gate rejects one good fix in
            // 10^4; such a fix's NIS still belongs in the sample mean.
            match filter.update_gps(&receiver.fix(t, &truth.state)) {
                Ok(report) => nis.push(report.nis),
                Err(OrbitError::Gated { nis: gated, .. }) => nis.push(gated),
                Err(e) => panic!("fix refused: {e}"),
            }
        } else {
            filter.predict_to(t).expect("prediction");
        }
    }
    let error = filter.state() - truth.state;
    (
        nees(&error, filter.covariance()).expect("positive definite"),
        nis,
    )
}

#[test]
fn mean_nees_and_nis_over_50_runs_are_inside_the_95_percent_band() {
    let mut nees_values = Vec::with_capacity(RUNS);
    let mut nis_values = Vec::new();
    for seed in 0..RUNS as u64 {
        let (n, mut s) = run(seed);
        nees_values.push(n);
        nis_values.append(&mut s);
    }
    let mean_nees = nees_values.iter().sum::<f64>() / RUNS as f64;
    let (low, high) = nees_band(6, RUNS, 0.95).expect("band");
    let mean_nis = nis_values.iter().sum::<f64>() / nis_values.len() as f64;
    let (nis_low, nis_high) = nees_band(6, nis_values.len(), 0.95).expect("band");
    println!(
        "mean NEES over {RUNS} runs at t0 + 2 h: {mean_nees:.3}, 95 % band [{low:.3}, {high:.3}]"
    );
    println!(
        "mean NIS over {} fixes: {mean_nis:.3}, 95 % band [{nis_low:.3}, {nis_high:.3}]",
        nis_values.len()
    );
    assert!(
        (low..=high).contains(&mean_nees),
        "mean NEES {mean_nees} outside [{low}, {high}]"
    );
    assert!(
        (nis_low..=nis_high).contains(&mean_nis),
        "mean NIS {mean_nis} outside [{nis_low}, {nis_high}]"
    );
}
