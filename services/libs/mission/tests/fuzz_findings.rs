//! Findings of the fuzzed-input tests (`services/bus/tests/fuzz_inputs.rs`) in the stages of
//! this crate, each as the test of the behaviour that is wanted (fixed since).

use astro::frames::state_gcrf_to_itrf;
use astro::time::Epoch;
use mission::{OrbitStage, Scenario};
use nalgebra::Vector3;
use orbit_ukf::GpsMeasurement;

/// A plausible GPS fix (a 600 km circular polar orbit, Keplerian) valid at `state_t`, tagged
/// with the GPS time `tag_t`.
fn fix(scenario: &Scenario, epoch: Epoch, state_t: Epoch, tag_t: Epoch) -> GpsMeasurement {
    let mu = 3.986_004_418e14;
    let a: f64 = 6_978_137.0;
    let n = (mu / a.powi(3)).sqrt();
    let u = n * state_t.seconds_since(epoch);
    let r = Vector3::new(a * u.cos(), 0.0, a * u.sin());
    let v = Vector3::new(-a * n * u.sin(), 0.0, a * n * u.cos());
    let (r_ecef_m, v_ecef_m_s) = state_gcrf_to_itrf(state_t, &scenario.earth_orientation(), &r, &v);
    GpsMeasurement {
        gps_time_s: tag_t.gps_seconds(),
        r_ecef_m,
        v_ecef_m_s,
    }
}

/// Finding (fuzz_inputs, orbit-ukf), fixed by `FIX_AHEAD_TOLERANCE_S`: the orbit stage trusted
/// a fix's GPS time tag without
/// comparing it with the step time. A plausible first fix whose tag is 900 s ahead of the
/// step (a fix of the next GPS window delivered now: acquisition checks the tag against the
/// latch time, but nothing on the orbit service's own input path does) starts the filter 900 s
/// in the future (`mission/src/orbit.rs` `try_step`, `OrbitUkf::from_first_fix`), and then
/// every step is refused ("orbit filter prediction: time goes backwards") and every genuine
/// fix is skipped (its tag is before the last fix taken, `spaced`) until the step time has
/// caught up with the bad tag: the stage stays wedged for the whole 900 s, and for any
/// finite tag error up to `max_time_jump_s`. Wanted: such a fix is refused and counted, and
/// the genuine fixes that follow start the filter.
#[test]
fn a_first_fix_dated_ahead_does_not_wedge_the_orbit_stage() {
    let scenario = Scenario::default_seam().expect("seam");
    let epoch = scenario.epoch().expect("epoch");
    let mut stage = OrbitStage::new(&scenario, epoch).expect("stage");
    let t0 = epoch.plus_seconds(100.0);
    let ahead = t0.plus_seconds(900.0);
    // Before the fix this step was already refused: the filter started at `ahead`, and the
    // output of the step was a prediction back to `t0`.
    stage.step(t0, Some(&fix(&scenario, epoch, ahead, ahead)));
    let mut refused = 0;
    for k in 1..=120 {
        let t = t0.plus_seconds(f64::from(k));
        let step = stage.step(t, Some(&fix(&scenario, epoch, t, t)));
        refused += u32::from(step.refused.is_some());
    }
    // The bad fix refused and counted, the next genuine one starts the filter, which then
    // outputs at its 10 s cadence up to the last step.
    let last = stage.last_output().map(|o| o.t).expect("an output");
    let fixes = stage.fixes();
    assert_eq!(
        refused, 0,
        "steps refused after the bad fix; fixes {fixes:?}"
    );
    assert_eq!((fixes.refused, fixes.used), (1, 1), "{fixes:?}");
    let behind = t0.plus_seconds(120.0).seconds_since(last);
    assert!(
        (0.0..mission::orbit::OUTPUT_INTERVAL_S).contains(&behind),
        "last output {behind} s before the last step"
    );
}
