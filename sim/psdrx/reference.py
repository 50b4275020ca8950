"""Float reference receiver: the golden model of the HDL and of the C application.

Tone path (shaped like the RTL): boxcar decimator (mean of `decim` ADC samples) ->
Butterworth band-pass per tone (order `order`, i.e. order/2 biquads, bandwidth bw_hz, at
fs/decim) -> mean of squares over windows of `window` ADC samples every `hop` -> in-band noise
floor from a reference band at noise_hz (same filter shape) -> RMS with the floor removed.

Gold path: I/Q mixing with the carrier (phase referenced to ADC sample 0), per-period DC
removal, integrate-and-dump to half chips, circular correlation with the replica over all 2N
half-chip lags on the sum of the four channels (via FFT), non-coherent magnitude over
`periods`, peak with parabolic sub-half-chip interpolation, per-electrode magnitude at the
peak lag, detection metrics.

solve(): electrical calibration -> eq 1-2 -> undistort -> AoA (eq 3-4) -> plane (eq 14-17),
exactly the C application's chain.  Units: LSB, mm, rad, Hz, s.
"""

from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np
from scipy import signal

from . import gold_codes
from . import psd
from .calib import (band_noise_ratios, decimated_noise_psd, electrical, remove_noise_floor,
                    tone_unmix)
from .geometry import Lens, Plane, aoa, intersect_plane, undistort
from .plan import BW_HZ, CARRIER_HZ, DECIM, FS_HZ, NOISE_HZ, SAMPLES_PER_CHIP, TONES_HZ


