//! The orbit force model: geopotential, Sun and Moon third bodies, drag and solar radiation
//! pressure, composed by configuration.
//!
//! Accelerations are in GCRF ("ECI"), m/s^2. The geopotential is evaluated in ITRF ("ECEF")
//! with the rotation of the [`Environment`], which also holds the Sun and Moon positions: all
//! time-only quantities are computed once per time by [`ForceModel::environment`], so the 13
//! sigma points of the orbit filter, which share the stage times of one RK step, share them.
//!
//! References: Montenbruck and Gill, *Satellite Orbits* (2000), sec. 3.2 (geopotential),
//! 3.3 (third bodies, eq. 3.37), 3.4 (radiation pressure, eq. 3.75), 3.5 (drag, eq. 3.97).

use crate::AstroError;
use crate::atmosphere::{self, HarrisPriester};
use crate::constants::{AU_M, GM_MOON_M3_S2, GM_SUN_M3_S2};
use crate::eclipse;
use crate::frames::{self, EARTH_ROTATION_RATE_RAD_S, EarthOrientation, FrameCache};
use crate::gravity::Geopotential;
use crate::interpolation::Quadratic;
use crate::moon;
use crate::sun;
use crate::time::Epoch;
use core::cell::Cell;
use nalgebra::{Matrix3, Vector3};

/// Solar radiation pressure at 1 AU, N/m^2: solar flux 1367 W/m^2 over c
/// (Montenbruck and Gill 2000, sec. 3.4.1, P_sun = 4.56e-6 N/m^2).
pub const SOLAR_PRESSURE_1AU_N_M2: f64 = 4.56e-6;

/// Top of the atmosphere models, m: above it drag is taken as zero (the US76 density at
/// 1000 km is 3.6e-15 kg/m^3, 3e-5 of its 600 km value).
pub const ATMOSPHERE_TOP_M: f64 = 1_000_000.0;

/// Bottom of the drag model's domain, m of geodetic height: a state below it is refused
/// ([`AstroError::OutOfRange`] "drag: geodetic height (m)"). Below 100 km the free-molecular
/// drag law with a constant Cd no longer holds, a CubeSat re-enters within one revolution, and
/// drag becomes stiff for the fixed-step RK7(8) (deceleration time 1/(1/2 rho Cd A/m |v|) of
/// 3 s at 22 km, 2e4 s at 100 km with the default 3U), which without this bound turned a
/// re-entry into an exploding state (the CLI printed 1e13 m with exit 0). It is also the
/// bottom of the Harris-Priester table.
pub const DRAG_FLOOR_M: f64 = 100_000.0;

/// The central-body gravity model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GravityModel {
    /// -GM r / |r|^3 with EGM96's GM.
    PointMass,
    /// Central term plus J2 (EGM96's C20).
    J2,
    /// EGM96 spherical harmonics to the given degree and order (order <= degree <= 70).
    Egm96 {
        /// Maximum degree n.
        degree: usize,
        /// Maximum order m.
        order: usize,
    },
}

/// Which Sun or Moon ephemeris to use (see [`crate::sun`], [`crate::moon`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EphemerisPrecision {
    /// The flight series (about 1 arcmin).
    Low,
    /// The more accurate series (the simulator's truth).
    High,
}

/// Atmospheric density model for drag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AtmosphereModel {
    /// 1976 US Standard Atmosphere (the thesis's filter model).
    Us76,
    /// Harris-Priester with the given solar flux F10.7, sfu (the simulator's truth).
    HarrisPriester {
        /// F10.7 solar radio flux, solar flux units.
        f107_sfu: f64,
    },
}

/// Drag parameters: a = -1/2 rho Cd A/m |v_rel| v_rel, v_rel = v - w x r (co-rotating
/// atmosphere; Montenbruck and Gill eq. 3.97).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drag {
    /// Drag coefficient Cd (about 2.2 for a CubeSat in free molecular flow).
    pub cd: f64,
    /// Cross-section facing the flow, m^2.
    pub area_m2: f64,
    /// Density model.
    pub atmosphere: AtmosphereModel,
}

/// Earth-shadow model for radiation pressure (see [`crate::eclipse`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowModel {
    /// Cylindrical shadow: lit or not.
    Cylindrical,
    /// Conical umbra and penumbra with the lit fraction.
    Conical,
}

/// Cannonball solar radiation pressure: a = nu P (1 AU / d)^2 Cr A/m e, e the unit vector from
/// the Sun to the satellite, d their distance, nu the lit fraction (Montenbruck and Gill
/// eq. 3.75).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Srp {
    /// Radiation pressure coefficient Cr (1 absorbing .. 2 mirror).
    pub cr: f64,
    /// Cross-section facing the Sun, m^2.
    pub area_m2: f64,
    /// Shadow model.
    pub shadow: ShadowModel,
}

/// What the force model includes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceModelConfig {
    /// Central body gravity.
    pub gravity: GravityModel,
    /// Sun third body, with its ephemeris.
    pub sun: Option<EphemerisPrecision>,
    /// Moon third body, with its ephemeris.
    pub moon: Option<EphemerisPrecision>,
    /// Atmospheric drag.
    pub drag: Option<Drag>,
    /// Solar radiation pressure (uses the Sun ephemeris of `sun`, or the high-precision one).
    pub srp: Option<Srp>,
    /// Spacecraft mass, kg (drag and SRP).
    pub mass_kg: f64,
    /// Earth orientation (UT1-UTC, polar motion) for the GCRF <-> ITRF rotation.
    pub eop: EarthOrientation,
}

