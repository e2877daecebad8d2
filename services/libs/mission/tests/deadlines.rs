//! The topics' real-time deadlines (`ipc_types::Qos::deadline_ns`) against the cadence their
//! producers keep: a deadline shorter than a producer's normal silence raises false alarms.

use ipc_types::{OrbitEstimate, TopicPayload};

#[test]
fn orbit_estimate_deadline_spans_three_output_intervals() {
    let deadline_s = OrbitEstimate::TOPIC.qos.deadline_ns as f64 * 1e-9;
    assert!(
        deadline_s >= 3.0 * mission::orbit::OUTPUT_INTERVAL_S,
        "deadline {deadline_s} s, output every {} s",
        mission::orbit::OUTPUT_INTERVAL_S
    );
}
