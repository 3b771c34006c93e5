"""Fitted local scenes: furniture under real (and generated) contacts, no penetration,
obstacles at their clearance, a loadable pair."""

from __future__ import annotations

import numpy as np
import pytest

from adapter.motion.skeleton import end_site_positions, fk
from bench.clips.signals import glitches
from bench.motion_gen.labels import KEY_JOINTS, read_labels
from bench.spaces.fit_scene import FitConfig, fit_clip, fit_scene, write_pair
from mjcf_scenes.loader import load_pair


def _points(motion):
    pos, rot = fk(motion.skeleton, motion.root_pos, motion.rotations)
    ends = end_site_positions(motion.skeleton, rot, pos)
    return pos, np.concatenate([pos] + [e[:, None] for e in ends.values()], axis=1)


def _check_fitted(res, pair_dir, clearance=0.35):
    """Judged by the MuJoCo probe (body volume, bench.probe.avatar_model radii): the user is nowhere
    more than 1 cm inside the fitted furniture, except the pelvis and thighs sinking into their
    own seat while on it (75_17's pelvis tilts 4 cm lower landing and rising than seated, in the
    same place: no rigid seat is both touched at rest and never entered), at most the seat's
    2.5 cm half thickness; each contact's key body is within 2 cm of its surface (the
    evaluation's contact) on >= 90 % of its frames, median < 1.5 cm; joint centres and End Sites
    clear it too."""
    from adapter.motion.roles import roles_for
    from bench.probe.cache import probe_for

    pair = load_pair(pair_dir)
    scene = pair.local
    assert set(scene.objects) == {o.name for o in res.objects}
    pos, pts = _points(res.motion)
    ok = res.checked
    for name, obj in scene.objects.items():
        d = obj.signed_distance(pts[ok].reshape(-1, 3))
        assert d.min() > -0.01, (name, d.min())
    roles = roles_for(res.motion.skeleton)
    probe = probe_for(scene, res.motion.skeleton, roles)
    pr = probe.measure_motion(res.motion)
    depth = pr.depth[:, :, 1:].copy()  # (F, G, objects)
    seated = (probe.avatar.geom_key == 0) | np.isin(probe.avatar.geom_joint, list(roles.hip))
    for c in res.contacts:
        if c.kind == "seat":
            col = pr.object_names.index(c.obj)
            sink = depth[c.start:c.end + 1, seated, col]
            assert sink.max() <= 0.025 + 1e-6, sink.max()
            depth[c.start:c.end + 1, seated, col] = 0.0
    assert depth[ok].max() <= 0.01, depth[ok].max()
    for c in res.contacts:
        k = KEY_JOINTS.index(c.joint)
        d = pr.key_dist[c.start:c.end + 1, k, pr.object_names.index(c.obj)]
        assert np.mean(d < 0.02) >= 0.9 and np.median(d) < 0.015, (c.kind, c.joint, d)
        if c.kind != "seat":
            assert d.min() > -0.01, (c.kind, c.joint, d.min())
    obstacles = [n for n in scene.objects if n.startswith("obstacle")]
    root = pos[:, roles.root].copy()
    root[:, 2] = 0.5
    for n in obstacles:
        d = scene.objects[n].signed_distance(root)
        assert abs(d.min() - clearance) < 0.005, (n, d.min())
        assert scene.objects[n].signed_distance(pts[ok].reshape(-1, 3)).min() > 0.02
    # remote: same objects and control points, room 10 % larger
    ext_l = np.ptp(scene.room, axis=0)
    ext_r = np.ptp(pair.remote.room, axis=0)
    assert np.allclose(ext_r, 1.1 * ext_l, atol=1e-3)
    for n in scene.objects:
        S, T = pair.control_point_pairs(n)
        assert len(S) >= 6 and S.shape == T.shape
    return pair, obstacles


@pytest.mark.parametrize("clip,expect", [("08_01", "walk"), ("09_01", "walk"),
                                         ("03_02", "step"), ("13_10", "reach"),
                                         ("75_17", "sit")])
