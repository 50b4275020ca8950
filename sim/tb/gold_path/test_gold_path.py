"""cocotb testbench of psdrx_gold_path against the bit-exact model sim/psdrx/hw/gold.py.

Every published result word (sequence, n, flags, grid, slot 0's neighbour powers, per
slot: magnitudes, lag, ratios, detect, enable, code, channel sums) is compared with the
model; on a mismatch the first differing period / field / index is printed.  Runs on Icarus and Verilator (pytest entry at the bottom).

Configurations (synthesis parameters):
  fast  NMAX=5, SPH=8   n = 5 (31 chips), 16-sample chips: every scenario in seconds
  mid   NMAX=9, SPH=8   n = 9 (511 chips) with short chips: multi-access with the real family
  real  NMAX=9, SPH=100 the product's timing (10 MS/s, 50 kHz chips), scenario simulator,
        Verilator only; also measures the latency from the period's last sample to its last
        result word.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge, ReadOnly
from cocotb.utils import get_sim_time

from psdrx.hw import gold as G
from tb.runner import SIMULATORS, rtl, run

CONFIGS = {
    "fast": dict(NCH=4, NSLOTS=4, NMAX=5, SPH=8, DC_LOG2=6, FE_SHIFT=4),
    "mid": dict(NCH=4, NSLOTS=4, NMAX=9, SPH=8, DC_LOG2=8, FE_SHIFT=4),   # beat every 40 cycles
    "real": dict(NCH=4, NSLOTS=4, NMAX=9, SPH=100, DC_LOG2=14, FE_SHIFT=9),
    "real9": dict(NCH=4, NSLOTS=4, NMAX=10, SPH=100, DC_LOG2=14, FE_SHIFT=9),
    "real10": dict(NCH=4, NSLOTS=4, NMAX=10, SPH=100, DC_LOG2=14, FE_SHIFT=9),
}


# cycles between ADC beats per configuration: a half chip must last >= 2^(n-1) + 40 cycles
GAPS = {"fast": 10, "mid": 40}


def gap_of():
    return GAPS.get(os.environ.get("GOLD_CFG", "fast"), 10)


def params_of(cfg):
    return G.Params(nch=cfg["NCH"], nslots=cfg["NSLOTS"], nmax=cfg["NMAX"], sph=cfg["SPH"],
                    dc_log2=cfg["DC_LOG2"], fe_shift=cfg["FE_SHIFT"])


# result stream layout (docs/gold_path.md): slot s at RES_SLOT0 + RES_SLOT_STRIDE * s
RES_SLOT0 = 0x40
RES_SLOT_STRIDE = 16


class TB:
    """Clock, reset, sample driver, configuration and result monitor."""

    def __init__(self, dut, p: G.Params):
        self.dut = dut
        self.p = p
        self.results = []          # (cycle of the last word, dict) per published period
        self.last_accept = []      # cycle of every accepted sample (kept sparse, see drive)
        self.accept_count = 0
        self.track = set()
        self.track_cycles = {}
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        cocotb.start_soon(self._monitor())
        dut.s_axis_tvalid.value = 0
        dut.s_axis_tdata.value = 0
        dut.cfg_apply.value = 0
        dut.cfg_grid_target.value = 0
        dut.stat_clear.value = 0

    @staticmethod
    def now():
        """Current time in clock cycles (10 ns period)."""
        return int(get_sim_time("ns")) // 10

    def set_cfg(self, c: G.Config):
        d = self.dut
        d.cfg_n.value = c.n
        idx = 0
        for s, k in enumerate(c.codes):
            idx |= (k & 0x7FF) << (11 * s)
        d.cfg_code_index.value = idx
        en = 0
        for s, e in enumerate(c.enable):
            en |= int(bool(e)) << s
        d.cfg_slot_enable.value = en
        d.cfg_acq_shift.value = c.acq_shift
        d.cfg_detect_thresholds.value = (c.thr_pm << 16) | c.thr_ps

    async def apply(self):
        self.dut.cfg_apply.value = 1
        await RisingEdge(self.dut.clk)
        self.dut.cfg_apply.value = 0

    async def reset(self, cycles=4):
        self.dut.rst.value = 1
        await ClockCycles(self.dut.clk, cycles)
        self.dut.rst.value = 0
        await RisingEdge(self.dut.clk)

    async def _monitor(self):
        """Collect the result stream: one word per cycle while m_res_valid, a period's set
        closed by word 0 (m_res_last).  Every word of the layout must come exactly once per
        period (the MAG HI words as 0) and nothing else."""
        d = self.dut
        p = self.p
        words = {}
        while True:
            await RisingEdge(d.m_res_valid)
            await ReadOnly()
            while int(d.m_res_valid.value):
                idx = int(d.m_res_idx.value)
                assert idx not in words, f"result word {idx:#x} sent twice in one period"
                words[idx] = int(d.m_res_data.value)
                if int(d.m_res_last.value):
                    assert idx == 0, f"last result word is {idx:#x}, not 0 (SEQ)"
                    self.results.append((self.now(), self._decode(words)))
                    words = {}
                await RisingEdge(d.clk)
                await ReadOnly()

    def _decode(self, words):
        p = self.p
        want = {0, 1, 2, 3} | {RES_SLOT0 + RES_SLOT_STRIDE * s + j for s in range(p.nslots)
                         for j in list(range(2 * p.nch)) + [8, 9, 10, 11, 12, 13, 14, 15]}
        assert set(words) == want, f"result words {sorted(set(words) ^ want)} missing/extra"
        slots = []
        for s in range(p.nslots):
            b = RES_SLOT0 + RES_SLOT_STRIDE * s
            for c in range(p.nch):
                assert words[b + 2 * c + 1] == 0, f"slot {s} MAG[{c}] HI word not 0"
            slots.append(dict(
                mag=tuple(words[b + 2 * c] for c in range(p.nch)),
                lag=words[b + 8], ratio_ps=words[b + 9], ratio_pm=words[b + 10],
                detect=bool(words[b + 11] & 1), enabled=bool(words[b + 11] & 2),
                code=(words[b + 11] >> 16) & 0x7FF,
                moments=tuple(w - (1 << 32) if w >> 31 else w
                              for w in (words[b + 12 + k] for k in range(4)))))
            assert words[b + 11] & 0xF800FFFC == 0, f"slot {s} DET reserved bits set"

        info = words[1]
        assert info & 0xF0 == 0, "INFO reserved bits set"
        return dict(seq=words[0] - 1, n=info & 0xF, flags=(info >> 8) & 0xFF, grid=info >> 16,
                    nb_even=words[2], nb_odd=words[3], slots=slots)

    async def drive(self, x, gap=10, jitter=0, seed=1, track_every=None, grid_at=None):
        """Send samples x (n, nch) one beat every `gap` cycles (+ random 0..jitter).
        track_every: record the acceptance cycle of samples whose index+1 is a multiple.
        grid_at: {sample index: GOLD_GRID target set just before that sample is sent}."""
        d = self.dut
        rng = np.random.default_rng(seed)
        nch = self.p.nch
        words = np.zeros(x.shape[0], dtype=object)
        u = (x.astype(np.int64) & 0xFFFF)
        for c in range(nch):
            words = words + (u[:, c].astype(object) << (16 * c))
        for i in range(x.shape[0]):
            if grid_at and i in grid_at:
                d.cfg_grid_target.value = grid_at[i]
            d.s_axis_tdata.value = int(words[i])
            d.s_axis_tvalid.value = 1
            await RisingEdge(d.clk)
            wait = 0
            while not int(d.s_axis_tready.value):
                await RisingEdge(d.clk)
                wait += 1
                assert wait < 100_000, f"s_axis_tready stuck low at sample {i}"

            self.accept_count += 1
            if track_every and (self.accept_count % track_every) == 0:
                self.track_cycles[self.accept_count] = self.now()
            d.s_axis_tvalid.value = 0
            g = gap - 1 + (int(rng.integers(0, jitter + 1)) if jitter else 0)
            if g > 0:
                await ClockCycles(d.clk, g)


def compare(got, exp, nslots):
    """Assert every published word equals the model; print the first difference."""
    n = min(len(got), len(exp))
    assert len(got) == len(exp), f"{len(got)} results from the RTL, {len(exp)} from the model"
    for r in range(n):
        g = got[r][1]
        e = exp[r]
        s0 = e.slots[G.TRACK_SLOT]
        for key, ev in (("seq", e.seq), ("n", e.n), ("flags", e.flags), ("grid", e.grid),
                        ("nb_even", s0.nb_even >> G.TRACK_SHIFT),
                        ("nb_odd", s0.nb_odd >> G.TRACK_SHIFT)):
            assert g[key] == ev, f"period {r}: {key} RTL {g[key]} model {ev}"
        for s in range(nslots):
            gs = g["slots"][s]
            es = e.slots[s]
            for key in ("lag", "ratio_ps", "ratio_pm", "detect", "enabled", "code", "moments"):
                ev = getattr(es, key)
                assert gs[key] == ev, (f"period {r} slot {s}: first difference in {key}: "
                                       f"RTL {gs[key]} model {ev}")
            for c, (a, b) in enumerate(zip(gs["mag"], es.mag)):
                assert a == b, (f"period {r} slot {s}: first difference in mag[{c}]: "
                                f"RTL {a} model {b}")


def cfg_env(name):
    return CONFIGS[os.environ.get("GOLD_CFG", "fast")]


def agent(n, index, amp, offset, phase=0.3, ppm=0.0):
    return dict(n=n, index=index, amp=amp, offset=offset, phase=phase, ppm=ppm)


AMP = (180.0, 240.0, 150.0, 200.0)


async def run_and_compare(dut, x, cfg, changes=None, jitter=0, extra_cycles=None):
    p = params_of(cfg_env(None))
    tb = TB(dut, p)
    tb.set_cfg(cfg)
    await tb.reset()
    await tb.drive(x, gap=gap_of(), jitter=jitter)
    await ClockCycles(dut.clk, extra_cycles or (6 * (1 << p.nmax) + 1200))
    exp = G.run(x, p, cfg, changes)
    compare(tb.results, exp, p.nslots)
    assert not (tb.results[-1][1]["flags"] & 0x8), "electrode-pass overrun flagged"
    return tb, exp


@cocotb.test()
async def test_single_agent(dut):
    """One agent at a random code phase, carrier phase and clock offset, with noise; also
    slot 1 listening to the same code (must agree), slot 3 disabled."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    rng = np.random.default_rng(11)
    off = float(rng.uniform(0, N))
    ppm = float(rng.uniform(-100, 100))
    x = G.synth_bpsk(3 * 2 * N * p.sph + G.tail_samples(p) + 5, p.sph,
                     [agent(n, 3, AMP, off, float(rng.uniform(0, 6.28)), ppm)],
                     sigma=60.0, seed=2)
    cfg = G.Config(n=n, codes=(3, 3, 7, N + 1), enable=(True, True, True, False),
                   acq_shift=9)
    tb, exp = await run_and_compare(dut, x, cfg, jitter=3)
    for e in exp:
        assert e.slots[0].detect and e.slots[1].detect
        assert not e.slots[3].detect
        d = abs(e.slots[0].lag - G.expected_lag(off, p.sph, n, e.g0))
        assert min(d, 2 * N - d) <= 1, (e.slots[0].lag, G.expected_lag(off, p.sph, n, e.g0))


