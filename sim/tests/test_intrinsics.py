"""Bench error sources (PSD sheet nonlinearity, tangential lens, blur) and the intrinsics
calibration (psdrx.calib.calibrate_intrinsics): recovery of randomly drawn intrinsics, the
OpenCV calibrateCamera oracle, bad input."""

import numpy as np
import pytest

from psdrx import calib, psd, workbench
from psdrx.geometry import Lens, distort, undistort
from psdrx.scenario import Agent, Noise, Receiver, Scenario, Static, _optics
from psdrx.geometry import Plane


def test_sheet_ideal_and_datasheet_scale():
    x = np.linspace(-4.5, 4.5, 19)
    X, Y = np.meshgrid(x, x)
    ideal = psd.Sheet(error_um=0.0)
    mx, my = ideal.measured(X, Y)
    assert np.array_equal(mx, X) and np.array_equal(my, Y)
    s = psd.Sheet(error_um=150.0)
    mx, my = s.measured(X, Y)
    e = np.hypot(mx - X, my - Y) * 1e3
    inner = (np.abs(X) <= 3.6 + 1e-9) & (np.abs(Y) <= 3.6 + 1e-9)
    assert abs(e[inner].max() - 150.0) < 15.0        # grid interpolation of the 80 % edge
    assert e[9, 9] < 1.0                              # centre: no error
    assert e.max() > e[inner].max()                   # grows towards the edges
    # the split still sums to 1 and eq 1-2 on it gives the sheet's response
    fr = s.split(X, Y)
    assert np.allclose(fr.sum(-1), 1.0)
    px, py = psd.impact_point(fr)
    assert np.allclose(px, np.clip(mx, -4.5, 4.5)) and np.allclose(py, np.clip(my, -4.5, 4.5))


def test_sheet_device_variation_is_seeded():
    a, b, c = psd.Sheet(seed=1), psd.Sheet(seed=1), psd.Sheet(seed=2)
    p = (np.array([3.0, -2.0]), np.array([1.5, 3.9]))
    assert np.array_equal(a.measured(*p)[0], b.measured(*p)[0])
    assert not np.allclose(a.measured(*p)[0], c.measured(*p)[0])
    assert not np.allclose(a.measured(*p)[0], psd.Sheet().measured(*p)[0])


def test_blur_no_shift_inside_shift_at_the_edge():
    """The sheet's potentials are harmonic: a blur disc inside the area averages to its
    centre (mean-value property) on the ideal and on the nonlinear sheet; at the edge the
    light beyond the area is lost and the response moves inwards."""
    ideal = psd.Sheet(error_um=0.0)
    nl = psd.Sheet(error_um=150.0)
    for sheet in (ideal, nl):
        c = np.array(psd.impact_point(sheet.split(3.0, 2.0)))
        for r in (0.1, 0.3):
            b = np.array(psd.impact_point(sheet.split(3.0, 2.0, r)))
            assert np.hypot(*(b - c)) < 2e-6            # < 2 nm (quadrature of the spline)
        e = np.array(psd.impact_point(sheet.split(4.4, 0.0)))
        eb = np.array(psd.impact_point(sheet.split(4.4, 0.0, 0.3)))
        assert eb[0] < e[0] - 0.01
    # 25.4 mm aperture, f = 16 mm focused at infinity: 0.2 mm blur radius at 1 m
    assert abs(psd.defocus_blur_radius_mm(25.4, 16.0, 1000.0) - 0.2032) < 1e-3


def test_scenario_uses_the_sheet():
    P = np.array([[300.0, 200.0, 1500.0]])
    a = Agent()
    lin = _optics(P, np.array([0, 0, 1.0]), a, Receiver())[0]
    sh = _optics(P, np.array([0, 0, 1.0]), a, Receiver(sheet=psd.Sheet()))[0]
    assert np.allclose(lin.sum(), sh.sum())
    xl = psd.impact_point(lin[0])
    xs = psd.impact_point(sh[0])
    assert np.hypot(xs[0] - xl[0], xs[1] - xl[1]) > 0.01


