"""Put a real clip into a room: move it only when it must, keeping the user's contacts.

A clip is left where it is unless it leaves the local room (its pelvis path comes within
``wall_margin`` of a wall or outside) or passes through furniture it does not touch on purpose
(:func:`check_placement`): a joint deeper than ``pen_tol`` inside a piece counts as a collision,
except while that joint rests there, slow for a sustained time and near the surface (a sit on a
seat, a hand on a top, a foot on a step is a contact, not a collision). Clips captured in an
empty room (CMU) that do need a move are moved rigidly on the floor (yaw about z + horizontal
shift) so their travel runs along the room's long axis through its free space: the first
candidate nearest the room's centre line that is collision-free and clear of the walls wins. A
rigid floor move changes no metric of the user.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adapter.motion.rotations import quat_mul, yaw_rotation
from adapter.motion.skeleton import Motion
from bench.clips import signals
from bench.errors import BenchError
from mjcf_scenes.geometry import polygon_signed_distance


@dataclass(frozen=True)
class PlacementCheck:
    """Whether a clip can stay where it is in a room, and why not."""

    wall_clearance_m: float  # min inside distance of the pelvis path to the walls (< 0 outside)
    collision_frames: int  # frames with a joint inside furniture it does not rest on
    collision: str  # "joint in object at frame N" of the first collision, or ""
    leaves_room: bool

    @property
    def needs_move(self) -> bool:
        return self.leaves_room or self.collision_frames > 0

    def reason(self) -> str:
        why = []
        if self.leaves_room:
            why.append(f"the pelvis path comes {self.wall_clearance_m:+.2f} m from the walls")
        if self.collision_frames:
            why.append(f"{self.collision_frames} frames pass through furniture ({self.collision})")
        return "; ".join(why) or "fits as captured"


@dataclass(frozen=True)
class ContactRule:
    """When a joint inside furniture is a contact (kept) rather than a collision (moved)."""

    pen_tol: float = 0.005  # m: bone centre lines this deep in furniture collide
    bone_step: float = 0.03  # m: bones are sampled this densely (a 4 cm table top is not missed)
    rest_depth: float = 0.12  # m: deepest a resting bone may be (a sit into a cushion)
    rest_speed: float = 0.3  # m/s: a resting joint is slower than this ...
    rest_s: float = 0.3  # s: ... for at least this long


def _resting(pos: np.ndarray, fps: float, rule: ContactRule) -> np.ndarray:
    """(F, J) bool: the joint is slow for a sustained run (rigid moves keep this)."""
    F = pos.shape[0]
    if F < 2:
        return np.ones(pos.shape[:2], dtype=bool)
    v = np.linalg.norm(np.gradient(pos, axis=0), axis=-1) * fps
    slow = v < rule.rest_speed
    n = max(1, int(round(rule.rest_s * fps)))
    out = np.zeros_like(slow)
    for j in range(slow.shape[1]):
        for a, b in signals.runs(slow[:, j], n):
            out[a:b + 1, j] = True
    return out


def _bone_samples(parents: np.ndarray, offsets: np.ndarray, step: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(child joint, parent joint, fraction) of points every ``step`` along each bone."""
    child, par, frac = [], [], []
    for j in range(1, len(parents)):
        n = max(1, int(np.ceil(np.linalg.norm(offsets[j]) / step)))
        for k in range(1, n + 1):
            child.append(j)
            par.append(int(parents[j]))
            frac.append(k / n)
    return np.array(child, int), np.array(par, int), np.array(frac)


COLLISION_CHUNK_POINTS = 32_768  # bone sample points per signed-distance query (~10 MB each)


def _min_distance(scene, P: np.ndarray) -> float:
    """Least signed distance (m) of points (M, 3) to the scene's furniture, in bounded blocks."""
    return min((float(scene.signed_distance(P[s:s + COLLISION_CHUNK_POINTS]).min())
                for s in range(0, len(P), COLLISION_CHUNK_POINTS)), default=np.inf)


