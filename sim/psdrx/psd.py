"""Hamamatsu S5991-01 pin-cushion PSD: corner-electrode photocurrent split and its inverse.

Sensor coordinates (x, y) in mm, origin at the PSD centre, active area Lx x Ly (9 x 9 mm).
With u = 2x/Lx, v = 2y/Ly in [-1, 1] the bilinear corner model of docs/architecture.md is

    I_X1 = I/4 (1-u)(1-v),  I_X2 = I/4 (1+u)(1+v),
    I_Y1 = I/4 (1+u)(1-v),  I_Y2 = I/4 (1-u)(1+v)

and seed eq 1-2 invert it exactly:

    x = Lx [(VX2+VY1) - (VX1+VY2)] / (2 S),  y = Ly [(VX2+VY2) - (VX1+VY1)] / (2 S).

Channel order everywhere: [X1, X2, Y1, Y2].
"""

import numpy as np

LX_MM = 9.0
LY_MM = 9.0

# Sign of each channel in the x and y numerators of eq 1-2, order [X1, X2, Y1, Y2].
SX = np.array([-1.0, 1.0, 1.0, -1.0])
SY = np.array([-1.0, 1.0, -1.0, 1.0])


def on_area(x_mm, y_mm, lx=LX_MM, ly=LY_MM):
    """True where the spot (x, y) [mm] lies on the active area (boundary included)."""
    x = np.asarray(x_mm, dtype=float)
    y = np.asarray(y_mm, dtype=float)
    return np.isfinite(x) & np.isfinite(y) & (np.abs(x) <= lx / 2) & (np.abs(y) <= ly / 2)


def electrode_split(x_mm, y_mm, lx=LX_MM, ly=LY_MM):
    """Fractions of the photocurrent on the four electrodes.

    x_mm, y_mm: spot position on the sensor [mm], broadcastable arrays.
    Returns an array of shape broadcast(x, y).shape + (4,), order [X1, X2, Y1, Y2],
    summing to 1. Raises ValueError for a spot off the active area or non-finite input.
    """
    if lx <= 0 or ly <= 0:
        raise ValueError(f"active area must be positive, got lx={lx}, ly={ly}")
    x, y = np.broadcast_arrays(np.asarray(x_mm, dtype=float), np.asarray(y_mm, dtype=float))
    if not np.all(np.isfinite(x) & np.isfinite(y)):
        raise ValueError("electrode_split: non-finite spot position")
    if not np.all(on_area(x, y, lx, ly)):
        bad = np.flatnonzero(~on_area(x, y, lx, ly).ravel())[0]
        raise ValueError(
            f"electrode_split: spot ({x.ravel()[bad]:.4g}, {y.ravel()[bad]:.4g}) mm is off the "
            f"{lx} x {ly} mm active area")
    u = 2.0 * x / lx
    v = 2.0 * y / ly
    out = np.empty(x.shape + (4,))
    out[..., 0] = (1 - u) * (1 - v) / 4
    out[..., 1] = (1 + u) * (1 + v) / 4
    out[..., 2] = (1 + u) * (1 - v) / 4
    out[..., 3] = (1 - u) * (1 + v) / 4
    return out


