"""Position and heading from bearings (angle difference of arrival, heading unknown).

Model: the sensor at (x, y) with heading psi measures the sensor-frame bearing
beta_k = wrap(atan2(y_k - y, x_k - x) - psi) of beacon k at the known (x_k, y_k) [m].

Solver (numpy reference of psdrx_pcpa_locate in sw_arm/src/pcpa.c):
1. checks: finite input, K >= 3, beacons not all collinear (status "collinear": the bearings
   then only fix the sensor off the beacon line, with no margin near it -- rejected);
2. linear initialisation: with c = cos psi, s = sin psi, P = y'c - x's, Q = -(x'c + y's) in
   coordinates relative to the beacon centroid and scaled by their RMS spread, each beacon gives
   c (x_k sb - y_k cb) + s (x_k cb + y_k sb) + P cb + Q sb = 0; (c, s, P, Q) is the eigenvector
   of the smallest eigenvalue of A^T A, the sign chosen so that the bearings point at the
   beacons;
3. Gauss-Newton on the wrapped angle residuals over (x, y, psi) (<= 50 steps, stop when the
   step is < 1e-12 of the spread);
4. geometry check: the Jacobian with the position columns scaled by the spread; condition
   number > COND_MAX -> "degenerate" (e.g. the sensor on the circle through three beacons,
   where every angle difference is constant along the circle).

locate_ransac: exhaustive consensus over all 3-beacon subsets (deterministic), inliers within
inlier_deg, most inliers then least squared residual, final refit on the inliers.
"""

from itertools import combinations
from typing import Optional, Sequence

import numpy as np

from .array import wrap_deg

COND_MAX = 1e6
COLLINEAR_REL = 1e-6
GN_MAX_ITER = 50
GN_TOL = 1e-12


def _fail(status, **kw):
    return {"x": float("nan"), "y": float("nan"), "heading_deg": float("nan"), "status": status, **kw}


def _residuals(bx, by, beta, x, y, psi):
    th = np.arctan2(by - y, bx - x)
    return np.mod(th - psi - beta + np.pi, 2 * np.pi) - np.pi


