"""Footsteps kept off the remote footprints (beyond the paper, issue #16; adapter/footprint.py).

Known-answer geometry: footprint rectangles given directly (centre, axis, half extents), the
user's foot placed at a chosen distance from the local one and the F_P target at a chosen place
near the remote one; then an adapter in the box rooms of tests.adapter.rooms with a turned box.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.errors import ConfigError
from adapter.footprint import (
    FOOTPRINT_SOFT_M,
    FOOTPRINT_SOFT_ROOT_M,
    MARGIN_SOFT_M,
    Footprints,
    _soft,
    footprint_push_into,
    footprint_rects,
    rect_sd,
)
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion, fk
from tests.adapter.limbs import lateral_forward
from tests.adapter.rooms import make_pair

MARGIN = 0.33
H = FOOTPRINT_SOFT_M
BOX = np.array([[0.0, 0.0, 1.0, 0.0, 0.4, 0.2]])  # 0.8 x 0.4 m at the origin, long side along x


def push(user_feet, feet_targets, local=BOX, remote=BOX, corr=None, started=False,
         max_step=1.0, root=None):
    """The kernel on two feet (and the root when ``root`` = (user xy, target xy)): the moved
    targets (K, 2) and the corrections."""
    targets = np.zeros((5, 3))
    targets[3:5, :2] = feet_targets
    rows, user = [3, 4], [*user_feet]
    if root is not None:
        rows.append(0)
        user.append(root[0])
        targets[0, :2] = root[1]
    corr = np.zeros((len(rows), 2)) if corr is None else corr
    footprint_push_into(np.array(user, float), targets, np.array(rows), local, remote, MARGIN,
                        MARGIN_SOFT_M, 0.05, H, FOOTPRINT_SOFT_ROOT_M, max_step, started, corr)
    return targets[rows, :2], corr


def test_rect_signed_distance_known_answers() -> None:
    turned = np.array([[1.0, 2.0, 0.0, 1.0, 0.4, 0.2]])  # the same box turned 90 deg, moved
    P = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, -0.5], [0.7, 0.6], [0.3, 0.1], [1.3, 2.0]])
    want = [-0.2, 0.1, 0.3, 0.5, -0.1, 0.1]  # (0.7, 0.6): 0.3 and 0.4 past the corner
    assert rect_sd(P[:5], BOX)[:, 0] == pytest.approx(want[:5], abs=1e-12)
    assert rect_sd(P[5:], turned)[0, 0] == pytest.approx(want[5], abs=1e-12)


def test_rects_of_scene_objects_follow_their_yaw() -> None:
    pair = make_pair({"b": (np.array([1.0, 0.5, 0.3]), np.array([0.4, 0.2, 0.3]), 0.0)},
                     obj_tf={"b": (math.pi / 2, (0.0, 0.0), 1.0)})
    loc, rem = footprint_rects([pair.local.objects["b"]])[0], footprint_rects(
        [pair.remote.objects["b"]])[0]
    assert loc[:2] == pytest.approx([1.0, 0.5]) and rem[:2] == pytest.approx([1.0, 0.5])
    assert sorted(loc[4:]) == pytest.approx([0.2, 0.4]) == sorted(rem[4:])
    # the long side is along x locally and along y remotely
    long_l = loc[2:4] if loc[4] > loc[5] else np.array([-loc[3], loc[2]])
    long_r = rem[2:4] if rem[4] > rem[5] else np.array([-rem[3], rem[2]])
    assert abs(long_l[0]) == pytest.approx(1.0) and abs(long_r[1]) == pytest.approx(1.0)


@pytest.mark.parametrize("target", [(0.1, 0.05), (0.39, -0.15), (-0.45, 0.1), (0.0, 0.25)])
def test_a_target_inside_or_near_ends_margin_outside(target) -> None:
    user = [(0.0, 0.9), (0.2, -0.9)]  # 0.7 m from the local footprint: the margin applies
    out, _ = push(user, [target, target])
    s = rect_sd(out, BOX)[:, 0]
    assert np.all(s >= MARGIN - 1e-9)
    # deep enough (s_t <= margin - h), it ends exactly at the margin
    if rect_sd(np.array([target]), BOX)[0, 0] <= MARGIN - H:
        assert s == pytest.approx(MARGIN, abs=1e-9)


def test_the_user_clearance_is_kept_below_the_margin() -> None:
    # the user's foot 0.12 m beside the long side, F_P put it 0.02 m beside it
    out, _ = push([(0.0, 0.32), (0.0, 0.32)], [(0.0, 0.22), (0.0, 0.22)])
    assert rect_sd(out, BOX)[:, 0] == pytest.approx(0.12 - H, abs=1e-9)
    assert out[:, 0] == pytest.approx(0.0, abs=1e-12)  # straight out of the long side


def test_a_foot_the_user_put_inside_keeps_its_mapping() -> None:
    feet = [(0.1, 0.05), (0.3, 0.1)]
    out, corr = push([(0.05, 0.0), (0.3, 0.12)], feet)  # both inside the local footprint
    assert out == pytest.approx(np.array(feet), abs=0.0)
    assert np.all(corr == 0.0)


def test_identical_rooms_are_unchanged() -> None:
    rng = np.random.default_rng(3)
    for p in rng.uniform(-1.0, 1.0, size=(200, 2)):
        out, _ = push([p, p], [p, p], root=(p, p))
        assert out == pytest.approx(np.array([p, p, p]), abs=0.0)


def test_the_root_is_pushed_only_where_both_feet_are() -> None:
    near = (0.0, 0.35)  # 0.15 m beside the long side (user), the targets inside
    out, _ = push([near, near], [(0.0, 0.05), (0.0, 0.05)], root=(near, (0.0, 0.05)))
    assert rect_sd(out, BOX)[2, 0] == pytest.approx(0.15 - FOOTPRINT_SOFT_ROOT_M, abs=1e-9)
    # the feet under the piece (inside its footprint): the root keeps its target too
    out, _ = push([(0.0, 0.1), (0.1, 0.1)], [(0.0, 0.1), (0.1, 0.1)],
                  root=(near, (0.0, 0.2)))
    assert out[2] == pytest.approx([0.0, 0.2], abs=0.0)


@pytest.mark.parametrize("offset, lipschitz", [(0.15, 3.0), (0.03, 8.0)])
def test_the_target_is_continuous_as_the_piece_moves(offset, lipschitz) -> None:
    """A remote box sliding 1 mm a frame along its long axis under a planted foot, from 1.2 m
    before it to 1.2 m past it, the foot ``offset`` m beside its centre line: the target is
    pushed out ahead of the box, swung round its end to the side and released behind it."""
    user = [(0.0, 1.0), (0.0, 1.0)]  # far from the local piece: the margin applies
    foot = np.array([0.05, 0.0])
    prev, corr, steps, clear = None, np.zeros((2, 2)), [], []
    for x in np.arange(-1.2, 1.2, 0.001):
        remote = np.array([[x, offset, 1.0, 0.0, 0.4, 0.2]])
        out, corr = push(user, [foot, foot], remote=remote, corr=corr, started=prev is not None,
                         max_step=0.008)
        if prev is not None:
            steps.append(float(np.linalg.norm(out[0] - prev)))
        prev = out[0].copy()
        clear.append(rect_sd(out[:1], remote)[0, 0])
    steps = np.array(steps)
    # 1 mm of the box moves the target by at most `lipschitz` mm: no snap; near the core (3 cm
    # beside it) the swing round the end is held to the rate limit (8 mm a frame)
    assert steps.max() <= lipschitz * 1e-3 + 1e-12
    assert steps[:100].max() == 0.0 and steps[-100:].max() == 0.0  # untouched far from it
    # never into the footprint (1 um: the smooth rate limit lags a 2 mm step by 0.2 %)
    assert min(clear) >= (MARGIN if offset > 0.1 else 0.25) - 1e-6


def test_rate_limit_bounds_a_jump_and_catches_up() -> None:
    user = [(0.0, 1.0), (0.0, 1.0)]
    corr = np.zeros((2, 2))
    out, corr = push(user, [(0.0, 0.0), (0.0, 0.0)], corr=corr, started=True, max_step=0.01)
    assert 0.0099 < np.linalg.norm(corr[0]) < 0.01  # one frame: 1 cm of the 0.5 m at most
    for _ in range(60):
        out, corr = push(user, [(0.0, 0.0), (0.0, 0.0)], corr=corr, started=True,
                         max_step=0.01)
    assert rect_sd(out, BOX)[:, 0] == pytest.approx(MARGIN, abs=1e-9)


def test_config_fields() -> None:
    assert AdapterConfig().footprint_margin == MARGIN
    with pytest.raises(ConfigError):
        AdapterConfig(footprint_margin=-0.1)
    with pytest.raises(ConfigError):
        AdapterConfig(footprint_rate=0.0)
    off = Footprints(AdapterConfig(footprint_margin=0.0), [], [])
    t = np.arange(15.0).reshape(5, 3)
    off(np.zeros((5, 3)), t, 1 / 120)
    assert t == pytest.approx(np.arange(15.0).reshape(5, 3), abs=0.0)


@pytest.fixture(scope="module")
def skel(cmu_dir):
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 2).skeleton


def test_adapter_keeps_standing_feet_off_a_turned_piece(skel) -> None:
    """A user standing still 0.2 m in front of a 0.8 x 0.4 box; the remote box turned 90 deg
    about its centre. The floor map rotates the box's corners, so it maps the user's feet to
    ~0.15 m from the turned box (the user's 0.2 m in front of the long side, the
    corners of the short one); the feet's and the root's targets keep the user's distance."""
    roles = roles_for(skel)
    q = np.zeros((skel.n_joints, 4))
    q[:, 0] = 1.0
    pos, _ = fk(skel, np.zeros(3), q)
    feet = pos[list(roles.foot)]
    root = np.array([0.0, 0.0, 0.08 - feet[:, 2].min()])
    # the box's long side 0.2 m in front of the feet, across the facing direction
    lat, fwd = lateral_forward(skel, roles)
    front = float((feet @ fwd).max()) + 0.2
    centre = (front + 0.2) * fwd + float((feet @ lat).mean()) * lat
    box = (np.array([centre[0], centre[1], 0.3]), np.array([0.2, 0.4, 0.3]),
           math.atan2(fwd[1], fwd[0]))
    pair = make_pair({"b": box}, obj_tf={"b": (math.pi / 2, (0.0, 0.0), 1.0)})
    clip = Motion(skel, 120.0, np.tile(root, (30, 1)), np.tile(q, (30, 1, 1)), source="stand")
    loc = footprint_rects([pair.local.objects["b"]])
    rem = footprint_rects([pair.remote.objects["b"]])
    user_key = fk(skel, root, q)[0][roles.key_joints()]
    s_u = rect_sd(user_key[:, :2], loc)[:, 0]
    got = {}
    for m in (0.0, MARGIN):
        ad = Adapter(pair, skel, roles, AdapterConfig(footprint_margin=m))
        got[m] = ad.step(clip.frame(0)).targets_P
    s_off = rect_sd(got[0.0][[3, 4, 0], :2], rem)[:, 0]
    s_on = rect_sd(got[MARGIN][[3, 4, 0], :2], rem)[:, 0]
    assert np.all(s_off < s_u[[3, 4, 0]] - 0.03)  # F_P alone brings them 3+ cm closer
    h = np.array([H, H, FOOTPRINT_SOFT_ROOT_M])
    r = np.minimum(MARGIN, s_u[[3, 4, 0]] - h)
    want = r + np.array([_soft(x, hj) for x, hj in zip(s_off - r, h, strict=True)])
    assert s_on == pytest.approx(want, abs=1e-6)
    assert np.all(s_on >= r) and np.all(s_on <= s_u[[3, 4, 0]])
    assert got[MARGIN][:, 2] == pytest.approx(got[0.0][:, 2], abs=0.0)  # heights kept