def impact_point(v, lx=LX_MM, ly=LY_MM):
    """Impact point (x, y) [mm] from the four electrode amplitudes (seed eq 1-2).

    v: array (..., 4), order [X1, X2, Y1, Y2], any linear unit (LSB, V, A).
    Returns (x, y), each of shape v.shape[:-1].
    Raises ValueError for non-finite input or a non-positive sum.
    """
    v = np.asarray(v, dtype=float)
    if v.ndim < 1 or v.shape[-1] != 4:
        raise ValueError(f"impact_point: expected shape (..., 4), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("impact_point: non-finite electrode value (NaN or inf)")
    s = v.sum(axis=-1)
    if not np.all(s > 0):
        raise ValueError("impact_point: sum of the four electrodes is not positive "
                         "(no signal)")
    x = lx * (v @ SX) / (2 * s)
    y = ly * (v @ SY) / (2 * s)
    return x, y


ML_ITERS = 8     # Gauss-Newton steps of impact_ml (quadratic convergence: 3-4 reach rounding)


def _bilinear(I0, u, v):
    """Model amplitudes (..., 4) of the bilinear split, [X1, X2, Y1, Y2], and their
    derivatives (..., 4, 3) with respect to (I0, u, v)."""
    w = np.stack([(1 - u) * (1 - v), (1 + u) * (1 + v), (1 + u) * (1 - v), (1 - u) * (1 + v)],
                 -1) / 4
    du = np.stack([-(1 - v), (1 + v), (1 - v), -(1 + v)], -1) / 4
    dv = np.stack([-(1 - u), (1 + u), -(1 + u), (1 - u)], -1) / 4
    J = np.stack([w, I0[..., None] * du, I0[..., None] * dv], -1)
    return I0[..., None] * w, J


def impact_ml(v, sigma=None, lx=LX_MM, ly=LY_MM, iters=ML_ITERS):
    """Maximum-likelihood impact point (x, y) [mm] from the four electrode amplitudes
    (..., 4) under the PSD's bilinear split, a_k = I0 w_k(u, v) with u = 2x/lx, v = 2y/ly,
    for independent Gaussian amplitude noise of standard deviation sigma (4,) (None: equal).
    The four amplitudes carry three parameters: besides the sum (I0) and the two differences
    eq 1-2 uses (I0 u, I0 v), the twist X1 + X2 - Y1 - Y2 = I0 u v, which eq 1-2 ignores.
    Weighted Gauss-Newton from eq 1-2 (`iters` steps, each stopping where its step no longer
    changes the estimate). Raises ValueError as impact_point."""
    x0, y0 = impact_point(v, lx, ly)
    a = np.asarray(v, dtype=float)
    if sigma is None:
        w = np.ones(4)
    else:
        sg = np.asarray(sigma, dtype=float)
        if sg.shape != (4,) or not np.all(np.isfinite(sg)) or not np.all(sg > 0):
            raise ValueError("impact_ml: sigma must be 4 finite positive values")
        w = 1.0 / (sg * sg)
    th = np.stack([a.sum(-1), 2 * np.asarray(x0) / lx, 2 * np.asarray(y0) / ly], -1)
    for _ in range(iters):
        m, J = _bilinear(th[..., 0], th[..., 1], th[..., 2])
        JW = J * w[:, None]
        A = np.einsum("...ki,...kj->...ij", JW, J)
        g = np.einsum("...ki,...k->...i", JW, a - m)
        d = np.linalg.solve(A, g[..., None])[..., 0]
        th = th + d
        if np.all(np.abs(d[..., 1:]) <= 1e-15 * (1 + np.abs(th[..., 1:]))):
            break
    return lx * th[..., 1] / 2, ly * th[..., 2] / 2


def bilinear_fisher(I0, u, v, var):
    """Fisher information (..., 3, 3) of (I0, u, v) for amplitude variances var (4,) or (..., 4)."""
    _, J = _bilinear(np.asarray(I0, dtype=float), np.asarray(u, dtype=float),
                     np.asarray(v, dtype=float))
    var = np.asarray(var, dtype=float)
    return np.einsum("...ki,...k,...kj->...ij", J, 1.0 / np.broadcast_to(var, J.shape[:-1]), J)


# --------------------------------------------------------------------------- nonlinear sheet
# Position nonlinearity of a real tetra-lateral PSD.  The S5991-01 is an "improved
# tetra-lateral" (pin-cushion) device: a resistive sheet (the P layer under the active area)
# bordered by four resistive strip electrodes along its sides that join at the four corner
# contacts X1, X2, Y1, Y2 (docs/architecture.md).  The photocurrent injected at the spot
# flows through the sheet into the strips and along them to the corners, all held at the
# same potential by the transimpedance amplifiers.  By reciprocity the fraction reaching
# corner k is phi_k(spot), phi_k the harmonic potential with phi_k = 1 at corner k and 0 at
# the other three (sheet and strips as a resistor network).  With perfectly linear strips
# (strip conductance >> sheet) phi_k is exactly the bilinear corner split of
# electrode_split(); a finite strip-to-sheet conductance ratio bends the response, most
# towards the edges and corners, which is the position detection error Hamamatsu specifies.
# The network is solved once by finite differences and the eq 1-2 position it produces is
# tabulated; the error map is scaled so that its largest value inside the central 80 % of
# the active area is `error_um` (the sheet and strip resistivities are not published, the
# position detection error is; Hamamatsu gives tens of um in the centre up to ~150 um
# towards the edges for its 2-D PSDs).  Per-device variation (seeded): the four strip
# conductances vary by `strip_sigma` and the sheet has a linear resistivity gradient of
# `gradient_sigma` across the area (process non-uniformity), both relative.


def _solve_sheet(n, strip_ratio, strip_gain, grad):
    """Finite-difference solve of the sheet + strip network on (n+1) x (n+1) nodes over
    [-1, 1]^2.  Returns phi (4, n+1, n+1), corner order [X1, X2, Y1, Y2] at (u, v) =
    (-1,-1), (1,1), (1,-1), (-1,1) (the corners of the bilinear model)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    m = n + 1
    u = np.linspace(-1.0, 1.0, m)
    U, V = np.meshgrid(u, u, indexing="ij")          # U[i, j] = u_i, V[i, j] = v_j
    cond = 1.0 + grad[0] * U + grad[1] * V           # sheet conductance per node

    def idx(i, j):
        return i * m + j

    rows, cols, vals = [], [], []

    def link(a, b, g):
        rows.extend([a, b, a, b])
        cols.extend([a, b, b, a])
        vals.extend([g, g, -g, -g])

    for i in range(m):
        for j in range(m):
            if i + 1 < m:
                g = 0.5 * (cond[i, j] + cond[i + 1, j])
                if j in (0, m - 1):
                    g *= 0.5                           # half cell on the boundary
                    side = 2 if j == 0 else 3          # strips along v = -1 / v = +1
                    g += strip_ratio * n * strip_gain[side]
                link(idx(i, j), idx(i + 1, j), g)
            if j + 1 < m:
                g = 0.5 * (cond[i, j] + cond[i, j + 1])
                if i in (0, m - 1):
                    g *= 0.5
                    side = 0 if i == 0 else 1          # strips along u = -1 / u = +1
                    g += strip_ratio * n * strip_gain[side]
                link(idx(i, j), idx(i, j + 1), g)
    L = coo_matrix((vals, (rows, cols)), shape=(m * m, m * m)).tocsr()
    corners = [idx(0, 0), idx(m - 1, m - 1), idx(m - 1, 0), idx(0, m - 1)]
    free = np.setdiff1d(np.arange(m * m), corners)
    Lff = L[free][:, free].tocsc()
    Lfc = L[free][:, corners]
    phi = np.zeros((4, m * m))
    for k in range(4):
        bc = np.zeros(4)
        bc[k] = 1.0
        phi[k, corners] = bc
        phi[k, free] = spsolve(Lff, -(Lfc @ bc))
    return phi.reshape(4, m, m)


_SHEET_CACHE = {}


class Sheet:
    """Nonlinear position response of one S5991-01 (see the comment above).

    error_um: largest position detection error inside the central 80 % of the active area
    for the nominal device [um] (0: ideal, the bilinear model).  strip_ratio: strip to
    sheet conductance ratio (shape of the error map; 2 gives the edge-growing pin-cushion
    pattern).  seed: per-device variation (None: the nominal device).  n: grid intervals."""

    def __init__(self, error_um=150.0, seed=None, strip_sigma=0.05, gradient_sigma=0.05,
                 strip_ratio=2.0, n=48, lx=LX_MM, ly=LY_MM):
        if not (np.isfinite(error_um) and error_um >= 0):
            raise ValueError(f"Sheet: error_um must be finite and >= 0, got {error_um}")
        self.error_um = float(error_um)
        self.lx, self.ly = float(lx), float(ly)
        self.n = int(n)
        self.seed = seed
        if seed is None:
            gains, grad = (1.0, 1.0, 1.0, 1.0), (0.0, 0.0)
        else:
            rng = np.random.default_rng(seed)
            gains = tuple(1.0 + strip_sigma * rng.standard_normal(4))
            grad = tuple(gradient_sigma * rng.standard_normal(2))
        key = (self.n, strip_ratio, gains, grad)
        if key not in _SHEET_CACHE:
            _SHEET_CACHE[key] = _solve_sheet(self.n, strip_ratio, gains, grad)
        phi = _SHEET_CACHE[key]
        nom = (self.n, strip_ratio, (1.0, 1.0, 1.0, 1.0), (0.0, 0.0))
        if nom not in _SHEET_CACHE:
            _SHEET_CACHE[nom] = _solve_sheet(self.n, strip_ratio, *nom[2:])
        self.grid = np.linspace(-1.0, 1.0, self.n + 1)
        e_nom = self._raw_error(_SHEET_CACHE[nom])
        inner = np.abs(self.grid) <= 0.8 + 1e-12
        mag = np.hypot(e_nom[0][np.ix_(inner, inner)] * lx / 2,
                       e_nom[1][np.ix_(inner, inner)] * ly / 2).max()
        self.scale = 0.0 if mag == 0 else self.error_um * 1e-3 / mag
        e = self._raw_error(phi)
        self._splines = {}
        self.du = self.scale * e[0]       # error of u = 2x/lx on the grid
        self.dv = self.scale * e[1]

    def _raw_error(self, phi):
        U, V = np.meshgrid(self.grid, self.grid, indexing="ij")
        s = phi.sum(axis=0)
        um = (phi[1] + phi[2] - phi[0] - phi[3]) / s
        vm = (phi[1] + phi[3] - phi[0] - phi[2]) / s
        return um - U, vm - V

    def _interp(self, tab, u, v):
        """Bicubic spline of the tabulated error map (smooth: a blurred spot's centroid
        shift depends on its curvature)."""
        from scipy.interpolate import RectBivariateSpline
        key = id(tab)
        if key not in self._splines:
            self._splines[key] = RectBivariateSpline(self.grid, self.grid, tab, kx=3, ky=3)
        uu = np.clip(u, -1.0, 1.0)
        vv = np.clip(v, -1.0, 1.0)
        return self._splines[key].ev(uu, vv)

    def measured(self, x_mm, y_mm):
        """Eq 1-2 position (x, y) [mm] this sheet reports for a point spot at (x, y) [mm]."""
        x = np.asarray(x_mm, dtype=float)
        y = np.asarray(y_mm, dtype=float)
        u = 2 * x / self.lx
        v = 2 * y / self.ly
        return (x + 0.5 * self.lx * self._interp(self.du, u, v),
                y + 0.5 * self.ly * self._interp(self.dv, u, v))

    def split(self, x_mm, y_mm, spot_radius_mm=0.0):
        """Electrode fractions (..., 4) [X1, X2, Y1, Y2] of a spot centred at (x, y) [mm]:
        a uniform disc of radius spot_radius_mm (defocus blur) averaged over 1 + 3 x 8
        quadrature points, light beyond the active area lost; eq 1-2 on them gives the
        sheet's (blurred) response.  The sheet's potentials are harmonic, so in the interior
        a disc averages to its centre value (mean-value property): blur shifts the response
        only where the spot reaches the edge of the area or the strip electrodes."""
        x, y, rad = np.broadcast_arrays(np.asarray(x_mm, dtype=float),
                                        np.asarray(y_mm, dtype=float),
                                        np.asarray(spot_radius_mm, dtype=float))
        pts = [(0.0, 0.0, 1.0)]
        if np.any(rad > 0):
            pts = [(0.0, 0.0, 1.0 / 25)]
            for ring in range(3):
                rr = rad * np.sqrt((ring + 0.5) / 3)
                for k in range(8):
                    a = 2 * np.pi * (k + 0.5 * ring) / 8
                    pts.append((rr * np.cos(a), rr * np.sin(a), (1 - 1 / 25) / 24))
        out = np.zeros(x.shape + (4,))
        wsum = np.zeros(x.shape)
        half_x, half_y = self.lx / 2, self.ly / 2
        for q, (dx, dy, w) in enumerate(pts):
            xq = x + dx
            yq = y + dy
            inside = (np.abs(xq) <= half_x) & (np.abs(yq) <= half_y)
            if q == 0:
                inside = np.ones(x.shape, dtype=bool)      # the centre is on the area
            xm, ym = self.measured(np.clip(xq, -half_x, half_x), np.clip(yq, -half_y, half_y))
            xm = np.clip(xm, -half_x, half_x)
            ym = np.clip(ym, -half_y, half_y)
            wi = w * inside
            out += wi[..., None] * electrode_split(xm, ym, self.lx, self.ly)
            wsum += wi
        return out / wsum[..., None]


def defocus_blur_radius_mm(aperture_mm, f_mm, distance_mm, focus_mm=np.inf):
    """Radius [mm] of the geometric blur disc of a point source at distance_mm for a thin
    lens of aperture diameter aperture_mm and focal length f_mm focused at focus_mm:
    image distances s = 1/(1/f - 1/d); blur diameter = aperture |s_d - s_focus| / s_d."""
    s_d = 1.0 / (1.0 / f_mm - 1.0 / distance_mm)
    s_f = f_mm if not np.isfinite(focus_mm) else 1.0 / (1.0 / f_mm - 1.0 / focus_mm)
    return 0.5 * aperture_mm * abs(s_d - s_f) / s_d