/// Default spacecraft for [`parse_force_list`]: a 3U CubeSat of 4 kg, Cd 2.2, Cr 1.3, and
/// 0.039 m^2, the mean cross-section of a randomly oriented 10 x 10 x 34 cm box (a quarter of
/// its surface, Cauchy's theorem).
pub const DEFAULT_MASS_KG: f64 = 4.0;
/// Default drag coefficient of [`parse_force_list`].
pub const DEFAULT_CD: f64 = 2.2;
/// Default radiation-pressure coefficient of [`parse_force_list`].
pub const DEFAULT_CR: f64 = 1.3;
/// Default cross-section of [`parse_force_list`], m^2.
pub const DEFAULT_AREA_M2: f64 = 0.039;

/// Time-only quantities of the force model at one epoch, computed once and shared by all
/// states evaluated at that time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Environment {
    /// The epoch.
    pub t: Epoch,
    /// r_itrf = gcrf_to_itrf * r_gcrf.
    pub gcrf_to_itrf: Matrix3<f64>,
    /// Earth's angular velocity in GCRF, rad/s (for the co-rotating atmosphere).
    pub earth_rate_eci: Vector3<f64>,
    /// Sun centre in GCRF, m, when the model needs it (Sun gravity, SRP, Harris-Priester).
    pub r_sun_eci: Option<Vector3<f64>>,
    /// Moon centre in GCRF, m, when the model includes the Moon.
    pub r_moon_eci: Option<Vector3<f64>>,
}

/// A configured force model. Construction allocates the geopotential tables; evaluation does
/// not allocate.
#[derive(Debug)]
pub struct ForceModel {
    cfg: ForceModelConfig,
    geopotential: Geopotential,
    harris_priester: Option<HarrisPriester>,
    sun_precision: Option<EphemerisPrecision>,
    /// Interior mutability so that `environment(&self, t)` can move the cache along a
    /// propagation; `TimeCache` is `Copy`, the `Cell` never allocates.
    cache: Cell<TimeCache>,
    /// The cache before `cache` (serves stage times that step back across its boundary).
    previous_cache: Cell<TimeCache>,
    /// How many times `environment` has built the cache.
    cache_builds: Cell<u64>,
}

fn positive(v: f64, what: &'static str, max: f64) -> Result<(), AstroError> {
    if !v.is_finite() {
        return Err(AstroError::NonFinite(what));
    }
    if v <= 0.0 || v > max {
        return Err(AstroError::OutOfRange {
            what,
            value: v,
            min: f64::MIN_POSITIVE,
            max,
        });
    }
    Ok(())
}

impl ForceModel {
    /// Builds the model; rejects non-finite or non-positive coefficients, areas and mass, and a
    /// geopotential degree above the table. With US76 drag it also builds the density table
    /// ([`atmosphere::us76_prepare`]), so that no evaluation pays for it.
    pub fn new(cfg: &ForceModelConfig) -> Result<ForceModel, AstroError> {
        let geopotential = match cfg.gravity {
            GravityModel::PointMass => Geopotential::point_mass(),
            GravityModel::J2 => Geopotential::j2_only(),
            GravityModel::Egm96 { degree, order } => Geopotential::egm96(degree, order)?,
        };
        for (v, what) in [
            (cfg.eop.ut1_utc_s, "eop.ut1_utc_s"),
            (cfg.eop.xp_rad, "eop.xp_rad"),
            (cfg.eop.yp_rad, "eop.yp_rad"),
        ] {
            if !v.is_finite() {
                return Err(AstroError::NonFinite(what));
            }
        }
        if cfg.drag.is_some() || cfg.srp.is_some() {
            positive(cfg.mass_kg, "mass_kg", 1e6)?;
        }
        let mut harris_priester = None;
        if let Some(d) = cfg.drag {
            positive(d.cd, "drag cd", 10.0)?;
            positive(d.area_m2, "drag area_m2", 1e3)?;
            match d.atmosphere {
                AtmosphereModel::HarrisPriester { f107_sfu } => {
                    harris_priester = Some(HarrisPriester::new(f107_sfu)?);
                }
                // Integrate the US76 table here, not in the first filter step.
                AtmosphereModel::Us76 => atmosphere::us76_prepare(),
            }
        }
        if let Some(s) = cfg.srp {
            positive(s.cr, "srp cr", 2.0)?;
            positive(s.area_m2, "srp area_m2", 1e3)?;
        }
        let sun_needed = cfg.srp.is_some() || harris_priester.is_some();
        let sun_precision = cfg.sun.or(sun_needed.then_some(EphemerisPrecision::High));
        let placeholder = TimeCache::new(Epoch::J2000, cfg.eop, sun_precision, cfg.moon);
        Ok(ForceModel {
            cfg: *cfg,
            geopotential,
            harris_priester,
            sun_precision,
            // Any epoch will do: the first `environment` call outside its span rebuilds it.
            cache: Cell::new(placeholder),
            previous_cache: Cell::new(placeholder),
            cache_builds: Cell::new(0),
        })
    }

    /// How many times [`ForceModel::environment`] has (re)built its [`TimeCache`] since
    /// construction: once per hour of propagation in either direction.
    pub fn cache_builds(&self) -> u64 {
        self.cache_builds.get()
    }

