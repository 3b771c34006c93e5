"""Timing summary of per-frame costs (ms)."""

from __future__ import annotations

import numpy as np


def timing_summary(ms: np.ndarray) -> dict[str, float]:
    """Median, 99th percentile, mean and max of per-frame times in milliseconds."""
    t = np.asarray(ms, dtype=float)
    if t.size == 0:
        return {"median_ms": 0.0, "p99_ms": 0.0, "mean_ms": 0.0, "max_ms": 0.0}
    return {"median_ms": float(np.median(t)), "p99_ms": float(np.percentile(t, 99)),
            "mean_ms": float(t.mean()), "max_ms": float(t.max())}
