//! Measurement prefilter of the AODS: turns raw sensor readings into the vectors the attitude
//! filter compares with its models (thesis section 3.1.3).
//!
//! - **Coarse sun sensors** (photodiodes, short-circuit current, cosine law): the Max Current
//!   algorithm of Bhanderi (2005, "Modeling Earth albedo for satellites in Earth orbit", AIAA
//!   GNC, and his PhD thesis, Aalborg 2005, ch. 4): of two sensors on opposite faces only the one
//!   with the larger current is used, because the Sun can light at most one of the two while the
//!   Earth's albedo lights both; the smaller current is the albedo-only one and is discarded. The
//!   result is normalised. A validity decision names why a vector is withheld: eclipse, too little
//!   current, degenerate geometry.
//! - **Magnetometer**: checked (finite, inside the instrument range, not vanishing) and split into
//!   a unit vector and the magnitude in nT, so that a bias can be estimated in nT (docs/reference.md
//!   erratum 4) and the unit vector compared with the filter's model.
//! - **Star-tracker quaternion**: checked (finite, unit norm within a tolerance), normalised and
//!   put in the canonical hemisphere (scalar part >= 0).
//!
//! Every bad input (NaN, Inf, out of range) is rejected with a [`PrefilterError`] naming it and
//! counted in [`PrefilterCounters`]; nothing bad reaches the output.
//!
//! Pure: no bus, no clock, no heap allocation per call (fixed-size nalgebra types and arrays).
//!
//! # Sensor geometry handled by Max Current
//!
//! Sensors whose normals agree within [`SAME_FACE_COS`] form one *face*; a face's reading is the
//! mean of its members' normalised currents `I / I_max` (same illumination, less noise). Two faces
//! whose normals are opposite within the same tolerance form an *axis pair*. Per reading:
//!
//! - every axis pair contributes one equation `n_sel . s = c_sel` from the face with the larger
//!   normalised current (Max Current); if both are dark the equation is `n . s = 0`, which is
//!   right for the cosine law (the Sun is perpendicular to that axis);
//! - if the dimmer face of a pair is lit (at or above the dark threshold), the reading is
//!   withheld as [`PrefilterError::AlbedoDetected`]: the Sun lights at most one face of a pair,
//!   so the other one shows the Earth's albedo, which then also sits, unseen, in the selected
//!   faces. Max Current discards the albedo of the dimmer face only; this check drops the
//!   readings where the rest is large (see the albedo test: it cuts the error RMS from 2.8 deg
//!   to 0.3 deg and keeps a third of the sunlit readings);
//! - a face without a usable opposite (none mounted, or all its sensors rejected in this reading)
//!   contributes its equation only when it is lit (reading above the dark threshold): its albedo
//!   cannot be suppressed, and a dark reading only says `n . s <= 0`;
//! - the sun vector is the least-squares solution of these equations; it is withheld as
//!   degenerate geometry when their normal matrix is ill-conditioned (an axis left unobserved).
//!
//! With the six faces of a cube (three orthogonal pairs) the solution is the vector of the
//! selected currents, which for a pure cosine law without albedo is exactly the sun vector for
//! every direction: the geometry then limits the accuracy only through noise and albedo.
//!
//! # Examples
//!
//! ```
//! use nalgebra::Vector3;
//! use prefilter::{Prefilter, PrefilterConfig, PrefilterError, SensorFigures};
//!
//! // One photodiode on each face of a cube, 1 mA in full Sun.
//! let normals = [
//!     Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z(),
//! ];
//! let figures = SensorFigures {
//!     sun_normals_body: normals,
//!     sun_max_current_a: 1e-3,
//!     sun_noise_sigma_a: 5e-6,
//!     sun_offset_a: 2e-6,
//!     sun_full_scale_a: 1.5e-3,
//!     mag_range_nt: 64_000.0,
//! };
//! let mut prefilter = Prefilter::new(PrefilterConfig::from_figures(&figures))?;
//! // Cosine-law currents for a Sun in the body's +x +y +z octant.
//! let sun = Vector3::new(0.48, 0.6, 0.64);
//! let currents = normals.map(|n| 1e-3 * n.dot(&sun).max(0.0));
//! let v = prefilter.sun_vector(&currents)?;
//! assert!(v.direction_body.angle(&sun) < 1e-12);
//! // A saturated magnetometer axis is refused and counted.
//! assert!(prefilter.magnetometer(&[70_000.0, 0.0, 0.0]).is_err());
//! assert_eq!(prefilter.counters().sun_accepted, 1);
//! # Ok::<(), PrefilterError>(())
//! ```

