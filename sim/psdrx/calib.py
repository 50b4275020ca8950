"""Calibration: electrical (gains, offsets, noise floor) and the plane of motion (eq 6-12).

Electrical model: a raw per-channel value v_raw = v_true / gain_c + offset_c, i.e. gain_c is
the per-channel correction factor, and ``electrical`` returns gain * (v_raw - offset): the same
convention as the application's CONFIG.json (``electrical.gain``, docs/app.md), so
the numbers carry over unchanged.  For tone amplitudes (band-pass output) the ADC offset does
not pass the filter; use offset = 0 there (the default in reference.solve).

Plane calibration (seed section 3.1): a template of >= 5 IREDs (4 is the mathematical minimum)
at known planar coordinates (Xt, Yt) [mm]; their measured impact points (x, y) [mm] are
undistorted, a normalised DLT homography H (template -> ideal sensor point, eq 6) is solved by
SVD, then with the intrinsic matrix A: r1 = lam A^-1 h1, r2 = lam A^-1 h2, r3 = r1 x r2,
t = lam A^-1 h3 (eq 7-10, lam = 1/|A^-1 h1|), R re-orthonormalised by SVD, the template points
mapped to the receiver frame (eq 11) and the plane fitted by SVD (eq 12).
"""

import math

import numpy as np

from .geometry import Lens, Plane, aoa, intersect_plane, undistort


def _vec4(a, name):
    a = np.asarray(a, dtype=float)
    a = np.broadcast_to(a, (4,)) if a.ndim == 0 else a
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 4 finite values (order X1, X2, Y1, Y2), got {a}")
    return a


