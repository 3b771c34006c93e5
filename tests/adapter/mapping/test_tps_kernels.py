"""The compiled TPS evaluation (map, jacobian) against the numpy formulas and known answers."""

from __future__ import annotations

import numpy as np
import pytest

from adapter.mapping.tps import TPSMap
from tests.adapter.numpy_reference import NumpyTPS


@pytest.mark.parametrize(("dim", "kernel", "seed"), [(2, "r2logr", 0), (3, "r2logr", 1),
                                                     (3, "r", 2), (2, "r", 3)])
def test_compiled_tps_equals_the_numpy_formulas(dim: int, kernel: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    S = rng.uniform([0, 0, 0], [5, 4, 1], (25, 3))
    T = S + rng.normal(0, 0.1, S.shape)
    m = TPSMap(S, T, dim=dim, kernel=kernel)
    ref = NumpyTPS(m)
    P = rng.uniform([-1, -1, -0.5], [6, 5, 2], (40, 3))
    P[:5] = S[:5]  # on control points: r = 0 in the kernel
    np.testing.assert_allclose(m.map(P), ref.map(P), rtol=0, atol=1e-11)
    np.testing.assert_allclose(m.jacobian(P), ref.jacobian(P), rtol=0, atol=1e-10)
    grid = P.reshape(4, 10, 3)  # any batch shape
    assert m.map(grid).shape == (4, 10, 3) and m.jacobian(grid).shape == (4, 10, 3, 3)
    np.testing.assert_array_equal(m.map(grid), m.map(P).reshape(4, 10, 3))
    np.testing.assert_array_equal(m.map_point(P[7]), m.map(P[7:8])[0])
    if dim == 2:
        np.testing.assert_array_equal(m.map(P)[:, 2], P[:, 2])  # the height is kept


def test_compiled_tps_known_answers() -> None:
    """Interpolation (F(s_i) = t_i), affine reproduction with its exact Jacobian, and the Jacobian
    against central differences."""
    rng = np.random.default_rng(7)
    S = rng.uniform(0, 1, (12, 3))
    A = np.array([[1.1, 0.2, 0.0], [-0.1, 0.9, 0.1], [0.05, 0.0, 1.3]])
    b = np.array([0.3, -0.2, 0.1])
    lin = TPSMap(S, S @ A + b)
    P = rng.uniform(-1, 2, (9, 3))
    np.testing.assert_allclose(lin.map(P), P @ A + b, atol=1e-9)
    np.testing.assert_allclose(lin.jacobian(P), np.broadcast_to(A.T, (9, 3, 3)), atol=1e-9)
    T = S + rng.normal(0, 0.1, S.shape)
    warp = TPSMap(S, T)
    np.testing.assert_allclose(warp.map(S), T, atol=1e-9)
    h = 1e-6
    fd = np.stack([(warp.map(P + h * e) - warp.map(P - h * e)) / (2 * h) for e in np.eye(3)],
                  axis=2)
    np.testing.assert_allclose(warp.jacobian(P), fd, atol=1e-6)