use nalgebra::{Matrix3, SymmetricEigen, Unit, UnitQuaternion, Vector3};

mod samples;
pub use samples::{AttitudeSamples, PrefilteredSamples, STAR_TRACKER_COUNT};

/// Two sensor normals closer than this cosine (1 deg) count as one face, and as opposite faces
/// when their cosine is below its negative. Mounting tolerances of CubeSat panels are far
/// smaller than 1 deg; distinct faces of a satellite differ by tens of degrees.
pub const SAME_FACE_COS: f64 = 0.999_847_695_156_391_2; // cos(1 deg)

/// Which input a rejection refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// Coarse sun sensor with this index (0-based, order of [`PrefilterConfig::sun_sensors`]).
    SunSensor(usize),
    /// Magnetometer axis 0, 1 or 2 (x, y, z of the body frame).
    MagnetometerAxis(usize),
    /// Star-tracker quaternion component 0..=3 (scalar first: w, x, y, z).
    StarTrackerComponent(usize),
}

/// Everything the prefilter can reject, with what was wrong (one error enum for the crate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrefilterError {
    /// A configuration value is invalid; `field` names it.
    InvalidConfig {
        /// Field path, e.g. `sun_sensors[3].max_current_a`.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The input is NaN or infinite.
    NonFinite {
        /// The offending input.
        input: Input,
    },
    /// The input is finite but outside its physical or instrument range.
    OutOfRange {
        /// The offending input.
        input: Input,
        /// The value read, in the input's unit (A, nT, or 1 for quaternion components).
        value: f64,
    },
    /// Every usable sun sensor is below the dark threshold: the spacecraft is in eclipse (or all
    /// faces are shadowed).
    Eclipse,
    /// Both faces of an axis pair are lit: the dimmer one can only be lit by the Earth's albedo
    /// (or stray light), so the Max Current selection on that axis, and the vector, carries it.
    AlbedoDetected {
        /// Normalised current `I / I_max` of the dimmer face of the first such pair.
        dimmer_reading: f64,
    },
    /// Light is seen but the Max Current vector is shorter than
    /// [`PrefilterConfig::min_sun_vector_norm`] (penumbra, or only albedo or stray light).
    TooLittleCurrent {
        /// Norm of the unnormalised Max Current vector (1 = full Sun, no albedo).
        norm: f64,
    },
    /// The faces that can be used do not observe all three axes (normal matrix ill-conditioned).
    DegenerateGeometry {
        /// Smallest over largest eigenvalue of the normal matrix of the equations used.
        conditioning: f64,
    },
    /// The magnetometer field is below [`PrefilterConfig::min_field_nt`]: its direction is noise.
    FieldTooWeak {
        /// Magnitude of the measured field, nT.
        magnitude_nt: f64,
    },
    /// The star-tracker quaternion norm differs from 1 by more than
    /// [`PrefilterConfig::quaternion_norm_tolerance`].
    QuaternionNotUnit {
        /// The norm received.
        norm: f64,
    },
}

