"""psdrx.reference: noise-free round trips, noise floor, Gold acquisition, bad inputs."""

import numpy as np
import pytest

from psdrx import reference as r, scenario as s
from psdrx.geometry import Lens, Plane

LENS = Lens(16.0, 0.05, -0.03, -0.02, 0.003)
PLANE = Plane.tilted(2500.0, 10.0, -5.0)
IMB = (0.01, -0.02, 0.005, 0.0)


def _scenario(agents, snr=None, quantize=False, ambient=s.Ambient()):
    rx = s.Receiver(lens=LENS, imbalance=IMB, quantize=quantize)
    return s.Scenario(receiver=rx, plane=PLANE, agents=tuple(agents), ambient=ambient,
                      noise=s.Noise(snr))


def _solve_cfg():
    return r.SolveConfig(lens=LENS, plane=PLANE.as_tuple(),
                         gain=1.0 / s.Receiver(imbalance=IMB).gains())


@pytest.mark.parametrize("uv", [(0.0, 0.0), (300.0, -200.0), (-550.0, 480.0)])
def test_round_trip_tone_noise_free(uv):
    """position -> samples -> band-pass RMS -> solve -> position within 1e-6 mm."""
    sc = _scenario([s.Agent(emission=s.tone(50e3), trajectory=s.Static(uv))])
    rec = s.simulate(sc, n_samples=120_000)
    out = r.tone_amplitudes(rec.adc, r.ToneConfig(freqs_hz=(50e3,), skip=20_000))
    pos = r.solve(out["amp"][:, 0, :], _solve_cfg())
    err = np.abs(pos - rec.truth[0].pos_mm[0]).max()
    assert err < 1e-6, f"round-trip error {err} mm"


def test_round_trip_gold_noise_free():
    sc = _scenario([s.Agent(emission=s.gold(9, 5), trajectory=s.Static((250.0, 120.0)),
                            code_offset_chips=100.3)])
    rec = s.simulate(sc, n_samples=511 * 200)
    out = r.gold_correlate(rec.adc, r.GoldConfig(codes=((9, 5),)))
    assert out["detected"][0]
    # The code starts (chip 0) at sample (511 - 100.3) * 200, i.e. half chip 821.4.
    assert out["lag_half"][0] == 821
    assert abs(out["code_phase_chips"][0] - 410.7) < 0.25
    pos = r.solve(out["amp"], _solve_cfg())[0]
    assert np.abs(pos - rec.truth[0].pos_mm[0]).max() < 1e-6


def test_tone_amplitude_scale_and_band_separation():
    """Four tones at once: each band returns its own agent's amplitudes (ideal lens)."""
    freqs = (40e3, 50e3, 60e3, 80e3)
    uvs = [(-300, -300), (300, -300), (-300, 300), (300, 300)]
    agents = [s.Agent(emission=s.tone(f), trajectory=s.Static(uv), phase_rad=i * 0.7)
              for i, (f, uv) in enumerate(zip(freqs, uvs))]
    rx = s.Receiver(quantize=False)
    sc = s.Scenario(receiver=rx, plane=Plane.tilted(2500.0), agents=tuple(agents),
                    noise=s.Noise(None))
    rec = s.simulate(sc, n_samples=220_000)
    out = r.tone_amplitudes(rec.adc, r.ToneConfig(skip=20_000, window=100_000))
    plain = r.tone_amplitudes(rec.adc, r.ToneConfig(skip=20_000, noise_hz=None))
    assert out["amp"].shape == (2, 4, 4) and out["floor"].shape == (2, 4)
    for b, tr in enumerate(rec.truth):
        # Neighbour tones 10 kHz away leak at about -40 dB through the 2 kHz band-pass.
        np.testing.assert_allclose(plain["amp"][:, b, :], tr.amp_lsb[[0, 0]], rtol=0.015)
        # The default noise band (70 kHz) is 10 kHz from the 60 and 80 kHz tones (about -40 dB
        # leak, as between tone bands): floor removal costs < 0.5 % (the former 45 kHz band, 5 kHz
        # from 40 and 50 kHz, let -28 dB of tone power into the floor: up to 4 %, 4 mm).
        np.testing.assert_allclose(out["amp"][:, b, :], tr.amp_lsb[[0, 0]], rtol=0.005)
        pos = r.solve(out["amp"][:, b, :], r.SolveConfig(plane=sc.plane.as_tuple()))
        assert np.abs(pos - tr.pos_mm[0]).max() < 1.0        # crosstalk bound, mm


