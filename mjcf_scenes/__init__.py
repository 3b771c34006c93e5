"""MJCF scene pairs: rooms with furniture, signed distances, control points (see README.md)."""

from mjcf_scenes.autocp import floor_control_points, object_control_points
from mjcf_scenes.errors import SceneError
from mjcf_scenes.loader import load_pair, load_scene, pair_dir, points_in_polygon, shipped_pairs
from mjcf_scenes.scene import Geom, GeomSet, Scene, SceneObject, SpacePair

__all__ = [
    "Geom",
    "GeomSet",
    "Scene",
    "SceneError",
    "SceneObject",
    "SpacePair",
    "floor_control_points",
    "load_pair",
    "load_scene",
    "object_control_points",
    "pair_dir",
    "points_in_polygon",
    "shipped_pairs",
]
