"""Static poses tried against the real furniture: where to stand to touch a top, how to sit.

A candidate is one frame of PoseTargets (feet planted, pelvis height and lean, hand targets);
``StaticPoses.measure`` solves a batch of candidates with the generator's IK and measures them
with the MuJoCo probe (the bench's judge, bench.probe.probe): the depth of every body geom in
every object and how far each hand falls short of its target. The interactions then keep the
cheapest candidate whose legs, feet and trunk are clear of the furniture, so standing at a solid
counter keeps the knees out of it and a high stool is sat on with the thighs clear of its edge.

Glossary: N candidates; ``heading`` (N,) rad; ``feet_xy`` (N, 2) m, the midpoint of the feet.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion, fk
from bench.motion_gen.legs import rolled_ankle
from bench.motion_gen.pose import Poser, PoseTargets
from bench.motion_gen.profiles import left_of
from bench.motion_gen.skeletons import ANKLE_HEIGHT
from bench.probe.cache import probe_for

FREE_HAND_REL = (0.025, 0.02, -0.52)  # m, a hanging hand's wrist from the shoulder (body frame)


@dataclass(frozen=True)
class PoseBatch:
    """Inputs of N static candidate poses (arrays over N)."""

    pelvis: np.ndarray  # (N, 3)
    heading: np.ndarray  # (N,)
    lean: np.ndarray  # (N,)
    ankle: np.ndarray  # (N, 2, 3)
    foot_pitch: np.ndarray  # (N, 2)
    hand_world: np.ndarray  # (N, 2, 3)
    hand_w: np.ndarray  # (N, 2)


@dataclass(frozen=True)
class PoseCheck:
    """What the probe found: ``depth`` (N, G) deepest penetration of each body geom into any
    furniture (m), ``geom_joint`` (G,) the joint of each geom, ``hand_miss`` (N, 2) m from each
    hand's wrist to its target (0 for a free hand), ``joint_pos`` (N, J, 3)."""

    depth: np.ndarray
    geom_joint: np.ndarray
    hand_miss: np.ndarray
    joint_pos: np.ndarray
    key_dist: np.ndarray  # (N, 5, n_objects) probe distances of root, hands, feet
    object_names: tuple[str, ...]

    def clear(self, allowed_joints: set[int], tol: float = 0.002) -> np.ndarray:
        """(N,) True where no geom outside ``allowed_joints`` is deeper than ``tol`` (m)."""
        if not allowed_joints:
            return (self.depth <= tol).all(axis=1)
        other = ~np.isin(self.geom_joint, list(allowed_joints))
        return (self.depth[:, other] <= tol).all(axis=1)


class StaticPoses:
    """Solves and probes candidate poses for one scene and skeleton."""

    def __init__(self, scene: Any, poser: Poser) -> None:
        self.scene, self.poser = scene, poser
        self.sk = poser.sk

    def batch(self, feet_xy: np.ndarray, heading: np.ndarray, pelvis_xy: np.ndarray,
              z: np.ndarray, lean: np.ndarray, half_width: float,
              ankle_z: np.ndarray | None = None, foot_pitch: np.ndarray | None = None,
              hand_world: np.ndarray | None = None, hand_w: np.ndarray | None = None
              ) -> PoseBatch:
        """A PoseBatch with the feet side by side ``half_width`` (m) either side of ``feet_xy``."""
        n = len(heading)
        lat = left_of(heading)
        ankle = np.zeros((n, 2, 3))
        ankle[:, 0, :2] = feet_xy + lat * half_width
        ankle[:, 1, :2] = feet_xy - lat * half_width
        ankle[:, :, 2] = (np.full((n, 1), ANKLE_HEIGHT) if ankle_z is None
                          else np.asarray(ankle_z, float).reshape(n, -1))
        pelvis = np.concatenate([pelvis_xy, np.asarray(z, float).reshape(n, 1)], axis=1)
        return PoseBatch(pelvis, np.asarray(heading, float), np.asarray(lean, float), ankle,
                         np.zeros((n, 2)) if foot_pitch is None else foot_pitch,
                         np.zeros((n, 2, 3)) if hand_world is None else hand_world,
                         np.zeros((n, 2)) if hand_w is None else hand_w)

    def measure(self, b: PoseBatch) -> PoseCheck:
        """Solve the batch (the generator's IK) and probe it in the scene."""
        n = len(b.heading)
        hand_rel = np.zeros((n, 2, 3))
        for s, side in ((0, 1.0), (1, -1.0)):
            hand_rel[:, s] = (FREE_HAND_REL[0] * side, FREE_HAND_REL[1], FREE_HAND_REL[2])
        ankle = rolled_ankle(b.ankle, b.heading[:, None].repeat(2, 1), b.foot_pitch)
        t = PoseTargets(b.pelvis, b.heading, b.lean, ankle, b.heading[:, None].repeat(2, 1),
                        b.foot_pitch, hand_rel, b.hand_world, b.hand_w, np.zeros(n))
        quats, root = self.poser.solve(t)
        motion = Motion(self.sk, 120.0, root, quats, "candidates")
        res = probe_for(self.scene, self.sk, roles_for(self.sk)).measure_motion(motion)
        depth = res.depth[:, :, 1:].max(axis=2) if res.depth.shape[2] > 1 else \
            np.zeros(res.depth.shape[:2])
        pos, _ = fk(self.sk, root, quats)
        hands = pos[:, list(self.poser.rig.hand)]
        miss = np.where(b.hand_w > 0.5, np.linalg.norm(hands - b.hand_world, axis=-1), 0.0)
        return PoseCheck(depth, np.asarray(res.geom_joint), miss, pos, res.key_dist,
                         tuple(res.object_names))

    def subtree(self, j: int) -> set[int]:
        """Joint ``j`` and every joint below it."""
        out, stack = set(), [j]
        while stack:
            i = stack.pop()
            out.add(i)
            stack.extend(self.sk.children(i))
        return out

    def first_ok(self, grid: np.ndarray, cost: np.ndarray, check: Any, chunk: int = 48
                 ) -> int | None:
        """Index into ``grid`` (N, k) of the cheapest row ``check(rows) -> (n,) bool`` accepts,
        trying rows in order of ``cost`` (N,) a chunk at a time; None if no row passes."""
        order = np.argsort(cost, kind="stable")
        for a in range(0, len(order), chunk):
            idx = order[a:a + chunk]
            ok = np.asarray(check(grid[idx]), bool)
            if ok.any():
                return int(idx[int(np.argmax(ok))])
        return None

    def arm_joints(self, s: int) -> set[int]:
        """Joints of arm ``s`` (0 left, 1 right) from the shoulder down (fingers included)."""
        r = self.poser.rig
        out, stack = set(), [r.elbow[s]]
        while stack:
            j = stack.pop()
            out.add(j)
            stack.extend(self.sk.children(j))
        return out
