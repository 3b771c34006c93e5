"""Joint importance (paper Sec. 6, after Shin et al. 2001): how likely a key joint interacts.

omega(d) in [0, 1] from the signed distance d (m) of the user's joint to the closest local object:
1 at contact or inside (d <= 0), 0 at and beyond the threshold delta (Sec. 9.1: 0.6 m for the root,
0.3 m for hands and feet), continuous and decreasing in between. The exact falloff of Shin et al.
is not in our sources (NOTES.md); the default is the C1 cosine 0.5 (1 + cos(pi d / delta)).
"""

from __future__ import annotations

import numpy as np

from adapter.errors import ConfigError


def importance(d: np.ndarray, delta: np.ndarray | float, falloff: str = "cosine") -> np.ndarray:
    """Importance omega (same shape as d) for signed distances d and thresholds delta (m).

    falloff: "cosine" 0.5 (1 + cos(pi t)), "linear" 1 - t, "smoothstep" 1 - 3t^2 + 2t^3 (all of
    t = clip(d / delta, 0, 1)), "inverse" (1 - t) / (1 + 4 t) (inversely proportional to the
    distance in spirit, as Shin et al., but reaching 0 at delta so omega stays continuous).
    """
    t = np.clip(np.asarray(d, dtype=float) / np.asarray(delta, dtype=float), 0.0, 1.0)
    t = np.where(np.isnan(t), 1.0, t)  # unknown distance: no interaction
    if falloff == "cosine":
        return 0.5 * (1.0 + np.cos(np.pi * t))
    if falloff == "linear":
        return 1.0 - t
    if falloff == "smoothstep":
        return 1.0 - t * t * (3.0 - 2.0 * t)
    if falloff == "inverse":
        return (1.0 - t) / (1.0 + 4.0 * t)
    raise ConfigError(f"importance: unknown falloff {falloff!r}")
