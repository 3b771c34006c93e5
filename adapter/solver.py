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
"""

from __future__ import annotations

import numpy as np
from numba import njit

from adapter.kinematics import expmap_into, fk_into, right_jacobian_into


@njit(cache=True, inline="always")
def _w_cross(w0, w1, w2, p, o):
    """w x (p - o): velocity of point ``p`` for a unit rotation rate ``w`` about joint ``o``."""
    d0, d1, d2 = p[0] - o[0], p[1] - o[1], p[2] - o[2]
    return w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0


@njit(cache=True)
def _evaluate(x, want_jac, parents, offsets, anc, root0, Rl0, var_joints, use_trans,
              pt_joint, pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw, pl_joint, pl_off,
              pl_n, pl_b, pl_sw, reg_sw, tmp_sw, x_prev, Rl, pos, Rw, r, Jm):
    """Apply x to the stage's start pose, run FK, fill residuals r and (optionally) Jacobian Jm."""
    nt = 3 if use_trans else 0
    n = x.shape[0]
    root = np.empty(3)
    for a in range(3):
        root[a] = root0[a] + (x[a] if use_trans else 0.0)
    Rl[:, :, :] = Rl0
    E = np.empty((3, 3))
    for k in range(var_joints.shape[0]):
        j = var_joints[k]
        expmap_into(x[nt + 3 * k], x[nt + 3 * k + 1], x[nt + 3 * k + 2], E)
        for a in range(3):
            for b in range(3):
                Rl[j, a, b] = (Rl0[j, a, 0] * E[0, b] + Rl0[j, a, 1] * E[1, b]
                               + Rl0[j, a, 2] * E[2, b])
    fk_into(parents, offsets, root, Rl, pos, Rw)
    P = pt_joint.shape[0]
    Q = rc_base.shape[0]
    row = 0
    for i in range(P):
        e = pt_joint[i]
        for a in range(3):
            r[row + a] = pt_sw[i] * (pos[e, a] - pt_target[i, a])
        row += 3
    bhat = np.zeros((Q, 3))
    active = np.zeros(Q, dtype=np.bool_)
    for i in range(Q):
        b = rc_base[i]
        d2 = 0.0
        for a in range(3):
            bhat[i, a] = rc_target[i, a] - pos[b, a]
            d2 += bhat[i, a] ** 2
        d = np.sqrt(d2)
        if d > rc_len[i] and rc_sw[i] > 0:
            active[i] = True
            r[row] = rc_sw[i] * (d - rc_len[i])
            for a in range(3):
                bhat[i, a] /= d
        else:
            r[row] = 0.0
        row += 1
    L = pl_joint.shape[0]
    pl_p = np.empty((L, 3))
    pl_act = np.zeros(L, dtype=np.bool_)
    for i in range(L):
        j = pl_joint[i]
        s = 0.0
        for a in range(3):
            pl_p[i, a] = (pos[j, a] + Rw[j, a, 0] * pl_off[i, 0] + Rw[j, a, 1] * pl_off[i, 1]
                          + Rw[j, a, 2] * pl_off[i, 2])
            s += pl_n[i, a] * pl_p[i, a]
        if pl_b[i] - s > 0.0 and pl_sw[i] > 0:
            pl_act[i] = True
            r[row] = pl_sw[i] * (pl_b[i] - s)
        else:
            r[row] = 0.0
        row += 1
    for k in range(n):
        r[row + k] = reg_sw * x[k] if k >= nt else 0.0
    row += n
    for k in range(n):
        r[row + k] = tmp_sw * (x[k] - x_prev[k])
    if not want_jac:
        return
    Jm[:, :] = 0.0
    # translation columns: every point moves with u
    if use_trans:
        row = 0
        for i in range(P):
            for a in range(3):
                Jm[row + a, a] = pt_sw[i]
            row += 3
        for i in range(Q):
            if active[i]:
                for a in range(3):
                    Jm[row, a] = -rc_sw[i] * bhat[i, a]
            row += 1
        for i in range(L):
            if pl_act[i]:
                for a in range(3):
                    Jm[row, a] = -pl_sw[i] * pl_n[i, a]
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
            for i in range(P):
                e = pt_joint[i]
                if anc[j, e]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, pos[e], pos[j])
                    Jm[row, col] = pt_sw[i] * c0
                    Jm[row + 1, col] = pt_sw[i] * c1
                    Jm[row + 2, col] = pt_sw[i] * c2
                row += 3
            for i in range(Q):
                b = rc_base[i]
                if active[i] and anc[j, b]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, pos[b], pos[j])
                    g = bhat[i, 0] * c0 + bhat[i, 1] * c1 + bhat[i, 2] * c2
                    Jm[row, col] = -rc_sw[i] * g
                row += 1
            for i in range(L):
                jp = pl_joint[i]
                if pl_act[i] and anc[j, jp]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, pl_p[i], pos[j])
                    g = pl_n[i, 0] * c0 + pl_n[i, 1] * c1 + pl_n[i, 2] * c2
                    Jm[row, col] = -pl_sw[i] * g
                row += 1
    row = 3 * P + Q + L
    for k in range(nt, n):
        Jm[row + k, k] = reg_sw
    row += n
    for k in range(n):
        Jm[row + k, k] = tmp_sw


