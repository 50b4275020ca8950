"""Golden vectors for the C application, computed by the numpy reference (sim/psdrx).

Usage: python -m psdrx.golden OUTDIR [--records N] [--seed S]

Writes into OUTDIR (never committed; `make test-sw` puts it under build/sw/golden):
  solve.json       {"cases": [{"name", "config": CONFIG.json object, "records": [
                     {"v": [4], "status": NAME, and for "ok": "x","y","z" [mm],
                      (gold_motion: also "t", "agent", "dt" [s] or "upstream": not_detected)
                      "theta_x","theta_y" [rad], "impact": [2] undistorted [mm],
                      "meas": [2] measured [mm]}]}]}
  solve_<name>.jsonl / solve_<name>.cfg.json / solve_<name>.expected.jsonl
                   the same records as CLI input, config and expected output lines
  plane.json       {"cases": [{"name", "lens": {...}, "template": [[Xt,Yt]...],
                     "impact": [[x,y]...], "plane": [4], "R": [[3]x3], "t": [3],
                     "H": [[3]x3], "rms_residual_mm", "rms_reproj_mm"}]}
  electrical.json  {"cases": [{"dark": [[4]...], "flat": [[4]...], "gain": [4], "offset": [4],
                     "noise_var": [4]}]}
  intrinsics.json  {"cases": [{"name", "input": calibrate-intrinsics VIEWS object,
                     "names": [..], "values": [..], "std": [..], "rms_um", "view_rms_um"}]}
                   (psdrx.calib.calibrate_intrinsics on synthetic views of psdrx.workbench devices)

Conventions (docs/architecture.md): channel order [X1, X2, Y1, Y2]; mm; rad.
Electrical calibration: V = gain (V_raw - offset) in the model (psdrx.calib.electrical) and in
the app's config alike: the gains are written as the model uses them.
"""

import argparse
import json
import os
import sys

import numpy as np

from . import calib, geometry, psd
from .geometry import Lens, Plane


def status_of(v, cfg_m, lens, plane):
    """Run the model stage by stage on one record; return (status, dict of outputs)."""
    try:
        vc = calib.electrical(v, cfg_m["gain"], cfg_m["offset"])
    except ValueError:
        return "non_finite", None
    try:
        if cfg_m.get("estimator") == "ml":
            # the application's channel noise: |gain| (no noise floor in these configs)
            x, y = psd.impact_ml(vc, np.abs(cfg_m["gain"]), cfg_m["lx"], cfg_m["ly"])
        else:
            x, y = psd.impact_point(vc, cfg_m["lx"], cfg_m["ly"])
    except ValueError as e:
        return ("sum_not_positive" if "sum" in str(e) else "non_finite"), None
    x, y = float(x), float(y)
    if not bool(psd.on_area(x, y, cfg_m["lx"], cfg_m["ly"])):
        return "off_sensor", None
    xc, yc = x, y
    if cfg_m.get("nonlin") is not None:
        xc, yc = (float(a) for a in calib.psd_correct(x, y, cfg_m["nonlin"], cfg_m["lx"],
                                                       cfg_m["ly"]))
    try:
        xu, yu = geometry.undistort(xc, yc, lens)
    except ValueError:
        return "not_undistortable", None
    tx, ty = geometry.aoa(xu, yu, lens)
    try:
        P = geometry.intersect_plane(tx, ty, plane)
    except ValueError as e:
        return ("ray_misses_plane" if "parallel" in str(e) else "plane_behind_receiver"), None
    return "ok", dict(x=float(P[0]), y=float(P[1]), z=float(P[2]), theta_x=float(tx),
                      theta_y=float(ty), impact=[float(xu), float(yu)], meas=[x, y])


