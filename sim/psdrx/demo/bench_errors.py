"""The seed's experiments with the bench error sources on, in two columns (make demo, section
"Bench errors").

One receiver of the seed's tolerance class (psdrx.workbench.draw_device: the true lens drawn
in the 16 mm +- 8 % class with principal-point offset, radial and tangential distortion; the
S5991-01 resistive-sheet nonlinearity with device variation; the defocus blur of the spot)
measures every experiment once: the scenario simulator with that receiver, the bit-exact
integer models of the tone and Gold paths (equal to the RTL word for word, as every
co-simulation of make demo checks), raw amplitudes. The same amplitudes are then solved by
`psdrx solve` with two configurations:

  seed_calibrated   nominal 16 mm lens, optical centre at the PSD centre, no distortion, no
                    PSD nonlinearity correction, electrical calibration only (exact here);
  psdrx_calibrated  `psdrx calibrate-intrinsics` (Zhang + LM, with the sheet correction) on
                    8 views of a 7 x 7 LED template drawn independently of the test data.

In both columns the plane of motion comes from `psdrx calibrate-plane` (seed eq 6-12 + LM) on
an 8-LED floor template measured by the same receiver, with that column's intrinsics: the
seed calibrated its plane too. The floor template's LEDs sit off their nominal positions by
N(0, FLOOR_TEMPLATE_SIGMA_MM) per axis.

Experiments (seed 002): the circle r = 500 mm at 2.5 m (section 5.2), the 81-point grid at
1 m with a tone and with a Gold code (Table 8), the periphery point at 4, 4.5 and 5 m for 20,
30 and 40 dB (Table 6), the Gold code at 1 m from -20 to 30 dB (Table 9); the Table 3 AoA
workbench and the Z sensitivity of section 4 come from psdrx.bench.calib.
"""

import json
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import crlb, psd, workbench
from .. import scenario as sc
from ..bench import calib as bcalib
from ..geometry import Lens, Plane
from ..plan import FS_HZ, SAMPLES_PER_CHIP
from . import evaluate, modelchain, rtlchain, scenarios

# The plane's template, the seed's kind (Table 1: 8 LEDs on a square): up to PLATE_SIDE_MM a
# plate or PCB (LED placement as the intrinsics template, workbench.TEMPLATE_SIGMA_MM); larger
# ones laid out on the floor with a steel tape and a square, each LED within about a
# millimetre of its nominal position.
PLATE_SIDE_MM = 600.0
FLOOR_TEMPLATE_SIGMA_MM = 1.0


def template_sigma_mm(half_mm):
    return workbench.TEMPLATE_SIGMA_MM if 2 * half_mm <= PLATE_SIDE_MM else FLOOR_TEMPLATE_SIGMA_MM
COLUMNS = ("seed_calibrated", "psdrx_calibrated")
DEVICE_SEED = 2002          # the receiver under test (one draw of the tolerance class)
CAL_SEED = 3003             # its intrinsics calibration data
TABLE6_SNR = (20, 30, 40)
# Table 6's point: the seed takes the world point imaged at the sensor corner (4.5, 4.5) mm
# through the nominal lens, (1125, 1125, 4000) mm; through a lens up to 8 % longer it falls
# off the active area, so the points here are imaged at (4.0, 4.0) mm nominal (89 % of the
# half side), still the periphery where the sheet's nonlinearity is largest.
TABLE6_POINTS = tuple((4.0 / 16.0 * z, 4.0 / 16.0 * z, z) for z in (4000.0, 4500.0, 5000.0))
TABLE9_SNR = (-20, -10, 0, 10, 20, 30)


def floor_template(half_mm):
    """The seed's Table 1 layout: 8 LEDs, the corners and edge midpoints of a square of side
    2 half_mm, in plane coordinates [mm]."""
    h = half_mm
    return np.array([(-h, -h), (0, -h), (h, -h), (h, 0), (h, h), (0, h), (-h, h), (-h, 0)],
                    dtype=float)


