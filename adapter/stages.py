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
from typing import Any

import numpy as np
from numba import njit

from adapter.config import AdapterConfig
from adapter.kinematics import KinematicModel, fk_into
from adapter.solver import PoseBuffers, limb_work, no_clearance, solve_limbs_t, solve_lm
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
    ``reach_base`` (6,) the joints the Eq. 17 reaches start from (shoulders, hips, hips) and
    ``reach_len`` (6,) m their limbs' lengths.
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
    reach_len: np.ndarray

    @classmethod
    def from_roles(cls, km: KinematicModel, r) -> BodyJoints:
        key = np.array(r.key_joints(), dtype=np.int64)
        arm = np.array([km.limb_length(r.shoulder[s], r.hand[s]) for s in (0, 1)])
        leg = np.array([km.limb_length(r.hip[s], r.foot[s]) for s in (0, 1)])
        extra = [r.knee[0], r.knee[1], r.elbow[0], r.elbow[1], r.spine[-1], r.head]
        return cls(
            root=int(r.root),
            key=key,
            points=np.concatenate([key, np.array(extra, dtype=np.int64)]),
            fwd_local=forward_axis_local(km.rest_pos[r.hip[0]], km.rest_pos[r.hip[1]]),
            arm_len=arm,
            leg_len=leg,
            spine_vars=np.array([r.root, *r.spine], dtype=np.int64),
            limb_joints=np.array([[r.shoulder[0], r.elbow[0]], [r.shoulder[1], r.elbow[1]],
                                  [r.hip[0], r.knee[0]], [r.hip[1], r.knee[1]]], dtype=np.int64),
            effectors=np.array([r.hand[0], r.hand[1], r.foot[0], r.foot[1]], dtype=np.int64),
            reach_base=np.array([r.shoulder[0], r.shoulder[1], r.hip[0], r.hip[1], r.hip[0],
                                 r.hip[1]], dtype=np.int64),
            reach_len=np.concatenate([arm, leg, leg]),
        )


