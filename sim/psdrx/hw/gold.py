"""Bit-exact integer model of the Gold-code path (hdl/gold/psdrx_gold_path.v).

Everything here is plain integer numpy and mirrors the RTL word for word; docs/gold_path.md
describes the algorithm, the formats and the timing.  Units: ADC codes (LSB) in, integer
words out.  Shapes are given in each docstring; G = number of half chips, N = 2^n - 1.

Chain (per ADC sample i, channel c):
  x      = clamp(adc, -2048, 2047)                               12 bit (sticky flag)
  x_dc   = x - mean of the previous 2^DC_LOG2-sample block        13 bit (first block: 0)
  I, Q   = sum over a half chip (SPH samples) of x_dc*LO_cos, x_dc*LO_sin
           LO = integer parabola table of period 2*SPH (amplitude 127), index i mod 2*SPH
  h      = sat16(acc >> FE_SHIFT)                                 16 bit per half chip
  w[g]   = h[g-1] + h[g]   (one full carrier period, DC cancels)  17 bit
  y[g]   = sat8((sum_c w_c[g]) >> acq_shift)                      8 bit, acquisition input
Period r = half chips [G_r, G_r + 2N).  Window g = G_r + 2m + phi (m < N chips, phi = 0/1):
  A_phi[l] = sum_m c[(m - l) mod N] * y[G_r + 2m + phi]           18 bit, I and Q
  P[tau]   = A_I^2 + A_Q^2 at tau = 2l + phi                      36 bit, 2N half-chip lags
  tau1 = first argmax P; S = max P over circular |tau - tau1| > 2; SUM = sum P
           (S is found in the next period's first two half chips: a period is published
           once they exist)
  E_c  = sum_m c[(m - l1) mod N] * w_c[G_r + 2m + phi1]          27 bit, I and Q per channel
  mag_c = isqrt(E_cI^2 + E_cQ^2)                                 27 bit
  S_m  = c[(m - l1) mod N] * sum_c w_c[G_r + 2m + phi1]          the channel sum, I and Q
  SUM  = sum_m S_m (= sum_c E_c)                                 32 bit, I and Q
  HALF = sum_{m < (N + 1) / 2} S_m (the period's first half)     32 bit, I and Q
  ratio_ps = min(floor(16 M1 / S), 65535), ratio_pm = min(floor(16 M1 2N / SUM), 65535)
             (u12.4; both 0 when M1 = 0; ratio_ps = 65535 when S = 0)
  detect   = enabled and ratio_ps >= thr_ps and ratio_pm >= thr_pm
  TRACK_EVEN, TRACK_ODD = P at the peak's neighbours tau1 -+ 1 of slot 0 by the parity of
           their chip lag, >> TRACK_SHIFT (neighbours())
Grid (GOLD_GRID): at the end of every period (target - grid) mod SPH input samples are
dropped before the front end; run(drops=...) / run(tracker=...) model it period by period.
"""

from dataclasses import dataclass, field
from functools import lru_cache
from math import isqrt
from typing import Optional, Tuple

import numpy as np

from .. import gold_codes
from ..gold_codes import TAPS, length, mseq
from ..plan import SAMPLES_PER_CHIP

ADC_MIN, ADC_MAX = -2048, 2047
LO_AMP = 127
HW = 16          # half-chip word width
WW = 17          # window word width
YW = 8           # acquisition input width
AW = 18          # acquisition accumulator width
EW = 27          # electrode accumulator width
RATIO_MAX = 0xFFFF
TRACK_SLOT = 0   # the slot whose neighbour powers the path publishes (TRACK_EVEN / TRACK_ODD)
TRACK_SHIFT = 4  # TRACK words: the 36-bit powers >> TRACK_SHIFT (32 bit)
P2_HALF_CHIPS = 2   # half chips after a period before its result can be published (pass 2)