    /// The configuration this model was built from.
    pub fn config(&self) -> &ForceModelConfig {
        &self.cfg
    }

    /// The geopotential in use.
    pub fn geopotential(&self) -> &Geopotential {
        &self.geopotential
    }

    /// Rotation, Earth rate and Sun/Moon positions at `t`: computed once per time and shared by
    /// every state evaluated at `t` (the 13 sigma points of one RK stage).
    ///
    /// Served from the model's [`TimeCache`] (see its documentation for the method and its
    /// error: < 0.05 mas of rotation, < 3.7 m of Moon and < 0.5 m of Sun position); when `t`
    /// leaves the cache's +-[`TimeCache::HALF_SPAN_S`] span and that of the cache before it,
    /// the one whose span holds `t` is built: the spans are fixed, [c - H, c + H] around the
    /// multiples c of 2H (H = [`TimeCache::HALF_SPAN_S`]) since J2000, so the environment at
    /// `t` is a function of `t` alone, never of the model's history (a model that resumes a
    /// filter from a checkpoint computes what the model it replaces would have). The current
    /// cache is kept as the previous one: RK stage times are not monotonic within a step
    /// (DP8(7)'s c7 = 0.1475 < c6 = 0.375), so a step across a boundary goes back into the
    /// previous span. A propagation in either direction thus builds the cache once per
    /// 2H = 1 hour. Allocation-free.
    pub fn environment(&self, t: Epoch) -> Environment {
        let mut cache = self.cache.get();
        if !cache.covers(t) {
            let previous = self.previous_cache.get();
            if previous.covers(t) {
                cache = previous;
            } else {
                self.previous_cache.set(cache);
                cache = TimeCache::new(
                    TimeCache::centre_for(t),
                    self.cfg.eop,
                    self.sun_precision,
                    self.cfg.moon,
                );
                self.cache.set(cache);
                self.cache_builds.set(self.cache_builds.get() + 1);
            }
        }
        let gcrf_to_itrf = cache.frames.gcrf_to_itrf(t);
        let dt = t.seconds_since(cache.t0);
        Environment {
            t,
            gcrf_to_itrf,
            earth_rate_eci: earth_rate_eci(&gcrf_to_itrf),
            r_sun_eci: cache.sun.map(|q| q.at(dt)),
            r_moon_eci: cache.moon.map(|q| q.at(dt)),
        }
    }

    /// [`ForceModel::environment`] evaluated in full, without the cache: one full
    /// IAU 2006/2000B rotation and one evaluation of each ephemeris series (for validation).
    pub fn environment_full(&self, t: Epoch) -> Environment {
        let gcrf_to_itrf = frames::gcrf_to_itrf(t, &self.cfg.eop);
        Environment {
            t,
            gcrf_to_itrf,
            earth_rate_eci: earth_rate_eci(&gcrf_to_itrf),
            r_sun_eci: self.sun_precision.map(|p| sun_position(p, t)),
            r_moon_eci: self.cfg.moon.map(|p| moon_position(p, t)),
        }
    }

    /// Total acceleration in GCRF, m/s^2, of a satellite at `r_eci` (m) with velocity `v_eci`
    /// (m/s), at the environment's time.
    ///
    /// For the integrators (whose right-hand side cannot fail): a state outside the models'
    /// domain (non-finite, below the geopotential's [`crate::gravity::MIN_RADIUS_M`], with drag
    /// below [`DRAG_FLOOR_M`]) gives NaN components, which the integrators reject with a
    /// named error. Use [`ForceModel::try_accel_eci`] to get the reason.
    pub fn accel_eci(
        &self,
        env: &Environment,
        r_eci: &Vector3<f64>,
        v_eci: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.try_accel_eci(env, r_eci, v_eci)
            .unwrap_or(Vector3::repeat(f64::NAN))
    }

    /// [`ForceModel::accel_eci`] with the reason for a state outside the models' domain.
    pub fn try_accel_eci(
        &self,
        env: &Environment,
        r_eci: &Vector3<f64>,
        v_eci: &Vector3<f64>,
    ) -> Result<Vector3<f64>, AstroError> {
        if !r_eci.iter().all(|c| c.is_finite()) {
            return Err(AstroError::NonFinite("r_eci"));
        }
        if !v_eci.iter().all(|c| c.is_finite()) {
            return Err(AstroError::NonFinite("v_eci"));
        }
        let r_ecef = env.gcrf_to_itrf * r_eci;
        let mut a = env.gcrf_to_itrf.transpose() * self.geopotential.try_accel_ecef(&r_ecef)?;
        if let (Some(_), Some(s)) = (self.cfg.sun, env.r_sun_eci) {
            a += third_body(GM_SUN_M3_S2, r_eci, &s);
        }
        if let Some(m) = env.r_moon_eci {
            a += third_body(GM_MOON_M3_S2, r_eci, &m);
        }
        if let Some(drag) = self.cfg.drag {
            a += self.drag(&drag, env, r_eci, &r_ecef, v_eci)?;
        }
        if let (Some(srp), Some(s)) = (self.cfg.srp, env.r_sun_eci) {
            let lit = match srp.shadow {
                ShadowModel::Cylindrical => eclipse::lit_fraction_cylindrical(r_eci, &s),
                ShadowModel::Conical => eclipse::lit_fraction_conical(r_eci, &s),
            };
            if lit > 0.0 {
                let from_sun = r_eci - s;
                let d = from_sun.norm();
                let au_over_d = AU_M / d;
                let k =
                    lit * SOLAR_PRESSURE_1AU_N_M2 * au_over_d * au_over_d * srp.cr * srp.area_m2
                        / self.cfg.mass_kg;
                a += (k / d) * from_sun;
            }
        }
        Ok(a)
    }

