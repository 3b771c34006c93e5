"""``avatar-bench perf``: where the time goes, measured.

Benchmarks, not timed tests: per-frame adapter latency (median, p99, per stage, solver iterations)
against the lower bound measured in the same run, on a CMU walk and on the generated office
interaction clip; forward kinematics (one frame and a whole clip); the environment mappings;
MuJoCo probe throughput and the cost of the metrics per frame; total ``adapt`` time of the
~20 s default clip; a new adapter's first step; RSS growth over a long stream.
``--json FILE`` writes every figure (keys ``adapter_ms_median``, ``adapter_ms_p99``,
``lower_bound_ms_median``, ``adapter_over_lower_bound``, ``adapter_cpu_ms_median``,
``adapter_cpu_ms_p99`` refer to the office interaction clip; ``first_step_ms``,
``stream_rss_growth_mb`` and the stream's latency ``stream_ms_p99_over_median``,
``stream_cpu_ms_p99_over_median`` over ``--stream-frames`` frames, ``objects_500_ratio`` for
``--objects 500``, ``sweep_cells_per_min`` for issue 17's 16-cell sweep with
``--sweep-workers`` processes). CPU times are the process CPU time of each step: on a shared
machine the wall time also counts other processes' time slices.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from adapter.kinematics import fk_into, quats_to_mats
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import fk
from bench import flags
from bench.clips.load import ReadOptions, add_read_arguments
from bench.errors import BenchError
from bench.evaluation.evaluate import evaluate
from bench.io import data_dir, output_file, write_output
from bench.perf.adapter_latency import format_perf, run_perf
from bench.perf.mapping_timing import bench_mapping, per_call_us
from bench.perf.objects_scaling import objects_ratio
from bench.perf.stream_memory import first_step, stream_rss_growth
from bench.perf.sweep_throughput import DEFAULT_GRID, sweep_throughput
from bench.pipeline import adapt_clip, default_clip, load_clip, load_pair_arg, place_clip
from bench.probe.probe import Probe

STREAM_FRAMES_MAX = 100_000_000  # ~1 day of a 120 Hz stream
OBJECTS_MAX = 100_000
MSG_OBJECTS = "--objects {n}: want 0 (skip) or more than the office clip's 2 objects"
HELP = "benchmark the adapter (latency per frame, per stage), FK, mappings, probe and metrics"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--walk", help="walking clip for the locomotion benchmark (default: CMU 07_01 "
                   "from $AVATAR_ADAPT_DATA or ../shared/mocap/cmu, skipped if absent)")
    p.add_argument("--pair", default="office", help="scene pair (default: office)")
    p.add_argument("--json", help="also write the figures to this JSON file (a file "
                   "avatar-bench did not write is not replaced without --force)")
    p.add_argument("--stream-frames", type=flags.integer(0, STREAM_FRAMES_MAX), default=200_000,
                   help="frames streamed through one adapter for stream_rss_growth_mb "
                        "(default: 200000; 0 skips it)")
    p.add_argument("--objects", type=flags.integer(0, OBJECTS_MAX), default=500,
                   help="objects for objects_<N>_ratio: the office clip with its 2 objects and "
                        "with 2 + far clutter boxes (default: 500; 0 skips it, else > 2)")
    p.add_argument("--sweep-workers", type=flags.integer(0, 256), default=2, metavar="N",
                   help="processes for sweep_cells_per_min: the 16-cell sweep --pair office "
                        "--size=-0.3:0.3:0.2 --yaw=-90:90:60 --object chair_1 --method tps "
                        "(default: 2; 0 skips it)")
    add_read_arguments(p)  # how the --walk file is read
    flags.add_force(p, "the --json file")


def _walk_clip(arg: str | None, options: ReadOptions | None = None):

    if arg:
        return load_clip(arg, options=options)

    f = data_dir() / "07_01.bvh"
    return load_clip(f, options=options) if f.exists() else None


def machine() -> str:
    """One line naming the machine the figures come from."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    py = platform.python_version()
    return f"{cpu}, {os.cpu_count()} cores, Python {py}, numpy {np.__version__}"


