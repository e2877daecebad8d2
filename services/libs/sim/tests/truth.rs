//! Truth dynamics: initial orbit, agreement with an independent propagator (satkit) and with
//! astro's fixed-step propagation of the same force model, and torque-free conservation.

use astro::forces::{
    EphemerisPrecision, ForceModel, ForceModelConfig, GravityModel, ShadowModel, Srp,
};
use astro::frames::EarthOrientation;
use astro::integrators::{AdaptiveOptions, Tableau, propagate_fixed};
use astro::time::Epoch;
use nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use serde_json::Value;
use sim::Scenario;
use sim::attitude::RigidBody;
use sim::truth::{AttitudeModel, Truth, TruthState, initial_orbit};

/// satkit 0.24.1 / satkit-data 0.9.0 propagations of the SEAM orbit (EGM96 18x18, with and
/// without Sun and Moon; adaptive RKV9(8) at rel 1e-14), written by
/// `scripts/gen_propagation_vectors.py` for the astro crate's own test; read here unchanged.
const SATKIT: &str = include_str!("../../astro/testdata/prop_seam_satkit.json");

fn vec3(v: &Value) -> Vector3<f64> {
    let c = |i: usize| v[i].as_f64().expect("number");
    Vector3::new(c(0), c(1), c(2))
}

fn seam_attitude_model(torques: bool) -> AttitudeModel {
    let mut scenario = Scenario::default_seam().expect("valid");
    scenario.truth.disturbance_torques = torques;
    AttitudeModel::from_scenario(&scenario).expect("valid inertia")
}

/// The default scenario's initial orbit: radius EGM96 R + 600 km, circular speed, the
/// sun-synchronous inclination, and RAAN = RA_sun + 135 deg. satkit's generator derived the
/// RAAN from its own Sun (134.10160 deg); ours, from VSOP87D, is 18 arcsec larger (134.10654):
/// about the annual aberration (20.5 arcsec), which suggests satkit's Sun call is apparent
/// rather than geometric. 0.01 deg (36 arcsec, 2.4 s of local time) bounds the difference;
/// both are far inside the meaning of "LTAN 21:00".
#[test]
fn initial_orbit_is_the_seam_orbit() {
    let scenario = Scenario::default_seam().expect("valid");
    let doc: Value = serde_json::from_str(SATKIT).expect("json");
    let epoch = scenario.epoch().expect("epoch");
    let (r, v) = initial_orbit(&scenario, epoch);
    let a = astro::gravity::EGM96_RADIUS + 600e3;
    assert!((r.norm() - a).abs() < 1e-6);
    assert!((v.norm() - (astro::gravity::EGM96_GM / a).sqrt()).abs() < 1e-9);
    assert!(r.dot(&v).abs() < 1e-3 * r.norm(), "circular: r . v = 0");
    let h = r.cross(&v);
    let inclination = (h.z / h.norm()).acos().to_degrees();
    assert!((inclination - 97.7877).abs() < 1e-3, "{inclination}");
    assert!(r.z.abs() < 1e-6, "starts at the ascending node");
    let raan = r.y.atan2(r.x).to_degrees().rem_euclid(360.0);
    let satkit_raan = doc["raan_deg"].as_f64().expect("raan");
    assert!((raan - satkit_raan).abs() < 0.01, "{raan} vs {satkit_raan}");
}

