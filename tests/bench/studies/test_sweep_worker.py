"""The sweep's fast cells (per-process reuse of the clip, the local side and the user's probe)
give the rows of the one-cell-at-a-time reference path, timing columns aside."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.evaluation.evaluate import cached_user_side, evaluate
from bench.pipeline import load_clip
from bench.studies.sweep import (
    STATUS_OK,
    TIMING_COLUMNS,
    SweepSpec,
    reference_cell,
    resolve_pair,
    run_cell,
    run_sweep,
)
from bench.studies.sweep_worker import cell_pair
from mjcf_scenes.loader import pair_dir

CLIP = "02_01.bvh"  # 344 frames: a short real clip keeps the four cells quick


def _untimed(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def test_fast_cells_equal_the_reference_path(cmu_dir: Path, tmp_path: Path) -> None:
    clip = str((cmu_dir / CLIP).resolve())
    pair = resolve_pair("office")
    grid = SweepSpec(pair=pair, clips=(clip,), sizes=(-0.2, 0.2), yaws=(45.0,),
                     object="chair_1")
    fig14 = SweepSpec(pair=pair, clips=(clip,), sizes=(0.1,), object="chair_1",
                      cp_counts=(4, 6))  # the local side changes with the cp count
    cells = grid.cells() + fig14.cells()
    fast = run_sweep(cells, tmp_path / "fast", run_cell, workers=2, progress=False)
    ref = run_sweep(cells, tmp_path / "ref", reference_cell, workers=1, progress=False)
    assert len(fast) == len(ref) == 4
    assert all(r["status"] == STATUS_OK for r in ref), [r["message"] for r in ref]
    assert _untimed(fast) == _untimed(ref)
    # the cells differ from one another (a cache that served one cell's numbers to all fails)
    assert len({(r["heading_error_mean_deg"], r["jerk_mean"]) for r in fast}) == 4


def test_cell_pair_reuses_the_local_side_and_rebuilds_the_remote(cmu_dir: Path) -> None:
    from bench.studies.sweep import Cell

    base = str(pair_dir("office"))
    a = cell_pair(Cell(pair=base, clip="default", size=-0.2, object="chair_1"))
    b = cell_pair(Cell(pair=base, clip="default", size=0.2, object="chair_1"))
    c = cell_pair(Cell(pair=base, clip="default", size=0.2, object="chair_1", cp_count=4))
    assert a.local is b.local and a.name == b.name == "office"
    assert c.local is not a.local  # a cp subset is another local side
    assert len(c.local.control_points["chair_1"][0]) == 4
    assert len(a.local.control_points["chair_1"][0]) == 14

    def area(room: np.ndarray) -> float:
        x, y = room[:, 0], room[:, 1]
        return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))

    # size -0.2 and +0.2 scale the room's xy by 0.8 and 1.2: areas 0.64 and 1.44 of the local
    assert abs(area(a.remote.room) / area(a.local.room) - 0.64) < 1e-6
    assert abs(area(b.remote.room) / area(b.local.room) - 1.44) < 1e-6


def test_cached_user_side_is_keyed_by_content(cmu_dir: Path) -> None:
    from adapter.motion.roles import roles_for
    from bench.pipeline import place_clip
    from mjcf_scenes.loader import load_pair

    pair = load_pair(pair_dir("office"))
    clip = place_clip(load_clip(cmu_dir / CLIP), pair)
    user = clip.motion.slice(0, 60)
    roles = roles_for(user.skeleton)
    s1 = cached_user_side(user, pair.local, roles)
    assert cached_user_side(user, pair.local, roles) is s1  # same content: reused
    moved = user.slice(0, 60)
    moved.root_pos[:, 0] += 0.05  # other frames, same object identity pattern: measured anew
    s2 = cached_user_side(moved, pair.local, roles)
    assert s2 is not s1 and not np.array_equal(s2.probe.joint_pos, s1.probe.joint_pos)
    # evaluate with the cache gives the numbers of evaluate without it
    a = evaluate(user, user, pair, roles)
    b = evaluate(user, user, pair, roles, reuse_user=True)
    assert a.summary == b.summary
    assert b.summary["user"] is not cached_user_side(user, pair.local, roles).summary
