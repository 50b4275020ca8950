"""psdrx.calib: plane calibration from a template (eq 6-12) and electrical calibration."""

import numpy as np
import pytest

from psdrx import calib, scenario as s
from psdrx.geometry import (Lens, Plane, aoa, intersect_plane, project, rotation_xy,
                            undistort)

LENS = Lens(16.0, 0.04, -0.03, -0.02, 0.002)
TEMPLATE = np.array([[0, 0], [600, 0], [1200, 0], [0, 600], [600, 600], [1200, 600],
                     [0, 1200], [600, 1200], [1200, 1200]], dtype=float)


def _truth(tilt=(12.0, -8.0), t=(-500.0, -450.0, 3000.0)):
    R = rotation_xy(*tilt)
    t = np.asarray(t)
    P = (R @ np.c_[TEMPLATE, np.zeros(len(TEMPLATE))].T).T + t
    x, y = project(P, LENS)
    return R, t, P, np.c_[x, y]


def _plane_errors(res, R, t):
    pl = Plane.from_normal_point(R[:, 2], t)
    n = np.array(res["plane"][:3])
    ang = np.degrees(np.arccos(min(1.0, abs(n @ pl.normal))))
    # Depth error at the template centre along the optical ray.
    c = R @ np.array([600.0, 600.0, 0.0]) + t
    dz = pl.distance(c) - (c @ n + res["plane"][3])
    return ang, dz


def test_noise_free_exact():
    R, t, P, imp = _truth()
    res = calib.calibrate_plane(TEMPLATE, imp, LENS)
    np.testing.assert_allclose(res["R"], R, atol=1e-9)
    np.testing.assert_allclose(res["t"], t, atol=1e-6)
    np.testing.assert_allclose(res["points_mm"], P, atol=1e-6)
    ang, dz = _plane_errors(res, R, t)
    assert ang < 1e-9 and abs(dz) < 1e-6
    assert res["rms_residual_mm"] < 1e-6 and res["rms_reproj_mm"] < 1e-9
    assert abs(np.linalg.det(res["R"]) - 1) < 1e-12
    # Four points are the minimum.
    res4 = calib.calibrate_plane(TEMPLATE[[0, 2, 6, 8]], imp[[0, 2, 6, 8]], LENS)
    assert _plane_errors(res4, R, t)[0] < 1e-8


def test_noisy_template_within_predicted_error():
    """Impact noise sigma_i: the Monte-Carlo spread of the plane (normal angle, depth at the
    template centre) matches the first-order prediction (Jacobian x sigma), and the
    in-plane residual matches sigma_i * H / f scaled by the lost degrees of freedom."""
    R, t, P, imp = _truth()
    sig = 0.002                                   # mm on the sensor (2 um)
    res0 = calib.calibrate_plane(TEMPLATE, imp, LENS)
    # First-order prediction of the plane error by finite differences.
    base = np.r_[res0["plane"][:3], res0["plane"][3]]
    J = np.empty((4, imp.size))
    h = 1e-6
    for j in range(imp.size):
        d = np.zeros(imp.size)
        d[j] = h
        p1 = calib.calibrate_plane(TEMPLATE, imp + d.reshape(imp.shape), LENS)["plane"]
        p0 = calib.calibrate_plane(TEMPLATE, imp - d.reshape(imp.shape), LENS)["plane"]
        J[:, j] = (np.array(p1) - np.array(p0)) / (2 * h)
    pred_D = sig * np.linalg.norm(J[3])
    rng = np.random.default_rng(7)
    true_plane = Plane.from_normal_point(R[:, 2], t)
    Ds, res_mm, raw_mm = [], [], []
    for _ in range(300):
        noisy = imp + sig * rng.standard_normal(imp.shape)
        r = calib.calibrate_plane(TEMPLATE, noisy, LENS)
        Ds.append(r["plane"][3])
        res_mm.append(r["rms_residual_mm"])
        # The same noisy rays on the TRUE plane: the in-plane error the noise alone makes.
        xu, yu = undistort(noisy[:, 0], noisy[:, 1], LENS)
        Q = intersect_plane(*aoa(xu, yu, LENS), true_plane)
        raw_mm.append(np.sqrt(np.mean(np.sum((Q - P) ** 2, axis=1))))
    Ds = np.array(Ds)
    assert np.std(Ds) == pytest.approx(pred_D, rel=0.2)
    assert np.all(np.abs(Ds - base[3]) < 5 * pred_D)
    # The residual is of the order of the noise's own in-plane error (the DLT + SVD
    # re-orthonormalisation is not a least-squares fit of R, t, so it can exceed it a bit).
    ratio = np.mean(res_mm) / np.mean(raw_mm)
    assert 0.5 < ratio < 1.5, ratio


