#!/usr/bin/env python3
"""Formal checks of the PL's bus and buffers: yosys (read_verilog -formal, prep, write_smt2
or write_aiger), yosys-smtbmc with z3 and ABC's pdr (yosys-abc), driven directly (Debian 12
has no SymbiYosys package).

Each job builds one formal harness of sim/formal/ around the unmodified RTL and runs
  bmc   : bounded model check of every assertion to DEPTH cycles from reset (smtbmc),
  prove : k-induction at DEPTH (base case = bmc to DEPTH, then the induction step),
  cover : every cover() statement reached within DEPTH cycles,
  pdr   : property-directed reachability (IC3) of ABC on a bit-level AIGER model: every
          assertion proven for all time from reset, or a counterexample.
A harness reads internal state of the RTL through probes: wires without a driver that
the yosys script connects to flattened signals of the design (job argument `probes`).
A mutant job first copies one RTL file into its build folder and replaces one exact piece
of text in it (the replacement must match exactly once); it is expected to FAIL, and the job
passes only if the solver finds the counterexample.

  formal.py quick|full [--out build/formal] [--only NAME]

writes build/formal/<set>/<job>/ (yosys script and log, model.smt2, solver logs, the
counterexample trace.vcd of a failing check) and build/formal/<set>/summary.{json,md}.
Exit status 0 when every job gives its expected result, 1 otherwise, 2 on a usage or tool
error.
"""
import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = ROOT / "sim" / "formal"
SOLVER = "z3"
PDR_TIMEOUT = 1200

AXIL = ["hdl/soc/psdrx_axil_slave.v", "sim/formal/psdrx_axil_slave_formal.v"]
REGS_V = "hdl/soc/gen/psdrx_regs.v"
AXIL_REGS = AXIL + [REGS_V]
REGS = [REGS_V, "sim/formal/psdrx_regs_formal.v"]
SNAP = ["hdl/soc/psdrx_snap_ram.v", "sim/formal/psdrx_snap_ram_formal.v"]
FIFO = ["hdl/common/psdrx_sync_bit.v", "hdl/common/psdrx_async_fifo.v",
        "sim/formal/psdrx_async_fifo_formal.v"]

# internal state of psdrx_async_fifo read by its harness (inductive invariants)
FIFO_PROBES = {"f_wr_bin": "dut.wr_bin_reg", "f_wr_gray": "dut.wr_gray_reg",
               "f_full": "dut.full_reg", "f_rd_bin": "dut.rd_bin_reg",
               "f_rd_gray": "dut.rd_gray_reg", "f_r2w": "dut.rd2wr_sync.sync_reg",
               "f_w2r": "dut.wr2rd_sync.sync_reg", "f_mem0": "dut.mem[0]",
               "f_mem1": "dut.mem[1]", "f_mem2": "dut.mem[2]", "f_mem3": "dut.mem[3]"}

# Mutants: (file, exact text, replacement, what the mutation breaks)
MUT_AXIL = ("hdl/soc/psdrx_axil_slave.v",
            "if (aw_full_reg && w_full_reg && !wr_busy_reg && !bvalid_reg) begin",
            "if (aw_full_reg && w_full_reg && !wr_busy_reg) begin",
            "a write is issued while the previous B response still waits for BREADY")
MUT_AXIL_REGS = ("hdl/soc/psdrx_axil_slave.v",
                 "bresp_next = reg_wr_err ? RESP_SLVERR : RESP_OKAY;",
                 "bresp_next = RESP_OKAY;",
                 "a write to an unmapped address answers OKAY")
