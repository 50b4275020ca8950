"""cocotb testbench of psdrx_ctrl: AXI4-Lite slave + generated register file + RAM-backed
capture-on-read snapshots + level interrupt, against the integer register model
(soc_common/regmodel.py). Result sets are streamed into the <area>_wr_* ports word by word
(random order, random gaps) and committed, as psdrx_core's producers do.

Every read word, every write response, every field output port, the interrupt and the
number of pulses on every pulse port are compared with the model; AXI pauses on all five
channels (aw, w, b, ar, r) are switched on in most tests. Writes use contiguous and
non-contiguous byte strobes. In every test a monitor (AxilStabilityMonitor) checks each
cycle that BVALID/BRESP and RVALID/RRESP/RDATA stay unchanged while VALID is high and READY
low.
"""
import logging
import random
import sys
from pathlib import Path

import cocotb
import pytest
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, Combine, FallingEdge, RisingEdge

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "soc_common"))
from axil import (AxilStabilityMonitor, channels, pause_gen, quiet_master,  # noqa: E402
                  set_pauses, write_strb)
from regmodel import OKAY, SLVERR, RegModel  # noqa: E402

from psdrx import regs as R  # noqa: E402


class TB:
    def __init__(self, dut, seed=1, master=True):
        self.dut = dut
        self.rng = random.Random(seed)
        self.log = logging.getLogger("cocotb.tb")
        self.log.setLevel(logging.INFO)
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        if not master:
            self.axil = None
            for sig in ("awaddr", "awprot", "awvalid", "wdata", "wstrb", "wvalid", "bready",
                        "araddr", "arprot", "arvalid", "rready"):
                getattr(dut, "s_axil_" + sig).value = 0
        else:
            self.axil = quiet_master(dut)
        self.mon = AxilStabilityMonitor(dut)
        self.model = RegModel()
        self.hwin = self.model.hwin_ports()
        for p in self.hwin:
            getattr(dut, p).value = 0
        self.hwset_ports = [(name, f["name"]) for name, reg in R.REGISTERS.items()
                            if not reg["ext"] for f in reg["fields"] if f["hwset"]]
        for name, fld in self.hwset_ports:
            getattr(dut, RegModel.port(name, fld) + "_hwset").value = 0
        for area in self.model.ext:
            for sig in ("wr_en", "wr_addr", "wr_data", "wr_commit", "clear"):
                getattr(dut, f"{area.lower()}_{sig}").value = 0
        self.pulse_count = {p: 0 for p in self.model.pulse_ports()}
        cocotb.start_soon(self._pulse_monitor())

    def set_pauses(self, p, p_resp=None):
        """Pause every channel with probability p each cycle; B and R (BREADY / RREADY
        back-pressure) with p_resp instead if given."""
        set_pauses(self.axil, self.rng, p)
        if p_resp is not None:
            for ch in channels(self.axil)[2::3]:
                ch.set_pause_generator(pause_gen(random.Random(self.rng.random()), p_resp))

    async def _pulse_monitor(self):
        handles = {p: getattr(self.dut, p) for p in self.pulse_count}
        while True:
            await RisingEdge(self.dut.clk)
            for p, h in handles.items():
                if h.value.is_resolvable and int(h.value):
                    self.pulse_count[p] += 1

    async def reset(self):
        self.dut.rst.value = 1
        await ClockCycles(self.dut.clk, 5)
        self.dut.rst.value = 0
        await ClockCycles(self.dut.clk, 2)

    # ------------------------------------------------------------------ bus
    async def write(self, addr, data, strb=0xF):
        """32-bit write with a contiguous byte-strobe pattern; checks the response."""
        lanes = [b for b in range(4) if strb >> b & 1]
        assert lanes and lanes == list(range(lanes[0], lanes[-1] + 1)), "contiguous strobes only"
        payload = ((data >> (8 * lanes[0])) & ((1 << (8 * len(lanes))) - 1)).to_bytes(len(lanes), "little")
        resp = await self.axil.write(addr + lanes[0], payload)
        exp = self.model.write(addr, data, strb)
        assert int(resp.resp) == exp, f"write 0x{addr:04x}: resp {int(resp.resp)} != {exp}"
        await ClockCycles(self.dut.clk, 2)
        self.check_ports(f"after write 0x{addr:04x}")

    async def write_strb(self, addr, data, strb):
        """32-bit write with any byte-strobe pattern (non-contiguous too); checks the
        response and every port against the model."""
        resp = await write_strb(self.axil, addr, data, strb)
        exp = self.model.write(addr, data, strb)
        assert resp == exp, f"write 0x{addr:04x} strb {strb:04b}: resp {resp} != {exp}"
        await ClockCycles(self.dut.clk, 2)
        self.check_ports(f"after write 0x{addr:04x} strb {strb:04b}")

    async def read(self, addr):
        resp = await self.axil.read(addr, 4)
        got = int.from_bytes(resp.data, "little")
        exp, eresp = self.model.read(addr)
        assert int(resp.resp) == eresp, f"read 0x{addr:04x}: resp {int(resp.resp)} != {eresp}"
        assert got == exp, f"read 0x{addr:04x}: 0x{got:08x} != model 0x{exp:08x}"
        return got

    # ------------------------------------------------------------------ hardware side
    def check_ports(self, where=""):
        for port, exp in self.model.outputs().items():
            got = int(getattr(self.dut, port).value)
            assert got == exp, f"{where}: port {port} = 0x{got:x}, model 0x{exp:x}"
        assert int(self.dut.irq.value) == self.model.irq(), f"{where}: irq != model"
        for p, n in self.pulse_count.items():
            assert n == self.model.pulses[p], f"{where}: {n} pulses on {p}, model {self.model.pulses[p]}"

    def drive_hwin(self, port, value):
        name, fld, width, n = self.hwin[port]
        for k, (idx, _) in enumerate(R.elements(name)):
            self.model.set_hwin(name, fld, (value >> (k * width)) & ((1 << width) - 1), idx)
        getattr(self.dut, port).value = value

    async def pulse_hwset(self, name, fld, bits):
        h = getattr(self.dut, RegModel.port(name, fld) + "_hwset")
        await FallingEdge(self.dut.clk)
        h.value = bits
        await FallingEdge(self.dut.clk)
        h.value = 0
        self.model.hwset(name, fld, bits)
        await ClockCycles(self.dut.clk, 2)
        self.check_ports(f"after hwset {name}.{fld}")

    async def publish(self, area, words, gap=0.3, commit_with_last=None):
        """Stream the mapped words of `words` (all the area's words, word 0 = SEQ) into the
        area's write port in random order with random idle cycles, then commit (in the
        cycle of the last word or after it). The model takes the set at the commit edge."""
        dut, rng = self.dut, self.rng
        en = area.lower()
        h_en, h_addr, h_data, h_commit = (getattr(dut, f"{en}_{s}") for s in
                                          ("wr_en", "wr_addr", "wr_data", "wr_commit"))
        order = self.model.ext_words(area)
        rng.shuffle(order)
        if commit_with_last is None:
            commit_with_last = rng.random() < 0.5
        await FallingEdge(dut.clk)
        for n, k in enumerate(order):
            while rng.random() < gap:
                h_en.value = 0
                await FallingEdge(dut.clk)
            h_en.value = 1
            h_addr.value = k
            h_data.value = int(words[k]) & 0xFFFFFFFF
            if n == len(order) - 1 and commit_with_last:
                h_commit.value = 1
            await FallingEdge(dut.clk)
            h_commit.value = 0
        h_en.value = 0
        if not commit_with_last:
            h_commit.value = 1
            await FallingEdge(dut.clk)
            h_commit.value = 0
        self.model.set_pub(area, words)

    async def clear(self, area):
        await FallingEdge(self.dut.clk)
        getattr(self.dut, area.lower() + "_clear").value = 1
        await FallingEdge(self.dut.clk)
        getattr(self.dut, area.lower() + "_clear").value = 0
        self.model.clear(area)


