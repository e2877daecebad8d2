#!/usr/bin/env python3
"""Test vectors for the ukf engine (services/libs/ukf/tests/filterpy.rs) from filterpy and scipy.

Writes services/libs/ukf/testdata/filterpy_ukf.json:
  * two nonlinear filtering problems run with filterpy.kalman.UnscentedKalmanFilter:
      - "bearing_range": L = 3, M = 2, MerweScaledSigmaPoints with two (alpha, beta, kappa) sets;
      - "growth_model": L = 1, M = 1, SimplexSigmaPoints (the univariate nonstationary growth model
        of Kitagawa 1996 / Gordon et al. 1993).
    After every predict the script REDRAWS filterpy's sigma points from the predicted (x, P)
    (`ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)`) before update(): filterpy reuses the
    propagated points otherwise, which is not the thesis algorithm (docs/reference.md section 3 trap).
  * filterpy's SimplexSigmaPoints unit points (x = 0, P = I) for n = 1..6: filterpy follows
    Moireau and Chapelle, n + 1 points without a centre and all weights 1/(n + 1); this equals
    Julier's set with W0 = 0 (centre weight zero) only up to the sign of rows 2..n, so the UKF
    comparison with the simplex set is done for n = 1, where the two sets are identical.
  * scipy.stats.chi2.ppf for dof 1..12 at 0.95/0.99/0.999 and a few mean-NEES bands.

Run: python3 scripts/gen_ukf_vectors.py   (filterpy 2.0.0, scipy, numpy; no network)
"""
import json
import math
import os

import filterpy
import numpy as np
import scipy
from filterpy.kalman import MerweScaledSigmaPoints, SimplexSigmaPoints, UnscentedKalmanFilter
from scipy.stats import chi2

OUT = os.path.join(os.path.dirname(__file__), "..", "services", "ukf", "testdata", "filterpy_ukf.json")

# ---- problem 1: bearing/range tracking of a vehicle on a curved path ---------------------------
DT = 1.0
SPEED = 2.0


def f_bearing(x, dt):
    return np.array([
        x[0] + dt * SPEED * math.cos(x[2]),
        x[1] + dt * SPEED * math.sin(x[2]),
        x[2] + dt * 0.3 * math.sin(x[0] / 10.0),
    ])


def h_bearing(x):
    return np.array([math.hypot(x[0], x[1]), math.atan2(x[1], x[0])])


def run_bearing(alpha, beta, kappa, rng):
    q = np.diag([0.05, 0.05, 0.01]) ** 2 * 10
    r = np.diag([0.5 ** 2, 0.02 ** 2])
    truth = np.array([20.0, 5.0, 0.4])
    pts = MerweScaledSigmaPoints(3, alpha=alpha, beta=beta, kappa=kappa)
    ukf = UnscentedKalmanFilter(dim_x=3, dim_z=2, dt=DT, fx=f_bearing, hx=h_bearing, points=pts)
    ukf.x = np.array([21.0, 4.0, 0.3])
    ukf.P = np.diag([2.0, 2.0, 0.1])
    ukf.Q = q
    ukf.R = r
    steps = []
    for _ in range(15):
        truth = f_bearing(truth, DT) + rng.multivariate_normal(np.zeros(3), q)
        z = h_bearing(truth) + rng.multivariate_normal(np.zeros(2), r)
        ukf.predict()
        x_pred, p_pred = ukf.x.copy(), ukf.P.copy()
        ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        ukf.update(z)
        steps.append({"z": z.tolist(), "x_pred": x_pred.tolist(), "p_pred": p_pred.tolist(),
                      "x_upd": ukf.x.tolist(), "p_upd": ukf.P.tolist()})
    return {"alpha": alpha, "beta": beta, "kappa": kappa, "x0": [21.0, 4.0, 0.3],
            "p0": np.diag([2.0, 2.0, 0.1]).tolist(), "q": q.tolist(), "r": r.tolist(),
            "dt": DT, "speed": SPEED, "steps": steps}


# ---- problem 2: univariate nonstationary growth model, simplex points ---------------------------
def f_growth(x, dt, k):
    return np.array([0.5 * x[0] + 25.0 * x[0] / (1.0 + x[0] ** 2) + 8.0 * math.cos(1.2 * k)])


def h_growth(x):
    return np.array([x[0] ** 2 / 20.0])


def run_growth(rng):
    q, r = 1.0, 1.0
    ukf = UnscentedKalmanFilter(dim_x=1, dim_z=1, dt=1.0, fx=None, hx=h_growth,
                                points=SimplexSigmaPoints(1))
    ukf.x = np.array([0.5])
    ukf.P = np.array([[2.0]])
    ukf.Q = np.array([[q]])
    ukf.R = np.array([[r]])
    truth = np.array([0.3])
    steps = []
    for k in range(1, 21):
        truth = f_growth(truth, 1.0, k) + rng.normal(0.0, math.sqrt(q))
        z = h_growth(truth) + rng.normal(0.0, math.sqrt(r))
        ukf.predict(fx=lambda x, dt, k=k: f_growth(x, dt, k))
        x_pred, p_pred = ukf.x.copy(), ukf.P.copy()
        ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        ukf.update(z)
        steps.append({"k": k, "z": z.tolist(), "x_pred": x_pred.tolist(), "p_pred": p_pred.tolist(),
                      "x_upd": ukf.x.tolist(), "p_upd": ukf.P.tolist()})
    return {"x0": [0.5], "p0": [[2.0]], "q": [[q]], "r": [[r]], "steps": steps}


def main():
    rng = np.random.default_rng(20261213)
    simplex_units = {}
    for n in range(1, 7):
        pts = SimplexSigmaPoints(n)
        simplex_units[str(n)] = pts.sigma_points(np.zeros(n), np.eye(n)).T.tolist()  # n x (n+1)
    out = {
        "generator": "scripts/gen_ukf_vectors.py",
        "versions": {"filterpy": filterpy.__version__, "numpy": np.__version__, "scipy": scipy.__version__},
        "bearing_range": [run_bearing(1.0, 2.0, 0.0, rng), run_bearing(0.8, 2.0, 0.5, rng)],
        "growth_model": run_growth(rng),
        "filterpy_simplex_unit_points": simplex_units,
        "chi2_ppf": [{"dof": d, "p": p, "x": float(chi2.ppf(p, d))}
                     for d in range(1, 13) for p in (0.95, 0.99, 0.999)],
        "nees_band_95": [{"dim": n, "runs": runs, "low": float(chi2.ppf(0.025, n * runs) / runs),
                          "high": float(chi2.ppf(0.975, n * runs) / runs)}
                         for n, runs in [(3, 25), (3, 50), (6, 25), (6, 50), (9, 25), (9, 50), (6, 4000)]],
    }
    with open(OUT, "w") as fh:
        json.dump(out, fh, indent=1)
    print("wrote", os.path.normpath(OUT))


if __name__ == "__main__":
    main()
