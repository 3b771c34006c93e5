"""Levenberg-Marquardt solver for the three optimisation stages of Sec. 7 (numba, analytic).

Every stage of the paper is a sum of squared residuals of the pose displacement x:

- point terms   sqrt(w) (p_e(x) - t)             E_g, E_o (Eq. 14, 15, 24), E_f (Eq. 25)
- reach terms   sqrt(w) max(0, |t - p_b(x)| - l)  R^k of Eq. 17 (E_r) and, identically,
                                                  |p_b - G(p_b)| of Eq. 20-21 (E_S, with b/|b|)
- pose terms    sqrt(lambda_P) v                  E_P (Eq. 22, 26)
- beyond the paper: sqrt(w_t) (x - x_prev) / dt   temporal coherence (weight 0 = paper)
- beyond the paper: sqrt(w) max(0, b - n . p(x))  limb clearance hinges (``solve_stage_clear``:
                                                  a point on a bone kept on the outer side of a
                                                  linearised furniture surface)

The unknowns are an optional root translation u (3) and rotation displacements v_j (3 each) of
chosen joints, applied as Rl_j' = Rl_j exp(v_j) (Eq. 11). The squared hinge of the reach terms
is C1, so Gauss-Newton/LM converges on it reliably (Eq. 18's "discontinuity" is only in the
second derivative). Jacobians are analytic: d p_e / d v_j = (Rw_j J_r(v_j) e_k) x (p_e - p_j).
The weights passed in are square roots of the energy weights (lambda * omega).

Inputs are grouped as NamedTuples of arrays (as mink's ``Objective``/``Constraint``; numba
compiles attribute access on them): the skeleton (``Chain``), what a stage varies
(``Unknowns``), its term groups (``PointTerms``, ``ReachTerms``, ``ClearanceTerms``,
``Regularisation``), the LM settings (``LMSettings``) and the output buffers (``PoseBuffers``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adapter.kinematics import Chain, expmap_into, fk_into, right_jacobian_into

__all__ = ["Chain", "ClearanceTerms", "LMSettings", "LimbTerms", "PointTerms", "PoseBuffers",
           "ReachTerms", "Regularisation", "Unknowns", "solve_limbs",
           "solve_stage", "solve_stage_clear"]


class Unknowns(NamedTuple):
    """What a stage varies: x = (u (3) if ``use_trans``, then v_j (3) per joint of ``joints``)."""

    root0: np.ndarray   # (3,) m, root position of the stage's start pose
    Rl0: np.ndarray     # (J, 3, 3) local rotations of the start pose
    joints: np.ndarray  # (V,) int64, joints whose rotation varies (Rl_j exp(v_j))
    use_trans: bool     # the root translation u is an unknown


class PointTerms(NamedTuple):
    """sw_i (p_joint_i(x) - target_i): E_g, E_o, E_f."""

    joint: np.ndarray   # (P,) int64
    target: np.ndarray  # (P, 3) m
    sw: np.ndarray      # (P,) square-root weights


class ReachTerms(NamedTuple):
    """sw_i max(0, |target_i - p_base_i(x)| - length_i): E_r (Eq. 17), E_S (Eq. 20-21)."""

    base: np.ndarray    # (Q,) int64, the joint the reach is measured from
    target: np.ndarray  # (Q, 3) m
    length: np.ndarray  # (Q,) m, the reach
    sw: np.ndarray      # (Q,) square-root weights


class ClearanceTerms(NamedTuple):
    """sw_i max(0, b_i - n_i . p_i(x)), p_i = pos_joint + Rw_joint offset_i (beyond the paper)."""

    joint: np.ndarray   # (L,) int64, the joint point i rides on
    offset: np.ndarray  # (L, 3) m, in that joint's frame
    normal: np.ndarray  # (L, 3) unit outward normal of the linearised surface
    b: np.ndarray       # (L,) m, the half-space offset with the wanted clearance folded in
    sw: np.ndarray      # (L,) square-root weights


class Regularisation(NamedTuple):
    """sqrt(lambda_P) v (E_P, Eq. 22, 26) and the temporal term sw (x - x_prev)."""

    pose_sw: float       # square root of lambda_P (applies to the rotation unknowns only)
    temporal_sw: float   # sqrt(temporal_weight) / dt, 0 = the paper
    x_prev: np.ndarray   # (n,) the previous frame's solution


class LMSettings(NamedTuple):
    """Levenberg-Marquardt stopping rule."""

    max_iter: int
    tol: float  # stop when the energy decrease or the gradient falls below this


class LimbTerms(NamedTuple):
    """Sec. 7.3's four limb problems, in KEY_JOINTS order of their end effector."""

    joints: np.ndarray     # (L, 2) int64, the ball and middle joint of each limb
    effectors: np.ndarray  # (L,) int64, the hand or foot
    targets: np.ndarray    # (L, 2, 3) m, of E_o and of E_f (or the arm keep term)
    sw: np.ndarray         # (L, 2) square-root weights of those two terms
    active: np.ndarray     # (L,) bool, limbs to solve (the others get x = 0)