/// The 13-state truth, with all disturbance torques on, reproduces satkit's orbit when given
/// satkit's force model (EGM96 18x18, Sun and Moon point masses, and SRP with the conical shadow
/// where the vector file has that case) and initial state. astro's own 6-state comparison measured
/// 1.2 mm / 2.8 mm after a day; the truth integrates the attitude in the same adaptive steps, which
/// changes the step sequence but not the accuracy. Measured over the first 6 hours: 0.20 mm
/// (gravity), 0.48 mm (+ Sun, Moon), 5.6 mm (+ SRP, where the two programs' solar-pressure
/// constants and shadow geometry differ slightly). Held per case to 2x what `cargo test -p sim
/// --test truth -- --nocapture` measured (0.196 mm, 0.479 mm, 5.63 mm): 0.4 mm, 1 mm, and 1 cm for
/// SRP (already within 2x), as regression bounds.
#[test]
fn truth_orbit_matches_satkit_with_matched_forces() {
    let doc: Value = serde_json::from_str(SATKIT).expect("json");
    let t0 = Epoch::from_utc_iso(doc["epoch_utc"].as_str().expect("epoch")).expect("valid");
    let eop = &doc["eop_at_epoch"];
    let eop = EarthOrientation {
        ut1_utc_s: eop["ut1_utc_s"].as_f64().expect("ut1"),
        xp_rad: eop["xp_rad"].as_f64().expect("xp"),
        yp_rad: eop["yp_rad"].as_f64().expect("yp"),
    };
    for case in doc["cases"].as_array().expect("cases") {
        let body = case["sun"]
            .as_bool()
            .expect("flag")
            .then_some(EphemerisPrecision::High);
        // A case with SRP carries its parameters (satkit's conical shadow, as the truth's).
        let srp = case.get("srp").map(|p| {
            assert_eq!(
                p["shadow"].as_str(),
                Some("conical"),
                "the truth's shadow model"
            );
            Srp {
                cr: p["cr"].as_f64().expect("cr"),
                area_m2: p["area_m2"].as_f64().expect("area"),
                shadow: ShadowModel::Conical,
            }
        });
        let mass_kg = case
            .get("srp")
            .map_or(4.0, |p| p["mass_kg"].as_f64().expect("mass"));
        let forces = ForceModelConfig {
            gravity: GravityModel::Egm96 {
                degree: 18,
                order: 18,
            },
            sun: body,
            moon: body,
            drag: None,
            srp,
            mass_kg,
            eop,
        };
        let initial = TruthState {
            t: t0,
            r_eci_m: vec3(&doc["initial"]["eci_m"]),
            v_eci_m_s: vec3(&doc["initial"]["eci_m_s"]),
            q_body_from_eci: UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            w_body_rad_s: Vector3::new(0.005, -0.007, 0.009),
        };
        let options = AdaptiveOptions {
            rel_tol: 1e-12,
            abs_tol: 1e-12,
            initial_step_s: 10.0,
            max_step_s: 10.0,
            ..AdaptiveOptions::default()
        };
        let mut truth =
            Truth::from_parts(initial, &forces, seam_attitude_model(true), 150.0, options)
                .expect("truth");
        let mut worst = 0.0_f64;
        for s in case["states"].as_array().expect("states").iter().take(6) {
            let t = t0.plus_seconds(s["t_s"].as_f64().expect("t"));
            truth.advance_to(t).expect("propagates");
            let x = truth.state();
            worst = worst.max((x.r_eci_m - vec3(&s["eci_m"])).norm());
            // 1e-5 m/s: the velocity counterpart of 1 cm at orbital rate (1.1e-3 rad/s).
            assert!((x.v_eci_m_s - vec3(&s["eci_m_s"])).norm() < 1e-5);
        }
        println!(
            "{}: worst position difference to satkit over 6 h {worst:.2e} m",
            case["name"]
        );
        let limit_m = match case["name"].as_str().expect("case name") {
            "egm96_18x18" => 4e-4,
            "egm96_18x18_sun_moon" => 1e-3,
            _ => 0.01,
        };
        assert!(worst < limit_m, "{}: {worst} m", case["name"]);
    }
}

/// The full truth orbit (EGM96 40x40, high-precision Sun and Moon, Harris-Priester drag,
/// conical-shadow SRP) against astro's fixed-step RKF7(8) at 10 s with the same force model, over
/// one orbit (5800 s). Both are integration-error limited (< 0.3 mm per day at 30 s per astro's
/// two-body test). Measured 1.44e-5 m with `cargo test -p sim --test truth -- --nocapture`; held to
/// 3e-5 m, 2x that, as a regression bound (the adaptive steps at rel 1e-12 have room to change the
/// figure only within it).
#[test]
fn truth_orbit_matches_fixed_step_propagation_of_the_same_forces() {
    let scenario = Scenario::default_seam().expect("valid");
    let mut truth = Truth::new(&scenario).expect("truth");
    let t0 = truth.time();
    let x0 = truth.state();
    let model = ForceModel::new(&truth.force_model_config()).expect("forces");
    let mut rhs = |t_s: f64, x: &SVector<f64, 6>| {
        let env = model.environment(t0.plus_seconds(t_s));
        let r = x.fixed_rows::<3>(0).into_owned();
        let v = x.fixed_rows::<3>(3).into_owned();
        let a = model.accel_eci(&env, &r, &v);
        SVector::<f64, 6>::new(v.x, v.y, v.z, a.x, a.y, a.z)
    };
    let r0 = x0.r_eci_m;
    let v0 = x0.v_eci_m_s;
    let xf = SVector::<f64, 6>::new(r0.x, r0.y, r0.z, v0.x, v0.y, v0.z);
    let xf = propagate_fixed(Tableau::Rkf78, &mut rhs, 0.0, &xf, 5800.0, 10.0).expect("fixed");
    truth.advance_to(t0.plus_seconds(5800.0)).expect("truth");
    let dr = (truth.state().r_eci_m - xf.fixed_rows::<3>(0).into_owned()).norm();
    println!("truth vs fixed-step after one orbit: {dr:.2e} m");
    assert!(dr < 3e-5, "{dr} m (measured 1.44e-5)");
}