def solve_cases(rng, n):
    cases = []
    specs = [
        ("axis", Lens(16.0, 0.0, 0.0, 0.0, 0.0), Plane(0, 0, 1, -2500.0), [1, 1, 1, 1],
         [0, 0, 0, 0]),
        ("distorted_tilted", Lens(16.0, 0.12, -0.08, -0.04, 0.006),
         Plane.tilted(2500.0, 12.0, -7.0), [1.02, 0.97, 1.01, 0.99], [3.0, -2.0, 1.5, 0.5]),
        ("pincushion_oblique", Lens(15.8, -0.2, 0.15, 0.09, -0.01),
         Plane.tilted(4000.0, -25.0, 30.0), [0.9, 1.1, 1.05, 0.95], [0, 0, 0, 0]),
        ("strong_barrel", Lens(16.0, 0.0, 0.0, -2.0, 0.0), Plane.tilted(1000.0, 40.0, 0.0),
         [1, 1, 1, 1], [0, 0, 0, 0]),
        ("grazing_plane", Lens(16.0, 0.0, 0.0, 0.0, 0.0), Plane.tilted(1000.0, 82.0, 0.0),
         [1, 1, 1, 1], [0, 0, 0, 0]),
        # calibrate-intrinsics output: tangential terms, fy != fx, PSD nonlinearity correction
        ("intrinsics_nonlin", Lens(16.3, -0.21, 0.13, 0.08, -0.3, 2e-3, -1.5e-3, 16.42),
         Plane.tilted(2500.0, 10.0, 5.0), [1.01, 0.98, 1.0, 1.01], [0, 0, 0, 0]),
        # solve.estimator "ml" on noisy amplitudes (ML and eq 1-2 differ there)
        ("ml_noisy", Lens(16.1, 0.05, -0.07, -0.03, 0.004), Plane.tilted(3000.0, 6.0, -9.0),
         [1.04, 0.96, 1.02, 0.98], [0, 0, 0, 0]),
    ]
    noisy = {"ml_noisy": 4.0}           # amplitude noise [units of v] added to the model
    nonlins = {"intrinsics_nonlin": [0.04, -0.03, 0.01, 0.02, -0.25, 0.01, 0.005, 0.003,
                                     -0.02, 0.015, -0.24]}
    for name, lens, plane, gain_m, offset in specs:
        cfg_m = dict(gain=np.array(gain_m, float), offset=np.array(offset, float), lx=9.0, ly=9.0,
                     nonlin=nonlins.get(name), estimator="ml" if name in noisy else "eq12")
        # spots over (and a little beyond) the sensor, amplitudes from the corner model
        xy = rng.uniform(-4.8, 4.8, size=(n, 2))
        recs = []
        for i in range(n):
            x, y = xy[i]
            if abs(x) <= 4.5 and abs(y) <= 4.5:
                frac = psd.electrode_split(x, y)
            else:  # off the area: extrapolate the bilinear model (negative electrode)
                u, w = 2 * x / 9.0, 2 * y / 9.0
                frac = np.array([(1 - u) * (1 - w), (1 + u) * (1 + w), (1 + u) * (1 - w),
                                 (1 - u) * (1 + w)]) / 4
            amp = rng.uniform(0.5, 2000.0)
            vtrue = frac * amp
            if name in noisy:
                vtrue = vtrue + rng.normal(0, noisy[name], 4)
            vraw = vtrue / cfg_m["gain"] + cfg_m["offset"]
            if i % 97 == 5:
                vraw = np.array(offset, float) - rng.uniform(0, 1, 4)  # no signal
            st, out = status_of(vraw, cfg_m, lens, plane)
            rec = dict(v=[float(a) for a in vraw], status=st)
            if out:
                rec.update(out)
            recs.append(rec)
        config = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
                  "lens": {"f_mm": lens.f_mm, "cx_mm": lens.cx_mm, "cy_mm": lens.cy_mm,
                           "k1": lens.k1, "k2": lens.k2},
                  "plane": list(plane.as_tuple()),
                  "electrical": {"gain": [float(g) for g in gain_m],
                                 "offset": [float(o) for o in offset]}}
        if not lens.radial_only:
            config["lens"].update(p1=lens.p1, p2=lens.p2, fy_mm=lens.fy)
        if cfg_m["nonlin"] is not None:
            config["psd"]["nonlin"] = list(cfg_m["nonlin"])
        if cfg_m["estimator"] != "eq12":
            config["solve"] = {"estimator": cfg_m["estimator"]}
        cases.append(dict(name=name, config=config, records=recs))
    return cases


