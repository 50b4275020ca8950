"""cocotb test of psdrx_top, the whole PL: scenario samples (psdrx.scenario) enter either
through the replay test source, loaded over AXI4-Lite exactly as the ARM application does, or
through the ADC pins driven by an ADC model clocked by the forwarded adc_clk0_out/adc_clk1_out.
The tone results read over AXI (IRQ, SEQ first, then the set) are compared word for word with
the bit-exact model psdrx.hw.tone fed with the same samples."""

import cocotb
import numpy as np
import pytest
from cocotb.triggers import ClockCycles, RisingEdge, with_timeout

from psdrx import regs as R
from psdrx import scenario
from psdrx import design
from psdrx.hw import tone
from tb.common.axil import AxilBench, read_tone_set
from tb.runner import PL, SIMULATORS, rtl, run

HOP, K = 40, 2               # 1000 ADC samples per hop, window of 2 hops
FREQS = (40e3, 50e3, 60e3, 80e3)
IMPACT = ((1.0, -0.5), (-2.0, 1.0), (0.5, 2.5), (-1.5, -1.5))


class TB(AxilBench):
    def __init__(self, dut, seed=1):
        # the first access 200 cycles after reset: the stretched reset (128 cycles) has ended
        super().__init__(dut, seed, hold=10, settle=200)
        dut.adc_data.value = 0
        dut.adc_otr.value = 0
        self.p = tone.ToneHwParams()
        self.beats = []
        cocotb.start_soon(self.watch_reads())

    async def watch_reads(self):
        """Fail with the address if a read returns an unresolved word."""
        dut = self.dut
        addr = None
        while True:
            await RisingEdge(dut.clk)
            if dut.s_axil_arvalid.value == 1 and dut.s_axil_arready.value == 1:
                addr = int(dut.s_axil_araddr.value)
            if dut.s_axil_rvalid.value == 1 and not dut.s_axil_rdata.value.is_resolvable:
                raise AssertionError(f"read of 0x{addr:04x} returned {dut.s_axil_rdata.value}")

    async def monitor_core_input(self):
        """Record every beat the core accepts (to check the source path end to end)."""
        dut = self.dut
        while True:
            await RisingEdge(dut.clk)
            if int(dut.core_inst.s_axis_tvalid.value) and int(dut.core_inst.s_axis_tready.value):
                v = int(dut.core_inst.s_axis_tdata.value)
                self.beats.append([((v >> (16 * c)) & 0xFFFF) - (0x10000 if (v >> (16 * c + 15)) & 1 else 0)
                                   for c in range(4)])

    async def configure_tone(self):
        """As psdrx run: coefficients, commit, hop, window, interrupt enable."""
        coefs = design.bank_coefs(self.p)
        for addr, word in tone.coef_writes(self.p, coefs):
            await self.wr(R.TONE_COEF_ADDR, addr)
            await self.wr(R.TONE_COEF_DATA, word)
        await self.wr(R.TONE_COMMIT, 1)
        await self.wr(R.TONE_HOP, HOP)
        await self.wr(R.TONE_WINDOW, K)
        await self.wr(R.IRQ_EN, R.IRQ_EN_TONE_MASK)
        return coefs

    async def collect_sets(self, nsets, timeout_ms=4):
        got = {}
        while len(got) < nsets:
            await with_timeout(RisingEdge(self.dut.irq), timeout_ms, "ms")
            await self.wr(R.IRQ_STATUS, R.IRQ_STATUS_TONE_MASK)
            seq, vals = await read_tone_set(self.axil, self.p.nbt, 4)
            got[seq] = vals
        return got


def compare_sets(got, samples, p, coefs):
    exp = tone.run_tone_path(np.asarray(samples, dtype=np.int64), p, coefs, HOP, K)["res"]
    for seq, vals in sorted(got.items()):
        assert 1 <= seq <= exp.shape[0], f"SEQ {seq} beyond the {exp.shape[0]} sets the model has"
        e = exp[seq - 1]
        for i, (a, b) in enumerate(zip(vals.reshape(-1), e.reshape(-1))):
            assert a == b, f"set {seq}: first difference at band*4+ch = {i}: RTL {a} model {int(b)}"
    return exp


def record(n, seed):
    return np.asarray(scenario.quick_record("tone", n_samples=n, snr_db=30.0, seed=seed,
                                            freqs=FREQS, impact_mm=IMPACT), dtype=np.int64)


