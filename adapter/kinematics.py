"""Fast forward kinematics for the per-frame hot path (numba, cached compilation).

Glossary: ``Rl`` local rotation matrices (J, 3, 3), ``Rw`` world rotations (J, 3, 3), ``pos``
world joint positions (J, 3); ``parents`` (J,) int64 with -1 for the root, parents first.
FK is p_j = p_parent + Rw_parent @ offset_j, Rw_j = Rw_parent @ Rl_j (as adapter.motion.skeleton.fk),
written out as scalar loops so one full-body pass over 43 joints costs about a microsecond.
All functions write into preallocated arrays: nothing big is allocated per frame.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adapter.motion.skeleton import Skeleton


class Chain(NamedTuple):
    """The skeleton's kinematic arrays as the numba solver takes them (``KinematicModel.chain``)."""

    parents: np.ndarray   # (J,) int64, -1 for the root, parents first
    offsets: np.ndarray   # (J, 3) m, bone offsets in the parent frame
    ancestor: np.ndarray  # (J, J) bool, [a, j] True when a rotation of a moves j


@njit(cache=True)
def quats_to_mats(q: np.ndarray, out: np.ndarray) -> None:
    """wxyz quaternions (J, 4) -> rotation matrices (J, 3, 3), normalising each quaternion."""
    for j in range(q.shape[0]):
        w, x, y, z = q[j, 0], q[j, 1], q[j, 2], q[j, 3]
        n = np.sqrt(w * w + x * x + y * y + z * z)
        w, x, y, z = w / n, x / n, y / n, z / n
        out[j, 0, 0] = 1 - 2 * (y * y + z * z)
        out[j, 0, 1] = 2 * (x * y - z * w)
        out[j, 0, 2] = 2 * (x * z + y * w)
        out[j, 1, 0] = 2 * (x * y + z * w)
        out[j, 1, 1] = 1 - 2 * (x * x + z * z)
        out[j, 1, 2] = 2 * (y * z - x * w)
        out[j, 2, 0] = 2 * (x * z - y * w)
        out[j, 2, 1] = 2 * (y * z + x * w)
        out[j, 2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def mat_to_quat_into(R: np.ndarray, out: np.ndarray) -> None:
    """One rotation matrix (3, 3) -> wxyz quaternion (4,) with w >= 0 (Shepperd's method)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        w = 0.25 * s
        x = (R[2, 1] - R[1, 2]) / s
        y = (R[0, 2] - R[2, 0]) / s
        z = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        w = (R[2, 1] - R[1, 2]) / s
        x = 0.25 * s
        y = (R[0, 1] + R[1, 0]) / s
        z = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        w = (R[0, 2] - R[2, 0]) / s
        x = (R[0, 1] + R[1, 0]) / s
        y = 0.25 * s
        z = (R[1, 2] + R[2, 1]) / s
    else:
        s = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        w = (R[1, 0] - R[0, 1]) / s
        x = (R[0, 2] + R[2, 0]) / s
        y = (R[1, 2] + R[2, 1]) / s
        z = 0.25 * s
    n = np.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    out[0], out[1], out[2], out[3] = w / n, x / n, y / n, z / n


@njit(cache=True)
def mats_to_quats(R: np.ndarray, out: np.ndarray) -> None:
    """Rotation matrices (J, 3, 3) -> wxyz quaternions (J, 4), w >= 0."""
    for j in range(R.shape[0]):
        mat_to_quat_into(R[j], out[j])


@njit(cache=True)
def expmap_into(v0: float, v1: float, v2: float, out: np.ndarray) -> None:
    """Rodrigues: rotation matrix of rotation vector (v0, v1, v2) into out (3, 3)."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    if th2 < 1e-16:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        th = np.sqrt(th2)
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th2
    out[0, 0] = 1 - b * (v1 * v1 + v2 * v2)
    out[1, 1] = 1 - b * (v0 * v0 + v2 * v2)
    out[2, 2] = 1 - b * (v0 * v0 + v1 * v1)
    out[0, 1] = -a * v2 + b * v0 * v1
    out[1, 0] = a * v2 + b * v0 * v1
    out[0, 2] = a * v1 + b * v0 * v2
    out[2, 0] = -a * v1 + b * v0 * v2
    out[1, 2] = -a * v0 + b * v1 * v2
    out[2, 1] = a * v0 + b * v1 * v2


@njit(cache=True)
def right_jacobian_into(v0: float, v1: float, v2: float, out: np.ndarray) -> None:
    """Right Jacobian of SO(3) at v: d exp(v) = exp(v) [J_r(v) dv]_x (out (3, 3))."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    if th2 < 1e-12:
        a = 0.5 - th2 / 24.0
        b = 1.0 / 6.0 - th2 / 120.0
    else:
        th = np.sqrt(th2)
        a = (1.0 - np.cos(th)) / th2
        b = (th - np.sin(th)) / (th2 * th)
    # J_r = I - a K + b K^2, K = [v]_x
    out[0, 0] = 1 - b * (v1 * v1 + v2 * v2)
    out[1, 1] = 1 - b * (v0 * v0 + v2 * v2)
    out[2, 2] = 1 - b * (v0 * v0 + v1 * v1)
    out[0, 1] = a * v2 + b * v0 * v1
    out[1, 0] = -a * v2 + b * v0 * v1
    out[0, 2] = -a * v1 + b * v0 * v2
    out[2, 0] = a * v1 + b * v0 * v2
    out[1, 2] = a * v0 + b * v1 * v2
    out[2, 1] = -a * v0 + b * v1 * v2


@njit(cache=True, inline="always")
def fk_joint_into(j: int, p: int, offsets: np.ndarray, Rl: np.ndarray, pos: np.ndarray,
                  Rw: np.ndarray) -> None:
    """Joint j's world position and rotation from its parent p's (one step of FK, in place).

    pos_j = pos_p + Rw_p offset_j, Rw_j = Rw_p Rl_j, each sum left to right. The inputs are read
    into locals first: the compiler cannot tell the output rows from the parent's (one array),
    so written as loops it reloaded the parent's frame after every store (2x the time).
    """
    r00, r01, r02 = Rw[p, 0, 0], Rw[p, 0, 1], Rw[p, 0, 2]
    r10, r11, r12 = Rw[p, 1, 0], Rw[p, 1, 1], Rw[p, 1, 2]
    r20, r21, r22 = Rw[p, 2, 0], Rw[p, 2, 1], Rw[p, 2, 2]
    o0, o1, o2 = offsets[j, 0], offsets[j, 1], offsets[j, 2]
    l00, l01, l02 = Rl[j, 0, 0], Rl[j, 0, 1], Rl[j, 0, 2]
    l10, l11, l12 = Rl[j, 1, 0], Rl[j, 1, 1], Rl[j, 1, 2]
    l20, l21, l22 = Rl[j, 2, 0], Rl[j, 2, 1], Rl[j, 2, 2]
    p0, p1, p2 = pos[p, 0], pos[p, 1], pos[p, 2]
    pos[j, 0] = p0 + r00 * o0 + r01 * o1 + r02 * o2
    pos[j, 1] = p1 + r10 * o0 + r11 * o1 + r12 * o2
    pos[j, 2] = p2 + r20 * o0 + r21 * o1 + r22 * o2
    Rw[j, 0, 0] = r00 * l00 + r01 * l10 + r02 * l20
    Rw[j, 0, 1] = r00 * l01 + r01 * l11 + r02 * l21
    Rw[j, 0, 2] = r00 * l02 + r01 * l12 + r02 * l22
    Rw[j, 1, 0] = r10 * l00 + r11 * l10 + r12 * l20
    Rw[j, 1, 1] = r10 * l01 + r11 * l11 + r12 * l21
    Rw[j, 1, 2] = r10 * l02 + r11 * l12 + r12 * l22
    Rw[j, 2, 0] = r20 * l00 + r21 * l10 + r22 * l20
    Rw[j, 2, 1] = r20 * l01 + r21 * l11 + r22 * l21
    Rw[j, 2, 2] = r20 * l02 + r21 * l12 + r22 * l22


@njit(cache=True)
def fk_into(parents: np.ndarray, offsets: np.ndarray, root_pos: np.ndarray, Rl: np.ndarray,
            pos: np.ndarray, Rw: np.ndarray) -> None:
    """World positions pos (J, 3) and rotations Rw (J, 3, 3) from local rotations Rl."""
    for a in range(3):
        pos[0, a] = root_pos[a]
        for b in range(3):
            Rw[0, a, b] = Rl[0, a, b]
    for j in range(1, parents.shape[0]):
        fk_joint_into(j, parents[j], offsets, Rl, pos, Rw)


@njit(cache=True)
def pose_into(q: np.ndarray, root_pos: np.ndarray, parents: np.ndarray, offsets: np.ndarray,
              Rl: np.ndarray, pos: np.ndarray, Rw: np.ndarray) -> None:
    """``quats_to_mats`` of the wxyz quaternions q (J, 4) into Rl, then ``fk_into`` at root_pos
    (3,) m into pos / Rw: a frame's pose in one call."""
    quats_to_mats(q, Rl)
    fk_into(parents, offsets, root_pos, Rl, pos, Rw)


class KinematicModel:
    """Rest data of a skeleton cached for the hot path (arrays in numba-friendly dtypes).

    ``ancestor[a, j]`` is True when joint a is j or one of its ancestors (a rotation of a moves
    j); ``rest_pos`` (J, 3) are the joint positions with identity rotations. Full-body FK in
    numba costs ~1 us, so the solver recomputes it per evaluation instead of caching chains.
    """

    def __init__(self, skeleton: Skeleton) -> None:
        self.skeleton = skeleton
        self.parents = np.ascontiguousarray(skeleton.parents, dtype=np.int64)
        self.offsets = np.ascontiguousarray(skeleton.offsets, dtype=np.float64)
        J = skeleton.n_joints
        self.n_joints = J
        anc = np.zeros((J, J), dtype=np.bool_)
        for j in range(J):
            a = j
            while a >= 0:
                anc[a, j] = True
                a = int(self.parents[a])
        self.ancestor = anc
        self.chain = Chain(self.parents, self.offsets, anc)
        self.chain_t = tuple(self.chain)  # as compiled callers take it (a plain tuple)
        # Rest-pose world positions (identity rotations): for tips and limb lengths.
        self.rest_pos = np.zeros((J, 3))
        for j in range(1, J):
            self.rest_pos[j] = self.rest_pos[self.parents[j]] + self.offsets[j]

    def rest_end_sites(self) -> dict[int, np.ndarray]:
        """World rest positions of the End Sites, keyed by owning joint."""
        return {j: self.rest_pos[j] + np.asarray(o, float)
                for j, o in self.skeleton.end_sites.items()}

    def tip_of(self, j: int) -> tuple[int, np.ndarray] | None:
        """(joint, local offset) of the contact tip of end effector j, or None if it has none.

        The tip is the End Site farthest (at rest) from j among j and its descendants; it is
        returned as the owning joint and the End Site offset in that joint's frame, so its world
        position is pos[owner] + Rw[owner] @ offset under any pose.
        """
        best, best_d = None, 0.0
        for owner, p in self.rest_end_sites().items():
            if self.ancestor[j, owner]:
                d = float(np.linalg.norm(p - self.rest_pos[j]))
                if d > best_d:
                    best, best_d = owner, d
        if best is None:
            return None
        return best, np.asarray(self.skeleton.end_sites[best], float).copy()

    def limb_length(self, ball: int, end: int) -> float:
        """Straight length (m) from ball joint to end effector: sum of the bones between."""
        total, j = 0.0, end
        while j != ball:
            if j < 0:
                raise ValueError(f"joint {end} is not below joint {ball}")
            total += float(np.linalg.norm(self.offsets[j]))
            j = int(self.parents[j])
        return total
