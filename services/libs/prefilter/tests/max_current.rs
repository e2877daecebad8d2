//! Max Current sun vector, validity decisions and input rejection of the prefilter.
//!
//! The references here are things this crate does not compute: the cosine law itself, a
//! numerical integration of the Earth's albedo over the visible cap (checked against the
//! analytic view factor of a sphere), and the naive least-squares inversion the thesis's
//! Max Current choice (Bhanderi 2005) is meant to beat.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use prefilter::{Input, Prefilter, PrefilterConfig, PrefilterError, SunSensorMount};

/// Short-circuit current at normal incidence used throughout, A (a GomSpace P110 panel diode
/// delivers of the order of a milliampere; the value only scales the readings).
const I_MAX_A: f64 = 1.0e-3;

fn mount(x: f64, y: f64, z: f64) -> SunSensorMount {
    SunSensorMount {
        normal_body: Vector3::new(x, y, z),
        max_current_a: I_MAX_A,
    }
}

fn config<const N: usize>(sun_sensors: [SunSensorMount; N]) -> PrefilterConfig<N> {
    PrefilterConfig {
        sun_sensors,
        dark_fraction: 0.01,
        min_reading_fraction: -0.05,
        max_reading_fraction: 1.6,
        min_sun_vector_norm: 0.5,
        min_conditioning: 0.05,
        mag_range_nt: 64_000.0,
        min_field_nt: 1_000.0,
        quaternion_norm_tolerance: 1.0e-3,
    }
}

/// The six faces of a cube.
fn cube() -> [SunSensorMount; 6] {
    [
        mount(1.0, 0.0, 0.0),
        mount(-1.0, 0.0, 0.0),
        mount(0.0, 1.0, 0.0),
        mount(0.0, -1.0, 0.0),
        mount(0.0, 0.0, 1.0),
        mount(0.0, 0.0, -1.0),
    ]
}

/// The nine sensors of the default scenario (deploy/scenarios/seam.toml, `[sensors.sun]`): one
/// photodiode on each of the six body faces and three on deployed panels facing +Y, -Y and +X
/// (thesis Fig. 3.1 is lost in the text copy; this is the scenario's stated choice). What matters
/// for Max Current is that every diode lies on one of the six faces.
fn seam_nine() -> [SunSensorMount; 9] {
    [
        mount(1.0, 0.0, 0.0),
        mount(-1.0, 0.0, 0.0),
        mount(0.0, 1.0, 0.0),
        mount(0.0, -1.0, 0.0),
        mount(0.0, 0.0, 1.0),
        mount(0.0, 0.0, -1.0),
        mount(0.0, 1.0, 0.0),
        mount(0.0, -1.0, 0.0),
        mount(1.0, 0.0, 0.0),
    ]
}

