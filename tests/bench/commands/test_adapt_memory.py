"""``adapt`` in bounded memory (issue 17): the probe keeps per-geom arrays only per chunk, the
placement checks measure bone samples in blocks, the runner keeps one copy of the pose. The
numbers are those of the unbounded paths (everything at once), checked here on short clips."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import bench.clips.placement as placement
from adapter.motion.roles import roles_for
from bench.cli import main
from bench.clips.placement import check_placement, move_on_floor
from bench.pipeline import default_clip, load_clip, load_pair_arg
from bench.probe.probe import Probe, ProbeConfig

TIMING = ("adapter_ms", "adapter_cpu_ms")


def _untimed(d):
    if isinstance(d, dict):
        return {k: _untimed(v) for k, v in d.items() if not k.startswith(TIMING)}
    return d


def _frames_csv(path: Path) -> list[dict]:
    with open(path) as f:
        return [{k: v for k, v in r.items() if not k.startswith(TIMING)}
                for r in csv.DictReader(f)]


def test_adapt_outputs_equal_the_unbounded_paths(cmu_dir: Path, tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """07_01 walks through the office's furniture: it is checked, moved and re-checked, then
    adapted and probed; metrics.json and frames.csv equal a run with the old all-at-once paths."""
    args = ["adapt", "--motion", str(cmu_dir / "07_01.bvh"), "--pair", "office", "-q"]
    monkeypatch.setattr(placement, "COLLISION_CHUNK_POINTS", 700)  # many blocks on a short clip
    assert main([*args, "--out", str(tmp_path / "bounded")]) == 0
    monkeypatch.setattr(placement, "COLLISION_CHUNK_POINTS", 10**9)  # one block: as before
    real = Probe.measure_motion
    monkeypatch.setattr(Probe, "measure_motion",
                        lambda self, motion, per_geom=True: real(self, motion, per_geom=True))
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    a = json.loads((tmp_path / "bounded" / "metrics.json").read_text())
    b = json.loads((tmp_path / "whole" / "metrics.json").read_text())
    assert a["clip_notes"]["placement"]["moved"] is True  # the checks did run
    assert _untimed(a) == _untimed(b)
    assert _frames_csv(tmp_path / "bounded" / "frames.csv") == \
        _frames_csv(tmp_path / "whole" / "frames.csv")


def test_probe_without_per_geom_arrays_gives_the_same_numbers() -> None:
    clip, pair = default_clip()  # the office interactions: sits and hands on the table
    motion = clip.motion.slice(0, 700)
    roles = roles_for(motion.skeleton)
    full = Probe(pair.local, motion.skeleton, roles).measure_motion(motion)
    small = Probe(pair.local, motion.skeleton, roles, ProbeConfig(chunk=64)).measure_motion(
        motion, per_geom=False)
    assert small.depth.shape == (700, 1, 1 + len(pair.local.object_names))
    assert small.contact_depth is None and full.contact_depth is not None
    for name in ("lowest", "key_dist", "key_height", "joint_pos", "foot_points", "floor_depth",
                 "object_depth", "furniture_depth"):
        assert np.array_equal(getattr(small, name), getattr(full, name)), name
    assert (full.key_dist < full.distmax).any()  # objects within reach: the distances count


def test_chunked_collision_check_matches_one_block(cmu_dir: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    pair = load_pair_arg("office")
    walk = load_clip(cmu_dir / "07_01.bvh").motion
    xy = walk.root_pos[:, :2]
    # the walk's path centred on the table: it passes through it
    motion = move_on_floor(walk, 0.0, 0.5 * (xy.min(axis=0) + xy.max(axis=0)),
                           np.asarray(pair.local.objects["table"].pos[:2], float))
    one = check_placement(motion, pair.local)
    assert one.collision_frames > 0 and one.collision  # a first collision to find
    for pts in (1, 97, 5000):
        monkeypatch.setattr(placement, "COLLISION_CHUNK_POINTS", pts)
        assert check_placement(motion, pair.local) == one
    P = np.random.default_rng(3).uniform([0, 0, 0], [5, 4, 2], size=(1000, 3))
    assert placement._min_distance(pair.local, P) == float(pair.local.signed_distance(P).min())


def test_room_exit_in_blocks_equals_one_call(monkeypatch: pytest.MonkeyPatch) -> None:
    import metrics as M
    from bench.evaluation import evaluate as ev

    room = np.asarray(load_pair_arg("office").local.room, float)
    lo, hi = room.min(axis=0) - 0.5, room.max(axis=0) + 0.5  # some frames leave the room
    xy = np.random.default_rng(5).uniform(lo, hi, size=(501, 7, 2))
    one = M.room_exit(xy, room)
    assert 0 < one["frames"] < 501 and one["max_m"] > 0.01
    for pts in (1, 50, 700):
        monkeypatch.setattr(ev, "ROOM_EXIT_CHUNK_POINTS", pts)
        assert ev._room_exit(xy, room) == one
