"""The bit-exact model chain of a co-simulation run: the integer models of the tone path
(`psdrx.hw.tone`) and the Gold path (`psdrx.hw.gold`) replay exactly the sample beats the RTL
consumed (beats.bin from the co-simulation server) with the configuration the application
programmed (config.json), and turn the result words into the amplitudes `psdrx run --raw`
reports, with the application's formulas (docs/app.md):

  tone agent on band b:  V_c = sqrt(max(S_b,c, 0)), S_b,c the band's own power after the
                         cross-band leakage and the noise floor are unmixed
                         (psdrx.calib.tone_unmix: SUMSQ[b][c] - k_b * SUMSQ[noise][c] when
                         run.tone_leak is absent)
  Gold agent on slot s:  V_c = MAG[s][c]

so that the RTL chain and the model chain can be compared word for word and position for
position (`compare`).
"""

import json
import math
from pathlib import Path

import numpy as np

from ..calib import GridTracker, gold_dt, tone_unmix, unmix_tone
from ..hw import gold as hw_gold
from ..hw import tone as hw_tone
from ..plan import FS_HZ as FS, SAMPLES_PER_CHIP


def read_beats(path):
    """beats.bin (uint64 LE per beat, lanes {X1, X2, Y1, Y2} of 16 bits) -> int16 (n, 4)."""
    w = np.fromfile(path, dtype="<u8")
    lanes = np.stack([(w >> np.uint64(16 * c)) & np.uint64(0xFFFF) for c in range(4)], axis=1)
    return lanes.astype(np.uint16).view(np.int16)


def _signed(words, bits):
    w = np.asarray(words, dtype=np.int64)
    return np.where(w >= (1 << (bits - 1)), w - (1 << bits), w)


def tone_time(seq, k, hop_n, delay_n):
    """t of the tone set SEQ (1, 2, ...) as `psdrx run` dates it [s]: the end of its window,
    (SEQ + K - 1) hops of hop_n ADC samples, minus the set's delay (set_delay, ADC samples);
    integer arithmetic first, then as the app, so the value equals the app's."""
    return ((seq + k - 1) * hop_n - delay_n) / FS


def set_delay(run, nbands=8):
    """The delay `psdrx run` subtracts for a tone set (one t per set): the mean of
    run.tone_delay over the bands of the tone agents, as the app computes it."""
    delay = run.get("tone_delay", [0] * nbands)
    bands = [a["band"] for a in run["agents"] if "band" in a]
    return float(sum(delay[b] for b in bands)) / len(bands) if bands else 0.0


def tone_sets(beats, cfg, p=hw_tone.ToneHwParams()):
    """The tone sets of the bit-exact model as the application unmixes them: list of
    (t, own) per set, own[c][j] channel c's power of band j after psdrx.calib.tone_unmix
    (index p.nbands: the noise floor, when run.noise_band), t as psdrx run dates the set."""
    run = cfg["run"]
    hop = int(round(run["hop_ms"] * 1e-3 * FS / p.decim))
    k = int(round(run["window_ms"] / run["hop_ms"]))
    coefs = _signed(run["tone_coefs"], p.cw).reshape(p.nbt, p.nsec, 4)
    res = hw_tone.run_tone_path(beats, p, coefs, hop, k)["res"]     # (S, nbt, nch) int64
    U = tone_unmix(run.get("tone_leak"), run.get("noise_k", [1.0] * p.nbands),
                   run.get("noise_band", True))
    delay = set_delay(run, p.nbands)
    return [(tone_time(s + 1, k, hop * p.decim, delay),
             [unmix_tone(U, [res[s, j, c] for j in range(len(U))]) for c in range(4)])
            for s in range(res.shape[0])]


def tone_raw(beats, cfg, p=hw_tone.ToneHwParams()):
    """Model of the tone sets the application reads: list of (t, agent id, v (4,))."""
    return [(t, aid, v) for t, aid, v, _ in tone_raw_status(beats, cfg, (), p)]


def band_power(own, b, noise_k, nbands, use_noise=True):
    """(S, F) of band b in one unmixed tone set (tone_sets' own): its power sum_c S_b,c and
    its noise floor sum_c noise_k[b] n_c (0 without the noise reference), the two sums
    `psdrx run`'s no_signal test compares."""
    S = sum(own[c][b] for c in range(4))
    F = sum(noise_k[b] * own[c][nbands] for c in range(4)) if use_noise else 0.0
    return S, F


