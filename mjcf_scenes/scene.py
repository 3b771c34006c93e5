"""Scene data model: geoms with exact signed distances, furniture objects, rooms, space pairs.

Glossary: ``P`` query points (M, 3) world; ``p`` position (3,); ``R`` rotation (3, 3) whose columns
are the local axes in world (world = p + R @ local); ``q`` a point in a geom's own frame.
Sizes follow MuJoCo: box half-extents (3,); sphere radius; capsule (radius, half-length of the
segment along local z); cylinder (radius, half-height along z). Signed distance is negative inside.

The per-frame path of the adapter calls ``SceneObject.signed_distance`` for a handful of points,
so geoms of one kind are stacked into arrays at construction (``GeomSet``) and a query is a few
vectorised numpy operations, with no MuJoCo call and no allocation beyond the result arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import numpy.typing as npt
import trimesh
from scipy.spatial import ConvexHull

from mjcf_scenes.errors import SceneError
from mjcf_scenes.seats import free_seat_area, seat_geom_index

GEOM_KINDS = ("box", "sphere", "capsule", "cylinder", "mesh")
SEAT_KINDS = ("chair", "armchair", "stool", "sofa", "bench")
TABLE_KINDS = ("table", "desk", "counter")  # objects with a top to touch
OBJECT_KINDS = (*SEAT_KINDS, *TABLE_KINDS, "box", "cabinet", "obstacle")

_CIRCLE = np.stack(
    [np.cos(np.linspace(0, 2 * np.pi, 32, endpoint=False)),
     np.sin(np.linspace(0, 2 * np.pi, 32, endpoint=False))], axis=1)


def _as_points(P: npt.ArrayLike) -> np.ndarray:
    P = np.asarray(P, dtype=float)
    return P.reshape(1, 3) if P.ndim == 1 else P


@dataclass(frozen=True, eq=False)
class Geom:
    """One collision geom in world coordinates (MuJoCo size conventions, see module docstring)."""

    kind: str
    pos: np.ndarray
    rot: np.ndarray
    size: np.ndarray
    vertices: np.ndarray | None = None  # (V, 3) world, meshes only
    faces: np.ndarray | None = None  # (F, 3) int, meshes only
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in GEOM_KINDS:
            raise SceneError(f"geom '{self.name}': unsupported kind '{self.kind}', "
                             f"expected one of {', '.join(GEOM_KINDS)}")
        if self.kind == "mesh" and (self.vertices is None or self.faces is None):
            raise SceneError(f"geom '{self.name}': a mesh geom needs vertices and faces")

    @cached_property
    def _trimesh(self) -> trimesh.Trimesh:
        return trimesh.Trimesh(self.vertices, self.faces, process=True)

    @cached_property
    def local_vertices(self) -> np.ndarray:
        """Mesh vertices in the geom frame (R^T (v - p)); empty for primitives."""
        if self.vertices is None:
            return np.zeros((0, 3))
        return (self.vertices - self.pos) @ self.rot

    @cached_property
    def local_box(self) -> np.ndarray:
        """(2, 3) min/max corners of the geom's bounding box in its own frame."""
        s = self.size
        if self.kind == "box":
            h = s.copy()
        elif self.kind == "sphere":
            h = np.full(3, s[0])
        elif self.kind == "capsule":
            h = np.array([s[0], s[0], s[1] + s[0]])
        elif self.kind == "cylinder":
            h = np.array([s[0], s[0], s[1]])
        else:
            v = self.local_vertices
            return np.stack([v.min(axis=0), v.max(axis=0)])
        return np.stack([-h, h])

    def box_corners_local(self) -> np.ndarray:
        """(8, 3) corners of the geom-frame bounding box, geom frame, fixed order (x fastest)."""
        lo, hi = self.local_box
        g = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=float)
        return lo + g * (hi - lo)

    def outline_points(self) -> np.ndarray:
        """World points whose convex hull is the geom (exact for box/mesh, 32-gon for round)."""
        s = self.size
        if self.kind == "box":
            local = self.box_corners_local()
        elif self.kind == "mesh":
            return self.vertices
        else:
            r = s[0]
            zs = {"sphere": [0.0], "capsule": [-s[1], s[1]], "cylinder": [-s[1], s[1]]}[self.kind]
            ring = np.concatenate([_CIRCLE * r, np.zeros((32, 1))], axis=1)
            local = np.concatenate([ring + [0, 0, z] for z in zs])
            if self.kind != "cylinder":
                caps = [[0, 0, zs[0] - r], [0, 0, zs[-1] + r]]
                side = [np.concatenate([_CIRCLE[::4] * r, np.full((8, 1), z)], axis=1)
                        for z in zs]
                local = np.concatenate([local, caps, *side])
        return self.pos + local @ self.rot.T

    @cached_property
    def world_aabb(self) -> np.ndarray:
        """(2, 3) world axis-aligned bounds (exact for box/mesh/sphere, tight for capsule/cyl)."""
        s = self.size
        A = np.abs(self.rot)
        if self.kind == "box":
            h = A @ s
        elif self.kind == "sphere":
            h = np.full(3, s[0])
        elif self.kind == "capsule":
            h = A[:, 2] * s[1] + s[0]
        elif self.kind == "cylinder":
            # disc of radius r with normal n: extent r * sqrt(1 - n_i^2) per axis
            n = self.rot[:, 2]
            h = A[:, 2] * s[1] + s[0] * np.sqrt(np.clip(1.0 - n**2, 0.0, 1.0))
        else:
            v = self.vertices
            return np.stack([v.min(axis=0), v.max(axis=0)])
        return np.stack([self.pos - h, self.pos + h])

    def signed_distance(self, P: npt.ArrayLike) -> np.ndarray:
        """Signed distance (M,) from world points (M, 3) to the geom surface, negative inside."""
        P = _as_points(P)
        if self.kind == "mesh":
            # trimesh is positive inside; we are negative inside
            return -np.asarray(self._trimesh.nearest.signed_distance(P), dtype=float)
        q = (P - self.pos) @ self.rot
        return _primitive_sd(self.kind, q[None], self.size[None])[0]

    def closest_point(self, P: npt.ArrayLike) -> np.ndarray:
        """Closest surface point (M, 3) world for world points (M, 3)."""
        P = _as_points(P)
        if self.kind == "mesh":
            cp, _, _ = self._trimesh.nearest.on_surface(P)
            return np.asarray(cp, dtype=float)
        q = (P - self.pos) @ self.rot
        return self.pos + _primitive_closest(self.kind, q, self.size) @ self.rot.T


