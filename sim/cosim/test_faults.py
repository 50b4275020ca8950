"""Fault cases through the whole chain (run by `make test-faults`, part of `make test`;
docs/faults.md).

Each test runs one `fault_*` scenario (psdrx.demo.scenarios) end to end: scenario simulator ->
ADC pins of the Verilator model of psdrx_top -> AXI4-Lite -> `psdrx run --raw` over sock: (host
build) -> `psdrx solve`, and checks with psdrx.demo.faults, window by window in the beats the
PL consumed:
  * every lit, unsaturated window says ok (or adc_saturated within the rule's margin), every
    dark one no_signal (tone) / not_detected (Gold), every window holding a saturated sample is
    not ok, every adc_saturated window lies within 2 periods of a saturated sample;
  * the run goes on through the fault (psdrx run exits 0 at the end of the record) and the
    positions after it are accurate (mean error within 3 CRLB, as before the fault);
  * the amplitudes of the RTL chain equal the bit-exact model chain's (runs without a reset);
  * neighbour: the configured agents' positions move by at most the stated bounds against
    the same agents without the neighbour, with the same noise;
  * restart: one pl_restart line, the PL reprogrammed, positions ok again after it; the ARM
    build under qemu-arm gives the same lines;
  * saturation and restart also with `psdrx run` writing positions (not --raw): the same lines
    as the raw amplitudes through `psdrx solve`, with the fault statuses.
Parallel-safe: one build directory per scenario under build/cosim-faults/.
"""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from psdrx.demo import rtlchain, faults, modelchain, scenarios

TOP = Path(__file__).resolve().parents[2]
SERVER = Path(os.environ.get("PSDRX_COSIM", TOP / "build" / "cosim" / "psdrx_cosim"))
OUT = TOP / "build" / "cosim-faults"
SEED = 11
# Bounds of the displacement of a configured agent by its neighbours at 2.5 m, steady state
# (after the first window) [mm]; measured with seed 11 (docs/faults.md): 0.056 mm (about 1 CRLB)
# from a configured 40 kHz neighbour of equal power; from an unconfigured 45 kHz stranger 6 dB
# stronger (the 4th-order band-passes pass about -29 dB of it) 2.69 mm on the 50 kHz agent
# (420 mm from the stranger) and 5.12 mm on the 40 kHz one (605 mm from it)
PAIR_BOUND_MM = 0.15
STRANGER_BOUND_MM = {1: 3.5, 2: 6.5}
FIRST_WINDOW_BOUND_MM = 6.5

def _run(name, client="host"):
    if not SERVER.is_file():
        raise FileNotFoundError(f"{SERVER} missing: run `make cosim-build`")
    preset = scenarios.get(name)
    out = OUT / (name if client == "host" else f"{name}-{client}")
    rtlchain.write_inputs(preset, out, seed=SEED)
    rtlchain.run_chain(out, SERVER, client, **rtlchain.chain_args(preset))
    rows = faults.classify(out, preset)
    return preset, out, rows


def _ratios(rows, agent, pred=lambda r: True):
    return np.array([r["err_mm"] / r["crlb_mm"] for r in rows
                     if r["agent"] == agent and r["status"] == "ok" and "crlb_mm" in r
                     and "err_mm" in r and pred(r)])


def _statuses(rows, agent):
    return [r["status"] for r in rows if r["agent"] == agent]


def _check_common(rows, out, agents):
    bad = faults.check_rows(rows)
    assert not bad, f"{len(bad)} windows break the fault rules, first: {bad[:3]}"
    for a in agents:
        r = _ratios(rows, a)
        assert r.size >= 10, f"agent {a}: only {r.size} ok positions"
        assert r.mean() <= 3.0, f"agent {a}: mean error {r.mean():.2f} CRLB"


def _check_model(out):
    """RTL chain = bit-exact model chain for every line that carries amplitudes."""
    model, _ = modelchain.model_raw_lines(out)
    n = 0
    for line in (out / "raw.jsonl").read_text().splitlines():
        r = json.loads(line)
        if "v" not in r:
            continue
        m = model.get((r["agent"], r["t"]))
        if m is None:
            cand = [k for k in model if k[0] == r["agent"] and abs(k[1] - r["t"]) < 1e-9]
            m = model.get(cand[0]) if cand else None
        assert m is not None, f"RTL line t={r['t']} agent {r['agent']} has no model result"
        assert list(map(float, r["v"])) == list(m), f"first differing line: t={r['t']} " \
            f"agent {r['agent']}: RTL {r['v']} model {m}"
        n += 1
    assert n > 0


def _absent_then_back(rows, agent, absent, min_after=5):
    st = _statuses(rows, agent)
    i = [k for k, s in enumerate(st) if s == absent]
    assert i, f"agent {agent}: no {absent} line"
    assert "ok" in st[:i[0]] and "ok" in st[i[-1] + 1:], f"agent {agent}: {st}"
    after = [r for r in rows if r["agent"] == agent][i[-1] + 1:]
    r = _ratios(after, agent)
    assert r.size >= min_after and r.mean() <= 3.0, f"agent {agent} after the fault: {r}"
    return len(i)


