"""Timing summary of per-frame costs (ms)."""

from __future__ import annotations

import numpy as np


def timing_summary(ms: np.ndarray) -> dict[str, float | None]:
    """Median, 99th percentile, mean and max of per-frame times in milliseconds (None each
    when there is no frame)."""
    t = np.asarray(ms, dtype=float)
    if t.size == 0:
        return {"median_ms": None, "p99_ms": None, "mean_ms": None, "max_ms": None}
    return {"median_ms": float(np.median(t)), "p99_ms": float(np.percentile(t, 99)),
            "mean_ms": float(t.mean()), "max_ms": float(t.max())}
