"""Sweep throughput: cells per minute of a user-study sweep, as ``avatar-bench sweep`` runs it.

The default grid is issue 17's: ``--pair office --size=-0.3:0.3:0.2 --yaw=-90:90:60 --object
chair_1 --method tps`` on the default clip, 16 cells, ``--workers 2``. The sweep runs into a
fresh temporary folder (nothing resumed), so the figure includes what a user waits for: the
worker pool's start, the per-worker loading of the clip and kernels, every cell and the results
table. The paper-scale grid (13 sizes x 13 yaws x 4 clips, 676 cells) takes
676 / ``sweep_cells_per_min`` minutes at this rate.
"""

from __future__ import annotations

import tempfile
import time
from typing import Any

import numpy as np

from bench.studies.sweep import STATUS_OK, SweepSpec, parse_range, resolve_pair, run_sweep
from bench.studies.sweep_folder import clip_digest

DEFAULT_GRID = {"pair": "office", "sizes": "-0.3:0.3:0.2", "yaws": "-90:90:60",
                "object": "chair_1", "method": "tps", "clip": "default"}
PAPER_GRID_CELLS = 676  # 13 sizes x 13 yaws x 4 clips (Sec. 9.5)


def sweep_throughput(workers: int = 2, pair: str = DEFAULT_GRID["pair"],
                     sizes: str = DEFAULT_GRID["sizes"], yaws: str = DEFAULT_GRID["yaws"],
                     object: str | None = DEFAULT_GRID["object"],
                     method: str = DEFAULT_GRID["method"], clip: str = DEFAULT_GRID["clip"],
                     progress: bool = False) -> dict[str, float]:
    """Run one sweep of the grid with ``workers`` processes; its wall time and cells/min.

    ``sizes`` / ``yaws`` are ``sweep``'s range syntax; ``clip`` "default" or a motion file.
    Keys: ``sweep_cells``, ``sweep_ok_cells``, ``sweep_workers``, ``sweep_wall_s``,
    ``sweep_cells_per_min``, ``sweep_cell_seconds_median`` (one cell's compute, s) and
    ``paper_grid_minutes`` (676 cells at this rate).
    """
    spec = SweepSpec(pair=resolve_pair(pair), clips=(clip,), sizes=parse_range(sizes),
                     yaws=parse_range(yaws), object=object, methods=(method,),
                     clip_hashes=(clip_digest(clip),))
    cells = spec.cells()
    with tempfile.TemporaryDirectory(prefix="avatar-perf-sweep-") as out:
        t0 = time.perf_counter()
        rows = run_sweep(cells, out, workers=workers, progress=progress)
        wall = time.perf_counter() - t0
    per_min = 60.0 * len(cells) / wall
    out_d: dict[str, Any] = {
        "sweep_cells": float(len(cells)),
        "sweep_ok_cells": float(sum(r.get("status") == STATUS_OK for r in rows)),
        "sweep_workers": float(workers),
        "sweep_wall_s": wall,
        "sweep_cells_per_min": per_min,
        "sweep_cell_seconds_median": float(np.median([r["cell_seconds"] for r in rows])),
        "paper_grid_minutes": PAPER_GRID_CELLS / per_min,
    }
    return out_d
