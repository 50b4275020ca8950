"""Bearing estimators of the PCPA (numpy references of sw_arm/src/pcpa.c).

Channel n faces the sensor-frame azimuth n * 360/N; a beacon at bearing phi gives
Psi_n ~ S(phi - n*360/N) with S even, so the seed's eq 17 (S_1(phi) = e^{-j phi} S_1(0)) and
eq 21 hold exactly as written.

Least squares (seed section 2.3): calibration matrix R (N, M), column m measured at the
bearing phi_m = m * 360/M (eq 2). For a column r and the measurement Psi, the optimal scale is
lambda = r.Psi / Psi.Psi (eq 9) and the squared residual e = |r - lambda Psi|^2 =
|r|^2 - (r.Psi)^2 / Psi.Psi (eq 10). The grid minimum m0 (eq 11) is refined on the two segments
next to it, along which the interpolated column (eq 13) r(t) = R_j + t (R_{j+1} - R_j) makes
e(t) a quadratic c0 + c1 t + c2 t^2 in t in [0, 1]; its exact minimum gives the bearing
(j + t) * 360/M, i.e. the minimum of the residual of the linearly interpolated calibration
in the neighbourhood of the grid minimum.

Frequency domain (section 2.4): S_1 = sum_k Psi_k e^{-j 2 pi k / N} (eq 19-20), bearing
-angle(S_1) (eq 21) = atan2(sum Psi_k sin(2 pi k/N), sum Psi_k cos(2 pi k/N)).
Calibrated FD (FdCalibration, from the LS calibration R): the first harmonic of the weighted
amplitudes w_k = Psi_k |Psi_k| (squaring narrows the effective pattern, so the channels that
see little of the beacon, mostly noise, count little), then the angle corrected by a table
built from R: for every column R_j (bearing phi_j) the raw angle theta_j of R_j |R_j| and the
correction phi_j - theta_j, resampled on a uniform grid of theta.  The correction removes the
bias of the channel pattern's higher harmonics (k N +- 1 alias into the first) and of the
per-channel gain, width and mounting differences; the weighting brings the noise from 1.5x
to about 1.1x the Cramer-Rao bound (make bench-pcpa).

Bearings are returned in degrees in [-180, 180). Every estimator returns a dict with
"bearing_deg", "status" ("ok", "no_signal", "bad_input") and diagnostics.
"""

import math
from typing import Optional, Sequence

import numpy as np

from .array import wrap_deg

#: relative threshold under which a measurement or a first harmonic counts as no signal
NO_SIGNAL_REL = 1e-9


def _check_psi(psi, n: Optional[int] = None) -> Optional[str]:
    psi = np.asarray(psi, dtype=np.float64)
    if psi.ndim != 1 or psi.size < 3 or (n is not None and psi.size != n):
        return "bad_input"
    if not np.all(np.isfinite(psi)):
        return "bad_input"
    return None


def _fail(status):
    return {"bearing_deg": float("nan"), "status": status}


def _twiddles(n):
    k = np.arange(n)
    return np.cos(2 * np.pi * k / n), np.sin(2 * np.pi * k / n)


def _unit_scale(psi):
    """(psi * 2**-e, e) with e the exponent that puts max |psi| in [0.5, 1) (e = 0 for psi = 0).

    Both estimators are homogeneous in Psi, and a power-of-two scaling is exact: on the scaled
    measurement every product and sum is the unscaled one times a power of two, so a
    measurement in the normal range gives the same bits, and one whose values are subnormal
    or near overflow (where the sums would lose their digits or overflow) the bearing of the
    same shape at unit scale."""
    m = float(np.max(np.abs(psi))) if psi.size else 0.0
    e = math.frexp(m)[1]
    return np.ldexp(psi, -e), e


def _unit_scale_rows(psi):
    """_unit_scale of every row of psi (B, N): (scaled rows, exponents (B,))."""
    m = np.max(np.abs(psi), axis=-1) if psi.size else np.zeros(psi.shape[:-1])
    e = np.frexp(np.where(np.isfinite(m), m, 0.0))[1]
    return np.ldexp(psi, -e[..., None]), e