impl core::fmt::Display for PrefilterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::InvalidConfig { field, reason } => write!(f, "invalid config {field}: {reason}"),
            Self::NonFinite { input } => write!(f, "non-finite input {input:?}"),
            Self::OutOfRange { input, value } => write!(f, "input {input:?} out of range: {value}"),
            Self::Eclipse => write!(f, "eclipse: every sun sensor is dark"),
            Self::AlbedoDetected { dimmer_reading } => write!(
                f,
                "albedo detected: both faces of an axis pair lit (dimmer reads {dimmer_reading:.3} of full Sun)"
            ),
            Self::TooLittleCurrent { norm } => {
                write!(f, "too little sun-sensor current (vector norm {norm:.3})")
            }
            Self::DegenerateGeometry { conditioning } => {
                write!(
                    f,
                    "degenerate sun-sensor geometry (conditioning {conditioning:.2e})"
                )
            }
            Self::FieldTooWeak { magnitude_nt } => {
                write!(f, "magnetic field too weak ({magnitude_nt:.1} nT)")
            }
            Self::QuaternionNotUnit { norm } => write!(f, "quaternion norm {norm} is not 1"),
        }
    }
}

impl std::error::Error for PrefilterError {}

/// Mounting and calibration of one coarse sun sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunSensorMount {
    /// Outward normal of the photodiode in body axes (any non-zero length; normalised at
    /// construction).
    pub normal_body: Vector3<f64>,
    /// Short-circuit current at normal incidence of the full Sun (1 AU), A. The cosine law is
    /// `I = max_current_a * max(0, n . s)` (Bhanderi 2005, eq. 1).
    pub max_current_a: f64,
}

/// Configuration of the prefilter (filled by the caller from its scenario or mission file; this
/// crate does not depend on the simulator).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrefilterConfig<const N: usize> {
    /// The coarse sun sensors.
    pub sun_sensors: [SunSensorMount; N],
    /// Normalised current `I / I_max` below which a face counts as dark (noise floor), 1.
    pub dark_fraction: f64,
    /// Lowest valid normalised reading (a small negative value allows for offset noise), 1.
    pub min_reading_fraction: f64,
    /// Highest valid normalised reading (full Sun plus the largest albedo, below ADC saturation), 1.
    pub max_reading_fraction: f64,
    /// Least norm of the unnormalised Max Current vector for a valid sun vector, 1 (full Sun
    /// gives 1).
    pub min_sun_vector_norm: f64,
    /// Least ratio of the smallest to the largest eigenvalue of the normal matrix, 1.
    pub min_conditioning: f64,
    /// Magnetometer range: a component with `|B| >= mag_range_nt` is saturated, nT.
    pub mag_range_nt: f64,
    /// Least field magnitude with a meaningful direction, nT.
    pub min_field_nt: f64,
    /// Largest accepted `| |q| - 1 |` of a star-tracker quaternion, 1.
    pub quaternion_norm_tolerance: f64,
}

/// The instrument figures from which [`PrefilterConfig::from_figures`] derives every threshold
/// (a mission or scenario file holds these; the prefilter does not read files).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFigures<const N: usize> {
    /// Outward normal of each sun sensor, body axes.
    pub sun_normals_body: [Vector3<f64>; N],
    /// Short-circuit current at normal incidence of the full Sun, A (all sensors alike).
    pub sun_max_current_a: f64,
    /// White noise of one sun-sensor reading, 1 sigma, A.
    pub sun_noise_sigma_a: f64,
    /// Largest constant offset of a sun-sensor reading (dark current, ADC offset), A.
    pub sun_offset_a: f64,
    /// ADC full scale of a sun-sensor reading, A.
    pub sun_full_scale_a: f64,
    /// Magnetometer range per axis, nT.
    pub mag_range_nt: f64,
}

impl<const N: usize> PrefilterConfig<N> {
    /// The configuration for instruments with these figures; the one place the thresholds are
    /// chosen, so the prefilter service and the in-process engine agree bit for bit:
    /// - dark (and albedo) threshold: the offset plus four noise sigmas (a dark diode passes it
    ///   with probability 3e-5 per reading), relative to the full-Sun current;
    /// - readable range: minus the same margin up to the ADC full scale;
    /// - a Max Current vector of norm at least 0.5 (below half the Sun's flux, deep penumbra,
    ///   noise and albedo dominate);
    /// - normal-matrix conditioning at least 0.05 (an axis seen at less than about 13 deg);
    /// - a field of at least 1000 nT (the weakest LEO field is about 18 000 nT);
    /// - unit quaternions to 1e-3 (trackers quantise far finer; 1e-3 flags corruption).
    pub fn from_figures(figures: &SensorFigures<N>) -> Self {
        let margin = figures.sun_offset_a.abs() + 4.0 * figures.sun_noise_sigma_a;
        let i_max = figures.sun_max_current_a;
        PrefilterConfig {
            sun_sensors: figures.sun_normals_body.map(|normal_body| SunSensorMount {
                normal_body,
                max_current_a: i_max,
            }),
            dark_fraction: margin / i_max,
            min_reading_fraction: -margin / i_max,
            max_reading_fraction: figures.sun_full_scale_a / i_max,
            min_sun_vector_norm: 0.5,
            min_conditioning: 0.05,
            mag_range_nt: figures.mag_range_nt,
            min_field_nt: 1_000.0,
            quaternion_norm_tolerance: 1e-3,
        }
    }
}

