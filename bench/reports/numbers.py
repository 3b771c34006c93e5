"""Numbers for people: formatted by magnitude, in the unit a column is labelled in, "n/a" if undefined.

A value below the resolution of its unit prints ``0`` (a 1e-13 m penetration is floating-point
noise, not a measurement); otherwise 3 significant digits (``sig``) but never finer than the
resolution (``0.0123``, ``4.56``, ``789``, ``12,345``), an exponent only from 1e6 up. Units
per metric name: metres shown in cm (``_m`` columns, x100, resolution 0.001 cm = 10 um), mm and
ms as they are, degrees to 0.01 deg; fractions and ratios to 1e-4.
"""

from __future__ import annotations

import math
from typing import Any

from metrics.defined import NA, is_undefined

# metric-name suffix -> (unit shown, factor from the stored unit, resolution in the shown unit)
UNITS: tuple[tuple[str, str, float, float], ...] = (
    ("_mm", "mm", 1.0, 1e-3),
    ("_ms", "ms", 1.0, 1e-3),
    ("_ms_median", "ms", 1.0, 1e-3),
    ("_ms_p99", "ms", 1.0, 1e-3),
    ("_deg", "deg", 1.0, 1e-2),
    ("_m", "cm", 100.0, 1e-3),
)
DEFAULT_RESOLUTION = 1e-4  # unitless fractions, ratios, scores


def unit_of(metric: str) -> tuple[str, float, float]:
    """(unit shown, factor from the stored value, resolution in the shown unit) of a metric."""
    for suffix, unit, factor, res in UNITS:
        if metric.endswith(suffix):
            return unit, factor, res
    return "", 1.0, DEFAULT_RESOLUTION


def fmt_number(v: Any, resolution: float = DEFAULT_RESOLUTION, sig: int = 3) -> str:
    """``v`` by magnitude: "0" below ``resolution``, ``sig`` significant digits (at most the
    resolution's decimals), thousands separated, an exponent only from 1e6 up; "n/a" for
    None/NaN; other types as ``str``."""
    if v is None:
        return NA
    if isinstance(v, bool | str) or not hasattr(v, "__float__"):
        return str(v)
    if is_undefined(v):
        return NA
    x = float(v)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(v, int) and not isinstance(v, bool):
        return f"{v:,d}"
    if abs(x) < resolution:
        return "0"
    mag = math.floor(math.log10(abs(x)))
    if mag >= 6:
        return f"{x:.{sig - 1}e}"
    decimals = max(0, sig - 1 - mag)
    # not finer than the resolution allows
    if resolution > 0:
        decimals = min(decimals, max(0, -math.floor(math.log10(resolution))))
    text = f"{x:,.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def fmt_metric(metric: str, v: Any, sig: int = 3) -> str:
    """A stored metric value in its shown unit (see :data:`UNITS`), e.g. 0.0123 m -> "1.23"
    (cm), 1.6e-13 m -> "0"."""
    if is_undefined(v) or isinstance(v, bool | str) or not hasattr(v, "__float__"):
        return fmt_number(v)
    _, factor, res = unit_of(metric)
    return fmt_number(float(v) * factor, res, sig)
