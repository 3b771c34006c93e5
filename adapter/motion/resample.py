"""Frame-rate resampling of a Motion: root position linear, joint rotations slerp.

Output frame k is at time t_k = k / fps (k = 0 .. floor(duration * fps)); it samples the source
at u = t_k * fps_src. When u is an integer (to 1e-9) the source frame is copied exactly, so a
120 fps clip resampled to 30 fps is exactly every 4th frame, and 30 -> 120 keeps the originals.
"""

from __future__ import annotations

import numpy as np

from adapter.errors import MotionError
from adapter.motion.skeleton import Motion

_SNAP = 1e-9


def slerp(q0: np.ndarray, q1: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Shortest-arc spherical interpolation of wxyz quaternions, ``a`` broadcast over (..., 1)."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    a = np.asarray(a, dtype=float)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.clip(np.abs(dot), 0.0, 1.0)
    theta = np.arccos(dot)
    sin_t = np.sin(theta)
    small = sin_t < 1e-8
    safe = np.where(small, 1.0, sin_t)
    w0 = np.where(small, 1.0 - a, np.sin((1.0 - a) * theta) / safe)
    w1 = np.where(small, a, np.sin(a * theta) / safe)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def resample(motion: Motion, fps: float) -> Motion:
    """The clip at ``fps`` frames per second (up- or down-sampling), same start time."""
    if not (np.isfinite(fps) and fps > 0):
        raise MotionError(f"resample {motion.source}: target frame rate must be > 0, got {fps}")
    n_src = len(motion)
    if n_src == 0:
        raise MotionError(f"resample {motion.source}: empty motion")
    ratio = motion.fps / float(fps)
    n_out = int(np.floor((n_src - 1) / ratio + _SNAP)) + 1
    u = np.arange(n_out) * ratio
    snapped = np.round(u)
    u = np.where(np.abs(u - snapped) < _SNAP, snapped, u)
    i0 = np.minimum(np.floor(u).astype(int), n_src - 1)
    i1 = np.minimum(i0 + 1, n_src - 1)
    a = u - i0
    exact = a == 0.0
    root = motion.root_pos[i0] * (1.0 - a)[:, None] + motion.root_pos[i1] * a[:, None]
    rots = slerp(motion.rotations[i0], motion.rotations[i1], np.broadcast_to(
        a[:, None], (n_out, motion.skeleton.n_joints)))
    root[exact] = motion.root_pos[i0[exact]]
    rots[exact] = motion.rotations[i0[exact]]
    return Motion(motion.skeleton, float(fps), root, rots,
                  f"{motion.source} resampled {motion.fps:g} -> {fps:g} fps")
