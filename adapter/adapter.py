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

Where each stage lives: targets (Sec. 5), importance (Sec. 6), stages (Sec. 7 terms and
weights) over solver (LM), refine (Sec. 8 lift and blend), clearance (limb clearance, beyond the
paper), stream (faults, beyond the paper). Streaming faults (None, NaN, a root jump over
``teleport_distance``, a root beyond 1 km or over 1 m outside the local room) never raise: the
last good avatar pose is held and flagged (adapter.stream); the next good frame recovers. Events
of adapted frames: "flip" (a joint turned > 90 deg in one frame), "bad_dt" (dt not finite or
<= 0: 1 / fps used). Other flags: "no_heading" (pelvis facing up or
down: last heading kept), "refined_<effector>" (Sec. 8 lift applied), "clear_<limb>".
Nothing here imports MuJoCo or allocates large arrays per frame.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from adapter.arm_swing import ArmSwing
from adapter.clearance import LimbClearance
from adapter.config import AdapterConfig
from adapter.errors import AdapterError
from adapter.fast_targets import FastTargets
from adapter.footprint import Footprints
from adapter.importance import importance
from adapter.kinematics import KinematicModel, fk_into, mats_to_quats, pose_into
from adapter.limb_targets import MiddleTargets
from adapter.mapping.space import SpaceMapping
from adapter.motion.skeleton import Frame, Motion, Skeleton
from adapter.refine import TemporalBlend, Tips, refine_tips
from adapter.stages import (
    BodyJoints,
    Workspace,
    initial_pose,
    keep_effector_orientation,
    limb_stage,
    root_stage,
    spine_stage,
    temporal_sw,
)
from adapter.stream import StreamGuard, check_dt, held_pose
from adapter.targets import SceneDistances, floor_targets, object_targets, user_heading

