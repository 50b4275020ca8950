"""make bench-mixed (python -m psdrx.bench.mixed): tone and Gold agents on one receiver at
once, with a 20 dB near-far ratio between agents of each kind, one experiment per
interference path.

Eight static agents at 2.7 m: four tones (one per tone band) and four n = 10 Gold codes (one
per slot), strong and weak alternating (amplitudes 4000 and 400 LSB at 1 m: 20 dB), white
noise at 30 dB SNR for the strongest tone at the nadir, the same noise level in every case.
Every case goes through the bit-exact models of the PL (psdrx.hw.tone, psdrx.hw.gold, equal to
the RTL word for word) and the application's formulas (psdrx.reference.solve, the bands
unmixed with run.tone_leak), against the agent's true position and the CRLB of its window's
amplitudes in white noise alone (psdrx.crlb: tone, or known waveform for Gold), i.e. the bound
of the agent alone on the receiver.  A Gold period that is not detected, or a tone set whose
unmixed power is not positive (no_signal), is counted, not solved.

Cases: all eight with the product's band plan (tones 40/50/60/80 kHz, noise reference 70
kHz); the four tones alone; the four codes alone (three seeds: the codes' relative phases
are random) and each code alone; one strong tone and one
strong code (the cross-kind leakage in each direction); the codes with one tone on the Gold
carrier's second harmonic (100 kHz, noise reference on its third, 150 kHz: both orthogonal to
one chip of the BPSK carrier, where its spectrum has nulls); a tone on the third harmonic
without a noise reference (two seeds, and the code alone with the second); two tones on the
two harmonics without a noise reference.

Writes JSON (--out) and a Markdown table next to it.
"""
import argparse
import math
import sys
import time

import numpy as np

from .. import crlb, design
from .. import reference as ref
from .. import scenario as sc
from ..demo import modelchain, rtlchain
from ..demo import scenarios as presets
from ..geometry import Plane
from ..plan import FS_HZ as FS, NOISE_HZ, SAMPLES_PER_CHIP, TONES_HZ
from . import BENCH_DIR, write_result

STRONG, WEAK = 4000.0, 400.0        # amplitude at 1 m [LSB]: 20 dB
GOLD_N = 10
CODES = (3, 200, 401, 700)
# tones on the four corners, codes inside; strong/weak alternate within each kind
TONE_XY = ((-250.0, -250.0), (250.0, -250.0), (-250.0, 250.0), (250.0, 250.0))
GOLD_XY = ((0.0, -120.0), (120.0, 0.0), (0.0, 120.0), (-120.0, 0.0))
TONE_POWER = (STRONG, WEAK, STRONG, WEAK)
GOLD_POWER = (WEAK, STRONG, WEAK, STRONG)
TONE_PPM = (20.0, -55.0, 80.0, -30.0)
GOLD_PPM = (-40.0, 35.0, 60.0, -70.0)
SNR_DB = 30.0                       # for tone 0 (strong, nearest the nadir of the strong ones)
PLANE = Plane.tilted(2700.0)


def _rms(x):
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def agents(tones_hz=TONES_HZ):
    """The eight agents: [(label, sc.Agent, run.agents entry)], tones first (ids 1..4, bands
    0..3), then the codes (ids 5..8, slots 0..3)."""
    out = []
    for k, f in enumerate(tones_hz):
        a = presets._tone_agent(f, sc.Static(TONE_XY[k]), TONE_POWER[k], f"tone {f / 1e3:g} kHz",
                                ppm=TONE_PPM[k])
        out.append((a.name + (" strong" if TONE_POWER[k] == STRONG else " weak"), a,
                    {"id": k + 1, "band": k}))
    for k, c in enumerate(CODES):
        a = presets._gold_agent(GOLD_N, c, sc.Static(GOLD_XY[k]), GOLD_POWER[k], f"Gold #{c}",
                                ppm=GOLD_PPM[k])
        out.append((a.name + (" strong" if GOLD_POWER[k] == STRONG else " weak"), a,
                    {"id": 5 + k, "gold_slot": k, "gold_code": c}))
    return out


def _noise_sigma():
    full = agents()
    s = sc.Scenario(receiver=presets.RECEIVER, plane=PLANE, agents=(full[0][1],),
                    ambient=presets.AMBIENT, noise=sc.Noise(snr_db=SNR_DB))
    return sc.noise_sigma(s)


