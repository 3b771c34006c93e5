"""What a render marks on a frame, and how both rooms get one camera scale.

- :func:`frame_marks`: per frame of the user (local room) and the avatar (remote room) the active
  contacts (key joint within ``CONTACT_DIST_M`` of a piece of furniture, as the metrics count
  them), the deepest furniture penetration and the locomotion-collision frames (the avatar more
  than ``DEEP_M`` = 1 cm inside furniture while the user is inside nothing that deep and touches
  nothing: the ``locomotion_collision_frames`` metric, frame by frame), from the MuJoCo probe.
- :class:`GeomDepth`: the exact penetration depth (bench.probe.depth) of the body into each
  furniture *geom*, so a render can tint exactly the offending geoms.
- :func:`room_camera`: an orthographic camera (equal metres per pixel everywhere in the
  picture) for several rooms seen from one direction: each room centred, the vertical extent
  the largest any room needs so that every floor corner and a standing person
  (``BODY_TOP_M`` above each corner) fit inside ``FIT_MARGIN`` of the picture.
- :func:`add_floor_grid`: grid lines on the floor (every ``step`` m, each metre darker) and the
  room outline, drawn as decor lines into an ``MjvScene`` after ``mjv_updateScene``.

Units: metres, seconds; world z up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from adapter.motion.roles import KEY_JOINTS
from adapter.motion.skeleton import Motion
from bench.probe.avatar_model import AvatarModel
from bench.probe.cache import probe_for
from bench.probe.depth import ExactDepth
from metrics.contact import CONTACT_DIST_M, contacts_from_distance
from metrics.penetration import DEEP_M

if TYPE_CHECKING:
    from adapter.motion.roles import Roles

BODY_TOP_M = 1.9  # m: a standing person's head above a floor corner must stay in the picture
FIT_MARGIN = 0.94  # fraction of the half picture the fitted points may use
GRID_RGBA = (0.35, 0.35, 0.35, 1.0)  # each metre
GRID_FINE_RGBA = (0.55, 0.55, 0.55, 1.0)  # every ``step`` between
OUTLINE_RGBA = (0.1, 0.1, 0.1, 1.0)  # the room polygon
OFFENDING_RGBA = (0.95, 0.05, 0.05, 1.0)  # furniture geoms the body is > DEEP_M inside
CAPTION_BAND = 0.22  # top fraction of a room picture kept free of the rooms for the captions
GRID_LIFT_M = 0.002  # m above the floor (no z-fighting with the floor plane)


@dataclass(frozen=True)
class SideMarks:
    """One side's per-frame marks: ``contacts`` (F, 5) object index per key joint (root, lhand,
    rhand, lfoot, rfoot) or -1; ``object_depth`` (F, n_objects) deepest penetration into each
    piece of furniture (m); ``object_names`` the scene's furniture in file order."""

    contacts: np.ndarray
    object_depth: np.ndarray
    object_names: tuple[str, ...]

    @property
    def depth(self) -> np.ndarray:
        """(F,) deepest furniture penetration (m), 0 without furniture."""
        od = self.object_depth
        return od.max(axis=1) if od.shape[1] else np.zeros(len(od))

    def penetration_text(self, i: int, deep: float = DEEP_M) -> str:
        """"3.0 cm into desk, 1.2 cm into chair" of frame ``i`` (objects deeper than ``deep``),
        "" when there is none."""
        od = self.object_depth[i]
        hit = sorted((k for k in range(len(od)) if od[k] > deep), key=lambda k: -od[k])
        return ", ".join(f"{100 * od[k]:.1f} cm into {self.object_names[k]}" for k in hit)

    def contact_text(self, i: int) -> str:
        """"lhand-desk, root-chair" of frame ``i`` ("none" without contact)."""
        on = [f"{KEY_JOINTS[k]}-{self.object_names[o]}" for k, o in enumerate(self.contacts[i])
              if o >= 0]
        return ", ".join(on) if on else "none"


@dataclass(frozen=True)
class FrameMarks:
    """Marks of the user (``local``) and the avatar (``remote``) and ``collision`` (F,) bool:
    the avatar's locomotion-collision frames."""

    local: SideMarks
    remote: SideMarks
    collision: np.ndarray


def frame_marks(pair: Any, user: Motion, avatar: Motion, roles: Roles) -> FrameMarks:
    """Probe both motions (cached probes) and derive the marks of every common frame."""
    n = min(len(user), len(avatar))
    sides = []
    for scene, motion in ((pair.local, user), (pair.remote, avatar)):
        res = probe_for(scene, motion.skeleton, roles).measure_motion(motion)
        sides.append(SideMarks(contacts_from_distance(res.key_dist, CONTACT_DIST_M)[:n],
                               res.object_depth[:n], res.object_names))
    loc, rem = sides
    user_touch = (loc.contacts >= 0).any(axis=1)
    collision = (rem.depth > DEEP_M) & (loc.depth <= DEEP_M) & ~user_touch
    return FrameMarks(loc, rem, collision)


