"""Unit tests of the integer tone-path model (psdrx.hw.tone) and its coefficient designer.

The float comparisons here are the documented tolerances of docs/tone_path.md:
quantised response within 0.01 dB of the designed one in the pass band and within 0.05 dB
wherever the designed response is above -80 dB; the normal-form design within 0.5 dB of
scipy's Butterworth band-pass over f0 +- bw; the whole integer chain within 0.05 % of the
float reference receiver's amplitudes.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import signal

from psdrx.hw import tone
from psdrx import design, plan

P = tone.ToneHwParams()
FS_DEC = P.fs_dec()
BANDS = list(plan.TONES_HZ) + [plan.NOISE_HZ]


@pytest.mark.parametrize("f0", BANDS)
def test_quantised_response_matches_design(f0):
    w = design.design_bandpass(f0, 2000.0, 4, FS_DEC, P.cw, P.cfrac, P.lct_w)
    e = design.response_error_db(w, f0, 2000.0, FS_DEC, 4, P.cfrac)
    assert e["passband_db"] < 0.01, e
    assert e["above_m80_db"] < 0.05, e
    assert abs(e["peak_db"]) < 0.01, e
    assert design.state_headroom(w, P.cfrac) < 1.05   # states never exceed the output peak


@pytest.mark.parametrize("f0", BANDS)
def test_design_close_to_butterworth(f0):
    w = design.design_bandpass(f0, 2000.0, 4, FS_DEC, P.cw, P.cfrac, P.lct_w)
    sos_b = signal.butter(2, [f0 - 1000, f0 + 1000], btype="bandpass", fs=FS_DEC, output="sos")
    f = np.linspace(f0 - 2000, f0 + 2000, 201)
    _, hb = signal.sosfreqz(sos_b, worN=f, fs=FS_DEC)
    _, hq = signal.sosfreqz(design.words_to_sos(w, P.cfrac), worN=f, fs=FS_DEC)
    assert np.max(np.abs(20 * np.log10(np.abs(hq) / np.abs(hb)))) < 0.5


def test_design_rejects_bad_bands():
    with pytest.raises(ValueError):
        design.design_bandpass(199e3, 4000.0, 4, FS_DEC)          # above fs/2
    with pytest.raises(ValueError):
        design.design_bandpass(50e3, 2000.0, 3, FS_DEC)           # odd order
    with pytest.raises(ValueError):
        design.design_bandpass(50e3, 5.0, 4, FS_DEC, lct_w=12)    # too narrow for LCT_W
    with pytest.raises(ValueError):
        tone.coef_writes(P, np.zeros((P.nbt, P.nsec, 4), dtype=np.int64) + (1 << 20))


def test_quant_state_against_python_ints():
    rng = np.random.default_rng(0)
    acc = np.concatenate([rng.integers(-(1 << 40), 1 << 40, 5000),
                          rng.integers(-(1 << 29), 1 << 29, 5000), np.arange(-70000, 70000, 7)])
    q = tone.quant_state(acc, 16, 12)
    for a, v in zip(acc.tolist(), q.tolist()):
        if -(1 << 28) <= a < (1 << 28):
            exp = int(a / 65536)                        # truncation toward zero
        else:
            exp = int(np.sign(a)) * ((abs(a) + 32768) >> 16)
        assert v == exp, (a, v, exp)


def test_cic_matches_convolution():
    rng = np.random.default_rng(1)
    p = tone.ToneHwParams(decim=7, cic_order=4)
    x = rng.integers(-2048, 2048, size=(700, 3))
    y, sat = tone.cic_decimate(x, p)
    h = np.ones(p.decim, dtype=np.int64)
    for _ in range(p.cic_order - 1):
        h = np.convolve(h, np.ones(p.decim, dtype=np.int64))
    h = np.concatenate([np.zeros(p.cic_order - 1, dtype=np.int64), h])   # registered chain delay
    full = np.stack([np.convolve(x[:, c], h)[:len(x)] for c in range(3)], axis=1)
    ref = full[p.decim - 1::p.decim] >> p.cic_shift
    assert np.array_equal(y, ref) and not sat.any()


def test_sumsq_windows_brute_force():
    rng = np.random.default_rng(2)
    y = rng.integers(-1000, 1000, size=(53, 2, 3))
    res, m_end = tone.sumsq_windows(y, 4, 3)
    for s, m in enumerate(m_end):
        assert np.array_equal(res[s], (y[m - 11:m + 1] ** 2).sum(axis=0))
    assert len(res) == 53 // 4 - 3 + 1


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2 ** 31), bw=st.floats(1000.0, 20000.0), f0=st.floats(15e3, 150e3),
       nsec=st.integers(1, 3))
def test_zero_input_decays_to_exactly_zero(seed, bw, f0, nsec):
    """Property: any state (up to full scale) with zero input reaches exactly 0."""
    p = tone.ToneHwParams(nbands=1, nch=2, nsec=nsec)
    rng = np.random.default_rng(seed)
    c = np.stack([design.design_bandpass(f, bw, 2 * nsec, FS_DEC, p.cw, p.cfrac, p.lct_w)
                  for f in (f0, f0 * 1.1)])
    lim = 1 << (p.sw - 2)
    st_ = tone.IirState([rng.integers(-lim, lim, size=(2, 2)) for _ in range(nsec)],
                        [rng.integers(-lim, lim, size=(2, 2)) for _ in range(nsec)])
    xd = np.zeros((5000, 2), dtype=np.int64)
    y, _, st_ = tone.iir_bank(xd, p, c, state=st_)
    assert all(np.all(v == 0) for v in st_.s1 + st_.s2), "state did not decay to zero"
    assert np.all(y[-1] == 0)


def test_chain_matches_float_receiver():
    """Integer chain amplitudes vs the float reference (boxcar + scipy Butterworth): the
    ratio between channels agrees to 0.05 % (common gains cancel in the impact point)."""
    from psdrx import reference, scenario

    x = scenario.quick_record("tone", n_samples=110_000, snr_db=None, seed=1, freqs=(50e3,),
                              impact_mm=((2.0, -1.0),))
    coefs = design.bank_coefs(P)
    out = tone.run_tone_path(np.asarray(x, dtype=np.int64), P, coefs, 400, 10)
    ms = out["res"][1, 1].astype(float)                     # band 50 kHz, second window
    cfg = reference.ToneConfig(window=100_000, hop=10_000)
    ref = reference.tone_amplitudes(x, cfg)["amp_raw"][1, 1]
    a = np.sqrt(ms)
    assert np.max(np.abs((a / a.sum()) / (ref / ref.sum()) - 1)) < 5e-4


def test_latency_and_schedule_budget():
    assert P.latency_cycles <= 100
    assert P.cycles_per_dec_sample <= 10 * P.decim      # keeps up with 10 MS/s at 100 MHz


@pytest.mark.parametrize("case", ["default", "saturating", "lanes_2d", "nsec3_commit"])
def test_native_iir_bank_equals_numpy_reference(case):
    """The compiled time loop (psdrx.hw.native) against the numpy reference loop, word for
    word: outputs, overflow flags and the carried state, also across a coefficient commit,
    a split call and state words driven into the clamp."""
    rng = np.random.default_rng(11)
    p, commit = P, None
    if case == "default":
        xd = rng.integers(-(1 << 17), 1 << 17, size=(1200, p.nch))
        c = design.bank_coefs(p)
    elif case == "saturating":
        p = tone.ToneHwParams(sw=20, dw=16)
        xd = rng.integers(-(1 << 19), 1 << 19, size=(1200, p.nch))
        c = design.bank_coefs(p) * 2
    elif case == "lanes_2d":
        p = tone.ToneHwParams(nch=3)
        xd = rng.integers(-(1 << 16), 1 << 16, size=(800, 2, p.nch))
        c = design.bank_coefs(p)
    else:
        p = tone.ToneHwParams(nsec=3, nbands=2)
        xd = rng.integers(-(1 << 16), 1 << 16, size=(1000, p.nch))
        c0 = design.bank_coefs(p, tones_hz=(40e3, 50e3))
        c1 = design.bank_coefs(p, tones_hz=(45e3, 60e3))
        c, commit = [c0, c1], [0, 567]
    ref = tone.iir_bank(xd, p, c, commit, native=False)
    got = tone.iir_bank(xd, p, c, commit, native=True)
    assert np.array_equal(ref[0], got[0]) and np.array_equal(ref[1], got[1])
    assert all(np.array_equal(a, b) for a, b in zip(ref[2].s1 + ref[2].s2, got[2].s1 + got[2].s2))
    if case == "saturating":
        assert ref[1].any()                     # the clamp was exercised
    # a split call carries the state: same words as one call
    c_one = c if commit is None else c[0]
    h = xd.shape[0] // 3
    y1, o1, st_ = tone.iir_bank(xd[:h], p, c_one, native=True)
    y2, o2, _ = tone.iir_bank(xd[h:], p, c_one, state=st_, native=True)
    whole = tone.iir_bank(xd, p, c_one, native=False)
    assert np.array_equal(np.concatenate([y1, y2]), whole[0])
    assert np.array_equal(np.concatenate([o1, o2]), whole[1])
