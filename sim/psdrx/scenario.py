"""Scenario simulator: ADC sample streams of the four PSD channels with ground truth.

Signal chain per agent a and channel c (order [X1, X2, Y1, Y2]), at sample time t = k/fs:

    optical  P_a(t) = g_a(t) * (1 + m_a * e_a(t'))          t' = (t - delay)(1 + ppm_a 1e-6)
    split    I_ac(t) = frac_c(spot_a(t)) * P_a(t)            bilinear corner model (psd.py)
    TIA      v_c(t)  = gain_c (1 + imbalance_c) * sum_a I_ac(t) + ambient_c(t) + offset_c
    ADC      adc_c   = clip(round(v_c + n_c), -2048, 2047)   n_c ~ N(0, sigma^2) white

e_a(t') is the unit emission: sin(2 pi f t' + phi) for a tone, c(t') sin(2 pi f_c t' + phi)
for a BPSK Gold code (one chip per carrier period).  g_a is the geometric gain: Lambertian
emitter of order `lambert_m` (axis along the plane normal, towards the receiver), cos of the
incidence angle at the lens, inverse square distance, normalised so that an on-axis emitter
facing the receiver at `ref_distance_mm` gives g = Agent.power_lsb (the peak AC amplitude of
the SUM of the four channels, with m = 1, in LSB, before TIA gain).

SNR (docs/model.md): per channel, per sample, at the ADC input, before filtering,
SNR = P_s / sigma^2 with P_s = (1/4) sum_c A_c^2 / 2, A_c the AC amplitude of the reference
agent on channel c (after TIA gain), taken at the reference agent's position at t = 0.

Lengths mm, times s, frequencies Hz, ADC values LSB.
"""

from dataclasses import dataclass, field
from typing import Optional, Tuple, Union

import numpy as np

from . import gold_codes
from . import psd
from .geometry import Lens, Plane, distort, project_ideal
from .plan import FS_HZ as FS

C_MM_PER_S = 299_792_458e3


# --------------------------------------------------------------------------- emissions
@dataclass(frozen=True)
class Tone:
    """Sinusoidal intensity modulation at freq_hz (emitter clock)."""
    freq_hz: float = 50e3


@dataclass(frozen=True)
class Gold:
    """BPSK Gold code (n, index) on a carrier of carrier_hz, one chip per carrier period."""
    n: int = 10
    index: int = 3
    carrier_hz: float = 50e3

    def __post_init__(self):
        gold_codes.code(self.n, self.index)  # validates n and index


def tone(freq_hz=50e3):
    return Tone(float(freq_hz))


def gold(n=10, index=3, carrier_hz=50e3):
    return Gold(int(n), int(index), float(carrier_hz))


# --------------------------------------------------------------------------- trajectories
# Trajectories give in-plane coordinates (u, v) [mm] about Plane.origin() along
# Plane.basis(), as a function of time t [s] (array (n,) -> (n, 2)).
@dataclass(frozen=True)
class Static:
    uv_mm: Tuple[float, float] = (0.0, 0.0)

    def uv(self, t):
        t = np.asarray(t, dtype=float)
        return np.broadcast_to(np.asarray(self.uv_mm, dtype=float), t.shape + (2,)).copy()


@dataclass(frozen=True)
class Circle:
    center_mm: Tuple[float, float] = (0.0, 0.0)
    radius_mm: float = 500.0
    period_s: float = 1.0      # inf: static on the circle at phase0
    phase0_rad: float = 0.0

    def uv(self, t):
        t = np.asarray(t, dtype=float)
        w = 0.0 if not np.isfinite(self.period_s) else 2 * np.pi / self.period_s
        a = self.phase0_rad + w * t
        c = np.asarray(self.center_mm, dtype=float)
        return np.stack([c[0] + self.radius_mm * np.cos(a), c[1] + self.radius_mm * np.sin(a)], -1)


@dataclass(frozen=True)
class Grid:
    """nx x ny grid of points `spacing_mm` apart, visited row by row, `dwell_s` at each
    (jumps between points); after the last point it stays there."""
    center_mm: Tuple[float, float] = (0.0, 0.0)
    spacing_mm: float = 25.0
    nx: int = 9
    ny: int = 9
    dwell_s: float = 0.01

    def points(self):
        ix = (np.arange(self.nx) - (self.nx - 1) / 2) * self.spacing_mm
        iy = (np.arange(self.ny) - (self.ny - 1) / 2) * self.spacing_mm
        gx, gy = np.meshgrid(ix, iy)
        return np.stack([gx.ravel(), gy.ravel()], -1) + np.asarray(self.center_mm, dtype=float)

    def uv(self, t):
        return _visit(self.points(), self.dwell_s, t)