def test_fault_fov():
    preset, out, rows = _run("fault_fov")
    _check_common(rows, out, (1, 2))
    # 30 ms out of view, 10 ms windows (+1 ms filter memory): at least 19 dark windows
    assert _absent_then_back(rows, 1, "no_signal") >= 19
    assert set(_statuses(rows, 2)) == {"ok"}
    _check_model(out)


def test_fault_occlusion():
    preset, out, rows = _run("fault_occlusion")
    _check_common(rows, out, (1, 2))
    assert _absent_then_back(rows, 1, "no_signal") >= 13
    assert set(_statuses(rows, 2)) == {"ok"}
    _check_model(out)


def test_fault_occlusion_gold():
    preset, out, rows = _run("fault_occlusion_gold")
    _check_common(rows, out, ())
    # 10.22 ms periods: 2 wholly dark, the partly occluded ones still detected
    assert _absent_then_back(rows, 1, "not_detected", min_after=3) == 2
    r = _ratios(rows, 1)
    assert r.size == 6 and r.mean() <= 3.0


def test_fault_saturation():
    preset, out, rows = _run("fault_saturation")
    _check_common(rows, out, (1, 2))
    for a in (1, 2):
        sat = [r for r in rows if r["agent"] == a and r["saturated"]]
        assert len(sat) >= 10, f"agent {a}: {len(sat)} windows with saturated samples"
        assert all(r["status"] == "adc_saturated" for r in sat), [r["status"] for r in sat]
        # flagged lines still carry the position (raw amplitudes -> positions.jsonl)
        assert all("est" in r for r in sat)
        st = _statuses(rows, a)
        last = max(k for k, s in enumerate(st) if s == "adc_saturated")
        assert st[last + 1:] and set(st[last + 1:]) == {"ok"}
    assert "FLAGS 0x00000001" in (out / "client.log").read_text()
    _check_model(out)
    direct = _positions_mode("fault_saturation", out)
    assert sum(d["status"] == "adc_saturated" and "x" in d for d in direct) == 30


def _positions_mode(name, out):
    """The same scenario with `psdrx run` writing the positions itself (not --raw): every line
    must equal the raw amplitudes through `psdrx solve`, which keeps the raw line's status
    (the wall clock differs between the two runs)."""
    import shutil
    preset = scenarios.get(name)
    pos_dir = out.parent / f"{out.name}-positions"
    pos_dir.mkdir(parents=True, exist_ok=True)
    for f in ("samples.bin", "config.json"):
        shutil.copy(out / f, pos_dir / f)
    rtlchain.run_chain(pos_dir, SERVER, "host", raw=False, **rtlchain.chain_args(preset))
    direct = [json.loads(l) for l in (pos_dir / "positions.jsonl").read_text().splitlines()]
    raw = [json.loads(l) for l in (out / "raw.jsonl").read_text().splitlines()]
    solved = [json.loads(l) for l in (out / "positions.jsonl").read_text().splitlines()]
    assert len(direct) == len(raw) == len(solved)
    for i, (d, r, q) in enumerate(zip(direct, raw, solved)):
        assert q["status"] == r.get("status", q["status"]), f"line {i}: solve {q} for raw {r}"
        want = {k: v for k, v in q.items() if k != "wall"}
        d = {k: v for k, v in d.items() if k != "wall"}
        assert d == want, f"line {i}: run {d} != raw + solve {want}"
    return direct


def test_fault_saturation_gold():
    preset, out, rows = _run("fault_saturation_gold")
    _check_common(rows, out, ())
    sat = [r for r in rows if r["saturated"]]
    assert len(sat) == 1 and sat[0]["status"] == "adc_saturated" and "est" in sat[0]
    st = _statuses(rows, 1)
    # a Gold-only run reads FLAGS once per period: up to 2 periods after the flash stay flagged
    last = max(k for k, s in enumerate(st) if s == "adc_saturated")
    assert last <= st.index("adc_saturated") + 2 and set(st[last + 1:]) == {"ok"}, st
    assert _ratios(rows, 1).size >= 4
    _check_model(out)


