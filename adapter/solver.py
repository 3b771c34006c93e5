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
The evaluation of the terms at x (pose, residuals, Jacobian) is adapter.residuals; the normal
equations and the damped step are written out as loops (BLAS/LAPACK calls cost more than
these 3-9 unknowns). Compiled callers (adapter.stages) call ``solve_lm`` with plain tuples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adapter.kinematics import Chain
from adapter.residuals import (
    Scratch,
    copy_flat,
    jacobian,
    moved_joints,
    pose_at_all,
    residuals,
    start_pose,
    term_joints,
)

__all__ = ["Chain", "ClearanceTerms", "LMSettings", "LimbTerms", "LimbWork", "PointTerms",
           "PoseBuffers", "ReachTerms", "Regularisation", "Unknowns", "limb_views", "limb_work", "lm_work",
           "no_clearance", "solve_limbs", "solve_limbs_t", "solve_lm", "solve_stage", "solve_stage_clear"]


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
    active: np.ndarray     # (L,) bool, limbs to solve (the others get x = 0 unless mid_sw > 0)
    # beyond the paper (adapter.limb_targets): a point term on the middle joint (knee, elbow)
    mid_target: np.ndarray  # (L, 3) m
    mid_sw: np.ndarray      # (L,) square-root weight, 0 = the paper


class PoseBuffers(NamedTuple):
    """Outputs: the solved pose (local and world rotations, positions) and the solve's info."""

    Rl: np.ndarray    # (J, 3, 3)
    pos: np.ndarray   # (J, 3) m
    Rw: np.ndarray    # (J, 3, 3)
    info: np.ndarray  # (3,) iterations, energy at x = 0, energy at the solution


def solve_stage(chain: Chain, unk: Unknowns, pts: PointTerms, rch: ReachTerms,
                reg: Regularisation, lm: LMSettings, x: np.ndarray, out: PoseBuffers) -> None:
    """Minimise the stage energy over x (in/out: warm start -> solution) with LM.

    On return out.Rl/pos/Rw hold the solved pose and out.info = (iterations, energy at x = 0,
    energy at the solution). The warm start is used only if its energy is below that of x = 0.
    """
    solve_lm(tuple(chain), tuple(unk), tuple(pts), tuple(rch), _NO_CLEARANCE, tuple(reg),
           tuple(lm), x, tuple(out))


def solve_stage_clear(chain: Chain, unk: Unknowns, pts: PointTerms, rch: ReachTerms,
                      clr: ClearanceTerms, reg: Regularisation, lm: LMSettings, x: np.ndarray,
                      out: PoseBuffers) -> None:
    """``solve_stage`` plus the clearance hinges ``clr`` (beyond the paper).

    (n_i, b_i) is a half-space, the signed-distance field linearised at the current pose with
    the wanted clearance folded into b_i. Same LM, same info as ``solve_stage``.
    """
    solve_lm(tuple(chain), tuple(unk), tuple(pts), tuple(rch), tuple(clr), tuple(reg), tuple(lm),
           x, tuple(out))


def solve_limbs(chain: Chain, root: np.ndarray, limbs: LimbTerms, pose_sw: float,
                temporal_sw: float, x: np.ndarray, x_prev: np.ndarray, lm: LMSettings,
                work: tuple[np.ndarray, np.ndarray], out: PoseBuffers, info: np.ndarray) -> None:
    """Sec. 7.3: the limbs one after the other (independent chains) in one compiled call.

    ``limbs`` holds each limb's two joints, end effector, the targets and square-root weights
    of its two point terms (E_o and E_f or the arm keep term) and of the middle joint's point
    term (beyond the paper, adapter.limb_targets); x / x_prev (L, 6) are warm
    starts (in/out) and previous solutions; limbs with active[k] False and no middle-joint
    term (mid_sw[k] 0) are skipped
    (x[k] = 0). out.Rl is updated in place and out.pos/Rw must hold its FK at ``root`` on entry
    (each limb starts from them, as ``start_pose`` would set them): on return they hold the FK
    of the solved pose. out.info is not used; info (L, 3) per limb. ``work`` (``limb_work``)
    holds every work array, so a call allocates nothing of size.
    """
    solve_limbs_t(tuple(chain), root, tuple(limbs), pose_sw, temporal_sw, x, x_prev, tuple(lm),
                  work, tuple(out), info, np.zeros(3))


