"""Time profiles and planar direction helpers of the motion generator.

Glossary: ``x`` normalised time in [0, 1]; ``h`` a heading (rad, 0 = +x, counter-clockwise).
"""

from __future__ import annotations

import numpy as np


def smooth5(x: np.ndarray | float) -> np.ndarray:
    """Quintic smoothstep 6x^5 - 15x^4 + 10x^3 on [0, 1] (zero 1st/2nd derivative at the ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6 * x - 15) + 10)


def bump(x: np.ndarray | float) -> np.ndarray:
    """64 x^3 (1-x)^3 on [0, 1]: 0 at both ends with zero slope, peak 1 at x = 0.5."""
    x = np.clip(x, 0.0, 1.0)
    return 64 * x**3 * (1 - x) ** 3


def wrap(a: float | np.ndarray) -> float | np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def left_of(h: np.ndarray | float) -> np.ndarray:
    return np.stack([-np.sin(h), np.cos(h)], axis=-1)


def forward_of(h: np.ndarray | float) -> np.ndarray:
    return np.stack([np.cos(h), np.sin(h)], axis=-1)


