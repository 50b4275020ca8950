"""cocotb test of psdrx_core (register block + tone path + Gold path) driven like the board:
scenario samples from psdrx.scenario on the sample stream, configuration and result reads over
AXI4-Lite exactly as the ARM application does (coefficients, window, enable, wait for the
interrupt, read SEQ then the set, clear IRQ_STATUS). Every result word read over the bus is
compared with the bit-exact integer model (psdrx.hw.tone)."""

import cocotb
import numpy as np
import pytest
from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge, with_timeout

from psdrx import regs as R
from psdrx import scenario
from psdrx.hw import gold as G
from psdrx.hw import tone
from psdrx import design
from tb.common.axil import AxilBench, read_tone_set
from tb.runner import PL, SIMULATORS, rtl, run

# Gold path in its fast test configuration (n = 5, 8 samples per half chip)
GOLD_FAST = dict(NSLOTS=4, NMAX=5, SPH=8, DC_LOG2=6, FE_SHIFT=4)
CORE_PARAMS = dict(DECIM=25, HOP_W=12, KW=5, TONE_CW=18, TONE_CFRAC=16, NSLOTS=4, NMAX=10, SPH=100,
                   DC_LOG2=14, FE_SHIFT=9)


def tone_params():
    """psdrx.hw.tone parameters of the tone path inside psdrx_core with CORE_PARAMS."""
    return tone.ToneHwParams(decim=CORE_PARAMS["DECIM"], hop_w=CORE_PARAMS["HOP_W"],
                             kw=CORE_PARAMS["KW"], cw=CORE_PARAMS["TONE_CW"],
                             cfrac=CORE_PARAMS["TONE_CFRAC"])


class TB(AxilBench):
    def __init__(self, dut, seed=1):
        super().__init__(dut, seed)
        dut.s_axis_tvalid.value = 0
        dut.s_axis_tdata.value = 0
        dut.adc_sat.value = 0
        dut.adc_ovf.value = 0
        dut.replay_addr_err.value = 0
        self.beats = 0

    async def feed(self, samples, gap=0):
        """Drive the (N, 4) int16 samples on s_axis, one beat per accepted cycle (+gap)."""
        dut = self.dut
        for row in np.asarray(samples, dtype=np.int64):
            word = 0
            for ch, v in enumerate(row):
                word |= (int(v) & 0xFFFF) << (16 * ch)
            await FallingEdge(dut.clk)
            dut.s_axis_tdata.value = word
            dut.s_axis_tvalid.value = 1
            while True:
                await RisingEdge(dut.clk)
                if int(dut.s_axis_tready.value):
                    break
            self.beats += 1
            if gap:
                await FallingEdge(dut.clk)
                dut.s_axis_tvalid.value = 0
                await ClockCycles(dut.clk, gap)
        await FallingEdge(dut.clk)
        dut.s_axis_tvalid.value = 0

    async def read_tone_set(self, nbt, nch):
        return await read_tone_set(self.axil, nbt, nch)


def first_diff(got, exp):
    g = np.asarray(got, dtype=object).reshape(-1)
    e = np.asarray(exp, dtype=object).reshape(-1)
    for i, (a, b) in enumerate(zip(g, e)):
        if a != b:
            return i, a, b
    return None


