"""psdrx.scenario: SNR definition, signal chain, trajectories, truth, quick_record."""

import time

import numpy as np
import pytest

from psdrx import gold_codes as gold, psd, scenario as s
from psdrx.geometry import Lens, Plane, project


def _sc(**kw):
    base = dict(receiver=s.Receiver(quantize=False), plane=Plane.tilted(2500.0),
                agents=(s.Agent(trajectory=s.Static((200.0, -100.0)), phase_rad=0.3),),
                noise=s.Noise(None))
    base.update(kw)
    return s.Scenario(**base)


def test_noise_free_tone_matches_the_model_sample_by_sample():
    lens = Lens(16.0, 0.05, 0.02, -0.03, 0.004)
    rx = s.Receiver(lens=lens, imbalance=(0.01, -0.01, 0.02, 0.0), offset_lsb=(3, -2, 1, 0),
                    quantize=False)
    sc = _sc(receiver=rx, ambient=s.Ambient(dc_lsb=(10, 20, 30, 40)))
    rec = s.simulate(sc, n_samples=5000)
    tr = rec.truth[0]
    # Spot = distorted projection of the true position; split bilinear; amplitude per channel.
    xm, ym = project(tr.pos_mm[0], lens)
    np.testing.assert_allclose(tr.impact_mm[0], [xm, ym], atol=1e-12)
    frac = psd.electrode_split(xm, ym)
    np.testing.assert_allclose(tr.amp_lsb[0] / tr.amp_lsb[0].sum(),
                               frac * rx.gains() / (frac * rx.gains()).sum(), rtol=1e-12)
    t = np.arange(5000) / 10e6
    e = np.sin(2 * np.pi * 50e3 * t + 0.3)
    expect = (np.array([10, 20, 30, 40]) + rx.offsets() + tr.amp_lsb[0] * (1 + e[:, None]))
    np.testing.assert_allclose(rec.adc, expect, atol=1e-9)


def test_snr_definition_exact():
    """sigma^2 = P_s / 10^(SNR/10), P_s = mean_c A_c^2 / 2; the added noise has that variance."""
    sc = _sc(noise=s.Noise(20.0))
    clean = s.simulate(_sc(), n_samples=200_000, seed=5)
    rec = s.simulate(sc, n_samples=200_000, seed=5, keep_analog=True)
    A = rec.truth[0].amp_lsb[0]
    ps = np.mean(A ** 2 / 2)
    assert rec.sigma_lsb == pytest.approx(np.sqrt(ps / 100), rel=1e-12)
    n = rec.analog - clean.adc
    var = n.var(axis=0)
    # 4 independent estimates of sigma^2 from 2e5 samples: rel. std 0.32 %.
    np.testing.assert_allclose(var, rec.sigma_lsb ** 2, rtol=0.015)
    assert abs(np.corrcoef(n.T)[0, 1]) < 0.01
    # The signal's own mean square equals P_s.
    ac = clean.adc - clean.adc.mean(axis=0)
    assert np.mean(ac ** 2) == pytest.approx(ps, rel=1e-3)


def test_quantisation_and_clipping():
    sc = _sc(receiver=s.Receiver(), agents=(s.Agent(power_lsb=1e5, phase_rad=0.0),))
    rec = s.simulate(sc, n_samples=20_000)
    assert rec.adc.dtype == np.int16
    assert rec.adc.max() == 2047 and rec.adc.min() >= -2048
    assert np.all(rec.n_clipped > 0)
    small = s.simulate(_sc(receiver=s.Receiver()), n_samples=1000)
    ref = s.simulate(_sc(), n_samples=1000)
    np.testing.assert_array_equal(small.adc, np.rint(ref.adc).astype(np.int16))


def test_out_of_fov_agent_has_no_signal():
    far = s.Agent(trajectory=s.Static((5000.0, 0.0)), phase_rad=0.0)
    sc = _sc(agents=(s.Agent(phase_rad=0.0), far))
    rec = s.simulate(sc, n_samples=2000)
    assert rec.truth[0].in_fov.all() and not rec.truth[1].in_fov.any()
    assert np.all(rec.truth[1].amp_lsb == 0) and np.all(np.isnan(rec.truth[1].impact_mm))
    alone = s.simulate(_sc(agents=(s.Agent(phase_rad=0.0),)), n_samples=2000)
    np.testing.assert_array_equal(rec.adc, alone.adc)
    with pytest.raises(ValueError, match="reference agent"):
        s.simulate(_sc(agents=(far,), noise=s.Noise(30.0)), n_samples=100)


