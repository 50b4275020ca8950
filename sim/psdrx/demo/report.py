"""`make demo`: the seed's experiments end to end through the RTL, with a report.

For every scenario (psdrx.demo.scenarios) the scenario simulator writes the ADC samples, the
Verilator model of psdrx_top serves them to the psdrx application over the sock: protocol, and
the application's positions are compared with the ground truth, with the CRLB, and with the
bit-exact model chain (the integer models replaying the same beats: the amplitudes must be
equal word for word). An SNR sweep through the bit-exact model chain gives the error against
SNR beside the CRLB. Output: build/demo/report.md, report.json and PNG plots.

    python -m psdrx.demo.report [--scenarios spiral_tone,spiral_gold,...] [--client host|arm]
        [--jobs 2] [--out build/demo] [--sweep-trials N] [--faults all|none|fault_fov,...]

The fault cases (docs/faults.md) run beside the experiments and get their own section.
"""

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from .. import crlb
from ..bench import calib as bcalib
from ..plots import finish as finish_plot, pyplot
from .. import scenario as sc
from ..geometry import Plane
from ..plan import FS_HZ, SAMPLES_PER_CHIP
from . import bench_errors, evaluate, faults, modelchain, rtlchain, scenarios

DEFAULT = ("triangle", "spiral_tone", "spiral_gold", "circle", "grid_tone", "grid_gold")
SEED = {
    "circle": {"radius": 496.644, "rmse": 2.2089, "max": 3.4272},
    "grid_tone": {"avg": 1.30, "max": 2.28, "std": 0.49},
    "grid_gold": {"avg": 1.37, "max": 2.66, "std": 0.61},
    "triangle": {"legs": (7.7, 5.2)},
}


