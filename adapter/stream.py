"""Stream faults (beyond the paper): a live stream keeps running whatever a frame holds.

A frame that is None ("missing"), of the wrong shape ("bad_shape"), holds NaN or inf
("nan_input"), quaternions far from unit norm ("bad_quaternion"), or a root jump over
``teleport_distance`` from the last good frame ("teleport") is not adapted: the adapter holds
the last good avatar pose and flags it (plus "held"; "no_good_frame" before any good frame).
A jump confirmed by ``teleport_accept`` consecutive consistent frames is accepted: the stream
really moved, and the temporal state (warm starts, blend) restarts.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

FAULTS = ("missing", "bad_shape", "nan_input", "bad_quaternion", "teleport")
QUAT_NORM_TOL = 0.1  # |1 - |q|| beyond this is corrupt data, not rounding


class Verdict(NamedTuple):
    """What ``StreamGuard.check`` found: ``fault`` (one of FAULTS) or None for a good frame;
    ``restart`` True when a teleport was accepted (the caller restarts its temporal state)."""

    fault: str | None
    restart: bool = False


class HeldPose(NamedTuple):
    """The pose shown for a faulty frame: root (3,) m, rotations (J, 4) wxyz, what the last good
    frame saw (closest object, importance (5,)) and the flags."""

    root_pos: np.ndarray
    rotations: np.ndarray
    closest_object: str | None
    importance: np.ndarray
    flags: tuple[str, ...]


class StreamGuard:
    """Checks each streamed frame and keeps the teleport bookkeeping."""

    def __init__(self, n_joints: int, teleport_distance: float, teleport_accept: int) -> None:
        self.n_joints = n_joints
        self.teleport_distance = float(teleport_distance)
        self.teleport_accept = int(teleport_accept)
        self.reset()

    def reset(self) -> None:
        """Forget the stream (a new one starts)."""
        self._last_root: np.ndarray | None = None
        self._candidate: np.ndarray | None = None
        self._count = 0

    def check(self, frame: Any) -> Verdict:
        """The fault of ``frame`` (a Frame or None), updating the teleport state."""
        if frame is None:
            return Verdict("missing")
        root, rots = np.asarray(frame.root_pos, float), np.asarray(frame.rotations, float)
        if root.shape != (3,) or rots.shape != (self.n_joints, 4):
            return Verdict("bad_shape")
        if not (np.isfinite(root).all() and np.isfinite(rots).all()):
            return Verdict("nan_input")
        if np.any(np.abs(np.linalg.norm(rots, axis=1) - 1.0) > QUAT_NORM_TOL):
            return Verdict("bad_quaternion")
        restart = False
        last = self._last_root
        if last is not None and np.linalg.norm(root - last) > self.teleport_distance:
            cand = self._candidate
            if cand is not None and np.linalg.norm(root - cand) <= self.teleport_distance:
                self._count += 1
            else:
                self._count = 1
            self._candidate = root.copy()
            if self._count < self.teleport_accept:
                return Verdict("teleport")
            restart = True  # the stream really moved: accept it
        self._candidate = None
        self._count = 0
        self._last_root = root.copy()
        return Verdict(None, restart)


def held_pose(fault: str, last_good: Any, n_joints: int) -> HeldPose:
    """The last good avatar frame's pose (or the rest pose at the origin before any), flagged."""
    if last_good is None:
        q = np.zeros((n_joints, 4))
        q[:, 0] = 1.0
        return HeldPose(np.zeros(3), q, None, np.zeros(5), (fault, "held", "no_good_frame"))
    return HeldPose(last_good.root_pos.copy(), last_good.rotations.copy(),
                    last_good.closest_object, last_good.importance.copy(), (fault, "held"))