def _visit(points, dwell_s, t):
    """Position at times t when visiting `points` (k, 2) in turn, dwell_s at each (jumps
    between points); after the last point it stays there."""
    t = np.asarray(t, dtype=float)
    k = np.clip((t // dwell_s).astype(np.int64), 0, len(points) - 1)
    return points[k]


@dataclass(frozen=True)
class Points:
    """Static points (u, v) [mm] visited in turn, dwell_s at each (static tests in one record)."""
    points_mm: Tuple[Tuple[float, float], ...] = ((0.0, 0.0),)
    dwell_s: float = 0.01

    def points(self):
        return np.asarray(self.points_mm, dtype=float).reshape(-1, 2)

    def uv(self, t):
        return _visit(self.points(), self.dwell_s, t)


@dataclass(frozen=True)
class Spiral:
    """Archimedean spiral from r0_mm to r1_mm over `turns` turns in duration_s."""
    center_mm: Tuple[float, float] = (0.0, 0.0)
    r0_mm: float = 0.0
    r1_mm: float = 400.0
    turns: float = 3.0
    duration_s: float = 1.0

    def uv(self, t):
        s = np.clip(np.asarray(t, dtype=float) / self.duration_s, 0, 1)
        r = self.r0_mm + (self.r1_mm - self.r0_mm) * s
        a = 2 * np.pi * self.turns * s
        c = np.asarray(self.center_mm, dtype=float)
        return np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], -1)


@dataclass(frozen=True)
class Line:
    """Straight line from start_mm to end_mm at constant speed over duration_s."""
    start_mm: Tuple[float, float] = (-200.0, 0.0)
    end_mm: Tuple[float, float] = (200.0, 0.0)
    duration_s: float = 1.0

    def uv(self, t):
        s = np.clip(np.asarray(t, dtype=float) / self.duration_s, 0, 1)[..., None]
        a = np.asarray(self.start_mm, dtype=float)
        b = np.asarray(self.end_mm, dtype=float)
        return a + (b - a) * s


Trajectory = Union[Static, Circle, Grid, Points, Spiral, Line]


# --------------------------------------------------------------------------- scene parts
@dataclass(frozen=True)
class Receiver:
    """PSD + lens + TIA + ADC.  tia_gain, imbalance, offset_lsb: per channel (4,).

    Bench error sources (docs/model.md, "Bench error sources"; all off by default):
    lens carries the true intrinsics (focal length error, principal point, k1, k2, p1, p2;
    psdrx.workbench.draw_lens draws a device); sheet: psd.Sheet, the PSD's position nonlinearity
    (None: the ideal bilinear split); spot_radius_mm: radius of the defocus blur disc of the
    spot on the sensor (psd.defocus_blur_radius_mm; it shifts the response only on a
    nonlinear sheet)."""
    lens: Lens = field(default_factory=Lens)
    lx_mm: float = psd.LX_MM
    ly_mm: float = psd.LY_MM
    tia_gain: Tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    imbalance: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    offset_lsb: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    adc_bits: int = 12
    fs_hz: float = FS
    quantize: bool = True          # False: keep the float ADC input (noise-free studies)
    sheet: Optional[psd.Sheet] = None
    spot_radius_mm: float = 0.0

    def split(self, x_mm, y_mm):
        """Electrode fractions (..., 4) of a spot at the (lens-distorted) sensor point."""
        if self.sheet is None:
            return psd.electrode_split(x_mm, y_mm, self.lx_mm, self.ly_mm)
        return self.sheet.split(x_mm, y_mm, self.spot_radius_mm)

    def gains(self):
        """Effective per-channel gain (4,) = tia_gain * (1 + imbalance)."""
        g = np.asarray(self.tia_gain, dtype=float) * (1 + np.asarray(self.imbalance, dtype=float))
        if g.shape != (4,) or not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise ValueError(f"Receiver: per-channel gains must be 4 positive values, got {g}")
        return g

    def offsets(self):
        o = np.asarray(self.offset_lsb, dtype=float)
        if o.shape != (4,) or not np.all(np.isfinite(o)):
            raise ValueError(f"Receiver: offset_lsb must be 4 finite values, got {o}")
        return o

    @property
    def adc_min(self):
        return -(1 << (self.adc_bits - 1))

    @property
    def adc_max(self):
        return (1 << (self.adc_bits - 1)) - 1