    fn drag(
        &self,
        drag: &Drag,
        env: &Environment,
        r_eci: &Vector3<f64>,
        r_ecef: &Vector3<f64>,
        v_eci: &Vector3<f64>,
    ) -> Result<Vector3<f64>, AstroError> {
        let (_, _, alt_m) = frames::ecef_to_geodetic(r_ecef);
        if alt_m > ATMOSPHERE_TOP_M {
            return Ok(Vector3::zeros());
        }
        if !(alt_m >= DRAG_FLOOR_M) {
            return Err(AstroError::OutOfRange {
                what: "drag: geodetic height (m)",
                value: alt_m,
                min: DRAG_FLOOR_M,
                max: f64::INFINITY,
            });
        }
        let rho = match (&self.harris_priester, env.r_sun_eci) {
            (Some(hp), Some(s)) => hp.density(r_eci, &s, alt_m)?,
            _ => atmosphere::us76_density(alt_m)?,
        };
        let v_rel = v_eci - env.earth_rate_eci.cross(r_eci);
        Ok((-0.5 * rho * drag.cd * drag.area_m2 / self.cfg.mass_kg * v_rel.norm()) * v_rel)
    }
}

fn earth_rate_eci(gcrf_to_itrf: &Matrix3<f64>) -> Vector3<f64> {
    gcrf_to_itrf.transpose() * Vector3::new(0.0, 0.0, EARTH_ROTATION_RATE_RAD_S)
}

fn sun_position(p: EphemerisPrecision, t: Epoch) -> Vector3<f64> {
    match p {
        EphemerisPrecision::Low => sun::position_low(t),
        EphemerisPrecision::High => sun::position_high(t),
    }
}

fn moon_position(p: EphemerisPrecision, t: Epoch) -> Vector3<f64> {
    match p {
        EphemerisPrecision::Low => moon::position_low(t),
        EphemerisPrecision::High => moon::position_high(t),
    }
}

/// The time-only part of the force model around an epoch t0, valid for |t - t0| <= H with
/// H = [`TimeCache::HALF_SPAN_S`] = 30 min:
/// - the GCRF -> ITRF rotation from a [`FrameCache`] (quadratic celestial part, exact Earth
///   rotation angle; < 0.05 mas);
/// - the Sun and Moon positions as the quadratic through the series at t0 - H, t0, t0 + H.
///   The interpolation error is bounded by max|d3x/dt3| H^3 / (9 sqrt 3); for the Moon
///   (|d3x/dt3| ~ r w^3 with r = 3.6e8 m and w up to 2.95e-6 rad/s at perigee, 9e-9 m/s^3)
///   that is 3.7 m, for the Sun (1.47e11 m, 2.06e-7 rad/s at perihelion) 0.5 m: 1e-8 and
///   3e-12 of their distances, so the third-body accelerations change by < 1e-13 m/s^2 (the
///   test `cached_environment_matches_full_evaluation` measures 3.2 m and 0.49 m).
///
/// Rebuilding costs three evaluations of each series and of the frame model, once per hour
/// of propagation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeCache {
    t0: Epoch,
    frames: FrameCache,
    sun: Option<Quadratic<3, 1>>,
    moon: Option<Quadratic<3, 1>>,
}

impl TimeCache {
    /// Half-width of the span served by one cache, s.
    pub const HALF_SPAN_S: f64 = 1800.0;

    fn new(
        t0: Epoch,
        eop: EarthOrientation,
        sun: Option<EphemerisPrecision>,
        moon: Option<EphemerisPrecision>,
    ) -> Self {
        let h = Self::HALF_SPAN_S;
        let fit = |f: fn(EphemerisPrecision, Epoch) -> Vector3<f64>, p: EphemerisPrecision| {
            Quadratic::through(
                f(p, t0.plus_seconds(-h)),
                f(p, t0),
                f(p, t0.plus_seconds(h)),
                h,
            )
        };
        TimeCache {
            t0,
            frames: FrameCache::new(t0, eop),
            sun: sun.map(|p| fit(sun_position, p)),
            moon: moon.map(|p| fit(moon_position, p)),
        }
    }

    /// The centre of the fixed span holding `t`: the multiple of 2H since J2000 nearest to it
    /// (in integer nanoseconds, so the same `t` always gives the same centre).
    fn centre_for(t: Epoch) -> Epoch {
        let span_ns = (2.0 * Self::HALF_SPAN_S * 1e9) as i64;
        let k = (t.tai_ns() - Epoch::J2000.tai_ns() + span_ns / 2).div_euclid(span_ns);
        Epoch::from_tai_ns(Epoch::J2000.tai_ns() + k * span_ns)
    }

    fn covers(&self, t: Epoch) -> bool {
        t.seconds_since(self.t0).abs() <= Self::HALF_SPAN_S
    }
}

