//! `aods model ...`: evaluate one environment or dynamics model of the `astro` crate and print
//! one JSON object on stdout (issue 2, "Its face on the command line").
//!
//! All vectors are in metres and SI units; ECI means GCRF, ECEF means ITRF. Numbers are taken
//! as text and checked here (finite, in range) so that every bad input fails with one line that
//! names the argument; `main.rs` prints it as `aods: <message>` and exits 1.

use anyhow::{Context as _, anyhow, bail};
use astro::error::readable;
use astro::forces::{ForceModel, parse_force_list};
use astro::frames::{self, EarthOrientation};
use astro::gravity::Geopotential;
use astro::igrf::Igrf;
use astro::integrators::{MAX_FIXED_STEPS, Tableau, propagate_fixed};
use astro::time::Epoch;
use astro::{atmosphere, eclipse, moon, sun};
use clap::Subcommand;
use nalgebra::{SVector, Vector3};
use serde_json::{Value, json};

/// Arguments of `aods model`.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    #[command(subcommand)]
    command: ModelCommand,
}

#[derive(Debug, Subcommand)]
enum ModelCommand {
    /// IGRF-14 field at a geodetic position: {"north_nT", "east_nT", "down_nT"}.
    Igrf {
        /// UTC time, ISO 8601 (e.g. 2026-03-20T00:00:00Z).
        #[arg(long)]
        utc: String,
        /// Geodetic latitude, degrees (-90..90).
        #[arg(long, allow_hyphen_values = true)]
        lat_deg: String,
        /// Longitude, degrees (-180..360).
        #[arg(long, allow_hyphen_values = true)]
        lon_deg: String,
        /// Height above the WGS-84 ellipsoid, km.
        #[arg(long, allow_hyphen_values = true)]
        alt_km: String,
        /// Truncation degree (1..13).
        #[arg(long, default_value = "13")]
        degree: String,
    },
    /// Sun centre in GCRF: {"eci_m": [x, y, z]}.
    Sun {
        /// UTC time, ISO 8601.
        #[arg(long)]
        utc: String,
        /// Ephemeris: low (flight) or high.
        #[arg(long, default_value = "high")]
        precision: String,
    },
    /// Moon centre in GCRF: {"eci_m": [x, y, z]}.
    Moon {
        /// UTC time, ISO 8601.
        #[arg(long)]
        utc: String,
        /// Ephemeris: low (flight) or high.
        #[arg(long, default_value = "high")]
        precision: String,
    },
    /// EGM96 gravitational acceleration in ECEF, central term included: {"accel_ecef_m_s2"}.
    Gravity {
        /// Position in ECEF (ITRF), m.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_hyphen_values = true)]
        ecef_m: Vec<String>,
        /// Maximum degree (0..70; 0 = point mass).
        #[arg(long, default_value = "18")]
        degree: String,
        /// Maximum order (0..degree; default: the degree).
        #[arg(long)]
        order: Option<String>,
    },
    /// Atmospheric density: {"density_kg_m3"}.
    Density {
        /// Geometric altitude, km (us76: 0..1000).
        #[arg(long, allow_hyphen_values = true)]
        alt_km: Option<String>,
        /// us76, or harris-priester (needs --utc, --eci-m and --f107-sfu; the altitude comes
        /// from the position).
        #[arg(long, default_value = "us76")]
        model: String,
        /// UTC time, ISO 8601 (harris-priester).
        #[arg(long)]
        utc: Option<String>,
        /// Position in GCRF, m (harris-priester).
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_hyphen_values = true)]
        eci_m: Option<Vec<String>>,
        /// F10.7 solar flux, sfu (harris-priester).
        #[arg(long, default_value = "150")]
        f107_sfu: String,
    },
    /// Fraction of the solar disc visible from a GCRF position: {"lit_fraction"}.
    Eclipse {
        /// UTC time, ISO 8601.
        #[arg(long)]
        utc: String,
        /// Position in GCRF, m.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_hyphen_values = true)]
        eci_m: Vec<String>,
        /// conical (umbra and penumbra) or cylindrical.
        #[arg(long, default_value = "conical")]
        model: String,
    },
    /// GCRF -> ITRF ({"ecef_m"}) with --eci-m, or ITRF -> GCRF ({"eci_m"}) with --ecef-m.
    Frame {
        /// UTC time, ISO 8601.
        #[arg(long)]
        utc: String,
        /// Position in GCRF, m.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_hyphen_values = true)]
        eci_m: Option<Vec<String>>,
        /// Position in ITRF, m.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_hyphen_values = true)]
        ecef_m: Option<Vec<String>>,
        /// UT1 - UTC, s (|.| <= 0.9).
        #[arg(long, default_value = "0", allow_hyphen_values = true)]
        ut1_utc_s: String,
    },
    /// Fixed-step RK7(8) propagation in GCRF: {"eci_m", "eci_m_s"}.
    Propagate {
        /// UTC time of the initial state, ISO 8601.
        #[arg(long)]
        utc: String,
        /// Initial position in GCRF, m.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_hyphen_values = true)]
        eci_m: Vec<String>,
        /// Initial velocity in GCRF, m/s.
        #[arg(long, num_args = 3, value_names = ["VX", "VY", "VZ"], allow_hyphen_values = true)]
        eci_m_s: Vec<String>,
        /// Duration, s (negative propagates backwards; |.| <= 30 days).
        #[arg(long, allow_hyphen_values = true)]
        duration_s: String,
        /// Force list, e.g. egm96:18,sun,moon,drag,srp (see astro::forces::parse_force_list).
        #[arg(long, default_value = "egm96:18,sun,moon")]
        forces: String,
        /// rkf78 or dp87.
        #[arg(long, default_value = "dp87")]
        integrator: String,
        /// Step, s (0.001..600, and at most 1e6 steps in the duration).
        #[arg(long, default_value = "30")]
        step_s: String,
    },
}

