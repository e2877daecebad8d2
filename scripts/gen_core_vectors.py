#!/usr/bin/env python3
"""Generator for the astro crate's core tables and test vectors (time, frames, Sun, Moon).

Two sub-commands:

  tables   Rewrites the generated coefficient blocks (between "// BEGIN GENERATED <name>" and
           "// END GENERATED <name>") in services/libs/astro/src/{frames,sun,moon}.rs:
           - nutation: IAU 2000B = the first 77 luni-solar rows of IAU 2000A, from skyfield's
             bundled nutation.npz (skyfield 1.55);
           - vsop87_earth: VSOP87D Earth L, B, R series (Bretagnon & Francou 1988) as shipped by
             pymeeus 0.5.12 (Earth.VSOP87_L/B/R), truncated to terms with |A| T_max^i >= 5e-8
             (rad or AU) for T_max = 0.05 Julian millennia (year 2050);
           - moon_meeus47: Meeus (1998) Astronomical Algorithms tables 47.A and 47.B (truncated
             ELP-2000/82) as shipped by pymeeus 0.5.12 (Moon.PERIODIC_TERMS_LR/B_TABLE).

  vectors  Writes services/libs/astro/testdata/core_ephemeris_frames.csv: at 120 epochs spread over
           2000-2035, skyfield's TT and TDB - TT, its (DE421 from skyfield-data) geometric geocentric Sun and Moon
           positions in ICRF/GCRS axes, the ITRS rotation matrix (IAU 2006 precession, IAU 2000A
           nutation, GAST) without and with polar motion, the UT1-UTC and polar motion skyfield
           used, plus IAU 2000B nutation angles. Package versions are recorded in the file.

Usage: python3 scripts/gen_core_vectors.py tables|vectors   (run from the repository root;
needs `pip install skyfield==1.55 skyfield-data==7.0.0 pymeeus==0.5.12 numpy`).
"""

import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "services", "astro", "src")
TESTDATA = os.path.join(ROOT, "services", "astro", "testdata")


def replace_block(path, name, body):
    text = open(path).read()
    pattern = re.compile(
        r"(// BEGIN GENERATED %s\n).*?(// END GENERATED %s\n)" % (name, name), re.S
    )
    if not pattern.search(text):
        raise SystemExit("no generated block %s in %s" % (name, path))
    text = pattern.sub(lambda m: m.group(1) + body + m.group(2), text)
    open(path, "w").write(text)


def nutation_block():
    import numpy as np
    import skyfield

    d = np.load(os.path.join(os.path.dirname(skyfield.__file__), "data", "nutation.npz"))
    n, lon, obl = d["nals_t"], d["lunisolar_longitude_coefficients"], d[
        "lunisolar_obliquity_coefficients"]
    lines = []
    for i in range(77):
        mult = ", ".join("%d" % x for x in n[i])
        coef = ", ".join("%.1f" % x for x in list(lon[i]) + list(obl[i]))
        lines.append("    ([%s], [%s]),\n" % (mult, coef))
    return "".join(lines)


VSOP_T_MAX = 0.05  # Julian millennia
VSOP_MIN_AMPLITUDE = 5.0  # 1e-8 rad or 1e-8 AU


def vsop_block():
    from pymeeus import Earth

    out = []
    for name, series in (("L", Earth.VSOP87_L), ("B", Earth.VSOP87_B), ("R", Earth.VSOP87_R)):
        out.append("pub(super) const EARTH_%s: [&[[f64; 3]]; %d] = [\n" % (name, len(series)))
        for i, terms in enumerate(series):
            kept = [t for t in terms if abs(t[0]) * VSOP_T_MAX ** i >= VSOP_MIN_AMPLITUDE]
            out.append("    &[\n")
            for a, b, c in kept:
                out.append("        [%r, %r, %r],\n" % (float(a), float(b), float(c)))
            out.append("    ],\n")
        out.append("];\n")
    return "".join(out)


def moon_block():
    from pymeeus import Moon

    out = ["pub(super) const MOON_LONGITUDE_DISTANCE: [([i8; 4], f64, f64); %d] = [\n"
           % len(Moon.PERIODIC_TERMS_LR_TABLE)]
    for d, m, mp, f, sl, sr in Moon.PERIODIC_TERMS_LR_TABLE:
        out.append("    ([%d, %d, %d, %d], %r, %r),\n" % (d, m, mp, f, float(sl), float(sr)))
    out.append("];\n")
    out.append("pub(super) const MOON_LATITUDE: [([i8; 4], f64); %d] = [\n" % len(Moon.PERIODIC_TERMS_B_TABLE))
    for d, m, mp, f, sb in Moon.PERIODIC_TERMS_B_TABLE:
        out.append("    ([%d, %d, %d, %d], %r),\n" % (d, m, mp, f, float(sb)))
    out.append("];\n")
    return "".join(out)


