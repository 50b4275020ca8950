"""Bit-exact integer model of ``hdl/tone/psdrx_tone_path.v`` (the coefficient words it takes
come from the designer psdrx.design).

Data flow (one call per stage, time on axis 0, channels on the last axis):

    clamp_input   16-bit lanes -> ADC_W-bit (two's complement), clip flags
    cic_decimate  order-N CIC, ratio R, registered integrator chain, floor >> shift, clamp DW
    iir_bank      NBT bands x NSEC normal-form (coupled) second-order sections,
                  Q(CW-CFRAC).CFRAC coefficients [alpha, beta, g1, g2], one quantiser per SW-bit
                  state word (round half away, toward zero near 0), then the clamp
    sumsq_windows sum of y**2 per hop, window = last K hops, one result set per hop once K hops
                  have been seen

Units: samples are integers in LSB; frequencies in Hz; fs is the ADC rate (psdrx.plan.FS_HZ
by default), fs_dec = fs / decim the filter rate. Coefficient words are signed integers
[alpha, beta, g1, g2] * 2**CFRAC per section (poles r e^(+-j theta), alpha = r cos theta,
beta = r sin theta).
"""

from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..plan import DECIM, FS_HZ


def _clog2(n: int) -> int:
    """Verilog $clog2: smallest k with 2**k >= n (0 for n <= 1)."""
    return max(0, int(n - 1).bit_length())


@dataclass(frozen=True)
class ToneHwParams:
    """Synthesis parameters of psdrx_tone_path (same names, lower case) and derived widths."""
    nch: int = 4
    nbands: int = 4
    nsec: int = 2
    decim: int = DECIM
    cic_order: int = 3
    adc_w: int = 12
    dw: int = 18
    sw: int = 25
    cw: int = 18
    cfrac: int = 16
    lct_w: int = 12
    hop_w: int = 12
    kw: int = 5

    def __post_init__(self):
        if self.nch < 1 or self.nbands < 1 or self.nsec < 1:
            raise ValueError("nch, nbands and nsec must be >= 1")
        if self.decim < 2 or not 1 <= self.cic_order <= 6:
            raise ValueError("decim must be >= 2 and cic_order in 1..6")
        if not 1 <= self.kw <= 8 or self.hop_w < 1:
            raise ValueError("kw must be in 1..8 and hop_w >= 1")

    @property
    def nbt(self) -> int:
        """Bands in the bank: the tone bands plus the noise-reference band (index nbands)."""
        return self.nbands + 1

    @property
    def bw(self) -> int:
        return _clog2(self.nbt)

    @property
    def chw(self) -> int:
        return _clog2(self.nch) if self.nch > 1 else 1

    @property
    def ca_w(self) -> int:
        return _clog2(self.nbt * self.nsec * 4)

    @property
    def res_w(self) -> int:
        return 2 * self.dw - 2 + self.hop_w + self.kw

    @property
    def flags_w(self) -> int:
        return 3 * self.nch + 2

    @property
    def cic_acc_w(self) -> int:
        return self.adc_w + self.cic_order * _clog2(self.decim) + 1

    @property
    def cic_shift(self) -> int:
        return max(0, _clog2(self.decim ** self.cic_order) + self.adc_w - self.sw + 1)

    @property
    def cycles_per_dec_sample(self) -> int:
        """Fabric cycles the bank needs per decimated sample: 1 + 6*NSEC*NBT + 4."""
        return 1 + 6 * self.nsec * self.nbt + 4

    @property
    def latency_cycles(self) -> int:
        """Clock edges from the acceptance of the last ADC sample of a window to res_valid.

        CIC (latch, lane_ser*ORDER time-shared comb steps, output register: lane_ser*ORDER
        + 2) + bank start (1) + MAC issue up to the read of the last band's output state
        (6*(NSEC-1)*NBT + 6*(NBT-1)) + read and output registers (3) + sum-of-squares beat
        latch and lane items (lane_ser) + pipeline and buffer swap (5). Checked against the
        RTL by sim/tb/tone_path (run_latency).
        """
        issue = 6 * (self.nsec - 1) * self.nbt + 6 * (self.nbt - 1)
        return (self.lane_ser * self.cic_order + 2) + 1 + issue + 3 + self.lane_ser + 5

    @property
    def lane_ser(self) -> int:
        """Lane time-sharing factor of the CIC comb engine and of psdrx_sumsq (4, 2 or 1):
        the lanes are processed in lane_ser groups of nch / lane_ser lanes."""
        return 4 if self.nch % 4 == 0 else 2 if self.nch % 2 == 0 else 1

    def fs_dec(self, fs: float = FS_HZ) -> float:
        return fs / self.decim

    def verilog_params(self) -> dict:
        """Parameter overrides for the runner (only the independent ones)."""
        return {"NCH": self.nch, "NBANDS": self.nbands, "NSEC": self.nsec, "DECIM": self.decim,
                "CIC_ORDER": self.cic_order, "ADC_W": self.adc_w, "DW": self.dw, "SW": self.sw,
                "CW": self.cw, "CFRAC": self.cfrac, "LCT_W": self.lct_w, "HOP_W": self.hop_w,
                "KW": self.kw}