def electrical(v_raw, gain, offset):
    """Electrically calibrated values gain * (v_raw - offset) (docs/app.md).

    v_raw (..., 4) raw values; gain (4,) or scalar, dimensionless correction factors; offset
    (4,) or scalar, same unit as v_raw.  Raises ValueError for non-finite input or a
    non-positive gain."""
    v = np.asarray(v_raw, dtype=float)
    if v.ndim < 1 or v.shape[-1] != 4:
        raise ValueError(f"electrical: expected shape (..., 4), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("electrical: non-finite input (NaN or inf)")
    g = _vec4(gain, "gain")
    if np.any(g <= 0):
        raise ValueError(f"electrical: gains must be positive, got {g}")
    o = _vec4(offset, "offset")
    return g * (v - o)


def remove_noise_floor(ms, floor):
    """Mean squares with the in-band noise floor removed: max(ms - floor, 0).

    ms (..., 4) mean squares [LSB^2] (signal + in-band noise), floor broadcastable to ms
    [LSB^2], the in-band noise power estimated in a quiet reference band.  Clamped at 0:
    a channel whose excess over the floor is negative carries no detectable signal."""
    ms = np.asarray(ms, dtype=float)
    floor = np.asarray(floor, dtype=float)
    if not (np.all(np.isfinite(ms)) and np.all(np.isfinite(floor))):
        raise ValueError("remove_noise_floor: non-finite input")
    return np.maximum(ms - floor, 0.0)


def decimated_noise_psd(f_hz, fs_hz, decim, order=1):
    """Relative power spectral density of white ADC noise after a decimator, at f_hz of the
    decimated rate fs_hz / decim: the power response |H|^2 of the order-`order` boxcar (CIC)
    summed over the decim aliases f + k fs_hz / decim, k = 0 .. decim - 1 (one period of the
    input spectrum), H normalised to 1 at DC.  A white input of unit PSD gives 1 at every f
    without decimator droop.  f_hz array-like [Hz] -> array of the same shape."""
    f = np.asarray(f_hz, dtype=float)
    psd = np.zeros_like(f)
    for k in range(decim):
        x = np.pi * (f + k * fs_hz / decim) / fs_hz
        s = np.sin(x)
        tiny = np.abs(s) < 1e-12
        h = np.where(tiny, 1.0, np.sin(decim * x) / (decim * np.where(tiny, 1.0, s)))
        psd += np.abs(h) ** (2 * order)
    return psd


def band_noise_ratios(responses, f_hz, psd):
    """Noise power of each band relative to the last (the noise-reference band) for a noise
    of spectral density psd on the frequency grid f_hz (uniform over [0, fs_dec/2)):
    sum(psd |H_b|^2) / sum(psd |H_ref|^2).  responses (n_bands + 1, n_f) complex or magnitude
    responses on f_hz, the reference band last.  Returns (n_bands,)."""
    r = np.abs(np.asarray(responses)) ** 2 * np.asarray(psd)[None, :]
    p = r.sum(axis=1)
    if not (p[-1] > 0):
        raise ValueError("band_noise_ratios: the reference band passes no noise")
    return p[:-1] / p[-1]


def tone_unmix(leak, noise_k, use_noise=True):
    """The matrix U that turns one channel's measured band sums of squares into the tone
    bands' own powers and the noise floor: [S_0 .. S_{B-1}, n] = U . [SS_0 .. SS_{B-1}, SS_ref]
    (use_noise) or [S_0 .. S_{B-1}] = U . [SS_0 .. SS_{B-1}] (no noise-reference band).

    The model it inverts: SS_b = sum_j leak[b][j] S_j + noise_k[b] n for a tone band b,
    SS_ref = sum_j leak[B][j] S_j + n for the reference band; leak (B + 1 rows, B columns;
    None: no leakage, the identity and a zero last row) is psdrx.design.tone_leak,
    noise_k (B,) psdrx.design.noise_k.  Gauss-Jordan without pivoting in plain double
    arithmetic, operation for operation as sw_arm/src/run.c does it (tone_unmix), so that
    both give the same bits.  Raises ValueError when a pivot falls below 0.5 (a leakage
    matrix that is not a small perturbation of the identity).  Returns a list of rows."""
    k = [float(x) for x in noise_k]
    nb = len(k)
    if leak is None:
        leak = [[1.0 if i == j else 0.0 for j in range(nb)] for i in range(nb + 1)]
    L = [[float(x) for x in row] for row in leak]
    if len(L) != nb + 1 or any(len(row) != nb for row in L):
        raise ValueError(f"tone_unmix: leak must be {nb + 1} rows of {nb}, one per band and "
                         "the noise band")
    n = nb + 1 if use_noise else nb
    A = []
    for i in range(n):
        row = [L[i][j] for j in range(nb)]
        if use_noise:
            row.append(k[i] if i < nb else 1.0)
        A.append(row + [1.0 if j == i else 0.0 for j in range(n)])
    for col in range(n):
        piv = A[col][col]
        if not (abs(piv) >= 0.5):
            raise ValueError("tone_unmix: the band leakage is not a small perturbation of the "
                             f"identity (pivot {piv!r} at band {col})")
        for j in range(2 * n):
            A[col][j] = A[col][j] / piv
        for i in range(n):
            f = A[i][col]
            if i != col and f != 0.0:
                for j in range(2 * n):
                    A[i][j] = A[i][j] - f * A[col][j]
    return [row[n:] for row in A]


GOLD_MAX_GAP = 2.5        # periods back the previous period of an agent is still used


def gold_dt(sum_i, sum_q, half_i, half_q, lag, n_chips, t_half):
    """The centroid of a Gold period's chip weights minus the period's centre [s], from the
    slot's SUM_I, SUM_Q (the channel sum over the period), HALF_I, HALF_Q (over its first
    M = (N + 1) // 2 chips) words, its PEAK_LAG (the windows' parity phi), the code length N
    and the half-chip duration t_half [s]: the halves' weights per chip |HALF| / M and
    |SUM - HALF| / (N - M) define a weight a + b t linear in time; with the windows centred
    on half chips t_m = 2m + phi - N from the period's centre, dt = t_half
    sum_m t_m (a + b t_m) / sum_m (a + b t_m), clamped to half a period, 0 when the weights
    vanish.  The operations of sw_arm/src/motion.c (psdrx_gold_dt) in the same order: the
    same bits."""
    n_chips = int(n_chips)
    m = (n_chips + 1) // 2
    if n_chips < 3:
        return 0.0
    h_i, h_q = float(half_i), float(half_q)
    r_i, r_q = float(int(sum_i) - int(half_i)), float(int(sum_q) - int(half_q))
    w1 = math.sqrt(h_i * h_i + h_q * h_q) / float(m)
    w2 = math.sqrt(r_i * r_i + r_q * r_q) / float(n_chips - m)
    n, phi = float(n_chips), float(int(lag) & 1)
    c1, c2 = float(m) - 1.0 + phi - n, float(m) - 1.0 + phi
    b = (w2 - w1) / (c2 - c1)
    a = w1 - b * c1
    cc = phi - n
    s1 = n * (phi - 1.0)
    s2 = (4.0 * (n - 1.0) * n * (2.0 * n - 1.0) / 6.0 + 4.0 * cc * n * (n - 1.0) / 2.0 +
          n * cc * cc)
    den = a * n + b * s1
    if not den > 0.0:
        return 0.0
    dt = (a * s1 + b * s2) / den * t_half
    lim = n * t_half
    return min(max(dt, -lim), lim)


GOLD_MAX_DV = 0.25        # the last three intervals' velocities agree to this fraction


GRID_ALPHA = 0.4          # the grid tracker's phase gain (alpha-beta filter)
GRID_BETA = 0.1           # and its drift gain


def grid_offset(early, late):
    """The tracking loop's discriminator from the channel-sum powers at the lags either side
    of the peak (grid_neighbours): D = (sqrt(late) - sqrt(early)) / (sqrt(late) +
    sqrt(early)) in half chips, 0 when the chip edges lie on the half-chip grid (for any
    carrier phase), of the sign of the edges' offset after the grid; 0.0 when both are 0.  The operations of psdrx_grid_offset (sw_arm/src/motion.c)."""
    a, b = math.sqrt(float(early)), math.sqrt(float(late))
    s = a + b
    return (b - a) / s if s > 0.0 else 0.0


def grid_neighbours(even, odd, lag, n_chips):
    """(early, late): the TRACK_EVEN / TRACK_ODD words (slot 0's powers at the peak's
    neighbours by the parity of their chip lag) as the powers at PEAK_LAG - 1 and + 1, or
    None where the two share a parity (PEAK_LAG 0 and 2N - 1) or the lag is out of range.
    The operations of psdrx_grid_neighbours (sw_arm/src/motion.c)."""
    n = int(n_chips)
    lag = int(lag)
    if n < 3 or lag >= 2 * n:
        return None
    l1 = lag >> 1
    if lag & 1:
        le, ll = l1, (0 if l1 == n - 1 else l1 + 1)
    else:
        le, ll = (n - 1 if l1 == 0 else l1 - 1), l1
    if (le & 1) == (ll & 1):
        return None
    return (int(odd), int(even)) if le & 1 else (int(even), int(odd))


def _wrap(x, m):
    """x modulo m into [-m/2, m/2)."""
    return x - m * math.floor(x / m + 0.5)


class GridTracker:
    """The delay-locked loop of `psdrx run` on the agent of Gold slot 0 (sw_arm/src/motion.c,
    psdrx_grid_*): the code phase in ADC samples, psi = slipped + (PEAK_LAG + D) SPH modulo
    the period 2 N SPH (slipped: the samples the grid dropped before the period; D:
    grid_offset), follows an alpha-beta filter (GRID_ALPHA, GRID_BETA: the phase and its
    drift per period, the emitter's clock offset); each detected period's update returns the
    GOLD_GRID target for two periods on, the filtered phase modulo SPH (the path drops
    (target - grid) mod SPH samples at the end of the period after the one read), None while
    nothing is known (an undetected period restarts the phase, the drift is kept; a period
    whose neighbours grid_neighbours cannot tell apart changes nothing).  The whole
    code phase, not its part modulo SPH, keeps a drift of more than SPH / 4 per period from
    aliasing."""

    def __init__(self, sph):
        self.sph = int(sph)
        self.psi = None       # filtered phase [samples], modulo the period
        self.drift = None     # per period [samples]
        self.seq = None

    def update(self, seq, slipped, lag, n_chips, even, odd, detect):
        sph = float(self.sph)
        if not detect:
            self.psi = None
            return None
        el = grid_neighbours(even, odd, lag, n_chips)
        if el is None:
            return None
        early, late = el
        per = 2.0 * float(n_chips) * sph
        psi = float(slipped) + (float(lag) + grid_offset(early, late)) * sph
        if self.psi is None or self.seq is None or seq <= self.seq:
            self.psi = psi
        else:
            k = float(seq - self.seq)
            d = self.drift if self.drift is not None else 0.0
            pred = self.psi + k * d
            eps = _wrap(psi - pred, per)
            if self.drift is None:
                self.drift = eps / k
                self.psi = psi
            else:
                self.psi = pred + GRID_ALPHA * eps
                self.drift = d + GRID_BETA * eps / k
        self.seq = seq
        self.psi = self.psi - per * math.floor(self.psi / per)
        ahead = self.psi + 2.0 * (self.drift if self.drift is not None else 0.0)
        return int(math.floor(ahead - sph * math.floor(ahead / sph) + 0.5)) % self.sph

    def model_tracker(self):
        """A callable for psdrx.hw.gold.run(tracker=...): the slot-0 words of a period in,
        the target out."""
        from .gold_codes import length
        from .hw import gold as hw_gold
        s0 = hw_gold.TRACK_SLOT

        def f(res):
            sl = res.slots[s0]
            sh = hw_gold.TRACK_SHIFT
            return self.update(res.seq + 1, res.slipped, sl.lag, length(res.n),
                               sl.nb_even >> sh, sl.nb_odd >> sh, sl.detect)
        return f


class GoldMotion:
    """The application's correction of moving Gold agents (sw_arm/src/motion.c): a period's
    position is the agent's position averaged with the period's chip weights, i.e. at their
    centroid dt (gold_dt) after the period's centre; correct() moves it back by dt along the
    velocity over the last interval, from the agent's previous ok period, when the agent's
    three previous ok periods are each at most GOLD_MAX_GAP periods before the next and the
    velocities of the two intervals before differ from it, and from each other, by at most
    GOLD_MAX_DV of its size (smooth motion), so that it stands for the period's centre, the
    uniform mean over the period."""

    def __init__(self):
        self.prev = {}

    def correct(self, agent, t_end, period_s, dt, ok, pos):
        """pos: dict of the position's fields (x, y, z, theta_x, theta_y, impact [2], meas
        [2]; x, y, z at least, for the velocity test) or None.  Returns
        (corrected dict, True) or (pos, False)."""
        tc = t_end + dt
        if not ok or pos is None or not np.isfinite(tc):
            self.prev.pop(agent, None)
            return pos, False
        hist = self.prev.get(agent, [])
        self.prev[agent] = [(tc, pos)] + hist[:2]
        if len(hist) < 3:
            return pos, False
        ts = [tc] + [h[0] for h in hist]
        g = [ts[i] - ts[i + 1] for i in range(3)]
        lim = GOLD_MAX_GAP * period_s
        if not all(gi > 0.0 and gi <= lim for gi in g):
            return pos, False

        q = [[r["x"], r["y"], r["z"]] for r in [pos] + [h[1] for h in hist]]
        v = [[(q[i][j] - q[i + 1][j]) / g[i] for j in range(3)] for i in range(3)]
        b2 = d1 = d2 = 0.0
        for j in range(3):
            b2 = b2 + v[0][j] * v[0][j]
            d1 = d1 + (v[0][j] - v[1][j]) * (v[0][j] - v[1][j])
            d2 = d2 + (v[1][j] - v[2][j]) * (v[1][j] - v[2][j])
        lim2 = GOLD_MAX_DV * GOLD_MAX_DV * b2
        if not (d1 <= lim2 and d2 <= lim2):
            return pos, False
        gap, p0 = g[0], hist[0][1]
        k = dt / gap
        out = {}
        for key, x in pos.items():
            y = p0[key]
            if isinstance(x, (list, tuple)):
                out[key] = [xi - k * (xi - yi) for xi, yi in zip(x, y)]
            else:
                out[key] = x - k * (x - y)
        return out, True


def unmix_tone(U, ss):
    """Apply tone_unmix's U to the sums of squares ss (n,) of one channel (bands in order,
    the reference band last when U has B + 1 rows): list of n values, each
    sum_j U[i][j] ss[j] accumulated in j order from 0.0, terms with U[i][j] == 0 skipped
    (the application's order, so the bits agree)."""
    out = []
    for row in U:
        acc = 0.0
        for u, x in zip(row, ss):
            if u != 0.0:
                acc = acc + u * float(x)
        out.append(acc)
    return out


def electrical_from_captures(dark, flat):
    """Electrical calibration from two ADC captures (n, 4).

    dark: no light on the PSD -> offset = per-channel mean [LSB], noise_var = per-channel
    variance [LSB^2].  flat: a modulated source centred on the PSD (equal photocurrent on the
    four electrodes) -> F_c = AC rms of (flat - dark mean) with the dark variance removed,
    gain_c = mean(F) / F_c (the correction factor of ``electrical``: equal calibrated values
    on the four channels; the reciprocals 1/gain_c average 1, as the application's
    calibrate-electrical --mode adc).  Returns dict(gain=(4,), offset=(4,) [LSB],
    noise_var=(4,) [LSB^2])."""
    dark = np.asarray(dark, dtype=float)
    flat = np.asarray(flat, dtype=float)
    for name, a in (("dark", dark), ("flat", flat)):
        if a.ndim != 2 or a.shape[1] != 4 or a.shape[0] < 2:
            raise ValueError(f"electrical_from_captures: {name} must be (n >= 2, 4), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"electrical_from_captures: {name} has non-finite samples")
    offset = dark.mean(axis=0)
    noise_var = dark.var(axis=0)
    ac = flat.var(axis=0) - noise_var
    if np.any(ac <= 0):
        raise ValueError("electrical_from_captures: no signal above the dark noise in the flat "
                         f"capture on channel(s) {np.flatnonzero(ac <= 0).tolist()}")
    rms = np.sqrt(ac)
    return dict(gain=rms.mean() / rms, offset=offset, noise_var=noise_var)


def _normaliser(p):
    """Hartley normalisation T (3x3) so that T p has centroid 0 and mean distance sqrt(2)."""
    c = p.mean(axis=0)
    d = np.mean(np.linalg.norm(p - c, axis=1))
    s = np.sqrt(2) / d
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])


