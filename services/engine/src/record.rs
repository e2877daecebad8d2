//! The per-step record of a run (truth, estimates, 1-sigma, errors) and its CSV writer.
//!
//! Missing values (no estimate yet, a sensor that is off) are written as `NaN`. Numbers are
//! written with Rust's shortest round-trip formatting, so the file is a bit-exact image of the
//! run and two runs with the same seed give byte-identical files.

use attitude_ukf::AttitudeEstimate;
use mission::orbit::OrbitOutput;
use mission::telemetry::AcceptedUpdates;
use nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::EngineError;

/// Everything recorded at one engine step. Units in the names: rad/s are written as deg/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Seconds since the scenario epoch.
    pub t_s: f64,
    /// True fraction of the solar disc visible (1 sunlit, 0 umbra).
    pub lit_fraction: f64,
    /// GPS receiver powered (true state of the rail).
    pub gps_power_on: bool,
    /// Bit set of the attitude measurements accepted this step: 1 sun, 2 mag, 4 st1, 8 st2.
    pub measurements_used: u8,
    /// True `q_body_from_eci`, `[w, x, y, z]`.
    pub q_true_wxyz: [f64; 4],
    /// Estimated `q_body_from_eci`, `[w, x, y, z]`.
    pub q_est_wxyz: [f64; 4],
    /// Angle between the prefilter's sun vector (if one was produced) and the true Sun, deg.
    pub sun_vector_error_deg: f64,
    /// Attitude error angle, deg.
    pub attitude_error_deg: f64,
    /// Attitude error components (body axes, small-angle vector), deg.
    pub attitude_error_body_deg: [f64; 3],
    /// Attitude 1-sigma per body axis, deg.
    pub attitude_sigma_deg: [f64; 3],
    /// True body rate, deg/s.
    pub omega_true_deg_s: [f64; 3],
    /// Estimated body rate, deg/s.
    pub omega_est_deg_s: [f64; 3],
    /// Body-rate 1-sigma, deg/s.
    pub omega_sigma_deg_s: [f64; 3],
    /// True magnetometer bias, nT.
    pub mag_bias_true_nt: [f64; 3],
    /// Estimated magnetometer bias, nT.
    pub mag_bias_est_nt: [f64; 3],
    /// Magnetometer-bias 1-sigma, nT.
    pub mag_bias_sigma_nt: [f64; 3],
    /// True position, GCRF, m.
    pub r_true_m: [f64; 3],
    /// Estimated position, GCRF, m.
    pub r_est_m: [f64; 3],
    /// Position 1-sigma per GCRF axis, m.
    pub r_sigma_m: [f64; 3],
    /// Position error magnitude, m.
    pub position_error_m: f64,
    /// True velocity, GCRF, m/s.
    pub v_true_m_s: [f64; 3],
    /// Estimated velocity, GCRF, m/s.
    pub v_est_m_s: [f64; 3],
    /// Velocity 1-sigma per GCRF axis, m/s.
    pub v_sigma_m_s: [f64; 3],
    /// Velocity error magnitude, m/s.
    pub velocity_error_m_s: f64,
    /// Attitude NEES (3 dof: attitude error against the attitude covariance block).
    pub attitude_nees: f64,
    /// Orbit NEES (6 dof).
    pub orbit_nees: f64,
    /// NIS of the accepted attitude updates (3 dof each): sun, magnetometer, frame and boom
    /// star tracker (the bit order of `measurements_used`); NaN where not accepted.
    pub attitude_nis: [f64; 4],
    /// NIS of the GPS fix used in this step (6 dof), NaN without one.
    pub orbit_nis: f64,
    /// Pre-fit position residual of the GPS fix used in this step: fix position minus the
    /// orbit filter's position predicted to the fix time, GCRF, m; NaN without one.
    pub orbit_innovation_m: [f64; 3],
}

