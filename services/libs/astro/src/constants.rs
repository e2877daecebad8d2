//! Physical and geodetic constants shared by the astro crate (SI units).
//!
//! Each constant names its source. Other modules may append their own constants at the end.
//! Earth's GM is not here: each gravity model carries its own (`Geopotential::gm`, EGM96's
//! 3.986004415e14 m^3/s^2), so there is one Earth GM per model.

/// Astronomical unit, m (IAU 2012 Resolution B2, exact).
pub const AU_M: f64 = 149_597_870_700.0;
/// Speed of light in vacuum, m/s (exact, SI).
pub const SPEED_OF_LIGHT_M_S: f64 = 299_792_458.0;
/// Arcseconds to radians.
pub const ARCSEC_TO_RAD: f64 = core::f64::consts::PI / (180.0 * 3600.0);

/// WGS-84 semi-major axis, m (NIMA TR8350.2, 3rd ed., table 3.1).
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening (NIMA TR8350.2, table 3.1).
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS-84 first eccentricity squared, e^2 = f (2 - f).
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS-84 semi-minor axis, m, b = a (1 - f).
pub const WGS84_B_M: f64 = WGS84_A_M * (1.0 - WGS84_F);

/// The Sun's gravitational parameter, m^3/s^2 (DE421 value, Folkner et al. 2008).
pub const GM_SUN_M3_S2: f64 = 1.327_124_400_409_44e20;
/// The Moon's gravitational parameter, m^3/s^2 (DE421, 4902.800066 km^3/s^2; the thesis uses
/// 4902.8000).
pub const GM_MOON_M3_S2: f64 = 4.902_800_066e12;

/// Radius of the solar photosphere used for shadow cones, m (Montenbruck & Gill 2000, sec. 3.4).
pub const SUN_RADIUS_M: f64 = 6.96e8;
/// Earth radius used for the shadow cylinder and cones: WGS-84 equatorial radius, m
/// (Montenbruck & Gill 2000, sec. 3.4, use a spherical Earth of this radius).
pub const EARTH_SHADOW_RADIUS_M: f64 = WGS84_A_M;