/// Entry point; returns a one-line error message on failure.
pub fn main(args: ModelArgs) -> anyhow::Result<()> {
    let out = evaluate(&args.command)?;
    println!("{out}");
    Ok(())
}

/// A finite number from the argument `name`, within [min, max].
fn number(text: &str, name: &str, min: f64, max: f64) -> anyhow::Result<f64> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| anyhow!("{name}: '{text}' is not a number"))?;
    if !v.is_finite() {
        bail!("{name}: '{text}' is not a finite number");
    }
    if !(min..=max).contains(&v) {
        bail!(
            "{name}: {} is outside [{}, {}]",
            readable(v),
            readable(min),
            readable(max)
        );
    }
    Ok(v)
}

/// A non-negative integer from the argument `name` (the model checks its range).
fn count(text: &str, name: &str) -> anyhow::Result<usize> {
    text.trim()
        .parse()
        .map_err(|_| anyhow!("{name}: '{text}' is not a non-negative integer"))
}

/// A 3-vector from three texts; each component finite and of magnitude <= `max_abs`.
fn vector(texts: &[String], name: &str, max_abs: f64) -> anyhow::Result<Vector3<f64>> {
    match texts {
        [x, y, z] => Ok(Vector3::new(
            number(x, name, -max_abs, max_abs)?,
            number(y, name, -max_abs, max_abs)?,
            number(z, name, -max_abs, max_abs)?,
        )),
        _ => Err(anyhow!("{name}: needs three numbers")),
    }
}

fn epoch(text: &str) -> anyhow::Result<Epoch> {
    Epoch::from_utc_iso(text).context("--utc")
}

