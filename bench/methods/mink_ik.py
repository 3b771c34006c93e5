"""The ``mink`` baseline: what a practitioner builds instead of the paper's solver.

Per frame, the same environment targets the paper's adapter uses (Sec. 5-6, from
:mod:`adapter.targets` and :mod:`adapter.importance`): the closest local object c over body
points, the importance omega of the five key joints, the floor-map targets t_P = F_P(p) (heights
kept) with the avatar yaw from the beta reference point, the object-map targets t_O = F_Oc(p)
(with the contact clearance when ``config.contact_clearance``), blended per key joint as
``t = (1 - omega) t_P + omega t_O``. These are solved by mink's differential IK on the bench's
MuJoCo avatar in the remote room (:func:`bench.probe.avatar_model.build_avatar_model`):

- a frame task per key joint (root, hands, feet): position at t, orientation the user's world
  orientation turned by the avatar yaw;
- a posture task toward the user's pose (root yawed), which keeps the rest of the body;
- collision-avoidance limits between the limb geoms (arms, legs, hands, feet) and the furniture
  geoms of the remote room (mink's velocity damper: the distance may not shrink below
  ``collision_min_distance_m``);
- warm-started from the previous frame's configuration, ``iterations`` QP steps per frame.

Everything here is beyond the paper (the baseline of issue 18); the settings are in
:class:`MinkConfig`. A QP the solver cannot solve (e.g. a limb that starts deep inside furniture)
is retried without the collision limits and flagged ``ik_no_collision_limit``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mink as mk
import numpy as np
from threadpoolctl import ThreadpoolController

from adapter.config import AdapterConfig
from adapter.importance import importance
from adapter.kinematics import KinematicModel, fk_into, quats_to_mats
from adapter.mapping.space import SpaceMapping
from adapter.motion.rotations import quat_mul
from adapter.motion.skeleton import Frame, Skeleton
from adapter.targets import (
    SceneDistances,
    clearance_targets,
    closest_object,
    floor_targets,
    forward_axis_local,
    user_heading,
)
from bench.probe.avatar_model import AVATAR_PREFIX, build_avatar_model


@dataclass(frozen=True)
class MinkConfig:
    """Settings of the IK baseline (beyond the paper; chosen, not tuned, to a practitioner's
    defaults: mink's humanoid examples weight frame tasks ~1 and the posture ~1e-2)."""

    root_position_cost: float = 1.0  # per metre
    root_orientation_cost: float = 1.0  # per radian
    effector_position_cost: float = 1.0
    effector_orientation_cost: float = 0.1
    posture_cost: float = 0.01  # per radian of every ball joint
    damping: float = 1e-3  # Levenberg-Marquardt damping of the QP
    iterations: int = 2  # QP steps per frame (warm-started from the previous frame)
    solver: str = "daqp"
    collision_min_distance_m: float = 0.0  # limbs may touch furniture, not enter it
    collision_detection_distance_m: float = 0.05
    collision_gain: float = 0.85


@dataclass
class MinkFrame:
    """One avatar frame: the pose and what the baseline saw (the bench's diagnostics keys)."""

    root_pos: np.ndarray
    rotations: np.ndarray
    diagnostics: dict[str, Any] = field(default_factory=dict)


class _OneBLASThread:
    """Context: BLAS on one thread while mink builds and solves the QP. Its matrices are ~130 x
    130, where OpenBLAS threads only add spin-waits: on 2 busy cores a frame took 86 ms with 2
    BLAS threads and 27 ms with one (09_05, 2 IK steps). ~20 us per use."""

    def __init__(self) -> None:
        self._libs = [c for c in ThreadpoolController().lib_controllers if c.user_api == "blas"]
        self._prev: list[int] = []

    def __enter__(self) -> None:
        self._prev = [c.get_num_threads() for c in self._libs]
        for c in self._libs:
            c.set_num_threads(1)

    def __exit__(self, *exc: object) -> None:
        for c, n in zip(self._libs, self._prev, strict=True):
            c.set_num_threads(n)


class MinkIK:
    """Per-frame differential IK toward the paper's environment targets (module docstring)."""

    def __init__(self, pair: Any, skeleton: Skeleton, roles: Any,
                 config: AdapterConfig | None = None, settings: MinkConfig | None = None) -> None:
        self.config = cfg = config or AdapterConfig()
        self.settings = st = settings or MinkConfig()
        self.roles = r = roles
        self.mapping = SpaceMapping.from_pair(pair, method=cfg.method)
        self.object_names = tuple(pair.object_names)
        self._local_sd = SceneDistances(pair.local, self.object_names)
        self._deltas = np.array([cfg.deltas_for(n) for n in self.object_names]).reshape(-1, 2)
        self.km = km = KinematicModel(skeleton)
        self.key = np.array(r.key_joints(), dtype=np.int64)
        extra = [r.knee[0], r.knee[1], r.elbow[0], r.elbow[1], r.spine[-1], r.head]
        self.body = np.concatenate([self.key, np.array(extra, dtype=np.int64)])
        self.fwd_local = forward_axis_local(km.rest_pos[r.hip[0]], km.rest_pos[r.hip[1]])

        self.am = am = build_avatar_model(pair.remote, skeleton, roles)
        self.model = model = am.model
        self._inv_perm = np.argsort(am.qpos_perm)
        self._adr = slice(am.qpos_adr, am.qpos_adr + 3 + 4 * km.n_joints)
        names = [AVATAR_PREFIX + skeleton.names[int(j)] for j in self.key]
        self.tasks_key = [
            mk.FrameTask(n, "body",
                           position_cost=st.root_position_cost if k == 0
                           else st.effector_position_cost,
                           orientation_cost=st.root_orientation_cost if k == 0
                           else st.effector_orientation_cost,
                           lm_damping=st.damping)
            for k, n in enumerate(names)]
        self.posture = mk.PostureTask(model, cost=st.posture_cost)
        self.tasks = [*self.tasks_key, self.posture]
        self.limits = self._collision_limits(skeleton, roles)
        self.configuration = mk.Configuration(model)
        self._q = model.qpos0.copy()
        self._Rl = np.empty((km.n_joints, 3, 3))
        self._pos = np.empty((km.n_joints, 3))
        self._Rw = np.empty((km.n_joints, 3, 3))
        self._one_blas_thread = _OneBLASThread()
        self.reset()

    def _collision_limits(self, skeleton: Skeleton, roles: Any) -> list[Any]:
        """mink collision limits: limb geoms (arms from the shoulder, legs from the hip, hands,
        feet) against every furniture geom of the remote room."""
        am = self.am
        anc = self.km.ancestor  # anc[a, j]: a is j or one of its ancestors
        tops = [int(roles.shoulder[s]) for s in (0, 1)] + [int(roles.hip[s]) for s in (0, 1)]
        limb_joints = {j for j in range(skeleton.n_joints) if any(anc[t, j] for t in tops)}
        limb = [int(g) for g, j in zip(am.geom_ids, am.geom_joint, strict=True)
                if int(j) in limb_joints]
        furniture = [int(g) for g in np.flatnonzero(am.geom_column >= 1)]
        if not limb or not furniture:
            return []
        st = self.settings
        return [mk.CollisionAvoidanceLimit(
            self.model, [(limb, furniture)], gain=st.collision_gain,
            minimum_distance_from_collisions=st.collision_min_distance_m,
            collision_detection_distance=st.collision_detection_distance_m)]

    def reset(self) -> None:
        """Forget the stream: the next frame starts from the user's placed pose."""
        self._started = False
        self._last_heading = np.array([1.0, 0.0])

    def step(self, frame: Frame) -> MinkFrame:
        """One user frame in, one avatar frame out (targets, then ``iterations`` IK steps)."""
        cfg, st, km, r = self.config, self.settings, self.km, self.roles
        user_root = np.asarray(frame.root_pos, dtype=float)
        quats_to_mats(np.ascontiguousarray(frame.rotations, dtype=float), self._Rl)
        fk_into(km.parents, km.offsets, user_root, self._Rl, self._pos, self._Rw)
        key_pos = self._pos[self.key]
        flags: list[str] = []

        # --- the paper's environment targets (Secs. 5-6)
        omega = np.zeros(5)
        c_name: str | None = None
        if self.object_names:
            sd = self._local_sd(self._pos[self.body])
            c = closest_object(sd)
            c_name = self.object_names[c]
            d_key = sd[:5, c]
            dr, de = self._deltas[c]
            omega = importance(d_key, np.array([dr, de, de, de, de]), cfg.falloff)
        heading = user_heading(self._Rw[r.root], self.fwd_local)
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
                tc = clearance_targets(self._local_sd.objects[c], fmap, key_pos[live],
                                       d_key[live])
                tO[live] += omega[live, None] * (tc - tO[live])
        else:
            tO = tP.copy()
        target = (1.0 - omega[:, None]) * tP + omega[:, None] * tO

        # --- IK tasks: key frames at the targets, user orientations turned by the yaw
        cy, sy = math.cos(yaw), math.sin(yaw)
        Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        R_key = Rz @ self._Rw[self.key]
        for task, R, p in zip(self.tasks_key, R_key, target, strict=True):
            task.set_target(mk.SE3.from_rotation_and_translation(mk.SO3.from_matrix(R), p))
        rots = np.array(frame.rotations, dtype=float)
        q_yaw = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        rots[r.root] = quat_mul(q_yaw, rots[r.root])
        q_user = self._q.copy()
        q_user[self._adr] = self.am.qpos_of(target[0], rots)
        self.posture.set_target(q_user)
        if not self._started:
            self.configuration.update(q_user)
            self._started = True

        # --- differential IK, warm-started from the previous frame
        dt = 1.0 / cfg.fps
        with self._one_blas_thread:
            for _ in range(st.iterations):
                try:
                    v = mk.solve_ik(self.configuration, self.tasks, dt, st.solver,
                                            damping=st.damping, limits=self.limits)
                except mk.NoSolutionFound:
                    v = mk.solve_ik(self.configuration, self.tasks, dt, st.solver,
                                            damping=st.damping)
                    if "ik_no_collision_limit" not in flags:
                        flags.append("ik_no_collision_limit")
                self.configuration.integrate_inplace(v, dt)
        flat = np.asarray(self.configuration.q[self._adr])[self._inv_perm]
        out_rots = flat[3:].reshape(km.n_joints, 4)
        out_rots = out_rots / np.linalg.norm(out_rots, axis=1, keepdims=True)
        return MinkFrame(flat[:3].copy(), out_rots,
                         {"closest_object": c_name, "importance": omega, "targets_P": tP,
                          "targets_O": tO, "flags": tuple(flags)})


def mink(pair: Any, skeleton: Skeleton, roles: Any, config: AdapterConfig | None = None) -> MinkIK:
    """The ``mink`` method: :class:`MinkIK` with the default :class:`MinkConfig`."""
    return MinkIK(pair, skeleton, roles, config)
