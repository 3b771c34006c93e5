"""Test rooms built from boxes: a local scene and a known transform of it as the remote one.

Control points sit at the box corners, the top centres and the room corners, so each F_O of a
moved / turned / height-scaled box is an exact similarity and the expected avatar is known in
closed form. Shared by the adapter tests (imported as ``tests.adapter.rooms``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mjcf_scenes.scene import Geom, Scene, SceneObject, SpacePair

ROOM = np.array([[-3.0, -3.0], [4.0, -3.0], [4.0, 3.0], [-3.0, 3.0]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def box_corners(center, half, yaw) -> np.ndarray:
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return np.asarray(center) + (signs * half) @ rz(yaw).T


def scene(name: str, room: np.ndarray, boxes: dict[str, tuple]) -> Scene:
    """Scene of one box per object; cps: 8 box corners + top centre; floor: room + footprints."""
    objects, cps = {}, {}
    floor_names, floor_pts = [], []
    for i, (x, y) in enumerate(room):
        floor_names.append(f"cp.floor.room{i}")
        floor_pts.append([x, y, 0.0])
    for n, (center, half, yaw) in boxes.items():
        center, half = np.asarray(center, float), np.asarray(half, float)
        g = Geom("box", center, rz(yaw), half, name=n)
        objects[n] = SceneObject(n, center, rz(yaw), (g,), kind="box")
        c = box_corners(center, half, yaw)
        top = center + [0, 0, half[2]]
        cps[n] = (tuple(f"cp.{n}.{k}" for k in range(9)), np.vstack([c, top]))
        for k in range(0, 8, 2):  # the 4 bottom corners (z = -1 in the sign table)
            floor_names.append(f"cp.floor.{n}{k}")
            floor_pts.append([c[k, 0], c[k, 1], 0.0])
    cps["floor"] = (tuple(floor_names), np.array(floor_pts))
    return Scene(Path(name), name, room, 0.0, objects, cps, "")


def make_pair(boxes: dict[str, tuple], room_scale: float = 1.0, room_yaw: float = 0.0,
              room_shift=(0.0, 0.0), obj_tf: dict | None = None, floor_follows: bool = True
              ) -> SpacePair:
    """Local scene from ``boxes`` {name: (center, half, yaw)} and a transformed remote one.

    ``obj_tf[name] = (dyaw, (dx, dy), zscale)`` turns an object about its centre, shifts it and
    scales its height about the floor; then the whole room is scaled by ``room_scale`` about the
    origin (objects keep their size), rotated by ``room_yaw`` and shifted by ``room_shift``.
    ``floor_follows=False`` leaves the remote floor control points of the footprints where the
    local ones are (F_P = identity in an unchanged room), to isolate F_O in ablations.
    """
    obj_tf = obj_tf or {}
    R2, t2 = rz(room_yaw)[:2, :2], np.asarray(room_shift, float)
    remote_boxes = {}
    for n, (center, half, yaw) in boxes.items():
        dyaw, (dx, dy), zs = obj_tf.get(n, (0.0, (0.0, 0.0), 1.0))
        c = np.array(center, float) + [dx, dy, 0.0]
        c[2] *= zs
        h = np.array(half, float) * [1, 1, zs]
        c[:2] = room_scale * (R2 @ c[:2]) + t2
        remote_boxes[n] = (c, h, yaw + dyaw + room_yaw)
    room_r = room_scale * ROOM @ R2.T + t2 if room_scale else ROOM
    local = scene("local", ROOM, boxes)
    remote = scene("remote", room_r, remote_boxes)
    if not floor_follows:
        remote.control_points["floor"] = local.control_points["floor"]
    return SpacePair("test", Path("test"), local, remote)
