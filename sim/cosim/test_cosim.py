"""Short co-simulations through the whole chain (run by `make test-cosim`, part of `make test`).

scenario simulator -> ADC pins of the Verilator model of psdrx_top -> AXI4-Lite -> the psdrx
application over sock: (host build, and the ARM build under qemu-arm) -> positions, checked:
  1. the RTL chain equals the bit-exact model chain word for word (raw amplitudes) and line for
     line (positions through the same `psdrx solve`);
  2. the ARM binary under qemu-arm drives the PL exactly as the host build does;
  3. the RTL chain stays within the stated tolerance of the float reference receiver
     (psdrx.reference): every position within 2 CRLB, the median within 0.5 CRLB (the two
     chains filter the same noise through different filters, so they differ by a fraction of
     the noise-limited error; the largest difference is the first Gold period after the enable,
     while the RTL's block DC estimate starts up);
  4. the positions are within 4 CRLB of the ground truth on average (the noise limit; two tones
     10 kHz apart are orthogonal, one Gold code has no multi-access interference).
"""

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from psdrx import design, reference
from psdrx.demo import rtlchain, evaluate, modelchain, scenarios

TOP = Path(__file__).resolve().parents[2]
SERVER = Path(os.environ.get("PSDRX_COSIM", TOP / "build" / "cosim" / "psdrx_cosim"))
OUT = TOP / "build" / "cosim-test"
SHIPPED = TOP / "sw_arm" / "deploy" / "config.example.json"


def _run(name, client):
    if not SERVER.is_file():
        raise FileNotFoundError(f"{SERVER} missing: run `make cosim-build`")
    preset = scenarios.get(name)
    out = OUT / f"{name}-{client}"
    rtlchain.write_inputs(preset, out, seed=7)
    rtlchain.run_chain(out, SERVER, client)
    return preset, out


@pytest.fixture(scope="module")
def tone_host():
    return _run("short_tone", "host")


@pytest.fixture(scope="module")
def gold_host():
    return _run("short_gold", "host")


def _lines(path):
    return [json.loads(l) for l in Path(path).read_text().splitlines() if l.strip()]


def _expected_sets(preset, out):
    cfg = json.loads((out / "config.json").read_text())
    beats = modelchain.read_beats(out / "beats.bin")
    return cfg, beats


@pytest.mark.parametrize("which", ["tone", "gold"])
def test_rtl_equals_bit_exact_model(which, tone_host, gold_host):
    preset, out = tone_host if which == "tone" else gold_host
    r = modelchain.compare(out)
    assert r["n_rtl"] > 0, "no result from the RTL chain"
    assert r["n_missing"] == 0, f"RTL results the model does not produce: {r['missing']}"
    assert r["n_mismatch"] == 0, f"first differing result sets: {r['mismatches']}"
    assert r["n_equal"] == r["n_rtl"] == r["n_model"], r
    if which == "gold":
        # psdrx run's grid tracking loop moved the RTL's grid, as psdrx.calib.GridTracker on
        # the model moves it (the application answered every period within the next)
        cfg, beats = _expected_sets(preset, out)
        drops = modelchain.gold_drops(_lines(out / "raw.jsonl"), cfg)
        assert sum(drops.values()) > 0, drops
        own = modelchain.gold_raw(beats, cfg)[1]
        assert [p.slipped for p in own][:len(drops) + 1] == \
            [sum(v for k, v in drops.items() if k <= i) for i in range(len(drops) + 1)]
    # positions: the model's amplitudes through the same solver give the same lines
    model, _ = modelchain.model_raw_lines(out, with_dt=True)

    def line(l):
        m = model[(l["agent"], l["t"])]
        v, dt = m if isinstance(m, tuple) else (m, None)    # Gold: amplitudes and dt
        d = {**{k: l[k] for k in ("seq", "set", "t", "wall", "agent")}, "v": v}
        if dt is not None:
            d["dt"] = dt
        return json.dumps(d) + "\n"
    raw = "".join(line(l) for l in _lines(out / "raw.jsonl"))
    got = _lines(out / "positions.jsonl")
    want = rtlchain.solve_lines(raw, out / "config.json")
    assert [g["status"] for g in got] == ["ok"] * len(got)
    for i, (g, w) in enumerate(zip(got, want)):
        assert g == w, f"position line {i} differs: RTL {g} model {w}"


