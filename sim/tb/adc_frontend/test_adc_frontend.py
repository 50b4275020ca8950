"""cocotb testbench of hdl/adc/psdrx_adc_frontend.v: PL test source patterns (constant, ramp,
PRBS, replay of a loaded record) at several rates with back-pressure, compared word by word with
psdrx.hw.adc.test_source, and the ADC path selected through the same output register.
"""

import random

import numpy as np
import pytest

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import FallingEdge, ReadOnly, RisingEdge

from psdrx.hw import adc
from tb.runner import SIMULATORS, run

NCH, REC_AW = 4, 6


def pack(vals):
    return sum((int(v) & 0xFFFF) << (16 * c) for c, v in enumerate(vals))


def unpack(v):
    return [((v >> (16 * c)) & 0xFFFF) - (0x10000 if (v >> (16 * c + 15)) & 1 else 0) for c in range(NCH)]


class TB:
    def __init__(self, dut):
        self.dut = dut
        self.rng = random.Random(5)
        self.ready_prob = 1.0
        self.got = []
        self.beat_cycles = []
        self.cycle = 0
        for name in ("adc_data", "adc_otr", "cfg_adc_enable", "cfg_src", "cfg_tst_mode", "cfg_tst_value",
                     "cfg_rec_len", "rec_wr_en", "rec_wr_addr", "rec_wr_data", "m_axis_tready", "flags_clear"):
            getattr(dut, name).value = 0
        dut.cfg_tst_rate.value = 1
        dut.rst.value = 1
        dut.adc_rst.value = 1
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        cocotb.start_soon(Clock(dut.adc_clk, 100.3, unit="ns").start())

    async def reset(self):
        for _ in range(4):
            await RisingEdge(self.dut.adc_clk)
        self.dut.rst.value = 0
        self.dut.adc_rst.value = 0
        cocotb.start_soon(self.sink())
        await RisingEdge(self.dut.clk)

    async def sink(self):
        dut = self.dut
        while True:
            await RisingEdge(dut.clk)
            self.cycle += 1
            dut.m_axis_tready.value = int(self.rng.random() < self.ready_prob)
            await ReadOnly()
            if int(dut.m_axis_tvalid.value) and int(dut.m_axis_tready.value):
                self.got.append(unpack(int(dut.m_axis_tdata.value)))
                self.beat_cycles.append(self.cycle)

    async def load_record(self, rec):
        dut = self.dut
        for a, row in enumerate(rec):
            await RisingEdge(dut.clk)
            dut.rec_wr_en.value = 1
            dut.rec_wr_addr.value = a
            dut.rec_wr_data.value = pack(row)
        await RisingEdge(dut.clk)
        dut.rec_wr_en.value = 0

    async def run_mode(self, mode, n, rate=1, value=None, rec_len=0):
        dut = self.dut
        dut.cfg_tst_mode.value = 0
        dut.cfg_src.value = 1
        dut.cfg_tst_rate.value = rate
        dut.cfg_tst_value.value = pack(value if value is not None else [0] * NCH)
        dut.cfg_rec_len.value = rec_len
        for _ in range(4):
            await RisingEdge(dut.clk)
        self.got.clear()
        self.beat_cycles.clear()
        dut.cfg_tst_mode.value = mode
        while len(self.got) < n:
            await RisingEdge(dut.clk)
        dut.cfg_tst_mode.value = 0
        return np.array(self.got[:n], dtype=np.int64)


def check(name, got, exp):
    bad = np.argwhere(got != exp)
    assert len(bad) == 0, f"{name}: {len(bad)} values differ, first at beat {bad[0][0]} lane {bad[0][1]}: " \
                          f"RTL {got[tuple(bad[0])]} model {exp[tuple(bad[0])]}"


@cocotb.test()
async def run_patterns(dut):
    """Constant, ramp, PRBS at rate 1 (with back-pressure) and rate 10 (the ADC cadence)."""
    tb = TB(dut)
    await tb.reset()
    value = [-2048, 2047, 0x123, -5]
    for rate, ready in ((1, 0.6), (10, 1.0)):
        tb.ready_prob = ready
        for mode in (adc.MODE_CONST, adc.MODE_RAMP, adc.MODE_PRBS):
            got = await tb.run_mode(mode, 300, rate=rate, value=value)
            check(f"mode {mode} rate {rate}", got, adc.test_source(mode, 300, NCH, value=value))
        if rate == 10:
            gaps = np.diff(tb.beat_cycles)
            assert gaps.min() == 10, f"beats closer than cfg_rate: {gaps.min()}"


@cocotb.test()
async def run_replay(dut):
    """Replay of a loaded record, full depth and a shorter length, with back-pressure."""
    tb = TB(dut)
    await tb.reset()
    rng = np.random.default_rng(2)
    depth = 1 << REC_AW
    rec = rng.integers(-2048, 2048, size=(depth, NCH))
    await tb.load_record(rec)
    tb.ready_prob = 0.7
    for rec_len in (depth, 25, 1, 0, depth + 7):
        got = await tb.run_mode(adc.MODE_REPLAY, 3 * depth + 5, rate=1, rec_len=rec_len)
        check(f"replay len {rec_len}", got, adc.test_source(adc.MODE_REPLAY, 3 * depth + 5, NCH, record=rec,
                                                          rec_len=rec_len, rec_depth=depth))


@cocotb.test()
async def run_adc_select(dut):
    """cfg_src = 0 passes the captured ADC samples; the test source is paused meanwhile."""
    tb = TB(dut)
    await tb.reset()
    tb.ready_prob = 0.8
    dut.cfg_tst_mode.value = adc.MODE_RAMP
    dut.cfg_tst_value.value = pack([1, 1, 1, 1])
    dut.cfg_src.value = 0
    dut.cfg_adc_enable.value = 1
    sent = []
    for i in range(120):
        await FallingEdge(dut.adc_clk)
        codes = [(i + 7 * c) & 0xFFF for c in range(NCH)]
        dut.adc_data.value = sum(v << (12 * c) for c, v in enumerate(codes))
        sent.append(codes)
    dut.cfg_adc_enable.value = 0
    for _ in range(8):
        await FallingEdge(dut.adc_clk)
        sent.append(codes)
    for _ in range(30):
        await RisingEdge(dut.clk)
    exp = adc.capture_lanes(np.array(sent), 12, False)
    got = np.array(tb.got, dtype=np.int64)
    start = int(np.flatnonzero(exp[:, 0] == got[0, 0])[0])
    check("ADC through the frontend", got, exp[start:start + len(got)])
    assert len(got) >= 110
    # switch to the test source: the ramp starts from its beginning
    got2 = await tb.run_mode(adc.MODE_RAMP, 50, value=[3, 5, 7, 11])
    check("ramp after ADC", got2, adc.test_source(adc.MODE_RAMP, 50, NCH, value=[3, 5, 7, 11]))


SOURCES = [f"hdl/adc/{f}" for f in ("psdrx_adc_frontend.v", "psdrx_adc_capture.v", "psdrx_test_source.v")] + \
          [f"hdl/common/{f}" for f in ("psdrx_async_fifo.v", "psdrx_sync_bit.v")]


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_adc_frontend(simulator):
    run(simulator, "psdrx_adc_frontend", SOURCES, __name__, name="adc_frontend",
        parameters={"NCH": NCH, "REC_AW": REC_AW})
