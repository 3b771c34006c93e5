"""Room bounds: how far body points leave the room polygon (the walls), in metres."""

from __future__ import annotations

import numpy as np


def outside_distance(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance (m) of each point outside the room polygon, 0 inside or on the boundary.

    ``xy`` (..., 2) points, ``polygon`` (K, 2) room corners in order (any winding). Distance
    is to the nearest wall segment; inside is by the even-odd crossing rule.
    """
    p = np.asarray(xy, dtype=float)
    poly = np.asarray(polygon, dtype=float)
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    flat = p.reshape(-1, 2)
    x, y = flat[:, :1], flat[:, 1:]
    dy = np.where(ab[:, 1] == 0, 1e-300, ab[:, 1])
    crosses = ((a[:, 1] > y) != (b[:, 1] > y)) & (x < ab[:, 0] * (y - a[:, 1]) / dy + a[:, 0])
    out = np.zeros(len(flat))
    idx = np.nonzero(crosses.sum(axis=1) % 2 == 0)[0]  # outside (or on the boundary)
    if idx.size:
        q = flat[idx, None, :]
        t = np.clip(np.einsum("nkc,kc->nk", q - a, ab) / np.einsum("kc,kc->k", ab, ab), 0, 1)
        out[idx] = np.linalg.norm(q - (a + t[..., None] * ab), axis=-1).min(axis=1)
    return out.reshape(p.shape[:-1])


def room_exit(xy: np.ndarray, polygon: np.ndarray, tol: float = 0.01) -> dict[str, float]:
    """Frames where some point of the frame is more than ``tol`` (1 cm) outside the room, and the
    largest distance outside (m). ``xy`` (F, K, 2)."""
    d = outside_distance(xy, polygon)
    worst = d.max(axis=1) if d.size else np.zeros(0)
    return {"frames": float((worst > tol).sum()), "max_m": float(worst.max(initial=0.0))}
