"""Tests of the PCPA model: simulator, bearing estimators, calibration builder, locate."""

import numpy as np
import pytest

from psdrx.pcpa import array, bench, estimators as E, locate as L, scene


@pytest.fixture(scope="module")
def arr():
    return array.make_array(16, seed=1)


@pytest.fixture(scope="module")
def cal(arr):
    return E.LsCalibration(bench.calibrate(arr, np.random.default_rng(3), n_avg=1, snr_db=300.0))


# --------------------------------------------------------------------------- simulator
def test_sensitivity_even_normalised_smooth():
    a = array.make_array(16, seed=None)
    phi = np.linspace(-179, 179, 717)
    r = a.response(phi)
    assert r.shape == (717, 16)
    assert np.isclose(a.response(0.0)[0], 1.0)
    np.testing.assert_allclose(a.response(phi)[:, 0], a.response(-phi)[:, 0], atol=1e-15)
    assert np.all(r >= 0) and np.all(r <= 1)
    # half sensitivity between 55 and 65 deg (SFH 205 F-like), nothing behind the diode
    half = phi[(phi > 0) & (r[:, 0] >= 0.5)].max()
    assert 50 < half < 65
    assert np.all(r[np.abs(phi) > 90, 0] == 0)


def test_channel_differences_small_but_present(arr):
    assert 0 < np.max(np.abs(arr.gain - 1)) < 0.1
    assert np.max(np.abs(arr.offset_deg)) < 1.5
    with pytest.raises(ValueError):
        array.make_array(2)
    with pytest.raises(ValueError):
        array.make_array(16, gamma=0.9)


def test_amplitudes_inverse_square_and_bearing(arr):
    b = [scene.Beacon(1.0, 0.0), scene.Beacon(0.0, 2.0)]
    a = scene.amplitudes(arr, scene.Pose(0, 0), b)
    assert a.shape == (2, 16)
    assert np.argmax(a[0]) == 0 and np.argmax(a[1]) == 4
    np.testing.assert_allclose(a[0].max() / a[1].max(), 4 * arr.gain[0] / arr.gain[4], rtol=1e-4)
    np.testing.assert_allclose(scene.true_bearings(scene.Pose(0, 0, heading_deg=30), b), [-30, 60])


def test_reflection_image_source_and_panel_extent(arr):
    b = scene.Beacon(2.0, 0.0)
    pose = scene.Pose(0, 0)
    panel = scene.Surface(-0.5, -0.4, -0.5, 0.4, 0.5)
    img = scene.image_source(b, panel, pose)
    np.testing.assert_allclose(img, [-3.0, 0.0, 0.0])
    a0 = scene.amplitudes(arr, pose, [b])[0]
    a1 = scene.amplitudes(arr, pose, [b], [panel])[0]
    # the channel facing 180 deg (index 8) sees only the reflection: 0.5 * 1/9
    assert a0[8] == 0 and np.isclose(a1[8], 0.5 / 9 * arr.response(180.0)[8], rtol=1e-12)
    # a short panel off to the side gives no specular path
    assert scene.image_source(b, scene.Surface(-0.5, 1.0, -0.5, 1.5, 0.5), pose) is None
    with pytest.raises(ValueError):
        scene.Surface(0, 0, 1, 1, 1.5)


def test_tilt_changes_little(arr):
    b = [scene.Beacon(2.0, 0.0)]
    a0 = scene.amplitudes(arr, scene.Pose(0, 0), b)[0]
    a10 = scene.amplitudes(arr, scene.Pose(0, 0, tilt_deg=10.0), b)[0]
    d = np.max(np.abs(a10 - a0)) / a0.max()
    assert 0 < d < 0.1


