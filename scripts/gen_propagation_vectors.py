#!/usr/bin/env python3
"""Reference propagations of the SEAM orbit by satkit, for services/libs/astro/tests/propagation_satkit.rs.

The SEAM orbit: 600 km circular, sun-synchronous (i = 97.79 deg), LTAN 21:00, started at its
ascending node at 2026-03-20T00:00:00Z. RAAN = right ascension of the Sun (satkit's JPL
ephemeris, GCRF) + (21 h - 12 h) * 15 deg/h. Circular speed sqrt(GM / a) with EGM96's GM.

satkit (PyPI `satkit` + `satkit-data`, run offline) propagates it for one day with matched models:
  case "egm96_18x18":          EGM96 gravity to degree and order 18, nothing else;
  case "egm96_18x18_sun_moon": the same plus Sun and Moon point-mass third bodies;
  case "egm96_18x18_sun_moon_srp": the same plus cannonball solar radiation pressure with
    Cr A/m = 1.3 * 0.039 m^2 / 4 kg (the default 3U of astro::forces) and satkit's conical
    Earth shadow (Montenbruck and Gill sec. 3.4.2);
all with solid tides, relativity, drag and SRP switched off, and its adaptive RKV9(8) at
rel/abs tolerance 1e-14/1e-6 (millimetre-level integration error). satkit rotates GCRF <-> ITRF
with IAU-2006/2000A and its EOP table; the EOP values it uses at the epoch are written out so the
Rust side can use the same UT1-UTC and polar motion (held constant over the day).

Usage (offline; satkit needs SATKIT_DATA pointing at satkit-data's files plus a
finals2000A.all, e.g. the one skyfield-data ships):
    mkdir -p /tmp/satkit_data
    cp $(python3 -c 'import satkit_data,os;print(os.path.dirname(satkit_data.__file__))')/data/* /tmp/satkit_data/
    cp $(python3 -c 'import skyfield_data,os;print(os.path.dirname(skyfield_data.__file__))')/data/finals2000A.all /tmp/satkit_data/
    SATKIT_OFFLINE=1 SATKIT_DATA=/tmp/satkit_data python3 scripts/gen_propagation_vectors.py
Writes services/libs/astro/testdata/prop_seam_satkit.json (about 20 s).
"""
import json
import math
import os
from importlib.metadata import version

import numpy as np
import satkit as sk

OUT = os.path.join(os.path.dirname(__file__), "..", "services", "astro", "testdata", "prop_seam_satkit.json")

EPOCH = (2026, 3, 20, 0, 0, 0)
ALT_M = 600e3
INC_DEG = 97.79
LTAN_H = 21.0
GM = 3.986004415e14  # EGM96
R_EQ = 6378137.0  # WGS-84 equatorial radius: "600 km" above it
DURATION_S = 86400.0
OUTPUT_EVERY_S = 3600.0
SRP_CR = 1.3
SRP_AREA_M2 = 0.039
SRP_MASS_KG = 4.0


def initial_state(t):
    sun = np.asarray(sk.sun.pos_gcrf(t))
    ra_sun = math.atan2(sun[1], sun[0])
    raan = ra_sun + math.radians((LTAN_H - 12.0) * 15.0)
    a = R_EQ + ALT_M
    v = math.sqrt(GM / a)
    inc = math.radians(INC_DEG)
    # At the ascending node: r along the node line, v perpendicular in the orbit plane.
    node = np.array([math.cos(raan), math.sin(raan), 0.0])
    along = np.array([-math.sin(raan) * math.cos(inc), math.cos(raan) * math.cos(inc), math.sin(inc)])
    return a * node, v * along, raan


def main():
    sk.frametransform.disable_eop_time_warning()
    t0 = sk.time(*EPOCH)
    r0, v0, raan = initial_state(t0)
    eop = sk.frametransform.earth_orientation_params(t0)
    arcsec = math.pi / (180.0 * 3600.0)
    cases = []
    for name, third_bodies, cr_a_over_m in [
        ("egm96_18x18", False, 0.0),
        ("egm96_18x18_sun_moon", True, 0.0),
        ("egm96_18x18_sun_moon_srp", True, SRP_CR * SRP_AREA_M2 / SRP_MASS_KG),
    ]:
        settings = sk.propsettings(
            gravity_model=sk.gravmodel.egm96,
            gravity_degree=18,
            gravity_order=18,
            use_sun_gravity=third_bodies,
            use_moon_gravity=third_bodies,
            tide_model=sk.tidemodel.none,
            use_relativistic_correction=False,
            use_spaceweather=False,
            rel_error=1e-14,
            abs_error=1e-6,
        )
        states = []
        n_out = int(DURATION_S / OUTPUT_EVERY_S)
        for k in range(1, n_out + 1):
            dt = k * OUTPUT_EVERY_S
            extra = {}
            if cr_a_over_m > 0.0:
                extra["satproperties"] = sk.satproperties(cdaoverm=0.0, craoverm=cr_a_over_m)
            res = sk.propagate(np.concatenate([r0, v0]), t0, duration_secs=dt, propsettings=settings, **extra)
            x = np.asarray(res.state)
            states.append({"t_s": dt, "eci_m": list(map(float, x[:3])), "eci_m_s": list(map(float, x[3:6]))})
        case = {"name": name, "gravity_degree": 18, "sun": third_bodies, "moon": third_bodies}
        if cr_a_over_m > 0.0:
            case["srp"] = {"cr": SRP_CR, "area_m2": SRP_AREA_M2, "mass_kg": SRP_MASS_KG, "shadow": "conical"}
        case["states"] = states
        cases.append(case)
    doc = {
        "generator": "scripts/gen_propagation_vectors.py",
        "packages": {"satkit": version("satkit"), "satkit-data": version("satkit-data"), "numpy": version("numpy")},
        "orbit": "SEAM: 600 km circular above the WGS-84 equator radius, i = 97.79 deg, LTAN 21:00, at the ascending node",
        "epoch_utc": "2026-03-20T00:00:00Z",
        "raan_deg": math.degrees(raan) % 360.0,
        "eop_at_epoch": {"ut1_utc_s": eop[0], "xp_rad": eop[1] * arcsec, "yp_rad": eop[2] * arcsec, "lod_s": eop[3]},
        "initial": {"eci_m": list(map(float, r0)), "eci_m_s": list(map(float, v0))},
        "frame": "GCRF",
        "cases": cases,
    }
    with open(OUT, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print("wrote", os.path.normpath(OUT))


if __name__ == "__main__":
    main()