def set_words(area, seq):
    """A result set whose every word is a function of its sequence number."""
    words = R.__dict__[area + "_SIZE"] // 4
    return [seq & 0xFFFFFFFF] + [((seq * 0x9E3779B1) ^ (k * 0x85EBCA77)) & 0xFFFFFFFF
                                 for k in range(1, words)]


def writable(model):
    out = []
    for a, (name, idx) in model.addr.items():
        reg = R.REGISTERS[name]
        if not reg["ext"] and any(f["kind"] == "store" for f in reg["fields"]):
            out.append(a)
    return sorted(out)


def unmapped(model, rng):
    while True:
        a = rng.randrange(0, R.MAP_SIZE, 4)
        if a not in model.addr:
            return a


# ====================================================================== tests
@cocotb.test()
async def test_reset_values(dut):
    """Every mapped register reads its reset / hardware value; ids are right."""
    tb = TB(dut, seed=11)
    tb.set_pauses(0.3)
    caps = dict(caps0_nch=4, caps0_nbands=4, caps0_nslots=4, caps0_adc_bits=12)
    for p, v in caps.items():
        tb.drive_hwin(p, v)
    await tb.reset()
    tb.check_ports("after reset")
    assert await tb.read(R.MAGIC) == 0x50534452
    assert (await tb.read(R.VERSION)) >> 16 == R.REGISTERS["VERSION"]["fields"][1]["reset"]
    for a in tb.model.mapped_addresses():
        await tb.read(a)


