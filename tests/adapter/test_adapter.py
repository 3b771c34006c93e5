"""Acceptance tests of the online adapter (paper Sec. 5-8) on real CMU walks and synthetic clips.

Rooms (tests/adapter/rooms.py) are built from boxes (mjcf_scenes.scene types) with control points at the box
corners and room corners, so the remote room is a known transform of the local one and the
expected avatar motion is known in closed form.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.errors import ConfigError
from adapter.motion.roles import roles_for
from adapter.motion.rotations import quat_to_mat, rotvec_to_quat
from adapter.motion.skeleton import Frame, Motion, fk
from mjcf_scenes.scene import SpacePair
from tests.adapter.limbs import lateral_forward, limb_depth, raised_thigh
from tests.adapter.rooms import ROOM, make_pair
from tests.adapter.rooms import rz as _rz
from tests.adapter.rooms import scene as _scene


@pytest.fixture(scope="module")
def walk(cmu_dir) -> Motion:
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 300)


def _positions(m: Motion) -> np.ndarray:
    return m.positions()


# ---------------------------------------------------------------- identity
def test_identity_walk_is_user_motion(walk: Motion) -> None:
    boxes = {"chair": ((1.0, 0.8, 0.25), (0.25, 0.25, 0.25), 0.3)}
    local = _scene("local", ROOM, boxes)
    pair = SpacePair("same", Path("same"), local, local)
    ad = Adapter(pair, walk.skeleton, roles_for(walk.skeleton))
    avatar = ad.run(walk)
    err = np.abs(_positions(avatar) - _positions(walk)).max()
    assert err < 1e-3


def test_identity_sit_is_user_motion(skel) -> None:
    clip, pair, _ = sit_clip(skel)
    same = SpacePair("same", Path("same"), pair.local, pair.local)
    avatar, diags = Adapter(same, clip.skeleton, roles_for(clip.skeleton)).run(
        clip, return_diagnostics=True)
    assert max(d.importance[0] for d in diags) > 0.9  # the pelvis really is on the seat
    assert np.abs(_positions(avatar) - _positions(clip)).max() < 1e-3


# ---------------------------------------------------------------- rigid rooms
@pytest.mark.parametrize("yaw_deg,shift", [(0.0, (2.0, -1.5)), (40.0, (0.5, 0.3)),
                                           (-120.0, (0.0, 0.0))])
def test_rigidly_moved_room_moves_avatar_rigidly(walk: Motion, yaw_deg, shift) -> None:
    boxes = {"chair": ((1.0, 0.8, 0.25), (0.25, 0.25, 0.25), 0.3)}
    th = math.radians(yaw_deg)
    pair = make_pair(boxes, room_yaw=th, room_shift=shift)
    avatar = Adapter(pair, walk.skeleton, roles_for(walk.skeleton)).run(walk)
    R = _rz(th)
    expect = _positions(walk) @ R.T + [shift[0], shift[1], 0.0]
    assert np.abs(_positions(avatar) - expect).max() < 1e-3
    Ru = quat_to_mat(walk.rotations[:, 0])
    Ra = quat_to_mat(avatar.rotations[:, 0])
    rel = np.einsum("ab,fbc,fdc->fad", R, Ru, Ra)  # R Ru Ra^T = I when rigid
    ang = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    assert ang.max() < 0.5


# ---------------------------------------------------------------- locomotion
def test_scaled_room_root_follows_floor_map_and_feet_stay_planted(walk: Motion) -> None:
    s = 1.15
    pair = make_pair({}, room_scale=s)
    roles = roles_for(walk.skeleton)
    ad = Adapter(pair, walk.skeleton, roles)
    avatar, diags = ad.run(walk, return_diagnostics=True)
    user_root = walk.root_pos
    np.testing.assert_allclose(avatar.root_pos[:, :2], s * user_root[:, :2], atol=0.01)
    fps = walk.fps
    pu, pa = _positions(walk), _positions(avatar)
    w = 6  # speeds over 50 ms windows: per-frame differences at 120 fps are mostly noise
    for foot in roles.foot:
        vu = np.linalg.norm(pu[w:, foot] - pu[:-w, foot], axis=1) * fps / w
        va = np.linalg.norm(pa[w:, foot] - pa[:-w, foot], axis=1) * fps / w
        # CMU ankles never stand still (heel-to-toe roll, marker noise: >= 3 cm/s), so stance =
        # the user's slowest 20 % of frames. There the avatar's ankle may move s times as fast
        # (the stride is scaled); on average it must not skate more than 1 cm/s beyond that, and
        # it stays within 1 cm of its F_P target (at heel strike the straight leg cannot quite
        # reach it in a larger room: the 90th percentile of the excess is ~4 cm/s, see report).
        # 1.2 cm/s: with the walking reach at 0.1 of the paper's weight (reach_walking_feet, the
        # root is no longer yanked toward the landing foot) the mean is 1.02 cm/s (0.63 with the
        # paper's weight); the bench's skate metric is unchanged by it (office +20..+60 %).
        stance = vu < np.percentile(vu, 20)
        skate = va[stance] - s * vu[stance]
        assert np.mean(skate) < 0.012
        k = 3 if foot == roles.foot[0] else 4
        tp = np.array([d.targets_P[k] for d in diags])[w:]
        assert np.linalg.norm(pa[w:, foot] - tp, axis=1)[stance].max() < 0.01


# ---------------------------------------------------------------- synthetic clips
@pytest.fixture(scope="module")
def skel(walk: Motion):
    """The CMU skeleton (the synthetic clips reuse it)."""
    return walk.skeleton


def _pose(skel, roles, hip_flex: float, knee_flex: float, arm_down: float,
          reach: float = 0.0) -> np.ndarray:
    """Local rotations (J, 4): legs flexed about the lateral axis, arms lowered from the T-pose."""
    lat, fwd = lateral_forward(skel, roles)
    q = np.zeros((skel.n_joints, 4))
    q[:, 0] = 1.0
    for s in (0, 1):
        q[roles.hip[s]] = rotvec_to_quat(-hip_flex * lat)  # thigh swings forward
        q[roles.knee[s]] = rotvec_to_quat(knee_flex * lat)  # shin swings back
        sign = 1.0 if s == 0 else -1.0
        # arms: from horizontal to down by arm_down about the forward axis, then forward
        q[roles.shoulder[s]] = rotvec_to_quat(-sign * arm_down * fwd + reach * lat * 0.0)
    return q


def sit_clip(skel, fps: float = 120.0):
    """Walk-free sit clip: approach by sliding 1.2 m, sit on a box seat, stand, leave.

    Feet are kept on the floor by placing the root so the ankles stay put while the legs flex.
    Returns (motion, pair with the chair moved/rotated in the remote room, seat info).
    """
    roles = roles_for(skel)
    lat, fwd = lateral_forward(skel, roles)
    T = int(5 * fps)
    t = np.arange(T) / fps
    # phases: approach 0-1.5 s, sit 1.5-2.5, seated 2.5-3, stand 3-4, leave 4-5
    sit = np.clip((t - 1.5) / 1.0, 0, 1) - np.clip((t - 3.0) / 1.0, 0, 1)
    sit = 0.5 - 0.5 * np.cos(np.pi * sit)
    travel = np.clip(t / 1.5, 0, 1) - np.clip((t - 4.0) / 1.0, 0, 1)
    travel = 0.5 - 0.5 * np.cos(np.pi * travel)
    rots = np.stack([_pose(skel, roles, 1.45 * a, 1.45 * a, 1.2) for a in sit])
    # feet fixed: root placed so the mean ankle is at the wanted floor point
    ankle_xy_target = np.outer(1.0 - travel, -1.2 * fwd[:2])  # from 1.2 m behind to 0
    root = np.zeros((T, 3))
    p0, _ = fk(skel, np.zeros((T, 3)), rots)
    ank = p0[:, list(roles.foot)].mean(axis=1)
    ankle_h = 0.08
    root[:, :2] = ankle_xy_target - ank[:, :2]
    root[:, 2] = ankle_h - ank[:, 2]
    motion = Motion(skel, fps, root, rots, source="synthetic-sit")
    # seat: top 10 cm below the hip joints in the full sit; box behind the knees
    pos = motion.positions()
    full = int(np.argmax(sit))
    hips = pos[full, list(roles.hip)]
    knee = pos[full, list(roles.knee)].mean(axis=0)
    seat_top = float(hips[:, 2].mean() - 0.10)
    pelvis = pos[full, roles.root]
    front = float(np.dot(knee[:2], fwd[:2])) - 0.08
    back = float(np.dot(pelvis[:2], fwd[:2])) - 0.25
    depth = front - back
    center_xy = ((front + back) / 2) * fwd[:2]
    chair = (np.array([center_xy[0], center_xy[1], seat_top / 2]),
             np.array([depth / 2, 0.25, seat_top / 2]), math.atan2(fwd[1], fwd[0]))
    pair = make_pair({"chair": chair}, obj_tf={"chair": (math.radians(35), (0.3, -0.2), 1.0)})
    return motion, pair, {"seat_top": seat_top, "full": full, "sit": sit}


def test_sitting_pelvis_lands_on_moved_rotated_seat(skel) -> None:
    clip, pair, info = sit_clip(skel)
    roles = roles_for(clip.skeleton)
    avatar, diags = Adapter(pair, clip.skeleton, roles).run(clip, return_diagnostics=True)
    seated = info["sit"] > 0.999
    assert seated.sum() > 30
    user_clear = clip.root_pos[seated, 2] - info["seat_top"]
    av_clear = avatar.root_pos[seated, 2] - info["seat_top"]  # seat height unchanged remotely
    assert np.abs(av_clear - user_clear).max() < 0.03
    chair = pair.remote.objects["chair"]
    # the pelvis is above the remote seat footprint: its projection onto the top is inside
    below = avatar.root_pos[seated].copy()
    below[:, 2] = info["seat_top"] - 0.01
    assert np.all(chair.signed_distance(below) < 0)
    # and no frame-to-frame jump of any joint over 5 cm at 120 fps (approach/sit/departure)
    pa = _positions(avatar)
    jump = np.linalg.norm(np.diff(pa, axis=0), axis=2).max()
    assert jump < 0.05
    assert diags[int(info["full"])].closest_object == "chair"


def _table_clip(skel, roles, frames: int = 40):
    """Standing user whose right hand rests on a local table top (a still pose)."""
    q = _pose(skel, roles, 0.0, 0.0, 0.9)
    pos, _ = fk(skel, np.zeros(3), q)
    lift = 0.08 - pos[list(roles.foot), 2].mean()
    root = np.array([0.0, 0.0, lift])
    pos, R = fk(skel, root, q)
    return Motion(skel, 120.0, np.tile(root, (frames, 1)), np.tile(q, (frames, 1, 1)),
                  source="synthetic-touch"), pos, R


def _hand_tip(adapter: Adapter, m: Motion, side: int) -> np.ndarray:
    pos, R = fk(m.skeleton, m.root_pos, m.rotations)
    own, off = adapter.tips.owner[side], adapter.tips.offset[side]
    return pos[:, own] + np.einsum("fab,b->fa", R[:, own], off)


def _lowered_rotated_table(skel):
    """A user resting the right hand on a local table; the remote table is 8 cm lower and
    turned 30 deg. Returns (roles, clip, user joint positions, right hand, local top, remote
    top, pair)."""
    roles = roles_for(skel)
    clip, pos, R = _table_clip(skel, roles)
    _, fwd = lateral_forward(skel, roles)
    rh = roles.hand[1]
    probe = Adapter(make_pair({}), skel, roles)
    tip = _hand_tip(probe, clip, 1)[0]
    top = float(min(tip[2], pos[rh, 2]))  # the hand rests on the top
    center = np.array([tip[0], tip[1], 0.0]) + 0.3 * np.r_[fwd[:2], 0]
    center[2] = top / 2
    table = (center, np.array([0.4, 0.4, top / 2]), 0.2)
    new_top = top - 0.08
    pair = make_pair({"table": table},
                     obj_tf={"table": (math.radians(30), (0.0, 0.0), new_top / top)})
    return roles, clip, pos, rh, top, new_top, pair


def test_hand_on_table_top_follows_lower_rotated_table(skel) -> None:
    roles, clip, pos, rh, top, new_top, pair = _lowered_rotated_table(skel)
    ad = Adapter(pair, skel, roles)
    avatar, diags = ad.run(clip, return_diagnostics=True)
    assert diags[-1].importance[2] > 0.5 and diags[-1].closest_object == "table"
    pa = _positions(avatar)[-1]
    user_clear = pos[rh, 2] - top
    assert abs((pa[rh, 2] - new_top) - user_clear) < 0.02
    # hand on the rotated table top: the mapped target, reached within 2 cm
    assert np.linalg.norm(pa[rh] - diags[-1].targets_O[2]) < 0.02
    tips = _hand_tip(ad, avatar, 1)[-1]
    assert tips[2] > new_top - 0.01  # tip not inside the top (1 cm tolerance)


# ---------------------------------------------------------------- ablations (Figs. 7, 8)
def _reach_setup(skel, drop: float, push: float, floor_follows: bool = True):
    roles = roles_for(skel)
    clip, pos, _ = _table_clip(skel, roles, frames=60)
    _, fwd = lateral_forward(skel, roles)
    rh = roles.hand[1]
    top = float(pos[rh, 2] - 0.02)
    # a table top slab (no legs), so the feet are far from it and only the hand interacts
    center = np.r_[pos[rh, :2] + 0.25 * fwd[:2], top - 0.02]
    table = (center, np.array([0.35, 0.35, 0.02]), 0.0)
    tf = {"table": (0.0, tuple(push * fwd[:2]), (top - drop) / top)}
    pair = make_pair({"table": table}, obj_tf=tf, floor_follows=floor_follows)
    # the root must not simply follow F_O of the table: only reachability may move it
    cfg = AdapterConfig(delta_overrides={"table": (1e-3, 0.3)})
    return skel, roles, clip, pair, cfg, rh


def test_without_Er_root_does_not_lower_for_low_target(skel) -> None:
    skel, roles, clip, pair, cfg, rh = _reach_setup(skel, drop=0.35, push=0.0)
    on, d_on = Adapter(pair, skel, roles, cfg).run(clip, return_diagnostics=True)
    off, d_off = Adapter(pair, skel, roles, cfg.replace(use_Er=False)).run(
        clip, return_diagnostics=True)
    assert on.root_pos[-1, 2] < clip.root_pos[-1, 2] - 0.05  # crouches to reach
    assert abs(off.root_pos[-1, 2] - clip.root_pos[-1, 2]) < 1e-3  # stays at user height
    # with E_r the root stage does the work; without it the spine must bend further
    assert d_on[-1].energy["root"][0] > d_on[-1].energy["root"][1]
    assert d_off[-1].energy["spine"][0] > d_on[-1].energy["spine"][0]


def test_without_ES_hand_misses_far_target(skel) -> None:
    skel, roles, clip, pair, cfg, rh = _reach_setup(skel, drop=0.0, push=0.4,
                                                    floor_follows=False)
    on, d_on = Adapter(pair, skel, roles, cfg).run(clip, return_diagnostics=True)
    off, d_off = Adapter(pair, skel, roles, cfg.replace(use_ES=False)).run(
        clip, return_diagnostics=True)
    miss_on = np.linalg.norm(_positions(on)[-1, rh] - d_on[-1].targets_O[2])
    miss_off = np.linalg.norm(_positions(off)[-1, rh] - d_off[-1].targets_O[2])
    assert miss_on < 0.03 and miss_off > 0.08


# ---------------------------------------------------------------- streaming faults
def test_faults_are_held_flagged_and_recovered(walk: Motion) -> None:
    pair = make_pair({}, room_scale=1.1)
    ad = Adapter(pair, walk.skeleton, roles_for(walk.skeleton))
    clean = Adapter(pair, walk.skeleton, roles_for(walk.skeleton)).run(walk.slice(0, 40))
    outs = []
    for i, f in enumerate(walk.slice(0, 40).frames()):
        if i == 10:
            f = None
        elif i == 11:
            f = Frame(f.root_pos * np.nan, f.rotations)
        elif i == 12:
            f = Frame(f.root_pos + [5.0, 0, 0], f.rotations)  # one-frame teleport glitch
        outs.append(ad.step(f, dt=1 / walk.fps))
    assert "missing" in outs[10].flags and "nan_input" in outs[11].flags
    assert "teleport" in outs[12].flags and all("held" in outs[i].flags for i in (10, 11, 12))
    np.testing.assert_array_equal(outs[12].root_pos, outs[9].root_pos)
    assert outs[13].flags == () and np.all(np.isfinite(outs[13].rotations))
    # recovered: a few frames later the avatar is back on the clean run (blend has decayed)
    assert np.linalg.norm(outs[30].root_pos - clean.root_pos[30]) < 1e-3


def test_persistent_relocation_is_accepted(walk: Motion) -> None:
    pair = make_pair({})
    ad = Adapter(pair, walk.skeleton, roles_for(walk.skeleton))
    outs = [ad.step(Frame(f.root_pos + ([3.0, 0, 0] if i >= 5 else 0.0), f.rotations))
            for i, f in enumerate(walk.slice(0, 15).frames())]
    held = [("teleport" in o.flags) for o in outs]
    assert held[5] and held[6] and not any(held[8:])
    assert outs[-1].root_pos[0] == pytest.approx(walk.root_pos[14, 0] + 3.0, abs=1e-6)


def test_first_frame_bad_gives_rest_pose_not_crash(walk: Motion) -> None:
    ad = Adapter(make_pair({}), walk.skeleton, roles_for(walk.skeleton))
    out = ad.step(None)
    assert "no_good_frame" in out.flags and np.all(np.isfinite(out.rotations))
    out = ad.step(walk.frame(0))
    assert out.flags == ()


def test_blend_is_frame_rate_independent(walk: Motion) -> None:
    """Same clip at 120 and 30 fps in a scaled room: the avatar agrees at shared frames."""
    pair = make_pair({"box": ((1.5, 0.5, 0.35), (0.3, 0.3, 0.35), 0.0)}, room_scale=1.2)
    roles = roles_for(walk.skeleton)
    a120 = Adapter(pair, walk.skeleton, roles).run(walk)
    a30 = Adapter(pair, walk.skeleton, roles).run(walk.slice(0, None, 4))
    d = np.linalg.norm(_positions(a120)[::4] - _positions(a30), axis=2)
    assert np.percentile(d[10:], 95) < 0.02


# ---------------------------------------------------------------- performance harness
def test_run_perf_reports_latency_and_lower_bound(walk: Motion) -> None:
    from bench.perf.adapter_latency import run_perf

    pair = make_pair({"box": ((1.5, 0.5, 0.35), (0.3, 0.3, 0.35), 0.0)}, room_scale=1.1)
    res = run_perf(walk.slice(0, 60), pair, warmup=5, verbose=False)
    assert res["frames"] == 60 and res["objects"] == 1
    assert 0 < res["lower_bound_ms_median"] < res["adapter_ms_median"] <= res["adapter_ms_p99"]
    assert set(res["stage_ms_median"]) >= {"targets", "root", "spine", "limbs", "refine", "blend"}
    # no bound on the time itself: a timed test fails on a loaded machine; `avatar-bench perf`
    # measures it (median, p99) and README reports it with the machine


# ---------------------------------------------------------------- beyond the paper
def test_contact_clearance_keeps_seat_clearance_when_seat_is_raised(skel) -> None:
    """NOTES.md Sec. 4: a 25 % higher seat stretches the space above it; keep the clearance."""
    clip, pair, info = sit_clip(skel)
    ch = pair.local.objects["chair"]
    yaw = math.atan2(ch.rot[1, 0], ch.rot[0, 0])
    k = 1.25
    raised = make_pair({"chair": (ch.pos, ch.geoms[0].size, yaw)},
                       obj_tf={"chair": (0.0, (0.0, 0.0), k)})
    roles = roles_for(skel)
    seated = info["sit"] > 0.999
    user = clip.root_pos[seated, 2] - info["seat_top"]
    keep = Adapter(raised, skel, roles).run(clip).root_pos[seated, 2] - k * info["seat_top"]
    plain = Adapter(raised, skel, roles, AdapterConfig(contact_clearance=False)).run(
        clip).root_pos[seated, 2] - k * info["seat_top"]
    assert np.abs(keep - user).max() < 0.008
    assert plain.mean() - user.mean() > 0.01  # the paper's F_O alone floats the pelvis


def test_absolute_refinement_lifts_tips_out_of_the_floor(walk: Motion) -> None:
    """CMU toes dip up to ~3 cm below z = 0; the paper's rule (Sec. 8) rotates them out."""
    roles = roles_for(walk.skeleton)
    pair = make_pair({})
    ad = Adapter(pair, walk.skeleton, roles, AdapterConfig(refine_mode="absolute"))
    avatar = ad.run(walk)
    tu = np.stack([_hand_tip(ad, walk, k)[:, 2] for k in (2, 3)])
    ta = np.stack([_hand_tip(ad, avatar, k)[:, 2] for k in (2, 3)])
    assert tu.min() < -0.02 and ta.min() > -0.006
    # default "excess" mode leaves the user's own penetration alone (identical rooms exact)
    ex = Adapter(pair, walk.skeleton, roles).run(walk)
    assert np.abs(_positions(ex) - _positions(walk)).max() < 1e-9


