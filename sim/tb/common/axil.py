"""AXI4-Lite master helpers shared by the SoC cocotb testbenches (soc_ctrl, soc_core, soc_top).

quiet_master(dut) builds a cocotbext-axi AxiLiteMaster on the s_axil_* ports with its logs at
WARNING; set_pauses(axil, rng, p) gives every channel an independent random pause pattern
(paused with probability p each cycle, p = 0: none); write_ok / read_ok do one 32-bit access
and assert an OKAY response; write_strb does one write with any byte-strobe pattern
(non-contiguous ones included, which AxiLiteMaster.write cannot express); read_tone_set
reads a tone result set as `psdrx run` does. AxilStabilityMonitor checks, every cycle, that
B and R stay valid and unchanged while VALID is high and READY low. AxilBench is the common
part of a testbench that drives a register block through s_axil_*: clock, master, seeded
pauses, reset, checked reads and writes.
"""
import logging
import random

import cocotb

import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, FallingEdge, ReadOnly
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


class AxilBench:
    """A 100 MHz `clk`, an AXI4-Lite master on s_axil_* and a seeded random generator for its
    pause patterns; `rst` held for `hold` cycles then released `settle` cycles before the
    first access."""

    def __init__(self, dut, seed=1, hold=5, settle=5):
        self.dut = dut
        self.rng = random.Random(seed)
        self.hold, self.settle = hold, settle
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        self.axil = quiet_master(dut)

    def set_pauses(self, p):
        set_pauses(self.axil, self.rng, p)

    async def reset(self):
        self.dut.rst.value = 1
        await ClockCycles(self.dut.clk, self.hold)
        self.dut.rst.value = 0
        await ClockCycles(self.dut.clk, self.settle)

    async def wr(self, addr, value):
        await write_ok(self.axil, addr, value)

    async def rd(self, addr):
        return await read_ok(self.axil, addr)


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


async def write_strb(axil, addr, value, strb):
    """One AXI4-Lite write of the 32-bit `value` to the word at `addr` with the byte strobes
    `strb` (any 4-bit pattern, also non-contiguous or 0), through the master's own AW / W / B
    channels (their pause generators apply). No other write may be in flight on `axil`.
    Returns BRESP."""
    wr = axil.write_if
    assert wr.idle(), "write_strb: another write is in flight on this master"
    assert 0 <= strb <= 0xF, f"write_strb: strobe 0x{strb:x} is not 4 bits"
    aw = wr.aw_channel._transaction_obj()
    aw.awaddr = addr & ~3
    aw.awprot = 0
    w = wr.w_channel._transaction_obj()
    w.wdata = value & 0xFFFFFFFF
    w.wstrb = strb
    await wr.aw_channel.send(aw)
    await wr.w_channel.send(w)
    b = await wr.b_channel.recv()
    return int(b.bresp)


class AxilStabilityMonitor:
    """Checks every cycle of an AXI4-Lite slave's response channels: once BVALID (RVALID) is
    high with BREADY (RREADY) low, the next cycle still has VALID high and the same BRESP
    (RRESP and RDATA). Sampled in the read-only phase after the falling clock edge: the
    values the slave sees at the next rising edge.
    A violation fails the test at once; stalls counts the cycles with VALID high and READY
    low per channel, so a test can assert that the check saw back-pressure."""

    def __init__(self, dut, prefix="s_axil"):
        self.dut = dut
        self.stalls = {"b": 0, "r": 0}
        self.sig = {n: getattr(dut, f"{prefix}_{n}") for n in
                    ("bvalid", "bready", "bresp", "rvalid", "rready", "rresp", "rdata")}
        self.errors = []
        self._task = cocotb.start_soon(self._run())

    def _val(self, name):
        v = self.sig[name].value
        return int(v) if v.is_resolvable else None

    def _fail(self, msg):
        self.errors.append(msg)
        raise AssertionError(msg)

    async def _run(self):
        prev = None
        cycle = 0
        while True:
            await FallingEdge(self.dut.clk)
            await ReadOnly()        # after the writes of testbenches that drive on this edge
            cycle += 1
            now = {n: self._val(n) for n in self.sig}
            if prev is not None:
                if prev["bvalid"] == 1 and prev["bready"] == 0:
                    self.stalls["b"] += 1
                    if now["bvalid"] != 1:
                        self._fail(f"cycle {cycle}: BVALID dropped while BREADY was low")
                    if now["bresp"] != prev["bresp"]:
                        self._fail(f"cycle {cycle}: BRESP changed {prev['bresp']} -> "
                                   f"{now['bresp']} while BVALID high and BREADY low")
                if prev["rvalid"] == 1 and prev["rready"] == 0:
                    self.stalls["r"] += 1
                    if now["rvalid"] != 1:
                        self._fail(f"cycle {cycle}: RVALID dropped while RREADY was low")
                    for n in ("rresp", "rdata"):
                        if now[n] != prev[n]:
                            self._fail(f"cycle {cycle}: {n.upper()} changed {prev[n]} -> "
                                       f"{now[n]} while RVALID high and RREADY low")
            prev = now

    def check(self, min_stalls=0):
        """Fail on any recorded violation, or if either channel saw fewer than min_stalls
        stalled cycles (the check would have been vacuous)."""
        assert not self.errors, self.errors[0]
        for ch, n in self.stalls.items():
            assert n >= min_stalls, (f"only {n} stalled {ch.upper()} cycles seen "
                                     f"(need {min_stalls}): back-pressure too weak")