fn json_vec(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// Positions up to the Moon's distance and beyond: 1e12 m bounds any geocentric input.
const MAX_POSITION_M: f64 = 1e12;
/// Velocities: 1e5 m/s bounds any Earth-orbit input.
const MAX_VELOCITY_M_S: f64 = 1e5;

/// Smallest `--step-s`, s: below a millisecond the RK7(8) step's truncation error is already
/// below the rounding of the state (dt^9 terms), so a smaller step only costs time.
const MIN_STEP_S: f64 = 1e-3;
/// Largest `--step-s`, s: 10 min, a fifth of a LEO period (RK7(8) stays accurate to
/// about a tenth of a period; 30 s gives millimetres).
const MAX_STEP_S: f64 = 600.0;

/// Names the argument behind an IGRF refusal: its height or its date range.
fn igrf_error(e: astro::AstroError) -> anyhow::Error {
    let argument = match &e {
        astro::AstroError::OutOfRange { what, .. } if what.contains("height") => "--alt-km",
        astro::AstroError::OutOfRange { what, .. } if what.contains("date") => "--utc",
        _ => "igrf",
    };
    anyhow::Error::new(e).context(argument)
}

fn low_or_high(text: &str) -> anyhow::Result<bool> {
    match text {
        "low" => Ok(false),
        "high" => Ok(true),
        other => Err(anyhow!(
            "--precision: unknown ephemeris '{other}' (low|high)"
        )),
    }
}

fn evaluate(cmd: &ModelCommand) -> anyhow::Result<Value> {
    match cmd {
        ModelCommand::Igrf {
            utc,
            lat_deg,
            lon_deg,
            alt_km,
            degree,
        } => {
            let t = epoch(utc)?;
            let lat = number(lat_deg, "--lat-deg", -90.0, 90.0)?.to_radians();
            let lon = number(lon_deg, "--lon-deg", -180.0, 360.0)?.to_radians();
            let alt_m = number(alt_km, "--alt-km", -1e3, 1e5)? * 1e3;
            let model = Igrf::new(count(degree, "--degree")?).context("--degree")?;
            let b = model
                .field_ned_geodetic(t, lat, lon, alt_m)
                .map_err(igrf_error)?;
            Ok(json!({"north_nT": b.x, "east_nT": b.y, "down_nT": b.z}))
        }
        ModelCommand::Sun { utc, precision } => {
            let t = epoch(utc)?;
            let r = if low_or_high(precision)? {
                sun::position_high(t)
            } else {
                sun::position_low(t)
            };
            Ok(json!({"eci_m": json_vec(&r)}))
        }
        ModelCommand::Moon { utc, precision } => {
            let t = epoch(utc)?;
            let r = if low_or_high(precision)? {
                moon::position_high(t)
            } else {
                moon::position_low(t)
            };
            Ok(json!({"eci_m": json_vec(&r)}))
        }
        ModelCommand::Gravity {
            ecef_m,
            degree,
            order,
        } => {
            let r = vector(ecef_m, "--ecef-m", MAX_POSITION_M)?;
            let n = count(degree, "--degree")?;
            let m = match order {
                Some(order) => count(order, "--order")?,
                None => n,
            };
            let model = Geopotential::egm96(n, m).context("--degree/--order")?;
            let a = model.try_accel_ecef(&r).context("--ecef-m")?;
            Ok(json!({"accel_ecef_m_s2": json_vec(&a)}))
        }
        ModelCommand::Density {
            alt_km,
            model,
            utc,
            eci_m,
            f107_sfu,
        } => match model.as_str() {
            "us76" => {
                let alt = alt_km
                    .as_deref()
                    .context("--alt-km: required by --model us76")?;
                let alt_m = number(alt, "--alt-km", f64::MIN, f64::MAX)? * 1e3;
                let rho = atmosphere::us76_density(alt_m).context("--alt-km")?;
                Ok(json!({"density_kg_m3": rho}))
            }
            "harris-priester" => {
                let t = epoch(
                    utc.as_deref()
                        .context("--utc: required by --model harris-priester")?,
                )?;
                let texts = eci_m
                    .as_deref()
                    .context("--eci-m: required by --model harris-priester")?;
                let r = vector(texts, "--eci-m", MAX_POSITION_M)?;
                let f107 = number(f107_sfu, "--f107-sfu", f64::MIN, f64::MAX)?;
                let hp = atmosphere::HarrisPriester::new(f107).context("--f107-sfu")?;
                let r_ecef = frames::gcrf_to_itrf(t, &EarthOrientation::default()) * r;
                let (_, _, alt_m) = frames::ecef_to_geodetic(&r_ecef);
                let rho = hp
                    .density(&r, &sun::position_high(t), alt_m)
                    .context("--eci-m")?;
                Ok(json!({"density_kg_m3": rho}))
            }
            other => Err(anyhow!(
                "--model: unknown density model '{other}' (us76|harris-priester)"
            )),
        },
        ModelCommand::Eclipse { utc, eci_m, model } => {
            let t = epoch(utc)?;
            let r = vector(eci_m, "--eci-m", MAX_POSITION_M)?;
            // The shadow models assume a satellite outside the Earth (they would call a point
            // inside it simply "in shadow").
            let r_ecef = frames::gcrf_to_itrf(t, &EarthOrientation::default()) * r;
            let (_, _, alt_m) = frames::ecef_to_geodetic(&r_ecef);
            if !(alt_m >= 0.0) {
                bail!(
                    "--eci-m: position inside the Earth (WGS-84 height {} m)",
                    readable(alt_m)
                );
            }
            let s = sun::position_high(t);
            let lit = match model.as_str() {
                "conical" => eclipse::lit_fraction_conical(&r, &s),
                "cylindrical" => eclipse::lit_fraction_cylindrical(&r, &s),
                other => {
                    bail!("--model: unknown shadow model '{other}' (conical|cylindrical)");
                }
            };
            Ok(json!({"lit_fraction": lit}))
        }
        ModelCommand::Frame {
            utc,
            eci_m,
            ecef_m,
            ut1_utc_s,
        } => {
            let t = epoch(utc)?;
            let eop = EarthOrientation {
                ut1_utc_s: number(ut1_utc_s, "--ut1-utc-s", -0.9, 0.9)?,
                xp_rad: 0.0,
                yp_rad: 0.0,
            };
            match (eci_m, ecef_m) {
                (Some(eci), None) => {
                    let r = vector(eci, "--eci-m", MAX_POSITION_M)?;
                    Ok(json!({"ecef_m": json_vec(&(frames::gcrf_to_itrf(t, &eop) * r))}))
                }
                (None, Some(ecef)) => {
                    let r = vector(ecef, "--ecef-m", MAX_POSITION_M)?;
                    Ok(json!({"eci_m": json_vec(&(frames::itrf_to_gcrf(t, &eop) * r))}))
                }
                _ => bail!("--eci-m/--ecef-m: give exactly one of them"),
            }
        }
        ModelCommand::Propagate {
            utc,
            eci_m,
            eci_m_s,
            duration_s,
            forces,
            integrator,
            step_s,
        } => {
            let t0 = epoch(utc)?;
            let r = vector(eci_m, "--eci-m", MAX_POSITION_M)?;
            let v = vector(eci_m_s, "--eci-m-s", MAX_VELOCITY_M_S)?;
            let duration = number(
                duration_s,
                "--duration-s",
                -30.0 * 86_400.0,
                30.0 * 86_400.0,
            )?;
            let step = number(step_s, "--step-s", MIN_STEP_S, MAX_STEP_S)?;
            let steps = (duration / step).abs().ceil();
            if steps > MAX_FIXED_STEPS as f64 {
                bail!(
                    "--step-s: {} s over --duration-s {} s needs {} steps, more than {MAX_FIXED_STEPS}",
                    readable(step),
                    readable(duration),
                    readable(steps)
                );
            }
            let tab = match integrator.as_str() {
                "rkf78" => Tableau::Rkf78,
                "dp87" => Tableau::Dp87,
                other => {
                    bail!("--integrator: unknown integrator '{other}' (rkf78|dp87)");
                }
            };
            let cfg = parse_force_list(forces).context("--forces")?;
            let model = ForceModel::new(&cfg).context("--forces")?;
            let x0 = SVector::<f64, 6>::new(r.x, r.y, r.z, v.x, v.y, v.z);
            let mut first_error = None;
            let mut rhs = |t_s: f64, x: &SVector<f64, 6>| {
                let env = model.environment(t0.plus_seconds(t_s));
                let r = x.fixed_rows::<3>(0).into_owned();
                let v = x.fixed_rows::<3>(3).into_owned();
                let a = match model.try_accel_eci(&env, &r, &v) {
                    Ok(a) => a,
                    Err(e) => {
                        first_error.get_or_insert(e);
                        Vector3::repeat(f64::NAN)
                    }
                };
                SVector::<f64, 6>::new(v.x, v.y, v.z, a.x, a.y, a.z)
            };
            let result = propagate_fixed(tab, &mut rhs, 0.0, &x0, duration, step);
            let x = result.map_err(|e| match first_error.take() {
                Some(cause) => anyhow!(cause).context("propagate"),
                None => anyhow!(e).context("propagate"),
            })?;
            Ok(json!({
                "eci_m": [x[0], x[1], x[2]],
                "eci_m_s": [x[3], x[4], x[5]],
            }))
        }
    }
}
