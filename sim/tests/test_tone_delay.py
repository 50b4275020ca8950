"""The tone path's delay run.tone_delay against the bit-exact tone path.

A tone whose amplitude is modulated at 50 Hz (the band-pass's group delay at +-50 Hz from the
centre is within 6 ADC samples of the centre's; a moving agent's amplitudes change slower
still) reaches the band-pass output with its envelope delayed by the CIC's and the
band-pass's group delay at the tone;
``psdrx.design.tone_delay`` predicts it and ``psdrx run`` dates each tone set at its window
end minus it (otherwise a moving agent's position lags by ~0.23 ms)."""

import numpy as np
import pytest

from psdrx.hw import tone
from psdrx import design, plan

FM = 50.0           # envelope modulation [Hz]


def _measured_delay(p, coefs, band, f0, n=800_000, fs=plan.FS_HZ):
    t = np.arange(n) / fs
    a = 600.0 * (1.0 + 0.5 * np.sin(2 * np.pi * FM * t))
    x = np.round(a * np.sin(2 * np.pi * f0 * t + 0.4)).astype(np.int16)
    x = np.repeat(x[:, None], p.nch, axis=1)
    y = tone.run_tone_path(x, p, coefs, hop=40, k=1)["y"][:, band, 0].astype(np.float64)
    # envelope^2: y^2 over 40 decimated samples (100 us: whole periods of 40 .. 80 kHz), a
    # moving average dated at its centre; decimated sample j ends at ADC sample (j+1) R - 1
    L = 40
    e = np.convolve(y * y, np.ones(L) / L, mode="valid")
    j = np.arange(e.shape[0]) + (L - 1) / 2.0
    tj = ((j + 1) * p.decim - 1) / fs
    # settled, three whole modulation periods inside the data, the envelope's mean removed
    keep = (tj > 0.010) & (tj <= 0.010 + 3 / FM)
    assert tj[-1] > 0.010 + 3 / FM
    ek = e[keep] - e[keep].mean()
    w = 2 * np.pi * FM
    # the FM component of a^2 has phase 0 at t = 0; the output's lags by w * delay
    cs = np.sum(ek * np.cos(w * tj[keep]))
    sn = np.sum(ek * np.sin(w * tj[keep]))
    return -np.arctan2(cs, sn) / w * fs                # ADC samples


@pytest.mark.parametrize("band", [0, 1, 3])
def test_tone_delay_matches_the_bit_exact_path(band):
    p = tone.ToneHwParams()
    coefs = design.bank_coefs(p)
    f0 = plan.TONES_HZ[band]
    d = design.tone_delay(p, coefs, plan.TONES_HZ)
    got = _measured_delay(p, coefs, band, f0)
    # 1.5 us (the group delay at +-FM is 6 samples above the centre's)
    assert abs(got - d[band]) < 15.0, (band, got, d[band])
    assert 2200 < d[band] < 2400          # ~0.23 ms: not negligible for a moving agent


def test_tone_delay_rejects_a_wrong_plan():
    p = tone.ToneHwParams()
    with pytest.raises(ValueError):
        design.tone_delay(p, design.bank_coefs(p), (40e3, 50e3))