# --------------------------------------------------------------------------- tone path
@dataclass(frozen=True)
class ToneConfig:
    """fs_hz ADC rate; decim boxcar factor; freqs_hz tone bands; bw_hz band-pass width;
    order band-pass order (even: order/2 biquads); window, hop, skip in ADC samples (multiples
    of decim; hop None = window; skip = samples ignored before the first window, the filters
    still run over them); noise_hz reference band centre (None: no floor removal); unmix:
    remove the bands' leakage into each other and into the reference band with the floor
    (leak(), psdrx.calib.tone_unmix, as the application does with run.tone_leak), False:
    the floor subtraction alone."""
    fs_hz: float = FS_HZ
    decim: int = DECIM
    freqs_hz: Tuple[float, ...] = TONES_HZ
    bw_hz: float = BW_HZ
    order: int = 4
    window: int = 100_000
    hop: Optional[int] = None
    skip: int = 0
    noise_hz: Optional[float] = NOISE_HZ
    unmix: bool = True

    def __post_init__(self):
        if self.decim < 1 or int(self.decim) != self.decim:
            raise ValueError(f"ToneConfig: decim must be a positive integer, got {self.decim}")
        if self.order < 2 or self.order % 2:
            raise ValueError(f"ToneConfig: band-pass order must be even and >= 2, got {self.order}")
        hop = self.window if self.hop is None else self.hop
        for name, v in (("window", self.window), ("hop", hop), ("skip", self.skip)):
            if v < 0 or v % self.decim:
                raise ValueError(f"ToneConfig: {name}={v} must be a non-negative multiple of "
                                 f"decim={self.decim}")
        if self.window <= 0 or hop <= 0:
            raise ValueError("ToneConfig: window and hop must be positive")
        fd = self.fs_hz / self.decim
        bands = list(self.freqs_hz) + ([self.noise_hz] if self.noise_hz is not None else [])
        if not bands:
            raise ValueError("ToneConfig: no tone frequency")
        for f in bands:
            if not (self.bw_hz / 2 < f < fd / 2 - self.bw_hz / 2):
                raise ValueError(f"ToneConfig: band {f} Hz +- {self.bw_hz / 2} Hz does not fit in "
                                 f"(0, {fd / 2}) Hz at the decimated rate")

    @property
    def fs_dec(self):
        return self.fs_hz / self.decim

    @property
    def hop_samples(self):
        return self.window if self.hop is None else self.hop

    def sos(self, f_hz):
        """Band-pass second-order sections (order/2, 6) centred on f_hz at fs_dec."""
        return signal.butter(self.order // 2, [f_hz - self.bw_hz / 2, f_hz + self.bw_hz / 2],
                             btype="bandpass", fs=self.fs_dec, output="sos")

    def decim_gain(self, f_hz):
        """|H| of the boxcar decimator (mean of decim samples) at f_hz."""
        x = np.pi * f_hz / self.fs_hz
        return abs(np.sin(self.decim * x) / (self.decim * np.sin(x))) if x else 1.0

    def band_gain(self, f_hz, f_eval=None):
        """|H| of the band-pass of band f_hz at f_eval (default f_hz)."""
        _, h = signal.sosfreqz(self.sos(f_hz), worN=[f_hz if f_eval is None else f_eval],
                               fs=self.fs_dec)
        return float(abs(h[0]))

    def leak(self):
        """Power gain of each band's band-pass (the tone bands, then the reference band if
        any) at each tone band's frequency relative to that band's own, (rows, n_bands): the
        matrix psdrx.calib.tone_unmix inverts (the decimator's gain is common and cancels)."""
        rows = list(self.freqs_hz) + ([self.noise_hz] if self.noise_hz is not None else [])
        g = np.array([[self.band_gain(b, f) ** 2 for f in self.freqs_hz] for b in rows])
        out = g / np.diag(g[:len(self.freqs_hz)])[None, :]
        out[np.arange(len(self.freqs_hz)), np.arange(len(self.freqs_hz))] = 1.0
        return out

    def noise_k(self, n=1 << 14):
        """Noise power of each tone band relative to the noise-reference band for white ADC
        noise: the boxcar decimator's aliased noise spectrum (its droop differs between the
        bands) weighted by each band-pass, (n_bands,).  Requires noise_hz."""
        if self.noise_hz is None:
            raise ValueError("ToneConfig.noise_k: no noise-reference band (noise_hz None)")
        f = (np.arange(n) + 0.5) * (self.fs_dec / 2) / n
        psd = decimated_noise_psd(f, self.fs_hz, self.decim, order=1)
        resp = [signal.sosfreqz(self.sos(b), worN=f, fs=self.fs_dec)[1]
                for b in list(self.freqs_hz) + [self.noise_hz]]
        return band_noise_ratios(resp, f, psd)