def test_clock_offset_and_phase():
    ppm = 80.0
    sc = _sc(agents=(s.Agent(emission=s.tone(40e3), clock_ppm=ppm, phase_rad=1.0,
                             trajectory=s.Static((0, 0))),))
    rec = s.simulate(sc, n_samples=1_000_000)
    x = rec.adc[:, 0] - rec.adc[:, 0].mean()
    k = np.arange(len(x))
    # Least-squares frequency: phase slope of the analytic product with the nominal tone.
    z = x * np.exp(-2j * np.pi * 40e3 * k / 10e6)
    zb = z.reshape(-1, 10000).mean(axis=1)
    ph = np.unwrap(np.angle(zb))
    slope = np.polyfit(np.arange(len(ph)) * 10000 / 10e6, ph, 1)[0] / (2 * np.pi)
    assert slope == pytest.approx(40e3 * ppm * 1e-6, rel=0.01)
    assert rec.truth[0].freq_hz == pytest.approx(40e3 * (1 + ppm * 1e-6))


def test_gold_emission_chips_and_code_phase():
    sc = _sc(agents=(s.Agent(emission=s.gold(9, 7), code_offset_chips=10.0, phase_rad=0.0,
                             trajectory=s.Static((0, 0))),))
    rec = s.simulate(sc, n_samples=511 * 200)
    x = rec.adc[:, 1] - rec.adc[:, 1].mean()
    A = rec.truth[0].amp_lsb[0, 1]
    ref = gold.symbols(9, 7)
    k = np.arange(len(x))
    chip = (np.floor(k / 200 + 10.0).astype(int)) % 511
    expect = A * ref[chip] * np.sin(2 * np.pi * ((k / 200 + 10.0) % 1.0))
    np.testing.assert_allclose(x, expect, atol=1e-9)


def test_trajectories():
    t = np.linspace(0, 1, 101)
    c = s.Circle((10.0, -20.0), 500.0, 1.0).uv(t)
    np.testing.assert_allclose(np.hypot(c[:, 0] - 10, c[:, 1] + 20), 500.0)
    g = s.Grid(spacing_mm=25.0, nx=9, ny=9, dwell_s=0.01)
    assert len(g.points()) == 81
    np.testing.assert_allclose(g.uv(np.array([0.0, 0.0101, 5.0])),
                               g.points()[[0, 1, 80]])
    pts = s.Points(((1.0, 2.0), (3.0, 4.0), (5.0, 6.0)), dwell_s=0.02)
    np.testing.assert_allclose(pts.uv(np.array([0.0, 0.019, 0.02, 0.05, 9.0])),
                               [[1, 2], [1, 2], [3, 4], [5, 6], [5, 6]])
    ln = s.Line((0, 0), (100, 50), 2.0).uv(np.array([0.0, 1.0, 2.0, 3.0]))
    np.testing.assert_allclose(ln, [[0, 0], [50, 25], [100, 50], [100, 50]])
    sp = s.Spiral(r0_mm=0, r1_mm=300, turns=2, duration_s=1).uv(t)
    np.testing.assert_allclose(np.hypot(*sp.T), 300 * t, atol=1e-9)
    # Moving agent on a tilted plane stays on the plane; truth is consistent with geometry.
    pl = Plane.tilted(2500, 20, 10)
    sc = _sc(plane=pl, agents=(s.Agent(trajectory=s.Circle(radius_mm=300, period_s=0.01)),))
    rec = s.simulate(sc, n_samples=100_000, truth_step=500)
    tr = rec.truth[0]
    np.testing.assert_allclose(pl.distance(tr.pos_mm), 0, atol=1e-9)
    np.testing.assert_allclose(tr.uv_mm, s.Circle(radius_mm=300, period_s=0.01).uv(tr.t_s))


def test_multipath_adds_a_weaker_copy():
    sc = _sc(agents=(s.Agent(phase_rad=0.0, trajectory=s.Static((100, 0))),))
    mp = s.Multipath(mirror=Plane.from_normal_point([1, 0, 0], [300.0, 0, 0]), gain=0.2)
    a = s.simulate(sc, n_samples=4000).adc
    b = s.simulate(s.Scenario(**{**sc.__dict__, "multipath": mp}), n_samples=4000).adc
    d = (b - a).sum(axis=1)
    assert 0 < np.abs(d).max() < 0.2 * np.abs(a.sum(axis=1)).max()
    # The copy arrives from the mirror image, i.e. at another spot on the PSD.
    x_direct, _ = psd.impact_point(a.mean(axis=0))
    x_image, _ = psd.impact_point((b - a).mean(axis=0))
    assert x_image > x_direct + 1.0


