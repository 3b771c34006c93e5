"""bench.perf.sweep_throughput: the report's keys and arithmetic on a tiny grid (perf measures
the speed; no timing threshold here)."""

from __future__ import annotations

import math
from pathlib import Path

from bench.perf.sweep_throughput import PAPER_GRID_CELLS, sweep_throughput


def test_sweep_cells_per_min_on_a_tiny_grid(cmu_dir: Path) -> None:
    clip = str((cmu_dir / "02_01.bvh").resolve())  # 344 frames: two quick cells
    r = sweep_throughput(workers=2, sizes="0", yaws="0,30", clip=clip)
    assert r["sweep_cells"] == 2 and r["sweep_ok_cells"] == 2 and r["sweep_workers"] == 2
    v = r["sweep_cells_per_min"]
    assert isinstance(v, float) and math.isfinite(v) and v > 0
    assert math.isclose(v, 60.0 * 2 / r["sweep_wall_s"])
    assert math.isclose(r["paper_grid_minutes"], PAPER_GRID_CELLS / v)
    assert 0 < r["sweep_cell_seconds_median"] < r["sweep_wall_s"]