def test_default_noise_band_is_shared_and_clear_of_the_tones():
    """One default noise-reference band (70 kHz) for the float receiver, the bit-exact tone
    model and psdrx.design, 10 kHz from the nearest default tone."""
    from psdrx.hw import tone
    from psdrx import plan
    cfg = r.ToneConfig()
    assert cfg.noise_hz == plan.NOISE_HZ == 70e3
    assert tuple(cfg.freqs_hz) == tuple(plan.TONES_HZ)
    assert min(abs(f - cfg.noise_hz) for f in cfg.freqs_hz) == 10e3
    spacing = np.diff(sorted(cfg.freqs_hz)).min()
    assert min(abs(f - cfg.noise_hz) for f in cfg.freqs_hz) >= spacing


def test_noise_floor_removal_unbiased():
    """At low SNR raw mean squares are biased by the in-band noise; the floor removes it."""
    sc = _scenario([s.Agent(trajectory=s.Static((100.0, 50.0)))], snr=-25.0)
    rec = s.simulate(sc, n_samples=2_020_000, seed=3)
    out = r.tone_amplitudes(rec.adc, r.ToneConfig(freqs_hz=(50e3,), skip=20_000))
    cfg = r.ToneConfig(freqs_hz=(50e3,))
    g2 = (cfg.decim_gain(50e3) * cfg.band_gain(50e3)) ** 2
    truth_ms = rec.truth[0].amp_lsb[0] ** 2 / 2 * g2
    raw_bias = out["ms"][:, 0, :].mean(axis=0) / truth_ms - 1
    net_bias = out["ms_net"][:, 0, :].mean(axis=0) / truth_ms - 1
    assert np.all(raw_bias > 0.05)
    assert np.all(np.abs(net_bias) < 0.04), net_bias


def test_gold_two_codes_with_clock_offset_in_noise():
    agents = [s.Agent(emission=s.gold(10, 3), trajectory=s.Static((200.0, 0.0)), clock_ppm=90),
              s.Agent(emission=s.gold(10, 700), trajectory=s.Static((-150.0, 250.0)),
                      clock_ppm=-70)]
    sc = _scenario(agents, snr=-10.0, quantize=True)
    rec = s.simulate(sc, n_samples=1023 * 200, seed=4)
    out = r.gold_correlate(rec.adc, r.GoldConfig(codes=((10, 3), (10, 700), (10, 55))))
    assert list(out["detected"]) == [True, True, False]
    for k in range(2):
        true = (1023 - rec.truth[k].code_offset_chips) % 1023
        d = abs(out["code_phase_chips"][k] - true)
        assert min(d, 1023 - d) < 0.6
        pos = r.solve(out["amp"][k], _solve_cfg())
        assert np.linalg.norm(pos - rec.truth[k].pos_mm[0]) < 30.0


