"""Signals of a clip used by the sanity report and the scene fitter: runs of a per-frame flag and
joint speeds (m/s). One home, so "a contact run" and "a still foot" mean the same everywhere."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from adapter.motion.skeleton import Motion

__all__ = ["glitches", "runs", "smoothed_speed", "speed"]


def runs(mask: np.ndarray, min_len: int = 1) -> list[tuple[int, int]]:
    """Inclusive (start, end) frame-index runs where ``mask`` (F,) is True, at least ``min_len``
    frames long."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(int))
    starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1
    return [(int(s), int(e)) for s, e in zip(starts, ends, strict=True) if e - s + 1 >= min_len]


def speed(p: np.ndarray, fps: float, span_s: float = 0.05) -> np.ndarray:
    """Speed (m/s) per frame of positions (F, ..., 3): central difference over +-``span_s``
    seconds (at least one frame), so capture jitter at 120 fps does not read as motion."""
    F = p.shape[0]
    if F < 2:
        return np.zeros(p.shape[:-1])
    k = max(1, int(round(span_s * fps)))
    i = np.arange(F)
    hi, lo = np.minimum(i + k, F - 1), np.maximum(i - k, 0)
    dt = ((hi - lo) / fps).reshape((F,) + (1,) * (p.ndim - 2))
    return np.linalg.norm(p[hi] - p[lo], axis=-1) / dt


def smoothed_speed(p: np.ndarray, fps: float, sigma_frames: float = 2.0) -> np.ndarray:
    """Speed (m/s) of points (F, K, 3) from positions smoothed by a Gaussian of ``sigma_frames``
    frames (clips of <= 4 frames unsmoothed): the scene fitter's steadier reading of contacts."""
    ps = gaussian_filter1d(p, sigma_frames, axis=0, mode="nearest") if len(p) > 4 else p
    return np.linalg.norm(np.gradient(ps, axis=0), axis=-1) * fps


def glitches(motion: Motion, factor: float = 3.0, min_jump: float = 0.1
             ) -> tuple[int, np.ndarray]:
    """Leading frames to drop and a mask (F,) of interior jump frames.

    A jump is a frame where some joint moves more than ``factor`` times the clip's median
    per-frame largest displacement and more than ``min_jump`` m (the cgspeed files blend in
    from the T-pose over their first frames; 03_02 has a 0.29 m jump at frame 49)."""
    P = motion.positions()
    d = np.linalg.norm(np.diff(P, axis=0), axis=-1).max(axis=1)
    if len(d) == 0:
        return 0, np.zeros(len(motion), bool)
    jump = d > max(factor * float(np.median(d)), min_jump)
    lead = 0
    while lead < len(jump) and jump[lead]:
        lead += 1
    mask = np.zeros(len(motion), bool)
    for k in np.flatnonzero(jump[lead:]) + lead:
        mask[max(k - 2, 0):k + 3] = True
    return lead, mask[lead:]
