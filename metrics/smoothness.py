"""Smoothness: joint acceleration (m/s^2) and jerk (m/s^3) by finite differences of positions.

Differences are taken over a fixed time step h = step / fps (``smoothness`` uses h = 1/30 s,
``REF_FPS``): differencing amplifies capture noise by 1/h^n, so per-frame differences at 120 fps
read ~20x more jerk than at 30 fps for the same motion. With a fixed h, a 30 fps and a 120 fps
capture of one motion give comparable numbers (at 30 fps it is the usual per-frame figure).
"""

from __future__ import annotations

import numpy as np

REF_FPS = 30.0
#: frames per block of the per-joint differences: a long clip's (F, J, 3) difference temporaries
#: are never all held (each element's arithmetic is the same, so are the values)
BLOCK_FRAMES = 4096


def _step(fps: float, ref_fps: float | None) -> int:
    return 1 if ref_fps is None else max(1, int(round(fps / ref_fps)))


def acceleration(pos: np.ndarray, fps: float, step: int = 1) -> np.ndarray:
    """|a| per frame and joint (F-2w, J): |p_{t+2w} - 2 p_{t+w} + p_t| / h^2, h = w/fps, m/s^2."""
    p = np.asarray(pos, dtype=float)
    w = step
    n = len(p) - 2 * w
    if n <= 0:
        d2 = p[2 * w:] - 2 * p[w:-w] + p[:-2 * w]
        return np.linalg.norm(d2, axis=-1) * (fps / w) ** 2
    out = np.empty((n,) + p.shape[1:-1])
    for s in range(0, n, BLOCK_FRAMES):
        e = min(s + BLOCK_FRAMES, n)
        d2 = p[s + 2 * w:e + 2 * w] - 2 * p[s + w:e + w] + p[s:e]
        out[s:e] = np.linalg.norm(d2, axis=-1) * (fps / w) ** 2
    return out


def jerk(pos: np.ndarray, fps: float, step: int = 1) -> np.ndarray:
    """|j| per frame and joint (F-3w, J): |third difference of p with step w| / h^3, m/s^3."""
    p = np.asarray(pos, dtype=float)
    w = step
    n = len(p) - 3 * w
    if n <= 0:
        d3 = p[3 * w:] - 3 * p[2 * w:-w] + 3 * p[w:-2 * w] - p[:-3 * w]
        return np.linalg.norm(d3, axis=-1) * (fps / w) ** 3
    out = np.empty((n,) + p.shape[1:-1])
    for s in range(0, n, BLOCK_FRAMES):
        e = min(s + BLOCK_FRAMES, n)
        d3 = (p[s + 3 * w:e + 3 * w] - 3 * p[s + 2 * w:e + 2 * w] + 3 * p[s + w:e + w]
              - p[s:e])
        out[s:e] = np.linalg.norm(d3, axis=-1) * (fps / w) ** 3
    return out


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


#: Hz: the frame rate at which a joint's step is read (the mocap rate of the paper's setting)
STEP_REF_FPS = 120.0


def joint_step_excess(avatar_pos: np.ndarray, user_pos: np.ndarray, fps: float,
                      ref_fps: float = STEP_REF_FPS) -> dict[str, float | None]:
    """How much farther a joint of the avatar moves in one frame than the user's same joint.

    excess(t, j) = (|a_{t+1,j} - a_{t,j}| - |u_{t+1,j} - u_{t,j}|) fps / ref_fps, metres per
    1/ref_fps s (120 fps: per frame of the paper's mocap), i.e. the speed the adaptation adds,
    read over one reference frame so a 30 fps clip's 4x longer frame steps compare. A smooth
    adaptation stays within about 1 cm (issue #16's bar); a pose switching between two
    solutions shows as a jump of tens of centimetres. Returns ``max_m`` (the largest excess
    over frames and joints, m), ``frame`` (its frame t, the step t -> t + 1) and ``joint`` (its
    joint index); all None with fewer than two frames. ``avatar_pos``, ``user_pos`` (F, J, 3) m.
    """
    a = np.asarray(avatar_pos, dtype=float)
    u = np.asarray(user_pos, dtype=float)
    if a.shape != u.shape:
        raise ValueError(f"joint_step_excess: shapes differ {a.shape} vs {u.shape}")
    if len(a) < 2 or a.shape[1] == 0:
        return {"max_m": None, "frame": None, "joint": None}
    ex = np.empty((len(a) - 1,) + a.shape[1:-1])
    for s in range(0, len(ex), BLOCK_FRAMES):
        e = min(s + BLOCK_FRAMES, len(ex))
        ex[s:e] = (np.linalg.norm(a[s + 1:e + 1] - a[s:e], axis=-1)
                   - np.linalg.norm(u[s + 1:e + 1] - u[s:e], axis=-1)) * (float(fps) / ref_fps)
    t, j = np.unravel_index(int(np.argmax(ex)), ex.shape)
    return {"max_m": float(ex[t, j]), "frame": float(t), "joint": float(j)}