/// Third-body perturbation of a body with gravitational parameter `gm` at `s` on a satellite
/// at `r` (both geocentric, m): direct minus indirect term,
/// GM ((s - r)/|s - r|^3 - s/|s|^3) (Montenbruck and Gill eq. 3.37).
pub fn third_body(gm: f64, r: &Vector3<f64>, s: &Vector3<f64>) -> Vector3<f64> {
    let d = s - r;
    let dn = d.norm();
    let sn = s.norm();
    gm * (d / (dn * dn * dn) - s / (sn * sn * sn))
}

/// Parses a force list such as `"egm96:18,sun,moon,drag,srp"` into a configuration with the
/// default 3U spacecraft ([`DEFAULT_MASS_KG`], [`DEFAULT_CD`], [`DEFAULT_CR`],
/// [`DEFAULT_AREA_M2`]) and zero Earth-orientation parameters.
///
/// Items (comma-separated, each at most once, gravity at most once; point mass if none):
/// `point`, `j2`, `egm96:N` (N x N) or `egm96:N:M`; `sun`, `sun:low`, `sun:high` (default
/// high); `moon`, `moon:low`, `moon:high`; `drag` or `drag:us76`, `drag:hp:F107` (Harris-Priester
/// with F10.7 in sfu); `srp` or `srp:conical`, `srp:cylindrical`.
pub fn parse_force_list(s: &str) -> Result<ForceModelConfig, AstroError> {
    let mut cfg = ForceModelConfig {
        gravity: GravityModel::PointMass,
        sun: None,
        moon: None,
        drag: None,
        srp: None,
        mass_kg: DEFAULT_MASS_KG,
        eop: EarthOrientation::default(),
    };
    let bad = |item: &str| AstroError::BadForceList(item.to_string());
    let number = |item: &str, text: &str| text.parse::<f64>().map_err(|_| bad(item));
    let degree = |item: &str, text: &str| text.parse::<usize>().map_err(|_| bad(item));
    let precision = |item: &str, text: Option<&str>| match text {
        None | Some("high") => Ok(EphemerisPrecision::High),
        Some("low") => Ok(EphemerisPrecision::Low),
        Some(_) => Err(bad(item)),
    };
    let mut gravity_set = false;
    for item in s.split(',').map(str::trim) {
        let mut parts = item.split(':');
        let head = parts.next().unwrap_or_default();
        let (arg1, arg2) = (parts.next(), parts.next());
        if parts.next().is_some() {
            return Err(bad(item));
        }
        let duplicate = match head {
            "point" | "j2" | "egm96" => {
                let previous = gravity_set;
                gravity_set = true;
                cfg.gravity = match (head, arg1, arg2) {
                    ("point", None, None) => GravityModel::PointMass,
                    ("j2", None, None) => GravityModel::J2,
                    ("egm96", Some(n), None) => {
                        let n = degree(item, n)?;
                        GravityModel::Egm96 {
                            degree: n,
                            order: n,
                        }
                    }
                    ("egm96", Some(n), Some(m)) => GravityModel::Egm96 {
                        degree: degree(item, n)?,
                        order: degree(item, m)?,
                    },
                    _ => return Err(bad(item)),
                };
                previous
            }
            "sun" | "moon" => {
                if arg2.is_some() {
                    return Err(bad(item));
                }
                let slot = if head == "sun" {
                    &mut cfg.sun
                } else {
                    &mut cfg.moon
                };
                slot.replace(precision(item, arg1)?).is_some()
            }
            "drag" => {
                let atmosphere = match (arg1, arg2) {
                    (None | Some("us76"), None) => AtmosphereModel::Us76,
                    (Some("hp"), Some(f)) => AtmosphereModel::HarrisPriester {
                        f107_sfu: number(item, f)?,
                    },
                    _ => return Err(bad(item)),
                };
                cfg.drag
                    .replace(Drag {
                        cd: DEFAULT_CD,
                        area_m2: DEFAULT_AREA_M2,
                        atmosphere,
                    })
                    .is_some()
            }
            "srp" => {
                let shadow = match (arg1, arg2) {
                    (None | Some("conical"), None) => ShadowModel::Conical,
                    (Some("cylindrical"), None) => ShadowModel::Cylindrical,
                    _ => return Err(bad(item)),
                };
                cfg.srp
                    .replace(Srp {
                        cr: DEFAULT_CR,
                        area_m2: DEFAULT_AREA_M2,
                        shadow,
                    })
                    .is_some()
            }
            _ => return Err(bad(item)),
        };
        if duplicate {
            return Err(bad(item));
        }
    }
    Ok(cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn epoch() -> Epoch {
        Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid epoch")
    }

    fn config(list: &str) -> ForceModelConfig {
        parse_force_list(list).expect("valid list")
    }

    #[test]
    fn force_list_parses_every_item() {
        let cfg = config("egm96:18,sun,moon:low,drag,srp");
        assert_eq!(
            cfg.gravity,
            GravityModel::Egm96 {
                degree: 18,
                order: 18
            }
        );
        assert_eq!(cfg.sun, Some(EphemerisPrecision::High));
        assert_eq!(cfg.moon, Some(EphemerisPrecision::Low));
        assert_eq!(
            cfg.drag,
            Some(Drag {
                cd: DEFAULT_CD,
                area_m2: DEFAULT_AREA_M2,
                atmosphere: AtmosphereModel::Us76
            })
        );
        assert_eq!(
            cfg.srp,
            Some(Srp {
                cr: DEFAULT_CR,
                area_m2: DEFAULT_AREA_M2,
                shadow: ShadowModel::Conical
            })
        );
        assert_eq!(cfg.mass_kg, DEFAULT_MASS_KG);
        let cfg = config(" egm96:20:10 , drag:hp:180, srp:cylindrical");
        assert_eq!(
            cfg.gravity,
            GravityModel::Egm96 {
                degree: 20,
                order: 10
            }
        );
        assert_eq!(cfg.sun, None);
        assert_eq!(
            cfg.drag.map(|d| d.atmosphere),
            Some(AtmosphereModel::HarrisPriester { f107_sfu: 180.0 })
        );
        assert_eq!(cfg.srp.map(|s| s.shadow), Some(ShadowModel::Cylindrical));
        assert_eq!(config("j2").gravity, GravityModel::J2);
        assert_eq!(config("sun").gravity, GravityModel::PointMass);
    }

    #[test]
    fn force_list_rejects_bad_items_by_name() {
        for (list, item) in [
            ("egm96:18,wind", "wind"),
            ("egm96:x", "egm96:x"),
            ("egm96", "egm96"),
            ("egm96:18,j2", "j2"),
            ("sun,sun:low", "sun:low"),
            ("moon:medium", "moon:medium"),
            ("drag:hp", "drag:hp"),
            ("drag:hp:abc", "drag:hp:abc"),
            ("srp:round", "srp:round"),
            ("egm96:18:18:18", "egm96:18:18:18"),
            ("", ""),
            ("sun,,moon", ""),
        ] {
            assert_eq!(
                parse_force_list(list),
                Err(AstroError::BadForceList(item.into())),
                "{list}"
            );
        }
        // A degree above the EGM96 table is refused when the model is built.
        assert!(matches!(
            ForceModel::new(&config("egm96:71")),
            Err(AstroError::DegreeTooHigh { requested: 71, .. })
        ));
    }

    #[test]
    fn bad_spacecraft_parameters_are_rejected() {
        let mut cfg = config("drag,srp");
        cfg.mass_kg = -1.0;
        assert!(matches!(
            ForceModel::new(&cfg),
            Err(AstroError::OutOfRange {
                what: "mass_kg",
                ..
            })
        ));
        let mut cfg = config("drag");
        if let Some(d) = cfg.drag.as_mut() {
            d.cd = f64::NAN;
        }
        assert_eq!(
            ForceModel::new(&cfg).err(),
            Some(AstroError::NonFinite("drag cd"))
        );
        let mut cfg = config("srp");
        if let Some(s) = cfg.srp.as_mut() {
            s.cr = 3.0;
        }
        assert!(matches!(
            ForceModel::new(&cfg),
            Err(AstroError::OutOfRange { what: "srp cr", .. })
        ));
        let mut cfg = config("j2");
        cfg.eop.ut1_utc_s = f64::INFINITY;
        assert_eq!(
            ForceModel::new(&cfg).err(),
            Some(AstroError::NonFinite("eop.ut1_utc_s"))
        );
    }

    /// A re-entry is refused with a named error instead of integrating an exploding state:
    /// from r = 6400 km at 100 m/s (22 km high at the equator) the 30 s fixed-step RK7(8)
    /// used to end at 2e12 m with a finite state; at 99 km the drag model refuses the
    /// state by its height, at 101 km it accepts it; without drag the fall reaches the
    /// geopotential's minimum radius and is refused by that name.
    #[test]
    fn re_entry_is_refused_by_name() {
        use crate::integrators::{Tableau, propagate_fixed};
        use nalgebra::SVector;
        let t0 = epoch();
        for (list, what) in [
            ("egm96:18,drag", "drag: geodetic height (m)"),
            ("egm96:18", "geocentric radius (m)"),
        ] {
            let model = ForceModel::new(&config(list)).expect("valid");
            let mut first_error = None;
            let mut rhs = |t_s: f64, x: &SVector<f64, 6>| {
                let env = model.environment(t0.plus_seconds(t_s));
                let r = x.fixed_rows::<3>(0).into_owned();
                let v = x.fixed_rows::<3>(3).into_owned();
                let a = model.try_accel_eci(&env, &r, &v).unwrap_or_else(|e| {
                    first_error.get_or_insert(e);
                    Vector3::repeat(f64::NAN)
                });
                SVector::<f64, 6>::new(v.x, v.y, v.z, a.x, a.y, a.z)
            };
            let x0 = SVector::<f64, 6>::new(6.4e6, 0.0, 0.0, 0.0, 100.0, 0.0);
            let result = propagate_fixed(Tableau::Dp87, &mut rhs, 0.0, &x0, 86_400.0, 30.0);
            assert_eq!(
                result,
                Err(AstroError::NonFinite("propagated state")),
                "{list}"
            );
            match first_error {
                Some(AstroError::OutOfRange { what: w, .. }) => assert_eq!(w, what, "{list}"),
                other => panic!("{list}: {other:?}"),
            }
        }
        let model = ForceModel::new(&config("point,drag")).expect("valid");
        let env = model.environment(t0);
        let at = |h: f64| env.gcrf_to_itrf.transpose() * frames::geodetic_to_ecef(0.2, 0.3, h);
        let v = Vector3::new(0.0, 0.0, 7800.0);
        assert!(matches!(
            model.try_accel_eci(&env, &at(99e3), &v),
            Err(AstroError::OutOfRange {
                what: "drag: geodetic height (m)",
                ..
            })
        ));
        assert!(model.try_accel_eci(&env, &at(101e3), &v).is_ok());
    }

    #[test]
    fn states_outside_the_domain_are_named() {
        let model = ForceModel::new(&config("egm96:8,drag")).expect("valid");
        let env = model.environment(epoch());
        let v = Vector3::new(0.0, 7500.0, 0.0);
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(
            model.try_accel_eci(&env, &nan, &v),
            Err(AstroError::NonFinite("r_eci"))
        );
        assert_eq!(
            model.try_accel_eci(&env, &Vector3::new(7e6, 0.0, 0.0), &nan),
            Err(AstroError::NonFinite("v_eci"))
        );
        let inside = Vector3::new(1e6, 0.0, 0.0);
        assert!(model.try_accel_eci(&env, &inside, &v).is_err());
        assert!(
            model
                .accel_eci(&env, &inside, &v)
                .iter()
                .all(|c| c.is_nan())
        );
    }

    /// The cached environment follows the full evaluation over two days (crossing many cache
    /// rebuilds, at every 5 min and at odd offsets): rotation within 1e-9 rad (0.2 mas; the
    /// cache's bound is 0.05 mas, so a wrong epoch, sign or stale cache, each >> 1 mas, fails),
    /// Sun within 1 m and Moon within 5 m (bounds 0.5 m and 3.7 m, see `TimeCache`), and the
    /// resulting acceleration of a 600 km satellite within 1e-12 m/s^2.
    #[test]
    fn cached_environment_matches_full_evaluation() {
        for precision in ["high", "low"] {
            let model = ForceModel::new(&config(&format!(
                "egm96:4,sun:{precision},moon:{precision}"
            )))
            .expect("valid");
            let t0 = epoch();
            let (mut max_sun, mut max_moon) = (0.0_f64, 0.0_f64);
            for k in 0..=576 {
                let t = t0.plus_seconds(300.0 * f64::from(k) + 7.3);
                let env = model.environment(t);
                let full = model.environment_full(t);
                let diff = (env.gcrf_to_itrf - full.gcrf_to_itrf).abs().max();
                assert!(diff < 1e-9, "k = {k}: {diff}");
                let d = |a: Option<Vector3<f64>>, b: Option<Vector3<f64>>| match (a, b) {
                    (Some(a), Some(b)) => (a - b).norm(),
                    _ => f64::INFINITY,
                };
                max_sun = max_sun.max(d(env.r_sun_eci, full.r_sun_eci));
                max_moon = max_moon.max(d(env.r_moon_eci, full.r_moon_eci));
                let r = Vector3::new(6.978e6 * (k as f64).cos(), 6.978e6 * (k as f64).sin(), 1e5);
                let v = Vector3::new(0.0, 0.0, 7.5e3);
                let da = (model.accel_eci(&env, &r, &v) - model.accel_eci(&full, &r, &v)).norm();
                assert!(da < 1e-12, "k = {k}: {da} m/s^2");
                // Earth's rotation axis in GCRF: within 0.5 deg of +z in this century.
                let axis = env.earth_rate_eci / EARTH_ROTATION_RATE_RAD_S;
                assert!((axis.norm() - 1.0).abs() < 1e-12 && axis.z > 0.5_f64.to_radians().cos());
            }
            println!("{precision}: cached Sun within {max_sun:.3} m, Moon within {max_moon:.3} m");
            assert!(
                max_sun < 1.0 && max_moon < 5.0,
                "{precision}: {max_sun} m, {max_moon} m"
            );
        }
    }

    /// The cache spans are fixed hours (around multiples of 2H since J2000): a one-day
    /// propagation with 30 s RK7(8) steps touches 25 of them and builds the cache 25 times in
    /// either direction, once per span (without the previous cache, steps across a boundary
    /// would build it more often), and the environment still matches the full evaluation at
    /// the span's edges (rotation within 1e-9 rad, as `cached_environment_matches_full_evaluation`).
    #[test]
    fn cache_is_rebuilt_once_per_hour_in_either_direction() {
        use crate::integrators::{Tableau, propagate_fixed};
        use nalgebra::SVector;
        for direction in [1.0, -1.0] {
            let model = ForceModel::new(&config("egm96:4,sun,moon")).expect("valid");
            let t0 = epoch();
            let mut rhs = |t_s: f64, x: &SVector<f64, 6>| {
                let env = model.environment(t0.plus_seconds(t_s));
                let r = x.fixed_rows::<3>(0).into_owned();
                let v = x.fixed_rows::<3>(3).into_owned();
                let a = model.accel_eci(&env, &r, &v);
                SVector::<f64, 6>::new(v.x, v.y, v.z, a.x, a.y, a.z)
            };
            let x0 = SVector::<f64, 6>::new(6.978e6, 0.0, 0.0, 0.0, 1.0e3, 7.49e3);
            let x1 = propagate_fixed(
                Tableau::Dp87,
                &mut rhs,
                0.0,
                &x0,
                direction * 86_400.0,
                30.0,
            );
            assert!(x1.is_ok());
            // One build per fixed span the day touches: 24 boundaries crossed, 25 spans (t0
            // is not on a boundary).
            assert_eq!(model.cache_builds(), 25, "direction {direction}");
            for dt in [0.0, 1799.0, 1800.0, 3599.0, 3600.0] {
                let t = t0.plus_seconds(direction * (90_000.0 + dt));
                let env = model.environment(t);
                let full = model.environment_full(t);
                let diff = (env.gcrf_to_itrf - full.gcrf_to_itrf).abs().max();
                assert!(diff < 1e-9, "{direction} {dt}: {diff}");
            }
        }
    }

    /// Drag on a 600 km equatorial orbit: zero for an atmosphere-fixed satellite, and for a
    /// prograde circular one -1/2 rho Cd A/m |v_rel| v_rel with the US76 density at the
    /// geodetic height (independent arithmetic here; the density itself is tested in
    /// atmosphere.rs against the 1976 tables). The drag is isolated by subtracting the
    /// gravity-only model's 8 m/s^2, so the tolerance is 4 ulp of that: 4 eps |g| = 7e-15 m/s^2
    /// (1e-4 of the 6e-11 m/s^2 drag).
    #[test]
    fn drag_follows_the_co_rotating_atmosphere() {
        let cfg = config("point,drag");
        let model = ForceModel::new(&cfg).expect("valid");
        let gravity_only = ForceModel::new(&config("point")).expect("valid");
        let t = epoch();
        let env = model.environment(t);
        let r_ecef = frames::geodetic_to_ecef(0.0, 0.3, 600e3);
        let r = env.gcrf_to_itrf.transpose() * r_ecef;
        let co_rotating = env.earth_rate_eci.cross(&r);
        let drag_of =
            |v: &Vector3<f64>| model.accel_eci(&env, &r, v) - gravity_only.accel_eci(&env, &r, v);
        assert!(drag_of(&co_rotating).norm() < 1e-25);
        let v = env.earth_rate_eci.normalize().cross(&r).normalize() * 7560.0;
        let v_rel = v - co_rotating;
        let rho = atmosphere::us76_density(600e3).expect("in range");
        let expected =
            -0.5 * rho * DEFAULT_CD * DEFAULT_AREA_M2 / DEFAULT_MASS_KG * v_rel.norm() * v_rel;
        let got = drag_of(&v);
        let tol = 4.0 * f64::EPSILON * gravity_only.accel_eci(&env, &r, &v).norm();
        assert!((got - expected).norm() <= tol, "{got} vs {expected}");
    }

    /// SRP on a lit satellite: P (1 AU/d)^2 Cr A/m, pointing away from the Sun. Isolated by
    /// subtracting the gravity-only model: tolerance 4 ulp of |g| (7e-15 m/s^2, 1.2e-7 of the
    /// 5.8e-8 m/s^2 SRP).
    #[test]
    fn srp_pushes_away_from_the_sun() {
        let model = ForceModel::new(&config("point,srp:cylindrical")).expect("valid");
        let gravity_only = ForceModel::new(&config("point")).expect("valid");
        let env = model.environment(epoch());
        let s = env.r_sun_eci.expect("SRP needs the Sun");
        // On the sunward side: lit in any shadow model.
        let r = s.normalize() * 7e6;
        let v = Vector3::new(0.0, 0.0, 7500.0);
        let g = gravity_only.accel_eci(&env, &r, &v);
        let a = model.accel_eci(&env, &r, &v) - g;
        let tol = 4.0 * f64::EPSILON * g.norm();
        let d = (r - s).norm();
        let magnitude = SOLAR_PRESSURE_1AU_N_M2 * (AU_M / d).powi(2) * DEFAULT_CR * DEFAULT_AREA_M2
            / DEFAULT_MASS_KG;
        let expected = magnitude * (r - s).normalize();
        assert!((a - expected).norm() <= tol, "{a} vs {expected}");
        // Behind the Earth, in the cylinder: no SRP at all.
        let shadowed = -r;
        let a = model.accel_eci(&env, &shadowed, &v) - gravity_only.accel_eci(&env, &shadowed, &v);
        assert_eq!(a.norm(), 0.0);
    }

    /// The third-body term against its tidal (first-order) expansion
    /// GM/s^3 (3 (r.s_hat) s_hat - r): they must agree to O(r/s) (Montenbruck and Gill
    /// eq. 3.38): for the Moon at 60 Earth radii and r = 7000 km the relative difference is
    /// below 3 r/s = 5.5 %, and it shrinks 10x when r shrinks 10x (the expansion's error is
    /// second order: relative error proportional to r/s).
    #[test]
    fn third_body_reduces_to_the_tidal_term() {
        let s = Vector3::new(3.844e8, 0.0, 0.0);
        let tidal = |r: &Vector3<f64>| -> Vector3<f64> {
            let sn: f64 = s.norm();
            let sh: Vector3<f64> = s / sn;
            GM_MOON_M3_S2 / sn.powi(3) * (3.0 * r.dot(&sh) * sh - r)
        };
        let dir = Vector3::new(0.6, 0.8, 0.0);
        let rel = |r: Vector3<f64>| {
            (third_body(GM_MOON_M3_S2, &r, &s) - tidal(&r)).norm() / tidal(&r).norm()
        };
        let e1 = rel(dir * 7e6);
        let e2 = rel(dir * 7e5);
        assert!(e1 < 3.0 * 7e6 / 3.844e8, "{e1}");
        assert!((e1 / e2 - 10.0).abs() < 0.5, "{e1} / {e2}");
    }
}
