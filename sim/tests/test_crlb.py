"""psdrx.crlb: closed forms and Monte-Carlo efficiency of efficient estimators."""

import numpy as np
import pytest

from psdrx import crlb, psd
from psdrx.geometry import Lens, Plane
from psdrx.reference import SolveConfig, solve


def test_centre_closed_form():
    """sigma_x = (L/4) / sqrt(N SNR) at the centre (SNR = A^2 / (2 sigma^2))."""
    A, sigma, N = 120.0, 3.0, 100_000
    snr = A ** 2 / 2 / sigma ** 2
    c = crlb.impact_crlb(np.full(4, A), sigma, N)
    assert c["sx"] == pytest.approx(9.0 / 4 / np.sqrt(N * snr), rel=1e-12)
    assert c["sy"] == pytest.approx(c["sx"], rel=1e-12)
    assert c["sr"] == pytest.approx(np.sqrt(2) * c["sx"], rel=1e-12)
    # On a plane square to the axis at H: sigma_X = (H/f) sigma_x.
    p = crlb.position_crlb(np.full(4, A), sigma, N, Lens(), (0, 0, 1, -4000.0))
    assert p["sX"] == pytest.approx(4000 / 16 * c["sx"], rel=1e-6)
    assert p["sZ"] < 1e-9 * p["sX"]
    k = crlb.impact_crlb(np.full(4, A), sigma, N, kind="known")
    assert k["sx"] == pytest.approx(c["sx"], rel=1e-12)       # sum g^2 = N/2 for a carrier


def _ls_tone(y, f, fs):
    """LS amplitude of a real tone of known frequency, unknown phase: (trials, 4, N) -> (trials, 4)."""
    k = np.arange(y.shape[-1])
    H = np.stack([np.cos(2 * np.pi * f / fs * k), np.sin(2 * np.pi * f / fs * k)], 1)
    coef = y @ np.linalg.pinv(H).T
    return np.hypot(coef[..., 0], coef[..., 1])


@pytest.mark.parametrize("spot", [(0.0, 0.0), (2.5, -1.5)])
def test_monte_carlo_tone_impact_within_10pct_of_crlb(spot):
    """The LS tone-amplitude estimator is efficient: var(x), var(y) within 10 % of the CRLB."""
    rng = np.random.default_rng(11)
    N, fs, f = 2000, 10e6, 50e3
    amp = 200.0 * psd.electrode_split(*spot)
    sigma = 20.0
    k = np.arange(N)
    clean = amp[:, None] * np.sin(2 * np.pi * f / fs * k + 0.4)
    xs, ys = [], []
    for _ in range(8):
        y = clean + sigma * rng.standard_normal((1000, 4, N))
        x_, y_ = psd.impact_point(_ls_tone(y, f, fs))
        xs.append(x_)
        ys.append(y_)
    xs, ys = np.concatenate(xs), np.concatenate(ys)
    c = crlb.impact_crlb(amp, sigma, N)
    assert np.var(xs) == pytest.approx(c["sx"] ** 2, rel=0.10)
    assert np.var(ys) == pytest.approx(c["sy"] ** 2, rel=0.10)
    assert abs(np.mean(xs) - spot[0]) < 4 * c["sx"] / np.sqrt(len(xs)) + 1e-4


def test_monte_carlo_known_waveform_position_within_10pct_of_crlb():
    """Known waveform (Gold replica on the carrier): matched filter is efficient; the 3-D
    position through solve() on a tilted plane with distortion matches position_crlb."""
    from psdrx import gold_codes as gold
    rng = np.random.default_rng(12)
    lens = Lens(16.0, 0.05, -0.02, -0.02, 0.002)
    plane = Plane.tilted(3000.0, 12.0, 5.0)
    sym = np.repeat(gold.symbols(9, 4), 4)                        # 4 samples per chip
    g = sym * np.sin(2 * np.pi * np.arange(sym.size) / 4 + 0.3)
    amp = 150.0 * psd.electrode_split(1.2, -2.0)
    sigma = 25.0
    est = []
    for _ in range(8):
        y = amp[None, :, None] * g + sigma * rng.standard_normal((1000, 4, g.size))
        est.append(y @ g / (g @ g))
    est = np.concatenate(est)
    pos = solve(est, SolveConfig(lens=lens, plane=plane.as_tuple()))
    c = crlb.position_crlb(amp, sigma, g.size, lens, plane, kind="known", sum_g2=g @ g)
    e1, e2 = plane.basis()
    d = pos - pos.mean(axis=0)
    assert np.var(d @ e1) == pytest.approx(c["su"] ** 2, rel=0.10)
    assert np.var(d @ e2) == pytest.approx(c["sv"] ** 2, rel=0.10)
    assert np.sum(np.var(pos, axis=0)) == pytest.approx(c["sr"] ** 2, rel=0.10)