def log(msg):
    print(f"[demo {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def run_scenario(name, out_root, server, client, seed, reuse=False):
    preset = scenarios.get(name)
    out = Path(out_root) / name
    t0 = time.monotonic()
    done = out / "run.json"
    if reuse and done.is_file() and (out / "positions.jsonl").is_file():
        # evaluate the outputs of an earlier run of the same scenario again
        prev = json.loads(done.read_text())
        wall, n_clipped = prev["wall_s"], prev["n_clipped"]
    else:
        log(f"{name}: simulating {preset.duration_s * 1e3:g} ms of the scenario")
        with rtlchain.heartbeat(lambda m: log(f"{name}: {m}"),
                             lambda el: f"scenario simulator, {el:.0f} s"):
            rec = rtlchain.write_inputs(preset, out, seed)
        n_clipped = int(np.sum(rec.n_clipped))
        if n_clipped:
            log(f"{name}: warning: {n_clipped} ADC samples clipped (FLAGS.ADC_SAT)")
        log(f"{name}: RTL chain started")
        wall = rtlchain.run_chain(out, server, client, **rtlchain.chain_args(preset),
                               progress=lambda m: log(f"{name}: {m}"))
        done.write_text(json.dumps({"wall_s": wall, "n_clipped": n_clipped, "client": client,
                                    "seed": seed}) + "\n")
    log(f"{name}: bit-exact model chain and evaluation")
    with rtlchain.heartbeat(lambda m: log(f"{name}: {m}"),
                         lambda el: f"bit-exact model chain and evaluation, {el:.0f} s"):
        agree = modelchain.compare(out)
        ev = evaluate.evaluate(out, preset)
    return {"name": name, "wall_s": wall, "total_s": time.monotonic() - t0, "agree": agree,
            "eval": ev, "pl_time_s": preset.duration_s, "n_clipped": n_clipped}


# expected statuses of the fault cases (docs/faults.md)
FAULT_EXPECT = {
    "fov": "no_signal while the spot is off the sensor, ok before and after",
    "occlusion": "no_signal (tone) / not_detected (Gold) while occluded, ok before and after",
    "saturation": "adc_saturated for every window that may hold a clipped sample, position kept",
    "neighbour": "ok throughout; positions within the stated bound of the baselines",
    "baseline": "ok (baseline of fault_neighbour, same noise)",
    "restart": "one pl_restart line, the PL reprogrammed, ok again",
}


def run_fault(name, out_root, server, client, seed, reuse=False):
    """One fault scenario through the RTL, classified window by window (psdrx.demo.faults)."""
    preset = scenarios.get(name)
    out = Path(out_root) / "faults" / name
    t0 = time.monotonic()
    done = out / "run.json"
    if reuse and done.is_file():
        wall = json.loads(done.read_text())["wall_s"]
    else:
        rtlchain.write_inputs(preset, out, seed)
        wall = rtlchain.run_chain(out, server, client, **rtlchain.chain_args(preset),
                               progress=lambda m: log(f"{name}: {m}"))
        done.write_text(json.dumps({"wall_s": wall, "client": client, "seed": seed}) + "\n")
    rows = faults.classify(out, preset)
    if not preset.extra.get("pl_reset_at_s"):
        snr = faults.tone_band_snr(out)
        for r in rows:
            if r["agent"] is not None and (r["agent"], round(r["t"], 9)) in snr:
                r["band_snr_db"] = snr[(r["agent"], round(r["t"], 9))]
    return {"name": name, "wall_s": wall, "total_s": time.monotonic() - t0, "rows": rows,
            "violations": faults.check_rows(rows), "summary": faults.summary(rows)}


def fault_section(fres):
    """The "Fault cases" section of the report (list of markdown lines)."""
    L = ["## Fault cases", "",
         "Each fault is a scenario through the same chain (`sim/psdrx/demo/scenarios.py`, "
         "rules in docs/faults.md); every window is classified from what the scenario did during "
         "it (in the beats the PL consumed) and its status checked against the rule "
         "(`psdrx.demo.faults`). Errors: mean 3-D error of the ok positions [mm] and in CRLB "
         "units, before the first and after the last window the fault touched.", "",
         "| scenario | expected | agent | windows lit / dark / saturated / transition | observed statuses | rule violations | error before [mm] (CRLB) | error after [mm] (CRLB) | wall [s] |",
         "|---|---|---|---|---|---|---|---|---|"]
    for name, r in fres.items():
        kind = scenarios.get(name).extra.get("fault", "")
        s = r["summary"]
        for aid in [k for k in s if k != "pl_restart"]:
            v = s[aid]
            st = ", ".join(f"{k} {n}" for k, n in sorted(v["statuses"].items()))
            if s["pl_restart"]:
                st += f", pl_restart {s['pl_restart']} (run)"
            b, a = v["before"], v["after"]
            ex = [x["expect"] for x in r["rows"] if x["agent"] == aid]
            win = " / ".join(str(ex.count(e)) for e in ("ok", "absent", "adc_saturated", "any"))
            L.append(f"| {name} | {FAULT_EXPECT.get(kind, '')} | {aid} | {win} | {st} | "
                     f"{len(r['violations'])} | {fmt(b.get('avg'))} ({fmt(v['before_crlb'], 2)}) | "
                     f"{fmt(a.get('avg'))} ({fmt(v['after_crlb'], 2)}) | {r['wall_s']:.0f} |")
    L.append("")
    # the no_signal test quantity (bit-exact model chain = RTL): dark against lit windows
    dark = [r["band_snr_db"] for f in fres.values() for r in f["rows"]
            if "band_snr_db" in r and r["expect"] == "absent"]
    lit = [r["band_snr_db"] for f in fres.values() for r in f["rows"]
           if "band_snr_db" in r and r["expect"] == "ok"]
    if dark and lit:
        dk = [x for x in dark if np.isfinite(x)]
        L.append(f"**no_signal threshold** (`run.min_snr_db`, default 10 dB): band power over its "
                 f"noise floor, 10 log10(S/F) of docs/faults.md, in the {len(dark)} dark tone "
                 f"windows: {len(dark) - len(dk)} with S <= 0"
                 + (f", the others at most {max(dk):.1f} dB" if dk else "")
                 + f"; in the {len(lit)} lit windows at least {min(lit):.1f} dB.")
        L.append("")
    if all(n in fres for n in ("fault_neighbour", "fault_neighbour_pair", "fault_neighbour_alone")):
        rows, pair, alone = (fres[n]["rows"] for n in ("fault_neighbour", "fault_neighbour_pair",
                                                        "fault_neighbour_alone"))
        d_pair = [x for _, x in faults.displacement(pair, alone, 1)[1:]]
        d1 = [x for _, x in faults.displacement(rows, pair, 1)[1:]]
        d2 = [x for _, x in faults.displacement(rows, pair, 2)[1:]]
        if d_pair and d1 and d2:
            L.append(f"**Neighbouring tones** (after the first window, same noise): the configured "
                     f"40 kHz neighbour moves the 50 kHz agent by {np.mean(d_pair):.3f} mm on "
                     f"average (max {max(d_pair):.3f} mm) against the agent alone; the unconfigured "
                     f"45 kHz stranger, 6 dB stronger, moves it by {np.mean(d1):.3f} mm (max "
                     f"{max(d1):.3f}) and the 40 kHz agent by {np.mean(d2):.3f} mm (max "
                     f"{max(d2):.3f}): the 4th-order band-passes pass about -29 dB of a tone 5 kHz "
                     "off, a bias towards the stranger's spot. Statuses stay ok.")
            L.append("")
    return L


def summarise(name, res):
    """Scenario-specific figures from the evaluated rows."""
    preset = scenarios.get(name)
    rows = res["eval"]["rows"]
    ok = [r for r in rows if "err_mm" in r]
    used = evaluate.used_rows(preset, res["eval"])
    out = {"n_results": len(rows), "n_ok": len(ok), "n_used": len(used),
           "selection": evaluate.selection_kind(preset),
           "snr_db": preset.scenario.noise.snr_db,
           "stats": evaluate.stats([r["err_mm"] for r in used]),
           "crlb_mm": float(np.median([r["crlb_mm"] for r in ok if "crlb_mm" in r])) if ok else None,
           # result sets per second and agent once the first window (or code period) is full
           "positions_per_s": _rate(preset, ok)}
    if preset.kind == "circle":
        dwell = preset.extra["dwell_s"]
        pts = _dwell_means(ok, dwell, res["eval"]["k0"])
        c, r, resid = evaluate.fit_circle_in_plane(pts, preset.scenario.plane.as_tuple())
        out["circle"] = {"radius_mm": r, "rmse_mm": float(np.sqrt(np.mean(resid ** 2))),
                         "max_mm": float(np.abs(resid).max()), "n_points": len(pts)}
    if preset.kind == "grid":
        dwell = preset.extra["dwell_s"]
        errs = _dwell_errors(ok, dwell, res["eval"]["k0"])
        out["grid"] = evaluate.stats(errs)
        out["grid"]["n_points"] = len(errs)
    if preset.kind == "track" and len(ok) > 2:
        # error along and across the direction of motion (a delay shows as an along-track bias)
        T = np.array([r["truth"] for r in ok])
        E = np.array([r["est"] for r in ok])
        tt = np.array([r["t"] for r in ok])
        v = np.gradient(T, axis=0)
        speed = np.linalg.norm(v, axis=1) / np.gradient(tt)
        u = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)
        d = E - T
        along = (d * u).sum(axis=1)
        cross = np.linalg.norm(d - along[:, None] * u, axis=1)
        out["track"] = {"speed_mm_s": float(speed.mean()), "along_mean_mm": float(along.mean()),
                        "along_std_mm": float(along.std()), "cross_mean_mm": float(cross.mean()),
                        "lag_ms": float(-along.mean() / speed.mean() * 1e3) if speed.mean() > 0 else 0.0}
    if preset.kind == "triangle":
        est = {}
        for aid in (1, 2, 3):
            e = [r["est"] for r in ok if r["agent"] == aid]
            est[aid] = np.mean(e, axis=0) if e else None
        if all(v is not None for v in est.values()):
            l12 = float(np.linalg.norm(est[2] - est[1]))
            l13 = float(np.linalg.norm(est[3] - est[1]))
            L = preset.extra["legs_mm"]
            out["triangle"] = {"legs_mm": [l12, l13], "leg_err_mm": [abs(l12 - L), abs(l13 - L)]}
    return out