def bench_fk(motion) -> dict[str, float]:
    """FK three ways: the numpy reference on one frame and on the whole clip (analysis), and the
    adapter's numba hot path (quaternions -> matrices -> positions into preallocated buffers)."""

    sk = motion.skeleton
    one = per_call_us(lambda: fk(sk, motion.root_pos[0], motion.rotations[0]))
    t0 = time.perf_counter()
    fk(sk, motion.root_pos, motion.rotations)
    clip_s = time.perf_counter() - t0
    J = sk.n_joints
    Rl, pos, Rw = np.empty((J, 3, 3)), np.empty((J, 3)), np.empty((J, 3, 3))
    q0 = np.ascontiguousarray(motion.rotations[0])
    parents, offsets = sk.parents.astype(np.int64), np.ascontiguousarray(sk.offsets)

    def hot() -> None:
        quats_to_mats(q0, Rl)
        fk_into(parents, offsets, motion.root_pos[0], Rl, pos, Rw)

    hot_us = per_call_us(hot)
    ref = fk(sk, motion.root_pos[0], motion.rotations[0])[0]
    assert np.allclose(pos, ref, atol=1e-9), "numba FK disagrees with the reference"
    return {"fk_one_frame_us": one, "fk_clip_frames_per_s": len(motion) / clip_s,
            "fk_numba_one_frame_us": hot_us}


def bench_probe(motion, pair) -> dict[str, float]:

    roles = roles_for(motion.skeleton)
    probe = Probe(pair.local, motion.skeleton, roles)
    probe.measure_motion(motion.slice(0, 50))  # warm
    t0 = time.perf_counter()
    probe.measure_motion(motion)
    dt = time.perf_counter() - t0
    return {"probe_frames_per_s": len(motion) / dt}


def bench_metrics(clip, pair) -> dict[str, float]:
    """Cost of evaluate() (both probes + every metric) per frame, and of the whole adapt run."""

    roles = roles_for(clip.motion.skeleton)
    t0 = time.perf_counter()
    res = adapt_clip(pair, clip, roles=roles)
    total = time.perf_counter() - t0
    t0 = time.perf_counter()
    evaluate(clip.motion, res.avatar, pair, roles, labels=clip.labels)
    ev = time.perf_counter() - t0
    return {"evaluate_us_per_frame": ev / len(clip.motion) * 1e6,
            "adapt_total_s": total, "adapt_clip_seconds": clip.motion.duration}


