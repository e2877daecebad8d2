#!/usr/bin/env python3
"""Reference propagations WITH DRAG, for services/libs/astro/tests/propagation_drag.rs.

satkit's own propagator has no US76 atmosphere, so this script is an independent propagator
with models matched to astro::forces, assembled from packages we did not write:
  - gravity: satkit.gravity (EGM96 from satkit-data, degree and order 18) on ITRF positions;
  - frame:   satkit.frametransform.qgcrf2itrf (IAU 2006/2000A with satkit's EOP table);
  - height:  satkit.itrfcoord(...).altitude (WGS-84 geodetic height);
  - density: the 1976 US Standard Atmosphere from ussa1976 0.3.4, with atomic oxygen's eq. 36
             mean molar mass as in the 1976 document (the same correction as
             scripts/gen_fields_vectors.py: ussa1976 0.3.4 uses M(N2) for O at 86-100 km,
             which puts its density up to 6.7 % above the 1976 tables at 300-700 km;
             services/libs/astro/src/atmosphere/us76.rs documents the same reading), tabulated
             every 100 m from 150 to 1000 km and interpolated with a cubic spline in ln rho
             (spline error < 1e-9 relative at 100 m spacing); ussa1976's own integration
             grid is refined (see us76_document_density: its shipped grid is 6.4e-4 low at
             400 km);
  - drag:    a = -1/2 rho Cd A/m |v_rel| v_rel, v_rel = v - w x r with w = 7.292115146706979e-5
             rad/s about the ITRF z axis (co-rotating atmosphere), Cd = 2.2, A = 0.039 m^2,
             m = 4 kg (astro::forces DEFAULT_CD, DEFAULT_AREA_M2, DEFAULT_MASS_KG);
  - integration: scipy.integrate.solve_ivp DOP853, rtol 1e-13, atol 1e-7 m (and m/s).
No Sun, Moon, SRP, tides or relativity.

Cases: the SEAM geometry (sun-synchronous i = 97.79 deg, LTAN 21:00, at the ascending node,
2026-03-20T00:00:00Z, circular speed sqrt(GM/a) with EGM96's GM), at 400 km and 600 km above
the WGS-84 equatorial radius, each with and without drag, one day, output every hour.
The no-drag 600 km case is the same initial state as "egm96_18x18" of prop_seam_satkit.json,
which checks this propagator against satkit's own RKV9(8) (difference printed and stored).

Usage (offline, the same data setup as scripts/gen_propagation_vectors.py):
    SATKIT_OFFLINE=1 SATKIT_DATA=/tmp/satkit_data python3 scripts/gen_drag_propagation_vectors.py
Writes services/libs/astro/testdata/prop_drag_scipy.json (about 1 min).
"""
import inspect
import json
import math
import os
from importlib.metadata import version

import numpy as np
import satkit as sk
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

HERE = os.path.dirname(__file__)
OUT = os.path.join(HERE, "..", "services", "astro", "testdata", "prop_drag_scipy.json")
SATKIT_VECTORS = os.path.join(HERE, "..", "services", "astro", "testdata", "prop_seam_satkit.json")

EPOCH = (2026, 3, 20, 0, 0, 0)
INC_DEG = 97.79
LTAN_H = 21.0
GM = 3.986004415e14  # EGM96
R_EQ = 6378137.0
DURATION_S = 86400.0
OUTPUT_EVERY_S = 3600.0
CD = 2.2
AREA_M2 = 0.039
MASS_KG = 4.0
EARTH_RATE = 7.292115146706979e-5
RTOL = 1e-13
# Refinement of ussa1976's integration grid (see us76_document_density).
REFINE_LOW = 20
REFINE_HIGH = 170
ATOL = 1e-7


def us76_document_density():
    """ln rho(z) spline of ussa1976 with atomic oxygen's eq. 36 molar mass as in the document."""
    import ussa1976.core as core

    def oxygen_as_document(z_grid, g, t, dt_dz, d, k):
        m = core.compute_mean_molar_mass_high_altitude(z=z_grid)
        return core.thermal_diffusion_term("O", z_grid, g, t, dt_dz, m, d, k)

    core.thermal_diffusion_term_atomic_oxygen = oxygen_as_document
    # ussa1976 integrates the diffusion equations by trapezoids on 640 nodes from 86 to 150 km
    # and 100 geometrically spaced nodes from 150 to 1000 km (3 to 28 km apart), then
    # interpolates linearly in ln n: 6.4e-4 low at 400 km against a converged integration
    # (the 1976 table's 2.803e-12 kg/m^3 is met to 1e-4 by the converged one, 7.6e-4 by the
    # coarse one). The same code is run here on a grid 20x finer below 150 km and 170x finer
    # above (its source with only the two node counts changed): halving this refinement
    # changes rho by 8e-6 at 300-600 km, so (trapezoid, O(h^2)) its error is about 3e-6.
    src = inspect.getsource(core.compute_number_densities_high_altitude)
    refined = src.replace("num=640,", f"num={640 * REFINE_LOW},").replace("num=100,", f"num={100 * REFINE_HIGH},")
    assert refined.count(f"num={640 * REFINE_LOW},") == 1 and refined.count(f"num={100 * REFINE_HIGH},") == 1
    exec(refined, core.__dict__)
    z = np.arange(150e3, 1000e3 + 1.0, 100.0)
    rho = core.compute(z=z, variables=["rho"])["rho"].values
    return CubicSpline(z, np.log(rho))