def test_the_ramp_is_c1_above_the_hinge_and_exact_outside() -> None:
    h = 0.02
    x = np.linspace(-2 * h, 2 * h, 4001)
    g = np.array([_soft(v, h) for v in x])
    assert np.all(g >= np.maximum(x, 0.0) - 1e-15)
    assert g[x <= -h] == pytest.approx(0.0, abs=0.0) and g[x >= h] == pytest.approx(x[x >= h])
    slope = np.diff(g) / np.diff(x)
    assert np.abs(np.diff(slope)).max() < 2e-3  # no kink: the slope turns 0 -> 1 gradually
    assert _soft(0.0, h) == pytest.approx(3 * h / 16)


def test_a_user_walking_up_to_a_piece_gives_a_path_without_kinks() -> None:
    """The user's foot walks straight at the long side from 0.6 to 0.05 m, 1 mm a frame; F_P
    halves the distance (the compressed room). The pushed target's distance is a smooth
    function of the user's (r = min(margin, s_u - h) rounded, g C2): second differences of
    order step^2 / width (a kink of slope k would give k * step = 1e-4 and more)."""
    s_u = np.arange(0.6, 0.05, -0.001)
    got = []
    for s in s_u:
        y_user, y_raw = 0.2 + s, 0.2 + 0.5 * s
        out, _ = push([(0.0, y_user), (0.0, y_user)], [(0.0, y_raw), (0.0, y_raw)])
        got.append(rect_sd(out[:1], BOX)[0, 0])
    got = np.array(got)
    assert np.all(got <= s_u + 1e-12) and np.all(got >= 0.5 * s_u - 1e-12)
    near = (s_u > 0.1) & (s_u < MARGIN - MARGIN_SOFT_M)  # deep in the zone, fully faded in
    assert got[near] == pytest.approx(s_u[near] - H, abs=1e-9)  # the user's clearance less h
    assert np.abs(np.diff(got, 2)).max() < 2e-5