@dataclass(frozen=True)
class Agent:
    """One IRED emitter moving on the plane.

    emission: Tone or Gold.  power_lsb: peak AC amplitude of the sum of the four channels for
    an on-axis emitter facing the receiver at ref_distance_mm (before TIA gain).  mod_depth:
    m in P0 (1 + m e(t)).  clock_ppm: emitter clock offset.  phase_rad: carrier phase (None:
    uniform random).  code_offset_chips: Gold code phase at t = 0 in chips (None: random).
    occlusions: intervals ((t0, t1), ...) [s] during which the emitter is blocked (the fault
    case "agent occluded"): the light fades out linearly over [t0, t0 + occlusion_edge_s],
    none reaches the receiver until t1 - occlusion_edge_s, and it fades back in until t1 (an
    occluder crossing the emitter's lens; occlusion_edge_s = 0: a hard edge).
    """
    emission: Union[Tone, Gold] = field(default_factory=Tone)
    trajectory: Trajectory = field(default_factory=Static)
    power_lsb: float = 1000.0
    mod_depth: float = 1.0
    clock_ppm: float = 0.0
    phase_rad: Optional[float] = None
    code_offset_chips: Optional[float] = None
    lambert_m: float = 1.0
    ref_distance_mm: float = 1000.0
    name: str = ""
    occlusions: Tuple[Tuple[float, float], ...] = ()
    occlusion_edge_s: float = 1e-3

    def visible(self, t):
        """Fraction of the emitter's light not occluded at times t (n,) [s] -> float (n,) in
        [0, 1] (1: not occluded)."""
        t = np.asarray(t, dtype=float)
        vis = np.ones(t.shape)
        e = self.occlusion_edge_s
        for t0, t1 in self.occlusions:
            if e > 0:
                f = np.clip(np.maximum(t0 + e - t, t - (t1 - e)) / e, 0.0, 1.0)
            else:
                f = np.where((t >= t0) & (t < t1), 0.0, 1.0)
            vis = np.minimum(vis, f)
        return vis


@dataclass(frozen=True)
class Ambient:
    """Ambient light per channel (LSB at the ADC input): DC plus mains flicker at
    flicker_hz (100 Hz) and its harmonics (relative amplitudes of 2f, 3f, ...)."""
    dc_lsb: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    flicker_lsb: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    flicker_hz: float = 100.0
    harmonics: Tuple[float, ...] = (0.3, 0.1)


@dataclass(frozen=True)
class Flash:
    """A strong ambient light pulse (e.g. a camera flash or sunlight through a door) adding
    level_lsb per channel at the ADC input for t0_s <= t < t1_s: large enough, it drives the
    lanes to the rails (the fault case "ADC saturation", FLAGS.ADC_SAT in the PL)."""
    t0_s: float
    t1_s: float
    level_lsb: Tuple[float, float, float, float] = (4000.0, 4000.0, 4000.0, 4000.0)


@dataclass(frozen=True)
class Noise:
    """White Gaussian noise at snr_db for agent number ref_agent (None: no noise)."""
    snr_db: Optional[float] = 30.0
    ref_agent: int = 0


@dataclass(frozen=True)
class Multipath:
    """Reflection of every agent on a mirror plane (receiver frame) with amplitude gain
    `gain` (besides the extra inverse-square loss of the longer path) and the path delay."""
    mirror: Plane
    gain: float = 0.1


@dataclass(frozen=True)
class Scenario:
    receiver: Receiver = field(default_factory=Receiver)
    plane: Plane = field(default_factory=lambda: Plane.tilted(2500.0))
    agents: Tuple[Agent, ...] = field(default_factory=lambda: (Agent(),))
    ambient: Ambient = field(default_factory=Ambient)
    noise: Noise = field(default_factory=Noise)
    multipath: Optional[Multipath] = None
    flashes: Tuple[Flash, ...] = ()