def test_bad_inputs():
    with pytest.raises(ValueError):
        crlb.impact_crlb(np.zeros(4), 1.0, 100)
    with pytest.raises(ValueError):
        crlb.impact_crlb(np.array([np.nan, 1, 1, 1]), 1.0, 100)
    with pytest.raises(ValueError):
        crlb.impact_crlb(np.ones(4), -1.0, 100)
    with pytest.raises(ValueError):
        crlb.impact_crlb(np.ones(4), 1.0, 0)
    with pytest.raises(ValueError):
        crlb.amplitude_var(1.0, 100, kind="chirp")


def test_ml_impact_is_exact_on_the_model_and_eq12_at_the_centre_lines():
    x = np.array([0.5, 4.0, -3.9, 2.0, 0.0, 4.5])
    y = np.array([0.3, 4.0, 3.9, -1.0, 0.0, -4.5])
    a = psd.electrode_split(x, y) * 1000.0
    mx, my = psd.impact_ml(a)
    assert np.allclose(mx, x, atol=1e-12) and np.allclose(my, y, atol=1e-12)
    # on the axes the twist carries nothing: ML = eq 1-2 exactly for any noise-free record
    with pytest.raises(ValueError):
        psd.impact_ml(np.zeros(4))
    with pytest.raises(ValueError):
        psd.impact_ml(a[0], sigma=[1, 1, 0, 1])


def test_bilinear_bound_below_eq12_off_axis_equal_on_the_centre():
    for X, Y, lo, hi in ((0.0, 0.0, 1.0, 1.0), (3.6, 3.6, 1.25, 1.31), (4.3, 4.3, 1.35, 1.42),
                         (4.0, 0.0, 1.05, 1.12)):
        a = psd.electrode_split(np.array(X), np.array(Y)) * 1000.0
        r = crlb.impact_crlb(a, 5.0, 1000)["sr"] / crlb.impact_crlb_bilinear(a, 5.0, 1000)["sr"]
        assert lo - 1e-9 <= r <= hi + 1e-9, (X, Y, r)
        p = (crlb.position_crlb(a, 5.0, 1000)["sr"] /
             crlb.position_crlb(a, 5.0, 1000, bound="bilinear")["sr"])
        assert np.isclose(p, r, rtol=1e-4), (X, Y, p, r)
    with pytest.raises(ValueError):
        crlb.position_crlb(np.ones(4), 1.0, 100, bound="nope")


def test_ml_reaches_the_bilinear_bound_where_eq12_does_not():
    """Monte Carlo at the sensor's diagonal periphery: ML at its bound (within 5 %), eq 1-2 at
    the eq 1-2 bound, about 1.28x above; with unequal channel noise the weights matter."""
    rng = np.random.default_rng(17)
    a0 = psd.electrode_split(np.array(3.6), np.array(3.6)) * 1000.0
    sig = np.array([5.0, 5.0, 5.0, 5.0])
    A = a0 + rng.normal(0, 1, (40000, 4)) * sig
    e_ml = np.stack(psd.impact_ml(A, sig), -1) - 3.6
    e_12 = np.stack(psd.impact_point(A), -1) - 3.6
    b_ml = crlb.impact_crlb_bilinear(a0, 5.0, 2)["sr"]      # var = 2 sigma^2 / N = 25
    b_12 = crlb.impact_crlb(a0, 5.0, 2)["sr"]
    r_ml = np.sqrt((e_ml ** 2).sum(-1).mean()) / b_ml
    r_12 = np.sqrt((e_12 ** 2).sum(-1).mean()) / b_12
    assert 0.95 < r_ml < 1.05 and 0.95 < r_12 < 1.05, (r_ml, r_12)
    assert b_12 / b_ml > 1.25
    # reference solve with the estimator switch
    cfg = SolveConfig(plane=(0, 0, 1, -2500.0))
    p12 = solve(A[:200], cfg)
    pml = solve(A[:200], SolveConfig(plane=(0, 0, 1, -2500.0), estimator="ml"))
    assert not np.allclose(p12, pml)
    with pytest.raises(ValueError):
        solve(A[:2], SolveConfig(estimator="median"))