def homography(src_xy, dst_xy):
    """Normalised DLT homography H (3x3, H[2,2] = 1) with dst ~ H src (eq 6, SVD)."""
    src = np.asarray(src_xy, dtype=float)
    dst = np.asarray(dst_xy, dtype=float)
    Ts = _normaliser(src)
    Td = _normaliser(dst)
    sh = (Ts @ np.c_[src, np.ones(len(src))].T).T
    dh = (Td @ np.c_[dst, np.ones(len(dst))].T).T
    n = len(src)
    M = np.zeros((2 * n, 9))
    X, Y = sh[:, 0], sh[:, 1]
    x, y = dh[:, 0], dh[:, 1]
    M[0::2, 0], M[0::2, 1], M[0::2, 2] = X, Y, 1
    M[0::2, 6], M[0::2, 7], M[0::2, 8] = -x * X, -x * Y, -x
    M[1::2, 3], M[1::2, 4], M[1::2, 5] = X, Y, 1
    M[1::2, 6], M[1::2, 7], M[1::2, 8] = -y * X, -y * Y, -y
    _, _, vt = np.linalg.svd(M)
    Hn = vt[-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[2, 2]


def calibrate_plane(template_xy_mm, impact_xy_mm, lens, refine=True, sigma_mm=None):
    """Plane of motion from a planar template.

    template_xy_mm (n, 2): known template coordinates [mm]; impact_xy_mm (n, 2): their
    measured (distorted) impact points [mm]; lens: Lens.  n >= 4 (the seed uses >= 5).
    Returns dict(plane=(A, B, C, D) normalised, R (3, 3) template -> receiver rotation,
    t (3,) template origin in the receiver frame [mm], H (3, 3) homography template ->
    undistorted sensor point [mm], points_mm (n, 3) template points in the receiver frame,
    rms_residual_mm: RMS in-plane distance between the known template points and the
    measured rays intersected with the fitted plane [mm], rms_reproj_mm: RMS sensor
    reprojection residual [mm], R_closed_form, t_closed_form: eq 7-10 before the refinement;
    with refine: sigma_centre_mm, sigma_edge_mm, the standard deviation (3-D RMS) of a
    position on the plane due to the plane's uncertainty, at the template centre and at its
    farthest point, and sigma_spot_mm, the spot noise used for it).
    refine: Levenberg-Marquardt refinement of R, t over the sensor reprojection error after
    the closed form (eq 6-10); the plane (eq 11-12) then from the refined pose.  sigma_mm:
    the spot noise [mm] per coordinate if known (the uncertainty uses the larger of it and the
    residual RMS).
    Raises ValueError for fewer than 4 points, collinear template points, shape mismatch or
    non-finite input."""
    T = np.asarray(template_xy_mm, dtype=float)
    I = np.asarray(impact_xy_mm, dtype=float)
    if T.ndim != 2 or T.shape[1] != 2 or I.shape != T.shape:
        raise ValueError(f"calibrate_plane: template and impacts must both be (n, 2), got "
                         f"{T.shape} and {I.shape}")
    if len(T) < 4:
        raise ValueError(f"calibrate_plane: need at least 4 template points (5 recommended), "
                         f"got {len(T)}")
    if not (np.all(np.isfinite(T)) and np.all(np.isfinite(I))):
        raise ValueError("calibrate_plane: non-finite template or impact point")
    sv = np.linalg.svd(T - T.mean(axis=0), compute_uv=False)
    if sv[0] == 0 or sv[1] <= 1e-9 * sv[0]:
        raise ValueError("calibrate_plane: template points are collinear (or coincident)")
    svi = np.linalg.svd(I - I.mean(axis=0), compute_uv=False)
    if svi[0] == 0 or svi[1] <= 1e-9 * svi[0]:
        raise ValueError("calibrate_plane: impact points are collinear (template seen edge-on)")
    xu, yu = undistort(I[:, 0], I[:, 1], lens)
    U = np.c_[xu, yu]
    H = homography(T, U)
    Ainv = np.linalg.inv(lens.K)
    B = Ainv @ H
    lam = 1.0 / np.linalg.norm(B[:, 0])
    if (lam * B[:, 2])[2] < 0:           # template must be in front of the receiver
        lam = -lam
    r1 = lam * B[:, 0]
    r2 = lam * B[:, 1]
    r3 = np.cross(r1, r2)
    t = lam * B[:, 2]
    u, _, vt = np.linalg.svd(np.c_[r1, r2, r3])
    R = u @ vt
    if np.linalg.det(R) < 0:
        R = u @ np.diag([1, 1, -1]) @ vt
    R_cf, t_cf = R.copy(), t.copy()
    if refine:
        R, t, cov = _refine_pose(T, U, lens, R, t)
    P = (np.c_[R[:, 0], R[:, 1], t] @ np.c_[T, np.ones(len(T))].T).T
    M = np.c_[P, np.ones(len(P))]
    _, _, vt = np.linalg.svd(M)
    plane = Plane(*vt[-1])
    # Residuals: measured rays on the fitted plane, back into template coordinates.
    tx, ty = aoa(xu, yu, lens)
    Q = intersect_plane(tx, ty, plane)
    Tq = (R.T @ (Q - t).T).T[:, :2]
    rms_res = float(np.sqrt(np.mean(np.sum((Tq - T) ** 2, axis=1))))
    Ph = (lens.K @ P.T).T
    rep = Ph[:, :2] / Ph[:, 2:3]
    rms_rep = float(np.sqrt(np.mean(np.sum((rep - U) ** 2, axis=1))))
    out = dict(plane=plane.as_tuple(), R=R, t=t, H=H, points_mm=P,
               rms_residual_mm=rms_res, rms_reproj_mm=rms_rep, R_closed_form=R_cf,
               t_closed_form=t_cf)
    if refine:
        out.update(_plane_sigma(T, R, t, cov, lens, sigma_mm))
    return out


def _pose_res(q, T, U, lens):
    """Sensor residuals (2n,) [mm] of pose q = (Rodrigues vector, t) against the undistorted
    impacts U (n, 2)."""
    R = rodrigues(q[:3])
    P = T[:, :1] * R[:, 0] + T[:, 1:2] * R[:, 1] + q[3:]
    return np.c_[lens.cx_mm + lens.fx * P[:, 0] / P[:, 2] - U[:, 0],
                 lens.cy_mm + lens.fy * P[:, 1] / P[:, 2] - U[:, 1]].ravel()


def _pose_jac(q, T, U, lens):
    J = np.empty((2 * len(T), 6))
    for j in range(6):
        h = 1e-4 * (1.0 + abs(q[j]))
        qp = q.copy()
        qm = q.copy()
        qp[j] += h
        qm[j] -= h
        J[:, j] = (_pose_res(qp, T, U, lens) - _pose_res(qm, T, U, lens)) / (2 * h)
    return J


POLISH_TOL = 1e-9   # relative cost rise a Gauss-Newton polish step may make (rounding)


def levenberg_marquardt(res, jac, x, max_iter, polish=3):
    """Least squares min |res(x)|^2 from x: Levenberg-Marquardt with the damping lam diag(J^T J)
    (lam from 1e-3, /10 after an accepted step, x10 after a rejected one, stop when no step
    below lam = 1e16 lowers the cost or the step is negligible), then `polish` Gauss-Newton
    steps to the stationary point J^T r = 0 (the cost comparison resolves the optimum only to
    ~sqrt(eps) of its width; these reach the same point as the C application to ~1e-12), each
    kept only if it raises the cost by no more than rounding (POLISH_TOL).
    res(x) -> residual vector, jac(x) -> its Jacobian.  Returns (x, r, r @ r, iterations)."""
    r = res(x)
    cost = r @ r
    lam = 1e-3
    it = 0
    for it in range(1, max_iter + 1):
        J = jac(x)
        A = J.T @ J
        g = J.T @ r
        improved = False
        while lam < 1e16:
            try:
                d = -np.linalg.solve(A + lam * np.diag(np.diag(A)), g)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            xn = x + d
            rn = res(xn)
            cn = rn @ rn
            if cn <= cost:
                improved = True
                lam = max(lam / 10, 1e-12)
                break
            lam *= 10
        if not improved:
            break
        dec = cost - cn
        x, r, cost = xn, rn, cn
        if dec <= 1e-18 * cost or np.all(np.abs(d) <= 1e-14 * (1 + np.abs(x))):
            break
    for _ in range(polish):
        J = jac(x)
        try:
            d = -np.linalg.solve(J.T @ J, J.T @ r)
        except np.linalg.LinAlgError:
            break
        xn = x + d
        rn = res(xn)
        cn = rn @ rn
        # a step that raises the cost beyond rounding is not the stationary point's (an
        # ill-conditioned problem still far from it): keep the LM optimum
        if not cn <= cost * (1 + POLISH_TOL):
            break
        x, r, cost = xn, rn, cn
    return x, r, cost, it


def _refine_pose(T, U, lens, R, t, max_iter=100):
    """Levenberg-Marquardt refinement of (R, t) over the sensor reprojection error (as
    OpenCV's solvePnP refinement), then Gauss-Newton polish; returns R, t and the unscaled
    covariance (J^T J)^-1 of (Rodrigues vector, t) [rad, mm per mm of residual]."""
    q0 = np.r_[rodrigues_inv(R), t]
    q, r, _, _ = levenberg_marquardt(lambda q: _pose_res(q, T, U, lens),
                                     lambda q: _pose_jac(q, T, U, lens), q0, max_iter)
    J = _pose_jac(q, T, U, lens)
    cov = np.linalg.inv(J.T @ J)
    n2 = r.size
    s2 = float(r @ r) / (n2 - 6) if n2 > 6 else np.nan
    return rodrigues(q[:3]), q[3:].copy(), (cov, s2, q)


def _plane_sigma(T, R, t, cov_info, lens, sigma_mm):
    """Position uncertainty from the plane: the pose covariance s^2 (J^T J)^-1 propagated to
    the point where a ray meets the plane, for the ray of the template centroid and of the
    template point farthest from it.  s = max(residual RMS per coordinate, sigma_mm): with
    few points the residual alone understates the noise."""
    cov, s2, q = cov_info
    s2u = s2 if np.isfinite(s2) else 0.0
    if sigma_mm is not None:
        s2u = max(s2u, float(sigma_mm) ** 2)
    C = s2u * cov
    c = T.mean(axis=0)
    far = T[np.argmax(np.hypot(T[:, 0] - c[0], T[:, 1] - c[1]))]

    def point(qq, xy):
        Rq = rodrigues(qq[:3])
        P0 = Rq[:, 0] * xy[0] + Rq[:, 1] * xy[1] + qq[3:]   # ray direction: the true point
        ray = P0 / P0[2]
        # the ray fixed (measured), the plane of pose qq: n . (s ray - t) = 0
        return ray

    out = {}
    for name, xy in (("centre", c), ("edge", far)):
        ray = point(q, xy)
        Jp = np.empty((3, 6))
        for j in range(6):
            h = 1e-6 * (1.0 + abs(q[j]))
            vals = []
            for sg in (1, -1):
                qq = q.copy()
                qq[j] += sg * h
                Rq = rodrigues(qq[:3])
                nrm = Rq[:, 2]
                sc = (nrm @ qq[3:]) / (nrm @ ray)
                vals.append(sc * ray)
            Jp[:, j] = (vals[0] - vals[1]) / (2 * h)
        Cp = Jp @ C @ Jp.T
        out[f"sigma_{name}_mm"] = float(np.sqrt(np.trace(Cp)))
    out["sigma_spot_mm"] = float(np.sqrt(s2u))
    return out


# --------------------------------------------------------------------------- intrinsics
# Intrinsic calibration of PSD + lens (Zhang's method [31] with a PSD nonlinearity term).
#
# Model of a measured impact point m (eq 1-2 output, mm) of template point X_i in view v:
#     m + N(m) = distort(project(R_v [X_i, 0] + t_v))          (lens: fx, fy, cx, cy, k1, k2,
#                                                                p1, p2; geometry.distort)
# N(m) = sum_j c_j b_j(2 m_x / Lx, 2 m_y / Ly) [mm] is the PSD nonlinearity correction in
# sensor coordinates on the basis NONLIN_BASIS of 2-D polynomial fields of degree 2 and 3;
# the constant and linear fields and the degree-2/3 fields the lens model already produces
# (tangential p1, p2 and radial k1 about the optical centre) are left out so that the joint
# fit has a unique optimum.  The solve chain applies m -> m + N(m) before undistortion.
# Fit: per-view normalised DLT homographies, Zhang's closed form for fx, fy, cx, cy (zero
# skew; the principal point falls back to the sensor centre when the closed form is not
# positive definite), per-view R, t from H (eq 7-10), then Levenberg-Marquardt over all
# parameters and poses (rotations as Rodrigues vectors) on the sensor residuals, with a
# central-difference Jacobian; standard deviations from s^2 (J^T J)^-1 at the optimum,
# s^2 = sum r^2 / (2 n V - n_params).  The C application (sw_arm/src/intrinsics.c) runs the
# same steps and agrees to numerical precision.

# (x exponents (i, j) of u^i v^j, y exponents) per basis field; None: that component is 0.
NONLIN_BASIS = (
    ((2, 0), None), ((0, 2), None), (None, (2, 0)), (None, (0, 2)),
    ((3, 0), None), ((2, 1), None), ((0, 3), None),
    (None, (3, 0)), (None, (2, 1)), (None, (1, 2)), (None, (0, 3)),
)
N_NONLIN = len(NONLIN_BASIS)
LENS_PARAMS = ("fx_mm", "fy_mm", "cx_mm", "cy_mm", "k1", "k2", "p1", "p2")
INTRINSICS_MIN_VIEWS = 3
INTRINSICS_MIN_POINTS = 5
PARALLEL_MIN_DEG = 3.0       # the views' normals must span at least this angle


def nonlin_fields(x, y, lx=9.0, ly=9.0):
    """Basis fields at the measured points: (bx, by), each (..., N_NONLIN)."""
    u = 2 * np.asarray(x, dtype=float) / lx
    v = 2 * np.asarray(y, dtype=float) / ly
    bx = np.zeros(u.shape + (N_NONLIN,))
    by = np.zeros(u.shape + (N_NONLIN,))
    for j, (ex, ey) in enumerate(NONLIN_BASIS):
        if ex is not None:
            bx[..., j] = u ** ex[0] * v ** ex[1]
        if ey is not None:
            by[..., j] = u ** ey[0] * v ** ey[1]
    return bx, by


def psd_correct(x, y, coefs, lx=9.0, ly=9.0):
    """Nonlinearity-corrected sensor point m + N(m) [mm] (coefs (N_NONLIN,) [mm])."""
    c = np.asarray(coefs, dtype=float)
    if c.shape != (N_NONLIN,) or not np.all(np.isfinite(c)):
        raise ValueError(f"psd_correct: need {N_NONLIN} finite coefficients, got {c.shape}")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    bx, by = nonlin_fields(x, y, lx, ly)
    return x + bx @ c, y + by @ c


def rodrigues(r):
    """Rotation matrix of the Rodrigues vector r (3,)."""
    r = np.asarray(r, dtype=float)
    th = float(np.sqrt(r @ r))
    K = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    if th < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th ** 2 * K @ K


def rodrigues_inv(R):
    """Rodrigues vector of the rotation R (3, 3)."""
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    th = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-8:
        return 0.5 * w
    if np.pi - th < 1e-4:
        # near pi: axis from the largest column of (R + I) / 2
        M = (R + np.eye(3)) / 2
        k = int(np.argmax(np.diag(M)))
        a = M[:, k] / np.sqrt(M[k, k])
        a /= np.linalg.norm(a)
        if a @ w < 0:
            a = -a
        return th * a
    return th / (2 * np.sin(th)) * w


def _spread_ok(p):
    sv = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    return sv[0] > 0 and sv[1] > 1e-9 * sv[0]


def _zhang(Hs, f0):
    """Zhang's closed form (zero skew) from homographies template -> sensor mm.  Returns
    (fx, fy, cx, cy) or None when the closed form is not positive definite."""
    N = np.diag([1 / f0, 1 / f0, 1.0])
    rows = []
    for H in Hs:
        h = N @ H
        h = h / np.linalg.norm(h)

        def vij(i, j):
            return np.array([h[0, i] * h[0, j], h[0, i] * h[1, j] + h[1, i] * h[0, j],
                             h[1, i] * h[1, j], h[2, i] * h[0, j] + h[0, i] * h[2, j],
                             h[2, i] * h[1, j] + h[1, i] * h[2, j], h[2, i] * h[2, j]])
        rows.append(vij(0, 1))
        rows.append(vij(0, 0) - vij(1, 1))
    _, _, vt = np.linalg.svd(np.array(rows))
    B11, B12, B22, B13, B23, B33 = vt[-1]
    den = B11 * B22 - B12 * B12
    if B11 == 0 or den == 0:
        return None
    v0 = (B12 * B13 - B11 * B23) / den
    lam = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11
    if not (lam / B11 > 0 and lam * B11 / den > 0):
        return None
    a = np.sqrt(lam / B11)
    b = np.sqrt(lam * B11 / den)
    u0 = -B13 * a * a / lam
    return a * f0, b * f0, u0 * f0, v0 * f0


def _focal_fixed_centre(Hs):
    """Closed form for (fx, fy) with the principal point at the sensor centre."""
    A = []
    rhs = []
    for H in Hs:
        h = H / np.linalg.norm(H)
        A.append([h[0, 0] * h[0, 1], h[1, 0] * h[1, 1]])
        rhs.append(-h[2, 0] * h[2, 1])
        A.append([h[0, 0] ** 2 - h[0, 1] ** 2, h[1, 0] ** 2 - h[1, 1] ** 2])
        rhs.append(-(h[2, 0] ** 2 - h[2, 1] ** 2))
    w, *_ = np.linalg.lstsq(np.array(A), np.array(rhs), rcond=None)
    if not (w[0] > 0 and w[1] > 0):
        return None
    return 1 / np.sqrt(w[0]), 1 / np.sqrt(w[1]), 0.0, 0.0


def _pose_from_h(H, fx, fy, cx, cy):
    B = np.linalg.inv(np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])) @ H
    lam = 1.0 / np.linalg.norm(B[:, 0])
    if lam * B[2, 2] < 0:
        lam = -lam
    r1, r2, t = lam * B[:, 0], lam * B[:, 1], lam * B[:, 2]
    u, _, vt = np.linalg.svd(np.c_[r1, r2, np.cross(r1, r2)])
    R = u @ vt
    if np.linalg.det(R) < 0:
        R = u @ np.diag([1, 1, -1]) @ vt
    return R, t