@dataclass
class AgentTruth:
    """Ground truth of one agent, sampled every `truth_step` ADC samples.
    t_s (m,), pos_mm (m, 3) receiver frame, uv_mm (m, 2) in-plane, impact_ideal_mm (m, 2),
    impact_mm (m, 2) measured (distorted, NaN when out of FoV), in_fov (m,) bool,
    amp_lsb (m, 4) noise-free peak AC amplitude per channel at the ADC input (after TIA
    gain; 0 out of FoV or occluded), freq_hz actual emitted (carrier) frequency, phase_rad,
    code_offset_chips (Gold), p_s_lsb2 (m,) the agent's P_s of the SNR definition and
    visible (m,) fraction of the light not occluded (Agent.occlusions) at t_s."""
    t_s: np.ndarray
    pos_mm: np.ndarray
    uv_mm: np.ndarray
    impact_ideal_mm: np.ndarray
    impact_mm: np.ndarray
    in_fov: np.ndarray
    amp_lsb: np.ndarray
    p_s_lsb2: np.ndarray
    freq_hz: float
    phase_rad: float
    code_offset_chips: Optional[float]
    visible: Optional[np.ndarray] = None


@dataclass
class Record:
    """adc int16 (n, 4) ADC codes; fs [Hz]; truth list of AgentTruth; sigma_lsb noise std;
    snr_db as requested; n_clipped per channel (4,); analog float (n, 4) ADC input before
    quantisation (only with keep_analog=True)."""
    adc: np.ndarray
    fs: float
    truth: list
    sigma_lsb: float
    snr_db: Optional[float]
    n_clipped: np.ndarray
    analog: Optional[np.ndarray] = None


# --------------------------------------------------------------------------- physics
def _geometry(agent, t, sc):
    """Positions and per-channel noise-free AC amplitudes of `agent` at times t (m,)."""
    rx = sc.receiver
    plane = sc.plane
    uv = agent.trajectory.uv(t)
    P = plane.to_frame(uv)
    amp, xu, yu, xm, ym, fov = _optics(P, plane.normal, agent, rx)
    return uv, P, amp, np.stack([xu, yu], -1), np.stack([xm, ym], -1), fov


def _optics(P, emitter_axis_away, agent, rx):
    """Geometric gain and electrode split for emitters at P (m, 3)."""
    P = np.atleast_2d(P)
    d = np.linalg.norm(P, axis=-1)
    front = P[:, 2] > 0
    Psafe = np.where(front[:, None], P, np.array([0.0, 0.0, 1.0]))
    xu, yu = project_ideal(Psafe, rx.lens)
    xm, ym = distort(xu, yu, rx.lens)
    fov = front & psd.on_area(xm, ym, rx.lx_mm, rx.ly_mm)
    # Emitter axis: plane normal pointing towards the receiver (the receiver is on the side
    # -normal*D... i.e. n.P + D has the sign of the emitter side; use direction to origin).
    to_rx = -P / np.maximum(d, 1e-300)[:, None]
    ax = np.asarray(emitter_axis_away, dtype=float)
    ax = ax if np.mean(to_rx @ ax) > 0 else -ax
    cos_e = np.clip(to_rx @ ax, 0.0, 1.0)
    cos_r = np.clip(P[:, 2] / np.maximum(d, 1e-300), 0.0, 1.0)
    g = agent.power_lsb * cos_e ** agent.lambert_m * cos_r * (agent.ref_distance_mm / d) ** 2
    frac = np.zeros(P.shape[:-1] + (4,))
    if np.any(fov):
        frac[fov] = rx.split(xm[fov], ym[fov])
    amp = (g * agent.mod_depth)[:, None] * frac * rx.gains()
    xm = np.where(fov, xm, np.nan)
    ym = np.where(fov, ym, np.nan)
    return amp, xu, yu, xm, ym, fov


def _emission(agent, em_t, phase, code_off, chips_cache):
    """Unit emission e(t') (values in [-1, 1]) at emitter times em_t (n,)."""
    if isinstance(agent.emission, Tone):
        return np.sin(2 * np.pi * agent.emission.freq_hz * em_t + phase)
    cyc = agent.emission.carrier_hz * em_t + code_off
    sym = chips_cache
    idx = np.floor(cyc).astype(np.int64) % sym.size
    return sym[idx] * np.sin(2 * np.pi * (cyc - np.floor(cyc)) + phase)


