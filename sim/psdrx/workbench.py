"""Bench error sources and calibration data: a receiver as a real bench sees it.

Each error source is a parameter with its physical basis and default magnitude
(docs/model.md, "Bench error sources"):

  focal length    16 mm +- 8 % (seed 002 section 5: "a 16 mm +- 8 % focal length lens"),
                  drawn uniform in the tolerance band;
  principal point the lens axis off the PSD centre by N(0, 0.2 mm) per axis (lens-mount and
                  die-placement tolerances: tenths of a mm);
  radial k1, k2   N(0, 0.05), N(0, 0.05): a 1-inch singlet over the +-15.7 deg field of the
                  9 mm PSD (r <= 0.28) distorts by well under 1 %;
  tangential      p1, p2 N(0, 5e-4) (decentring of a cemented or mounted singlet);
  PSD             psd.Sheet: resistive-sheet nonlinearity at the datasheet scale (150 um in the
                  central 80 %), per-device variation from the seed;
  spot            defocus blur of the 25.4 mm aperture focused at infinity
                  (psd.defocus_blur_radius_mm), about 0.2 mm radius at 1 m (it moves the
                  response only where the spot reaches the edge of the area: psd.Sheet.split);
  template        LED placement error N(0, 0.2 mm) per axis (LEDs soldered on a PCB: pad
                  position ~0.1 mm, die offset in the SFH 4233 package ~0.1 mm);
  rotation stage  encoder resolution 0.025 deg (seed section 5.1): the stage reports the
                  angle rounded to its resolution;
  spot noise      2 um per axis per measurement: at the PSD centre the impact-point CRLB is
                  sigma_x = (L/4) / sqrt(N SNR) (psdrx.crlb), 2 um for the seed's 511 cycles of
                  50 kHz (N = 102,200 samples) at an SNR of 10.9 dB per sample.
"""

from dataclasses import dataclass

import numpy as np

from . import psd
from .geometry import Lens, distort, project_ideal

F_NOMINAL_MM = 16.0
F_TOL = 0.08
CXY_SIGMA_MM = 0.2
K_SIGMA = 0.05
P_SIGMA = 5e-4
TEMPLATE_SIGMA_MM = 0.2
ENCODER_DEG = 0.025
SPOT_NOISE_MM = 2e-3
APERTURE_MM = 25.4


def draw_lens(rng):
    """A lens of the seed's tolerance class (see the module docstring)."""
    return Lens(f_mm=F_NOMINAL_MM * (1 + rng.uniform(-F_TOL, F_TOL)),
                cx_mm=rng.normal(0, CXY_SIGMA_MM), cy_mm=rng.normal(0, CXY_SIGMA_MM),
                k1=rng.normal(0, K_SIGMA), k2=rng.normal(0, K_SIGMA),
                p1=rng.normal(0, P_SIGMA), p2=rng.normal(0, P_SIGMA))


@dataclass
class Device:
    """A receiver with its true lens and PSD sheet (sheet None: ideal bilinear PSD)."""
    lens: Lens
    sheet: object = None
    blur: bool = False

    def measure(self, P, rng=None, noise_mm=0.0):
        """Measured impact points (..., 2) [mm] of receiver-frame points P (..., 3): lens
        projection and distortion, the PSD's response (blurred spot), spot noise."""
        P = np.asarray(P, dtype=float)
        xu, yu = project_ideal(P, self.lens)
        x, y = distort(xu, yu, self.lens)
        if self.sheet is not None:
            rad = 0.0
            if self.blur:
                d = np.linalg.norm(P, axis=-1)
                rad = psd.defocus_blur_radius_mm(APERTURE_MM, self.lens.f_mm, d)
            fr = self.sheet.split(x, y, rad)
            x, y = psd.impact_point(fr, self.sheet.lx, self.sheet.ly)
        if noise_mm > 0:
            x = x + rng.normal(0, noise_mm, np.shape(x))
            y = y + rng.normal(0, noise_mm, np.shape(y))
        return np.stack([x, y], -1)


def draw_device(seed, sheet=True, blur=True, error_um=150.0):
    rng = np.random.default_rng(seed)
    lens = draw_lens(rng)
    sh = psd.Sheet(error_um=error_um, seed=int(rng.integers(1 << 31))) if sheet else None
    return Device(lens=lens, sheet=sh, blur=blur)


def grid_template(nx=7, ny=7, pitch_mm=40.0):
    """A planar LED template: nx x ny LEDs pitch_mm apart, centred [mm]."""
    ix = (np.arange(nx) - (nx - 1) / 2) * pitch_mm
    iy = (np.arange(ny) - (ny - 1) / 2) * pitch_mm
    gx, gy = np.meshgrid(ix, iy)
    return np.stack([gx.ravel(), gy.ravel()], -1)


def rot(ax_deg, ay_deg, az_deg=0.0):
    a, b, c = np.deg2rad([ax_deg, ay_deg, az_deg])
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


# Calibration poses: template square to the axis and tilted by 30 deg about x and y in both
# directions, plus two diagonal tilts, at 1 m (docs/app.md, "Calibration procedure").
CAL_POSES = ((0, 0, 0), (30, 0, 0), (-30, 0, 0), (0, 30, 0), (0, -30, 0), (25, 25, 10),
             (-25, 25, -10), (20, -20, 5))


def calibration_views(device, template, rng, poses=CAL_POSES, distance_mm=1000.0,
                      placement_mm=TEMPLATE_SIGMA_MM, noise_mm=SPOT_NOISE_MM, n_avg=100):
    """Measured views (V, n, 2) [mm] of the template (nominal coordinates (n, 2) [mm]); the
    real LEDs sit at template + N(0, placement_mm); each impact is the mean of n_avg
    measurements (noise noise_mm / sqrt(n_avg))."""
    real = template + rng.normal(0, placement_mm, template.shape)
    views = []
    for ax, ay, az in poses:
        R = rot(ax, ay, az)
        P = real[:, :1] * R[:, 0] + real[:, 1:2] * R[:, 1] + np.array([0, 0, distance_mm])
        views.append(device.measure(P, rng, noise_mm / np.sqrt(n_avg)))
    return np.array(views)