def test_tangential_lens_roundtrip_and_radial_path():
    lens = Lens(16.3, 0.2, -0.1, 0.05, -0.2, 9e-4, -7e-4, 16.45)
    x = np.linspace(-4.4, 4.4, 23)
    X, Y = np.meshgrid(x, x)
    xd, yd = distort(X, Y, lens)
    xu, yu = undistort(xd, yd, lens)
    assert np.max(np.abs(xu - X)) < 1e-12 and np.max(np.abs(yu - Y)) < 1e-12
    assert Lens(16, 0, 0, 0.1, 0).radial_only and not lens.radial_only
    with pytest.raises(ValueError, match="invert"):
        undistort(np.array([4.5]), np.array([4.5]), Lens(16, 0, 0, -2.0, 0, 1e-3))


def _views(lens, seed, poses=workbench.CAL_POSES[:6], T=None, noise=workbench.SPOT_NOISE_MM):
    rng = np.random.default_rng(seed)
    T = workbench.grid_template(6, 6, 80.0) if T is None else T
    dev = workbench.Device(lens=lens)
    return T, workbench.calibration_views(dev, T, rng, poses=poses, placement_mm=0.0,
                                      noise_mm=noise, n_avg=1)


def _random_lens(rng):
    """Held-out intrinsics: drawn here, never the defaults of psdrx.workbench."""
    return Lens(f_mm=rng.uniform(14.0, 18.0), cx_mm=rng.uniform(-0.4, 0.4),
                cy_mm=rng.uniform(-0.4, 0.4), k1=rng.uniform(-0.15, 0.15),
                k2=rng.uniform(-0.1, 0.1), p1=rng.uniform(-1e-3, 1e-3),
                p2=rng.uniform(-1e-3, 1e-3), fy_mm=None)


def test_recovers_random_intrinsics():
    rng = np.random.default_rng(314159)
    lens = _random_lens(rng)
    T, V = _views(lens, 7)
    r = calib.calibrate_intrinsics(T, V, nonlin=False)
    true = [lens.fx, lens.fy, lens.cx_mm, lens.cy_mm, lens.k1, lens.k2, lens.p1, lens.p2]
    z = (r["values"] - true) / r["std"]
    assert np.all(np.abs(z) < 4.5), dict(zip(r["names"], z))
    assert abs(r["rms_um"] - 2.0 * np.sqrt(2)) < 0.5          # 2 um per axis
    assert r["std"][0] < 0.02                                 # fx to better than 20 um


def test_opencv_oracle():
    """OpenCV's calibrateCamera (its own initialisation and LM) on the same views: the same
    model (pinhole + k1, k2, p1, p2, no k3, no skew) and the same cost, so the optimum agrees
    well inside our standard deviations, and so do the standard deviations."""
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(271828)
    lens = _random_lens(rng)
    T, V = _views(lens, 11)
    r = calib.calibrate_intrinsics(T, V, nonlin=False)
    # sensor mm -> "pixels" of 1 um with the origin at the sensor corner
    obj = [np.c_[T, np.zeros(len(T))].astype(np.float32)] * len(V)
    img = [((v + 4.5) * 1000.0).astype(np.float32).reshape(-1, 1, 2) for v in V]
    flags = cv2.CALIB_FIX_K3
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    out = cv2.calibrateCameraExtended(obj, img, (9000, 9000), None, None, flags=flags,
                                      criteria=crit)
    rms, K, dist, _, _, std_i = out[:6]
    cvv = np.array([K[0, 0] / 1e3, K[1, 1] / 1e3, K[0, 2] / 1e3 - 4.5, K[1, 2] / 1e3 - 4.5,
                    dist[0, 0], dist[0, 1], dist[0, 2], dist[0, 3]])
    cvs = np.array([std_i[0, 0] / 1e3, std_i[1, 0] / 1e3, std_i[2, 0] / 1e3,
                    std_i[3, 0] / 1e3, std_i[4, 0], std_i[5, 0], std_i[6, 0], std_i[7, 0]])
    z = (r["values"] - cvv) / r["std"]
    assert np.all(np.abs(z) < 0.05), dict(zip(r["names"], z))
    assert np.all(np.abs(r["std"] / cvs - 1) < 0.1), r["std"] / cvs
    assert abs(rms - r["rms_um"]) < 1e-4 * r["rms_um"]     # px of 1 um; RMS of the 2-D error