def _resolve_phases(agents, rng):
    out = []
    for a in agents:
        ph = a.phase_rad
        if ph is None:
            ph = float(rng.uniform(0, 2 * np.pi))
        co = None
        if isinstance(a.emission, Gold):
            co = a.code_offset_chips
            if co is None:
                co = float(rng.uniform(0, gold_codes.length(a.emission.n)))
        out.append((ph, co))
    return out


def _validate(sc):
    if not sc.agents:
        raise ValueError("Scenario: at least one agent is required")
    for a in sc.agents:
        if not np.isfinite(a.power_lsb) or a.power_lsb < 0:
            raise ValueError(f"Agent {a.name!r}: power_lsb must be finite and >= 0")
        if abs(a.clock_ppm) > 1000:
            raise ValueError(f"Agent {a.name!r}: clock_ppm {a.clock_ppm} out of range")
        if not (0 < a.mod_depth <= 1):
            raise ValueError(f"Agent {a.name!r}: mod_depth must be in (0, 1]")
        for iv in a.occlusions:
            if (len(iv) != 2 or not all(np.isfinite(iv)) or not np.isfinite(a.occlusion_edge_s)
                    or a.occlusion_edge_s < 0 or not iv[0] + 2 * a.occlusion_edge_s <= iv[1]):
                raise ValueError(f"Agent {a.name!r}: occlusions must be (t0, t1) [s] with "
                                 f"t0 + 2 occlusion_edge_s <= t1, got {iv} (edge "
                                 f"{a.occlusion_edge_s} s)")
    for fl in sc.flashes:
        if not (np.isfinite(fl.t0_s) and np.isfinite(fl.t1_s) and fl.t0_s < fl.t1_s):
            raise ValueError(f"Flash: need t0_s < t1_s [s], got {fl.t0_s}, {fl.t1_s}")
        lv = np.asarray(fl.level_lsb, dtype=float)
        if lv.shape != (4,) or not np.all(np.isfinite(lv)):
            raise ValueError(f"Flash: level_lsb must be 4 finite values, got {fl.level_lsb}")
    if sc.noise.snr_db is not None:
        if not np.isfinite(sc.noise.snr_db):
            raise ValueError("Noise: snr_db must be finite (or None for no noise)")
        if not (0 <= sc.noise.ref_agent < len(sc.agents)):
            raise ValueError(f"Noise: ref_agent {sc.noise.ref_agent} is not an agent index")
    sc.receiver.gains()
    sc.receiver.offsets()


def reference_power(sc):
    """P_s [LSB^2] of the reference agent at t = 0 (SNR definition)."""
    a = sc.agents[sc.noise.ref_agent]
    _, _, amp, _, _, fov = _geometry(a, np.zeros(1), sc)
    return float(np.mean(amp[0] ** 2) / 2)


def noise_sigma(sc):
    """Noise standard deviation [LSB] implied by the scenario's SNR (0 without noise).
    Raises ValueError when the reference agent has no signal (out of FoV or zero power)."""
    if sc.noise.snr_db is None:
        return 0.0
    ps = reference_power(sc)
    if ps <= 0:
        raise ValueError("Noise: the reference agent has no signal at t = 0 (out of the field "
                         "of view or zero power): SNR undefined")
    return float(np.sqrt(ps / 10 ** (sc.noise.snr_db / 10)))