def test_adc_samples_mux_and_dft(arr):
    rng = np.random.default_rng(5)
    amps = scene.amplitudes(arr, scene.Pose(0, 0), [scene.Beacon(2, 0), scene.Beacon(0, -2)])
    fs, freqs = 40e3, [4e3, 5e3]
    x = scene.adc_samples(amps, freqs, fs, 1000, lsb_per_unit=4000.0, mux=True, rng=rng)
    assert x.dtype == np.int64 and x.shape == (1000, 16) and x.min() >= -2048 and x.max() <= 2047
    got = scene.dft_amplitudes(x, freqs, fs, mux=True)
    np.testing.assert_allclose(got, amps * 4000.0, atol=1.0)
    with pytest.raises(ValueError):
        scene.adc_samples(amps, [4e3, 25e3], fs, 100, 1.0)


# --------------------------------------------------------------------------- estimators
def test_fd_exact_on_ideal_cosine_array():
    n = 16
    for phi in (-179.0, -33.3, 0.0, 12.5, 90.0, 178.9):
        psi = 1 + np.cos(np.deg2rad(phi - np.arange(n) * 360 / n))
        r = E.bearing_fd(psi)
        assert r["status"] == "ok"
        assert abs(array.wrap_deg(r["bearing_deg"] - phi)) < 1e-9


def test_ls_recovers_grid_and_interpolated_bearings(arr, cal):
    for phi in (-150.25, -45.0, 0.3, 33.7, 101.0, 179.6):
        psi = 3.7 * scene.amplitudes(arr, scene.Pose(0, 0, heading_deg=-phi), [scene.Beacon(2, 0)])[0]
        r = E.bearing_ls(psi, cal)
        assert r["status"] == "ok"
        assert abs(array.wrap_deg(r["bearing_deg"] - phi)) < 0.05, (phi, r)
        assert r["residual"] < 1e-3


def test_ls_refinement_exact_on_interpolated_column():
    rng = np.random.default_rng(1)
    r = np.abs(rng.standard_normal((16, 36))) + 0.1
    cal = E.LsCalibration(r)
    for j, t in ((5, 0.3), (35, 0.8), (0, 0.05)):
        psi = 2.5 * (r[:, j] + t * (r[:, (j + 1) % 36] - r[:, j]))
        b = E.bearing_ls(psi, cal)
        assert abs(array.wrap_deg(b["bearing_deg"] - (j + t) * 10)) < 1e-9
        assert abs(b["lambda"] - 1 / 2.5) < 1e-12


def test_batch_forms_match_scalar(cal):
    rng = np.random.default_rng(2)
    psi = np.abs(rng.standard_normal((200, 16))) + rng.uniform(0, 2, (200, 1)) * np.cos(
        np.deg2rad(rng.uniform(-180, 180, (200, 1)) - np.arange(16) * 22.5)).clip(0)
    ls = E.bearing_ls_batch(psi, cal)
    fd = E.bearing_fd_batch(psi)
    fdc = E.bearing_fd_batch(psi, cal)
    for i in range(len(psi)):
        assert abs(array.wrap_deg(ls[i] - E.bearing_ls(psi[i], cal)["bearing_deg"])) < 1e-9
        assert abs(array.wrap_deg(fd[i] - E.bearing_fd(psi[i])["bearing_deg"])) < 1e-9
        assert abs(array.wrap_deg(fdc[i] - E.bearing_fd(psi[i], cal)["bearing_deg"])) < 1e-9