class Workspace:
    """Preallocated per-frame buffers and the warm starts of the stages (nothing big per frame).

    User pose: ``Rl_user``, ``pos_user``, ``Rw_user``; M_init's local rotations ``Rl_init``; the
    avatar pose being solved ``Rl``, ``pos``, ``Rw`` (its FK), scratch ``Rl_b`` and the pose before
    the limb stage ``Rl_pre``; solver info (3,). Warm starts (the previous frame's solutions):
    ``x_root`` (3,), ``x_spine`` (3 per spine variable), ``x_limb`` (4, 6), the limb clearance
    correction ``x_clear`` (4, 6) (adapter.clearance); the limb stage's
    ``limb_targets`` (4, 2, 3), ``limb_sw`` (4, 2), ``mid_target`` (4, 3), ``mid_sw`` (4,),
    ``limb_active`` (4,), ``limb_info`` (4, 3), ``limb_total`` (3,) (its sum over the limbs),
    ``x_limb_prev`` (4, 6) (the warm starts the limb stage began from) and ``limb_work`` (the
    limb solver's work arrays packed in two buffers, adapter.solver.limb_work).
    ``out`` / ``out_limb`` name the solver's output buffers (Rl, pos, Rw, info / scratch info);
    ``Rz`` (3, 3) the yaw of M_init, ``root1`` (3,) the root stage's solution (m).
    """

    def __init__(self, km: KinematicModel, joints: BodyJoints) -> None:
        J = km.n_joints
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
        self.mid_target = np.zeros((4, 3))  # the middle joints' terms (adapter.limb_targets)
        self.mid_sw = np.zeros(4)
        self.limb_info = np.zeros((4, 3))
        self.empty_i = np.zeros(0, dtype=np.int64)
        self.empty_v = np.zeros(0)
        self.empty_p = np.zeros((0, 3))
        self.x_root = np.zeros(3)
        self.x_spine = np.zeros(3 * len(joints.spine_vars))
        self.x_limb = np.zeros((4, 6))
        self.x_limb_prev = np.zeros((4, 6))  # the limb stage's warm starts (previous frame)
        self.x_clear = np.zeros((4, 6))  # limb clearance correction (adapter.clearance)
        self.clear_started = False  # a clearance pass ran since the last reset (rate limit on)
        self.Rz = np.eye(3)  # the yaw rotation of M_init (initial_pose)
        self.root1 = np.zeros(3)  # the root position solved by the root stage
        self.out = PoseBuffers(self.Rl, self.pos, self.Rw, self.info)
        self.out_limb = PoseBuffers(self.Rl, self.pos, self.Rw, np.zeros(3))
        self.out_limb_t = tuple(self.out_limb)
        self.out_t = tuple(self.out)  # as the compiled stages take it (plain tuple: fast dispatch)
        # solve_limbs' work arrays (allocated here once)
        self.limb_work = limb_work(km.chain, joints.limb_joints, joints.effectors)
        self.limb_total = np.zeros(3)  # the limb stage's info summed over the limbs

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

    Returns Rz (3, 3) (ws.Rz), the rotation about +z by ``yaw`` (rad).
    """
    _initial_pose_into(ws.Rl_user, root, yaw, ws.Rl_init, ws.Rz)
    return ws.Rz


@njit(cache=True)
def _initial_pose_into(Rl_user, root, yaw, Rl_init, Rz):
    """Rl_init = Rl_user with Rl_init[root] = Rz(yaw) Rl_user[root]; Rz (3, 3) filled."""
    d, s = Rl_init.reshape(-1), Rl_user.reshape(-1)
    for i in range(d.shape[0]):
        d[i] = s[i]
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rz[0, 0], Rz[0, 1], Rz[0, 2] = cy, -sy, 0.0
    Rz[1, 0], Rz[1, 1], Rz[1, 2] = sy, cy, 0.0
    Rz[2, 0], Rz[2, 1], Rz[2, 2] = 0.0, 0.0, 1.0
    for a in range(3):
        for b in range(3):
            Rl_init[root, a, b] = (Rz[a, 0] * Rl_user[root, 0, b] + Rz[a, 1] * Rl_user[root, 1, b]
                                   + Rz[a, 2] * Rl_user[root, 2, b])


def root_stage(cfg: AdapterConfig, km: KinematicModel, joints: BodyJoints, ws: Workspace,
               omega: np.ndarray, targets_P: np.ndarray, targets_O: np.ndarray,
               root_init: np.ndarray, tmp: float) -> tuple[np.ndarray, tuple[float, float], int]:
    """7.1: 1.5 E_g + 1.5 E_o + 1.0 E_r over the root translation u0 (Eq. 13-18).

    E_g pulls the root to its F_P target with weight lambda_g (1 - omega_root), E_o to its F_O
    target with lambda_o omega_root; E_r keeps each hand and foot target in reach of its limb
    (F_O targets weighted by omega, the feet's F_P targets by (1 - omega) times
    ``reach_walking_feet``). Returns the solved
    root position (ws.root1), (energy before, after) and the LM iterations; ws.Rl/pos/Rw hold
    the pose. The terms are built and solved in one compiled call.
    """
    use_o = 1.0 if cfg.use_Eo else 0.0
    lr = cfg.lambda_r if cfg.use_Er else 0.0
    _root_solve(km.chain_t, ws.Rl_init, root_init, omega, targets_P, targets_O, joints.root,
                joints.reach_base, joints.reach_len, cfg.lambda_g, use_o * cfg.lambda_o_root, lr,
                lr * cfg.reach_walking_feet,
                tmp, cfg.max_iter_root, cfg.solver_tol, ws.x_root, ws.out_t, ws.root1)
    info = ws.info
    return ws.root1, (float(info[1]), float(info[2])), int(info[0])


@njit(cache=True)
def _root_solve(chain, Rl_init, root_init, omega, tP, tO, root, reach_base, reach_len, lam_g,
                lam_o, lam_r, lam_r_walk, tmp, max_iter, tol, x_root, out, root1):
    """The terms of ``root_stage`` and their LM solve (x_root in/out); root1 = root_init + u.
    ``lam_r_walk``: the weight of the feet's F_P reach (lam_r times reach_walking_feet)."""
    w_root = omega[0]
    pt_joint = np.empty(2, dtype=np.int64)
    pt_joint[0], pt_joint[1] = root, root
    pt_target = np.empty((2, 3))
    pt_target[0], pt_target[1] = tP[0], tO[0]
    pt_sw = np.empty(2)
    pt_sw[0], pt_sw[1] = math.sqrt(lam_g * (1.0 - w_root)), math.sqrt(lam_o * w_root)
    rc_target = np.empty((6, 3))
    rc_sw = np.empty(6)
    for k in range(4):
        rc_target[k] = tO[k + 1]
        rc_sw[k] = math.sqrt(lam_r * omega[k + 1])
    for k in range(2):
        rc_target[4 + k] = tP[3 + k]
        rc_sw[4 + k] = math.sqrt(lam_r_walk * (1.0 - omega[3 + k]))
    x_prev = x_root.copy()
    solve_lm(chain, (root_init, Rl_init, np.zeros(0, dtype=np.int64), True),
             (pt_joint, pt_target, pt_sw), (reach_base, rc_target, reach_len, rc_sw), no_clearance(),
             (0.0, tmp, x_prev), (max_iter, tol), x_root, out)
    for a in range(3):
        root1[a] = root_init[a] + x_root[a]


