"""cocotb testbench of hdl/adc/psdrx_adc_capture.v (ADC domain -> Gray-pointer FIFO -> fabric).

Two unrelated clocks; every received word is compared with the sent sequence
(psdrx.hw.adc.capture_lanes of the codes on the pins), first differing index reported.
"""

import os
import random

import numpy as np
import pytest

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import FallingEdge, ReadOnly, RisingEdge

from psdrx.hw import adc
from tb.runner import SIMULATORS, run

NCH, ADC_W = 4, 12


def lanes_of(v, nch=NCH):
    return [((v >> (16 * c)) & 0xFFFF) - (0x10000 if (v >> (16 * c + 15)) & 1 else 0)
            for c in range(nch)]


class TB:
    def __init__(self, dut, adc_period_ps, clk_period_ps=10000):
        self.dut = dut
        self.offset_binary = os.environ.get("ADC_OFFSET_BINARY") == "1"
        self.sent = []      # (codes tuple, otr tuple) driven before each adc_clk rising edge
        self.got = []
        self.ready_prob = 1.0
        self.otr_prob = 0.0
        self.rng = random.Random(int(adc_period_ps))
        dut.adc_data.value = 0
        dut.adc_otr.value = 0
        dut.enable.value = 0
        dut.m_axis_tready.value = 0
        dut.flags_clear.value = 0
        dut.rst.value = 1
        dut.adc_rst.value = 1
        cocotb.start_soon(Clock(dut.clk, clk_period_ps, unit="ps").start())
        cocotb.start_soon(Clock(dut.adc_clk, adc_period_ps, unit="ps").start())

    async def reset(self):
        for _ in range(5):
            await RisingEdge(self.dut.adc_clk)
        self.dut.rst.value = 0
        self.dut.adc_rst.value = 0
        await RisingEdge(self.dut.clk)

    async def drive_adc(self, n):
        """n samples on the pins, changed on the falling edge (stable at the rising edge)."""
        dut = self.dut
        for i in range(n):
            await FallingEdge(dut.adc_clk)
            codes = [(i + 1000 * c) & 0xFFF if c == 0 else self.rng.randrange(4096) for c in range(NCH)]
            otr = [int(self.rng.random() < self.otr_prob) for _ in range(NCH)]
            word = 0
            for c, v in enumerate(codes):
                word |= v << (ADC_W * c)
            dut.adc_data.value = word
            dut.adc_otr.value = sum(b << c for c, b in enumerate(otr))
            self.sent.append((tuple(codes), tuple(otr)))

    async def sink(self):
        dut = self.dut
        while True:
            await RisingEdge(dut.clk)
            dut.m_axis_tready.value = int(self.rng.random() < self.ready_prob)
            await ReadOnly()
            if int(dut.m_axis_tvalid.value) and int(dut.m_axis_tready.value):
                self.got.append(tuple(lanes_of(int(dut.m_axis_tdata.value))))

    def expected(self):
        codes = np.array([c for c, _ in self.sent], dtype=np.int64)
        return adc.capture_lanes(codes, ADC_W, self.offset_binary)

    def check_contiguous(self):
        """Received words are a contiguous run of the sent samples (nothing lost or repeated)."""
        exp = self.expected()
        got = np.array(self.got, dtype=np.int64)
        assert len(got) > 10, f"only {len(got)} words received"
        # lane 0 carries a counter: find the start
        start = int(np.flatnonzero(exp[:, 0] == got[0, 0])[0])
        ref = exp[start:start + len(got)]
        assert len(ref) == len(got), "received more words than sent"
        bad = np.argwhere(ref != got)
        assert len(bad) == 0, (f"{len(bad)} lane values differ, first at word {bad[0][0]} lane "
                               f"{bad[0][1]}: RTL {got[tuple(bad[0])]} expected {ref[tuple(bad[0])]}")
        return start