def _collisions(scene, pos: np.ndarray, resting: np.ndarray, rule: ContactRule,
                samples: tuple[np.ndarray, np.ndarray, np.ndarray]
                ) -> tuple[np.ndarray, tuple[int, int, int] | None]:
    """(F,) bool frames where a bone passes through furniture it does not rest on, and
    (frame, joint, object) of the first one."""
    F = pos.shape[0]
    if not scene.objects:
        return np.zeros(F, dtype=bool), None
    child, par, frac = samples
    owner = np.concatenate([[0], child])
    frames = np.zeros(F, dtype=bool)
    first: tuple[int, int, int] | None = None
    step = max(1, COLLISION_CHUNK_POINTS // len(owner))  # bounded memory on long clips
    for s in range(0, F, step):
        c = pos[s:s + step]
        pts = np.concatenate([c[:, :1], c[:, par] + frac[:, None] * (c[:, child] - c[:, par])],
                             axis=1)
        d = scene.signed_distance(pts.reshape(-1, 3)).reshape(len(c), pts.shape[1], -1)
        inside = d < -rule.pen_tol
        rest = resting[s:s + step][:, owner, None] & (d > -rule.rest_depth)
        bad = inside & ~rest
        frames[s:s + step] = bad.any(axis=(1, 2))
        if first is None and frames[s:s + step].any():
            f = int(np.argmax(frames[s:s + step]))
            p, o = (int(x[0]) for x in np.nonzero(bad[f]))
            first = (s + f, int(owner[p]), o)
    return frames, first


def check_placement(motion: Motion, scene, wall_margin: float = 0.1, stride: int = 2,
                    rule: ContactRule = ContactRule()) -> PlacementCheck:
    """Does the clip, as captured, stay in ``scene``'s room and off furniture it does not rest
    on? (see the module docstring; frames every ``stride``)."""
    pos = motion.positions()[::stride]
    fps = motion.fps / stride
    sk = motion.skeleton
    frames, first = _collisions(scene, pos, _resting(pos, fps, rule), rule,
                                _bone_samples(sk.parents, sk.offsets, rule.bone_step))
    wall = float(-polygon_signed_distance(motion.root_pos[::stride, :2], scene.room).max())
    what = ""
    if first is not None:
        f, j, o = first
        what = (f"{motion.skeleton.names[j]} in {list(scene.objects)[o]} at frame "
                f"{f * stride}")
    return PlacementCheck(wall, int(frames.sum()) * stride, what, wall < wall_margin)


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
    rule = ContactRule()
    resting = _resting(pos, motion.fps / stride, rule)
    samples = _bone_samples(motion.skeleton.parents, motion.skeleton.offsets, rule.bone_step)
    best: tuple | None = None
    for yaw in (base - heading, base + np.pi - heading):
        R = yaw_rotation(yaw)[:2, :2]
        xy = (flat[:, :2] - pivot) @ R.T
        rxy = (root_xy[::stride] - pivot) @ R.T
        for off in sorted(np.arange(-2.0, 2.01, 0.1), key=abs):
            shift = centre + off * normal
            P = np.column_stack([xy + shift, flat[:, 2]])
            clear = _min_distance(scene, P) if scene.objects else np.inf
            wall = float(-polygon_signed_distance(rxy + shift, room).max())
            ok = wall >= wall_margin and (clear >= min_clearance or not _collisions(
                scene, P.reshape(pos.shape), resting, rule, samples)[0].any())
            cand = (ok, -abs(off), clear, yaw, shift, wall)
            if best is None or cand[:2] > best[:2] or (cand[:2] == best[:2] and clear > best[2]):
                best = cand
            if ok:
                break
    assert best is not None
    ok, _, clear, yaw, shift, wall = best
    if not ok:
        raise BenchError(
            f"{motion.source or 'motion'}: does not fit {scene.name}: no rigid move keeps it "
            f"{wall_margin} m inside the walls and off furniture it does not rest on (best: "
            f"furniture {clear:.2f} m, walls {wall:.2f} m); fit a pair to the clip with "
            "`avatar-bench fit-scene --motion CLIP --out DIR/local.xml`"
        )
    moved = move_on_floor(motion, float(yaw), pivot, shift)
    return moved, Placement(float(yaw), tuple(pivot), tuple(shift), clear, wall)
