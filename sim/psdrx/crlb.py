"""Cramer-Rao bounds for the electrode amplitudes, the impact point and the 3-D position.

Amplitude of one channel (white Gaussian noise of variance sigma^2 per sample, N samples):
  tone of known frequency (real, unknown phase):  var(A) >= 2 sigma^2 / N
  known waveform A g[k] (e.g. the Gold replica on its carrier): var(A) >= sigma^2 / sum g^2
    (for a BPSK carrier of unit amplitude sum g^2 = N / 2, the same as the tone).
Impact point (eq 1-2): x = (Lx/2) D_x / S, D_x = sum s_i V_i, S = sum V_i,
  dx/dV_i = (Lx/2)(s_i S - D_x) / S^2, cov(x, y) = J diag(var(A_i)) J^T
  (at the centre sigma_x = (L/4) / sqrt(N SNR) with the SNR of docs/model.md).
3-D position: the same amplitude covariance propagated through the full solve() chain
(undistort, AoA, plane) with a central-difference Jacobian.
All standard deviations in mm.
"""

import numpy as np

from . import psd
from .geometry import Lens, Plane


def amplitude_var(sigma, n, kind="tone", sum_g2=None):
    """CRLB of one channel's amplitude [LSB^2]: tone 2 sigma^2/N; 'known' sigma^2/sum_g2
    (sum_g2 defaults to N/2, a unit BPSK carrier)."""
    sigma = np.asarray(sigma, dtype=float)
    if np.any(sigma < 0) or not np.all(np.isfinite(sigma)):
        raise ValueError("crlb: sigma must be finite and >= 0")
    if n <= 0:
        raise ValueError("crlb: N must be positive")
    if kind == "tone":
        return 2 * sigma ** 2 / n
    if kind == "known":
        g2 = n / 2 if sum_g2 is None else float(sum_g2)
        if g2 <= 0:
            raise ValueError("crlb: sum_g2 must be positive")
        return sigma ** 2 / g2
    raise ValueError(f"crlb: kind must be 'tone' or 'known', got {kind!r}")


