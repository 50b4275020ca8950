"""make bench-excess (python -m psdrx.bench.excess): where the demo's moving-Gold and
multi-agent positions lose against the CRLB, one experiment per hypothesis.

Both scenarios of the demo (psdrx.demo.scenarios: spiral_gold, triangle) go through the
bit-exact models of the PL (psdrx.hw.gold / psdrx.hw.tone, equal to the RTL word for word)
and the application's formulas (psdrx.reference.solve; psdrx.calib.gold_dt and GoldMotion
for the Gold centroid correction, psdrx.calib.tone_unmix for the tone bands), against the
mean true position over each line's window and the CRLB of the window's mean amplitudes
(psdrx.crlb, known waveform for Gold, tone otherwise).

spiral_gold (1 s, 48 periods of the n = 10 code), each case without and with the
application's grid tracking loop (run.gold_track): as the demo (30 dB, -40 ppm) for seeds
1 .. 5, with and without the centroid correction; noise-free (80 dB); clock offsets 0,
-100 and +100 ppm; 10 dB; the error's component along the velocity; the same agent static
(the estimator's own loss with the code's sub-chip phase).  triangle (three tones
40/60/80 kHz): the noise floor subtracted alone and unmixed with run.tone_leak, 0.4 s, two
seeds; noise-free; the noise-reference band off; each agent alone.

Writes JSON (--out) and a Markdown table next to it.
"""
import argparse
import time
from dataclasses import replace

import numpy as np

from .. import calib, crlb, design
from .. import reference as ref
from .. import scenario as sc
from ..demo import modelchain, rtlchain
from ..demo import scenarios as presets
from ..hw import tone as hw_tone
from ..plan import FS_HZ as FS, SAMPLES_PER_CHIP
from . import BENCH_DIR, write_result


def _rms(x):
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def gold_case(snr_db=30.0, ppm=-40.0, seed=1, static=False, duration_s=1.0, track=True):
    """spiral_gold through the model chain: RMSE of the positions as solved and as corrected
    to the period's centre, the CRLB, and the share of the uncorrected error along the
    velocity.  static: the agent stays at (300, 200) mm on the plane.  track: the
    application's grid tracking loop steers the PL's half-chip grid (run.gold_track)."""
    p = presets.spiral_gold(duration_s=duration_s, snr_db=snr_db)
    agent = replace(p.scenario.agents[0], clock_ppm=ppm)
    if static:
        agent = replace(agent, trajectory=sc.Static((300.0, 200.0)))
    scen = replace(p.scenario, agents=(agent,))
    rec = sc.simulate(scen, duration_s=duration_s, seed=seed, truth_step=100)
    rx = scen.receiver
    cfg = {"run": {"agents": [{"id": 1, "gold_slot": 0, "gold_code": 3}], "gold_n": 10,
                   "gold_track": bool(track)}}
    lines, _ = modelchain.gold_raw(rec.adc, cfg)
    scfg = ref.SolveConfig(lens=rx.lens, plane=scen.plane.as_tuple(),
                           gain=tuple(1.0 / g for g in rx.gains()))
    tr = rec.truth[0]
    N = 1023
    W = N * SAMPLES_PER_CHIP
    T = W / FS
    tt = np.rint(tr.t_s * FS).astype(np.int64)
    motion = calib.GoldMotion()
    e_raw, e_cor, bound, along = [], [], [], []
    for t, aid, v, det, dt in lines:
        end = int(round(t * FS))
        sel = (tt >= end - W) & (tt < end)
        est = ref.solve(np.array(v), scfg) if det else None
        cor, done = motion.correct(aid, t, T, dt, bool(det),
                                   None if est is None else dict(zip("xyz", est)))
        if est is None or not np.all(tr.in_fov[sel]) or not (done or static):
            continue
        truth = tr.pos_mm[sel].mean(axis=0)
        e = est - truth
        e_raw.append(float(np.linalg.norm(e)))
        e_cor.append(float(np.linalg.norm(np.array([cor[k] for k in "xyz"]) - truth)))
        i0, i1 = np.searchsorted(tt, end - W), min(np.searchsorted(tt, end), len(tt) - 1)
        vel = tr.pos_mm[i1] - tr.pos_mm[i0]
        if np.linalg.norm(vel) > 0:
            along.append(float(abs(e @ vel) / np.linalg.norm(vel)))
        bound.append(float(crlb.position_crlb(tr.amp_lsb[sel].mean(axis=0), rec.sigma_lsb, W,
                                              lens=rx.lens, plane=scen.plane.as_tuple(),
                                              kind="known")["sr"]))
    b = _rms(bound)
    return {"snr_db": snr_db, "ppm": ppm, "seed": seed, "static": static, "track": bool(track),
            "n": len(e_raw),
            "rmse_raw_mm": _rms(e_raw), "rmse_corrected_mm": _rms(e_cor), "crlb_mm": b,
            "along_track_mm": _rms(along) if along else None,
            "ratio_raw": _rms(e_raw) / b if b > 0 else None,
            "ratio_corrected": _rms(e_cor) / b if b > 0 else None}