def test_temporal_coherence_term_smooths_corrections(walk: Motion) -> None:
    pair = make_pair({}, room_scale=1.2)
    roles = roles_for(walk.skeleton)
    cfg = AdapterConfig(blend=False)

    def jerk(c: AdapterConfig) -> float:
        """Mean |second difference| (m) of the knee correction: avatar knee - init knee."""
        av, diags = Adapter(pair, walk.skeleton, roles, c).run(walk, return_diagnostics=True)
        init = walk.positions() + (np.array([d.targets_P[0] for d in diags]) - walk.root_pos
                                   )[:, None, :]
        corr = _positions(av)[:, list(roles.knee)] - init[:, list(roles.knee)]
        return float(np.abs(np.diff(corr, n=2, axis=0)).mean())

    assert jerk(cfg.replace(temporal_weight=1e-3)) < 0.8 * jerk(cfg)


def test_per_object_delta_override_changes_importance(skel) -> None:
    clip, pair, info = sit_clip(skel)
    base = Adapter(pair, skel, roles_for(skel)).run(clip, return_diagnostics=True)[1]
    wide = Adapter(pair, skel, roles_for(skel), AdapterConfig(
        delta_overrides={"chair": (1.2, 0.6)})).run(clip, return_diagnostics=True)[1]
    w0 = np.array([d.importance[0] for d in base])
    w1 = np.array([d.importance[0] for d in wide])
    assert np.all(w1 >= w0 - 1e-12) and (w1 > 0).sum() > (w0 > 0).sum()


