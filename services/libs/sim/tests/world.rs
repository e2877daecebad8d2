//! The world: sample schedules, reproducibility, stream independence, the GPS power command,
//! and sensor outputs consistent with the truth.

use astro::frames::state_gcrf_to_itrf;
use astro::time::Epoch;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use sim::sensors::GpsState;
use sim::world::MAX_SAMPLES_PER_STEP;
use sim::{Scenario, SensorSample, SimError, World};

fn seam() -> Scenario {
    Scenario::default_seam().expect("valid")
}

/// Steps `world` in 1 s increments for `seconds` and collects every sample.
fn run(world: &mut World, seconds: u32) -> Vec<SensorSample> {
    let t0 = world.now();
    let mut out = Vec::new();
    for k in 0..=seconds {
        out.extend(world.step(t0.plus_seconds(f64::from(k))).expect("step"));
    }
    out
}

fn count(samples: &[SensorSample], pick: fn(&SensorSample) -> bool) -> usize {
    samples.iter().filter(|s| pick(s)).count()
}

#[test]
fn sensors_sample_at_their_own_rates_in_time_order() {
    let sc = seam();
    let mut world = World::new(&sc).expect("world");
    let samples = run(&mut world, 120);
    // 0..=120 s: every 1 s for the sun sensors, magnetometer and frame tracker, every 4 s
    // for the boom tracker; GPS from its first fix (TTFF 35..50 s) at 1 Hz.
    assert_eq!(count(&samples, |s| matches!(s, SensorSample::Sun(_))), 121);
    assert_eq!(
        count(&samples, |s| matches!(s, SensorSample::Magnetometer(_))),
        121
    );
    let st = |boom: bool| {
        samples
            .iter()
            .filter(|s| matches!(s, SensorSample::StarTracker(f) if (f.tracker as u8 == 1) == boom))
            .count()
    };
    assert_eq!(st(false), 121);
    assert_eq!(st(true), 31);
    let gps: Vec<_> = samples
        .iter()
        .filter_map(|s| {
            if let SensorSample::Gps(f) = s {
                Some(f)
            } else {
                None
            }
        })
        .collect();
    let first = gps
        .first()
        .expect("a fix within 120 s")
        .t
        .seconds_since(world.epoch());
    assert!((sc.sensors.gps.ttff_min_s..=sc.sensors.gps.ttff_max_s + 1.0).contains(&first));
    assert_eq!(gps.len() as f64, 120.0 - first + 1.0);
    assert!(
        samples.windows(2).all(|w| w[0].t() <= w[1].t()),
        "time order"
    );
}

#[test]
fn the_same_seed_reproduces_and_another_seed_changes_the_noise() {
    let sc = seam();
    let a = run(&mut World::new(&sc).expect("world"), 60);
    let b = run(&mut World::new(&sc).expect("world"), 60);
    assert_eq!(a, b, "same seed, same samples");
    let mut other = sc.clone();
    other.seed += 1;
    let c = run(&mut World::new(&other).expect("world"), 60);
    // The GPS time-to-first-fix is random too, so compare the other sensors sample by sample.
    let not_gps = |v: Vec<SensorSample>| -> Vec<SensorSample> {
        v.into_iter()
            .filter(|s| !matches!(s, SensorSample::Gps(_)))
            .collect()
    };
    let (a, c) = (not_gps(a), not_gps(c));
    assert_eq!(a.len(), c.len());
    let differing = a.iter().zip(&c).filter(|(x, y)| x != y).count();
    assert!(
        differing > a.len() * 9 / 10,
        "only {differing} of {} samples differ",
        a.len()
    );
}

/// Disabling a sensor leaves every other sensor's samples bit-identical: each has its own
/// random stream, and the truth is advanced through the same sample times.
#[test]
fn removing_a_sensor_does_not_change_the_others() {
    let sc = seam();
    let all = run(&mut World::new(&sc).expect("world"), 30);
    let mut fewer = sc.clone();
    fewer.sensors.sun.enabled = false;
    let without_sun = run(&mut World::new(&fewer).expect("world"), 30);
    let not_sun: Vec<_> = all
        .into_iter()
        .filter(|s| !matches!(s, SensorSample::Sun(_)))
        .collect();
    assert_eq!(not_sun, without_sun);
}