# psdrx_regs mutants (text of the generated file): one per access class and bus rule
MUT_REGS = [
    ("regs_mutant_strb", "if (wr_scratch && reg_wr_strb[1]) scratch_value_reg[15:8] <= reg_wr_data[15:8];",
     "if (wr_scratch && reg_wr_strb[0]) scratch_value_reg[15:8] <= reg_wr_data[15:8];",
     "RW: byte lane 1 of SCRATCH written under WSTRB bit 0"),
    ("regs_mutant_w1c", "irq_status_tone_reg <= (wr_irq_status ? (irq_status_tone_reg & ~(reg_wr_data[0] & wr_mask[0])) : irq_status_tone_reg) | irq_status_tone_hwset;",
     "irq_status_tone_reg <= (wr_irq_status ? (irq_status_tone_reg & ~reg_wr_data[0]) : irq_status_tone_reg) | irq_status_tone_hwset;",
     "W1C: IRQ_STATUS.TONE cleared by a write whose strobe disables its lane"),
    ("regs_mutant_pulse", "ctrl_soft_rst_reg <= wr_ctrl ? (reg_wr_data[8] & wr_mask[8]) : 1'd0;",
     "ctrl_soft_rst_reg <= wr_ctrl ? (reg_wr_data[8] & wr_mask[8]) : ctrl_soft_rst_reg;",
     "single pulse: CTRL.SOFT_RST stays high after the write"),
    ("regs_mutant_swmod", "flags_cfg_err_swmod_reg <= wr_flags && (|wr_mask[4]);",
     "flags_cfg_err_swmod_reg <= wr_flags;",
     "swmod: FLAGS.CFG_ERR swmod pulses for a write that does not enable its lane"),
    ("regs_mutant_decode", "8'h5: wr_hit = 1'b1;", "8'h6: wr_hit = 1'b1;",
     "decode: a write to unmapped 0x018 answers OKAY, one to CAPS2 SLVERR"),
    ("regs_mutant_reset", "tone_window_hops_reg <= 6'd10;", "tone_window_hops_reg <= 6'd11;",
     "reset value of TONE_WINDOW.HOPS not the one of the map"),
    ("regs_mutant_rdmux", "8'hc3: begin rd_hit = 1'b1; rd_mux[31:0] = tsrc_value_hi_value_reg; end",
     "8'hc3: begin rd_hit = 1'b1; rd_mux[31:0] = tsrc_value_lo_value_reg; end",
     "read: TSRC_VALUE_HI returns TSRC_VALUE_LO"),
    ("regs_mutant_ext", "if (reg_rd_en) gold_res_rd_addr_reg <= reg_rd_addr[8:2];",
     "if (reg_rd_en) gold_res_rd_addr_reg <= reg_rd_addr[9:3];",
     "result area: GOLD_RES word index taken from the wrong address bits"),
]

QUICK_REGS_MUTANTS = ("regs_mutant_strb", "regs_mutant_w1c", "regs_mutant_decode")

MUT_SNAP = ("hdl/soc/psdrx_snap_ram.v",
            "wire [1:0] lat_next = (rd_en && rd_latch) ? pub_bank_reg : lat_bank_reg;",
            "wire [1:0] lat_next = lat_bank_reg;",
            "the commit ignores a latch in the same cycle: the writer takes the latched bank")
MUT_FIFO = ("hdl/common/psdrx_async_fifo.v",
            "full_reg <= wr_gray_next == {~rd_gray_sync[PW-1:PW-2], rd_gray_sync[PW-3:0]};",
            "full_reg <= wr_gray_next == {~rd_gray_sync[PW-1], rd_gray_sync[PW-2:0]};",
            "full compares the Gray pointers as if binary (one inverted MSB): a full FIFO "
            "accepts more words")
MUT_FIFO_EMPTY = ("hdl/common/psdrx_async_fifo.v",
                  "wire          empty = rd_gray_reg == wr_gray_sync;",
                  "wire          empty = rd_gray_reg == wr_gray_reg;",
                  "empty compares with the unsynchronised write pointer: the read side takes a "
                  "word before its pointer crossed")
MUT_FIFO_ORDER = ("hdl/common/psdrx_async_fifo.v",
                  "m_data_reg <= mem[rd_bin_reg[ADDR_W-1:0]];",
                  "m_data_reg <= mem[rd_bin_next[ADDR_W-1:0]];",
                  "the read side reads the RAM word one ahead of its pointer")
