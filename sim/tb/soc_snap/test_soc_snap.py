"""cocotb testbench of psdrx_snap_ram (the RAM-backed capture-on-read snapshot of one result
area) against a cycle-accurate Python model, on Icarus and Verilator.

Every cycle gets random producer and reader activity — word writes, commits (alone or with
the last word), clears, SEQ reads (latch) and word reads, in every combination including a
commit, a latch and a clear in the same cycle — and every rd_data word is compared with the
model (first differing read printed on failure). The bank invariant (the writer bank is
never the published or the latched bank) is checked on the RTL's own registers every cycle,
and a reader-level check proves that every word read after a SEQ read belongs to the set
that SEQ returned, while the producer publishes again and again.
"""
import random

import cocotb
import pytest
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge

from tb.runner import SIMULATORS, run

IDX_W = 4
N = 1 << IDX_W


class SnapModel:
    """Cycle model of psdrx_snap_ram: three banks of N words, writer / published / latched."""

    def __init__(self):
        self.mem = [[0] * N for _ in range(3)]
        self.reset()

    def reset(self):
        self.wr, self.pub, self.lat = 0, 1, 2
        self.pub_have = self.lat_have = False

    def step(self, wr_en, wr_idx, wr_data, commit, clear, rd_en, rd_latch, rd_idx):
        """One clock edge; returns the word rd_data shows after it (None: no read)."""
        out = None
        if rd_en:
            bank, have = (self.pub, self.pub_have) if rd_latch else (self.lat, self.lat_have)
            out = self.mem[bank][rd_idx] if have else 0
        if wr_en:
            self.mem[self.wr][wr_idx] = wr_data
        lat_next = self.pub if (rd_en and rd_latch) else self.lat
        pub, pub_have, lat_have = self.pub, self.pub_have, self.lat_have
        if rd_en and rd_latch:
            self.lat, lat_have = self.pub, self.pub_have
        if clear:
            pub_have = lat_have = False
        if commit:
            pub, pub_have = self.wr, True
            self.wr = 3 - self.wr - lat_next
        self.pub, self.pub_have, self.lat_have = pub, pub_have, lat_have
        return out


async def setup(dut):
    cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
    for s in ("wr_en", "wr_idx", "wr_data", "wr_commit", "clear", "rd_en", "rd_latch", "rd_idx"):
        getattr(dut, s).value = 0
    dut.rst.value = 1
    await ClockCycles(dut.clk, 3)
    await FallingEdge(dut.clk)
    dut.rst.value = 0


def check_banks(dut, where):
    w, p, l = int(dut.wr_bank_reg.value), int(dut.pub_bank_reg.value), int(dut.lat_bank_reg.value)
    assert w in (0, 1, 2) and p in (0, 1, 2) and l in (0, 1, 2), f"{where}: bank out of range"
    assert w != p and w != l, f"{where}: writer bank {w} is the published ({p}) or latched ({l}) bank"


