"""A stream's start-up and memory: the first step of a new Adapter, RSS over a long stream.

``first_step(motion, pair)`` times the construction of an Adapter (which loads or compiles the
numba kernels) and its first ``step``; ``stream_rss_growth(motion, pair, frames)`` streams
``frames`` frames through one Adapter (the clip played forward and back, so the root never
jumps) and reports the growth of the resident set size and the latency over the stream (median,
p99; wall and process CPU time per frame). Both in one process, as a live stream
runs.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from adapter.adapter import Adapter
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion

_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def rss_mb() -> float:
    """Current resident set size of this process (MB), from /proc/self/statm (0 if absent)."""
    try:
        return int(Path("/proc/self/statm").read_text().split()[1]) * _PAGE / 2**20
    except (OSError, IndexError, ValueError):
        return 0.0


def first_step(motion: Motion, pair: Any) -> dict[str, float]:
    """Construction time (ms) of an Adapter and the time (ms) of its first and second step, wall
    and process CPU (``first_step_cpu_ms``: without other processes' time slices)."""
    roles = roles_for(motion.skeleton)
    dt = 1.0 / motion.fps
    f0, f1 = motion.frame(0), motion.frame(1)
    t0 = time.perf_counter()
    ad = Adapter(pair, motion.skeleton, roles)
    t1, c1 = time.perf_counter(), time.process_time()
    ad.step(f0, dt=dt)
    t2, c2 = time.perf_counter(), time.process_time()
    ad.step(f1, dt=dt)
    t3 = time.perf_counter()
    return {"adapter_construct_ms": 1e3 * (t1 - t0), "first_step_ms": 1e3 * (t2 - t1),
            "first_step_cpu_ms": 1e3 * (c2 - c1), "second_step_ms": 1e3 * (t3 - t2)}


def stream_rss_growth(motion: Motion, pair: Any, frames: int = 200_000,
                      progress: bool = True) -> dict[str, float]:
    """RSS (MB) before and after streaming ``frames`` frames through one Adapter, the growth,
    and the per-frame latency over the stream (ms: wall and process CPU, median and p99).

    The clip is played forward and back (ping-pong) so the stream has no root jump; the
    adapter keeps its default history (a ring of ``AdapterConfig.history_size`` frames). The CPU
    time of a step excludes the time the scheduler gave other processes (on a shared machine
    the wall p99 is mostly that); the two (F,) timing buffers are written before the RSS is read,
    so they are not counted as growth.
    """
    roles = roles_for(motion.skeleton)
    ad = Adapter(pair, motion.skeleton, roles)
    dt = 1.0 / motion.fps
    F = len(motion)
    order = list(range(F)) + list(range(F - 2, 0, -1)) if F > 2 else list(range(F))
    stream = [motion.frame(i) for i in order]
    wall, cpu = np.full(frames, np.nan), np.full(frames, np.nan)  # pages touched now
    before = rss_mb()
    t0 = time.perf_counter()
    for i in tqdm(range(frames), desc="streaming", unit="frame", disable=not progress,
                  mininterval=1.0):
        frame = stream[i % len(stream)]
        c0, w0 = time.process_time(), time.perf_counter()
        ad.step(frame, dt=dt)
        w1, c1 = time.perf_counter(), time.process_time()
        wall[i], cpu[i] = w1 - w0, c1 - c0
    total = time.perf_counter() - t0
    after = rss_mb()
    return {"stream_frames": float(frames), "stream_rss_before_mb": before,
            "stream_rss_after_mb": after, "stream_rss_growth_mb": after - before,
            "stream_ms_per_frame": 1e3 * total / max(frames, 1),
            **_stats_ms("stream_ms", wall), **_stats_ms("stream_cpu_ms", cpu)}


def _stats_ms(prefix: str, seconds: np.ndarray) -> dict[str, float]:
    """``<prefix>_median``, ``<prefix>_p99`` (ms) and their ratio ``<prefix>_p99_over_median``."""
    if seconds.size == 0:
        return {}
    med, p99 = 1e3 * float(np.median(seconds)), 1e3 * float(np.percentile(seconds, 99))
    return {f"{prefix}_median": med, f"{prefix}_p99": p99,
            f"{prefix}_p99_over_median": p99 / med if med > 0 else float("nan")}
