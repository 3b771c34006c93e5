"""MuJoCo probe: known-answer penetration depths and distances, FK agreement, throughput."""

from __future__ import annotations

from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from adapter.motion.roles import roles_for
from adapter.motion.rotations import rotvec_to_quat
from adapter.motion.skeleton import Motion, Skeleton, fk
from bench.errors import BenchError
from bench.probe.avatar_model import BodyShape, build_avatar_model
from bench.probe.probe import Probe

# A small T-posed humanoid with CMU Daz names (z up, forward -y, left +x), metres.
ROWS = [
    ("hip", None, (0, 0, 0)), ("abdomen", "hip", (0, 0, 0.10)), ("chest", "abdomen", (0, 0, 0.20)),
    ("neck", "chest", (0, 0, 0.22)), ("head", "neck", (0, 0, 0.10)),
]
for s, x in (("l", 1.0), ("r", -1.0)):
    ROWS += [
        (f"{s}Collar", "chest", (0.03 * x, 0, 0.17)),
        (f"{s}Shldr", f"{s}Collar", (0.15 * x, 0, 0)),
        (f"{s}ForeArm", f"{s}Shldr", (0.28 * x, 0, 0)),
        (f"{s}Hand", f"{s}ForeArm", (0.25 * x, 0, 0)),
        (f"{s}Buttock", "hip", (0.05 * x, 0, -0.03)),
        (f"{s}Thigh", f"{s}Buttock", (0.04 * x, 0, -0.05)),
        (f"{s}Shin", f"{s}Thigh", (0, 0, -0.42)),
        (f"{s}Foot", f"{s}Shin", (0, 0, -0.42)),
    ]
SOLE_BELOW_ROOT = 0.03 + 0.05 + 0.42 + 0.42 + 0.04 + BodyShape().toe_clearance  # 0.98 m
FOREARM = 0.25


def humanoid() -> Skeleton:
    names = tuple(r[0] for r in ROWS)
    parents = np.array([-1 if r[1] is None else names.index(r[1]) for r in ROWS])
    ends = {"lHand": (0.08, 0, 0), "rHand": (-0.08, 0, 0), "lFoot": (0, -0.13, -0.04),
            "rFoot": (0, -0.13, -0.04), "head": (0, 0, 0.2)}
    ends = {names.index(k): np.array(v, dtype=float) for k, v in ends.items()}
    return Skeleton(names, parents, np.array([r[2] for r in ROWS], dtype=float), ends)


def identity(skel: Skeleton, frames: int | None = None) -> np.ndarray:
    q = np.zeros((skel.n_joints, 4))
    q[:, 0] = 1.0
    return q if frames is None else np.broadcast_to(q, (frames, *q.shape)).copy()


def scene(bodies: str = "") -> str:
    return ('<mujoco><worldbody><geom name="floor" type="plane" size="10 10 0.1"/>'
            f"{bodies}</worldbody></mujoco>")


@pytest.fixture(scope="module")
def skel() -> Skeleton:
    return humanoid()


def test_standing_skeleton_touches_floor_without_penetration(skel):
    probe = Probe(scene(), skel, roles_for(skel))
    fr = probe.measure(np.array([0, 0, SOLE_BELOW_ROOT]), identity(skel))
    assert abs(fr.lowest) < 1e-9
    assert fr.depth[:, 0].max() < 1e-9  # no floor penetration
    assert np.allclose(fr.key_height[3:], 0.0, atol=1e-9)  # both soles on the floor
    # 2 cm lower: 2 cm ground penetration, from the contacts and from the geometry
    fr = probe.measure(np.array([0, 0, SOLE_BELOW_ROOT - 0.02]), identity(skel))
    assert fr.depth[:, 0].max() == pytest.approx(0.02, abs=1e-3)
    assert fr.lowest == pytest.approx(-0.02, abs=1e-9)