@pytest.mark.parametrize("k", [-1000, -600, 600, 1000])
def test_estimators_scale_by_powers_of_two_exactly(cal, k):
    """Psi and Psi * 2**k (every value normal) give the same bearing bit for bit, s1 and lambda
    scaled exactly: the estimators are homogeneous and work at unit scale."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        psi = np.abs(rng.standard_normal(16)) * rng.uniform(0.1, 10)
        sc = np.ldexp(psi, k)
        for c in (None, cal):
            a, b = E.bearing_fd(psi, c), E.bearing_fd(sc, c)
            assert a["bearing_deg"] == b["bearing_deg"] and a["quality"] == b["quality"]
            kk = k if c is None else 2 * k
            with np.errstate(over="ignore"):   # w = Psi |Psi| of 2**1000: S_1 is inf
                assert b["s1_re"] == np.ldexp(a["s1_re"], kk)
                assert b["s1_im"] == np.ldexp(a["s1_im"], kk)
        a, b = E.bearing_ls(psi, cal), E.bearing_ls(sc, cal)
        assert a["bearing_deg"] == b["bearing_deg"] and a["residual"] == b["residual"]
        assert b["lambda"] == np.ldexp(a["lambda"], -k)
        batch = np.stack([psi, sc])
        assert E.bearing_fd_batch(batch)[0] == E.bearing_fd_batch(batch)[1]
        assert E.bearing_ls_batch(batch, cal)[0] == E.bearing_ls_batch(batch, cal)[1]


def test_subnormal_measurements_keep_their_shape(cal):
    """A measurement of subnormal values has the bearing of its (quantised) shape at unit
    scale, not the angle the underflowed sums would give (one channel of 5e-324 lies at
    that channel's angle, a one-channel shift moves it by 360/N)."""
    one = np.zeros(16)
    one[15] = 5e-324
    assert E.bearing_fd(one)["bearing_deg"] == pytest.approx(-22.5, abs=1e-9)
    assert E.bearing_fd(np.roll(one, 1))["bearing_deg"] == pytest.approx(0.0, abs=1e-9)
    rng = np.random.default_rng(6)
    psi = np.ldexp(np.abs(rng.standard_normal(16)) + 1.0, -1060)   # 10 to 11 bits each
    shape = np.ldexp(psi, 1060)                                     # exact
    for c in (None, cal):
        assert E.bearing_fd(psi, c)["bearing_deg"] == E.bearing_fd(shape, c)["bearing_deg"]
    assert E.bearing_ls(psi, cal)["bearing_deg"] == E.bearing_ls(shape, cal)["bearing_deg"]


def test_calibrated_fd_removes_the_pattern_bias(arr, cal):
    """Noise-free, the seed's FD is biased by the channel pattern's harmonics and the
    per-channel differences (> 1 deg here); the calibrated FD follows the truth to the
    calibration's own accuracy."""
    phi = np.arange(-180.0, 180.0, 0.7)
    a = arr.response(phi)
    plain = np.abs(array.wrap_deg(E.bearing_fd_batch(a) - phi))
    calib = np.abs(array.wrap_deg(E.bearing_fd_batch(a, cal) - phi))
    assert plain.max() > 0.5
    assert calib.max() < 0.05, calib.max()
    # on the calibration's own columns: the resampling of the table to a uniform grid of the
    # raw angle costs a few thousandths of a degree
    r = cal.r
    for j in (0, 17, 180, 359):
        b = E.bearing_fd(3.0 * r[:, j], cal)["bearing_deg"]
        assert abs(array.wrap_deg(b - j)) < 2e-3


def test_calibrated_fd_rejects_a_non_monotone_calibration():
    r = np.abs(np.random.default_rng(4).standard_normal((16, 36))) + 0.1
    c = E.LsCalibration(r)
    assert c.fd is None and "increasing" in c.fd_error
    with pytest.raises(ValueError):
        E.bearing_fd(r[:, 0], c)
    with pytest.raises(ValueError):
        E.FdCalibration(np.ones((16, 36)))          # no first harmonic


@pytest.mark.parametrize("psi,status", [
    (np.zeros(16), "no_signal"), (np.ones(16), "no_signal"), (np.r_[np.ones(15), np.nan], "bad_input"),
    (np.ones(2), "bad_input"), (np.ones((4, 4)), "bad_input")])
def test_fd_bad_input(psi, status):
    r = E.bearing_fd(psi)
    assert r["status"] == status and np.isnan(r["bearing_deg"])


def test_ls_bad_input(cal):
    assert E.bearing_ls(np.zeros(16), cal)["status"] == "no_signal"
    assert E.bearing_ls(np.ones(15), cal)["status"] == "bad_input"
    assert E.bearing_ls(np.r_[np.ones(15), np.inf], cal)["status"] == "bad_input"
    assert np.isnan(E.bearing_ls_batch(np.zeros((1, 16)), cal)[0])
    with pytest.raises(ValueError):
        E.LsCalibration(np.zeros((16, 10)))
    with pytest.raises(ValueError):
        E.LsCalibration(np.ones(16))


def test_build_calibration_interpolates_and_rejects_gaps():
    ang = np.array([0.0, 90.0, 180.0, 270.0, 90.0])
    v = np.array([[1, 0, 0], [0, 2, 0], [0, 0, 4], [2, 2, 0], [0, 4, 0]], dtype=float)
    r = E.build_calibration(ang, v, 8, max_gap_deg=90)
    # 90 deg averaged (0, 3, 0); 45 deg halfway between (1,0,0) and (0,3,0); scale max 4 -> 1
    np.testing.assert_allclose(r[:, 2] * 4, [0, 3, 0])
    np.testing.assert_allclose(r[:, 1] * 4, [0.5, 1.5, 0])
    np.testing.assert_allclose(r[:, 7] * 4, [1.5, 1.0, 0])  # 315: between 270 and 360
    np.testing.assert_allclose(E.build_calibration(ang - 360, v, 8, 90), r)
    with pytest.raises(ValueError, match="gap"):
        E.build_calibration(ang, v, 8, max_gap_deg=45)
    with pytest.raises(ValueError):
        E.build_calibration([0, 1], [[1, 1, 1], [1, 1, 1]], 8)
    with pytest.raises(ValueError):
        E.build_calibration([0, 120, 240], np.zeros((3, 3)), 8, 180)
    with pytest.raises(ValueError):
        E.build_calibration([0, 120, np.nan], np.ones((3, 3)), 8, 180)


def test_reflection_biases_fd_more_than_ls(arr, cal):
    """The seed's FD mixes a mirrored source in linearly (several times LS's bias); the
    calibrated FD's squared weights make it less sensitive, still more than LS."""
    rng = np.random.default_rng(4)
    plain = []
    e_ls, e_fd, _ = bench.bearing_run(arr, cal, rng, snr_db=60, step_deg=10.0,
                                      surfaces=[bench.panel_behind(0.5, 0.45)], plain=plain)
    e_plain = np.mean(np.abs(plain[0]))
    assert e_plain > 1.5 * np.mean(np.abs(e_ls))
    assert np.mean(np.abs(e_ls)) < np.mean(np.abs(e_fd)) < e_plain


# --------------------------------------------------------------------------- locate
BEACONS = np.array([[0.05, 1.3], [0.05, 2.7], [4.95, 1.3], [4.95, 2.7], [2.5, 3.95], [2.5, 0.05]])


def _bearings(bxy, x, y, h):
    return array.wrap_deg(np.rad2deg(np.arctan2(bxy[:, 1] - y, bxy[:, 0] - x)) - h)


@pytest.mark.parametrize("x,y,h", [(1.5, 1.2, 0.0), (2.5, 2.0, 170.0), (3.9, 3.1, -95.0), (0.7, 0.4, 45.0)])
@pytest.mark.parametrize("k", [3, 4, 6])
def test_locate_exact(x, y, h, k):
    b = BEACONS[[0, 2, 4, 1, 3, 5][:k]]
    r = L.locate(b, _bearings(b, x, y, h))
    assert r["status"] == "ok", r
    assert abs(r["x"] - x) < 1e-9 and abs(r["y"] - y) < 1e-9
    assert abs(array.wrap_deg(r["heading_deg"] - h)) < 1e-9


def test_locate_noisy_least_squares():
    rng = np.random.default_rng(8)
    err = []
    for _ in range(100):
        x, y, h = rng.uniform(1, 4), rng.uniform(1, 3), rng.uniform(-180, 180)
        r = L.locate(BEACONS, _bearings(BEACONS, x, y, h) + rng.normal(0, 0.5, 6))
        assert r["status"] == "ok"
        err.append(np.hypot(r["x"] - x, r["y"] - y))
    assert 0.003 < np.mean(err) < 0.05


def test_locate_degenerate_geometry():
    # three collinear beacons
    b = np.array([[0.0, 0.0], [1.0, 0.0], [2.5, 0.0]])
    assert L.locate(b, [10, 20, 30])["status"] == "collinear"
    # the sensor on the circle through three beacons
    c = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    for ang in (-90.0, -40.0, 200.0):
        x, y = np.cos(np.deg2rad(ang)), np.sin(np.deg2rad(ang))
        r = L.locate(c, _bearings(c, x, y, 12.0))
        assert r["status"] == "degenerate", (ang, r)
    # just off the circle it is solvable again
    r = L.locate(c, _bearings(c, 0.0, -0.6, 12.0))
    assert r["status"] == "ok" and abs(r["y"] + 0.6) < 1e-6


def test_locate_bad_input():
    assert L.locate(BEACONS[:2], [1, 2])["status"] == "too_few"
    assert L.locate(BEACONS, [1, 2, 3])["status"] == "bad_input"
    assert L.locate(BEACONS, [1, 2, 3, 4, 5, np.nan])["status"] == "bad_input"
    assert L.locate(np.zeros((3, 3)), [1, 2, 3])["status"] == "bad_input"
    assert L.locate_ransac(BEACONS, np.zeros(6), inlier_deg=0)["status"] == "bad_input"


def test_ransac_rejects_a_reflection_outlier():
    x, y, h = 1.8, 2.3, 60.0
    beta = _bearings(BEACONS, x, y, h)
    beta[3] += 25.0
    plain = L.locate(BEACONS, beta)
    robust = L.locate_ransac(BEACONS, beta, inlier_deg=2.0)
    assert robust["status"] == "ok"
    assert list(robust["inliers"]) == [True, True, True, False, True, True]
    assert np.hypot(robust["x"] - x, robust["y"] - y) < 1e-9
    assert np.hypot(plain["x"] - x, plain["y"] - y) > 0.05


def test_bench_quick_reproduces_seed_trends(tmp_path):
    res = bench.run(quick=True)
    refl = res["reflection"]["alu_foil@0.5m"]
    assert refl["fd"]["mean_abs_deg"] > refl["ls"]["mean_abs_deg"]
    assert res["reflection"]["alu_foil@0.5m"]["ls"]["mean_abs_deg"] > res["reflection"]["alu_foil@1.5m"]["ls"]["mean_abs_deg"]
    assert res["tilt"]["10deg"]["ls_vs_untilted_noisefree"]["max_abs_deg"] < 1.0
    loc = res["localisation"]["4_beacons_normal"]
    assert loc["ls"]["mean_cm"] < loc["fd"]["mean_cm"] < 50
    assert res["speed"]["ls"]["ops_per_estimate"] > 50 * res["speed"]["fd"]["ops_per_estimate"]
    # LS is near-efficient at moderate noise: RMS error within 0.9..2x of the Cramer-Rao bound
    n40 = res["noise"]["40dB"]
    assert 0.9 * n40["crlb_rms_deg"] < n40["ls"]["rms_deg"] < 2.0 * n40["crlb_rms_deg"]
    assert n40["fd"]["rms_deg"] > n40["ls"]["rms_deg"]


# --------------------------------------------------------------------------- properties, seed rate
from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 10.0), min_size=16, max_size=16), st.integers(1, 15))
def test_fd_rotation_equivariance(vals, shift):
    """Rolling the channels by s moves the FD bearing by exactly s * 360/N."""
    psi = np.asarray(vals)
    a, b = E.bearing_fd(psi), E.bearing_fd(np.roll(psi, shift))
    if a["status"] != "ok":
        assert b["status"] in ("ok", "no_signal")
        return
    if a["quality"] < 1e-6:
        return
    assert abs(array.wrap_deg(b["bearing_deg"] - a["bearing_deg"] - shift * 22.5)) < 1e-6


