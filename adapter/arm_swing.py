"""Arm-swing narrowing (beyond the paper, issue #16 "arms while walking"; ``AdapterConfig.arm_swing``).

The floor map F_P (Sec. 5.1) puts the pelvis mid-gap of a remote passage narrower than the
user's, while the arms keep the user's swing width: walking the corridor pair's 0.55 m gap
(1.2 m locally) a hand swings 5-8 cm into the cabinets. The limb clearance
(``adapter.clearance``) only reacts once a bone is inside, and at walking speed a hand reaches
a cabinet's front face head on, where the nearest face's normal pushes it *back* along the
walk, not inward; rate-limited to stay smooth it cannot catch up (CMU corpus: 88 frames).

Here the arms are narrowed *before* they arrive, in the pose the stages start from (M_init,
Sec. 7), so the stages, the Sec. 8 blend and the clearance all see an arm that already clears:

- each arm's points q_i (elbow, forearm middle, wrist, the hand capsule's tip; in M_init at
  the placed root) are swept along the avatar's heading f over
  s in [-reach, reach] (``arm_swing_reach``: the swing and the walk bring them there);
- the remote deficit of a point is D_r = max_s w(s) a_r(q_i + s f), with the cosine window
  w(s) = (1 + cos(pi |s| / reach)) / 2 (1 at the point, 0 at the reach: the weight grows
  continuously as the gap closes) and a_r(q) the lateral exit: the least inward shift (against
  the arm's horizontal outward axis l) after which q clears the remote furniture by c_i, its
  bone radius + ``arm_swing_margin`` (sphere tracing; 0 where q clears, and where no shift up to
  EXIT_MAX_M clears it: a wall ahead, an object on the inner side, where narrowing does not
  help). Beside a cabinet along the walk it is the lateral overlap + c_i. The points are also
  swept along their own motion, q_i + tau v_i for tau in (0, ``arm_swing_lead``] (v_i from the
  last frame, capped at reach / lead), with the same cosine window in tau: a hand lowered
  beside a cabinet's top, or swung forward faster than the walk, is seen before it arrives;
- the user's own deficit D_u (the same sweep of the same points in the local room, along the
  user's heading) is subtracted: only what the adaptation adds is narrowed, so a user
  brushing a wall keeps doing so and identical rooms stay exact;
- the arm is adducted about the heading axis through its shoulder by the least angle theta_t that
  moves every point inward by its deficit (theta_t = max_i D_i / drop_i, drop_i the point's
  height below the shoulder, at least DROP_MIN_M; hand points move with the wrist, as the hand
  keeps its world orientation), at most THETA_MAX_RAD and never so far that the wrist comes
  nearer the pelvis's sagittal plane than the thigh's surface (``min_lateral``);
- theta follows theta_t through a critically damped second-order filter (FOLLOW_OMEGA), its
  rate clamped so that no arm point moves faster than ``arm_swing_rate`` (m/s): theta_t is
  continuous but only piecewise smooth (a maximum over points and samples, mocap jitter of the
  fingers amplified by the lever), and it drops within a few frames where a hand passes a
  cabinet's end; the filter makes the adduction C1 in time and keeps every joint within the
  user's step + the rate;
- a hand that reaches for, rests on or brushes an object (its Sec. 6 importance omega) is not
  narrowed: the target fades linearly to 0 over omega in FADE_OMEGA (0.3 to 0.8), so
  contacts stay the stages' (E_o) and the narrowing is only for an arm that swings past.

Why a target and not a barrier in the limb stage: theta is a continuous function of the user's
pose (a maximum of continuous terms, each through the C1 window), so M_init stays as smooth as
the user and nothing is rate-limited or switched; the limb stage's terms (E_o, the keep term,
the middle-joint targets) are unchanged and act on the narrowed arm, and where the hand matters
(omega -> 1) they win over it. A barrier would act only on the end effector and elbow of the
two-joint IK (the bones' swept volume is not in its residuals) and would be one more stiff term
in the hot LM loop.

Cost: one compiled kernel over the compiled geoms of both rooms (``adapter.distances``), each
arm point looking only at objects whose bounds its swept segment reaches; furniture that does
not compile uses the numpy signed distances (the same numbers).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from adapter.clearance import hand_direction
from adapter.clearance_kernels import overlapping, stack_rooms
from adapter.config import AdapterConfig
from adapter.distances import _object_sd
from adapter.kinematics import KinematicModel, fk_into
from adapter.stages import BodyJoints
from adapter.targets import SceneDistances

__all__ = ["ArmSwing", "DROP_MIN_M", "THETA_MAX_RAD", "swing_points_into", "swing_deficits_into"]

#: m: the least lever (height below the shoulder) an arm point's deficit is divided by
DROP_MIN_M = 0.1
#: rad: the most an arm is adducted
THETA_MAX_RAD = 0.6
#: sweep samples per metre of reach (each side)
SAMPLES_PER_M = 40.0
#: sweep samples per second of lead (along each point's own motion)
LEAD_SAMPLES_PER_S = 40.0
#: m: the farthest inward shift looked for (an arm point needing more is not narrowed)
EXIT_MAX_M = 0.25
#: m: a deficit this small is rounding (an identity map's placement differs from the user's by
#: ~1e-16 m), not narrowed: identical rooms stay exact (subtracted, so still continuous)
DEFICIT_EPS_M = 1e-6
#: sphere-tracing steps and tolerance (m) of a lateral exit
EXIT_ITERS = 12
EXIT_TOL_M = 1e-4
#: rad/s: natural frequency of the critically damped follower of the angle (settles in ~0.25 s;
#: it lags a rising target by ~2 / omega = 0.1 s, which the sweeps' anticipation covers)
FOLLOW_OMEGA = 20.0
#: rad: a released angle this small is 0 (the follower only approaches 0; 1e-6 rad is a micrometre)
THETA_SNAP_RAD = 1e-6
#: hand importance (Sec. 6) over which the narrowing fades out, linearly from all at the first
#: to none at the second: a hand that reaches for, rests on or brushes an object (omega 0.9 at
#: 2 cm with delta_end_effector 0.3 m) is the stages' business (E_o), not narrowed away; a hand
#: swinging 20 cm beside a cabinet (omega 0.19) is narrowed fully
FADE_OMEGA = (0.3, 0.8)
#: number of arm points: elbow, forearm middle, wrist, hand tip (the upper arm stays near the
#: body; a wall along the walk clears the capsules between them when it clears their ends)
N_POINTS = 4
#: the wrist among them
WRIST = 2


@njit(cache=True)
def swing_points_into(pos, Rw, root, fwd_local, lat_local, shoulder, elbow, hand, hand_off,
                      P, frame, drop, lat_of_wrist):
    """The arm points of the pose pos (J, 3) / Rw (J, 3, 3) into P (2, N_POINTS, 3) (elbow,
    forearm middle, wrist, hand tip, per arm l, r); frame (3, 3) =
    (unit horizontal heading f, unit outward lateral of the left arm, of the right arm); drop
    (2, N_POINTS) the lever of each point (m below its shoulder; hand points: the wrist's);
    lat_of_wrist (2,) the wrist's outward distance from the root's sagittal plane (m).
    hand_off (2, 3): the hand tip in the hand's frame (m). False (nothing written beyond P) if
    the pelvis faces up or down (no heading)."""
    f0 = Rw[root, 0, 0] * fwd_local[0] + Rw[root, 0, 1] * fwd_local[1] + Rw[root, 0, 2] * fwd_local[2]
    f1 = Rw[root, 1, 0] * fwd_local[0] + Rw[root, 1, 1] * fwd_local[1] + Rw[root, 1, 2] * fwd_local[2]
    n = math.sqrt(f0 * f0 + f1 * f1)
    if n < 1e-6:
        return False
    f0, f1 = f0 / n, f1 / n
    # lateral: z x f (left when f is forward), the sign from the rest pose's left axis
    l0 = Rw[root, 0, 0] * lat_local[0] + Rw[root, 0, 1] * lat_local[1] + Rw[root, 0, 2] * lat_local[2]
    l1 = Rw[root, 1, 0] * lat_local[0] + Rw[root, 1, 1] * lat_local[1] + Rw[root, 1, 2] * lat_local[2]
    sgn = 1.0 if (-f1) * l0 + f0 * l1 >= 0.0 else -1.0
    frame[0, 0], frame[0, 1], frame[0, 2] = f0, f1, 0.0
    frame[1, 0], frame[1, 1], frame[1, 2] = -f1 * sgn, f0 * sgn, 0.0
    frame[2, 0], frame[2, 1], frame[2, 2] = f1 * sgn, -f0 * sgn, 0.0
    for a in range(2):
        s, e, h = shoulder[a], elbow[a], hand[a]
        for c in range(3):
            tip = (Rw[h, c, 0] * hand_off[a, 0] + Rw[h, c, 1] * hand_off[a, 1]
                   + Rw[h, c, 2] * hand_off[a, 2])
            P[a, 0, c] = pos[e, c]
            P[a, 1, c] = 0.5 * (pos[e, c] + pos[h, c])
            P[a, 2, c] = pos[h, c]
            P[a, 3, c] = pos[h, c] + tip
        for i in range(P.shape[1]):
            z = P[a, i, 2] if i <= WRIST else pos[h, 2]
            drop[a, i] = pos[s, 2] - z
        lat_of_wrist[a] = ((pos[h, 0] - pos[root, 0]) * frame[1 + a, 0]
                           + (pos[h, 1] - pos[root, 1]) * frame[1 + a, 1])
    return True


@njit(cache=True)
def _near_objects(X, f, V, s_max, t_max, l, a_max, bounds):
    """Indices (ascending) of the objects whose bounds (grown by the largest need) overlap the
    bounding box of everything an arm's sweeps look at: its points X (N, 3) along the heading f
    over +-s_max, along their velocities V (N, 3) over t_max, and moved inward (against l) by up
    to a_max. An object not listed clears every such point by more than any need."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i in range(X.shape[0]):
        for k in range(3):
            for e in (X[i, k] - s_max * f[k], X[i, k] + s_max * f[k], X[i, k] + t_max * V[i, k]):
                lo[k] = min(lo[k], e)
                hi[k] = max(hi[k], e)
    for k in range(2):  # the lateral exits move the points inward
        d = -a_max * l[k]
        lo[k] = min(lo[k], lo[k] + d)
        hi[k] = max(hi[k], hi[k] + d)
    return overlapping(lo, hi, bounds)


@njit(cache=True, inline="always")
def _union_sd(G, near, first, bounds, q0, q1, q2):
    """Least signed distance (m) of (q0, q1, q2) over the objects first + near[k] of G whose
    bounds (grown; near[k] indexes them) contain it; inf if none does."""
    best = np.inf
    for c in near:
        b = bounds[c]
        if (q0 < b[0, 0] or q0 > b[1, 0] or q1 < b[0, 1] or q1 > b[1, 1] or q2 < b[0, 2]
                or q2 > b[1, 2]):
            continue
        best = min(best, _object_sd(G, first + c, q0, q1, q2))
    return best


@njit(cache=True, inline="always")
def _lateral_exit(G, near, first, bounds, q0, q1, q2, l0, l1, c, a_max):
    """The least a >= 0 (m) with sd(q - a l) >= c over those objects (``_union_sd``): how far q
    must move inward (against the horizontal outward axis l) to clear them by c. Sphere
    tracing: sd is 1-Lipschitz, so a step of c - sd never passes the first exit (one step beside
    a face across l, a few round an edge). 0 if q clears already, and 0 if there is no exit
    within a_max (narrowing does not help: a wall ahead, an object on the inner side)."""
    a = 0.0
    for _ in range(EXIT_ITERS):
        ex = c - _union_sd(G, near, first, bounds, q0 - a * l0, q1 - a * l1, q2)
        if ex <= EXIT_TOL_M:
            return a
        a += ex
        if a > a_max:
            return 0.0
    return a


@njit(cache=True)
def _sweep_deficit(G, near, first, bounds, X, i, f, V, l0, l1, need, s, w, tau, w_tau, a_max):
    """max over the sweep samples of point X[i] (along f at offsets s, along V[i] at times tau)
    of weight * lateral exit (m). The weights must not increase along s and along tau (the
    samples nearest the point first): once a weight times a_max cannot beat the maximum, the
    rest of that sweep cannot either."""
    d = 0.0
    for j in range(s.shape[0]):
        if w[j] * a_max <= d:
            break
        d = max(d, w[j] * _lateral_exit(G, near, first, bounds, X[i, 0] + s[j] * f[0],
                                        X[i, 1] + s[j] * f[1], X[i, 2], l0, l1, need, a_max))
    for j in range(tau.shape[0]):
        if w_tau[j] * a_max <= d:
            break
        t = tau[j]
        d = max(d, w_tau[j] * _lateral_exit(G, near, first, bounds, X[i, 0] + t * V[i, 0],
                                            X[i, 1] + t * V[i, 1], X[i, 2] + t * V[i, 2], l0,
                                            l1, need, a_max))
    return d


@njit(cache=True)
def swing_deficits_into(P, frame, U, frame_u, V, Vu, need, s, w, tau, w_tau, a_max, eps,
                        bounds_r, bounds_l, kind, rot, off, size, start, out):
    """out (2, N_POINTS) = max(0, D_r - D_u - eps) per arm point (module docstring): P / U
    (2, N, 3) the avatar's / user's arm points, frame / frame_u their (heading, left outward,
    right outward) (3, 3); V / Vu (2, N, 3) the points' velocities (m/s), swept over tau (T,) s
    ahead with weights w_tau; need (N,) m; s (S,) sweep offsets along the heading (m), w (S,)
    their window weights; a_max (m) the farthest lateral exit looked for; eps (m) the deficit
    ignored (rounding of the maps); the stacked geoms (``stack_rooms``: remote 0..n-1, local
    n..2n-1) and each room's bounds (n, 2, 3) grown by max(need). Only the objects near an
    arm's sweeps are looked at (``_near_objects``), and the user's sweeps only where the
    remote ones found a deficit."""
    G = (kind, rot, off, size, start)
    n = bounds_r.shape[0]
    s_max = np.abs(s).max() if s.shape[0] else 0.0
    t_max = tau[-1] if tau.shape[0] else 0.0
    for a in range(2):
        out[a, :] = 0.0
        l0, l1 = frame[1 + a, 0], frame[1 + a, 1]
        near = _near_objects(P[a], frame[0], V[a], s_max, t_max, frame[1 + a], a_max, bounds_r)
        if near.shape[0] == 0:
            continue
        near_u = _near_objects(U[a], frame_u[0], Vu[a], s_max, t_max, frame_u[1 + a], a_max,
                               bounds_l)
        for i in range(P.shape[1]):
            dr = _sweep_deficit(G, near, 0, bounds_r, P[a], i, frame[0], V[a], l0, l1,
                                need[i], s, w, tau, w_tau, a_max)
            if dr <= eps:
                continue
            du = 0.0
            if near_u.shape[0]:
                du = _sweep_deficit(G, near_u, n, bounds_l, U[a], i, frame_u[0], Vu[a],
                                    frame_u[1 + a, 0], frame_u[1 + a, 1], need[i], s, w, tau,
                                    w_tau, a_max)
            out[a, i] = max(0.0, dr - du - eps)


@njit(cache=True)
def swing_velocities_into(X, X_prev, V, inv_dt, vcap, have_prev):
    """V = (X - X_prev) inv_dt (m/s, each point's speed capped at vcap), 0 without a previous
    frame; then X_prev = X (all (2, N, 3))."""
    for a in range(X.shape[0]):
        for i in range(X.shape[1]):
            v0 = (X[a, i, 0] - X_prev[a, i, 0]) * inv_dt
            v1 = (X[a, i, 1] - X_prev[a, i, 1]) * inv_dt
            v2 = (X[a, i, 2] - X_prev[a, i, 2]) * inv_dt
            sp = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            k = 0.0 if not have_prev else (1.0 if sp <= vcap else vcap / sp)
            V[a, i, 0], V[a, i, 1], V[a, i, 2] = k * v0, k * v1, k * v2
            for c in range(3):
                X_prev[a, i, c] = X[a, i, c]


@njit(cache=True)
def swing_follow(deficit, drop, lat, min_lat, omega, target, theta, vel, started, dt, vmax):
    """The target angles (2,) rad from the deficits (module docstring: max_i D_i / drop_i, drop
    at least DROP_MIN_M; the wrist kept min_lat m out of the sagittal plane; at most
    THETA_MAX_RAD; faded by the hands' importance omega (2,) over FADE_OMEGA), and the
    critically damped follower theta / vel (2,) toward them (FOLLOW_OMEGA, |vel| <= vmax rad/s;
    ``started`` False: theta = target). True if an angle is not 0."""
    any_on = False
    for a in range(2):
        t = 0.0
        for i in range(deficit.shape[1]):
            t = max(t, deficit[a, i] / max(drop[a, i], DROP_MIN_M))
        room = max(0.0, lat[a] - min_lat) / max(drop[a, WRIST], DROP_MIN_M)
        fade = (FADE_OMEGA[1] - omega[a]) / (FADE_OMEGA[1] - FADE_OMEGA[0])
        t = min(t, room, THETA_MAX_RAD) * min(1.0, max(0.0, fade))
        target[a] = t
        if not started:
            theta[a] = t
            vel[a] = 0.0
        elif t != 0.0 or theta[a] != 0.0 or vel[a] != 0.0:
            w = FOLLOW_OMEGA
            v = vel[a] + (w * w * (t - theta[a]) - 2.0 * w * vel[a]) * dt
            v = min(vmax, max(-vmax, v))
            th = min(THETA_MAX_RAD, max(0.0, theta[a] + v * dt))
            if (th == 0.0 and v < 0.0) or (t == 0.0 and th < THETA_SNAP_RAD):
                th, v = 0.0, 0.0  # released: exactly the paper's pose again
            theta[a], vel[a] = th, v
        any_on |= theta[a] != 0.0
    return any_on


@njit(cache=True)
def adduct_into(parents, shoulder, frame, theta, Rl, Rw):
    """Adduct each arm a by theta[a] (rad) about the heading frame[0] through its shoulder: the
    shoulder's local rotation Rl (J, 3, 3) becomes Rw[p]^T W Rw[s], W the rotation about f that
    moves a point below the shoulder inward (against frame[1 + a]); Rw (the FK of Rl) is read,
    not updated."""
    f0, f1, f2 = frame[0, 0], frame[0, 1], frame[0, 2]
    W = np.empty((3, 3))
    M = np.empty((3, 3))
    for a in range(2):
        if theta[a] == 0.0:
            continue
        # R(f, phi) moves -z toward (z x f) sin(phi): inward is phi = -theta (lout . (z x f))
        zf0, zf1 = -f1, f0
        phi = -theta[a] * (frame[1 + a, 0] * zf0 + frame[1 + a, 1] * zf1)
        c, sn = math.cos(phi), math.sin(phi)
        t = 1.0 - c
        W[0, 0], W[0, 1], W[0, 2] = c + f0 * f0 * t, f0 * f1 * t - f2 * sn, f0 * f2 * t + f1 * sn
        W[1, 0], W[1, 1], W[1, 2] = f1 * f0 * t + f2 * sn, c + f1 * f1 * t, f1 * f2 * t - f0 * sn
        W[2, 0], W[2, 1], W[2, 2] = f2 * f0 * t - f1 * sn, f2 * f1 * t + f0 * sn, c + f2 * f2 * t
        sh = shoulder[a]
        p = parents[sh]
        for r in range(3):
            for k in range(3):
                M[r, k] = W[r, 0] * Rw[sh, 0, k] + W[r, 1] * Rw[sh, 1, k] + W[r, 2] * Rw[sh, 2, k]
        for r in range(3):
            for k in range(3):
                Rl[sh, r, k] = Rw[p, 0, r] * M[0, k] + Rw[p, 1, r] * M[1, k] + Rw[p, 2, r] * M[2, k]


class ArmSwing:
    """The arm-swing narrowing of M_init (module docstring), built once per adapter.

    ``__call__(ws, root_pos, dt)`` adducts the shoulders of ``ws.Rl_init`` (M_init, Sec. 7) for
    the root at ``root_pos`` (3,) m; ``theta`` (2,) rad holds the last angles (left, right arm),
    ``target`` (2,) their targets theta_t, ``deficit`` (2, N_POINTS) m the points' deficits.
    ``reset()`` forgets the stream. ``compiled`` False keeps the numpy
    signed distances even where both rooms' furniture compiles (the reference of the kernel).
    """

    def __init__(self, cfg: AdapterConfig, km: KinematicModel, roles, joints: BodyJoints,
                 remote: SceneDistances, local: SceneDistances, compiled: bool = True) -> None:
        self.km, self.joints = km, joints
        self.remote, self.local = remote, local
        self.on = bool(cfg.arm_swing) and bool(remote.objects)
        r = roles
        self.shoulder = np.array([r.shoulder[0], r.shoulder[1]], dtype=np.int64)
        self.elbow = np.array([r.elbow[0], r.elbow[1]], dtype=np.int64)
        self.hand = np.array([r.hand[0], r.hand[1]], dtype=np.int64)
        r_ua, r_fa, r_th, _ = cfg.limb_radii
        r_hand, l_hand = cfg.hand_capsule
        self.hand_off = np.stack([hand_direction(km, int(h)) * l_hand for h in self.hand])
        m = cfg.arm_swing_margin
        self.need = np.array([r_ua, r_fa, r_fa, r_hand]) + m
        left = km.rest_pos[r.hip[0]] - km.rest_pos[r.hip[1]]
        half_hips = 0.5 * float(np.linalg.norm(left))
        self.lat_local = left / max(2.0 * half_hips, 1e-9)
        #: m: the wrist stays at least this far out of the pelvis's sagittal plane (hip, thigh
        #: and hand radii: the hand is not narrowed into the thigh)
        self.min_lateral = half_hips + r_th + r_hand
        reach = float(cfg.arm_swing_reach)
        k = max(1, math.ceil(SAMPLES_PER_M * reach))
        s = np.linspace(-reach, reach, 2 * k + 1)
        #: sweep offsets along the heading (m), nearest first (the kernel stops where the
        #: falling weights w cannot raise a deficit any more)
        self.s = np.ascontiguousarray(s[np.argsort(np.abs(s), kind="stable")])
        self.w = 0.5 * (1.0 + np.cos(np.pi * np.abs(self.s) / reach))
        lead = float(cfg.arm_swing_lead)
        n_t = math.ceil(LEAD_SAMPLES_PER_S * lead) if lead > 0 else 0
        self.tau = lead * np.arange(1, n_t + 1) / max(n_t, 1)
        self.w_tau = 0.5 * (1.0 + np.cos(np.pi * self.tau / max(lead, 1e-9)))
        #: m/s: the most a point's velocity is trusted with (a glitch frame is not swept far)
        self._vcap = reach / max(lead, 1e-9)
        grow = float(self.need.max())
        self._bounds_r = np.ascontiguousarray(np.stack([remote.aabbs[:, 0] - grow,
                                                        remote.aabbs[:, 1] + grow], axis=1))
        self._bounds_l = np.ascontiguousarray(np.stack([local.aabbs[:, 0] - grow,
                                                        local.aabbs[:, 1] + grow], axis=1))
        self._fast = (compiled and self.on and remote.geoms is not None
                      and local.geoms is not None)
        if self._fast:
            self._geoms = tuple(stack_rooms(remote.geoms, local.geoms))
        J = km.n_joints
        self._pos, self._Rw = np.empty((J, 3)), np.empty((J, 3, 3))
        self._P, self._U = np.zeros((2, N_POINTS, 3)), np.zeros((2, N_POINTS, 3))
        self._frame, self._frame_u = np.zeros((3, 3)), np.zeros((3, 3))
        self._drop, self._drop_u = np.zeros((2, N_POINTS)), np.zeros((2, N_POINTS))
        self._lat, self._lat_u = np.zeros(2), np.zeros(2)
        self._V, self._Vu = np.zeros((2, N_POINTS, 3)), np.zeros((2, N_POINTS, 3))
        self._P_prev, self._U_prev = np.zeros((2, N_POINTS, 3)), np.zeros((2, N_POINTS, 3))
        self._have_prev = False
        self.deficit = np.zeros((2, N_POINTS))
        self.target = np.zeros(2)
        self.theta = np.zeros(2)
        self._vel = np.zeros(2)
        #: rad/s: the angle's rate limit, arm_swing_rate at the arm's farthest point
        self._vmax = float(cfg.arm_swing_rate) / (float(joints.arm_len.max()) + l_hand)
        self._started = False

    def reset(self) -> None:
        """Forget the stream (the follower starts at its next target)."""
        self.theta[:] = 0.0
        self._vel[:] = 0.0
        self._started = False
        self._have_prev = False

    def __call__(self, ws, root_pos: np.ndarray, omega_hands: np.ndarray, dt: float) -> bool:
        """Narrow the arms of ws.Rl_init for the root at root_pos (3,) m, the hands' importance
        omega_hands (2,) (Sec. 6; the narrowing fades out over FADE_OMEGA), frame step
        dt (s); True if an arm moved. Reads the user's pose in ws.pos_user / ws.Rw_user."""
        if not self.on:
            return False
        jt, km = self.joints, self.km
        fk_into(km.parents, km.offsets, root_pos, ws.Rl_init, self._pos, self._Rw)
        args = (jt.root, jt.fwd_local, self.lat_local, self.shoulder, self.elbow, self.hand,
                self.hand_off)
        if (swing_points_into(self._pos, self._Rw, *args, self._P, self._frame, self._drop,
                              self._lat)
                and swing_points_into(ws.pos_user, ws.Rw_user, *args, self._U, self._frame_u,
                                      self._drop_u, self._lat_u)):
            swing_velocities_into(self._P, self._P_prev, self._V, 1.0 / dt, self._vcap,
                                  self._have_prev)
            swing_velocities_into(self._U, self._U_prev, self._Vu, 1.0 / dt, self._vcap,
                                  self._have_prev)
            self._have_prev = True
            if self._fast:
                swing_deficits_into(self._P, self._frame, self._U, self._frame_u, self._V,
                                    self._Vu, self.need, self.s, self.w, self.tau, self.w_tau,
                                    EXIT_MAX_M, DEFICIT_EPS_M, self._bounds_r, self._bounds_l,
                                    *self._geoms, self.deficit)
            else:
                self._deficits_numpy()
        else:  # no heading: nothing new is narrowed (the follower releases)
            self._have_prev = False
            self.deficit[:] = 0.0
        on = swing_follow(self.deficit, self._drop, self._lat, self.min_lateral, omega_hands,
                          self.target, self.theta, self._vel, self._started, dt, self._vmax)
        self._started = True
        if on:
            adduct_into(km.parents, self.shoulder, self._frame, self.theta, ws.Rl_init, self._Rw)
        return on

    def _deficits_numpy(self) -> None:
        """``swing_deficits_into`` with the rooms' own signed distances (any furniture)."""
        s, w, need = self.s, self.w, self.need[None, :, None]

        def exit_(scene: SceneDistances, Q: np.ndarray, lout: np.ndarray) -> np.ndarray:
            a = np.zeros(Q.shape[:-1])
            done = np.zeros(Q.shape[:-1], dtype=bool)
            for _ in range(EXIT_ITERS):
                R = Q - a[..., None] * lout
                sd = np.asarray(scene(R.reshape(-1, 3)), float).min(axis=1).reshape(a.shape)
                ex = need - sd
                done |= ex <= EXIT_TOL_M
                a = np.where(done, a, a + ex)
                a = np.where(a > EXIT_MAX_M, -np.inf, a)  # no exit within reach: not narrowed
                done |= np.isinf(a)
            return np.maximum(a, 0.0)

        ww = np.concatenate([w, self.w_tau])
        t = self.tau[None, None, :, None]
        Q = np.concatenate([self._P[:, :, None, :] + s[None, None, :, None] * self._frame[0],
                            self._P[:, :, None, :] + t * self._V[:, :, None, :]], axis=2)
        Qu = np.concatenate([self._U[:, :, None, :] + s[None, None, :, None] * self._frame_u[0],
                             self._U[:, :, None, :] + t * self._Vu[:, :, None, :]], axis=2)
        dr = (ww * exit_(self.remote, Q, self._frame[1:3][:, None, None, :])).max(axis=2)
        du = (ww * exit_(self.local, Qu, self._frame_u[1:3][:, None, None, :])).max(axis=2)
        self.deficit[:] = np.maximum(0.0, dr - du - DEFICIT_EPS_M)