@cocotb.test()
async def test_ids_and_caps(dut):
    """MAGIC, VERSION and CAPS as the application checks them on open."""
    tb = TB(dut)
    await tb.reset()
    p = tone_params()
    assert await tb.rd(R.MAGIC) == R.MAGIC_VALUE
    caps0 = await tb.rd(R.CAPS0)
    assert (caps0 >> R.CAPS0_NCH_SHIFT) & 0xFF == 4
    assert (caps0 >> R.CAPS0_NBANDS_SHIFT) & 0xFF == p.nbands
    assert (caps0 >> R.CAPS0_NSLOTS_SHIFT) & 0xFF == CORE_PARAMS["NSLOTS"]
    assert (caps0 >> R.CAPS0_ADC_BITS_SHIFT) & 0xFF == 12
    caps1 = await tb.rd(R.CAPS1)
    assert (caps1 >> R.CAPS1_SUMSQ_BITS_SHIFT) & 0xFF == p.res_w
    assert (caps1 >> R.CAPS1_COEF_BITS_SHIFT) & 0xFF == p.cw
    caps2 = await tb.rd(R.CAPS2)
    assert (caps2 >> R.CAPS2_DECIM_SHIFT) & 0xFFFF == p.decim
    assert (caps2 >> R.CAPS2_COEFS_PER_BAND_SHIFT) & 0xFF == p.nsec * 4
    assert (caps2 >> R.CAPS2_NOISE_BAND_SHIFT) & 1 == 1
    # the Gold timing from the Gold path's parameters (product and gold_fast builds differ)
    sph, nmax = int(dut.gold_inst.SPH.value), int(dut.gold_inst.NMAX.value)
    assert (sph, nmax) in ((CORE_PARAMS["SPH"], CORE_PARAMS["NMAX"]),
                           (GOLD_FAST["SPH"], GOLD_FAST["NMAX"]))
    caps3 = await tb.rd(R.CAPS3)
    assert (caps3 & R.CAPS3_GOLD_SPH_MASK) >> R.CAPS3_GOLD_SPH_SHIFT == sph
    assert (caps3 & R.CAPS3_GOLD_NMAX_MASK) >> R.CAPS3_GOLD_NMAX_SHIFT == nmax
    assert caps3 & ~(R.CAPS3_GOLD_SPH_MASK | R.CAPS3_GOLD_NMAX_MASK) == 0
    # an unmapped read answers SLVERR
    resp = await tb.axil.read(0x0FF0, 4)
    assert int(resp.resp) == 2


@cocotb.test()
async def test_tone_scenario(dut):
    """Four agents (40/50/60/80 kHz) from the scenario simulator: configure over AXI, stream
    the samples, take every interrupt, read each set over AXI, compare with the model."""
    tb = TB(dut, seed=5)
    await tb.reset()
    p = tone_params()
    hop, k = 40, 3                      # 1000 ADC samples per hop, 3000 per window
    n = hop * p.decim * (k + 3)         # 4 result sets
    x = np.asarray(scenario.quick_record("tone", n_samples=n, snr_db=30.0, seed=7,
                                         freqs=(40e3, 50e3, 60e3, 80e3),
                                         impact_mm=((1.0, -0.5), (-2.0, 1.0), (0.5, 2.5), (-1.5, -1.5))),
                   dtype=np.int64)
    coefs = design.bank_coefs(p)
    model = tone.run_tone_path(x, p, coefs, hop, k)
    exp = model["res"]
    assert exp.shape[0] == 4

    # configuration, as psdrx run does it
    for addr, word in tone.coef_writes(p, coefs):
        await tb.wr(R.TONE_COEF_ADDR, addr)
        await tb.wr(R.TONE_COEF_DATA, word)
    await tb.wr(R.TONE_COMMIT, 1)
    await tb.wr(R.TONE_HOP, hop)
    await tb.wr(R.TONE_WINDOW, k)
    await tb.wr(R.IRQ_EN, R.IRQ_EN_TONE_MASK)
    # the commit stays pending while the path is disabled and is copied before the first
    # decimated sample once enabled
    assert (await tb.rd(R.STATUS)) & R.STATUS_TONE_COEF_PENDING_MASK
    await tb.wr(R.CTRL, R.CTRL_TONE_EN_MASK)
    for _ in range(20):
        if not (await tb.rd(R.STATUS)) & R.STATUS_TONE_COEF_PENDING_MASK:
            break
    else:
        raise AssertionError("coefficient commit still pending after enable")
    assert await tb.rd(R.FLAGS) == 0

    lat = []

    async def mirror_latency():
        # fabric cycles from the tone path's res_valid to the snapshot commit (wr_commit)
        t0 = None
        n = 0
        while True:
            await RisingEdge(dut.clk)
            n += 1
            if dut.tone_inst.res_valid.value == 1:
                t0 = n
            if dut.tone_mirror_inst.wr_commit.value == 1 and t0 is not None:
                lat.append(n - t0)
                t0 = None

    cocotb.start_soon(mirror_latency())
    got = {}
    feeder = cocotb.start_soon(tb.feed(x))
    tb.set_pauses(0.3)
    while len(got) < exp.shape[0]:
        await with_timeout(RisingEdge(dut.irq), 2, "ms")
        st = await tb.rd(R.IRQ_STATUS)
        assert st & R.IRQ_STATUS_TONE_MASK
        await tb.wr(R.IRQ_STATUS, R.IRQ_STATUS_TONE_MASK)
        seq, vals = await tb.read_tone_set(p.nbt, p.nch)
        assert 1 <= seq <= exp.shape[0], f"SEQ {seq} outside 1..{exp.shape[0]}"
        d = first_diff(vals, exp[seq - 1])
        assert d is None, f"set {seq}: first difference at flat index {d[0]} (band*4+ch): RTL {d[1]} model {d[2]}"
        got[seq] = vals
        dut._log.info("tone set %d matches the model (%s)", seq, vals[1].tolist())
    await feeder
    assert sorted(got) == list(range(1, exp.shape[0] + 1)), f"sets read: {sorted(got)}"
    # res_valid -> wr_commit takes 2*NCH*NBT + RD_LAT + 4 cycles (psdrx_tone_mirror), whatever the data
    dut._log.info("tone mirror latency res_valid -> committed: %s cycles", lat)
    assert lat and all(v == 2 * p.nch * p.nbt + 2 + 4 for v in lat), f"mirror latency {lat}"
    flags = await tb.rd(R.FLAGS)
    assert flags == 0, f"unexpected FLAGS 0x{flags:x}"
    st = await tb.rd(R.STATUS)
    assert st & R.STATUS_TONE_VALID_MASK