MUT_FIFO_GRAY = ("hdl/common/psdrx_async_fifo.v",
                 "wire [PW-1:0] wr_gray_next = wr_bin_next ^ (wr_bin_next >> 1);",
                 "wire [PW-1:0] wr_gray_next = wr_bin_next;",
                 "the write pointer crosses in binary (several bits change at once)")
MUT_FIFO_RESET = ("hdl/common/psdrx_async_fifo.v",
                  "        rd_gray_reg <= {PW{1'b0}};\n        m_valid_reg <= 1'b0;",
                  "        rd_gray_reg <= {PW{1'b0}};",
                  "the read-side reset leaves the output register valid")


def job(name, top, srcs, mode, depth, params=None, mutant=None, multiclock=False,
        what="", defines=(), memory_map=False, probes=None):
    """One formal job. probes: harness wire -> flattened signal of the design (a wire
    of the harness without a driver, connected after `flatten`: how a harness reads
    internal state of the unmodified RTL)."""
    return dict(name=name, top=top, srcs=srcs, mode=mode, depth=depth, params=params or {},
                mutant=mutant, defines=list(defines), memory_map=memory_map,
                multiclock=multiclock, probes=dict(probes or {}),
                expect="fail" if mutant else "pass", what=what)


def jobs_for(which):
    """The job list of the quick (make test) and full (make formal) sets."""
    axil = dict(top="psdrx_axil_slave_formal", srcs=AXIL)
    axil_regs = dict(top="psdrx_axil_slave_formal", srcs=AXIL_REGS,
                     params=dict(USE_REGS=1, ADDR_WIDTH=16))
    snap = dict(top="psdrx_snap_ram_formal", srcs=SNAP)
    regs = dict(top="psdrx_regs_formal", srcs=REGS)
    fifo = dict(top="psdrx_async_fifo_formal", srcs=FIFO, multiclock=True,
                memory_map=True, probes=FIFO_PROBES)
    if which == "quick":
        return [
            job("axil_bmc", mode="bmc", depth=12, what="AXI4-Lite slave, abstract register bus", **axil),
            job("axil_mutant", mode="bmc", depth=12, mutant=MUT_AXIL, **axil),
            job("snap_bmc", mode="bmc", depth=8, what="snapshot RAM", **snap),
            job("snap_banks_prove", mode="prove", depth=4, defines=["SNAP_BANKS_ONLY"],
                what="snapshot RAM, bank invariant", **snap),
            job("snap_mutant", mode="bmc", depth=8, mutant=MUT_SNAP, **snap),
            job("fifo_prove", mode="pdr", depth=0, what="async FIFO", **fifo),
            job("fifo_mutant", mode="pdr", depth=0, mutant=MUT_FIFO, **fifo),
            job("fifo_mutant_order", mode="pdr", depth=0, mutant=MUT_FIFO_ORDER, **fifo),
            job("regs_prove", mode="pdr", depth=0, what="psdrx_regs against the register table",
                **regs),
            *[job(n, mode="pdr", depth=0, mutant=(REGS_V, a, b, w), **regs)
              for n, a, b, w in MUT_REGS if n in QUICK_REGS_MUTANTS],
            job("axil_regs_prove", mode="pdr", depth=0, what="AXI4-Lite slave + psdrx_regs",
                **axil_regs),
        ]
    return [
        job("axil_prove", mode="prove", depth=12, what="AXI4-Lite slave, abstract register bus", **axil),
        job("axil_cover", mode="cover", depth=16, **axil),
        job("axil_mutant", mode="bmc", depth=12, mutant=MUT_AXIL, **axil),
        job("snap_bmc", mode="bmc", depth=12, what="snapshot RAM", **snap),
        job("snap_banks_prove", mode="prove", depth=4, defines=["SNAP_BANKS_ONLY"],
            what="snapshot RAM, bank invariant", **snap),
        job("snap_cover", mode="cover", depth=12, **snap),
        job("snap_mutant", mode="bmc", depth=8, mutant=MUT_SNAP, **snap),
        job("regs_prove", mode="pdr", depth=0, what="psdrx_regs against the register table", **regs),
        *[job(n, mode="pdr", depth=0, mutant=(REGS_V, a, b, w), **regs) for n, a, b, w in MUT_REGS],
        job("axil_regs_prove", mode="pdr", depth=0, what="AXI4-Lite slave + psdrx_regs", **axil_regs),
        job("axil_regs_mutant", mode="pdr", depth=0, mutant=MUT_AXIL_REGS, **axil_regs),
        job("fifo_prove", mode="pdr", depth=0, what="async FIFO", **fifo),
        job("fifo_mutant", mode="pdr", depth=0, mutant=MUT_FIFO, **fifo),
        job("fifo_mutant_empty", mode="pdr", depth=0, mutant=MUT_FIFO_EMPTY, **fifo),
        job("fifo_mutant_order", mode="pdr", depth=0, mutant=MUT_FIFO_ORDER, **fifo),
        job("fifo_mutant_gray", mode="pdr", depth=0, mutant=MUT_FIFO_GRAY, **fifo),
        job("fifo_mutant_reset", mode="pdr", depth=0, mutant=MUT_FIFO_RESET, **fifo),
    ]