def simulate_chunks(sc, n_samples, seed=0, chunk=1 << 18, truth_step=1000):
    """Generator of (start, adc_chunk int16 (m, 4), analog_chunk float (m, 4)) plus, at the
    end, the truth: yields ('truth', truth_list, sigma, phases). Memory bounded by `chunk`."""
    _validate(sc)
    rx = sc.receiver
    rng = np.random.default_rng(seed)
    phases = _resolve_phases(sc.agents, rng)
    sigma = noise_sigma(sc)
    fs = rx.fs_hz
    gains_off = rx.offsets()
    amb = sc.ambient
    dc = np.broadcast_to(np.asarray(amb.dc_lsb, dtype=float), (4,))
    fl = np.broadcast_to(np.asarray(amb.flicker_lsb, dtype=float), (4,))
    chips = []
    for a in sc.agents:
        chips.append(gold_codes.symbols(a.emission.n, a.emission.index)
                     if isinstance(a.emission, Gold) else None)
    # Geometry on a coarse grid (every truth_step samples), interpolated linearly.
    n_truth = int(np.ceil(n_samples / truth_step)) + 1
    t_truth = np.arange(n_truth) * truth_step / fs
    geo = [_geometry(a, t_truth, sc) for a in sc.agents]
    mp = []
    if sc.multipath is not None:
        m = sc.multipath.mirror
        for a, gm in zip(sc.agents, geo):
            P = gm[1]
            img = P - 2 * (m.distance(P))[:, None] * m.normal
            ampi = _optics(img, sc.plane.normal, a, rx)[0] * sc.multipath.gain
            # Reflection seen from the receiver: Lambertian factor taken as the direct one.
            delay = (np.linalg.norm(img, axis=-1) - np.linalg.norm(P, axis=-1)) / C_MM_PER_S
            mp.append((ampi, delay))
    n_clip = np.zeros(4, dtype=np.int64)
    for start in range(0, n_samples, chunk):
        m_ = min(chunk, n_samples - start)
        k = np.arange(start, start + m_)
        t = k / fs
        v = np.empty((m_, 4))
        v[:] = dc + gains_off
        if np.any(fl != 0):
            fw = np.sin(2 * np.pi * amb.flicker_hz * t)
            for h, r in enumerate(amb.harmonics, start=2):
                fw = fw + r * np.sin(2 * np.pi * h * amb.flicker_hz * t)
            v += fw[:, None] * fl
        for fl_ in sc.flashes:
            on = (t >= fl_.t0_s) & (t < fl_.t1_s)
            if np.any(on):
                v[on] += np.asarray(fl_.level_lsb, dtype=float)
        pos = k / truth_step
        for ai, a in enumerate(sc.agents):
            ph, co = phases[ai]
            scale = 1 + a.clock_ppm * 1e-6
            paths = [(geo[ai][2], 0.0)]
            if mp:
                paths.append((mp[ai][0], float(np.mean(mp[ai][1]))))
            for amp_tab, delay in paths:
                amp = np.empty((m_, 4))
                for c in range(4):
                    amp[:, c] = np.interp(pos, np.arange(n_truth), amp_tab[:, c])
                if a.occlusions:
                    amp *= a.visible(t - delay)[:, None]
                if not np.any(amp):
                    continue
                e = _emission(a, (t - delay) * scale, ph, co, chips[ai])
                v += amp * (1.0 / a.mod_depth + e)[:, None]
        if sigma > 0:
            v += sigma * rng.standard_normal((m_, 4))
        if rx.quantize:
            q = np.rint(v)
        else:
            q = v
        lo, hi = rx.adc_min, rx.adc_max
        n_clip += np.sum((q < lo) | (q > hi), axis=0)
        q = np.clip(q, lo, hi)
        yield start, q.astype(np.int16) if rx.quantize else np.clip(v, lo, hi), v
    truth = []
    for ai, a in enumerate(sc.agents):
        uv, P, amp, imp_i, imp_m, fov = geo[ai]
        scale = 1 + a.clock_ppm * 1e-6
        if isinstance(a.emission, Tone):
            f = a.emission.freq_hz * scale
        else:
            f = a.emission.carrier_hz * scale
        vis = a.visible(t_truth)
        amp_v = amp * vis[:, None]
        truth.append(AgentTruth(t_s=t_truth, pos_mm=P, uv_mm=uv, impact_ideal_mm=imp_i,
                                impact_mm=imp_m, in_fov=fov, amp_lsb=amp_v,
                                p_s_lsb2=np.mean(amp_v ** 2, axis=-1) / 2, freq_hz=f,
                                phase_rad=phases[ai][0], code_offset_chips=phases[ai][1],
                                visible=vis))
    yield "truth", truth, sigma, n_clip


