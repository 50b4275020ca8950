"""cocotb testbench of hdl/tone/psdrx_tone_path.v against the integer model psdrx.hw.tone.

Every band-pass output word (monitor port), every published result word, every res_seq and
the sticky flags are compared with the model; a mismatch reports the first differing index.
The pytest entry builds each configuration once per simulator under build/sim/.
"""

import json
import os

import numpy as np
import pytest

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import ReadOnly, RisingEdge

from psdrx.hw import tone
from psdrx import design, plan
from tb.common.tone_tb import assert_equal, send_samples, write_coefs
from tb.runner import SIMULATORS, run


# --------------------------------------------------------------------------- helpers
def params_from_env() -> tone.ToneHwParams:
    return tone.ToneHwParams(**json.loads(os.environ["TONE_PARAMS"]))


def signed(v: int, w: int) -> int:
    return v - (1 << w) if v >> (w - 1) else v


def split_lanes(v: int, n: int, w: int):
    return [signed((v >> (i * w)) & ((1 << w) - 1), w) for i in range(n)]


class TB:
    """Clock, reset, stream driver, monitor of the band-pass outputs and a result reader."""

    def __init__(self, dut):
        self.dut = dut
        self.p = params_from_env()
        self.cycle = 0
        self.mon = []          # (band, [nch values]) per monitor beat
        self.results = []      # (seq, array (nch, nbt)) per published set
        self.res_cycles = []   # cycle of each res_valid pulse
        self.beat_cycles = []  # cycle of each accepted input beat
        self.read_results = True
        dut.s_axis_tdata.value = 0
        dut.s_axis_tvalid.value = 0
        dut.cfg_enable.value = 0
        dut.cfg_hop.value = 4
        dut.cfg_win_hops.value = 2
        dut.cfg_coef_we.value = 0
        dut.cfg_coef_addr.value = 0
        dut.cfg_coef_data.value = 0
        dut.cfg_commit.value = 0
        dut.res_lock.value = 0
        dut.res_rd_addr.value = 0
        dut.flags_clear.value = 0
        dut.rst.value = 1
        self._mon_task = None
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())

    async def _monitor(self):
        p, dut = self.p, self.dut
        pending = []   # addresses whose data is due
        reading = None  # list of values being collected
        while True:
            await RisingEdge(dut.clk)
            self.cycle += 1
            # drive the read port for this cycle
            if reading is not None and reading["next"] < len(reading["addrs"]):
                dut.res_rd_addr.value = reading["addrs"][reading["next"]]
                pending.append((self.cycle + 2, reading["next"]))
                reading["next"] += 1
            await ReadOnly()
            if int(dut.s_axis_tvalid.value) and int(dut.s_axis_tready.value):
                self.beat_cycles.append(self.cycle)
            if int(dut.mon_valid.value):
                self.mon.append((int(dut.mon_band.value),
                                 split_lanes(int(dut.mon_data.value), p.nch, p.dw)))
            if reading is not None:
                while pending and pending[0][0] == self.cycle:
                    _, j = pending.pop(0)
                    reading["vals"][j] = int(dut.res_rd_data.value)
                if reading["next"] == len(reading["addrs"]) and not pending:
                    vals = np.array(reading["vals"], dtype=object).reshape(p.nch, p.nbt)
                    self.results.append((reading["seq"], vals.astype(np.int64)))
                    reading = None
                    await RisingEdge(dut.clk)
                    self.cycle += 1
                    dut.res_lock.value = 0
                    await ReadOnly()
                    if int(dut.mon_valid.value):
                        self.mon.append((int(dut.mon_band.value),
                                         split_lanes(int(dut.mon_data.value), p.nch, p.dw)))
                    if int(dut.s_axis_tvalid.value) and int(dut.s_axis_tready.value):
                        self.beat_cycles.append(self.cycle)
                    if int(dut.res_valid.value):
                        self.res_cycles.append(self.cycle)
                        reading = self._start_read()
                    continue
            if int(dut.res_valid.value):
                self.res_cycles.append(self.cycle)
                if self.read_results and reading is None:
                    reading = self._start_read()

    def _start_read(self):
        p = self.p
        seq = int(self.dut.res_seq.value)
        addrs = [(c << p.bw) | b for c in range(p.nch) for b in range(p.nbt)]
        # the lock goes high with the first address (driven after the next edge)
        cocotb.start_soon(self._lock())
        return {"seq": seq, "addrs": addrs, "next": 0, "vals": [None] * len(addrs)}

    async def _lock(self):
        await RisingEdge(self.dut.clk)
        self.dut.res_lock.value = 1

    async def cycles(self, n):
        for _ in range(n):
            await RisingEdge(self.dut.clk)

    async def reset(self):
        self.dut.rst.value = 1
        await self.cycles(4)
        self.dut.rst.value = 0
        if self._mon_task is None:
            self._mon_task = cocotb.start_soon(self._monitor())
        await self.cycles(2)

    async def write_coefs(self, coefs, commit=True):
        await write_coefs(self.dut, self.p, coefs, commit)

    async def wait_commit(self, limit=10000):
        """Wait until coef_pending is low (the last commit has been copied)."""
        for _ in range(limit):
            await RisingEdge(self.dut.clk)
            if not int(self.dut.coef_pending.value):
                return
        raise AssertionError("coef_pending stuck high")

    async def start(self, hop, k):
        dut = self.dut
        dut.cfg_enable.value = 0
        dut.cfg_hop.value = hop
        dut.cfg_win_hops.value = k
        await self.cycles(3)
        dut.cfg_enable.value = 1
        await self.cycles(2)

    async def send(self, samples, pause=0.0, rng=None):
        """Drive samples (N, nch) on the stream; pause = probability of an idle cycle."""
        await send_samples(self.dut, samples, pause, rng)

    async def drain(self, n=None):
        await self.cycles(n if n is not None else 4 * self.p.cycles_per_dec_sample + 60)

    def mon_array(self):
        """Monitor beats as (M, nbt, nch); checks the band order of every beat."""
        p = self.p
        assert len(self.mon) % p.nbt == 0, f"{len(self.mon)} monitor beats, not a multiple of {p.nbt}"
        bands = np.array([b for b, _ in self.mon]).reshape(-1, p.nbt)
        assert_equal("mon_band", bands, np.tile(np.arange(p.nbt), (len(bands), 1)))
        return np.array([v for _, v in self.mon], dtype=np.int64).reshape(-1, p.nbt, p.nch)

    def check(self, model, n_res=None, seq0=1):
        """Compare monitor words, results and sequence numbers with a run_tone_path dict."""
        y = self.mon_array()
        assert_equal("band-pass outputs (m, band, ch)", y, model["y"][:len(y)])
        assert len(y) == len(model["y"]), f"RTL produced {len(y)} decimated samples, model {len(model['y'])}"
        res = model["res"]
        n = len(res) if n_res is None else n_res
        assert len(self.results) == n, f"RTL published {len(self.results)} result sets, expected {n}"
        seqs = [s for s, _ in self.results]
        assert_equal("res_seq", seqs, list(range(seq0, seq0 + n)))
        got = np.stack([r.T for _, r in self.results]) if n else np.zeros((0,) + res.shape[1:], np.int64)
        assert_equal("window sums (set, band, ch)", got, res[:n])

    def flags(self):
        p = self.p
        v = int(self.dut.flags.value)
        n = p.nch
        bits = lambda lo: np.array([(v >> (lo + i)) & 1 for i in range(n)], dtype=bool)
        return {"clip": bits(0), "dec_sat": bits(n), "iir_ovf": bits(2 * n),
                "coef_addr_err": bool((v >> (3 * n)) & 1), "cfg_err": bool((v >> (3 * n + 1)) & 1)}

    def check_flags(self, model):
        f = self.flags()
        assert_equal("flag in_clip", f["clip"], model["clip"].reshape(-1, self.p.nch).any(axis=0))
        assert_equal("flag dec_sat", f["dec_sat"], model["dec_sat"].reshape(-1, self.p.nch).any(axis=0))
        assert_equal("flag iir_ovf", f["iir_ovf"], model["iir_ovf"].reshape(-1, self.p.nch).any(axis=0))
        assert f["cfg_err"] == model["cfg_err"], f"cfg_err {f['cfg_err']} model {model['cfg_err']}"


