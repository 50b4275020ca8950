"""The noise-floor factors run.noise_k against the bit-exact tone path on white ADC noise.

The CIC (order 3, decimation 25) colours white ADC noise: the noise power a tone band sees
differs from the noise-reference band's by its droop (1.22x at 40 kHz against 70 kHz), which
``psdrx.design.noise_k`` predicts and the application applies before subtracting the floor.
The float receiver's boxcar decimator keeps white noise white (factors 1)."""

import numpy as np

from psdrx import reference
from psdrx.hw import tone
from psdrx import design


def test_noise_k_matches_the_bit_exact_path_on_white_noise():
    p = tone.ToneHwParams()
    coefs = design.bank_coefs(p)
    k = design.noise_k(p, coefs)
    rng = np.random.default_rng(7)
    x = np.round(rng.normal(0.0, 60.0, size=(2_000_000, 4))).astype(np.int16)
    out = tone.run_tone_path(x, p, coefs, hop=400, k=10)
    y = out["y"][2000:].astype(np.float64)          # (M, nbt, 4) after the filters settle
    power = np.mean(y * y, axis=(0, 2))             # per band, all channels
    measured = power[:p.nbands] / power[p.nbands]
    # 0.195 s of 2 kHz bands per channel, 4 channels: ~2.5 % standard error per ratio
    np.testing.assert_allclose(measured, k, rtol=0.08)
    # and the factors are far from 1 where the droop differs: 1 would be a wrong floor
    assert k[0] > 1.15 and k[3] < 0.95
    assert np.all(np.abs(measured[[0, 3]] - 1.0) > 0.08)


def test_float_receiver_noise_k_is_one_for_the_boxcar():
    np.testing.assert_allclose(reference.ToneConfig().noise_k(), 1.0, atol=1e-9)