def test_forearm_capsule_three_cm_into_table(skel):
    """Arm horizontal along +x at height z; a narrow table under the forearm's middle, its top
    3 cm above the capsule's lowest point (radius 0.04): depth 0.03 m; the hand sphere beside it
    is at a known distance (mj_geomDistance pass, beyond the contact margin)."""
    roles = roles_for(skel)
    root = np.array([0.0, 0.0, 1.5])
    pos, _ = fk(skel, root, identity(skel))
    elbow = pos[skel.index("lForeArm")]
    mid_x = elbow[0] + FOREARM / 2
    top = elbow[2] - BodyShape().forearm + 0.03
    table = (f'<body name="table" pos="{mid_x} 0 {top / 2}">'
             f'<geom type="box" size="0.05 0.2 {top / 2}"/></body>')
    probe = Probe(scene(table), skel, roles)
    fr = probe.measure(root, identity(skel))
    geoms = probe.avatar.geom_joint
    forearm_geom = np.nonzero(geoms == skel.index("lForeArm"))[0]
    assert fr.depth[forearm_geom, 1].max() == pytest.approx(0.03, abs=1e-3)
    assert fr.depth[:, 1].max() == pytest.approx(0.03, abs=1e-3)
    # hand capsule starts at the wrist (radius 1.8 cm); table edge at mid + 5 cm
    hand_dist = (elbow[0] + FOREARM - BodyShape().hand) - (mid_x + 0.05)
    assert fr.key_dist[1, 0] == pytest.approx(hand_dist, abs=1e-3)
    assert fr.key_dist[2, 0] > 0.5 - 1e-9  # right hand far away: capped at distmax


def test_joint_positions_match_adapter_fk(skel):
    rng = np.random.default_rng(0)
    F = 20
    rot = rotvec_to_quat(rng.normal(scale=0.6, size=(F, skel.n_joints, 3)))
    root = rng.normal(size=(F, 3)) + np.array([0, 0, 1.0])
    res = Probe(scene(), skel, roles_for(skel)).measure_motion(Motion(skel, 30.0, root, rot))
    pos, _ = fk(skel, root, rot)
    np.testing.assert_allclose(res.joint_pos, pos, atol=1e-9)


def test_no_self_collision_and_single_frame_matches_motion(skel):
    rng = np.random.default_rng(1)
    rot = rotvec_to_quat(rng.normal(scale=1.0, size=(10, skel.n_joints, 3)))
    root = np.tile([0.0, 0.0, 5.0], (10, 1))  # in the air: nothing to touch but itself
    probe = Probe(scene(), skel, roles_for(skel))
    res = probe.measure_motion(Motion(skel, 30.0, root, rot))
    assert res.depth.max() == 0.0
    d = probe.data
    d.qpos[:] = probe.avatar.qpos_of(root[3], rot[3])
    mujoco.mj_kinematics(probe.model, d)
    mujoco.mj_collision(probe.model, d)
    assert d.ncon == 0
    one = probe.measure(root[3], rot[3])
    assert one.lowest == res.lowest[3]
    np.testing.assert_array_equal(one.key_dist, res.key_dist[3])


def test_bad_scene_is_a_bench_error(skel):
    with pytest.raises(BenchError, match="no floor"):
        build_avatar_model("<mujoco><worldbody/></mujoco>", skel, roles_for(skel))
    with pytest.raises(BenchError, match="MuJoCo rejects"):
        build_avatar_model("<mujoco><worldbody><geom type='box'/>", skel, roles_for(skel))


def test_probe_measures_a_cmu_clip_repeatably(cmu_dir):
    """Throughput is `avatar-bench perf`'s job; here: shapes, and a reused probe gives the same
    numbers on a second pass (no state leaks between clips)."""
    from adapter.motion.bvh import read_bvh
    from mjcf_scenes.loader import load_pair, pair_dir

    m = read_bvh(cmu_dir / "07_01.bvh").drop_first()
    probe = Probe(load_pair(pair_dir("office")).local, m.skeleton, roles_for(m.skeleton))
    first = probe.measure_motion(m)
    res = probe.measure_motion(m)
    assert res.joint_pos.shape == (len(m), m.skeleton.n_joints, 3)
    np.testing.assert_array_equal(first.joint_pos, res.joint_pos)