# --------------------------------------------------------------------------- coefficient words
def coef_writes(p: ToneHwParams, coefs: np.ndarray) -> List[Tuple[int, int]]:
    """(address, unsigned CW-bit word) pairs for cfg_coef_addr / cfg_coef_data.

    Address of band b, section s, term k (0..3 = alpha, beta, g1, g2) is (b*NSEC + s)*4 + k.
    """
    c = np.asarray(coefs, dtype=np.int64)
    if c.shape != (p.nbt, p.nsec, 4):
        raise ValueError(f"coefs must have shape {(p.nbt, p.nsec, 4)}, got {c.shape}")
    if c.min() < -(1 << (p.cw - 1)) or c.max() >= (1 << (p.cw - 1)):
        raise ValueError(f"coefficient word outside the signed {p.cw}-bit range")
    mask = (1 << p.cw) - 1
    return [(i, int(v) & mask) for i, v in enumerate(c.reshape(-1))]


# --------------------------------------------------------------------------- datapath
def _clamp(x: np.ndarray, width: int) -> Tuple[np.ndarray, np.ndarray]:
    lo, hi = -(1 << (width - 1)), (1 << (width - 1)) - 1
    return np.clip(x, lo, hi), (x < lo) | (x > hi)


def clamp_input(x: np.ndarray, p: ToneHwParams) -> Tuple[np.ndarray, np.ndarray]:
    """Lane values (signed 16-bit ints, shape (N, ..., nch)) clamped to ADC_W bits + clip mask."""
    x = np.asarray(x, dtype=np.int64)
    if x.size and (x.min() < -32768 or x.max() > 32767):
        raise ValueError("lane values must be signed 16-bit")
    return _clamp(x, p.adc_w)


def cic_decimate(x: np.ndarray, p: ToneHwParams) -> Tuple[np.ndarray, np.ndarray]:
    """CIC of psdrx_cic_decim on clamped samples x (N, ..., nch) -> (y (N//R, ..., nch), sat).

    Integrator k >= 1 adds the previous value of stage k-1 (registered chain), the decimated
    sample m is the last integrator after input m*R + R-1, combs start from zero, then
    floor(c / 2**shift) clamped to DW bits. Exact in int64 (wrap-around cancels in the combs).
    """
    x = np.asarray(x, dtype=np.int64)
    n = x.shape[0] // p.decim * p.decim
    acc = x
    for k in range(p.cic_order):
        c = np.cumsum(acc, axis=0)
        if k == 0:
            acc = c
        else:
            acc = np.concatenate([np.zeros_like(c[:1]), c[:-1]], axis=0)
    d = acc[p.decim - 1:n:p.decim]
    for _ in range(p.cic_order):
        d = np.diff(d, axis=0, prepend=np.zeros_like(d[:1]))
    return _clamp(d >> p.cic_shift, p.sw)


def _trunc_shift(acc: np.ndarray, s: int) -> np.ndarray:
    """acc / 2**s truncated toward zero (magnitude truncation)."""
    return np.where(acc < 0, -((-acc) >> s), acc >> s)


def _round_away(acc: np.ndarray, s: int) -> np.ndarray:
    """acc / 2**s rounded to nearest, ties away from zero."""
    if s == 0:
        return acc
    h = 1 << (s - 1)
    return np.where(acc < 0, -(((-acc) + h) >> s), (acc + h) >> s)


def quant_state(acc: np.ndarray, cfrac: int, lct_w: int) -> np.ndarray:
    """State quantiser of psdrx_iir_bank (before the clamp): rounding half away from zero,
    truncation toward zero when -2**(cfrac+lct_w) <= acc < 2**(cfrac+lct_w)."""
    lim = 1 << (cfrac + lct_w)
    small = (acc >= -lim) & (acc < lim)
    return np.where(small, _trunc_shift(acc, cfrac), _round_away(acc, cfrac))


