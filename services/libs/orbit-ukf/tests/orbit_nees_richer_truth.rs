//! Statistical consistency against a truth the filter does NOT model (Bar-Shalom et al. 2001,
//! section 5.4.2): the truth is `test_support::orbit::truth_forces` (EGM96 40x40,
//! high-precision Sun and Moon, Harris-Priester drag at F10.7 = 150 sfu with Cd 2.5 and
//! 0.045 m^2, SRP with Cr 1.5 and a conical shadow) while the filter runs
//! `OrbitUkfConfig::seam` unchanged (EGM96 18x18, low-precision Sun and Moon, US76 drag with
//! Cd 2.2 and 0.039 m^2, SRP Cr 1.3 cylindrical), so the only thing covering the force-model
//! mismatch is the documented process-noise PSD.
//!
//! Each of the `RUNS` seeded runs starts from its own orbit phase (RAAN, argument of perigee
//! and mean anomaly drawn uniformly: the unmodelled geopotential terms differ along every
//! ground track, which makes the mismatch a random process across runs rather than one shared
//! bias), an initial error drawn from `P0`, and its own GPS noise. The receiver follows the
//! thesis cadence of policy (a): a window every 15 min, 35 s TTFF then 50 fixes at 1 Hz. The
//! NEES is taken once per run at t0 + 4 h, 815 s after the last fix, where the covariance is
//! largest; the mean over runs must lie in the two-sided 95 % chi-square band of docs/reference.md
//! section 8 (n = 6 dof, `RUNS` runs).

use astro::forces::ForceModel;
use nalgebra::{SMatrix, SVector};
use orbit_ukf::{OrbitError, OrbitUkf, OrbitUkfConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use std::f64::consts::TAU;
use test_support::orbit::*;
use ukf::{nees, nees_band};

const RUNS: usize = 30;
const RUN_S: f64 = 4.0 * 3600.0;
const PERIOD_S: f64 = 900.0;
const TTFF_S: f64 = 35.0;
const FIXES_PER_WINDOW: u32 = 50;

/// One run: the NEES at `RUN_S` and the 3D position error there (m).
fn run(seed: u64) -> (f64, f64) {
    let t0 = t0();
    let mut rng = ChaCha20Rng::seed_from_u64(5000 + seed);
    let (raan, argp, mean_anomaly) = (
        rng.random::<f64>() * TAU,
        rng.random::<f64>() * TAU,
        rng.random::<f64>() * TAU,
    );
    let x_true0 = keplerian_to_state(
        6_978_137.0,
        0.001,
        97.79f64.to_radians(),
        raan,
        argp,
        mean_anomaly,
    );
    let p0 = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::new(
        100.0, 100.0, 100.0, 0.01, 0.01, 0.01,
    ));
    let x_filter0 = x_true0 + gaussian6(&mut rng, &p0);
    let mut truth = Truth::new(
        ForceModel::new(&truth_forces()).expect("truth forces"),
        t0,
        x_true0,
    );
    let mut receiver = Receiver::new(seed + 77, GPS_SIGMA_POSITION_M, GPS_SIGMA_VELOCITY_M_S);
    let mut filter =
        OrbitUkf::new(&OrbitUkfConfig::seam(eop()), t0, x_filter0, p0).expect("filter");

    // Fixes of every window, and between them a prediction on a 60 s grid (as in the day run
    // of orbit_accuracy.rs): the additive process noise is added per prediction, so the
    // calibration holds for a filter predicted at least every 60 s.
    let fix_times: Vec<f64> = (0..(RUN_S / PERIOD_S) as u32)
        .flat_map(|w| {
            (0..FIXES_PER_WINDOW).map(move |k| PERIOD_S * f64::from(w) + TTFF_S + f64::from(k))
        })
        .collect();
    let mut times: Vec<f64> = (1..=(RUN_S / 60.0) as u32)
        .map(|k| 60.0 * f64::from(k))
        .chain(fix_times.iter().copied())
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    for &ts in &times {
        let t = t0.plus_seconds(ts);
        truth.advance_to(t);
        if fix_times.contains(&ts) {
            match filter.update_gps(&receiver.fix(t, &truth.state)) {
                // A consistent filter gates one good fix in 10^4 (gate 0.9999); it stays a
                // prediction and the run goes on.
                Ok(_) | Err(OrbitError::Gated { .. }) => {}
                Err(e) => panic!("fix refused: {e}"),
            }
        } else {
            filter.predict_to(t).expect("prediction");
        }
    }
    let error = filter.state() - truth.state;
    (
        nees(&error, filter.covariance()).expect("positive definite"),
        position_error_m(filter.state(), &truth.state),
    )
}

#[test]
fn mean_nees_against_the_richer_truth_is_inside_the_95_percent_band() {
    let results: Vec<(f64, f64)> = (0..RUNS as u64).map(run).collect();
    let mean_nees = results.iter().map(|r| r.0).sum::<f64>() / RUNS as f64;
    let rms_m = (results.iter().map(|r| r.1 * r.1).sum::<f64>() / RUNS as f64).sqrt();
    let (low, high) = nees_band(6, RUNS, 0.95).expect("band");
    println!(
        "richer truth, seam q = {:e} m^2/s^3: mean NEES over {RUNS} runs at t0 + 4 h {mean_nees:.3}, \
         95 % band [{low:.3}, {high:.3}]; position error RMS there {rms_m:.2} m",
        OrbitUkfConfig::seam(eop()).process_noise_psd_m2_s3
    );
    assert!(
        (low..=high).contains(&mean_nees),
        "mean NEES {mean_nees} outside [{low}, {high}]"
    );
}
