"""Property-based tests (hypothesis): invariants that must hold for any valid input."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adapter.errors import MappingError
from adapter.mapping.tps import AffineMap, TPSMap
from adapter.motion.bvh import read_bvh, write_bvh
from adapter.motion.rotations import mat_to_quat, quat_to_mat, quat_to_rotvec, rotvec_to_mat
from adapter.motion.skeleton import Motion, Skeleton

SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])

rotvecs = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


@SETTINGS
@given(v=rotvecs)
def test_rotation_round_trips(v):
    R = rotvec_to_mat(v)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0
    assert np.allclose(quat_to_mat(mat_to_quat(R)), R, atol=1e-12)
    assert np.allclose(rotvec_to_mat(quat_to_rotvec(mat_to_quat(R))), R, atol=1e-9)


@st.composite
def control_points(draw, dim: int):
    n = draw(st.integers(dim + 2, 14))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    S = rng.uniform(-2.0, 2.0, size=(n, 3))
    if dim == 2:
        S[:, 2] = 0.0
    T = S + rng.normal(scale=0.15, size=S.shape)
    if dim == 2:
        T[:, 2] = 0.0
    return S, T, rng


@SETTINGS
@given(data=control_points(3))
def test_tps_interpolates_any_valid_configuration(data):
    S, T, rng = data
    try:
        f = TPSMap(S, T, dim=3)
    except MappingError:  # a degenerate draw (near-coplanar/duplicate) must be refused cleanly
        return
    assert np.abs(f.map(S) - T).max() < 1e-7
    P = rng.uniform(-2, 2, size=(5, 3))
    J = f.jacobian(P)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd = (f.map(P + e) - f.map(P - e)) / (2 * h)
        assert np.abs(fd - J[:, :, k]).max() < 1e-5


@SETTINGS
@given(data=control_points(3), yaw=st.floats(-np.pi, np.pi), s=st.floats(0.5, 2.0))
def test_tps_and_affine_reproduce_any_similarity_exactly(data, yaw, s):
    S, _, rng = data
    c, sn = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
    t = rng.normal(size=3)
    T = s * S @ R.T + t
    try:
        maps = [TPSMap(S, T, dim=3), AffineMap(S, T, dim=3)]
    except MappingError:
        return
    P = rng.uniform(-3, 3, size=(20, 3))
    for f in maps:
        assert np.abs(f.map(P) - (s * P @ R.T + t)).max() < 1e-7


@SETTINGS
@given(data=control_points(2))
def test_floor_map_keeps_the_query_height(data):
    S, T, rng = data
    try:
        f = TPSMap(S, T, dim=2)
    except MappingError:
        return
    P = rng.uniform(-2, 2, size=(6, 3))
    assert np.array_equal(f.map(P)[:, 2], P[:, 2])


ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1), orders=st.lists(st.sampled_from(ORDERS), min_size=4,
                                                      max_size=4))
def test_bvh_round_trip_any_channel_orders(tmp_path_factory, seed, orders):
    rng = np.random.default_rng(seed)
    sk = Skeleton(("hip", "spine", "neck", "arm"), np.array([-1, 0, 1, 1]),
                  np.array([[0, 0, 0], [0, 0, 0.2], [0, 0, 0.3], [0.15, 0, 0.25]]),
                  end_sites={2: np.array([0, 0, 0.1]), 3: np.array([0.2, 0, 0])},
                  rotation_orders=tuple(orders))
    F = 5
    q = mat_to_quat(rotvec_to_mat(rng.uniform(-1.5, 1.5, size=(F, 4, 3))))
    root = rng.uniform(-1, 1, size=(F, 3)) + [0, 0, 0.9]
    m = Motion(sk, 60.0, root, q)
    path = tmp_path_factory.mktemp("bvh") / "r.bvh"
    write_bvh(m, path, scale=1.0)
    back = read_bvh(path, scale=1.0)
    assert len(back) == F and back.fps == 60.0
    assert np.abs(back.positions() - m.positions()).max() < 1e-6