impl Default for StepRecord {
    fn default() -> Self {
        let nan3 = [f64::NAN; 3];
        Self {
            t_s: f64::NAN,
            lit_fraction: f64::NAN,
            gps_power_on: false,
            measurements_used: 0,
            q_true_wxyz: [f64::NAN; 4],
            q_est_wxyz: [f64::NAN; 4],
            sun_vector_error_deg: f64::NAN,
            attitude_error_deg: f64::NAN,
            attitude_error_body_deg: nan3,
            attitude_sigma_deg: nan3,
            omega_true_deg_s: nan3,
            omega_est_deg_s: nan3,
            omega_sigma_deg_s: nan3,
            mag_bias_true_nt: nan3,
            mag_bias_est_nt: nan3,
            mag_bias_sigma_nt: nan3,
            r_true_m: nan3,
            r_est_m: nan3,
            r_sigma_m: nan3,
            position_error_m: f64::NAN,
            v_true_m_s: nan3,
            v_est_m_s: nan3,
            v_sigma_m_s: nan3,
            velocity_error_m_s: f64::NAN,
            attitude_nees: f64::NAN,
            orbit_nees: f64::NAN,
            attitude_nis: [f64::NAN; 4],
            orbit_nis: f64::NAN,
            orbit_innovation_m: nan3,
        }
    }
}

/// The true state at one step, as [`StepRecord::evaluate`] needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthAt {
    /// Fraction of the solar disc visible (1 sunlit, 0 umbra).
    pub lit_fraction: f64,
    /// GPS receiver powered.
    pub gps_power_on: bool,
    /// `q_body_from_eci`.
    pub q_body_from_eci: UnitQuaternion<f64>,
    /// Body rate w.r.t. GCRF, body axes, rad/s.
    pub omega_body_rad_s: Vector3<f64>,
    /// Magnetometer bias, body axes, nT.
    pub mag_bias_nt: Vector3<f64>,
    /// Position, GCRF, m.
    pub r_eci_m: Vector3<f64>,
    /// Velocity, GCRF, m/s.
    pub v_eci_m_s: Vector3<f64>,
}

impl TruthAt {
    /// The truth as the evaluation-only payload carries it (`sim`'s `TruthSnapshot::payload`):
    /// the engine and the recorder of `aods run` read the truth through this one conversion.
    pub fn from_payload(truth: &ipc_types::Truth) -> Self {
        Self {
            lit_fraction: truth.lit_fraction,
            gps_power_on: truth.gps_power_on != 0,
            q_body_from_eci: mission::wire::unit_quaternion(&truth.q_body_from_eci_wxyz),
            omega_body_rad_s: Vector3::from(truth.omega_body_rad_s),
            mag_bias_nt: Vector3::from(truth.mag_bias_body_nT),
            r_eci_m: Vector3::from(truth.r_eci_m),
            v_eci_m_s: Vector3::from(truth.v_eci_m_s),
        }
    }
}

/// What the orbit filter reports of the GPS fix it used in a step, as
/// [`StepRecord::evaluate`] needs it; `None` fields (all of them in a step without a used fix)
/// are recorded as NaN.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FixUpdate {
    /// NIS of the fix (6 dof).
    pub nis: Option<f64>,
    /// Pre-fit position residual: fix position minus the filter's position predicted to the
    /// fix time, GCRF, m.
    pub innovation_position_m: Option<Vector3<f64>>,
}

impl FixUpdate {
    /// What an orbit step reports of its fix.
    pub fn of_step(step: &mission::OrbitStep) -> Self {
        Self {
            nis: step.nis,
            innovation_position_m: step.innovation_position_m,
        }
    }

    /// What an orbit-estimate payload reports of its fix.
    pub fn of_report(report: &mission::wire::OrbitReport) -> Self {
        Self {
            nis: report.fix_nis,
            innovation_position_m: report.fix_innovation_position_m,
        }
    }
}

fn sigmas(cov: &Matrix3<f64>) -> [f64; 3] {
    [cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt(), cov[(2, 2)].sqrt()]
}