/// With the disturbance torques off the truth's attitude is a free rigid body: over one orbit
/// in 1 s steps (as the world drives it), kinetic energy and the inertial angular momentum
/// vector are conserved to 1e-9 relative (5800 renormalisations of the quaternion, each a
/// change of < 1e-13, and the integrator's error at rel 1e-12).
#[test]
fn torque_free_truth_conserves_energy_and_momentum() {
    let mut scenario = Scenario::default_seam().expect("valid");
    scenario.truth.disturbance_torques = false;
    scenario.initial_attitude.w_body_deg_s = [2.0, -3.0, 4.0];
    let mut truth = Truth::new(&scenario).expect("truth");
    let body = RigidBody::new(Matrix3::from_fn(|i, j| {
        scenario.spacecraft.inertia_kg_m2[i][j]
    }))
    .expect("invertible");
    let s0 = truth.state();
    let h =
        |s: &TruthState| s.q_body_from_eci.inverse() * body.angular_momentum_body(&s.w_body_rad_s);
    for k in 1..=5800 {
        truth
            .advance_to(s0.t.plus_seconds(k as f64))
            .expect("propagates");
    }
    let s1 = truth.state();
    let (e0, e1) = (
        body.kinetic_energy(&s0.w_body_rad_s),
        body.kinetic_energy(&s1.w_body_rad_s),
    );
    assert!((e1 / e0 - 1.0).abs() < 1e-9, "energy {e0} -> {e1}");
    let dh = (h(&s1) - h(&s0)).norm() / h(&s0).norm();
    assert!(dh < 1e-9, "momentum drift {dh}");
    assert!(
        s1.w_body_rad_s.angle(&s0.w_body_rad_s) > 0.1,
        "the body tumbled"
    );
}

/// With the torques on, the inertial angular momentum changes by the integral of the torque; for
/// SEAM at 600 km the disturbances are 1e-9..1e-7 N m, so over one orbit |dH| must be nonzero and
/// below 1e-7 N m x 5800 s = 5.8e-4 N m s (the torques are really applied, and with the right
/// magnitude). Measured 4.32e-5 N m s with `cargo test -p sim --test truth -- --nocapture`; the
/// upper bound is 8.7e-5 N m s, 2x that, as a regression bound.
#[test]
fn disturbance_torques_change_the_momentum_by_a_plausible_amount() {
    let scenario = Scenario::default_seam().expect("valid");
    let mut truth = Truth::new(&scenario).expect("truth");
    let body = RigidBody::new(Matrix3::from_fn(|i, j| {
        scenario.spacecraft.inertia_kg_m2[i][j]
    }))
    .expect("invertible");
    let s0 = truth.state();
    let h =
        |s: &TruthState| s.q_body_from_eci.inverse() * body.angular_momentum_body(&s.w_body_rad_s);
    truth
        .advance_to(s0.t.plus_seconds(5800.0))
        .expect("propagates");
    let dh = (h(&truth.state()) - h(&s0)).norm();
    println!("|dH| over one orbit with disturbances: {dh:.3e} N m s");
    assert!(dh > 1e-7 && dh < 8.7e-5, "{dh} (measured 4.32e-5)");
}