@dataclass
class IirState:
    """Section states: s1[s], s2[s] of shape (nbt, ..., nch) for section s."""
    s1: list = field(default_factory=list)
    s2: list = field(default_factory=list)


def iir_bank(xd: np.ndarray, p: ToneHwParams, coefs, commit_at: Optional[Sequence[int]] = None,
             state: Optional[IirState] = None, native: Optional[bool] = None):
    """Band-pass bank on decimated samples xd (M, ..., nch) -> (y (M, nbt, ..., nch), ovf, state).

    Per sample, for every section (input x: the sample for section 0, else the OLD s1 of the
    previous section): s1' = Q(alpha s1 - beta s2 + g1 x), s2' = Q(beta s1 + alpha s2 + g2 x),
    Q = quant_state (round half away, toward zero near 0) then clamp to sw bits; the band
    output is the old s1 of the last section rounded (half away) to dw bits and clamped.
    coefs: words (nbt, nsec, 4), or a list of such sets with commit_at the decimated index
    from which each applies (commit_at[0] = 0). ovf (M, ..., nch) is True where any state
    word of that lane clamped. state carries on across calls.  native: the compiled time loop
    (psdrx.hw.native; default unless PSDRX_NATIVE=0) or False for the numpy reference loop.
    """
    xd = np.asarray(xd, dtype=np.int64)
    if commit_at is None:
        sets, starts = [np.asarray(coefs, dtype=np.int64)], [0]
    else:
        sets, starts = [np.asarray(c, dtype=np.int64) for c in coefs], list(commit_at)
        if not starts or starts[0] != 0 or len(starts) != len(sets):
            raise ValueError("commit_at must start with 0 and match the coefficient sets")
    for c in sets:
        if c.shape != (p.nbt, p.nsec, 4):
            raise ValueError(f"coefficient set must have shape {(p.nbt, p.nsec, 4)}")
    m_total = xd.shape[0]
    rest = xd.shape[1:]
    if state is None:
        z = np.zeros((p.nbt,) + rest, dtype=np.int64)
        state = IirState([z.copy() for _ in range(p.nsec)], [z.copy() for _ in range(p.nsec)])
    y = np.empty((m_total, p.nbt) + rest, dtype=np.int64)
    ovf = np.zeros((m_total,) + rest, dtype=bool)
    lib = None
    if native is None or native:
        from . import native as _native
        lib = _native.lib()
        if lib is None and native:
            raise _native.NativeError("native=True but PSDRX_NATIVE=0")
    seg_ends = list(starts[1:]) + [m_total]
    for c, m0, m1 in zip(sets, starts, seg_ends):
        m1 = min(m1, m_total)
        if m1 <= m0:
            continue
        if lib is not None:
            _iir_segment_c(lib, xd, p, c, state, y, ovf, m0, m1)
        else:
            _iir_segment_py(xd, p, c, state, y, ovf, m0, m1)
    return y, ovf, state


def _iir_segment_py(xd, p, c, state, y, ovf, m0, m1):
    """The numpy reference of the time loop over decimated samples m0 .. m1 - 1."""
    rest = xd.shape[1:]
    bshape = (p.nbt,) + (1,) * len(rest)
    lo, hi = -(1 << (p.sw - 1)), (1 << (p.sw - 1)) - 1
    olo, ohi = -(1 << (p.dw - 1)), (1 << (p.dw - 1)) - 1
    s1, s2 = state.s1, state.s2
    cb = [[c[:, s, k].reshape(bshape) for k in range(4)] for s in range(p.nsec)]
    for m in range(m0, m1):
        y[m] = np.clip(_round_away(s1[-1], p.sw - p.dw), olo, ohi)
        o = np.zeros((p.nbt,) + rest, dtype=bool)
        new1, new2 = [], []
        for s in range(p.nsec):
            al, be, g1, g2 = cb[s]
            x = xd[m] if s == 0 else s1[s - 1]
            q1 = quant_state(al * s1[s] - be * s2[s] + g1 * x, p.cfrac, p.lct_w)
            q2 = quant_state(be * s1[s] + al * s2[s] + g2 * x, p.cfrac, p.lct_w)
            o |= (q1 < lo) | (q1 > hi) | (q2 < lo) | (q2 > hi)
            new1.append(np.clip(q1, lo, hi))
            new2.append(np.clip(q2, lo, hi))
        s1[:], s2[:] = new1, new2
        ovf[m] = o.any(axis=0)


