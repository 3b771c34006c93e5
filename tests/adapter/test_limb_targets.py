"""Middle-joint targets (beyond the paper, issue #16): knees and elbows follow the object's map.

Known answers from the box rooms of tests.adapter.rooms: a seat whose height is scaled by s
about the floor has F_O(p) = (x, y, s z) exactly (control points at its corners), so the knees
of a user seated on it must rise with its top (the thighs keep their length and their attitude
to the seat), and the limb stage without the term leaves them at the user's height (the thighs
then cut the seat's front edge).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.errors import ConfigError
from adapter.limb_targets import sample_radii
from adapter.motion.roles import roles_for
from adapter.motion.rotations import rotvec_to_quat
from adapter.motion.skeleton import Motion, fk
from tests.adapter.limbs import RADII, lateral_forward, limb_depth
from tests.adapter.rooms import make_pair

RAISE_M = 0.10
ON = AdapterConfig(lambda_mid_limb=10.0)  # the term on (the default; 0 = the paper)


@pytest.fixture(scope="module")
def skel(cmu_dir):
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 2).skeleton


def seated(skel, foot_z: float):
    """A user seated on a box: hips and knees flexed 90 deg, thighs resting on the box top
    (from 25 cm behind the hips to 15 cm before the knees, clear of the shins), ankles
    ``foot_z`` m above the floor. Returns (root (3,), q (J, 4), box (centre, half, yaw), top z)."""
    roles = roles_for(skel)
    lat, fwd = lateral_forward(skel, roles)
    q = np.zeros((skel.n_joints, 4))
    q[:, 0] = 1.0
    for s in (0, 1):
        q[roles.hip[s]] = rotvec_to_quat(-0.5 * math.pi * lat)
        q[roles.knee[s]] = rotvec_to_quat(0.5 * math.pi * lat)
    pos, _ = fk(skel, np.zeros(3), q)
    root = np.array([0.0, 0.0, foot_z - pos[roles.foot[0], 2]])
    pos, _ = fk(skel, root, q)
    hip, knee = pos[roles.hip[0]], pos[roles.knee[0]]
    top = min(hip[2], knee[2]) - RADII[2]  # the thigh capsule touches the top
    x0, x1 = float(hip @ fwd) - 0.25, float(knee @ fwd) - 0.15
    c = 0.5 * (x0 + x1) * fwd
    box = (np.array([c[0], c[1], top / 2]), np.array([0.5 * (x1 - x0), 0.3, top / 2]),
           math.atan2(fwd[1], fwd[0]))
    return root, q, box, top


def adapt_still(skel, root, q, pair, cfg, frames: int = 60) -> Motion:
    clip = Motion(skel, 120.0, np.tile(root, (frames, 1)), np.tile(q, (frames, 1, 1)),
                  source="seated")
    return Adapter(pair, skel, roles_for(skel), cfg).run(clip)


@pytest.mark.parametrize("foot_z", [0.09, 0.25])  # feet on the floor, feet dangling
def test_knees_rise_with_a_raised_seat(skel, foot_z) -> None:
    root, q, box, top = seated(skel, foot_z)
    s = (top + RAISE_M) / top
    pair = make_pair({"seat": box}, obj_tf={"seat": (0.0, (0.0, 0.0), s)})
    roles = roles_for(skel)
    user_pos = fk(skel, root, q)[0]
    assert limb_depth(Motion(skel, 120.0, root[None], q[None]), roles, pair.local).max() < 1e-3
    cfg = ON.replace(limb_clearance=False)
    on = adapt_still(skel, root, q, pair, cfg).positions()[-1]
    off = adapt_still(skel, root, q, pair, cfg.replace(lambda_mid_limb=0.0)).positions()[-1]
    for k in roles.knee:
        # the thigh rests on the raised top as on the user's: the knee rises with the top
        # (not with F_O of the knee itself, (s - 1) z_knee: the avatar's thigh cannot stretch)
        want = RAISE_M
        assert on[k, 2] - user_pos[k, 2] == pytest.approx(want, abs=0.015)
        assert off[k, 2] - user_pos[k, 2] < 0.5 * want  # the paper's stages leave it low
    # so the thighs stay out of the raised seat's front edge without the limb clearance
    depth_on = _thigh_depth(on, roles, pair.remote)
    depth_off = _thigh_depth(off, roles, pair.remote)
    assert depth_on < 0.01 < depth_off


def _thigh_depth(pos: np.ndarray, roles, scene) -> float:
    """Deepest point (m) of the two thigh capsules (radius RADII[2]) of joint positions pos
    inside the scene's objects."""
    t = np.linspace(0.0, 1.0, 40)[:, None]
    worst = 0.0
    for s in (0, 1):
        p = pos[roles.hip[s]] + t * (pos[roles.knee[s]] - pos[roles.hip[s]])
        for obj in scene.objects.values():
            worst = max(worst, float(np.max(RADII[2] - obj.signed_distance(p))))
    return worst


