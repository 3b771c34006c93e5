"""Per-frame latency of the online adapter, per stage, against a measured lower bound.

``run_perf(motion, pair)`` adapts the clip frame by frame (after a warm-up that also triggers the
numba compilation/cache load) and returns a dict of timings in milliseconds. The lower bound is
measured in the same run on the same frames: user FK, the F_P and F_O mappings of the key joints
and the signed distances the adapter needs (local body points, remote tips; one call per scene
through the adapter's own ``SceneDistances``, compiled where the geoms are primitives), with no
optimisation: what any implementation of Sections 5-8 has to pay per frame with these mappings
and scenes. ``avatar-bench perf`` prints the table.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from adapter.adapter import STAGES, Adapter
from adapter.config import AdapterConfig
from adapter.kinematics import pose_into
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion


def _lower_bound_ms(ad: Adapter, motion: Motion, frames: np.ndarray) -> np.ndarray:
    """Per-frame time (ms) of FK + mappings + signed distances, no optimisation."""
    km = ad.km
    J = km.n_joints
    Rl, pos, Rw = np.empty((J, 3, 3)), np.empty((J, 3)), np.empty((J, 3, 3))
    names = ad.object_names
    out = np.empty(len(frames))
    for k, i in enumerate(frames):
        t0 = time.perf_counter()
        pose_into(np.ascontiguousarray(motion.rotations[i]), motion.root_pos[i], km.parents,
                  km.offsets, Rl, pos, Rw)
        key = pos[ad.key]
        pts = np.vstack([key, key[:1]])
        ad.mapping.floor.map(pts)
        if names:
            sd = ad.local_scene(pos[ad.body])
            c = int(np.argmin(sd.min(axis=0)))
            ad.mapping.objects[names[c]].map(key)
            ad.remote_scene(pos[ad.tips.owner])
        out[k] = 1e3 * (time.perf_counter() - t0)
    return out


def run_perf(motion: Motion, pair: Any, roles: Any = None, config: AdapterConfig | None = None,
             warmup: int = 20, verbose: bool = True) -> dict[str, Any]:
    """Adapt ``motion`` in ``pair`` and return latency statistics (ms) and solver iterations.

    Keys: adapter_ms_median, adapter_ms_p99, adapter_ms_mean (wall), adapter_cpu_ms_median,
    adapter_cpu_ms_p99 (process CPU time of each step: on a shared machine the wall time also
    counts other processes' time slices), lower_bound_ms_median,
    lower_bound_ms_p99, stage_ms_median {stage: ms}, stage_ms_p99, iterations_median {stage: n},
    iterations_max, frames, joints, objects.
    """

    roles = roles or roles_for(motion.skeleton)
    ad = Adapter(pair, motion.skeleton, roles, config)
    dt = 1.0 / motion.fps
    for i in range(min(warmup, len(motion))):  # compile / load the numba cache, warm buffers
        ad.step(motion.frame(i), dt=dt)
    ad.reset()
    diags, cpu = [], np.empty(len(motion))
    for i, f in enumerate(motion.frames()):
        c0 = time.process_time()
        diags.append(ad.step(f, dt=dt))
        cpu[i] = 1e3 * (time.process_time() - c0)
    total = np.array([d.time_ms_total for d in diags])
    stage = {s: np.array([d.time_ms.get(s, 0.0) for d in diags]) for s in STAGES}
    its = {s: np.array([d.iterations.get(s, 0) for d in diags])
           for s in ("root", "spine", "limbs")}
    lb = _lower_bound_ms(ad, motion, np.arange(len(motion)))
    res: dict[str, Any] = {
        "frames": len(motion),
        "joints": motion.skeleton.n_joints,
        "objects": len(ad.object_names),
        "adapter_ms_median": float(np.median(total)),
        "adapter_ms_p99": float(np.percentile(total, 99)),
        "adapter_ms_mean": float(np.mean(total)),
        "adapter_cpu_ms_median": float(np.median(cpu)),
        "adapter_cpu_ms_p99": float(np.percentile(cpu, 99)),
        "lower_bound_ms_median": float(np.median(lb)),
        "lower_bound_ms_p99": float(np.percentile(lb, 99)),
        "stage_ms_median": {s: float(np.median(v)) for s, v in stage.items()},
        "stage_ms_p99": {s: float(np.percentile(v, 99)) for s, v in stage.items()},
        "iterations_median": {s: float(np.median(v)) for s, v in its.items()},
        "iterations_max": {s: int(v.max()) for s, v in its.items()},
    }
    if verbose:
        print(format_perf(res))
    return res


def format_perf(res: dict[str, Any]) -> str:
    """Human-readable table of a ``run_perf`` result."""
    lines = [f"adapter: {res['frames']} frames, {res['joints']} joints, {res['objects']} objects",
             f"  per frame   median {res['adapter_ms_median']:.3f} ms   "
             f"p99 {res['adapter_ms_p99']:.3f} ms   mean {res['adapter_ms_mean']:.3f} ms",
             f"  CPU time    median {res['adapter_cpu_ms_median']:.3f} ms   "
             f"p99 {res['adapter_cpu_ms_p99']:.3f} ms (other processes' time slices excluded)",
             f"  lower bound median {res['lower_bound_ms_median']:.3f} ms   "
             f"p99 {res['lower_bound_ms_p99']:.3f} ms (FK + mappings + signed distances)",
             "  stage       median ms   p99 ms"]
    for s in STAGES:
        lines.append(f"  {s:<10}  {res['stage_ms_median'][s]:9.3f}  {res['stage_ms_p99'][s]:7.3f}")
    its = ", ".join(f"{s} {res['iterations_median'][s]:.0f} (max {res['iterations_max'][s]})"
                    for s in res["iterations_median"])
    lines.append(f"  LM iterations median: {its}")
    return "\n".join(lines)