def _ldexp(x, e):
    """x * 2**e as C's ldexp: inf beyond the range (math.ldexp raises)."""
    with np.errstate(over="ignore"):
        return float(np.ldexp(x, e))


def _fd_raw(w, c, s):
    re = im = 0.0
    for i in range(w.size):          # sequential sums, in the C order
        re += w[i] * c[i]
        im += w[i] * s[i]
    return re, im


def bearing_fd(psi: Sequence[float], cal: Optional["FdCalibration"] = None) -> dict:
    """Frequency-domain bearing of one measurement Psi (N,) -> dict.

    cal None: the seed's FD on Psi; cal an FdCalibration (or an LsCalibration: its .fd): the
    calibrated FD (first harmonic
    of w = Psi |Psi|, angle corrected by cal's table).
    Keys: bearing_deg, status, s1_re = sum w_k cos(2 pi k/N), s1_im = sum w_k sin(2 pi k/N)
    (so S_1 = s1_re - j s1_im; w = Psi without cal), quality = |S_1| / sum |w| (0..1).
    status "no_signal" when sum |w| == 0 or |S_1| <= NO_SIGNAL_REL * sum |w|. Computed on Psi
    scaled by a power of two to unit scale (_unit_scale: exact).
    """
    cal = _fd_table(cal)
    st = _check_psi(psi, None if cal is None else cal.n)
    if st:
        return _fail(st)
    psi, e = _unit_scale(np.asarray(psi, dtype=np.float64))
    if cal is None:
        w = psi
        c, s = _twiddles(psi.size)
    else:
        w = psi * np.abs(psi)
        c, s = cal.cos, cal.sin
        e *= 2
    re, im = _fd_raw(w, c, s)
    tot = float(np.sum(np.abs(w)))
    mag = float(np.hypot(re, im))
    s1_re, s1_im = _ldexp(re, e), _ldexp(im, e)   # inf for a measurement near overflow
    if tot == 0.0 or mag <= NO_SIGNAL_REL * tot:
        return {**_fail("no_signal"), "s1_re": s1_re, "s1_im": s1_im, "quality": 0.0}
    b = float(np.rad2deg(np.arctan2(im, re)))
    if cal is not None:
        b = cal.correct(b)
    return {"bearing_deg": float(wrap_deg(b)), "status": "ok", "s1_re": s1_re, "s1_im": s1_im,
            "quality": mag / tot}


class FdCalibration:
    """Correction table of the calibrated FD from a calibration matrix R (N, M).

    theta_j = angle of the first harmonic of R_j |R_j| in [0, 360) (column j at the bearing
    phi_j = j 360/M); the pairs (theta_j, wrap(phi_j - theta_j)) must be circularly
    increasing in theta (ValueError otherwise: R does not look like one beacon going round);
    corr[i] is their circular linear interpolation at theta = i 360/M.  correct(theta) adds
    the linear interpolation of corr at theta.
    """

    def __init__(self, r):
        r = np.asarray(r, dtype=np.float64)
        if r.ndim != 2 or r.shape[0] < 3 or r.shape[1] < 3 or not np.all(np.isfinite(r)):
            raise ValueError("calibration matrix must be N x M (N, M >= 3), finite")
        self.n, self.m = r.shape
        self.cos, self.sin = _twiddles(self.n)
        m = self.m
        th = np.empty(m)
        for j in range(m):
            w = r[:, j] * np.abs(r[:, j])
            re, im = _fd_raw(w, self.cos, self.sin)
            if np.hypot(re, im) <= NO_SIGNAL_REL * np.sum(np.abs(w)) or not np.any(w):
                raise ValueError(f"calibration column {j} has no first harmonic")
            th[j] = np.mod(np.rad2deg(np.arctan2(im, re)), 360.0)
        cor = wrap_deg(np.arange(m) * 360.0 / m - th)
        j0 = int(np.argmin(th))
        order = (j0 + np.arange(m)) % m
        ths, cs = th[order], cor[order]
        if np.any(np.diff(ths) <= 0):
            raise ValueError("calibration: the FD angles of the columns are not increasing "
                             "with the bearing (not one beacon going round)")
        self.theta = th
        ext_t = np.concatenate([ths[-1:] - 360.0, ths, ths[:1] + 360.0])
        ext_c = np.concatenate([cs[-1:], cs, cs[:1]])
        corr = np.empty(m)
        for i in range(m):
            u = i * 360.0 / m
            k = int(np.searchsorted(ext_t, u, side="right")) - 1
            f = (u - ext_t[k]) / (ext_t[k + 1] - ext_t[k])
            corr[i] = ext_c[k] + f * (ext_c[k + 1] - ext_c[k])
        self.corr = corr

    def correct(self, theta_deg):
        """Corrected bearing(s) [deg, not wrapped] for raw angle(s) theta [deg]."""
        t = np.mod(np.asarray(theta_deg, dtype=np.float64), 360.0)
        x = t * (self.m / 360.0)
        i = np.minimum(np.floor(x).astype(np.int64), self.m - 1)
        f = x - i
        c0 = self.corr[i]
        c1 = self.corr[(i + 1) % self.m]
        out = t + (c0 + f * (c1 - c0))
        return float(out) if out.ndim == 0 else out


