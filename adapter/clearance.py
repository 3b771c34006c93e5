"""Limb clearance (beyond the paper, extends Sec. 8; ``AdapterConfig.limb_clearance``).

Sec. 8 rotates only penetrating hands and feet. This keeps the limb bones (upper arm, forearm,
thigh, shin) out of the remote furniture: points sampled along each bone (CLEAR_DENSITY per
bone radius) get the hinge lambda_clearance max(0, c - sd(p))^2 in a solve of each limb's two
joints on the blended pose (after Sec. 8), where c is min(bone radius + margin, the user's own
clearance at the same point in the local room), so only what the adaptation adds is pushed
out. The signed distance is linearised (a half-space per point) and re-linearised
``limb_clearance_iters`` times.

Continuity (issue #16). The set of poses that clear a box is not convex: a thigh over a box
edge can be lifted over the top or swung around the side, and the Sec. 7.3 limb problem leaves
most of that freedom to a pose term of weight 1e-5 (a two-joint limb with a point target has a
three-dimensional null space: swivel and two twists). The first version linearised at the
pose of this frame's limb stage, whose bones are *inside* the furniture, where the gradient of
the signed distance is the normal of the nearest face and flips between top and side across
the box's medial planes; and every frame the solver could land anywhere on that null space.
So the avatar switched between the two local minima: a shin jumped 10-39 cm between two frames
in a thigh swept slowly across a box edge (tests/adapter/test_limb_clearance.py). Two changes
fix it at the root:

- continuation (warm start + linearisation at the previous solution): a limb whose bones cut
  the furniture starts from the previous frame's limb solution applied to this frame's pose,
  and its hinges are linearised *there*. That pose was outside the furniture (cleared one frame
  ago, the user moved ~1 cm since), where the signed distance of a convex piece is C1, so the
  normals turn continuously round an edge and the solution follows one branch;
- conditioning: a term lambda_clearance_ref |x - x_L|^2 pulls the rotation displacements
  toward this frame's plain limb-stage solution x_L (combined with the temporal term when that
  is on), which makes the linearised problem strictly convex: a unique minimiser, continuous in
  the input, and the smallest change of the paper's pose that clears.

The hands (issue #16, "arms while walking"; ``hand_capsule``, off by default): the bones end at
the wrist, but the hand reaches beyond it (the probe's hand capsule); walking through a gap narrower than the
user's, a hanging hand was the deepest part in the cabinets. Its points ride on the hand joint
and keep the hand's world orientation in the pass (as its result does), so a hinge on a hand
point is one on the wrist: n . (wrist + R o) >= b is n . wrist >= b - n . R o.

Cost: the per-object work (which limbs cut, the hinges) runs in the culled kernels of
``adapter.clearance_kernels`` when both rooms' furniture compiles; a frame where no limb cuts
and no correction is carried costs one such call.

Hysteresis on the pushing geoms is not needed (a hinge within ``CLEAR_WINDOW_M`` of its
clearance is kept in the problem, active or not, so the set changes only where the hinge is
zero).
"""

from __future__ import annotations

import math

import numpy as np

from adapter.clearance_kernels import bone_points_into, cutting_mask, hinges_into, stack_rooms
from adapter.config import AdapterConfig
from adapter.kinematics import KinematicModel, fk_into
from adapter.solver import (
    ClearanceTerms,
    LMSettings,
    PointTerms,
    ReachTerms,
    Regularisation,
    Unknowns,
    solve_stage_clear,
)
from adapter.stages import LIMB_NAMES, BodyJoints, Workspace
from adapter.targets import SceneDistances, surface_normals

#: m: a bone point within its clearance plus this of a piece gets a hinge (kept even while it
#: is inactive: one linearisation then serves a step of this size)
CLEAR_WINDOW_M = 0.03
#: m: a user's ankle up to the first height above the floor is planted, fading out by the second
PLANTED_Z_M = (0.12, 0.20)
#: bone sample points per bone radius of length
CLEAR_DENSITY = 2.0
#: m: the most a bone point's lead (its approach over limb_clearance_lead) adds to its clearance
CLEAR_LEAD_MAX_M = 0.1