def spine_stage(cfg: AdapterConfig, km: KinematicModel, joints: BodyJoints, ws: Workspace,
                omega: np.ndarray, targets_O: np.ndarray, root1: np.ndarray, tmp: float
                ) -> tuple[tuple[float, float], int]:
    """7.2: 1.0 E_S + 1e-4 E_P over the root and spine rotations (Eq. 19-22).

    E_S brings each shoulder within an arm's length of its hand's F_O target, weight
    lambda_s omega_hand. Skipped (M_init kept) when no hand matters and no warm start is to be
    left. Returns (energy before, after) and the LM iterations; ws.Rl holds the pose.
    Beyond the paper (keep_user_pose): a pose term fading in as the hands leave objects, so the
    spine returns continuously (with 1e-4 alone any omega > ~1e-3 bends it fully).
    """
    ls = cfg.lambda_s if cfg.use_ES else 0.0
    keep = cfg.lambda_keep_spine if cfg.keep_user_pose else 0.0
    ran = _spine_solve(km.chain_t, ws.Rl_init, root1, omega, targets_O, joints.spine_vars,
                       joints.reach_base, joints.arm_len, ls, cfg.lambda_p_spine, keep, tmp,
                       cfg.max_iter_spine, cfg.solver_tol, ws.x_spine, ws.out_t)
    if not ran:
        return (0.0, 0.0), 0
    return (float(ws.info[1]), float(ws.info[2])), int(ws.info[0])


@njit(cache=True)
def _spine_solve(chain, Rl_init, root1, omega, tO, spine_vars, reach_base, arm_len, lam_s,
                 lam_p, lam_keep, tmp, max_iter, tol, x_spine, out):
    """The terms of ``spine_stage`` and their LM solve (x_spine in/out); False if skipped
    (then out.Rl = Rl_init, x_spine = 0)."""
    rc_sw = np.empty(2)
    rc_sw[0], rc_sw[1] = math.sqrt(lam_s * omega[1]), math.sqrt(lam_s * omega[2])
    keep = 1.0 - max(omega[1], omega[2])
    lp_spine = lam_p + lam_keep * keep
    warm = False
    for k in range(x_spine.shape[0]):
        warm |= x_spine[k] != 0
    if not (rc_sw[0] > 0 or rc_sw[1] > 0 or (tmp > 0 and warm)):
        x_spine[:] = 0.0
        d, s = out[0].reshape(-1), Rl_init.reshape(-1)
        for i in range(d.shape[0]):
            d[i] = s[i]
        return False
    rc_target = np.empty((2, 3))
    rc_target[0], rc_target[1] = tO[1], tO[2]
    x_prev = x_spine.copy()
    e_i = np.zeros(0, dtype=np.int64)
    solve_lm(chain, (root1, Rl_init, spine_vars, False), (e_i, np.zeros((0, 3)), np.zeros(0)),
             (reach_base[:2], rc_target, arm_len, rc_sw), no_clearance(),
             (math.sqrt(lp_spine), tmp, x_prev), (max_iter, tol), x_spine, out)
    return True


