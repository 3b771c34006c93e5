"""Smoothness: joint acceleration (m/s^2) and jerk (m/s^3) by finite differences of positions."""

from __future__ import annotations

import numpy as np


def acceleration(pos: np.ndarray, fps: float) -> np.ndarray:
    """|a| per frame and joint (F-2, J): |p_{t+1} - 2 p_t + p_{t-1}| fps^2, m/s^2."""
    p = np.asarray(pos, dtype=float)
    return np.linalg.norm(np.diff(p, n=2, axis=0), axis=-1) * fps**2


def jerk(pos: np.ndarray, fps: float) -> np.ndarray:
    """|j| per frame and joint (F-3, J): |third difference of p| fps^3, m/s^3."""
    p = np.asarray(pos, dtype=float)
    return np.linalg.norm(np.diff(p, n=3, axis=0), axis=-1) * fps**3


def smoothness(pos: np.ndarray, fps: float) -> dict[str, float]:
    """Mean and max over frames and joints of |acceleration| (m/s^2) and |jerk| (m/s^3).

    ``pos`` (F, J, 3) world joint positions in metres. Values grow with capture noise and with
    the frame rate (differences amplify noise by fps^n): compare clips at the same fps.
    """
    out = {"accel_mean": 0.0, "accel_max": 0.0, "jerk_mean": 0.0, "jerk_max": 0.0}
    if len(pos) >= 3:
        a = acceleration(pos, fps)
        out["accel_mean"], out["accel_max"] = float(a.mean()), float(a.max())
    if len(pos) >= 4:
        j = jerk(pos, fps)
        out["jerk_mean"], out["jerk_max"] = float(j.mean()), float(j.max())
    return out