def rotvecs_to_mats(v: np.ndarray) -> np.ndarray:
    """Rodrigues for a batch: rotation vectors (n, 3) rad -> rotation matrices (n, 3, 3)."""
    th = np.linalg.norm(v, axis=1)
    small = th < 1e-8
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th ** 2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th ** 2 / 24.0, (1.0 - np.cos(ths)) / ths ** 2)
    K = np.zeros((v.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return np.eye(3)[None] + a[:, None, None] * K + b[:, None, None] * (K @ K)


def hand_direction(km: KinematicModel, hand: int) -> np.ndarray:
    """Unit direction (3,) in the hand's frame from the wrist towards the fingers: the mean of
    its children's offsets, else its End Site, else its own offset (-z if all vanish), as the
    bench probe aims its hand capsule."""
    kids = np.nonzero(km.parents == hand)[0]
    if kids.size:
        d = km.offsets[kids].mean(axis=0)
    elif hand in km.skeleton.end_sites:
        d = np.asarray(km.skeleton.end_sites[hand], dtype=float)
    else:
        d = km.offsets[hand]
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-6 else np.array([0.0, 0.0, -1.0])


class LimbClearance:
    """Bone sample points of the four limbs and the clearance pass over them.

    Bone parent -> child on the path ball -> middle -> end effector of each limb gets points at
    t = i/n (i = 1..n, spacing <= its radius) riding on the parent joint; the clearance wanted
    is the bone radius plus the margin. Arrays: ``joint`` (K,), local ``offset`` (K, 3) m,
    ``need`` (K,) m, ``limb`` (K,) in LIMB_NAMES order. ``compiled`` False keeps the numpy
    loops over objects even where both rooms' furniture compiles (the reference of the kernels).
    """

    def __init__(self, cfg: AdapterConfig, km: KinematicModel, roles, joints: BodyJoints,
                 remote: SceneDistances, local: SceneDistances, compiled: bool = True) -> None:
        self.cfg, self.km, self.joints = cfg, km, joints
        self.remote, self.local = remote, local
        r = roles
        r_upper_arm, r_forearm, r_thigh, r_shin = cfg.limb_radii
        chains = [(r.shoulder[s], r.elbow[s], r.hand[s], r_upper_arm, r_forearm) for s in (0, 1)]
        chains += [(r.hip[s], r.knee[s], r.foot[s], r_thigh, r_shin) for s in (0, 1)]
        joint, off, need, limb = [], [], [], []
        for k, (ball, mid, end, r_a, r_b) in enumerate(chains):
            j = int(end)
            while j != int(ball) and j >= 0:
                p = int(km.parents[j])
                rad = r_b if km.ancestor[int(mid), p] else r_a
                length = float(np.linalg.norm(km.offsets[j]))
                n = max(1, math.ceil(CLEAR_DENSITY * length / rad))
                for i in range(1, n + 1):
                    joint.append(p)
                    off.append(km.offsets[j] * (i / n))
                    need.append(rad + cfg.limb_clearance_margin)
                    limb.append(k)
                j = p
        r_hand, l_hand = cfg.hand_capsule
        for k in (0, 1):  # the hand beyond the wrist (the probe's hand capsule)
            h = int(r.hand[k])
            d = hand_direction(km, h)
            n = math.ceil(CLEAR_DENSITY * l_hand / r_hand) if l_hand > 0 else 0
            for i in range(1, n + 1):
                joint.append(h)
                off.append(d * (l_hand * i / n))
                need.append(r_hand + cfg.limb_clearance_margin)
                limb.append(k)
        self.joint = np.array(joint, dtype=np.int64)
        self.offset = np.array(off, dtype=float).reshape(-1, 3)
        self.need = np.array(need, dtype=float)
        self.limb = np.array(limb, dtype=np.int64)
        #: points riding on their limb's end effector (the hand): in a pass they keep the
        #: effector's world orientation of the start pose, as the pass's result does
        self.on_eff = self.joint == joints.effectors[self.limb]
        self._Rw_pts = np.empty((km.n_joints, 3, 3))
        self._pt_eff = np.zeros(2, dtype=np.int64)
        self._no_reach = ReachTerms(np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0),
                                    np.zeros(0))
        J = km.n_joints
        self._Rl_lin = np.empty((J, 3, 3))
        self._pos_lin = np.empty((J, 3))
        self._Rw_lin = np.empty((J, 3, 3))
        self._Rl_start = np.empty((J, 3, 3))
        self._held = np.zeros((4, 2, 3))
        self._ankle_z = np.zeros(4)
        need_max = float(self.need.max()) if self.need.size else 0.0
        grow = need_max + CLEAR_WINDOW_M + CLEAR_LEAD_MAX_M
        aabbs = remote.aabbs
        self._lo, self._hi = aabbs[:, 0] - grow, aabbs[:, 1] + grow
        grow_cut = need_max + CLEAR_LEAD_MAX_M
        self._lo_cut, self._hi_cut = aabbs[:, 0] - grow_cut, aabbs[:, 1] + grow_cut
        #: both rooms' furniture compiles (adapter.distances): the culled kernels of
        #: adapter.clearance_kernels do the per-object work, else the numpy loops below
        self._fast = (compiled and bool(remote.objects) and remote.geoms is not None
                      and local.geoms is not None)
        self._pint = np.stack([self.joint, self.limb], axis=1)
        self._pdat = np.hstack([self.offset, self.need[:, None]])
        self._pts = np.empty((self.joint.shape[0], 3))
        #: the bone points of the previous frame's pose on entry, and their motion over the
        #: lead time (limb_clearance_lead) since then (m)
        self._prev = np.zeros((self.joint.shape[0], 3))
        self._disp = np.zeros((self.joint.shape[0], 3))
        if self._fast:
            self._geoms = tuple(stack_rooms(remote.geoms, local.geoms))
            self._bounds_cut = np.ascontiguousarray(np.stack([self._lo_cut, self._hi_cut], 1))
            self._bounds = np.ascontiguousarray(np.stack([self._lo, self._hi], axis=1))
            self._warm_up()

    def _warm_up(self) -> None:
        """Load (or compile) the kernels now, not in the first frame that needs them."""
        J = self.km.n_joints
        pos, Rw = np.zeros((J, 3)), np.tile(np.eye(3), (J, 1, 1))
        cutting_mask(pos, Rw, pos, Rw, self._pint, self._pdat, self._bounds_cut, *self._geoms,
                     self.cfg.refine_eps, np.zeros((4, 6)), self._pts, self._prev, 0.0,
                     CLEAR_LEAD_MAX_M, self._disp)
        hinges_into(self._pts, pos, Rw, self._pint, self._pdat, np.ones(4, dtype=np.bool_),
                    CLEAR_WINDOW_M, self._bounds, *self._geoms, 1e-5, self._disp,
                    CLEAR_LEAD_MAX_M)

    def _points(self, pos: np.ndarray, Rw: np.ndarray) -> np.ndarray:
        """World positions (K, 3) of the bone sample points in the pose (pos, Rw) (a new
        array)."""
        out = np.empty((self.joint.shape[0], 3))
        bone_points_into(pos, Rw, self._pint, self._pdat, out)
        return out

    def _hinges(self, ws: Workspace, pts: np.ndarray, limbs: np.ndarray | None, window: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """Linearised hinges at the bone points ``pts`` (K, 3): (point index, normal (3,),
        offset b, excess want - sd at pts), for points within their clearance plus ``window``
        of an object; ``limbs`` (bool (4,)) restricts them to those limbs. None if there are
        none. want = min(need, the user's own clearance at the same point)."""
        if self._fast:
            rows = hinges_into(pts, ws.pos_user, ws.Rw_user, self._pint, self._pdat,
                               np.ones(4, dtype=np.bool_) if limbs is None else limbs, window,
                               self._bounds, *self._geoms, 1e-5, self._disp, CLEAR_LEAD_MAX_M)
            return rows if rows[0].shape[0] else None
        J, off, need = self.joint, self.offset, self.need
        near = np.all((pts[:, None, :] >= self._lo[None]) & (pts[:, None, :] <= self._hi[None]),
                      axis=2)
        if limbs is not None:
            near &= limbs[self.limb][:, None]
        if not near.any():
            return None
        rows: list[tuple[np.ndarray, ...]] = []
        for c in np.nonzero(near.any(axis=0))[0]:
            idx = np.nonzero(near[:, c])[0]
            sd = np.asarray(self.remote.objects[c].signed_distance(pts[idx]), float)
            disp = self._disp[idx]
            reach = np.minimum(CLEAR_LEAD_MAX_M, np.linalg.norm(disp, axis=1))
            close = need[idx] + reach + window - sd > 0
            if not close.any():
                continue
            idx, sd, disp = idx[close], sd[close], disp[close]
            n = surface_normals(self.remote.objects[c], pts[idx], sd)
            lead = np.minimum(CLEAR_LEAD_MAX_M,
                              np.maximum(0.0, -np.einsum("ka,ka->k", n, disp)))
            want = need[idx] + lead
            close = want + window - sd > 0
            idx, sd, n, want = idx[close], sd[close], n[close], want[close]
            pu = ws.pos_user[J[idx]] + np.einsum("kab,kb->ka", ws.Rw_user[J[idx]], off[idx])
            sd_u = np.asarray(self.local.objects[c].signed_distance(pu), float)
            excess = np.minimum(want, sd_u) - sd  # keep the user's own contacts
            keep = excess + window > 0
            if not keep.any():
                continue
            idx, excess, n = idx[keep], excess[keep], n[keep]
            rows.append((idx, n, excess + np.einsum("ka,ka->k", n, pts[idx]), excess))
        if not rows:
            return None
        return tuple(np.concatenate([r[i] for r in rows]) for i in range(4))  # type: ignore

    def _linearisation_pose(self, ws: Workspace, root: np.ndarray, base: np.ndarray,
                            limbs: np.ndarray, x: np.ndarray, Rw_eff: np.ndarray) -> np.ndarray:
        """Bone points (K, 3) of the pose ws.Rl with the two joints of each limb k of ``limbs``
        at base[j] exp(x[k]) (x (4, 6)), the end effectors at world orientations Rw_eff."""
        jk = self.joints.limb_joints[limbs].reshape(-1)
        self._Rl_lin[:] = ws.Rl
        self._Rl_lin[jk] = base[jk] @ rotvecs_to_mats(x[limbs].reshape(-1, 3))
        fk_into(self.km.parents, self.km.offsets, root, self._Rl_lin, self._pos_lin,
                self._Rw_lin)
        return self._pass_points(self._pos_lin, self._Rw_lin, Rw_eff)

    def _pass_points(self, pos: np.ndarray, Rw: np.ndarray, Rw_eff: np.ndarray) -> np.ndarray:
        """Bone points (K, 3) of the pose (pos, Rw) with the end effectors' world orientations
        replaced by Rw_eff (4, 3, 3) (a pass keeps them: its hand points follow the wrist)."""
        R = self._Rw_pts
        R[:] = Rw
        R[self.joints.effectors] = Rw_eff
        return self._points(pos, R)

    def push_out(self, ws: Workspace, root: np.ndarray, omega: np.ndarray, reg: float,
                 tmp: float, flags: list[str] | None, dt: float) -> bool:
        """Clear the limb bones of the pose ws.Rl out of the remote furniture (continuation,
        rate-limited: see the module docstring and ``_pass``). Runs on the final pose, after
        the Sec. 8 blend: the correction is smooth by construction and is not blended again
        (blending it would lag it and let a bone sink back in). Each limb's end effector is
        held where the pose has it, with weight lambda_o_limb + lambda_clearance omega_e
        (``omega`` (5,) the key joints' importance; a foot the user has on the floor counts
        as in contact, PLANTED_Z_M): a hand or foot in contact is held as firmly as the bones
        are pushed, so the elbow or knee swivels instead; a leg's ankle is
        kept no lower than it was (not pushed into the floor). True if a limb changed
        (ws.pos/Rw then hold the new FK); appends "clear_<limb>" to ``flags`` (if given).
        """
        if not self.remote.objects:
            return False
        cfg = self.cfg
        cap = cfg.limb_clearance_rate * dt if ws.clear_started else math.inf
        lead_scale = cfg.limb_clearance_lead / dt if ws.clear_started else 0.0
        ws.clear_started = True
        if self._fast:
            mask = cutting_mask(ws.pos, ws.Rw, ws.pos_user, ws.Rw_user, self._pint, self._pdat,
                                self._bounds_cut, *self._geoms, cfg.refine_eps, ws.x_clear,
                                self._pts, self._prev, lead_scale, CLEAR_LEAD_MAX_M, self._disp)
            if mask == 0:  # most frames: no limb cuts the furniture nor carries a correction
                return False
            cutting = (mask & (1 << np.arange(4))) != 0
        else:
            cutting = self._cutting(ws, lead_scale)
        self._Rl_start[:] = ws.Rl
        self._held[:] = ws.pos[self.joints.effectors][:, None, :]
        self._ankle_z[:] = self._held[:, 0, 2]
        sw = np.zeros((4, 2))
        hold = omega[1:5].copy()
        # a foot the user has on the floor is in contact too (ankle within PLANTED_Z_M of it)
        z = ws.pos_user[self.joints.effectors[2:], 2] - self.local.floor_z
        hold[2:] = np.maximum(hold[2:], np.clip((PLANTED_Z_M[1] - z)
                                                / (PLANTED_Z_M[1] - PLANTED_Z_M[0]), 0.0, 1.0))
        sw[:, 0] = np.sqrt(cfg.lambda_o_limb + cfg.lambda_clearance * hold)
        return self._pass(ws, root, self._Rl_start, np.zeros((4, 6)), self._held, sw, reg, tmp,
                          flags, cap, cutting)

    def _cutting(self, ws: Workspace, lead_scale: float) -> np.ndarray:
        """Bool (4,): limbs whose bones in the pose ws.pos/Rw cut remote furniture by more than
        refine_eps beyond the user's own clearance, the lead |disp| added (signed distances
        only, no normals); the bone points' motion over the lead time into ``_disp``. The
        numpy loops over objects (``cutting_mask`` where the furniture compiles)."""
        out = np.zeros(4, dtype=np.bool_)
        J, off = self.joint, self.offset
        pts = self._points(ws.pos, ws.Rw)
        self._disp[:] = lead_scale * (pts - self._prev)
        self._prev[:] = pts
        need = self.need + np.minimum(CLEAR_LEAD_MAX_M, np.linalg.norm(self._disp, axis=1))
        lo, hi = self._lo_cut, self._hi_cut
        near = np.all((pts[:, None, :] >= lo[None]) & (pts[:, None, :] <= hi[None]), axis=2)
        for c in np.nonzero(near.any(axis=0))[0]:
            idx = np.nonzero(near[:, c] & ~out[self.limb])[0]
            if idx.size == 0:
                continue
            sd = np.asarray(self.remote.objects[c].signed_distance(pts[idx]), float)
            close = need[idx] - sd > self.cfg.refine_eps
            if not close.any():
                continue
            idx, sd = idx[close], sd[close]
            pu = ws.pos_user[J[idx]] + np.einsum("kab,kb->ka", ws.Rw_user[J[idx]], off[idx])
            sd_u = np.asarray(self.local.objects[c].signed_distance(pu), float)
            hit = np.minimum(need[idx], sd_u) - sd > self.cfg.refine_eps
            out[np.unique(self.limb[idx[hit]])] = True
        return out

    def _solve_limb(self, ws: Workspace, root: np.ndarray, k: int, Rl_base: np.ndarray,
                    hinges, tgt: np.ndarray, sw: np.ndarray, reg: float, sw_x: float,
                    x_target: np.ndarray, xk: np.ndarray, Rw_eff: np.ndarray) -> None:
        """One LM solve of limb k (rotations Rl_base[jk] exp(x)) with its point terms, the
        clearance hinges of its points and the pull sw_x (x - x_target); xk in/out. A hand
        point p = wrist + Rw_eff o (the hand keeps its world orientation Rw_eff (3, 3)) has the
        hinge n . p >= b as n . wrist >= b - n . Rw_eff o: a hinge on the wrist."""
        idx, nrm, b, _ = hinges
        mine = self.limb[idx] == k
        sel = idx[mine]
        jk = self.joints.limb_joints[k]
        ws.Rl_b[:] = ws.Rl
        ws.Rl_b[jk] = Rl_base[jk]
        eff = self.joints.effectors[k]
        self._pt_eff[:] = eff
        w = math.sqrt(self.cfg.lambda_clearance)
        jt, of, nr, bb = self.joint[sel], self.offset[sel], nrm[mine], b[mine]
        hand = self.on_eff[sel]
        if hand.any():
            jt, of, bb = jt.copy(), of.copy(), bb.copy()
            bb[hand] -= np.einsum("ka,ka->k", nr[hand], of[hand] @ Rw_eff.T)
            jt[hand] = self.km.parents[eff]
            of[hand] = self.km.offsets[eff]
        if k >= 2:  # a leg: its ankle no lower than in the start pose (not pushed into the floor)
            jt = np.append(jt, self.km.parents[eff])
            of = np.vstack([of, self.km.offsets[eff]])
            nr = np.vstack([nr, [0.0, 0.0, 1.0]])
            bb = np.append(bb, self._ankle_z[k])
        terms = ClearanceTerms(jt, of, nr, bb, np.full(jt.shape[0], w))
        solve_stage_clear(self.km.chain, Unknowns(root, ws.Rl_b, jk, False),
                          PointTerms(self._pt_eff, tgt, sw), self._no_reach, terms,
                          Regularisation(reg, sw_x, x_target),
                          LMSettings(self.cfg.max_iter_limb, self.cfg.solver_tol), xk, ws.out)

    def _pass(self, ws: Workspace, root: np.ndarray, base: np.ndarray, x_L: np.ndarray,
              targets: np.ndarray, sw: np.ndarray, reg: float, tmp: float,
              flags: list[str] | None, cap: float, cutting: np.ndarray) -> bool:
        """One clearance pass: limb k's two joints at base[j] exp(x_L[k] + c[k]).

        ws.x_clear (4, 6) is the correction c of the previous frame. A limb whose bones cut
        the furniture at x_L (``cutting`` (4,) bool, ``_cutting``), or that still carries a
        correction, is re-solved from x_L + c_prev with its point terms ``targets`` (4, 2, 3)
        / ``sw`` (4, 2), the hinges linearised at that pose (continuation) and the pull
        lambda_clearance_ref toward x_L (the temporal term, if on, toward x_L + c_prev). The
        new correction moves toward the solution's by at most ``cap`` (m) at any bone point
        (so no joint moves more than that beyond the uncorrected pose's own motion). The pose
        goes to ws.Rl.
        """
        cfg = self.cfg
        carry = np.any(ws.x_clear != 0.0, axis=1)
        limbs = cutting | carry
        if not limbs.any():
            return False
        x_start = x_L + ws.x_clear
        Rw_eff = ws.Rw[self.joints.effectors].copy()  # the hands' and feet's world frames
        p_start = self._linearisation_pose(ws, root, base, limbs, x_start, Rw_eff)
        pts = p_start
        w_t, w_r = tmp ** 2, cfg.lambda_clearance_ref
        sw_x = math.sqrt(w_t + w_r)
        # the temporal and reference terms are one quadratic: the sum's weight, the weighted
        # mean as target
        x_target = (w_t * x_start + w_r * x_L) / max(w_t + w_r, 1e-300)
        x_sol = x_start.copy()
        Rl0 = ws.Rl.copy()
        for _ in range(cfg.limb_clearance_iters):
            hinges = self._hinges(ws, pts, limbs, CLEAR_WINDOW_M)
            if hinges is None:  # nothing near: the plain solution is clear
                x_sol[limbs] = x_L[limbs]
                break
            for k in np.nonzero(limbs)[0]:
                xk = x_sol[k].copy()
                self._solve_limb(ws, root, k, base, hinges, targets[k], sw[k], reg, sw_x,
                                 x_target[k].copy(), xk, Rw_eff[k])
                x_sol[k] = xk
            pts = self._pass_points(ws.pos, ws.Rw, Rw_eff)
        # rate limit: the bone points of x_L + c move at most cap from x_L + c_prev
        c_new = x_sol - x_L
        p_new = self._linearisation_pose(ws, root, base, limbs, x_sol, Rw_eff)
        step = np.linalg.norm(p_new - p_start, axis=1)
        most = np.zeros(4)
        np.maximum.at(most, self.limb, step)
        scale = np.where(most > cap, cap / np.maximum(most, 1e-300), 1.0)
        c = ws.x_clear + scale[:, None] * (c_new - ws.x_clear)
        c[~limbs] = 0.0
        c[np.linalg.norm(c, axis=1) < 1e-4] = 0.0  # rad: a spent correction stops the solves
        ws.x_clear[:] = c
        ws.Rl[:] = Rl0
        jk = self.joints.limb_joints[limbs].reshape(-1)
        ws.Rl[jk] = base[jk] @ rotvecs_to_mats((x_L + c)[limbs].reshape(-1, 3))
        fk_into(self.km.parents, self.km.offsets, root, ws.Rl, ws.pos, ws.Rw)
        # hands and feet keep their world orientation (a sole stays flat when the shin turns)
        eff = self.joints.effectors[limbs]
        par = self.km.parents[eff]
        ws.Rl[eff] = np.transpose(ws.Rw[par], (0, 2, 1)) @ Rw_eff[limbs]
        fk_into(self.km.parents, self.km.offsets, root, ws.Rl, ws.pos, ws.Rw)
        if flags is not None:
            flags.extend(f"clear_{LIMB_NAMES[k]}" for k in np.nonzero(cutting)[0])
        return True
