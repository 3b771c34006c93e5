"""Stream faults (beyond the paper): a live stream keeps running whatever a frame holds.

A frame that is None ("missing"), of the wrong shape ("bad_shape"), holds NaN or inf
("nan_input"), quaternions far from unit norm ("bad_quaternion"), or a root jump over
``teleport_distance`` from the last good frame ("teleport") is not adapted: the adapter holds
the last good avatar pose and flags it (plus "held"; "no_good_frame" before any good frame).
A jump confirmed by ``teleport_accept`` consecutive consistent frames is accepted: the stream
really moved, and the temporal state (warm starts, blend) restarts.

A root no capture can mean is held the same way, but never accepted however long it stays: any
coordinate beyond ``FAR_ROOT_M`` (1 km: wrong units or garbage, "far_root"), or more than
``ROOM_MARGIN_M`` (1 m) outside the local room ("outside_room"; the adapter maps the local room,
so a user 810 m away would drag the avatar out of the remote one). Good frames can still carry
event flags: "flip", a joint rotating more than ``FLIP_DEG`` (90 deg) in one frame (a mocap
flip or spin, adapted as given), and "bad_dt", a frame step that is not a finite positive
number (the nominal 1 / fps is used instead).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from mjcf_scenes.geometry import polygon_signed_distance

FAULTS = ("missing", "bad_shape", "nan_input", "bad_quaternion", "far_root", "outside_room",
          "teleport")
EVENTS = ("flip", "bad_dt")  # flags of frames that are adapted all the same
QUAT_NORM_TOL = 0.1  # |1 - |q|| beyond this is corrupt data, not rounding
FAR_ROOT_M = 1000.0  # m: a root coordinate beyond this is no position in any room
ROOM_MARGIN_M = 1.0  # m: a root this far outside the local room is no user in it
FLIP_DEG = 90.0  # deg: a joint rotating more than this between two frames flipped
_FLIP_COS = math.cos(math.radians(FLIP_DEG) / 2.0)  # |<q, q_prev>| below this: a flip


class Verdict(NamedTuple):
    """What ``StreamGuard.check`` found: ``fault`` (one of FAULTS) or None for a good frame;
    ``restart`` True when a teleport was accepted (the caller restarts its temporal state)."""

    fault: str | None
    restart: bool = False
    events: tuple[str, ...] = ()  # EVENTS of a good frame ("flip")


class HeldPose(NamedTuple):
    """The pose shown for a faulty frame: root (3,) m, rotations (J, 4) wxyz, what the last good
    frame saw (closest object, importance (5,)) and the flags."""

    root_pos: np.ndarray
    rotations: np.ndarray
    closest_object: str | None
    importance: np.ndarray
    flags: tuple[str, ...]


class StreamGuard:
    """Checks each streamed frame and keeps the teleport bookkeeping.

    The per-frame cost is one compiled pass over the (J, 4) rotations (``_rotation_checks``:
    finiteness, squared norms, the flip test against the previous good frame, a copy) and
    Python arithmetic on the root.
    """

    def __init__(self, n_joints: int, teleport_distance: float, teleport_accept: int,
                 room: np.ndarray | None = None) -> None:
        """``room``: the local room polygon (K, 2) m; None = no room check (far roots still)."""
        self.n_joints = n_joints
        self.teleport_distance = float(teleport_distance)
        self.teleport_accept = int(teleport_accept)
        self.room = None if room is None else np.asarray(room, float)[:, :2]
        self._last_rots = np.zeros((n_joints, 4))
        self._rots = np.zeros((n_joints, 4))  # this frame's rotations (swapped in when good)
        self._n2 = np.ones(n_joints)  # this frame's squared quaternion norms
        self.reset()

    def reset(self) -> None:
        """Forget the stream (a new one starts)."""
        self._last_root: tuple[float, float, float] | None = None
        self._have_rots = False
        self._last_n2 = np.ones(self.n_joints)
        self._candidate: tuple[float, float, float] | None = None
        self._count = 0
        # signed distance (m) of an anchor point to the room: distance is 1-Lipschitz, so a root
        # within (ROOM_MARGIN_M - sd) of the anchor is inside the margin without a computation
        self._anchor: tuple[float, float, float] | None = None

    def warm_up(self) -> None:
        """Load (or compile) the rotation kernel now, not in the first frame (state unchanged)."""
        _rotation_checks(self._last_rots.copy(), self._last_rots, self._last_n2, self._rots,
                         self._n2)

    def check(self, frame: Any) -> Verdict:
        """The fault of ``frame`` (a Frame or None), updating the teleport state."""
        if frame is None:
            return Verdict("missing")
        root = np.asarray(frame.root_pos, float)
        rots = np.ascontiguousarray(frame.rotations, float)
        if root.shape != (3,) or rots.shape != (self.n_joints, 4):
            return Verdict("bad_shape")
        x, y, z = root.tolist()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return Verdict("nan_input")
        code = _rotation_checks(rots, self._last_rots, self._last_n2, self._rots, self._n2)
        if code == _NOT_FINITE:
            return Verdict("nan_input")
        if code == _BAD_NORM:
            return Verdict("bad_quaternion")  # |1 - |q|| > QUAT_NORM_TOL
        if max(abs(x), abs(y), abs(z)) > FAR_ROOT_M:
            return Verdict("far_root")
        outside = self.room is not None and self._outside_room(x, y)
        restart = False
        last = self._last_root
        if last is not None and _dist(x, y, z, last) > self.teleport_distance:
            cand = self._candidate
            if cand is not None and _dist(x, y, z, cand) <= self.teleport_distance:
                self._count += 1
            else:
                self._count = 1
            self._candidate = (x, y, z)
            if self._count < self.teleport_accept:
                return Verdict("teleport")
            restart = True  # the stream really moved: accept it
        if outside:  # held however long it stays (a confirmed jump out is not accepted)
            return Verdict("outside_room")
        self._candidate = None
        self._count = 0
        self._last_root = (x, y, z)
        flip = code == _FLIP and self._have_rots and not restart
        # this frame becomes the previous one: swap the buffers the kernel filled
        self._last_rots, self._rots = self._rots, self._last_rots
        self._last_n2, self._n2 = self._n2, self._last_n2
        self._have_rots = True
        if flip:
            return Verdict(None, restart, ("flip",))
        return _GOOD if not restart else Verdict(None, True)

    def _outside_room(self, x: float, y: float) -> bool:
        """Whether the root (x, y) m is more than ROOM_MARGIN_M outside the local room."""
        a = self._anchor
        if a is not None and a[2] + math.hypot(x - a[0], y - a[1]) <= ROOM_MARGIN_M:
            return False
        sd = float(polygon_signed_distance(np.array([[x, y]]), self.room)[0])
        self._anchor = (x, y, sd)
        return sd > ROOM_MARGIN_M


_N2_LO, _N2_HI = (1.0 - QUAT_NORM_TOL) ** 2, (1.0 + QUAT_NORM_TOL) ** 2  # |q|^2 bounds
_OK, _NOT_FINITE, _BAD_NORM, _FLIP = 0, 1, 2, 3  # the codes of _rotation_checks
_GOOD = Verdict(None)


@njit(cache=True)
def _rotation_checks(rots, last_rots, last_n2, rots_out, n2):
    """One pass over the rotations (J, 4): _NOT_FINITE (NaN or inf anywhere), _BAD_NORM (a
    squared norm outside [_N2_LO, _N2_HI]), _FLIP (a joint turned by more than FLIP_DEG from
    last_rots, whose squared norms are last_n2) or _OK; rots_out = rots and n2 (J,) their
    squared norms.

    A turn of theta between unit quaternions q, p has |<q, p>| = cos(theta / 2); norms are
    within QUAT_NORM_TOL of 1, so min |<q, p>| >= cos * (1 + tol)^2 rules out a flip without
    normalising; otherwise the exact per-joint test |<q, p>|^2 < cos^2 |q|^2 |p|^2.
    """
    finite, in_range = True, True
    dmin = np.inf
    for j in range(rots.shape[0]):
        s, d = 0.0, 0.0
        for a in range(4):
            q = rots[j, a]
            rots_out[j, a] = q
            finite &= np.isfinite(q)
            s += q * q
            d += q * last_rots[j, a]
        n2[j] = s
        in_range &= _N2_LO <= s and s <= _N2_HI
        dmin = min(dmin, abs(d))
    if not finite:
        return _NOT_FINITE
    if not in_range:
        return _BAD_NORM
    if dmin < _FLIP_COS * _N2_HI:
        lim = _FLIP_COS ** 2
        for j in range(rots.shape[0]):
            d = 0.0
            for a in range(4):
                d += rots[j, a] * last_rots[j, a]
            if d * d < lim * n2[j] * last_n2[j]:
                return _FLIP
    return _OK


def _dist(x: float, y: float, z: float, p: tuple[float, float, float]) -> float:
    """Euclidean distance (m) from (x, y, z) to p."""
    return math.sqrt((x - p[0]) ** 2 + (y - p[1]) ** 2 + (z - p[2]) ** 2)


def check_dt(dt: float | None, fps: float) -> tuple[float, tuple[str, ...]]:
    """The frame step (s) to use and its flags: ``dt`` if finite and > 0, else 1 / ``fps``
    flagged "bad_dt" (a negative step made a 0.55 m jump; the stream keeps running)."""
    if dt is None:
        return 1.0 / fps, ()
    if isinstance(dt, bool):  # True is no frame step of 1 s
        return 1.0 / fps, ("bad_dt",)
    try:
        v = float(dt)
    except (TypeError, ValueError):
        return 1.0 / fps, ("bad_dt",)
    if math.isfinite(v) and v > 0.0:
        return v, ()
    return 1.0 / fps, ("bad_dt",)


def held_pose(fault: str, last_good: Any, n_joints: int) -> HeldPose:
    """The last good avatar frame's pose (or the rest pose at the origin before any), flagged."""
    if last_good is None:
        q = np.zeros((n_joints, 4))
        q[:, 0] = 1.0
        return HeldPose(np.zeros(3), q, None, np.zeros(5), (fault, "held", "no_good_frame"))
    return HeldPose(last_good.root_pos.copy(), last_good.rotations.copy(),
                    last_good.closest_object, last_good.importance.copy(), (fault, "held"))
