"""Evaluation of the fault-case co-simulations (docs/faults.md, scenarios `fault_*`).

Every result line of `psdrx run --raw` (raw.jsonl, with `psdrx solve`'s positions.jsonl beside
it, line for line) is put against what the scenario did during its window:

  lit        the agent's light reached the sensor during the whole window (in the field of view,
             not occluded)
  dark       no light during the window nor during `guard_s` before it (the band-pass filters'
             memory: a tone filter still rings for a fraction of a millisecond)
  saturated  a sample beat of the window is at an ADC rail (-2048 or 2047: the OTR pin, which
             sets FLAGS.ADC_SAT in the PL)

and gets an expectation: lit and not saturated -> "ok"; dark -> "no_signal" (tone) or
"not_detected" (Gold); saturated -> "adc_saturated" (or a solver status); anything else is a
transition, where either is right. Windows are in beat indices (the samples the PL consumed),
so the rule is checked exactly; after a PL restart (a "pl_restart" line; the server's
events.jsonl gives the beat of the reset) the beats of the new enable are matched to the
sample record again.

Lengths mm, times s, beat and sample indices at 10 MS/s.
"""

import json
from pathlib import Path

import numpy as np

from .. import crlb
from ..plan import FS_HZ as FS, SAMPLES_PER_CHIP
from . import evaluate, modelchain
RAIL_LO, RAIL_HI = -2048, 2047


class FaultEvalError(RuntimeError):
    pass


def _jsonl(path):
    p = Path(path)
    if not p.is_file():
        return []
    return [json.loads(l) for l in p.read_text().splitlines() if l.strip()]


def _find_offset(samples, beats, start, probe=256, search=2_000_000):
    """First k >= start with samples[k:k+probe] == beats[:probe]."""
    n = min(probe, len(beats))
    if n == 0:
        raise FaultEvalError("no beats after the PL restart")
    hi = min(len(samples) - n, start + search)
    cand = np.nonzero(np.all(samples[start:hi] == beats[0], axis=1))[0] + start
    for k in cand:
        if np.array_equal(samples[k:k + n], beats[:n]):
            return int(k)
    raise FaultEvalError("the beats after the PL restart do not match the sample record")


def segments(out_dir):
    """The enables of a run: list of dict(beat0, k0) (first beat index, record sample of that
    beat), one more after each PL reset of events.jsonl."""
    out_dir = Path(out_dir)
    samples = np.fromfile(out_dir / "samples.bin", dtype="<i2").reshape(-1, 4)
    beats = modelchain.read_beats(out_dir / "beats.bin")
    segs = [{"beat0": 0, "k0": evaluate.beat_offset(samples, beats)}]
    for ev in _jsonl(out_dir / "events.jsonl"):
        if ev.get("event") == "pl_reset":
            # a sample already in the capture pipeline at the reset may still enter the core
            # (before the paths are enabled again): skip up to 16 such beats
            b0 = int(ev["beat"])
            for skip in range(17):
                try:
                    k0 = _find_offset(samples, beats[b0 + skip:], int(ev["sample"]))
                    break
                except FaultEvalError:
                    if skip == 16:
                        raise
            segs.append({"beat0": b0 + skip, "k0": k0, "stale_beats": skip})
    return segs, samples, beats