def test_nonlinearity_fit_reduces_residuals():
    dev = workbench.draw_device(1234, sheet=True, blur=True)
    rng = np.random.default_rng(5)
    T = workbench.grid_template(7, 7, 70.0)
    V = workbench.calibration_views(dev, T, rng, placement_mm=0.0)
    lin = calib.calibrate_intrinsics(T, V, nonlin=False)
    nl = calib.calibrate_intrinsics(T, V, nonlin=True)
    assert nl["rms_um"] < 0.5 * lin["rms_um"]
    assert len(nl["values"]) == 8 + calib.N_NONLIN


def test_an_ideal_receiver_with_the_sheet_correction_is_no_worse_than_without():
    # the sheet correction's linear and radial terms trade off with fx, fy, cx, cy, k1: on an
    # ideal PSD the fit runs along that valley; the Gauss-Newton polish after LM must not
    # leave the LM optimum for a point of higher cost (it once went from 3.9 to 27 um)
    dev = workbench.Device(lens=Lens(), sheet=None, blur=False)
    T = workbench.grid_template(7, 7, 70.0)
    V = workbench.calibration_views(dev, T, np.random.default_rng(3003))
    with_nl = calib.calibrate_intrinsics(T, V, nonlin=True)
    without = calib.calibrate_intrinsics(T, V, nonlin=False)
    assert with_nl["rms_um"] <= without["rms_um"] * (1 + 1e-9)
    assert with_nl["rms_um"] < 5.0


def test_bad_input():
    lens = Lens(16.2, 0.1, 0.1, 0.02, 0.0)
    T, V = _views(lens, 3, poses=workbench.CAL_POSES[:3])
    with pytest.raises(ValueError, match="at least 3 views"):
        calib.calibrate_intrinsics(T, V[:2])
    with pytest.raises(ValueError, match="parallel"):
        calib.calibrate_intrinsics(T, np.array([V[0]] * 3))
    with pytest.raises(ValueError, match="all 36 template points"):
        calib.calibrate_intrinsics(T, V[:, :-1])
    bad = V.copy()
    bad[1, 4, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        calib.calibrate_intrinsics(T, bad)
    line = np.c_[np.arange(36.0), 2 * np.arange(36.0)]
    with pytest.raises(ValueError, match="collinear"):
        calib.calibrate_intrinsics(line, V)
    with pytest.raises(ValueError, match="at least 5 template points"):
        calib.calibrate_intrinsics(T[:4], V[:, :4])


def _plane_trials(n_trials, seed, noise=2e-3):
    from psdrx import geometry
    lens = Lens()
    plane = Plane.tilted(3800.0, 35.0, 0.0)
    T = np.array([[0, 0], [600, 0], [0, 600], [-600, 0], [0, -600.0]])
    rng = np.random.default_rng(seed)
    P = plane.to_frame(T)
    x, y = geometry.project(P, lens)
    for _ in range(n_trials):
        yield lens, plane, T, P, np.c_[x, y] + rng.normal(0, noise, (5, 2))


def test_plane_refinement_matches_opencv_solvepnp_lm():
    """The refined plane pose is OpenCV's solvePnP + solvePnPRefineLM optimum on the same
    points (same model, same cost); the closed form alone is worse."""
    cv2 = pytest.importorskip("cv2")
    K = np.array([[16000.0, 0, 4500.0], [0, 16000.0, 4500.0], [0, 0, 1]])  # 1 um pixels
    err_cf, err_lm = [], []
    for lens, plane, T, P, imp in _plane_trials(40, 3):
        r = calib.calibrate_plane(T, imp, lens)
        obj = np.c_[T, np.zeros(5)].astype(np.float64)
        img = ((imp + 4.5) * 1000.0).astype(np.float64)
        ok, rv, tv = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_ITERATIVE)
        rv, tv = cv2.solvePnPRefineLM(obj, img, K, None, rv, tv,
                                      (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200,
                                       1e-14))
        Rcv = cv2.Rodrigues(rv)[0]
        assert np.allclose(r["t"], tv.ravel(), rtol=0, atol=1e-3 * np.linalg.norm(tv))
        assert np.allclose(r["R"], Rcv, atol=1e-5)
        # position error of the farthest LED's ray on the fitted plane
        ray = P[1] / P[1][2]
        for R, t, acc in ((r["R_closed_form"], r["t_closed_form"], err_cf), (r["R"], r["t"], err_lm)):
            n = R[:, 2]
            acc.append(np.linalg.norm((n @ t) / (n @ ray) * ray - P[1]))
    rms_cf = np.sqrt(np.mean(np.square(err_cf)))
    rms_lm = np.sqrt(np.mean(np.square(err_lm)))
    assert rms_lm < 0.9 * rms_cf


