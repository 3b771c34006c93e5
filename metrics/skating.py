"""Foot skating: PhysDiff Skate (mm) and the skating ratio (GMD-style, physical thresholds).

Feet: ``xy`` (F, n_feet, 2) horizontal foot positions (m) and ``height`` (F, n_feet) height of the
foot above the floor (m). The bench passes, per foot, the middle of the sole and the height of
its *higher* end (heel or toe): a foot is in ground contact when its whole sole is within
``contact_height`` (5 cm) of the floor, in both frames of a pair. (Taking the lower end instead
counts every toe-off and heel-strike of a normal walk as skating: CMU walks score 0.6-0.7.)

Rates: both metrics measure over a fixed time step (1/30 s by default, ``REF_FPS``), so a 30 fps
and a 120 fps capture of the same motion give the same figures; at 30 fps this is exactly the
adjacent-frame definition of PhysDiff (Skate) and GMD (skating ratio).
"""

from __future__ import annotations

import numpy as np

CONTACT_HEIGHT_M = 0.05
SKATE_SPEED_MPS = 0.5
REF_FPS = 30.0
SPEED_WINDOW_S = 1.0 / REF_FPS


def skate_mm(xy: np.ndarray, height: np.ndarray, fps: float | None = None,
             contact_height: float = CONTACT_HEIGHT_M, ref_fps: float = REF_FPS) -> float | None:
    """PhysDiff Skate (mm): mean over frame pairs and feet of c_t |xy_{t+w} - xy_t|.

    c_t = 1 when the foot is in ground contact at t and t+w. Zeros (no contact) are included in
    the mean. With ``fps`` given, w = round(fps / ref_fps) frames, i.e. mm per 1/30 s whatever the
    capture rate; without it, w = 1 (mm per frame pair at the clip's own rate, PhysDiff's raw
    figure). None (undefined) when the clip has no frame pair (F <= w).
    """
    xy = np.asarray(xy, dtype=float)
    h = np.asarray(height, dtype=float)
    w = 1 if fps is None else max(1, int(round(fps / ref_fps)))
    if len(xy) <= w:
        return None
    disp = np.linalg.norm(xy[w:] - xy[:-w], axis=-1)
    contact = (h[w:] < contact_height) & (h[:-w] < contact_height)
    return float(1000.0 * np.mean(disp * contact))


def skate_ratio(xy: np.ndarray, height: np.ndarray, fps: float,
                contact_height: float = CONTACT_HEIGHT_M, speed: float = SKATE_SPEED_MPS,
                window_s: float = SPEED_WINDOW_S) -> float | None:
    """Skating ratio: share of frame pairs (t, t+w) where some foot point is in contact (height
    < ``contact_height`` at t and t+w) and moves horizontally faster than ``speed`` m/s.

    w = max(1, round(window_s * fps)) frames, so speed is measured over the same ~33 ms at any
    frame rate (at 30 fps this is the usual adjacent-frame test; at 120 fps it keeps capture
    jitter of a few mm per frame from reading as skating). Thresholds in m and m/s. None
    (undefined) when the clip has no window (F <= w).
    """
    xy = np.asarray(xy, dtype=float)
    h = np.asarray(height, dtype=float)
    w = max(1, int(round(window_s * fps)))
    if len(xy) <= w:
        return None
    v = np.linalg.norm(xy[w:] - xy[:-w], axis=-1) * fps / w
    contact = (h[w:] < contact_height) & (h[:-w] < contact_height)
    return float(np.mean((contact & (v > speed)).any(axis=1)))
