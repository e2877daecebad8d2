//! A warm restart loses nothing: both filter stages replaced at a step by new stages that
//! resume from the old ones' checkpoints (through the bus payloads and back, as the filter
//! processes store and restore them) continue exactly as the uninterrupted run does, to the
//! bit. The restarts land with the attitude filter running and the orbit filter between GPS
//! windows, inside a window (receiver on, fixes arriving), and right after one.

use engine::{Engine, RunSpec, SensorSet};
use mission::Scenario;

/// Steps before which both filter stages are restarted (s since the epoch, 1 s steps): the
/// default scenario's first window is on from 0 to 85 s, its second from 900 to 985 s.
const RESTARTS: [u64; 5] = [60, 300, 930, 986, 1_250];
/// Run length, s.
const DURATION_S: f64 = 1_400.0;

fn engine() -> Engine {
    let scenario = Scenario::default_seam().expect("built-in scenario");
    let spec = RunSpec::new(scenario, Some(3), Some(DURATION_S), SensorSet::ALL, 0.0);
    Engine::new(spec).expect("engine")
}

#[test]
fn both_filters_resumed_from_their_checkpoints_continue_to_the_bit() {
    let mut uninterrupted = engine();
    let mut restarted = engine();
    let mut compared = 0;
    for k in 0..uninterrupted.step_count() {
        if RESTARTS.contains(&k) {
            let now = restarted.step_time(k);
            restarted.warm_restart(now).expect("both stages resume");
        }
        let a = uninterrupted.step(k).expect("step");
        let b = restarted.step(k).expect("step");
        // Debug prints every f64 in its shortest round-trip form: equal text, equal bits (and
        // NaN, the "no estimate" of the records, compares equal).
        assert_eq!(
            format!("{:?}", uninterrupted.orbit().checkpoint()),
            format!("{:?}", restarted.orbit().checkpoint()),
            "orbit stage after step {k}"
        );
        assert_eq!(
            format!("{:?}", uninterrupted.attitude().checkpoint()),
            format!("{:?}", restarted.attitude().checkpoint()),
            "attitude stage after step {k}"
        );
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "step {k}");
        compared += 1;
    }
    assert_eq!(compared, 1_401);
    assert_eq!(
        format!("{:?}", uninterrupted.counters()),
        format!("{:?}", restarted.counters())
    );
    // The restarts did carry state: the orbit filter had taken fixes and the attitude filter
    // had started before the first one.
    assert!(restarted.counters().gps_fixes_used >= 2);
}
