"""Foot skating: PhysDiff Skate (mm) and the skating ratio (GMD-style, physical thresholds).

Feet: ``xy`` (F, n_feet, 2) horizontal foot positions (m) and ``height`` (F, n_feet) height of the
foot's lowest point above the floor (m). A foot is in ground contact over the frame pair
(t, t+1) when its height is below ``contact_height`` (5 cm) in both frames.
"""

from __future__ import annotations

import numpy as np

CONTACT_HEIGHT_M = 0.05
SKATE_SPEED_MPS = 0.5
SPEED_WINDOW_S = 1.0 / 30.0


def _pairs(xy: np.ndarray, height: np.ndarray, contact_height: float
           ) -> tuple[np.ndarray, np.ndarray]:
    xy = np.asarray(xy, dtype=float)
    h = np.asarray(height, dtype=float)
    disp = np.linalg.norm(np.diff(xy, axis=0), axis=-1)  # (F-1, n_feet) m
    contact = (h[1:] < contact_height) & (h[:-1] < contact_height)
    return disp, contact


def skate_mm(xy: np.ndarray, height: np.ndarray,
             contact_height: float = CONTACT_HEIGHT_M) -> float:
    """PhysDiff Skate (mm): mean over frame pairs and feet of c_t |xy_{t+1} - xy_t|.

    c_t = 1 when the foot is in ground contact in both frames. Zeros (no contact) are included
    in the mean. Per frame pair, so it depends on the frame rate (mm per frame at the clip's fps).
    """
    if len(xy) < 2:
        return 0.0
    disp, contact = _pairs(xy, height, contact_height)
    return float(1000.0 * np.mean(disp * contact))


def skate_ratio(xy: np.ndarray, height: np.ndarray, fps: float,
                contact_height: float = CONTACT_HEIGHT_M, speed: float = SKATE_SPEED_MPS,
                window_s: float = SPEED_WINDOW_S) -> float:
    """Skating ratio: share of frame pairs (t, t+w) where some foot point is in contact (height
    < ``contact_height`` at t and t+w) and moves horizontally faster than ``speed`` m/s.

    w = max(1, round(window_s * fps)) frames, so speed is measured over the same ~33 ms at any
    frame rate (at 30 fps this is the usual adjacent-frame test; at 120 fps it keeps capture
    jitter of a few mm per frame from reading as skating). Thresholds in m and m/s.
    """
    xy = np.asarray(xy, dtype=float)
    h = np.asarray(height, dtype=float)
    w = max(1, int(round(window_s * fps)))
    if len(xy) <= w:
        return 0.0
    v = np.linalg.norm(xy[w:] - xy[:-w], axis=-1) * fps / w
    contact = (h[w:] < contact_height) & (h[:-w] < contact_height)
    return float(np.mean((contact & (v > speed)).any(axis=1)))