def tone_raw_status(beats, cfg, gold_lines=(), p=hw_tone.ToneHwParams()):
    """The tone sets the application reads with the status `psdrx run` gives each line: list of (t, agent id, v (4,),
    status), status "no_signal" when the band's unmixed power sum_c S_b,c is not positive,
    below run.min_snr_db over its noise floor sum_c noise_k[b] n_c, or within the leakage of
    the Gold codes (run.gold_leak[b][s] times sum_c MAG_c^2 of slot s's newest detected
    period that ended at most two periods before the set and was published by then), else
    None.  gold_lines: gold_raw's lines of the same record."""
    run = cfg["run"]
    agents = [a for a in run["agents"] if "band" in a]
    if not agents:
        return []
    hop = int(round(run["hop_ms"] * 1e-3 * FS / p.decim)) * p.decim
    k = int(round(run["window_ms"] / run["hop_ms"]))
    thr = 10.0 ** (run.get("min_snr_db", 10.0) / 10.0)
    noise_k = run.get("noise_k", [1.0] * p.nbands)
    use_noise = run.get("noise_band", True)
    leak = run.get("gold_leak") or []
    n = run.get("gold_n", 10)
    P = ((1 << n) - 1) * SAMPLES_PER_CHIP / FS
    tail = hw_gold.tail_samples(hw_gold.Params()) / FS
    slot = {a["id"]: a["gold_slot"] for a in run["agents"] if "gold_slot" in a}
    periods = sorted((t, slot[aid], sum(x * x for x in v)) for t, aid, v, det, _ in gold_lines
                     if det and aid in slot)
    out = []
    newest = {}
    i = 0
    for s_i, (t, own) in enumerate(tone_sets(beats, cfg, p)):
        t_end = (s_i + k) * hop / FS
        while i < len(periods) and periods[i][0] + tail <= t_end:
            newest[periods[i][1]] = (periods[i][0], periods[i][2])
            i += 1
        for a in agents:
            b = a["band"]
            sig, fl = band_power(own, b, noise_k, p.nbands, use_noise)
            lk = 0.0        # in slot order, as psdrx run adds it
            for sl in sorted(newest):
                tg, m2 = newest[sl]
                if b < len(leak) and sl < len(leak[b]) and t_end - tg <= 2.0 * P:
                    lk = lk + leak[b][sl] * m2
            bad = not sig > 0.0 or sig < thr * fl or sig <= lk
            out.append((t, a["id"], [math.sqrt(own[c][b]) if own[c][b] > 0 else 0.0
                                     for c in range(4)], "no_signal" if bad else None))
    return out


def gold_raw(beats, cfg, p=hw_gold.Params(), drops=None):
    """Model of the Gold periods the application reads: list of (t, agent id, v (4,), detect,
    dt) with dt the centroid offset psdrx run computes from the slot's moment words
    (psdrx.calib.gold_dt), and the periods.  The half-chip grid: drops {period: ADC samples
    dropped before it} as a run of the RTL did them; without, the application's tracking
    loop (psdrx.calib.GridTracker) on the agent of slot 0 when run.gold_track is on (the
    default), answering each period within the next.  t is the period's end in ADC samples
    (its dropped samples included), as psdrx run dates it."""
    run = cfg["run"]
    agents = [a for a in run["agents"] if "gold_slot" in a]
    if not agents:
        return []
    n = run.get("gold_n", 10)
    codes = [0] * p.nslots
    enable = [False] * p.nslots
    for a in agents:
        codes[a["gold_slot"]] = a["gold_code"]
        enable[a["gold_slot"]] = True
    th = run.get("gold_thresh", {"peak2": 0x20, "mean": 0x100})
    conf = hw_gold.Config(n=n, codes=tuple(codes), enable=tuple(enable),
                          acq_shift=run.get("gold_acq_shift", 8), thr_ps=th["peak2"],
                          thr_pm=th["mean"])
    tracker = None
    if drops is None and gold_tracks(run):
        tracker = GridTracker(p.sph).model_tracker()
    periods = hw_gold.run(beats, p, conf, drops=drops, tracker=tracker)
    N = (1 << n) - 1
    out = []
    for r in periods:
        seq = r.seq + 1
        t = (seq * N * SAMPLES_PER_CHIP + r.slipped) / FS
        for a in agents:
            sl = r.slots[a["gold_slot"]]
            dt = gold_dt(*sl.moments, sl.lag, N, p.sph / FS)
            out.append((t, a["id"], [float(m) for m in sl.mag], sl.detect, dt))
    return out, periods


