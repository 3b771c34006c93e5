"""Remote-space variants of a local MJCF scene along the paper's user-study axes (Sec. 9.5).

A variant is the local scene with one or more differences applied:

- room size ``size`` (fraction, -0.5 .. +0.8): the room polygon, floor extent and object
  positions are scaled by ``1 + size`` about the room's area centroid in xy; objects keep
  their own size.
- object orientation ``yaw_deg`` (-90 .. +90): each chosen object (``object``, or all) turns about
  the vertical axis through its own footprint centre.
- object displacement ``shift`` (dx, dy) in metres, applied to the chosen object(s).
- object height ``height`` (fraction, e.g. -0.1 = 10 % lower; ``height_m`` adds metres to the
  object's top instead): world z of the object's geometry and control points is scaled about the
  floor, so a table top or chair seat moves and its control points follow by the same construction.
- non-rectangular room ``cut_corner=(k, length)``: room vertex ``k`` is replaced by two points
  ``length`` metres along its two edges.
- number of control points ``cp_count`` (paper Fig. 14): only ``cp_count`` of ``object``'s
  ``cp.OBJECT.K`` sites are kept, on BOTH sides (``write_pair`` applies the same subset to the
  local scene): a farthest-point sample of the local points (``cp_subset``), so the kept names are
  the same in both rooms. Fewer than 4 kept, or coplanar kept points, is a ``VariantError``.
- raised seat ``seat_raise_m`` (metres, a NON-affine change, so that the number of control points
  matters, Fig. 14): the chosen object's seat (top of its largest horizontal box) goes up by this;
  below the seat z is stretched about the floor (longer legs), above it shifted (the backrest
  keeps its size). Objects with child bodies or mesh geoms are unsupported.

Control points follow the objects: sites inside an object's body move with it; world-level
``cp.NAME.K`` sites move rigidly with object NAME; ``cp.floor.K`` sites on an object footprint
(within ``FLOOR_CP_ATTACH_M``) move with that object, the others (room corners) scale with the room;
a floor point on a cut corner moves to the middle of the cut edge. Objects and floors without cp
sites get automatic control points from mjcf_scenes.autocp, which uses the same construction on
both sides. A variant that leaves an object outside the room or makes two objects overlap raises
``VariantError`` with a one-line reason.

Modules: ``spec`` the axes, ``layout`` reads a compiled scene, ``edits`` and
``control_points`` change it, ``variant`` builds and writes the pair.
"""

from bench.spaces.variants.control_points import cp_subset, farthest_point_order
from bench.spaces.variants.layout import SceneLayout, check_variant, layout
from bench.spaces.variants.spec import VariantError, VariantSpec
from bench.spaces.variants.variant import local_xml, make_variant, variant_xml, write_pair

__all__ = [
    "SceneLayout",
    "VariantError",
    "VariantSpec",
    "check_variant",
    "cp_subset",
    "farthest_point_order",
    "layout",
    "local_xml",
    "make_variant",
    "variant_xml",
    "write_pair",
]
