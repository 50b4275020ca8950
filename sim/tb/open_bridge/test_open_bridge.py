"""cocotb testbench of psdrx_axi3_lite (the open-flow top's M_AXI_GP0 -> AXI4-Lite bridge):
cocotbext-axi's AxiMaster (bursts of 1..16 beats, INCR and FIXED, byte strobes, random
IDs) against an AxiLiteRam on the Lite side, with random pauses on every channel of both
buses. Every read word is compared with a byte model of the 64 KiB window; writes and
reads at 0x43C0_xxxx land at Lite address xxxx; BID/RID are checked by the master.
"""
import random

import cocotb
import pytest
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, with_timeout
from cocotbext.axi import AxiBurstType, AxiBus, AxiLiteBus, AxiLiteRam, AxiMaster

from tb.runner import SIMULATORS, run

BASE = 0x43C0_0000
SOURCES = ["hdl/openflow/psdrx_axi3_lite.v", "sim/tb/open_bridge/tb_open_bridge.v"]


def pauses(rng, p):
    while True:
        yield rng.random() < p


@cocotb.test()
async def bursts_match_model(dut):
    rng = random.Random(7)
    cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
    master = AxiMaster(AxiBus.from_prefix(dut, "s_axi"), dut.clk, dut.rst, max_burst_len=16)
    ram = AxiLiteRam(AxiLiteBus.from_prefix(dut, "m_axil"), dut.clk, dut.rst, size=1 << 16)
    for ch in (master.write_if.aw_channel, master.write_if.w_channel, master.write_if.b_channel,
               master.read_if.ar_channel, master.read_if.r_channel,
               ram.write_if.aw_channel, ram.write_if.w_channel, ram.write_if.b_channel,
               ram.read_if.ar_channel, ram.read_if.r_channel):
        ch.set_pause_generator(pauses(random.Random(rng.random()), 0.3))
    dut.rst.value = 1
    await ClockCycles(dut.clk, 5)
    dut.rst.value = 0
    await ClockCycles(dut.clk, 2)

    model = bytearray(1 << 16)
    for _ in range(60):
        beats = rng.randint(1, 16)
        off = rng.randrange(0, (1 << 16) - 4 * beats, 4)
        if rng.random() < 0.7:
            data = bytes(rng.randrange(256) for _ in range(4 * beats))
            resp = await with_timeout(master.write(BASE + off, data), 100, "us")
            assert int(resp.resp) == 0
            model[off:off + len(data)] = data
        # a narrow, unaligned write (byte strobes)
        if rng.random() < 0.3:
            o = off + rng.randrange(4)
            b = bytes([rng.randrange(256)])
            await with_timeout(master.write(BASE + o, b), 100, "us")
            model[o] = b[0]
        got = await with_timeout(master.read(BASE + off, 4 * beats), 100, "us")
        assert got.data == bytes(model[off:off + 4 * beats]), f"read 0x{off:04x} x{beats}"
        assert ram.read(off, 4 * beats) == bytes(model[off:off + 4 * beats])

    # FIXED bursts: every beat goes to the same word (last write wins, reads repeat it)
    off = 0x100
    data = bytes(range(16))
    await with_timeout(master.write(BASE + off, data, burst=AxiBurstType.FIXED), 100, "us")
    assert ram.read(off, 4) == data[12:16] and ram.read(off + 4, 4) == bytes(model[off + 4:off + 8])
    got = await with_timeout(master.read(BASE + off, 16, burst=AxiBurstType.FIXED), 100, "us")
    assert got.data == data[12:16] * 4


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_open_bridge(simulator):
    run(simulator, "tb_open_bridge", SOURCES, __name__, name="open_bridge")