class PoseBuffers(NamedTuple):
    """Outputs: the solved pose (local and world rotations, positions) and the solve's info."""

    Rl: np.ndarray    # (J, 3, 3)
    pos: np.ndarray   # (J, 3) m
    Rw: np.ndarray    # (J, 3, 3)
    info: np.ndarray  # (3,) iterations, energy at x = 0, energy at the solution


@njit(cache=True, inline="always")
def _w_cross(w0, w1, w2, p, o):
    """w x (p - o): velocity of point ``p`` for a unit rotation rate ``w`` about joint ``o``."""
    d0, d1, d2 = p[0] - o[0], p[1] - o[1], p[2] - o[2]
    return w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0


@njit(cache=True)
def _evaluate(x, want_jac, chain, unk, pts, rch, clr, reg, out, r, Jm):
    """Apply x to the stage's start pose, run FK, fill residuals r and (optionally) Jacobian Jm."""
    anc = chain.ancestor
    Rl0, var_joints, use_trans = unk.Rl0, unk.joints, unk.use_trans
    Rl, pos, Rw = out.Rl, out.pos, out.Rw
    nt = 3 if use_trans else 0
    n = x.shape[0]
    root = np.empty(3)
    for a in range(3):
        root[a] = unk.root0[a] + (x[a] if use_trans else 0.0)
    Rl[:, :, :] = Rl0
    E = np.empty((3, 3))
    for k in range(var_joints.shape[0]):
        j = var_joints[k]
        expmap_into(x[nt + 3 * k], x[nt + 3 * k + 1], x[nt + 3 * k + 2], E)
        for a in range(3):
            for b in range(3):
                Rl[j, a, b] = (Rl0[j, a, 0] * E[0, b] + Rl0[j, a, 1] * E[1, b]
                               + Rl0[j, a, 2] * E[2, b])
    fk_into(chain.parents, chain.offsets, root, Rl, pos, Rw)
    n_pt = pts.joint.shape[0]
    n_rc = rch.base.shape[0]
    row = 0
    for i in range(n_pt):
        e = pts.joint[i]
        for a in range(3):
            r[row + a] = pts.sw[i] * (pos[e, a] - pts.target[i, a])
        row += 3
    bhat = np.zeros((n_rc, 3))
    active = np.zeros(n_rc, dtype=np.bool_)
    for i in range(n_rc):
        b = rch.base[i]
        d2 = 0.0
        for a in range(3):
            bhat[i, a] = rch.target[i, a] - pos[b, a]
            d2 += bhat[i, a] ** 2
        d = np.sqrt(d2)
        if d > rch.length[i] and rch.sw[i] > 0:
            active[i] = True
            r[row] = rch.sw[i] * (d - rch.length[i])
            for a in range(3):
                bhat[i, a] /= d
        else:
            r[row] = 0.0
        row += 1
    n_cl = clr.joint.shape[0]
    cl_p = np.empty((n_cl, 3))
    cl_act = np.zeros(n_cl, dtype=np.bool_)
    for i in range(n_cl):
        j = clr.joint[i]
        s = 0.0
        for a in range(3):
            cl_p[i, a] = (pos[j, a] + Rw[j, a, 0] * clr.offset[i, 0]
                          + Rw[j, a, 1] * clr.offset[i, 1] + Rw[j, a, 2] * clr.offset[i, 2])
            s += clr.normal[i, a] * cl_p[i, a]
        if clr.b[i] - s > 0.0 and clr.sw[i] > 0:
            cl_act[i] = True
            r[row] = clr.sw[i] * (clr.b[i] - s)
        else:
            r[row] = 0.0
        row += 1
    for k in range(n):
        r[row + k] = reg.pose_sw * x[k] if k >= nt else 0.0
    row += n
    for k in range(n):
        r[row + k] = reg.temporal_sw * (x[k] - reg.x_prev[k])
    if not want_jac:
        return
    Jm[:, :] = 0.0
    # translation columns: every point moves with u
    if use_trans:
        row = 0
        for i in range(n_pt):
            for a in range(3):
                Jm[row + a, a] = pts.sw[i]
            row += 3
        for i in range(n_rc):
            if active[i]:
                for a in range(3):
                    Jm[row, a] = -rch.sw[i] * bhat[i, a]
            row += 1
        for i in range(n_cl):
            if cl_act[i]:
                for a in range(3):
                    Jm[row, a] = -clr.sw[i] * clr.normal[i, a]
            row += 1
    Jr = np.empty((3, 3))
    for k in range(var_joints.shape[0]):
        j = var_joints[k]
        right_jacobian_into(x[nt + 3 * k], x[nt + 3 * k + 1], x[nt + 3 * k + 2], Jr)
        for c in range(3):
            col = nt + 3 * k + c
            w0 = Rw[j, 0, 0] * Jr[0, c] + Rw[j, 0, 1] * Jr[1, c] + Rw[j, 0, 2] * Jr[2, c]
            w1 = Rw[j, 1, 0] * Jr[0, c] + Rw[j, 1, 1] * Jr[1, c] + Rw[j, 1, 2] * Jr[2, c]
            w2 = Rw[j, 2, 0] * Jr[0, c] + Rw[j, 2, 1] * Jr[1, c] + Rw[j, 2, 2] * Jr[2, c]
            row = 0
            for i in range(n_pt):
                e = pts.joint[i]
                if anc[j, e]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, pos[e], pos[j])
                    Jm[row, col] = pts.sw[i] * c0
                    Jm[row + 1, col] = pts.sw[i] * c1
                    Jm[row + 2, col] = pts.sw[i] * c2
                row += 3
            for i in range(n_rc):
                b = rch.base[i]
                if active[i] and anc[j, b]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, pos[b], pos[j])
                    g = bhat[i, 0] * c0 + bhat[i, 1] * c1 + bhat[i, 2] * c2
                    Jm[row, col] = -rch.sw[i] * g
                row += 1
            for i in range(n_cl):
                jp = clr.joint[i]
                if cl_act[i] and anc[j, jp]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, cl_p[i], pos[j])
                    g = clr.normal[i, 0] * c0 + clr.normal[i, 1] * c1 + clr.normal[i, 2] * c2
                    Jm[row, col] = -clr.sw[i] * g
                row += 1
    row = 3 * n_pt + n_rc + n_cl
    for k in range(nt, n):
        Jm[row + k, k] = reg.pose_sw
    row += n
    for k in range(n):
        Jm[row + k, k] = reg.temporal_sw