# sticky status bits (res/stat_flags of the RTL)
FLAG_IN_RANGE = 1 << 0   # an input lane was outside the 12-bit range (clamped)
FLAG_FE_SAT = 1 << 1     # a half-chip word saturated
FLAG_ACQ_SAT = 1 << 2    # an acquisition input word saturated


def half_chips(N):
    """Chips of a period's first half (HALF words): (N + 1) / 2, the RTL's pause after chip
    N >> 1 of the electrode pass."""
    return (N + 1) // 2


def tail_samples(p: "Params"):
    """ADC samples after a period until the RTL can publish it: the next period's first
    P2_HALF_CHIPS half chips (its second peak is read at their fresh writes)."""
    return P2_HALF_CHIPS * p.sph


def code_bits(n, index):
    """Code `index` of the family (0 <= index < N+2): uint8 (N,) bits (psdrx.gold_codes)."""
    return gold_codes.code(n, index)


def code_symbols(n, index):
    """BPSK symbols 1 - 2b of code `index`: int64 (N,) of +-1."""
    return 1 - 2 * code_bits(n, index).astype(np.int64)


@lru_cache(maxsize=16)
def _replica(n, index):
    """(symbols int64 (N,), circulant float32 (N, N) M[l, m] = sym[(m - l) mod N]) of a code,
    read-only, cached per (n, index): a period's correlation is one matrix product."""
    sym = code_symbols(n, index)
    sym.flags.writeable = False
    M = _circulant(sym).astype(np.float32)
    M.flags.writeable = False
    return sym, M


family = gold_codes.family