def test_identical_room_keeps_the_user_pose(skel) -> None:
    root, q, box, _ = seated(skel, 0.09)
    pair = make_pair({"seat": box})
    out = adapt_still(skel, root, q, pair, ON).positions()[-1]
    np.testing.assert_allclose(out, fk(skel, root, q)[0], atol=1e-6)


def test_compiled_and_numpy_paths_agree(skel) -> None:
    root, q, box, top = seated(skel, 0.09)
    pair = make_pair({"seat": box}, obj_tf={"seat": (0.3, (0.1, -0.05), (top + RAISE_M) / top)})
    ad = Adapter(pair, skel, roles_for(skel), ON)
    mt = ad.middles
    assert mt.compiled
    pos = fk(skel, root, q)[0]
    got = []
    for params in (mt._params, None):
        mt._params = params
        mt(0, pos)
        got.append([a.copy() for a in (mt.omega, mt.targets, mt.ball_O, mt.floor_P, mt.follow)])
    assert got[0][0][2:].min() > 0.99  # the thighs rest on the seat
    for a, b in zip(*got, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_config_validates_the_middle_joint_keys() -> None:
    assert AdapterConfig().lambda_mid_limb == 10.0 and AdapterConfig().delta_mid_limb > 0
    with pytest.raises(ConfigError, match="lambda_mid_limb"):
        AdapterConfig(lambda_mid_limb=-1.0)
    with pytest.raises(ConfigError, match="delta_mid_limb"):
        AdapterConfig(delta_mid_limb=0.0)
    assert sample_radii((0.045, 0.04, 0.07, 0.05)).tolist() == [[0.045, 0.04]] * 2 + [[0.07, 0.05]] * 2


def test_a_shrunk_seat_keeps_the_bone_lengths(skel) -> None:
    """A seat's height scaled by 0.8 about the floor (a smaller room's map shrinks lengths):
    the knee targets lie at the thigh's own length from the avatar's hips, along the mapped direction,
    not 20 % closer (which pulled the feet through the floor)."""
    root, q, box, _ = seated(skel, 0.09)
    pair = make_pair({"seat": box}, obj_tf={"seat": (0.0, (0.0, 0.0), 0.8)})
    ad = Adapter(pair, skel, roles_for(skel), ON)
    mt = ad.middles
    pos = fk(skel, root, q)[0]
    mt(0, pos)
    assert mt.omega[2:].min() > 0.99  # the thighs rest on the seat
    target, sw = np.zeros((4, 3)), np.zeros(4)
    mt.fill(pos, np.zeros((4, 2, 3)), target, sw)
    thigh = np.linalg.norm(pos[mt.mid] - pos[mt.ball], axis=1)
    got = np.linalg.norm(target - pos[mt.ball], axis=1)
    # (1e-7: the TPS through the seat's corners reproduces the scale to ~1e-8 m)
    np.testing.assert_allclose(got[2:], thigh[2:], rtol=0, atol=1e-7)
    # along F_O's image of the thigh: (x, y, 0.8 z) of the user's hip-to-knee vector
    u = pos[mt.mid[2:]] - pos[mt.ball[2:]]
    u[:, 2] *= 0.8
    want = u / np.linalg.norm(u, axis=1)[:, None]
    got_dir = (target[2:] - pos[mt.ball[2:]]) / got[2:, None]
    assert np.degrees(np.arccos(np.clip((want * got_dir).sum(1), -1, 1))).max() < 0.5


def test_standing_beside_a_lowered_top_leaves_the_knees_free(skel) -> None:
    """A user standing with the thighs 3 cm below a table top's edge (gap < delta_mid_limb),
    the top 10 cm lower in the remote room: the legs are on the floor and not on top of the
    object, so they get no knee term: the pose is the one without it (a knee target there can only
    sink a planted foot)."""
    roles = roles_for(skel)
    q = np.zeros((skel.n_joints, 4))
    q[:, 0] = 1.0
    pos0, _ = fk(skel, np.zeros(3), q)
    root = np.array([0.0, 0.0, 0.09 - pos0[roles.foot[0], 2]])
    pos = fk(skel, root, q)[0]
    lat, fwd = lateral_forward(skel, roles)
    mid_thigh = 0.5 * (pos[roles.hip[0]] + pos[roles.knee[0]])
    top = float(mid_thigh[2]) + 0.05
    c = (float(pos[roles.hip[0]] @ fwd) + RADII[2] + 0.03 + 0.3) * fwd
    box = (np.array([c[0], c[1], top / 2]), np.array([0.3, 0.6, top / 2]),
           math.atan2(fwd[1], fwd[0]))
    pair = make_pair({"table": box}, obj_tf={"table": (0.0, (0.0, 0.0), (top - 0.1) / top)})
    ad = Adapter(pair, skel, roles_for(skel), ON)
    ad.middles(0, pos)
    assert ad.middles.omega[2:].max() == 0.0
    cfg = ON.replace(limb_clearance=False)
    on = adapt_still(skel, root, q, pair, cfg).positions()[-1]
    off = adapt_still(skel, root, q, pair, cfg.replace(lambda_mid_limb=0.0)).positions()[-1]
    np.testing.assert_allclose(on, off, rtol=0, atol=1e-9)  # the legs as the paper's IK has them