STAGES = ("targets", "root", "spine", "limbs", "refine", "blend")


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
        self.local_scene = SceneDistances(pair.local, self.object_names)
        self.remote_scene = SceneDistances(pair.remote, self.object_names)
        self._deltas = np.array([cfg.deltas_for(n) for n in self.object_names]).reshape(-1, 2)

        self.km = km = KinematicModel(skeleton)
        self.joints = BodyJoints.from_roles(km, roles)
        self.fast_targets = FastTargets.build(self.local_scene, mapping, self.object_names,
                                              self.joints.key, self.joints.points,
                                              self.joints.fwd_local, self._deltas, cfg)
        self.footprints = Footprints(cfg, [pair.local.objects[n] for n in self.object_names],
                                     [pair.remote.objects[n] for n in self.object_names])
        self.middles = MiddleTargets(cfg, self.joints.limb_joints, self.joints.effectors,
                                     self.local_scene, mapping, self.object_names)
        self.key = self.joints.key        # root, lhand, rhand, lfoot, rfoot
        self.body = self.joints.points    # body points of the closest-object test
        self.effectors = [int(e) for e in self.joints.effectors]
        self.tips = Tips.of(km, self.joints.effectors)
        self.clearance = LimbClearance(cfg, km, roles, self.joints, self.remote_scene,
                                       self.local_scene)
        self.arm_swing = ArmSwing(cfg, km, roles, self.joints, self.remote_scene,
                                  self.local_scene)
        self.ws = Workspace(km, self.joints)
        self.blend = TemporalBlend(km.n_joints)
        self.guard = StreamGuard(km.n_joints, cfg.teleport_distance, cfg.teleport_accept,
                                 room=getattr(pair.local, "room", None))
        self.history: deque[AvatarFrame] = deque(maxlen=cfg.history_size)
        self.reset()
        self._warm_up()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the stream: warm starts, blend state, fault state, history."""
        self._restart_temporal()
        self.guard.reset()
        self._last_heading = np.array([1.0, 0.0])
        self._last_good: AvatarFrame | None = None
        self.history.clear()

    def _restart_temporal(self) -> None:
        """Forget every state carried from frame to frame (a new stream, or a teleport
        accepted): the stages' warm starts, the blend, the rate-limited corrections."""
        self.ws.clear_warm_starts()
        self.blend.reset()
        self.footprints.reset()
        self.arm_swing.reset()
        self._last_yaw: float | None = None

    def _warm_up(self) -> None:
        """Load (or compile) the numba kernels and touch every buffer now, not in the first step.

        Beyond the paper: a stream's first frame would otherwise cost 0.2-0.3 s. One step on the
        rest pose at the origin runs the root, limb and blend kernels (and compiles the kernels
        they call); the conversion back to quaternions after a late lift is called once here.
        The caller resets the state afterwards, so nothing of this step is kept.
        """
        J = self.km.n_joints
        rest = np.zeros((J, 4))
        rest[:, 0] = 1.0
        # straight into the method, past the stream guard: the origin may lie outside the local
        # room, and a held frame would leave the kernels cold
        self._adapt(Frame(np.zeros(3), rest), 1.0 / self.config.fps, time.perf_counter())
        mats_to_quats(self.ws.Rl, np.empty((J, 4)))
        self.guard.warm_up()
        self.local_scene.warm_up()  # the distance and map kernels the rest pose did not need
        self.remote_scene.warm_up()
        p = np.zeros((1, 3))
        for m in (self.mapping.floor, *self.mapping.objects.values()):
            m.map(p)
            m.jacobian(p)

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
        diags: list[AvatarFrame] = []
        for i in range(F):
            out = self.step(motion.frame(i), dt=dt)
            root[i] = out.root_pos
            rots[i] = out.rotations
            if return_diagnostics:
                diags.append(out)
        avatar = Motion(self.skeleton, motion.fps, root, rots, source=f"avatar<{motion.source}>")
        if return_diagnostics:
            return avatar, diags
        return avatar

    def step(self, frame: Frame | None, dt: float | None = None) -> AvatarFrame:
        """Adapt one streamed user frame (None or NaN frames are held, never raised)."""
        t_start = time.perf_counter()
        dt, dt_flags = check_dt(dt, self.config.fps)
        verdict = self.guard.check(frame)
        if verdict.restart:  # a teleport accepted: the temporal state starts over
            self._restart_temporal()
        if verdict.fault is not None:
            held = held_pose(verdict.fault, self._last_good, self.km.n_joints)
            ms = 1e3 * (time.perf_counter() - t_start)
            out = AvatarFrame(held.root_pos, held.rotations, held.closest_object,
                              held.importance, flags=held.flags + dt_flags,
                              time_ms={"total": ms})
        else:
            out = self._adapt(frame, dt, t_start)
            if verdict.events or dt_flags:
                out.flags = out.flags + verdict.events + dt_flags
            self._last_good = out
        self.history.append(out)
        return out

    # ------------------------------------------------------------------ method
    def _adapt(self, frame: Frame, dt: float, t_start: float) -> AvatarFrame:
        """Secs. 5-8 on one good frame; each stage's time, energy and iterations recorded."""
        cfg, km, jt, ws = self.config, self.km, self.joints, self.ws
        flags: list[str] = []
        energy: dict[str, tuple[float, float]] = {}
        iters: dict[str, int] = {}
        clock = _StageClock(t_start)

        # Sec. 5.2 / 6: user pose, closest local object c, importance omega of the key joints;
        # Sec. 5.1 / 5.2: global placement by F_P (root, yaw) and the key-joint targets
        key_pos = self._user_pose(frame)
        c, omega, _, targets_P, yaw, targets_O = self._targets(key_pos, flags)
        yaw = self._limit_yaw(yaw, dt)  # beyond the paper (issue #16)
        self.footprints(key_pos, targets_P, dt)  # beyond the paper (issue #16)
        c_name = None if c is None else self.object_names[c]
        # Sec. 7: M_init, the user pose with the root at its F_P target, yaw-rotated
        Rz = initial_pose(ws, jt.root, yaw)
        root_init = targets_P[0].copy()
        self.arm_swing(ws, root_init, omega[1:3], dt)  # beyond the paper (adapter/arm_swing.py)
        clock.lap("targets")

        tmp = temporal_sw(cfg, dt)
        root1, energy["root"], iters["root"] = root_stage(cfg, km, jt, ws, omega, targets_P,
                                                          targets_O, root_init, tmp)
        clock.lap("root")
        energy["spine"], iters["spine"] = spine_stage(cfg, km, jt, ws, omega, targets_O, root1,
                                                      tmp)
        clock.lap("spine")
        energy["limbs"], iters["limbs"], _ = limb_stage(cfg, km, jt, ws, omega, targets_P,
                                                        targets_O, root1, tmp,
                                                        self.middles(c, ws.pos_user))
        clock.lap("limbs")
        if cfg.keep_effector_orientation:  # beyond the paper
            keep_effector_orientation(km, jt, ws, Rz, root1)

        # Sec. 8: lift penetrating hand/foot tips, then blend the corrections in time; the
        # blend lags a lift that grows, so what it left below a surface is lifted once more
        # (not stored in the blend state: next frame blends the refined corrections again).
        # Beyond the paper: the limb clearance works on the blended pose (its correction is
        # continuous and rate-limited by itself; blended, it would lag and let bones sink in)
        if cfg.refine:
            self._lift(flags)
        clock.lap("refine")
        alpha, out_root, out_q = self.blend(cfg, dt, ws.Rl_init, ws.Rl, root_init, root1)
        if (cfg.refine and alpha > 0) or cfg.limb_clearance:
            fk_into(km.parents, km.offsets, out_root, ws.Rl, ws.pos, ws.Rw)
            moved = cfg.limb_clearance and self.clearance.push_out(
                ws, out_root, omega, math.sqrt(cfg.lambda_p_limb), tmp, flags, dt)
            if cfg.refine and (alpha > 0 or moved):
                moved = self._lift(None) or moved
            if moved:
                mats_to_quats(ws.Rl, out_q)
        clock.lap("blend")
        return AvatarFrame(out_root, out_q, c_name, omega, targets_P, targets_O, energy, iters,
                           clock.total(), tuple(flags))

    # ------------------------------------------------------------------ Sec. 5-6 pieces
    def _user_pose(self, frame: Frame) -> np.ndarray:
        """User FK into the workspace; the key-joint positions (5, 3) m."""
        ws, km = self.ws, self.km
        pose_into(np.ascontiguousarray(frame.rotations, dtype=float),
                  np.asarray(frame.root_pos, dtype=float), km.parents, km.offsets, ws.Rl_user,
                  ws.pos_user, ws.Rw_user)
        return ws.pos_user[self.joints.key]

    def _targets(self, key_pos: np.ndarray, flags: list[str]
                 ) -> tuple[int | None, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """Secs. 5-6: c, omega (5,), d_key (5,) m, targets_P (5, 3), yaw (rad), targets_O (5, 3).

        In one compiled call (adapter.fast_targets) when the scene and the maps compile, else
        step by step below; the same numbers either way.
        """
        if self.fast_targets is not None:
            t = self.fast_targets(self.ws.pos_user, self.ws.Rw_user[self.joints.root],
                                  self._last_heading)
            if t.heading is None:
                flags.append("no_heading")
            else:
                self._last_heading = t.heading
            return t.c, t.omega, t.d_key, t.targets_P, t.yaw, t.targets_O
        c, omega, d_key = self._closest_and_importance()
        heading = self._heading(flags)
        targets_P, yaw = floor_targets(self.mapping.floor, key_pos, heading, self.config.beta)
        targets_O = self._object_targets(c, key_pos, omega, d_key, targets_P)
        return c, omega, d_key, targets_P, yaw, targets_O

    def _closest_and_importance(self) -> tuple[int | None, np.ndarray, np.ndarray]:
        """Closest local object c by signed distance over the body points (Sec. 5.2), omega (5,)
        (Sec. 6) and the key joints' distances d (5,) m to c (c None and inf without objects)."""
        if not self.local_scene.objects:
            return None, np.zeros(5), np.full(5, np.inf)
        c, sd_c = self.local_scene.closest(self.ws.pos_user[self.joints.points])
        d_key = sd_c[:5]
        dr, de = self._deltas[c]
        omega = importance(d_key, np.array([dr, de, de, de, de]), self.config.falloff)
        return c, omega, d_key

    def _limit_yaw(self, yaw: float, dt: float) -> float:
        """The avatar's yaw offset (rad, Sec. 5.1 Eq. 7) changed by at most yaw_rate_max dt."""
        rate = self.config.yaw_rate_max
        last = self._last_yaw
        if rate > 0 and last is not None:
            d = math.remainder(yaw - last, math.tau)
            lim = rate * dt
            yaw = last + min(max(d, -lim), lim)
        self._last_yaw = yaw
        return yaw

    def _heading(self, flags: list[str]) -> np.ndarray:
        """The user's xy heading (Sec. 5.1 d_hat); the last one if the pelvis faces up/down."""
        heading = user_heading(self.ws.Rw_user[self.joints.root], self.joints.fwd_local)
        if heading is None:
            heading = self._last_heading
            flags.append("no_heading")
        self._last_heading = heading
        return heading

    def _object_targets(self, c: int | None, key_pos: np.ndarray, omega: np.ndarray,
                        d_key: np.ndarray, targets_P: np.ndarray) -> np.ndarray:
        """F_O targets for the closest object c (the F_P targets when there is none)."""
        if c is None:
            return targets_P.copy()
        return object_targets(self.mapping.objects[self.object_names[c]],
                              self.local_scene.objects[c], key_pos, omega, d_key,
                              self.config.contact_clearance)

    def _lift(self, flags: list[str] | None) -> bool:
        """Sec. 8 tip lift on the workspace pose (adapter.refine.refine_tips)."""
        return refine_tips(self.config, self.km.parents, self.joints.effectors, self.tips,
                           self.ws, self.remote_scene, self.local_scene, flags)


class _StageClock:
    """Wall time per stage (ms) since the step started."""

    def __init__(self, t_start: float) -> None:
        self.t_start = self.t_last = t_start
        self.times: dict[str, float] = {}

    def lap(self, stage: str) -> None:
        t = time.perf_counter()
        self.times[stage] = 1e3 * (t - self.t_last)
        self.t_last = t

    def total(self) -> dict[str, float]:
        self.times["total"] = 1e3 * (self.t_last - self.t_start)
        return self.times