def _unpack(p, n_views, nonlin):
    k = 8 + (N_NONLIN if nonlin else 0)
    lens = Lens(f_mm=p[0], fy_mm=p[1], cx_mm=p[2], cy_mm=p[3], k1=p[4], k2=p[5], p1=p[6],
                p2=p[7])
    c = p[8:k] if nonlin else np.zeros(N_NONLIN)
    poses = p[k:].reshape(n_views, 6)
    return lens, c, poses


def _view_res(q, pose, T, mx, my, bxv, byv, nonlin):
    """Residuals (n, 2) [mm] of one view: corrected measurement minus the prediction.
    q: the 8 lens parameters followed by the nonlinearity coefficients; pose (6,)."""
    fx, fy, cx, cy, k1, k2, p1, p2 = q[:8]
    R = rodrigues(pose[:3])
    P = T[:, :1] * R[:, 0] + T[:, 1:2] * R[:, 1] + pose[3:]
    a = P[:, 0] / P[:, 2]
    b = P[:, 1] / P[:, 2]
    s = a * a + b * b
    kr = 1 + k1 * s + k2 * s * s
    ad = a * kr + 2 * p1 * a * b + p2 * (s + 2 * a * a)
    bd = b * kr + p1 * (s + 2 * b * b) + 2 * p2 * a * b
    if nonlin:
        mx = mx + bxv @ q[8:]
        my = my + byv @ q[8:]
    return np.stack([mx - (cx + fx * ad), my - (cy + fy * bd)], -1)