@settings(max_examples=40, deadline=None)
@given(st.floats(-180, 180), st.integers(1, 15), st.floats(0.1, 10.0))
def test_ls_rotation_equivariance_and_scale_invariance(phi, shift, scale):
    """With identical channels and M a multiple of N, rolling shifts the LS bearing by
    s * 360/N; scaling Psi changes lambda, not the bearing."""
    ideal = array.make_array(16, seed=None)
    m = 160
    r = ideal.response(np.arange(m) * 360.0 / m).T          # (16, m)
    cal = E.LsCalibration(r)
    psi = ideal.response(phi) + 0.01 * np.cos(np.arange(16))
    a = E.bearing_ls(psi, cal)
    b = E.bearing_ls(np.roll(psi, shift), cal)
    c = E.bearing_ls(scale * psi, cal)
    assert abs(array.wrap_deg(b["bearing_deg"] - a["bearing_deg"] - shift * 22.5)) < 1e-6
    assert abs(array.wrap_deg(c["bearing_deg"] - a["bearing_deg"])) < 1e-9
    assert abs(c["lambda"] * scale - a["lambda"]) < 1e-9 * a["lambda"]


def test_seed_rate_mux_adc_to_bearings(arr, cal):
    """The seed's multiplexed ADC (40 kS/s per channel, tones below 20 kHz): samples ->
    single-bin DFT amplitudes -> LS / FD bearings close to the truth."""
    rng = np.random.default_rng(12)
    pose = scene.Pose(2.0, 2.0, heading_deg=-20.0)
    freqs = [4e3, 5e3, 6e3, 8e3]
    beacons = [scene.Beacon(x, y, freq_hz=f) for (x, y), f in
               zip([(0.05, 1.3), (4.95, 1.3), (4.95, 2.7), (2.5, 3.95)], freqs)]
    amps = scene.amplitudes(arr, pose, beacons)
    x = scene.adc_samples(amps, freqs, 40e3, 1000, 1500.0 / amps.sum(axis=0).max(), mux=True,
                          noise_lsb=2.0, rng=rng)
    got = scene.dft_amplitudes(x, freqs, 40e3, mux=True)
    truth = scene.true_bearings(pose, beacons)
    for k in range(4):
        assert abs(array.wrap_deg(E.bearing_ls(got[k], cal)["bearing_deg"] - truth[k])) < 1.0
        assert abs(array.wrap_deg(E.bearing_fd(got[k])["bearing_deg"] - truth[k])) < 2.0


