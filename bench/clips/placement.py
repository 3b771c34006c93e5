"""Put a real clip into a room: a rigid floor transform that keeps the user clear of furniture.

CMU clips were captured in an empty room, wherever the actor stood. To use one as the user's
stream in a shipped pair, we move it rigidly on the floor (yaw about z + horizontal shift) so that
its travel runs along the room's long axis through the room's free space. Candidates are scored by
the clearance of all joints to the furniture and to the walls; the first candidate with enough
clearance nearest the room's centre line wins. A rigid floor move changes no metric of the user.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adapter.motion.rotations import quat_mul, yaw_rotation
from adapter.motion.skeleton import Motion
from bench.errors import BenchError
from mjcf_scenes.geometry import polygon_signed_distance


@dataclass(frozen=True)
class Placement:
    """The rigid floor transform applied: world = Rz(yaw) @ (p - pivot) + (shift, 0)."""

    yaw_rad: float
    pivot: tuple[float, float]
    shift: tuple[float, float]
    clearance_m: float  # min distance of any joint to furniture, after the move
    wall_clearance_m: float  # min distance of the root path inside the room polygon


def move_on_floor(motion: Motion, yaw: float, pivot: np.ndarray, shift: np.ndarray) -> Motion:
    """Motion moved rigidly: rotate by ``yaw`` about the vertical through ``pivot``, then shift."""
    R = yaw_rotation(yaw)
    root = motion.root_pos.copy()
    root[:, :2] -= pivot
    root = root @ R.T
    root[:, :2] += shift
    qz = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    rots = motion.rotations.copy()
    rots[:, 0] = quat_mul(qz, rots[:, 0])
    return Motion(motion.skeleton, motion.fps, root, rots, motion.source)


def place_in_room(motion: Motion, scene, min_clearance: float = 0.15, wall_margin: float = 0.3,
                  stride: int = 4) -> tuple[Motion, Placement]:
    """Move ``motion`` into ``scene``'s room along its long axis, clear of furniture.

    Raises BenchError when no candidate keeps ``min_clearance`` to furniture and ``wall_margin``
    from the walls (the clip does not fit this room).
    """
    pos = motion.positions()[::stride]  # (F', J, 3)
    root_xy = motion.root_pos[:, :2]
    travel = root_xy[-1] - root_xy[0]
    if np.linalg.norm(travel) < 0.3:  # in place: use the facing direction is not needed
        travel = np.array([1.0, 0.0])
    heading = np.arctan2(travel[1], travel[0])
    pivot = 0.5 * (root_xy.min(axis=0) + root_xy.max(axis=0))
    room = np.asarray(scene.room, float)
    centre = room.mean(axis=0)
    # room long axis from the polygon's principal direction
    w, v = np.linalg.eigh(np.cov((room - centre).T))
    axis = v[:, np.argmax(w)]
    normal = np.array([-axis[1], axis[0]])
    base = np.arctan2(axis[1], axis[0])
    flat = pos.reshape(-1, 3)
    best: tuple | None = None
    for yaw in (base - heading, base + np.pi - heading):
        R = yaw_rotation(yaw)[:2, :2]
        xy = (flat[:, :2] - pivot) @ R.T
        rxy = (root_xy[::stride] - pivot) @ R.T
        for off in sorted(np.arange(-2.0, 2.01, 0.1), key=abs):
            shift = centre + off * normal
            P = np.column_stack([xy + shift, flat[:, 2]])
            clear = (float(scene.signed_distance(P).min()) if scene.objects else np.inf)
            wall = float(-polygon_signed_distance(rxy + shift, room).max())
            ok = clear >= min_clearance and wall >= wall_margin
            cand = (ok, -abs(off), clear, yaw, shift, wall)
            if best is None or cand[:2] > best[:2] or (cand[:2] == best[:2] and clear > best[2]):
                best = cand
            if ok:
                break
    assert best is not None
    ok, _, clear, yaw, shift, wall = best
    if not ok:
        raise BenchError(
            f"{motion.source or 'motion'}: no placement in {scene.name} keeps {min_clearance} m "
            f"from furniture and {wall_margin} m from walls "
            f"(best: {clear:.2f} m, walls {wall:.2f} m)"
        )
    moved = move_on_floor(motion, float(yaw), pivot, shift)
    return moved, Placement(float(yaw), tuple(pivot), tuple(shift), clear, wall)


def fits_as_is(motion: Motion, scene, min_clearance: float = 0.15, wall_margin: float = 0.3,
               stride: int = 4) -> bool:
    """Whether the clip already lies in the room, clear of furniture (no move needed)."""
    pos = motion.positions()[::stride].reshape(-1, 3)
    clear = float(scene.signed_distance(pos).min()) if scene.objects else np.inf
    wall = float(-polygon_signed_distance(motion.root_pos[::stride, :2], scene.room).max())
    return clear >= min_clearance and wall >= wall_margin
