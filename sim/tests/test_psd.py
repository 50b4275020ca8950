"""psdrx.psd: corner-electrode model and its exact inversion by eq 1-2."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from psdrx import psd

coord = st.floats(-4.5, 4.5, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(coord, coord, st.floats(1e-3, 1e6))
def test_split_inverted_exactly(x, y, scale):
    f = psd.electrode_split(x, y)
    assert f.shape == (4,)
    assert np.all(f >= 0)
    assert abs(f.sum() - 1) < 1e-15
    xe, ye = psd.impact_point(scale * f)
    assert abs(xe - x) < 1e-12 and abs(ye - y) < 1e-12


def test_split_formula_and_order():
    # Spot at (+Lx/4, +Ly/4): u = v = 0.5 -> X1 (1-u)(1-v)/4, X2 (1+u)(1+v)/4, ...
    f = psd.electrode_split(2.25, 2.25)
    np.testing.assert_allclose(f, [0.25 * 0.25, 0.25 * 2.25, 0.25 * 0.75, 0.25 * 0.75])
    # Corners: all current on one electrode.
    np.testing.assert_allclose(psd.electrode_split(4.5, 4.5), [0, 1, 0, 0])
    np.testing.assert_allclose(psd.electrode_split(-4.5, -4.5), [1, 0, 0, 0])
    np.testing.assert_allclose(psd.electrode_split(4.5, -4.5), [0, 0, 1, 0])
    np.testing.assert_allclose(psd.electrode_split(-4.5, 4.5), [0, 0, 0, 1])


def test_vectorised_shapes_and_non_square_area():
    x = np.linspace(-3, 3, 12).reshape(3, 4)
    y = np.linspace(2, -2, 12).reshape(3, 4)
    f = psd.electrode_split(x, y, lx=6.0, ly=4.0)
    assert f.shape == (3, 4, 4)
    xe, ye = psd.impact_point(f, lx=6.0, ly=4.0)
    np.testing.assert_allclose(xe, x, atol=1e-13)
    np.testing.assert_allclose(ye, y, atol=1e-13)


@pytest.mark.parametrize("x,y", [(4.6, 0), (0, -4.51), (np.nan, 0), (0, np.inf)])
def test_split_off_area_is_an_error(x, y):
    with pytest.raises(ValueError):
        psd.electrode_split(x, y)
    assert not psd.on_area(x, y)


@pytest.mark.parametrize("v", [[np.nan, 1, 1, 1], [1, np.inf, 1, 1], [0, 0, 0, 0],
                               [-1, -1, 0.5, 0.5]])
def test_impact_point_bad_input(v):
    with pytest.raises(ValueError):
        psd.impact_point(np.array(v, dtype=float))


def test_impact_point_bad_shape():
    with pytest.raises(ValueError):
        psd.impact_point(np.ones(3))