def test_quick_record():
    a = s.quick_record("tone", 50_000, snr_db=30.0, seed=1, freqs=(40e3, 60e3),
                       impact_mm=((1.0, -0.5), (-2.0, 3.0)), clock_ppm=(50.0, -50.0))
    assert a.shape == (50_000, 4) and a.dtype == np.int16
    assert a.min() >= -2048 and a.max() <= 2047
    b = s.quick_record("tone", 50_000, snr_db=30.0, seed=1, freqs=(40e3, 60e3),
                       impact_mm=((1.0, -0.5), (-2.0, 3.0)), clock_ppm=(50.0, -50.0))
    np.testing.assert_array_equal(a, b)
    g = s.quick_record("gold", 1000, codes=((9, 1), (10, 2)))
    assert g.shape == (1000, 4)
    with pytest.raises(ValueError):
        s.quick_record("chirp", 10)
    with pytest.raises(ValueError):
        s.quick_record("tone", 10, freqs=(40e3, 50e3), impact_mm=((0, 0), (1, 1), (2, 2)))
    with pytest.raises(ValueError):
        s.quick_record("tone", 10, impact_mm=((6.0, 0.0),))


def test_bad_scenarios():
    with pytest.raises(ValueError):
        s.simulate(_sc(), n_samples=0)
    with pytest.raises(ValueError):
        s.simulate(_sc(), duration_s=1e-3, n_samples=10)
    with pytest.raises(ValueError):
        s.simulate(_sc(noise=s.Noise(np.nan)), n_samples=10)
    with pytest.raises(ValueError):
        s.simulate(_sc(agents=()), n_samples=10)
    with pytest.raises(ValueError):
        s.Gold(11, 0)
    with pytest.raises(ValueError, match="mod_depth"):
        s.simulate(_sc(agents=(s.Agent(mod_depth=0.0),)), n_samples=10)
    with pytest.raises(ValueError):
        s.simulate(_sc(receiver=s.Receiver(imbalance=(-1.0, 0, 0, 0))), n_samples=10)


def test_speed_one_second_in_a_few_seconds():
    sc = s.Scenario(agents=(s.Agent(), s.Agent(emission=s.tone(60e3),
                                               trajectory=s.Circle(radius_mm=200))))
    t0 = time.process_time()          # CPU time: the machine is shared
    rec = s.simulate(sc, duration_s=0.25, seed=2)
    dt = time.process_time() - t0
    assert rec.adc.shape == (2_500_000, 4)
    assert dt < 4.0, f"0.25 s of samples took {dt:.2f} s of CPU"


def test_chunking_does_not_change_the_record():
    sc = s.Scenario(agents=(s.Agent(trajectory=s.Circle(radius_mm=300, period_s=0.003)),
                            s.Agent(emission=s.gold(9, 3))),
                    ambient=s.Ambient(dc_lsb=(5, 6, 7, 8), flicker_lsb=(3, 3, 3, 3)),
                    noise=s.Noise(10.0))
    a = s.simulate(sc, n_samples=30_000, seed=9)
    b = s.simulate(sc, n_samples=30_000, seed=9, chunk=7_001)
    np.testing.assert_array_equal(a.adc, b.adc)
    streamed = [q for item in s.simulate_chunks(sc, 30_000, seed=9, chunk=4096)
                if item[0] != "truth" for q in [item[1]]]
    np.testing.assert_array_equal(np.concatenate(streamed), a.adc)


def test_snr_reference_agent():
    """With several agents sigma follows the named reference agent's P_s."""
    a0 = s.Agent(trajectory=s.Static((0.0, 0.0)), power_lsb=1000.0)
    a1 = s.Agent(emission=s.tone(60e3), trajectory=s.Static((200.0, 0.0)), power_lsb=250.0)
    r0 = s.simulate(_sc(agents=(a0, a1), noise=s.Noise(20.0, ref_agent=0)), n_samples=10)
    r1 = s.simulate(_sc(agents=(a0, a1), noise=s.Noise(20.0, ref_agent=1)), n_samples=10)
    for rec, k in ((r0, 0), (r1, 1)):
        ps = np.mean(rec.truth[k].amp_lsb[0] ** 2) / 2
        assert rec.sigma_lsb == pytest.approx(np.sqrt(ps / 100.0), rel=1e-12)
    assert r1.sigma_lsb < r0.sigma_lsb
    with pytest.raises(ValueError):
        s.simulate(_sc(agents=(a0,), noise=s.Noise(20.0, ref_agent=1)), n_samples=10)