def test_bad_inputs():
    adc = np.zeros((200_000, 4))
    with pytest.raises(ValueError):
        r.tone_amplitudes(adc[:1000], r.ToneConfig())
    bad = adc.copy()
    bad[5, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        r.tone_amplitudes(bad, r.ToneConfig())
    with pytest.raises(ValueError, match="non-finite"):
        r.gold_correlate(bad, r.GoldConfig(codes=((9, 1),)))
    with pytest.raises(ValueError):
        r.gold_correlate(adc[:1000], r.GoldConfig(codes=((9, 1),)))
    with pytest.raises(ValueError):
        r.tone_amplitudes(adc[:, :3], r.ToneConfig())
    with pytest.raises(ValueError):
        r.ToneConfig(window=1001)
    with pytest.raises(ValueError):
        r.ToneConfig(order=3)
    with pytest.raises(ValueError):
        r.ToneConfig(freqs_hz=(199e3,))
    # Zero signal: no positive sum, a clear error rather than a silent number.
    out = r.tone_amplitudes(adc, r.ToneConfig(freqs_hz=(50e3,)))
    assert np.all(out["amp"] == 0)
    with pytest.raises(ValueError, match="no signal"):
        r.solve(out["amp"][:, 0, :])
    with pytest.raises(ValueError):
        r.solve(np.array([np.nan, 1, 1, 1]))
    with pytest.raises(ValueError):
        r.solve(np.ones(4), r.SolveConfig(gain=(1, 1, 0, 1)))
    g = r.gold_correlate(adc[:102_200], r.GoldConfig(codes=((9, 1),)))
    assert not g["detected"][0]


def test_sliding_windows_track_a_moving_agent():
    """Hop < window: 1000 updates/s-style tracking of an agent moving at 0.2 m/s; each
    window's position matches the truth at the window centre within the band-pass group
    delay (~ 1/(pi bw) = 160 us, i.e. ~ 32 um at 0.2 m/s)."""
    pl = Plane.tilted(1000.0)
    ag = s.Agent(trajectory=s.Line((-40.0, 0.0), (40.0, 20.0), 0.4))
    sc = s.Scenario(receiver=s.Receiver(quantize=False), plane=pl, agents=(ag,),
                    noise=s.Noise(None))
    rec = s.simulate(sc, n_samples=1_000_000, truth_step=100)
    cfg = r.ToneConfig(freqs_hz=(50e3,), window=100_000, hop=25_000, skip=20_000)
    out = r.tone_amplitudes(rec.adc, cfg)
    assert out["amp"].shape == (36, 1, 4)
    np.testing.assert_allclose(np.diff(out["t_s"]), 2.5e-3)
    pos = r.solve(out["amp"][:, 0, :], r.SolveConfig(plane=pl.as_tuple()))
    tr = rec.truth[0]
    truth = np.stack([np.interp(out["t_s"], tr.t_s, tr.pos_mm[:, k]) for k in range(3)], -1)
    err = np.linalg.norm(pos - truth, axis=1)
    assert err.max() < 0.1, err.max()
    # The agent moves 0.5 mm per hop: the estimates do follow it.
    assert np.ptp(pos[:, 0]) > 15.0


def test_gold_non_coherent_periods_improve_detection():
    """Two code periods integrated non-coherently: same code phase, larger deflection
    (peak - off-peak mean) / off-peak std, larger peak / second peak."""
    ag = s.Agent(emission=s.gold(9, 11), trajectory=s.Static((100.0, -60.0)), clock_ppm=40,
                 code_offset_chips=300.0)
    sc = _scenario([ag], snr=-25.0, quantize=True)
    rec = s.simulate(sc, n_samples=2 * 511 * 200, seed=8)
    one = r.gold_correlate(rec.adc, r.GoldConfig(codes=((9, 11),)))
    two = r.gold_correlate(rec.adc, r.GoldConfig(codes=((9, 11),), periods=2))
    assert two["lag_half"][0] == 2 * (511 - 300)

    def deflection(out):
        c, l0 = out["corr"][0], out["lag_half"][0]
        off = np.ones(c.size, bool)
        off[(l0 + np.arange(-4, 5)) % c.size] = False
        return (c[l0] - c[off].mean()) / c[off].std()

    assert deflection(two) > 1.15 * deflection(one)
    assert two["peak_to_second"][0] > one["peak_to_second"][0]
    assert len(two["corr"][0]) == 1022


def test_gain_error_moves_the_spot_by_l_eps_over_8_and_calibration_removes_it():
    eps = 1e-3
    rx = s.Receiver(imbalance=(0.0, eps, 0.0, 0.0), quantize=False)
    sc = s.Scenario(receiver=rx, plane=Plane.tilted(2500.0),
                    agents=(s.Agent(trajectory=s.Static((0.0, 0.0))),), noise=s.Noise(None))
    rec = s.simulate(sc, n_samples=120_000)
    amp = r.tone_amplitudes(rec.adc, r.ToneConfig(freqs_hz=(50e3,), skip=20_000))["amp"][0, 0]
    raw = r.solve_full(amp, r.SolveConfig())
    assert raw["impact"][0] == pytest.approx(9.0 * eps / 8, rel=1e-3)
    assert raw["impact"][1] == pytest.approx(9.0 * eps / 8, rel=1e-3)
    cal = r.solve_full(amp, r.SolveConfig(gain=1.0 / rx.gains()))
    assert np.abs(cal["impact"]).max() < 1e-9


def test_quick_record_puts_the_spots_where_asked():
    from psdrx import psd
    adc = s.quick_record("tone", 220_000, snr_db=30.0, seed=2, freqs=(40e3, 60e3),
                         impact_mm=((1.0, -0.5), (-2.5, 3.0)), clock_ppm=(80.0, -60.0))
    out = r.tone_amplitudes(adc, r.ToneConfig(freqs_hz=(40e3, 60e3), skip=20_000,
                                              noise_hz=50e3))
    for b, want in enumerate(((1.0, -0.5), (-2.5, 3.0))):
        x, y = psd.impact_point(out["amp"][:, b, :])
        np.testing.assert_allclose(x, want[0], atol=0.01)
        np.testing.assert_allclose(y, want[1], atol=0.01)
    g = s.quick_record("gold", 1023 * 200, snr_db=0.0, seed=3, codes=((10, 3),),
                       impact_mm=((2.0, 1.0),))
    o = r.gold_correlate(g, r.GoldConfig(codes=((10, 3),)))
    x, y = psd.impact_point(o["amp"][0])
    assert o["detected"][0] and abs(x - 2.0) < 0.02 and abs(y - 1.0) < 0.02
