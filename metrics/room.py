"""Room bounds: how far body points leave the room polygon (the walls), in metres."""

from __future__ import annotations

import numpy as np

from mjcf_scenes.geometry import points_in_polygon, polygon_signed_distance


def outside_distance(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance (m) of each point outside the room polygon, 0 inside or on the boundary.

    ``xy`` (..., 2) points, ``polygon`` (K, 2) room corners in order (any winding). Distance
    is to the nearest wall segment; inside is by the even-odd crossing rule. The wall distances
    are computed only for the points not inside (the crossing test is cheaper; inside points
    are 0 either way), so a body in its room costs one crossing test per point.
    """
    p = np.asarray(xy, dtype=float)
    flat = p.reshape(-1, 2)
    out = np.zeros(len(flat))
    outside = ~points_in_polygon(flat, polygon)
    if outside.any():
        out[outside] = np.maximum(polygon_signed_distance(flat[outside], polygon), 0.0)
    return out.reshape(p.shape[:-1])


def room_exit(xy: np.ndarray, polygon: np.ndarray, tol: float = 0.01
              ) -> dict[str, float | None]:
    """Frames where some point of the frame is more than ``tol`` (1 cm) outside the room, and the
    largest distance outside (m; None for an empty clip). ``xy`` (F, K, 2)."""
    d = outside_distance(xy, polygon)
    worst = d.max(axis=1) if d.size else np.zeros(0)
    return {"frames": float((worst > tol).sum()),
            "max_m": float(worst.max()) if worst.size else None}