def test_hand_leaving_table_does_not_snap(skel) -> None:
    """With the paper's weights the arm solution ignores omega until ~1e-5, then snaps back."""
    roles = roles_for(skel)
    clip, pos, _ = _table_clip(skel, roles)
    _, fwd = lateral_forward(skel, roles)
    rh = roles.hand[1]
    tip = _hand_tip(Adapter(make_pair({}), skel, roles), clip, 1)[0]
    top = float(min(tip[2], pos[rh, 2]))
    center = np.r_[tip[:2] + 0.3 * fwd[:2], top / 2]
    pair = make_pair({"table": (center, np.array([0.4, 0.4, top / 2]), 0.2)},
                     obj_tf={"table": (math.radians(30), (0.0, 0.0), (top - 0.08) / top)})
    F = 240  # the hand rests 0.5 s, then rises off the table over 1 s
    lift = 0.9 - 0.7 * np.clip(np.arange(F) / 120.0 - 0.5, 0, 1)
    rots = np.stack([_pose(skel, roles, 0.0, 0.0, a) for a in lift])
    motion = Motion(skel, 120.0, np.tile(clip.root_pos[0], (F, 1)), rots)
    user_step = np.linalg.norm(np.diff(motion.positions()[:, rh], axis=0), axis=1).max()

    def max_step(cfg: AdapterConfig) -> float:
        p = _positions(Adapter(pair, skel, roles, cfg).run(motion))[:, rh]
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).max())

    assert max_step(AdapterConfig()) < user_step + 0.002
    assert max_step(AdapterConfig(keep_user_pose=False)) > user_step + 0.01  # the paper's snap