def tone_case(duration_s=0.4, seed=1, unmix=True, noise=True, noise_band=True, only=None):
    """triangle through the model chain: RMSE over all lines and the mean error vector's length
    per agent (the bias), with the cross-band unmixing or the floor subtraction alone."""
    p = presets.triangle(duration_s=duration_s)
    scen = p.scenario if noise else replace(p.scenario, noise=sc.Noise(snr_db=None))
    agents_run = p.run.agents
    if only is not None:
        scen = replace(scen, agents=(scen.agents[only],),
                       noise=replace(scen.noise, ref_agent=0))
        agents_run = (agents_run[only],)
        p = replace(p, run=replace(p.run, agents=agents_run))
    p = replace(p, scenario=scen)
    rec = sc.simulate(scen, duration_s=duration_s, seed=seed)
    cfg = rtlchain.app_config(p)
    cfg["run"].update(design.run_coefs(p.run.tones, p.run.noise_hz))
    cfg["run"]["noise_band"] = noise_band
    if not unmix:
        del cfg["run"]["tone_leak"]
    rx = scen.receiver
    scfg = ref.SolveConfig(lens=rx.lens, plane=scen.plane.as_tuple(),
                           gain=tuple(1.0 / g for g in rx.gains()))
    W = int(round(p.run.window_ms * 1e-3 * FS))
    ids = {a["id"]: i for i, a in enumerate(agents_run)}
    errs, bounds, vec = [], [], {}
    for t, aid, v in modelchain.tone_raw(rec.adc, cfg, hw_tone.ToneHwParams()):
        end = int(round(t * FS))
        if end - W < 0:
            continue
        tr = rec.truth[ids[aid]]
        sel = (tr.t_s * FS >= end - W) & (tr.t_s * FS < end)
        e = ref.solve(np.array(v), scfg) - tr.pos_mm[sel].mean(axis=0)
        errs.append(float(np.linalg.norm(e)))
        vec.setdefault(aid, []).append(e)
        if rec.sigma_lsb > 0:
            bounds.append(float(crlb.position_crlb(tr.amp_lsb[sel].mean(axis=0), rec.sigma_lsb,
                                                   W, lens=rx.lens,
                                                   plane=scen.plane.as_tuple(),
                                                   kind="tone")["sr"]))
    b = _rms(bounds) if bounds else 0.0
    return {"seed": seed, "unmix": unmix, "noise": noise, "noise_band": noise_band,
            "only": only, "n": len(errs), "rmse_mm": _rms(errs), "crlb_mm": b,
            "ratio": _rms(errs) / b if b > 0 else None,
            "bias_mm": {str(a): float(np.linalg.norm(np.mean(e, axis=0)))
                        for a, e in sorted(vec.items())}}


