"""``avatar-bench sweep``: the paper's user-study grid (Sec. 9.5) as a resumable, parallel sweep.

Every combination size x yaw x method x params x clip is one cell: the remote variant of the
pair's local.xml, adapted in memory, one metrics row. Results in OUT/results.parquet (and
OUT/results.csv with --csv); finished cells live in OUT/cells/ and a rerun skips them.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import time
from collections import Counter
from pathlib import Path

from bench.methods import method_help, parse_method_list
from bench.studies.sweep import (
    SweepError,
    SweepSpec,
    config_params,
    parse_params,
    parse_range,
    resolve_pair,
    run_sweep,
)

HELP = "sweep remote-space variants (room size x object yaw x method x params x clip)"


def add_sweep_axes(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """The grid options shared by ``sweep`` and ``tune``."""
    # let "--size -0.5:0.8:0.1" through as a value: argparse only treats plain negative numbers
    # as values (private hook; "--size=-0.5:0.8:0.1" works on any Python)
    parser._negative_number_matcher = re.compile(r"^-\d*\.?\d+([:,][-+\d.:,]*)?$")
    parser.add_argument("--pair", required=required,
                        help="pair folder (local.xml used as the base) or a shipped pair name")
    parser.add_argument("--motion", nargs="+", default=["default"], metavar="CLIP",
                        help="clips: 'default' (embedded generated clip) or .bvh/.amc files")
    parser.add_argument("--size", default="0", help="room size differences START:STOP:STEP "
                        "(STOP included) or a,b,c; fractions, e.g. -0.5:0.8:0.1")
    parser.add_argument("--yaw", default="0", help="object orientation differences in degrees, "
                        "e.g. -90:90:15")
    parser.add_argument("--object", default=None,
                        help="object the yaw applies to (default: every object)")
    parser.add_argument("--method", default="tps", metavar="M1,M2",
                        help=f"comma list of methods: each {method_help()}")
    parser.add_argument("--cp-count", default=None, metavar="N,...",
                        help="keep N of --object's control points on both sides (paper Fig. 14; "
                        "farthest-point subset), e.g. 4,6,8,10,12,14")
    parser.add_argument("--seat-raise", type=float, default=0.0, metavar="M",
                        help="raise --object's seat by M metres, stretching only below it (a "
                        "non-affine change; with an affine one the cp count cannot matter)")
    parser.add_argument("--workers", type=int, default=None,
                        help=f"processes (default: all {os.cpu_count()} cores; 1 = in process)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="local process pool (default) or Ray tasks (optional extra)")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="--backend ray: an existing cluster (default: RAY_ADDRESS, else a "
                        "private local instance with --workers CPUs)")
    parser.add_argument("--config", default=None, metavar="F.toml",
                        help="AdapterConfig TOML for every cell (adapt --config's format, e.g. "
                        "tune's best.toml); --param values override its keys")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_sweep_axes(parser)
    parser.add_argument("--param", action="append", metavar="NAME=V1,V2",
                        help="AdapterConfig parameter values, e.g. beta=0.05,0.1,0.2,0.4 "
                        "(repeatable; the grid is their product)")
    parser.add_argument("--csv", action="store_true", help="also write OUT/results.csv")
    parser.add_argument("--out", required=True, help="output folder (a rerun resumes)")


def spec_from_args(args: argparse.Namespace, params=None) -> SweepSpec:
    """The SweepSpec the command-line options describe."""
    clips = tuple(m if m == "default" else str(Path(m).resolve()) for m in args.motion)
    methods = parse_method_list(args.method)
    cp_counts: tuple[int | None, ...] = (None,)
    if getattr(args, "seat_raise", 0.0) and not args.object:
        raise SweepError("--seat-raise needs --object NAME")
    if getattr(args, "cp_count", None):
        if not args.object:
            raise SweepError("--cp-count needs --object NAME (the object whose points are kept)")
        vals = parse_range(args.cp_count)
        if any(v != int(v) for v in vals):
            raise SweepError(f"--cp-count {args.cp_count}: expected whole numbers")
        cp_counts = tuple(int(v) for v in vals)
    params = params if params is not None else parse_params(args.param)
    if getattr(args, "config", None):
        given = {k for k, _ in params}
        params = tuple((k, (v,)) for k, v in config_params(args.config) if k not in given
                       ) + tuple(params)
    return SweepSpec(pair=resolve_pair(args.pair), clips=clips, sizes=parse_range(args.size),
                     yaws=parse_range(args.yaw), object=args.object, methods=methods,
                     params=params,
                     cp_counts=cp_counts, seat_raise_m=float(getattr(args, "seat_raise", 0.0)))


def run_spec(spec: SweepSpec, out: str | Path, args: argparse.Namespace,
             csv: bool = False) -> list[dict]:
    """Run a spec into ``out`` with the command's worker options and print a summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps({"spec": spec.__dict__}, indent=2, default=list))
    cells = spec.cells()
    t0 = time.perf_counter()
    rows = run_sweep(cells, out, workers=args.workers, backend=args.backend,
                     progress=not args.no_progress, csv=csv,
                     ray_address=getattr(args, "ray_address", None))
    dt = time.perf_counter() - t0
    ids = {c.cell_id for c in cells}
    mine = [r for r in rows if r["cell_id"] in ids]
    counts = Counter(r["status"] for r in mine)
    ran = sum(r.get("cell_seconds", 0.0) for r in mine)
    print(f"{len(mine)} cells: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
          + f"; wall {dt:.1f} s ({60 * len(cells) / max(dt, 1e-9):.1f} cells/min incl. resumed),"
          f" cell compute {ran:.1f} s")
    for r in mine:
        if r["status"] != "ok":
            cp = f" cp_count={r['cp_count']:.0f}" if r.get("cp_count") is not None else ""
            print(f"  {r['status']}: size={r['size']:+.2f} yaw={r['yaw_deg']:+.0f}{cp} "
                  f"{r['method']} {r['clip']}: {r['message']}")
    print(f"results: {out / 'results.parquet'}")
    return mine


def run(args: argparse.Namespace) -> int:
    spec = spec_from_args(args)
    rows = run_spec(spec, args.out, args, csv=args.csv)
    return 1 if any(r["status"] == "error" for r in rows) else 0
