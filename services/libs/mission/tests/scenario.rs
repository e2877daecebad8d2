//! Scenario loading and validation.

use mission::MissionError;
use mission::scenario::{Scenario, sun_synchronous_inclination_deg};

const SEAM_TOML: &str = include_str!("../../../../deploy/scenarios/seam.toml");

/// Replaces exactly one occurrence of `from` in the SEAM text (fails the test otherwise, so a
/// test cannot silently check the unmodified file).
fn seam_with(from: &str, to: &str) -> String {
    assert_eq!(
        SEAM_TOML.matches(from).count(),
        1,
        "pattern {from:?} must occur once"
    );
    SEAM_TOML.replace(from, to)
}

fn invalid_field(text: &str) -> (String, String) {
    match Scenario::from_toml_str(text) {
        Err(MissionError::InvalidField { field, reason }) => (field, reason),
        other => panic!("expected InvalidField, got {other:?}"),
    }
}

#[test]
fn default_scenario_loads_by_every_route() {
    let by_default = Scenario::default_seam().expect("compiled-in seam.toml is valid");
    let by_name = Scenario::load("seam").expect("load by name");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../deploy/scenarios/seam.toml"
    );
    let by_path = Scenario::load(path).expect("load by path");
    assert_eq!(by_default, by_name);
    assert_eq!(by_default, by_path);
    assert_eq!(by_default.name, "seam");
    assert_eq!(by_default.orbit.altitude_km, 600.0);
    assert_eq!(by_default.orbit.ltan_h, 21.0);
    assert!(Scenario::builtin_names().any(|n| n == "seam"));
}

#[test]
fn unknown_scenario_name_is_refused() {
    assert_eq!(
        Scenario::load("no-such-scenario"),
        Err(MissionError::UnknownScenario("no-such-scenario".into()))
    );
}

/// Published sun-synchronous inclinations for circular orbits (Larson and Wertz, Space Mission
/// Analysis and Design, 3rd ed., sec. 6.2.2 / Vallado 2013 Fig. 11-9: 600 km 97.79 deg,
/// 800 km 98.60 deg). The tolerance 0.01 deg is the precision of the published values.
#[test]
fn sun_synchronous_inclination_matches_published_values() {
    let r = 6_378_136.3;
    assert!((sun_synchronous_inclination_deg(r + 600e3, 0.0) - 97.79).abs() < 0.01);
    assert!((sun_synchronous_inclination_deg(r + 800e3, 0.0) - 98.60).abs() < 0.01);
    let seam = Scenario::default_seam().expect("valid");
    assert!(
        seam.orbit.inclination_deg.is_none(),
        "SEAM uses the derived value"
    );
    assert!((seam.inclination_deg() - 97.79).abs() < 0.01);
}

#[test]
fn out_of_range_values_name_their_field() {
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            "altitude_km = 600.0",
            "altitude_km = 50.0",
            "orbit.altitude_km",
            "must be in (100, 2000]",
        ),
        (
            "mass_kg = 4.0",
            "mass_kg = -4.0",
            "spacecraft.mass_kg",
            "must be in (0, 100]",
        ),
        (
            "ltan_h = 21.0",
            "ltan_h = 24.5",
            "orbit.ltan_h",
            "must be in [0, 24)",
        ),
        (
            "q_body_from_eci = [0.8, 0.4, -0.2, 0.4]",
            "q_body_from_eci = [0.8, 0.4, -0.2, 0.5]",
            "initial_attitude.q_body_from_eci",
            "must be a unit quaternion [w, x, y, z] (norm within 1e-6 of 1)",
        ),
        (
            "inertia_kg_m2 = [[0.040, 0.0, 0.0], [0.0, 0.189, 0.0], [0.0, 0.0, 0.155]]",
            "inertia_kg_m2 = [[0.040, 0.0, 0.0], [0.0, 0.189, 0.0], [0.0, 0.0, 0.5]]",
            "spacecraft.inertia_kg_m2",
            "principal moments violate the triangle inequality (not a physical body)",
        ),
        (
            "inertia_kg_m2 = [[0.040, 0.0, 0.0], [0.0, 0.189, 0.0], [0.0, 0.0, 0.155]]",
            "inertia_kg_m2 = [[0.040, 0.01, 0.0], [0.0, 0.189, 0.0], [0.0, 0.0, 0.155]]",
            "spacecraft.inertia_kg_m2",
            "must be symmetric",
        ),
        (
            "gravity_degree = 40",
            "gravity_degree = 18",
            "truth.gravity_degree",
            "must be in [36, 70] (the truth must be richer than the filter's 18x18)",
        ),
        (
            "{ name = \"-Z body\",  normal = [0.0, 0.0, -1.0] }",
            "{ name = \"-Z body\",  normal = [0.0, 0.0, -2.0] }",
            "sensors.sun.faces[5].normal",
            "must be a unit vector (norm within 1e-3 of 1)",
        ),
        (
            "range_nt = 64000.0",
            "range_nt = nan",
            "sensors.magnetometer.range_nt",
            "must be in (0, 1000000]",
        ),
        (
            "igrf_degree = 13",
            "igrf_degree = 14",
            "sensors.magnetometer.igrf_degree",
            "must be in [1, 13]",
        ),
        (
            "max_rate_deg_s = 1.0",
            "max_rate_deg_s = 0.0",
            "sensors.star_tracker_boom.max_rate_deg_s",
            "must be in (0, 30]",
        ),
        (
            "ttff_max_s = 50.0",
            "ttff_max_s = 20.0",
            "sensors.gps.ttff_max_s",
            "must be in [35, 3600]",
        ),
        (
            "gate_probability = 0.999\n",
            "gate_probability = 1.0\n",
            "filter.attitude.gate_probability",
            "must be in (0, 1)",
        ),
        (
            "on_duration_s = 90.0",
            "on_duration_s = 200.0",
            "gps_policy.on_duration_s",
            "on_duration_s / period_s exceeds gps_policy.max_duty_cycle",
        ),
        (
            "on_duration_s = 90.0",
            "on_duration_s = 45.0",
            "gps_policy.on_duration_s",
            "must exceed sensors.gps.ttff_max_s, or a power-on may never get a fix",
        ),
    ];
    for (from, to, field, reason) in cases {
        let (got_field, got_reason) = invalid_field(&seam_with(from, to));
        assert_eq!(
            (got_field.as_str(), got_reason.as_str()),
            (*field, *reason),
            "case {to}"
        );
    }
    // A force list astro cannot parse is refused, naming the field.
    let (field, _) = invalid_field(&seam_with(
        "force_model = \"egm96:18,sun,moon,drag,srp\"",
        "force_model = \"egm96:18,sun,jupiter\"",
    ));
    assert_eq!(field, "filter.orbit.force_model");
    // A malformed epoch is refused, naming the field.
    let (field, _) = invalid_field(&seam_with(
        "epoch_utc = \"2026-03-20T00:00:00Z\"",
        "epoch_utc = \"2026-02-30T00:00:00Z\"",
    ));
    assert_eq!(field, "epoch_utc");
    let (field, reason) = invalid_field(&seam_with(
        "epoch_utc = \"2026-03-20T00:00:00Z\"",
        "epoch_utc = \"2031-03-20T00:00:00Z\"",
    ));
    assert_eq!(field, "epoch_utc", "{reason}");
    // The Display form is "field: reason", as an operator would read it.
    let err = Scenario::from_toml_str(&seam_with("altitude_km = 600.0", "altitude_km = 50.0"))
        .expect_err("invalid");
    assert_eq!(err.to_string(), "orbit.altitude_km: must be in (100, 2000]");
}