#[test]
fn gps_obeys_the_power_command() {
    let sc = seam();
    let mut world = World::new(&sc).expect("world");
    let t0 = world.epoch();
    let is_gps = |s: &SensorSample| matches!(s, SensorSample::Gps(_));
    // Powered at start: fixes by 60 s. Then off: silence for 200 s.
    let first = run(&mut world, 60);
    assert!(count(&first, is_gps) > 0);
    world.set_gps_power(false);
    assert_eq!(world.gps().state(), GpsState::Off);
    let mut quiet = Vec::new();
    for k in 61..=260 {
        quiet.extend(world.step(t0.plus_seconds(f64::from(k))).expect("step"));
    }
    assert_eq!(count(&quiet, is_gps), 0);
    // On again at 260 s: nothing before 260 + TTFF_min, fixes after 260 + TTFF_max + 1.
    world.set_gps_power(true);
    let mut again = Vec::new();
    for k in 261..=330 {
        again.extend(world.step(t0.plus_seconds(f64::from(k))).expect("step"));
    }
    let first_fix = again
        .iter()
        .find(|s| is_gps(s))
        .expect("a fix")
        .t()
        .seconds_since(t0);
    assert!(
        first_fix >= 260.0 + sc.sensors.gps.ttff_min_s,
        "{first_fix}"
    );
    assert!(
        first_fix <= 260.0 + sc.sensors.gps.ttff_max_s + 1.0,
        "{first_fix}"
    );
    // Powered time: 0..60 s and 260..330 s.
    assert!((world.gps().powered_seconds(world.now()) - 130.0).abs() < 1e-9);
}

#[test]
fn step_refuses_going_back_and_overlong_steps() {
    let mut world = World::new(&seam()).expect("world");
    let t0 = world.epoch();
    world.step(t0.plus_seconds(5.0)).expect("step");
    assert!(matches!(
        world.step(t0.plus_seconds(4.0)),
        Err(SimError::TimeWentBackwards { .. })
    ));
    // 3 to 4 samples per second: 100 s at once overflows the 64-sample buffer, and the world
    // is left as it was: stepping on in 1 s steps loses no sample.
    assert_eq!(
        world.step(t0.plus_seconds(105.0)),
        Err(SimError::TooManySamples {
            capacity: MAX_SAMPLES_PER_STEP
        })
    );
    assert_eq!(world.now(), t0.plus_seconds(5.0));
    let next = world.step(t0.plus_seconds(6.0)).expect("step");
    assert!(next.iter().all(|s| s.t() == t0.plus_seconds(6.0)));
    assert!(
        next.iter()
            .any(|s| matches!(s, SensorSample::Magnetometer(_)))
    );
}

/// Each output against the truth at its time, over 300 s: magnetometer within 6 sigma of
/// field + bias per axis; valid star-tracker solutions within 6 roll sigmas of the truth
/// attitude; GPS within 6 sigma of the total (white + Gauss-Markov) error per axis of the
/// exact ECEF truth; the brightest sun sensor in sunlight sees the Sun within 90 deg.
/// Run twice: from the ascending node (21:00 local time, in eclipse) and from the descending
/// node (09:00, in sunlight).
#[test]
fn outputs_agree_with_the_truth() {
    for true_anomaly_deg in [0.0, 180.0] {
        let mut sc = seam();
        sc.orbit.true_anomaly_deg = true_anomaly_deg;
        let checked = check_outputs_against_truth(&sc);
        println!(
            "from anomaly {true_anomaly_deg}: checked mag, star tracker, gps, sun {checked:?}"
        );
        assert!(
            checked[0] == 301 && checked[1] > 0 && checked[2] > 200,
            "{checked:?}"
        );
        assert_eq!(
            checked[3] > 0,
            true_anomaly_deg == 180.0,
            "sunlit only on the day side"
        );
    }
}

