"""CPU time of the Python side of a co-simulation run (`make bench-models`, python -m
psdrx.bench.models): the scenario
simulator and the bit-exact model chain (tone path, Gold path) on fixed presets, in CPU
seconds (user + system of this process and its children) per second of simulated signal.

CPU seconds rather than wall time: they hardly depend on other load on the machine.
Writes JSON and a Markdown table; exit status 0 (the figures are reported, not judged).
"""

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import scenario as sc
from ..demo import modelchain, rtlchain, scenarios

PRESETS = (("spiral_tone", 0.1), ("spiral_gold", 0.1))


def _cpu():
    s = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def _timed(fn):
    c0, w0 = _cpu(), time.monotonic()
    out = fn()
    return out, _cpu() - c0, time.monotonic() - w0


def bench(presets=PRESETS, seed=1):
    rows = []
    for name, dur in presets:
        preset = scenarios.get(name, duration_s=dur)
        rec, cpu_sc, wall_sc = _timed(lambda: sc.simulate(preset.scenario, duration_s=dur,
                                                          seed=seed))
        with tempfile.TemporaryDirectory() as d:     # config.json as the demo writes it
            rtlchain.write_inputs(preset, Path(d), seed)
            cfg = json.loads((Path(d) / "config.json").read_text())
        adc = rec.adc
        tone_out, cpu_t, wall_t = _timed(lambda: modelchain.tone_raw(adc, cfg))
        gold_out, cpu_g, wall_g = _timed(lambda: modelchain.gold_raw(adc, cfg))
        rows.append({"preset": name, "signal_s": dur, "samples": int(adc.shape[0]),
                     "scenario_cpu_s": cpu_sc, "scenario_wall_s": wall_sc,
                     "tone_model_cpu_s": cpu_t, "tone_model_wall_s": wall_t,
                     "gold_model_cpu_s": cpu_g, "gold_model_wall_s": wall_g,
                     "tone_records": len(tone_out), "gold_records": len(gold_out[0]) if gold_out
                     else 0})
    return rows


def table(rows):
    out = ["| preset | signal s | scenario CPU s (per s of signal) | tone model CPU s (per s) "
           "| Gold model CPU s (per s) | wall s (all three) |", "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        d = r["signal_s"]
        wall = r["scenario_wall_s"] + r["tone_model_wall_s"] + r["gold_model_wall_s"]
        out.append(f"| {r['preset']} | {d:g} | {r['scenario_cpu_s']:.2f} "
                   f"({r['scenario_cpu_s'] / d:.1f}) | {r['tone_model_cpu_s']:.2f} "
                   f"({r['tone_model_cpu_s'] / d:.1f}) | {r['gold_model_cpu_s']:.2f} "
                   f"({r['gold_model_cpu_s'] / d:.1f}) | {wall:.1f} |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.bench.models",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="JSON output; the table goes next to it (.md)")
    a = ap.parse_args(argv)
    rows = bench()
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "numpy": np.__version__}, indent=2) + "\n")
    t = table(rows)
    out.with_suffix(".md").write_text(t + "\n")
    print(t)
    return 0


if __name__ == "__main__":
    sys.exit(main())
