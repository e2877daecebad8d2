//! The orbit stage of the engine (implemented once, in `mission::orbit`, for the engine and the
//! `aods-orbit-ukf` service alike): `orbit-ukf`'s filter on the GPS fixes and its GPS power
//! scheduler, configured from the scenario's `[filter.orbit]` and `[gps_policy]`.
//!
//! The filter starts from the first fix (covariance: the fix's own, inflated by
//! [`mission::orbit::FIRST_FIX_INFLATION`]), takes every later fix that is at least the scenario's
//! `filter.orbit.min_fix_spacing_s` after the last one it took (prediction to its time tag and
//! update), and outputs its estimate at each fix it takes and otherwise every
//! [`mission::orbit::OUTPUT_INTERVAL_S`]; consumers between outputs extrapolate it with
//! [`mission::OrbitOutput::extrapolate`] (the attitude filter's reference vectors, the evaluation). This
//! bounds the cost to one 13-point propagation per output.
//!
//! # Why fixes are skipped
//!
//! The receiver's error is white noise plus a first-order Gauss-Markov process (SEAM: 6 m white
//! and 6 m Gauss-Markov per axis, 300 s correlation time), while `orbit-ukf` models the fix
//! error as white with covariance `R`. The 40 to 55 fixes of one 90 s power-on window share
//! nearly all of their Gauss-Markov error (correlation `exp(-55/300) = 0.83` or more), so
//! feeding them all as independent would shrink the filter's position sigma by about
//! `sqrt(40)` below its real error (mean orbit NEES in the hundreds, measured). With fixes at
//! least one correlation time apart (one per SEAM window, windows 900 s apart: correlation
//! `exp(-3) = 0.05`) and `R` per axis the root-sum-square of the white and Gauss-Markov sigmas
//! (`filter.orbit.r_position_m`, `r_velocity_m_s`), the white model is honest. The cost is the
//! white-noise averaging within a window (6 m / sqrt(40) = 0.9 m) that a filter with
//! Gauss-Markov states would keep; `orbit-ukf` has no such states.

pub use mission::orbit::OrbitStage;

#[cfg(test)]
mod tests {
    use astro::forces::ForceModel;
    use astro::integrators::propagate_fixed;
    use mission::orbit_config;
    use nalgebra::SVector;
    use sim::Scenario;
    use sim::truth::Truth;

    /// Gap between GPS windows of the SEAM scenario, s (`gps_policy.period_s`).
    const GAP_S: f64 = 900.0;

    /// The scenario's process noise against the error it stands for: the filter's force model
    /// is propagated for one GPS gap from true states along an orbit and compared with the
    /// richer truth (EGM96 40x40, Harris-Priester, accurate Sun and Moon, conical SRP). For
    /// white acceleration noise of PSD `q` the position error variance per axis after `T` is
    /// `q T^3 / 3` (Bar-Shalom et al. 2001, eq. 6.2.3-8), so `q_est = 3 <e^2> / T^3`. The
    /// white-noise model of a deterministic, orbit-correlated error holds only to a factor of a
    /// few, so the scenario's `q` must lie within a factor 3 of `q_est`; the measured values
    /// are printed.
    #[test]
    fn scenario_process_noise_matches_the_truth_model_difference() {
        let scenario = Scenario::default_seam().expect("built-in scenario");
        let epoch = scenario.epoch().expect("epoch");
        let config = orbit_config(&scenario).expect("orbit config");
        let forces = ForceModel::new(&config.forces).expect("filter force model");
        let mut truth = Truth::new(&scenario).expect("truth");
        let period_s = super::super::orbital_period_s(&scenario);
        let mut sum_sq = 0.0;
        let mut samples = 0_u32;
        let mut t0_s = 0.0;
        while t0_s + GAP_S <= period_s + 1.0 {
            let t0 = epoch.plus_seconds(t0_s);
            truth.advance_to(t0).expect("truth");
            let start = truth.state();
            let end = truth.state_at(t0.plus_seconds(GAP_S)).expect("truth");
            let mut x0 = SVector::<f64, 6>::zeros();
            x0.fixed_rows_mut::<3>(0).copy_from(&start.r_eci_m);
            x0.fixed_rows_mut::<3>(3).copy_from(&start.v_eci_m_s);
            let mut derivative = |t_s: f64, x: &SVector<f64, 6>| {
                let env = forces.environment(t0.plus_seconds(t_s));
                let r = x.fixed_rows::<3>(0).into_owned();
                let v = x.fixed_rows::<3>(3).into_owned();
                let mut dx = SVector::<f64, 6>::zeros();
                dx.fixed_rows_mut::<3>(0).copy_from(&v);
                dx.fixed_rows_mut::<3>(3)
                    .copy_from(&forces.accel_eci(&env, &r, &v));
                dx
            };
            let x1 = propagate_fixed(
                config.tableau,
                &mut derivative,
                0.0,
                &x0,
                GAP_S,
                config.max_step_s,
            )
            .expect("filter model propagation");
            let e = x1.fixed_rows::<3>(0) - end.r_eci_m;
            sum_sq += e.norm_squared() / 3.0;
            samples += 1;
            t0_s += 300.0;
        }
        let q_est = 3.0 * (sum_sq / f64::from(samples)) / GAP_S.powi(3);
        let q = scenario.filter.orbit.q_accel_m2_s3;
        println!(
            "{samples} gaps of {GAP_S} s: rms position error per axis {:.3} m, q_est {q_est:.3e}, \
             scenario q {q:.3e} m^2/s^3",
            (sum_sq / f64::from(samples)).sqrt()
        );
        assert!(
            q > q_est / 3.0 && q < 3.0 * q_est,
            "q {q:e} vs q_est {q_est:e}"
        );
    }
}