def test_fault_neighbour():
    preset, out, rows = _run("fault_neighbour")
    _, _, rows_pair = _run("fault_neighbour_pair")
    _, out_alone, rows_alone = _run("fault_neighbour_alone")
    # the stranger's leak biases the positions by millimetres (bounds below): the CRLB-level
    # accuracy holds for the baselines
    _check_common(rows, out, ())
    _check_common(rows_pair, out, (1, 2))
    _check_common(rows_alone, out_alone, (1,))
    assert set(_statuses(rows, 1)) == {"ok"} and set(_statuses(rows, 2)) == {"ok"}
    cases = [("configured 40 kHz neighbour", rows_pair, rows_alone, 1, PAIR_BOUND_MM),
             ("45 kHz stranger", rows, rows_pair, 1, STRANGER_BOUND_MM[1]),
             ("45 kHz stranger", rows, rows_pair, 2, STRANGER_BOUND_MM[2])]
    for what, a, b, agent, bound in cases:
        d = faults.displacement(a, b, agent)
        assert len(d) >= 40, (what, len(d))
        steady = max(x for _, x in d[1:])
        assert steady <= bound, f"{what} moves agent {agent} by up to {steady:.3f} mm (bound {bound})"
        assert max(x for _, x in d) <= FIRST_WINDOW_BOUND_MM, (what, agent, d[:2])
        print(f"{what}: agent {agent} displaced {np.mean([x for _, x in d[1:]]):.3f} mm mean, "
              f"{steady:.3f} mm max after the first window, {d[0][1]:.3f} mm in it")
    _check_model(out)


def test_fault_restart():
    preset, out, rows = _run("fault_restart")
    _check_common(rows, out, (1, 2))
    ev = [json.loads(l) for l in (out / "events.jsonl").read_text().splitlines()]
    assert [e["event"] for e in ev] == ["pl_reset"]
    restarts = [r for r in rows if r["agent"] is None]
    assert [r["status"] for r in restarts] == ["pl_restart"], restarts
    t_r = restarts[0]["t"]
    assert "reprogrammed" in (out / "client.log").read_text()
    for a in (1, 2):
        before = [r for r in rows if r["agent"] == a and r["segment"] == 0]
        after = [r for r in rows if r["agent"] == a and r["segment"] == 1]
        assert len(before) >= 20 and len(after) >= 25, (len(before), len(after))
        assert all(r["t"] <= t_r for r in before) and all(r["t"] > t_r for r in after)
        assert set(r["status"] for r in after) == {"ok"}
        r = _ratios(after, a)
        assert r.mean() <= 3.0, f"agent {a} after the restart: mean {r.mean():.2f} CRLB"
    direct = _positions_mode("fault_restart", out)
    assert [{k: d[k] for k in ("t", "status")} for d in direct if "agent" not in d] == \
        [{"t": t_r, "status": "pl_restart"}]
    # the ARM build under qemu-arm takes the same path (the co-simulation is lock-step in PL
    # time, so the outputs are equal line for line)
    _, out_arm, _ = _run("fault_restart", "arm")
    no_wall = lambda p: re.sub(r'"wall": [^,]*, ', "", p.read_text())  # noqa: E731
    assert no_wall(out_arm / "raw.jsonl") == no_wall(out / "raw.jsonl")
    assert (out_arm / "beats.bin").read_bytes() == (out / "beats.bin").read_bytes()


# ------------------------------------------------------------------ the scenario's fault parts
def test_scenario_occlusion_and_flash():
    """Agent.occlusions removes exactly the agent's light (linear fades of occlusion_edge_s),
    Scenario.flashes adds its level and clips at the rails; bad intervals are rejected."""
    from psdrx import scenario as sc
    base = scenarios.fault_occlusion().scenario
    a1, a2 = base.agents
    quiet = sc.Scenario(receiver=sc.Receiver(quantize=False), plane=base.plane, agents=(a1,),
                        noise=sc.Noise(snr_db=None))
    free = sc.Scenario(receiver=sc.Receiver(quantize=False), plane=base.plane,
                       agents=(sc.Agent(**{**a1.__dict__, "occlusions": ()}),),
                       noise=sc.Noise(snr_db=None))
    n = 600_000
    occ = sc.simulate(quiet, n_samples=n).adc
    ref = sc.simulate(free, n_samples=n).adc
    t = np.arange(n) / sc.FS
    vis = a1.visible(t)
    assert vis[int(0.0305 * sc.FS)] == pytest.approx(0.5, abs=1e-3)   # half way through the fade
    assert np.all(vis[(t >= 0.031) & (t < 0.054)] == 0) and np.all(vis[t < 0.03] == 1)
    # the occluded record is the free one with the agent's light scaled by vis
    dc = np.asarray(quiet.receiver.offsets())
    np.testing.assert_allclose(occ - dc, (ref - dc) * vis[:, None], atol=1e-9)
    with pytest.raises(ValueError, match="occlusions"):
        sc.simulate(sc.Scenario(agents=(sc.Agent(occlusions=((0.01, 0.0105),)),)), n_samples=10)
    fl = scenarios.fault_saturation()
    rec = sc.simulate(fl.scenario, n_samples=450_000, seed=3)
    on = slice(int(0.0401 * sc.FS), int(0.0429 * sc.FS))
    assert np.all(rec.adc[on] == 2047) and rec.n_clipped.min() > 0
    assert np.all(rec.adc[:int(0.0399 * sc.FS)] < 2047)
    with pytest.raises(ValueError, match="Flash"):
        sc.simulate(sc.Scenario(flashes=(sc.Flash(0.02, 0.01),)), n_samples=10)