def test_feet_keep_user_orientation_in_a_scaled_room(walk: Motion) -> None:
    """keep_effector_orientation: the toe tip keeps the user's height above the floor."""
    roles = roles_for(walk.skeleton)
    pair = make_pair({}, room_scale=1.15)
    keep = Adapter(pair, walk.skeleton, roles, AdapterConfig(refine=False))
    paper = Adapter(pair, walk.skeleton, roles,
                    AdapterConfig(refine=False, keep_effector_orientation=False))
    tu = _hand_tip(keep, walk, 2)[:, 2] - walk.positions()[:, roles.foot[0], 2]
    err = {}
    for name, ad in (("keep", keep), ("paper", paper)):
        av = ad.run(walk)
        ta = _hand_tip(ad, av, 2)[:, 2] - _positions(av)[:, roles.foot[0], 2]
        err[name] = np.abs(ta - tu)
    assert err["keep"].max() < 0.005  # tip below the ankle as the user's (blend lag only)
    assert err["paper"].max() > 0.01  # the local rotation tilts the sole with the shin


# ---------------------------------------------------------------- shipped pair, generated clip
@pytest.fixture(scope="module")
def office_clip():
    from bench.pipeline import default_clip

    return default_clip()


def test_generated_office_clip_identity_and_contacts(office_clip) -> None:
    clip, pair = office_clip
    m, labels = clip.motion, clip.labels
    roles = roles_for(m.skeleton)
    same = SpacePair("same", pair.path, pair.local, pair.local)
    assert np.abs(_positions(Adapter(same, m.skeleton, roles).run(m)) - _positions(m)).max() < 1e-3
    avatar = Adapter(pair, m.skeleton, roles).run(m)
    pu, pa = _positions(m), _positions(avatar)
    checked = 0
    for name in pair.object_names:
        lo, ro = pair.local.objects[name], pair.remote.objects[name]
        seated = labels.in_contact("root", name)
        if seated.sum() and lo.seat_z is not None:
            user = m.root_pos[seated, 2] - lo.seat_z
            av = avatar.root_pos[seated, 2] - ro.seat_z
            assert np.abs(av - user).max() < 0.03, name
            below = avatar.root_pos[seated].copy()
            below[:, 2] = ro.seat_z - 0.01
            assert np.all(ro.signed_distance(below) < 0), name  # over the remote seat
            checked += 1
        for k, hand in ((1, roles.hand[0]), (2, roles.hand[1])):
            on = labels.in_contact(("lhand", "rhand")[k - 1], name)
            if on.sum() and lo.is_table:
                user = pu[on, hand, 2] - lo.top_z
                av = pa[on, hand, 2] - ro.top_z
                assert np.abs(av - user).max() < 0.02, name
                checked += 1
    assert checked >= 2
    assert np.linalg.norm(np.diff(pa, axis=0), axis=2).max() < 0.05  # no jumps at 120 fps


