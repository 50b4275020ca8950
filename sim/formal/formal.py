#!/usr/bin/env python3
"""Formal checks of the PL's bus and buffers: yosys (read_verilog -formal, prep, write_smt2)
and yosys-smtbmc with z3, driven directly (Debian 12 has no SymbiYosys package).

Each job builds one formal harness of sim/formal/ around the unmodified RTL and runs
  bmc   : bounded model check of every assertion to DEPTH cycles from reset,
  prove : k-induction at DEPTH (base case = bmc to DEPTH, then the induction step),
  cover : every cover() statement reached within DEPTH cycles.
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

AXIL = ["hdl/soc/psdrx_axil_slave.v", "sim/formal/psdrx_axil_slave_formal.v"]
AXIL_REGS = AXIL + ["hdl/soc/gen/psdrx_regs.v"]
SNAP = ["hdl/soc/psdrx_snap_ram.v", "sim/formal/psdrx_snap_ram_formal.v"]
FIFO = ["hdl/common/psdrx_sync_bit.v", "hdl/common/psdrx_async_fifo.v",
        "sim/formal/psdrx_async_fifo_formal.v"]

# Mutants: (file, exact text, replacement, what the mutation breaks)
MUT_AXIL = ("hdl/soc/psdrx_axil_slave.v",
            "if (aw_full_reg && w_full_reg && !wr_busy_reg && !bvalid_reg) begin",
            "if (aw_full_reg && w_full_reg && !wr_busy_reg) begin",
            "a write is issued while the previous B response still waits for BREADY")
MUT_AXIL_REGS = ("hdl/soc/psdrx_axil_slave.v",
                 "rdata_next = reg_rd_err ? {DATA_WIDTH{1'b0}} : reg_rd_data;",
                 "rdata_next = reg_rd_data;",
                 "RDATA of an unmapped (SLVERR) read is not forced to 0")
MUT_SNAP = ("hdl/soc/psdrx_snap_ram.v",
            "wire [1:0] lat_next = (rd_en && rd_latch) ? pub_bank_reg : lat_bank_reg;",
            "wire [1:0] lat_next = lat_bank_reg;",
            "the commit ignores a latch in the same cycle: the writer takes the latched bank")
MUT_FIFO = ("hdl/common/psdrx_async_fifo.v",
            "full_reg <= wr_gray_next == {~rd_gray_sync[PW-1:PW-2], rd_gray_sync[PW-3:0]};",
            "full_reg <= wr_gray_next == {~rd_gray_sync[PW-1], rd_gray_sync[PW-2:0]};",
            "full compares the Gray pointers as if binary (one inverted MSB): a full FIFO "
            "accepts more words")


def job(name, top, srcs, mode, depth, params=None, mutant=None, multiclock=False,
        what="", defines=(), memory_map=False):
    return dict(name=name, top=top, srcs=srcs, mode=mode, depth=depth, params=params or {},
                mutant=mutant, defines=list(defines), memory_map=memory_map, multiclock=multiclock, expect="fail" if mutant else "pass",
                what=what)


def jobs_for(which):
    """The job list of the quick (make test) and full (make formal) sets."""
    axil = dict(top="psdrx_axil_slave_formal", srcs=AXIL)
    axil_regs = dict(top="psdrx_axil_slave_formal", srcs=AXIL_REGS,
                     params=dict(USE_REGS=1, ADDR_WIDTH=16))
    snap = dict(top="psdrx_snap_ram_formal", srcs=SNAP)
    fifo = dict(top="psdrx_async_fifo_formal", srcs=FIFO, multiclock=True)
    if which == "quick":
        return [
            job("axil_bmc", mode="bmc", depth=12, what="AXI4-Lite slave, abstract register bus", **axil),
            job("axil_mutant", mode="bmc", depth=12, mutant=MUT_AXIL, **axil),
            job("snap_bmc", mode="bmc", depth=8, what="snapshot RAM", **snap),
            job("snap_banks_prove", mode="prove", depth=4, defines=["SNAP_BANKS_ONLY"],
                what="snapshot RAM, bank invariant", **snap),
            job("snap_mutant", mode="bmc", depth=8, mutant=MUT_SNAP, **snap),
        ]
    return [
        job("axil_prove", mode="prove", depth=12, what="AXI4-Lite slave, abstract register bus", **axil),
        job("axil_cover", mode="cover", depth=16, **axil),
        job("axil_mutant", mode="bmc", depth=12, mutant=MUT_AXIL, **axil),
        job("snap_bmc", mode="bmc", depth=16, what="snapshot RAM", **snap),
        job("snap_banks_prove", mode="prove", depth=4, defines=["SNAP_BANKS_ONLY"],
            what="snapshot RAM, bank invariant", **snap),
        job("snap_cover", mode="cover", depth=12, **snap),
        job("snap_mutant", mode="bmc", depth=8, mutant=MUT_SNAP, **snap),
        job("axil_regs_bmc", mode="bmc", depth=8, what="AXI4-Lite slave + psdrx_regs", **axil_regs),
        job("axil_regs_mutant", mode="bmc", depth=8, mutant=MUT_AXIL_REGS, **axil_regs),
        job("fifo_bmc", mode="bmc", depth=24, what="async FIFO", **fifo),
        job("fifo_mutant", mode="bmc", depth=24, mutant=MUT_FIFO, **fifo),
    ]


def write_map(path):
    """psdrx_map.vh: f_mapped(word index) from the Python register map (sim/psdrx/regs.py)."""
    sys.path.insert(0, str(ROOT / "sim"))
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
    script = (f"read_verilog -formal -DFORMAL {defs}-I{incdir} " + " ".join(str(s) for s in srcs) + "\n"
              + chparams
              + f"prep -top {j['top']}\n"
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
    if j["mode"] == "bmc":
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
    md = [f"# Formal checks ({a.set} set, yosys-smtbmc + {SOLVER}): {total} s wall, "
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