@cocotb.test()
async def test_tone_cfg_errors(dut):
    """Bad input gets a defined status: an out-of-range coefficient address or value is not
    written and sets FLAGS.CFG_ERR (and IRQ_STATUS.FLAGS); W1C clears it."""
    tb = TB(dut, seed=9)
    await tb.reset()
    p = tone_params()
    await tb.wr(R.IRQ_EN, R.IRQ_EN_FLAGS_MASK)
    await tb.wr(R.TONE_COEF_ADDR, p.nbt * p.nsec * 4)          # one past the set
    await tb.wr(R.TONE_COEF_DATA, 5)
    await ClockCycles(dut.clk, 4)
    assert (await tb.rd(R.FLAGS)) & R.FLAGS_CFG_ERR_MASK
    assert int(dut.irq.value) == 1
    await tb.wr(R.FLAGS, R.FLAGS_CFG_ERR_MASK)
    await tb.wr(R.IRQ_STATUS, R.IRQ_STATUS_FLAGS_MASK)
    assert await tb.rd(R.FLAGS) == 0
    assert int(dut.irq.value) == 0
    await tb.wr(R.TONE_COEF_ADDR, 0)
    await tb.wr(R.TONE_COEF_DATA, 1 << p.cw)                   # not a CW-bit word
    await ClockCycles(dut.clk, 4)
    assert (await tb.rd(R.FLAGS)) & R.FLAGS_CFG_ERR_MASK
    await tb.wr(R.FLAGS, R.FLAGS_CFG_ERR_MASK)
    await tb.wr(R.TONE_COEF_DATA, 0xFFFF_FFFF)                 # -1 sign-extended: fine
    await tb.wr(R.TONE_COEF_DATA, (1 << p.cw) - 1)             # -1 zero-extended: fine
    await ClockCycles(dut.clk, 4)
    assert await tb.rd(R.FLAGS) == 0


