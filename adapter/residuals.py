"""The terms of an LM stage at a displacement x: the pose, the residuals and their Jacobian.

The evaluation half of ``adapter.solver`` (numba): ``start_pose`` sets the start pose and its
FK, ``pose_at`` applies x to it (recomputing only what x moves and the terms read; ``pose_at_all``
everything x moves, for the solution), ``residuals`` fills the
residual vector of the point, reach, clearance, pose and temporal terms in that row order and
returns the energy, ``jacobian`` their analytic Jacobian (d p_e / d v_j =
(Rw_j J_r(v_j) e_k) x (p_e - p_j)). The term groups are the NamedTuples of adapter.solver,
read by attribute here; ``Scratch`` holds the work arrays of one solve.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adapter.kinematics import expmap_into, fk_into, fk_joint_into, right_jacobian_into

__all__ = ["Scratch", "copy_flat", "jacobian", "moved_joints", "pose_at", "pose_at_all",
           "residuals", "start_pose", "term_joints"]


@njit(cache=True, inline="always")
def _w_cross(w0, w1, w2, p0, p1, p2, o0, o1, o2):
    """w x (p - o): velocity of point p for a unit rotation rate w about joint o (scalars: no
    array views in the Jacobian's inner loops)."""
    d0, d1, d2 = p0 - o0, p1 - o1, p2 - o2
    return w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0


class Scratch(NamedTuple):
    """Per-solve work arrays of the evaluation (allocated once per ``solve_lm`` call)."""

    root: np.ndarray      # (3,) root position at x
    E: np.ndarray         # (3, 3) exp(v_j)
    Jr: np.ndarray        # (3, 3) right Jacobian at v_j
    bhat: np.ndarray      # (Q, 3) unit directions of the active reach terms
    active: np.ndarray    # (Q,) bool, reach term active
    cl_p: np.ndarray      # (L, 3) clearance points at x
    cl_act: np.ndarray    # (L,) bool, clearance hinge active
    moved: np.ndarray     # (M,) int64, joints whose FK depends on x and that a term reads (or an
    #                       ancestor of one), ascending: what ``pose_at`` recomputes (``term_joints``)
    moved_all: np.ndarray  # (K,) int64, all joints whose FK depends on a rotation unknown
    #                        (ascending, ``moved_joints``): what ``pose_at_all`` recomputes


@njit(cache=True)
def copy_flat(dst, src):
    """dst[...] = src for C-contiguous arrays of the same size (a flat loop: numba's copy of a
    3-d slice costs ~20x more)."""
    d, s = dst.reshape(-1), src.reshape(-1)
    for i in range(d.shape[0]):
        d[i] = s[i]


@njit(cache=True)
def moved_joints(anc, var_joints):
    """Joints (ascending, so parents first) that a rotation of any of ``var_joints`` moves."""
    J = anc.shape[0]
    mark = np.zeros(J, dtype=np.bool_)
    for j in range(J):
        for k in range(var_joints.shape[0]):
            mark[j] |= anc[var_joints[k], j]
    return _marked(mark)


@njit(cache=True)
def term_joints(anc, var_joints, use_trans, pts_joint, rch_base, clr_joint):
    """Joints (ascending) whose FK depends on x (all with the root translation, else those below
    a rotation of ``var_joints``) and that are a term's joint or one of its ancestors: the part
    of the pose the residuals and the Jacobian read (the Jacobian columns of a varied joint above
    no term joint are 0, whatever its frame holds)."""
    J = anc.shape[0]
    mark = np.zeros(J, dtype=np.bool_)
    for j in range(J):
        moves = use_trans
        for k in range(var_joints.shape[0]):
            moves |= anc[var_joints[k], j]
        read = False
        for t in pts_joint:
            read |= anc[j, t]
        for t in rch_base:
            read |= anc[j, t]
        for t in clr_joint:
            read |= anc[j, t]
        mark[j] = moves and read
    return _marked(mark)


@njit(cache=True, inline="always")
def _marked(mark):
    """The indices (int64, ascending) where mark is True."""
    n = 0
    for j in range(mark.shape[0]):
        n += 1 if mark[j] else 0
    out = np.empty(n, dtype=np.int64)
    n = 0
    for j in range(mark.shape[0]):
        if mark[j]:
            out[n] = j
            n += 1
    return out


@njit(cache=True, inline="always")
def start_pose(chain, unk, out):
    """out.Rl = Rl0 and its full FK at root0: the state ``pose_at`` updates incrementally.

    With the root translation an unknown every joint moves with x: ``pose_at`` recomputes all
    that the terms read (from the root down) and ``pose_at_all`` the rest, so the FK is left out.
    """
    copy_flat(out.Rl, unk.Rl0)
    if not unk.use_trans:
        fk_into(chain.parents, chain.offsets, unk.root0, out.Rl, out.pos, out.Rw)


@njit(cache=True, inline="always")
def pose_at(x, chain, unk, out, sc):
    """Apply x to the start pose: Rl_j = Rl0_j exp(v_j), then FK of the joints the terms read
    (``Scratch.moved``), into out.Rl/pos/Rw.

    The other entries keep the start pose of ``start_pose`` (or of the last ``pose_at_all``),
    so the numbers the terms read are those of a full FK of the whole pose.
    """
    _pose_into(x, chain, unk, out, sc, sc.moved)


@njit(cache=True, inline="always")
def pose_at_all(x, chain, unk, out, sc):
    """``pose_at`` recomputing every joint x moves (all if the root translation is an unknown,
    else the joints below a varied one): out holds the full FK of the pose at x."""
    if unk.use_trans:
        _set_rotations(x, unk, out, sc)
        fk_into(chain.parents, chain.offsets, sc.root, out.Rl, out.pos, out.Rw)
        return
    _pose_into(x, chain, unk, out, sc, sc.moved_all)


@njit(cache=True, inline="always")
def _set_rotations(x, unk, out, sc):
    """sc.root = root0 (+ u) and Rl_j = Rl0_j exp(v_j) for the varied joints j."""
    Rl0, var_joints, use_trans = unk.Rl0, unk.joints, unk.use_trans
    Rl = out.Rl
    nt = 3 if use_trans else 0
    root = sc.root
    for a in range(3):
        root[a] = unk.root0[a] + (x[a] if use_trans else 0.0)
    E = sc.E
    for k in range(var_joints.shape[0]):
        j = var_joints[k]
        expmap_into(x[nt + 3 * k], x[nt + 3 * k + 1], x[nt + 3 * k + 2], E)
        e00, e01, e02 = E[0, 0], E[0, 1], E[0, 2]  # in locals: the stores into Rl would make
        e10, e11, e12 = E[1, 0], E[1, 1], E[1, 2]  # the compiler reload E and Rl0 (as in
        e20, e21, e22 = E[2, 0], E[2, 1], E[2, 2]  # kinematics.fk_joint_into)
        for a in range(3):
            m0, m1, m2 = Rl0[j, a, 0], Rl0[j, a, 1], Rl0[j, a, 2]
            Rl[j, a, 0] = m0 * e00 + m1 * e10 + m2 * e20
            Rl[j, a, 1] = m0 * e01 + m1 * e11 + m2 * e21
            Rl[j, a, 2] = m0 * e02 + m1 * e12 + m2 * e22


@njit(cache=True, inline="always")
def _pose_into(x, chain, unk, out, sc, joints):
    """The rotations at x, then FK of ``joints`` (ascending) from their parents' frames: the
    arithmetic of ``fk_into`` on those joints (the root, parent -1, at sc.root)."""
    _set_rotations(x, unk, out, sc)
    Rl, pos, Rw = out.Rl, out.pos, out.Rw
    root = sc.root
    parents, offsets = chain.parents, chain.offsets
    for i in range(joints.shape[0]):
        j = joints[i]
        p = parents[j]
        if p < 0:
            for a in range(3):
                pos[j, a] = root[a]
                for b in range(3):
                    Rw[j, a, b] = Rl[j, a, b]
            continue
        fk_joint_into(j, p, offsets, Rl, pos, Rw)


@njit(cache=True, inline="always")
def residuals(x, chain, unk, pts, rch, clr, reg, out, r, sc):
    """Pose at x (``pose_at``) and the residuals r; returns r . r (the energy)."""
    pose_at(x, chain, unk, out, sc)
    pos, Rw = out.pos, out.Rw
    nt = 3 if unk.use_trans else 0
    n = x.shape[0]
    n_pt = pts.joint.shape[0]
    n_rc = rch.base.shape[0]
    bhat, active = sc.bhat, sc.active
    row = 0
    for i in range(n_pt):
        e = pts.joint[i]
        for a in range(3):
            r[row + a] = pts.sw[i] * (pos[e, a] - pts.target[i, a])
        row += 3
    for i in range(n_rc):
        b = rch.base[i]
        d2 = 0.0
        for a in range(3):
            bhat[i, a] = rch.target[i, a] - pos[b, a]
            d2 += bhat[i, a] ** 2
        d = np.sqrt(d2)
        active[i] = False
        if d > rch.length[i] and rch.sw[i] > 0:
            active[i] = True
            r[row] = rch.sw[i] * (d - rch.length[i])
            for a in range(3):
                bhat[i, a] /= d
        else:
            r[row] = 0.0
        row += 1
    n_cl = clr.joint.shape[0]
    cl_p, cl_act = sc.cl_p, sc.cl_act
    for i in range(n_cl):
        j = clr.joint[i]
        s = 0.0
        for a in range(3):
            cl_p[i, a] = (pos[j, a] + Rw[j, a, 0] * clr.offset[i, 0]
                          + Rw[j, a, 1] * clr.offset[i, 1] + Rw[j, a, 2] * clr.offset[i, 2])
            s += clr.normal[i, a] * cl_p[i, a]
        cl_act[i] = False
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
    e = 0.0
    for k in range(r.shape[0]):  # a loop: BLAS ddot costs more than the work
        e += r[k] * r[k]
    return e


@njit(cache=True, inline="always")
def jacobian(x, chain, unk, pts, rch, clr, reg, out, Jm, sc):
    """Jacobian Jm of the residuals at x; out and sc must hold ``residuals`` at this x.

    Jm must be 0 off the diagonal of its pose and temporal rows (allocated zero): only their
    diagonal is written here.
    """
    anc = chain.ancestor
    var_joints, use_trans = unk.joints, unk.use_trans
    pos, Rw = out.pos, out.Rw
    nt = 3 if use_trans else 0
    n = x.shape[0]
    n_pt, n_rc, n_cl = pts.joint.shape[0], rch.base.shape[0], clr.joint.shape[0]
    bhat, active, cl_p, cl_act = sc.bhat, sc.active, sc.cl_p, sc.cl_act
    # the point, reach and clearance rows (flat: numba's 2-d slice assignment costs ~6 ns an
    # element); the pose and temporal rows are 0 off their diagonal (set below) from allocation
    Jm.reshape(-1)[:(3 * n_pt + n_rc + n_cl) * n] = 0.0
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
    Jr = sc.Jr
    for k in range(var_joints.shape[0]):
        j = var_joints[k]
        right_jacobian_into(x[nt + 3 * k], x[nt + 3 * k + 1], x[nt + 3 * k + 2], Jr)
        # the joint's frame in locals: the stores into Jm would make the compiler reload it
        r00, r01, r02 = Rw[j, 0, 0], Rw[j, 0, 1], Rw[j, 0, 2]
        r10, r11, r12 = Rw[j, 1, 0], Rw[j, 1, 1], Rw[j, 1, 2]
        r20, r21, r22 = Rw[j, 2, 0], Rw[j, 2, 1], Rw[j, 2, 2]
        o0, o1, o2 = pos[j, 0], pos[j, 1], pos[j, 2]
        for c in range(3):
            col = nt + 3 * k + c
            j0, j1, j2 = Jr[0, c], Jr[1, c], Jr[2, c]
            w0 = r00 * j0 + r01 * j1 + r02 * j2
            w1 = r10 * j0 + r11 * j1 + r12 * j2
            w2 = r20 * j0 + r21 * j1 + r22 * j2
            row = 0
            for i in range(n_pt):
                e = pts.joint[i]
                if anc[j, e]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, pos[e, 0], pos[e, 1], pos[e, 2], o0, o1, o2)
                    s = pts.sw[i]
                    Jm[row, col] = s * c0
                    Jm[row + 1, col] = s * c1
                    Jm[row + 2, col] = s * c2
                row += 3
            for i in range(n_rc):
                b = rch.base[i]
                if active[i] and anc[j, b]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, pos[b, 0], pos[b, 1], pos[b, 2], o0, o1, o2)
                    g = bhat[i, 0] * c0 + bhat[i, 1] * c1 + bhat[i, 2] * c2
                    Jm[row, col] = -rch.sw[i] * g
                row += 1
            for i in range(n_cl):
                jp = clr.joint[i]
                if cl_act[i] and anc[j, jp]:
                    c0, c1, c2 = _w_cross(w0, w1, w2, cl_p[i, 0], cl_p[i, 1], cl_p[i, 2], o0, o1,
                                          o2)
                    g = clr.normal[i, 0] * c0 + clr.normal[i, 1] * c1 + clr.normal[i, 2] * c2
                    Jm[row, col] = -clr.sw[i] * g
                row += 1
    row = 3 * n_pt + n_rc + n_cl
    for k in range(nt, n):
        Jm[row + k, k] = reg.pose_sw
    row += n
    for k in range(n):
        Jm[row + k, k] = reg.temporal_sw
