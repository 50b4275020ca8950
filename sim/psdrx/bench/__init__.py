"""Benchmarks (make bench-*): each module runs as ``python -m psdrx.bench.NAME`` and writes
JSON plus a readable table into build/bench/.

tone    bench-tone: impact-point RMSE of the bit-exact tone path versus the CRLB
gold    bench-gold: the seed's Table 9 analogue through the bit-exact Gold path + RTL latency
calib   bench-calib: psdrx calibrate-intrinsics on bench data and the seed's Table 3 workbench
app     bench-app: throughput and instructions per position of `psdrx solve` versus numpy
models  bench-models: CPU time of the Python side of a co-simulation run
excess  bench-excess: the moving-Gold and multi-tone excess over the CRLB, per hypothesis
mixed   bench-mixed: tone and Gold agents on one receiver, 20 dB near-far, per agent
"""

import json
import sys
from pathlib import Path

#: repository root (the default output directory is TOP/build/bench)
TOP = Path(__file__).resolve().parents[3]
BENCH_DIR = TOP / "build" / "bench"


def write_result(out, res, md, name, seconds):
    """Write res as JSON to out, the Markdown table md next to it (.md) and to stdout, and
    name's wall time to stderr."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + "\n")
    out.with_suffix(".md").write_text(md)
    sys.stdout.write(md)
    print(f"{name}: {seconds:.0f} s -> {out}", file=sys.stderr)
