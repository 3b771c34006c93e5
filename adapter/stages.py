"""The three optimisation stages of Sec. 7: which terms each has, with which weights.

Each stage is a call of the LM solver (adapter.solver) on a displacement map of the pose it
starts from (Eq. 11): 7.1 the root position (Eq. 13-18), 7.2 the spine (Eq. 19-22), 7.3 each
limb on its two joints (Eq. 23-26). This module wires the targets of Sec. 5 and the importance
omega of Sec. 6 into the solver's point, reach and pose terms; the solver knows nothing of the
paper's energies.

Glossary: ``omega`` (5,) importance of the key joints in KEY_JOINTS order (root, lhand, rhand,
lfoot, rfoot); ``targets_P`` / ``targets_O`` (5, 3) their targets by the floor map F_P and by the
object map F_O of the closest object (Sec. 5.2); ``tmp`` the square-root weight of the temporal
term (beyond the paper, 0 = paper); ``Rl`` local rotations (J, 3, 3), ``Rw`` world rotations,
``pos`` world positions (J, 3) m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adapter.config import AdapterConfig
from adapter.kinematics import KinematicModel, fk_into
from adapter.solver import (
    LimbTerms,
    LMSettings,
    PointTerms,
    PoseBuffers,
    ReachTerms,
    Regularisation,
    Unknowns,
    solve_limbs,
    solve_stage,
)
from adapter.targets import forward_axis_local

LIMB_NAMES = ("lhand", "rhand", "lfoot", "rfoot")  # limbs named by their end effector


@dataclass(frozen=True)
class BodyJoints:
    """The joints the stages work on, from the roles and the rest pose (built once).

    ``key`` (5,) the key joints; ``points`` (11,) the body points of the closest-object test (key
    joints first, then knees, elbows, top of the spine, head); ``fwd_local`` (3,) the pelvis
    forward axis in the root frame; ``arm_len`` / ``leg_len`` (2,) m (left, right);
    ``spine_vars`` the root and spine joints of Sec. 7.2; ``limb_joints`` (4, 2) the ball and
    middle joint of each limb and ``effectors`` (4,) its hand or foot, in LIMB_NAMES order;
    ``reach_base`` (6,) the joints the Eq. 17 reaches start from (shoulders, hips, hips).
    """

    root: int
    key: np.ndarray
    points: np.ndarray
    fwd_local: np.ndarray
    arm_len: np.ndarray
    leg_len: np.ndarray
    spine_vars: np.ndarray
    limb_joints: np.ndarray
    effectors: np.ndarray
    reach_base: np.ndarray

    @classmethod
    def from_roles(cls, km: KinematicModel, r) -> BodyJoints:
        key = np.array(r.key_joints(), dtype=np.int64)
        extra = [r.knee[0], r.knee[1], r.elbow[0], r.elbow[1], r.spine[-1], r.head]
        return cls(
            root=int(r.root),
            key=key,
            points=np.concatenate([key, np.array(extra, dtype=np.int64)]),
            fwd_local=forward_axis_local(km.rest_pos[r.hip[0]], km.rest_pos[r.hip[1]]),
            arm_len=np.array([km.limb_length(r.shoulder[s], r.hand[s]) for s in (0, 1)]),
            leg_len=np.array([km.limb_length(r.hip[s], r.foot[s]) for s in (0, 1)]),
            spine_vars=np.array([r.root, *r.spine], dtype=np.int64),
            limb_joints=np.array([[r.shoulder[0], r.elbow[0]], [r.shoulder[1], r.elbow[1]],
                                  [r.hip[0], r.knee[0]], [r.hip[1], r.knee[1]]], dtype=np.int64),
            effectors=np.array([r.hand[0], r.hand[1], r.foot[0], r.foot[1]], dtype=np.int64),
            reach_base=np.array([r.shoulder[0], r.shoulder[1], r.hip[0], r.hip[1], r.hip[0],
                                 r.hip[1]], dtype=np.int64),
        )


class Workspace:
    """Preallocated per-frame buffers and the warm starts of the stages (nothing big per frame).

    User pose: ``Rl_user``, ``pos_user``, ``Rw_user``; M_init's local rotations ``Rl_init``; the
    avatar pose being solved ``Rl``, ``pos``, ``Rw`` (its FK), scratch ``Rl_b`` and the pose before
    the limb stage ``Rl_pre``; solver info (3,). Warm starts (the previous frame's solutions):
    ``x_root`` (3,), ``x_spine`` (3 per spine variable), ``x_limb`` (4, 6), the limb clearance
    correction ``x_clear`` (4, 6) (adapter.clearance); the limb stage's
    ``limb_targets`` (4, 2, 3), ``limb_sw`` (4, 2), ``limb_active`` (4,), ``limb_info`` (4, 3).
    ``out`` / ``out_limb`` name the solver's output buffers (Rl, pos, Rw, info / scratch info).
    """

    def __init__(self, n_joints: int, n_spine_vars: int) -> None:
        J = n_joints
        self.Rl_user = np.empty((J, 3, 3))
        self.pos_user = np.empty((J, 3))
        self.Rw_user = np.empty((J, 3, 3))
        self.Rl_init = np.empty((J, 3, 3))
        self.Rl = np.empty((J, 3, 3))
        self.Rl_b = np.empty((J, 3, 3))
        self.Rl_pre = np.empty((J, 3, 3))
        self.pos = np.empty((J, 3))
        self.Rw = np.empty((J, 3, 3))
        self.info = np.zeros(3)
        self.limb_targets = np.zeros((4, 2, 3))
        self.limb_sw = np.zeros((4, 2))
        self.limb_active = np.zeros(4, dtype=np.bool_)
        self.limb_info = np.zeros((4, 3))
        self.empty_i = np.zeros(0, dtype=np.int64)
        self.empty_v = np.zeros(0)
        self.empty_p = np.zeros((0, 3))
        self.x_root = np.zeros(3)
        self.x_spine = np.zeros(3 * n_spine_vars)
        self.x_limb = np.zeros((4, 6))
        self.x_clear = np.zeros((4, 6))  # limb clearance correction (adapter.clearance)
        self.clear_started = False  # a clearance pass ran since the last reset (rate limit on)
        self.out = PoseBuffers(self.Rl, self.pos, self.Rw, self.info)
        self.out_limb = PoseBuffers(self.Rl, self.pos, self.Rw, np.zeros(3))

    def clear_warm_starts(self) -> None:
        """Forget the previous frame's solutions (a new stream, or a teleport accepted)."""
        self.x_root[:] = 0.0
        self.x_spine[:] = 0.0
        self.x_limb[:] = 0.0
        self.x_clear[:] = 0.0
        self.clear_started = False


def temporal_sw(cfg: AdapterConfig, dt: float) -> float:
    """Square-root weight of the temporal term (beyond the paper): sqrt(w_t) / dt, 0 = paper."""
    return math.sqrt(cfg.temporal_weight) / dt if cfg.temporal_weight > 0 else 0.0


def initial_pose(ws: Workspace, root: int, yaw: float) -> np.ndarray:
    """M_init (Sec. 7): the user's local rotations with the root yaw-rotated, into ws.Rl_init.

    Returns Rz (3, 3), the rotation about +z by ``yaw`` (rad).
    """
    ws.Rl_init[:] = ws.Rl_user
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ws.Rl_init[root] = Rz @ ws.Rl_user[root]
    return Rz


def root_stage(cfg: AdapterConfig, km: KinematicModel, joints: BodyJoints, ws: Workspace,
               omega: np.ndarray, targets_P: np.ndarray, targets_O: np.ndarray,
               root_init: np.ndarray, tmp: float) -> tuple[np.ndarray, tuple[float, float], int]:
    """7.1: 1.5 E_g + 1.5 E_o + 1.0 E_r over the root translation u0 (Eq. 13-18).

    E_g pulls the root to its F_P target with weight lambda_g (1 - omega_root), E_o to its F_O
    target with lambda_o omega_root; E_r keeps each hand and foot target in reach of its limb
    (F_O targets weighted by omega, the feet's F_P targets by 1 - omega). Returns the solved
    root position, (energy before, after) and the LM iterations; ws.Rl/pos/Rw hold the pose.
    """
    use_o = 1.0 if cfg.use_Eo else 0.0
    w_root = omega[0]
    pt_joint = np.array([joints.root, joints.root], dtype=np.int64)
    pt_target = np.stack([targets_P[0], targets_O[0]])
    pt_sw = np.sqrt([cfg.lambda_g * (1.0 - w_root), use_o * cfg.lambda_o_root * w_root])
    lr = cfg.lambda_r if cfg.use_Er else 0.0
    rc_target = np.stack([targets_O[1], targets_O[2], targets_O[3], targets_O[4], targets_P[3],
                          targets_P[4]])
    rc_len = np.array([joints.arm_len[0], joints.arm_len[1], joints.leg_len[0], joints.leg_len[1],
                       joints.leg_len[0], joints.leg_len[1]])
    rc_sw = np.sqrt(lr * np.array([omega[1], omega[2], omega[3], omega[4],
                                   1.0 - omega[3], 1.0 - omega[4]]))
    x_prev = ws.x_root.copy()
    solve_stage(km.chain, Unknowns(root_init, ws.Rl_init, ws.empty_i, True),
                PointTerms(pt_joint, pt_target, pt_sw),
                ReachTerms(joints.reach_base, rc_target, rc_len, rc_sw),
                Regularisation(0.0, tmp, x_prev), LMSettings(cfg.max_iter_root, cfg.solver_tol),
                ws.x_root, ws.out)
    info = ws.info
    return root_init + ws.x_root, (float(info[1]), float(info[2])), int(info[0])


def spine_stage(cfg: AdapterConfig, km: KinematicModel, joints: BodyJoints, ws: Workspace,
                omega: np.ndarray, targets_O: np.ndarray, root1: np.ndarray, tmp: float
                ) -> tuple[tuple[float, float], int]:
    """7.2: 1.0 E_S + 1e-4 E_P over the root and spine rotations (Eq. 19-22).

    E_S brings each shoulder within an arm's length of its hand's F_O target, weight
    lambda_s omega_hand. Skipped (M_init kept) when no hand matters and no warm start is to be
    left. Returns (energy before, after) and the LM iterations; ws.Rl holds the pose.
    """
    ls = cfg.lambda_s if cfg.use_ES else 0.0
    rc_sw_s = np.sqrt(ls * omega[1:3])
    # beyond the paper (keep_user_pose): a pose term fading in as the hands leave objects,
    # so the spine returns continuously (with 1e-4 alone any omega > ~1e-3 bends it fully)
    keep = (1.0 - float(np.max(omega[1:3]))) if cfg.keep_user_pose else 0.0
    lp_spine = cfg.lambda_p_spine + cfg.lambda_keep_spine * keep
    if not (np.any(rc_sw_s > 0) or (tmp > 0 and np.any(ws.x_spine != 0))):
        ws.x_spine[:] = 0.0
        ws.Rl[:] = ws.Rl_init
        return (0.0, 0.0), 0
    x_prev = ws.x_spine.copy()
    solve_stage(km.chain, Unknowns(root1, ws.Rl_init, joints.spine_vars, False),
                PointTerms(ws.empty_i, ws.empty_p, ws.empty_v),
                ReachTerms(joints.reach_base[:2], np.stack([targets_O[1], targets_O[2]]),
                           joints.arm_len, rc_sw_s),
                Regularisation(math.sqrt(lp_spine), tmp, x_prev),
                LMSettings(cfg.max_iter_spine, cfg.solver_tol), ws.x_spine, ws.out)
    return (float(ws.info[1]), float(ws.info[2])), int(ws.info[0])


def limb_stage(cfg: AdapterConfig, km: KinematicModel, joints: BodyJoints, ws: Workspace,
               omega: np.ndarray, targets_P: np.ndarray, targets_O: np.ndarray,
               root1: np.ndarray, tmp: float) -> tuple[tuple[float, float], int, np.ndarray]:
    """7.3: 10 E_o + 10 E_f + 1e-5 E_P, each limb on its two joints (Eq. 23-26).

    E_o pulls the end effector to its F_O target (weight lambda_o omega), E_f a foot to its F_P
    target (lambda_f (1 - omega)). Returns (energy before, after), the LM iterations summed over
    the limbs, and the warm starts the stage began from (the clearance pass reuses them).
    ws.Rl/pos/Rw hold the solved pose; the limb terms stay in ws.limb_targets/limb_sw.
    """
    use_o = 1.0 if cfg.use_Eo else 0.0
    reg = math.sqrt(cfg.lambda_p_limb)
    fk_into(km.parents, km.offsets, root1, ws.Rl, ws.pos, ws.Rw)
    tgt, sw, active = ws.limb_targets, ws.limb_sw, ws.limb_active
    for k, eff in enumerate(joints.effectors):
        w = omega[k + 1]
        tgt[k, 0] = targets_O[k + 1]
        wo = use_o * cfg.lambda_o_limb * w
        if k >= 2:
            wf = cfg.lambda_f * (1.0 - w) if cfg.use_Ef else 0.0
            tgt[k, 1] = targets_P[k + 1]
        else:
            # beyond the paper (keep_user_pose): the arm's analogue of E_f, the hand where
            # the placed user pose has it, weight (1 - omega): the paper's arm minimiser
            # does not depend on omega (E_P = 1e-5 only), so the hand snaps back at omega 0
            wf = cfg.lambda_f * (1.0 - w) if cfg.keep_user_pose else 0.0
            tgt[k, 1] = ws.pos[eff]
        sw[k, 0], sw[k, 1] = math.sqrt(wo), math.sqrt(wf)
        active[k] = wo > 0 or wf > 0 or (tmp > 0 and bool(np.any(ws.x_limb[k] != 0)))
    linfo = ws.limb_info
    x_limb_prev = ws.x_limb.copy()
    solve_limbs(km.chain, root1, LimbTerms(joints.limb_joints, joints.effectors, tgt, sw, active),
                reg, tmp, ws.x_limb, x_limb_prev, LMSettings(cfg.max_iter_limb, cfg.solver_tol),
                ws.Rl_b, ws.out_limb, linfo)
    fk_into(km.parents, km.offsets, root1, ws.Rl, ws.pos, ws.Rw)
    energy = (float(linfo[:, 1].sum()), float(linfo[:, 2].sum()))
    return energy, int(linfo[:, 0].sum()), x_limb_prev


def keep_effector_orientation(km: KinematicModel, joints: BodyJoints, ws: Workspace, Rz: np.ndarray,
                              root1: np.ndarray) -> None:
    """Hands and feet keep their world orientation in M_init (beyond the paper).

    The user's, yaw-rotated by Rz, instead of their local rotation, so a sole flat on the
    floor stays flat when the IK bends the shin (config.keep_effector_orientation).
    """
    for e in joints.effectors:
        p = int(km.parents[e])
        ws.Rl[e] = ws.Rw[p].T @ (Rz @ ws.Rw_user[e])
    fk_into(km.parents, km.offsets, root1, ws.Rl, ws.pos, ws.Rw)