def write_map(path):
    """psdrx_map.vh: f_mapped(word index) from the Python register map (sim/psdrx/regs.py)."""
    from psdrx import regs as R
    words = sorted({a // 4 for name in R.REGISTERS for _, a in R.elements(name)})
    lines = ["// GENERATED by sim/formal/formal.py from sim/psdrx/regs.py: the mapped words",
             "function f_mapped;", "    input [13:0] word;", "    begin",
             "        case (word)"]
    for k in range(0, len(words), 8):
        lines.append("            " + ", ".join(f"14'd{w}" for w in words[k:k + 8])
                     + ": f_mapped = 1'b1;" if k + 8 >= len(words) else
                     "            " + ", ".join(f"14'd{w}" for w in words[k:k + 8]) + ",")
    lines += ["            default: f_mapped = 1'b0;", "        endcase", "    end",
              "endfunction", ""]
    path.write_text("\n".join(lines))


REGS_BUS_PORTS = {"clk", "rst", "reg_wr_addr", "reg_wr_data", "reg_wr_strb", "reg_wr_en",
                  "reg_wr_ack", "reg_wr_err", "reg_rd_addr", "reg_rd_en", "reg_rd_data",
                  "reg_rd_ack", "reg_rd_err"}


def regs_ports(path):
    """Port names of the generated psdrx_regs.v."""
    return set(re.findall(r"^\s*(?:input|output)\s+wire\s+(?:\[[^\]]*\]\s*)?(\w+)",
                          path.read_text(), re.M))


def write_regs_ref(path, regs_v):
    """psdrx_regs_ref.vh: a reference model of every register of sim/psdrx/regs.py, written
    from the register table and the conventions of regs/psdrx.rdl (not from the
    generator's Verilog), for the harness psdrx_regs_formal.v: free hardware inputs, the
    psdrx_regs instance with every port connected, a shadow of every stored field, the
    expected pulse of every single-pulse and swmod output, the assertions that every output
    equals its shadow, and f_rd_expect: the word a read of an address must return."""
    from psdrx import regs as R
    decl, conn, shadow, asserts, rdcase = [], [], [], [], []
    ports = set()
    ext_words = {}
    for name, reg in R.REGISTERS.items():
        elems = R.elements(name)
        if reg["ext"]:
            ext_words.setdefault(reg["ext"], []).extend(a // 4 for _, a in elems)
            continue
        n = len(elems)
        rd_parts = {e: [] for e in range(n)}
        for f in reg["fields"]:
            port = f"{name}_{f['name']}".lower()
            w, lsb, kind, acc = f["width"], f["lsb"], f["kind"], f["access"]
            tot = w * n
            if kind == "const":
                for e in range(n):
                    rd_parts[e].append((lsb, w, f"{w}'d{f['reset']}"))
                continue
            if kind == "hwin":
                ports.add(port)
                decl.append(f"(* anyseq *) wire [{tot - 1}:0] f_{port};")
                conn.append(f".{port}(f_{port})")
                for e in range(n):
                    rd_parts[e].append((lsb, w, f"f_{port}[{e * w + w - 1}:{e * w}]"))
                continue
            if kind != "store" or acc not in ("RW", "W1C", "W1P") or (f["hwset"] and acc != "W1C"):
                raise RuntimeError(f"regs reference: no model for {name}.{f['name']} "
                                   f"({kind}, {acc}, hwset={f['hwset']})")
            ports.add(port)
            decl.append(f"wire [{tot - 1}:0] o_{port};")
            conn.append(f".{port}(o_{port})")
            if f["hwset"]:
                ports.add(port + "_hwset")
                decl.append(f"(* anyseq *) wire [{tot - 1}:0] f_{port}_hwset;")
                conn.append(f".{port}_hwset(f_{port}_hwset)")
            if f["swmod"]:
                ports.add(port + "_swmod")
                decl.append(f"wire [{n - 1}:0] o_{port}_swmod;")
                conn.append(f".{port}_swmod(o_{port}_swmod)")
            for e, (_, addr) in enumerate(elems):
                hit = f"(reg_wr_en && wr_word == 14'd{addr // 4})"
                d = f"reg_wr_data[{lsb + w - 1}:{lsb}]"
                m = f"wr_mask[{lsb + w - 1}:{lsb}]"
                sh = f"m_{port}_{e}"
                out = f"o_{port}[{e * w + w - 1}:{e * w}]"
                if acc == "W1P":
                    shadow.append(f"reg [{w - 1}:0] {sh};\nalways @(posedge clk) {sh} <= "
                                  f"rst ? {w}'d0 : {hit} ? ({d} & {m}) : {w}'d0;")
                    rd_parts[e].append((lsb, w, f"{w}'d0"))
                else:
                    if acc == "RW":
                        upd = f"{hit} ? (({sh} & ~{m}) | ({d} & {m})) : {sh}"
                    else:
                        hs = f"f_{port}_hwset[{e * w + w - 1}:{e * w}]"
                        upd = f"({hit} ? ({sh} & ~({d} & {m})) : {sh}) | {hs}"
                    shadow.append(f"reg [{w - 1}:0] {sh};\nalways @(posedge clk) {sh} <= "
                                  f"rst ? {w}'d{f['reset']} : {upd};")
                    rd_parts[e].append((lsb, w, sh))
                asserts.append(f"assert({out} == {sh});")
                if f["swmod"]:
                    shadow.append(f"reg {sh}_swmod;\nalways @(posedge clk) {sh}_swmod <= "
                                  f"!rst && {hit} && (|{m});")
                    asserts.append(f"assert(o_{port}_swmod[{e}] == {sh}_swmod);")
        for e, (_, addr) in enumerate(elems):
            val = " | ".join((ex if w == 32 else f"({{{{{32 - w}{{1'b0}}}}, {ex}}} << {lsb})")
                             for lsb, w, ex in rd_parts[e]) or "32'd0"
            rdcase.append(f"        14'd{addr // 4}: begin f_rd_map = 1'b1; f_rd_val = {val}; end")
    areas = sorted(ext_words)
    for k, area in enumerate(areas, start=1):
        port = area.lower()
        ports |= {port + "_rd_en", port + "_rd_addr", port + "_rd_data"}
        decl.append(f"wire o_{port}_rd_en;\nwire [6:0] o_{port}_rd_addr;\n"
                    f"(* anyseq *) wire [31:0] f_{port}_rd_data;")
        conn += [f".{port}_rd_en(o_{port}_rd_en)", f".{port}_rd_addr(o_{port}_rd_addr)",
                 f".{port}_rd_data(f_{port}_rd_data)"]
        words = sorted(set(ext_words[area]))
        rdcase.append(f"        {', '.join(f'14{chr(39)}d{x}' for x in words)}: "
                      f"begin f_rd_map = 1'b1; f_rd_ext = 2'd{k}; end")
    have = regs_ports(regs_v) - REGS_BUS_PORTS
    if have != ports:
        raise RuntimeError(f"regs reference: ports of {regs_v} and the register table differ: "
                           f"only in the RTL {sorted(have - ports)}, only in the table "
                           f"{sorted(ports - have)}")
    if len(areas) != 2:
        raise RuntimeError(f"regs reference: the harness expects 2 result areas, not {areas}")
    text = ["// GENERATED by sim/formal/formal.py from sim/psdrx/regs.py: reference model of",
            "// the register file for sim/formal/psdrx_regs_formal.v", ""]
    text += decl
    text += ["", "psdrx_regs #(.ADDR_WIDTH(16)) dut (",
             "    .clk(clk), .rst(rst),",
             "    .reg_wr_addr(reg_wr_addr), .reg_wr_data(reg_wr_data), .reg_wr_strb(reg_wr_strb),",
             "    .reg_wr_en(reg_wr_en), .reg_wr_ack(reg_wr_ack), .reg_wr_err(reg_wr_err),",
             "    .reg_rd_addr(reg_rd_addr), .reg_rd_en(reg_rd_en), .reg_rd_data(reg_rd_data),",
             "    .reg_rd_ack(reg_rd_ack), .reg_rd_err(reg_rd_err),"]
    text += ["    " + c + ("," if i + 1 < len(conn) else "") for i, c in enumerate(conn)]
    text += [");", ""]
    text += shadow
    text += ["", "always @* begin", "    if (f_past_valid) begin"]
    text += ["        " + a for a in asserts]
    text += ["    end", "end", "",
             "// what a read of rd_word returns: mapped?, the value, or the result area",
             "reg        f_rd_map;", "reg [31:0] f_rd_val;", "reg [1:0]  f_rd_ext;",
             "always @* begin", "    f_rd_map = 1'b0;", "    f_rd_val = 32'd0;",
             "    f_rd_ext = 2'd0;", "    case (rd_word)"]
    text += rdcase
    text += ["        default: ;", "    endcase", "end",
             f"wire [31:0] f_ext1_data = f_{areas[0].lower()}_rd_data;",
             f"wire [31:0] f_ext2_data = f_{areas[1].lower()}_rd_data;",
             f"wire        f_ext1_en = o_{areas[0].lower()}_rd_en;",
             f"wire        f_ext2_en = o_{areas[1].lower()}_rd_en;",
             f"wire [6:0]  f_ext1_addr = o_{areas[0].lower()}_rd_addr;",
             f"wire [6:0]  f_ext2_addr = o_{areas[1].lower()}_rd_addr;", ""]
    path.write_text("\n".join(text))


def prepare_sources(j, d):
    """Source paths for yosys; a mutant gets its mutated copy of one RTL file."""
    srcs = [ROOT / s for s in j["srcs"]]
    if j["mutant"]:
        rel, old, new, _ = j["mutant"]
        text = (ROOT / rel).read_text()
        n = text.count(old)
        if n != 1:
            raise RuntimeError(f"mutant of {rel}: the text to replace occurs {n} times, not once")
        dst = d / ("mutant_" + Path(rel).name)
        dst.write_text(text.replace(old, new))
        srcs = [dst if s == ROOT / rel else s for s in srcs]
    return srcs


def yosys_model(j, d, incdir):
    srcs = prepare_sources(j, d)
    chparams = "".join(f"chparam -set {k} {v} {j['top']}\n" for k, v in j["params"].items())
    defs = "".join(f"-D{d} " for d in j["defines"])
    probes = ""
    if j["probes"]:
        probes = (f"hierarchy -top {j['top']}\nproc\nflatten\n"
                  + ("memory_map\n" if j["memory_map"] else "")
                  + f"cd {j['top']}\n"
                  + "".join(f"connect -nounset -set {w} {sig}\n" for w, sig in j["probes"].items())
                  + "cd ..\n")
    front = (f"read_verilog -formal -DFORMAL {defs}-I{incdir} "
             + " ".join(str(s) for s in srcs) + "\n"
             + chparams
             + probes
             + f"prep -top {j['top']}\n")
    if j["mode"] == "pdr":
        # bit-level model for ABC: memories as flip-flops, one global clock, every
        # undriven signal a free input, flip-flops without an initial value free at step 0
        script = (front
                  + "chformal -remove -cover\n"
                  + "memory_map\n"
                  + ("clk2fflogic\n" if j["multiclock"] else "async2sync\n")
                  + "flatten\n"
                  + "setundef -undriven -anyseq\n"
                  + "setattr -unset keep\n"
                  + "delete -output\n"
                  + "opt -full\n"
                  + "techmap\n"
                  + "opt -fast\n"
                  + "dffunmap\n"
                  + "abc -g AND -fast\n"
                  + "opt_clean\n"
                  + "stat\n"
                  + "write_aiger -I -B -zinit -map model.aim model.aig\n")
    else:
        script = (front
                  + ("clk2fflogic\n" if j["multiclock"] else "async2sync\n")
                  + ("memory_map\n" if j["memory_map"] else "memory_nordff\n")
                  + "dffunmap\n"
                  + "opt_clean\n"
                  + "stat\n"
                  + "write_smt2 -wires model.smt2\n")
    (d / "model.ys").write_text(script)
    r = subprocess.run(["yosys", "-q", "-l", "yosys.log", "-s", "model.ys"], cwd=d,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"yosys failed (see {d / 'yosys.log'}):\n{r.stdout[-2000:]}")


def smtbmc(d, args, log):
    cmd = ["yosys-smtbmc", "-s", SOLVER, "--presat", "--noprogress"] + args + ["model.smt2"]
    r = subprocess.run(cmd, cwd=d, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    (d / log).write_text(" ".join(cmd) + "\n" + r.stdout)
    m = re.findall(r"Status: (PASSED|FAILED)", r.stdout)
    if not m:
        raise RuntimeError(f"yosys-smtbmc gave no status (see {d / log}):\n{r.stdout[-2000:]}")
    return m[-1] == "PASSED", r.stdout


def abc_pdr(d, log):
    """Property-directed reachability (IC3) of ABC on the AIGER model: a proof for all
    time (the inductive invariant found by ABC is checked by ABC) or a counterexample."""
    cmd = ["yosys-abc", "-c", f"read_aiger model.aig; fold; strash; pdr -T {PDR_TIMEOUT}; "
           "write_cex -a trace.aiw"]
    r = subprocess.run(cmd, cwd=d, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    (d / log).write_text(" ".join(cmd) + "\n" + r.stdout)
    if "Property proved" in r.stdout:
        return True, ""
    m = re.search(r"asserted in frame (\d+)", r.stdout)
    if m:
        return False, f"counterexample at step {m.group(1)}"
    raise RuntimeError(f"ABC pdr gave no result within {PDR_TIMEOUT} s (see {d / log}):\n"
                       f"{r.stdout[-2000:]}")


def child_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_job(j, out, incdir):
    cpu0 = child_cpu()
    d = out / j["name"]
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    t0 = time.monotonic()
    yosys_model(j, d, incdir)
    t_model = time.monotonic() - t0
    n = str(j["depth"])
    detail = ""
    if j["mode"] == "pdr":
        ok, cex = abc_pdr(d, "pdr.log")
        detail = "proved for all time" if ok else cex
    elif j["mode"] == "bmc":
        ok, _ = smtbmc(d, ["-t", n, "--dump-vcd", "trace.vcd"], "bmc.log")
    elif j["mode"] == "prove":
        ok, _ = smtbmc(d, ["-t", n, "--dump-vcd", "trace.vcd"], "bmc.log")
        if ok:
            ok, _ = smtbmc(d, ["-i", "-t", n, "--dump-vcd", "trace_induct.vcd"], "induct.log")
            detail = "induction " + ("passed" if ok else "failed")
        else:
            detail = "base case failed"
    else:
        ok, txt = smtbmc(d, ["-c", "-t", n, "--dump-vcd", "trace%.vcd"], "cover.log")
        reached = len(re.findall(r"Reached cover statement", txt))
        detail = f"{reached} covers reached"
    result = "pass" if ok else "fail"
    fail_step = ""
    if not ok and (d / "bmc.log").exists():
        m = re.search(r"Assert failed in .*?: (\S+)", (d / "bmc.log").read_text())
        s = re.findall(r"Checking assertions in step (\d+)", (d / "bmc.log").read_text())
        fail_step = (f"step {s[-1]}" if s else "") + (f", {m.group(1)}" if m else "")
    return dict(name=j["name"], mode=j["mode"], depth=j["depth"], expect=j["expect"],
                result=result, ok=result == j["expect"], seconds=round(time.monotonic() - t0, 1),
                cpu_seconds=round(child_cpu() - cpu0, 1),
                model_seconds=round(t_model, 1), detail=detail, counterexample=fail_step,
                what=j["what"] or (j["mutant"][3] if j["mutant"] else ""),
                mutant=j["mutant"][0] if j["mutant"] else "")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("set", choices=["quick", "full"])
    ap.add_argument("--out", default=str(ROOT / "build" / "formal"))
    ap.add_argument("--only", default=None, help="run only the jobs whose name contains this")
    a = ap.parse_args()
    for tool in ("yosys", "yosys-smtbmc", SOLVER):
        if shutil.which(tool) is None:
            print(f"formal: error: '{tool}' is not on PATH (run make setup: Debian packages "
                  f"yosys and z3)", file=sys.stderr)
            return 2
    out = Path(a.out) / a.set
    out.mkdir(parents=True, exist_ok=True)
    incdir = out / "include"
    incdir.mkdir(exist_ok=True)
    write_map(incdir / "psdrx_map.vh")
    try:
        write_regs_ref(incdir / "psdrx_regs_ref.vh", ROOT / REGS_V)
    except (RuntimeError, OSError) as e:
        print(f"formal: error: {e}", file=sys.stderr)
        return 2
    jobs = [j for j in jobs_for(a.set) if a.only is None or a.only in j["name"]]
    if not jobs:
        print(f"formal: error: no job matches --only {a.only}", file=sys.stderr)
        return 2
    rows = []
    t0 = time.monotonic()
    for j in jobs:
        try:
            r = run_job(j, out, incdir)
        except (RuntimeError, OSError) as e:
            print(f"formal: error in job {j['name']}: {e}", file=sys.stderr)
            return 2
        rows.append(r)
        print(f"[formal] {r['name']:<18} {r['mode']:<5} depth {r['depth']:>2}  "
              f"{r['result'].upper():<4} (expected {r['expect']})  {r['seconds']:6.1f} s "
              f"(cpu {r['cpu_seconds']:.1f} s)  "
              f"{r['detail']}{r['counterexample']}  {'ok' if r['ok'] else 'UNEXPECTED'}",
              flush=True)
    total = round(time.monotonic() - t0, 1)
    cpu = round(sum(r["cpu_seconds"] for r in rows), 1)
    summary = dict(set=a.set, solver=SOLVER, total_seconds=total, cpu_seconds=cpu, jobs=rows,
                   all_ok=all(r["ok"] for r in rows))
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    md = [f"# Formal checks ({a.set} set, yosys-smtbmc + {SOLVER}, ABC pdr): {total} s wall, "
          f"{cpu} s CPU", "",
          "| job | mode | depth | expected | result | wall (s) | CPU (s) | notes |",
          "|---|---|---:|---|---|---:|---:|---|"]
    for r in rows:
        note = "; ".join(x for x in (r["what"], r["detail"], r["counterexample"]) if x)
        md.append(f"| {r['name']} | {r['mode']} | {r['depth']} | {r['expect']} | "
                  f"{r['result']}{'' if r['ok'] else ' (UNEXPECTED)'} | {r['seconds']} | "
                  f"{r['cpu_seconds']} | {note} |")
    (out / "summary.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0 if summary["all_ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
