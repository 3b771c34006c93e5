"""The solver's preallocated paths (issue 17) give the numbers of the allocating one.

``solve_limbs`` reuses ``LimbWork`` and starts each limb from the FK already in its output
buffers; ``pose_at`` recomputes only the joints the terms read (``term_joints``). Here both are
held to ``solve_stage`` limb by limb (a fresh start pose and its full FK per limb), bit for bit.
"""

from __future__ import annotations

import numpy as np

from adapter import solver as S
from adapter.kinematics import KinematicModel, fk_into
from adapter.motion.rotations import rotvec_to_mat
from adapter.motion.skeleton import Skeleton
from adapter.residuals import moved_joints, term_joints

# root 0, spine 1; left arm 2-3-4 (+ finger 5), right arm 6-7-8; left leg 9-10-11, right 12-13-14
PARENTS = np.array([-1, 0, 1, 2, 3, 4, 1, 6, 7, 0, 9, 10, 0, 12, 13])
OFFSETS = np.array([[0, 0, 0], [0, 0, 0.3], [0.15, 0, 0.2], [0.3, 0, 0], [0.25, 0, 0],
                    [0.08, 0, 0], [-0.15, 0, 0.2], [-0.3, 0, 0], [-0.25, 0, 0], [0.1, 0, -0.05],
                    [0, 0, -0.45], [0, 0, -0.42], [-0.1, 0, -0.05], [0, 0, -0.45], [0, 0, -0.42]],
                   float)
LIMBS = np.array([[2, 3], [6, 7], [9, 10], [12, 13]], dtype=np.int64)
EFFECTORS = np.array([4, 8, 11, 14], dtype=np.int64)


def _skeleton() -> Skeleton:
    return Skeleton(tuple(f"j{i}" for i in range(len(PARENTS))), PARENTS, OFFSETS)


def test_term_joints_known_answer() -> None:
    """Joints moved by x that a term reads: below the varied joint and above a term joint."""
    km = KinematicModel(_skeleton())
    e = np.zeros(0, dtype=np.int64)
    one = np.array([4], dtype=np.int64)
    # rotating the left shoulder (2) moves 2, 3, 4, 5; a term on the hand (4) reads 0..4
    assert moved_joints(km.ancestor, np.array([2])).tolist() == [2, 3, 4, 5]
    assert term_joints(km.ancestor, np.array([2, 3]), False, one, e, e).tolist() == [2, 3, 4]
    # the root translation moves everything: the terms read the chains to the hand and the hip
    assert term_joints(km.ancestor, e, True, one, np.array([9]), e).tolist() == [0, 1, 2, 3, 4, 9]
    assert term_joints(km.ancestor, np.array([9]), False, one, e, e).tolist() == []


def test_solve_limbs_equals_a_fresh_solve_per_limb() -> None:
    """Warm starts, an idle limb, one solved for its middle-joint term alone: the same x, the
    same pose, and out.pos/Rw the full FK of the solved rotations."""
    km = KinematicModel(_skeleton())
    J = km.n_joints
    rng = np.random.default_rng(17)
    Rl0 = rotvec_to_mat(0.3 * rng.normal(size=(J, 3)))
    root = np.array([0.2, -0.1, 0.95])
    pos0, Rw0 = np.empty((J, 3)), np.empty((J, 3, 3))
    fk_into(km.parents, km.offsets, root, Rl0, pos0, Rw0)
    targets = np.stack([pos0[EFFECTORS] + 0.1 * rng.normal(size=(4, 3)),
                        pos0[EFFECTORS] + 0.05 * rng.normal(size=(4, 3))], axis=1)
    sw = np.array([[3.0, 1.0], [2.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    active = np.array([True, True, False, False])
    mid_target = pos0[LIMBS[:, 1]] + 0.05
    mid_sw = np.array([0.0, 1.0, 0.0, 2.0])  # limb 3: solved for its knee term only
    x_prev = 0.05 * rng.normal(size=(4, 6))
    x_prev[2] = 0.0
    pose_sw, tmp, lm = 0.01, 0.5, S.LMSettings(20, 1e-12)

    x = x_prev.copy()
    Rl, pos, Rw = Rl0.copy(), pos0.copy(), Rw0.copy()
    info = np.zeros((4, 3))
    limbs = S.LimbTerms(LIMBS, EFFECTORS, targets, sw, active, mid_target, mid_sw)
    S.solve_limbs(km.chain, root, limbs, pose_sw, tmp, x, x_prev, lm,
                  S.limb_work(km.chain, LIMBS, EFFECTORS), S.PoseBuffers(Rl, pos, Rw, np.zeros(3)),
                  info)

    ref_x, ref_Rl = np.zeros((4, 6)), Rl0.copy()
    ref_pos, ref_Rw, ref_info = np.empty((J, 3)), np.empty((J, 3, 3)), np.zeros((4, 3))
    for k in range(4):
        if not (active[k] or mid_sw[k] > 0):
            continue
        xk, inf = x_prev[k].copy(), np.zeros(3)
        start = ref_Rl.copy()
        pts = S.PointTerms(np.array([EFFECTORS[k], EFFECTORS[k], LIMBS[k, 1]]),
                           np.stack([targets[k, 0], targets[k, 1], mid_target[k]]),
                           np.array([sw[k, 0], sw[k, 1], mid_sw[k]]))
        no_reach = S.ReachTerms(np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0),
                                np.zeros(0))
        S.solve_stage(km.chain, S.Unknowns(root, start, LIMBS[k], False), pts, no_reach,
                      S.Regularisation(pose_sw, tmp, x_prev[k].copy()), lm, xk,
                      S.PoseBuffers(ref_Rl, ref_pos, ref_Rw, inf))
        ref_x[k], ref_info[k] = xk, inf

    assert np.array_equal(x, ref_x) and np.array_equal(info, ref_info)
    assert np.array_equal(Rl, ref_Rl) and np.array_equal(pos, ref_pos)
    assert np.array_equal(Rw, ref_Rw)
    assert np.all(x[2] == 0.0) and np.any(x[3] != 0.0) and info[:, 0].sum() > 0
    fk_pos, fk_Rw = np.empty((J, 3)), np.empty((J, 3, 3))
    fk_into(km.parents, km.offsets, root, Rl, fk_pos, fk_Rw)
    assert np.array_equal(pos, fk_pos) and np.array_equal(Rw, fk_Rw)
    # the solve moved the hands toward their targets
    assert np.linalg.norm(pos[4] - targets[0, 0]) < np.linalg.norm(pos0[4] - targets[0, 0])