/// Directions spread uniformly on the unit sphere (Fibonacci lattice).
fn fibonacci_sphere(count: usize) -> impl Iterator<Item = Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5.0_f64.sqrt());
    (0..count).map(move |i| {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / count as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * i as f64;
        Vector3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

/// Angle between two vectors, rad (atan2 form: accurate also for tiny angles).
fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Cosine-law currents, A.
fn cosine_currents<const N: usize>(mounts: &[SunSensorMount; N], sun: &Vector3<f64>) -> [f64; N] {
    mounts.map(|m| m.max_current_a * m.normal_body.normalize().dot(sun).max(0.0))
}

/// Worst Max Current error over a sweep of all sun directions in full Sun without albedo, rad.
fn worst_error_without_albedo<const N: usize>(mounts: [SunSensorMount; N]) -> f64 {
    let mut prefilter = Prefilter::new(config(mounts)).expect("valid config");
    fibonacci_sphere(20_000)
        .map(|sun| {
            let measured = prefilter
                .sun_vector(&cosine_currents(&mounts, &sun))
                .expect("sunlit");
            angle(&measured.direction_body, &sun)
        })
        .fold(0.0, f64::max)
}

#[test]
fn six_faces_full_sun_no_albedo_is_exact_for_every_direction() {
    let worst = worst_error_without_albedo(cube());
    println!(
        "cube, 20000 sun directions: worst Max Current error {:.3e} deg",
        worst.to_degrees()
    );
    // The requirement is 1 deg. The geometry allows more: with three orthogonal pairs
    // and a pure cosine law, the selected currents are exactly the sun vector's components, so
    // the only error left is f64 rounding (~1e-16 rad per operation); 1e-12 rad is far above it.
    assert!(worst.to_degrees() < 1.0);
    assert!(worst < 1.0e-12, "worst {worst:e} rad");
}

#[test]
fn seam_nine_sensors_full_sun_no_albedo_is_exact_for_every_direction() {
    let prefilter = Prefilter::new(config(seam_nine())).expect("valid config");
    assert_eq!(
        prefilter.face_count(),
        6,
        "duplicated diodes share their face"
    );
    assert_eq!(prefilter.axis_pair_count(), 3);
    let worst = worst_error_without_albedo(seam_nine());
    println!(
        "SEAM 9 sensors: worst Max Current error {:.3e} deg",
        worst.to_degrees()
    );
    // Same argument as for the cube: faces with two diodes average two equal readings.
    assert!(worst.to_degrees() < 1.0);
    assert!(worst < 1.0e-12, "worst {worst:e} rad");
}

/// Earth radius used by the albedo model, m (equatorial, WGS-84).
const EARTH_RADIUS_M: f64 = 6_378_137.0;
/// SEAM altitude, m.
const ALTITUDE_M: f64 = 600_000.0;
/// Uniform Bond albedo of the Earth (Bhanderi 2005 quotes about 0.3 as the yearly mean).
const ALBEDO: f64 = 0.3;

/// Irradiance of the Earth's reflected sunlight on a flat plate of unit normal `face`, in units
/// of the solar irradiance, for a satellite at `nadir_up * r` (unit vector from the Earth's centre
/// to the satellite) and the Sun along `sun`: Lambertian uniform-albedo Earth, integrated over the
/// visible cap on a polar grid (`lit = false` lights the whole cap uniformly, for the
/// view-factor check).
fn albedo_irradiance(up: &Vector3<f64>, sun: &Vector3<f64>, face: &Vector3<f64>, lit: bool) -> f64 {
    const RINGS: usize = 90;
    const SECTORS: usize = 180;
    let r = EARTH_RADIUS_M + ALTITUDE_M;
    let cap_half_angle = (EARTH_RADIUS_M / r).acos();
    let e1 = up
        .cross(&if up.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let e2 = up.cross(&e1);
    let sat = up * r;
    let d_lambda = cap_half_angle / RINGS as f64;
    let d_phi = std::f64::consts::TAU / SECTORS as f64;
    let mut total = 0.0;
    for ring in 0..RINGS {
        let lambda = (ring as f64 + 0.5) * d_lambda;
        let area = EARTH_RADIUS_M * EARTH_RADIUS_M * lambda.sin() * d_lambda * d_phi;
        for sector in 0..SECTORS {
            let phi = (sector as f64 + 0.5) * d_phi;
            let m = up * lambda.cos() + (e1 * phi.cos() + e2 * phi.sin()) * lambda.sin();
            let to_cell = m * EARTH_RADIUS_M - sat;
            let distance = to_cell.norm();
            let direction = to_cell / distance;
            let illumination = if lit { m.dot(sun).max(0.0) } else { 1.0 };
            let emission = (-m.dot(&direction)).max(0.0);
            let incidence = face.dot(&direction).max(0.0);
            total += illumination * emission * incidence * area / (distance * distance);
        }
    }
    ALBEDO / std::f64::consts::PI * total
}

#[test]
fn albedo_model_reproduces_the_sphere_view_factor() {
    // A plate facing nadir sees a uniformly bright sphere with view factor (R/r)^2 (Howell's
    // catalogue of configuration factors, sphere to a facing plate).
    let up = Vector3::z();
    let computed = albedo_irradiance(&up, &up, &-up, false) / ALBEDO;
    let expected = (EARTH_RADIUS_M / (EARTH_RADIUS_M + ALTITUDE_M)).powi(2);
    println!("view factor: grid {computed:.5}, analytic {expected:.5}");
    // Midpoint rule on a 90 x 180 grid: relative error of order (1/90)^2 ~ 1e-4; allow 1e-3.
    assert!((computed / expected - 1.0).abs() < 1.0e-3);
}

/// Naive least squares of the cosine law over all sensors, unclipped: minimises
/// `sum (n_i . s - c_i)^2`.
fn naive_least_squares<const N: usize>(mounts: &[SunSensorMount; N], c: &[f64; N]) -> Vector3<f64> {
    let mut normal_matrix = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for (m, &current) in mounts.iter().zip(c) {
        let n = m.normal_body.normalize();
        normal_matrix += n * n.transpose();
        rhs += n * (current / m.max_current_a);
    }
    normal_matrix
        .cholesky()
        .expect("normals span 3D")
        .solve(&rhs)
        .normalize()
}

/// Plain Max Current on the six faces of `seam_nine` (no albedo check): per axis the larger of
/// the two face readings, signed; the reference the prefilter's withholding is compared with.
fn plain_max_current(c: &[f64; 9]) -> Vector3<f64> {
    let c = c.map(|c| c / I_MAX_A);
    let axis = |plus: f64, minus: f64| if plus >= minus { plus } else { -minus };
    Vector3::new(
        axis((c[0] + c[8]) / 2.0, c[1]),
        axis((c[2] + c[6]) / 2.0, (c[3] + c[7]) / 2.0),
        axis(c[4], c[5]),
    )
    .normalize()
}

/// Error statistics accumulator: RMS and max of angles, deg.
#[derive(Default)]
struct Errors {
    sum_sq: f64,
    max: f64,
    n: usize,
}

impl Errors {
    fn push(&mut self, error_rad: f64) {
        let e = error_rad.to_degrees();
        self.sum_sq += e * e;
        self.max = self.max.max(e);
        self.n += 1;
    }
    fn rms(&self) -> f64 {
        (self.sum_sq / self.n as f64).sqrt()
    }
}

#[test]
fn with_albedo_max_current_beats_naive_least_squares() {
    let mounts = seam_nine();
    let mut prefilter = Prefilter::new(config(mounts)).expect("valid config");
    let r = EARTH_RADIUS_M + ALTITUDE_M;
    let (mut accepted, mut naive_same, mut naive_all, mut plain_all) = (
        Errors::default(),
        Errors::default(),
        Errors::default(),
        Errors::default(),
    );
    let mut withheld = 0usize;
    // Satellite "up" directions in body axes: nadir on -Z (the usual 3U attitude), on a long
    // face, and skewed; Sun over the whole sphere, skipping the Earth's (cylindrical) shadow.
    let ups = [
        Vector3::z(),
        Vector3::x(),
        Vector3::new(1.0, -2.0, 0.5).normalize(),
    ];
    for up in &ups {
        for sun in fibonacci_sphere(300) {
            let sat = up * r;
            let along = sat.dot(&sun);
            if along < 0.0 && (sat - sun * along).norm() < EARTH_RADIUS_M {
                continue;
            }
            let currents = mounts.map(|m| {
                let n = m.normal_body.normalize();
                m.max_current_a * (n.dot(&sun).max(0.0) + albedo_irradiance(up, &sun, &n, true))
            });
            let naive = angle(&naive_least_squares(&mounts, &currents), &sun);
            naive_all.push(naive);
            plain_all.push(angle(&plain_max_current(&currents), &sun));
            match prefilter.sun_vector(&currents) {
                Ok(v) => {
                    accepted.push(angle(&v.direction_body, &sun));
                    naive_same.push(naive);
                }
                Err(PrefilterError::AlbedoDetected { .. }) => withheld += 1,
                Err(error) => panic!("sunlit reading withheld for another reason: {error}"),
            }
        }
    }
    let sunlit = accepted.n + withheld;
    println!(
        "albedo {ALBEDO}, {sunlit} sunlit geometries: plain Max Current RMS {:.2} deg max {:.2} \
         deg, naive least squares RMS {:.2} deg max {:.2} deg (all); prefilter keeps {} \
         ({:.0} %): RMS {:.2} deg max {:.2} deg, naive on the same {:.2} deg max {:.2} deg",
        plain_all.rms(),
        plain_all.max,
        naive_all.rms(),
        naive_all.max,
        accepted.n,
        100.0 * accepted.n as f64 / sunlit as f64,
        accepted.rms(),
        accepted.max,
        naive_same.rms(),
        naive_same.max,
    );
    assert!(sunlit > 600, "most of the sphere is sunlit");
    assert!(
        plain_all.rms() < naive_all.rms(),
        "Max Current beats the naive fit"
    );
    assert!(
        accepted.rms() < naive_same.rms(),
        "and on the readings the prefilter keeps"
    );
    assert!(
        accepted.rms() < plain_all.rms(),
        "withholding albedo-lit readings helps"
    );
    // Regression bound on the figure the crate documentation quotes: 2x the 0.29 deg RMS of the
    // kept readings measured on this fixed grid (`cargo test -p prefilter --test max_current --
    // --nocapture`).
    assert!(
        accepted.rms() < 0.58,
        "RMS of the kept readings {} deg (measured 0.29)",
        accepted.rms()
    );
    assert_eq!(prefilter.counters().sun_albedo_detected, withheld as u64);
    // A sanity bound, not a tuning: the check must not switch the sensor off. From the
    // three attitudes above, the sunlit Earth misses the dimmer faces in about a third of the
    // geometries; a fifth leaves room for a different grid.
    assert!(accepted.n * 5 > sunlit, "kept {} of {sunlit}", accepted.n);
}

#[test]
fn albedo_on_the_dimmer_face_is_detected_and_counted() {
    let mounts = seam_nine();
    let mut prefilter = Prefilter::new(config(mounts)).expect("valid config");
    let sun = Vector3::new(0.5, 0.5, 0.7).normalize();
    let mut currents = cosine_currents(&mounts, &sun);
    // The -Z face (sensor 5) is dark for this Sun; 5 % of full Sun on it can only be albedo.
    currents[5] = 0.05 * I_MAX_A;
    assert_eq!(
        prefilter.sun_vector(&currents),
        Err(PrefilterError::AlbedoDetected {
            dimmer_reading: 0.05
        })
    );
    assert_eq!(prefilter.counters().sun_albedo_detected, 1);
}

#[test]
fn nan_sensor_is_rejected_with_its_reason_and_counted() {
    let mounts = seam_nine();
    let mut prefilter = Prefilter::new(config(mounts)).expect("valid config");
    let sun = Vector3::new(0.3, 0.5, 0.8).normalize();
    let mut currents = cosine_currents(&mounts, &sun);
    // Sensor 6 is the second diode of +Y: its twin still measures the face.
    currents[6] = f64::NAN;
    let v = prefilter
        .sun_vector(&currents)
        .expect("the other +Y diode covers the face");
    assert_eq!(v.sensors_rejected, 1);
    // Exact for the same reason as the sweep: the remaining readings are pure cosine law.
    assert!(angle(&v.direction_body, &sun) < 1.0e-12);
    assert_eq!(prefilter.counters().sun_sensor_non_finite, 1);

    // Every sensor NaN: the reading is rejected with the first sensor's reason.
    let result = prefilter.sun_vector(&[f64::NAN; 9]);
    assert_eq!(
        result,
        Err(PrefilterError::NonFinite {
            input: Input::SunSensor(0)
        })
    );
    assert_eq!(prefilter.counters().sun_sensor_non_finite, 10);
    assert_eq!(prefilter.counters().sun_no_valid_sensor, 1);
    assert_eq!(prefilter.counters().sun_accepted, 1);

    // Infinity and NaN on both +X diodes, an out-of-range current on the -X diode.
    currents[6] = currents[2];
    currents[0] = f64::INFINITY;
    currents[8] = f64::NAN;
    currents[1] = -1.0;
    let result = prefilter.sun_vector(&currents);
    // Both X faces lost: the X axis is unobserved.
    assert!(
        matches!(result, Err(PrefilterError::DegenerateGeometry { .. })),
        "{result:?}"
    );
    assert_eq!(prefilter.counters().sun_sensor_non_finite, 12);
    assert_eq!(prefilter.counters().sun_sensor_out_of_range, 1);
    assert_eq!(prefilter.counters().sun_degenerate_geometry, 1);
}

#[test]
fn lost_face_opposite_a_lit_face_keeps_the_vector() {
    let mounts = seam_nine();
    let mut prefilter = Prefilter::new(config(mounts)).expect("valid config");
    // Sun with a positive X component: +X is lit, so losing -X (sensor 1) leaves +X as an
    // unpaired lit face that still observes the axis.
    let sun = Vector3::new(0.6, -0.3, 0.74).normalize();
    let mut currents = cosine_currents(&mounts, &sun);
    currents[1] = f64::NAN;
    let v = prefilter
        .sun_vector(&currents)
        .expect("+X still observes X");
    assert!(angle(&v.direction_body, &sun) < 1.0e-12);
    // Sun on the -X side: +X dark and -X lost, X unobserved.
    let sun = Vector3::new(-0.6, -0.3, 0.74).normalize();
    let mut currents = cosine_currents(&mounts, &sun);
    currents[1] = f64::NAN;
    assert!(matches!(
        prefilter.sun_vector(&currents),
        Err(PrefilterError::DegenerateGeometry { .. })
    ));
}

#[test]
fn eclipse_and_too_little_current_are_withheld() {
    let mounts = seam_nine();
    let mut prefilter = Prefilter::new(config(mounts)).expect("valid config");
    // Umbra: noise-level readings only (below the 1 % dark threshold).
    let dark = [
        0.002 * I_MAX_A,
        0.0,
        -0.001 * I_MAX_A,
        0.0,
        0.0,
        0.003 * I_MAX_A,
        0.0,
        0.0,
        0.0,
    ];
    assert_eq!(prefilter.sun_vector(&dark), Err(PrefilterError::Eclipse));
    // Deep penumbra: 20 % of the Sun's flux gives a vector of norm 0.2 < 0.5.
    let sun = Vector3::new(0.2, 0.9, -0.3).normalize();
    let dim = cosine_currents(&mounts, &sun).map(|c| 0.2 * c);
    match prefilter.sun_vector(&dim) {
        Err(PrefilterError::TooLittleCurrent { norm }) => assert!((norm - 0.2).abs() < 1.0e-12),
        other => panic!("expected TooLittleCurrent, got {other:?}"),
    }
    let counters = prefilter.counters();
    assert_eq!(
        (counters.sun_eclipse, counters.sun_too_little_current),
        (1, 1)
    );
}

#[test]
fn coplanar_sensors_are_an_invalid_config() {
    let flat = [
        mount(1.0, 0.0, 0.0),
        mount(-1.0, 0.0, 0.0),
        mount(0.0, 1.0, 0.0),
        mount(0.0, -1.0, 0.0),
    ];
    let error = Prefilter::new(config(flat)).expect_err("no Z information");
    assert!(
        matches!(
            error,
            PrefilterError::InvalidConfig {
                field: "sun_sensors",
                ..
            }
        ),
        "{error}"
    );
    let mut bad = cube();
    bad[2].max_current_a = f64::NAN;
    let error = Prefilter::new(config(bad)).expect_err("NaN current");
    assert!(matches!(
        error,
        PrefilterError::InvalidConfig {
            field: "sun_sensors[].max_current_a",
            ..
        }
    ));
}

#[test]
fn magnetometer_keeps_the_magnitude_and_rejects_bad_input() {
    let mut prefilter = Prefilter::new(config(cube())).expect("valid config");
    let field = [21_000.0, -33_000.0, 12_500.0];
    let v = prefilter.magnetometer(&field).expect("valid field");
    let expected = (21_000.0f64.powi(2) + 33_000.0f64.powi(2) + 12_500.0f64.powi(2)).sqrt();
    // Exact up to rounding of a 3-term norm (relative 1e-15).
    assert!((v.magnitude_nt - expected).abs() < 1.0e-9);
    assert!(
        (v.direction_body.into_inner() * v.magnitude_nt - Vector3::from(field)).norm() < 1.0e-9
    );
    assert_eq!(
        prefilter.magnetometer(&[1.0, f64::NAN, 0.0]),
        Err(PrefilterError::NonFinite {
            input: Input::MagnetometerAxis(1)
        })
    );
    // The fluxgate saturates at +/-64000 nT (GomSpace NanoSense M315 range, thesis 3.1.2.2).
    assert_eq!(
        prefilter.magnetometer(&[0.0, 0.0, -64_000.0]),
        Err(PrefilterError::OutOfRange {
            input: Input::MagnetometerAxis(2),
            value: -64_000.0
        })
    );
    assert!(matches!(
        prefilter.magnetometer(&[10.0, 0.0, 0.0]),
        Err(PrefilterError::FieldTooWeak { .. })
    ));
    let c = prefilter.counters();
    assert_eq!(
        (
            c.mag_accepted,
            c.mag_non_finite,
            c.mag_out_of_range,
            c.mag_too_weak
        ),
        (1, 1, 1, 1)
    );
}

#[test]
fn star_tracker_quaternion_is_checked_and_canonical() {
    let mut prefilter = Prefilter::new(config(cube())).expect("valid config");
    let q = UnitQuaternion::from_euler_angles(0.3, -1.2, 2.5);
    let negated = [-q.w, -q.i, -q.j, -q.k];
    let accepted = prefilter.star_tracker(&negated).expect("unit quaternion");
    assert!(accepted.w >= 0.0);
    // Same rotation: the angle between them is rounding only.
    assert!(accepted.angle_to(&q) < 1.0e-12);
    assert_eq!(
        prefilter.star_tracker(&[f64::INFINITY, 0.0, 0.0, 0.0]),
        Err(PrefilterError::NonFinite {
            input: Input::StarTrackerComponent(0)
        })
    );
    assert!(matches!(
        prefilter.star_tracker(&[1.1, 0.0, 0.0, 0.0]),
        Err(PrefilterError::QuaternionNotUnit { .. })
    ));
    let c = prefilter.counters();
    assert_eq!(
        (
            c.star_tracker_accepted,
            c.star_tracker_non_finite,
            c.star_tracker_not_unit
        ),
        (1, 1, 1)
    );
}

#[test]
fn one_cycle_checks_only_the_fresh_samples() {
    use prefilter::AttitudeSamples;
    let mounts = seam_nine();
    let mut prefilter = Prefilter::new(config(mounts)).expect("valid config");
    let sun = Vector3::new(-0.4, 0.1, 0.9).normalize();
    let samples = AttitudeSamples {
        sun_currents_a: Some(cosine_currents(&mounts, &sun)),
        mag_body_nt: None,
        star_tracker_q_wxyz: [None, Some([0.5, 0.5, f64::NAN, 0.5])],
    };
    let out = prefilter.process(&samples);
    let s = out.sun.expect("fresh").expect("sunlit");
    assert!(angle(&s.direction_body, &sun) < 1.0e-12);
    assert!(out.mag.is_none() && out.star_trackers[0].is_none());
    assert_eq!(
        out.star_trackers[1],
        Some(Err(PrefilterError::NonFinite {
            input: Input::StarTrackerComponent(2)
        }))
    );
    let c = prefilter.counters();
    assert_eq!(
        (c.sun_accepted, c.mag_accepted, c.star_tracker_non_finite),
        (1, 0, 1)
    );
}

#[test]
fn thresholds_from_instrument_figures() {
    use prefilter::SensorFigures;
    // The default scenario's sun sensors: 1 mA full Sun, 5 uA noise, 2 uA offset, 1.5 mA ADC.
    let figures = SensorFigures {
        sun_normals_body: seam_nine().map(|m| m.normal_body),
        sun_max_current_a: 1.0e-3,
        sun_noise_sigma_a: 5.0e-6,
        sun_offset_a: 2.0e-6,
        sun_full_scale_a: 1.5e-3,
        mag_range_nt: 64_000.0,
    };
    let config = PrefilterConfig::from_figures(&figures);
    // Offset plus four sigmas: (2 + 4 * 5) uA of 1 mA, exactly representable up to rounding.
    assert!((config.dark_fraction - 0.022).abs() < 1e-15);
    assert!((config.min_reading_fraction + 0.022).abs() < 1e-15);
    assert!((config.max_reading_fraction - 1.5).abs() < 1e-15);
    let prefilter = Prefilter::new(config).expect("derived configuration is valid");
    assert_eq!(prefilter.axis_pair_count(), 3);
}
