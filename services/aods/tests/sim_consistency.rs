//! Statistical consistency of the engine's orbit filter against the richer truth (EGM96 40x40,
//! Harris-Priester, accurate Sun and Moon, conical SRP; GPS error white plus Gauss-Markov):
//! the mean NEES (6 dof) and the mean NIS of the GPS fixes over 25 seeded runs of the default
//! scenario must lie in the two-sided 95 % chi-square band of docs/reference.md section 8,
//! `[chi2_{25*6}(0.025) / 25, chi2_{25*6}(0.975) / 25] = [4.719, 7.432]`.
//!
//! Each run is two orbits with the statistics after the default 1800 s convergence time
//! (about 1000 NEES samples and 7 fixes per run). The band is that of 25 independent NEES
//! samples; each run's value is a time mean of correlated samples, whose spread is no larger,
//! so the band is generous in its width but not in its centre.
//! Only the magnetometer feeds the attitude filter (the orbit filter does not see the attitude
//! sensors), which keeps the 25 runs to about 15 s on two cores.
//!
//! Measured (seeds 1..=25, all sensors, 2 orbits): mean NEES 370 before the engine skipped the
//! fixes that share the receiver's Gauss-Markov error and before the scenario's process noise
//! was measured (q = 1e-11, every fix as white noise), 5.27 after.

use std::process::Command;
use std::sync::Mutex;
use std::thread;

const RUNS: u64 = 25;
const STATE_DOF: usize = 6;
const WORKERS: u64 = 2;

fn aods_sim(seed: u64) -> serde_json::Value {
    let seed = seed.to_string();
    let output = Command::new(env!("CARGO_BIN_EXE_aods"))
        .args([
            "sim",
            "--duration-orbits",
            "2",
            "--sensors",
            "mag",
            "--seed",
            &seed,
            "--json",
        ])
        .output()
        .expect("aods runs");
    assert!(
        output.status.success(),
        "aods sim --seed {seed} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("one JSON object on stdout")
}

fn mean_of(summary: &serde_json::Value, key: &str) -> f64 {
    summary[key]["mean"]
        .as_f64()
        .unwrap_or_else(|| panic!("{key}.mean is not a number in {summary}"))
}

#[test]
fn orbit_nees_and_nis_over_25_seeded_runs_lie_in_the_95_percent_band() {
    let summaries = Mutex::new(Vec::new());
    thread::scope(|scope| {
        for worker in 0..WORKERS {
            let summaries = &summaries;
            scope.spawn(move || {
                for seed in (1..=RUNS).filter(|s| s % WORKERS == worker) {
                    let summary = aods_sim(seed);
                    summaries.lock().expect("no poisoned lock").push(summary);
                }
            });
        }
    });
    let summaries = summaries.into_inner().expect("no poisoned lock");
    assert_eq!(summaries.len() as u64, RUNS);
    let n = RUNS as f64;
    let nees = summaries
        .iter()
        .map(|s| mean_of(s, "orbit_nees"))
        .sum::<f64>()
        / n;
    let nis = summaries
        .iter()
        .map(|s| mean_of(s, "orbit_nis"))
        .sum::<f64>()
        / n;
    let position_ms = summaries
        .iter()
        .map(|s| {
            s["position_error_m"]["rms"]
                .as_f64()
                .expect("position RMS")
                .powi(2)
        })
        .sum::<f64>()
        / n;
    let dof = RUNS as usize * STATE_DOF;
    let low = ukf::chi2_quantile(dof, 0.025).expect("quantile") / n;
    let high = ukf::chi2_quantile(dof, 0.975).expect("quantile") / n;
    println!(
        "{RUNS} runs of 2 orbits: mean orbit NEES {nees:.3}, mean GPS NIS {nis:.3}, band \
         [{low:.3}, {high:.3}]; position RMS over all runs {:.2} m",
        position_ms.sqrt()
    );
    // docs/reference.md section 8 gives the same band to three decimals.
    assert!((low - 4.719).abs() < 1e-3 && (high - 7.432).abs() < 1e-3);
    assert!(
        (low..=high).contains(&nees),
        "mean orbit NEES {nees} outside [{low}, {high}]"
    );
    assert!(
        (low..=high).contains(&nis),
        "mean GPS NIS {nis} outside [{low}, {high}]"
    );
    // Regression bound, 2x the 13.50 m RMS over the 25 seeded runs measured with
    // `cargo test -p aods --test sim_consistency -- --nocapture`.
    assert!(
        position_ms.sqrt() < 27.0,
        "position RMS over all runs {} m (measured 13.50)",
        position_ms.sqrt()
    );
}