@cocotb.test()
async def test_gold_multi_access(dut):
    """Gold path through the register block: two agents with different codes of the n = 5
    family (one 6 dB weaker) plus noise, configured over AXI, one interrupt per code period;
    every word of GOLD_RES read over AXI equals the bit-exact model (psdrx.hw.gold.run)."""
    if int(dut.gold_inst.SPH.value) != GOLD_FAST["SPH"]:
        dut._log.info("built with the product Gold parameters: this test runs in the gold_fast build")
        return
    tb = TB(dut, seed=21)
    await tb.reset()
    p = G.Params(nch=4, nslots=4, nmax=GOLD_FAST["NMAX"], sph=GOLD_FAST["SPH"],
                 dc_log2=GOLD_FAST["DC_LOG2"], fe_shift=GOLD_FAST["FE_SHIFT"])
    n = 5
    N = G.length(n)
    agents = [dict(n=n, index=3, amp=(500.0, 420.0, 380.0, 450.0), offset=7.3, phase=0.4, ppm=40.0),
              dict(n=n, index=11, amp=(250.0, 210.0, 190.0, 225.0), offset=19.6, phase=2.1, ppm=-70.0)]
    # + the next period's first half chips: a period is published after them (pass 2)
    x = G.synth_bpsk(4 * 2 * N * p.sph + G.tail_samples(p) + 9, p.sph, agents, sigma=20.0,
                     seed=4)
    cfg = G.Config(n=n, codes=(3, 11, 20, N + 1), enable=(True, True, True, False), acq_shift=9,
                   thr_ps=0x20, thr_pm=0x100)
    exp = G.run(x, p, cfg)
    assert len(exp) == 4

    await tb.wr(R.GOLD_CFG, (n << R.GOLD_CFG_N_SHIFT) | (0b0111 << R.GOLD_CFG_SLOT_EN_SHIFT)
                | (cfg.acq_shift << R.GOLD_CFG_ACQ_SHIFT_SHIFT))
    await tb.wr(R.GOLD_THRESH, (cfg.thr_ps << R.GOLD_THRESH_PEAK2_SHIFT) | (cfg.thr_pm << R.GOLD_THRESH_MEAN_SHIFT))
    for s_, code in enumerate(cfg.codes):
        await tb.wr(R.offset("GOLD_CODE", s_), code)
    await tb.wr(R.IRQ_EN, R.IRQ_EN_GOLD_MASK)
    await tb.wr(R.CTRL, R.CTRL_GOLD_EN_MASK)           # leaves reset: takes the configuration

    feeder = cocotb.start_soon(tb.feed(x, gap=9))       # 10 cycles per sample, as the ADC
    tb.set_pauses(0.3)
    seen = set()
    while len(seen) < len(exp):
        await with_timeout(RisingEdge(dut.irq), 1, "ms")
        await tb.wr(R.IRQ_STATUS, R.IRQ_STATUS_GOLD_MASK)
        seq = await tb.rd(R.GOLD_RES_SEQ)
        assert 1 <= seq <= len(exp), f"GOLD_RES.SEQ {seq}"
        e = exp[seq - 1]
        info = await tb.rd(R.GOLD_RES_INFO)
        assert (info >> R.GOLD_RES_INFO_N_SHIFT) & 0xF == e.n
        assert (info >> R.GOLD_RES_INFO_FLAGS_SHIFT) & 0xFF == e.flags, f"period {seq}: flags"
        for s_, sr in enumerate(e.slots):
            words = {
                "PEAK_LAG": sr.lag, "PEAK2": sr.ratio_ps, "PEAK_MEAN": sr.ratio_pm,
                "DET": (int(sr.detect) | (int(sr.enabled) << 1) |
                        (sr.code << R.GOLD_RES_SLOT_DET_INDEX_SHIFT))}
            for name, val in zip(("SUM_I", "SUM_Q", "HALF_I", "HALF_Q"), sr.moments):
                words[name] = val & 0xFFFFFFFF
            for c in range(4):
                got_lo = await tb.rd(R.offset("GOLD_RES_SLOT_MAG_LO", s_, c))
                got_hi = await tb.rd(R.offset("GOLD_RES_SLOT_MAG_HI", s_, c))
                assert (got_lo | got_hi << 32) == sr.mag[c], \
                    f"period {seq} slot {s_} MAG[{c}]: RTL {got_lo | got_hi << 32} model {sr.mag[c]}"
            for name, val in words.items():
                got = await tb.rd(R.offset("GOLD_RES_SLOT_" + name, s_))
                assert got == val, f"period {seq} slot {s_} {name}: RTL {got} model {val}"
        seen.add(seq)
        dut._log.info("Gold period %d matches the model (lags %s, detect %s)", seq,
                      [sr.lag for sr in e.slots], [sr.detect for sr in e.slots])
    await feeder
    assert exp[-1].slots[0].detect and not exp[-1].slots[3].detect
    assert (await tb.rd(R.STATUS)) & R.STATUS_GOLD_VALID_MASK


# the whole PL's RTL (generated register block included, wherever it lives under hdl/soc);
# the simulators elaborate psdrx_core and what it instantiates
SOURCES = rtl(*PL)


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_soc_core(simulator):
    run(simulator, "psdrx_core", SOURCES, __name__, name="soc_core", parameters=CORE_PARAMS,
        testcases=["test_ids_and_caps", "test_tone_scenario", "test_tone_cfg_errors"])


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_soc_core_gold(simulator):
    # GOLD_FAST's short chips (SPH = 8): psdrx_gold_frontend's phase constants are sized from
    # 32-bit expressions, which Verilator reports as WIDTHTRUNC although every value fits
    run(simulator, "psdrx_core", SOURCES, __name__, name="soc_core_gold",
        parameters={**CORE_PARAMS, **GOLD_FAST}, testcases=["test_ids_and_caps", "test_gold_multi_access"],
        build_args=["-Wno-WIDTHTRUNC"] if simulator == "verilator" else ())