def _run(exe, args, what):
    p = subprocess.run([str(exe)] + args, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise RuntimeError(f"psdrx {what} exited {p.returncode}: {p.stderr.strip()[-500:]}")
    return p.stdout


class Bench:
    """The device under test and its two sets of intrinsics."""

    def __init__(self, exe, work, device_seed=DEVICE_SEED, cal_seed=CAL_SEED, device=None):
        self.exe = Path(exe)
        self.work = Path(work)
        self.work.mkdir(parents=True, exist_ok=True)
        self.dev = workbench.draw_device(device_seed) if device is None else device
        T = workbench.grid_template(7, 7, 70.0)
        views = workbench.calibration_views(self.dev, T, np.random.default_rng(cal_seed))
        self.fit = bcalib.c_fit(str(self.exe), T, views, True, str(self.work))
        L = self.fit["lens"]
        self.intrinsics = {
            "seed_calibrated": {"lens": {"f_mm": workbench.F_NOMINAL_MM, "cx_mm": 0.0,
                                         "cy_mm": 0.0, "k1": 0.0, "k2": 0.0}, "nonlin": None},
            "psdrx_calibrated": {"lens": {k: float(L[k]) for k in
                                          ("f_mm", "fy_mm", "cx_mm", "cy_mm", "k1", "k2", "p1",
                                           "p2")},
                                 "nonlin": [float(v) for v in self.fit["psd_nonlin"]]},
        }
        self.lenses = {"seed_calibrated": (Lens(), None),
                       "psdrx_calibrated": bcalib.lens_of(self.fit)}

    def receiver(self, distance_mm):
        """scenarios.RECEIVER (TIA imbalance, offsets) with this device's lens, sheet and the
        blur of a point at distance_mm."""
        blur = psd.defocus_blur_radius_mm(workbench.APERTURE_MM, self.dev.lens.f_mm,
                                          distance_mm)
        return replace(scenarios.RECEIVER, lens=self.dev.lens, sheet=self.dev.sheet,
                       spot_radius_mm=float(blur))

    def configs(self, base_cfg, plane, half_mm, d, seed):
        """Per column: CONFIG.json path (base_cfg's run and electrical sections, the column's
        intrinsics, the plane from calibrate-plane on the floor template) and the plane fit."""
        rng = np.random.default_rng(seed)
        T = floor_template(half_mm)
        real = T + rng.normal(0, template_sigma_mm(half_mm), T.shape)
        impacts = self.dev.measure(plane.to_frame(real), rng,
                                   workbench.SPOT_NOISE_MM / np.sqrt(100))
        tpl = d / "floor_template.json"
        tpl.write_text(json.dumps({"points": [{"template": t.tolist(), "impact": m.tolist()}
                                              for t, m in zip(T, impacts)]}))
        out = {}
        for col in COLUMNS:
            cfg = json.loads(json.dumps(base_cfg))
            intr = self.intrinsics[col]
            cfg["lens"] = dict(intr["lens"])
            cfg["psd"] = {"lx_mm": base_cfg["psd"]["lx_mm"], "ly_mm": base_cfg["psd"]["ly_mm"]}
            if intr["nonlin"] is not None:
                cfg["psd"]["nonlin"] = intr["nonlin"]
            pre = d / f"{col}.pre.json"
            pre.write_text(json.dumps(cfg))
            path = d / f"{col}.json"
            fit = json.loads(_run(self.exe, ["calibrate-plane", "--config", str(pre),
                                             "--template", str(tpl), "--write-config",
                                             str(path)], "calibrate-plane"))
            out[col] = (path, fit)
        return out


def _windows(preset, lines, rec, kind):
    """(t, agent, v, truth position, true amplitudes, window length) per raw line whose
    window lies in the record."""
    run = preset.run
    W = 511 * SAMPLES_PER_CHIP if kind == "gold" else int(round(run.window_ms * 1e-3 * FS_HZ))
    tr = rec.truth[0]
    tt = tr.t_s * FS_HZ
    out = []
    for t, a, v in lines:
        end = int(round(t * FS_HZ))
        sel = (tt >= end - W) & (tt < end)
        if not np.any(sel) or not np.all(tr.in_fov[sel]):
            continue
        out.append(dict(t=t, agent=a, v=[float(x) for x in v], truth=tr.pos_mm[sel].mean(0),
                        amp=tr.amp_lsb[sel].mean(0), window=[end - W, end], W=W))
    return out


def measure(bench, preset, d, seed, plane_half_mm):
    """Simulate the preset with the bench device, run the bit-exact models, solve in both
    columns: dict(rows=[{truth, crlb, est: {col: xyz or None}, window}], planes, kind)."""
    d.mkdir(parents=True, exist_ok=True)
    dist = float(np.linalg.norm(preset.scenario.plane.origin()))
    s = replace(preset.scenario, receiver=bench.receiver(dist))
    preset = replace(preset, scenario=s)
    rec = rtlchain.write_inputs(preset, d, seed)
    base = json.loads((d / "config.json").read_text())
    beats = rec.adc.astype(np.int16)
    kind = "gold" if any("gold_slot" in a for a in preset.run.agents) else "tone"
    if kind == "tone":
        lines = modelchain.tone_raw(beats, base)
    else:
        lines = [x[:3] for x in modelchain.gold_raw(beats, base)[0]]
    (d / "samples.bin").unlink(missing_ok=True)
    wins = _windows(preset, lines, rec, kind)
    raw = "".join(json.dumps({"t": w["t"], "agent": w["agent"], "v": w["v"]}) + "\n"
                  for w in wins)
    cfgs = bench.configs(base, s.plane, plane_half_mm, d, seed + 1)
    sol = {col: rtlchain.solve_lines(raw, path) for col, (path, _) in cfgs.items()}
    rows = []
    for k, w in enumerate(wins):
        b = crlb.position_crlb(w["amp"], rec.sigma_lsb, w["W"], lens=bench.dev.lens,
                               plane=s.plane.as_tuple(),
                               kind="known" if kind == "gold" else "tone")
        est = {}
        for col in COLUMNS:
            p = sol[col][k]
            est[col] = np.array([p["x"], p["y"], p["z"]]) if p["status"] == "ok" else None
        rows.append(dict(truth=w["truth"], crlb=float(b["sr"]), est=est, window=w["window"]))
    planes = {col: {k: fit[k] for k in ("plane", "R", "t", "rms_residual_mm",
                                        "sigma_centre_mm", "sigma_edge_mm")}
              for col, (_, fit) in cfgs.items()}
    # positions in the template's frame (the floor coordinates a user reads): the truth from
    # the plane's own coordinates (the template is laid out on them), the estimates through
    # each column's calibrated pose (P = R X + t)
    o = s.plane.origin()
    e1, e2 = s.plane.basis()
    for r in rows:
        r["truth_rx"] = r["truth"]
        q = r["truth"] - o
        r["truth"] = np.array([q @ e1, q @ e2, q @ s.plane.normal])
        for col in COLUMNS:
            if r["est"][col] is not None:
                R = np.asarray(planes[col]["R"])
                r["est"][col] = R.T @ (r["est"][col] - np.asarray(planes[col]["t"]))
    return dict(rows=rows, planes=planes, kind=kind, plane=s.plane, preset=preset)


def _stats(e):
    e = np.asarray(e, dtype=float)
    if e.size == 0:
        return None
    return dict(n=int(e.size), max=float(e.max()), avg=float(e.mean()), std=float(e.std()),
                rmse=float(np.sqrt(np.mean(e ** 2))))


def per_window(m):
    """Per column the 3-D errors of every window [mm], and the mean CRLB."""
    out = {col: _stats([np.linalg.norm(r["est"][col] - r["truth"]) for r in m["rows"]
                        if r["est"][col] is not None]) for col in COLUMNS}
    out["crlb_mm"] = float(np.mean([r["crlb"] for r in m["rows"]])) if m["rows"] else None
    out["windows"] = len(m["rows"])
    return out


def per_point(m, dwell_s):
    """Static points: each point's windows (wholly on it, after the settling time) averaged,
    then the error of the mean; per column. Also the per-point means themselves."""
    groups = evaluate.windows_in_dwell(m["rows"], dwell_s, 0)
    out, means = {}, {}
    for col in COLUMNS:
        errs, pts = [], []
        for _, rs in sorted(groups.items()):
            e = [r["est"][col] for r in rs if r["est"][col] is not None]
            if not e:
                continue
            mean = np.mean(e, axis=0)
            pts.append(mean)
            errs.append(np.linalg.norm(mean - np.mean([r["truth"] for r in rs], axis=0)))
        out[col] = _stats(errs)
        means[col] = np.array(pts)
    out["crlb_mm"] = float(np.mean([r["crlb"] for rs in groups.values() for r in rs]
                                   ) / np.sqrt(np.mean([len(rs) for rs in groups.values()])))
    out["points"] = len(groups)
    return out, means


def table6(bench, out, trials=2, snrs=TABLE6_SNR, points=TABLE6_POINTS):
    rows = []
    for (X, Y, Z) in points:
        plane = Plane.tilted(Z)
        for snr in snrs:
            # the grid scenarios' 1500 LSB at 1 m, scaled with the inverse square law
            agent = sc.Agent(emission=sc.tone(50e3), trajectory=sc.Static((X, Y)),
                             power_lsb=1500.0 * (Z / 1000.0) ** 2, clock_ppm=30.0)
            s = sc.Scenario(receiver=scenarios.RECEIVER, plane=plane, agents=(agent,),
                            ambient=scenarios.AMBIENT, noise=sc.Noise(snr_db=snr))
            run = scenarios.RunSettings(agents=({"id": 1, "band": 1},), hop_ms=10.0)
            acc = None
            for k in range(trials):
                pre = scenarios.Preset("table6", "", s, 0.1, run)
                m = measure(bench, pre, out / f"table6_{int(Z)}_{snr}_{k}",
                            4000 + 31 * k + snr + int(Z), 0.1875 * Z)
                acc = m if acc is None else dict(acc, rows=acc["rows"] + m["rows"])
            rows.append(dict(height_mm=Z, point=[X, Y, Z], snr_db=snr, **per_window(acc),
                             planes=acc["planes"]))
    return rows


def table9(bench, out, trials=2, snrs=TABLE9_SNR):
    rows = []
    plane = Plane.tilted(1000.0)
    for snr in snrs:
        agent = sc.Agent(emission=sc.gold(9, 7), trajectory=sc.Static((150.0, -100.0)),
                         power_lsb=1500.0, clock_ppm=-30.0)
        s = sc.Scenario(receiver=scenarios.RECEIVER, plane=plane, agents=(agent,),
                        ambient=scenarios.AMBIENT, noise=sc.Noise(snr_db=snr))
        run = scenarios.RunSettings(gold_n=9, agents=({"id": 1, "gold_slot": 0,
                                                       "gold_code": 7},))
        acc = None
        for k in range(trials):
            pre = scenarios.Preset("table9", "", s, 0.103, run)
            m = measure(bench, pre, out / f"table9_{snr}_{k}", 5000 + 37 * k + snr, 187.5)
            acc = m if acc is None else dict(acc, rows=acc["rows"] + m["rows"])
        rows.append(dict(snr_db=snr, **per_window(acc)))
    return rows


def static_case(bench, name, preset, out, seed, half_mm):
    m = measure(bench, preset, out / name, seed, half_mm)
    st, means = per_point(m, preset.extra["dwell_s"])
    res = dict(name=name, **st, planes=m["planes"])
    if preset.kind == "circle":
        res["circle"] = {}
        for col in COLUMNS:
            # in the template's frame the plane of motion is z = 0
            _, r, resid = evaluate.fit_circle_in_plane(means[col], (0.0, 0.0, 1.0, 0.0))
            res["circle"][col] = dict(radius_mm=r, rmse_mm=float(np.sqrt(np.mean(resid ** 2))),
                                      max_mm=float(np.abs(resid).max()))
    return res


def workbench_table3(bench, seed=14):
    """Seed Table 3 with this device: the AoA increment errors per column (9, 2, 100) [deg]."""
    return bcalib.seed_table3(bench.dev, np.random.default_rng(seed + 2000), bench.lenses)


def run(exe, out, trials=2, quick=False, device=None):
    """Every experiment (quick: a short circle, one Table 6 and one Table 9 row); returns the
    JSON-able result dict and the Table 3 errors. device: the receiver under test
    (workbench.Device; default: draw_device(DEVICE_SEED))."""
    out = Path(out)
    bench = Bench(exe, out / "calib", device=device)
    res = dict(device={k: float(v) for k, v in vars(bench.dev.lens).items() if v is not None},
               sheet_error_um=float(bench.dev.sheet.error_um) if bench.dev.sheet else 0.0,
               intrinsics_rms_um=float(bench.fit["rms_um"]),
               intrinsics={c: bench.intrinsics[c]["lens"] for c in COLUMNS},
               floor_template_sigma_mm=FLOOR_TEMPLATE_SIGMA_MM,
               plate_template_sigma_mm=workbench.TEMPLATE_SIGMA_MM, plate_side_mm=PLATE_SIDE_MM)
    if quick:
        res["circle"] = static_case(bench, "circle", scenarios.circle(n_points=8), out, 6001,
                                    450.0)
        res["table6"] = table6(bench, out, trials=1, snrs=(30,), points=TABLE6_POINTS[:1])
        res["table9"] = table9(bench, out, trials=1, snrs=(20,))
    else:
        res["circle"] = static_case(bench, "circle", scenarios.circle(), out, 6001, 450.0)
        res["grid_tone"] = static_case(bench, "grid_tone", scenarios.grid_tone(), out, 6002,
                                       187.5)
        res["grid_gold"] = static_case(bench, "grid_gold", scenarios.grid_gold(), out, 6003,
                                       187.5)
        res["table6"] = table6(bench, out, trials=trials)
        res["table9"] = table9(bench, out, trials=trials)
    res["z_sensitivity"] = bcalib.z_sensitivity()
    err3 = workbench_table3(bench)
    res["table3"] = {c: {k: float(v) for k, v in bcalib.stats(err3[c]).items()} for c in COLUMNS}
    return res, err3


def rows_for_ratio(res):
    """(label, seed value, psdrx value, CRLB) of every row of the two-column tables, the
    statistic each row compares (avg error) [mm or deg]."""
    out = []
    for name in ("circle", "grid_tone", "grid_gold"):
        if name in res:
            r = res[name]
            out.append((f"{name} avg per point", r["seed_calibrated"]["avg"],
                        r["psdrx_calibrated"]["avg"], r["crlb_mm"]))
    for r in res.get("table6", []):
        out.append((f"Table 6 {r['height_mm'] / 1000:g} m {r['snr_db']} dB avg",
                    r["seed_calibrated"]["avg"], r["psdrx_calibrated"]["avg"], r["crlb_mm"]))
    for r in res.get("table9", []):
        if r["seed_calibrated"] and r["psdrx_calibrated"]:
            out.append((f"Table 9 {r['snr_db']} dB avg", r["seed_calibrated"]["avg"],
                        r["psdrx_calibrated"]["avg"], r["crlb_mm"]))
    t3 = res["table3"]
    out.append(("Table 3 AoA avg [deg]", t3["seed_calibrated"]["avg"],
                t3["psdrx_calibrated"]["avg"], None))
    return out


# the seed's figures beside each row (seed 002: section 5.2, Tables 3, 6, 8, 9)
SEED_CIRCLE = (496.644, 2.209, 3.427)
SEED_TABLE8 = {"grid_tone": (1.30, 2.28, 0.49), "grid_gold": (1.37, 2.66, 0.61)}  # avg max std
SEED_TABLE6 = {(4000, 20): (61.13, 20.31, 10.66), (4000, 30): (21.14, 6.57, 3.47),
               (4000, 40): (8.98, 2.60, 1.36), (4500, 20): (72.48, 23.08, 12.02),
               (4500, 30): (22.53, 7.23, 3.73), (4500, 40): (9.17, 2.63, 1.23),
               (5000, 20): (76.42, 25.39, 13.33), (5000, 30): (24.61, 8.20, 4.29),
               (5000, 40): (9.34, 2.60, 1.39)}                                  # max avg std
SEED_TABLE9 = {-20: (24.763, 8.250, 3.436), -10: (8.336, 2.471, 1.526), 0: (4.921, 1.863, 0.971),
               10: (3.380, 1.789, 0.768), 20: (3.098, 1.425, 0.711), 30: (2.854, 1.398, 0.679)}
CAL_LIMITED = 5.0   # a row is calibration-limited when the seed column's avg > 5 x its CRLB


def _f(x, nd=3):
    return "–" if x is None else f"{x:.{nd}f}"


def _mas(st, nd=3):
    return "–" if not st else f"{_f(st['max'], nd)} / {_f(st['avg'], nd)} / {_f(st['std'], nd)}"


def verdict(res):
    """Rows of rows_for_ratio with their ratio and whether they are calibration-limited, and
    whether psdrx's column is at least 5x better on every calibration-limited row."""
    out = []
    for label, a, b, c in rows_for_ratio(res):
        limited = c is None or a > CAL_LIMITED * c
        out.append(dict(row=label, seed=a, psdrx=b, crlb=c, ratio=a / b if b else None,
                        calibration_limited=bool(limited)))
    ok = all(r["ratio"] is not None and r["ratio"] >= 5.0 for r in out if r["calibration_limited"])
    return out, ok


def section(res, cdf_png):
    """The report's section (markdown lines)."""
    d = res["device"]
    L = ["## Bench errors: as the seed calibrated / psdrx calibrated", "",
         "The same experiments with the error sources of a real bench on (`psdrx.workbench`, "
         "docs/model.md \"Bench error sources\"; nothing tuned to match the seed): one receiver "
         f"of the seed's tolerance class, its true lens f = {d['f_mm']:.3f} mm, principal point "
         f"({d['cx_mm']:+.3f}, {d['cy_mm']:+.3f}) mm, k1 = {d['k1']:+.4f}, k2 = {d['k2']:+.4f}, "
         f"p1 = {d['p1']:+.1e}, p2 = {d['p2']:+.1e}; an S5991-01 resistive sheet with "
         f"{res['sheet_error_um']:.0f} um of position error in the central 80 %; the defocus blur "
         "of the spot. Each experiment is measured once (scenario simulator -> the bit-exact "
         "models of the tone and Gold paths, equal to the RTL word for word -> raw amplitudes) "
         "and the same amplitudes are solved by `psdrx solve` twice: **as the seed calibrated** "
         "(nominal 16 mm lens, centre at the PSD centre, no distortion, no nonlinearity "
         "correction, electrical calibration only) and **psdrx calibrated** (`psdrx "
         "calibrate-intrinsics` with the sheet correction on 8 views of a 7 x 7 LED template, "
         "drawn independently of the test data; reprojection RMS "
         f"{res['intrinsics_rms_um']:.2f} um). In both columns the plane comes from `psdrx "
         "calibrate-plane` on an 8-LED template of the seed's layout (Table 1) measured by the "
         "same receiver with that column's intrinsics, its LEDs off their nominal positions by "
         f"N(0, {res['plate_template_sigma_mm']:g} mm) up to {res['plate_side_mm']:.0f} mm of side "
         f"(a plate) and N(0, {res['floor_template_sigma_mm']:g} mm) beyond (laid out on the "
         "floor). Errors are in the template's frame, the floor coordinates a user reads. CRLB: "
         "the bound of the noise alone for the true amplitudes.", ""]
    t3 = res["table3"]
    L += ["**Seed Table 3, the AoA workbench** (9 emitter positions at 1 m, the receiver turned "
          "by 5 and 10 deg on a stage reporting to 0.025 deg, 100 measurements each; the "
          "error of the measured increment):", "",
          "| AoA increment error [deg] | as the seed calibrated | psdrx calibrated | seed Table 3 |",
          "|---|---|---|---|",
          f"| max / avg / std | {_mas(t3['seed_calibrated'], 4)} | "
          f"{_mas(t3['psdrx_calibrated'], 4)} | 0.127 / 0.0095–0.107 / ≤ 0.007 |", "",
          f"![seed Figure 10: CDF of the Table 3 errors]({cdf_png})", ""]
    L += ["**Circle r = 500 mm at 2.5 m** (tilted plane, 24 static points, 30 dB; radius fit "
          "through the per-point mean positions):", "",
          "| | as the seed calibrated | psdrx calibrated | seed (5.2) |", "|---|---|---|---|"]
    c = res["circle"]
    cs, cp = c["circle"]["seed_calibrated"], c["circle"]["psdrx_calibrated"]
    L.append(f"| fitted radius [mm] | {cs['radius_mm']:.3f} | {cp['radius_mm']:.3f} | "
             f"{SEED_CIRCLE[0]} |")
    L.append(f"| RMSE / max of the radial residuals [mm] | {cs['rmse_mm']:.3f} / "
             f"{cs['max_mm']:.3f} | {cp['rmse_mm']:.3f} / {cp['max_mm']:.3f} | "
             f"{SEED_CIRCLE[1]} / {SEED_CIRCLE[2]} |")
    L.append(f"| per-point 3-D error max / avg / std [mm] (CRLB {_f(c['crlb_mm'])}) | "
             f"{_mas(c['seed_calibrated'])} | {_mas(c['psdrx_calibrated'])} | |")
    L += ["", "**Seed Table 8, the 81-point 200 x 200 mm grid at 1 m** (40 dB, per point: the "
          "error of its mean position):", "",
          "| | CRLB [mm] | as the seed calibrated max / avg / std [mm] | psdrx calibrated | "
          "seed Table 8 |", "|---|---|---|---|---|"]
    for g, lab in (("grid_tone", "50 kHz tone"), ("grid_gold", "511-chip Gold code")):
        if g in res:
            r, sd = res[g], SEED_TABLE8[g]
            L.append(f"| {lab} | {_f(r['crlb_mm'], 4)} | {_mas(r['seed_calibrated'])} | "
                     f"{_mas(r['psdrx_calibrated'])} | {sd[1]} / {sd[0]} / {sd[2]} |")
    L += ["", "**Seed Table 6, the periphery** (a static 50 kHz agent imaged at (4.0, 4.0) mm "
          "through the nominal lens, plane square to the axis, independent 10 ms windows; the "
          "seed's (4.5, 4.5) mm is the corner of the active area, off the sensor for a lens "
          "longer than 16 mm):", "",
          "| height | SNR [dB] | windows | CRLB [mm] | as the seed calibrated max / avg / std [mm] "
          "| psdrx calibrated | seed Table 6 |", "|---|---|---|---|---|---|---|"]
    for r in res.get("table6", []):
        sd = SEED_TABLE6.get((int(r["height_mm"]), r["snr_db"]))
        L.append(f"| {r['height_mm'] / 1000:g} m | {r['snr_db']} | {r['windows']} | "
                 f"{_f(r['crlb_mm'])} | {_mas(r['seed_calibrated'], 2)} | "
                 f"{_mas(r['psdrx_calibrated'], 2)} | "
                 f"{'–' if not sd else f'{sd[0]} / {sd[1]} / {sd[2]}'} |")
    L += ["", "**Seed Table 9, a 511-chip Gold code at 1 m** (a static agent, independent "
          "periods):", "",
          "| SNR [dB] | periods | CRLB [mm] | as the seed calibrated max / avg / std [mm] | "
          "psdrx calibrated | seed Table 9 |", "|---|---|---|---|---|---|"]
    for r in res.get("table9", []):
        sd = SEED_TABLE9.get(r["snr_db"])
        L.append(f"| {r['snr_db']} | {r['windows']} | {_f(r['crlb_mm'])} | "
                 f"{_mas(r['seed_calibrated'])} | {_mas(r['psdrx_calibrated'])} | "
                 f"{'–' if not sd else f'{sd[0]} / {sd[1]} / {sd[2]}'} |")
    rows, ok = verdict(res)
    lim = [r for r in rows if r["calibration_limited"]]
    noise = [r for r in rows if not r["calibration_limited"]]
    worst = min(lim, key=lambda r: r["ratio"]) if lim else None
    zs = res["z_sensitivity"]
    th = zs["theta_deg"]
    L += ["", "**Seed section 4, sensitivity of Z** (Figures 4–6, from the application's own "
          "equations, `psdrx.sensitivity`): the receiver 4 m above the plane, the template of "
          "Table 1, the planes of Table 2, rays at theta_y:", "",
          "| plane | quantity | " + " | ".join(f"{t:+.0f}°" for t in th) + " |",
          "|---|---|" + "---|" * len(th)]
    for name in ("coplanar", "inclined"):
        z = zs[name]
        L.append(f"| {name} | dZ/dD | " + " | ".join(f"{v:.3f}" for v in z["dZ_dD"]) + " |")
        L.append(f"| {name} | max \\|dZ\\| of 100 calibrations, 1 cm template error [mm] | "
                 + " | ".join(f"{v:.1f}" for v in z["z_err_template_1cm_mm"]) + " |")
        for i, ax in ((1, "Y"), (2, "Z")):
            L.append(f"| {name} | \\|d{ax}\\| of a 0.1° AoA error [mm] | " + " | ".join(
                f"{v:.2f}" for v in z["xyz_err_aoa_0p1deg_mm"][i]) + " |")
    L += ["",
          f"**psdrx calibrated against as the seed calibrated** (avg error): on the "
          f"{len(lim)} calibration-limited rows (the seed column's error more than "
          f"{CAL_LIMITED:g}x its CRLB) psdrx is {min(r['ratio'] for r in lim):.1f}x to "
          f"{max(r['ratio'] for r in lim):.1f}x better"
          + (f" (least: {worst['row']})" if worst else "") + "; "
          + ("at least 5x on every one of them. " if ok else "**not** 5x on all of them. ")
          + (f"On the {len(noise)} noise-limited rows (" + ", ".join(r["row"] for r in noise)
             + ") both columns sit at the noise: no calibration can go below the CRLB there, "
             "and psdrx's column is within "
             + f"{max(r['psdrx'] / r['crlb'] for r in noise):.1f}x of it." if noise else ""), "",
          "Where the seed column lands: the circle, Table 8 and Table 9 in the seed's "
          "millimetres, Table 3 at tenths of a degree (the seed: hundredths to a tenth), Table 6 "
          "at tens of millimetres at the periphery. The nominal lens is wrong by the device's focal length error, but the "
          "plane calibrated through the same wrong lens takes up most of it (a focal length "
          "error scales the template's image and the plane's distance alike); what remains is "
          "the distortion, the principal point and the sheet's nonlinearity, which grow towards "
          "the edge of the sensor (Table 6) and which no plane calibration removes. psdrx's "
          "column is limited by the plane's template (its LED placement) and, at low SNR, by "
          "the noise.", ""]
    return L