@cocotb.test()
async def test_random_access(dut):
    """Random writes (random byte strobes), reads, unmapped accesses, hardware inputs,
    hwset events and published sets, with random pauses on every AXI channel."""
    tb = TB(dut, seed=22)
    await tb.reset()
    rng = tb.rng
    wr = writable(tb.model)
    mapped = tb.model.mapped_addresses()
    for it in range(400):
        if it % 100 == 0:
            tb.set_pauses([0.0, 0.5, 0.8, 0.2][it // 100])
        op = rng.random()
        if op < 0.35:
            lo = rng.randrange(4)
            hi = rng.randrange(lo, 4)
            strb = sum(1 << b for b in range(lo, hi + 1)) if rng.random() < 0.5 else 0xF
            if rng.random() < 0.25:
                await tb.write_strb(rng.choice(wr), rng.getrandbits(32), rng.randrange(16))
            else:
                await tb.write(rng.choice(wr + mapped[:8]), rng.getrandbits(32), strb)
        elif op < 0.70:
            await tb.read(rng.choice(mapped))
        elif op < 0.78:
            await tb.write(unmapped(tb.model, rng), rng.getrandbits(32))
        elif op < 0.84:
            await tb.read(unmapped(tb.model, rng))
        elif op < 0.90:
            port = rng.choice(sorted(tb.hwin))
            width = tb.hwin[port][2] * tb.hwin[port][3]
            tb.drive_hwin(port, rng.getrandbits(width))
        elif op < 0.95:
            name, fld = rng.choice(tb.hwset_ports)
            await tb.pulse_hwset(name, fld, 1)
        else:
            area = rng.choice(sorted(tb.model.ext))
            if rng.random() < 0.1:
                await tb.clear(area)
            else:
                await tb.publish(area, [rng.getrandbits(32) for _ in range(R.__dict__[area + "_SIZE"] // 4)])
    tb.check_ports("end")
    tb.mon.check(min_stalls=20)


@cocotb.test()
async def test_wstrb_noncontiguous(dut):
    """Every writable register written with non-contiguous byte strobes (0101, 1010, 1001,
    1011, 1101), a contiguous middle pair (0110) and no lane (0000), each write read back
    and compared with the register model, ports checked after each write; unmapped writes
    with such strobes answer SLVERR. BREADY and RREADY are held low 70 % of the cycles,
    and the monitor must have checked many stalled B and R cycles."""
    tb = TB(dut, seed=88)
    tb.set_pauses(0.3, p_resp=0.7)
    await tb.reset()
    rng = tb.rng
    patterns = [0b0101, 0b1010, 0b1001, 0b1011, 0b1101, 0b0110, 0b0000]
    for a in writable(tb.model):
        for strb in patterns:
            await tb.write_strb(a, rng.getrandbits(32), strb)
            await tb.read(a)
    # lanes of one word are independent: set all bytes, then change the outer two only
    await tb.write_strb(R.SCRATCH, 0x11223344, 0xF)
    await tb.write_strb(R.SCRATCH, 0xAABBCCDD, 0b1001)
    assert await tb.read(R.SCRATCH) == 0xAA2233DD
    for strb in patterns:
        await tb.write_strb(unmapped(tb.model, rng), rng.getrandbits(32), strb)
    tb.check_ports("end")
    tb.mon.check(min_stalls=40)


@cocotb.test()
async def test_irq_w1c(dut):
    """IRQ_STATUS is set by hardware events, cleared by writing 1; irq = |(status & en)."""
    tb = TB(dut, seed=33)
    tb.set_pauses(0.4)
    await tb.reset()
    await tb.pulse_hwset("IRQ_STATUS", "TONE", 1)
    assert int(dut.irq.value) == 0, "irq must stay low while IRQ_EN = 0"
    assert await tb.read(R.IRQ_STATUS) == 1
    await tb.write(R.IRQ_EN, 0x1)
    assert int(dut.irq.value) == 1
    await tb.write(R.IRQ_STATUS, 0x2)           # clearing another bit leaves it set
    assert int(dut.irq.value) == 1
    await tb.write(R.IRQ_STATUS, 0x1)
    assert int(dut.irq.value) == 0
    await tb.write(R.IRQ_EN, 0x7)
    await tb.pulse_hwset("IRQ_STATUS", "GOLD", 1)
    assert int(dut.irq.value) == 1
    # a hardware set in the same cycle as the software clear wins (no lost event)
    h = dut.irq_status_gold_hwset
    task = cocotb.start_soon(tb.axil.write(R.IRQ_STATUS, (2).to_bytes(4, "little")))
    while not int(dut.regs_inst.reg_wr_en.value):
        await RisingEdge(dut.clk)
    h.value = 1
    await RisingEdge(dut.clk)
    h.value = 0
    await task
    await ClockCycles(dut.clk, 2)
    tb.model.write(R.IRQ_STATUS, 2)
    tb.model.hwset("IRQ_STATUS", "GOLD", 1)
    tb.check_ports("hwset during clear")
    assert int(dut.irq.value) == 1
    # sticky flags: set, W1C, strobe to the block on the clear
    await tb.pulse_hwset("FLAGS", "TONE_OVF", 1)
    assert await tb.read(R.FLAGS) == 1 << R.FLAGS_TONE_OVF_SHIFT
    await tb.write(R.FLAGS, 1 << R.FLAGS_TONE_OVF_SHIFT)
    assert await tb.read(R.FLAGS) == 0


async def _handshake(dut, valid, ready, setup, delay):
    """Raise `valid` after `delay` cycles (after calling setup()), hold it until the rising
    edge at which `ready` is high, then drop it. Returns the cycle count it waited."""
    await ClockCycles(dut.clk, delay)
    await FallingEdge(dut.clk)
    setup()
    valid.value = 1
    n = 0
    while True:
        await RisingEdge(dut.clk)
        n += 1
        if int(ready.value):
            break
    await FallingEdge(dut.clk)
    valid.value = 0
    return n


async def _hold_then_accept(dut, valid, ready, hold):
    """Keep `ready` low for `hold` cycles after `valid` rises (back-pressure), then accept."""
    ready.value = 0
    while True:
        await RisingEdge(dut.clk)
        if int(valid.value):
            break
    for _ in range(hold):
        await FallingEdge(dut.clk)
        assert int(valid.value) == 1, "valid dropped under back-pressure"
    ready.value = 1
    await RisingEdge(dut.clk)
    await FallingEdge(dut.clk)
    ready.value = 0


@cocotb.test()
async def test_pins_any_order(dut):
    """AXI pins driven by hand (no bus model): AW before W, W before AW, both together,
    with B and R held off for several cycles; AWREADY/WREADY do not wait for each other."""
    tb = TB(dut, seed=44, master=False)
    await tb.reset()
    for aw_delay, w_delay, hold in [(0, 6, 8), (6, 0, 3), (0, 0, 0), (3, 4, 12)]:
        val = tb.rng.getrandbits(32)

        def set_aw():
            dut.s_axil_awaddr.value = R.SCRATCH

        def set_w():
            dut.s_axil_wdata.value = val
            dut.s_axil_wstrb.value = 0xF

        t_aw = cocotb.start_soon(_handshake(dut, dut.s_axil_awvalid, dut.s_axil_awready, set_aw, aw_delay))
        t_w = cocotb.start_soon(_handshake(dut, dut.s_axil_wvalid, dut.s_axil_wready, set_w, w_delay))
        t_b = cocotb.start_soon(_hold_then_accept(dut, dut.s_axil_bvalid, dut.s_axil_bready, hold))
        n_aw = await t_aw
        n_w = await t_w
        assert n_aw == 1 and n_w == 1, f"AW waited {n_aw}, W waited {n_w} cycles (must not wait for each other)"
        await t_b
        assert int(dut.s_axil_bresp.value) == OKAY
        tb.model.write(R.SCRATCH, val)
        await ClockCycles(dut.clk, 2)
        tb.check_ports(f"pins aw{aw_delay} w{w_delay}")
        # read it back with R held off
        t_r = cocotb.start_soon(_hold_then_accept(dut, dut.s_axil_rvalid, dut.s_axil_rready, hold))

        def set_ar():
            dut.s_axil_araddr.value = R.SCRATCH

        await _handshake(dut, dut.s_axil_arvalid, dut.s_axil_arready, set_ar, 0)
        while not int(dut.s_axil_rvalid.value):
            await RisingEdge(dut.clk)
        got = int(dut.s_axil_rdata.value)
        await t_r
        assert got == val, f"read back 0x{got:08x} != 0x{val:08x}"
        assert int(dut.s_axil_rresp.value) == OKAY
    # unmapped write by pins: SLVERR
    addr = unmapped(tb.model, tb.rng)

    def set_aw2():
        dut.s_axil_awaddr.value = addr

    def set_w2():
        dut.s_axil_wdata.value = 0xFFFFFFFF
        dut.s_axil_wstrb.value = 0xF

    t_b = cocotb.start_soon(_hold_then_accept(dut, dut.s_axil_bvalid, dut.s_axil_bready, 2))
    await Combine(cocotb.start_soon(_handshake(dut, dut.s_axil_awvalid, dut.s_axil_awready, set_aw2, 0)),
                  cocotb.start_soon(_handshake(dut, dut.s_axil_wvalid, dut.s_axil_wready, set_w2, 2)))
    while not int(dut.s_axil_bvalid.value):
        await RisingEdge(dut.clk)
    assert int(dut.s_axil_bresp.value) == SLVERR
    await t_b
    tb.check_ports("unmapped by pins")


@cocotb.test()
async def test_concurrent(dut):
    """Many reads and writes in flight at once on independent registers (AW/W/AR queues full)."""
    tb = TB(dut, seed=55)
    tb.set_pauses(0.5)
    await tb.reset()
    targets = [R.SCRATCH, R.TSRC_RATE, R.TSRC_VALUE_LO, R.TSRC_VALUE_HI] + [R.offset("GOLD_CODE", i) for i in range(4)] + [R.TONE_WINDOW, R.TONE_HOP]
    vals = {}
    tasks = []
    for a in targets:
        vals[a] = tb.rng.getrandbits(32)
        tasks.append(cocotb.start_soon(tb.axil.write(a, vals[a].to_bytes(4, "little"))))
        tasks.append(cocotb.start_soon(tb.axil.read(R.MAGIC, 4)))
        tasks.append(cocotb.start_soon(tb.axil.read(unmapped(tb.model, tb.rng), 4)))
    results = [await t for t in tasks]
    for k, res in enumerate(results):
        if k % 3 == 1:
            assert int.from_bytes(res.data, "little") == R.MAGIC_VALUE and int(res.resp) == OKAY
        elif k % 3 == 2:
            assert int(res.resp) == SLVERR
        else:
            assert int(res.resp) == OKAY
    for a in targets:
        tb.model.write(a, vals[a])
    await ClockCycles(dut.clk, 2)
    tb.check_ports("concurrent")
    for a in targets:
        await tb.read(a)                        # compared with the model (field widths)
    assert await tb.read(R.SCRATCH) == vals[R.SCRATCH]


@cocotb.test()
async def test_snapshot_no_mix(dut):
    """Capture-on-read: a set published while the reader is in the middle of a set never
    shows up in that set; the next SEQ read returns the new set."""
    tb = TB(dut, seed=66)
    await tb.reset()
    for area in sorted(tb.model.ext):
        base = R.__dict__[area + "_BASE"]
        words = [a for a, (n, _) in tb.model.addr.items() if R.REGISTERS[n]["ext"] == area and a != base]
        for a in [base] + sorted(words)[:3]:
            assert await tb.read(a) == 0        # nothing published yet: the area reads 0
        await tb.publish(area, set_words(area, 1))
        assert await tb.read(base) == 1
        await tb.read(words[0])
        # the writer publishes three sets while the reader holds set 1 (the writer must
        # rotate through the two banks the reader does not hold)
        for k, seq in enumerate((2, 3, 4)):
            await tb.publish(area, set_words(area, seq))
            for a in sorted(words)[1 + 4 * k: 5 + 4 * k]:
                await tb.read(a)                # model: still set 1
        for a in sorted(words)[13:]:
            await tb.read(a)
        assert await tb.read(base) == 4
        for a in sorted(words):
            await tb.read(a)
        await tb.clear(area)
        assert await tb.read(words[0]) == 0     # clear also forgets the latched set
        assert await tb.read(base) == 0
        await tb.publish(area, set_words(area, 5))
        assert await tb.read(base) == 5

    # free-running publisher against a reader with random pauses
    tb.set_pauses(0.5)
    stop = False
    mixed_reads = 0
    seq_pub = {a: 5 for a in tb.model.ext}
    publishes = {a: 0 for a in tb.model.ext}
    held_multi = 0

    async def publisher(area):
        while not stop:
            if tb.rng.random() < 0.5:
                await ClockCycles(dut.clk, tb.rng.randrange(1, 20))
            seq_pub[area] += 1
            await tb.publish(area, set_words(area, seq_pub[area]), gap=tb.rng.choice([0.0, 0.0, 0.2]))
            publishes[area] += 1

    pubs = [cocotb.start_soon(publisher(a)) for a in sorted(tb.model.ext)]
    for rnd in range(24):
        area = sorted(tb.model.ext)[rnd % 2]
        base = R.__dict__[area + "_BASE"]
        exp_all = None
        resp = await tb.axil.read(base, 4)
        seq = int.from_bytes(resp.data, "little")
        exp_all = set_words(area, seq)
        cand = [a for a, (n, _) in tb.model.addr.items() if R.REGISTERS[n]["ext"] == area and a != base]
        p0 = publishes[area]
        for a in tb.rng.sample(cand, 12):
            r = await tb.axil.read(a, 4)
            got = int.from_bytes(r.data, "little")
            k = (a - base) // 4
            assert got == exp_all[k], f"{area} word {k}: 0x{got:08x} not from set {seq}"
        if seq_pub[area] != seq:
            mixed_reads += 1
        if publishes[area] - p0 >= 2:
            held_multi += 1
    stop = True
    for p in pubs:
        await p
    assert mixed_reads > 5, f"only {mixed_reads} sets were republished mid-read: test too weak"
    assert held_multi > 3, f"only {held_multi} reads saw >= 2 publishes while holding a set"
    # resync the model with the hardware state for the final port check
    tb.check_ports("end")


@cocotb.test()
async def test_pulses(dut):
    """W1P fields pulse once per write of 1 and read 0; swmod strobes once per write."""
    tb = TB(dut, seed=77)
    tb.set_pauses(0.3)
    await tb.reset()
    for _ in range(3):
        await tb.write(R.TONE_COMMIT, 1)
        await tb.write(R.TONE_COMMIT, 0)
        await tb.write(R.CTRL, 1 << R.CTRL_SOFT_RST_SHIFT | 1)
        await tb.write(R.GOLD_APPLY, 1)
        await tb.write(R.TONE_COEF_DATA, tb.rng.getrandbits(32))
        await tb.write(R.TONE_COEF_DATA, tb.rng.getrandbits(32), 0x2)
        await tb.write(R.REPLAY_DATA_HI, tb.rng.getrandbits(32))
        await tb.read(R.TONE_COMMIT)
        await tb.read(R.CTRL)
    assert tb.pulse_count["tone_commit_commit"] == 3


SOURCES = ["hdl/soc/gen/psdrx_ctrl.v", "hdl/soc/gen/psdrx_regs.v", "hdl/soc/psdrx_axil_slave.v",
           "hdl/soc/psdrx_snap_ram.v"]


@pytest.mark.parametrize("simulator", ["icarus", "verilator"])
def test_soc_ctrl(simulator):
    from simrun import run
    run(simulator, "psdrx_ctrl", SOURCES, "test_soc_ctrl", "soc_ctrl")