class LimbWork(NamedTuple):
    """The work arrays of ``solve_limbs`` (views of ``limb_work``'s buffers, ``limb_views``),
    allocated once and reused per frame."""

    Rl0: np.ndarray          # (J, 3, 3) start rotations (only the varied joints are read)
    moved: np.ndarray        # (M,) int64, each limb's ``term_joints`` one after the other
    moved_start: np.ndarray  # (L + 1,) int64, where limb k's run of ``moved`` starts
    moved_all: np.ndarray    # (K,) int64, each limb's ``moved_joints`` one after the other
    moved_all_start: np.ndarray  # (L + 1,) int64, where limb k's run of ``moved_all`` starts
    pt_joint: np.ndarray     # (3,) int64, the point terms of the limb being solved
    pt_target: np.ndarray    # (3, 3) m
    pt_sw: np.ndarray        # (3,)
    root: np.ndarray         # (3,) Scratch.root
    E: np.ndarray            # (3, 3) Scratch.E
    Jr: np.ndarray           # (3, 3) Scratch.Jr
    lm: tuple                # ``lm_work`` of a limb's 6 unknowns and 3 point terms


def limb_work(chain: Chain, limb_joints: np.ndarray, effectors: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """The work arrays of ``solve_limbs`` for the limbs ``limb_joints`` (L, 2) with end effectors
    ``effectors`` (L,) of a skeleton, packed in two buffers (int64, float64; built once per
    adapter, ``solve_limbs`` must get the same limbs): its dispatch then types two arrays, not
    the ~20 of ``LimbWork`` (``limb_views`` names the parts, in that order)."""
    limb_joints = np.ascontiguousarray(limb_joints, dtype=np.int64)
    anc, e_i = chain.ancestor, np.zeros(0, dtype=np.int64)
    L = len(limb_joints)
    # a limb's point terms are on its end effector and its middle joint: the iterations update
    # the joints from the ball joint down to the effector, the solution all below the ball joint
    moved = [term_joints(anc, limb_joints[k], False,
                         np.array([effectors[k], limb_joints[k, 1]], dtype=np.int64), e_i, e_i)
             for k in range(L)]
    moved_all = [moved_joints(anc, limb_joints[k]) for k in range(L)]
    (mv, mv_start), (ma, ma_start) = _runs(moved), _runs(moved_all)
    ints = np.concatenate([mv_start, ma_start, np.zeros(3, dtype=np.int64), mv, ma])
    n = 3 * limb_joints.shape[1]
    m = 3 * 3 + 2 * n
    J = chain.parents.shape[0]
    return ints.astype(np.int64), np.zeros(sum(_limb_float_sizes(J, n, m)))


@njit(cache=True)
def _limb_float_sizes(J, n, m):
    """Sizes of the float parts of ``LimbWork`` in ``limb_work``'s buffer: Rl0, pt_target,
    pt_sw, root, E, Jr, then ``lm_work``'s r, Jc, zero, cur, rc, trial, H, g, L, dx."""
    return (9 * J, 9, 3, 3, 9, 9, m, m * n, n, n, m, n, n * n, n, n * n, n)


@njit(cache=True)
def limb_views(ints, floats, J, L, n, m):
    """``LimbWork`` as views of ``limb_work``'s buffers for J joints, L limbs, n unknowns and m
    residual rows a limb."""
    ms, ma = ints[0:L + 1], ints[L + 1:2 * L + 2]
    o = 2 * L + 2
    pt_joint = ints[o:o + 3]
    o += 3
    moved = ints[o:o + ms[L]]
    moved_all = ints[o + ms[L]:o + ms[L] + ma[L]]
    sizes = _limb_float_sizes(J, n, m)
    f = []
    o = 0
    for sz in sizes:
        f.append(floats[o:o + sz])
        o += sz
    lm = (f[6], f[7].reshape((m, n)), f[8], f[9], f[10], f[11], f[12].reshape((n, n)), f[13],
          f[14].reshape((n, n)), f[15])
    return LimbWork(f[0].reshape((J, 3, 3)), moved, ms, moved_all, ma, pt_joint,
                    f[1].reshape((3, 3)), f[2], f[3], f[4].reshape((3, 3)), f[5].reshape((3, 3)),
                    lm)


def _runs(arrays: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """int64 arrays one after the other and where each starts (len + 1,)."""
    start = np.cumsum([0] + [len(a) for a in arrays]).astype(np.int64)
    return np.concatenate(arrays).astype(np.int64), start


#: rad or m: the LM stops when a trial step is smaller than this in every component (a larger
#: mu only shrinks it; without this a converged warm start tried ~14 ever smaller steps that
#: rounding rejects, most of the limb stage's time)
STEP_TOL = 1e-12

# The compiled kernels take the groups as plain tuples and name them again inside: numba types
# a NamedTuple argument in Python on every call (measured ~3x the dispatch of the same arrays
# as a plain tuple, more than a small stage's work), a plain tuple in its C fast path.
_NO_CLEARANCE = (np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                 np.zeros(0))


@njit(cache=True)
def no_clearance():
    """An empty ClearanceTerms group as a plain tuple (for compiled callers of solve_lm)."""
    e_v = np.zeros(0)
    return (np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)), e_v, e_v)


