"""``avatar-bench demo``: the embedded default, nothing to download.

A generated user motion in the shipped ``office`` pair (walk in, sit, stand, touch the table, walk
out), adapted with all three mappings side by side (tps, the paper's; affine, Jo et al. 2015;
naive copy), with the key metrics printed as a table and each run's files written.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from tqdm import tqdm

from adapter.motion.roles import roles_for
from bench.evaluation.tables import format_table
from bench.methods import DEFAULT_METHODS, fault_exit_code, method_help, parse_method_list
from bench.pipeline import adapt_clip, default_clip
from bench.reports.run_outputs import write_outputs

HELP = "run the embedded default (generated office clip) with tps, affine and naive mappings"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    p.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                   help="comma-separated methods (default: the paper's adapter with the tps, "
                   "affine and naive mappings)")
    p.add_argument("--method", action="append", metavar="METHOD",
                   help=f"{method_help()}; repeatable, replaces --methods")


def run(args: argparse.Namespace) -> int:
    methods = parse_method_list(args.method or args.methods)
    t0 = time.perf_counter()
    clip, pair = default_clip()
    roles = roles_for(clip.motion.skeleton)
    print(f"user motion: {clip.name}, {len(clip.motion)} frames at {clip.motion.fps:g} fps "
          f"({clip.motion.duration:.1f} s), skeleton with {clip.motion.skeleton.n_joints} joints")
    print(f"scene pair: {pair.name}: objects {', '.join(pair.object_names)}")
    out = Path(args.out)
    results = {}
    for method in tqdm(methods, desc="adapting", unit="method"):
        res = adapt_clip(pair, clip, method=method, roles=roles, physics=True)
        write_outputs(res, clip, pair, roles, out / method)
        results[method] = res.metrics
    print(format_table(results))
    faults = [line for m in results.values() for line in m["method_faults"]]
    for line in faults:
        print(f"avatar-bench demo: {line}", file=sys.stderr)
    (out / "summary.json").write_text(json.dumps(results, indent=2, default=float))
    print(f"wrote {out}/<method>/(avatar.bvh, metrics.json, frames.csv, paths.png) and "
          f"{out}/summary.json in {time.perf_counter() - t0:.1f} s")
    return fault_exit_code(faults)
