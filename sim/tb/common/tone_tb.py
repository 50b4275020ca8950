"""Testbench helpers shared by the tone-path cocotb tests (sim/tb/tone_path: NCH 4, and
sim/tb/pcpa_tone16: the same RTL with NCH 16): lane packing, the word-for-word comparison
with the model, the stream source with random idle cycles and the coefficient loader."""

import numpy as np
from cocotb.triggers import ReadOnly, RisingEdge

from psdrx.hw import tone


def pack_lanes(vals, w: int = 16) -> int:
    """{lane[n-1], ..., lane[0]}, each lane w bits (two's complement)."""
    out = 0
    for i, v in enumerate(vals):
        out |= (int(v) & ((1 << w) - 1)) << (i * w)
    return out


def assert_equal(name, got, exp):
    """Every word of got equals the model's exp, else the count and the first differing index."""
    got, exp = np.asarray(got), np.asarray(exp)
    assert got.shape == exp.shape, f"{name}: shape {got.shape} != model {exp.shape}"
    if not np.array_equal(got, exp):
        bad = np.argwhere(got != exp)
        i = tuple(bad[0])
        raise AssertionError(f"{name}: {len(bad)} words differ, first at index {i}: "
                             f"RTL {got[i]} model {exp[i]}")


async def send_samples(dut, samples, pause=0.0, rng=None):
    """Drive samples (N, nch) on s_axis_tdata / tvalid, one word per accepted cycle;
    pause = probability of an idle cycle (rng: a random.Random)."""
    words = [pack_lanes(row) for row in np.asarray(samples)]
    i = 0
    await RisingEdge(dut.clk)
    while i < len(words):
        valid = not (pause and rng.random() < pause)
        dut.s_axis_tvalid.value = int(valid)
        dut.s_axis_tdata.value = words[i]
        await ReadOnly()
        ready = int(dut.s_axis_tready.value)
        await RisingEdge(dut.clk)
        if valid and ready:
            i += 1
    dut.s_axis_tvalid.value = 0


async def write_coefs(dut, p, coefs, commit=True):
    """Write the band-pass words of `coefs` (psdrx.hw.tone layout for parameters p) through
    cfg_coef_we / addr / data, one per cycle, then pulse cfg_commit for one cycle (commit)
    and wait one more edge."""
    for addr, word in tone.coef_writes(p, coefs):
        await RisingEdge(dut.clk)
        dut.cfg_coef_we.value = 1
        dut.cfg_coef_addr.value = addr
        dut.cfg_coef_data.value = word
    await RisingEdge(dut.clk)
    dut.cfg_coef_we.value = 0
    if commit:
        dut.cfg_commit.value = 1
        await RisingEdge(dut.clk)
        dut.cfg_commit.value = 0
    await RisingEdge(dut.clk)