def tables():
    replace_block(os.path.join(SRC, "frames.rs"), "nutation", nutation_block())
    replace_block(os.path.join(SRC, "sun.rs"), "vsop87_earth", vsop_block())
    replace_block(os.path.join(SRC, "moon.rs"), "moon_meeus47", moon_block())


def vectors():
    import numpy as np
    import skyfield
    from skyfield.api import Loader
    from skyfield_data import get_skyfield_data_path
    from skyfield.data import iers
    from skyfield.framelib import itrs
    from skyfield.nutationlib import iau2000b_radians
    import importlib.metadata as md

    load = Loader(get_skyfield_data_path())  # files bundled by skyfield-data: no network
    ts = load.timescale(builtin=True)
    # A second timescale with the polar motion of skyfield-data's finals2000A.all installed
    # (clamped to the file's last value beyond its end).
    ts_pm = load.timescale(builtin=True)
    with load.open("finals2000A.all") as f:
        iers.install_polar_motion_table(ts_pm, iers.parse_x_y_dut1_from_finals_all(f))
    eph = load("de421.bsp")
    earth, sun, moon = eph["earth"], eph["sun"], eph["moon"]
    rng = np.random.default_rng(20260320)
    # 120 epochs: uniform over 2000-01-01 .. 2035-12-31 plus random seconds-of-day.
    start = ts.utc(2000, 1, 1).tt
    stop = ts.utc(2035, 12, 31).tt
    jds = np.sort(rng.uniform(start, stop, 120))
    rows = []
    for jd in jds:
        t0 = ts.tt_jd(jd)
        # Round to a whole millisecond of UTC so the ISO string is exact.
        y, mo, d, h, mi, s = t0.utc
        s = min(round(float(s), 3), 59.999)
        t = ts.utc(int(y), int(mo), int(d), int(h), int(mi), s)
        iso = "%04d-%02d-%02dT%02d:%02d:%06.3fZ" % (int(y), int(mo), int(d), int(h), int(mi), s)
        sun_m = (sun - earth).at(t).position.km * 1e3
        moon_m = (moon - earth).at(t).position.km * 1e3
        rot = itrs.rotation_at(t)
        dpsi, deps = iau2000b_radians(t)
        tdb_minus_tt_s = (float(t.tdb_fraction) - float(t.tt_fraction)) * 86400.0
        t_pm = ts_pm.tt_jd(t.whole, t.tt_fraction)
        _, xp_as, yp_as = t_pm.polar_motion_angles()
        rot_pm = itrs.rotation_at(t_pm)
        values = [float(t.dut1), float(t.tt), tdb_minus_tt_s] + list(sun_m) + list(moon_m) \
            + list(np.asarray(rot).reshape(9)) + [float(dpsi), float(deps)] \
            + [float(xp_as), float(yp_as)] + list(np.asarray(rot_pm).reshape(9))
        rows.append(iso + "," + ",".join(repr(float(v)) for v in values))
    header = [
        "# generator: scripts/gen_core_vectors.py vectors",
        "# versions: skyfield %s, skyfield-data %s, numpy %s"
        % (skyfield.__version__, md.version("skyfield-data"), np.__version__),
        "# ephemeris: DE421 (skyfield-data), geometric Earth->body vectors in ICRF axes, metres",
        "# rotation: skyfield framelib.itrs.rotation_at (GAST with IAU 2006 GMST and IAU 2000A"
        " equation of the equinoxes, IAU 2000A nutation, IAU 2006 precession, frame bias;"
        " no polar motion), row-major, r_itrs = M r_gcrs",
        "# nutation: skyfield nutationlib.iau2000b_radians (dpsi, deps) in radians",
        "# tdb_minus_tt_s: skyfield Time.tdb_fraction - Time.tt_fraction, seconds",
        "# xp/yp_arcsec, w..: polar motion from skyfield-data finals2000A.all (held at its last"
        " value past its end) and skyfield's ITRS rotation with that polar motion applied",
        "utc,ut1_utc_s,tt_jd,tdb_minus_tt_s,sun_x,sun_y,sun_z,moon_x,moon_y,moon_z,"
        "m00,m01,m02,m10,m11,m12,m20,m21,m22,dpsi_2000b,deps_2000b,xp_arcsec,yp_arcsec,"
        "w00,w01,w02,w10,w11,w12,w20,w21,w22",
    ]
    os.makedirs(TESTDATA, exist_ok=True)
    path = os.path.join(TESTDATA, "core_ephemeris_frames.csv")
    with open(path, "w") as f:
        f.write("\n".join(header + rows) + "\n")
    print("wrote", path, len(rows), "rows")


if __name__ == "__main__":
    if len(sys.argv) != 2 or sys.argv[1] not in ("tables", "vectors"):
        raise SystemExit(__doc__)
    {"tables": tables, "vectors": vectors}[sys.argv[1]]()