def locate(beacons_xy, bearings_deg: Sequence[float]) -> dict:
    """Least-squares position and heading from K >= 3 bearings.

    beacons_xy (K, 2) [m], bearings_deg (K,) sensor-frame bearings [deg].
    Returns dict: x, y [m], heading_deg in [-180, 180), status ("ok", "bad_input", "too_few",
    "collinear", "degenerate", "no_convergence"), rms_deg (RMS residual), residuals_deg (K,),
    cond (Jacobian condition number), iterations.
    """
    b = np.asarray(beacons_xy, dtype=np.float64)
    beta_d = np.asarray(bearings_deg, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 2 or beta_d.shape != (b.shape[0],):
        return _fail("bad_input")
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(beta_d))):
        return _fail("bad_input")
    k = b.shape[0]
    if k < 3:
        return _fail("too_few")
    # centre and scale
    cx, cy = float(np.mean(b[:, 0])), float(np.mean(b[:, 1]))
    u, v = b[:, 0] - cx, b[:, 1] - cy
    sxx, syy, sxy = float(u @ u), float(v @ v), float(u @ v)
    scale = np.sqrt((sxx + syy) / k)
    tr, det = sxx + syy, sxx * syy - sxy * sxy
    lmin = tr / 2 - np.sqrt(max(tr * tr / 4 - det, 0.0))
    lmax = tr - lmin
    if scale <= 0 or lmin <= (COLLINEAR_REL ** 2) * lmax:
        return _fail("collinear")
    u, v = u / scale, v / scale
    beta = np.deg2rad(beta_d)
    cb, sb = np.cos(beta), np.sin(beta)
    a = np.column_stack([u * sb - v * cb, u * cb + v * sb, cb, sb])
    w, vec = np.linalg.eigh(a.T @ a)
    c, s, p, q = vec[:, 0]
    nrm = np.hypot(c, s)
    if nrm < 1e-12:
        return _fail("degenerate", cond=float("inf"))
    c, s, p, q = c / nrm, s / nrm, p / nrm, q / nrm
    x, y = -s * p - c * q, c * p - s * q
    psi = np.arctan2(s, c)
    if np.sum(np.cos(_residuals(u, v, beta, x, y, psi))) < 0:
        psi += np.pi
    # Gauss-Newton
    it = 0
    converged = False
    for it in range(1, GN_MAX_ITER + 1):
        dx, dy = u - x, v - y
        d2 = dx * dx + dy * dy
        if np.any(d2 < 1e-24):
            return _fail("degenerate", cond=float("inf"))
        r = _residuals(u, v, beta, x, y, psi)
        j = np.column_stack([dy / d2, -dx / d2, -np.ones(k)])
        jtj, jtr = j.T @ j, j.T @ r
        try:
            step = np.linalg.solve(jtj, -jtr)
        except np.linalg.LinAlgError:
            return _fail("degenerate", cond=float("inf"))
        x, y, psi = x + step[0], y + step[1], psi + step[2]
        if np.max(np.abs(step)) < GN_TOL:
            converged = True
            break
    dx, dy = u - x, v - y
    d2 = dx * dx + dy * dy
    j = np.column_stack([dy / d2, -dx / d2, -np.ones(k)])
    ev = np.linalg.eigvalsh(j.T @ j)
    cond = float(np.sqrt(ev[-1] / ev[0])) if ev[0] > 0 else float("inf")
    r = _residuals(u, v, beta, x, y, psi)
    out = {"x": float(x * scale + cx), "y": float(y * scale + cy),
           "heading_deg": float(wrap_deg(np.rad2deg(psi))), "status": "ok",
           "rms_deg": float(np.rad2deg(np.sqrt(np.mean(r * r)))),
           "residuals_deg": np.rad2deg(r), "cond": cond, "iterations": it}
    if cond > COND_MAX:
        out["status"] = "degenerate"
    elif not converged:
        out["status"] = "no_convergence"
    return out


def locate_ransac(beacons_xy, bearings_deg: Sequence[float], inlier_deg: float = 3.0) -> dict:
    """Outlier-robust locate: exhaustive consensus over all 3-subsets, then refit.

    Returns the locate() dict of the refit plus "inliers" (K,) bool. With K == 3 it is plain
    locate (no redundancy). status "no_consensus" when no subset has >= 3 inliers.
    """
    b = np.asarray(beacons_xy, dtype=np.float64)
    beta_d = np.asarray(bearings_deg, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 2 or beta_d.shape != (b.shape[0],) or not inlier_deg > 0:
        return _fail("bad_input")
    k = b.shape[0]
    if k <= 3:
        out = locate(b, beta_d)
        out["inliers"] = np.ones(k, dtype=bool) if out["status"] == "ok" else np.zeros(k, dtype=bool)
        return out
    best = None
    for tri in combinations(range(k), 3):
        idx = list(tri)
        sol = locate(b[idx], beta_d[idx])
        if sol["status"] != "ok":
            continue
        r = wrap_deg(np.rad2deg(np.arctan2(b[:, 1] - sol["y"], b[:, 0] - sol["x"]))
                     - sol["heading_deg"] - beta_d)
        inl = np.abs(r) < inlier_deg
        score = (int(inl.sum()), -float(np.sum(r[inl] ** 2)))
        if best is None or score > best[0]:
            best = (score, inl)
    if best is None or best[0][0] < 3:
        out = locate(b, beta_d) if best is None else _fail("no_consensus")
        if best is None and out["status"] == "ok":
            out["status"] = "no_consensus"
        out["inliers"] = np.zeros(k, dtype=bool)
        return out
    inl = best[1]
    out = locate(b[inl], beta_d[inl])
    out["inliers"] = inl
    return out