@njit(cache=True, inline="always")
def _normal_equations(Jc, rc, m_dense, H, g):
    """H = Jc^T Jc (n, n) and g = Jc^T rc (n,) by loops (BLAS costs more than the work here).

    Rows from ``m_dense`` on are the pose and temporal rows (n each), diagonal: only their
    diagonal products are added, in row order, so the sums are those over all rows.
    """
    n = Jc.shape[1]
    for i in range(n):
        s = 0.0
        for k in range(m_dense):
            s += Jc[k, i] * rc[k]
        for k in (m_dense + i, m_dense + n + i):
            s += Jc[k, i] * rc[k]
        g[i] = s
        for j in range(i + 1):
            s = 0.0
            for k in range(m_dense):
                s += Jc[k, i] * Jc[k, j]
            if j == i:
                for k in (m_dense + i, m_dense + n + i):
                    s += Jc[k, i] * Jc[k, i]
            H[i, j] = s
            H[j, i] = s


@njit(cache=True, inline="always")
def _damped_step(H, g, mu, L, dx):
    """dx = -(H + mu I)^-1 g by Cholesky (L (n, n) scratch); False if not positive definite."""
    n = g.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = H[i, j] + (mu if i == j else 0.0)
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = np.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    for i in range(n):  # L y = -g
        s = -g[i]
        for k in range(i):
            s -= L[i, k] * dx[k]
        dx[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):  # L^T dx = y
        s = dx[i]
        for k in range(i + 1, n):
            s -= L[k, i] * dx[k]
        dx[i] = s / L[i, i]
    return True


@njit(cache=True)
def lm_work(n, m):
    """The work arrays of one LM solve of n unknowns and m residual rows, as ``_lm_core`` takes
    them: r (m,), Jc (m, n), zero (n,), cur (n,), rc (m,), trial (n,), H (n, n), g (n,),
    L (n, n), dx (n,). Jc is allocated zero (its pose and temporal rows stay 0 off the diagonal
    however often it is reused) and zero stays 0."""
    return (np.empty(m), np.zeros((m, n)), np.zeros(n), np.empty(n), np.empty(m), np.empty(n),
            np.empty((n, n)), np.empty(n), np.empty((n, n)), np.empty(n))


