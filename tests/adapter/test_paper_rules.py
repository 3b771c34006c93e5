"""The paper's rules, each checked on its own against a closed form (issue 21).

Each test here pins one behaviour of Sections 5-8 that the acceptance tests only see in
aggregate: the temporal blend's exact recursion (Sec. 8), the beta reference point of the yaw on
a non-affine floor map (Sec. 5.1), the limb stage at an intermediate importance (Sec. 7.3), the
refinement rules (Sec. 8), the closest object by minimum distance (Sec. 5.2) and the stream
faults. They run on still or short CMU clips (real data) in rooms from tests/adapter/rooms.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.kinematics import KinematicModel
from adapter.mapping.space import SpaceMapping
from adapter.motion.roles import roles_for
from adapter.motion.rotations import quat_mul
from adapter.motion.skeleton import Frame, Motion, fk
from adapter.targets import SceneDistances, forward_axis_local, user_heading, yaw_between
from tests.adapter.rooms import make_pair


@pytest.fixture(scope="module")
def walk(cmu_dir) -> Motion:
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 120)


def _still(m: Motion, k: int = 0, frames: int = 30, lift: float = 0.0) -> Motion:
    """Frame k of m held for ``frames`` frames at 120 fps, raised by ``lift`` (m)."""
    root = np.tile(m.root_pos[k] + [0.0, 0.0, lift], (frames, 1))
    return Motion(m.skeleton, 120.0, root, np.tile(m.rotations[k], (frames, 1, 1)),
                  source="still")


def _tips(m: Motion, effector: int) -> np.ndarray:
    """World positions (F, 3) of the contact tip of ``effector`` (its farthest End Site)."""
    owner, off = KinematicModel(m.skeleton).tip_of(effector)
    pos, R = fk(m.skeleton, m.root_pos, m.rotations)
    return pos[:, owner] + R[:, owner] @ off


def _lateral(m: Motion, roles, k: int = 0) -> np.ndarray:
    """Unit horizontal left axis (right hip -> left hip) of frame k."""
    p = m.positions()[k]
    lat = p[roles.hip[0]] - p[roles.hip[1]]
    lat[2] = 0.0
    return lat / np.linalg.norm(lat)


# ---------------------------------------------------------------- Sec. 8 temporal blending
@pytest.mark.parametrize("step", [1, 4])  # 120 fps and 30 fps
def test_blend_is_the_documented_recursion_of_the_corrections(walk: Motion, step: int) -> None:
    """u_t = a u_(t-1) + (1 - a) u_t^new for the root offset and nlerp for the joint corrections,
    with a = blend_prev ** (blend_ref_fps dt); the unblended run gives the new corrections."""
    m = walk.slice(0, None, step)
    roles = roles_for(m.skeleton)
    pair = make_pair({"box": ((1.5, 0.5, 0.35), (0.3, 0.3, 0.35), 0.0)}, room_scale=1.2)
    cfg = AdapterConfig(refine=False)  # the post-blend lift would change the rotations again
    blended, db = Adapter(pair, m.skeleton, roles, cfg).run(m, return_diagnostics=True)
    raw, dr = Adapter(pair, m.skeleton, roles, cfg.replace(blend=False)).run(
        m, return_diagnostics=True)
    a = 0.6 ** (120.0 / m.fps)
    assert cfg.blend_weight(1.0 / m.fps) == pytest.approx(a)
    # root offset from M_init's root (the F_P target of the pelvis, user height)
    ub = blended.root_pos - np.array([d.targets_P[0] for d in db])
    ur = raw.root_pos - np.array([d.targets_P[0] for d in dr])
    np.testing.assert_allclose(ub[0], ur[0], atol=1e-12)  # nothing to blend with at frame 0
    np.testing.assert_allclose(ub[1:], a * ub[:-1] + (1 - a) * ur[1:], atol=1e-12)
    # joint corrections C_j = q_user_j^-1 q_avatar_j (the root's also holds the yaw: skipped)
    conj = m.rotations * [1.0, -1.0, -1.0, -1.0]
    cb = quat_mul(conj, blended.rotations)[:, 1:]
    cr = quat_mul(conj, raw.rotations)[:, 1:]
    sign = np.where(np.sum(cb[:-1] * cr[1:], axis=-1, keepdims=True) < 0, -1.0, 1.0)
    want = a * cb[:-1] + (1 - a) * sign * cr[1:]
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    err = np.minimum(np.linalg.norm(want - cb[1:], axis=-1),
                     np.linalg.norm(want + cb[1:], axis=-1))
    assert err.max() < 1e-9
    # and the blend really acts: joints move by millimetres to centimetres
    moved = np.linalg.norm(blended.positions() - raw.positions(), axis=2).max()
    assert moved > (0.01 if step == 1 else 0.004)


# ---------------------------------------------------------------- Sec. 5.1 yaw from beta
def test_yaw_is_the_angle_of_the_mapped_beta_reference_point(walk: Motion) -> None:
    """On a non-affine floor map the avatar turns by angle(F_P(p0 + beta d) - F_P(p0)) - angle(d)
    (Eqs. 4-7), and a reference point 1 m ahead gives a different yaw."""
    m = walk.slice(0, None, 10)
    roles = roles_for(m.skeleton)
    pair = make_pair({"box": ((1.0, 0.0, 0.35), (0.3, 0.3, 0.35), 0.0)},
                     obj_tf={"box": (math.radians(40), (0.4, 0.3), 1.0)})
    floor = SpaceMapping.from_pair(pair).floor
    km = KinematicModel(m.skeleton)
    fwd = forward_axis_local(km.rest_pos[roles.hip[0]], km.rest_pos[roles.hip[1]])
    pu, Ru = fk(m.skeleton, m.root_pos, m.rotations)
    yaw = {}
    for beta in (0.2, 1.0):
        av, diags = Adapter(pair, m.skeleton, roles, AdapterConfig(beta=beta)).run(
            m, return_diagnostics=True)
        _, Ra = fk(m.skeleton, av.root_pos, av.rotations)
        free = np.array([d.importance[1:3].max() == 0 for d in diags])  # spine stage idle
        assert free.sum() >= 8
        got, want = [], []
        for i in np.nonzero(free)[0]:
            d = user_heading(Ru[i, roles.root], fwd)
            got.append(yaw_between(d, user_heading(Ra[i, roles.root], fwd)))
            ref = pu[i, roles.root].copy()
            ref[:2] += beta * d
            mapped = floor.map(np.stack([pu[i, roles.root], ref]))
            want.append(yaw_between(d, mapped[1, :2] - mapped[0, :2]))
        np.testing.assert_allclose(got, want, atol=1e-9)
        yaw[beta] = np.array(got)
    assert np.degrees(np.abs(yaw[1.0] - yaw[0.2])).max() > 3.0  # beta matters on this map


# ---------------------------------------------------------------- Sec. 7.3 limb weights
def _step_beside_foot(walk: Motion, d: float, zscale: float, shift=(0.0, 0.0)):
    """Still user; a 20 cm cube beside (outside) the left foot, its face d from the ankle; the
    remote cube is shifted and scaled in height, the floor map left as identity."""
    still = _still(walk)
    roles = roles_for(walk.skeleton)
    lat = _lateral(still, roles)
    ank = still.positions()[0, roles.foot[0]]
    c = ank + (d + 0.1) * lat
    c[2] = 0.1
    pair = make_pair({"step": (c, np.array([0.1, 0.1, 0.1]), math.atan2(lat[1], lat[0]))},
                     obj_tf={"step": (0.0, shift, zscale)}, floor_follows=False)
    # the pelvis must not follow F_O of the step: only the feet interact with it
    return still, roles, pair, AdapterConfig(delta_overrides={"step": (1e-3, 0.3)})


@pytest.mark.parametrize("d,shift", [(0.15, (0.0, 0.0)), (0.15, (0.04, -0.03)),
                                     (0.08, (0.0, 0.0))])
def test_foot_lands_at_the_importance_weighted_target(walk: Motion, d: float, shift) -> None:
    """E = 10 w |p - t_O|^2 + 10 (1 - w) |p - t_P|^2 (Eqs. 24-25): a reachable foot lands at
    w t_O + (1 - w) t_P, and the limb energy at the solution is 10 w (1 - w) |t_O - t_P|^2."""
    still, roles, pair, cfg = _step_beside_foot(walk, d, 3.0, shift)
    av, diags = Adapter(pair, still.skeleton, roles, cfg).run(still, return_diagnostics=True)
    last = diags[-1]
    w = float(last.importance[3])
    if d == 0.15:
        assert w == pytest.approx(0.5, abs=1e-9)  # cosine falloff at delta / 2
    tO, tP = last.targets_O[3], last.targets_P[3]
    gap = float(np.linalg.norm(tO - tP))
    assert gap > 0.07  # the targets really disagree (halving E_o would move the foot ~1 cm)
    want = w * tO + (1 - w) * tP
    assert np.linalg.norm(av.positions()[-1, roles.foot[0]] - want) < 0.0015
    others = np.delete(last.importance, 3)
    if not others.any():  # only this limb has work: its energy is the whole limb energy
        assert last.energy["limbs"][1] == pytest.approx(10 * w * (1 - w) * gap ** 2, rel=2e-3)


# ---------------------------------------------------------------- Sec. 8 refinement
def _platform(walk: Motion, zscale: float):
    """Still user standing on a local platform 3 mm below the lowest foot point (the toes clear
    it); the remote platform is ``zscale`` times as high, the floor map identity."""
    still = _still(walk, lift=0.1)
    roles = roles_for(walk.skeleton)
    pos = still.positions()[0]
    feet = list(roles.foot)
    low = min(min(_tips(still, e)[0, 2] for e in feet), pos[feet, 2].min())
    top = float(low - 0.003)
    c = pos[roles.root].copy()
    c[2] = top / 2
    pair = make_pair({"platform": (c, np.array([0.5, 0.5, top / 2]), 0.0)},
                     obj_tf={"platform": (0.0, (0.0, 0.0), zscale)})
    return still, roles, pair, top * zscale


@pytest.mark.parametrize("mode", ["excess", "absolute"])
def test_refined_tip_ends_on_the_surface_not_above(walk: Motion, mode: str) -> None:
    """Lower remote platform, paper F_O (no clearance): a toe ends ~2 mm inside the top; the lift
    leaves it inside by at most refine_soft / 4, never above. The user's toe is clear (negative
    user depth): excess mode must not add that clearance to the lift."""
    still, roles, pair, top = _platform(walk, 0.4)
    # Sec. 8 alone: the limb clearance (beyond the paper) would lift the shin off the top too
    base = AdapterConfig(contact_clearance=False, refine_soft=0.002, refine_mode=mode,
                         limb_clearance=False)
    w = base.refine_soft
    rf = roles.foot[1]
    plain = Adapter(pair, still.skeleton, roles, base.replace(refine=False)).run(still)
    sunk = top - _tips(plain, rf)[-1, 2]
    assert sunk > w / 2  # the unrefined toe is inside the top beyond the soft ramp
    av, diags = Adapter(pair, still.skeleton, roles, base).run(still, return_diagnostics=True)
    assert "refined_rfoot" in diags[-1].flags
    residual = top - _tips(av, rf)[:, 2]
    assert np.all(residual >= -1e-9) and np.all(residual <= w / 4 + 1e-9)


def test_tip_depth_inside_a_box_near_a_side_face_is_the_side_distance() -> None:
    from adapter.refine import tip_depths
    from tests.adapter.rooms import scene

    s = scene("s", np.array([[-3, -3], [3, -3], [3, 3], [-3, 3.0]]),
              {"box": ((0.0, 0.0, 0.4), (0.5, 0.3, 0.4), 0.0)})
    box = s.objects["box"]
    tips = np.array([[0.48, 0.0, 0.3],    # 2 cm inside the +x face, 50 cm below the top
                     [0.0, -0.27, 0.5],   # 3 cm inside the -y face, 30 cm below the top
                     [0.1, 0.05, 0.79],   # 1 cm below the top, far from the sides
                     [0.0, 0.0, -0.01],   # below the floor under the box: floor/box max
                     [0.7, 0.0, 0.3]])    # outside: floor depth (negative)
    for aabbs in (None, np.array([box.aabb])):
        d = tip_depths(tips, [box], np.array([box.top_z]), 0.0, aabbs)
        np.testing.assert_allclose(d, [0.02, 0.03, 0.01, 0.01, -0.3], atol=1e-9)


def test_soft_lift_is_c1_with_residual_at_most_a_quarter_width() -> None:
    from adapter.refine import soft_lift

    w = 0.01
    d = np.linspace(-0.01, 0.05, 60001)
    s = soft_lift(d, w)
    assert np.all(s[d <= 0] == 0.0)
    r = d - s
    assert np.all(r[d > 0] >= -1e-15) and np.all(r[d > 0] <= w / 4 + 1e-15)
    np.testing.assert_allclose(s[d >= w / 2], d[d >= w / 2] - w / 4, atol=1e-15)
    np.testing.assert_allclose(s[(d > 0) & (d < w / 2)], d[(d > 0) & (d < w / 2)] ** 2 / w)
    eps = 1e-9  # value and slope continuous at w / 2 (value w/4, slope 1)
    lo, hi = soft_lift(np.array([w / 2 - eps, w / 2 + eps]), w)
    assert lo == pytest.approx(w / 4, abs=1e-8) and hi == pytest.approx(w / 4, abs=1e-8)
    slope = np.diff(s) / np.diff(d)
    assert np.abs(np.diff(slope)).max() < 1e-3  # no kink anywhere (C1)
    np.testing.assert_allclose(soft_lift(d, 0.0), np.maximum(d, 0.0))


# ---------------------------------------------------------------- Sec. 5.2 closest object
def test_closest_object_is_the_minimum_not_the_mean_distance() -> None:
    from adapter.targets import closest_object

    sd = np.array([[0.02, 0.15], [0.9, 0.2], [1.2, 0.25], [1.5, 0.3]])  # (points, objects)
    assert closest_object(sd) == 0  # mean would pick object 1
    assert closest_object(sd[:, ::-1]) == 1


def test_adapter_picks_the_object_a_foot_touches_over_a_wall_near_the_body(walk: Motion) -> None:
    """A step 2 cm from the left ankle and a wall 10 cm in front of the body: the wall is nearer
    on average over the body points, the step at its closest point: the step is c."""
    still = _still(walk, frames=3)
    roles = roles_for(walk.skeleton)
    lat = _lateral(still, roles)
    fwd = np.cross(lat, [0.0, 0.0, 1.0])
    pos = still.positions()[0]
    yaw = math.atan2(lat[1], lat[0])
    step = pos[roles.foot[0]] + 0.12 * lat
    step[2] = 0.1
    ahead = float(np.max(pos @ fwd))  # the body's front along the forward axis
    wall = pos[roles.root] + (ahead + 0.1 + 0.05 - pos[roles.root] @ fwd) * fwd
    wall[2] = 1.0
    boxes = {"step": (step, np.array([0.1, 0.1, 0.1]), yaw),
             "wall": (wall, np.array([1.0, 0.05, 1.0]), yaw)}
    for names in (("step", "wall"), ("wall", "step")):  # order of the objects does not matter
        pair = make_pair({n: boxes[n] for n in names})
        ad = Adapter(pair, still.skeleton, roles)
        body = still.positions()[0, ad.body]
        sd = SceneDistances(pair.local, ad.object_names)(body)
        i_wall, i_step = names.index("wall"), names.index("step")
        assert sd[:, i_wall].mean() < sd[:, i_step].mean()  # the mean would pick the wall
        assert ad.step(still.frame(0)).closest_object == "step"


# ---------------------------------------------------------------- stream faults
@pytest.mark.parametrize("accept", [2, 3, 4])
def test_teleport_is_held_exactly_until_accepted(walk: Motion, accept: int) -> None:
    """A persistent jump at frame 5 is held for teleport_accept - 1 frames, then accepted."""
    ad = Adapter(make_pair({}), walk.skeleton, roles_for(walk.skeleton),
                 AdapterConfig(teleport_accept=accept))
    outs = [ad.step(Frame(f.root_pos + ([3.0, 0, 0] if i >= 5 else 0.0), f.rotations))
            for i, f in enumerate(walk.slice(0, 15).frames())]
    held = [("teleport" in o.flags) for o in outs]
    assert held == [False] * 5 + [True] * (accept - 1) + [False] * (11 - accept)
    first = 5 + accept - 1
    assert outs[first].root_pos[0] == pytest.approx(walk.root_pos[first, 0] + 3.0, abs=1e-6)
    for i in range(5, first):
        np.testing.assert_array_equal(outs[i].root_pos, outs[4].root_pos)


@pytest.mark.parametrize("bad", ["nan_one", "nan_all", "inf", "root_one_nan", "root_inf"])
def test_non_finite_values_in_one_frame_are_held(walk: Motion, bad: str) -> None:
    """NaN/inf in any one value of a frame (a rotation with a finite root, or one root
    coordinate with finite rotations): flagged, the last good pose held, the next frame fine."""
    pair = make_pair({"box": ((1.5, 0.5, 0.35), (0.3, 0.3, 0.35), 0.0)}, room_scale=1.1)
    ad = Adapter(pair, walk.skeleton, roles_for(walk.skeleton))
    outs = []
    for i, f in enumerate(walk.slice(0, 12).frames()):
        if i == 6:
            q, r = np.array(f.rotations, float), np.array(f.root_pos, float)
            if bad == "nan_one":
                q[3, 1] = np.nan
            elif bad == "nan_all":
                q[:] = np.nan
            elif bad == "inf":
                q[0, 0] = np.inf
            elif bad == "root_one_nan":
                r[1] = np.nan
            else:
                r[2] = -np.inf
            f = Frame(r, q)
        outs.append(ad.step(f, dt=1 / walk.fps))
    assert "nan_input" in outs[6].flags and "held" in outs[6].flags
    np.testing.assert_array_equal(outs[6].rotations, outs[5].rotations)
    np.testing.assert_array_equal(outs[6].root_pos, outs[5].root_pos)
    assert all(np.isfinite(o.rotations).all() and np.isfinite(o.root_pos).all() for o in outs)
    assert outs[7].flags == ()


def test_stage_times_are_wall_times_that_add_up(walk: Motion) -> None:
    """AvatarFrame.time_ms: every stage >= 0, their sum at most the total, the total a few ms."""
    pair = make_pair({"box": ((1.5, 0.5, 0.35), (0.3, 0.3, 0.35), 0.0)}, room_scale=1.1)
    _, diags = Adapter(pair, walk.skeleton, roles_for(walk.skeleton)).run(
        walk.slice(0, 20), return_diagnostics=True)
    for d in diags[1:]:
        stages = {k: v for k, v in d.time_ms.items() if k != "total"}
        assert {"root", "spine", "limbs", "refine", "blend"} <= set(stages)
        assert all(v >= 0.0 for v in stages.values())
        assert sum(stages.values()) <= d.time_ms_total + 1e-9
        assert 0.0 < d.time_ms_total < 1000.0  # a frame's wall time, not a clock reading