def classify(out_dir, preset, guard_s=1e-3):
    """Per result line: dict(t, agent, status, kind, lit, dark, saturated, sat_gap_s, err_mm,
    crlb_mm, expect, segment). `expect` is "ok", "absent" (no_signal / not_detected),
    "adc_saturated" or "any" (transition); pl_restart lines have agent None."""
    out_dir = Path(out_dir)
    cfg = json.loads((out_dir / "config.json").read_text())
    run = cfg["run"]
    raw = _jsonl(out_dir / "raw.jsonl")
    pos = _jsonl(out_dir / "positions.jsonl")
    if len(raw) != len(pos):
        raise FaultEvalError(f"{len(raw)} raw lines but {len(pos)} position lines")
    segs, samples, beats = segments(out_dir)
    truth = evaluate.load_truth(out_dir)
    lens = preset.scenario.receiver.lens
    plane = preset.scenario.plane.as_tuple()
    agent_index = {a["id"]: i for i, a in enumerate(run["agents"])}
    sat_beat = np.any((beats <= RAIL_LO) | (beats >= RAIL_HI), axis=1)
    sat_idx = np.nonzero(sat_beat)[0]
    guard = int(round(guard_s * FS))
    rows, seg, epoch = [], 0, 0.0
    for r, p in zip(raw, pos):
        if r.get("agent") is None:
            rows.append({"t": r["t"], "agent": None, "status": r.get("status"), "segment": seg})
            if r.get("status") == "pl_restart":
                seg += 1
                epoch = r["t"]
            continue
        if seg >= len(segs):
            raise FaultEvalError("more pl_restart lines than PL resets in events.jsonl")
        aid = r["agent"]
        ai = agent_index[aid]
        a = run["agents"][ai]
        gold = "gold_slot" in a
        W = ((1 << run["gold_n"]) - 1) * SAMPLES_PER_CHIP if gold else int(round(run["window_ms"] * 1e-3 * FS))
        T = W if gold else int(round(run["hop_ms"] * 1e-3 * FS))
        e = int(round((r["t"] - epoch) * FS))          # window end, beats since the enable
        b1 = segs[seg]["beat0"] + e
        b0 = b1 - W
        k1 = segs[seg]["k0"] + e
        k0 = k1 - W
        tt = truth.t_s[ai] * FS
        lit_t = truth.amp[ai].sum(axis=1) > 0     # in the field of view, not fully occluded
        sel = (tt >= k0) & (tt < k1)
        selg = (tt >= k0 - guard) & (tt < k1)
        lit = bool(np.all(lit_t[sel])) if np.any(sel) else False
        dark = bool(not np.any(lit_t[selg])) if np.any(selg) else False
        sat = bool(np.any(sat_beat[max(b0, 0):b1]))
        gap = None
        if sat_idx.size:
            # distance from the window to the nearest saturated beat (0 inside) [s]
            j = np.searchsorted(sat_idx, b0)
            d = []
            if j < sat_idx.size:
                d.append(max(0, sat_idx[j] - (b1 - 1)))
            if j > 0:
                d.append(max(0, b0 - sat_idx[j - 1]))
            gap = float(min(d)) / FS
        status = r.get("status") or p.get("status")
        row = {"t": r["t"], "agent": aid, "status": status, "kind": "gold" if gold else "tone",
               "lit": lit, "dark": dark, "saturated": sat, "sat_gap_s": gap, "segment": seg,
               "window": [int(k0), int(k1)], "period_s": T / FS}
        if "x" in p:
            est = np.array([p["x"], p["y"], p["z"]])
            # the truth while the light reached the sensor (a transition window's position
            # comes from its lit part only, including the filters' memory before the window)
            sl = sel & lit_t if np.any(sel & lit_t) else selg & lit_t
            sl = sl if np.any(sl) else sel
            true_pos = truth.pos[ai][sl].mean(axis=0)
            row["est"] = est.tolist()
            row["err_mm"] = float(np.linalg.norm(est - true_pos))
        amp = truth.amp[ai][sel].mean(axis=0) if np.any(sel) else np.zeros(4)
        if amp.sum() > 0:
            b = crlb.position_crlb(amp, truth.sigma, W, lens=lens, plane=plane,
                                   kind="known" if gold else "tone")
            row["crlb_mm"] = float(b["sr"])
        if sat:
            row["expect"] = "adc_saturated"
        elif dark:
            row["expect"] = "absent"
        elif lit:
            row["expect"] = "ok"
        else:
            row["expect"] = "any"
        rows.append(row)
    return rows


ABSENT = ("no_signal", "not_detected")


def check_rows(rows):
    """The fault rules on classified rows: list of violations (empty when all hold).
    ok windows must say ok; dark ones no_signal / not_detected; windows with a saturated beat
    must not say ok; an adc_saturated window lies within 2 periods (+ the publish margin) of a
    saturated beat; a position in a transition window is as good as in an ok one (checked by
    the caller through err_mm)."""
    bad = []
    for r in rows:
        if r["agent"] is None:
            continue
        s, e = r["status"], r["expect"]
        if e == "ok" and s not in ("ok", "adc_saturated"):
            bad.append(f"t {r['t']:.4f} agent {r['agent']}: lit, unsaturated window says {s}")
        elif e == "absent" and s not in ABSENT:
            bad.append(f"t {r['t']:.4f} agent {r['agent']}: dark window says {s}")
        elif e == "adc_saturated" and s == "ok":
            bad.append(f"t {r['t']:.4f} agent {r['agent']}: window with a saturated sample says ok")
        if s == "adc_saturated" and not r["saturated"]:
            lim = 2 * r["period_s"] + 100e-6
            if r["sat_gap_s"] is None or r["sat_gap_s"] > lim:
                bad.append(f"t {r['t']:.4f} agent {r['agent']}: adc_saturated {r['sat_gap_s']} s "
                           f"away from any saturated sample (limit {lim} s)")
    return bad