@cocotb.test()
async def test_random_cycles(dut):
    """Random activity every cycle, every read word against the cycle model."""
    await setup(dut)
    rng = random.Random(5)
    m = SnapModel()
    pending = None          # (read number, expected) of the read issued in the last cycle
    nread = 0
    counts = dict(commit=0, latch=0, clear=0, commit_latch=0)
    for cyc in range(12000):
        # the activity mix changes every 2000 cycles (dense / sparse commits and reads)
        phase = cyc // 2000
        p_commit = [0.05, 0.3, 0.02, 0.15, 0.5, 0.1][phase]
        p_rd = [0.5, 0.9, 0.3, 0.7, 0.9, 0.6][phase]
        ins = dict(wr_en=rng.random() < 0.6, wr_idx=rng.randrange(N), wr_data=rng.getrandbits(32),
                   commit=rng.random() < p_commit, clear=rng.random() < 0.004,
                   rd_en=rng.random() < p_rd, rd_latch=rng.random() < 0.3, rd_idx=rng.randrange(N))
        dut.wr_en.value = ins["wr_en"]
        dut.wr_idx.value = ins["wr_idx"]
        dut.wr_data.value = ins["wr_data"]
        dut.wr_commit.value = ins["commit"]
        dut.clear.value = ins["clear"]
        dut.rd_en.value = ins["rd_en"]
        dut.rd_latch.value = ins["rd_latch"]
        dut.rd_idx.value = ins["rd_idx"]
        await RisingEdge(dut.clk)
        exp = m.step(ins["wr_en"], ins["wr_idx"], ins["wr_data"], ins["commit"], ins["clear"],
                     ins["rd_en"], ins["rd_latch"], ins["rd_idx"])
        counts["commit"] += ins["commit"]
        counts["clear"] += ins["clear"]
        counts["latch"] += ins["rd_en"] and ins["rd_latch"]
        counts["commit_latch"] += ins["commit"] and ins["rd_en"] and ins["rd_latch"]
        await FallingEdge(dut.clk)
        check_banks(dut, f"cycle {cyc}")
        if exp is not None:
            got = int(dut.rd_data.value)
            assert got == exp, (f"first differing read: #{nread} (cycle {cyc}, idx {ins['rd_idx']}, "
                                f"latch {ins['rd_latch']}): RTL 0x{got:08x} model 0x{exp:08x}")
            nread += 1
    dut._log.info("reads %d, %s", nread, counts)
    assert counts["commit_latch"] > 50 and counts["clear"] > 20, f"too few corner cases: {counts}"


@cocotb.test()
async def test_reader_sees_whole_sets(dut):
    """A producer publishes set s (word k = f(s, k), word 0 = s) as fast as it can while a
    slow reader reads SEQ and then every word: all words match the set SEQ named, and the
    producer committed several sets during most held reads."""
    await setup(dut)
    rng = random.Random(9)

    def word(s, k):
        # set 0 = nothing published yet: the area reads 0
        return s if k == 0 or s == 0 else (s * 0x9E3779B1 ^ k * 0x85EBCA77) & 0xFFFFFFFF

    seq = 0
    order = []
    held_multi = 0
    reads = 0
    state = dict(seq_seen=None, commits_at_latch=0)
    commits = 0
    pend = None
    for cyc in range(8000):
        # producer: stream set seq+1 in random order, commit with the last word
        if not order:
            seq += 1
            order = list(range(N))
            rng.shuffle(order)
        k = order.pop()
        dut.wr_en.value = 1
        dut.wr_idx.value = k
        dut.wr_data.value = word(seq, k)
        dut.wr_commit.value = int(not order)
        # reader: one read every few cycles; SEQ, then words 1..N-1
        do_rd = rng.random() < 0.15
        dut.rd_en.value = int(do_rd)
        if do_rd:
            if state["seq_seen"] is None:
                dut.rd_latch.value = 1
                dut.rd_idx.value = 0
                what = ("seq", 0)
            else:
                idx = state["next"]
                dut.rd_latch.value = 0
                dut.rd_idx.value = idx
                what = ("word", idx)
        await RisingEdge(dut.clk)
        commits += int(not order)
        await FallingEdge(dut.clk)
        check_banks(dut, f"cycle {cyc}")
        if do_rd:
            got = int(dut.rd_data.value)
            if what[0] == "seq":
                assert got >= 1 or commits == 0, f"SEQ {got} after {commits} commits"
                state.update(seq_seen=got, next=1, commits_at_latch=commits)
            else:
                exp = word(state["seq_seen"], what[1])
                assert got == exp, f"set {state['seq_seen']} word {what[1]}: 0x{got:08x} != 0x{exp:08x}"
                state["next"] += 1
                if state["next"] == N:
                    reads += 1
                    if commits - state["commits_at_latch"] >= 2:
                        held_multi += 1
                    state["seq_seen"] = None
    dut._log.info("%d whole sets read, %d with >= 2 commits while held", reads, held_multi)
    assert reads > 5 and held_multi >= reads - 1


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_soc_snap(simulator):
    run(simulator, "psdrx_snap_ram", ["hdl/soc/psdrx_snap_ram.v"], __name__, name="soc_snap",
        parameters={"IDX_W": IDX_W})
