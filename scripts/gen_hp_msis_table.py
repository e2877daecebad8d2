#!/usr/bin/env python3
"""Generator for the solar-activity dependent Harris-Priester tables and their test vectors.

Oracle: NRLMSISE-00 (Picone et al. 2002) as wrapped by the PyPI package pymsis 0.13.0
(`pymsis.calculate(..., version=0)`); its total mass density is the drag density (it includes
anomalous oxygen, i.e. NRLMSISE-00's GTD7D). All MSIS runs use f107 = f107a = F (the daily flux
of the previous day equal to its 81-day mean, i.e. a steady flux level) and daily Ap = 4 for all
seven ap entries (geomagnetically quiet: Harris-Priester has no geomagnetic term, so the table
is the quiet baseline; storms are excursions the model does not represent).

Outputs (run from the repository root: `python3 scripts/gen_hp_msis_table.py`):

1. services/libs/astro/src/atmosphere/harris_priester/msis_table.rs: for each F10.7 level in
   F107_LEVELS_SFU and each height of Montenbruck & Gill (2000) Table 3.8 (100-1000 km), the
   Harris-Priester night minimum rho_min and bulge maximum rho_max, taken as follows:
   - at geodetic latitude 0 on both 2026 equinox dates (2026-03-20 and 2026-09-23), on a grid of
     mean local solar time LST = 0, 0.125, ..., 23.875 h and 24 longitudes 0, 15, ..., 345 deg
     (UT = LST - lon/15, mod 24 h, on that date);
   - ln rho averaged over the 24 longitudes and the 2 dates (a zonal and equinoctial mean), giving
     one diurnal profile ln rho(LST) per height and level;
   - rho_min = exp(min over LST), rho_max = exp(max over LST).
   The file is passed through `rustfmt --edition 2024`.

2. services/libs/astro/testdata/atmos_msis_flux_midpoints.csv: the same rho_min/rho_max, made the same
   way, at the F10.7 mid-points between the table levels (to test the interpolation in flux).

3. services/libs/astro/testdata/atmos_msis.csv: NRLMSISE-00 drag density at N_VALIDATION independent
   random points: day of year 1-365 of 2026 and UT uniform, latitude uniform on the sphere,
   longitude uniform, height uniform in 200-1000 km, F10.7 uniform in 65-300 sfu (f107 = f107a,
   Ap = 4 as above), with the mean local solar time MSIS uses (UT + lon/15) and the Sun's
   declination on that date and time from the Astronomical Almanac low-precision formula
   (about 0.01 deg; the Rust test places the Sun with it).
"""

import os
import subprocess

import numpy as np
import pymsis

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLE_RS = os.path.join(
    ROOT, "services", "astro", "src", "atmosphere", "harris_priester", "msis_table.rs"
)
TESTDATA = os.path.join(ROOT, "services", "astro", "testdata")

PYMSIS_VERSION = "0.13.0"
MSIS_VERSION = 0  # NRLMSISE-00
AP = 4.0
# Montenbruck & Gill (2000) Table 3.8 heights, km.
HEIGHTS_KM = np.array(
    [100.0, 120.0]
    + list(np.arange(130.0, 300.0, 10.0))
    + list(np.arange(300.0, 800.0, 20.0))
    + list(np.arange(800.0, 1001.0, 40.0))
)
F107_LEVELS_SFU = np.array([65.0, 75.0] + list(np.arange(100.0, 301.0, 25.0)))
F107_MIDPOINTS_SFU = 0.5 * (F107_LEVELS_SFU[:-1] + F107_LEVELS_SFU[1:])
EQUINOX_DATES = [np.datetime64("2026-03-20T00:00"), np.datetime64("2026-09-23T00:00")]
LST_STEP_H = 0.125
LST_H = np.arange(0.0, 24.0, LST_STEP_H)
LONGITUDES_DEG = np.arange(0.0, 360.0, 15.0)
N_VALIDATION = 1500
SEED = 20261213