class GeomDepth:
    """Exact depth of an avatar into each furniture geom of its compiled model (static poses)."""

    def __init__(self, avatar: AvatarModel, data: Any) -> None:
        """``data`` of ``avatar.model`` after ``mj_kinematics`` (furniture never moves)."""
        col = np.asarray(avatar.geom_column).copy()
        self.furn = np.nonzero(col >= 1)[0]
        col[self.furn] = 1 + np.arange(len(self.furn))  # one column per furniture geom
        self._exact = ExactDepth(avatar.model, data, avatar.geom_ids, col)
        self._ids = np.asarray(avatar.geom_ids)

    def offending(self, data: Any, deep: float = DEEP_M) -> np.ndarray:
        """MuJoCo geom ids of the furniture the body (posed in ``data``) is > ``deep`` inside."""
        if not len(self.furn):
            return self.furn
        gx = data.geom_xpos[self._ids][None]
        gm = data.geom_xmat[self._ids][None]
        d = self._exact.depths(gx, gm, len(self.furn))[0].max(axis=0)
        return self.furn[d > deep]


def floor_rect(avatar: AvatarModel) -> np.ndarray | None:
    """(4, 2) corners of the floor plane's rectangle, None for an infinite plane."""
    m, fg = avatar.model, avatar.floor_geom
    half = m.geom_size[fg, :2]
    if not np.all(half > 0):
        return None
    c = m.geom_pos[fg, :2] if m.geom_bodyid[fg] == 0 else np.zeros(2)
    s = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    return c + s * half


def room_outline(scene: Any, avatar: AvatarModel) -> np.ndarray:
    """(K, 2) floor polygon of a scene: its ``room``, else the floor plane's rectangle, else a
    6 x 6 m square around the origin (an infinite plane)."""
    room = getattr(scene, "room", None)
    if room is not None and len(room) >= 3:
        return np.asarray(room, float)[:, :2]
    rect = floor_rect(avatar)
    return rect if rect is not None else 3.0 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)


def fit_points(scene: Any, avatar: AvatarModel) -> np.ndarray:
    """(K, 2) floor points a room picture must show: the room polygon and the floor plane's
    corners (a floor larger than the room is not clipped either)."""
    rect = floor_rect(avatar)
    outline = room_outline(scene, avatar)
    return outline if rect is None else np.concatenate([outline, rect])


def _camera_axes(azimuth: float, elevation: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up) unit vectors of MuJoCo's free camera at these angles (deg)."""
    a, e = np.radians(azimuth), np.radians(elevation)
    fwd = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return fwd, right, np.cross(right, fwd)


@dataclass(frozen=True)
class RoomCamera:
    """Orthographic camera of one room: ``lookat`` (3,), ``distance`` (m, outside the room),
    ``height_m`` vertical extent of the picture (m; the model's ``fovy`` when orthographic)."""

    lookat: np.ndarray
    distance: float
    height_m: float

    def m_per_px(self, height_px: int) -> float:
        return self.height_m / height_px


def room_camera(outlines: list[np.ndarray], floor_z: list[float], azimuth: float,
                elevation: float, aspect: float, top_band: float = 0.0) -> list[RoomCamera]:
    """One orthographic camera per room, all with the same picture height in metres (the
    largest needed), each room centred across and in the picture below a free band of
    ``top_band`` (fraction of the height, for captions); ``aspect`` = width / height."""
    fwd, right, up = _camera_axes(azimuth, elevation)
    need, centres, dists = [], [], []
    for poly, z in zip(outlines, floor_z, strict=True):
        pts = np.concatenate([np.c_[poly, np.full(len(poly), z)],
                              np.c_[poly, np.full(len(poly), z + BODY_TOP_M)]])
        x, y = pts @ right, pts @ up
        cx, cy = (x.min() + x.max()) / 2, (y.min() + y.max()) / 2
        half_h = max((y.max() - y.min()) / 2, (x.max() - x.min()) / 2 / aspect) / FIT_MARGIN
        need.append(2 * half_h)
        # the picture centre back in the world, on the plane through the points' mean depth
        depth = float((pts @ fwd).mean())
        centres.append(cx * right + cy * up + depth * fwd)
        dists.append(float(np.ptp(pts @ fwd)) + 2 * half_h + 1.0)  # camera outside the room
    h = max(need) / (1.0 - top_band)
    lift = up * (top_band * h / 2)  # the picture centre above the rooms' centre
    return [RoomCamera(c + lift, d, h) for c, d in zip(centres, dists, strict=True)]


def _line(scene: Any, a: np.ndarray, b: np.ndarray, rgba: tuple[float, ...], width: float
          ) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.zeros(9),
                        np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1


def grid_lines(outline: np.ndarray, step: float) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """Grid segments (start (2,), end (2,), on a whole metre) over the outline's bounding box,
    at multiples of ``step`` m in world coordinates (so the grid reads off positions)."""
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    out = []
    for ax in (0, 1):
        k0, k1 = int(np.ceil(lo[ax] / step - 1e-9)), int(np.floor(hi[ax] / step + 1e-9))
        for k in range(k0, k1 + 1):
            v = k * step
            a, b = lo.copy(), hi.copy()
            a[ax] = b[ax] = v
            out.append((a, b, abs(v - round(v)) < 1e-6))
    return out


def add_floor_grid(scene: Any, outline: np.ndarray, floor_z: float, step: float) -> None:
    """Append the floor grid (``step`` m, whole metres darker) and the room outline to an
    ``MjvScene`` (call after ``mjv_updateScene``, before ``mjr_render``)."""
    z = floor_z + GRID_LIFT_M
    if step > 0:
        for a, b, whole in grid_lines(outline, step):
            _line(scene, np.r_[a, z], np.r_[b, z], GRID_RGBA if whole else GRID_FINE_RGBA,
                  2.0 if whole else 1.0)
    for k in range(len(outline)):
        a, b = outline[k], outline[(k + 1) % len(outline)]
        _line(scene, np.r_[a, z], np.r_[b, z], OUTLINE_RGBA, 3.0)