def run(args: argparse.Namespace) -> int:
    if args.json:
        output_file(args.json, "perf", args.force)  # refuse before the minutes of timing
    if args.objects in (1, 2):
        raise BenchError(MSG_OBJECTS.format(n=args.objects))
    read = ReadOptions.from_args(args)
    walk = _walk_clip(args.walk, read)  # a bad --walk fails now, not after minutes of timing

    out: dict[str, Any] = {"machine": machine()}
    print(f"machine: {out['machine']}")
    office_clip, office = default_clip()
    pair = load_pair_arg(args.pair) if args.pair != "office" else office

    print("\n== a new adapter: construction (numba kernels loaded) and its first step ==")
    fs = first_step(office_clip.motion, office)  # first adapter work of this process
    print(f"  construct {fs['adapter_construct_ms']:.1f} ms, first step "
          f"{fs['first_step_ms']:.2f} ms (CPU {fs['first_step_cpu_ms']:.2f} ms), second step "
          f"{fs['second_step_ms']:.2f} ms")
    out["first_step"] = fs
    out["first_step_ms"] = fs["first_step_ms"]
    out["first_step_cpu_ms"] = fs["first_step_cpu_ms"]

    print("\n== adapter, generated office interaction clip ==")
    inter = run_perf(office_clip.motion, office, verbose=False)
    print(format_perf(inter))
    out["interaction"] = inter
    for k in ("adapter_ms_median", "adapter_ms_p99", "lower_bound_ms_median",
              "adapter_cpu_ms_median", "adapter_cpu_ms_p99"):
        out[k] = inter[k]
    out["adapter_over_lower_bound"] = inter["adapter_ms_median"] / inter["lower_bound_ms_median"]
    print(f"  adapter / lower bound (medians): {out['adapter_over_lower_bound']:.2f}")

    if walk is not None:
        walk = place_clip(walk, pair)
        print(f"\n== adapter, CMU walk {walk.name} in {pair.name} ==")
        w = run_perf(walk.motion, pair, verbose=False)
        print(format_perf(w))
        out["walk"] = w
    else:
        print("\n(no CMU walk clip found: set AVATAR_ADAPT_DATA or pass --walk)")

    print("\n== forward kinematics ==")
    fkres = bench_fk(office_clip.motion)
    print(f"  one frame: numpy {fkres['fk_one_frame_us']:.1f} us, numba hot path "
          f"{fkres['fk_numba_one_frame_us']:.1f} us; whole clip (numpy, vectorised) "
          f"{fkres['fk_clip_frames_per_s']:.0f} frames/s "
          f"({office_clip.motion.skeleton.n_joints} joints)")
    out["fk"] = fkres

    print("\n== environment mappings (TPS) ==")
    mp = bench_mapping()
    print("     N  fit F_P ms  fit F_O ms  F_P 1 pt us  F_O 5 pts us")
    for r in mp.values():
        print(f"  {int(r['n_control']):4d}  {r['fit_floor_ms']:10.3f}  {r['fit_object_ms']:10.3f}"
              f"  {r['floor_1pt_us']:11.1f}  {r['object_5pt_us']:12.1f}")
    out["mapping"] = mp

    print("\n== MuJoCo probe and metrics ==")
    pr = bench_probe(office_clip.motion, office)
    met = bench_metrics(office_clip, office)
    print(f"  probe {pr['probe_frames_per_s']:.0f} frames/s (one scene, one core)")
    print(f"  evaluate (both probes + all metrics) {met['evaluate_us_per_frame']:.0f} us/frame")
    print(f"  adapt total for the {met['adapt_clip_seconds']:.1f} s default clip: "
          f"{met['adapt_total_s']:.2f} s")
    out["probe"] = pr
    out["metrics"] = met
    if args.objects > 2:
        keep = ("table", "chair_1")
        print(f"\n== objects: {', '.join(keep)} alone and with far clutter, {args.objects} in "
              f"all ==")
        ob = objects_ratio(office_clip.motion, office, keep, args.objects)
        n = args.objects
        print(f"  median {ob['objects_2_ms_median']:.3f} ms with 2, {ob[f'objects_{n}_ms_median']:.3f}"
              f" ms with {n} (ratio {ob[f'objects_{n}_ratio']:.2f}); targets stage "
              f"{ob['objects_2_targets_ms_median']:.3f} vs {ob[f'objects_{n}_targets_ms_median']:.3f}"
              f" ms")
        out["objects"] = ob
        out[f"objects_{n}_ratio"] = ob[f"objects_{n}_ratio"]
    if args.stream_frames > 0:
        print(f"\n== memory and latency: {args.stream_frames} frames streamed through one adapter ==")
        st = stream_rss_growth(office_clip.motion, office, args.stream_frames,
                               progress=not getattr(args, "quiet", False))
        print(f"  RSS {st['stream_rss_before_mb']:.0f} -> {st['stream_rss_after_mb']:.0f} MB "
              f"(growth {st['stream_rss_growth_mb']:.1f} MB), "
              f"{st['stream_ms_per_frame']:.3f} ms/frame")
        print(f"  per frame: wall median {st['stream_ms_median']:.3f} ms, p99 "
              f"{st['stream_ms_p99']:.3f} ms (x{st['stream_ms_p99_over_median']:.2f}); CPU median "
              f"{st['stream_cpu_ms_median']:.3f} ms, p99 {st['stream_cpu_ms_p99']:.3f} ms "
              f"(x{st['stream_cpu_ms_p99_over_median']:.2f})")
        out["stream"] = st
        for k in ("stream_rss_growth_mb", "stream_ms_p99_over_median",
                  "stream_cpu_ms_p99_over_median"):
            out[k] = st[k]
    if args.sweep_workers > 0:
        g = DEFAULT_GRID
        print(f"\n== sweep: --size={g['sizes']} --yaw={g['yaws']} --object {g['object']} "
              f"--method {g['method']} ({g['clip']} clip), {args.sweep_workers} workers ==")
        sw = sweep_throughput(args.sweep_workers, progress=True)
        print(f"  {sw['sweep_cells']:.0f} cells in {sw['sweep_wall_s']:.1f} s: "
              f"{sw['sweep_cells_per_min']:.1f} cells/min (one cell "
              f"{sw['sweep_cell_seconds_median']:.2f} s); the 676-cell paper grid would take "
              f"{sw['paper_grid_minutes']:.1f} min")
        out["sweep"] = sw
        out["sweep_cells_per_min"] = sw["sweep_cells_per_min"]
    if args.json:
        write_output(args.json, json.dumps(out, indent=2) + "\n", "perf")
        print(f"\nwrote {args.json}")
    return 0
