"""PCPA scenes: beacons at known positions, reflecting surfaces, sensor pose -> amplitudes,
and the multiplexed ADC samples those amplitudes produce.

Units: positions in metres (world frame, z up), angles in degrees, frequencies in Hz,
amplitudes in arbitrary linear units (power / r**2 times the channel sensitivity), ADC samples
in LSB (signed 12 bit). Shapes: K beacons, N channels; amplitude matrices are (K, N).
"""

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .array import PcpaArray, wrap_deg

ADC_MIN, ADC_MAX = -2048, 2047


@dataclass(frozen=True)
class Beacon:
    """An IR beacon: position [m], relative optical power, modulation frequency [Hz]."""
    x: float
    y: float
    z: float = 0.0
    power: float = 1.0
    freq_hz: float = 40e3


@dataclass(frozen=True)
class Surface:
    """A vertical reflecting panel between (x0, y0) and (x1, y1) [m] (infinite height).

    The reflection is modelled as a mirrored source attenuated by `reflectance` (0..1), seen
    only when the specular point lies on the panel.
    """
    x0: float
    y0: float
    x1: float
    y1: float
    reflectance: float = 0.3

    def __post_init__(self):
        if not 0.0 <= self.reflectance <= 1.0:
            raise ValueError("reflectance must be in [0, 1]")
        if self.x0 == self.x1 and self.y0 == self.y1:
            raise ValueError("surface end points coincide")


@dataclass(frozen=True)
class Pose:
    """Sensor pose: centre [m], heading [deg] (sensor x axis from world x, CCW), tilt [deg]
    about the horizontal axis perpendicular to the sensor-frame azimuth tilt_dir_deg."""
    x: float
    y: float
    z: float = 0.0
    heading_deg: float = 0.0
    tilt_deg: float = 0.0
    tilt_dir_deg: float = 0.0


def _rot(axis, ang):
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(ang) * k + (1 - np.cos(ang)) * (k @ k)


def sensor_rotation(pose: Pose) -> np.ndarray:
    """Rotation matrix sensor -> world (3, 3)."""
    rz = _rot([0, 0, 1], np.deg2rad(pose.heading_deg))
    if pose.tilt_deg == 0.0:
        return rz
    a = np.deg2rad(pose.tilt_dir_deg + 90.0)
    return rz @ _rot([np.cos(a), np.sin(a), 0.0], np.deg2rad(pose.tilt_deg))


def sensor_direction(pose: Pose, points: np.ndarray):
    """Sensor-frame (azimuth, elevation) [deg] and distance [m] of world points (P, 3)."""
    d = np.atleast_2d(np.asarray(points, dtype=np.float64)) - np.array([pose.x, pose.y, pose.z])
    r = np.linalg.norm(d, axis=1)
    if np.any(r <= 0):
        raise ValueError("a source coincides with the sensor")
    ds = (d / r[:, None]) @ sensor_rotation(pose)      # R^T d for each row
    az = np.rad2deg(np.arctan2(ds[:, 1], ds[:, 0]))
    el = np.rad2deg(np.arcsin(np.clip(ds[:, 2], -1.0, 1.0)))
    return az, el, r


def image_source(beacon: Beacon, surf: Surface, pose: Pose) -> Optional[np.ndarray]:
    """Mirror image (3,) of the beacon in the panel if the specular path hits it, else None."""
    p0 = np.array([surf.x0, surf.y0])
    t = np.array([surf.x1, surf.y1]) - p0
    nrm = np.array([-t[1], t[0]]) / np.linalg.norm(t)
    b = np.array([beacon.x, beacon.y])
    s = np.array([pose.x, pose.y])
    db, ds = (b - p0) @ nrm, (s - p0) @ nrm
    if db * ds <= 0:          # not on the same side: no specular path
        return None
    bi = b - 2 * db * nrm
    # intersection of segment s -> bi with the panel line
    u = ds / (ds - (bi - p0) @ nrm)
    q = s + u * (bi - s)
    w = (q - p0) @ t / (t @ t)
    if not 0.0 <= w <= 1.0:
        return None
    return np.array([bi[0], bi[1], beacon.z])


