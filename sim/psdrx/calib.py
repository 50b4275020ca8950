"""Calibration: electrical (gains, offsets, noise floor) and the plane of motion (eq 6-12).

Electrical model: a raw per-channel value v_raw = v_true / gain_c + offset_c, i.e. gain_c is
the per-channel correction factor, and ``electrical`` returns gain * (v_raw - offset): the same
convention as issue 6 and the application's CONFIG.json (``electrical.gain``, docs/app.md), so
the numbers carry over unchanged.  For tone amplitudes (band-pass output) the ADC offset does
not pass the filter; use offset = 0 there (the default in receiver.solve).

Plane calibration (seed section 3.1): a template of >= 5 IREDs (4 is the mathematical minimum)
at known planar coordinates (Xt, Yt) [mm]; their measured impact points (x, y) [mm] are
undistorted, a normalised DLT homography H (template -> ideal sensor point, eq 6) is solved by
SVD, then with the intrinsic matrix A: r1 = lam A^-1 h1, r2 = lam A^-1 h2, r3 = r1 x r2,
t = lam A^-1 h3 (eq 7-10, lam = 1/|A^-1 h1|), R re-orthonormalised by SVD, the template points
mapped to the receiver frame (eq 11) and the plane fitted by SVD (eq 12).
"""

import numpy as np

from .geometry import Lens, Plane, aoa, intersect_plane, undistort


def _vec4(a, name):
    a = np.asarray(a, dtype=float)
    a = np.broadcast_to(a, (4,)) if a.ndim == 0 else a
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 4 finite values (order X1, X2, Y1, Y2), got {a}")
    return a


def electrical(v_raw, gain, offset):
    """Electrically calibrated values gain * (v_raw - offset) (issue 6, docs/app.md).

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


def calibrate_plane(template_xy_mm, impact_xy_mm, lens):
    """Plane of motion from a planar template.

    template_xy_mm (n, 2): known template coordinates [mm]; impact_xy_mm (n, 2): their
    measured (distorted) impact points [mm]; lens: Lens.  n >= 4 (the seed uses >= 5).
    Returns dict(plane=(A, B, C, D) normalised, R (3, 3) template -> receiver rotation,
    t (3,) template origin in the receiver frame [mm], H (3, 3) homography template ->
    undistorted sensor point [mm], points_mm (n, 3) template points in the receiver frame,
    rms_residual_mm: RMS in-plane distance between the known template points and the
    measured rays intersected with the fitted plane [mm], rms_reproj_mm: RMS sensor
    reprojection residual [mm]).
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
    return dict(plane=plane.as_tuple(), R=R, t=t, H=H, points_mm=P,
                rms_residual_mm=rms_res, rms_reproj_mm=rms_rep)
