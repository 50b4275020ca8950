"""cocotb tests of the Gold path's serial arithmetic against Python integers.

psdrx_gold_div: q = min(num // den, 2^QW - 1), den = 0 -> 2^QW - 1 (the path's ratios);
psdrx_gold_isqrt: root = math.isqrt(x) (the path's magnitudes).  Random operands over all
widths plus the edges (0, 1, powers of two, all ones, saturation boundary); every result is
compared, the first differing operand printed.  Icarus and Verilator.
"""

import math
import os
import random

import pytest

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge, ReadOnly

from tb.runner import SIMULATORS, run

NW, DW, QW = 52, 47, 16
W = 54


async def _reset(dut):
    cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
    dut.start.value = 0
    dut.rst.value = 1
    await ClockCycles(dut.clk, 3)
    dut.rst.value = 0
    await RisingEdge(dut.clk)


async def _run(dut, inputs, limit):
    """Apply one operation, return the result when done pulses (at most `limit` cycles)."""
    for k, v in inputs.items():
        getattr(dut, k).value = v
    dut.start.value = 1
    await RisingEdge(dut.clk)
    dut.start.value = 0
    for cyc in range(limit):
        await ReadOnly()
        if int(dut.done.value):
            out = dut.quot if hasattr(dut, "quot") else dut.root
            res = int(out.value)
            await RisingEdge(dut.clk)
            return res, cyc + 1
        await RisingEdge(dut.clk)
    raise AssertionError(f"done missing for {inputs}")


def _div_cases(rng, n):
    qmax = (1 << QW) - 1
    cases = [(0, 0), (5, 0), (0, 1), (1, 1), ((1 << NW) - 1, 1), ((1 << NW) - 1, (1 << DW) - 1),
             (qmax * 7, 7), (qmax * 7 + 6, 7), ((qmax + 1) * 7, 7), ((qmax + 1) * 7 - 1, 7)]
    for _ in range(n):
        den = rng.getrandbits(rng.randint(1, DW))
        num = rng.getrandbits(rng.randint(1, NW))
        if rng.random() < 0.3 and den:
            num = min(den * rng.randint(0, 1 << (QW + 1)) + rng.randint(0, den - 1), (1 << NW) - 1)
        cases.append((num, den))
    return cases


@cocotb.test()
async def test_div(dut):
    """Every quotient equals min(num // den, 2^QW - 1); done QW + 1 cycles after start
    (1 when saturated)."""
    await _reset(dut)
    rng = random.Random(7)
    qmax = (1 << QW) - 1
    for num, den in _div_cases(rng, int(os.environ.get("ARITH_N", "1500"))):
        got, cyc = await _run(dut, {"num": num, "den": den}, QW + 4)
        want = qmax if den == 0 else min(num // den, qmax)
        assert got == want, f"div({num}, {den}): RTL {got} model {want}"
        sat = den == 0 or num >= den << QW
        assert cyc == (1 if sat else QW + 1), (num, den, cyc)


@cocotb.test()
async def test_isqrt(dut):
    """Every root equals math.isqrt(x), done W/2 + 1 cycles after start."""
    await _reset(dut)
    rng = random.Random(9)
    xs = [0, 1, 2, 3, 4, (1 << W) - 1, 1 << (W - 1), (1 << (W - 2)) - 1]
    xs += [k * k for k in (1, 2, 3, 1000, (1 << (W // 2)) - 1)]
    xs += [k * k - 1 for k in (2, 3, 1000, (1 << (W // 2)) - 1)]
    xs += [rng.getrandbits(rng.randint(1, W)) for _ in range(int(os.environ.get("ARITH_N", "1500")))]
    for x in xs:
        got, cyc = await _run(dut, {"x": x}, W // 2 + 4)
        assert got == math.isqrt(x), f"isqrt({x}): RTL {got} model {math.isqrt(x)}"
        assert cyc == W // 2 + 1, (x, cyc)


def _run_block(simulator, top, params, test):
    run(simulator, top, [f"hdl/gold/{top}.v"], __name__, name=f"gold_arith-{top}",
        parameters=params, testcases=[test])


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_gold_div(simulator):
    _run_block(simulator, "psdrx_gold_div", dict(NW=NW, DW=DW, QW=QW), "test_div")


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_gold_isqrt(simulator):
    _run_block(simulator, "psdrx_gold_isqrt", dict(W=W), "test_isqrt")