def _f(x, fmt="{:.3f}"):
    return "—" if x is None else fmt.format(x)


def table(res):
    out = ["### spiral_gold (bit-exact Gold model + the application's formulas)", "",
           "| case | grid loop | SNR dB | ppm | seed | periods | RMSE as solved mm "
           "| along the velocity mm | RMSE corrected mm | CRLB mm | as solved / CRLB "
           "| corrected / CRLB |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in res["gold"]:
        out.append(f"| {r['case']} | {'on' if r['track'] else 'off'} | {r['snr_db']:.0f} | "
                   f"{r['ppm']:+.0f} | {r['seed']} | "
                   f"{r['n']} | {r['rmse_raw_mm']:.4f} | {_f(r['along_track_mm'], '{:.4f}')} | "
                   f"{r['rmse_corrected_mm']:.4f} | {r['crlb_mm']:.4f} | "
                   f"{_f(r['ratio_raw'], '{:.2f}')} | {_f(r['ratio_corrected'], '{:.2f}')} |")
    out += ["", "### triangle (bit-exact tone model + the application's formulas)", "",
            "| case | seed | lines | RMSE mm | CRLB mm | RMSE / CRLB | mean error per agent mm |",
            "|---|---:|---:|---:|---:|---:|---|"]
    for r in res["tone"]:
        bias = ", ".join(f"{v:.4f}" for v in r["bias_mm"].values())
        out.append(f"| {r['case']} | {r['seed']} | {r['n']} | {r['rmse_mm']:.4f} | "
                   f"{_f(r['crlb_mm'] or None, '{:.4f}')} | {_f(r['ratio'], '{:.2f}')} | {bias} |")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.bench.excess", description=__doc__)
    ap.add_argument("--out", default=str(BENCH_DIR / "excess.json"))
    ap.add_argument("--seeds", type=int, default=5, help="spiral_gold seeds (1 .. N)")
    a = ap.parse_args(argv)
    t0 = time.time()
    gold = []
    for track in (False, True):
        for s in range(1, a.seeds + 1):
            gold.append(dict(case="as the demo", **gold_case(seed=s, track=track)))
        for s in (1, 2):
            gold.append(dict(case="noise-free", **gold_case(snr_db=80.0, seed=s, track=track)))
        for s in (1, 2):
            gold.append(dict(case="clock 0 ppm", **gold_case(ppm=0.0, seed=s, track=track)))
        gold.append(dict(case="clock -100 ppm", **gold_case(ppm=-100.0, seed=1, track=track)))
        gold.append(dict(case="clock +100 ppm", **gold_case(ppm=100.0, seed=1, track=track)))
        gold.append(dict(case="SNR 10 dB", **gold_case(snr_db=10.0, seed=1, track=track)))
        for s in range(1, a.seeds + 1):
            gold.append(dict(case="static agent", **gold_case(seed=s, static=True,
                                                              track=track)))
    tone = []
    for seed in (1, 2):
        tone.append(dict(case="floor subtracted alone", **tone_case(seed=seed, unmix=False)))
        tone.append(dict(case="unmixed (run.tone_leak)", **tone_case(seed=seed)))
    tone.append(dict(case="noise-free, floor alone", **tone_case(unmix=False, noise=False)))
    tone.append(dict(case="noise-free, unmixed", **tone_case(noise=False)))
    tone.append(dict(case="noise band off", **tone_case(unmix=False, noise_band=False)))
    for k in range(3):
        tone.append(dict(case=f"agent {k + 1} alone, floor alone",
                         **tone_case(unmix=False, only=k)))
    res = {"gold": gold, "tone": tone, "wall_s": time.time() - t0}
    write_result(a.out, res, table(res), "bench-excess", time.time() - t0)


if __name__ == "__main__":
    main()
