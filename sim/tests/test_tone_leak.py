"""Cross-band leakage of the tone bank (run.tone_leak) and its unmixing (psdrx.calib.tone_unmix).

A tone 10 kHz from a 2 kHz band (order 4) still puts about 1e-4 of its power into it.  The
noise-reference band at 70 kHz sits between the 60 and 80 kHz tones, so at 30 dB SNR per
sample it measures mostly them, and the floor the application subtracts from each tone band
carries the other agents' electrode split: a position bias of ~0.07 mm per agent at 2.7 m
(the triangle of the demo).  ``psdrx.design.tone_leak`` predicts the leakage from the
quantised filters; the application inverts it (sw_arm/src/run.c, psdrx_tone_unmix)."""

import math

import numpy as np
import pytest

from psdrx import calib, design
from psdrx.hw import tone
from psdrx.plan import FS_HZ as FS


def test_tone_leak_matches_the_bit_exact_path():
    """One pure tone per band through the bit-exact tone path: every band's mean square over
    that of the tone's own band is the designer's leakage entry."""
    p = tone.ToneHwParams()
    coefs = design.bank_coefs(p)
    leak = design.tone_leak(p, coefs, (40e3, 50e3, 60e3, 80e3))
    assert leak.shape == (p.nbt, p.nbands)
    np.testing.assert_array_equal(np.diag(leak[:p.nbands]), 1.0)
    n = 400_000
    t = np.arange(n) / FS
    for j, f in enumerate((40e3, 50e3, 60e3, 80e3)):
        x = np.round(1500.0 * np.sin(2 * np.pi * f * t + 0.3))
        adc = np.repeat(x[:, None], 4, axis=1).astype(np.int16)
        y = tone.run_tone_path(adc, p, coefs, hop=400, k=10)["y"][4000:].astype(float)
        ms = np.mean(y * y, axis=(0, 2))
        measured = ms / ms[j]
        for b in range(p.nbt):
            if leak[b, j] > 1e-5:      # the 10 kHz neighbours: within 3 %
                assert measured[b] == pytest.approx(leak[b, j], rel=0.03), (b, j)
            else:                      # 20 kHz and more away: below 2e-5 both
                assert measured[b] < 2e-5 and leak[b, j] < 2e-5, (b, j)
    # the noise band between 60 and 80 kHz is the one that sees two tones
    assert leak[p.nbands, 2] > 5e-5 and leak[p.nbands, 3] > 5e-5


def test_unmix_without_leak_is_the_floor_subtraction_bit_for_bit():
    k = [1.2200595867904946, 1.1580933813438115, 1.0830012894881726, 0.9089878845144375]
    U = calib.tone_unmix(None, k)
    rng = np.random.default_rng(3)
    for _ in range(200):
        ss = [float(v) for v in rng.integers(0, 1 << 50, size=5)]
        out = calib.unmix_tone(U, ss)
        for b in range(4):
            assert out[b] == ss[b] - k[b] * ss[4]
        assert out[4] == ss[4]
    U4 = calib.tone_unmix(None, k, use_noise=False)
    assert U4 == [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]


def test_unmix_inverts_the_leakage_model():
    r = design.run_coefs()
    leak, k = np.array(r["tone_leak"]), np.array(r["noise_k"])
    M = np.zeros((5, 5))
    M[:, :4] = leak
    M[:4, 4] = k
    M[4, 4] = 1.0
    U = np.array(calib.tone_unmix(leak.tolist(), k.tolist()))
    np.testing.assert_allclose(U @ M, np.eye(5), atol=1e-15)
    S = np.array([4e6, 0.0, 9e6, 2.5e6, 37.0])        # three tones, an empty band, the floor
    np.testing.assert_allclose(calib.unmix_tone(U.tolist(), list(M @ S)), S, rtol=1e-12,
                               atol=1e-7)
    Un = np.array(calib.tone_unmix(leak.tolist(), k.tolist(), use_noise=False))
    np.testing.assert_allclose(Un @ leak[:4], np.eye(4), atol=1e-15)


@pytest.mark.parametrize("bad, msg", [
    ([[1.0, 0.0], [0.0, 1.0]], "rows of"),
    ([[1.0, 0.0], [0.0, 1.0], [0.0]], "rows of"),
])
def test_unmix_rejects_a_wrong_shape(bad, msg):
    with pytest.raises(ValueError, match=msg):
        calib.tone_unmix(bad, [1.0, 1.0])


def test_unmix_rejects_a_matrix_far_from_the_identity():
    # reference-band pivot 1 - 0.01 * 100 = 0
    with pytest.raises(ValueError, match="small perturbation"):
        calib.tone_unmix([[1.0, 0.0], [0.0, 1.0], [0.0, 0.01]], [1.0, 100.0])


def test_unmixing_removes_the_multi_tone_bias():
    """Noise-free: the floor subtraction alone leaves each agent 0.05 .. 0.09 mm off (the
    other agents' tones in the noise-reference band); with run.tone_leak < 5 um."""
    from psdrx.bench.excess import tone_case
    without = tone_case(duration_s=0.03, unmix=False, noise=False)["bias_mm"]
    with_ = tone_case(duration_s=0.03, unmix=True, noise=False)["bias_mm"]
    assert len(without) == 3 and all(b > 0.04 for b in without.values()), without
    assert all(b < 0.005 for b in with_.values()), with_
    assert math.isfinite(sum(with_.values()))
