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
