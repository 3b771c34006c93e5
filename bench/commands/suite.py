"""``avatar-bench suite [--quick] --methods M1,M2,... --out DIR``: the versioned benchmark.

``avatar-suite-1`` (bench.studies.suite): the generated default clip and the CMU clips of the
data folder, each in its pair or fitted pair, over a size x yaw grid, every method on every
cell; writes DIR/results.parquet, DIR/leaderboard.md and DIR/leaderboard.html. A rerun with the
same DIR resumes (finished cells are kept), locally or on Ray.
"""

from __future__ import annotations

import argparse
import time

from bench import flags
from bench.methods import add_method_arguments, methods_from_args
from bench.studies.suite import FULL, QUICK, QUICK_CLIPS, SUITE_ID, SuiteGrid, run_suite
from bench.studies.sweep import parse_range

HELP = f"run the versioned benchmark {SUITE_ID} for some methods and write its leaderboard"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_method_arguments(p, ("tps",))
    p.add_argument("--quick", action="store_true",
                   help=f"the subset: default clip + {', '.join(QUICK_CLIPS)}, "
                   f"{len(QUICK.sizes)} sizes x {len(QUICK.yaws)} yaws")
    p.add_argument("--size", default=None, metavar="A,B,...",
                   help="replace the suite's room sizes (a custom grid: outputs say 'custom')")
    p.add_argument("--yaw", default=None, metavar="A,B,...",
                   help="replace the suite's object yaws in degrees (a custom grid)")
    p.add_argument("--data", default=None,
                   help="folder of the CMU clips (default: $AVATAR_ADAPT_DATA)")
    flags.add_workers(p)
    flags.add_backend(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, help="output folder (a rerun resumes)")


def run(args: argparse.Namespace) -> int:
    methods = methods_from_args(args)
    grid = None
    if args.size is not None or args.yaw is not None:
        fixed = QUICK if args.quick else FULL
        grid = SuiteGrid(parse_range(args.size) if args.size is not None else fixed.sizes,
                         parse_range(args.yaw) if args.yaw is not None else fixed.yaws)
    t0 = time.perf_counter()
    rows, board = run_suite(methods, args.out, quick=args.quick, data=args.data, grid=grid,
                            workers=args.workers, backend=args.backend,
                            ray_address=args.ray_address, progress=not args.no_progress)
    errors = [r for r in rows if r.get("status") == "error"]
    print(f"{SUITE_ID}{' --quick' if args.quick else ''}: {len(rows)} cells, "
          f"{len(errors)} errors, {time.perf_counter() - t0:.1f} s")
    for e in board:
        print(f"  {e['rank']}. {e['method']}: {100 * e['gate_pass']:.0f} % of cells pass every "
              f"gate, {100 * e['acceptable_frac']:.0f} % acceptable, latency "
              f"{e['latency_ms_median']:.2f} ms median")
    for r in errors:
        print(f"  error: size={r['size']:+.2f} yaw={r['yaw_deg']:+.0f} {r['method']} "
              f"{r['clip']}: {r['message']}")
    print(f"wrote {args.out}/leaderboard.md, leaderboard.html, results.parquet")
    return 1 if errors else 0
