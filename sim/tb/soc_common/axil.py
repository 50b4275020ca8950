"""AXI4-Lite master helpers shared by the SoC cocotb testbenches (soc_ctrl, soc_core, soc_top).

quiet_master(dut) builds a cocotbext-axi AxiLiteMaster on the s_axil_* ports with its logs at
WARNING; set_pauses(axil, rng, p) gives every channel an independent random pause pattern
(paused with probability p each cycle, p = 0: none); write_ok / read_ok do one 32-bit access
and assert an OKAY response; read_tone_set reads a tone result set as `psdrx run` does.
"""
import logging
import random

import numpy as np
from cocotbext.axi import AxiLiteBus, AxiLiteMaster

from psdrx import regs as R


def pause_gen(rng, p):
    """Random pause pattern: paused with probability p each cycle."""
    while True:
        yield rng.random() < p


def channels(axil):
    """The five channels of an AxiLiteMaster: AW, W, B, AR, R."""
    return (axil.write_if.aw_channel, axil.write_if.w_channel, axil.write_if.b_channel,
            axil.read_if.ar_channel, axil.read_if.r_channel)


def quiet_master(dut, prefix="s_axil"):
    axil = AxiLiteMaster(AxiLiteBus.from_prefix(dut, prefix), dut.clk, dut.rst)
    for obj in (axil.write_if, axil.read_if) + channels(axil):
        obj.log.setLevel(logging.WARNING)
    return axil


def set_pauses(axil, rng, p):
    for ch in channels(axil):
        ch.set_pause_generator(pause_gen(random.Random(rng.random()), p) if p else None)


async def write_ok(axil, addr, value):
    resp = await axil.write(addr, int(value & 0xFFFFFFFF).to_bytes(4, "little"))
    assert int(resp.resp) == 0, f"write 0x{addr:04x}: resp {int(resp.resp)}"


async def read_ok(axil, addr):
    resp = await axil.read(addr, 4)
    assert int(resp.resp) == 0, f"read 0x{addr:04x}: resp {int(resp.resp)}"
    return int.from_bytes(resp.data, "little")


async def read_tone_set(axil, nbt, nch):
    """TONE_RES as the ARM app reads it: SEQ first (latches the set), then every LO/HI word.
    Returns (seq, (nbt, nch) object array of the 64-bit sums of squares)."""
    seq = await read_ok(axil, R.TONE_RES_SEQ)
    vals = np.zeros((nbt, nch), dtype=object)
    for b in range(nbt):
        for c in range(nch):
            e = b * 4 + c
            lo = await read_ok(axil, R.offset("TONE_RES_SUMSQ_LO", e))
            hi = await read_ok(axil, R.offset("TONE_RES_SUMSQ_HI", e))
            vals[b, c] = lo | (hi << 32)
    return seq, vals