def test_bad_inputs():
    R, t, P, imp = _truth()
    with pytest.raises(ValueError, match="at least 4"):
        calib.calibrate_plane(TEMPLATE[:3], imp[:3], LENS)
    line = np.c_[np.arange(6) * 100.0, np.arange(6) * 50.0]
    with pytest.raises(ValueError, match="collinear"):
        calib.calibrate_plane(line, imp[:6], LENS)
    bad = imp.copy()
    bad[2, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        calib.calibrate_plane(TEMPLATE, bad, LENS)
    with pytest.raises(ValueError):
        calib.calibrate_plane(TEMPLATE, imp[:5], LENS)


def test_electrical_and_noise_floor():
    v = np.array([[10.0, 20.0, 30.0, 40.0]])
    # V = gain * (V_raw - offset), the application's convention
    np.testing.assert_allclose(calib.electrical(v, [1, 0.5, 0.25, 2], [0, 0, 0, 4]),
                               [[10, 10, 7.5, 72]])
    with pytest.raises(ValueError):
        calib.electrical(v, [1, 0, 1, 1], 0)
    with pytest.raises(ValueError):
        calib.electrical(np.array([[np.nan, 1, 1, 1]]), 1, 0)
    np.testing.assert_allclose(calib.remove_noise_floor([4.0, 1.0], [1.0, 2.0]), [3.0, 0.0])


def test_electrical_from_captures_recovers_imbalance():
    imb = (0.02, -0.015, 0.0, 0.01)
    off = (12.0, -7.0, 3.0, 1.0)
    rx = s.Receiver(imbalance=imb, offset_lsb=off)
    dark = s.simulate(s.Scenario(receiver=rx, agents=(s.Agent(power_lsb=0.0),),
                                 noise=s.Noise(None)), n_samples=200_000).adc
    # Dark capture has only the offsets; add the TIA noise by hand (no agent to define SNR).
    rng = np.random.default_rng(0)
    dark = dark + 2.0 * rng.standard_normal(dark.shape)
    flat_sc = s.Scenario(receiver=rx, agents=(s.Agent(trajectory=s.Static((0, 0)),
                                                      power_lsb=8000.0),),
                         noise=s.Noise(30.0))
    flat = s.simulate(flat_sc, n_samples=200_000, seed=1).adc
    cal = calib.electrical_from_captures(dark, flat)
    g = rx.gains()
    # correction factors: gain * g equalises the channels, reciprocals average 1
    np.testing.assert_allclose(cal["gain"], g.mean() / g, rtol=2e-3)
    assert np.mean(1.0 / cal["gain"]) == pytest.approx(1.0, rel=1e-12)
    flat_cal = calib.electrical(flat.std(axis=0), cal["gain"], 0.0)
    assert np.ptp(flat_cal) / flat_cal.mean() < 3e-3
    np.testing.assert_allclose(cal["offset"], off, atol=0.05)
    np.testing.assert_allclose(cal["noise_var"], 4.0 + 1 / 12, rtol=0.03)
    with pytest.raises(ValueError, match="no signal"):
        calib.electrical_from_captures(dark, dark)