def test_two_pieces_closer_than_the_user_clearances_do_not_push_into_each_other() -> None:
    """Locally the user walks through a 1.2 m gap between two boxes (0.6 m from each); remotely
    the gap is 0.2 m and F_P puts the foot 0.05 m from A and 0.15 m from B. Each piece alone
    would push it to the margin, B's push into A; the push keeps the foot at least as far from
    each piece as F_P put it (and stops where the two meet)."""
    a = [-0.6, 0.0, 1.0, 0.0, 0.4, 0.2]  # A's right side at x = -0.2, B's left side at +1.0
    local = np.array([a, [1.4, 0.0, 1.0, 0.0, 0.4, 0.2]])
    remote = np.array([a, [0.4, 0.0, 1.0, 0.0, 0.4, 0.2]])  # B's left side at x = 0.0
    user, raw = (0.4, 0.0), (-0.15, 0.0)
    out, _ = push([user, user], [raw, raw], local=local, remote=remote)
    s_raw = rect_sd(np.array([raw]), remote)[0]
    s = rect_sd(out[:1], remote)[0]
    assert s_raw == pytest.approx([0.05, 0.15])
    assert np.all(s >= s_raw - 1e-6)  # no closer to either than F_P put it
    assert s.sum() == pytest.approx(0.2, abs=1e-9)  # on the line between them
    alone, _ = push([user, user], [raw, raw], local=local[1:], remote=remote[1:])
    assert rect_sd(alone[:1], remote)[0, 0] < 0.0  # B alone pushes it into A
