"""Automatic control points for objects and floors without hand-placed ``cp.*`` sites.

Objects: for every geom (by index in the body), the 8 corners of its bounding box in the geom's
own frame, the centre of that box's top face, and for the seat geom and the top geom the 4
mid-points of the top face's edges. Every point is built in the object's own frame, so a rigidly
moved object gets T = R S + t exactly, and a reshaped one (lower table, taller stool) gets points
that still correspond (same construction on the same geom index). Names are
``auto.NAME.g<i>.<part>``; a point that coincides with an earlier one (< 0.1 mm) is dropped.

Floor (paper Sec. 9.4): the room polygon corners (``auto.floor.room.<k>``) plus the 4 corners of
each object's footprint rectangle in its own frame (``auto.floor.NAME.<k>``), at floor height.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from mjcf_scenes.scene import ControlPoints, SceneObject

DUPLICATE_TOL = 1e-4  # m: two control points closer than this are one point


def dedupe(names: Iterable[str], points: np.ndarray,
           tol: float = DUPLICATE_TOL) -> ControlPoints:
    """Drop points closer than ``tol`` to an earlier point; returns (names, points (K, 3))."""
    names = tuple(names)
    keep: list[int] = []
    for i, p in enumerate(points):
        if not keep or np.min(np.linalg.norm(points[keep] - p, axis=1)) >= tol:
            keep.append(i)
    return tuple(names[i] for i in keep), points[keep].copy()


def _top_edge_midpoints(corners: np.ndarray) -> np.ndarray:
    """Mid-points (4, 3) of the top face edges of a box given its 8 corners (x fastest order)."""
    top = corners[4:][[0, 1, 3, 2]]  # CCW order of the z = hi face
    return (top + np.roll(top, -1, axis=0)) / 2


def object_control_points(obj: SceneObject) -> ControlPoints:
    """Automatic control points of one object (world coordinates), see the module docstring."""
    names: list[str] = []
    pts: list[np.ndarray] = []
    special = {i for i in (obj.seat_geom, obj.top_geom) if i is not None}
    for i, g in enumerate(obj.geoms):
        c = g.box_corners_local()
        local = [c, c[4:].mean(axis=0, keepdims=True)]
        labels = [f"c{k}" for k in range(8)] + ["top"]
        if i in special:
            local.append(_top_edge_midpoints(c))
            labels += [f"e{k}" for k in range(4)]
        world = g.pos + np.concatenate(local) @ g.rot.T
        names += [f"auto.{obj.name}.g{i}.{lab}" for lab in labels]
        pts.append(world)
    return dedupe(names, np.concatenate(pts))


def floor_control_points(room: np.ndarray, objects: Iterable[SceneObject],
                         floor_z: float) -> ControlPoints:
    """Automatic floor control points: room corners plus each object's footprint corners."""
    names = [f"auto.floor.room.{k}" for k in range(len(room))]
    xy = [np.asarray(room, dtype=float)]
    for obj in objects:
        names += [f"auto.floor.{obj.name}.{k}" for k in range(4)]
        xy.append(obj.footprint_box())
    xy_all = np.concatenate(xy)
    pts = np.concatenate([xy_all, np.full((len(xy_all), 1), floor_z)], axis=1)
    return dedupe(names, pts)