def gold_motion_case(rng, n):
    """Consecutive Gold periods of two moving agents with the centroid offsets "dt" of psdrx
    run's raw lines, undetected periods and a gap between: the expected positions carry the
    application's motion correction (psdrx.calib.GoldMotion)."""
    lens, plane = Lens(16.0, 0.04, -0.03, -0.01, 0.0), Plane.tilted(4000.0, 3.0, -2.0)
    gain = np.array([1.01, 0.99, 1.0, 1.0])
    cfg_m = dict(gain=gain, offset=np.zeros(4), lx=9.0, ly=9.0, nonlin=None, estimator="eq12")
    period = 1023 * 2 * 100 / 10e6
    motion = calib.GoldMotion()
    recs = []
    for i in range(n):
        agent = 1 + i % 2
        k = i // 2 + (40 if i // 2 >= n // 4 else 0)          # a gap of 40 periods
        t = (k + 1) * period
        ph = 2 * np.pi * (k * period) / 0.8 + agent
        x, y = 3.5 * np.cos(ph), 3.5 * np.sin(ph)
        vraw = psd.electrode_split(x, y) * rng.uniform(800.0, 1200.0) / gain
        dt = float(rng.uniform(-2e-4, 2e-4))
        rec = dict(t=t, agent=agent, v=[float(a) for a in vraw], dt=dt)
        if i % 29 == 7:
            rec = dict(t=t, agent=agent, upstream="not_detected", status="not_detected")
            motion.correct(agent, t, period, 0.0, False, None)
        else:
            st, out = status_of(vraw, cfg_m, lens, plane)
            rec["status"] = st
            if out:
                out, _ = motion.correct(agent, t, period, dt, st == "ok", out)
                rec.update(out)
            else:
                motion.correct(agent, t, period, dt, False, None)
        recs.append(rec)
    config = {"psd": {"lx_mm": 9.0, "ly_mm": 9.0},
              "lens": {"f_mm": lens.f_mm, "cx_mm": lens.cx_mm, "cy_mm": lens.cy_mm,
                       "k1": lens.k1, "k2": lens.k2},
              "plane": list(plane.as_tuple()),
              "electrical": {"gain": [float(g) for g in gain], "offset": [0.0] * 4},
              "run": {"gold_n": 10, "agents": [{"id": 1, "gold_slot": 0, "gold_code": 3},
                                               {"id": 2, "gold_slot": 1, "gold_code": 5}]}}
    return dict(name="gold_motion", config=config, records=recs)


def grid_cases(rng, n=300):
    """The Gold grid tracking loop (psdrx.calib.GridTracker = psdrx_grid_update): sequences of
    periods (seq, samples dropped before it, PEAK_LAG, TRACK_EVEN, TRACK_ODD, detect) of a
    code drifting across the grid at several clock offsets, with noise, undetected periods and
    skipped sequence numbers, and the target of each update (-1: none)."""
    cases = []
    N, sph = 1023, 100
    L = 2 * N * sph
    for drift, sigma in ((8.2, 0.01), (-23.0, 0.05), (0.0, 0.002), (61.0, 0.1)):
        tr = calib.GridTracker(sph)
        phase, slipped, seq, steps = float(rng.uniform(0, L)), 0, 0, []
        for i in range(n):
            seq += 1 + (i % 53 == 17)
            phase += drift
            rel = (phase - slipped) % L / sph          # the code phase on the grid [half chips]
            lag = int(round(rel)) % (2 * N)
            e = rel - round(rel) + rng.normal(0, sigma)
            a = 1e6 * float(rng.uniform(0.5, 2.0))
            early, late = int(a * (1.0 - e) ** 2), int(a * (1.0 + e) ** 2)
            # the words by the parity of the neighbours' chip lags (PEAK_LAG -+ 1)
            le = ((lag - 1) % (2 * N)) >> 1
            even, odd = (late, early) if le & 1 else (early, late)
            if i % 97 == 50:
                lag = 0                              # neighbours of one parity: no update
            det = i % 41 != 40
            t = tr.update(seq, slipped, lag, N, even, odd, det)
            steps.append([seq, slipped, lag, even, odd, int(det), -1 if t is None else t])
            if t is not None and i % 7 != 3:
                slipped += (t - slipped) % sph
        cases.append(dict(sph=sph, n_chips=N, steps=steps))
    return cases


def plane_cases(rng):
    cases = []
    specs = [
        ("seed_like", Lens(16.0, 0.0, 0.0, 0.0, 0.0), 2500.0, 8.0, -5.0, 0.0, 5),
        ("distorted_9pts", Lens(16.0, 0.1, -0.05, -0.03, 0.004), 2000.0, -15.0, 10.0, 0.0, 9),
        ("noisy_12pts", Lens(16.0, 0.0, 0.0, 0.02, 0.0), 3000.0, 20.0, 20.0, 2e-4, 12),
    ]
    for name, lens, dist, tx_deg, ty_deg, noise, npts in specs:
        plane = Plane.tilted(dist, tx_deg, ty_deg)
        span = 0.18 * dist
        if npts == 5:
            T = np.array([[0, 0], [span, 0], [0, span], [-span, 0], [0, -span]], float)
        else:
            T = rng.uniform(-span, span, size=(npts, 2))
        # a template frame on the plane: origin on the axis, axes = plane basis
        P = plane.to_frame(T)
        x, y = geometry.project(P, lens)
        imp = np.c_[x, y] + rng.normal(0, noise, size=(npts, 2))
        res = calib.calibrate_plane(T, imp, lens)
        cases.append(dict(
            name=name,
            lens={"f_mm": lens.f_mm, "cx_mm": lens.cx_mm, "cy_mm": lens.cy_mm, "k1": lens.k1,
                  "k2": lens.k2},
            template=T.tolist(), impact=imp.tolist(), plane=list(res["plane"]),
            R=np.asarray(res["R"]).tolist(), t=np.asarray(res["t"]).tolist(),
            H=np.asarray(res["H"]).tolist(), rms_residual_mm=res["rms_residual_mm"],
            rms_reproj_mm=res["rms_reproj_mm"], sigma_centre_mm=res["sigma_centre_mm"],
            sigma_edge_mm=res["sigma_edge_mm"]))
    return cases


