"""Skeleton and Motion: the data model every module shares.

World frame is MuJoCo's: z up, metres, right-handed. Conversion from a file's own axes and units
happens once, in the reader. Rotations are local (relative to the parent joint) unit quaternions
in wxyz order; ``root_pos`` is the world position of the root joint (its OFFSET folded in).

Forward kinematics: p_j = p_parent + R_parent @ offset_j, R_j = R_parent @ R_local_j.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from adapter.errors import MotionError
from adapter.motion.rotations import quat_to_mat


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joint hierarchy with rest offsets (metres, z-up), parents before children.

    ``end_sites`` maps a joint index to the offset of its BVH End Site (a tip: toe, head top,
    finger), which is not a joint but matters for contacts and for writing the file back.
    ``rotation_orders`` keeps each joint's Euler channel order from the source file ("ZXY").
    ``role_names`` are explicit (role key, joint name(s)) pairs (``--roles FILE.toml``) that
    adapter.motion.roles.roles_for uses before matching names.
    """

    names: tuple[str, ...]
    parents: np.ndarray  # (J,) int, -1 for the root
    offsets: np.ndarray  # (J, 3) metres
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)
    rotation_orders: tuple[str, ...] = ()
    role_names: tuple[tuple[str, str | tuple[str, ...]], ...] = ()

    def __post_init__(self) -> None:
        parents = np.asarray(self.parents, dtype=int)
        offsets = np.asarray(self.offsets, dtype=float)
        n = len(self.names)
        if parents.shape != (n,) or offsets.shape != (n, 3):
            raise MotionError(
                f"skeleton: {n} names but parents {parents.shape} and offsets {offsets.shape}"
            )
        if n == 0 or parents[0] != -1 or np.any(parents[1:] < 0):
            raise MotionError("skeleton: joint 0 must be the only root (parent -1)")
        if np.any(parents[1:] >= np.arange(1, n)):
            raise MotionError("skeleton: every parent must come before its child")
        if len(set(self.names)) != n:
            dup = next(x for x in self.names if self.names.count(x) > 1)
            raise MotionError(f"skeleton: joint name {dup!r} is used twice; names must be unique")
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)
        if not self.rotation_orders:
            object.__setattr__(self, "rotation_orders", ("ZXY",) * n)

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of joint ``name``; MotionError naming the skeleton's joints if absent."""
        try:
            return self.names.index(name)
        except ValueError:
            joints = ", ".join(self.names)
            raise MotionError(f"no joint named {name!r} (joints: {joints})") from None

    def children(self, j: int) -> list[int]:
        return [int(c) for c in np.nonzero(self.parents == j)[0]]

    def chain(self, j: int) -> list[int]:
        """Joint indices from the root down to ``j`` (inclusive)."""
        out = []
        while j >= 0:
            out.append(j)
            j = int(self.parents[j])
        return out[::-1]

    @cached_property
    def levels(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """Joints grouped by depth (children, their parents), for level-batched FK."""
        depth = np.zeros(self.n_joints, dtype=int)
        for j in range(1, self.n_joints):
            depth[j] = depth[self.parents[j]] + 1
        out = []
        for d in range(1, int(depth.max(initial=0)) + 1):
            idx = np.nonzero(depth == d)[0]
            out.append((idx, self.parents[idx]))
        return tuple(out)

    def bone_lengths(self) -> np.ndarray:
        """Length (m) of the bone from each joint's parent to it (0 for the root)."""
        return np.linalg.norm(self.offsets, axis=1)


class Frame(NamedTuple):
    """One streamed pose: root position (3,) and local rotations (J, 4) wxyz."""

    root_pos: np.ndarray
    rotations: np.ndarray


#: frames per FK block of :meth:`Motion.positions` (bounds its temporaries, ~0.2 KB/frame/joint)
POSITIONS_BLOCK_FRAMES = 4096


@dataclass(eq=False)
class Motion:
    """A clip: ``root_pos`` (F, 3) metres and ``rotations`` (F, J, 4) local wxyz quaternions."""

    skeleton: Skeleton
    fps: float
    root_pos: np.ndarray
    rotations: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        self.root_pos = np.asarray(self.root_pos, dtype=float)
        self.rotations = np.asarray(self.rotations, dtype=float)
        f, j = self.root_pos.shape[0], self.skeleton.n_joints
        if self.root_pos.shape != (f, 3) or self.rotations.shape != (f, j, 4):
            raise MotionError(
                f"motion {self.source}: root_pos {self.root_pos.shape} and rotations "
                f"{self.rotations.shape} do not fit {j} joints"
            )
        if not self.fps > 0:
            raise MotionError(f"motion {self.source}: frame rate must be > 0, got {self.fps}")

    def __len__(self) -> int:
        return self.root_pos.shape[0]

    @property
    def n_frames(self) -> int:
        return len(self)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (len(self) - 1) / self.fps

    def frame(self, i: int) -> Frame:
        return Frame(self.root_pos[i], self.rotations[i])

    def frames(self) -> Iterator[Frame]:
        """Stream the clip frame by frame, as the online adapter receives it."""
        for i in range(len(self)):
            yield Frame(self.root_pos[i], self.rotations[i])

    def slice(self, start: int = 0, stop: int | None = None, step: int = 1) -> Motion:
        """Sub-clip (frames start:stop:step), with the frame rate divided by ``step``."""
        s = slice(start, stop, step)
        return Motion(self.skeleton, self.fps / step, self.root_pos[s].copy(),
                      self.rotations[s].copy(), self.source)

    def drop_first(self, n: int = 1) -> Motion:
        """Drop the first ``n`` frames (the CMU T-pose is frame 0)."""
        return self.slice(n)

    def positions(self, joints: Sequence[int] | None = None) -> np.ndarray:
        """World joint positions (F, J, 3), metres; FK ``POSITIONS_BLOCK_FRAMES`` frames at a
        time (a long clip's (F, J, 3, 3) rotation temporaries are never all held; each frame's
        arithmetic is the same, so are the values). ``joints``: only those (F, len(joints), 3),
        in that order, by FK of their chains from the root alone (the feet of a 31-joint CMU
        skeleton need 9 joints of FK; each joint's arithmetic is :func:`fk`'s, so the values are
        those of ``positions()[:, joints]``)."""
        F, B = len(self), POSITIONS_BLOCK_FRAMES
        if joints is None:
            if F <= B:
                return fk(self.skeleton, self.root_pos, self.rotations)[0]
            out = np.empty((F, self.skeleton.n_joints, 3))
            for s in range(0, F, B):
                out[s:s + B] = fk(self.skeleton, self.root_pos[s:s + B],
                                  self.rotations[s:s + B])[0]
            return out
        sk = self.skeleton
        keep = sorted({j for f in joints for j in sk.chain(int(f))})  # the root (0) comes first
        col = {j: k for k, j in enumerate(keep)}
        steps = []
        for idx, par in sk.levels:
            sel = [k for k, j in enumerate(idx.tolist()) if j in col]
            if sel:
                steps.append((np.array([col[int(idx[k])] for k in sel]),
                              np.array([col[int(par[k])] for k in sel]), sk.offsets[idx[sel]]))
        want = [col[int(j)] for j in joints]
        out = np.empty((F, len(want), 3))
        for s in range(0, F, B):
            R_local = quat_to_mat(np.asarray(self.rotations[s:s + B][:, keep], float))
            n = len(R_local)
            pos, rot = np.empty((n, len(keep), 3)), np.empty((n, len(keep), 3, 3))
            pos[:, 0], rot[:, 0] = self.root_pos[s:s + B], R_local[:, 0]
            for ci, cp, off in steps:
                Rp = rot[:, cp]
                pos[:, ci] = pos[:, cp] + (Rp @ off[..., None])[..., 0]
                rot[:, ci] = Rp @ R_local[:, ci]
            out[s:s + n] = pos[:, want]
        return out


def fk(skeleton: Skeleton, root_pos: np.ndarray, rotations: np.ndarray
       ) -> tuple[np.ndarray, np.ndarray]:
    """World joint positions (..., J, 3) and rotations (..., J, 3, 3), vectorised over frames.

    ``root_pos`` (..., 3), ``rotations`` (..., J, 4) wxyz or (..., J, 3, 3) matrices.
    """
    rotations = np.asarray(rotations, dtype=float)
    R_local = quat_to_mat(rotations) if rotations.shape[-1] == 4 else rotations
    lead = R_local.shape[:-3]
    J = skeleton.n_joints
    pos = np.empty(lead + (J, 3))
    rot = np.empty(lead + (J, 3, 3))
    pos[..., 0, :] = root_pos
    rot[..., 0, :, :] = R_local[..., 0, :, :]
    offsets = skeleton.offsets
    # one batched step per depth level: every joint of a level has its parent already done
    for idx, par in skeleton.levels:
        Rp = rot[..., par, :, :]
        pos[..., idx, :] = pos[..., par, :] + (Rp @ offsets[idx][..., None])[..., 0]
        rot[..., idx, :, :] = Rp @ R_local[..., idx, :, :]
    return pos, rot


def end_site_positions(skeleton: Skeleton, joint_rot: np.ndarray, joint_pos: np.ndarray
                       ) -> dict[int, np.ndarray]:
    """World positions of End Sites given FK output; key is the owning joint index."""
    return {
        j: joint_pos[..., j, :] + np.einsum("...ab,b->...a", joint_rot[..., j, :, :], off)
        for j, off in skeleton.end_sites.items()
    }
