"""Per-frame cost against the number of objects: a pair's own furniture plus far clutter.

``with_far_boxes(pair, n, keep)`` keeps the furniture ``keep`` of a pair and adds ``n`` small
boxes on a grid beside the room (the same in both rooms, each with its 8 corners and top centre
as control points, so its F_O is the identity): objects that exist but that the user never
comes near, as in a large venue. ``objects_ratio`` adapts the same clip with 2 and with 500
objects and reports the ratio of the median per-frame times.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from adapter.motion.skeleton import Motion
from bench.perf.adapter_latency import run_perf
from mjcf_scenes.scene import Geom, Scene, SceneObject, SpacePair

BOX_HALF_M = 0.15  # half size of a clutter box
GRID_STEP_M = 0.6  # spacing of the clutter grid
GAP_M = 3.0  # from the room's bounds to the first row of clutter


def _clutter(scene: Scene, n: int, keep: tuple[str, ...]) -> Scene:
    """``scene`` with only the objects ``keep`` and ``n`` boxes beside its room (+x side)."""
    objects = {k: scene.objects[k] for k in keep}
    cps = {k: v for k, v in scene.control_points.items() if k in keep or k == "floor"}
    x0 = float(scene.room[:, 0].max()) + GAP_M
    y0 = float(scene.room[:, 1].min())
    per_row = max(1, int(np.ceil(np.sqrt(n))))
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    for i in range(n):
        name = f"clutter_{i:03d}"
        c = np.array([x0 + GRID_STEP_M * (i // per_row), y0 + GRID_STEP_M * (i % per_row),
                      scene.floor_z + BOX_HALF_M])
        half = np.full(3, BOX_HALF_M)
        objects[name] = SceneObject(name, c, np.eye(3), (Geom("box", c, np.eye(3), half,
                                                              name=name),), kind="box",
                                    floor_z=scene.floor_z)
        pts = np.vstack([c + signs * half, c + [0.0, 0.0, BOX_HALF_M]])
        cps[name] = (tuple(f"cp.{name}.{k}" for k in range(9)), pts)
    cp_source = {k: v for k, v in scene.cp_source.items() if k in cps}
    return dataclasses.replace(scene, objects=objects, control_points=cps, cp_source=cp_source)


def with_far_boxes(pair: SpacePair, n: int, keep: tuple[str, ...]) -> SpacePair:
    """The pair with its objects ``keep`` and ``n`` far clutter boxes in both rooms."""
    return dataclasses.replace(pair, name=f"{pair.name}+{n}", local=_clutter(pair.local, n, keep),
                               remote=_clutter(pair.remote, n, keep))


def objects_ratio(motion: Motion, pair: SpacePair, keep: tuple[str, ...], many: int = 500
                  ) -> dict[str, Any]:
    """Median per-frame adapter time (ms) with the ``keep`` objects and with ``many`` objects
    (``keep`` plus far clutter), and their ratio ``objects_<many>_ratio``."""
    few = run_perf(motion, with_far_boxes(pair, 0, keep), verbose=False)
    lots = run_perf(motion, with_far_boxes(pair, many - len(keep), keep), verbose=False)
    return {f"objects_{len(keep)}_ms_median": few["adapter_ms_median"],
            f"objects_{many}_ms_median": lots["adapter_ms_median"],
            f"objects_{many}_ratio": lots["adapter_ms_median"] / few["adapter_ms_median"],
            f"objects_{len(keep)}_targets_ms_median": few["stage_ms_median"]["targets"],
            f"objects_{many}_targets_ms_median": lots["stage_ms_median"]["targets"]}