def _primitive_sd(kind: str, q: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Signed distance for local points q (G, M, 3) and sizes s (G, 3) of G geoms of one kind."""
    if kind == "box":
        d = np.abs(q) - s[:, None, :]
        out = np.sqrt(np.square(np.maximum(d, 0.0)).sum(-1))
        return out + np.minimum(d.max(-1), 0.0)
    if kind == "sphere":
        return np.sqrt(np.square(q).sum(-1)) - s[:, None, 0]
    if kind == "capsule":
        z = np.clip(q[..., 2], -s[:, None, 1], s[:, None, 1])
        r2 = q[..., 0] ** 2 + q[..., 1] ** 2 + (q[..., 2] - z) ** 2
        return np.sqrt(r2) - s[:, None, 0]
    # cylinder: 2-D box distance in (radial, |z|)
    dr = np.sqrt(q[..., 0] ** 2 + q[..., 1] ** 2) - s[:, None, 0]
    dz = np.abs(q[..., 2]) - s[:, None, 1]
    out = np.sqrt(np.maximum(dr, 0.0) ** 2 + np.maximum(dz, 0.0) ** 2)
    return out + np.minimum(np.maximum(dr, dz), 0.0)


def _primitive_closest(kind: str, q: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Closest surface point in the geom frame for local points q (M, 3)."""
    if kind == "box":
        c = np.clip(q, -s, s)
        inside = np.all(np.abs(q) <= s, axis=1)
        if inside.any():
            qi = q[inside]
            gap = s - np.abs(qi)
            ax = np.argmin(gap, axis=1)
            ci = qi.copy()
            rows = np.arange(len(qi))
            ci[rows, ax] = np.where(qi[rows, ax] >= 0, 1.0, -1.0) * s[ax]
            c[inside] = ci
        return c
    if kind == "sphere":
        n = np.linalg.norm(q, axis=1, keepdims=True)
        u = np.where(n > 1e-12, q / np.maximum(n, 1e-12), [0.0, 0.0, 1.0])
        return u * s[0]
    if kind == "capsule":
        a = np.zeros_like(q)
        a[:, 2] = np.clip(q[:, 2], -s[1], s[1])
        v = q - a
        n = np.linalg.norm(v, axis=1, keepdims=True)
        u = np.where(n > 1e-12, v / np.maximum(n, 1e-12), [1.0, 0.0, 0.0])
        return a + u * s[0]
    # cylinder: a box in (radial, z); outside points clamp, inside points go to side or cap
    r, h = s[0], s[1]
    rad = np.linalg.norm(q[:, :2], axis=1)
    u = np.where(rad[:, None] > 1e-12, q[:, :2] / np.maximum(rad, 1e-12)[:, None], [1.0, 0.0])
    zc = np.clip(q[:, 2:3], -h, h)
    res = np.concatenate([u * np.minimum(rad, r)[:, None], zc], axis=1)
    inside = (rad <= r) & (np.abs(q[:, 2]) <= h)
    to_side = inside & (r - rad <= h - np.abs(q[:, 2]))
    to_cap = inside & ~to_side
    res[to_side, :2] = u[to_side] * r
    res[to_cap, 2] = np.where(q[to_cap, 2] >= 0, h, -h)
    return res


class GeomSet:
    """Geoms stacked by kind for fast batched signed distances: ``distances(P) -> (M, G)``."""

    def __init__(self, geoms: tuple[Geom, ...]) -> None:
        self.geoms = geoms
        self._groups: list[tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._meshes: list[tuple[int, Geom]] = []
        for kind in ("box", "sphere", "capsule", "cylinder"):
            idx = np.array([i for i, g in enumerate(geoms) if g.kind == kind], dtype=int)
            if len(idx):
                pos = np.stack([geoms[i].pos for i in idx])
                rot = np.stack([geoms[i].rot for i in idx])
                size = np.stack([geoms[i].size for i in idx])
                # q = (P - p) R  ==  P R - p R : precompute the offset p R
                off = np.einsum("gi,gij->gj", pos, rot)
                self._groups.append((kind, idx, rot, off[:, None, :], size))
        self._meshes = [(i, g) for i, g in enumerate(geoms) if g.kind == "mesh"]

    def distances(self, P: npt.ArrayLike) -> np.ndarray:
        """Signed distances (M, G) from world points (M, 3) to every geom."""
        P = _as_points(P)
        out = np.empty((P.shape[0], len(self.geoms)))
        for kind, idx, rot, off, size in self._groups:
            q = np.matmul(P[None], rot) - off
            out[:, idx] = _primitive_sd(kind, q, size).T
        for i, g in self._meshes:
            out[:, i] = g.signed_distance(P)
        return out


def _convex_polygon(xy: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (K, 2) of 2-D points."""
    hull = ConvexHull(xy)
    return xy[hull.vertices]


@dataclass(frozen=True, eq=False)
class SceneObject:
    """A piece of furniture: a top-level MJCF body with its geoms (world coordinates).

    ``kind`` is a hint (chair, armchair, stool, table, box, ...; "" if unknown) used by motion
    generation; seat and table tops are derived from the geoms (see mjcf_scenes/README.md).
    """

    name: str
    pos: np.ndarray
    rot: np.ndarray
    geoms: tuple[Geom, ...]
    kind: str = ""
    floor_z: float = 0.0
    geom_roles: tuple[str, ...] = ()  # per geom: "seat", "top", "back", "" from NAME.ROLE names
    _set: GeomSet = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.geoms:
            raise SceneError(f"body '{self.name}': a furniture body needs at least one geom")
        object.__setattr__(self, "_set", GeomSet(self.geoms))
        if not self.geom_roles:
            object.__setattr__(self, "geom_roles", ("",) * len(self.geoms))

    @property
    def is_seat(self) -> bool:
        """True for chairs, armchairs, stools, sofas, benches."""
        return self.kind in SEAT_KINDS

    @property
    def is_table(self) -> bool:
        """True for tables, desks and counters (a top to touch)."""
        return self.kind in TABLE_KINDS

    def signed_distance(self, P: npt.ArrayLike) -> np.ndarray:
        """Signed distance (M,) of world points to the object (min over its geoms)."""
        return self._set.distances(P).min(axis=1)

    def closest_point(self, P: npt.ArrayLike) -> np.ndarray:
        """Closest point (M, 3) on the object's surface (on the geom of least signed distance)."""
        P = _as_points(P)
        d = self._set.distances(P)
        best = d.argmin(axis=1)
        out = np.empty_like(P)
        for g in np.unique(best):
            sel = best == g
            out[sel] = self.geoms[g].closest_point(P[sel])
        return out

    def normal(self, P: npt.ArrayLike, h: float = 1e-6) -> np.ndarray:
        """Unit outward normals (M, 3): the gradient of the signed distance at world points,
        by central differences (one batched query of 6 M points)."""
        P = _as_points(P)
        E = np.concatenate([np.eye(3), -np.eye(3)]) * h
        d = self.signed_distance((P[:, None, :] + E[None]).reshape(-1, 3)).reshape(-1, 6)
        g = d[:, :3] - d[:, 3:]
        return g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-300)

    @cached_property
    def aabb(self) -> np.ndarray:
        """(2, 3) world axis-aligned bounds of all geoms."""
        b = np.stack([g.world_aabb for g in self.geoms])
        return np.stack([b[:, 0].min(axis=0), b[:, 1].max(axis=0)])

    @property
    def top_z(self) -> float:
        """Highest world z of the object (table top height for a table)."""
        return float(self.aabb[1, 2])

    @cached_property
    def _footprint(self) -> np.ndarray:
        pts = np.concatenate([g.outline_points() for g in self.geoms])
        return _convex_polygon(pts[:, :2])

    def footprint(self) -> np.ndarray:
        """Counter-clockwise xy convex polygon (K, 2) of the object's projection on the floor."""
        return self._footprint.copy()

    def footprint_box(self) -> np.ndarray:
        """(4, 2) xy corners of the object's bounding rectangle in its own frame (CCW, world)."""
        pts = np.concatenate([g.outline_points() for g in self.geoms])
        local = (pts - self.pos) @ self.rot
        lo, hi = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
        c = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        c3 = np.concatenate([c, np.zeros((4, 1))], axis=1)
        return (self.pos + c3 @ self.rot.T)[:, :2]

    def _role_geom(self, role: str) -> int | None:
        return self.geom_roles.index(role) if role in self.geom_roles else None

    @cached_property
    def _local_boxes(self) -> np.ndarray:
        """(G, 2, 3) bounds of each geom's own bounding box, in the object frame."""
        out = []
        for g in self.geoms:
            c = (g.pos + g.box_corners_local() @ g.rot.T - self.pos) @ self.rot
            out.append(np.stack([c.min(axis=0), c.max(axis=0)]))
        return np.stack(out)

    @cached_property
    def seat_geom(self) -> int | None:
        """Index of the seat geom: the one named NAME.seat, else for seats the one chosen by
        ``mjcf_scenes.seats.seat_geom_index`` (largest horizontal area with its top 0.25-0.65 m
        above the floor, the higher on a tie). Chosen in the object's own frame, so the choice
        survives any rigid motion."""
        named = self._role_geom("seat")
        if named is not None or not self.is_seat:
            return named
        return seat_geom_index(self._local_boxes, float(self.pos[2] - self.floor_z))

    @cached_property
    def seat_area(self) -> np.ndarray | None:
        """(2, 2) object-frame xy bounds (lo, hi) of the free seat (``mjcf_scenes.seats``:
        the seat geom's top face minus the back and arm blocks of a solid sofa)."""
        i = self.seat_geom
        return None if i is None else free_seat_area(self._local_boxes, i)

    @property
    def seat_z(self) -> float | None:
        """World z of the seat surface (top of the seat geom), None if not a seat."""
        i = self.seat_geom
        return None if i is None else float(self.geoms[i].world_aabb[1, 2])

    @property
    def seat_center(self) -> np.ndarray | None:
        """(3,) world centre of the seat's free top surface (``seat_area``), None if not a
        seat."""
        i = self.seat_geom
        if i is None:
            return None
        lo, hi = self.seat_area
        c = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0])
        w = self.pos + self.rot @ c
        return np.array([w[0], w[1], self.seat_z])

    @property
    def seat_forward(self) -> np.ndarray | None:
        """(2,) unit xy direction a sitter faces: away from the back (the highest geom) if the
        seat has one, else the object's local +x axis. None if not a seat."""
        c = self.seat_center
        if c is None:
            return None
        back = self._role_geom("back")
        if back is None:
            tops = self._local_boxes[:, 1, 2]
            k = int(np.argmax(tops))
            back = k if tops[k] > self._local_boxes[self.seat_geom, 1, 2] + 0.15 else None
        if back is not None:
            lo, hi = self.geoms[back].world_aabb
            v = c[:2] - (lo[:2] + hi[:2]) / 2
            if np.linalg.norm(v) > 1e-6:
                return v / np.linalg.norm(v)
        x = self.rot[:2, 0]
        return x / np.linalg.norm(x)

    @cached_property
    def top_geom(self) -> int:
        """Index of the top surface geom: NAME.top if named, else the geom with the highest top
        in the object frame (the first one on ties)."""
        named = self._role_geom("top")
        if named is not None:
            return named
        return int(np.argmax(self._local_boxes[:, 1, 2] + 1e-9 * np.arange(len(self.geoms))[::-1]))

    @property
    def top_center(self) -> np.ndarray:
        """(3,) world centre of the top surface (table top centre for a table)."""
        lo, hi = self.geoms[self.top_geom].world_aabb
        return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])


