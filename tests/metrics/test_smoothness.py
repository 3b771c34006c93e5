"""metrics.smoothness.joint_step_excess: known jumps, the reference-frame scaling, undefined cases."""

from __future__ import annotations

import numpy as np
import pytest

from metrics import joint_step_excess


def test_joint_step_excess_finds_a_jump_and_its_frame() -> None:
    rng = np.random.default_rng(3)
    user = np.cumsum(rng.normal(0.0, 0.002, (50, 4, 3)), axis=0)  # a wandering user
    avatar = user + np.array([1.0, 2.0, 0.0])  # the same motion elsewhere: nothing added
    assert joint_step_excess(avatar, user, 120.0)["max_m"] == pytest.approx(0.0, abs=1e-12)
    avatar[20:, 2] += np.array([0.0, 0.05, 0.0])  # joint 2 jumps 5 cm at frame 20
    got = joint_step_excess(avatar, user, 120.0)
    assert got["frame"] == 19 and got["joint"] == 2
    # the jump adds 5 cm to that step, less what the user moved along it (|u+d| - |u| <= |d|)
    du = np.linalg.norm(user[20, 2] - user[19, 2])
    assert 0.05 - 2 * du - 1e-12 <= got["max_m"] <= 0.05 + 1e-12


def test_joint_step_excess_is_per_reference_frame() -> None:
    t = np.arange(40)[:, None, None] / 30.0
    user = np.zeros((40, 1, 3))
    avatar = np.concatenate([t * 0.6, np.zeros((40, 1, 2))], axis=-1)  # 0.6 m/s more than user
    # 0.6 m/s is 0.02 m per 30 fps frame, 0.005 m per 1/120 s
    assert joint_step_excess(avatar, user, 30.0)["max_m"] == pytest.approx(0.005, rel=1e-9)


def test_joint_step_excess_undefined_and_bad_shapes() -> None:
    one = np.zeros((1, 3, 3))
    assert joint_step_excess(one, one, 120.0) == {"max_m": None, "frame": None, "joint": None}
    with pytest.raises(ValueError, match="shapes differ"):
        joint_step_excess(np.zeros((5, 3, 3)), np.zeros((5, 2, 3)), 120.0)


def test_blocks_do_not_change_the_values(monkeypatch) -> None:
    """acceleration, jerk and joint_step_excess go BLOCK_FRAMES frames at a time (bounded
    temporaries on long clips): with blocks of 7 frames the arrays and the summaries equal those
    of one block, bit for bit."""
    import importlib

    S = importlib.import_module("metrics.smoothness")
    rng = np.random.default_rng(3)
    p = np.cumsum(rng.normal(size=(103, 5, 3)), axis=0) * 0.01
    q = np.cumsum(rng.normal(size=(103, 5, 3)), axis=0) * 0.01
    whole = [S.acceleration(p, 120.0, 4), S.jerk(p, 120.0, 4), S.acceleration(p, 30.0),
             S.smoothness(p, 120.0), S.joint_step_excess(p, q, 120.0)]
    monkeypatch.setattr(S, "BLOCK_FRAMES", 7)
    blocks = [S.acceleration(p, 120.0, 4), S.jerk(p, 120.0, 4), S.acceleration(p, 30.0),
              S.smoothness(p, 120.0), S.joint_step_excess(p, q, 120.0)]
    for a, b in zip(whole[:3], blocks[:3], strict=True):
        np.testing.assert_array_equal(a, b)
    assert whole[3:] == blocks[3:]
    # and the second difference itself, written out: |p[t+8] - 2 p[t+4] + p[t]| (120/4)^2
    want = np.linalg.norm(p[8:] - 2 * p[4:-4] + p[:-8], axis=-1) * 30.0 ** 2
    np.testing.assert_allclose(blocks[0], want, rtol=1e-12)
