"""Evaluation of a co-simulation run against the scenario's ground truth and the CRLB.

A result line of `psdrx run` carries t, the PL time since the paths were enabled at which the
input its set measured ends: the end of its window minus the delay run.tone_delay (tone: one t
per set, the mean delay of the bands in use, within half a sample of each band's), the end of its code period (Gold). The co-simulation starts the sample record when
the application enables the ADC capture; the first beat that entered the PL is sample k0 of the
record (found by matching the beats to the samples), so the window of a line covers samples
[k0 + t fs - W, k0 + t fs) with W the window (tone) or period (Gold) length.
"""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import crlb
from ..geometry import Plane
from ..plan import FS_HZ as FS, SAMPLES_PER_CHIP
from . import modelchain


class EvalError(RuntimeError):
    pass


def beat_offset(samples, beats, probe=256, search=20000):
    """Index k0 of the record sample that became beat 0 (the capture may drop the first few
    samples while its enable crosses into the ADC clock domain)."""
    n = min(probe, len(beats))
    if n == 0:
        raise EvalError("no beats were recorded")
    b = beats[:n]
    for k0 in range(0, min(search, len(samples) - n)):
        if np.array_equal(samples[k0:k0 + n], b):
            return k0
    raise EvalError("the recorded beats do not match the sample record")


@dataclass
class Truth:
    t_s: dict
    pos: dict
    amp: dict
    in_fov: dict
    sigma: float


def load_truth(out_dir):
    z = np.load(Path(out_dir) / "truth.npz")
    t, pos, amp, fov = {}, {}, {}, {}
    k = 0
    while f"a{k}_t_s" in z:
        t[k], pos[k], amp[k], fov[k] = (z[f"a{k}_t_s"], z[f"a{k}_pos_mm"], z[f"a{k}_amp_lsb"],
                                         z[f"a{k}_in_fov"])
        k += 1
    return Truth(t, pos, amp, fov, float(z["sigma_lsb"]))


def shipped_config_problems(out_dir, positions, max_err_mm=25.0):
    """What is wrong with the positions of the short_tone scenario (written to out_dir) run
    through the config the deploy installs, unchanged (sw_arm/deploy/config.example.json);
    empty when all is as expected: its agents 2 and 4 (bands 1 and 3 of the default plan,
    where short_tone's two agents emit at 50 and 80 kHz) are `ok` on every line and within
    max_err_mm of the truth (the shipped plane is z = 2.5 m where the scenario's is tilted by
    4 degrees, and the shipped TIA gains are not calibrated: 1 % of the range), agents 1 and 3
    (bands 0 and 2, nobody emits there) are `no_signal` on as many lines."""
    problems = []
    status = {a: [p["status"] for p in positions if p["agent"] == a] for a in (1, 2, 3, 4)}
    for a in (2, 4):
        if not status[a] or status[a] != ["ok"] * len(status[a]):
            problems.append(f"agent {a}: statuses {status[a]}, all ok expected")
    for a in (1, 3):
        if status[a] != ["no_signal"] * len(status[2]):
            problems.append(f"agent {a}: statuses {status[a]}, {len(status[2])} no_signal "
                            "expected")
    truth = load_truth(out_dir)
    for agent, k in ((2, 0), (4, 1)):
        true_mm = truth.pos[k].mean(axis=0)
        est = np.array([[p["x"], p["y"], p["z"]] for p in positions
                        if p["agent"] == agent and p["status"] == "ok"]).reshape(-1, 3)
        err = np.linalg.norm(est - true_mm, axis=1)
        if err.size and err.max() >= max_err_mm:
            problems.append(f"agent {agent}: {err.max():.1f} mm from the truth {true_mm}")
    return problems


