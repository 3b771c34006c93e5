"""MJCF scene pairs: rooms with furniture, signed distances, control points (see README.md).

The names below load on first use (PEP 562), so ``import mjcf_scenes.geometry`` (the polygon
toolkit the adapter and the metrics share) never pulls in MuJoCo or trimesh.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOMES = {
    "floor_control_points": "autocp", "object_control_points": "autocp",
    "SceneError": "errors",
    "load_pair": "loader", "load_scene": "loader", "pair_dir": "loader", "shipped_pairs": "loader",
    "points_in_polygon": "geometry", "polygon_signed_distance": "geometry",
    "Geom": "scene", "GeomSet": "scene", "Scene": "scene", "SceneObject": "scene",
    "SpacePair": "scene",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'mjcf_scenes' has no attribute {name!r}")
    return getattr(importlib.import_module(f"mjcf_scenes.{home}"), name)