@cocotb.test()
async def test_noise_only(dut):
    """No agent: white noise and DC only; nothing may be detected with sane thresholds."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    x = G.synth_bpsk(3 * 2 * N * p.sph, p.sph, [], sigma=200.0, seed=5)
    cfg = G.Config(n=n, codes=(0, 1, 2, 3), acq_shift=9, thr_ps=0x30, thr_pm=0x200)
    tb, exp = await run_and_compare(dut, x, cfg)
    assert sum(s.detect for e in exp for s in e.slots) == 0


@cocotb.test()
async def test_full_scale(dut):
    """Full-scale and out-of-range input: 12-bit clamp flag, half-chip and acquisition
    saturation flags, results still bit-exact."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    x = G.synth_bpsk(2 * 2 * N * p.sph + 3, p.sph, [agent(n, 5, (2600.0,) * 4, 4.25)],
                     dc=(0, 0, 0, 0), clip=False)
    x[100, 2] = 30000
    x[101, 1] = -30000
    cfg = G.Config(n=n, codes=(5, 6, 5, 0), acq_shift=0)
    tb, exp = await run_and_compare(dut, x, cfg)
    assert exp[-1].flags & G.FLAG_IN_RANGE
    assert exp[-1].flags & G.FLAG_ACQ_SAT