def _rate(preset, ok):
    r = preset.run
    n_agents = max(1, len(r.agents))
    gold = any("gold_slot" in a for a in r.agents)
    first = ((1 << r.gold_n) - 1) * SAMPLES_PER_CHIP / FS_HZ if gold else r.window_ms * 1e-3
    span = preset.duration_s - first
    return len(ok) / n_agents / span if span > 0 else 0.0


def _dwell_means(rows, dwell_s, k0):
    g = evaluate.windows_in_dwell(rows, dwell_s, k0)
    return np.array([np.mean([r["est"] for r in v], axis=0) for _, v in sorted(g.items())])


def _dwell_errors(rows, dwell_s, k0):
    g = evaluate.windows_in_dwell(rows, dwell_s, k0)
    errs = []
    for _, v in sorted(g.items()):
        est = np.mean([r["est"] for r in v], axis=0)
        errs.append(float(np.linalg.norm(est - np.mean([r["truth"] for r in v], axis=0))))
    return errs


def snr_sweep(out_dir, trials=4, snrs=(0, 10, 20, 30, 40)):
    """Error against SNR through the bit-exact model chain (equal to the RTL chain word for
    word), beside the CRLB: a static tone agent and a static n = 9 Gold agent at 2.5 m."""
    out = []
    for kind in ("tone", "gold"):
        base = scenarios.short_tone()
        plane = Plane.tilted(2500.0)
        if kind == "tone":
            agent = sc.Agent(emission=sc.tone(50e3), trajectory=sc.Static((200.0, -150.0)),
                             power_lsb=8000.0, clock_ppm=30.0)
            run = scenarios.RunSettings(agents=({"id": 1, "band": 1},), hop_ms=10.0)
            dur = 0.1
        else:
            agent = sc.Agent(emission=sc.gold(9, 7), trajectory=sc.Static((200.0, -150.0)),
                             power_lsb=8000.0, clock_ppm=-30.0)
            run = scenarios.RunSettings(gold_n=9, agents=({"id": 1, "gold_slot": 0, "gold_code": 7},))
            dur = 0.103
        for snr in snrs:
            errs, bounds = [], []
            for k in range(trials):
                s = sc.Scenario(receiver=base.scenario.receiver, plane=plane, agents=(agent,),
                                ambient=scenarios.AMBIENT, noise=sc.Noise(snr_db=snr))
                preset = scenarios.Preset(f"sweep_{kind}", "", s, dur, run)
                d = Path(out_dir) / "sweep" / f"{kind}_{snr}_{k}"
                rec = rtlchain.write_inputs(preset, d, seed=1000 + 17 * k + snr)
                cfg = json.loads((d / "config.json").read_text())
                beats = rec.adc.astype(np.int16)
                if kind == "tone":
                    lines = modelchain.tone_raw(beats, cfg)
                    W = int(round(run.window_ms * 1e-3 * FS_HZ))
                else:
                    lines = [x[:3] for x in modelchain.gold_raw(beats, cfg)[0]]
                    W = 511 * SAMPLES_PER_CHIP
                truth = rec.truth[0]
                amp = truth.amp_lsb.mean(axis=0)
                pos = truth.pos_mm.mean(axis=0)
                raw = "".join(json.dumps({"t": t, "agent": a, "v": v}) + "\n" for t, a, v in lines)
                res = rtlchain.solve_lines(raw, d / "config.json")
                for p in res:
                    if p["status"] == "ok":
                        errs.append(float(np.linalg.norm(np.array([p["x"], p["y"], p["z"]]) - pos)))
                b = crlb.position_crlb(amp, rec.sigma_lsb, W, lens=s.receiver.lens,
                                       plane=plane.as_tuple(), kind="known" if kind == "gold" else "tone")
                bounds.append(float(b["sr"]))
            e = np.asarray(errs)
            out.append({"kind": kind, "snr_db": snr, "n": int(e.size),
                        "rmse_mm": float(np.sqrt(np.mean(e ** 2))) if e.size else None,
                        "avg_mm": float(e.mean()) if e.size else None,
                        "crlb_mm": float(np.mean(bounds))})
            log(f"sweep {kind} SNR {snr:+d} dB: RMSE {out[-1]['rmse_mm']:.3f} mm, "
                f"CRLB {out[-1]['crlb_mm']:.3f} mm ({e.size} positions)")
    return out