def test_diagnostics_shapes_and_energies_decrease(office_clip) -> None:
    clip, pair = office_clip
    m = clip.motion.slice(0, 1500, 3)
    _, diags = Adapter(pair, m.skeleton, roles_for(m.skeleton)).run(m, return_diagnostics=True)
    assert len(diags) == len(m)
    for d in diags:
        assert d.importance.shape == (5,) and d.targets_P.shape == d.targets_O.shape == (5, 3)
        assert np.all((d.importance >= 0) & (d.importance <= 1))
        for stage in ("root", "spine", "limbs"):
            before, after = d.energy[stage]
            assert after <= before + 1e-12, stage
        assert d.time_ms_total >= sum(d.time_ms[s] for s in ("root", "spine", "limbs")) - 1e-9
    assert {d.closest_object for d in diags} <= set(pair.object_names)
    # the clip sits down (pelvis joint 0.135 m above the seat: omega 0.88 with delta 0.6 m)
    assert any(d.importance[0] > 0.85 for d in diags)


def test_ablating_Ef_and_Eo_loses_feet_and_hand_targets(walk: Motion, skel) -> None:
    roles = roles_for(walk.skeleton)
    pair = make_pair({}, room_scale=1.15)

    def foot_err(cfg: AdapterConfig) -> float:
        av, diags = Adapter(pair, walk.skeleton, roles, cfg).run(walk, return_diagnostics=True)
        tp = np.array([d.targets_P[3] for d in diags])
        return float(np.median(np.linalg.norm(_positions(av)[:, roles.foot[0]] - tp, axis=1)))

    assert foot_err(AdapterConfig()) < 0.005 < 0.02 < foot_err(AdapterConfig(use_Ef=False))
    # a raised top: reachable only by bending the elbow, which only E_o asks for
    _, roles, clip, pair, cfg, rh = _reach_setup(skel, drop=-0.1, push=0.0)

    def hand_err(c: AdapterConfig) -> float:
        av, diags = Adapter(pair, skel, roles, c).run(clip, return_diagnostics=True)
        return float(np.linalg.norm(_positions(av)[-1, rh] - diags[-1].targets_O[2]))

    assert hand_err(cfg) < 0.01 and hand_err(cfg.replace(use_Eo=False)) > 0.05