def _fd_table(cal):
    """FdCalibration of cal (an FdCalibration, an LsCalibration or None)."""
    if cal is None or isinstance(cal, FdCalibration):
        return cal
    if getattr(cal, "fd", None) is None:
        raise ValueError(f"no calibrated FD for this calibration: {getattr(cal, 'fd_error', '')}")
    return cal.fd


class LsCalibration:
    """Calibration matrix R (N, M) and its precomputed column products (reused per estimate).

    rr[m] = R_m.R_m, rb[m] = R_m.(R_{m+1} - R_m), bb[m] = |R_{m+1} - R_m|^2 (m + 1 mod M);
    fd: the FdCalibration of R (None when R has none, fd_error says why).
    """

    def __init__(self, r):
        r = np.asarray(r, dtype=np.float64)
        if r.ndim != 2 or r.shape[0] < 3 or r.shape[1] < 3:
            raise ValueError("calibration matrix must be N x M with N >= 3, M >= 3")
        if not np.all(np.isfinite(r)):
            raise ValueError("calibration matrix has non-finite entries")
        self.r = r
        self.n, self.m = r.shape
        nxt = np.roll(r, -1, axis=1)
        d = nxt - r
        self.rr = np.array([_dot(r[:, j], r[:, j]) for j in range(self.m)])
        self.rb = np.array([_dot(r[:, j], d[:, j]) for j in range(self.m)])
        self.bb = np.array([_dot(d[:, j], d[:, j]) for j in range(self.m)])
        if np.any(self.rr <= 0):
            raise ValueError("calibration matrix has an all-zero column")
        # the calibrated FD's table (None, with the reason, if R does not allow one)
        try:
            self.fd, self.fd_error = FdCalibration(r), None
        except ValueError as e:
            self.fd, self.fd_error = None, str(e)


def _dot(a, b) -> float:
    s = 0.0
    for x, y in zip(a, b):
        s += float(x) * float(y)
    return s