def _residuals(p, T, M, nonlin, lx, ly, bx, by):
    """Residuals (V, n, 2) [mm]: corrected measurement minus the model's prediction."""
    k = 8 + (N_NONLIN if nonlin else 0)
    return np.array([_view_res(p[:k], p[k + 6 * v:k + 6 * v + 6], T, M[v, :, 0], M[v, :, 1],
                               bx[v], by[v], nonlin) for v in range(M.shape[0])])


def _jacobian(p, args):
    """Central-difference Jacobian (2 n V, n_params), step 1e-4 (1 + |p_j|); a pose
    parameter only moves its own view's rows."""
    T, M, nonlin, lx, ly, bx, by = args
    nv, n = M.shape[:2]
    k = 8 + (N_NONLIN if nonlin else 0)
    J = np.zeros((nv * n * 2, p.size))
    for j in range(p.size):
        h = 1e-4 * (1.0 + abs(p[j]))
        pp = p.copy()
        pm = p.copy()
        pp[j] += h
        pm[j] -= h
        if j < k:
            J[:, j] = (_residuals(pp, *args) - _residuals(pm, *args)).ravel() / (2 * h)
        else:
            v = (j - k) // 6
            sl = slice(k + 6 * v, k + 6 * v + 6)
            rp = _view_res(pp[:k], pp[sl], T, M[v, :, 0], M[v, :, 1], bx[v], by[v], nonlin)
            rm = _view_res(pm[:k], pm[sl], T, M[v, :, 0], M[v, :, 1], bx[v], by[v], nonlin)
            J[v * n * 2:(v + 1) * n * 2, j] = (rp - rm).ravel() / (2 * h)
    return J