@cocotb.test()
async def run_slow_adc_backpressure(dut):
    """10 MHz-class ADC clock unrelated to the 100 MHz fabric, random tready: no loss."""
    tb = TB(dut, adc_period_ps=99_730)
    await tb.reset()
    tb.ready_prob = 0.5
    cocotb.start_soon(tb.sink())
    dut.enable.value = 1
    await tb.drive_adc(400)
    dut.enable.value = 0
    await tb.drive_adc(8)
    for _ in range(40):
        await RisingEdge(dut.clk)
    start = tb.check_contiguous()
    # everything after the enable crossed: only the last few samples may still be in flight
    assert start + len(tb.got) >= 400 - 3
    assert int(dut.stat_fifo_ovf.value) == 0
    assert int(dut.stat_otr.value) == 0


@cocotb.test()
async def run_fast_adc_overflow(dut):
    """ADC clock faster than the reader (7.13 ns vs 10 ns, tready 60 %): overflow flag, order kept."""
    tb = TB(dut, adc_period_ps=7_130)
    await tb.reset()
    tb.ready_prob = 0.6
    cocotb.start_soon(tb.sink())
    dut.enable.value = 1
    await tb.drive_adc(600)
    dut.enable.value = 0
    await tb.drive_adc(8)
    for _ in range(20):
        await RisingEdge(dut.clk)
    assert int(dut.stat_fifo_ovf.value) == 1, "overflow not flagged"
    # received words keep their order (lane 0 counter strictly increases modulo 4096)
    exp = tb.expected()
    got = np.array(tb.got, dtype=np.int64)
    idx = [int(np.flatnonzero((exp[:, 0] == g[0]) & np.all(exp == g, axis=1))[0]) for g in got]
    assert all(b > a for a, b in zip(idx, idx[1:])), "words reordered or duplicated"
    # clear: drain and stop, then the flag goes low
    dut.enable.value = 0
    tb.ready_prob = 1.0
    for _ in range(40):
        await RisingEdge(dut.clk)
    dut.flags_clear.value = 1
    await RisingEdge(dut.clk)
    dut.flags_clear.value = 0
    for _ in range(20):
        await RisingEdge(dut.adc_clk)
    for _ in range(5):
        await RisingEdge(dut.clk)
    assert int(dut.stat_fifo_ovf.value) == 0, "overflow flag not cleared"


@cocotb.test()
async def run_otr_flags(dut):
    """Out-of-range bits set the sticky per-channel ADC-saturated flags; flags_clear clears."""
    tb = TB(dut, adc_period_ps=31_410)
    await tb.reset()
    cocotb.start_soon(tb.sink())
    dut.enable.value = 1
    await tb.drive_adc(30)
    await RisingEdge(dut.clk)
    assert int(dut.stat_otr.value) == 0
    # OTR on channel 2 only, for one sample
    await FallingEdge(dut.adc_clk)
    dut.adc_otr.value = 0b0100
    await FallingEdge(dut.adc_clk)
    dut.adc_otr.value = 0
    for _ in range(80):
        await RisingEdge(dut.clk)
    assert int(dut.stat_otr.value) == 0b0100, f"stat_otr {int(dut.stat_otr.value):04b}"
    dut.flags_clear.value = 1
    await RisingEdge(dut.clk)
    dut.flags_clear.value = 0
    await RisingEdge(dut.clk)
    assert int(dut.stat_otr.value) == 0


SOURCES = ["hdl/adc/psdrx_adc_capture.v", "hdl/common/psdrx_async_fifo.v", "hdl/common/psdrx_sync_bit.v"]


@pytest.mark.parametrize("simulator", SIMULATORS)
@pytest.mark.parametrize("offset_binary", [0, 1])
def test_adc_capture(simulator, offset_binary):
    run(simulator, "psdrx_adc_capture", SOURCES, __name__, name=f"adc_capture-ob{offset_binary}",
        parameters={"NCH": NCH, "ADC_W": ADC_W, "OFFSET_BINARY": offset_binary, "FIFO_ADDR_W": 3},
        env={"ADC_OFFSET_BINARY": offset_binary})