@njit(cache=True)
def solve_stage(parents, offsets, anc, root0, Rl0, var_joints, use_trans,
                pt_joint, pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw,
                reg_sw, tmp_sw, x_prev, max_iter, tol, x, Rl, pos, Rw, info):
    """Minimise the stage energy over x (in/out: warm start -> solution) with LM.

    On return Rl/pos/Rw hold the solved pose and info = (iterations, energy at x = 0, energy at
    the solution). The warm start is used only if its energy is below that of x = 0.
    """
    e_i = np.zeros(0, dtype=np.int64)
    e_p = np.zeros((0, 3))
    e_v = np.zeros(0)
    solve_stage_clear(parents, offsets, anc, root0, Rl0, var_joints, use_trans, pt_joint,
                      pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw, e_i, e_p, e_p, e_v,
                      e_v, reg_sw, tmp_sw, x_prev, max_iter, tol, x, Rl, pos, Rw, info)


@njit(cache=True)
def solve_stage_clear(parents, offsets, anc, root0, Rl0, var_joints, use_trans, pt_joint,
                      pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw, pl_joint, pl_off,
                      pl_n, pl_b, pl_sw, reg_sw, tmp_sw, x_prev, max_iter, tol, x, Rl, pos, Rw,
                      info):
    """``solve_stage`` plus clearance hinges sw_i max(0, b_i - n_i . p_i(x)) (beyond the paper).

    Point i rides on joint pl_joint[i] at local offset pl_off[i] (p_i = pos_j + Rw_j off_i);
    (n_i, b_i) is a half-space, the signed-distance field linearised at the current pose with
    the wanted clearance folded into b_i. Same LM, same info as ``solve_stage``.
    """
    n = x.shape[0]
    m = 3 * pt_joint.shape[0] + rc_base.shape[0] + pl_joint.shape[0] + 2 * n
    r = np.empty(m)
    Jm = np.empty((m, n))
    zero = np.zeros(n)
    _evaluate(zero, True, parents, offsets, anc, root0, Rl0, var_joints, use_trans, pt_joint,
              pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw, pl_joint, pl_off, pl_n, pl_b,
              pl_sw, reg_sw, tmp_sw, x_prev, Rl, pos, Rw, r, Jm)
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
        _evaluate(x, True, parents, offsets, anc, root0, Rl0, var_joints, use_trans, pt_joint,
                  pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw, pl_joint, pl_off, pl_n,
                  pl_b, pl_sw, reg_sw, tmp_sw, x_prev, Rl, pos, Rw, r, Jm)
        ew = np.dot(r, r)
        if ew < cost:
            cur[:] = x
            cost = ew
            Jc[:, :] = Jm
            rc[:] = r
    mu = -1.0
    it = 0
    trial = np.empty(n)
    while it < max_iter and cost > 0.0:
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
            _evaluate(trial, True, parents, offsets, anc, root0, Rl0, var_joints, use_trans,
                      pt_joint, pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw, pl_joint,
                      pl_off, pl_n, pl_b, pl_sw, reg_sw, tmp_sw, x_prev, Rl, pos, Rw, r, Jm)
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
    _evaluate(cur, False, parents, offsets, anc, root0, Rl0, var_joints, use_trans, pt_joint,
              pt_target, pt_sw, rc_base, rc_target, rc_len, rc_sw, pl_joint, pl_off, pl_n, pl_b,
              pl_sw, reg_sw, tmp_sw, x_prev, Rl, pos, Rw, r, Jm)
    info[0] = it
    info[1] = e0
    info[2] = cost


@njit(cache=True)
def solve_limbs(parents, offsets, anc, root, Rl, joints, effectors, targets, sw, active,
                reg_sw, tmp_sw, x, x_prev, max_iter, tol, Rl_b, pos, Rw, info):
    """Sec. 7.3: the limbs one after the other (independent chains) in one compiled call.

    joints (L, 2) the two joints above each end effector, effectors (L,), targets (L, 2, 3) and
    square-root weights sw (L, 2) of its two point terms (E_o and E_f or the arm keep term),
    x / x_prev (L, 6) warm starts (in/out) and previous solutions; limbs with active[k] False
    are skipped (x[k] = 0). Rl (J, 3, 3) is updated in place; info (L, 3) per limb.
    """
    pt_joint = np.empty(2, dtype=np.int64)
    e_i = np.zeros(0, dtype=np.int64)
    e_p = np.zeros((0, 3))
    e_v = np.zeros(0)
    inf = np.zeros(3)
    for k in range(joints.shape[0]):
        if not active[k]:
            x[k, :] = 0.0
            info[k, :] = 0.0
            continue
        Rl_b[:, :, :] = Rl
        pt_joint[0] = effectors[k]
        pt_joint[1] = effectors[k]
        xk = x[k].copy()
        solve_stage(parents, offsets, anc, root, Rl_b, joints[k], False, pt_joint, targets[k],
                    sw[k], e_i, e_p, e_v, e_v, reg_sw, tmp_sw, x_prev[k].copy(), max_iter, tol,
                    xk, Rl, pos, Rw, inf)
        x[k, :] = xk
        info[k, :] = inf