def case(which, tones_hz=TONES_HZ, noise_hz=NOISE_HZ, duration_s=0.4, seed=1, noise_band=True):
    """Agents `which` (indices into agents()) on one receiver: per agent its lines, the lines
    it lost (tone no_signal, Gold not detected), RMSE, CRLB and their ratio."""
    sel = [agents(tones_hz)[i] for i in which]
    sigma = _noise_sigma()
    ref_i = 0
    probe = sc.Scenario(receiver=presets.RECEIVER, plane=PLANE, agents=(sel[ref_i][1],),
                        ambient=presets.AMBIENT, noise=sc.Noise(snr_db=0.0))
    snr = 20 * math.log10(sc.noise_sigma(probe) / sigma)       # the same sigma in every case
    scen = sc.Scenario(receiver=presets.RECEIVER, plane=PLANE, agents=tuple(a for _, a, _ in sel),
                       ambient=presets.AMBIENT, noise=sc.Noise(snr_db=snr, ref_agent=ref_i))
    run = presets.RunSettings(tones=tuple(tones_hz), noise_hz=noise_hz, gold_n=GOLD_N,
                              agents=tuple(r for _, _, r in sel))
    p = presets.Preset("mixed", "mixed", scen, duration_s, run)
    rec = sc.simulate(scen, duration_s=duration_s, seed=seed, truth_step=100)
    cfg = rtlchain.app_config(p)
    cfg["run"].update(design.run_coefs(run.tones, run.noise_hz))
    cfg["run"]["noise_band"] = noise_band
    if any("gold_slot" in r for r in run.agents):
        cfg["run"]["gold_acq_shift"] = rtlchain.acq_shift_for(rec.adc)
    rx = scen.receiver
    scfg = ref.SolveConfig(lens=rx.lens, plane=scen.plane.as_tuple(),
                           gain=tuple(1.0 / g for g in rx.gains()))
    idx = {r["id"]: i for i, (_, _, r) in enumerate(sel)}
    per = {r["id"]: {"agent": label, "lines": 0, "lost": 0, "e": [], "b": []}
           for label, _, r in sel}

    def add(aid, end, W, v, kind, ok):
        tr = rec.truth[idx[aid]]
        m = (tr.t_s * FS >= end - W) & (tr.t_s * FS < end)
        if end - W < 0 or not m.any():
            return
        d = per[aid]
        d["lines"] += 1
        try:
            if not ok:
                raise ValueError("not detected")
            e = ref.solve(np.asarray(v, dtype=float), scfg) - tr.pos_mm[m].mean(axis=0)
        except ValueError:
            d["lost"] += 1
            return
        d["e"].append(float(np.linalg.norm(e)))
        d["b"].append(float(crlb.position_crlb(tr.amp_lsb[m].mean(axis=0), rec.sigma_lsb, W,
                                               lens=rx.lens, plane=scen.plane.as_tuple(),
                                               kind=kind)["sr"]))

    Wt = int(round(run.window_ms * 1e-3 * FS))
    for t, aid, v in modelchain.tone_raw(rec.adc, cfg):
        add(aid, int(round(t * FS)), Wt, v, "tone", True)
    g = modelchain.gold_raw(rec.adc, cfg)
    if g:
        Wg = ((1 << GOLD_N) - 1) * SAMPLES_PER_CHIP
        for t, aid, v, det, _dt in g[0]:
            add(aid, int(round(t * FS)), Wg, v, "known", bool(det))
    rows = []
    for aid, d in per.items():
        r, b = _rms(d["e"]), _rms(d["b"])
        rows.append({"id": aid, "agent": d["agent"], "lines": d["lines"], "lost": d["lost"],
                     "rmse_mm": r if d["e"] else None, "crlb_mm": b if d["b"] else None,
                     "ratio": r / b if d["e"] and b > 0 else None})
    return {"tones_hz": list(tones_hz), "noise_hz": noise_hz if noise_band else None,
            "sigma_lsb": rec.sigma_lsb,
            "clipped": int(rec.n_clipped.sum()), "agents": rows}


CASES = [
    ("all eight, product band plan", dict(which=range(8))),
    ("the four tones alone", dict(which=range(4))),
    *[(f"the four codes alone, seed {s}", dict(which=range(4, 8), seed=s)) for s in (1, 2, 3)],
    *[(f"code #{CODES[k]} alone", dict(which=[4 + k])) for k in range(4)],
    ("strong 40 kHz tone + strong code #200", dict(which=[0, 5])),
    ("tone on 100 kHz (noise reference 150 kHz) + the four codes",
     dict(which=[0, 4, 5, 6, 7], tones_hz=(100e3, 50e3, 60e3, 80e3), noise_hz=150e3)),
    ("tone on 100 kHz (noise reference 150 kHz) + strong code #200",
     dict(which=[0, 5], tones_hz=(100e3, 50e3, 60e3, 80e3), noise_hz=150e3)),
    *[(f"tone on 150 kHz (no noise reference) + strong code #200, seed {s}",
       dict(which=[2, 5], tones_hz=(100e3, 50e3, 150e3, 80e3), noise_band=False, seed=s))
      for s in (1, 2)],
    ("code #200 alone, seed 2", dict(which=[5], seed=2)),
    ("tones on 100 and 150 kHz (no noise reference) + strong code #200",
     dict(which=[0, 2, 5], tones_hz=(100e3, 50e3, 150e3, 80e3), noise_band=False)),
]


def _f(x, fmt):
    return "—" if x is None else fmt.format(x)


def table(res):
    out = ["| case | agent | lines | lost | RMSE mm | CRLB mm | RMSE / CRLB |",
           "|---|---|---:|---:|---:|---:|---:|"]
    for c in res["cases"]:
        for k, a in enumerate(c["agents"]):
            name = c["case"] + (f" (ADC clipped {c['clipped']} samples)"
                                if c["clipped"] else "") if k == 0 else ""
            out.append(f"| {name} | {a['agent']} | {a['lines']} | {a['lost']} | "
                       f"{_f(a['rmse_mm'], '{:.4f}')} | {_f(a['crlb_mm'], '{:.4f}')} | "
                       f"{_f(a['ratio'], '{:.2f}')} |")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.bench.mixed", description=__doc__)
    ap.add_argument("--out", default=str(BENCH_DIR / "mixed.json"))
    ap.add_argument("--duration", type=float, default=0.4, help="signal per case [s]")
    a = ap.parse_args(argv)
    t0 = time.time()
    cases = []
    for name, kw in CASES:
        r = case(duration_s=a.duration, **kw)
        cases.append({"case": name, **r})
        print(f"bench-mixed: {name}: {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    res = {"strong_lsb": STRONG, "weak_lsb": WEAK, "snr_db": SNR_DB, "gold_n": GOLD_N,
           "duration_s": a.duration, "cases": cases, "wall_s": time.time() - t0}
    write_result(a.out, res, table(res), "bench-mixed", time.time() - t0)


if __name__ == "__main__":
    main()