def solve_stage(chain: Chain, unk: Unknowns, pts: PointTerms, rch: ReachTerms,
                reg: Regularisation, lm: LMSettings, x: np.ndarray, out: PoseBuffers) -> None:
    """Minimise the stage energy over x (in/out: warm start -> solution) with LM.

    On return out.Rl/pos/Rw hold the solved pose and out.info = (iterations, energy at x = 0,
    energy at the solution). The warm start is used only if its energy is below that of x = 0.
    """
    _solve(tuple(chain), tuple(unk), tuple(pts), tuple(rch), _NO_CLEARANCE, tuple(reg),
           tuple(lm), x, tuple(out))


def solve_stage_clear(chain: Chain, unk: Unknowns, pts: PointTerms, rch: ReachTerms,
                      clr: ClearanceTerms, reg: Regularisation, lm: LMSettings, x: np.ndarray,
                      out: PoseBuffers) -> None:
    """``solve_stage`` plus the clearance hinges ``clr`` (beyond the paper).

    (n_i, b_i) is a half-space, the signed-distance field linearised at the current pose with
    the wanted clearance folded into b_i. Same LM, same info as ``solve_stage``.
    """
    _solve(tuple(chain), tuple(unk), tuple(pts), tuple(rch), tuple(clr), tuple(reg), tuple(lm),
           x, tuple(out))


def solve_limbs(chain: Chain, root: np.ndarray, limbs: LimbTerms, pose_sw: float,
                temporal_sw: float, x: np.ndarray, x_prev: np.ndarray, lm: LMSettings,
                Rl_b: np.ndarray, out: PoseBuffers, info: np.ndarray) -> None:
    """Sec. 7.3: the limbs one after the other (independent chains) in one compiled call.

    ``limbs`` holds each limb's two joints, end effector, the targets and square-root weights
    of its two point terms (E_o and E_f or the arm keep term); x / x_prev (L, 6) are warm
    starts (in/out) and previous solutions; limbs with active[k] False are skipped
    (x[k] = 0). out.Rl is updated in place (out.info is scratch, Rl_b too); info (L, 3) per
    limb.
    """
    _solve_limbs(tuple(chain), root, tuple(limbs), pose_sw, temporal_sw, x, x_prev, tuple(lm),
                 Rl_b, tuple(out), info)