def summary(rows):
    """Counts of statuses per agent and the error of the positions before, during and after
    the fault: dict(agent -> {"statuses": {...}, "before": stats, "after": stats}), plus
    "pl_restart" lines. "before"/"after": positioned lines with expect ok before the first /
    after the last window that is not ok-expected for that agent."""
    out = {"pl_restart": sum(1 for r in rows if r["agent"] is None and r["status"] == "pl_restart")}
    agents = sorted({r["agent"] for r in rows if r["agent"] is not None})
    for aid in agents:
        rs = [r for r in rows if r["agent"] == aid]
        st = {}
        for r in rs:
            st[r["status"]] = st.get(r["status"], 0) + 1
        idx = [i for i, r in enumerate(rs) if r["expect"] != "ok" or r["status"] != "ok"]
        first = idx[0] if idx else len(rs)
        last = idx[-1] if idx else len(rs)
        seg_change = [i for i in range(1, len(rs)) if rs[i]["segment"] != rs[i - 1]["segment"]]
        if seg_change:
            first = min(first, seg_change[0])
            last = max(last if idx else 0, seg_change[-1] - 1)
        def errs(sub):
            return [r["err_mm"] for r in sub if r["status"] == "ok" and "err_mm" in r]
        def ratios(sub):
            return [r["err_mm"] / r["crlb_mm"] for r in sub
                    if r["status"] == "ok" and "err_mm" in r and "crlb_mm" in r]
        before, after = rs[:first], rs[last + 1:]
        out[aid] = {"statuses": st, "before": evaluate.stats(errs(before)),
                    "after": evaluate.stats(errs(after)),
                    "before_crlb": float(np.mean(ratios(before))) if ratios(before) else None,
                    "after_crlb": float(np.mean(ratios(after))) if ratios(after) else None,
                    "all_ok": evaluate.stats(errs(rs)),
                    "all_ok_crlb_max": float(np.max(ratios(rs))) if ratios(rs) else None}
    return out


def displacement(rows, base, agent):
    """The same agent in two runs of the same noise (e.g. with and without a neighbour): per
    common window (t, 3-D distance between the two positions [mm]), in time order. Windows
    are matched by their index (t in result periods): a set's t is its window end minus the
    mean delay of the bands in use, which differs by a fraction of a sample between runs
    with different bands."""
    def key(r):
        return r["segment"], int(round(r["t"] / r["period_s"]))

    b = {key(r): r for r in base if r["agent"] == agent and "est" in r}
    return [(r["t"], float(np.linalg.norm(np.array(r["est"]) - np.array(b[key(r)]["est"]))))
            for r in rows if r["agent"] == agent and "est" in r and key(r) in b]


def tone_band_snr(out_dir):
    """The no_signal test quantity of every tone set, from the bit-exact model chain (equal to
    the RTL word for word; runs without a PL reset only): {(agent, t): snr_db} with
    snr_db = 10 log10(S / F), S = sum_c S_b,c and F = sum_c k_b n_c with S_b,c the band's own
    power and n_c the noise floor after the unmixing (psdrx.calib.tone_unmix; without
    run.tone_leak S_b,c = SUMSQ_b,c - k_b SUMSQ_noise,c, n_c = SUMSQ_noise,c), -inf when
    S <= 0, as sw_arm/src/run.c decides it."""
    from ..hw import tone as hw_tone
    out_dir = Path(out_dir)
    cfg = json.loads((out_dir / "config.json").read_text())
    run = cfg["run"]
    agents = [a for a in run["agents"] if "band" in a]
    if not agents or not run.get("noise_band", True):
        return {}
    p = hw_tone.ToneHwParams()
    noise_k = run.get("noise_k", [1.0] * p.nbands)
    out = {}
    for t, own in modelchain.tone_sets(modelchain.read_beats(out_dir / "beats.bin"), cfg, p):
        for a in agents:
            S, F = modelchain.band_power(own, a["band"], noise_k, p.nbands)
            out[(a["id"], round(t, 9))] = (10 * np.log10(S / F) if S > 0 and F > 0 else
                                           (float("inf") if S > 0 else float("-inf")))
    return out