@cocotb.test()
async def test_replay_scenario(dut):
    """A 1000-sample scenario record loaded into the replay memory over AXI, played in a loop
    by the PL test source at 10 MS/s; three result sets compared with the model."""
    tb = TB(dut, seed=3)
    await tb.reset()
    assert await tb.rd(R.MAGIC) == R.MAGIC_VALUE
    caps1 = await tb.rd(R.CAPS1)
    depth_log2 = (caps1 >> R.CAPS1_REPLAY_LOG2_SHIFT) & 0xFF
    assert depth_log2 == 12
    rec = record(1000, seed=11)
    tb.set_pauses(0.2)
    for i, row in enumerate(rec):
        lo = (int(row[0]) & 0xFFFF) | ((int(row[1]) & 0xFFFF) << 16)
        hi = (int(row[2]) & 0xFFFF) | ((int(row[3]) & 0xFFFF) << 16)
        await tb.wr(R.REPLAY_ADDR, i)
        await tb.wr(R.REPLAY_DATA_LO, lo)
        await tb.wr(R.REPLAY_DATA_HI, hi)
    await tb.wr(R.REPLAY_LEN, len(rec))
    await tb.wr(R.TSRC_RATE, 10)
    coefs = await tb.configure_tone()
    await tb.wr(R.CTRL, R.CTRL_TONE_EN_MASK | R.CTRL_SRC_SEL_MASK)
    cocotb.start_soon(tb.monitor_core_input())
    await tb.wr(R.TSRC_CTRL, 4)                       # replay: starts at record index 0
    got = await tb.collect_sets(3)
    await tb.wr(R.TSRC_CTRL, 0)
    n = len(tb.beats)
    looped = np.tile(rec, (n // len(rec) + 1, 1))[:n]
    assert np.array_equal(np.asarray(tb.beats), looped), "test source did not replay the record"
    compare_sets(got, looped, tb.p, coefs)
    assert await tb.rd(R.FLAGS) == 0
    # an index beyond the record memory is refused with CFG_ERR
    await tb.wr(R.REPLAY_ADDR, 1 << depth_log2)
    await tb.wr(R.REPLAY_DATA_HI, 0)
    await ClockCycles(dut.clk, 4)
    assert (await tb.rd(R.FLAGS)) & R.FLAGS_CFG_ERR_MASK


@cocotb.test()
async def test_adc_pins_scenario(dut):
    """Scenario samples on the ADC pins, clocked by the forwarded adc_clk0_out: the capture,
    clock crossing, source mux and tone path end to end; results over AXI vs the model."""
    tb = TB(dut, seed=4)
    await tb.reset()
    x = record(4200, seed=12)

    async def adc_model():
        # an ideal AD9238-class pair: new data shortly after each rising sample-clock edge
        i = 0
        while True:
            await RisingEdge(dut.adc_clk0_out)
            await ClockCycles(dut.clk, 2)
            row = x[i % len(x)]
            word = 0
            for c in range(4):
                word |= (int(row[c]) & 0xFFF) << (12 * c)
            dut.adc_data.value = word
            i += 1

    cocotb.start_soon(adc_model())
    coefs = await tb.configure_tone()
    await tb.wr(R.CTRL, R.CTRL_TONE_EN_MASK)          # SRC_SEL = 0: the ADC
    cocotb.start_soon(tb.monitor_core_input())
    await tb.wr(R.CTRL, R.CTRL_TONE_EN_MASK | R.CTRL_ADC_EN_MASK)
    got = await tb.collect_sets(2, timeout_ms=8)
    beats = np.asarray(tb.beats)
    # the captured stream is a contiguous run of the driven samples
    start = next(s for s in range(len(x)) if np.array_equal(x[s], beats[0])
                 and np.array_equal(x[(s + np.arange(8)) % len(x)], beats[:8]))
    idx = (start + np.arange(len(beats))) % len(x)
    assert np.array_equal(beats, x[idx]), "captured samples are not the driven ones in order"
    compare_sets(got, beats, tb.p, coefs)
    flags = await tb.rd(R.FLAGS)
    assert flags == 0, f"FLAGS 0x{flags:x} (ADC FIFO overflow or saturation)"
    st = await tb.rd(R.STATUS)
    assert st & R.STATUS_SRC_ACTIVE_MASK


SOURCES = rtl(*PL)


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_soc_top(simulator):
    run(simulator, "psdrx_top", SOURCES, __name__, name="soc_top")