def tone_mix(n, p, rng, amp=600.0, noise=20.0, freqs=(40e3, 50e3, 60e3, 80e3)):
    """Four tones with channel-dependent amplitudes plus white noise, int (n, nch)."""
    t = np.arange(n) / plan.FS_HZ
    g = rng.uniform(0.2, 1.0, size=(len(freqs), p.nch))
    x = sum(np.sin(2 * np.pi * f * t + rng.uniform(0, 6.28))[:, None] * g[i]
            for i, f in enumerate(freqs)) * amp / len(freqs) * 2
    x = x + rng.normal(0, noise, size=x.shape)
    return np.clip(np.rint(x), -2048, 2047).astype(np.int64)


def default_coefs(p):
    return design.bank_coefs(p, tones_hz=list(plan.TONES_HZ)[:p.nbands])


# --------------------------------------------------------------------------- cocotb tests
@cocotb.test()
async def run_random(dut):
    """Random stimulus (tones + noise + uniform bursts) with source pauses and back-pressure."""
    tb = TB(dut)
    p = tb.p
    rng = np.random.default_rng(1)
    await tb.reset()
    coefs = default_coefs(p)
    await tb.write_coefs(coefs)
    hop, k = 3, 3
    await tb.start(hop, k)
    x = tone_mix(40 * p.decim, p, rng)
    x[200:260] = rng.integers(-2048, 2048, size=(60, p.nch))
    await tb.send(x, pause=0.3, rng=rng)
    await tb.drain()
    m = tone.run_tone_path(x, p, coefs, hop, k)
    tb.check(m)
    tb.check_flags(m)
    # back-pressure really happened: some beats waited (tready low while tvalid high)
    assert tb.beat_cycles[-1] - tb.beat_cycles[0] > len(x) * 1.3