def test_fitted_scene_real_clip(cmu_dir, tmp_path, clip, expect):
    res = fit_clip(cmu_dir / f"{clip}.bvh", tmp_path / clip / "local.xml")
    pair, obstacles = _check_fitted(res, tmp_path / clip)
    boxes = [o for o in res.objects if o.kind == "box"]
    if expect == "walk":
        assert len(obstacles) == 2 and not boxes  # no false raised surface on a flat walk
    if expect == "step":  # 03_02 steps onto surfaces ~0.15-0.3 m high (README)
        assert boxes and all(0.12 < b.top_z < 0.32 for b in boxes)
        assert any(c.kind == "foot" for c in res.contacts)
    if expect == "sit":  # 75_17 sits on a medium-height seat in place (pelvis ~0.37 m)
        chairs = [o for o in res.objects if o.kind == "chair"]
        assert len(chairs) == 1 and 0.2 < pair.local.objects[chairs[0].name].seat_z < 0.4
        assert any(c.kind == "seat" and c.obj == chairs[0].name for c in res.contacts)
    if expect == "reach":  # 13_10 reaches overhead: no table at hand height
        assert not any(o.kind == "table" for o in res.objects)
    # the grounded clip and its labels were written beside the scene
    from adapter.motion.bvh import read_bvh

    user = read_bvh(tmp_path / clip / "user.bvh")
    assert np.abs(user.positions() - res.motion.positions()).max() < 1e-3
    labels = read_labels(tmp_path / clip / "user.labels.csv")
    assert len(labels) == len(res.motion)
    # floor: the lowest stance is on the floor (foot points ~2 cm above z = 0)
    assert abs(res.floor_shift) < 0.08


@pytest.mark.parametrize("clip", ["03_01", "08_04", "75_18"])
def test_fitted_scene_volume_clear_more_clips(cmu_dir, tmp_path, clip):
    """Step-ups onto low platforms (the probe's foot boxes land below the stance level for a
    few frames: top cells lowered) and a second sit: <= 1 cm by the probe, contacts kept."""
    res = fit_clip(cmu_dir / f"{clip}.bvh", tmp_path / clip / "local.xml")
    assert any(o.kind in ("box", "chair") for o in res.objects), res.notes
    _check_fitted(res, tmp_path / clip)


def test_fit_generated_clip_recovers_the_chair(tmp_path):
    """A generated sit, foot on a seat and lean on the table: the fit finds the seat height, a
    raised foot and the table top."""
    from bench.motion_gen.generator import generate, parse_script
    from mjcf_scenes.loader import pair_dir

    office = load_pair(pair_dir("office"))
    script = parse_script({"start": {"pos": [0.45, 1.9], "heading_deg": 0}, "action": [
        {"type": "sit", "object": "chair_1", "hold": 1.5}, {"type": "stand"},
        {"type": "foot_on_seat", "object": "chair_2", "hold": 1.5},
        {"type": "lean", "object": "table", "hold": 1.5}]})
    m, _ = generate(office.local, script)
    res = fit_scene(m)
    assert abs(res.floor_shift) < 0.005  # generated clips are grounded already
    chairs = [o for o in res.objects if o.kind == "chair"]
    assert len(chairs) == 1
    assert chairs[0].geoms[0].pos[2] + chairs[0].geoms[0].half[2] == pytest.approx(0.45, abs=0.02)
    assert np.linalg.norm(chairs[0].center - office.local.objects["chair_1"].seat_center[:2]) < 0.15
    boxes = [o for o in res.objects if o.kind == "box"]
    assert len(boxes) == 1 and boxes[0].top_z == pytest.approx(0.45, abs=0.02)
    tables = [o for o in res.objects if o.kind == "table"]
    assert len(tables) == 1 and tables[0].top_z == pytest.approx(0.74, abs=0.02)
    assert {c.joint for c in res.contacts if c.kind == "hand"} == {"lhand", "rhand"}
    assert res.checked.all()  # a generated clip has no jumps
    write_pair(res, tmp_path / "gen" / "local.xml")
    _check_fitted(res, tmp_path / "gen")


def test_glitch_frames_detected():
    from bench.motion_gen.generator import default_clip

    m, _, _ = default_clip()
    lead, mask = glitches(m)
    assert lead == 0 and not mask.any()  # a smooth clip has none
    bad = m.slice(0, 200)
    bad.root_pos = bad.root_pos.copy()
    for k in range(3):  # a blend-in: the first three frames jump 0.3 m each
        bad.root_pos[k, 0] += 0.3 * (3 - k)
    bad.root_pos[100, 2] += 0.2  # one frame off by 0.2 m: jumps 99->100 and 100->101
    lead, mask = glitches(bad)
    assert lead == 3 and len(mask) == 197
    assert mask[97 - 3:103 - 3].all() and mask.sum() == 6


def test_cli_fit_scene_clearance(cmu_dir, tmp_path):
    from bench.cli import main

    out = tmp_path / "p" / "local.xml"
    assert main(["fit-scene", "--motion", str(cmu_dir / "08_01.bvh"), "--out", str(out),
                 "--clearance", "0.5"]) == 0
    res = fit_clip(cmu_dir / "08_01.bvh", tmp_path / "q" / "local.xml", FitConfig(clearance=0.5))
    _check_fitted(res, tmp_path / "p", clearance=0.5)
    assert main(["fit-scene", "--motion", str(cmu_dir / "08_01.bvh"), "--out",
                 str(tmp_path / "x.txt")]) == 2