def initial_state(t, alt_m):
    sun = np.asarray(sk.sun.pos_gcrf(t))
    raan = math.atan2(sun[1], sun[0]) + math.radians((LTAN_H - 12.0) * 15.0)
    a = R_EQ + alt_m
    v = math.sqrt(GM / a)
    inc = math.radians(INC_DEG)
    node = np.array([math.cos(raan), math.sin(raan), 0.0])
    along = np.array([-math.sin(raan) * math.cos(inc), math.cos(raan) * math.cos(inc), math.sin(inc)])
    return a * node, v * along


def propagate(t0, x0, ln_rho, drag):
    k_drag = 0.5 * CD * AREA_M2 / MASS_KG
    w_itrf = np.array([0.0, 0.0, EARTH_RATE])

    def rhs(t, x):
        m = sk.frametransform.qgcrf2itrf(t0 + sk.duration.from_seconds(t)).to_rotation_matrix()
        r, v = x[:3], x[3:]
        r_itrf = m @ r
        a = m.T @ np.asarray(sk.gravity(r_itrf, model=sk.gravmodel.egm96, degree=18, order=18))
        if drag:
            h = sk.itrfcoord(r_itrf).altitude
            rho = math.exp(float(ln_rho(h)))
            v_rel = v - np.cross(m.T @ w_itrf, r)
            a = a - k_drag * rho * np.linalg.norm(v_rel) * v_rel
        return np.concatenate([v, a])

    t_out = np.arange(OUTPUT_EVERY_S, DURATION_S + 1.0, OUTPUT_EVERY_S)
    sol = solve_ivp(rhs, (0.0, DURATION_S), x0, method="DOP853", rtol=RTOL, atol=ATOL, t_eval=t_out)
    assert sol.success, sol.message
    states = [
        {"t_s": float(t), "eci_m": list(map(float, sol.y[:3, i])), "eci_m_s": list(map(float, sol.y[3:, i]))}
        for i, t in enumerate(sol.t)
    ]
    return states, int(sol.nfev)


def main():
    sk.frametransform.disable_eop_time_warning()
    # The rotation matrix convention: r_itrf = M r_gcrf, the same as q * r.
    q = sk.frametransform.qgcrf2itrf(sk.time(*EPOCH))
    probe = np.array([1.0, 2.0, 3.0])
    assert np.allclose(q.to_rotation_matrix() @ probe, np.asarray(q * probe), atol=1e-12)
    ln_rho = us76_document_density()
    t0 = sk.time(*EPOCH)
    eop = sk.frametransform.earth_orientation_params(t0)
    arcsec = math.pi / (180.0 * 3600.0)
    cases = []
    for alt_km in (400.0, 600.0):
        r0, v0 = initial_state(t0, alt_km * 1e3)
        x0 = np.concatenate([r0, v0])
        for drag in (True, False):
            states, nfev = propagate(t0, x0, ln_rho, drag)
            name = f"egm96_18x18_{'drag' if drag else 'nodrag'}_{int(alt_km)}km"
            print(name, "evaluations", nfev)
            case = {
                "name": name,
                "alt_km": alt_km,
                "drag": {"cd": CD, "area_m2": AREA_M2, "mass_kg": MASS_KG, "atmosphere": "us76"} if drag else None,
                "initial": {"eci_m": list(map(float, r0)), "eci_m_s": list(map(float, v0))},
                "states": states,
            }
            cases.append(case)
    # Cross-check of this propagator against satkit's RKV9(8) on the gravity-only case.
    with open(SATKIT_VECTORS) as f:
        satkit_doc = json.load(f)
    satkit_case = next(c for c in satkit_doc["cases"] if c["name"] == "egm96_18x18")
    ours = next(c for c in cases if c["name"] == "egm96_18x18_nodrag_600km")
    assert np.allclose(ours["initial"]["eci_m"], satkit_doc["initial"]["eci_m"], rtol=0, atol=1e-6)
    check = max(
        float(np.linalg.norm(np.subtract(a["eci_m"], b["eci_m"])))
        for a, b in zip(ours["states"], satkit_case["states"])
    )
    print("no-drag 600 km vs satkit.propagate: max |dr| =", check, "m")
    doc = {
        "generator": "scripts/gen_drag_propagation_vectors.py",
        "packages": {
            "satkit": version("satkit"),
            "satkit-data": version("satkit-data"),
            "ussa1976": version("ussa1976"),
            "scipy": version("scipy"),
            "numpy": version("numpy"),
        },
        "integrator": {"method": "scipy DOP853", "rtol": RTOL, "atol": ATOL},
        "epoch_utc": "2026-03-20T00:00:00Z",
        "eop_at_epoch": {"ut1_utc_s": eop[0], "xp_rad": eop[1] * arcsec, "yp_rad": eop[2] * arcsec, "lod_s": eop[3]},
        "nodrag_600km_vs_satkit_propagate_max_dr_m": check,
        "frame": "GCRF",
        "cases": cases,
    }
    with open(OUT, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print("wrote", os.path.normpath(OUT))


if __name__ == "__main__":
    main()