impl StepRecord {
    /// The record of the step at `t_s` (s since the epoch): the errors of the attitude
    /// estimate valid at the step, of the orbit estimate moved to the step (`orbit_now`, with
    /// the covariance of the output it was moved from) and, where the orbit filter made an
    /// output at this very step (`orbit_output`), the orbit NEES (only there does the
    /// covariance belong to the estimate). The one evaluation of both `aods sim` (the
    /// engine) and `aods run` (the bus recorder), so the two agree by construction; the
    /// prefilter's sun-vector error is the engine's to add (the bus does not carry the true
    /// Sun). `updates` are the attitude filter's accepted updates of the step, `fix` what the
    /// orbit filter reports of the GPS fix used in it.
    pub fn evaluate(
        t_s: f64,
        truth: &TruthAt,
        attitude: Option<&AttitudeEstimate>,
        updates: &AcceptedUpdates,
        orbit_now: Option<&OrbitOutput>,
        orbit_output: Option<&OrbitOutput>,
        fix: &FixUpdate,
    ) -> StepRecord {
        let mut record = StepRecord {
            t_s,
            measurements_used: updates.measurements_used,
            attitude_nis: [0, 1, 2, 3].map(|i| updates.nis_or_nan(i)),
            orbit_nis: fix.nis.unwrap_or(f64::NAN),
            orbit_innovation_m: fix
                .innovation_position_m
                .map_or([f64::NAN; 3], Vector3::into),
            lit_fraction: truth.lit_fraction,
            gps_power_on: truth.gps_power_on,
            q_true_wxyz: mission::wire::wxyz(truth.q_body_from_eci.quaternion()),
            omega_true_deg_s: truth.omega_body_rad_s.map(f64::to_degrees).into(),
            mag_bias_true_nt: truth.mag_bias_nt.into(),
            r_true_m: truth.r_eci_m.into(),
            v_true_m_s: truth.v_eci_m_s.into(),
            ..StepRecord::default()
        };
        if let Some(est) = attitude {
            let error = attitude_ukf::quaternion::attitude_residual(
                &truth.q_body_from_eci,
                &est.q_body_from_eci,
            );
            let p_att = est.covariance.fixed_view::<3, 3>(0, 0).into_owned();
            record.q_est_wxyz = mission::wire::wxyz(est.q_body_from_eci.quaternion());
            record.attitude_error_deg = truth
                .q_body_from_eci
                .angle_to(&est.q_body_from_eci)
                .to_degrees();
            record.attitude_error_body_deg = error.map(f64::to_degrees).into();
            record.attitude_sigma_deg = sigmas(&p_att).map(f64::to_degrees);
            record.omega_est_deg_s = est.omega_body_rad_s.map(f64::to_degrees).into();
            record.omega_sigma_deg_s =
                sigmas(&est.covariance.fixed_view::<3, 3>(3, 3).into_owned()).map(f64::to_degrees);
            record.mag_bias_est_nt = est.mag_bias_nt.into();
            record.mag_bias_sigma_nt =
                sigmas(&est.covariance.fixed_view::<3, 3>(6, 6).into_owned());
            record.attitude_nees = ukf::nees(&error, &p_att).unwrap_or(f64::NAN);
        }
        if let Some(now) = orbit_now {
            record.r_est_m = now.r_eci_m.into();
            record.v_est_m_s = now.v_eci_m_s.into();
            record.r_sigma_m = sigmas(&now.covariance.fixed_view::<3, 3>(0, 0).into_owned());
            record.v_sigma_m_s = sigmas(&now.covariance.fixed_view::<3, 3>(3, 3).into_owned());
            record.position_error_m = (now.r_eci_m - truth.r_eci_m).norm();
            record.velocity_error_m_s = (now.v_eci_m_s - truth.v_eci_m_s).norm();
        }
        if let Some(output) = orbit_output {
            let mut error = SVector::<f64, 6>::zeros();
            error
                .fixed_rows_mut::<3>(0)
                .copy_from(&(output.r_eci_m - truth.r_eci_m));
            error
                .fixed_rows_mut::<3>(3)
                .copy_from(&(output.v_eci_m_s - truth.v_eci_m_s));
            record.orbit_nees = ukf::nees(&error, &output.covariance).unwrap_or(f64::NAN);
        }
        record
    }
}

/// Number of CSV columns.
pub const COLUMN_COUNT: usize = 68;

