"""Targets of the limbs' middle joints (beyond the paper, issue #16; ``lambda_mid_limb``).

The paper targets five key joints (Sec. 5.2); a knee or an elbow goes wherever the two-joint
limb IK of Sec. 7.3 puts it. Where the user's limb lies on or near an object (a thigh on a
seat, a forearm on a table top) that leaves the bone at the user's height while the object
moved: on a seat raised by h the hips rise by h with the seat and the knees stay, so the thighs
cut the seat's front edge (3 cm at h = 10 cm with the limb clearance off). Here the middle
joint m of each limb (ball joint b, end effector e) gets a point term in the limb stage,

    lambda_mid_limb omega_m |p_m - t_m|^2,   t_m = p_b + l_b d_b,
    d_b = (F_Oc(u_m) - F_Oc(u_b)) / |F_Oc(u_m) - F_Oc(u_b)|,   l_b = |u_m - u_b|,

the upper bone's direction as the closest object's map F_O (Eq. 8) carries the user's (u),
laid from the avatar's ball joint p_b at the bone's own length l_b: the bone keeps its
attitude relative to the object (it rises with a raised seat, goes down with a lowered top,
turns with a turned piece), and its target is reachable whatever the root stage did (a root
that followed the seat only partly does not stretch the limb) and whatever the map does to
lengths (a map that shrinks the object, as a smaller room's affine or TPS map does, would pull
a knee toward its hip by the shrink and the foot through the floor: 2 cm at -20 % with the
affine map, measured before this form). In an identical room it is the avatar's own pose.

The importance is that of Sec. 6 taken of the limb's distance to c rather than the joint's:

    omega_m = omega(min_i (sd_c(q_i) - r_i), delta_ee),

q_i the midpoint of the upper bone and the middle joint, r_i the bone radii (``limb_radii``),
so a thigh resting on a seat has omega_m = 1 although its knee is 20 cm past the seat's edge;
a leg whose foot the user has on the floor (PLANTED_Z_M) counts only as much as its thigh lies
on top of the object (ON_TOP_NZ): standing beside a table, the knee is the limb IK's to bend.
The lower bone does not count: a shin brushing a chair's front while the user steps in front of
it would otherwise give the knee the seat's map (on a raised seat: the knee lifted mid-step,
the thigh into the seat's edge; measured 1.6 cm). omega_m is continuous in the pose (a minimum
of continuous distances through the C1 falloff), so the term fades in and out without a jump.

A limb follows its middle joint: the end effector's other target moves by ``follow`` times the
middle joint's displacement, so the limb keeps the user's shape instead of being stretched
between a moved knee and a foot held at the user's place. A foot's E_f target (F_P, Sec. 5.1)
moves by follow (t_m - F_P(u_m)) (F_P keeping u_m's height), down at most to PLANTED_Z_M[0]
above the floor (a lowered seat folds the legs, never sinks the feet); an arm's keep target
(the hand of the placed user pose) by follow (t_m - p_m). follow = omega_m for an arm, and for a
leg omega_m times how much the thigh rests on the object (its gap within SEATED_GAP_M): a foot
the user stands or steps on stays where E_f puts it, a seated user's feet rise with the knees
(on a seat raised by h the shin cannot reach from a knee raised by h to the foot's old place).

Glossary: ``ball``, ``mid``, ``eff`` (4,) joint indices of each limb in LIMB_NAMES order
(lhand, rhand, lfoot, rfoot); ``radii`` (4, 2) m of the two sample points; ``pos`` (J, 3) the
user's joint positions, ``pos_avatar`` (J, 3) the avatar's before the limb stage; ``omega``
(4,), ``targets`` (4, 3) m = F_O(u_m), ``ball_O`` (4, 3) m = F_O(u_b), ``bone_len`` (4,) m =
l_b, ``floor_P`` (4, 3) m = F_P(u_m), ``follow`` (4,).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from adapter.clearance import PLANTED_Z_M
from adapter.distances import forward_normals_into, objects_sd_into
from adapter.fast_targets import map_params
from adapter.importance import importance
from adapter.mapping.tps import tps_map_into
from adapter.targets import SceneDistances, surface_normals

__all__ = ["ON_TOP_NZ", "MiddleTargets", "sample_points", "sample_radii"]

#: the vertical component of the object's outward normal at a thigh: the thigh lies on top of
#: the object (a seat) from the second on, not at all below the first (a thigh under a table
#: top, beside a cabinet), linear in between
ON_TOP_NZ = (0.3, 0.7)
#: m: forward-difference step of those normals (as adapter.fast_targets.NORMAL_STEP_M)
NORMAL_STEP_M = 1e-5


def sample_radii(limb_radii: tuple[float, float, float, float]) -> np.ndarray:
    """Radii (4, 2) m of the sample points (upper bone, middle joint) per limb.

    ``limb_radii`` = (upper arm, forearm, thigh, shin) as ``AdapterConfig.limb_radii``; the
    middle joint takes the smaller of its two bones (the joint is no thicker than either).
    """
    ua, fa, th, sh = (float(v) for v in limb_radii)
    arm, leg = (ua, min(ua, fa)), (th, min(th, sh))
    return np.array([arm, arm, leg, leg], dtype=float)


def sample_points(pos: np.ndarray, ball: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """The sample points (8, 3): upper-bone midpoints (4), then the middle joints (4), each
    block in LIMB_NAMES order."""
    pm = pos[mid]
    return np.concatenate([0.5 * (pos[ball] + pm), pm])


def _contiguous(params: tuple) -> tuple:
    return tuple(np.ascontiguousarray(a, dtype=float) if isinstance(a, np.ndarray) else a
                 for a in params)


class MiddleTargets:
    """The middle joints' terms of the limb stage (knees, elbows), built once per adapter.

    ``__call__(c, pos)`` reads the user's pose (once per frame, after Sec. 5-6): one compiled
    call when the local scene's geoms and every map compile (as ``adapter.fast_targets``), else
    numpy on the scene's objects and the maps' ``map``. ``fill`` then writes the terms for the
    avatar's pose before the limb stage. With ``lambda_mid_limb`` 0 (the paper) nothing is on.
    """

    def __init__(self, cfg: Any, limb_joints: np.ndarray, effectors: np.ndarray,
                 local: SceneDistances, mapping: Any, names: tuple[str, ...]) -> None:
        self.lam = float(cfg.lambda_mid_limb)
        self.on = self.lam > 0 and len(names) > 0
        self.ball = np.ascontiguousarray(limb_joints[:, 0], dtype=np.int64)
        self.mid = np.ascontiguousarray(limb_joints[:, 1], dtype=np.int64)
        self.eff = np.ascontiguousarray(effectors, dtype=np.int64)
        self.radii = sample_radii(cfg.limb_radii)
        self.local, self.mapping, self.names = local, mapping, names
        self.delta = float(cfg.delta_mid_limb)
        self.falloff = cfg.falloff
        self.omega = np.zeros(4)
        self.targets = np.zeros((4, 3))
        self.ball_O = np.zeros((4, 3))
        self.bone_len = np.zeros(4)
        self._t = np.zeros((4, 3))  # t_m of the avatar's pose (fill)
        self.floor_P = np.zeros((4, 3))
        self.follow = np.zeros(4)
        self._u_mid = np.zeros((4, 3))  # the user's middle joints and feet of this frame
        self._u_eff = np.zeros((2, 3))
        self._u_dir = np.zeros((4, 3))  # the user's upper-bone directions
        self._floor_z = float(local.floor_z)
        self._params: list[tuple] | None = None
        self._floor: tuple = ()
        if self.on and local.geoms is not None:
            params = [map_params(mapping.objects.get(n), 3) for n in names]
            floor = map_params(mapping.floor, 2)
            if floor is not None and all(p is not None for p in params):
                self._floor = _contiguous(floor)
                self._params = [_contiguous(p) for p in params]  # type: ignore[arg-type]
        self._ks = np.zeros(1, dtype=np.int64)
        self._sd = np.empty((8, 1))
        self._gap = np.empty((4, 2))
        self._up = np.zeros(2)  # the normal's z at the thighs' midpoints


    @property
    def compiled(self) -> bool:
        """True when ``__call__`` runs the compiled kernel."""
        return self._params is not None

    def __call__(self, c: int | None, pos: np.ndarray) -> MiddleTargets:
        """Read the user's joint positions pos (J, 3) for closest object c: omega, targets,
        floor_P and follow (omega 0 when c is None or the term is off)."""
        if not self.on or c is None:
            self.omega[:] = 0.0
            self.follow[:] = 0.0
            return self
        gap = self._gaps_and_maps(c, pos)
        self.omega[:] = importance(gap.min(axis=1), self.delta, self.falloff)
        self.follow[:2] = self.omega[:2]
        on_top = np.clip((self._up - ON_TOP_NZ[0]) / (ON_TOP_NZ[1] - ON_TOP_NZ[0]), 0.0, 1.0)
        self.follow[2:] = importance(gap[2:, 0], self.delta, self.falloff) * on_top
        # a leg whose foot the user has on the floor is the limb IK's to bend unless its thigh
        # lies on top of the object (a seat): with the foot held on the floor and both bone
        # lengths fixed, a knee target can only sink the foot (a table top 10 cm lower over a
        # standing user's thighs: toes 2.7 cm into the floor). Continuous in the ankle height
        # through PLANTED_Z_M
        z = pos[self.eff[2:], 2] - self._floor_z
        planted = np.clip((PLANTED_Z_M[1] - z) / (PLANTED_Z_M[1] - PLANTED_Z_M[0]), 0.0, 1.0)
        self.omega[2:] *= np.maximum(on_top, 1.0 - planted)
        self.floor_P[:, 2] = pos[self.mid, 2]  # F_P keeps the height (Sec. 5.1)
        self._u_mid[:] = pos[self.mid]
        self._u_eff[:] = pos[self.eff[2:]]
        u_bone = self._u_mid - pos[self.ball]
        self.bone_len[:] = np.linalg.norm(u_bone, axis=1)
        self._u_dir[:] = u_bone / np.maximum(self.bone_len, 1e-12)[:, None]
        return self

    def fill(self, pos_avatar: np.ndarray, limb_targets: np.ndarray, target: np.ndarray,
             sw: np.ndarray) -> None:
        """The terms for the avatar pose pos_avatar (J, 3) before the limb stage: middle-joint
        targets (4, 3) and square-root weights sw (4,) into ``target`` / ``sw``, and the
        limbs' point targets ``limb_targets`` (4, 2, 3) (E_o; E_f of a foot, the keep term of
        an arm) moved with the middle joint (in place)."""
        if not self.on or not np.any(self.omega > 0):
            sw[:] = 0.0
            return
        t, placed = self._t, pos_avatar[self.mid]
        bone = self.targets - self.ball_O
        n = np.linalg.norm(bone, axis=1)
        ok = n > 1e-9  # a degenerate map keeps the user's bone direction
        d = np.where(ok[:, None], bone / np.where(ok, n, 1.0)[:, None], self._u_dir)
        np.multiply(d, self.bone_len[:, None], out=t)
        t += pos_avatar[self.ball]
        np.add(placed, self.omega[:, None] * (t - placed), out=target)
        np.sqrt(self.lam * self.omega, out=sw)
        f = self.follow
        limb_targets[:2, 1] += f[:2, None] * (t[:2] - placed[:2])
        # a foot: E_f by the knee's displacement from its floor-map image, E_o by the knee's
        # from the user's less the foot's own (the shin moves with the knee); never lower
        # than min(before, PLANTED_Z_M[0] above the floor)
        legs = limb_targets[2:]
        before_z = legs[:, :, 2].copy()
        legs[:, 1] += f[2:, None] * (t[2:] - self.floor_P[2:])
        legs[:, 0] += f[2:, None] * ((t[2:] - self._u_mid[2:]) - (legs[:, 0] - self._u_eff))
        np.maximum(legs[:, :, 2], np.minimum(before_z, self._floor_z + PLANTED_Z_M[0]),
                   out=legs[:, :, 2])

    def _gaps_and_maps(self, c: int, pos: np.ndarray) -> np.ndarray:
        """Gaps (4, 2) m (sample point's signed distance to c less its bone radius); bone and
        floor_P (x, y) of object c into the buffers (compiled when possible)."""
        if self._params is not None:
            S, W, A, a0, kr = self._params[c]
            Sf, Wf, Af, a0f, krf = self._floor
            self._ks[0] = c
            _middle_kernel(pos, self.ball, self.mid, self.radii, self.local.geoms, self._ks,
                           S, W, A, a0, kr, Sf, Wf, Af, a0f, krf, NORMAL_STEP_M, self._sd,
                           self._gap, self.targets, self.ball_O, self.floor_P, self._up)
            return self._gap
        P = sample_points(pos, self.ball, self.mid)
        obj = self.local.objects[c]
        sd_all = np.asarray(obj.signed_distance(P), float)
        self._up[:] = surface_normals(obj, P[2:4], sd_all[2:4], NORMAL_STEP_M)[:, 2]
        sd = sd_all.reshape(2, 4).T
        m = self.mapping.objects[self.names[c]]
        self.targets[:] = np.asarray(m.map(pos[self.mid]), dtype=float)
        self.ball_O[:] = np.asarray(m.map(pos[self.ball]), dtype=float)
        self.floor_P[:] = np.asarray(self.mapping.floor.map(pos[self.mid]), dtype=float)
        return sd - self.radii


@njit(cache=True)
def _middle_kernel(pos, ball, mid, radii, G, ks, S, W, A, a0, kr, Sf, Wf, Af, a0f, krf, h, sd,
                   gap, targets, ball_O, floor_P, up):
    """``MiddleTargets._gaps_and_maps``'s compiled path: gap (4, 2), the F_O images of the
    middle joints (targets, 4, 3) and of the ball joints (ball_O, 4, 3), the F_P images
    floor_P (4, 3) (x, y) filled, and up (2,) the normals' z at the legs'
    upper-bone midpoints (step h m; sd (8, 1) scratch)."""
    P = np.empty((8, 3))
    for k in range(4):
        for a in range(3):
            P[k, a] = pos[ball[k], a]
            P[4 + k, a] = pos[mid[k], a]
    tps_map_into(P[4:], S, W, A, a0, kr, targets)
    tps_map_into(P[:4], S, W, A, a0, kr, ball_O)
    tps_map_into(P[4:], Sf, Wf, Af, a0f, krf, floor_P)
    for k in range(4):
        for a in range(3):
            P[k, a] = 0.5 * (P[k, a] + P[4 + k, a])  # upper-bone midpoints
    objects_sd_into(P, G, ks, sd)
    for k in range(4):
        for i in range(2):
            gap[k, i] = sd[4 * i + k, 0] - radii[k, i]
    nrm = np.empty((2, 3))
    forward_normals_into(P[2:4], sd[2:4, 0].copy(), G, ks[0], h, nrm)
    up[0], up[1] = nrm[0, 2], nrm[1, 2]

