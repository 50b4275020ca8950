"""psdrx.geometry: distortion inversion, AoA, projection, plane intersection."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from psdrx.geometry import (Lens, Plane, aoa, distort, intersect_plane, project,
                            project_ideal, undistort)

LENSES = [Lens(), Lens(16.0, 0.1, -0.05, -0.05, 0.01), Lens(16.0, 0.0, 0.0, 0.08, -0.02),
          Lens(12.0, -0.2, 0.3, -0.2, 0.0)]


@pytest.mark.parametrize("lens", LENSES)
def test_undistort_machine_precision(lens):
    rng = np.random.default_rng(1)
    xu = rng.uniform(-4.5, 4.5, 2000)
    yu = rng.uniform(-4.5, 4.5, 2000)
    x, y = distort(xu, yu, lens)
    xr, yr = undistort(x, y, lens)
    assert np.max(np.abs(xr - xu)) < 1e-13
    assert np.max(np.abs(yr - yu)) < 1e-13


def test_undistort_not_invertible():
    lens = Lens(16.0, 0, 0, -0.5, 0.0)          # g(r) = r - 0.5 r^3 peaks at r = 0.816
    gmax = lens.max_radius() * (1 - 0.5 * lens.max_radius() ** 2) * 16
    undistort(0.99 * gmax, 0.0, lens)
    with pytest.raises(ValueError, match="not invertible"):
        undistort(1.01 * gmax, 0.0, lens)
    with pytest.raises(ValueError):
        undistort(np.nan, 0.0, Lens(k1=0.1))


@settings(max_examples=200, deadline=None)
@given(st.floats(-1500, 1500), st.floats(-1500, 1500), st.floats(500, 6000))
def test_project_aoa_intersect_round_trip(X, Y, Z):
    lens = Lens(16.0, 0.05, -0.02, 0.0, 0.0)
    P = np.array([X, Y, Z])
    pl = Plane.from_normal_point([0.1, -0.2, 1.0], P)
    xu, yu = project_ideal(P, lens)
    tx, ty = aoa(xu, yu, lens)
    Q = intersect_plane(tx, ty, pl)
    assert np.allclose(Q, P, atol=1e-9 * Z)


def test_project_with_distortion_and_errors():
    lens = LENSES[1]
    P = np.array([[100.0, -50.0, 2000.0], [0.0, 0.0, 1000.0]])
    x, y = project(P, lens)
    xu, yu = undistort(x, y, lens)
    np.testing.assert_allclose(xu, lens.cx_mm + 16 * P[:, 0] / P[:, 2], atol=1e-12)
    with pytest.raises(ValueError):
        project([0.0, 0.0, -1.0], lens)
    with pytest.raises(ValueError):
        project([[np.nan, 0.0, 1.0]], lens)


def test_intersect_errors():
    pl = Plane.tilted(2000.0)
    with pytest.raises(ValueError, match="parallel"):
        intersect_plane(0.0, 0.0, Plane(1.0, 0.0, 0.0, -100.0))
    with pytest.raises(ValueError, match="behind"):
        intersect_plane(0.0, 0.0, (0.0, 0.0, 1.0, 2000.0))   # plane at Z = -2000
    with pytest.raises(ValueError):
        intersect_plane(np.nan, 0.0, pl)


def test_plane_helpers():
    pl = Plane.tilted(2500.0, 15.0, 0.0)
    assert abs(np.linalg.norm(pl.normal) - 1) < 1e-15 and pl.D < 0
    o = pl.origin()
    np.testing.assert_allclose(o, [0, 0, 2500.0], atol=1e-9)
    e1, e2 = pl.basis()
    assert abs(e1 @ pl.normal) < 1e-15 and abs(e2 @ pl.normal) < 1e-15 and abs(e1 @ e2) < 1e-15
    pts = pl.to_frame(np.array([[100.0, 200.0], [-300.0, 50.0]]))
    np.testing.assert_allclose(pl.distance(pts), 0, atol=1e-9)
    assert abs(np.degrees(np.arccos(pl.normal[2])) - 15.0) < 1e-12
    same = Plane(*(np.array(pl.as_tuple()) * -3.0))
    np.testing.assert_allclose(same.as_tuple(), pl.as_tuple())
    with pytest.raises(ValueError):
        Plane(0, 0, 0, 1)
    with pytest.raises(ValueError):
        Lens(f_mm=0)