def electrical_cases(rng):
    cases = []
    for k in range(3):
        n = 64 + 32 * k
        off = rng.uniform(-30, 30, 4)
        g = rng.uniform(0.9, 1.1, 4)
        dark = off + rng.normal(0, 2.0, (n, 4))
        tt = np.arange(n) / 10.0
        flat = off + g * 300 * np.sin(2 * np.pi * 0.137 * tt)[:, None] + rng.normal(0, 2.0,
                                                                                   (n, 4))
        dark = np.round(dark)
        flat = np.round(flat)
        r = calib.electrical_from_captures(dark, flat)
        cases.append(dict(dark=dark.tolist(), flat=flat.tolist(),
                          gain=np.asarray(r["gain"]).tolist(),
                          offset=np.asarray(r["offset"]).tolist(),
                          noise_var=np.asarray(r["noise_var"]).tolist()))
    return cases


def intrinsics_cases(rng):
    """calibrate-intrinsics inputs and the reference's fit: a device without and one with the
    PSD nonlinearity (psdrx.workbench), template placement error and spot noise on."""
    from . import workbench
    cases = []
    specs = [("pinhole_distortion", False, False, workbench.grid_template(6, 6, 80.0), 5),
             ("sheet_nonlin", True, True, workbench.grid_template(7, 7, 70.0), 6)]
    for name, sheet, nonlin, T, nv in specs:
        dev = workbench.draw_device(int(rng.integers(1 << 30)), sheet=sheet, blur=sheet)
        V = workbench.calibration_views(dev, T, rng, poses=workbench.CAL_POSES[:nv])
        r = calib.calibrate_intrinsics(T, V, nonlin=nonlin)
        cases.append(dict(name=name,
                          input={"template": T.tolist(),
                                 "views": [{"impact": v.tolist()} for v in V],
                                 "nonlin": nonlin},
                          names=r["names"], values=r["values"].tolist(), std=r["std"].tolist(),
                          rms_um=r["rms_um"], view_rms_um=r["view_rms_um"].tolist()))
    return cases


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m psdrx.golden",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("outdir")
    ap.add_argument("--records", type=int, default=400)
    ap.add_argument("--seed", type=int, default=20260612)
    a = ap.parse_args(argv)
    os.makedirs(a.outdir, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    sc = solve_cases(rng, a.records) + [gold_motion_case(rng, a.records)]
    with open(os.path.join(a.outdir, "solve.json"), "w") as f:
        json.dump({"cases": sc}, f)
    for c in sc:
        base = os.path.join(a.outdir, f"solve_{c['name']}")
        with open(base + ".cfg.json", "w") as f:
            json.dump(c["config"], f, indent=1)
        with open(base + ".jsonl", "w") as fi, open(base + ".expected.jsonl", "w") as fe:
            for i, r in enumerate(c["records"]):
                t, agent = r.get("t", i * 0.01), r.get("agent", 1 + i % 3)
                line = {"t": t, "agent": agent}
                if "upstream" in r:
                    line["status"] = r["upstream"]
                else:
                    line["v"] = r["v"]
                if "dt" in r:
                    line["dt"] = r["dt"]
                fi.write(json.dumps(line) + "\n")
                e = {"t": t, "agent": agent, "status": r["status"]}
                if r["status"] == "ok":
                    e.update({k: r[k] for k in ("x", "y", "z", "theta_x", "theta_y", "impact")})
                fe.write(json.dumps(e) + "\n")
    with open(os.path.join(a.outdir, "plane.json"), "w") as f:
        json.dump({"cases": plane_cases(rng)}, f)
    with open(os.path.join(a.outdir, "electrical.json"), "w") as f:
        json.dump({"cases": electrical_cases(rng)}, f)
    with open(os.path.join(a.outdir, "intrinsics.json"), "w") as f:
        json.dump({"cases": intrinsics_cases(rng)}, f)
    with open(os.path.join(a.outdir, "grid.json"), "w") as f:
        json.dump({"cases": grid_cases(rng)}, f)
    counts = {}
    for c in sc:
        for r in c["records"]:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
    print(f"psdrx.golden: {sum(counts.values())} solve records {counts} -> {a.outdir}",
          file=sys.stderr)


if __name__ == "__main__":
    main()
