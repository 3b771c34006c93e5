"""The default script in rooms the generator has never seen (issue 15): random valid rooms
(mjcf_scenes.random_rooms: 4-7 m, 1-4 pieces among chair, stool, sofa, bench, table, desk,
counter, cabinet, >= 0.9 m free between pieces) and the shipped pairs. Each clip must be clean
by the bench's own judges: the MuJoCo probe (furniture penetration <= 1 cm, no locomotion
collision frame), the clip inspector (no joint-range anomaly, no flip), and the labels (a
contact at every seat and every top).

The count of random rooms is ``AVATAR_ADAPT_ROOMS`` (default 50, the issue's minimum; the
seeds are 0..N-1, so a failing room is reproduced with ``random_room(default_rng(seed))``).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import metrics as M
from adapter.motion.roles import roles_for
from bench.clips.sanity import inspect_motion
from bench.errors import BenchError
from bench.motion_gen.generator import generate
from bench.probe.cache import probe_for
from mjcf_scenes.loader import load_scene, pair_dir
from mjcf_scenes.random_rooms import random_room

N_ROOMS = int(os.environ.get("AVATAR_ADAPT_ROOMS", "50"))
PEN_MAX_M = 0.01


def clip_faults(scene, motion, labels) -> list[str]:
    """What is wrong with a generated clip in ``scene`` (empty when it is clean)."""
    faults = []
    res = probe_for(scene, motion.skeleton, roles_for(motion.skeleton)).measure_motion(motion)
    depth = res.furniture_depth
    if depth.max(initial=0.0) > PEN_MAX_M:
        f = int(depth.argmax())
        faults.append(f"furniture penetration {depth[f]:.3f} m at frame {f} "
                      f"({labels.actions[f]})")
    contact = np.array([any(row) for row in labels.contacts])
    loco = M.locomotion_collision_frames(depth, np.zeros(len(depth)), contact)
    if loco:
        faults.append(f"{loco} locomotion-collision frames")
    bad = [str(a) for a in inspect_motion(motion).anomalies if a.kind in ("joint_range", "flip")]
    faults += bad
    for name, obj in scene.objects.items():
        if obj.seat_center is not None and not labels.in_contact("root", name).any():
            faults.append(f"no seated contact labelled on {name!r}")
        if obj.is_table and not (labels.in_contact("rhand", name).any()
                                 or labels.in_contact("lhand", name).any()):
            faults.append(f"no hand contact labelled on {name!r}")
    return faults


@pytest.mark.parametrize("seed", range(N_ROOMS))
def test_default_script_is_clean_in_a_random_room(tmp_path, seed):
    room = random_room(np.random.default_rng(seed), name=f"room_{seed}")
    path = tmp_path / f"room_{seed}.xml"
    path.write_text(room.xml)
    scene = load_scene(path)
    motion, labels = generate(scene, None, seed=seed)  # must not raise
    assert motion.duration > 5.0
    assert clip_faults(scene, motion, labels) == [], (seed, room.pieces)


@pytest.mark.parametrize("name", ["office", "lounge", "corridor"])
def test_default_script_is_clean_in_the_shipped_pairs(name):
    scene = load_scene(pair_dir(name) / "local.xml")
    motion, labels = generate(scene, None)
    assert clip_faults(scene, motion, labels) == []
    if name == "corridor":  # end to end through the 8 m corridor, between the cabinets
        x = motion.root_pos[:, 0]
        assert motion.duration >= 5.0 and np.ptp(x) > 6.5
        at_gap = np.abs(x - 4.0) < 0.05
        assert at_gap.any() and np.abs(motion.root_pos[at_gap, 1]).max() < 0.3


def _wall_chair_room(tmp_path):
    """A chair whose front is 0.15 m from a wall (nowhere to stand before sitting) and a table."""
    from mjcf_scenes.make_pairs import Placed, chair, scene_xml, table

    xml = scene_xml("wall_chair", [(0, 0), (5, 0), (5, 4), (0, 4)],
                    [Placed("chair_1", chair(), 4.63, 2.0, 0.0), Placed("table", table(), 2.0, 2.0)],
                    floor_cps=[])
    p = tmp_path / "wall_chair.xml"
    p.write_text(xml)
    return p


def test_unreachable_action_is_one_line_and_can_be_skipped(tmp_path, capsys):
    from bench.cli import main

    p = _wall_chair_room(tmp_path)
    scene = load_scene(p)
    script = [{"type": "sit", "object": "chair_1"}, {"type": "stand"},
              {"type": "touch", "object": "table"}]
    with pytest.raises(BenchError) as e:
        generate(scene, script)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("script action 0 (sit 'chair_1')"), msg
    skipped: list[str] = []
    m, labels = generate(scene, script, skip_unreachable=True, skipped=skipped)
    assert skipped[0] == msg and skipped[1].startswith("script action 1 (stand)")
    assert labels.in_contact("rhand", "table").any() and not labels.in_contact("root").any()
    out = tmp_path / "clip.bvh"
    assert main(["generate", "--scene", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "chair_1" in err[0], err
    assert main(["generate", "--scene", str(p), "--out", str(out), "--skip-unreachable"]) == 0
    err = capsys.readouterr().err
    assert "skipped: script action" in err and "chair_1" in err and out.is_file()


def test_entrance_comes_from_the_room_and_its_furniture(tmp_path):
    """The start pose is free floor inside a wall, facing in, and moves when furniture blocks
    the preferred wall."""
    from bench.motion_gen.script import entrance
    from mjcf_scenes.make_pairs import Placed, cabinet, scene_xml

    room = [(0, 0), (6, 0), (6, 4), (0, 4)]
    free = load_scene(_write(tmp_path, "a", scene_xml("a", room, [], floor_cps=room[:3])))
    p, h = entrance(free)
    assert p[0] == pytest.approx(5.55) and np.cos(h) == pytest.approx(-1.0)  # a short wall
    blocked = load_scene(_write(tmp_path, "b", scene_xml(
        "b", room, [Placed("cabinet_1", cabinet(0.6, 3.4, 1.5), 5.4, 2.0)], floor_cps=[])))
    p, h = entrance(blocked)
    d = blocked.objects["cabinet_1"].signed_distance(np.array([[p[0], p[1], 0.5]]))[0]
    assert d > 0.6 and p[0] == pytest.approx(0.45) and np.cos(h) == pytest.approx(1.0)


def _write(tmp_path, name, xml):
    p = tmp_path / f"{name}.xml"
    p.write_text(xml)
    return p