/// Gravity-gradient pitch libration: with the minor axis (body x) along nadir and body y along the
/// negative orbit normal, a small pitch offset oscillates at w_p = n sqrt(3 (I_roll - I_yaw) /
/// I_pitch) (Hughes 1986, "Spacecraft Attitude Dynamics", sec. 9.3; Wertz 1978, sec. 18.3), here
/// roll = body z, yaw = body x, pitch = body y: w_p = 1.351 n. Residual dipole and
/// centre-of-pressure arm are zeroed so that gravity gradient is the only torque. The measured
/// period (mean of upward zero crossings over 3 orbits) must match to 0.5 %: the 5 deg amplitude
/// lengthens it by about (2 theta)^2 / 16 = 0.2 %, and J2 and the small osculating eccentricity
/// perturb the orbit rate by < 0.3 %. Measured: +0.131 % (with `cargo test -p sim --test truth --
/// --nocapture`); held to 0.27 %, 2x that, as a regression bound.
#[test]
fn gravity_gradient_pitch_libration_has_the_textbook_period() {
    let mut scenario = Scenario::default_seam().expect("valid");
    scenario.spacecraft.residual_dipole_a_m2 = [0.0; 3];
    scenario.spacecraft.cp_offset_m = [0.0; 3];
    let epoch = scenario.epoch().expect("epoch");
    let (r, v) = initial_orbit(&scenario, epoch);
    let a = scenario.semi_major_axis_m();
    let n = (astro::gravity::EGM96_GM / (a * a * a)).sqrt();
    // LVLH: z nadir, y negative orbit normal, x = y x z (along track).
    let z_l = -r.normalize();
    let y_l = -r.cross(&v).normalize();
    let x_l = y_l.cross(&z_l);
    // Body x = nadir, body y = y_l, body z = -x_l; then a 5 deg pitch about body y.
    let a_lvlh = Matrix3::from_rows(&[z_l.transpose(), y_l.transpose(), (-x_l).transpose()]);
    let q_aligned = UnitQuaternion::from_matrix(&a_lvlh);
    let pitch0 = 5f64.to_radians();
    let q0 = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch0) * q_aligned;
    let qc = q0.coords; // nalgebra order x, y, z, w
    scenario.initial_attitude.q_body_from_eci = [qc[3], qc[0], qc[1], qc[2]];
    // The LVLH frame turns at n about the orbit normal = -body y.
    let w0 = Vector3::new(0.0, -n, 0.0);
    scenario.initial_attitude.w_body_deg_s = [w0.x, w0.y, w0.z].map(f64::to_degrees);
    let mut truth = Truth::new(&scenario).expect("truth");

    let inertia = scenario.spacecraft.inertia_kg_m2;
    let (i_yaw, i_pitch, i_roll) = (inertia[0][0], inertia[1][1], inertia[2][2]);
    let w_p = n * (3.0 * (i_roll - i_yaw) / i_pitch).sqrt();
    let expected_period = core::f64::consts::TAU / w_p;

    let t_orbit = core::f64::consts::TAU / n;
    let dt = 10.0;
    let mut crossings = Vec::new();
    let mut previous: Option<(f64, f64)> = None;
    for k in 1..=((3.0 * t_orbit / dt) as usize) {
        let t_s = k as f64 * dt;
        truth
            .advance_to(epoch.plus_seconds(t_s))
            .expect("propagates");
        let s = truth.state();
        let z_l = -s.r_eci_m.normalize();
        let y_l = -s.r_eci_m.cross(&s.v_eci_m_s).normalize();
        let x_l = y_l.cross(&z_l);
        let body_x = s.q_body_from_eci.inverse() * Vector3::x();
        let pitch = body_x.dot(&x_l).atan2(body_x.dot(&z_l));
        if let Some((t_prev, p_prev)) = previous
            && p_prev < 0.0
            && pitch >= 0.0
        {
            crossings.push(t_prev + dt * (-p_prev) / (pitch - p_prev));
        }
        previous = Some((t_s, pitch));
    }
    assert!(crossings.len() >= 3, "{crossings:?}");
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    println!(
        "pitch libration period: measured {measured:.1} s, textbook {expected_period:.1} s \
         ({:+.3} %)",
        (measured / expected_period - 1.0) * 100.0
    );
    assert!(
        (measured / expected_period - 1.0).abs() < 0.0027,
        "measured {measured} s vs {expected_period} s (measured +0.131 %)"
    );
}
