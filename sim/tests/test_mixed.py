"""Tone and Gold agents on one receiver (psdrx.bench.mixed, docs/tone_path.md "Tones beside
Gold codes"), short: inside the code's BPSK spectrum a strong code blinds a strong tone and
the tone the code; with the tone on the carrier's second harmonic and the noise reference on
its third both are at their bounds."""
import pytest

from psdrx.bench import mixed


def _ratios(res):
    return {a["agent"]: a["ratio"] for a in res["agents"]}


@pytest.mark.parametrize("harmonic", [False, True])
def test_tone_beside_code(harmonic):
    kw = dict(tones_hz=(100e3, 50e3, 60e3, 80e3), noise_hz=150e3) if harmonic else {}
    res = mixed.case([0, 5], duration_s=0.12, **kw)
    assert res["clipped"] == 0
    r = _ratios(res)
    tone = r[next(k for k in r if k.startswith("tone"))]
    gold = r["Gold #200 strong"]
    assert all(a["lost"] == 0 and a["lines"] > 0 for a in res["agents"])
    if harmonic:
        assert tone < 1.5 and gold < 2.0, r
    else:
        assert tone > 30 and gold > 10, r


def test_gold_leak_is_small_on_the_carrier_harmonic_only():
    """psdrx.design.gold_leak: a code leaks thousands of times less into a band on the
    carrier's harmonic (100 kHz) than into one in its main lobe (40 kHz); one column per slot
    up to the highest in use, one row per tone band."""
    from psdrx import design
    agents = [{"id": 1, "band": 0}, {"id": 2, "gold_slot": 1, "gold_code": 7}]
    leak = {}
    for f in (100e3, 40e3):
        run = {"window_ms": 10, "hop_ms": 1, "noise_band": True, "gold_n": 9, "agents": agents}
        run.update(design.run_coefs((f, 50e3, 60e3, 80e3), 150e3 if f == 100e3 else 70e3))
        g = design.gold_leak(run)
        assert len(g) == 4 and all(len(row) == 2 and row[0] == 0.0 for row in g)
        leak[f] = g[0][1]
    assert 0 < leak[100e3] < 1e-5 and leak[40e3] > 1e-4
    assert leak[40e3] > 1000 * leak[100e3]