@njit(cache=True)
def solve_lm(chain_t, unk_t, pts_t, rch_t, clr_t, reg_t, lm_t, x, out_t):
    """The LM loop of ``solve_stage_clear`` on the term groups as plain tuples in the order of
    the NamedTuples' fields (or the NamedTuples): for compiled callers (adapter.stages).

    Allocates the solve's work arrays and sets the start pose (with its full FK), then
    ``_lm_core``.
    """
    chain, unk, pts, rch = Chain(*chain_t), Unknowns(*unk_t), PointTerms(*pts_t), ReachTerms(*rch_t)
    clr, reg, lm, out = (ClearanceTerms(*clr_t), Regularisation(*reg_t), LMSettings(*lm_t),
                         PoseBuffers(*out_t))
    n = x.shape[0]
    n_rc, n_cl = rch.base.shape[0], clr.joint.shape[0]
    m = 3 * pts.joint.shape[0] + n_rc + n_cl + 2 * n
    sc = Scratch(np.empty(3), np.empty((3, 3)), np.empty((3, 3)), np.zeros((n_rc, 3)),
                  np.zeros(n_rc, dtype=np.bool_), np.empty((n_cl, 3)),
                  np.zeros(n_cl, dtype=np.bool_),
                  term_joints(chain.ancestor, unk.joints, unk.use_trans, pts.joint, rch.base,
                              clr.joint),
                  moved_joints(chain.ancestor, unk.joints))
    start_pose(chain, unk, out)
    _lm_core(chain, unk, pts, rch, clr, reg, lm, x, out, sc, lm_work(n, m))


@njit(cache=True)
def _lm_core(chain, unk, pts, rch, clr, reg, lm, x, out, sc, wk):
    """The LM iterations (NamedTuple groups, Scratch sc, ``lm_work`` wk sized for this problem)
    from the start pose already in out (out.pos/Rw its FK, out.Rl = Rl0 at every varied joint).

    A trial step costs its residuals only; the Jacobian is computed at the current point when
    an iteration needs it (not at a start point the warm start replaces, not after the last
    accepted step): the numbers of computing it at every accepted step.
    """
    r, Jc, zero, cur, rc, trial, H, g, L, dx = wk
    n = x.shape[0]
    m = r.shape[0]
    e0 = residuals(zero, chain, unk, pts, rch, clr, reg, out, r, sc)
    for k in range(n):
        cur[k] = 0.0
    cost = e0
    copy_flat(rc, r)
    at_cur = True  # out and sc hold the residuals' evaluation at cur (the Jacobian reads them)
    warm = False
    for k in range(n):
        if x[k] != 0.0:
            warm = True
    if warm:
        ew = residuals(x, chain, unk, pts, rch, clr, reg, out, r, sc)
        if ew < cost:
            for k in range(n):
                cur[k] = x[k]
            cost = ew
            copy_flat(rc, r)
        else:
            at_cur = False
    mu = -1.0
    it = 0
    tol = lm.tol
    while it < lm.max_iter and cost > 0.0:
        if not at_cur:  # the same inputs: the same numbers as when cur was evaluated
            residuals(cur, chain, unk, pts, rch, clr, reg, out, r, sc)
        jacobian(cur, chain, unk, pts, rch, clr, reg, out, Jc, sc)
        _normal_equations(Jc, rc, m - 2 * n, H, g)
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
            if not _damped_step(H, g, mu, L, dx):
                mu *= 10.0
                continue
            # keep each rotation step below 0.5 rad and translation below 0.5 m
            for k in range(0, n, 3):
                s = np.sqrt(dx[k] ** 2 + dx[k + 1] ** 2 + dx[k + 2] ** 2)
                if s > 0.5:
                    for a in range(3):
                        dx[k + a] *= 0.5 / s
            step = 0.0
            for k in range(n):
                trial[k] = cur[k] + dx[k]
                step = max(step, abs(dx[k]))
            if step < STEP_TOL:  # steps only shrink as mu grows: x is final to STEP_TOL
                break
            c_new = residuals(trial, chain, unk, pts, rch, clr, reg, out, r, sc)
            at_cur = False
            if c_new < cost:
                accepted = True
                break
            mu *= 10.0
        it += 1
        if not accepted:
            break
        decrease = cost - c_new
        copy_flat(cur, trial)
        cost = c_new
        copy_flat(rc, r)
        at_cur = True  # the accepted trial was the last evaluation
        mu = max(mu * 0.3, 1e-12)
        if decrease <= tol * (1.0 + cost):
            break
    for k in range(n):
        x[k] = cur[k]
    pose_at_all(cur, chain, unk, out, sc)
    out.info[0] = it
    out.info[1] = e0
    out.info[2] = cost