fn check_outputs_against_truth(sc: &Scenario) -> [usize; 4] {
    let mut world = World::new(sc).expect("world");
    let t0 = world.epoch();
    let mag_sigma = sc.sensors.magnetometer.noise_sigma_nt;
    let g = &sc.sensors.gps;
    let gps_sigma = (g.position_white_sigma_m.powi(2) + g.position_gm_sigma_m.powi(2)).sqrt();
    let mut checked = [0usize; 4];
    for k in 0..=300 {
        let t: Epoch = t0.plus_seconds(f64::from(k));
        let samples = world.step(t).expect("step");
        let truth = world.truth_snapshot().expect("snapshot");
        for s in &samples {
            assert_eq!(s.t(), t, "1 s steps: every sample is at the step time");
            match s {
                SensorSample::Magnetometer(f) => {
                    let expected = truth.b_body_nt + truth.mag_bias_nt;
                    for i in 0..3 {
                        assert!((f.b_body_nt[i] - expected[i]).abs() < 6.0 * mag_sigma + 1.0);
                    }
                    checked[0] += 1;
                }
                SensorSample::StarTracker(f) if f.valid() => {
                    let [w, x, y, z] = f.q_body_from_eci_wxyz;
                    let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
                    let roll = sc.sensors.star_tracker_boom.roll_sigma_arcsec;
                    let err_arcsec = q.angle_to(&truth.q_body_from_eci).to_degrees() * 3600.0;
                    assert!(err_arcsec < 6.0 * roll, "{err_arcsec} arcsec");
                    checked[1] += 1;
                }
                SensorSample::Gps(f) => {
                    let (r, _) = state_gcrf_to_itrf(
                        t,
                        &sc.earth_orientation(),
                        &truth.r_eci_m,
                        &truth.v_eci_m_s,
                    );
                    for i in 0..3 {
                        assert!((f.r_ecef_m[i] - r[i]).abs() < 6.0 * gps_sigma);
                    }
                    assert_eq!(f.gps_time_s, t.gps_seconds());
                    checked[2] += 1;
                }
                SensorSample::Sun(f) if truth.lit_fraction == 1.0 => {
                    let sensors = world.sun_sensors().expect("enabled");
                    let (k_max, _) =
                        f.currents_a
                            .iter()
                            .enumerate()
                            .fold(
                                (0, f64::MIN),
                                |best, (k, &i)| if i > best.1 { (k, i) } else { best },
                            );
                    let sun_body: Vector3<f64> =
                        truth.q_body_from_eci * (truth.r_sun_eci_m - truth.r_eci_m).normalize();
                    assert!(sensors.normals_body()[k_max].dot(&sun_body) > 0.0);
                    checked[3] += 1;
                }
                _ => {}
            }
        }
    }
    checked
}

/// The samples do not depend on how the caller divides time: 1 s steps, irregular 0.37 s
/// steps with a truth snapshot after each, and 10 s strides give bit-identical samples and the
/// same final truth (the truth is integrated between sample times only).
#[test]
fn samples_do_not_depend_on_the_step_pattern() {
    let sc = seam();
    let end = 60.0;
    let collect = |times: &[f64], peek: bool| {
        let mut world = World::new(&sc).expect("world");
        let t0 = world.epoch();
        let mut out = Vec::new();
        for &dt in times {
            out.extend(world.step(t0.plus_seconds(dt)).expect("step"));
            if peek {
                world.truth_snapshot().expect("snapshot");
            }
        }
        (out, world.truth_snapshot().expect("snapshot"))
    };
    let ones: Vec<f64> = (0..=60).map(f64::from).collect();
    let mut irregular: Vec<f64> = (0..)
        .map(|k| f64::from(k) * 0.37)
        .take_while(|t| *t < end)
        .collect();
    irregular.push(end);
    let strides: Vec<f64> = (0..=6).map(|k| f64::from(k) * 10.0).collect();
    let (a, truth_a) = collect(&ones, false);
    let (b, truth_b) = collect(&irregular, true);
    let (c, truth_c) = collect(&strides, false);
    assert!(a.len() > 200);
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert_eq!(truth_a, truth_b);
    assert_eq!(truth_a, truth_c);
}

/// With every sensor disabled and the GPS off the truth still advances on its checkpoints:
/// a snapshot after 600 s equals the one of the full world (same trajectory).
#[test]
fn the_truth_advances_without_sensors() {
    let sc = seam();
    let mut quiet = sc.clone();
    quiet.sensors.sun.enabled = false;
    quiet.sensors.magnetometer.enabled = false;
    quiet.sensors.star_tracker_frame.enabled = false;
    quiet.sensors.star_tracker_boom.enabled = false;
    quiet.sensors.gps.enabled = false;
    let mut world = World::new(&quiet).expect("world");
    let t_end = world.epoch().plus_seconds(600.0);
    assert!(world.step(t_end).expect("step").is_empty());
    assert_eq!(world.next_sample_time(), None);
    assert_eq!(
        world.truth().time(),
        t_end,
        "checkpoints every truth.max_step_s"
    );
    let full_truth = {
        let mut full = World::new(&sc).expect("world");
        run(&mut full, 600);
        full.truth_snapshot().expect("snapshot")
    };
    let quiet_truth = world.truth_snapshot().expect("snapshot");
    // Different checkpoint sequences (1 s vs 10 s): the same trajectory to the adaptive
    // integrator's tolerance; 1 mm and 1e-9 rad are far above it and far below any sensor.
    assert!((quiet_truth.r_eci_m - full_truth.r_eci_m).norm() < 1e-3);
    assert!(
        quiet_truth
            .q_body_from_eci
            .angle_to(&full_truth.q_body_from_eci)
            < 1e-9
    );
}