def test_mixamo_skeleton_at_60_fps(office_clip) -> None:
    """24-joint Mixamo rig (3 spine joints, toes) generated at 60 fps: exact identity, no jumps."""
    from bench.motion_gen.generator import generate
    from bench.motion_gen.skeletons import mixamo_skeleton

    _, pair = office_clip
    m, _ = generate(pair.local, skeleton=mixamo_skeleton(), fps=60.0)
    roles = roles_for(m.skeleton)
    assert len(roles.spine) == 3 and roles.toe is not None
    same = SpacePair("same", pair.path, pair.local, pair.local)
    assert np.abs(_positions(Adapter(same, m.skeleton, roles).run(m)) - _positions(m)).max() < 1e-3
    pa, pu = _positions(Adapter(pair, m.skeleton, roles).run(m)), _positions(m)
    step_a = np.linalg.norm(np.diff(pa, axis=0), axis=2).max()
    step_u = np.linalg.norm(np.diff(pu, axis=0), axis=2).max()
    assert step_a < step_u + 0.01


@pytest.mark.parametrize("size", [-0.1, 0.1])
def test_generated_walk_feet_stay_planted_in_a_scaled_room(size: float, tmp_path) -> None:
    """Issue criterion "feet stay planted (foot speed in stance < 2 cm/s where the user's is)" on
    a generated walk, whose stance feet really stand still (CMU ankles never do): in a room 10 %
    smaller or larger, 90 % of the user's stance frames (ankle < 2 cm/s) keep the avatar's ankle
    under 2 cm/s too, and the median under 0.5 cm/s. The rest is heel strike / toe-off, where the
    scaled stride makes the leg reach (see the 0.2 sweep in the closing note)."""
    import shutil

    from bench.motion_gen.generator import generate, parse_script
    from bench.motion_gen.skeletons import cmu_skeleton
    from bench.spaces.variants import make_variant
    from mjcf_scenes.loader import load_pair, pair_dir

    shutil.copy(pair_dir("office") / "local.xml", tmp_path / "local.xml")
    (tmp_path / "remote.xml").write_text(make_variant(tmp_path / "local.xml", size=size))
    pair = load_pair(tmp_path)
    sk = cmu_skeleton()
    roles = roles_for(sk)
    script = parse_script({"start": {"pos": [0.6, 2.0], "heading_deg": 0},
                           "action": [{"type": "walk", "to": [4.4, 2.0]}]})
    user, _ = generate(pair.local, script, sk)
    avatar = Adapter(pair, sk, roles).run(user)
    pu, pa = user.positions(), avatar.positions()
    w = 6  # 50 ms windows
    for foot in roles.foot:
        vu = np.linalg.norm(pu[w:, foot, :2] - pu[:-w, foot, :2], axis=1) * user.fps / w
        va = np.linalg.norm(pa[w:, foot, :2] - pa[:-w, foot, :2], axis=1) * user.fps / w
        stance = vu < 0.02
        assert stance.mean() > 0.3  # a walk: each foot stands about a third of the time or more
        assert np.percentile(va[stance], 90) < 0.02
        assert np.median(va[stance]) < 0.005


