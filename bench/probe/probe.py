"""Kinematic MuJoCo probe: penetration, clearance and contact distances of an avatar in a scene.

Per frame: qpos from the pose, ``mj_kinematics`` + ``mj_collision``, and the contact list read as
arrays (``data.contact.dist``, ``.geom``; no Python loop over contacts). The penetration depth of
every avatar geom into the floor and into each piece of furniture is the exact, defined one of
bench.probe.depth (deepest point of the geom below the surface, from the geom poses; see
docs/METRICS.md), not the contacts' narrow-phase depth, which is kept as ``contact_depth`` for
cross-checks only. Via the key-joint geoms' collision margin the contacts give the signed distance
of the pelvis, hands and feet to furniture closer than the margin (a penetrating pair reads minus
its exact depth). Key joints farther than the margin but possibly within
``distmax`` (bounding-sphere test) get ``mj_geomDistance`` in a second pass; beyond that the
distance is reported as ``distmax``. The lowest body point is computed analytically from the
geom poses (capsule, sphere, box), so floor float is known even without a contact.

Units: metres. Signs: depth >= 0 (0 = not penetrating); distances and heights are signed
(negative = inside / below the floor).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, NamedTuple

import mujoco
import numpy as np

from adapter.motion.skeleton import Motion, Skeleton
from bench.errors import BenchError
from bench.probe.avatar_model import AvatarModel, BodyShape, build_avatar_model
from bench.probe.depth import ExactDepth
from bench.probe.kernels import distance_candidates

if TYPE_CHECKING:
    from adapter.motion.roles import Roles


@dataclass(frozen=True)
class ProbeConfig:
    """Probe settings (bench choices, not from the paper)."""

    distmax: float = 0.5  # m: key-joint distances are exact below this, capped at it above
    chunk: int = 2048  # frames per buffer block (bounds memory on long clips)
    max_contacts_per_frame: int = 256


DISTANCE_BOUND_TOL = 1e-5  # m: slack of the distance pass's lower bounds against MuJoCo's results


class ProbeFrame(NamedTuple):
    """One frame's measurements (see ProbeResult for the meaning of each field)."""

    lowest: float
    depth: np.ndarray  # (G, 1 + n_objects)
    key_dist: np.ndarray  # (5, n_objects)
    key_height: np.ndarray  # (5,)
    joint_pos: np.ndarray  # (J, 3)
    foot_points: np.ndarray  # (4, 3)


@dataclass(frozen=True, eq=False)
class ProbeResult:
    """Arrays over F frames of one motion in one scene.

    ``lowest`` (F,) height of the lowest avatar point above the floor (m, negative below);
    ``depth`` (F, G, 1 + n_objects) exact penetration depth of each avatar geom into the floor
    (column 0: max(0, -its lowest point)) and into object k (column 1 + k: its deepest point
    below the surface of one of k's geoms), m >= 0; ``contact_depth`` the same layout from
    MuJoCo's contacts (narrow-phase depth, release-dependent: cross-checks only); ``key_dist``
    (F, 5, n_objects) signed distance from the key-joint geoms (root = pelvis, lhand, rhand,
    lfoot, rfoot) to each object (minus the exact depth when penetrating), capped at
    ``distmax``; ``key_height`` (F, 5) lowest point of each key joint's geoms above the floor;
    ``joint_pos`` (F, J, 3) world joint positions; ``foot_points`` (F, 4, 3) world positions of
    the sole's heel and toe ends (lheel, ltoe, rheel, rtoe), the points the skating metrics
    follow; ``floor_z`` floor height (m).
    """

    object_names: tuple[str, ...]
    lowest: np.ndarray
    depth: np.ndarray
    key_dist: np.ndarray
    key_height: np.ndarray
    joint_pos: np.ndarray
    foot_points: np.ndarray
    geom_joint: np.ndarray
    distmax: float
    floor_z: float
    contact_depth: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return self.lowest.shape[0]

    @cached_property
    def floor_depth(self) -> np.ndarray:
        """(F,) deepest avatar point below the floor plane (m) = max(0, -lowest)."""
        return self.depth[:, :, 0].max(axis=1)

    @cached_property
    def object_depth(self) -> np.ndarray:
        """(F, n_objects) deepest avatar geom inside each object (m)."""
        return self.depth[:, :, 1:].max(axis=1)

    @cached_property
    def furniture_depth(self) -> np.ndarray:
        """(F,) deepest penetration into any furniture (m); 0 when there is none."""
        od = self.object_depth
        return od.max(axis=1) if od.shape[1] else np.zeros(self.n_frames)

    def frame(self, t: int) -> ProbeFrame:
        return ProbeFrame(float(self.lowest[t]), self.depth[t], self.key_dist[t],
                          self.key_height[t], self.joint_pos[t], self.foot_points[t])

    @property
    def foot_point_height(self) -> np.ndarray:
        """(F, 4) height of the heel and toe sole points above the floor (m)."""
        return self.foot_points[..., 2] - self.floor_z