def limb_stage(cfg: AdapterConfig, km: KinematicModel, joints: BodyJoints, ws: Workspace,
               omega: np.ndarray, targets_P: np.ndarray, targets_O: np.ndarray,
               root1: np.ndarray, tmp: float,
               mid: Any = None
               ) -> tuple[tuple[float, float], int, np.ndarray]:
    """7.3: 10 E_o + 10 E_f + 1e-5 E_P, each limb on its two joints (Eq. 23-26).

    E_o pulls the end effector to its F_O target (weight lambda_o omega), E_f a foot to its F_P
    target (lambda_f (1 - omega)). Beyond the paper, ``mid`` (an adapter.limb_targets
    MiddleTargets that read this frame's user pose) adds a point term on each knee and elbow
    and moves the foot's E_f (the arm's keep) target with it.
    Returns (energy before, after), the LM iterations summed over the limbs, and the warm
    starts the stage began from (ws.x_limb_prev; the clearance pass reuses them).
    ws.Rl/pos/Rw hold the solved pose; the limb terms stay in ws.limb_targets/limb_sw.
    """
    use_o = 1.0 if cfg.use_Eo else 0.0
    tgt, sw, active = ws.limb_targets, ws.limb_sw, ws.limb_active
    _limb_terms_into(km.parents, km.offsets, root1, ws.Rl, ws.pos, ws.Rw, joints.effectors, omega,
                     targets_P, targets_O, use_o * cfg.lambda_o_limb, cfg.lambda_f, cfg.use_Ef,
                     cfg.keep_user_pose, tmp, ws.x_limb, ws.x_limb_prev, tgt, sw, active)
    if mid is not None:  # beyond the paper: knees and elbows (adapter.limb_targets); a limb
        mid.fill(ws.pos, tgt, ws.mid_target, ws.mid_sw)  # with mid_sw > 0 is solved too
    else:
        ws.mid_sw[:] = 0.0
    # ws.pos/Rw hold the FK of ws.Rl at root1 (_limb_terms_into): the solve starts from it and
    # leaves the FK of its solution there
    solve_limbs_t(km.chain_t, root1, (joints.limb_joints, joints.effectors, tgt, sw, active,
                                     ws.mid_target, ws.mid_sw),
                  math.sqrt(cfg.lambda_p_limb), tmp, ws.x_limb, ws.x_limb_prev,
                  (cfg.max_iter_limb, cfg.solver_tol), ws.limb_work, ws.out_limb_t, ws.limb_info,
                  ws.limb_total)
    it, e_before, e_after = ws.limb_total.tolist()
    return (e_before, e_after), int(it), ws.x_limb_prev


@njit(cache=True)
def _limb_terms_into(parents, offsets, root1, Rl, pos, Rw, effectors, omega, tP, tO, lam_o,
                     lam_f, use_Ef, keep_user_pose, tmp, x_limb, x_limb_prev, tgt, sw, active):
    """FK of the pose Rl at root1 into pos/Rw, then the point terms of each limb (``limb_stage``):
    tgt (4, 2, 3), sw (4, 2), active (4,); x_limb_prev = x_limb (the warm starts)."""
    fk_into(parents, offsets, root1, Rl, pos, Rw)
    for k in range(x_limb.shape[0]):
        for a in range(x_limb.shape[1]):
            x_limb_prev[k, a] = x_limb[k, a]
    for k in range(effectors.shape[0]):
        w = omega[k + 1]
        tgt[k, 0] = tO[k + 1]
        wo = lam_o * w
        if k >= 2:
            wf = lam_f * (1.0 - w) if use_Ef else 0.0
            tgt[k, 1] = tP[k + 1]
        else:
            # beyond the paper (keep_user_pose): the arm's analogue of E_f, the hand where
            # the placed user pose has it, weight (1 - omega): the paper's arm minimiser
            # does not depend on omega (E_P = 1e-5 only), so the hand snaps back at omega 0
            wf = lam_f * (1.0 - w) if keep_user_pose else 0.0
            tgt[k, 1] = pos[effectors[k]]
        sw[k, 0], sw[k, 1] = math.sqrt(wo), math.sqrt(wf)
        warm = False
        for a in range(x_limb.shape[1]):
            warm |= x_limb[k, a] != 0
        active[k] = wo > 0 or wf > 0 or (tmp > 0 and warm)


def keep_effector_orientation(km: KinematicModel, joints: BodyJoints, ws: Workspace, Rz: np.ndarray,
                              root1: np.ndarray) -> None:
    """Hands and feet keep their world orientation in M_init (beyond the paper).

    The user's, yaw-rotated by Rz, instead of their local rotation, so a sole flat on the
    floor stays flat when the IK bends the shin (config.keep_effector_orientation).
    """
    _keep_effector_orientation(km.parents, km.offsets, joints.effectors, Rz, ws.Rw_user, root1,
                               ws.Rl, ws.pos, ws.Rw)


@njit(cache=True)
def _keep_effector_orientation(parents, offsets, effectors, Rz, Rw_user, root1, Rl, pos, Rw):
    """Rl[e] = Rw[parent]^T Rz Rw_user[e] for each effector e, then FK into pos/Rw."""
    M = np.empty((3, 3))
    for e in effectors:
        p = parents[e]
        for a in range(3):
            for b in range(3):
                M[a, b] = Rz[a, 0] * Rw_user[e, 0, b] + Rz[a, 1] * Rw_user[e, 1, b] \
                    + Rz[a, 2] * Rw_user[e, 2, b]
        for a in range(3):
            for b in range(3):
                Rl[e, a, b] = Rw[p, 0, a] * M[0, b] + Rw[p, 1, a] * M[1, b] + Rw[p, 2, a] * M[2, b]
    fk_into(parents, offsets, root1, Rl, pos, Rw)