@cocotb.test()
async def test_peak_at_wrap(dut):
    """The peak at each wrap-around lag tau1 = 0, 1, 2N-2, 2N-1, where pass 2 masks lags
    across the period's ends (l1 - 1 = N - 1 for l1 = 0, l1 + 1 = 0 for l1 = N - 1): the
    model's peak lands there exactly, and every word (the second peak among them) is
    bit-exact.  One reset and two periods per lag."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    per = 2 * N * p.sph
    cfg = G.Config(n=n, codes=(7, 7, 2, 3), acq_shift=9)
    tb = TB(dut, p)
    tb.set_cfg(cfg)
    for tau in (0, 1, 2 * N - 2, 2 * N - 1):
        # chip 0 starts half a chip (one half chip) before lag tau's window, 1/4 chip late
        off = ((1 - tau) / 2.0 - 0.5) % N + 0.25
        x = G.synth_bpsk(2 * per + G.tail_samples(p) + 3, p.sph,
                         [agent(n, 7, AMP, off, 0.7)], sigma=20.0, seed=tau)
        await tb.reset()
        tb.results.clear()
        await tb.drive(x, gap=gap_of())
        await ClockCycles(dut.clk, 6 * (1 << p.nmax) + 1200)
        exp = G.run(x, p, cfg)
        assert [e.slots[0].lag for e in exp] == [tau, tau], (tau, [e.slots[0].lag for e in exp])
        assert all(e.slots[0].detect for e in exp)
        compare(tb.results, exp, p.nslots)


@cocotb.test()
async def test_reset_mid_period(dut):
    """Reset in the middle of a period: everything restarts from the next sample."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    per = 2 * N * p.sph
    x = G.synth_bpsk(3 * per, p.sph, [agent(n, 2, AMP, 9.6, 1.0, 40.0)], sigma=30, seed=7)
    cfg = G.Config(n=n, codes=(2, 2, 9, 1), acq_shift=9)
    tb = TB(dut, p)
    tb.set_cfg(cfg)
    await tb.reset()
    cut = per + per // 3
    await tb.drive(x[:cut], gap=gap_of())
    await ClockCycles(dut.clk, 7)
    first = list(tb.results)
    exp1 = G.run(x[:cut], p, cfg)
    compare(first, exp1, p.nslots)
    await tb.reset(3)
    tb.results.clear()
    y = x[cut:]
    await tb.drive(y, gap=gap_of())
    await ClockCycles(dut.clk, 6 * (1 << p.nmax) + 1200)
    exp2 = G.run(y, p, cfg)
    compare(tb.results, exp2, p.nslots)
    assert len(exp2) >= 1