class Probe:
    """MuJoCo avatar + scene, measured frame by frame (kinematic playback, no dynamics)."""

    def __init__(self, scene: Any, skeleton: Skeleton, roles: Roles,
                 config: ProbeConfig | None = None, shape: BodyShape | None = None) -> None:
        self.config = config or ProbeConfig()
        self.avatar: AvatarModel = build_avatar_model(scene, skeleton, roles, shape)
        self.skeleton = skeleton
        a = self.avatar
        m = self.model = a.model
        self.data = mujoco.MjData(m)
        self.n_objects = len(a.object_names)
        self._g0 = int(a.geom_ids[0])
        self._G = len(a.geom_ids)
        if not np.array_equal(a.geom_ids, np.arange(self._g0, self._g0 + self._G)):
            raise BenchError("avatar geoms are not one contiguous block of geom ids")
        b0 = int(a.body_ids[0])
        J = skeleton.n_joints
        self._bodies: slice | np.ndarray = (
            slice(b0, b0 + J) if np.array_equal(a.body_ids, np.arange(b0, b0 + J)) else a.body_ids)
        self._qs = slice(a.qpos_adr, a.qpos_adr + 3 + 4 * J)
        # per avatar geom: lowest point = z - sum_k |R[2,k]| ext_k - radius
        types = m.geom_type[a.geom_ids]
        size = m.geom_size[a.geom_ids]
        self._ext = np.zeros((self._G, 3))
        self._rad = np.zeros(self._G)
        box = types == mujoco.mjtGeom.mjGEOM_BOX
        cap = types == mujoco.mjtGeom.mjGEOM_CAPSULE
        sph = types == mujoco.mjtGeom.mjGEOM_SPHERE
        self._ext[box] = size[box]
        self._ext[cap, 2] = size[cap, 1]
        self._rad[cap | sph] = size[cap | sph, 0]
        # heel end of each main foot box, toe end of each toe box (geom frame: x forward)
        fg = a.foot_geoms  # (2, 2): (main, toe) per foot
        self._foot_idx = np.array([fg[0, 0], fg[0, 1], fg[1, 0], fg[1, 1]])
        fs = size[self._foot_idx]
        self._foot_local = np.stack([-fs[:, 0], np.zeros(4), -fs[:, 2]], axis=1)
        self._foot_local[1::2, 0] *= -1
        # contact pair -> (avatar geom local index, column) lookup over all geom ids
        self._local = np.full(m.ngeom, -1)
        self._local[a.geom_ids] = np.arange(self._G)
        # key geoms for the mj_geomDistance pass (the furniture geoms: self._exact.furn)
        self._key_local = np.nonzero(a.geom_key >= 0)[0]
        self._key_of_local = a.geom_key
        mujoco.mj_kinematics(m, self.data)
        self._exact = ExactDepth(m, self.data, a.geom_ids, a.geom_column)
        self._margin = float(m.geom_margin[a.geom_ids[self._key_local]].min()) \
            if len(self._key_local) else 0.0

    @property
    def object_names(self) -> tuple[str, ...]:
        return self.avatar.object_names

    @property
    def exact_depth(self) -> ExactDepth:
        """The scene's furniture geoms and the avatar's shapes (exact penetration, contacts)."""
        return self._exact

    def measure(self, root_pos: np.ndarray, rotations: np.ndarray) -> ProbeFrame:
        """Measure one pose: root position (3,) m and local wxyz rotations (J, 4)."""
        root = np.asarray(root_pos, dtype=float)[None]
        return self._run(root, np.asarray(rotations, dtype=float)[None]).frame(0)

    def measure_motion(self, motion: Motion, per_geom: bool = True) -> ProbeResult:
        """Measure every frame of ``motion`` (its skeleton must be the probe's).

        ``per_geom=False`` keeps memory bounded on long clips (evaluation): ``depth`` is then
        (F, 1, 1 + n_objects), the deepest of all avatar geoms per column (so ``floor_depth``,
        ``object_depth`` and ``furniture_depth`` are the same numbers), and ``contact_depth``
        is None; every other array is as with ``per_geom=True``.
        """
        if motion.skeleton.n_joints != self.skeleton.n_joints:
            raise BenchError(f"motion {motion.source}: {motion.skeleton.n_joints} joints, probe "
                             f"avatar has {self.skeleton.n_joints}")
        return self._run(motion.root_pos, motion.rotations, per_geom)

    @contextlib.contextmanager
    def _key_contacts_only(self) -> Iterator[None]:
        """Within the block, mj_collision collides only key-joint geoms with furniture: the only
        contacts a ``per_geom=False`` run reads (its depths are exact, from the geom poses, and
        its contact depth is not kept). Each contact depends on its pair alone, so those read
        are the same; the floor's and the other limbs' (most of a frame's) are not made."""
        m = self.model
        off = np.ones(m.ngeom, bool)
        off[self._exact.furn] = False
        off[self.avatar.geom_ids[self._key_local]] = False
        saved = m.geom_contype[off].copy(), m.geom_conaffinity[off].copy()
        m.geom_contype[off], m.geom_conaffinity[off] = 0, 0
        try:
            yield
        finally:
            m.geom_contype[off], m.geom_conaffinity[off] = saved

    def _run(self, root: np.ndarray, rot: np.ndarray, per_geom: bool = True) -> ProbeResult:
        """Measure poses root (F, 3) / rot (F, J, 4), ``ProbeConfig.chunk`` frames at a time
        (their qpos too: a long clip's (F, 3 + 4J) qpos is never held whole)."""
        bad = ~(np.isfinite(root).all(axis=1) & np.isfinite(rot).all(axis=(1, 2)))
        if bad.any():  # MuJoCo's collision code segfaults on NaN geom poses: refuse them
            first = np.flatnonzero(bad)
            raise BenchError(f"probe: {len(first)} pose(s) with NaN/inf values, first at frame "
                             f"{int(first[0])} (hold or drop bad frames before probing)")
        if per_geom:
            return self._run_chunks(root, rot, True)
        with self._key_contacts_only():
            return self._run_chunks(root, rot, False)

    def _run_chunks(self, root: np.ndarray, rot: np.ndarray, per_geom: bool) -> ProbeResult:
        F, J, G, n_obj = root.shape[0], self.skeleton.n_joints, self._G, self.n_objects
        cfg = self.config
        C = min(cfg.chunk, F)
        lowest = np.empty(F)
        key_dist = np.full((F, 5, n_obj), cfg.distmax)
        key_height = np.empty((F, 5))
        joint_pos = np.empty((F, J, 3))
        foot_points = np.empty((F, 4, 3))
        if per_geom:
            depth = np.zeros((F, G, 1 + n_obj))
            contact_depth: np.ndarray | None = np.zeros((F, G, 1 + n_obj))
        else:  # per-chunk buffers, reduced over the geoms into depth (F, 1, 1 + n_obj)
            depth = np.zeros((F, 1, 1 + n_obj))
            contact_depth = None
            d_buf, c_buf = np.zeros((C, G, 1 + n_obj)), np.zeros((C, G, 1 + n_obj))
        gx = np.empty((C, G, 3))
        gm = np.empty((C, G, 9))  # geom rotation matrices, row-major
        cap = C * cfg.max_contacts_per_frame
        cf = np.empty(cap, dtype=int)
        cg = np.empty((cap, 2), dtype=int)
        cd = np.empty(cap)
        for s in range(0, F, C):
            e = min(s + C, F)
            Q = self.avatar.qpos_of(root[s:e], rot[s:e])
            n_c = self._play(Q, gx, gm, joint_pos[s:e], cf, cg, cd)
            n = e - s
            if per_geom:
                dep, cdep = depth[s:e], contact_depth[s:e]
            else:
                dep, cdep = d_buf[:n], c_buf[:n]
                cdep[:] = 0.0
            low = gx[:n, :, 2] - np.einsum("fgk,gk->fg", np.abs(gm[:n, :, 6:9]), self._ext)
            low -= self._rad
            fg = self._foot_idx
            R = gm[:n, fg].reshape(n, 4, 3, 3)
            foot_points[s:e] = gx[:n, fg] + np.einsum("fpab,pb->fpa", R, self._foot_local)
            low -= self.avatar.floor_z
            lowest[s:e] = low.min(axis=1)
            dep[:, :, 0] = np.maximum(-low, 0.0)
            dep[:, :, 1:] = self._exact.depths(gx[:n], gm[:n], n_obj)
            for k in range(5):
                sel = self._key_of_local == k
                key_height[s:e, k] = low[:, sel].min(axis=1) if sel.any() else np.nan
            kd = key_dist[s:e]
            self._contacts(0, cf[:n_c], cg[:n_c], cd[:n_c], cdep, kd)
            if n_obj and len(self._key_local):
                self._distance_pass(gx[:n], gm[:n], kd)
                self._exact_key_dist(dep, kd)
            if not per_geom:
                depth[s:e, 0] = dep.max(axis=1)
        return ProbeResult(self.object_names, lowest, depth, key_dist, key_height, joint_pos,
                           foot_points, self.avatar.geom_joint, cfg.distmax,
                           self.avatar.floor_z, contact_depth)

    def _exact_key_dist(self, depth: np.ndarray, key_dist: np.ndarray) -> None:
        """Penetrating key joints read minus their exact depth; MuJoCo's (narrow-phase) negative
        distances are replaced, so a contact's sign and depth never depend on the release."""
        kd = np.zeros(key_dist.shape)
        for k in range(5):
            sel = self._key_of_local == k
            if sel.any():
                kd[:, k] = depth[:, sel, 1:].max(axis=1)
        key_dist[:] = np.where(kd > 0.0, -kd, np.maximum(key_dist, 0.0))

    def _play(self, Q: np.ndarray, gx: np.ndarray, gm: np.ndarray, jp: np.ndarray,
              cf: np.ndarray, cg: np.ndarray, cd: np.ndarray) -> int:
        """Hot loop: kinematics + collision per frame, copying into preallocated buffers."""
        m, d = self.model, self.data
        qpos, qs = d.qpos, self._qs
        g0, g1, bodies = self._g0, self._g0 + self._G, self._bodies
        xpos, xmat, bxpos = d.geom_xpos, d.geom_xmat, d.xpos
        kin, col = mujoco.mj_kinematics, mujoco.mj_collision
        cap = len(cd)
        pos = 0
        for t in range(Q.shape[0]):
            qpos[qs] = Q[t]
            kin(m, d)
            col(m, d)
            n = d.ncon
            if n:
                if pos + n > cap:
                    raise BenchError(f"frame {t}: more than {cap} contacts in one chunk; raise "
                                     "ProbeConfig.max_contacts_per_frame")
                con = d.contact
                cd[pos:pos + n] = con.dist
                cg[pos:pos + n] = con.geom
                cf[pos:pos + n] = t
                pos += n
            gx[t] = xpos[g0:g1]
            gm[t] = xmat[g0:g1]
            jp[t] = bxpos[bodies]
        return pos

    def _contacts(self, s: int, cf: np.ndarray, cg: np.ndarray, cd: np.ndarray,
                  depth: np.ndarray, key_dist: np.ndarray) -> None:
        """Scatter contact distances into per-geom depths and per-key-joint distances."""
        if not len(cd):
            return
        col = self.avatar.geom_column
        l0, l1 = self._local[cg[:, 0]], self._local[cg[:, 1]]
        a = np.where(l0 >= 0, l0, l1)
        other = np.where(l0 >= 0, cg[:, 1], cg[:, 0])
        c = col[other]
        ok = (a >= 0) & (c >= 0)
        f, a, c, dist = cf[ok] + s, a[ok], c[ok], cd[ok]
        np.maximum.at(depth, (f, a, c), np.maximum(-dist, 0.0))
        k = self._key_of_local[a]
        kk = (k >= 0) & (c >= 1)
        np.minimum.at(key_dist, (f[kk], k[kk], c[kk] - 1), dist[kk])

    def _distance_pass(self, gx: np.ndarray, gm: np.ndarray, key_dist: np.ndarray) -> None:
        """mj_geomDistance for key/furniture geom pairs beyond the margin but maybe < distmax.

        ``gx`` / ``gm`` (n, G, 3 | 9): the avatar geom poses of the chunk's frames from
        :meth:`_play`, copied back into ``data`` (mj_geomDistance reads only the two geoms'
        poses; the furniture never moves), so no frame is run through the kinematics twice.
        Pairs go by frame, key joint and object, nearest first by a lower bound of their distance
        (bounding spheres, :meth:`ExactDepth.separation`); a group stops at the first pair whose
        bound cannot beat the best distance found so far. The result, the least distance of the
        group, does not depend on the order: a skipped pair's distance is at least its bound."""
        m, d = self.model, self.data
        ex, kl = self._exact, self._key_local
        dm = self.config.distmax
        tt, gg, jj, lb, starts = distance_candidates(
            gx, gm, kl, self._key_of_local[kl], ex.furn_col,
            ex.furn_pos, ex.furn_rot, ex.furn_rb, ex.furn_lo, ex.furn_hi, ex.avatar_rb,
            ex.avatar_ext, ex.avatar_rad, key_dist, self._margin, dm, DISTANCE_BOUND_TOL)
        if not len(tt):
            return
        keys, cols = self._key_of_local[gg[starts[:-1]]], ex.furn_col[jj[starts[:-1]]]
        g_key = self.avatar.geom_ids[gg].tolist()
        g_furn = ex.furn[jj].tolist()
        tt_l, lb_l = tt.tolist(), lb.tolist()
        ends = starts[1:].tolist()
        starts = starts[:-1].tolist()
        gdist = mujoco.mj_geomDistance
        xpos, xmat = d.geom_xpos, d.geom_xmat
        g0, g1 = self._g0, self._g0 + self._G
        now = -1
        for s, e, k, col in zip(starts, ends, keys.tolist(), cols.tolist(), strict=True):
            t = tt_l[s]
            best = best0 = float(key_dist[t, k, col])
            for q in range(s, e):
                if lb_l[q] >= best:  # this pair and the rest of the group cannot beat it
                    break
                if t != now:
                    xpos[g0:g1], xmat[g0:g1], now = gx[t], gm[t], t
                dist = gdist(m, d, g_key[q], g_furn[q], dm, None)
                if dist < best:
                    best = dist
            if best < best0:
                key_dist[t, k, col] = best
