"""PCPA geometry and angular sensitivity.

N photodiodes evenly on a cylinder, facing outwards; channel n faces the sensor-frame azimuth
az_n = n * 360/N + offset_n (degrees). The sensitivity of channel n to light arriving from the
sensor-frame direction (azimuth phi, elevation e) is separable:

    S_n(phi, e) = gain_n * h(wrap(phi - az_n); gamma_n) * cos(e) ** gamma_v

with h(t; g) = cos(t) ** g for |t| < 90 deg, else 0 -- smooth (C1 for g > 1), even, normalised
to 1 on axis, half sensitivity near +-60 deg as the SFH 205 F of the seed's Figure 1. The
cylindrical front of the diode gives a weak vertical dependence (gamma_v). Per-channel
differences: gain_n, gamma_n and offset_n drawn once per array from a seeded generator.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np


def wrap_deg(a):
    """Angle(s) wrapped to [-180, 180) degrees."""
    return (np.asarray(a, dtype=np.float64) + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class PcpaArray:
    """Array description. Arrays have shape (n,)."""
    n: int
    gain: np.ndarray        # relative channel gains (1 = nominal)
    gamma: np.ndarray       # horizontal exponent per channel
    offset_deg: np.ndarray  # mounting error of each channel's facing direction [deg]
    gamma_v: float = 2.0    # vertical exponent (cos(elevation) ** gamma_v)
    radius_m: float = 0.019  # cylinder radius (38 mm diameter in the seed)

    @property
    def facing_deg(self) -> np.ndarray:
        """Facing azimuth of every channel in the sensor frame, shape (n,) [deg]."""
        return np.arange(self.n) * 360.0 / self.n + self.offset_deg

    def response(self, az_deg, el_deg=0.0) -> np.ndarray:
        """Channel responses to unit light from sensor-frame directions.

        az_deg, el_deg: broadcastable arrays of shape S (degrees). Returns shape S + (n,).
        """
        az = np.asarray(az_deg, dtype=np.float64)[..., None]
        el = np.asarray(el_deg, dtype=np.float64)[..., None]
        t = np.deg2rad(wrap_deg(az - self.facing_deg))
        c = np.clip(np.cos(t), 0.0, None)
        h = np.where(np.abs(t) < np.pi / 2, c ** self.gamma, 0.0)
        v = np.clip(np.cos(np.deg2rad(el)), 0.0, None) ** self.gamma_v
        return self.gain * h * v


def make_array(n: int = 16, seed: Optional[int] = 1, gamma: float = 1.3, gain_sd: float = 0.02,
               gamma_sd: float = 0.03, offset_sd_deg: float = 0.3, gamma_v: float = 2.0) -> PcpaArray:
    """An N-channel array with small seeded per-channel differences (seed=None: ideal array)."""
    if n < 3:
        raise ValueError("a PCPA needs at least 3 channels")
    if gamma <= 1.0:
        raise ValueError("gamma must be > 1 (smooth sensitivity)")
    if seed is None:
        return PcpaArray(n, np.ones(n), np.full(n, gamma), np.zeros(n), gamma_v)
    rng = np.random.default_rng(seed)
    return PcpaArray(n, 1.0 + gain_sd * rng.standard_normal(n),
                     gamma * (1.0 + gamma_sd * rng.standard_normal(n)),
                     offset_sd_deg * rng.standard_normal(n), gamma_v)