# The compiled kernels take the groups as plain tuples and name them again inside: numba types
# a NamedTuple argument in Python on every call (measured ~3x the dispatch of the same arrays
# as a plain tuple, more than a small stage's work), a plain tuple in its C fast path.
_NO_CLEARANCE = (np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                 np.zeros(0))


@njit(cache=True)
def _solve(chain_t, unk_t, pts_t, rch_t, clr_t, reg_t, lm_t, x, out_t):
    """The LM loop of ``solve_stage_clear`` on the term groups (tuples or NamedTuples)."""
    chain, unk, pts, rch = Chain(*chain_t), Unknowns(*unk_t), PointTerms(*pts_t), ReachTerms(*rch_t)
    clr, reg, lm, out = (ClearanceTerms(*clr_t), Regularisation(*reg_t), LMSettings(*lm_t),
                         PoseBuffers(*out_t))
    n = x.shape[0]
    m = 3 * pts.joint.shape[0] + rch.base.shape[0] + clr.joint.shape[0] + 2 * n
    r = np.empty(m)
    Jm = np.empty((m, n))
    zero = np.zeros(n)
    _evaluate(zero, True, chain, unk, pts, rch, clr, reg, out, r, Jm)
    e0 = np.dot(r, r)
    cur = zero.copy()
    cost = e0
    Jc = Jm.copy()
    rc = r.copy()
    warm = False
    for k in range(n):
        if x[k] != 0.0:
            warm = True
    if warm:
        _evaluate(x, True, chain, unk, pts, rch, clr, reg, out, r, Jm)
        ew = np.dot(r, r)
        if ew < cost:
            cur[:] = x
            cost = ew
            Jc[:, :] = Jm
            rc[:] = r
    mu = -1.0
    it = 0
    trial = np.empty(n)
    tol = lm.tol
    while it < lm.max_iter and cost > 0.0:
        H = Jc.T @ Jc
        g = Jc.T @ rc
        gmax = 0.0
        hmax = 0.0
        for k in range(n):
            gmax = max(gmax, abs(g[k]))
            hmax = max(hmax, H[k, k])
        if gmax < tol:
            break
        if mu < 0:
            mu = 1e-4 * hmax + 1e-12
        accepted = False
        while mu < 1e10 * (hmax + 1e-12):
            A = H.copy()
            for k in range(n):
                A[k, k] += mu
            dx = np.linalg.solve(A, -g)
            # keep each rotation step below 0.5 rad and translation below 0.5 m
            for k in range(0, n, 3):
                s = np.sqrt(dx[k] ** 2 + dx[k + 1] ** 2 + dx[k + 2] ** 2)
                if s > 0.5:
                    for a in range(3):
                        dx[k + a] *= 0.5 / s
            for k in range(n):
                trial[k] = cur[k] + dx[k]
            _evaluate(trial, True, chain, unk, pts, rch, clr, reg, out, r, Jm)
            c_new = np.dot(r, r)
            if c_new < cost:
                accepted = True
                break
            mu *= 10.0
        it += 1
        if not accepted:
            break
        decrease = cost - c_new
        cur[:] = trial
        cost = c_new
        Jc[:, :] = Jm
        rc[:] = r
        mu = max(mu * 0.3, 1e-12)
        if decrease <= tol * (1.0 + cost):
            break
    x[:] = cur
    _evaluate(cur, False, chain, unk, pts, rch, clr, reg, out, r, Jm)
    out.info[0] = it
    out.info[1] = e0
    out.info[2] = cost


@njit(cache=True)
def _solve_limbs(chain, root, limbs_t, pose_sw, temporal_sw, x, x_prev, lm, Rl_b, out_t, info):
    """The loop of ``solve_limbs`` (groups as tuples, named again here)."""
    limbs, out = LimbTerms(*limbs_t), PoseBuffers(*out_t)
    pt_joint = np.empty(2, dtype=np.int64)
    e_v = np.zeros(0)
    no_reach = (np.zeros(0, dtype=np.int64), np.zeros((0, 3)), e_v, e_v)
    no_clear = (np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)), e_v, e_v)
    for k in range(limbs.joints.shape[0]):
        if not limbs.active[k]:
            x[k, :] = 0.0
            info[k, :] = 0.0
            continue
        Rl_b[:, :, :] = out.Rl
        pt_joint[0] = limbs.effectors[k]
        pt_joint[1] = limbs.effectors[k]
        xk = x[k].copy()
        _solve(chain, (root, Rl_b, limbs.joints[k], False), (pt_joint, limbs.targets[k],
               limbs.sw[k]), no_reach, no_clear, (pose_sw, temporal_sw, x_prev[k].copy()), lm,
               xk, out_t)
        x[k, :] = xk
        info[k, :] = out.info
