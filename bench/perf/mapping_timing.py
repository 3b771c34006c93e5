"""Timing of the environment mappings: fit once, then F_P on 1 point and F_O on 5 points per frame.

Reported by ``avatar-bench perf`` (one line per control-point count). The per-frame
adapter evaluates F_P on the root (and its reference point) and F_O on the 5 key joints, so these
two calls are its mapping cost per frame.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from adapter.mapping.space import TPSMap

SIZES: tuple[int, ...] = (8, 30, 100)


def per_call_us(fn: Callable[[], object], min_time: float = 0.2) -> float:
    """Median over 5 runs of the mean wall time of one call, in microseconds."""
    fn()
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time / 5 or n >= 1 << 20:
            break
        n *= 2
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n)
    return float(np.median(runs) * 1e6)


def bench_mapping(sizes: tuple[int, ...] = SIZES, seed: int = 0) -> dict[str, dict[str, float]]:
    """Per control-point count N: fit times (ms) and per-call times (us) of F_P and F_O.

    Keys per N: ``fit_floor_ms``, ``fit_object_ms``, ``floor_1pt_us`` (``map_point``),
    ``object_5pt_us`` (``map`` on (5, 3)), ``object_jacobian_5pt_us``.
    """
    rng = np.random.default_rng(seed)
    out: dict[str, dict[str, float]] = {}
    for n in sizes:
        Sf = np.column_stack([rng.uniform(0, 5, n), rng.uniform(0, 4, n), np.zeros(n)])
        Tf = Sf * [0.8, 0.8, 0] + rng.normal(0, 0.05, (n, 3)) * [1, 1, 0]
        So = rng.uniform([0, 0, 0], [1.4, 0.8, 0.75], (n, 3))
        To = So + rng.normal(0, 0.05, (n, 3))
        floor, obj = TPSMap(Sf, Tf, dim=2), TPSMap(So, To, dim=3)
        p = np.array([2.0, 1.5, 0.95])
        P5 = rng.uniform([0, 0, 0], [1.4, 0.8, 1.5], (5, 3))
        out[f"n{n}"] = {
            "n_control": float(n),
            "fit_floor_ms": per_call_us(lambda Sf=Sf, Tf=Tf: TPSMap(Sf, Tf, dim=2)) / 1e3,
            "fit_object_ms": per_call_us(lambda So=So, To=To: TPSMap(So, To, dim=3)) / 1e3,
            "floor_1pt_us": per_call_us(lambda f=floor, p=p: f.map_point(p)),
            "object_5pt_us": per_call_us(lambda o=obj, P=P5: o.map(P)),
            "object_jacobian_5pt_us": per_call_us(lambda o=obj, P=P5: o.jacobian(P)),
        }
    return out
