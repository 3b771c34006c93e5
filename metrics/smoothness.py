"""Smoothness: joint acceleration (m/s^2) and jerk (m/s^3) by finite differences of positions.

Differences are taken over a fixed time step h = step / fps (``smoothness`` uses h = 1/30 s,
``REF_FPS``): differencing amplifies capture noise by 1/h^n, so per-frame differences at 120 fps
read ~20x more jerk than at 30 fps for the same motion. With a fixed h, a 30 fps and a 120 fps
capture of one motion give comparable numbers (at 30 fps it is the usual per-frame figure).
"""

from __future__ import annotations

import numpy as np

REF_FPS = 30.0


def _step(fps: float, ref_fps: float | None) -> int:
    return 1 if ref_fps is None else max(1, int(round(fps / ref_fps)))


def acceleration(pos: np.ndarray, fps: float, step: int = 1) -> np.ndarray:
    """|a| per frame and joint (F-2w, J): |p_{t+2w} - 2 p_{t+w} + p_t| / h^2, h = w/fps, m/s^2."""
    p = np.asarray(pos, dtype=float)
    w = step
    d2 = p[2 * w:] - 2 * p[w:-w] + p[:-2 * w]
    return np.linalg.norm(d2, axis=-1) * (fps / w) ** 2


def jerk(pos: np.ndarray, fps: float, step: int = 1) -> np.ndarray:
    """|j| per frame and joint (F-3w, J): |third difference of p with step w| / h^3, m/s^3."""
    p = np.asarray(pos, dtype=float)
    w = step
    d3 = p[3 * w:] - 3 * p[2 * w:-w] + 3 * p[w:-2 * w] - p[:-3 * w]
    return np.linalg.norm(d3, axis=-1) * (fps / w) ** 3


def smoothness(pos: np.ndarray, fps: float, ref_fps: float | None = REF_FPS
               ) -> dict[str, float | None]:
    """Mean and max over frames and joints of |acceleration| (m/s^2) and |jerk| (m/s^3).

    ``pos`` (F, J, 3) world joint positions in metres; differences over h = 1/``ref_fps`` s
    (every frame offset is used, so no sample is dropped); ``ref_fps=None`` differences adjacent
    frames at the clip's own rate. A value is None (undefined) when the clip is too short for
    its difference (fewer than 2w + 1 frames for acceleration, 3w + 1 for jerk).
    """
    w = _step(fps, ref_fps)
    out: dict[str, float | None] = {"accel_mean": None, "accel_max": None, "jerk_mean": None,
                                    "jerk_max": None}
    if len(pos) >= 2 * w + 1:
        a = acceleration(pos, fps, w)
        out["accel_mean"], out["accel_max"] = float(a.mean()), float(a.max())
    if len(pos) >= 3 * w + 1:
        j = jerk(pos, fps, w)
        out["jerk_mean"], out["jerk_max"] = float(j.mean()), float(j.max())
    return out