def evaluate(out_dir, preset):
    """Per result line: estimate, truth (mean over its window), 3-D error, CRLB (rms 3-D bound
    for the window's true amplitudes). Returns dict(rows=[...], k0, cfg)."""
    out_dir = Path(out_dir)
    cfg = json.loads((out_dir / "config.json").read_text())
    samples = np.fromfile(out_dir / "samples.bin", dtype="<i2").reshape(-1, 4)
    beats = modelchain.read_beats(out_dir / "beats.bin")
    k0 = beat_offset(samples, beats)
    truth = load_truth(out_dir)
    lens = preset.scenario.receiver.lens
    plane = preset.scenario.plane.as_tuple()
    run = cfg["run"]
    agent_index = {a["id"]: i for i, a in enumerate(run["agents"])}
    positions = [json.loads(l) for l in (out_dir / "positions.jsonl").read_text().splitlines()
                 if l.strip()]
    raw = [json.loads(l) for l in (out_dir / "raw.jsonl").read_text().splitlines() if l.strip()]
    rows = []
    for p, r in zip(positions, raw):
        aid = p["agent"]
        a = run["agents"][agent_index[aid]]
        ai = agent_index[aid]
        gold = "gold_slot" in a
        if gold:
            n = run["gold_n"]
            W = ((1 << n) - 1) * SAMPLES_PER_CHIP
        else:
            W = int(round(run["window_ms"] * 1e-3 * FS))
        end = k0 + int(round(p["t"] * FS))
        start = end - W
        tt = truth.t_s[ai] * FS
        sel = (tt >= start) & (tt < end)
        if not np.any(sel):
            continue
        true_pos = truth.pos[ai][sel].mean(axis=0)
        amp = truth.amp[ai][sel].mean(axis=0)
        in_fov = bool(np.all(truth.in_fov[ai][sel]))
        row = {"t": p["t"], "agent": aid, "status": p["status"], "truth": true_pos.tolist(),
               "in_fov": in_fov, "window": [int(start), int(end)], "kind": "gold" if gold else "tone"}
        if p["status"] == "ok":
            est = np.array([p["x"], p["y"], p["z"]])
            row["est"] = est.tolist()
            row["err_mm"] = float(np.linalg.norm(est - true_pos))
        if in_fov and amp.sum() > 0:
            b = crlb.position_crlb(amp, truth.sigma, W, lens=lens, plane=plane,
                                   kind="known" if gold else "tone")
            row["crlb_mm"] = float(b["sr"])
        rows.append(row)
    return {"rows": rows, "k0": k0, "sigma_lsb": truth.sigma}


SETTLE_S = 0.002  # band-pass ring-down after a jump between static points (> 8 time constants)

# The windows every figure of the demo uses (the summary table, the error CDF): for the
# static-point scenarios (circle, grid) only windows lying wholly on one point, starting at
# least SETTLE_S after the jump to it; otherwise every ok window.
SELECTION = {
    "static": "windows lying wholly on one static point, starting at least 2 ms after the jump "
              "to it, so that no window averages two points",
    "all": "every ok window",
}


def windows_in_dwell(rows, dwell_s, k0, settle_s=SETTLE_S):
    """Group rows whose window lies wholly inside one dwell, starting at least settle_s after
    the jump to that point: {dwell index: [rows]}."""
    d = int(round(dwell_s * FS))
    settle = int(round(settle_s * FS))
    groups = {}
    for r in rows:
        s, e = r["window"]
        k = (s - k0) // d
        if s >= k0 and k == (e - 1 - k0) // d and (s - k0) - k * d >= settle:
            groups.setdefault(k, []).append(r)
    return groups


def selection_kind(preset):
    return "static" if preset.kind in ("circle", "grid") else "all"


def used_rows(preset, ev):
    """The ok rows of an evaluation (evaluate()) that the demo's statistics use (SELECTION)."""
    ok = [r for r in ev["rows"] if "err_mm" in r]
    if selection_kind(preset) == "static":
        groups = windows_in_dwell(ok, preset.extra["dwell_s"], ev["k0"])
        return [r for _, v in sorted(groups.items()) for r in v]
    return ok


def stats(errs):
    e = np.asarray(errs, dtype=float)
    if e.size == 0:
        return {"n": 0}
    return {"n": int(e.size), "avg": float(e.mean()), "max": float(e.max()),
            "std": float(e.std()), "rmse": float(np.sqrt(np.mean(e ** 2)))}


def fit_circle_in_plane(points, plane):
    """Least-squares circle through 3-D points on `plane`: (centre uv, radius, residuals)."""
    pl = Plane.from_tuple(plane)
    e1, e2 = pl.basis()
    P = np.asarray(points, dtype=float)
    uv = np.stack([P @ e1, P @ e2], axis=1)
    A = np.column_stack([2 * uv, np.ones(len(uv))])
    b = (uv ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:2]
    r = float(np.sqrt(sol[2] + c @ c))
    # Gauss-Newton refinement of the geometric fit
    for _ in range(20):
        d = uv - c
        rho = np.linalg.norm(d, axis=1)
        J = np.column_stack([-d / rho[:, None], -np.ones(len(uv))])
        res = rho - r
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        c = c + step[:2]
        r = r + step[2]
        if np.linalg.norm(step) < 1e-12:
            break
    res = np.linalg.norm(uv - c, axis=1) - r
    return c, float(r), res