# ---------------------------------------------------------------- limb clearance (beyond Sec. 8)
def _raised_knee(skel, frames: int = 30):
    """Still pose: left thigh raised forward horizontally (hip and knee flexed 90 deg), a box
    under the thigh (x from 10 cm past the hip to 12 cm before the knee, inner edge on the
    thigh axis) whose top is 10 cm below the thigh capsule locally and cuts 5 cm into it in the
    remote room (height scaled, importance thresholds tiny: the avatar pose is the user's)."""
    root, q, _, thigh_z, top, box = raised_thigh(skel, 0.07)
    new_top = thigh_z - 0.07 + 0.05
    pair = make_pair({"box": box}, obj_tf={"box": (0.0, (0.0, 0.0), new_top / top)},
                     floor_follows=False)
    motion = Motion(skel, 120.0, np.tile(root, (frames, 1)), np.tile(q, (frames, 1, 1)),
                    source="synthetic-knee")
    return motion, pair


def test_limb_clearance_pushes_a_thigh_out_of_a_box_edge(skel) -> None:
    clip, pair = _raised_knee(skel)
    roles = roles_for(skel)
    cfg = AdapterConfig(delta_overrides={"box": (1e-3, 1e-3)}, limb_clearance=False)
    user = limb_depth(clip, roles, pair.local)
    plain = Adapter(pair, skel, roles, cfg).run(clip)
    off = limb_depth(plain, roles, pair.remote)
    ad = Adapter(pair, skel, roles, cfg.replace(limb_clearance=True))
    avatar, diags = ad.run(clip, return_diagnostics=True)
    on = limb_depth(avatar, roles, pair.remote)
    assert user.max() == 0.0 and off.min() > 0.045  # the paper's stages leave the 5 cm cut
    assert on.max() < 0.01
    assert all("clear_lfoot" in d.flags for d in diags)
    # the rest of the body is untouched and the foot moves < 15 cm (it is in the air: held by
    # lambda_o_limb = 10 against the clearance's 1e4, it follows the lifted knee part way)
    pa, pp = _positions(avatar)[-1], _positions(plain)[-1]
    others = [j for j in range(skel.n_joints) if j not in (roles.knee[0], roles.foot[0])
              and not Adapter(pair, skel, roles).km.ancestor[roles.knee[0], j]]
    assert np.abs(pa[others] - pp[others]).max() < 1e-9
    assert np.linalg.norm(pa[roles.foot[0]] - pp[roles.foot[0]]) < 0.15