def _check_amp(a):
    a = np.asarray(a, dtype=float)
    if a.ndim < 1 or a.shape[-1] != 4:
        raise ValueError(f"crlb: amplitudes must be (..., 4), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("crlb: non-finite amplitude")
    if not np.all(a.sum(axis=-1) > 0):
        raise ValueError("crlb: the sum of the amplitudes must be positive")
    return a


def impact_crlb(amplitudes, sigma, n, kind="tone", sum_g2=None, lx=psd.LX_MM, ly=psd.LY_MM):
    """CRLB of the impact point for electrode amplitudes (..., 4) [LSB] (order X1, X2, Y1,
    Y2), per-sample noise sigma [LSB] (same on every channel), N samples.
    Returns dict(sx, sy, sr) standard deviations [mm] on the sensor (sr = sqrt(sx^2+sy^2))
    and cov (..., 2, 2) [mm^2]."""
    a = _check_amp(amplitudes)
    var = amplitude_var(sigma, n, kind, sum_g2)
    S = a.sum(axis=-1, keepdims=True)
    Dx = a @ psd.SX
    Dy = a @ psd.SY
    Jx = (lx / 2) * (psd.SX * S - Dx[..., None]) / S ** 2
    Jy = (ly / 2) * (psd.SY * S - Dy[..., None]) / S ** 2
    J = np.stack([Jx, Jy], axis=-2)                         # (..., 2, 4)
    cov = np.einsum("...ik,...jk->...ij", J * var[..., None, None] if np.ndim(var) else J * var, J)
    sx = np.sqrt(cov[..., 0, 0])
    sy = np.sqrt(cov[..., 1, 1])
    return dict(sx=sx, sy=sy, sr=np.sqrt(sx ** 2 + sy ** 2), cov=cov)


def impact_crlb_bilinear(amplitudes, sigma, n, kind="tone", sum_g2=None, lx=psd.LX_MM,
                         ly=psd.LY_MM):
    """CRLB of the impact point under the PSD's own model, the bilinear split of the
    photocurrent (psd.impact_ml): three parameters (I0, u, v) behind the four amplitudes.
    Lower than impact_crlb (eq 1-2 on efficient amplitudes) away from the axes, where the
    fourth combination of the amplitudes (I0 u v) carries information. Same arguments and
    return value as impact_crlb; amplitudes that do not follow the model exactly are
    replaced by the model's nearest (their maximum-likelihood parameters)."""
    a = _check_amp(amplitudes)
    var = np.asarray(amplitude_var(sigma, n, kind, sum_g2))
    var = np.broadcast_to(var[..., None] if var.ndim else var, a.shape)   # per record
    x, y = psd.impact_ml(a, None, lx, ly)
    u, v = 2 * np.asarray(x) / lx, 2 * np.asarray(y) / ly
    F = psd.bilinear_fisher(a.sum(axis=-1), u, v, var)
    C = np.linalg.inv(F)[..., 1:, 1:]
    S = np.array([lx / 2, ly / 2])
    cov = C * S[:, None] * S[None, :]
    sx = np.sqrt(cov[..., 0, 0])
    sy = np.sqrt(cov[..., 1, 1])
    return dict(sx=sx, sy=sy, sr=np.sqrt(sx ** 2 + sy ** 2), cov=cov, uv=np.stack([u, v], -1))


def position_crlb(amplitudes, sigma, n, lens=Lens(), plane=(0.0, 0.0, 1.0, -2500.0),
                  kind="tone", sum_g2=None, lx=psd.LX_MM, ly=psd.LY_MM, rel_step=1e-6,
                  bound="eq12"):
    """CRLB of the 3-D position on the plane for amplitudes (..., 4), noise sigma, N samples,
    the lens and plane of solve().  bound: "eq12", eq 1-2 applied to efficient amplitude
    estimates (the amplitude bound propagated through solve()); "bilinear", the bound of
    the PSD's bilinear model (impact_crlb_bilinear, propagated from the impact point).
    Returns dict(sX, sY, sZ receiver-frame axes [mm], su, sv in-plane axes of Plane.basis()
    [mm], sr = sqrt(trace) radial [mm], cov (..., 3, 3), and the sensor-level dict of
    impact_crlb (or impact_crlb_bilinear) under 'sensor')."""
    from .reference import SolveConfig, solve
    a = _check_amp(amplitudes)
    pl = Plane.from_tuple(plane)
    cfg = SolveConfig(lens=lens, plane=pl.as_tuple(), lx_mm=lx, ly_mm=ly)
    if bound == "bilinear":
        sens = impact_crlb_bilinear(a, sigma, n, kind, sum_g2, lx, ly)
        I0 = a.sum(axis=-1)
        uv = sens["uv"]
        G = np.empty(a.shape[:-1] + (3, 2))
        for i in range(2):
            d = np.zeros(2)
            d[i] = rel_step
            p = psd._bilinear(I0, *np.moveaxis(uv + d, -1, 0))[0]
            m = psd._bilinear(I0, *np.moveaxis(uv - d, -1, 0))[0]
            G[..., i] = (solve(p, cfg) - solve(m, cfg)) / (2 * rel_step)
        Cuv = sens["cov"] / (np.array([lx / 2, ly / 2])[:, None] *
                             np.array([lx / 2, ly / 2])[None, :])
        cov = np.einsum("...ia,...ab,...jb->...ij", G, Cuv, G)
    elif bound == "eq12":
        var = amplitude_var(sigma, n, kind, sum_g2)
        h = rel_step * a.sum(axis=-1, keepdims=True)
        J = np.empty(a.shape[:-1] + (3, 4))
        for i in range(4):
            e = np.zeros(4)
            e[i] = 1.0
            J[..., i] = (solve(a + h * e, cfg) - solve(a - h * e, cfg)) / (2 * h)
        cov = var[..., None, None] * np.einsum("...ik,...jk->...ij", J, J) if np.ndim(var) \
            else var * np.einsum("...ik,...jk->...ij", J, J)
        sens = impact_crlb(a, sigma, n, kind, sum_g2, lx, ly)
    else:
        raise ValueError(f"crlb: bound must be 'eq12' or 'bilinear', got {bound!r}")
    e1, e2 = pl.basis()
    B = np.stack([e1, e2])
    cuv = np.einsum("ia,...ab,jb->...ij", B, cov, B)
    return dict(sX=np.sqrt(cov[..., 0, 0]), sY=np.sqrt(cov[..., 1, 1]),
                sZ=np.sqrt(cov[..., 2, 2]), su=np.sqrt(cuv[..., 0, 0]),
                sv=np.sqrt(cuv[..., 1, 1]), sr=np.sqrt(np.trace(cov, axis1=-2, axis2=-1)),
                cov=cov, sensor=sens)