def msis_density(dates, lon_deg, lat_deg, alt_km, f107):
    """NRLMSISE-00 drag density, kg/m^3, at aligned points (fly-through mode)."""
    n = len(dates)
    aps = np.full((n, 7), AP)
    out = pymsis.calculate(
        dates, lon_deg, lat_deg, alt_km, f107, f107, aps, version=MSIS_VERSION
    )
    return out[:, pymsis.Variable.MASS_DENSITY].astype(float)


def min_max_profile(f107):
    """(rho_min, rho_max, lst_of_min, lst_of_max) per height for one flux level."""
    lst, lon, h = np.meshgrid(LST_H, LONGITUDES_DEG, HEIGHTS_KM, indexing="ij")
    ut_s = np.round(((lst - lon / 15.0) % 24.0) * 3600.0).astype("int64")
    ln_mean = np.zeros(lst.shape)
    for day in EQUINOX_DATES:
        dates = (day + ut_s.astype("timedelta64[s]")).ravel()
        rho = msis_density(
            dates, lon.ravel(), np.zeros(lst.size), h.ravel(), np.full(lst.size, f107)
        )
        ln_mean += np.log(rho.reshape(lst.shape)) / len(EQUINOX_DATES)
    profile = ln_mean.mean(axis=1)  # zonal mean: (LST, height)
    return (
        np.exp(profile.min(axis=0)),
        np.exp(profile.max(axis=0)),
        LST_H[profile.argmin(axis=0)],
        LST_H[profile.argmax(axis=0)],
    )


def sun_declination_deg(dates):
    """Astronomical Almanac low-precision solar declination (about 0.01 deg, 1950-2050)."""
    n = (dates - np.datetime64("2000-01-01T12:00")) / np.timedelta64(1, "D")
    mean_lon = 280.460 + 0.9856474 * n
    anomaly = np.radians(357.528 + 0.9856003 * n)
    ecl_lon = np.radians(mean_lon + 1.915 * np.sin(anomaly) + 0.020 * np.sin(2 * anomaly))
    obliquity = np.radians(23.439 - 4.0e-7 * n)
    return np.degrees(np.arcsin(np.sin(obliquity) * np.sin(ecl_lon)))


def rust_array(values, fmt="%.6e"):
    return "[" + ", ".join(fmt % v for v in values) + "]"


def write_table(levels):
    mins = [rust_array(lv[0]) for lv in levels]
    maxs = [rust_array(lv[1]) for lv in levels]
    text = f"""//! Harris-Priester density tables derived from NRLMSISE-00. GENERATED by
//! scripts/gen_hp_msis_table.py (pymsis {PYMSIS_VERSION}, `version=0` = NRLMSISE-00, drag density
//! including anomalous oxygen): do not edit by hand.
//!
//! Settings: f107 = f107a = the level, Ap = {AP:g} (all seven ap entries); geodetic latitude 0
//! on 2026-03-20 and 2026-09-23; mean local solar time {LST_H[0]:g}..{LST_H[-1]:g} h in steps
//! of {LST_STEP_H:g} h; ln rho averaged over {len(LONGITUDES_DEG)} longitudes (every {LONGITUDES_DEG[1]:g} deg)
//! and the two dates; rho_min/rho_max = exp of the minimum/maximum of that mean diurnal profile
//! over local time. Heights: Montenbruck & Gill (2000) Table 3.8.

/// Solar flux levels of the tables, F10.7 in sfu (1e-22 W m^-2 Hz^-1), ascending.
pub(super) const F107_LEVELS_SFU: [f64; {len(F107_LEVELS_SFU)}] = {rust_array(F107_LEVELS_SFU, "%.1f")};

/// Table heights above the WGS-84 ellipsoid, km (Montenbruck & Gill 2000, Table 3.8).
pub(super) const HEIGHTS_KM: [f64; {len(HEIGHTS_KM)}] = {rust_array(HEIGHTS_KM, "%.1f")};

/// Night-time minimum density, kg/m^3: `RHO_MIN_KG_M3[level][height]`.
pub(super) const RHO_MIN_KG_M3: [[f64; {len(HEIGHTS_KM)}]; {len(F107_LEVELS_SFU)}] = [{", ".join(mins)}];

/// Diurnal-bulge maximum density, kg/m^3: `RHO_MAX_KG_M3[level][height]`.
pub(super) const RHO_MAX_KG_M3: [[f64; {len(HEIGHTS_KM)}]; {len(F107_LEVELS_SFU)}] = [{", ".join(maxs)}];
"""
    os.makedirs(os.path.dirname(TABLE_RS), exist_ok=True)
    with open(TABLE_RS, "w") as f:
        f.write(text)
    subprocess.run(["rustfmt", "--edition", "2024", TABLE_RS], check=True)