def gold_tracks(run):
    """Whether psdrx run's tracking loop steers the Gold grid for this run section: an agent
    on slot 0 (psdrx.hw.gold.TRACK_SLOT) and run.gold_track not false."""
    return (bool(run.get("gold_track", True)) and
            any(a.get("gold_slot") == hw_gold.TRACK_SLOT for a in run["agents"]))


def gold_drops(raw_lines, cfg, p=hw_gold.Params()):
    """The samples the RTL's Gold grid dropped before each period, {period: samples}, from
    the Gold lines of `psdrx run --raw` (a list of dicts, in order): a line's t is its
    period's end in ADC samples, (r + 1) N 2 SPH plus the samples dropped before period r
    (fewer than SPH per period, so the periods between two lines are the whole number of
    periods between their ends); None when the run has no Gold agent."""
    run = cfg["run"]
    ids = {a["id"] for a in run["agents"] if "gold_slot" in a}
    if not ids:
        return None
    L = ((1 << run.get("gold_n", 10)) - 1) * 2 * p.sph
    slipped, last = {}, None
    for r in raw_lines:
        if r.get("agent") not in ids or r.get("t") is None:
            continue
        n = int(round(r["t"] * FS))
        k = n // L - 1 if last is None else last[0] + int(round((n - last[1]) / L))
        slipped[k] = n - (k + 1) * L
        last = (k, n)
    drops, prev = {}, 0
    for k in sorted(slipped):
        if k >= 1:
            drops[k] = slipped[k] - prev
        prev = slipped[k]
    return drops


def model_raw_lines(out_dir, with_dt=False):
    """The model chain's raw records for a co-simulation output folder, keyed (agent, t):
    the amplitudes v, or with_dt (v, dt) for a Gold line (dt its centroid offset, the raw
    line's "dt").  The Gold grid drops the samples the RTL run dropped (gold_drops of its
    raw.jsonl)."""
    out_dir = Path(out_dir)
    cfg = json.loads((out_dir / "config.json").read_text())
    beats = read_beats(out_dir / "beats.bin")
    rows = {}
    for t, aid, v in tone_raw(beats, cfg):
        rows[(aid, t)] = v
    raw = out_dir / "raw.jsonl"
    drops = None
    if raw.exists():
        drops = gold_drops([json.loads(l) for l in raw.read_text().splitlines() if l.strip()],
                           cfg)
    g = gold_raw(beats, cfg, drops=drops)
    if g:
        for t, aid, v, _det, dt in g[0]:
            rows[(aid, t)] = (v, dt) if with_dt else v
    return rows, cfg


def compare(out_dir):
    """Compare the RTL chain's raw amplitudes (raw.jsonl) with the model chain's, word for word.

    Returns dict(n_rtl, n_model, n_equal, mismatches=[...first few...], missing=[...])."""
    out_dir = Path(out_dir)
    model, _ = model_raw_lines(out_dir, with_dt=True)
    rtl = [json.loads(l) for l in (out_dir / "raw.jsonl").read_text().splitlines() if l.strip()]
    mism, n_eq, missing = [], 0, []
    for r in rtl:
        key = (r["agent"], r["t"])
        m = model.get(key)
        if m is None:
            # t is printed with 17 significant digits: match the nearest model time
            cand = [k for k in model if k[0] == r["agent"] and abs(k[1] - r["t"]) < 1e-9]
            m = model.get(cand[0]) if cand else None
        if m is None:
            missing.append(key)
            continue
        want_dt = None
        if isinstance(m, tuple):       # a Gold period: amplitudes and the centroid offset
            m, want_dt = m
        if ("v" in r and list(map(float, r["v"])) == list(m) and
                (want_dt is None or r.get("dt") == want_dt)):
            n_eq += 1
        else:
            mism.append({"agent": r["agent"], "t": r["t"], "rtl": r.get("v"), "model": m})
    return {"n_rtl": len(rtl), "n_model": len(model), "n_equal": n_eq,
            "mismatches": mism[:5], "n_mismatch": len(mism), "missing": missing[:5],
            "n_missing": len(missing)}