/// A validated sun vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunVector {
    /// Unit vector from the spacecraft to the Sun, body axes.
    pub direction_body: Unit<Vector3<f64>>,
    /// Norm of the unnormalised Max Current vector (1 in full Sun without albedo), 1.
    pub norm: f64,
    /// Number of sensors rejected in this reading (each also counted) and left out.
    pub sensors_rejected: usize,
}

/// A validated magnetometer measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagVector {
    /// Unit vector along the measured field, body axes.
    pub direction_body: Unit<Vector3<f64>>,
    /// Magnitude of the measured field, nT.
    pub magnitude_nt: f64,
    /// The measured field itself, body axes, nT (`direction_body * magnitude_nt`).
    pub field_body_nt: Vector3<f64>,
}

/// How many inputs were accepted and rejected, by reason (monotonic, for health telemetry).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PrefilterCounters {
    /// Sun vectors produced.
    pub sun_accepted: u64,
    /// Single sun sensors rejected as NaN or infinite.
    pub sun_sensor_non_finite: u64,
    /// Single sun sensors rejected as out of range.
    pub sun_sensor_out_of_range: u64,
    /// Sun readings withheld: eclipse.
    pub sun_eclipse: u64,
    /// Sun readings withheld: albedo detected (both faces of a pair lit).
    pub sun_albedo_detected: u64,
    /// Sun readings withheld: too little current.
    pub sun_too_little_current: u64,
    /// Sun readings withheld: degenerate geometry.
    pub sun_degenerate_geometry: u64,
    /// Sun readings withheld because no sensor at all was usable.
    pub sun_no_valid_sensor: u64,
    /// Magnetometer vectors produced.
    pub mag_accepted: u64,
    /// Magnetometer readings rejected as NaN or infinite.
    pub mag_non_finite: u64,
    /// Magnetometer readings rejected as saturated (out of range).
    pub mag_out_of_range: u64,
    /// Magnetometer readings rejected as too weak.
    pub mag_too_weak: u64,
    /// Star-tracker quaternions produced.
    pub star_tracker_accepted: u64,
    /// Star-tracker quaternions rejected as NaN or infinite.
    pub star_tracker_non_finite: u64,
    /// Star-tracker quaternions rejected as not unit.
    pub star_tracker_not_unit: u64,
}

/// The prefilter: validated configuration, the face and pair structure derived from it, and
/// the rejection counters. `N` is the number of coarse sun sensors (9 on SEAM).
#[derive(Clone, Debug)]
pub struct Prefilter<const N: usize> {
    config: PrefilterConfig<N>,
    /// Face index of each sensor.
    face_of_sensor: [usize; N],
    /// Unit outward normal of each face (first `face_count` entries used).
    face_normal: [Vector3<f64>; N],
    /// Opposite face of each face, if one is mounted.
    opposite_face: [Option<usize>; N],
    face_count: usize,
    counters: PrefilterCounters,
}

fn positive_finite(value: f64) -> bool {
    value.is_finite() && value > 0.0
}

/// Smallest over largest eigenvalue of a symmetric positive semi-definite 3x3 matrix (0 when the
/// matrix is zero).
fn conditioning(normal_matrix: &Matrix3<f64>) -> f64 {
    let eigen = SymmetricEigen::new(*normal_matrix);
    let max = eigen.eigenvalues.max();
    if max > 0.0 {
        eigen.eigenvalues.min().max(0.0) / max
    } else {
        0.0
    }
}

