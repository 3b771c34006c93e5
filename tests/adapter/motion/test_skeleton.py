"""Data model and rotation helpers: known answers and properties."""

from __future__ import annotations

import numpy as np
import pytest

from adapter.errors import MotionError
from adapter.motion.rotations import (
    euler_deg_to_mat,
    mat_to_euler_deg,
    mat_to_quat,
    mat_to_rotvec,
    quat_mul,
    quat_to_mat,
    quat_to_rotvec,
    rotvec_to_mat,
    rotvec_to_quat,
    yaw_rotation,
)
from adapter.motion.skeleton import Motion, Skeleton, fk

rng = np.random.default_rng(0)


def chain_skeleton() -> Skeleton:
    """Root -> a (0.5 m up) -> b (0.3 m along +x)."""
    return Skeleton(
        names=("root", "a", "b"),
        parents=np.array([-1, 0, 1]),
        offsets=np.array([[0, 0, 0], [0, 0, 0.5], [0.3, 0, 0]], float),
    )


def test_quaternion_matrix_rotvec_agree():
    v = rng.normal(size=(50, 3))
    q = rotvec_to_quat(v)
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0)
    assert np.allclose(quat_to_mat(q), rotvec_to_mat(v), atol=1e-12)
    R = quat_to_mat(q)
    assert np.allclose(quat_to_mat(mat_to_quat(R)), R, atol=1e-12)
    assert np.allclose(rotvec_to_mat(mat_to_rotvec(R)), R, atol=1e-10)
    assert np.allclose(rotvec_to_mat(quat_to_rotvec(q)), R, atol=1e-10)


def test_quat_mul_composes_like_matrices():
    a, b = rotvec_to_quat(rng.normal(size=(10, 3))), rotvec_to_quat(rng.normal(size=(10, 3)))
    assert np.allclose(quat_to_mat(quat_mul(a, b)), quat_to_mat(a) @ quat_to_mat(b), atol=1e-12)


def test_small_angle_exp_map_is_accurate():
    v = np.array([1e-9, -2e-9, 3e-10])
    R = rotvec_to_mat(v)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-15)
    assert np.allclose(mat_to_rotvec(R), v, atol=1e-15)


def test_euler_order_is_intrinsic_bvh_convention():
    # "ZXY" with (90, 0, 0): pure Rz(90) maps x to y.
    R = euler_deg_to_mat(np.array([90.0, 0, 0]), "ZXY")
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    a = np.array([30.0, -20.0, 45.0])
    Rz = euler_deg_to_mat(np.array([a[0], 0, 0]), "ZXY")
    Rx = euler_deg_to_mat(np.array([0, a[1], 0]), "ZXY")
    Ry = euler_deg_to_mat(np.array([0, 0, a[2]]), "ZXY")
    assert np.allclose(euler_deg_to_mat(a, "ZXY"), Rz @ Rx @ Ry, atol=1e-12)
    assert np.allclose(mat_to_euler_deg(euler_deg_to_mat(a, "ZXY"), "ZXY"), a, atol=1e-9)


def test_yaw_rotation_quarter_turn():
    assert np.allclose(yaw_rotation(np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_fk_known_positions():
    sk = chain_skeleton()
    rots = np.tile([1.0, 0, 0, 0], (3, 1))
    # rotate joint a by 90 deg about z: b's offset +x becomes +y
    rots[1] = rotvec_to_quat(np.array([0, 0, np.pi / 2]))
    pos, rot = fk(sk, np.array([1.0, 2.0, 0.0]), rots)
    assert np.allclose(pos, [[1, 2, 0], [1, 2, 0.5], [1, 2.3, 0.5]], atol=1e-12)
    assert np.allclose(rot[2], quat_to_mat(rots[1]), atol=1e-12)


def test_fk_vectorised_equals_per_frame():
    sk = chain_skeleton()
    F = 7
    root = rng.normal(size=(F, 3))
    rots = rotvec_to_quat(rng.normal(size=(F, 3, 3)))
    pos_all = fk(sk, root, rots)[0]
    for i in range(F):
        assert np.allclose(pos_all[i], fk(sk, root[i], rots[i])[0], atol=1e-12)


def test_motion_streams_and_slices():
    sk = chain_skeleton()
    F = 10
    m = Motion(sk, 120.0, rng.normal(size=(F, 3)), rotvec_to_quat(rng.normal(size=(F, 3, 3))))
    frames = list(m.frames())
    assert len(frames) == F and np.array_equal(frames[3].root_pos, m.root_pos[3])
    d = m.slice(step=4)
    assert d.fps == 30.0 and len(d) == 3
    assert len(m.drop_first()) == F - 1
    assert m.duration == pytest.approx(9 / 120)


@pytest.mark.parametrize(
    "names,parents,offsets,match",
    [
        (("r", "a"), [-1, 0], [[0, 0, 0]], "offsets"),
        (("r", "a"), [-1, -1], [[0, 0, 0], [0, 0, 1]], "only root"),
        (("r", "a", "b"), [-1, 2, 0], np.zeros((3, 3)), "before its child"),
        (("r", "r"), [-1, 0], np.zeros((2, 3)), "unique"),
    ],
)
def test_bad_skeletons_are_rejected(names, parents, offsets, match):
    with pytest.raises(MotionError, match=match):
        Skeleton(names, np.array(parents), np.array(offsets, float))


def test_motion_shape_mismatch_is_rejected():
    with pytest.raises(MotionError, match="do not fit"):
        Motion(chain_skeleton(), 30.0, np.zeros((4, 3)), np.zeros((4, 2, 4)))