def test_render_sheet_shows_user_left_and_avatar_right(tmp_path, skel, headless_gl):
    """Tiny offscreen render (skips when no headless GL): the orange user is in the left half,
    the blue avatar in the right half, and the CLI writes the same kind of sheet."""
    import imageio.v2 as imageio

    from adapter.motion.bvh import write_bvh
    from bench.cli import main
    from bench.probe.render import ViewConfig, render_frames_png
    F = 10
    root = np.tile([0.0, 0.0, SOLE_BELOW_ROOT], (F, 1))
    m = Motion(skel, 30.0, root, identity(skel, F))
    room = '<body name="box" pos="2 2 0.2"><geom type="box" size="0.2 0.2 0.2"/></body>'
    pair = SimpleNamespace(local=scene(room), remote=scene(room))
    view = ViewConfig(width=96, height=72, camera="track", azimuth=90, elevation=-10)
    idx = render_frames_png(m, m, pair, roles_for(skel), tmp_path / "s.png", [0, 9], view)
    img = imageio.imread(tmp_path / "s.png").astype(int)
    assert idx == [0, 9] and img.shape == (72, 4 * 96, 3)
    left, right = img[:, :96], img[:, 96:192]
    assert ((left[..., 0] - left[..., 2]) > 60).sum() > 100  # orange user
    assert ((right[..., 2] - right[..., 0]) > 60).sum() > 100  # blue avatar
    assert ((left[..., 2] - left[..., 0]) > 60).sum() == 0

    from bench.probe.render import render_video, sample_frames

    assert sample_frames(10, 30.0, 10.0).tolist() == [0, 3, 6, 9]
    assert render_video(m, m, pair, roles_for(skel), tmp_path / "v.mp4", fps=10.0, view=view,
                        progress=False) == 4
    with imageio.get_reader(tmp_path / "v.mp4") as r:
        assert r.count_frames() == 4 and r.get_data(0).shape == (72, 2 * 96, 3)

    (tmp_path / "pair").mkdir()
    for side in ("local", "remote"):
        (tmp_path / "pair" / f"{side}.xml").write_text(scene(room))
    long = Motion(skel, 30.0, np.tile(root[:1], (30, 1)), identity(skel, 30))  # >= 0.5 s: a clip
    write_bvh(long, tmp_path / "user.bvh")
    rc = main(["render", "--motion", str(tmp_path / "user.bvh"), "--avatar",
               str(tmp_path / "user.bvh"), "--pair", str(tmp_path / "pair"), "--width", "64",
               "--height", "48", "--out", str(tmp_path / "cli.png"), "--sheet", "2"])
    assert rc == 0 and imageio.imread(tmp_path / "cli.png").shape == (48, 2 * 2 * 64, 3)


def test_root_residual_known_answers(skel):
    from bench.probe.residual import root_residual

    probe = Probe(scene(), skel, roles_for(skel))
    F, fps = 20, 30.0
    t = np.arange(F) / fps
    root = np.tile([0.0, 0.0, 4.0], (F, 1))
    hover = root_residual(probe, Motion(skel, fps, root, identity(skel, F)))
    assert hover.summary()["root_force_median"] == pytest.approx(9.81, abs=1e-6)
    assert 40 < hover.mass < 120
    ballistic = root.copy()
    ballistic[:, 0] = 0.7 * t
    ballistic[:, 2] -= 0.5 * 9.81 * t**2
    res = root_residual(probe, Motion(skel, fps, ballistic, identity(skel, F)))
    assert res.summary()["root_force_p95"] < 1e-6  # free fall needs no external force
    stand = np.tile([0.0, 0.0, SOLE_BELOW_ROOT - 0.002], (F, 1))
    res = root_residual(probe, Motion(skel, fps, stand, identity(skel, F)))
    assert res.summary()["root_force_p95"] < 1e-6  # both feet on the floor carry the weight
    assert res.summary()["root_torque_median"] < 1e-6