impl<const N: usize> Prefilter<N> {
    /// Validates the configuration and derives the faces and axis pairs.
    ///
    /// # Errors
    /// [`PrefilterError::InvalidConfig`] naming the first bad field: a non-finite or zero normal,
    /// a non-positive current, thresholds out of order, or faces that do not span three
    /// dimensions (then no sun vector could ever be formed).
    pub fn new(config: PrefilterConfig<N>) -> Result<Self, PrefilterError> {
        let invalid = |field, reason| Err(PrefilterError::InvalidConfig { field, reason });
        if N == 0 {
            return invalid("sun_sensors", "at least one sun sensor is needed");
        }
        let mut face_of_sensor = [0usize; N];
        let mut face_normal = [Vector3::zeros(); N];
        let mut face_count = 0usize;
        for (index, mount) in config.sun_sensors.iter().enumerate() {
            let norm = mount.normal_body.norm();
            if !positive_finite(norm) {
                return invalid("sun_sensors[].normal_body", "must be finite and non-zero");
            }
            if !positive_finite(mount.max_current_a) {
                return invalid("sun_sensors[].max_current_a", "must be finite and > 0");
            }
            let normal = mount.normal_body / norm;
            let existing = face_normal[..face_count]
                .iter()
                .position(|n| n.dot(&normal) > SAME_FACE_COS);
            face_of_sensor[index] = match existing {
                Some(face) => face,
                None => {
                    face_normal[face_count] = normal;
                    face_count += 1;
                    face_count - 1
                }
            };
        }
        let mut opposite_face = [None; N];
        for face in 0..face_count {
            opposite_face[face] = (0..face_count)
                .find(|&other| face_normal[face].dot(&face_normal[other]) < -SAME_FACE_COS);
        }
        let thresholds_ok = config.dark_fraction.is_finite()
            && config.dark_fraction > 0.0
            && config.dark_fraction < 1.0;
        if !thresholds_ok {
            return invalid("dark_fraction", "must be in (0, 1)");
        }
        if !(config.min_reading_fraction.is_finite() && config.min_reading_fraction <= 0.0) {
            return invalid("min_reading_fraction", "must be finite and <= 0");
        }
        if !(config.max_reading_fraction.is_finite() && config.max_reading_fraction >= 1.0) {
            return invalid("max_reading_fraction", "must be finite and >= 1");
        }
        if !(positive_finite(config.min_sun_vector_norm) && config.min_sun_vector_norm < 1.0) {
            return invalid("min_sun_vector_norm", "must be in (0, 1)");
        }
        if !(positive_finite(config.min_conditioning) && config.min_conditioning < 1.0) {
            return invalid("min_conditioning", "must be in (0, 1)");
        }
        if !positive_finite(config.mag_range_nt) {
            return invalid("mag_range_nt", "must be finite and > 0");
        }
        if !(positive_finite(config.min_field_nt) && config.min_field_nt < config.mag_range_nt) {
            return invalid("min_field_nt", "must be > 0 and below mag_range_nt");
        }
        if !(positive_finite(config.quaternion_norm_tolerance)
            && config.quaternion_norm_tolerance < 0.5)
        {
            return invalid("quaternion_norm_tolerance", "must be in (0, 0.5)");
        }
        let all_faces: Matrix3<f64> = face_normal[..face_count]
            .iter()
            .map(|n| n * n.transpose())
            .sum();
        if conditioning(&all_faces) < config.min_conditioning {
            return invalid(
                "sun_sensors",
                "the sensor normals do not span three dimensions",
            );
        }
        Ok(Self {
            config,
            face_of_sensor,
            face_normal,
            opposite_face,
            face_count,
            counters: PrefilterCounters::default(),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &PrefilterConfig<N> {
        &self.config
    }

    /// Acceptance and rejection counts so far.
    pub fn counters(&self) -> &PrefilterCounters {
        &self.counters
    }

    /// Number of distinct faces found among the sensor normals.
    pub fn face_count(&self) -> usize {
        self.face_count
    }

    /// Number of axis pairs (faces with a mounted opposite face).
    pub fn axis_pair_count(&self) -> usize {
        self.opposite_face[..self.face_count]
            .iter()
            .filter(|o| o.is_some())
            .count()
            / 2
    }

    /// Max Current sun vector from the sun-sensor currents `currents_a[i]` (A, order of
    /// [`PrefilterConfig::sun_sensors`]); see the crate documentation for the algorithm.
    ///
    /// A NaN, infinite or out-of-range single current is left out of this reading and counted
    /// (`sun_sensor_non_finite`, `sun_sensor_out_of_range`); the remaining sensors are used if
    /// they still observe every axis.
    ///
    /// # Errors
    /// [`PrefilterError::Eclipse`], [`PrefilterError::AlbedoDetected`],
    /// [`PrefilterError::TooLittleCurrent`],
    /// [`PrefilterError::DegenerateGeometry`], or, when no sensor at all is usable, the rejection
    /// of the first sensor ([`PrefilterError::NonFinite`] or [`PrefilterError::OutOfRange`]).
    pub fn sun_vector(&mut self, currents_a: &[f64; N]) -> Result<SunVector, PrefilterError> {
        let result = self.max_current(currents_a);
        let counter = match &result {
            Ok(_) => &mut self.counters.sun_accepted,
            Err(PrefilterError::Eclipse) => &mut self.counters.sun_eclipse,
            Err(PrefilterError::AlbedoDetected { .. }) => &mut self.counters.sun_albedo_detected,
            Err(PrefilterError::TooLittleCurrent { .. }) => {
                &mut self.counters.sun_too_little_current
            }
            Err(PrefilterError::DegenerateGeometry { .. }) => {
                &mut self.counters.sun_degenerate_geometry
            }
            Err(_) => &mut self.counters.sun_no_valid_sensor,
        };
        *counter += 1;
        result
    }

    fn max_current(&mut self, currents_a: &[f64; N]) -> Result<SunVector, PrefilterError> {
        let mut face_sum = [0.0f64; N];
        let mut face_members = [0u32; N];
        let mut first_rejection = None;
        let mut sensors_rejected = 0usize;
        for (index, (&current, mount)) in
            currents_a.iter().zip(&self.config.sun_sensors).enumerate()
        {
            let input = Input::SunSensor(index);
            let fraction = current / mount.max_current_a;
            let rejection = if !current.is_finite() {
                self.counters.sun_sensor_non_finite += 1;
                Some(PrefilterError::NonFinite { input })
            } else if fraction < self.config.min_reading_fraction
                || fraction > self.config.max_reading_fraction
            {
                self.counters.sun_sensor_out_of_range += 1;
                Some(PrefilterError::OutOfRange {
                    input,
                    value: current,
                })
            } else {
                None
            };
            match rejection {
                Some(error) => {
                    sensors_rejected += 1;
                    first_rejection.get_or_insert(error);
                }
                None => {
                    face_sum[self.face_of_sensor[index]] += fraction;
                    face_members[self.face_of_sensor[index]] += 1;
                }
            }
        }
        if let Some(error) = first_rejection
            && sensors_rejected == N
        {
            return Err(error);
        }
        let mut face_reading = [None; N];
        for face in 0..self.face_count {
            if face_members[face] > 0 {
                face_reading[face] = Some(face_sum[face] / f64::from(face_members[face]));
            }
        }
        let dark = self.config.dark_fraction;
        if face_reading.iter().flatten().all(|&reading| reading < dark) {
            return Err(PrefilterError::Eclipse);
        }
        let mut normal_matrix = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        for face in 0..self.face_count {
            let Some(reading) = face_reading[face] else {
                continue;
            };
            let normal = &self.face_normal[face];
            match self.opposite_face[face].and_then(|opposite| face_reading[opposite]) {
                // Axis pair: counted once, from the face with the larger current (Max Current);
                // the Sun lights at most one face of a pair, so a lit dimmer face is albedo.
                Some(opposite_reading) => {
                    let dimmer_reading = reading.min(opposite_reading);
                    if dimmer_reading >= dark {
                        return Err(PrefilterError::AlbedoDetected { dimmer_reading });
                    }
                    if reading > opposite_reading
                        || (reading == opposite_reading && self.opposite_face[face] > Some(face))
                    {
                        normal_matrix += normal * normal.transpose();
                        rhs += normal * reading;
                    }
                }
                // Face without a usable opposite: used only when lit.
                None => {
                    if reading >= dark {
                        normal_matrix += normal * normal.transpose();
                        rhs += normal * reading;
                    }
                }
            }
        }
        let conditioning = conditioning(&normal_matrix);
        if conditioning < self.config.min_conditioning {
            return Err(PrefilterError::DegenerateGeometry { conditioning });
        }
        let solution = normal_matrix
            .cholesky()
            .map(|cholesky| cholesky.solve(&rhs))
            .ok_or(PrefilterError::DegenerateGeometry { conditioning })?;
        let norm = solution.norm();
        if norm < self.config.min_sun_vector_norm {
            return Err(PrefilterError::TooLittleCurrent { norm });
        }
        Ok(SunVector {
            direction_body: Unit::new_unchecked(solution / norm),
            norm,
            sensors_rejected,
        })
    }

    /// Checks a magnetometer reading `field_body_nt` (body axes, nT) and splits it into unit
    /// vector and magnitude.
    ///
    /// # Errors
    /// [`PrefilterError::NonFinite`] or [`PrefilterError::OutOfRange`] (saturated axis,
    /// `|B_i| >= mag_range_nt`) naming the axis, or [`PrefilterError::FieldTooWeak`].
    pub fn magnetometer(&mut self, field_body_nt: &[f64; 3]) -> Result<MagVector, PrefilterError> {
        for (axis, &value) in field_body_nt.iter().enumerate() {
            let input = Input::MagnetometerAxis(axis);
            if !value.is_finite() {
                self.counters.mag_non_finite += 1;
                return Err(PrefilterError::NonFinite { input });
            }
            if value.abs() >= self.config.mag_range_nt {
                self.counters.mag_out_of_range += 1;
                return Err(PrefilterError::OutOfRange { input, value });
            }
        }
        let field = Vector3::from(*field_body_nt);
        let magnitude_nt = field.norm();
        if magnitude_nt < self.config.min_field_nt {
            self.counters.mag_too_weak += 1;
            return Err(PrefilterError::FieldTooWeak { magnitude_nt });
        }
        self.counters.mag_accepted += 1;
        Ok(MagVector {
            direction_body: Unit::new_unchecked(field / magnitude_nt),
            magnitude_nt,
            field_body_nt: field,
        })
    }

    /// Checks a star-tracker quaternion `q_wxyz` (scalar first, `q_body_from_eci`), normalises
    /// it and returns it with a non-negative scalar part (q and -q are the same rotation).
    ///
    /// # Errors
    /// [`PrefilterError::NonFinite`] naming the component, or
    /// [`PrefilterError::QuaternionNotUnit`].
    pub fn star_tracker(
        &mut self,
        q_wxyz: &[f64; 4],
    ) -> Result<UnitQuaternion<f64>, PrefilterError> {
        if let Some(component) = q_wxyz.iter().position(|c| !c.is_finite()) {
            self.counters.star_tracker_non_finite += 1;
            return Err(PrefilterError::NonFinite {
                input: Input::StarTrackerComponent(component),
            });
        }
        let sign = if q_wxyz[0] < 0.0 { -1.0 } else { 1.0 };
        let q = nalgebra::Quaternion::new(q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]) * sign;
        let norm = q.norm();
        if (norm - 1.0).abs() > self.config.quaternion_norm_tolerance {
            self.counters.star_tracker_not_unit += 1;
            return Err(PrefilterError::QuaternionNotUnit { norm });
        }
        self.counters.star_tracker_accepted += 1;
        Ok(UnitQuaternion::new_normalize(q))
    }
}