def test_tcp_transport_drives_the_pl_like_the_unix_socket(tone_host):
    """sock:tcp: (the emulated board's way to the model) gives the same session as sock:PATH."""
    preset, out_host = tone_host
    out = OUT / "short_tone-tcp"
    rtlchain.write_inputs(preset, out, seed=7)
    rtlchain.run_chain(out, SERVER, "host", transport="tcp")
    assert "listening on tcp 127.0.0.1:" in (out / "server.log").read_text()
    assert _no_wall(out / "raw.jsonl") == _no_wall(out_host / "raw.jsonl")
    assert (out / "beats.bin").read_bytes() == (out_host / "beats.bin").read_bytes()


def _no_wall(path):
    """A run's lines, equal line for line between two runs of the same session but for the
    wall clock of each set."""
    return re.sub(r'"wall": [^,]*, ', "", Path(path).read_text())


def test_arm_client_drives_the_pl_like_the_host(tone_host):
    _, out_host = tone_host
    _, out_arm = _run("short_tone", "arm")
    assert _no_wall(out_arm / "raw.jsonl") == _no_wall(out_host / "raw.jsonl")
    assert (out_arm / "beats.bin").read_bytes() == (out_host / "beats.bin").read_bytes()


def _float_tone(out, cfg, beats):
    run = cfg["run"]
    hop = int(round(run["hop_ms"] * 1e-3 * evaluate.FS))
    win = int(round(run["window_ms"] * 1e-3 * evaluate.FS))
    preset_tones = scenarios.get("short_tone").run
    tc = reference.ToneConfig(freqs_hz=preset_tones.tones, decim=25, bw_hz=2000.0, order=4,
                             window=win, hop=hop, noise_hz=preset_tones.noise_hz)
    amp = reference.tone_amplitudes(beats, tc)["amp"]
    k = win // hop
    delay = modelchain.set_delay(run)
    lines = []
    for j in range(amp.shape[0]):
        for a in run["agents"]:
            # the same set as the application's line: window end minus the set's delay
            t = modelchain.tone_time(j + 1, k, hop, delay)
            lines.append({"t": t, "agent": a["id"], "v": [float(x) for x in amp[j, a["band"]]]})
    return lines