impl StepRecord {
    /// The record as (column name, value) pairs: the one place names and values are paired.
    pub fn columns(&self) -> [(&'static str, f64); COLUMN_COUNT] {
        let [qtw, qtx, qty, qtz] = self.q_true_wxyz;
        let [qew, qex, qey, qez] = self.q_est_wxyz;
        let [aex, aey, aez] = self.attitude_error_body_deg;
        let [asx, asy, asz] = self.attitude_sigma_deg;
        let [wtx, wty, wtz] = self.omega_true_deg_s;
        let [wex, wey, wez] = self.omega_est_deg_s;
        let [wsx, wsy, wsz] = self.omega_sigma_deg_s;
        let [btx, bty, btz] = self.mag_bias_true_nt;
        let [bex, bey, bez] = self.mag_bias_est_nt;
        let [bsx, bsy, bsz] = self.mag_bias_sigma_nt;
        let [rtx, rty, rtz] = self.r_true_m;
        let [rex, rey, rez] = self.r_est_m;
        let [rsx, rsy, rsz] = self.r_sigma_m;
        let [vtx, vty, vtz] = self.v_true_m_s;
        let [vex, vey, vez] = self.v_est_m_s;
        let [vsx, vsy, vsz] = self.v_sigma_m_s;
        let [nis_sun, nis_mag, nis_st1, nis_st2] = self.attitude_nis;
        let [nux, nuy, nuz] = self.orbit_innovation_m;
        [
            ("t_s", self.t_s),
            ("lit_fraction", self.lit_fraction),
            ("gps_power_on", f64::from(u8::from(self.gps_power_on))),
            ("measurements_used", f64::from(self.measurements_used)),
            ("q_true_w", qtw),
            ("q_true_x", qtx),
            ("q_true_y", qty),
            ("q_true_z", qtz),
            ("q_est_w", qew),
            ("q_est_x", qex),
            ("q_est_y", qey),
            ("q_est_z", qez),
            ("sun_vector_error_deg", self.sun_vector_error_deg),
            ("attitude_error_deg", self.attitude_error_deg),
            ("attitude_error_x_deg", aex),
            ("attitude_error_y_deg", aey),
            ("attitude_error_z_deg", aez),
            ("attitude_sigma_x_deg", asx),
            ("attitude_sigma_y_deg", asy),
            ("attitude_sigma_z_deg", asz),
            ("omega_true_x_deg_s", wtx),
            ("omega_true_y_deg_s", wty),
            ("omega_true_z_deg_s", wtz),
            ("omega_est_x_deg_s", wex),
            ("omega_est_y_deg_s", wey),
            ("omega_est_z_deg_s", wez),
            ("omega_sigma_x_deg_s", wsx),
            ("omega_sigma_y_deg_s", wsy),
            ("omega_sigma_z_deg_s", wsz),
            ("mag_bias_true_x_nT", btx),
            ("mag_bias_true_y_nT", bty),
            ("mag_bias_true_z_nT", btz),
            ("mag_bias_est_x_nT", bex),
            ("mag_bias_est_y_nT", bey),
            ("mag_bias_est_z_nT", bez),
            ("mag_bias_sigma_x_nT", bsx),
            ("mag_bias_sigma_y_nT", bsy),
            ("mag_bias_sigma_z_nT", bsz),
            ("r_true_x_m", rtx),
            ("r_true_y_m", rty),
            ("r_true_z_m", rtz),
            ("r_est_x_m", rex),
            ("r_est_y_m", rey),
            ("r_est_z_m", rez),
            ("r_sigma_x_m", rsx),
            ("r_sigma_y_m", rsy),
            ("r_sigma_z_m", rsz),
            ("position_error_m", self.position_error_m),
            ("v_true_x_m_s", vtx),
            ("v_true_y_m_s", vty),
            ("v_true_z_m_s", vtz),
            ("v_est_x_m_s", vex),
            ("v_est_y_m_s", vey),
            ("v_est_z_m_s", vez),
            ("v_sigma_x_m_s", vsx),
            ("v_sigma_y_m_s", vsy),
            ("v_sigma_z_m_s", vsz),
            ("velocity_error_m_s", self.velocity_error_m_s),
            ("attitude_nees", self.attitude_nees),
            ("orbit_nees", self.orbit_nees),
            ("nis_sun", nis_sun),
            ("nis_mag", nis_mag),
            ("nis_star_tracker_frame", nis_st1),
            ("nis_star_tracker_boom", nis_st2),
            ("orbit_nis", self.orbit_nis),
            ("orbit_innovation_x_m", nux),
            ("orbit_innovation_y_m", nuy),
            ("orbit_innovation_z_m", nuz),
        ]
    }
}

/// Writes [`StepRecord`]s as CSV with a header line, to `<path>.partial` until
/// [`CsvWriter::finish`] renames it to `path`: a run that fails (a full or read-only file
/// system, an interrupted run) leaves no file at `path` that could be taken for its result,
/// and dropping an unfinished writer removes the partial file.
#[derive(Debug)]
pub struct CsvWriter {
    out: Option<BufWriter<File>>,
    path: PathBuf,
    partial: PathBuf,
}

impl CsvWriter {
    /// Creates (truncates) `<path>.partial`, writes the header, and removes an older file at
    /// `path` (a previous run's result).
    ///
    /// # Errors
    /// [`EngineError::Csv`] naming the file.
    pub fn create(path: &Path) -> Result<Self, EngineError> {
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let io = |source| EngineError::Csv {
            path: partial.clone(),
            source,
        };
        let file = File::create(&partial).map_err(io)?;
        let mut writer = Self {
            out: Some(BufWriter::new(file)),
            path: path.to_path_buf(),
            partial: partial.clone(),
        };
        match std::fs::remove_file(path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(EngineError::Csv {
                    path: path.to_path_buf(),
                    source,
                });
            }
        }
        let header: Vec<&str> = StepRecord::default()
            .columns()
            .iter()
            .map(|(n, _)| *n)
            .collect();
        let line = format!("{}\n", header.join(","));
        writer.write_str(&line)?;
        Ok(writer)
    }