def bearing_ls(psi: Sequence[float], cal: LsCalibration) -> dict:
    """Least-squares bearing of Psi (N,) against the calibration -> dict.

    Keys: bearing_deg, status, m0 (grid index of eq 11), grid_deg (eq 12), lambda (eq 9 at
    the refined bearing), residual (e / |r|^2 at the refined bearing, 0 = perfect shape match).
    status "no_signal" when Psi.Psi == 0. Computed on Psi scaled by a power of two to unit
    scale (_unit_scale: exact).
    """
    st = _check_psi(psi, cal.n)
    if st:
        return _fail(st)
    psi, ex = _unit_scale(np.asarray(psi, dtype=np.float64))
    pp = _dot(psi, psi)
    if pp <= 0.0:
        return _fail("no_signal")
    m = cal.m
    d = np.array([_dot(cal.r[:, j], psi) for j in range(m)])
    e = cal.rr - d * d / pp
    m0 = int(np.argmin(e))
    best = (e[m0], m0, 0.0)
    for j in ((m0 - 1) % m, m0):
        jn = (j + 1) % m
        bp = d[jn] - d[j]
        c2 = cal.bb[j] - bp * bp / pp
        c1 = 2.0 * (cal.rb[j] - d[j] * bp / pp)
        c0 = e[j]
        if c2 > 0.0:
            t = min(max(-c1 / (2.0 * c2), 0.0), 1.0)
        else:
            t = 0.0 if c1 >= 0.0 else 1.0
        et = c0 + c1 * t + c2 * t * t
        if et < best[0]:
            best = (et, j, t)
    et, j, t = best
    jn = (j + 1) % m
    dt = d[j] + t * (d[jn] - d[j])
    rt2 = cal.rr[j] + 2.0 * t * cal.rb[j] + t * t * cal.bb[j]
    return {"bearing_deg": float(wrap_deg((j + t) * 360.0 / m)), "status": "ok", "m0": m0,
            "grid_deg": float(wrap_deg(m0 * 360.0 / m)), "lambda": _ldexp(dt / pp, -ex),
            "residual": float(et / rt2) if rt2 > 0 else float("nan")}


def ops_fd(n: int, calibrated: bool = False) -> int:
    """Arithmetic operations of bearing_fd (tables precomputed): 2N mul + 2N add, + atan2;
    calibrated: + N for the weights Psi |Psi| and ~8 for the table interpolation."""
    return 4 * n + 1 + ((n + 8) if calibrated else 0)


def ops_ls(n: int, m: int) -> int:
    """Operations of bearing_ls with the precomputed column products: Psi.Psi (2N), the M dot
    products (2NM), the M residuals (3M), the two-segment refinement (~2 x 20)."""
    return 2 * n + 2 * n * m + 3 * m + 40


def ops_ls_seed(n: int, m: int) -> int:
    """The seed's count for the brute-force LS (section 2.3 notice 2): 8NM."""
    return 8 * n * m


# --------------------------------------------------------------------------- calibration
def build_calibration(bearings_deg: Sequence[float], vectors, m: int,
                      max_gap_deg: float = 10.0) -> np.ndarray:
    """Calibration matrix R (N, M) from a rotation capture.

    bearings_deg (J,): sensor-frame bearing of the reference beacon for each capture (for a
    turntable angle theta and a beacon at world azimuth beta: beta - theta); vectors (J, N):
    the amplitudes. Captures at the same bearing (to 1e-6 deg) are averaged; column m is the
    linear interpolation (circular) at phi_m = m * 360/M between the two neighbouring capture
    bearings. R is scaled so that its largest entry is 1 (relative channel gains kept).
    Raises ValueError on bad input, fewer than 3 distinct bearings, or a circular gap between
    neighbouring capture bearings larger than max_gap_deg.
    """
    a = np.asarray(bearings_deg, dtype=np.float64)
    v = np.asarray(vectors, dtype=np.float64)
    if m < 3:
        raise ValueError("M must be >= 3")
    if a.ndim != 1 or v.ndim != 2 or v.shape[0] != a.size or v.shape[1] < 3:
        raise ValueError("need bearings (J,) and vectors (J, N) with N >= 3")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(v))):
        raise ValueError("capture has non-finite values")
    a = np.mod(a, 360.0)
    key = np.round(a * 1e6).astype(np.int64) % 360000000
    uniq, inv = np.unique(key, return_inverse=True)
    if uniq.size < 3:
        raise ValueError("need captures at >= 3 distinct bearings")
    ang = uniq / 1e6
    acc = np.zeros((uniq.size, v.shape[1]))
    cnt = np.zeros(uniq.size)
    for i, g in enumerate(inv):
        acc[g] += v[i]
        cnt[g] += 1
    mean = acc / cnt[:, None]
    gaps = np.diff(np.concatenate([ang, [ang[0] + 360.0]]))
    if gaps.max() > max_gap_deg:
        i = int(np.argmax(gaps))
        raise ValueError(f"capture gap of {gaps.max():.3f} deg after {ang[i]:.3f} deg "
                         f"exceeds max_gap_deg = {max_gap_deg:g}")
    ang_ext = np.concatenate([ang, [ang[0] + 360.0]])
    mean_ext = np.concatenate([mean, mean[:1]])
    r = np.empty((v.shape[1], m))
    for j in range(m):
        phi = j * 360.0 / m
        if phi < ang[0]:
            phi += 360.0
        i = int(np.searchsorted(ang_ext, phi, side="right")) - 1
        i = min(max(i, 0), ang.size - 1)
        w = (phi - ang_ext[i]) / (ang_ext[i + 1] - ang_ext[i])
        r[:, j] = mean_ext[i] + w * (mean_ext[i + 1] - mean_ext[i])
    mx = r.max()
    if not mx > 0:
        raise ValueError("capture has no positive amplitude")
    return r / mx