@njit(cache=True)
def solve_limbs_t(chain_t, root, limbs_t, pose_sw, temporal_sw, x, x_prev, lm_t, work_t, out_t,
                  info, total):
    """``solve_limbs`` on the groups as plain tuples (named again here), for callers that keep
    them as tuples (adapter.stages: no conversion per frame); total (3,) = info summed over the
    limbs (iterations, energy at x = 0, at the solution)."""
    chain, limbs, lm, out = Chain(*chain_t), LimbTerms(*limbs_t), LMSettings(*lm_t), PoseBuffers(*out_t)
    n = 3 * limbs.joints.shape[1]
    w = limb_views(work_t[0], work_t[1], chain.parents.shape[0], limbs.joints.shape[0], n,
                   3 * 3 + 2 * n)
    e_v = np.zeros(0)
    e_p = np.zeros((0, 3))
    e_b = np.zeros(0, dtype=np.bool_)
    rch = ReachTerms(np.zeros(0, dtype=np.int64), e_p, e_v, e_v)
    clr = ClearanceTerms(np.zeros(0, dtype=np.int64), e_p, e_p, e_v, e_v)
    pts = PointTerms(w.pt_joint, w.pt_target, w.pt_sw)
    for k in range(limbs.joints.shape[0]):
        if not (limbs.active[k] or limbs.mid_sw[k] > 0):
            for a in range(x.shape[1]):
                x[k, a] = 0.0
            for a in range(info.shape[1]):
                info[k, a] = 0.0
            continue
        # the start pose is out as it stands (its FK too: the limbs are disjoint chains, each
        # solve leaves the FK of its solution); Rl0 is read at the varied joints only
        for i in range(limbs.joints.shape[1]):
            j = limbs.joints[k, i]
            for a in range(3):
                for b in range(3):
                    w.Rl0[j, a, b] = out.Rl[j, a, b]
        w.pt_joint[0] = limbs.effectors[k]
        w.pt_joint[1] = limbs.effectors[k]
        w.pt_joint[2] = limbs.joints[k, 1]
        for a in range(3):
            w.pt_target[0, a] = limbs.targets[k, 0, a]
            w.pt_target[1, a] = limbs.targets[k, 1, a]
            w.pt_target[2, a] = limbs.mid_target[k, a]
        w.pt_sw[0], w.pt_sw[1], w.pt_sw[2] = limbs.sw[k, 0], limbs.sw[k, 1], limbs.mid_sw[k]
        sc = Scratch(w.root, w.E, w.Jr, e_p, e_b, e_p, e_b,
                     w.moved[w.moved_start[k]:w.moved_start[k + 1]],
                     w.moved_all[w.moved_all_start[k]:w.moved_all_start[k + 1]])
        _lm_core(chain, Unknowns(root, w.Rl0, limbs.joints[k], False), pts, rch, clr,
                 Regularisation(pose_sw, temporal_sw, x_prev[k]), lm, x[k],
                 PoseBuffers(out.Rl, out.pos, out.Rw, info[k]), sc, w.lm)
    for a in range(info.shape[1]):
        s = 0.0
        for k in range(info.shape[0]):
            s += info[k, a]
        total[a] = s