    fn write_str(&mut self, text: &str) -> Result<(), EngineError> {
        self.write_fmt_checked(format_args!("{text}"))
    }

    fn write_fmt_checked(&mut self, args: std::fmt::Arguments<'_>) -> Result<(), EngineError> {
        let result = match self.out.as_mut() {
            Some(out) => out.write_fmt(args),
            None => Ok(()),
        };
        result.map_err(|source| EngineError::Csv {
            path: self.partial.clone(),
            source,
        })
    }

    /// Appends one row.
    ///
    /// # Errors
    /// [`EngineError::Csv`] naming the file.
    pub fn write(&mut self, record: &StepRecord) -> Result<(), EngineError> {
        let columns = record.columns();
        for (index, (_, value)) in columns.iter().enumerate() {
            let separator = if index + 1 == columns.len() {
                "\n"
            } else {
                ","
            };
            self.write_fmt_checked(format_args!("{value}{separator}"))?;
        }
        Ok(())
    }

    /// Flushes the partial file to disk and renames it to its final name.
    ///
    /// # Errors
    /// [`EngineError::Csv`] naming the file; the partial file is then removed.
    pub fn finish(mut self) -> Result<(), EngineError> {
        let result = self.publish();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.partial);
        }
        result
    }

    fn publish(&mut self) -> Result<(), EngineError> {
        let partial = self.partial.clone();
        let io = |path: PathBuf| move |source| EngineError::Csv { path, source };
        if let Some(out) = self.out.take() {
            let file = out.into_inner().map_err(|e| EngineError::Csv {
                path: partial.clone(),
                source: e.into_error(),
            })?;
            file.sync_all().map_err(io(partial.clone()))?;
        }
        std::fs::rename(&partial, &self.path).map_err(io(self.path.clone()))
    }
}

impl Drop for CsvWriter {
    /// An unfinished writer (a failed or interrupted run) removes its partial file.
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The time series is published whole: under its final name only once finished; an
    /// unfinished writer (a failed run) leaves nothing, and a finished one replaces an older
    /// file.
    #[test]
    fn the_csv_appears_only_when_finished_and_an_unfinished_one_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("aods-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("timeseries.csv");
        let partial = dir.join("timeseries.csv.partial");
        std::fs::write(&path, "an older run's result").expect("older file");
        let mut writer = CsvWriter::create(&path).expect("create");
        assert!(!path.exists(), "the older result is gone at the start");
        writer.write(&StepRecord::default()).expect("row");
        assert!(partial.exists() && !path.exists());
        drop(writer);
        assert!(
            !partial.exists() && !path.exists(),
            "an unfinished run leaves nothing"
        );
        let mut writer = CsvWriter::create(&path).expect("create");
        writer.write(&StepRecord::default()).expect("row");
        writer.finish().expect("finish");
        let text = std::fs::read_to_string(&path).expect("published");
        assert_eq!(text.lines().count(), 2, "header and one row");
        assert!(!partial.exists());
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn column_names_are_unique_and_values_follow_them() {
        let record = StepRecord {
            t_s: 12.5,
            position_error_m: 3.25,
            ..StepRecord::default()
        };
        let columns = record.columns();
        let mut names: Vec<&str> = columns.iter().map(|(n, _)| *n).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), COLUMN_COUNT);
        let value = |name: &str| columns.iter().find(|(n, _)| *n == name).map(|(_, v)| *v);
        assert_eq!(value("t_s"), Some(12.5));
        assert_eq!(value("position_error_m"), Some(3.25));
        assert!(value("orbit_nees").is_some_and(f64::is_nan));
        assert!(value("orbit_innovation_z_m").is_some_and(f64::is_nan));
    }
}
