"""Locomotion: collision frames while walking and step length from foot strikes."""

from __future__ import annotations

import numpy as np

from metrics.penetration import DEEP_M
from metrics.skating import SPEED_WINDOW_S

MIN_SWING_S = 0.15  # a foot must be unplanted this long before a new footfall counts
PLANT_SPEED_MPS = 0.3
PLANT_HEIGHT_M = 0.10


def locomotion_collision_frames(depth: np.ndarray, user_depth: np.ndarray,
                                user_contact: np.ndarray | None = None,
                                deep: float = DEEP_M) -> int:
    """Frames where the body penetrates furniture by more than ``deep`` (1 cm) while the user
    penetrates nothing deeper than ``deep`` and touches no furniture (``user_contact`` (F,) bool).
    """
    d, u = np.asarray(depth), np.asarray(user_depth)
    bad = (d > deep) & (u <= deep)
    if user_contact is not None:
        bad &= ~np.asarray(user_contact, dtype=bool)
    return int(bad.sum())


def planted(xy: np.ndarray, height: np.ndarray, fps: float,
            plant_speed: float = PLANT_SPEED_MPS, plant_height: float = PLANT_HEIGHT_M,
            window_s: float = SPEED_WINDOW_S) -> np.ndarray:
    """(F, n_feet) bool: the foot is planted (horizontal speed over a ~33 ms window below
    ``plant_speed`` m/s and its lowest point below ``plant_height`` m). Speed-based, so a floor
    a few cm off (raw capture) does not hide or invent footfalls."""
    xy = np.asarray(xy, dtype=float)
    h = np.asarray(height, dtype=float)
    w = max(1, int(round(window_s * fps)))
    v = np.full(h.shape, np.inf)
    if len(xy) > w:
        sp = np.linalg.norm(xy[w:] - xy[:-w], axis=-1) * fps / w  # speed over [t, t+w]
        half = w // 2
        v[half:half + len(sp)] = sp
    return (v < plant_speed) & (h < plant_height)


def foot_strikes(xy: np.ndarray, height: np.ndarray, fps: float,
                 min_swing_s: float = MIN_SWING_S) -> list[tuple[int, int]]:
    """(frame, foot) of each footfall: the foot becomes planted after at least ``min_swing_s``
    unplanted (see :func:`planted`). ``xy`` (F, n_feet, 2), ``height`` (F, n_feet) in m."""
    down = planted(xy, height, fps)
    min_swing = max(1, int(round(min_swing_s * fps)))
    out = []
    for foot in range(down.shape[1]):
        swing = 0
        for t in range(1, down.shape[0]):
            if not down[t - 1, foot]:
                swing += 1
            if down[t, foot] and not down[t - 1, foot]:
                if swing >= min_swing:
                    out.append((t, foot))
                swing = 0
    return sorted(out)


def step_lengths(xy: np.ndarray, height: np.ndarray, fps: float,
                 root_xy: np.ndarray | None = None) -> np.ndarray:
    """Step lengths (m) between consecutive footfalls of alternating feet.

    ``xy`` (F, n_feet, 2) foot positions; a footfall of foot a at t1 then of foot b != a at t2
    gives the step s = xy[t2, b] - xy[t1, a]. With ``root_xy`` (F, 2) the step is measured
    along the direction of travel root_xy[t2] - root_xy[t1] (the usual step length, without the
    step width); otherwise |s|.
    """
    strikes = foot_strikes(xy, height, fps)
    xy = np.asarray(xy, dtype=float)
    steps = []
    for (t1, a), (t2, b) in zip(strikes, strikes[1:], strict=False):
        if a == b:
            continue
        s = xy[t2, b] - xy[t1, a]
        if root_xy is not None:
            travel = np.asarray(root_xy[t2], dtype=float) - np.asarray(root_xy[t1], dtype=float)
            n = float(np.linalg.norm(travel))
            if n > 1e-3:
                steps.append(abs(float(s @ travel) / n))
                continue
        steps.append(float(np.linalg.norm(s)))
    return np.asarray(steps, dtype=float)
