"""The mink baseline on a short clip: the generated office user sitting down on a chair that the
remote room has turned 45 degrees (frames 680-760 of the embedded default)."""

from __future__ import annotations

import numpy as np
import pytest

from adapter.config import AdapterConfig
from adapter.motion.roles import roles_for
from bench.methods import run_method


@pytest.fixture(scope="module")
def sit():
    from bench.evaluation.evaluate import evaluate
    from bench.pipeline import default_clip

    clip, pair = default_clip()
    user = clip.motion.slice(680, 760)
    labels = clip.labels.slice(680, 760)
    roles = roles_for(user.skeleton)
    run = run_method("mink", pair, user, roles, AdapterConfig().replace(fps=user.fps))
    ev = evaluate(user, run.avatar, pair, roles, labels=labels, targets=run.targets_O)
    return user, pair, roles, run, ev


def test_mink_output_is_finite_unit_quaternions_without_faults(sit):
    user, _, _, run, _ = sit
    assert run.faults == [] and run.fault_frames == 0
    assert np.isfinite(run.avatar.root_pos).all() and np.isfinite(run.avatar.rotations).all()
    assert np.abs(np.linalg.norm(run.avatar.rotations, axis=2) - 1).max() < 1e-9
    assert all(f.closest_object == "chair_1" for f in run.frames[40:])  # seated on chair_1


def test_mink_reaches_the_blended_environment_targets(sit):
    """Root, hands and feet within 1 cm of t = (1 - omega) t_P + omega t_O: the frame tasks
    weigh 1 per metre against a posture cost of 0.01 per radian, so the IK should hit them
    (1 cm is half the adapter tests' 2 cm hand tolerance); the seat really is a contact
    (root importance > 0.8)."""
    _, _, roles, run, _ = sit
    pos = run.avatar.positions()[:, list(roles.key_joints())]
    w = np.stack([f.importance for f in run.frames])[..., None]
    tP = np.stack([f.targets_P for f in run.frames])
    tO = np.stack([f.targets_O for f in run.frames])
    err = np.linalg.norm(pos - ((1 - w) * tP + w * tO), axis=2)
    assert err.max() < 0.01
    assert w[-1, 0, 0] > 0.8  # the seat contact is live: the blend really uses t_O


def test_mink_keeps_the_user_pose_and_stays_out_of_the_furniture(sit):
    """Joints off the key chains keep the user's rotation (posture task; median deviation under
    1 deg), no avatar geom is more than 1 cm inside the remote furniture (collision limits on the
    limbs; the user is 0 cm inside the local chair), and the seat contact is kept."""
    user, _, _, run, ev = sit
    dot = np.abs(np.einsum("fjk,fjk->fj", run.avatar.rotations, user.rotations))[:, 1:]
    assert np.median(np.degrees(2 * np.arccos(np.clip(dot, 0, 1)))) < 1.0
    av = ev.summary["avatar"]
    assert av["penetration_furniture_max_m"] <= ev.summary["user"]["penetration_furniture_max_m"] \
        + 0.01
    assert av["contact_recall"] >= 0.95


def test_mink_reset_replays_the_stream_exactly(sit):
    """Warm starts are the only state: after reset the same frames give the same avatar."""
    user, pair, roles, run, _ = sit
    again = run_method("mink", pair, user.slice(0, 10), roles,
                       AdapterConfig().replace(fps=user.fps))
    np.testing.assert_allclose(again.avatar.root_pos, run.avatar.root_pos[:10], atol=1e-12)
    np.testing.assert_allclose(again.avatar.rotations, run.avatar.rotations[:10], atol=1e-12)