def test_plane_uncertainty_is_honest():
    """sigma_edge_mm predicts the real position error at the template edge (Monte Carlo RMS
    within 30 %) where rms_residual_mm understates it several times."""
    errs, sig, res = [], [], []
    for lens, plane, T, P, imp in _plane_trials(150, 9):
        r = calib.calibrate_plane(T, imp, lens, sigma_mm=2e-3)
        ray = P[1] / P[1][2]
        n = r["R"][:, 2]
        errs.append(np.linalg.norm((n @ r["t"]) / (n @ ray) * ray - P[1]))
        sig.append(r["sigma_edge_mm"])
        res.append(r["rms_residual_mm"])
    real = np.sqrt(np.mean(np.square(errs)))
    assert 0.7 < np.sqrt(np.mean(np.square(sig))) / real < 1.3
    assert real > 3 * np.mean(res)


def test_solve_applies_the_correction_before_undistortion():
    from psdrx.reference import SolveConfig, solve_full
    lens = Lens(16.2, 0.1, -0.1, 0.03, 0.0, 5e-4, -3e-4, 16.3)
    nl = tuple(0.01 * (j + 1) * (-1) ** j for j in range(calib.N_NONLIN))
    v = psd.electrode_split(np.array([2.0, -3.0]), np.array([1.0, 3.5])) * 700.0
    a = solve_full(v, SolveConfig(lens=lens, nonlin=nl))
    xc, yc = calib.psd_correct(a["impact"][:, 0], a["impact"][:, 1], nl)
    xu, yu = undistort(xc, yc, lens)
    assert np.allclose(a["impact_u"], np.c_[xu, yu], atol=1e-13)
    b = solve_full(v, SolveConfig(lens=lens))
    assert np.all(np.hypot(*(a["impact_u"] - b["impact_u"]).T) > 1e-3)


def test_z_sensitivity_section4():
    from psdrx import sensitivity as sz
    th = np.radians(np.linspace(-15, 15, 7))
    dA, dB, dC, dD = sz.z_partials(sz.PLANES["coplanar"].as_tuple(), th, np.zeros(7))
    # coplanar plane at 4 m: dZ/dD = -1, dZ/dC = D = -4000 on the axis, dZ/dA odd in theta
    assert np.allclose(dD, -1.0) and np.isclose(dC[3], -4000.0) and np.isclose(dA[3], 0.0)
    assert np.allclose(dA, -dA[::-1])
    pl = (0.0, -1.0, 3.7321, -14928.20)
    e = sz.aoa_errors(pl, th, np.radians(0.1))
    assert np.all(e[2] > 0) and np.all(e[1] > e[2] * 0.2)      # X/Y and Z errors on the incline
    assert np.allclose(sz.aoa_errors(sz.PLANES["coplanar"].as_tuple(), th, 1e-3)[2], 0, atol=1e-9)
    w = sz.z_error_template(pl, th, 10.0, n_trials=20)
    assert np.all(w > 0.5) and np.all(w < 200)                  # tens of mm for 1 cm errors
