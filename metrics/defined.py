"""Undefined is not perfect: a metric whose denominator is empty is None ("n/a"), never 1.0 or 0.

Every metric returns None when it has nothing to measure (no reference contact for recall, no
claimed contact for precision, no step for the stride, too few frames for a difference), so a
clip without contacts can never read as a perfect score. Tables print such a value as "n/a",
metrics.json holds null, results tables a null cell, and gates skip it unless the rule says
``require = true``.
"""

from __future__ import annotations

import math
from typing import Any

NA = "n/a"


def ratio(num: float, den: float) -> float | None:
    """num / den, or None when the denominator is 0 (nothing to measure)."""
    return float(num) / float(den) if den else None


def is_undefined(v: Any) -> bool:
    """True for None and NaN (an undefined metric, however it was stored)."""
    if v is None:
        return True
    try:
        return math.isnan(float(v))
    except (TypeError, ValueError):
        return False


def fmt(v: Any, spec: str = "{:.3f}") -> str:
    """``spec.format(v)``, or "n/a" for an undefined value."""
    return NA if is_undefined(v) else spec.format(v)