@cocotb.test()
async def test_grid_slips(dut):
    """GOLD_GRID: targets written in the middle of periods move the half-chip grid at the
    end of each period by (target - grid) mod SPH dropped samples (forward, backward, 0,
    SPH - 1): every word (INFO.GRID, slot 0's neighbour powers among them) equals the
    model run with the same drops; then a target >= SPH drops nothing and flags CFG_ERR."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    per = 2 * N * p.sph
    targets = [3, 1, 1, 0, p.sph - 1, 2]     # in effect at the end of periods 0, 1, ...
    x = G.synth_bpsk((len(targets) + 2) * per + 2 * len(targets) * p.sph, p.sph,
                     [agent(n, 4, AMP, 5.3, 0.9, 300.0)], sigma=25.0, seed=13)
    cfg = G.Config(n=n, codes=(4, 1, 4, 6), acq_shift=9)
    grid_at, drops, grid, start = {}, {}, 0, 0
    for r, t in enumerate(targets):
        grid_at[start + per // 2] = t            # the middle of period r (input samples)
        k = (t - grid) % p.sph
        drops[r + 1] = k
        grid = t
        start += per + k
    grid_at[start + per // 2] = p.sph            # invalid: period len(targets) keeps its grid
    tb = TB(dut, p)
    tb.set_cfg(cfg)
    await tb.reset()
    await tb.drive(x, gap=gap_of(), grid_at=grid_at)
    await ClockCycles(dut.clk, 6 * (1 << p.nmax) + 1200)
    exp = G.run(x, p, cfg, drops=drops)
    r_bad = len(targets)
    assert len(tb.results) == r_bad + 2 == len(exp), (len(tb.results), len(exp))
    assert [e.grid for e in exp[:r_bad + 1]] == [0] + targets
    compare(tb.results[:r_bad], exp[:r_bad], p.nslots)
    # the invalid target: flagged in the period it met, nothing dropped after it
    assert tb.results[r_bad][1]["flags"] & 0x10
    assert int(dut.stat_flags.value) & 0x10
    assert tb.results[r_bad][1]["grid"] == targets[-1]
    assert tb.results[r_bad + 1][1]["grid"] == targets[-1]
    assert all(e.slots[0].detect for e in exp)


@cocotb.test()
async def test_code_change(dut):
    """Code, enable, threshold and acquisition-shift change applied mid-period: takes effect
    at the next period boundary; an invalid configuration is refused with a sticky flag."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    per = 2 * N * p.sph
    x = G.synth_bpsk(4 * per, p.sph, [agent(n, 4, AMP, 3.3), agent(n, 8, AMP, 17.5)],
                     sigma=40, seed=9)
    cfg0 = G.Config(n=n, codes=(4, 1, 2, 3), acq_shift=9)
    cfg1 = G.Config(n=n, codes=(8, 4, N, 3), enable=(True, True, False, True), acq_shift=7,
                    thr_ps=0x18, thr_pm=0x80)
    tb = TB(dut, p)
    tb.set_cfg(cfg0)
    await tb.reset()
    await tb.drive(x[: per + per // 2], gap=gap_of())
    tb.set_cfg(cfg1)
    await tb.apply()
    # an invalid index right after must be refused and leave cfg1 pending
    tb.dut.cfg_code_index.value = (N + 2) << 11
    await tb.apply()
    tb.set_cfg(cfg1)
    await tb.drive(x[per + per // 2:], gap=gap_of())
    await ClockCycles(dut.clk, 6 * (1 << p.nmax) + 1200)
    exp = G.run(x, p, cfg0, {2: cfg1})
    for e in exp[1:]:
        e.flags |= 0x10          # cfg error (not modelled: a property of the bus side)
    compare(tb.results, exp, p.nslots)
    assert exp[2].slots[0].detect and exp[2].slots[1].detect


@cocotb.test()
async def test_max_rate(dut):
    """Samples far faster than the product's rate: tready back-pressure (at most one beat
    every NCH cycles, the channel-serial front end); with NMAX = 5 the electrode pass keeps
    up even then (a half chip is NCH SPH = 32 cycles here, the pass needs ~L + 12 = 28), so
    every word stays bit-exact and no overrun is flagged."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    x = G.synth_bpsk(3 * 2 * N * p.sph + G.tail_samples(p), p.sph, [agent(n, 3, AMP, 2.0)],
                     sigma=20, seed=4)
    cfg = G.Config(n=n, codes=(3, 4, 5, 6), acq_shift=9)
    tb = TB(dut, p)
    tb.set_cfg(cfg)
    await tb.reset()
    t0 = tb.now()
    await tb.drive(x, gap=1)
    # the channel-serial front end takes one beat at most every NCH cycles
    assert tb.now() - t0 >= p.nch * (x.shape[0] - 1), (tb.now() - t0, x.shape[0])
    await ClockCycles(dut.clk, 6 * (1 << p.nmax) + 1200)
    exp = G.run(x, p, cfg)
    assert len(exp) == 3
    compare(tb.results, exp, p.nslots)
    assert not (tb.results[-1][1]["flags"] & 0x8)


@cocotb.test()
async def test_overrun_flag(dut):
    """NMAX = 9 at the maximum input rate: the lane (2^(n-1) cycles per half chip) throttles
    the stream to about L + 4 cycles per half chip, faster than the timing rule allows, and
    the electrode pass would read buffer entries already rewritten: the overrun flag (bit 3)
    is raised in the published results (a defined status, never silent) and clears on
    stat_clear."""
    p = params_of(cfg_env(None))
    n = p.nmax
    if n < 9:
        return
    N = G.length(n)
    x = G.synth_bpsk(2 * 2 * N * p.sph + G.tail_samples(p), p.sph, [agent(n, 3, AMP, 2.0)],
                     sigma=20, seed=4)
    tb = TB(dut, p)
    tb.set_cfg(G.Config(n=n, codes=(3, 4, 5, 6), acq_shift=9))
    await tb.reset()
    await tb.drive(x, gap=1)
    await ClockCycles(dut.clk, 6 * (1 << p.nmax) + 1200)
    assert len(tb.results) == 2
    assert tb.results[-1][1]["flags"] & 0x8, tb.results[-1][1]["flags"]
    assert int(dut.stat_flags.value) & 0x8
    dut.stat_clear.value = 1
    await RisingEdge(dut.clk)
    dut.stat_clear.value = 0
    await RisingEdge(dut.clk)
    assert int(dut.stat_flags.value) == 0


@cocotb.test()
async def test_multi_access(dut):
    """Three agents with different codes of the family at once, one 10 dB weaker: each slot
    finds its agent at the right phase, the fourth slot (unused code) detects nothing."""
    p = params_of(cfg_env(None))
    n = p.nmax
    N = G.length(n)
    per = 2 * N * p.sph
    amp_w = tuple(a * 10 ** (-10 / 20) for a in AMP)
    offs = (0.4 * N, 0.1 * N + 0.3, 0.77 * N)
    codes = (10, 20, 30, 40) if n >= 9 else (1, 5, 9, 13)
    ags = [agent(n, codes[0], AMP, offs[0], 0.2, 50.0),
           agent(n, codes[1], AMP, offs[1], 2.0, -80.0),
           agent(n, codes[2], amp_w, offs[2], 4.0, 10.0)]
    x = G.synth_bpsk(2 * per + G.tail_samples(p) + 11, p.sph, ags, sigma=150.0, seed=13)
    cfg = G.Config(n=n, codes=codes, acq_shift=9, thr_ps=0x20, thr_pm=0x100)
    tb, exp = await run_and_compare(dut, x, cfg)
    for e in exp:
        if n < 9:
            continue      # 31-chip codes: cross-correlation -9/31, only bit-exactness here
        for s in range(3):
            assert e.slots[s].detect, (s, e.slots[s])
            want = G.expected_lag(offs[s], p.sph, n, e.g0)
            d = abs(e.slots[s].lag - want)
            assert min(d, 2 * N - d) <= 1, (s, e.slots[s].lag, want)
        assert not e.slots[3].detect


@cocotb.test()
async def test_n_change(dut):
    """Code degree change n = 5 -> 9 applied mid-period (needs NMAX = 9): the period length,
    the lane length and the buffer addressing switch at the next boundary, bit-exact."""
    p = params_of(cfg_env(None))
    if p.nmax < 9:
        return
    per5 = 2 * G.length(5) * p.sph
    per9 = 2 * G.length(9) * p.sph
    x5 = G.synth_bpsk(2 * per5, p.sph, [agent(5, 1, AMP, 7.5)], sigma=30, seed=21)
    x9 = G.synth_bpsk(per9 + G.tail_samples(p) + 30, p.sph,
                      [agent(9, 3, AMP, 100.25, 1.1, 30.0)], sigma=30, seed=22)
    x = np.concatenate([x5, x9])
    cfg0 = G.Config(n=5, codes=(1, 2, 3, 4), acq_shift=9)
    cfg1 = G.Config(n=9, codes=(3, 4, 5, 6), acq_shift=9)
    tb = TB(dut, p)
    tb.set_cfg(cfg0)
    await tb.reset()
    await tb.drive(x[: per5 + per5 // 2], gap=gap_of())
    tb.set_cfg(cfg1)
    await tb.apply()
    await tb.drive(x[per5 + per5 // 2:], gap=gap_of())
    await ClockCycles(dut.clk, 6 * (1 << p.nmax) + 1200)
    exp = G.run(x, p, cfg0, {2: cfg1})
    compare(tb.results, exp, p.nslots)
    assert [e.n for e in exp] == [5, 5, 9]
    assert exp[0].slots[0].detect and exp[2].slots[0].detect


@cocotb.test()
async def test_real_timing(dut):
    """Product timing (SPH = 100) with the scenario simulator's n = 9 record; measures the
    latency from the last sample of a period to its last result word (GOLD_LATENCY_FILE)."""
    from psdrx import scenario
    p = params_of(cfg_env(None))
    n = int(os.environ.get("GOLD_N", "9"))
    N = G.length(n)
    per = 2 * N * p.sph
    periods = int(os.environ.get("GOLD_PERIODS", "2"))
    x = scenario.quick_record(kind="gold", n_samples=periods * per + G.tail_samples(p) + 20,
                              snr_db=0.0, seed=3,
                              codes=((n, 3),), impact_mm=((1.0, -0.5),), clock_ppm=60.0)
    cfg = G.Config(n=n, codes=(3, 4, 5, 6), acq_shift=10)
    tb = TB(dut, p)
    tb.set_cfg(cfg)
    await tb.reset()
    await tb.drive(x, track_every=per)
    await ClockCycles(dut.clk, 6000)
    exp = G.run(x, p, cfg)
    compare(tb.results, exp, p.nslots)
    assert all(e.slots[0].detect for e in exp) and len(exp) == periods
    lat = [tb.results[r][0] - tb.track_cycles[(r + 1) * per] for r in range(len(exp))]
    dut._log.info("latency (cycles from the last sample of the period to its last result "
                  "word): %s", lat)
    out = os.environ.get("GOLD_LATENCY_FILE")
    if out:
        Path(out).write_text(json.dumps({"n": n, "latency_cycles": max(lat)}) + "\n")


# ----------------------------------------------------------------------------- pytest
SOURCES = rtl("gold") + ["hdl/common/psdrx_sat_shift.v"]

FAST_TESTS = ["test_single_agent", "test_noise_only", "test_full_scale", "test_peak_at_wrap",
              "test_reset_mid_period", "test_grid_slips", "test_code_change", "test_multi_access",
              "test_max_rate"]


# psdrx_gold_frontend sizes its phase constants (PH_MID, PH_LAST, PH_QUART, PH_WRAP) to PH_W bits
# from 32-bit expressions; with the short test chips (SPH = 8, PH_W = 4) Verilator reports that
# truncation (WIDTHTRUNC) although every value fits. The product's SPH = 100 builds without it.
SHORT_CHIP_ARGS = ["-Wno-WIDTHTRUNC"]


def run_sim(simulator, cfg_name, tests, extra_env=None):
    cfg = CONFIGS[cfg_name]
    run(simulator, "psdrx_gold_path", SOURCES, __name__, name=f"gold_path-{cfg_name}",
        parameters=cfg, testcases=tests, env={"GOLD_CFG": cfg_name, **(extra_env or {})},
        build_args=SHORT_CHIP_ARGS if simulator == "verilator" and cfg["SPH"] < 100 else ())


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_gold_path_fast(simulator):
    run_sim(simulator, "fast", FAST_TESTS)


# n = 9 periods are 330k cycles here: affordable on Verilator only (Icarus runs the same
# scenarios bit-exact in the fast configuration)
@pytest.mark.slow
@pytest.mark.parametrize("simulator", ["verilator"])
def test_gold_path_mid(simulator):
    run_sim(simulator, "mid", ["test_multi_access", "test_single_agent", "test_n_change",
                               "test_overrun_flag"])


@pytest.mark.slow
def test_gold_path_real_verilator():
    run_sim("verilator", "real", ["test_real_timing"])