#[test]
fn schema_errors_name_the_offending_key() {
    // Unknown field.
    let text = seam_with("cd = 2.2", "cd = 2.2\ncdd = 2.2");
    match Scenario::from_toml_str(&text) {
        Err(MissionError::ScenarioSyntax(msg)) => assert!(msg.contains("cdd"), "{msg}"),
        other => panic!("expected ScenarioSyntax, got {other:?}"),
    }
    // Missing field.
    let text = seam_with("cr = 1.3\n", "");
    match Scenario::from_toml_str(&text) {
        Err(MissionError::ScenarioSyntax(msg)) => assert!(msg.contains("cr"), "{msg}"),
        other => panic!("expected ScenarioSyntax, got {other:?}"),
    }
    // Wrong number of sun sensors.
    let text = seam_with("  { name = \"+X wing\",  normal = [1.0, 0.0, 0.0] },\n", "");
    assert!(matches!(
        Scenario::from_toml_str(&text),
        Err(MissionError::ScenarioSyntax(_))
    ));
    // Unknown GPS policy mode.
    let text = seam_with("mode = \"fixed_interval\"", "mode = \"sometimes\"");
    match Scenario::from_toml_str(&text) {
        Err(MissionError::ScenarioSyntax(msg)) => assert!(msg.contains("sometimes"), "{msg}"),
        other => panic!("expected ScenarioSyntax, got {other:?}"),
    }
}

#[test]
fn tumble_rate_scales_the_initial_rate_and_keeps_its_direction() {
    let seam = Scenario::default_seam().expect("seam");
    let w0 = nalgebra::Vector3::from(seam.initial_attitude.w_body_deg_s);
    let slow = seam.with_tumble_rate(0.1).expect("0.1 deg/s");
    let w = nalgebra::Vector3::from(slow.initial_attitude.w_body_deg_s);
    assert!((w.norm() - 0.1).abs() < 1e-15, "|w| = {}", w.norm());
    assert!((w.normalize() - w0.normalize()).amax() < 1e-15);
    let mut rest = slow.clone();
    rest.initial_attitude = seam.initial_attitude.clone();
    assert_eq!(rest, seam, "only the rate changes");
    let still = seam.with_tumble_rate(0.0).expect("0 deg/s");
    assert_eq!(still.initial_attitude.w_body_deg_s, [0.0; 3]);
    for bad in [-0.1, f64::NAN, f64::INFINITY, 100.0] {
        let e = seam.with_tumble_rate(bad).expect_err("refused");
        assert!(
            e.to_string().contains("initial_attitude.w_body_deg_s"),
            "{e}"
        );
    }
}

/// Found by the scenario fuzzer (`services/bus/tests/fuzz_scenario.rs`): a sampling period or
/// a truth step that rounds to 0 ns on the time grid was accepted, and the simulator's
/// schedules then never advanced (`sim::World::step` did not return).
#[test]
fn periods_below_a_millisecond_are_refused() {
    for (from, to, field) in [
        (
            "period_s = 1.0\nnoise_sigma_nt",
            "period_s = 2.4e-295\nnoise_sigma_nt",
            "sensors.magnetometer.period_s",
        ),
        (
            "max_step_s = 10.0",
            "max_step_s = 5e-324",
            "truth.max_step_s",
        ),
    ] {
        let (got, reason) = invalid_field(&seam_with(from, to));
        assert_eq!(got, field);
        assert!(reason.contains("0.001"), "{reason}");
    }
}
