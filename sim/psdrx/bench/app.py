"""make bench-app (python -m psdrx.bench.app): throughput of `psdrx solve` versus the numpy
reference on the same records, and instructions per position under valgrind (Cortex-A9
cost proxy).

Usage: python -m psdrx.bench.app HOST_BUILD_DIR OUTDIR [--records N] [--vg-records M]
                                  [--repeat R]

Measures (one host core, `taskset -c 0` when available):
  numpy:        psdrx.reference.solve on the (N, 4) array (vectorised, compute only)
  c_library:    bench_solve: psdrx_solve() in a loop over the same records (compute only)
  c_cli:        `psdrx solve --input records.jsonl --output /dev/null` (JSON parse + solve +
                format, end to end)
  instructions per position: valgrind --tool=callgrind total Ir for M and 2M records, the
                difference divided by M (start-up cost cancels), for the library and the CLI;
                for the CLI also split (callgrind_annotate, inclusive) into the JSON reader
                psdrx_record_parse, psdrx_solve and the formatter psdrx_format_result_ex (the
                rest: line splitting, block I/O), and the exclusive cost of the number
                kernels (psdrx_scan_double: decimal -> double, psdrx_write_double: shortest
                round-trip double -> decimal).
The machine may be shared: every timed path runs R times (default 3) and the best run counts
(the least disturbed one); all times are kept in app.json with the load average.
Writes OUTDIR/app.json and prints a table. Targets for the CLI (the whole JSON line): >= 1e6
lines/s (best run) and <= 2000 instructions per line; exits 1 when the CLI misses either.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np

from .. import psd, reference
from ..geometry import Lens, Plane

TARGET_PPS = 1e6
TARGET_INSTR = 2000


def make_records(n, seed=7):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-4.4, 4.4, size=(n, 2))
    frac = psd.electrode_split(xy[:, 0], xy[:, 1])
    amp = rng.uniform(10.0, 3000.0, size=(n, 1))
    return frac * amp


def pin():
    return ["taskset", "-c", "0"] if shutil.which("taskset") else []


STAGES = ("psdrx_record_parse", "psdrx_solve", "psdrx_format_result_ex")
# the number conversions (exclusive cost): the decimal -> double reader and the shortest
# round-trip double -> decimal writer (src/numconv.c)
KERNELS = ("psdrx_scan_double", "psdrx_write_double")


def callgrind_ir(cmd, outfile=None):
    """Total instructions (Ir) of cmd under callgrind; with outfile, also the inclusive Ir of
    each function in STAGES (dict)."""
    out = subprocess.run(["valgrind", "--tool=callgrind",
                          f"--callgrind-out-file={outfile or '/dev/null'}"] + cmd,
                         capture_output=True, text=True)
    m = re.search(r"Collected : (\d+)", out.stderr) or re.search(r"refs:\s+([\d,]+)", out.stderr)
    if out.returncode != 0 or not m:
        raise RuntimeError(f"valgrind failed: {out.stderr[-500:]}")
    total = int(m.group(1).replace(",", ""))
    if not outfile:
        return total
    ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", outfile],
                         capture_output=True, text=True, check=True).stdout
    excl = subprocess.run(["callgrind_annotate", "--threshold=100", outfile],
                          capture_output=True, text=True, check=True).stdout
    stages = {}
    for f, text in [(f, ann) for f in STAGES] + [(f, excl) for f in KERNELS]:
        mm = re.search(r"^\s*([\d,]+) \(\s*[\d.]+%\)\s+\S*:" + f + r"\s", text, re.M)
        if not mm:
            raise RuntimeError(f"callgrind_annotate: no line for {f}")
        stages[f] = int(mm.group(1).replace(",", ""))
    return total, stages


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.bench.app")
    ap.add_argument("build")
    ap.add_argument("outdir")
    ap.add_argument("--records", type=int, default=1_000_000)
    ap.add_argument("--vg-records", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    os.makedirs(a.outdir, exist_ok=True)
    exe = os.path.join(a.build, "psdrx")
    bench = os.path.join(a.build, "bench_solve")
    lens = Lens(16.0, 0.05, -0.03, -0.02, 0.003)
    plane = Plane.tilted(2500.0, 10.0, -5.0)
    cfg = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
           "lens": {"f_mm": lens.f_mm, "cx_mm": lens.cx_mm, "cy_mm": lens.cy_mm,
                    "k1": lens.k1, "k2": lens.k2},
           "plane": list(plane.as_tuple()),
           "electrical": {"gain": [1.0, 1.0, 1.0, 1.0], "offset": [0.0, 0.0, 0.0, 0.0]}}
    cfg_path = os.path.join(a.outdir, "bench.cfg.json")
    json.dump(cfg, open(cfg_path, "w"))
    v = make_records(a.records)
    f64 = os.path.join(a.outdir, "records.f64")
    v.astype("<f8").tofile(f64)
    jl = os.path.join(a.outdir, "records.jsonl")
    with open(jl, "w") as f:
        for i, row in enumerate(v.tolist()):
            f.write('{"t": %r, "agent": 1, "v": [%r, %r, %r, %r]}\n'
                    % (i * 1e-3, row[0], row[1], row[2], row[3]))
    jl_vg = os.path.join(a.outdir, "records_vg.jsonl")
    with open(jl) as fi, open(jl_vg, "w") as fo:
        for i, line in enumerate(fi):
            if i >= 2 * a.vg_records:
                break
            fo.write(line)

    sc = reference.SolveConfig(lens=lens, plane=plane.as_tuple())
    times_np = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        pos_np = reference.solve(v, sc)
        times_np.append(time.perf_counter() - t0)
    t_np = min(times_np)

    libs = [json.loads(subprocess.run(pin() + [bench, cfg_path, f64], capture_output=True,
                                      text=True, check=True).stdout) for _ in range(a.repeat)]
    lib = max(libs, key=lambda d: d["positions_per_s"])
    if abs(lib["checksum"] - float(pos_np.sum())) > 1e-9 * abs(float(pos_np.sum())) * 10:
        raise SystemExit(f"bench: C checksum {lib['checksum']} != numpy {pos_np.sum()}")

    times_cli = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        # --strict: exit 5 if any line is not ok (every record is on the sensor)
        subprocess.run(pin() + [exe, "solve", "--config", cfg_path, "--input", jl, "--output",
                                "/dev/null", "--strict"], check=True)
        times_cli.append(time.perf_counter() - t0)
    t_cli = min(times_cli)

    m = a.vg_records
    ir_lib = (callgrind_ir([bench, cfg_path, f64, str(2 * m)])
              - callgrind_ir([bench, cfg_path, f64, str(m)])) / m
    head = os.path.join(a.outdir, "records_vg_half.jsonl")
    with open(jl_vg) as fi, open(head, "w") as fo:
        for i, line in enumerate(fi):
            if i >= m:
                break
            fo.write(line)
    cli = [exe, "solve", "--config", cfg_path, "--output", "/dev/null", "--input"]
    cg2, cg1 = os.path.join(a.outdir, "callgrind.2m.out"), os.path.join(a.outdir, "callgrind.m.out")
    tot2, st2 = callgrind_ir(cli + [jl_vg], cg2)
    tot1, st1 = callgrind_ir(cli + [head], cg1)
    ir_cli = (tot2 - tot1) / m
    split = {f: (st2[f] - st1[f]) / m for f in STAGES}
    split["other"] = ir_cli - sum(split.values())
    kern = {f: (st2[f] - st1[f]) / m for f in KERNELS}
    res = {
        "records": a.records,
        "host_cpu": next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                          if l.startswith("model name")), "unknown"),
        "numpy_positions_per_s": a.records / t_np,
        "c_library_positions_per_s": lib["positions_per_s"],
        "c_cli_positions_per_s": a.records / t_cli,
        "c_library_instructions_per_position": ir_lib,
        "c_cli_instructions_per_position": ir_cli,
        "c_cli_instructions_split": {"parse": split["psdrx_record_parse"],
                                     "solve": split["psdrx_solve"],
                                     "format": split["psdrx_format_result_ex"],
                                     "other": split["other"],
                                     "of_parse_number_reader": kern["psdrx_scan_double"],
                                     "of_format_number_writer": kern["psdrx_write_double"]},
        "c_cli_over_numpy": (a.records / t_cli) / (a.records / t_np),
        "c_library_over_numpy": lib["positions_per_s"] / (a.records / t_np),
        "meets": {"c_cli_positions_per_s": a.records / t_cli >= TARGET_PPS,
                  "c_cli_instructions_per_position": ir_cli <= TARGET_INSTR,
                  "c_library_positions_per_s": lib["positions_per_s"] >= TARGET_PPS,
                  "c_library_instructions_per_position": ir_lib <= TARGET_INSTR},
        "json_library": "single-pass record reader + numconv (yyjson 0.10.0 fallback)",
        "repeat": a.repeat,
        "numpy_seconds": times_np,
        "c_library_positions_per_s_runs": [d["positions_per_s"] for d in libs],
        "c_cli_seconds": times_cli,
        "load_average_1min": os.getloadavg()[0],
        "valgrind_records": m,
        "targets": {"positions_per_s": TARGET_PPS, "instructions_per_position": TARGET_INSTR},
        "command": "make bench-app",
    }
    json.dump(res, open(os.path.join(a.outdir, "app.json"), "w"), indent=2)
    ok = lambda b: "meets" if b else "MISSES"
    print(f"psdrx bench-app ({a.records} records, one core, {res['host_cpu']}, "
          f"load {res['load_average_1min']:.2f})")
    print(f"  {'path':<34}{'positions/s':>14}{'x numpy':>9}{'instr/position':>16}")
    print(f"  {'numpy reference (vectorised)':<34}{res['numpy_positions_per_s']:>14.3g}"
          f"{1.0:>9.2f}{'-':>16}")
    print(f"  {'C library psdrx_solve()':<34}{res['c_library_positions_per_s']:>14.3g}"
          f"{res['c_library_over_numpy']:>9.2f}{ir_lib:>16.0f}")
    print(f"  {'C CLI psdrx solve (JSON in/out)':<34}{res['c_cli_positions_per_s']:>14.3g}"
          f"{res['c_cli_over_numpy']:>9.2f}{ir_cli:>16.0f}")
    sp = res["c_cli_instructions_split"]
    print(f"  CLI instructions per line: parse {sp['parse']:.0f}, solve {sp['solve']:.0f}, "
          f"format {sp['format']:.0f}, other {sp['other']:.0f} (numbers: reader "
          f"{sp['of_parse_number_reader']:.0f} for 5, writer {sp['of_format_number_writer']:.0f}"
          f" for 8)")
    mt = res["meets"]
    print(f"  targets: >= {TARGET_PPS:.0e} positions/s (library {ok(mt['c_library_positions_per_s'])}"
          f", CLI {ok(mt['c_cli_positions_per_s'])}), <= {TARGET_INSTR} instructions/position "
          f"(library {ok(mt['c_library_instructions_per_position'])}, CLI "
          f"{ok(mt['c_cli_instructions_per_position'])}) -> {os.path.join(a.outdir, 'app.json')}")
    if not (mt["c_cli_positions_per_s"] and mt["c_cli_instructions_per_position"]):
        print("bench-app: FAIL: the JSON line path misses its target(s) "
              f"({res['c_cli_positions_per_s']:.3g} lines/s, {ir_cli:.0f} instructions/line)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