@cocotb.test()
async def run_scenario(dut):
    """Samples of the scenario simulator (4 tone agents, SNR 20 dB) at full stream rate."""
    from psdrx import scenario
    tb = TB(dut)
    p = tb.p
    await tb.reset()
    coefs = default_coefs(p)
    await tb.write_coefs(coefs)
    hop, k = 8, 4
    await tb.start(hop, k)
    freqs = list(plan.TONES_HZ)[:p.nbands]
    x = scenario.quick_record("tone", n_samples=72 * p.decim, snr_db=20.0, seed=3, freqs=freqs,
                              impact_mm=((1.0, -0.5), (-2.0, 1.5), (3.0, 3.0), (-3.5, -1.0))[:len(freqs)])
    x = np.asarray(x, dtype=np.int64)[:, :p.nch]
    await tb.send(x)
    await tb.drain()
    m = tone.run_tone_path(x, p, coefs, hop, k)
    tb.check(m)
    tb.check_flags(m)


@cocotb.test()
async def run_fullscale_clip_overflow(dut):
    """Full-scale square waves, out-of-range 16-bit lanes (clip flags) and biquad overflow."""
    tb = TB(dut)
    p = tb.p
    await tb.reset()
    # gain 16 in the first section of every band: the biquad clamp must engage
    coefs = default_coefs(p).copy()
    coefs[:, 0, 2:] *= 16
    await tb.write_coefs(coefs)
    hop, k = 4, 2
    await tb.start(hop, k)
    n = 30 * p.decim
    t = np.arange(n)
    sq = np.where((t // 100) % 2 == 0, 2047, -2048)     # 50 kHz square wave, full scale
    x = np.stack([sq, -sq - 1, sq, sq], axis=1)[:, :p.nch].astype(np.int64)
    x[10:40, 0] = 32767                                  # outside the 12-bit ADC range
    x[50:60, 1] = -32768
    x[300:350, 2] = 5000
    await tb.send(x)
    await tb.drain()
    m = tone.run_tone_path(x, p, coefs, hop, k)
    assert m["iir_ovf"].any(), "stimulus did not overflow the model (test would be vacuous)"
    assert m["clip"].any()
    tb.check(m)
    tb.check_flags(m)
    # flags_clear clears every sticky bit
    await RisingEdge(dut.clk)
    dut.flags_clear.value = 1
    await RisingEdge(dut.clk)
    dut.flags_clear.value = 0
    await tb.cycles(2)
    assert int(dut.flags.value) == 0


@cocotb.test()
async def run_commit_mid_window(dut):
    """A coefficient commit in the middle of a window applies at a decimated-sample boundary."""
    tb = TB(dut)
    p = tb.p
    rng = np.random.default_rng(5)
    await tb.reset()
    c0 = default_coefs(p)
    c1 = design.bank_coefs(p, tones_hz=[45e3, 55e3, 65e3, 75e3][:p.nbands], noise_hz=90e3,
                         bw_hz=4000.0)
    await tb.write_coefs(c0)
    hop, k = 5, 4
    await tb.start(hop, k)
    x = tone_mix(50 * p.decim, p, rng)
    split = 23 * p.decim                    # commit after decimated sample 22 (mid-window)
    await tb.send(x[:split])
    await tb.cycles(p.cycles_per_dec_sample + 20)
    # shadow writes without commit must not change anything
    await tb.write_coefs(c1, commit=False)
    assert int(dut.coef_pending.value) == 0
    await tb.send(x[split:split + 2 * p.decim])
    await tb.cycles(p.cycles_per_dec_sample + 20)
    dut.cfg_commit.value = 1
    await RisingEdge(dut.clk)
    dut.cfg_commit.value = 0
    await tb.cycles(2)
    assert int(dut.coef_pending.value) == 1
    await tb.cycles(p.nbt * p.nsec * 4 + 4)
    assert int(dut.coef_pending.value) == 0, "commit not applied while idle"
    await tb.send(x[split + 2 * p.decim:])
    await tb.drain()
    m = tone.run_tone_path(x, p, [c0, c1], hop, k, commit_at=[0, split // p.decim + 2])
    tb.check(m)


@cocotb.test()
async def run_commit_streaming(dut):
    """Commit while samples stream at full rate: every decimated sample is filtered entirely
    with the old or entirely with the new set (one boundary explains every output word)."""
    tb = TB(dut)
    p = tb.p
    rng = np.random.default_rng(6)
    await tb.reset()
    c0 = default_coefs(p)
    c1 = design.bank_coefs(p, tones_hz=[42e3, 52e3, 62e3, 82e3][:p.nbands], noise_hz=95e3,
                         bw_hz=3000.0)
    await tb.write_coefs(c0)
    hop, k = 6, 3
    await tb.start(hop, k)
    await tb.wait_commit()          # the shadow set may be rewritten only after the copy
    await tb.write_coefs(c1, commit=False)
    x = tone_mix(60 * p.decim, p, rng)
    sender = cocotb.start_soon(tb.send(x))
    await tb.cycles(int(rng.integers(20, 30)) * p.cycles_per_dec_sample + int(rng.integers(0, 50)))
    dut.cfg_commit.value = 1
    await RisingEdge(dut.clk)
    dut.cfg_commit.value = 0
    await sender
    await tb.drain()
    y = tb.mon_array()
    m_old = tone.run_tone_path(x, p, c0, hop, k)
    diff = np.flatnonzero(np.any(y != m_old["y"][:len(y)], axis=(1, 2)))
    assert len(diff), "the commit changed nothing"
    hits = []
    for mc in range(max(1, int(diff[0]) - 4), int(diff[0]) + 1):
        m = tone.run_tone_path(x, p, [c0, c1], hop, k, commit_at=[0, mc])
        if np.array_equal(y, m["y"][:len(y)]):
            hits.append((mc, m))
    assert hits, f"no single commit boundary explains the outputs (first difference at {diff[0]})"
    mc, m = hits[0]
    dut._log.info("commit applied from decimated sample %d", mc)
    tb.check(m)


@cocotb.test()
async def run_reset_mid_window(dut):
    """rst and cfg_enable = 0 in the middle of a window restart the path from zero."""
    tb = TB(dut)
    p = tb.p
    rng = np.random.default_rng(7)
    await tb.reset()
    coefs = default_coefs(p)
    await tb.write_coefs(coefs)
    hop, k = 4, 3
    await tb.start(hop, k)
    x = tone_mix(30 * p.decim + 7, p, rng)
    await tb.send(x)
    # hard reset in the middle of the second window: coefficients are lost, rewrite them
    await tb.reset()
    tb.mon.clear()
    tb.results.clear()
    await tb.write_coefs(coefs)
    await tb.start(hop, k)
    x2 = tone_mix(26 * p.decim + 3, p, rng)
    await tb.send(x2)
    await tb.drain()
    tb.check(tone.run_tone_path(x2, p, coefs, hop, k))
    # soft reset (enable low) keeps the coefficients
    dut.cfg_enable.value = 0
    await tb.cycles(5)
    tb.mon.clear()
    tb.results.clear()
    await tb.start(hop, k)
    x3 = tone_mix(21 * p.decim, p, rng)
    await tb.send(x3)
    await tb.drain()
    tb.check(tone.run_tone_path(x3, p, coefs, hop, k))


async def _read_hist_words(dut, p):
    """All DF-I history words of every lane (from the RTL memories), or None if unreadable."""
    words = []
    try:
        for ch in range(p.nch):
            mem = dut.iir_inst.g_lane[ch].hist_mem
            for i in range(3 + p.nbt * p.nsec * 3):
                words.append(signed(int(mem[i].value), p.dw))
    except (AttributeError, IndexError, TypeError, ValueError):
        return None
    return words


@cocotb.test()
async def run_zero_input(dut):
    """Loud signal, then zeros: every output, state and window word decays to exactly 0."""
    tb = TB(dut)
    p = tb.p
    rng = np.random.default_rng(9)
    await tb.reset()
    coefs = default_coefs(p)
    await tb.write_coefs(coefs)
    hop, k = 8, 2
    await tb.start(hop, k)
    loud = tone_mix(10 * p.decim, p, rng, amp=1800.0, noise=100.0)
    n_zero = 1600 * p.decim
    x = np.concatenate([loud, np.zeros((n_zero, p.nch), dtype=np.int64)])
    m = tone.run_tone_path(x, p, coefs, hop, k)
    y = m["y"]
    nz = np.flatnonzero(np.any(y != 0, axis=(1, 2)))
    last_nz = int(nz[-1])
    assert last_nz > 20, "signal too quiet to test the decay"
    assert last_nz < len(y) - 3 * hop * k, "model did not decay to zero within the record"
    tb.read_results = True
    await tb.send(x)
    await tb.drain()
    tb.check(m)
    assert np.all(m["res"][-1] == 0), "last window of the model not zero"
    hist = await _read_hist_words(dut, p)
    if hist is not None:
        assert all(v == 0 for v in hist), f"history words not zero: {[v for v in hist if v][:8]}"
    dut._log.info("zero input: last non-zero band-pass output at decimated sample %d of %d; "
                  "history memory %s", last_nz, len(y), "checked" if hist is not None else "not visible")


@cocotb.test()
async def run_window_limits(dut):
    """Window and hop at their minimum (1, 1) and maximum (2**HOP_W-1, 2**KW), and clamping."""
    tb = TB(dut)
    p = tb.p
    rng = np.random.default_rng(11)
    await tb.reset()
    coefs = default_coefs(p)
    await tb.write_coefs(coefs)
    hop_max, k_max = (1 << p.hop_w) - 1, 1 << p.kw
    cases = [(1, 1), (hop_max, k_max), (hop_max, 1), (1, k_max), (0, k_max + 1)]
    max_dec = int(os.environ.get("TONE_MAX_DEC", "400"))
    for hop, k in cases:
        hop_c, k_c, _ = tone.clamp_window_cfg(p, hop, k)
        m_dec = min(hop_c * k_c + 2 * hop_c + 3, max_dec)
        if hop_c * k_c > max_dec:
            continue
        tb.mon.clear()
        tb.results.clear()
        await tb.start(hop, k)
        x = tone_mix(m_dec * p.decim, p, rng)
        await tb.send(x)
        await tb.drain()
        m = tone.run_tone_path(x, p, coefs, hop, k)
        assert len(m["res"]) >= 1
        tb.check(m)
        assert tb.flags()["cfg_err"] == m["cfg_err"], f"cfg_err for hop={hop} k={k}"
        dut._log.info("hop=%d k=%d: %d result sets match", hop, k, len(m["res"]))


@cocotb.test()
async def run_latency(dut):
    """Cycles from the last accepted sample of a window to res_valid equal the model formula."""
    tb = TB(dut)
    p = tb.p
    rng = np.random.default_rng(13)
    await tb.reset()
    coefs = default_coefs(p)
    await tb.write_coefs(coefs)
    hop, k = 2, 2
    await tb.start(hop, k)
    x = tone_mix(12 * p.decim, p, rng)
    await tb.send(x)
    await tb.drain()
    m = tone.run_tone_path(x, p, coefs, hop, k)
    tb.check(m)
    lat = []
    for s, m_end in enumerate(m["m_end"]):
        last_beat = tb.beat_cycles[(m_end + 1) * p.decim - 1]
        lat.append(tb.res_cycles[s] - last_beat)
    dut._log.info("latency window end -> res_valid: %s cycles (model %d)", lat, p.latency_cycles)
    assert all(v == p.latency_cycles for v in lat), f"latency {lat} != {p.latency_cycles}"
    assert p.latency_cycles <= 100


@cocotb.test(skip=os.environ.get("TONE_FULL_WINDOW") != "1")
async def run_full_default_window(dut):
    """Default window 10 ms = 100,000 samples (hop 1 ms, K = 10), scenario samples, 2 sets."""
    from psdrx import scenario
    tb = TB(dut)
    p = tb.p
    await tb.reset()
    coefs = default_coefs(p)
    await tb.write_coefs(coefs)
    hop, k = 400, 10
    await tb.start(hop, k)
    n = (hop * (k + 1)) * p.decim
    x = np.asarray(scenario.quick_record("tone", n_samples=n, snr_db=30.0, seed=4,
                                         freqs=plan.TONES_HZ[:p.nbands]), dtype=np.int64)
    await tb.send(x[:, :p.nch])
    await tb.drain()
    m = tone.run_tone_path(x[:, :p.nch], p, coefs, hop, k)
    assert len(m["res"]) == 2
    tb.check(m)


# --------------------------------------------------------------------------- pytest entry
SOURCES = [f"hdl/tone/{f}" for f in ("psdrx_tone_path.v", "psdrx_cic_decim.v", "psdrx_iir_bank.v",
                                      "psdrx_sumsq.v")] + ["hdl/common/psdrx_sat_shift.v"]

CONFIGS = {
    # default synthesis configuration, short windows at run time
    "default": (tone.ToneHwParams(), ["run_random", "run_scenario", "run_fullscale_clip_overflow",
                                      "run_commit_mid_window", "run_commit_streaming",
                                      "run_reset_mid_window",
                                      "run_zero_input", "run_latency"]),
    # small register widths so that hop and K can be driven to their maxima quickly;
    # 2 channels x 2 tone bands, 3 sections, CIC order 4 / R = 20 exercise the generics
    "small": (tone.ToneHwParams(nch=2, nbands=2, nsec=3, decim=20, cic_order=4, hop_w=4, kw=2),
              ["run_window_limits", "run_random", "run_latency", "run_zero_input"]),
}


def run_sim(simulator, cfg_name, testcases, extra_env=None, tag=""):
    p, _ = CONFIGS[cfg_name]
    # one build directory per pytest entry: entries may run in parallel (pytest -n 2)
    run(simulator, "psdrx_tone_path", SOURCES, __name__, name=f"tone_path-{cfg_name}{tag}",
        parameters=p.verilog_params(), testcases=testcases,
        env={"TONE_PARAMS": json.dumps(p.__dict__), **(extra_env or {})})


@pytest.mark.parametrize("simulator", SIMULATORS)
@pytest.mark.parametrize("cfg_name", list(CONFIGS))
def test_tone_path(simulator, cfg_name):
    run_sim(simulator, cfg_name, CONFIGS[cfg_name][1])


@pytest.mark.slow
def test_tone_path_full_window_verilator():
    """One full default window (100,000 samples) plus one hop, on Verilator."""
    run_sim("verilator", "default", ["run_full_default_window"], {"TONE_FULL_WINDOW": "1"}, tag="-full")
