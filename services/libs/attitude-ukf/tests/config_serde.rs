//! The configuration through serde (TOML, the format of the deployment configuration): a
//! lossless round trip of the SEAM defaults, the tableau by name, unknown fields refused, and
//! a deserialised out-of-range value still refused by the filter's validation.

use astro::integrators::Tableau;
use attitude_ukf::{AttitudeConfig, AttitudeError, AttitudeUkf};

#[test]
fn seam_config_round_trips_through_toml() {
    let seam = AttitudeConfig::seam();
    let text = toml::to_string(&seam).expect("serialisable");
    assert!(text.contains("integrator = \"dp87\""), "{text}");
    // f64 values are written in shortest round-trip form, so the copy is bit-identical.
    let back: AttitudeConfig = toml::from_str(&text).expect("deserialisable");
    assert_eq!(back, seam);
}

#[test]
fn tableau_by_name_unknown_fields_and_validation() {
    let mut table: toml::Table =
        toml::from_str(&toml::to_string(&AttitudeConfig::seam()).expect("serialisable"))
            .expect("a table");
    table.insert("integrator".into(), "rkf78".into());
    let rkf: AttitudeConfig = table.clone().try_into().expect("rkf78 is a tableau");
    assert_eq!(rkf.integrator, Tableau::Rkf78);

    let mut misspelt = table.clone();
    misspelt.insert("integrator".into(), "rk4".into());
    assert!(misspelt.try_into::<AttitudeConfig>().is_err());

    let mut unknown = table.clone();
    unknown.insert("gyro_sigma_rad_s".into(), 1e-4.into());
    let err = unknown
        .try_into::<AttitudeConfig>()
        .expect_err("unknown field refused");
    assert!(err.to_string().contains("gyro_sigma_rad_s"), "{err}");

    // Serde only parses: a 0.1 ms step is read, then refused by the filter's validation.
    let mut tiny_step = table;
    tiny_step.insert("integrator_max_step_s".into(), 1e-4.into());
    let cfg: AttitudeConfig = tiny_step.try_into().expect("parses");
    assert!(matches!(
        AttitudeUkf::new(&cfg),
        Err(AttitudeError::OutOfRange {
            what: "integrator_max_step_s",
            ..
        })
    ));
}