def simulate(sc, duration_s=None, n_samples=None, seed=0, keep_analog=False, chunk=1 << 18,
             truth_step=1000):
    """Simulate the scenario: Record with adc int16 (n, 4) (float64 if receiver.quantize is
    False), truth per agent, the noise sigma used. Give duration_s or n_samples."""
    if (duration_s is None) == (n_samples is None):
        raise ValueError("simulate: give exactly one of duration_s and n_samples")
    if n_samples is None:
        n_samples = int(round(duration_s * sc.receiver.fs_hz))
    n_samples = int(n_samples)
    if n_samples <= 0:
        raise ValueError(f"simulate: n_samples must be positive, got {n_samples}")
    dtype = np.int16 if sc.receiver.quantize else np.float64
    adc = np.empty((n_samples, 4), dtype=dtype)
    analog = np.empty((n_samples, 4)) if keep_analog else None
    for item in simulate_chunks(sc, n_samples, seed=seed, chunk=chunk, truth_step=truth_step):
        if item[0] == "truth":
            _, truth, sigma, n_clip = item
            break
        start, q, v = item
        adc[start:start + len(q)] = q
        if keep_analog:
            analog[start:start + len(q)] = v
    return Record(adc=adc, fs=sc.receiver.fs_hz, truth=truth, sigma_lsb=sigma,
                  snr_db=sc.noise.snr_db, n_clipped=n_clip, analog=analog)


def point_for_impact(x_mm, y_mm, plane, lens):
    """In-plane coordinates (u, v) [mm] of the plane point whose measured (distorted) impact
    point is (x_mm, y_mm)."""
    from .geometry import aoa, intersect_plane, undistort
    xu, yu = undistort(x_mm, y_mm, lens)
    tx, ty = aoa(xu, yu, lens)
    P = intersect_plane(tx, ty, plane)
    e1, e2 = plane.basis()
    d = P - plane.origin()
    return np.stack([d @ e1, d @ e2], -1)


def quick_scenario(kind="tone", snr_db=30.0, freqs=(50e3,), codes=((10, 3),),
                   impact_mm=((1.0, -0.5),), clock_ppm=0.0):
    """The scene of quick_record (and of the tone and Gold benchmarks) as a Scenario.

    kind "tone": one agent per entry of freqs [Hz]; "gold": one per (n, index) of codes.
    impact_mm: measured impact point per agent (one entry is reused for all agents).
    clock_ppm: scalar or one per agent.  Receiver at 2.5 m above a square plane, f = 16 mm,
    ideal lens and TIA, the sum-of-four AC amplitude of each agent 800/n_agents LSB, ambient
    30 LSB DC + 10 LSB 100 Hz flicker, noise at snr_db for the first agent (None: no noise).
    """
    if kind == "tone":
        ems = [Tone(float(f)) for f in freqs]
    elif kind == "gold":
        ems = [Gold(int(n), int(i)) for n, i in codes]
    else:
        raise ValueError(f"quick_record: kind must be 'tone' or 'gold', got {kind!r}")
    na = len(ems)
    if na == 0:
        raise ValueError("quick_record: no agent (empty freqs or codes)")
    imp = [tuple(map(float, p)) for p in impact_mm]
    if len(imp) == 1:
        imp = imp * na
    if len(imp) != na:
        raise ValueError(f"quick_record: {len(imp)} impact points for {na} agents")
    ppm = np.broadcast_to(np.asarray(clock_ppm, dtype=float), (na,))
    lens = Lens()
    plane = Plane.tilted(2500.0)
    agents = []
    for i, (em, p) in enumerate(zip(ems, imp)):
        uv = point_for_impact(p[0], p[1], plane, lens)
        P = plane.to_frame(uv)
        d = np.linalg.norm(P)
        cosr = P[2] / d
        # power so that the sum-of-four AC amplitude at this point is 800/na LSB.
        pw = 800.0 / na / (cosr * cosr * (1000.0 / d) ** 2)
        agents.append(Agent(emission=em, trajectory=Static(tuple(uv)), power_lsb=pw,
                            clock_ppm=float(ppm[i]), name=f"a{i}"))
    return Scenario(receiver=Receiver(lens=lens), plane=plane, agents=tuple(agents),
                    ambient=Ambient(dc_lsb=(30.0,) * 4, flicker_lsb=(10.0,) * 4),
                    noise=Noise(snr_db=snr_db))


def quick_record(kind="tone", n_samples=100_000, snr_db=30.0, seed=0, freqs=(50e3,),
                 codes=((10, 3),), impact_mm=((1.0, -0.5),), clock_ppm=0.0):
    """ADC samples int16 (n_samples, 4) of static agents for the HDL testbenches: the scene
    of quick_scenario (same arguments) simulated for n_samples with seed."""
    sc = quick_scenario(kind, snr_db, freqs, codes, impact_mm, clock_ppm)
    return simulate(sc, n_samples=n_samples, seed=seed).adc
