"""The online adapter (paper Sections 5-8): one user frame in, one avatar frame out.

``Adapter(pair, skeleton, roles, config).step(frame)`` reads top to bottom like the paper:

1. user FK; closest local object c by signed distance over body points (Sec. 5.2);
2. importance omega of the five key joints w.r.t. c (Sec. 6);
3. global placement by F_P: root position with the user's height, yaw from the beta reference
   point (Sec. 5.1, Eqs. 3-7), and the F_P / F_Oc targets of the key joints (Eq. 8);
4. three LM stages on displacement maps of the initial pose (Sec. 7): root position (Eq. 13-18),
   spine (Eq. 19-22), each limb (Eq. 23-26), warm-started from the previous frame;
5. Sec. 8: refinement that rotates penetrating hand/foot tips out, then temporal blending of
   the *corrections* relative to the initial pose (NOTES.md: blending displacements, not
   poses), then a second lift of what the blend lag left below the surface.

Blending is defined per second: the previous frame's weight is blend_prev ** (blend_ref_fps * dt)
(``AdapterConfig.blend_weight``). The global placement of step 3 is an instantaneous function of
the current frame and is not blended, so rigidly moved rooms reproduce the user exactly.

Streaming faults (None, NaN, a root jump over ``teleport_distance``) never raise: the last good
avatar pose is held and flagged ("missing", "nan_input", "bad_quaternion", "bad_shape",
"teleport", plus "held"); the next good frame recovers. Other flags: "no_heading" (pelvis facing
up or down: last heading kept), "refined_<effector>" (Sec. 8 lift applied).
Nothing here imports MuJoCo or allocates large arrays per frame.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from adapter.config import AdapterConfig
from adapter.errors import AdapterError
from adapter.importance import importance
from adapter.kinematics import (
    KinematicModel,
    blend_corrections,
    fk_into,
    mats_to_quats,
    quats_to_mats,
)
from adapter.mapping.space import SpaceMapping
from adapter.motion.skeleton import Frame, Motion, Skeleton
from adapter.refine import lift_rotation, soft_lift, tip_depths
from adapter.solver import solve_limbs, solve_stage, solve_stage_clear
from adapter.targets import (
    SceneDistances,
    clearance_targets,
    closest_object,
    floor_targets,
    forward_axis_local,
    surface_normals,
    user_heading,
)

STAGES = ("targets", "root", "spine", "limbs", "refine", "blend")
_LIMBS = ("lhand", "rhand", "lfoot", "rfoot")


@dataclass
class AvatarFrame:
    """One adapted frame and what the adapter saw and did to make it.

    ``root_pos`` (3,) and ``rotations`` (J, 4) wxyz are the avatar pose (same skeleton as the
    user). ``importance`` (5,), ``targets_P`` / ``targets_O`` (5, 3) follow KEY_JOINTS order
    (root, lhand, rhand, lfoot, rfoot). ``energy[stage] = (before, after)``, ``iterations[stage]``,
    ``time_ms[stage]`` per stage; ``flags`` name faults and events ("held", "teleport", ...).
    """

    root_pos: np.ndarray
    rotations: np.ndarray
    closest_object: str | None = None
    importance: np.ndarray = field(default_factory=lambda: np.zeros(5))
    targets_P: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))
    targets_O: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))
    energy: dict[str, tuple[float, float]] = field(default_factory=dict)
    iterations: dict[str, int] = field(default_factory=dict)
    time_ms: dict[str, float] = field(default_factory=dict)
    flags: tuple[str, ...] = ()

    @property
    def time_ms_total(self) -> float:
        """Wall time of the whole step (ms)."""
        return float(self.time_ms.get("total", 0.0))

    @property
    def frame(self) -> Frame:
        return Frame(self.root_pos, self.rotations)


class Adapter:
    """Online motion adaptation from ``pair.local`` (user) to ``pair.remote`` (avatar).

    ``mapping`` (optional) replaces ``SpaceMapping.from_pair(pair, config.method)``: any object
    with ``.floor`` and ``.objects[name]`` point maps (map/jacobian) will do.
    """

    def __init__(self, pair: Any, skeleton: Skeleton, roles: Any,
                 config: AdapterConfig | None = None, mapping: Any = None) -> None:
        self.config = cfg = config or AdapterConfig()
        self.pair = pair
        self.skeleton = skeleton
        self.roles = roles
        if mapping is None:

            mapping = SpaceMapping.from_pair(pair, method=cfg.method)
        self.mapping = mapping
        self.object_names: tuple[str, ...] = tuple(pair.object_names)
        self._local_sd = SceneDistances(pair.local, self.object_names)
        self._remote_sd = SceneDistances(pair.remote, self.object_names)
        self._local_objs = self._local_sd.objects
        self._remote_objs = self._remote_sd.objects
        self._remote_tops = np.array([o.top_z for o in self._remote_objs], dtype=float)
        self._local_tops = np.array([o.top_z for o in self._local_objs], dtype=float)
        self._local_floor = float(getattr(pair.local, "floor_z", 0.0))
        self._remote_floor = float(getattr(pair.remote, "floor_z", 0.0))
        self._deltas = np.array([cfg.deltas_for(n) for n in self.object_names]).reshape(-1, 2)

        self.km = km = KinematicModel(skeleton)
        J = km.n_joints
        r = roles
        self.key = np.array(r.key_joints(), dtype=np.int64)  # root, lhand, rhand, lfoot, rfoot
        self.fwd_local = forward_axis_local(km.rest_pos[r.hip[0]], km.rest_pos[r.hip[1]])
        # body points for the closest-object test: key joints first (rows 0-4), then a few more
        extra = [r.knee[0], r.knee[1], r.elbow[0], r.elbow[1], r.spine[-1], r.head]
        self.body = np.concatenate([self.key, np.array(extra, dtype=np.int64)])
        self.arm_len = np.array([km.limb_length(r.shoulder[s], r.hand[s]) for s in (0, 1)])
        self.leg_len = np.array([km.limb_length(r.hip[s], r.foot[s]) for s in (0, 1)])
        self.spine_vars = np.array([r.root, *r.spine], dtype=np.int64)
        # limbs in KEY_JOINTS order of their end effector: lhand, rhand, lfoot, rfoot
        self._limb_joints = np.array([[r.shoulder[0], r.elbow[0]], [r.shoulder[1], r.elbow[1]],
                                      [r.hip[0], r.knee[0]], [r.hip[1], r.knee[1]]],
                                     dtype=np.int64)
        self.effectors = [int(r.hand[0]), int(r.hand[1]), int(r.foot[0]), int(r.foot[1])]
        self._effectors_arr = np.array(self.effectors, dtype=np.int64)
        self._limb_targets = np.zeros((4, 2, 3))
        self._limb_sw = np.zeros((4, 2))
        self._limb_active = np.zeros(4, dtype=np.bool_)
        self._limb_info = np.zeros((4, 3))
        tips = [km.tip_of(e) for e in self.effectors]
        self._has_tip = np.array([t is not None for t in tips])
        self._tip_owner = np.array([t[0] if t is not None else e
                                    for t, e in zip(tips, self.effectors, strict=True)])
        self._tip_off = np.array([t[1] if t is not None else np.zeros(3) for t in tips])

        self._init_clearance_points()

        # preallocated per-frame buffers
        self._Rl_user = np.empty((J, 3, 3))
        self._pos_user = np.empty((J, 3))
        self._Rw_user = np.empty((J, 3, 3))
        self._Rl_init = np.empty((J, 3, 3))
        self._Rl = np.empty((J, 3, 3))
        self._Rl_b = np.empty((J, 3, 3))
        self._Rl_pre = np.empty((J, 3, 3))
        self._pt_eff = np.zeros(2, dtype=np.int64)
        self._pos = np.empty((J, 3))
        self._Rw = np.empty((J, 3, 3))
        self._info = np.zeros(3)
        self._empty_i = np.zeros(0, dtype=np.int64)
        self._empty_v = np.zeros(0)
        self._empty_p = np.zeros((0, 3))
        self.history: list[AvatarFrame] = []
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the stream: warm starts, blend state, fault state, history."""
        J = self.km.n_joints
        self._x_root = np.zeros(3)
        self._x_spine = np.zeros(3 * len(self.spine_vars))
        self._x_limb = np.zeros((4, 6))
        self._prev_corr_q = np.zeros((J, 4))
        self._prev_corr_q[:, 0] = 1.0
        self._prev_u = np.zeros(3)
        self._has_prev = False
        self._last_heading = np.array([1.0, 0.0])
        self._last_good: AvatarFrame | None = None
        self._last_user_root: np.ndarray | None = None
        self._teleport_candidate: np.ndarray | None = None
        self._teleport_count = 0
        self.history = []

    # ------------------------------------------------------------------ API
    def run(self, motion: Motion, return_diagnostics: bool = False
            ) -> Motion | tuple[Motion, list[AvatarFrame]]:
        """Adapt a clip frame by frame through ``step`` (no look-ahead); dt = 1 / motion.fps."""
        if motion.skeleton.n_joints != self.km.n_joints:
            raise AdapterError(f"motion {motion.source}: {motion.skeleton.n_joints} joints, the "
                               f"adapter was built for {self.km.n_joints}")
        self.reset()
        dt = 1.0 / motion.fps
        F = len(motion)
        root = np.empty((F, 3))
        rots = np.empty((F, self.km.n_joints, 4))
        for i in range(F):
            out = self.step(motion.frame(i), dt=dt)
            root[i] = out.root_pos
            rots[i] = out.rotations
        avatar = Motion(self.skeleton, motion.fps, root, rots, source=f"avatar<{motion.source}>")
        if return_diagnostics:
            return avatar, list(self.history)
        return avatar

    def step(self, frame: Frame | None, dt: float | None = None) -> AvatarFrame:
        """Adapt one streamed user frame (None or NaN frames are held, never raised)."""
        t_start = time.perf_counter()
        dt = 1.0 / self.config.fps if dt is None else float(dt)
        fault = self._check_frame(frame)
        if fault is not None:
            out = self._held(fault, t_start)
        else:
            out = self._adapt(frame, dt, t_start)
            self._last_good = out
        self.history.append(out)
        return out

    # ------------------------------------------------------------------ faults
    def _check_frame(self, frame: Frame | None) -> str | None:
        """Fault name for a bad frame (and teleport bookkeeping), None for a good one."""
        if frame is None:
            return "missing"
        root, rots = np.asarray(frame.root_pos, float), np.asarray(frame.rotations, float)
        if root.shape != (3,) or rots.shape != (self.km.n_joints, 4):
            return "bad_shape"
        if not (np.isfinite(root).all() and np.isfinite(rots).all()):
            return "nan_input"
        if np.any(np.abs(np.linalg.norm(rots, axis=1) - 1.0) > 0.1):
            return "bad_quaternion"  # far from unit norm: corrupt data
        last = self._last_user_root
        if last is not None and np.linalg.norm(root - last) > self.config.teleport_distance:
            cand = self._teleport_candidate
            if cand is not None and np.linalg.norm(root - cand) <= self.config.teleport_distance:
                self._teleport_count += 1
            else:
                self._teleport_count = 1
            self._teleport_candidate = root.copy()
            if self._teleport_count < self.config.teleport_accept:
                return "teleport"
            # the stream really moved: accept it and restart the temporal state
            self._has_prev = False
            self._x_root[:] = 0.0
            self._x_spine[:] = 0.0
            self._x_limb[:] = 0.0
        self._teleport_candidate = None
        self._teleport_count = 0
        self._last_user_root = root.copy()
        return None

    def _held(self, fault: str, t_start: float) -> AvatarFrame:
        """The last good pose (or the rest pose at the origin before any), flagged."""
        last = self._last_good
        if last is None:
            q = np.zeros((self.km.n_joints, 4))
            q[:, 0] = 1.0
            root = np.zeros(3)
            flags: tuple[str, ...] = (fault, "held", "no_good_frame")
            closest, imp = None, np.zeros(5)
        else:
            q, root = last.rotations.copy(), last.root_pos.copy()
            flags = (fault, "held")
            closest, imp = last.closest_object, last.importance.copy()
        ms = 1e3 * (time.perf_counter() - t_start)
        return AvatarFrame(root, q, closest, imp, flags=flags, time_ms={"total": ms})

    # ------------------------------------------------------------------ method
    def _adapt(self, frame: Frame, dt: float, t_start: float) -> AvatarFrame:
        cfg, km, roles = self.config, self.km, self.roles
        P, O = km.parents, km.offsets
        anc = km.ancestor
        flags: list[str] = []
        times: dict[str, float] = {}
        energy: dict[str, tuple[float, float]] = {}
        iters: dict[str, int] = {}
        info = self._info

        # --- user FK (Sec. 7 works on displacement maps of this pose)
        user_root = np.asarray(frame.root_pos, dtype=float)
        quats_to_mats(np.ascontiguousarray(frame.rotations, dtype=float), self._Rl_user)
        fk_into(P, O, user_root, self._Rl_user, self._pos_user, self._Rw_user)
        key_pos = self._pos_user[self.key]

        # --- closest object (Sec. 5.2) and importance (Sec. 6)
        omega = np.zeros(5)
        c_name: str | None = None
        d_key = np.full(5, np.inf)
        if self._local_objs:
            sd = self._local_sd(self._pos_user[self.body])
            c = closest_object(sd)
            c_name = self.object_names[c]
            d_key = sd[:5, c]
            dr, de = self._deltas[c]
            omega = importance(d_key, np.array([dr, de, de, de, de]), cfg.falloff)

        # --- global placement (Sec. 5.1) and key-joint targets (Sec. 5.2)
        heading = user_heading(self._Rw_user[roles.root], self.fwd_local)
        if heading is None:
            heading = self._last_heading
            flags.append("no_heading")
        self._last_heading = heading
        tP, yaw = floor_targets(self.mapping.floor, key_pos, heading, cfg.beta)
        if c_name is not None:
            fmap = self.mapping.objects[c_name]
            tO = np.asarray(fmap.map(key_pos), dtype=float)
            if cfg.contact_clearance and np.any(omega > 0):
                live = omega > 0
                tc = clearance_targets(self._local_objs[c], fmap, key_pos[live], d_key[live])
                tO[live] += omega[live, None] * (tc - tO[live])
        else:
            tO = tP.copy()

        # initial guess M_init: user pose, root moved to p0_bar^P and yaw-rotated (Sec. 7)
        Rl_init = self._Rl_init
        Rl_init[:] = self._Rl_user
        cy, sy = math.cos(yaw), math.sin(yaw)
        Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        Rl_init[roles.root] = Rz @ self._Rl_user[roles.root]
        root_init = tP[0].copy()
        t1 = time.perf_counter()
        times["targets"] = 1e3 * (t1 - t_start)

        tmp = math.sqrt(cfg.temporal_weight) / dt if cfg.temporal_weight > 0 else 0.0
        use_o = 1.0 if cfg.use_Eo else 0.0

        # --- 7.1 root position: 1.5 E_g + 1.5 E_o + 1.0 E_r over u0 (Eq. 13-18)
        w_root = omega[0]
        pt_joint = np.array([roles.root, roles.root], dtype=np.int64)
        pt_target = np.stack([tP[0], tO[0]])
        pt_sw = np.sqrt([cfg.lambda_g * (1.0 - w_root), use_o * cfg.lambda_o_root * w_root])
        lr = cfg.lambda_r if cfg.use_Er else 0.0
        rc_base = np.array([roles.shoulder[0], roles.shoulder[1], roles.hip[0], roles.hip[1],
                            roles.hip[0], roles.hip[1]], dtype=np.int64)
        rc_target = np.stack([tO[1], tO[2], tO[3], tO[4], tP[3], tP[4]])
        rc_len = np.array([self.arm_len[0], self.arm_len[1], self.leg_len[0], self.leg_len[1],
                           self.leg_len[0], self.leg_len[1]])
        rc_sw = np.sqrt(lr * np.array([omega[1], omega[2], omega[3], omega[4],
                                       1.0 - omega[3], 1.0 - omega[4]]))
        x_prev = self._x_root.copy()
        solve_stage(P, O, anc, root_init, Rl_init, self._empty_i, True, pt_joint, pt_target,
                    pt_sw, rc_base, rc_target, rc_len, rc_sw, 0.0, tmp, x_prev,
                    cfg.max_iter_root, cfg.solver_tol, self._x_root, self._Rl, self._pos,
                    self._Rw, info)
        root1 = root_init + self._x_root
        energy["root"] = (float(info[1]), float(info[2]))
        iters["root"] = int(info[0])
        t2 = time.perf_counter()
        times["root"] = 1e3 * (t2 - t1)

        # --- 7.2 spine: 1.0 E_S + 1e-4 E_P over root + spine rotations (Eq. 19-22)
        ls = cfg.lambda_s if cfg.use_ES else 0.0
        rc_sw_s = np.sqrt(ls * omega[1:3])
        # beyond the paper (keep_user_pose): a pose term fading in as the hands leave objects,
        # so the spine returns continuously (with 1e-4 alone any omega > ~1e-3 bends it fully)
        keep = (1.0 - float(np.max(omega[1:3]))) if cfg.keep_user_pose else 0.0
        lp_spine = cfg.lambda_p_spine + cfg.lambda_keep_spine * keep
        if np.any(rc_sw_s > 0) or (tmp > 0 and np.any(self._x_spine != 0)):
            x_prev = self._x_spine.copy()
            solve_stage(P, O, anc, root1, Rl_init, self.spine_vars, False, self._empty_i,
                        self._empty_p, self._empty_v, rc_base[:2], rc_target[:2], rc_len[:2],
                        rc_sw_s, math.sqrt(lp_spine), tmp, x_prev, cfg.max_iter_spine,
                        cfg.solver_tol, self._x_spine, self._Rl, self._pos, self._Rw, info)
            energy["spine"] = (float(info[1]), float(info[2]))
            iters["spine"] = int(info[0])
        else:
            self._x_spine[:] = 0.0
            self._Rl[:] = Rl_init
            energy["spine"] = (0.0, 0.0)
            iters["spine"] = 0
        t3 = time.perf_counter()
        times["spine"] = 1e3 * (t3 - t2)

        # --- 7.3 limbs: 10 E_o + 10 E_f + 1e-5 E_P, each limb on its two joints (Eq. 23-26)
        reg = math.sqrt(cfg.lambda_p_limb)
        fk_into(P, O, root1, self._Rl, self._pos, self._Rw)
        tgt, sw, active = self._limb_targets, self._limb_sw, self._limb_active
        for k, eff in enumerate(self.effectors):
            w = omega[k + 1]
            tgt[k, 0] = tO[k + 1]
            wo = use_o * cfg.lambda_o_limb * w
            if k >= 2:
                wf = cfg.lambda_f * (1.0 - w) if cfg.use_Ef else 0.0
                tgt[k, 1] = tP[k + 1]
            else:
                # beyond the paper (keep_user_pose): the arm's analogue of E_f, the hand where
                # the placed user pose has it, weight (1 - omega): the paper's arm minimiser
                # does not depend on omega (E_P = 1e-5 only), so the hand snaps back at omega 0
                wf = cfg.lambda_f * (1.0 - w) if cfg.keep_user_pose else 0.0
                tgt[k, 1] = self._pos[eff]
            sw[k, 0], sw[k, 1] = math.sqrt(wo), math.sqrt(wf)
            active[k] = wo > 0 or wf > 0 or (tmp > 0 and bool(np.any(self._x_limb[k] != 0)))
        linfo = self._limb_info
        x_limb_prev = self._x_limb.copy()
        if cfg.limb_clearance:
            self._Rl_pre[:] = self._Rl
        solve_limbs(P, O, anc, root1, self._Rl, self._limb_joints, self._effectors_arr, tgt, sw,
                    active, reg, tmp, self._x_limb, x_limb_prev, cfg.max_iter_limb,
                    cfg.solver_tol, self._Rl_b, self._pos, self._Rw, linfo)
        n_it = int(linfo[:, 0].sum())
        e_before, e_after = float(linfo[:, 1].sum()), float(linfo[:, 2].sum())
        energy["limbs"] = (e_before, e_after)
        iters["limbs"] = n_it
        fk_into(P, O, root1, self._Rl, self._pos, self._Rw)
        # beyond the paper (limb_clearance): a second limb pass pushing the bones out of the
        # remote furniture where they are deeper than the user's own limbs are in the local room
        if cfg.limb_clearance and self._remote_objs:
            self._limb_clearance(root1, reg, tmp, x_limb_prev, flags)
        t4 = time.perf_counter()
        times["limbs"] = 1e3 * (t4 - t3)

        # beyond the paper (keep_effector_orientation): hands and feet keep the world
        # orientation they have in M_init (the user's, yaw-rotated) instead of their local
        # rotation, so a sole flat on the floor stays flat when the IK bends the shin
        if cfg.keep_effector_orientation:
            for e in self.effectors:
                p = int(P[e])
                self._Rl[e] = self._Rw[p].T @ (Rz @ self._Rw_user[e])
            fk_into(P, O, root1, self._Rl, self._pos, self._Rw)

        # --- 8 refinement: lift penetrating hand/foot tips by rotating the end effector
        if cfg.refine:
            self._refine(flags)
        t5 = time.perf_counter()
        times["refine"] = 1e3 * (t5 - t4)

        # --- 8 temporal blending of the corrections relative to M_init (per second); the
        # blend lags a lift that grows, so the residual depth is lifted once more after it
        # (not stored in the blend state: next frame blends the refined corrections again)
        alpha = cfg.blend_weight(dt) if self._has_prev else 0.0
        u = root1 - root_init
        if alpha > 0:
            u = alpha * self._prev_u + (1.0 - alpha) * u
        out_q = np.empty((km.n_joints, 4))
        blend_corrections(Rl_init, self._Rl, self._prev_corr_q, alpha, out_q)
        self._prev_u[:] = u
        self._has_prev = True
        if (cfg.refine or cfg.limb_clearance) and alpha > 0:
            fk_into(P, O, root_init + u, self._Rl, self._pos, self._Rw)
            moved = False
            if cfg.limb_clearance and self._remote_objs:
                moved = self._limb_clearance(root_init + u, reg, 0.0, None, None)
            if cfg.refine:
                moved = self._refine(None) or moved
            if moved:
                mats_to_quats(self._Rl, out_q)
        t6 = time.perf_counter()
        times["blend"] = 1e3 * (t6 - t5)
        out_root = root_init + u
        times["total"] = 1e3 * (t6 - t_start)
        return AvatarFrame(out_root, out_q, c_name, omega, tP, tO, energy, iters, times,
                           tuple(flags))

    def _refine(self, flags: list[str] | None) -> bool:
        """Sec. 8: rotate each hand/foot whose tip is below the floor or an object top.

        Works on self._Rl with self._pos/_Rw holding its FK; True if a rotation was changed.
        """
        cfg, km = self.config, self.km
        pos, Rw = self._pos, self._Rw
        own, off = self._tip_owner, self._tip_off
        tips = pos[own] + np.einsum("kab,kb->ka", Rw[own], off)
        depth = tip_depths(tips, self._remote_objs, self._remote_tops, self._remote_floor,
                           self._remote_sd.aabbs)
        if not np.any(depth > cfg.refine_eps):
            return False
        if cfg.refine_mode == "excess":
            pu, Ru = self._pos_user, self._Rw_user
            tips_u = pu[own] + np.einsum("kab,kb->ka", Ru[own], off)
            du = tip_depths(tips_u, self._local_objs, self._local_tops, self._local_floor,
                            self._local_sd.aabbs)
            depth = depth - np.maximum(du, 0.0)
        depth = soft_lift(depth, cfg.refine_soft)
        changed = False
        for k, e in enumerate(self.effectors):
            if not self._has_tip[k] or depth[k] <= cfg.refine_eps:
                continue
            a = tips[k] - pos[e]
            R = lift_rotation(a, float(depth[k]))
            p = int(km.parents[e])
            self._Rl[e] = Rw[p].T @ (R @ Rw[e])
            changed = True
            if flags is not None:
                flags.append(f"refined_{('lhand', 'rhand', 'lfoot', 'rfoot')[k]}")
        return changed

    # ------------------------------------------------------------------ limb clearance
    def _init_clearance_points(self) -> None:
        """Sample points along the limb bones (beyond the paper, config.limb_clearance).

        Bone parent -> child on the path ball -> middle -> end effector of each limb gets points
        at t = i/n (i = 1..n, spacing <= its radius) riding on the parent joint; the clearance
        wanted is the bone radius plus the margin. Arrays: joint (K,), local offset (K, 3),
        clearance (K,), limb (K,) in KEY_JOINTS order of the effectors.
        """
        cfg, km, r = self.config, self.km, self.roles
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
        self._cl_joint = np.array(joint, dtype=np.int64)
        self._cl_off = np.array(off, dtype=float).reshape(-1, 3)
        self._cl_need = np.array(need, dtype=float)
        self._cl_limb = np.array(limb, dtype=np.int64)

    def _limb_clearance(self, root1: np.ndarray, reg: float, tmp: float,
                        x_prev: np.ndarray | None, flags: list[str] | None) -> bool:
        """Re-solve each limb with clearance hinges where its bones cut remote furniture.

        Works on self._Rl (pos/_Rw hold its FK). With ``x_prev`` (the limb stage pass) the limb
        starts from self._Rl_pre (the pose before the limb stage) with its Sec. 7.3 targets
        and weights, warm-started from its solution, and the result is stored as the limb
        solution. With ``x_prev`` None (after the blend, whose lag lets a bone sink back in)
        the limb starts from the current pose, its end effector held where it is (weight
        lambda_o_limb): the smallest push out, not stored. Objects whose bounds (grown by the
        clearance) hold no limb point are skipped. True if a limb changed (pos/_Rw then hold
        the new FK).
        """
        cfg = self.config
        eps = cfg.refine_eps
        aabbs = self._remote_sd.aabbs
        grow = float(self._cl_need.max()) if self._cl_need.size else 0.0
        lo, hi = aabbs[:, 0] - grow, aabbs[:, 1] + grow
        J, off, need, limb = self._cl_joint, self._cl_off, self._cl_need, self._cl_limb
        changed = False
        for _ in range(cfg.limb_clearance_iters):
            pos, Rw = self._pos, self._Rw
            pts = pos[J] + np.einsum("kab,kb->ka", Rw[J], off)
            near = np.all((pts[:, None, :] >= lo[None]) & (pts[:, None, :] <= hi[None]), axis=2)
            if not near.any():
                return changed
            rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (idx, n, b)
            for c in np.nonzero(near.any(axis=0))[0]:
                idx = np.nonzero(near[:, c])[0]
                p = pts[idx]
                sd = np.asarray(self._remote_objs[c].signed_distance(p), float)
                if not np.any(need[idx] - sd > eps):
                    continue
                pu = self._pos_user[J[idx]] + np.einsum("kab,kb->ka", self._Rw_user[J[idx]],
                                                        off[idx])
                sd_u = np.asarray(self._local_objs[c].signed_distance(pu), float)
                want = np.minimum(need[idx], sd_u)  # keep the user's own contacts
                excess = want - sd
                if not np.any(excess > eps):
                    continue
                keep = excess > -0.02  # hinges near activity (inactive ones cost nothing)
                idx, p, sd, want = idx[keep], p[keep], sd[keep], want[keep]
                n = surface_normals(self._remote_objs[c], p, sd)
                rows.append((idx, n, want - sd + np.einsum("ka,ka->k", n, p)))
            if not rows:
                return changed
            idx = np.concatenate([r[0] for r in rows])
            nrm = np.concatenate([r[1] for r in rows])
            b = np.concatenate([r[2] for r in rows])
            w = math.sqrt(cfg.lambda_clearance)
            for k in np.unique(limb[idx]):
                sel = limb[idx] == k
                jk = self._limb_joints[k]
                self._Rl_b[:] = self._Rl
                self._pt_eff[:] = self.effectors[k]
                if x_prev is not None:
                    self._Rl_b[jk] = self._Rl_pre[jk]
                    xk, xp = self._x_limb[k].copy(), x_prev[k].copy()
                    tgt, sw, tw = self._limb_targets[k], self._limb_sw[k], tmp
                else:
                    xk, xp = np.zeros(6), np.zeros(6)
                    tgt = np.stack([self._pos[self.effectors[k]]] * 2)
                    sw, tw = np.array([math.sqrt(cfg.lambda_o_limb), 0.0]), 0.0
                solve_stage_clear(self.km.parents, self.km.offsets, self.km.ancestor, root1,
                                  self._Rl_b, jk, False, self._pt_eff, tgt, sw, self._empty_i,
                                  self._empty_p, self._empty_v, self._empty_v, J[idx[sel]],
                                  off[idx[sel]], nrm[sel], b[sel], np.full(int(sel.sum()), w),
                                  reg, tw, xp, cfg.max_iter_limb, cfg.solver_tol, xk, self._Rl,
                                  self._pos, self._Rw, self._info)
                if x_prev is not None:
                    self._x_limb[k] = xk
                if flags is not None and f"clear_{_LIMBS[k]}" not in flags:
                    flags.append(f"clear_{_LIMBS[k]}")
                changed = True
        return changed