def decimate(adc, decim, chunk=1 << 20):
    """Boxcar decimator: mean of each block of `decim` samples, (n // decim, 4) float64."""
    adc = np.asarray(adc)
    if adc.ndim != 2 or adc.shape[1] != 4:
        raise ValueError(f"expected ADC samples of shape (n, 4), got {adc.shape}")
    m = adc.shape[0] // decim
    out = np.empty((m, 4))
    step = max(1, chunk // decim)
    for j in range(0, m, step):
        k = min(step, m - j)
        blk = adc[j * decim:(j + k) * decim].astype(np.float64)
        out[j:j + k] = blk.reshape(k, decim, 4).mean(axis=1)
    if not np.all(np.isfinite(out)):
        raise ValueError("non-finite ADC samples (NaN or inf)")
    return out


def tone_amplitudes(adc, cfg=ToneConfig()):
    """Per-window tone amplitudes of the four channels.

    adc (n, 4) ADC samples (int or float).  Returns dict with
      ms      (n_win, n_bands, 4) mean square of each band-pass output [LSB^2]
      floor   (n_win, 4) mean square of the noise reference band [LSB^2] (zeros if none)
      k_floor (n_bands,) noise-power gain of each band relative to the reference band
      ms_net  (n_win, n_bands, 4) the bands' own mean squares: the leakage and the floor
              unmixed (cfg.unmix), else remove_noise_floor(ms, k_floor * floor)
      amp     (n_win, n_bands, 4) peak tone amplitude at the ADC input [LSB]:
              sqrt(2 ms_net) / (|H_decim(f)| |H_band(f)|)
      amp_raw same without floor removal; freqs_hz (n_bands,); t_s (n_win,) window centres.
    Raises ValueError for a record shorter than skip + window or non-finite samples."""
    adc = np.asarray(adc)
    if adc.ndim != 2 or adc.shape[1] != 4:
        raise ValueError(f"tone_amplitudes: expected ADC samples (n, 4), got {adc.shape}")
    n = adc.shape[0]
    if n < cfg.skip + cfg.window:
        raise ValueError(f"tone_amplitudes: record of {n} samples is shorter than skip + window "
                         f"= {cfg.skip + cfg.window}")
    d = decimate(adc, cfg.decim)
    n_win = (n - cfg.skip - cfg.window) // cfg.hop_samples + 1
    wd = cfg.window // cfg.decim
    hd = cfg.hop_samples // cfg.decim
    sd = cfg.skip // cfg.decim
    starts = sd + hd * np.arange(n_win)

    def win_ms(f):
        y = signal.sosfilt(cfg.sos(f), d, axis=0)
        c = np.concatenate([np.zeros((1, 4)), np.cumsum(y * y, axis=0)])
        return (c[starts + wd] - c[starts]) / wd

    freqs = np.asarray(cfg.freqs_hz, dtype=float)
    ms = np.stack([win_ms(f) for f in freqs], axis=1)
    if cfg.noise_hz is not None:
        floor = win_ms(cfg.noise_hz)
        k = cfg.noise_k()
    else:
        floor = np.zeros((n_win, 4))
        k = np.zeros(len(freqs))
    nb = len(freqs)
    if cfg.unmix:
        L = cfg.leak()
        if cfg.noise_hz is not None:
            U = np.array(tone_unmix(L.tolist(), list(k), True))
            y = np.einsum("ij,wjc->wic", U, np.concatenate([ms, floor[:, None, :]], axis=1))
        else:
            L = np.vstack([L, np.zeros((1, nb))])
            U = np.array(tone_unmix(L.tolist(), [0.0] * nb, False))
            y = np.einsum("ij,wjc->wic", U, ms)
        if not np.all(np.isfinite(y)):
            raise ValueError("tone_amplitudes: non-finite input")
        ms_net = np.maximum(y[:, :nb], 0.0)
    else:
        ms_net = remove_noise_floor(ms, k[None, :, None] * floor[:, None, :])
    g = np.array([cfg.decim_gain(f) * cfg.band_gain(f) for f in freqs])
    amp = np.sqrt(2 * ms_net) / g[None, :, None]
    amp_raw = np.sqrt(2 * ms) / g[None, :, None]
    t = (starts * cfg.decim + cfg.window / 2) / cfg.fs_hz
    return dict(ms=ms, floor=floor, k_floor=k, ms_net=ms_net, amp=amp, amp_raw=amp_raw,
                freqs_hz=freqs, t_s=t)


# --------------------------------------------------------------------------- Gold path
@dataclass(frozen=True)
class GoldConfig:
    """fs_hz ADC rate; carrier_hz; codes ((n, index), ...); samples_per_chip (200);
    periods: code periods integrated (non-coherently); skip: ADC samples ignored at the
    start; min_peak_to_second: detection threshold on peak / second peak (outside +-1 chip);
    dc_removal: subtract each channel's mean per code period before mixing."""
    fs_hz: float = FS_HZ
    carrier_hz: float = CARRIER_HZ
    codes: Tuple[Tuple[int, int], ...] = ((10, 3),)
    samples_per_chip: int = SAMPLES_PER_CHIP
    periods: int = 1
    skip: int = 0
    min_peak_to_second: float = 2.0
    dc_removal: bool = True

    def __post_init__(self):
        if self.samples_per_chip < 2 or self.samples_per_chip % 2:
            raise ValueError("GoldConfig: samples_per_chip must be even and >= 2")
        if self.periods < 1:
            raise ValueError("GoldConfig: periods must be >= 1")
        if not self.codes:
            raise ValueError("GoldConfig: no code")
        for n, i in self.codes:
            gold_codes.code(n, i)


def _circ_dist(a, b, m):
    d = np.abs(a - b) % m
    return np.minimum(d, m - d)


def gold_correlate(adc, cfg=GoldConfig()):
    """Gold correlation of the four channels over every half-chip code phase.

    adc (n, 4) with n >= skip + periods * N * samples_per_chip for the longest code.
    Returns dict of arrays with a leading axis over cfg.codes:
      corr        (n_codes, 2N) non-coherent magnitude of the sum-channel correlation
                  (list, as N may differ between codes)
      lag_half    (n_codes,) int peak lag [half chips]: the code started at this half chip
      code_phase_chips (n_codes,) interpolated peak lag [chips] (parabolic)
      peak        (n_codes, 4) per-electrode correlation magnitude at the peak lag
      floor       (n_codes, 4) mean squared per-electrode magnitude off the peak (> 2 chips)
      amp         (n_codes, 4) per-electrode amplitude [LSB of the carrier peak]:
                  sqrt(max(peak^2 - floor, 0)) / (samples_per_chip/2 * N)
      peak_to_second, peak_to_mean (n_codes,), detected (n_codes,) bool."""
    adc = np.asarray(adc)
    if adc.ndim != 2 or adc.shape[1] != 4:
        raise ValueError(f"gold_correlate: expected ADC samples (n, 4), got {adc.shape}")
    spc = cfg.samples_per_chip
    half = spc // 2
    res = {k: [] for k in ("corr", "lag_half", "code_phase_chips", "peak", "floor", "amp",
                           "peak_to_second", "peak_to_mean", "detected")}
    for n, idx in cfg.codes:
        N = gold_codes.length(n)
        per = N * spc
        need = cfg.skip + cfg.periods * per
        if adc.shape[0] < need:
            raise ValueError(f"gold_correlate: code n={n} needs {need} samples, got {adc.shape[0]}")
        x = adc[cfg.skip:need].astype(np.float64).reshape(cfg.periods, per, 4)
        if not np.all(np.isfinite(x)):
            raise ValueError("gold_correlate: non-finite ADC samples (NaN or inf)")
        if cfg.dc_removal:
            x = x - x.mean(axis=1, keepdims=True)
        k = cfg.skip + np.arange(cfg.periods * per).reshape(cfg.periods, per)
        lo = np.exp(-2j * np.pi * cfg.carrier_hz / cfg.fs_hz * k)
        z = (x * lo[..., None]).reshape(cfg.periods, 2 * N, half, 4).sum(axis=2)
        rep = np.repeat(gold_codes.symbols(n, idx), 2)
        Fr = np.conj(np.fft.fft(rep))
        C = np.fft.ifft(np.fft.fft(z, axis=1) * Fr[None, :, None], axis=1)  # (p, 2N, 4)
        Cs = np.fft.ifft(np.fft.fft(z.sum(axis=2), axis=1) * Fr[None, :], axis=1)
        mag = np.sqrt(np.mean(np.abs(Cs) ** 2, axis=0))
        mag_c2 = np.mean(np.abs(C) ** 2, axis=0)                            # (2N, 4)
        M = 2 * N
        l0 = int(np.argmax(mag))
        m0, mm, mp = mag[l0], mag[(l0 - 1) % M], mag[(l0 + 1) % M]
        den = mm - 2 * m0 + mp
        delta = 0.5 * (mm - mp) / den if den < 0 else 0.0
        lags = np.arange(M)
        off = _circ_dist(lags, l0, M) > 2
        second = float(mag[off].max()) if np.any(off) else 0.0
        far = _circ_dist(lags, l0, M) > 4
        floor = mag_c2[far].mean(axis=0)
        peak = np.sqrt(mag_c2[l0])
        amp = np.sqrt(remove_noise_floor(peak ** 2, floor)) / (half * N)
        p2s = float(m0 / second) if second > 0 else np.inf
        p2m = float(m0 / mag.mean()) if mag.mean() > 0 else 0.0
        res["corr"].append(mag)
        res["lag_half"].append(l0)
        res["code_phase_chips"].append(((l0 + delta) % M) / 2)
        res["peak"].append(peak)
        res["floor"].append(floor)
        res["amp"].append(amp)
        res["peak_to_second"].append(p2s)
        res["peak_to_mean"].append(p2m)
        res["detected"].append(bool(m0 > 0 and p2s >= cfg.min_peak_to_second))
    out = {k: (v if k == "corr" else np.array(v)) for k, v in res.items()}
    return out


# --------------------------------------------------------------------------- solve
@dataclass(frozen=True)
class SolveConfig:
    """lens; plane (A, B, C, D) or Plane; gain, offset (4,) electrical calibration of the
    amplitudes, v = gain * (v_raw - offset) (calib.electrical; the CONFIG.json convention;
    offset 0 for band-pass amplitudes); lx_mm, ly_mm PSD active area."""
    lens: Lens = field(default_factory=Lens)
    plane: Tuple[float, float, float, float] = (0.0, 0.0, 1.0, -2500.0)
    gain: Tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    offset: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    lx_mm: float = psd.LX_MM
    ly_mm: float = psd.LY_MM
    nonlin: Optional[Tuple[float, ...]] = None   # PSD correction (calib.psd_correct), None: off
    # impact-point estimator: "eq12" (seed eq 1-2) or "ml" (psd.impact_ml: maximum likelihood
    # under the bilinear split, amplitude noise gain_c * noise_c per calibrated channel)
    estimator: str = "eq12"
    noise: Optional[Tuple[float, float, float, float]] = None   # raw amplitude noise (None: equal)


def solve_full(amplitudes, config=SolveConfig()):
    """Every stage of solve(): dict(v (...,4) calibrated, impact (...,2) measured [mm],
    impact_u (...,2) undistorted [mm], theta (...,2) [rad], pos (...,3) [mm])."""
    v = electrical(amplitudes, config.gain, config.offset)
    if config.estimator == "ml":
        sig = np.abs(np.asarray(config.gain, dtype=float)) * (
            np.ones(4) if config.noise is None else np.asarray(config.noise, dtype=float))
        x, y = psd.impact_ml(v, sig, config.lx_mm, config.ly_mm)
    elif config.estimator == "eq12":
        x, y = psd.impact_point(v, config.lx_mm, config.ly_mm)
    else:
        raise ValueError(f"solve: estimator must be 'eq12' or 'ml', got {config.estimator!r}")
    if config.nonlin is not None:
        from .calib import psd_correct
        xc, yc = psd_correct(x, y, config.nonlin, config.lx_mm, config.ly_mm)
        xu, yu = undistort(xc, yc, config.lens)
    else:
        xu, yu = undistort(x, y, config.lens)
    tx, ty = aoa(xu, yu, config.lens)
    pos = intersect_plane(tx, ty, Plane.from_tuple(config.plane))
    return dict(v=v, impact=np.stack([x, y], -1), impact_u=np.stack([xu, yu], -1),
                theta=np.stack([tx, ty], -1), pos=pos)


def solve(amplitudes, config=SolveConfig()):
    """3-D positions (..., 3) [mm, receiver frame] from electrode amplitudes (..., 4):
    electrical calibration -> eq 1-2 (or the ML estimator, config.estimator) -> undistort ->
    AoA -> plane intersection.
    Raises ValueError (from the stage concerned) for non-finite or zero-sum amplitudes, a
    non-invertible distortion, or a ray that misses the plane."""
    return solve_full(amplitudes, config)["pos"]