def amplitudes(arr: PcpaArray, pose: Pose, beacons: Sequence[Beacon],
               surfaces: Sequence[Surface] = ()) -> np.ndarray:
    """Noise-free tone amplitude of every beacon on every channel, shape (K, N).

    Direct path power / r**2 * S_n plus, for each surface that gives a specular path,
    reflectance * power / r_image**2 * S_n(image direction). Tone intensities add in phase
    (path differences are far below the modulation wavelength).
    """
    out = np.zeros((len(beacons), arr.n))
    for k, b in enumerate(beacons):
        srcs = [(np.array([b.x, b.y, b.z]), 1.0)]
        for s in surfaces:
            img = image_source(b, s, pose)
            if img is not None:
                srcs.append((img, s.reflectance))
        for p, att in srcs:
            az, el, r = sensor_direction(pose, p)
            out[k] += att * b.power / r[0] ** 2 * arr.response(az[0], el[0])
    return out


def true_bearings(pose: Pose, beacons: Sequence[Beacon]) -> np.ndarray:
    """Sensor-frame bearing of each beacon for an untilted sensor, in [-180, 180) [deg]."""
    return np.array([wrap_deg(np.rad2deg(np.arctan2(b.y - pose.y, b.x - pose.x)) - pose.heading_deg)
                     for b in beacons])


def add_amplitude_noise(amps: np.ndarray, sigma, rng: np.random.Generator) -> np.ndarray:
    """Amplitudes (K, N) plus white Gaussian noise of std sigma (scalar or (K, 1)).

    Models the amplitude estimate of a tone in white noise at high SNR; the result stays
    signed (an amplitude estimator may return small negative values after noise removal).
    """
    return amps + np.asarray(sigma) * rng.standard_normal(amps.shape)


# --------------------------------------------------------------------------- ADC level
def sample_times(n_samples: int, n_ch: int, fs: float, mux: bool) -> np.ndarray:
    """Sample instants (n_samples, n_ch) [s]: a multiplexed ADC converts channel c at
    i/fs + c/(n_ch*fs) (one converter at n_ch*fs); otherwise all channels at i/fs."""
    t = np.arange(n_samples)[:, None] / fs
    if mux:
        t = t + np.arange(n_ch)[None, :] / (n_ch * fs)
    return np.broadcast_to(t, (n_samples, n_ch))


def adc_samples(amps: np.ndarray, freqs_hz: Sequence[float], fs: float, n_samples: int,
                lsb_per_unit: float, mux: bool = True, noise_lsb: float = 0.0,
                rng: Optional[np.random.Generator] = None, phases=None) -> np.ndarray:
    """Signed 12-bit samples (n_samples, N) of the AC-coupled photodiode channels.

    Channel c carries sum_k amps[k, c] * lsb_per_unit * sin(2 pi f_k t + phase_k) (the
    modulated part of each beacon's intensity) plus white noise of std noise_lsb, rounded and
    clamped to -2048..2047. fs is the rate per channel; see sample_times for mux.
    """
    amps = np.asarray(amps, dtype=np.float64)
    k, n_ch = amps.shape
    if len(freqs_hz) != k:
        raise ValueError("one frequency per beacon")
    if any(f <= 0 or f >= fs / 2 for f in freqs_hz):
        raise ValueError(f"beacon frequencies must be in (0, fs/2 = {fs / 2:g} Hz)")
    rng = rng if rng is not None else np.random.default_rng(0)
    if phases is None:
        phases = rng.uniform(0, 2 * np.pi, size=k)
    t = sample_times(n_samples, n_ch, fs, mux)
    x = np.zeros((n_samples, n_ch))
    for j in range(k):
        x += amps[j] * lsb_per_unit * np.sin(2 * np.pi * freqs_hz[j] * t + phases[j])
    if noise_lsb > 0:
        x += noise_lsb * rng.standard_normal(x.shape)
    return np.clip(np.rint(x), ADC_MIN, ADC_MAX).astype(np.int64)


def dft_amplitudes(x: np.ndarray, freqs_hz: Sequence[float], fs: float, mux: bool = True) -> np.ndarray:
    """Sine amplitude [LSB] of each frequency on each channel, shape (K, N), by a single-bin
    DFT at the true sample instants (exact for whole periods; the mux skew only moves the
    phase)."""
    x = np.asarray(x, dtype=np.float64)
    t = sample_times(x.shape[0], x.shape[1], fs, mux)
    return np.stack([2.0 / x.shape[0] * np.abs(np.sum(x * np.exp(-2j * np.pi * f * t), axis=0))
                     for f in freqs_hz])