ControlPoints = tuple[tuple[str, ...], np.ndarray]


@dataclass(frozen=True, eq=False)
class Scene:
    """A room: floor height, room polygon (K, 2) CCW, furniture in file order, control points.

    ``control_points[key] = (names, points (K, 3) world)`` for key = object name or "floor";
    ``cp_source[key]`` is "sites" (hand-placed cp.* sites) or "auto" (mjcf_scenes.autocp).
    """

    path: Path
    name: str
    room: np.ndarray
    floor_z: float
    objects: dict[str, SceneObject]
    control_points: dict[str, ControlPoints]
    xml: str
    cp_source: dict[str, str] = field(default_factory=dict)
    _set: GeomSet = field(init=False, repr=False)
    _starts: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        geoms: list[Geom] = []
        starts = []
        for obj in self.objects.values():
            starts.append(len(geoms))
            geoms.extend(obj.geoms)
        object.__setattr__(self, "_set", GeomSet(tuple(geoms)))
        object.__setattr__(self, "_starts", np.array(starts, dtype=int))

    @property
    def object_names(self) -> tuple[str, ...]:
        """Furniture names in file order."""
        return tuple(self.objects)

    def signed_distance(self, P: npt.ArrayLike) -> np.ndarray:
        """Signed distances (M, n_objects) of world points to every object, in file order."""
        P = _as_points(P)
        if not self.objects:
            return np.zeros((P.shape[0], 0))
        return np.minimum.reduceat(self._set.distances(P), self._starts, axis=1)

    @property
    def cp_report(self) -> dict[str, tuple[int, str]]:
        """Per key (object name, "floor"): (number of control points, "sites" | "auto")."""
        return {k: (len(v[0]), self.cp_source.get(k, "sites"))
                for k, v in self.control_points.items()}


@dataclass(frozen=True, eq=False)
class SpacePair:
    """A local (user) and a remote (avatar) scene whose furniture is paired by body name."""

    name: str
    path: Path
    local: Scene
    remote: Scene

    @property
    def object_names(self) -> tuple[str, ...]:
        """Paired furniture names, in the local file order."""
        return tuple(n for n in self.local.objects if n in self.remote.objects)

    def control_point_pairs(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(S (K, 3) local, T (K, 3) remote) control points of ``key`` matched by full site name."""
        if key not in self.local.control_points or key not in self.remote.control_points:
            raise SceneError(f"pair '{self.name}': no control points for '{key}'")
        ln, lp = self.local.control_points[key]
        rn, rp = self.remote.control_points[key]
        ridx = {n: i for i, n in enumerate(rn)}
        keep = [i for i, n in enumerate(ln) if n in ridx]
        return lp[keep].copy(), rp[[ridx[ln[i]] for i in keep]].copy()