# --------------------------------------------------------------------------- batch forms
def bearing_fd_batch(psi, cal: Optional[FdCalibration] = None) -> np.ndarray:
    """Vectorised bearing_fd bearings for psi (B, N) -> (B,) [deg] (NaN where no signal)."""
    psi, _ = _unit_scale_rows(np.asarray(psi, dtype=np.float64))
    cal = _fd_table(cal)
    if cal is None:
        w = psi
        c, s = _twiddles(psi.shape[-1])
    else:
        w = psi * np.abs(psi)
        c, s = cal.cos, cal.sin
    re = w @ c
    im = w @ s
    tot = np.sum(np.abs(w), axis=-1)
    b = np.rad2deg(np.arctan2(im, re))
    if cal is not None:
        b = cal.correct(b)
    out = wrap_deg(b)
    bad = (tot == 0) | (np.hypot(re, im) <= NO_SIGNAL_REL * tot) | ~np.all(np.isfinite(psi), axis=-1)
    return np.where(bad, np.nan, out)


def bearing_ls_batch(psi, cal: LsCalibration) -> np.ndarray:
    """Vectorised bearing_ls bearings for psi (B, N) -> (B,) [deg] (NaN where no signal).

    Same algorithm as bearing_ls (agrees to rounding; tested to 1e-9 deg)."""
    psi, _ = _unit_scale_rows(np.asarray(psi, dtype=np.float64))
    m = cal.m
    pp = np.sum(psi * psi, axis=-1)
    d = psi @ cal.r                                   # (B, M)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = cal.rr[None, :] - d * d / pp[:, None]
        m0 = np.argmin(e, axis=1)
        rows = np.arange(psi.shape[0])
        best_e = e[rows, m0]
        best_pos = m0.astype(np.float64)
        for j in ((m0 - 1) % m, m0):
            jn = (j + 1) % m
            bp = d[rows, jn] - d[rows, j]
            c2 = cal.bb[j] - bp * bp / pp
            c1 = 2.0 * (cal.rb[j] - d[rows, j] * bp / pp)
            c0 = e[rows, j]
            t = np.where(c2 > 0, np.clip(-c1 / (2.0 * np.where(c2 > 0, c2, 1.0)), 0.0, 1.0),
                         np.where(c1 >= 0, 0.0, 1.0))
            et = c0 + c1 * t + c2 * t * t
            better = et < best_e
            best_e = np.where(better, et, best_e)
            best_pos = np.where(better, j + t, best_pos)
    out = wrap_deg(best_pos * 360.0 / m)
    bad = ~(pp > 0) | ~np.all(np.isfinite(psi), axis=-1)
    return np.where(bad, np.nan, out)