def _float_gold(out, cfg, beats):
    """The float reference receiver on the RTL's periods: each starts where the PL's grid
    put it (the samples the grid dropped before it, from the run's raw lines)."""
    run = cfg["run"]
    n = run["gold_n"]
    P = ((1 << n) - 1) * 200
    drops = modelchain.gold_drops(_lines(out / "raw.jsonl"), cfg) or {}
    lines = []
    slipped = 0
    for j in range(len(beats) // P):
        slipped += drops.get(j, 0)
        if (j + 1) * P + slipped > len(beats):
            break
        for a in run["agents"]:
            g = reference.gold_correlate(beats, reference.GoldConfig(codes=((n, a["gold_code"]),),
                                                                   skip=j * P + slipped))
            lines.append({"t": ((j + 1) * P + slipped) / evaluate.FS, "agent": a["id"],
                          "v": [float(x) for x in g["peak"][0]]})
    return lines


@pytest.mark.parametrize("which", ["tone", "gold"])
def test_rtl_within_tolerance_of_float_reference(which, tone_host, gold_host):
    preset, out = tone_host if which == "tone" else gold_host
    cfg, beats = _expected_sets(preset, out)
    ref = (_float_tone if which == "tone" else _float_gold)(out, cfg, beats)
    raw = "".join(json.dumps(l) + "\n" for l in ref)
    fl = {(p["agent"], round(p["t"], 9)): p for p in rtlchain.solve_lines(raw, out / "config.json")}
    ev = evaluate.evaluate(out, preset)
    ratios = []
    for row in ev["rows"]:
        q = fl.get((row["agent"], round(row["t"], 9)))
        assert q is not None and q["status"] == "ok", f"no float reference for {row}"
        d = np.linalg.norm(np.array(row["est"]) - np.array([q["x"], q["y"], q["z"]]))
        ratios.append(d / row["crlb_mm"])
    assert ratios, "nothing compared"
    assert max(ratios) <= 2.0, f"RTL vs float reference: max {max(ratios):.2f} CRLB"
    assert np.median(ratios) <= 0.5, f"RTL vs float reference: median {np.median(ratios):.2f} CRLB"


@pytest.mark.parametrize("which,bound", [("tone", 4.0), ("gold", 4.0)])
def test_positions_near_truth(which, bound, tone_host, gold_host):
    preset, out = tone_host if which == "tone" else gold_host
    ev = evaluate.evaluate(out, preset)
    r = np.array([row["err_mm"] / row["crlb_mm"] for row in ev["rows"]])
    assert r.size and np.mean(r) <= bound, f"mean error {np.mean(r):.2f} CRLB"


def test_shipped_config_gives_positions():
    """The config `make deploy` installs, unchanged, against the RTL: short_tone's agents on
    50 and 80 kHz (bands 1 and 3 of the default plan: agents 2 and 4 of the shipped config) get
    `ok` positions near the truth on every line; bands 0 and 2, where nobody emits, get
    `no_signal` (evaluate.shipped_config_problems). The PL starts from reset, so the band-pass
    words must come from the config."""
    if not SERVER.is_file():
        raise FileNotFoundError(f"{SERVER} missing: run `make cosim-build`")
    preset = scenarios.get("short_tone")
    out = OUT / "shipped-config"
    rtlchain.write_inputs(preset, out, seed=7)
    shutil.copyfile(SHIPPED, out / "config.json")
    # positions written by `psdrx run` itself, as the installed service does
    rtlchain.run_chain(out, SERVER, "host", raw=False)
    pos = _lines(out / "positions.jsonl")
    problems = evaluate.shipped_config_problems(out, pos)
    assert not problems, problems


def test_shipped_config_coefs_are_the_designers():
    """The shipped run.tone_coefs, noise_k, tone_leak and tone_delay are the designer's defaults."""
    want = design.run_coefs()
    have = json.loads(SHIPPED.read_text())["run"]
    for key in ("tone_coefs", "tone_delay"):
        assert have[key] == want[key], key
    # floating-point sums over a frequency grid: the last digit depends on the machine's SIMD
    for key in ("noise_k", "tone_leak"):
        np.testing.assert_allclose(have[key], want[key], rtol=1e-12, atol=0, err_msg=key)


@pytest.mark.parametrize("leak,noise_band", [(True, True), (True, False), (False, False)])
def test_tone_band_holding_only_gold_leakage_is_no_signal(leak, noise_band):
    """A configured tone agent absent beside a Gold agent (50 dB SNR): with run.gold_leak
    every tone line after the first Gold period is no_signal, with or without the noise
    reference; without either the code's leakage passes as a position. The statuses of
    psdrx run (RTL chain) equal the model's rule (modelchain.tone_raw_status) line by line."""
    if not SERVER.is_file():
        raise FileNotFoundError(f"{SERVER} missing: run `make cosim-build`")
    preset = scenarios.gold_leak_absent_tone(leak=leak, noise_band=noise_band)
    out = OUT / preset.name
    rtlchain.write_inputs(preset, out, seed=7)
    cfg = json.loads((out / "config.json").read_text())
    assert ("gold_leak" in cfg["run"]) == leak
    rtlchain.run_chain(out, SERVER, "host", raw=False)
    got = [l for l in _lines(out / "positions.jsonl") if l.get("agent") == 1]
    beats = modelchain.read_beats(out / "beats.bin")
    g = modelchain.gold_raw(beats, cfg)[0]
    want = modelchain.tone_raw_status(beats, cfg, g)
    assert [round(l["t"], 9) for l in got] == [round(t, 9) for t, *_ in want]
    assert [l["status"] for l in got] == [st or "ok" for *_, st in want]
    first_gold = min(t for t, _, _, det, _ in g if det)
    after = [l["status"] for l in got if l["t"] > first_gold + 0.002]
    assert after
    if leak:
        assert set(after) == {"no_signal"}, after
    else:
        assert "ok" in after, "without a noise floor the code's leakage passes as a signal"
