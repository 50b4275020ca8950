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