def _brute_lowest(model, data, geom_ids) -> np.ndarray:
    """Lowest world z (G,) of each avatar geom from its corners / end points (no |R| formula)."""
    out = np.empty(len(geom_ids))
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    for i, g in enumerate(geom_ids):
        p, R, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        t = model.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_BOX:
            out[i] = (p + (signs * size) @ R.T)[:, 2].min()
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            ends = p + np.outer([-1.0, 1.0], size[1] * R[:, 2])
            out[i] = ends[:, 2].min() - size[0]
        else:  # sphere
            out[i] = p[2] - size[0]
    return out


def test_rotated_body_lowest_points_and_soles_match_the_geometry(skel):
    """Tilted, twisted poses sunk into the floor: the probe's lowest point and key heights equal
    the geom corners' (a transposed rotation would not), and the floor depth from MuJoCo's
    contacts equals minus the lowest point."""
    roles = roles_for(skel)
    probe = Probe(scene(), skel, roles)
    rng = np.random.default_rng(4)
    F = 12
    rot = rotvec_to_quat(rng.normal(scale=0.5, size=(F, skel.n_joints, 3)))
    rot[:, 0] = rotvec_to_quat(rng.normal(scale=0.8, size=(F, 3)))  # the whole body tilted
    root = np.tile([0.0, 0.0, 2.0], (F, 1))
    above = probe.measure_motion(Motion(skel, 30.0, root, rot)).lowest
    sink = rng.uniform(0.005, 0.1, size=F)
    root[:, 2] -= above + sink  # a translation: the lowest point ends sink below the floor
    res = probe.measure_motion(Motion(skel, 30.0, root, rot))
    np.testing.assert_allclose(res.lowest, -sink, atol=1e-9)
    m, d, gids = probe.model, probe.data, probe.avatar.geom_ids
    key = probe.avatar.geom_key
    fg = probe.avatar.foot_geoms
    for t in range(F):
        d.qpos[:] = 0
        d.qpos[probe.avatar.qpos_adr:probe.avatar.qpos_adr + 3 + 4 * skel.n_joints] = \
            probe.avatar.qpos_of(root[t], rot[t])
        mujoco.mj_kinematics(m, d)
        low = _brute_lowest(m, d, gids)
        assert res.lowest[t] == pytest.approx(low.min(), abs=1e-9)
        for k in range(5):
            assert res.key_height[t, k] == pytest.approx(low[key == k].min(), abs=1e-9)
        assert res.floor_depth[t] == pytest.approx(-low.min(), abs=1e-6)
        # sole points: heel end of the main foot box, toe end of the toe box (box frame x)
        for i, (g, sgn) in enumerate([(fg[0, 0], -1), (fg[0, 1], 1), (fg[1, 0], -1),
                                      (fg[1, 1], 1)]):
            gg = gids[g]
            R, size = d.geom_xmat[gg].reshape(3, 3), m.geom_size[gg]
            want = d.geom_xpos[gg] + R @ np.array([sgn * size[0], 0.0, -size[2]])
            np.testing.assert_allclose(res.foot_points[t, i], want, atol=1e-9)


@pytest.mark.parametrize("bad", ["rotation", "root"])
def test_probe_refuses_non_finite_poses(skel, bad):
    """NaN geom poses crash MuJoCo's collision code (segfault): the probe raises instead."""
    probe = Probe(scene(), skel, roles_for(skel))
    F = 6
    root = np.tile([0.0, 0.0, SOLE_BELOW_ROOT], (F, 1))
    rot = identity(skel, F)
    if bad == "rotation":
        rot[4, 2, 1] = np.nan
    else:
        root[4, 0] = np.inf
    with pytest.raises(BenchError, match="frame 4"):
        probe.measure_motion(Motion(skel, 30.0, root, rot))
    with pytest.raises(BenchError, match="NaN/inf"):
        probe.measure(root[4], rot[4])
    assert probe.measure_motion(Motion(skel, 30.0, root[:4], rot[:4])).n_frames == 4
