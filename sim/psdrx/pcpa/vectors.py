"""Golden vectors for the C PCPA code (sw_arm/tests/test_pcpa.c), from the numpy reference.

    python -m psdrx.pcpa.vectors OUTDIR [--seed S]

Writes OUTDIR/pcpa.json:
  {"fd": [{"psi", "status", "bearing_deg", "s1_re", "s1_im", "quality"}],
   "ls": {"R": [[M] x N], "cases": [{"psi", "status", "bearing_deg", "m0", "lambda", "residual"}]},
   "calib": [{"name", "n", "m", "max_gap_deg", "bearings", "vectors", "status", "R"}],
   "locate": [{"bx", "by", "bearings", "status", "x", "y", "heading_deg", "rms_deg"}],
   "ransac": [{... as locate, "inlier_deg", "inliers"}],
   "cli": {"config": file name, "bearing_in", "bearing_expected", "locate_in", "locate_expected",
           "calib_in", "calib_expected"}}
and the CLI files it names (PCPA config, JSON-lines inputs, expected outputs as JSON arrays).
Bearings in degrees, positions in metres; statuses are the names of psdrx_pcpa_status_name.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from . import array, bench, estimators as E, locate as L, scene


def _f(x):
    x = float(x)
    return x if np.isfinite(x) else None


def _calib_status(exc):
    s = str(exc)
    if "gap" in s:
        return "calibration_gap"
    if "distinct" in s:
        return "too_few"
    if "positive" in s:
        return "no_signal"
    return "bad_input"


def _loc_entry(bxy, beta, res, extra=None):
    ok = res["status"] in ("ok",)
    e = {"bx": list(map(float, bxy[:, 0])), "by": list(map(float, bxy[:, 1])),
         "bearings": list(map(float, beta)), "status": res["status"],
         "x": _f(res["x"]) if ok else None, "y": _f(res["y"]) if ok else None,
         "heading_deg": _f(res["heading_deg"]) if ok else None,
         "rms_deg": _f(res["rms_deg"]) if ok else None}
    if extra:
        e.update(extra)
    return e


def generate(outdir: Path, seed: int = 11) -> dict:
    rng = np.random.default_rng(seed)
    outdir.mkdir(parents=True, exist_ok=True)
    arr = array.make_array(16, seed=1)
    # ---- calibration from a simulated rotation capture, 5 deg steps, M = 72 (small file)
    cap_b, cap_v = [], []
    for th in np.arange(0.0, 360.0, 2.5):
        a = scene.amplitudes(arr, scene.Pose(0, 0, heading_deg=th), [scene.Beacon(2.0, 0.0)])[0]
        for _ in range(2):
            cap_b.append(float(-th))
            cap_v.append(a + 1e-3 * rng.standard_normal(16))
    cap_v = np.array(cap_v)
    r = E.build_calibration(cap_b, cap_v, 72)
    cal = E.LsCalibration(r)
    # ---- measurements: noisy, reflections, edge cases
    psis = []
    for _ in range(60):
        h = rng.uniform(-180, 180)
        surf = [bench.panel_behind(rng.uniform(0.4, 1.5), rng.uniform(0, 0.6))] if rng.random() < 0.5 else []
        a = scene.amplitudes(arr, scene.Pose(0, 0, heading_deg=h), [scene.Beacon(2.0, 0.3)], surf)[0]
        psis.append(a * rng.uniform(0.1, 10) + 0.01 * a.max() * rng.standard_normal(16))
    psis += [np.abs(rng.standard_normal(16)) for _ in range(10)]
    psis += [np.zeros(16), np.ones(16), -np.abs(rng.standard_normal(16)), np.eye(16)[5] * 3.0]
    # the same shape at extreme scales (subnormal values, near overflow): the estimators work
    # on Psi scaled by a power of two to unit scale
    psis += [np.ldexp(psis[0], k) for k in (-1060, -1000, 600, 1000)] + [np.eye(16)[15] * 5e-324]
    fd, fd_cal, ls = [], [], []
    for p in psis:
        for dst, f in ((fd, E.bearing_fd(p)), (fd_cal, E.bearing_fd(p, cal))):
            dst.append({"psi": list(map(float, p)), "status": f["status"],
                        "bearing_deg": _f(f["bearing_deg"]), "s1_re": _f(f.get("s1_re", np.nan)),
                        "s1_im": _f(f.get("s1_im", np.nan)),
                        "quality": _f(f.get("quality", np.nan))})
        g = E.bearing_ls(p, cal)
        ls.append({"psi": list(map(float, p)), "status": g["status"],
                   "bearing_deg": _f(g["bearing_deg"]), "m0": g.get("m0"),
                   "lambda": _f(g.get("lambda", np.nan)), "residual": _f(g.get("residual", np.nan))})
    # ---- calibration builder cases
    calib = []
    sub = slice(0, None, 3)
    cases = [("capture", cap_b, cap_v, 72, 10.0), ("capture_m100", cap_b, cap_v, 100, 10.0),
             ("sparse", cap_b[::8], cap_v[::8], 36, 30.0), ("gap", cap_b[::8], cap_v[::8], 36, 5.0),
             ("negative_bearings", [b - 720 for b in cap_b[sub]], cap_v[sub], 24, 20.0),
             ("too_few", [0.0, 10.0, 0.0], cap_v[:3], 8, 400.0),
             ("all_zero", [0.0, 120.0, 240.0], np.zeros((3, 16)), 8, 200.0)]
    for name, b, v, m, gap in cases:
        try:
            rr = E.build_calibration(b, v, m, gap)
            st = "ok"
        except ValueError as e:
            rr, st = None, _calib_status(e)
        calib.append({"name": name, "n": 16, "m": m, "max_gap_deg": gap, "bearings": list(map(float, b)),
                      "vectors": np.asarray(v).tolist(), "status": st,
                      "R": None if rr is None else rr.tolist()})
    # ---- locate and RANSAC cases
    room = bench.ROOM_BEACONS
    loc, ran = [], []
    for i in range(40):
        k = [3, 4, 5, 6][i % 4]
        idx = rng.permutation(6)[:k]
        bxy = room[idx]
        x, y, h = rng.uniform(0.5, 4.5), rng.uniform(0.5, 3.5), rng.uniform(-180, 180)
        beta = array.wrap_deg(np.rad2deg(np.arctan2(bxy[:, 1] - y, bxy[:, 0] - x)) - h)
        beta = beta + rng.normal(0, 0.5 if i % 3 else 0.0, k)
        if k >= 5 and i % 2:
            beta[rng.integers(k)] += rng.choice([-1, 1]) * rng.uniform(10, 40)
        loc.append(_loc_entry(bxy, beta, L.locate(bxy, beta)))
        rs = L.locate_ransac(bxy, beta, 2.0)
        ran.append(_loc_entry(bxy, beta, rs, {"inlier_deg": 2.0,
                                              "inliers": [bool(q) for q in rs["inliers"]]}))
    circ = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    degen = [(np.array([[0.0, 0.0], [1.0, 0.0], [2.5, 0.0]]), np.array([10.0, 20.0, 30.0])),
             (circ, array.wrap_deg(np.rad2deg(np.arctan2(circ[:, 1] + 1.0, circ[:, 0])) - 12.0)),
             (room[:2], np.array([1.0, 2.0]))]
    for bxy, beta in degen:
        loc.append(_loc_entry(bxy, beta, L.locate(bxy, beta)))
    # ---- CLI files
    cfg = {"n_channels": 16, "method": "ls", "calibration": "pcpa_cal.json",
           "beacons": [{"id": int(i + 1), "x": float(x), "y": float(y)} for i, (x, y) in enumerate(room)],
           "locate": {"robust": True, "inlier_deg": 3.0}}
    (outdir / "pcpa_config.json").write_text(json.dumps(cfg, indent=1))
    (outdir / "pcpa_cal.json").write_text(json.dumps({"m": cal.m, "n": cal.n, "R": r.tolist()}))
    lines, exp_b = [], []
    for i, p in enumerate(psis[:20]):
        lines.append(json.dumps({"t": 0.01 * (i // 4), "beacon": i % 6 + 1, "v": list(map(float, p))}))
        g = E.bearing_ls(p, cal)
        exp_b.append({"t": 0.01 * (i // 4), "beacon": i % 6 + 1, "bearing_deg": _f(g["bearing_deg"]),
                      "method": "ls", "status": g["status"]})
    sixteen = ", ".join(["1"] * 16)
    bad = [('{"t": 1.0, "beacon": 2, "v": [1, 2]}', 1.0, 2, "bad_field"),
           ('not json', None, None, "bad_json"),
           ('{"t": 1.5, "v": []}', 1.5, None, "missing_field"),
           ('[1, 2, 3]', None, None, "bad_json"),
           ('{"t": 2.0, "beacon": 1.5, "v": [' + sixteen + ']}', 2.0, None, "bad_field"),
           ('{"t": "x", "beacon": 3, "v": [' + sixteen + ']}', None, 3, "bad_field"),
           ('{"t": 2.5, "beacon": 3, "v": [' + ", ".join(['"a"'] * 16) + ']}', 2.5, 3, "bad_field"),
           ('{"t": 3.0, "t": 3.0, "beacon": 3, "v": [' + sixteen + ']}', None, None, "bad_json"),
           ('{"t": 3.5, "beacon": 4, "v": [' + ", ".join(["0"] * 16) + ']}', 3.5, 4, "no_signal"),
           ('{"t": 4.0, "beacon": 4, "v": [1e400' + ", 1" * 15 + ']}', None, None, "bad_json"),
           ('', None, None, "bad_json")]
    for line, t, b, st in bad:
        lines.append(line)
        exp_b.append({"t": t, "beacon": b, "bearing_deg": None, "method": "ls", "status": st})
    exp_fd = [E.bearing_fd(p, cal)["bearing_deg"] for p in psis[:20]]   # config has R
    (outdir / "bearing_in.jsonl").write_text("\n".join(lines) + "\n")
    # locate input: instants of 6 bearings (one an outlier sometimes), one with too few
    llines, exp_l, exp_plain = [], [], []
    for i in range(12):
        x, y, h = rng.uniform(0.5, 4.5), rng.uniform(0.5, 3.5), rng.uniform(-180, 180)
        beta = array.wrap_deg(np.rad2deg(np.arctan2(room[:, 1] - y, room[:, 0] - x)) - h) + rng.normal(0, 0.3, 6)
        if i % 3 == 0:
            beta[i % 6] += 30.0
        t = 0.1 * i
        for j in range(6):
            llines.append(json.dumps({"t": t, "beacon": j + 1, "bearing_deg": float(beta[j]),
                                      "method": "ls", "status": "ok"}))
        rs = L.locate_ransac(room, beta, 3.0)
        pl = L.locate(room, beta)
        # `psdrx locate` prints x, y in mm (beacon positions in metres)
        exp_plain.append({"t": t, "x": pl["x"] * 1e3, "y": pl["y"] * 1e3,
                          "heading_deg": pl["heading_deg"], "status": pl["status"],
                          "outliers": []})
        ok = rs["status"] == "ok"
        exp_l.append({"t": t, "x": _f(rs["x"] * 1e3) if ok else None,
                      "y": _f(rs["y"] * 1e3) if ok else None,
                      "heading_deg": _f(rs["heading_deg"]) if ok else None, "status": rs["status"],
                      "outliers": [j + 1 for j in range(6) if not rs["inliers"][j]]})
    llines += [json.dumps({"t": 5.0, "beacon": 1, "bearing_deg": 10.0, "status": "ok"}),
               json.dumps({"t": 5.0, "beacon": 2, "bearing_deg": None, "status": "no_signal"}),
               json.dumps({"t": 5.0, "beacon": 3, "bearing_deg": 50.0, "status": "ok"})]
    exp_l.append({"t": 5.0, "x": None, "y": None, "heading_deg": None, "status": "too_few", "outliers": []})
    exp_plain.append(exp_l[-1])
    (outdir / "locate_in.jsonl").write_text("\n".join(llines) + "\n")
    # calibration capture for the CLI: turntable angles, beacon at world azimuth 30 deg
    clines = [json.dumps({"angle_deg": float(30.0 - b), "v": list(map(float, v))})
              for b, v in zip(cap_b, cap_v)]
    (outdir / "calib_in.jsonl").write_text("\n".join(clines) + "\n")
    cal_exp = E.build_calibration(cap_b, cap_v, 72)
    out = {"fd": fd, "fd_cal": fd_cal, "fd_corr": cal.fd.corr.tolist(),
           "ls": {"R": r.tolist(), "cases": ls}, "calib": calib, "locate": loc,
           "ransac": ran,
           "cli": {"config": "pcpa_config.json", "bearing_in": "bearing_in.jsonl",
                   "bearing_expected": exp_b, "bearing_expected_fd": exp_fd,
                   "locate_in": "locate_in.jsonl", "locate_expected_plain": exp_plain,
                   "locate_expected": exp_l, "calib_in": "calib_in.jsonl", "calib_beacon_deg": 30.0,
                   "calib_m": 72, "calib_expected": cal_exp.tolist()}}
    (outdir / "pcpa.json").write_text(json.dumps(out))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", type=Path)
    ap.add_argument("--seed", type=int, default=11)
    a = ap.parse_args(argv)
    out = generate(a.outdir, a.seed)
    print(f"pcpa vectors: {len(out['fd'])} FD, {len(out['ls']['cases'])} LS, {len(out['calib'])} "
          f"calibration, {len(out['locate'])} locate, {len(out['ransac'])} RANSAC -> {a.outdir}")


if __name__ == "__main__":
    main()