def _iir_segment_c(lib, xd, p, c, state, y, ovf, m0, m1):
    """The same loop in psdrx.hw.native's psdrx_iir_bank_run (lanes = the trailing axes)."""
    nl = int(np.prod(xd.shape[1:], dtype=np.int64))
    m = m1 - m0
    S1 = np.ascontiguousarray(np.stack(state.s1).reshape(p.nsec, p.nbt, nl), dtype=np.int64)
    S2 = np.ascontiguousarray(np.stack(state.s2).reshape(p.nsec, p.nbt, nl), dtype=np.int64)
    xs = np.ascontiguousarray(xd[m0:m1].reshape(m, nl))
    ys = np.empty((m, p.nbt, nl), dtype=np.int64)
    os_ = np.empty((m, nl), dtype=np.uint8)
    rc = lib.psdrx_iir_bank_run(xs, m, nl, p.nbt, p.nsec, np.ascontiguousarray(c), S1, S2, ys,
                                os_, p.sw, p.dw, p.cfrac, p.lct_w, np.empty_like(S1),
                                np.empty_like(S2))
    if rc != 0:
        raise ValueError(f"iir_bank: widths outside the compiled kernel's range (sw={p.sw}, "
                         f"dw={p.dw}, cfrac={p.cfrac}, lct_w={p.lct_w})")
    shp = (p.nbt,) + xd.shape[1:]
    y[m0:m1] = ys.reshape((m,) + shp)
    ovf[m0:m1] = os_.reshape((m,) + xd.shape[1:]).astype(bool)
    state.s1[:] = [S1[s].reshape(shp).copy() for s in range(p.nsec)]
    state.s2[:] = [S2[s].reshape(shp).copy() for s in range(p.nsec)]


def sumsq_windows(y: np.ndarray, hop: int, k: int):
    """Sliding sums of squares of y (M, nbt, ..., nch) -> (res (S, nbt, ..., nch), m_end (S,)).

    Hop j covers decimated samples j*hop .. j*hop + hop - 1; result s (0-based, RTL res_seq =
    s + 1) is the sum over hops s .. s + k - 1 and is complete after sample m_end[s].
    """
    if hop < 1 or k < 1:
        raise ValueError("hop and k must be >= 1")
    y = np.asarray(y, dtype=np.int64)
    nhop = y.shape[0] // hop
    sq = (y[:nhop * hop] ** 2).reshape((nhop, hop) + y.shape[1:]).sum(axis=1)
    if nhop < k:
        return np.zeros((0,) + y.shape[1:], dtype=np.int64), np.zeros(0, dtype=np.int64)
    c = np.cumsum(sq, axis=0)
    c = np.concatenate([np.zeros_like(c[:1]), c], axis=0)
    res = c[k:] - c[:-k]
    m_end = (np.arange(k, nhop + 1) * hop) - 1
    return res, m_end


def clamp_window_cfg(p: ToneHwParams, hop: int, k: int) -> Tuple[int, int, bool]:
    """The RTL's clamping of cfg_hop / cfg_win_hops: (hop, k, cfg_err)."""
    hop_c = hop if hop != 0 else 1
    kmax = 1 << p.kw
    k_c = 1 if k == 0 else min(k, kmax)
    return hop_c, k_c, (hop == 0 or k == 0 or k > kmax)


def run_tone_path(samples: np.ndarray, p: ToneHwParams, coefs, hop: int, k: int,
                  commit_at: Optional[Sequence[int]] = None) -> dict:
    """Whole path on lane samples (N, ..., nch) (signed 16-bit) from a fresh (soft) reset.

    Returns dict: clip (N, ..., nch), xd, dec_sat, y (M, nbt, ..., nch), iir_ovf, res
    (S, nbt, ..., nch), m_end (S,), and the clamped window configuration.
    """
    hop_c, k_c, cfg_err = clamp_window_cfg(p, hop, k)
    xc, clip = clamp_input(samples, p)
    xd, dec_sat = cic_decimate(xc, p)
    y, ovf, _ = iir_bank(xd, p, coefs, commit_at)
    res, m_end = sumsq_windows(y, hop_c, k_c)
    return {"clip": clip, "xd": xd, "dec_sat": dec_sat, "y": y, "iir_ovf": ovf, "res": res,
            "m_end": m_end, "hop": hop_c, "k": k_c, "cfg_err": cfg_err}