def header(what):
    return (
        f"# {what}\n# generated by scripts/gen_hp_msis_table.py with pymsis {PYMSIS_VERSION} "
        f"(version=0, NRLMSISE-00 drag density), f107 = f107a = f107_sfu, Ap = {AP:g}\n"
    )


def write_midpoints(mid_levels):
    path = os.path.join(TESTDATA, "atmos_msis_flux_midpoints.csv")
    with open(path, "w") as f:
        f.write(header("Harris-Priester rho_min/rho_max at F10.7 mid-points, made like the table"))
        f.write("f107_sfu,height_km,rho_min_kg_m3,rho_max_kg_m3\n")
        for f107, (rmin, rmax, _, _) in zip(F107_MIDPOINTS_SFU, mid_levels):
            for h, lo, hi in zip(HEIGHTS_KM, rmin, rmax):
                f.write("%g,%g,%.6e,%.6e\n" % (f107, h, lo, hi))


def write_validation():
    rng = np.random.default_rng(SEED)
    n = N_VALIDATION
    day = rng.integers(0, 365, n)
    ut_s = rng.integers(0, 86400, n)
    dates = (
        np.datetime64("2026-01-01T00:00")
        + day.astype("timedelta64[D]")
        + ut_s.astype("timedelta64[s]")
    )
    lat = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, n)))
    lon = rng.uniform(0.0, 360.0, n)
    alt = rng.uniform(200.0, 1000.0, n)
    f107 = np.round(rng.uniform(65.0, 300.0, n), 1)
    lst = (ut_s / 3600.0 + lon / 15.0) % 24.0
    rho = msis_density(dates, lon, lat, alt, f107)
    dec = sun_declination_deg(dates)
    path = os.path.join(TESTDATA, "atmos_msis.csv")
    with open(path, "w") as f:
        f.write(header("NRLMSISE-00 density at random points; lst_h = UT + lon/15 (mean solar)"))
        f.write("utc,lat_deg,lon_deg,lst_h,alt_km,f107_sfu,sun_dec_deg,rho_kg_m3\n")
        for k in range(n):
            f.write(
                "%sZ,%.6f,%.6f,%.6f,%.6f,%.1f,%.6f,%.6e\n"
                % (dates[k], lat[k], lon[k], lst[k], alt[k], f107[k], dec[k], rho[k])
            )


def main():
    assert pymsis.__version__ == PYMSIS_VERSION, pymsis.__version__
    levels = [min_max_profile(f) for f in F107_LEVELS_SFU]
    for f107, (rmin, rmax, lst_min, lst_max) in zip(F107_LEVELS_SFU, levels):
        k = np.searchsorted(HEIGHTS_KM, [200.0, 400.0, 600.0, 800.0])
        print(
            "F10.7 %5.1f: LST of min %s h, of max %s h at 200/400/600/800 km; max/min %s"
            % (f107, lst_min[k], lst_max[k], np.round(rmax[k] / rmin[k], 2))
        )
    write_table(levels)
    write_midpoints([min_max_profile(f) for f in F107_MIDPOINTS_SFU])
    write_validation()


if __name__ == "__main__":
    main()