def test_seed_rate_tone_path_integer_model(arr, cal):
    """The same tone-path parameters at the seed's rate: NCH = 16, DECIM = 2 on 40 kS/s
    multiplexed samples (filter rate 20 kS/s, tones 4/5/6/8 kHz) -> bearings from sqrt(sums)."""
    from psdrx.hw import tone
    from psdrx import design

    p = tone.ToneHwParams(nch=16, nbands=4, decim=2)
    freqs = (4e3, 5e3, 6e3, 8e3)
    coefs = design.bank_coefs(p, tones_hz=freqs, noise_hz=4.5e3, bw_hz=400.0, fs=40e3)
    pose = scene.Pose(2.5, 2.0, heading_deg=75.0)
    beacons = [scene.Beacon(x, y, freq_hz=f) for (x, y), f in
               zip([(0.05, 1.3), (4.95, 1.3), (4.95, 2.7), (2.5, 3.95)], freqs)]
    amps = scene.amplitudes(arr, pose, beacons)
    x = scene.adc_samples(amps, freqs, 40e3, 2400, 1500.0 / amps.sum(axis=0).max(), mux=True,
                          noise_lsb=2.0, rng=np.random.default_rng(2))
    out = tone.run_tone_path(x, p, coefs, hop=200, k=2)
    assert len(out["res"]) == 5
    a = np.sqrt(out["res"][-1, :4].astype(float))
    truth = scene.true_bearings(pose, beacons)
    for k in range(4):
        assert abs(array.wrap_deg(E.bearing_ls(a[k], cal)["bearing_deg"] - truth[k])) < 2.0