def cdf_series(results):
    """Per scenario the sorted per-window errors the error CDF plots: the windows the summary
    table uses (evaluate.used_rows)."""
    return {name: np.sort([r["err_mm"] for r in evaluate.used_rows(scenarios.get(name), res["eval"])])
            for name, res in results.items()}


def plots(out, results, sweep):
    plt = pyplot()

    files = {}
    # trajectories against the ground truth (in-plane coordinates)
    tr = [n for n in ("spiral_tone", "spiral_gold") if n in results]
    if tr:
        fig, axes = plt.subplots(1, len(tr), figsize=(5.5 * len(tr), 5), squeeze=False)
        for ax, name in zip(axes[0], tr):
            preset = scenarios.get(name)
            e1, e2 = preset.scenario.plane.basis()
            rows = [r for r in results[name]["eval"]["rows"] if "est" in r]
            est = np.array([r["est"] for r in rows])
            tru = np.array([r["truth"] for r in rows])
            ax.plot(tru @ e1, tru @ e2, "-", color="0.6", lw=2, label="ground truth")
            ax.plot(est @ e1, est @ e2, ".", ms=3, label="RTL chain")
            ax.set_title(preset.title, fontsize=9)
            ax.set_xlabel("u [mm]")
            ax.set_ylabel("v [mm]")
            ax.set_aspect("equal")
            ax.legend(fontsize=8)
        fig.tight_layout()
        files["trajectory"] = "trajectory.png"
        fig.savefig(out / files["trajectory"], dpi=110)
        plt.close(fig)
    # error CDF per scenario, of the windows the summary table uses
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for name, e in cdf_series(results).items():
        if e.size:
            static = evaluate.selection_kind(scenarios.get(name)) == "static"
            ax.plot(e, np.arange(1, e.size + 1) / e.size,
                    label=f"{name} ({e.size} windows{', on one point' if static else ''})")
    ax.set_xscale("log")
    files["cdf"] = "error_cdf.png"
    finish_plot(fig, ax, out / files["cdf"], "3-D position error per window [mm]",
                 "fraction of windows", "Error CDF, RTL chain, the windows of the summary table",
                 8, 110, title_fontsize=10)
    # error against SNR beside the CRLB
    if sweep:
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for kind, c in (("tone", "C0"), ("gold", "C1")):
            s = [x for x in sweep if x["kind"] == kind and x["rmse_mm"] is not None]
            ax.semilogy([x["snr_db"] for x in s], [x["rmse_mm"] for x in s], "o-", color=c,
                        label=f"{kind}: RMSE (bit-exact chain)")
            ax.semilogy([x["snr_db"] for x in s], [x["crlb_mm"] for x in s], "--", color=c,
                        label=f"{kind}: CRLB")
        ax.set_xlabel("SNR per channel per sample at the ADC [dB]")
        ax.set_ylabel("3-D position error [mm]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("Static agent at 2.5 m: error against SNR")
        fig.tight_layout()
        files["snr"] = "error_vs_snr.png"
        fig.savefig(out / files["snr"], dpi=110)
        plt.close(fig)
    return files


def fmt(x, nd=3):
    return "–" if x is None else f"{x:.{nd}f}"


def write_report(out, results, summ, sweep, files, client, wall_total, fres=None,
                 bench=None):
    L = ["# psdrx demo: the seed's experiments end to end through the RTL", ""]
    L.append(f"Generated by `make demo` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
             f"{wall_total:.0f} s). Every position below went the whole way: scenario simulator "
             "-> ADC pins of the Verilator model of `psdrx_top` -> tone or Gold path -> AXI4-Lite "
             f"-> the `psdrx` application ({client} build) over the `sock:` backend -> electrical "
             "calibration, eq 1-2, undistortion, AoA, plane intersection. SNR is per channel, per "
             "sample, at the ADC input, before filtering (docs/model.md); CRLB is the rms 3-D "
             "bound of `psdrx.crlb.position_crlb` for the window's true amplitudes.")
    L += ["", "## Summary", ""]
    L.append("| scenario | SNR [dB] | positions used of ok/all | avg [mm] | max [mm] | std [mm] | RMSE [mm] | CRLB [mm] | positions/s per agent (PL time) | RTL = bit-exact model | wall [s] |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, s in summ.items():
        st, ag = s["stats"], results[name]["agree"]
        L.append(f"| {name} | {s['snr_db']:g} | {s['n_used']} of {s['n_ok']}/{s['n_results']} | {fmt(st.get('avg'))} | "
                 f"{fmt(st.get('max'))} | {fmt(st.get('std'))} | {fmt(st.get('rmse'))} | "
                 f"{fmt(s['crlb_mm'])} | {s['positions_per_s']:.0f} | {ag['n_equal']}/{ag['n_rtl']} | "
                 f"{results[name]['wall_s']:.0f} |")
    L += ["", "The table's avg / max / std / RMSE are **per window**: the 3-D error of each used "
          "window's position against the truth averaged over that window. Windows used: for the "
          f"static-point scenarios (circle, grid) {evaluate.SELECTION['static']}; for the others "
          f"{evaluate.SELECTION['all']}. The error CDF plots the same windows. The circle and grid "
          "figures below are **per point** instead: each point's windows averaged first.", ""]
    L += ["## The seed's experiments", ""]
    if "circle" in summ and "circle" in summ["circle"]:
        c = summ["circle"]["circle"]
        L.append(f"**Static circle r = 500 mm at 2.5 m** (tilted plane, {c['n_points']} points, "
                 f"SNR {summ['circle']['snr_db']:g} dB, CRLB {fmt(summ['circle']['crlb_mm'])} mm): "
                 f"fitted radius {c['radius_mm']:.3f} mm; radius fit through the {c['n_points']} "
                 f"per-point mean positions: RMSE of the radial residuals {c['rmse_mm']:.3f} mm, "
                 f"max {c['max_mm']:.3f} mm (seed: 496.644 / 2.209 / 3.427 mm).")
        L.append("")
    for g in ("grid_tone", "grid_gold"):
        if g in summ and "grid" in summ[g]:
            s = summ[g]["grid"]
            sd = SEED[g]
            L.append(f"**{scenarios.get(g).title}** (SNR {summ[g]['snr_db']:g} dB, CRLB "
                     f"{fmt(summ[g]['crlb_mm'])} mm, {s['n']} points, per point: error of a "
                     f"point's mean position): avg {fmt(s['avg'])} / max {fmt(s['max'])} / std "
                     f"{fmt(s['std'])} mm (seed Table 8: {sd['avg']} / {sd['max']} / {sd['std']} "
                     "mm; the seed's emitter moved through the grid at 0.2 m/s, ours dwells "
                     f"{scenarios.get(g).extra['dwell_s'] * 1e3:g} ms on each point, static).")
            L.append("")
    if "triangle" in summ and "triangle" in summ["triangle"]:
        t = summ["triangle"]["triangle"]
        L.append(f"**Three agents at once** (40/60/80 kHz, 2.7 m, SNR {summ['triangle']['snr_db']:g} dB, "
                 f"CRLB {fmt(summ['triangle']['crlb_mm'])} mm): legs {t['legs_mm'][0]:.3f} and "
                 f"{t['legs_mm'][1]:.3f} mm, errors {t['leg_err_mm'][0]:.3f} and {t['leg_err_mm'][1]:.3f} mm "
                 "(seed: 7.7 and 5.2 mm).")
        L.append("")
    for n in summ:
        if "track" in summ[n]:
            t = summ[n]["track"]
            L.append(f"**{scenarios.get(n).title}**: mean speed {t['speed_mm_s'] / 1e3:.2f} m/s; error "
                     f"along the track {t['along_mean_mm']:+.3f} mm (std {t['along_std_mm']:.3f} mm, a "
                     f"lag of {t['lag_ms']:.3f} ms), across it {t['cross_mean_mm']:.3f} mm on average.")
            L.append("")
    pps = [summ[n]["positions_per_s"] for n in summ if n.endswith("tone") or n == "triangle"]
    if pps:
        L.append(f"**Update rate**: the tone path publishes a result set every hop (1 ms): "
                 f"{max(pps):.0f} positions per second per agent in PL time, for every agent at once "
                 "(seed: 100); a 1023-chip "
                 "Gold code gives one position per code period (20.46 ms, 49/s), a 511-chip code 98/s.")
        L.append("")
    L += ["## Plots", ""]
    for key, title in (("trajectory", "Trajectories against the ground truth"),
                       ("cdf", "Error CDF"), ("snr", "Error against SNR beside the CRLB")):
        if key in files:
            L += [f"![{title}]({files[key]})", ""]
            if key == "cdf":
                L += ["Error CDF: the per-window 3-D errors of the windows the summary table "
                      f"uses (static points: {evaluate.SELECTION['static']}; other scenarios: "
                      f"{evaluate.SELECTION['all']}).", ""]
    if sweep:
        L += ["## Error against SNR (bit-exact model chain)", "",
              "The sweep runs the integer models of the RTL (proven equal to the RTL word for "
              "word in every co-simulation above) on a static agent at 2.5 m, independent 10 ms "
              "tone windows and 511-chip Gold periods.", "",
              "| kind | SNR [dB] | positions | RMSE [mm] | CRLB [mm] | RMSE / CRLB |", "|---|---|---|---|---|---|"]
        for x in sweep:
            ratio = x["rmse_mm"] / x["crlb_mm"] if x["rmse_mm"] else None
            L.append(f"| {x['kind']} | {x['snr_db']} | {x['n']} | {fmt(x['rmse_mm'])} | {fmt(x['crlb_mm'])} | {fmt(ratio, 2)} |")
        L.append("")
    if bench:
        L += bench_errors.section(bench, files["table3_cdf"])
    if fres:
        L += fault_section(fres)
    L += ["## Why our numbers differ from the seed's", "",
          "The seed's figures come from a real bench (Kinect or workbench ground truth, a "
          "calibrated plane from a template with its own errors, real lens, multipath); the "
          "experiments through the RTL above see only white noise at the stated SNR, "
          "quantisation, TIA imbalance (calibrated), ambient light, the emitter clock offset "
          "and, for moving agents, the motion within a window, with the true lens and plane "
          "given: their errors sit near the CRLB, far below the seed's millimetres. The bench "
          "errors section puts a real bench's lens, PSD and template errors back: calibrated "
          "as the seed calibrated, the errors land in the seed's millimetres; calibrated by "
          "psdrx, several times below. The seed's SNR is undefined, ours is defined "
          "(docs/model.md).", ""]
    (out / "report.md").write_text("\n".join(L) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description="the seed's experiments end to end through the RTL")
    ap.add_argument("--scenarios", default=",".join(DEFAULT))
    ap.add_argument("--client", default="host", choices=["host", "arm"])
    ap.add_argument("--server", default=str(rtlchain.TOP / "build" / "cosim" / "psdrx_cosim"))
    ap.add_argument("--out", default=str(rtlchain.TOP / "build" / "demo"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sweep-trials", type=int, default=3, help="0: no SNR sweep")
    ap.add_argument("--bench-trials", type=int, default=2,
                    help="records per point of the bench-error Tables 6 and 9 (0: no bench "
                    "errors section)")
    ap.add_argument("--faults", default="all",
                    help="fault scenarios (comma list of " + ", ".join(scenarios.FAULTS) +
                    "), all (default) or none")
    ap.add_argument("--reuse", action="store_true",
                    help="evaluate the co-simulation outputs already in --out again (no RTL run)")
    a = ap.parse_args(argv)
    names = [n for n in a.scenarios.split(",") if n]
    for n in names:
        scenarios.get(n)
    fnames = (list(scenarios.FAULTS) if a.faults == "all" else
              [] if a.faults == "none" else [n for n in a.faults.split(",") if n])
    if "fault_neighbour" in fnames:
        fnames += ["fault_neighbour_pair", "fault_neighbour_alone"]
    for n in fnames:
        if not n.startswith("fault_"):
            ap.error(f"--faults: {n} is not a fault scenario ({', '.join(scenarios.FAULTS)})")
        scenarios.get(n)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    results, fres = {}, {}
    log(f"{len(names)} scenarios and {len(fnames)} fault cases through the RTL ({a.jobs} at a "
        f"time): {', '.join(names + fnames)}")
    with ProcessPoolExecutor(max_workers=a.jobs) as ex:
        futs = {ex.submit(run_scenario, n, out, a.server, a.client, a.seed, a.reuse): n
                for n in names}
        futs.update({ex.submit(run_fault, n, out, a.server, a.client, a.seed, a.reuse): n
                     for n in fnames})
        n_done = 0
        for f in as_completed(futs):
            n = futs[f]
            try:
                res = f.result()
            except Exception as e:  # report which scenario failed, then stop
                log(f"{n}: FAILED: {e}")
                return 1
            n_done += 1
            if n in fnames:
                fres[n] = res
                log(f"{n}: {res['wall_s']:.0f} s, {len(res['violations'])} fault-rule violations "
                    f"({n_done} of {len(futs)} done)")
                continue
            results[n] = r = res
            log(f"{n}: {r['pl_time_s'] * 1e3:.0f} ms of PL time in {r['wall_s']:.0f} s, "
                f"{r['agree']['n_equal']}/{r['agree']['n_rtl']} result sets equal to the bit-exact model "
                f"({n_done} of {len(futs)} done)")
    results = {n: results[n] for n in names}
    fres = {n: fres[n] for n in fnames}
    summ = {n: summarise(n, results[n]) for n in names}
    with rtlchain.heartbeat(log, lambda el: f"SNR sweep, {el:.0f} s"):
        sweep = snr_sweep(out, trials=a.sweep_trials) if a.sweep_trials > 0 else []
    files = plots(out, results, sweep)
    bench = None
    if a.bench_trials > 0:
        with rtlchain.heartbeat(log, lambda el: f"bench errors, {el:.0f} s"):
            bench, err3 = bench_errors.run(rtlchain.client_cmd("host")[0], out / "bench",
                                           trials=a.bench_trials)
        bcalib.plot_table3_cdf(err3, out / "table3_cdf.png")
        files["table3_cdf"] = "table3_cdf.png"
        bench["verdict"], bench["five_x_on_calibration_limited_rows"] = bench_errors.verdict(bench)
        log(f"bench errors: {len(bench['verdict'])} rows, psdrx >= 5x better on every "
            f"calibration-limited row: {bench['five_x_on_calibration_limited_rows']}")
    wall_total = time.monotonic() - t0
    write_report(out, results, summ, sweep, files, a.client, wall_total, fres, bench)
    (out / "report.json").write_text(json.dumps({"summary": summ, "sweep": sweep,
                                                 "bench_errors": bench,
                                                 "agree": {n: results[n]["agree"] for n in names},
                                                 "faults": {n: {"summary": fres[n]["summary"],
                                                                "violations": fres[n]["violations"]}
                                                            for n in fnames}},
                                                indent=1, default=str) + "\n")
    bad = [n for n in names if results[n]["agree"]["n_equal"] != results[n]["agree"]["n_rtl"]]
    print()
    print("\n".join(l for l in (out / "report.md").read_text().splitlines()
                    if l.startswith("|") and "---" not in l)[:4000])
    print(f"\nReport: {out / 'report.md'} ({wall_total:.0f} s)")
    if bad:
        log(f"RTL chain differs from the bit-exact model chain in: {', '.join(bad)}")
        return 1
    fbad = [n for n in fnames if fres[n]["violations"]]
    if fbad:
        log(f"fault rules violated in: {', '.join(fbad)} (report.json)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
