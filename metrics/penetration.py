"""Penetration and float: furniture depth (PSI/PLACE style) and PhysDiff Penetrate / Float.

Inputs are per-frame arrays in metres; outputs are in metres unless the name says mm. The
per-frame furniture depth d_t is the exact, defined one (mjcf_scenes.penetration, docs/METRICS.md):
the depth of the body's deepest point below the surface of a furniture geom, from geometry, not
a collision engine's contact depth. The lowest point h_t is exact for the avatar's capsules,
spheres and boxes. An empty clip gives None (undefined), never 0.
"""

from __future__ import annotations

import numpy as np

#: PhysDiff (Yuan et al. 2023) tolerance: a lowest point within 5 mm of the floor touches it.
GROUND_TOL_M = 0.005
#: A furniture penetration deeper than this counts as a collision frame.
DEEP_M = 0.01


def furniture_penetration(depth: np.ndarray, deep: float = DEEP_M) -> dict[str, float | None]:
    """Max and mean (over all frames, zeros included) of the deepest furniture penetration d_t.

    ``depth`` (F,) m >= 0. Returns ``max_m`` = max_t d_t, ``mean_m`` = (1/F) sum_t d_t and
    ``frac_deep`` = |{t : d_t > deep}| / F (deep = 1 cm); None each when F = 0.
    """
    d = np.asarray(depth, dtype=float)
    if d.size == 0:
        return {"max_m": None, "mean_m": None, "frac_deep": None}
    return {"max_m": float(d.max()), "mean_m": float(d.mean()),
            "frac_deep": float(np.mean(d > deep))}


def floor_penetration_max(lowest: np.ndarray) -> float | None:
    """Deepest floor penetration (m): max over frames of max(0, -h_t); None when F = 0."""
    h = np.asarray(lowest, dtype=float)
    return float(np.maximum(-h, 0.0).max()) if h.size else None


def ground_penetrate(lowest: np.ndarray) -> float | None:
    """PhysDiff Penetrate (m): mean over frames of max(0, -h_t), h_t = lowest body point height
    above the floor (m); None when F = 0."""
    h = np.asarray(lowest, dtype=float)
    return float(np.maximum(-h, 0.0).mean()) if h.size else None


def ground_float(lowest: np.ndarray, tol: float = GROUND_TOL_M) -> float | None:
    """PhysDiff Float (m): mean over frames of max(0, h_t - tol), h_t = lowest point height.

    Every frame counts (as in PhysDiff), so a jump's flight phase contributes too; None when
    F = 0.
    """
    h = np.asarray(lowest, dtype=float)
    return float(np.maximum(h - tol, 0.0).mean()) if h.size else None


def non_collision_fraction(depth: np.ndarray, tol: float = DEEP_M) -> float | None:
    """Fraction of frames whose deepest furniture penetration is at most ``tol`` (PSI-style);
    None when F = 0."""
    d = np.asarray(depth, dtype=float)
    return float(np.mean(d <= tol)) if d.size else None