def calibrate_intrinsics(template_xy_mm, views_xy_mm, lx=9.0, ly=9.0, nonlin=True,
                         f0_mm=16.0, max_iter=200):
    """Intrinsics of PSD + lens from V >= 3 views of a planar template of n >= 5 points.

    template_xy_mm (n, 2) [mm]; views_xy_mm (V, n, 2) measured impact points (eq 1-2
    output, before undistortion) [mm], every template point in every view; nonlin: fit
    the PSD nonlinearity correction jointly (False: pinhole + distortion only); f0_mm the
    nominal focal length (only scales the closed form's numbers).
    Returns dict(lens=Lens, nonlin (N_NONLIN,) [mm] (zeros when not fitted), params
    (names, values, std), rvecs (V, 3), tvecs (V, 3) [mm], rms_um, view_rms_um (V,),
    max_um, n_iter, init ('zhang' or 'centre'), cov).
    Raises ValueError naming the problem: too few views or points, a shape mismatch (a view
    missing a point), non-finite input, collinear template or impacts, parallel views, an
    ill-conditioned fit."""
    T = np.asarray(template_xy_mm, dtype=float)
    M = np.asarray(views_xy_mm, dtype=float)
    if T.ndim != 2 or T.shape[1] != 2:
        raise ValueError(f"calibrate_intrinsics: template must be (n, 2), got {T.shape}")
    if M.ndim != 3 or M.shape[2] != 2:
        raise ValueError(f"calibrate_intrinsics: views must be (V, n, 2), got {M.shape}")
    if M.shape[0] < INTRINSICS_MIN_VIEWS:
        raise ValueError(f"calibrate_intrinsics: need at least {INTRINSICS_MIN_VIEWS} views, "
                         f"got {M.shape[0]}")
    if M.shape[1] != T.shape[0]:
        raise ValueError(f"calibrate_intrinsics: every view needs all {T.shape[0]} template "
                         f"points, got {M.shape[1]}")
    if T.shape[0] < INTRINSICS_MIN_POINTS:
        raise ValueError(f"calibrate_intrinsics: need at least {INTRINSICS_MIN_POINTS} template "
                         f"points, got {T.shape[0]}")
    if not (np.all(np.isfinite(T)) and np.all(np.isfinite(M))):
        raise ValueError("calibrate_intrinsics: non-finite template or impact point")
    if not _spread_ok(T):
        raise ValueError("calibrate_intrinsics: template points are collinear")
    for v in range(M.shape[0]):
        if not _spread_ok(M[v]):
            raise ValueError(f"calibrate_intrinsics: view {v}: impact points are collinear")
    nv, n = M.shape[:2]
    Hs = [homography(T, M[v]) for v in range(nv)]
    init = "zhang"
    k0 = _zhang(Hs, f0_mm)
    if k0 is None or not (abs(k0[2]) < lx / 2 and abs(k0[3]) < ly / 2 and
                          0.5 < k0[0] / k0[1] < 2):
        init = "centre"
        k0 = _focal_fixed_centre(Hs)
        if k0 is None:
            raise ValueError("calibrate_intrinsics: degenerate views (no focal length from "
                             "the homographies: views parallel or too few orientations)")
    fx, fy, cx, cy = k0
    poses = []
    for H in Hs:
        R, t = _pose_from_h(H, fx, fy, cx, cy)
        poses.append((R, t))
    normals = np.array([R[:, 2] for R, _ in poses])
    ang = np.degrees(np.arccos(np.clip(normals @ normals.T, -1, 1))).max()
    if ang < PARALLEL_MIN_DEG:
        raise ValueError(f"calibrate_intrinsics: degenerate views: the template normals span "
                         f"only {ang:.3g} deg (parallel views; tilt the template by "
                         f">= {PARALLEL_MIN_DEG} deg between views, better 20-40 deg)")
    p = [fx, fy, cx, cy, 0.0, 0.0, 0.0, 0.0] + ([0.0] * N_NONLIN if nonlin else [])
    for R, t in poses:
        p += list(rodrigues_inv(R)) + list(t)
    p = np.array(p, dtype=float)
    bx, by = nonlin_fields(M[..., 0], M[..., 1], lx, ly)
    args = (T, M, nonlin, lx, ly, bx, by)
    p, r, cost, it = levenberg_marquardt(lambda p: _residuals(p, *args).ravel(),
                                         lambda p: _jacobian(p, args), p, max_iter)
    J = _jacobian(p, args)
    A = J.T @ J
    dsc = np.sqrt(np.diag(A))
    if not np.all(dsc > 0):
        raise ValueError("calibrate_intrinsics: a parameter has no influence on the residuals "
                         "(degenerate views)")
    As = A / np.outer(dsc, dsc)
    sv = np.linalg.svd(As, compute_uv=False)
    if not sv[-1] > 1e-12 * sv[0]:
        raise ValueError("calibrate_intrinsics: ill-conditioned fit (degenerate views: "
                         "tilt the template about two axes)")
    dof = r.size - p.size
    if dof <= 0:
        raise ValueError(f"calibrate_intrinsics: {r.size} residuals for {p.size} parameters: "
                         "add views or points")
    s2 = cost / dof
    cov = s2 * np.linalg.inv(As) / np.outer(dsc, dsc)
    std = np.sqrt(np.diag(cov))
    lens, c, pz = _unpack(p, nv, nonlin)
    res = _residuals(p, *args)
    e = np.hypot(res[..., 0], res[..., 1])
    names = list(LENS_PARAMS) + ([f"nonlin[{j}]" for j in range(N_NONLIN)] if nonlin else [])
    k = len(names)
    return dict(lens=lens, nonlin=np.array(c, dtype=float), names=names, values=p[:k].copy(),
                std=std[:k].copy(), rvecs=pz[:, :3].copy(), tvecs=pz[:, 3:].copy(),
                rms_um=float(np.sqrt(np.mean(e ** 2)) * 1e3),
                view_rms_um=np.sqrt(np.mean(e ** 2, axis=1)) * 1e3,
                max_um=float(e.max() * 1e3), n_iter=it, init=init, cov=cov, p=p)