def lo_table(sph, amp=LO_AMP):
    """Sine-like LO of period 2*sph samples: int64 (2*sph,). Parabola on each half period:
    T[p] = (4 amp p (sph-p) + sph^2/2) // sph^2 for p < sph, T[p] = -T[p-sph] above."""
    p = np.arange(sph, dtype=np.int64)
    half = (4 * amp * p * (sph - p) + (sph * sph) // 2) // (sph * sph)
    return np.concatenate([half, -half])


@dataclass(frozen=True)
class Params:
    """Synthesis parameters of psdrx_gold_path (same names as the Verilog)."""
    nch: int = 4          # channels
    nslots: int = 4       # code slots
    nmax: int = 10        # largest supported n (memory depth)
    sph: int = SAMPLES_PER_CHIP // 2   # ADC samples per half chip
    dc_log2: int = 14     # DC estimate block = 2^dc_log2 samples
    fe_shift: int = 9     # right shift of the half-chip integrator

    def __post_init__(self):
        if self.sph < 4 or self.sph % 2:
            raise ValueError("gold path: SPH must be even and >= 4")
        if self.nmax not in TAPS:
            raise ValueError(f"gold path: NMAX must be one of {sorted(TAPS)}")

    def verilog_params(self) -> dict:
        """Parameter overrides of psdrx_gold_path for these parameters."""
        return {"NCH": self.nch, "NSLOTS": self.nslots, "NMAX": self.nmax, "SPH": self.sph,
                "DC_LOG2": self.dc_log2, "FE_SHIFT": self.fe_shift}


@dataclass(frozen=True)
class Config:
    """Run-time configuration (cfg_* ports, committed at a period boundary)."""
    n: int = 10
    codes: Tuple[int, ...] = (0, 1, 2, 3)
    enable: Tuple[bool, ...] = (True, True, True, True)
    acq_shift: int = 8
    thr_ps: int = 0x20     # u12.4: 2.0
    thr_pm: int = 0x100    # u12.4: 16.0

    def check(self, p: Params):
        if self.n not in TAPS or self.n > p.nmax:
            raise ValueError(f"gold path: n={self.n} not supported with NMAX={p.nmax}")
        if len(self.codes) != p.nslots or len(self.enable) != p.nslots:
            raise ValueError("gold path: one code index and one enable per slot")
        N = length(self.n)
        for k in self.codes:
            if not 0 <= k < N + 2:
                raise ValueError(f"gold path: code index {k} outside [0, {N + 2})")
        if not 0 <= self.acq_shift < 16:
            raise ValueError("gold path: acq_shift must be in [0, 16)")


@dataclass
class FrontEnd:
    """Half-chip words h (G, nch, 2) [I, Q] int64 and per half chip (G,) the flags
    FLAG_IN_RANGE (a sample of that half chip was clamped) | FLAG_FE_SAT (h saturated)."""
    h: np.ndarray
    hc_flags: np.ndarray


def front_end(adc, p: Params):
    """ADC samples (n, nch) (any int dtype; values are clamped to 12 bit like the RTL) ->
    FrontEnd with G = n // sph complete half chips (samples after the last one are ignored):
    the samples fed to _FrontEndStream at once."""
    x = np.asarray(adc, dtype=np.int64)
    if x.ndim != 2 or x.shape[1] != p.nch:
        raise ValueError(f"gold path: adc must be (n, {p.nch}), got {x.shape}")
    fe = _FrontEndStream(p)
    fe.feed(x)
    return FrontEnd(fe.h, fe.hc_flags)


def windows(h):
    """Full-carrier-period windows w[g] = h[g-1] + h[g] (h[-1] = 0): (G, nch, 2) int64."""
    w = h.copy()
    w[1:] += h[:-1]
    return w


def _circulant(sym):
    """M[l, m] = sym[(m - l) mod N]: int64 (N, N)."""
    N = sym.shape[0]
    return sym[(np.arange(N)[None, :] - np.arange(N)[:, None]) % N]


@dataclass
class SlotResult:
    """One slot's published result for one period."""
    code: int
    enabled: bool
    lag: int            # half-chip lag tau1 in [0, 2N)
    peak: int           # M1 = P[tau1] (36 bit)
    second: int         # S (36 bit)
    total: int          # SUM (47 bit)
    ratio_ps: int       # u12.4
    ratio_pm: int       # u12.4
    detect: bool
    mag: Tuple[int, ...]    # per channel (nch,), 27 bit
    e_iq: np.ndarray = field(repr=False, default=None)   # (nch, 2) electrode I/Q
    # channel sum of the correlation at the peak lag over the period and over its first
    # half_chips(N) chips: (SUM_I, SUM_Q, HALF_I, HALF_Q) as published
    moments: Tuple[int, int, int, int] = (0, 0, 0, 0)
    # P at the peak's neighbours tau1 - 1, tau1 + 1 (circular modulo 2N) by the parity of
    # their chip lag (neighbours), 36 bit: the tracking loop's discriminator (published for
    # slot TRACK_SLOT, >> TRACK_SHIFT, as TRACK_EVEN / TRACK_ODD)
    nb_even: int = 0
    nb_odd: int = 0


@dataclass
class PeriodResult:
    """All slots of one period: seq (0 for the first published period), n, first half-chip
    index g0 of the period (from reset), flags (sticky, OR of everything seen so far),
    grid the half-chip grid's phase in this period (ADC samples dropped before it since
    reset, modulo SPH; INFO.GRID) and slipped the number of those samples (not published:
    the period's first sample is ADC sample g0 SPH + slipped)."""
    seq: int
    n: int
    g0: int
    slots: Tuple[SlotResult, ...]
    flags: int
    grid: int = 0
    slipped: int = 0


def pass2_excluded(tau1, N):
    """The lags pass 2 masks, exactly as the RTL forms them: (phi, l) pairs (tau = 2l + phi)
    from l1 = tau1 >> 1, phi1 = tau1 & 1 and the circular neighbours l1 - 1, l1 + 1 (mod N):
    all three in the peak's parity, {l1 - 1, l1} (phi1 = 0) or {l1, l1 + 1} (phi1 = 1) in
    the other one.  Equal to the lags within circular distance 2 of tau1 (tested)."""
    l1, ph1 = tau1 >> 1, tau1 & 1
    lm = N - 1 if l1 == 0 else l1 - 1
    lp = 0 if l1 == N - 1 else l1 + 1
    out = set()
    for phi in (0, 1):
        same = phi == ph1
        out.add((phi, l1))
        if same or not ph1:
            out.add((phi, lm))
        if same or ph1:
            out.add((phi, lp))
    return out


def peak_metrics(P):
    """P int64 (2N,) lag powers -> (tau1, M1, S, SUM) as the RTL computes them.

    Pass 1 (while each parity's lags get their final update, parity 0 first): tau1 the first
    argmax (ties -> smaller tau), M1 = P[tau1], SUM the sum.  Pass 2 (the next period's
    fresh writes read every lag once more): S the maximum of P with the lags of
    pass2_excluded(tau1) set to 0, i.e. the maximum over circular distance > 2 from tau1
    (0 if there is none)."""
    P = np.asarray(P, dtype=np.int64)
    N = P.shape[0] // 2
    t1 = int(np.argmax(P))
    masked = P.copy()
    for phi, l in pass2_excluded(t1, N):
        masked[2 * l + phi] = 0
    return t1, int(P[t1]), int(masked.max()), int(P.sum())


def neighbours(P, tau1):
    """(even, odd): P at the peak's neighbours tau1 - 1, tau1 + 1 (circular) by the parity of
    their chip lag l = tau >> 1, as pass 2 reads them in ascending l (at tau1 = 0 and 2N - 1
    both are even, N - 1 and 0: even holds lag N - 1's, odd 0)."""
    N = P.shape[0] // 2
    lanes = [0, 0]
    for t in sorted(((tau1 - 1) % (2 * N), (tau1 + 1) % (2 * N)), key=lambda t: t >> 1):
        lanes[(t >> 1) & 1] = int(P[t])
    return lanes[0], lanes[1]


def ratios(M1, S, total, N):
    """(ratio_ps, ratio_pm) in u12.4 with the RTL's saturation rules."""
    if M1 == 0:
        return 0, 0
    ps = RATIO_MAX if S == 0 else min((M1 << 4) // S, RATIO_MAX)
    pm = min(((M1 * 2 * N) << 4) // total, RATIO_MAX)
    return ps, pm


def correlate_period(y, w, cfg: Config, flags=0, seq=0, g0=0):
    """One period: y (2N, 2) acquisition words, w (2N, nch, 2) windows -> PeriodResult."""
    N = length(cfg.n)
    yy = y.reshape(N, 2, 2)                    # [m, phi, iq]
    ww = w.reshape(N, 2, w.shape[1], 2)        # [m, phi, ch, iq]
    slots = []
    # All lags at once as a float32 product with the cached +-1 circulant.  Exact: every
    # partial sum is an integer of magnitude <= N max|y| (130,944 for n = 10 and 8-bit y),
    # below 2**24, so no float32 addition rounds, in any summation order; otherwise (y wider
    # than the acquisition word) the int64 product.
    yi = np.asarray(yy, dtype=np.int64).reshape(N, 4)
    exact32 = N * int(np.abs(yi).max(initial=0)) < (1 << 24)
    yf = yi.astype(np.float32)
    for s, k in enumerate(cfg.codes):
        sym, Mf = _replica(cfg.n, int(k))
        if exact32:
            A = (Mf @ yf).astype(np.int64).reshape(N, 2, 2)        # [l, phi, iq]
        else:
            A = (_circulant(sym) @ yi).reshape(N, 2, 2)
        P = (A[..., 0] ** 2 + A[..., 1] ** 2).reshape(2 * N)   # tau = 2 l + phi
        t1, M1, Ssec, total = peak_metrics(P)
        l1, ph1 = t1 >> 1, t1 & 1
        c = np.roll(sym, l1)                                       # row l1 of the circulant
        E = np.einsum("m,mcq->cq", c, ww[:, ph1])
        mag = tuple(isqrt(int(e[0]) ** 2 + int(e[1]) ** 2) for e in E)
        S = c[:, None].astype(np.int64) * ww[:, ph1].astype(np.int64).sum(axis=1)   # (N, 2)
        m0 = S.sum(axis=0)
        m1 = S[:half_chips(N)].sum(axis=0)
        ps, pm = ratios(M1, Ssec, total, N)
        en = bool(cfg.enable[s])
        det = en and ps >= cfg.thr_ps and pm >= cfg.thr_pm
        slots.append(SlotResult(int(k), en, t1, M1, Ssec, total, ps, pm, det, mag, E,
                                (int(m0[0]), int(m0[1]), int(m1[0]), int(m1[1])),
                                *neighbours(P, t1)))
    return PeriodResult(seq, cfg.n, g0, tuple(slots), flags)


def _period(w, ysum, hc_flags, g0, cur, sticky, r):
    """Period r of the half chips [g0, g0 + 2N) of the windows w / channel sums ysum /
    half-chip flags: (PeriodResult, the sticky flags after it)."""
    N = length(cur.n)
    ylim = 1 << (YW - 1)
    ys = ysum[g0:g0 + 2 * N] >> cur.acq_shift
    fl = np.bitwise_or.reduce(hc_flags[g0:g0 + 2 * N])
    if np.any((ys < -ylim) | (ys >= ylim)):
        fl |= FLAG_ACQ_SAT
    sticky |= int(fl)
    ys = np.clip(ys, -ylim, ylim - 1)
    return correlate_period(ys, w[g0:g0 + 2 * N], cur, sticky, r, g0), sticky


def run(adc, p: Params, cfg: Config, changes=None, drops=None, tracker=None):
    """Whole chain from reset over ADC samples (n, nch).

    changes: optional dict {period number: Config} of configurations committed at the start
    of that period (period 0 uses `cfg`).  Returns the list of PeriodResult of every period
    the RTL publishes, in order: a complete period followed by at least P2_HALF_CHIPS
    complete half chips (its second peak is read at the next period's two fresh writes).
    flags: sticky OR over every half chip from reset up to the end of the period (the RTL
    snapshots its sticky register when the period's last half chip is used).

    The half-chip grid (GOLD_GRID): at the end of every period the path drops
    (target - grid) mod SPH ADC samples, grid being the samples dropped so far modulo SPH.
    drops: optional dict {period number r >= 1: samples dropped before period r} (as a run
    of the RTL did them); tracker: optional callable(PeriodResult) -> the target from that
    period's result on (None: unchanged), in effect from the end of the period after it
    (an application answering within a period).  Without either, no sample is dropped."""
    cfg.check(p)
    changes = dict(changes or {})
    for c in changes.values():
        c.check(p)
    if drops is not None or tracker is not None:
        return _run_stream(adc, p, cfg, changes, drops, tracker)
    fe = front_end(adc, p)
    w = windows(fe.h)
    G = w.shape[0]
    ysum = w.sum(axis=1)                       # (G, 2)
    out = []
    g0 = 0
    r = 0
    sticky = 0
    cur = cfg
    while True:
        if r in changes:
            cur = changes[r]
        N = length(cur.n)
        if g0 + 2 * N + P2_HALF_CHIPS > G:
            break
        res, sticky = _period(w, ysum, fe.hc_flags, g0, cur, sticky, r)
        out.append(res)
        g0 += 2 * N
        r += 1
    return out


class _FrontEndStream:
    """The front end over the PL's samples fed in pieces, in order (the whole record at once
    for front_end; period by period, with the grid's dropped samples taken out, for
    _run_stream): h (kept from half chip `base` on, drop_before) and hc_flags per half chip.

    Per sample: clamp (FLAG_IN_RANGE), minus the mean of the previous 2^dc_log2-sample block
    (floor, as the RTL's arithmetic shift; the first block's is 0).  Half chip g holds samples
    i = g sph + j; the LO index i mod 2 sph is j (g even) or sph + j (g odd) and T[p + sph] =
    -T[p], so acc[g] = (-1)^g sum_j xdc[g sph + j] T_j, as one float64 product: exact,
    |xdc| <= 4095, |T| <= 127, so every partial sum is an integer below 4095 * 127 * sph <
    2**53 (int64 product otherwise); h = sat16(acc >> fe_shift) (FLAG_FE_SAT)."""

    def __init__(self, p: Params):
        self.p = p
        self.B = 1 << p.dc_log2
        self.n = 0                                    # PL samples taken
        self.bsum = np.zeros(p.nch, dtype=np.int64)   # the current DC block's sum so far
        self.mean = np.zeros(p.nch, dtype=np.int64)   # its mean: the previous block's
        self.rest = np.zeros((0, p.nch), dtype=np.int64)   # x_dc of an incomplete half chip
        self.rest_bad = np.zeros(0, dtype=bool)
        self.base = 0                                 # half chip of h[0]
        self.h = np.zeros((0, p.nch, 2), dtype=np.int64)
        self.hc_flags = np.zeros(0, dtype=np.int64)
        lo = lo_table(p.sph)
        j = np.arange(p.sph)
        self.T = np.stack([lo[(j + p.sph // 2) % (2 * p.sph)], lo[j]], axis=1)  # (sph, 2) [I, Q]

    def drop_before(self, g):
        """Forget the half chips before g."""
        self.h, self.hc_flags = self.h[g - self.base:], self.hc_flags[g - self.base:]
        self.base = g

    def feed(self, adc):
        p = self.p
        x = np.asarray(adc, dtype=np.int64).reshape(-1, p.nch)
        bad = ((x < ADC_MIN) | (x > ADC_MAX)).any(axis=1)
        x = np.clip(x, ADC_MIN, ADC_MAX)
        n = x.shape[0]
        if n == 0:
            return
        # the chunk's pieces of DC blocks: piece 0 ends the block in progress, the others
        # start blocks; each is corrected by the mean of the block before its own
        starts = np.concatenate([[0], np.arange((-self.n) % self.B or self.B, n, self.B)])
        tot = np.add.reduceat(x, starts, axis=0)           # (pieces, nch) sums
        tot[0] += self.bsum
        mean = np.empty_like(tot)
        mean[0] = self.mean
        mean[1:] = tot[:-1] >> p.dc_log2
        xdc = x - np.repeat(mean, np.diff(np.append(starts, n)), axis=0)
        self.n += n
        if self.n % self.B == 0:
            self.mean, self.bsum = tot[-1] >> p.dc_log2, np.zeros(p.nch, dtype=np.int64)
        else:
            self.mean, self.bsum = mean[-1], tot[-1]
        if self.rest.shape[0]:
            xdc = np.concatenate([self.rest, xdc])
            bad = np.concatenate([self.rest_bad, bad])
        G = xdc.shape[0] // p.sph
        self.rest, self.rest_bad = xdc[G * p.sph:], bad[G * p.sph:]
        if G == 0:
            return
        xr = xdc[:G * p.sph].reshape(G, p.sph, p.nch).transpose(0, 2, 1)   # (G, nch, sph)
        if 4095 * LO_AMP * p.sph < (1 << 53):
            acc = np.rint(xr.astype(np.float64) @ self.T.astype(np.float64)).astype(np.int64)
        else:
            acc = xr @ self.T
        odd = (self.base + self.h.shape[0] + np.arange(G)) % 2 == 1
        acc[odd] = -acc[odd]                                                # (G, nch, 2)
        h = np.stack([acc[..., 0] >> p.fe_shift, acc[..., 1] >> p.fe_shift], axis=-1)
        lim = 1 << (HW - 1)
        sat = ((h < -lim) | (h >= lim)).reshape(G, -1).any(axis=1)
        h = np.clip(h, -lim, lim - 1)
        hb = bad[:G * p.sph].reshape(G, p.sph).any(axis=1)
        flags = np.where(hb, FLAG_IN_RANGE, 0) | np.where(sat, FLAG_FE_SAT, 0)
        if self.h.shape[0]:
            h = np.concatenate([self.h, h])
            flags = np.concatenate([self.hc_flags, flags])
        self.h, self.hc_flags = h, flags.astype(np.int64)


def _run_stream(adc, p, cfg, changes, drops, tracker):
    """run() with the grid's dropped samples: period by period."""
    x = np.asarray(adc)
    fe = _FrontEndStream(p)
    pos = 0                  # next ADC sample
    grid, slipped, target = 0, 0, 0
    out, g0, r, sticky, cur = [], 0, 0, 0, cfg
    while True:
        if r in changes:
            cur = changes[r]
        N = length(cur.n)
        need = (g0 + 2 * N) * p.sph - fe.n
        if pos + need > x.shape[0]:
            break
        fe.feed(x[pos:pos + need])
        pos += need
        # the period's end: the grid's drop, then the next period's first half chips
        k = drops.get(r + 1, 0) if drops is not None else (target - grid) % p.sph
        tail = P2_HALF_CHIPS * p.sph
        if pos + k + tail > x.shape[0]:
            break
        fe.feed(x[pos + k:pos + k + tail])
        pos += k + tail
        # windows w[g] = h[g-1] + h[g] of the period (h[g0 - 1] is the one kept from before)
        w = windows(fe.h)[1 if g0 else 0:]
        res, sticky = _period(w, w.sum(axis=1), fe.hc_flags[g0 - fe.base:], 0, cur, sticky, r)
        res.g0, res.grid, res.slipped = g0, grid, slipped
        out.append(res)
        fe.drop_before(g0 + 2 * N - 1)
        if tracker is not None:
            t = tracker(res)
            if t is not None:
                target = int(t) % p.sph
        grid, slipped = (grid + k) % p.sph, slipped + k
        g0 += 2 * N
        r += 1
    return out


def synth_bpsk(n_samples, sph, agents, nch=4, dc=(30, -40, 25, 10), sigma=0.0, seed=0,
               clip=True):
    """Synthetic ADC stimulus for short test configurations (any supported n, any SPH).

    agents: sequence of dicts with n, index, amp (nch,) [LSB] peak AC amplitude per channel,
    offset (code phase at sample 0 in chips, float), phase (carrier phase [rad]), ppm (emitter
    clock offset).  One chip = one carrier period = 2*sph samples (emitter time).  Emission
    c(t) sin(2 pi t / (2 sph) + phase) with c = 1 - 2b, plus per-channel DC and white noise
    sigma [LSB].  Returns int64 (n_samples, nch), rounded (and clipped to 12 bit if clip)."""
    rng = np.random.default_rng(seed)
    i = np.arange(n_samples, dtype=float)
    x = np.zeros((n_samples, nch)) + np.asarray(dc, dtype=float)[None, :nch]
    for a in agents:
        sym = code_symbols(a["n"], a["index"]).astype(float)
        N = sym.shape[0]
        te = i * (1.0 + a.get("ppm", 0.0) * 1e-6) / (2 * sph) + a.get("offset", 0.0)  # chips
        chip = np.floor(te).astype(np.int64) % N
        s = sym[chip] * np.sin(2 * np.pi * te + a.get("phase", 0.0))
        x += s[:, None] * np.asarray(a["amp"], dtype=float)[None, :nch]
    if sigma > 0:
        x += rng.normal(0.0, sigma, x.shape)
    x = np.rint(x)
    if clip:
        x = np.clip(x, ADC_MIN, ADC_MAX)
    return x.astype(np.int64)


def expected_lag(offset_chips, sph, n, g0=0):
    """Half-chip lag tau at which a code with phase `offset_chips` at sample 0 peaks in the
    period starting at half chip g0: chip 0 starts at sample (tau - 1) * sph."""
    N = length(n)
    start = (-offset_chips * 2 * sph) % (2 * sph * N)        # first sample of chip 0
    return int(round(start / sph + 1 - g0)) % (2 * N)
