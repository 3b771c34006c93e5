"""Arm-swing narrowing (beyond the paper, issue #16 "arms while walking": adapter/arm_swing.py).

Known-answer geometry: a body with hanging, swinging arms walks at 1.2 m/s along a wall. In the
local room the wall's face is 25 cm beyond the left hand's outermost point; in the remote room
it is moved 28 cm inward, so the paper's stages (the avatar pose = the user's here) leave the
hand capsule 3 cm in the wall. The narrowing adducts the left arm before the hand
arrives, keeps the hand capsule clear of the wall by most of its margin, and no joint moves
more than the user's same joint + 1 cm in a frame.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.arm_swing import ArmSwing
from adapter.config import AdapterConfig
from adapter.motion.roles import roles_for
from adapter.motion.rotations import quat_mul, rotvec_to_quat
from adapter.motion.skeleton import Motion, fk
from tests.adapter.limbs import lateral_forward
from tests.adapter.rooms import make_pair

FPS = 120.0
SPEED = 1.2  # m/s
HAND = (0.018, 0.08)  # m: the hand capsule (radius, length), AdapterConfig's default
ABDUCT = math.radians(20.0)  # arms hang 20 deg out of the vertical
SWING = math.radians(15.0)  # and swing +-15 deg about the lateral axis at 1 Hz
WALL_Y = (-1.0, 1.0)  # m: the wall's extent along the walk (forward is -y)
LOCAL_GAP = 0.25  # m: the local wall's face beyond the left hand's outermost point
INTRUDE = 0.28  # m: the remote wall moved this much inward (hand 3 cm into it)
# the solid stages only (the avatar pose = the user's, but for the narrowing)
BASE = dict(delta_overrides={"wall": (1e-3, 1e-3)}, limb_clearance=False, refine=False,
            footprint_margin=0.0)


@pytest.fixture(scope="module")
def skel(cmu_dir):
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 2).skeleton


def walk(skel, frames: int = 420) -> tuple[Motion, float]:
    """The walk along -y from y = +2.5 m, arms hanging ABDUCT out and swinging SWING; (clip,
    the left hand capsule's largest x over the clip, m)."""
    roles = roles_for(skel)
    lat, fwd = lateral_forward(skel, roles)  # lat = +x (left), fwd = -y in this skeleton
    t = np.arange(frames) / FPS
    q = np.zeros((frames, skel.n_joints, 4))
    q[..., 0] = 1.0
    for s, sign in ((0, 1.0), (1, -1.0)):  # left arm down: about +fwd by -(90 - ABDUCT) deg
        down = rotvec_to_quat(-sign * (0.5 * math.pi - ABDUCT) * fwd)
        for f in range(frames):
            swing = rotvec_to_quat(sign * SWING * math.sin(2 * math.pi * t[f]) * lat)
            q[f, roles.shoulder[s]] = quat_mul(swing, down)
    pos, _ = fk(skel, np.zeros(3), q[0])
    z0 = -min(pos[roles.foot[0], 2], pos[roles.foot[1], 2]) + 0.08
    root = np.zeros((frames, 3))
    root[:, 1] = 2.5 - SPEED * t
    root[:, 2] = z0
    clip = Motion(skel, FPS, root, q, source="walk-along-a-wall")
    tips = hand_points(clip, roles)[:, 0]  # (F, P, 3) of the left hand
    return clip, float(tips[..., 0].max())


def hand_points(m: Motion, roles, n: int = 9) -> np.ndarray:
    """(F, 2, n, 3) points along each hand capsule's axis (wrist to tip, HAND length towards the
    mean of the hand's children), as the bench probe aims it."""
    pos, rot = fk(m.skeleton, m.root_pos, m.rotations)
    out = np.empty((len(m), 2, n, 3))
    for a, h in enumerate(roles.hand):
        kids = [j for j in range(m.skeleton.n_joints) if m.skeleton.parents[j] == h]
        d = np.mean([m.skeleton.offsets[j] for j in kids], axis=0)
        d = d / np.linalg.norm(d) * HAND[1]
        tip = np.einsum("fab,b->fa", rot[:, h], d)
        out[:, a] = pos[:, h, None] + np.linspace(0, 1, n)[None, :, None] * tip[:, None]
    return out


def wall_pair(x_face: float, intrude: float):
    """A wall 2 m long (WALL_Y), 1.2 m high, its inner face at x = x_face locally and
    x_face - intrude remotely; the floor map is the identity (floor_follows=False)."""
    box = (np.array([x_face + 0.1, 0.0, 0.6]), np.array([0.1, 0.5 * (WALL_Y[1] - WALL_Y[0]),
                                                          0.6]), 0.0)
    return make_pair({"wall": box}, obj_tf={"wall": (0.0, (-intrude, 0.0), 1.0)},
                     floor_follows=False)


def excess_step(avatar: Motion, user: Motion) -> np.ndarray:
    """(F-1, J) how much farther (m) each avatar joint moves between frames than the user's."""
    pa, pu = avatar.positions(), user.positions()
    return (np.linalg.norm(np.diff(pa, axis=0), axis=2)
            - np.linalg.norm(np.diff(pu, axis=0), axis=2))


def hand_clearance(m: Motion, roles, pair_scene) -> np.ndarray:
    """(F,) least signed distance (m) of the left hand capsule's surface to the wall."""
    P = hand_points(m, roles)[:, 0]
    sd = np.asarray(pair_scene.objects["wall"].signed_distance(P.reshape(-1, 3)), float)
    return sd.reshape(len(m), -1).min(axis=1) - HAND[0]


def test_the_arm_is_narrowed_before_it_reaches_a_wall_closer_than_the_users(skel) -> None:
    clip, x_out = walk(skel)
    roles = roles_for(skel)
    pair = wall_pair(x_out + HAND[0] + LOCAL_GAP, INTRUDE)
    cfg = AdapterConfig(**BASE)
    assert cfg.arm_swing  # on by default
    paper = Adapter(pair, skel, roles, cfg.replace(arm_swing=False)).run(clip)
    ad = Adapter(pair, skel, roles, cfg)
    on, diags = ad.run(clip, return_diagnostics=True)
    y = clip.root_pos[:, 1]
    beside = (y < WALL_Y[1] - 0.1) & (y > WALL_Y[0] + 0.1)  # the pelvis beside the wall
    # the user clears its wall by 25 cm; the paper's avatar has the hand 3 cm in
    assert hand_clearance(clip, roles, pair.local).min() == pytest.approx(LOCAL_GAP, abs=0.02)
    c_paper = hand_clearance(paper, roles, pair.remote)
    assert c_paper[beside].min() == pytest.approx(LOCAL_GAP - INTRUDE, abs=0.02)
    # narrowed: the hand capsule clear of the wall by >= 1.2 cm (margin 2 cm) all along, and the
    # right arm (nothing near it) untouched
    c_on = hand_clearance(on, roles, pair.remote)
    assert c_on.min() >= 0.012
    rh = roles.hand[1]
    np.testing.assert_allclose(on.positions()[:, rh], paper.positions()[:, rh], atol=1e-9)
    # anticipated: when the hand passes the wall's start, the arm is already adducted by >= 80 %
    # of its angle beside the wall (a clearance that reacts once the hand is in: 0 %)
    pos = on.positions()
    arrive = int(np.argmax(pos[:, roles.hand[0], 1] < WALL_Y[1] + 0.02))
    steady = float(np.median(_adduction(on, paper, roles)[beside]))
    assert steady > 0.05  # rad: it was narrowed
    assert _adduction(on, paper, roles)[arrive] >= 0.8 * steady
    # continuous: no joint moves more than the user's same joint + 1 cm between two frames
    assert excess_step(on, clip).max() <= 0.01
    # and released after the wall: the avatar is the paper's again
    after = y < WALL_Y[0] - 0.7
    np.testing.assert_allclose(pos[after], paper.positions()[after], atol=1e-6)


def _adduction(on: Motion, paper: Motion, roles) -> np.ndarray:
    """(F,) angle (rad) between the left upper arm's direction in the two motions."""
    pa, pp = on.positions(), paper.positions()
    s, e = roles.shoulder[0], roles.elbow[0]
    a = pa[:, e] - pa[:, s]
    b = pp[:, e] - pp[:, s]
    c = np.einsum("fa,fa->f", a, b) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
    return np.arccos(np.clip(c, -1.0, 1.0))


def test_identical_rooms_and_the_users_own_closeness_are_not_narrowed(skel) -> None:
    """Identical rooms: the avatar is the paper's to the last digit. A wall that is as close in
    both rooms (the user's hand 5 cm into it locally too): nothing added, nothing narrowed."""
    clip, x_out = walk(skel, frames=300)
    roles = roles_for(skel)
    cfg = AdapterConfig(**BASE)
    for pair in (wall_pair(x_out + 0.06, 0.0), wall_pair(x_out - 0.05, 0.0)):
        on = Adapter(pair, skel, roles, cfg).run(clip)
        off = Adapter(pair, skel, roles, cfg.replace(arm_swing=False)).run(clip)
        np.testing.assert_array_equal(on.rotations, off.rotations)


def test_a_hand_reaching_for_the_wall_is_left_to_the_stages(skel) -> None:
    """The narrowing fades out with the hand's importance (Sec. 6): fully on up to
    FADE_OMEGA[0], half way between, off from FADE_OMEGA[1] (ArmSwing called directly on one
    placed pose)."""
    from adapter.arm_swing import FADE_OMEGA

    clip, x_out = walk(skel, frames=2)
    roles = roles_for(skel)
    pair = wall_pair(x_out + HAND[0] + LOCAL_GAP, INTRUDE)
    ad = Adapter(pair, skel, roles, AdapterConfig(**BASE))
    clip = Motion(skel, FPS, clip.root_pos - [0, 2.5, 0], clip.rotations, source="beside")
    got = []
    for w in (0.0, FADE_OMEGA[0], 0.5 * (FADE_OMEGA[0] + FADE_OMEGA[1]), FADE_OMEGA[1]):
        ad.reset()
        ad.step(clip.frame(0), dt=1 / FPS)
        ad.ws.Rl_init[:] = ad.ws.Rl_user  # M_init (yaw 0), root at the user's
        ad.arm_swing.reset()
        ad.arm_swing(ad.ws, clip.root_pos[0], np.array([w, 0.0]), 1 / FPS)
        got.append(ad.arm_swing.theta[0])
    assert got[0] > 0.05 and got[1] == pytest.approx(got[0], rel=1e-12)
    assert got[2] == pytest.approx(0.5 * got[0], rel=1e-9) and got[3] == 0.0


def test_compiled_deficits_equal_the_numpy_reference(skel, cmu_dir) -> None:
    """The kernel and the numpy signed distances give the same narrowing within 1e-9 m: the
    wall walk, and CMU 05_01 through the corridor pair's narrow gap (frames 200-320)."""
    from bench.pipeline import load_pair_arg, prepare_clip

    clip, x_out = walk(skel, frames=300)
    corridor = load_pair_arg("corridor")
    cases = [(wall_pair(x_out + HAND[0] + LOCAL_GAP, INTRUDE), clip),
             (corridor, prepare_clip(cmu_dir / "05_01.bvh", corridor).motion.slice(200, 320))]
    for pair, motion in cases:
        roles = roles_for(motion.skeleton)
        ad = Adapter(pair, motion.skeleton, roles, AdapterConfig())
        assert ad.arm_swing._fast
        fast = ad.run(motion)
        ad.arm_swing = ArmSwing(ad.config, ad.km, roles, ad.joints, ad.remote_scene,
                                ad.local_scene, compiled=False)
        ref, diags = ad.run(motion, return_diagnostics=True)
        assert not ad.arm_swing._fast
        np.testing.assert_allclose(fast.positions(), ref.positions(), rtol=0, atol=1e-9)
        off = Adapter(pair, motion.skeleton, roles, AdapterConfig(arm_swing=False)).run(motion)
        assert np.abs(fast.positions() - off.positions()).max() > 0.02  # it was at work


def test_config_checks_the_arm_swing_fields() -> None:
    for bad in (dict(arm_swing_reach=0.0), dict(arm_swing_rate=-1.0),
                dict(arm_swing_margin=-0.01), dict(arm_swing_lead=float("nan"))):
        with pytest.raises(Exception, match=next(iter(bad))):
            AdapterConfig(**bad)
