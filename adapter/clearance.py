"""Limb clearance (beyond the paper, extends Sec. 8; ``AdapterConfig.limb_clearance``).

Sec. 8 rotates only penetrating hands and feet. This keeps the limb bones (upper arm, forearm,
thigh, shin) out of the remote furniture: points sampled along each bone get the hinge
lambda_clearance max(0, c - sd(p))^2 in a second pass of the Sec. 7.3 limb stage, where c is
min(bone radius + margin, the user's own clearance at the same point in the local room), so only
what the adaptation adds is pushed out. The signed distance is linearised at the pose (a
half-space per point) and re-linearised ``limb_clearance_iters`` times.
"""

from __future__ import annotations

import math

import numpy as np

from adapter.config import AdapterConfig
from adapter.kinematics import KinematicModel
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


class LimbClearance:
    """Bone sample points of the four limbs and the clearance pass over them.

    Bone parent -> child on the path ball -> middle -> end effector of each limb gets points at
    t = i/n (i = 1..n, spacing <= its radius) riding on the parent joint; the clearance wanted
    is the bone radius plus the margin. Arrays: ``joint`` (K,), local ``offset`` (K, 3) m,
    ``need`` (K,) m, ``limb`` (K,) in LIMB_NAMES order.
    """

    def __init__(self, cfg: AdapterConfig, km: KinematicModel, roles, joints: BodyJoints,
                 remote: SceneDistances, local: SceneDistances) -> None:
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
                n = max(1, math.ceil(length / rad))
                for i in range(1, n + 1):
                    joint.append(p)
                    off.append(km.offsets[j] * (i / n))
                    need.append(rad + cfg.limb_clearance_margin)
                    limb.append(k)
                j = p
        self.joint = np.array(joint, dtype=np.int64)
        self.offset = np.array(off, dtype=float).reshape(-1, 3)
        self.need = np.array(need, dtype=float)
        self.limb = np.array(limb, dtype=np.int64)
        self._pt_eff = np.zeros(2, dtype=np.int64)
        self._no_reach = ReachTerms(np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0),
                                    np.zeros(0))

    def _hinges(self, ws: Workspace, lo: np.ndarray, hi: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Linearised hinges (point index, normal (3,), offset b) where bones cut furniture."""
        eps = self.cfg.refine_eps
        J, off, need = self.joint, self.offset, self.need
        pts = ws.pos[J] + np.einsum("kab,kb->ka", ws.Rw[J], off)
        near = np.all((pts[:, None, :] >= lo[None]) & (pts[:, None, :] <= hi[None]), axis=2)
        if not near.any():
            return None
        rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (idx, n, b)
        for c in np.nonzero(near.any(axis=0))[0]:
            idx = np.nonzero(near[:, c])[0]
            p = pts[idx]
            sd = np.asarray(self.remote.objects[c].signed_distance(p), float)
            if not np.any(need[idx] - sd > eps):
                continue
            pu = ws.pos_user[J[idx]] + np.einsum("kab,kb->ka", ws.Rw_user[J[idx]], off[idx])
            sd_u = np.asarray(self.local.objects[c].signed_distance(pu), float)
            want = np.minimum(need[idx], sd_u)  # keep the user's own contacts
            excess = want - sd
            if not np.any(excess > eps):
                continue
            keep = excess > -0.02  # hinges near activity (inactive ones cost nothing)
            idx, p, sd, want = idx[keep], p[keep], sd[keep], want[keep]
            n = surface_normals(self.remote.objects[c], p, sd)
            rows.append((idx, n, want - sd + np.einsum("ka,ka->k", n, p)))
        if not rows:
            return None
        return (np.concatenate([r[0] for r in rows]), np.concatenate([r[1] for r in rows]),
                np.concatenate([r[2] for r in rows]))

    def push_out(self, ws: Workspace, root: np.ndarray, reg: float, tmp: float,
                 x_prev: np.ndarray | None, flags: list[str] | None) -> bool:
        """Re-solve each limb with clearance hinges where its bones cut remote furniture.

        Works on ws.Rl (ws.pos/Rw hold its FK). With ``x_prev`` (the limb stage pass) the limb
        starts from ws.Rl_pre (the pose before the limb stage) with its Sec. 7.3 targets and
        weights, warm-started from its solution, and the result is stored as the limb
        solution. With ``x_prev`` None (after the blend, whose lag lets a bone sink back in)
        the limb starts from the current pose, its end effector held where it is (weight
        lambda_o_limb): the smallest push out, not stored. Objects whose bounds (grown by the
        clearance) hold no limb point are skipped. Appends "clear_<limb>" to ``flags`` (if
        given). True if a limb changed (ws.pos/Rw then hold the new FK).
        """
        cfg, km = self.cfg, self.km
        if not self.remote.objects:
            return False
        aabbs = self.remote.aabbs
        grow = float(self.need.max()) if self.need.size else 0.0
        lo, hi = aabbs[:, 0] - grow, aabbs[:, 1] + grow
        changed = False
        for _ in range(cfg.limb_clearance_iters):
            hinges = self._hinges(ws, lo, hi)
            if hinges is None:
                return changed
            idx, nrm, b = hinges
            w = math.sqrt(cfg.lambda_clearance)
            for k in np.unique(self.limb[idx]):
                sel = self.limb[idx] == k
                jk = self.joints.limb_joints[k]
                eff = self.joints.effectors[k]
                ws.Rl_b[:] = ws.Rl
                self._pt_eff[:] = eff
                if x_prev is not None:
                    ws.Rl_b[jk] = ws.Rl_pre[jk]
                    xk, xp = ws.x_limb[k].copy(), x_prev[k].copy()
                    tgt, sw, tw = ws.limb_targets[k], ws.limb_sw[k], tmp
                else:
                    xk, xp = np.zeros(6), np.zeros(6)
                    tgt = np.stack([ws.pos[eff]] * 2)
                    sw, tw = np.array([math.sqrt(cfg.lambda_o_limb), 0.0]), 0.0
                hinges_k = ClearanceTerms(self.joint[idx[sel]], self.offset[idx[sel]], nrm[sel],
                                          b[sel], np.full(int(sel.sum()), w))
                solve_stage_clear(km.chain, Unknowns(root, ws.Rl_b, jk, False),
                                  PointTerms(self._pt_eff, tgt, sw), self._no_reach, hinges_k,
                                  Regularisation(reg, tw, xp),
                                  LMSettings(cfg.max_iter_limb, cfg.solver_tol), xk, ws.out)
                if x_prev is not None:
                    ws.x_limb[k] = xk
                if flags is not None and f"clear_{LIMB_NAMES[k]}" not in flags:
                    flags.append(f"clear_{LIMB_NAMES[k]}")
                changed = True
        return changed