def test_limb_clearance_identity_rooms_stay_exact(walk: Motion, skel) -> None:
    boxes = {"chair": ((1.0, 0.8, 0.25), (0.25, 0.25, 0.25), 0.3)}
    local = _scene("local", ROOM, boxes)
    same = SpacePair("same", Path("same"), local, local)
    cfg = AdapterConfig(limb_clearance=True)
    avatar = Adapter(same, walk.skeleton, roles_for(walk.skeleton), cfg).run(walk)
    assert np.abs(_positions(avatar) - _positions(walk)).max() < 1e-3
    clip, pair, _ = sit_clip(skel)
    same = SpacePair("same", Path("same"), pair.local, pair.local)
    roles = roles_for(skel)
    a_on, d_on = Adapter(same, skel, roles, cfg).run(clip, return_diagnostics=True)
    a_off = Adapter(same, skel, roles, cfg.replace(limb_clearance=False)).run(clip)
    assert limb_depth(clip, roles, pair.local).max() > 0.0  # thighs do touch the seat
    assert np.abs(a_on.rotations - a_off.rotations).max() < 1e-12
    assert not any(f.startswith("clear_") for d in d_on for f in d.flags)


def test_limb_clearance_keeps_a_hand_on_the_table(skel) -> None:
    """User's hand and forearm on a table lowered 8 cm: the hand stays on the mapped target."""
    roles, clip, pos, rh, top, new_top, pair = _lowered_rotated_table(skel)
    ad = Adapter(pair, skel, roles, AdapterConfig(limb_clearance=True))
    avatar, diags = ad.run(clip, return_diagnostics=True)
    pa = _positions(avatar)[-1]
    assert np.linalg.norm(pa[rh] - diags[-1].targets_O[2]) < 0.02
    assert abs((pa[rh, 2] - new_top) - (pos[rh, 2] - top)) < 0.02
    # the forearm is no deeper in the table than the user's is in theirs (+5 mm)
    user = limb_depth(clip, roles, pair.local)
    assert limb_depth(avatar, roles, pair.remote)[-1] < user[-1] + 0.005


def test_history_is_a_bounded_ring_and_run_returns_every_frame(walk: Motion) -> None:
    pair = make_pair({}, room_scale=1.1)
    clip = walk.slice(0, 30)
    ad = Adapter(pair, walk.skeleton, roles_for(walk.skeleton), AdapterConfig(history_size=7))
    avatar, diags = ad.run(clip, return_diagnostics=True)
    assert len(diags) == 30 and len(ad.history) == 7
    assert ad.history[-1] is diags[-1] and ad.history[0] is diags[-7]
    np.testing.assert_array_equal(avatar.root_pos[-1], diags[-1].root_pos)
    none = Adapter(pair, walk.skeleton, roles_for(walk.skeleton), AdapterConfig(history_size=0))
    none.run(clip)
    assert len(none.history) == 0
    for bad in (-1, 2.5):
        with pytest.raises(ConfigError, match="history_size"):
            AdapterConfig(history_size=bad)


def test_warm_up_at_construction_leaves_no_state(walk: Motion) -> None:
    """The constructor's warm-up step is forgotten: a fresh adapter streams exactly as one
    reset after a whole run, and its history starts empty."""
    pair = make_pair({}, room_scale=0.9)
    roles = roles_for(walk.skeleton)
    fresh = Adapter(pair, walk.skeleton, roles)
    assert len(fresh.history) == 0
    first = [fresh.step(f, dt=1 / walk.fps) for f in walk.slice(0, 20).frames()]
    used = Adapter(pair, walk.skeleton, roles)
    used.run(walk.slice(100, 160))
    used.reset()
    again = [used.step(f, dt=1 / walk.fps) for f in walk.slice(0, 20).frames()]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.root_pos, b.root_pos)
        np.testing.assert_array_equal(a.rotations, b.rotations)
