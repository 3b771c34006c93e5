"""``avatar-bench sweep``: the paper's user-study grid (Sec. 9.5) as a resumable, parallel sweep.

Every combination size x yaw x method x params x clip is one cell: the remote variant of the
pair's local.xml, adapted in memory, one metrics row. Results in OUT/results.parquet (and
OUT/results.csv with --csv); finished cells live in OUT/cells/ and a rerun skips them.

An OUT folder holds one grid: a rerun with the same grid resumes, another grid is refused (its
sweep.json records the grid); a non-empty folder that is not a sweep's is refused unless --force.
While a sweep runs, OUT is locked: a second sweep into it refuses and names the first one's PID.
"""

from __future__ import annotations

import argparse
import re
import time
from collections import Counter
from pathlib import Path

from adapter.config import AdapterConfig
from bench import flags
from bench.clips.load import ReadOptions, add_read_arguments
from bench.io import OutputDir, check_input, record_files
from bench.locks import folder_lock
from bench.methods import method_help, parse_method_list
from bench.pipeline import load_clip
from bench.studies.sweep import (
    DEFAULT_MAX_CELLS,
    MSG_TOO_MANY_CELLS,
    SweepError,
    SweepSpec,
    config_params,
    pair_objects,
    parse_params,
    parse_range,
    resolve_pair,
    run_sweep,
    versions,
)
from bench.studies.sweep_folder import check_spec, clip_digest, write_spec

HELP = "sweep remote-space variants (room size x object yaw x method x params x clip)"
EPILOG_OUT = ("OUT keeps one grid: the same grid resumes, another grid is refused (use a new "
              "--out); OUT is locked while a sweep runs")
MSG_UNKNOWN_OBJECT = "--object {name!r}: no such object in {pair} (objects: {names})"
MSG_SIZE = ("--size {value:g}: a room size difference must be in (-0.95, 10) (a fraction: "
            "-0.2 = 20 % smaller)")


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
    parser.add_argument("--seat-raise", type=flags.number(-1.0, 1.0), default=0.0, metavar="M",
                        help="raise --object's seat by M metres, stretching only below it (a "
                        "non-affine change; with an affine one the cp count cannot matter)")
    flags.add_workers(parser)
    flags.add_backend(parser)
    parser.add_argument("--config", default=None, metavar="F.toml",
                        help="AdapterConfig TOML for every cell (adapt --config's format, e.g. "
                        "tune's best.toml); --param values override its keys")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_read_arguments(parser)  # how --motion files are read: part of the grid and cell ids
    parser.add_argument("--max-cells", type=flags.integer(1, 10_000_000),
                        default=DEFAULT_MAX_CELLS,
                        help=f"refuse a grid of more cells (default: {DEFAULT_MAX_CELLS:,})")
    flags.add_force(parser, "sweep.json, results.* and cells/")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_sweep_axes(parser)
    parser.add_argument("--param", action="append", metavar="NAME=V1,V2",
                        help="AdapterConfig parameter values, e.g. beta=0.05,0.1,0.2,0.4 "
                        "(repeatable; the grid is their product)")
    parser.add_argument("--csv", action="store_true", help="also write OUT/results.csv")
    parser.add_argument("--out", required=True, help="output folder (a rerun of the same grid "
                        "resumes; another grid is refused: one grid per folder; locked while "
                        "running)")
    parser.epilog = EPILOG_OUT


def spec_from_args(args: argparse.Namespace, params=None) -> SweepSpec:
    """The SweepSpec the command-line options describe, checked: motion files exist, the pair
    loads, ``--object`` is one of its objects, parameter values make valid configs, sizes are
    rooms, and the grid has at most ``--max-cells`` cells."""
    limit = int(getattr(args, "max_cells", DEFAULT_MAX_CELLS))
    clips = tuple(m if m == "default" else str(check_input(m, "motion file").resolve())
                  for m in args.motion)
    methods = parse_method_list(args.method)
    cp_counts: tuple[int | None, ...] = (None,)
    if getattr(args, "seat_raise", 0.0) and not args.object:
        raise SweepError("--seat-raise needs --object NAME")
    if getattr(args, "cp_count", None):
        if not args.object:
            raise SweepError("--cp-count needs --object NAME (the object whose points are kept)")
        vals = parse_range(args.cp_count, limit)
        if any(v != int(v) or v < 1 for v in vals):
            raise SweepError(f"--cp-count {args.cp_count}: expected whole numbers >= 1")
        cp_counts = tuple(int(v) for v in vals)
    pair = resolve_pair(args.pair)
    names = pair_objects(pair)
    if args.object is not None and args.object not in names:
        raise SweepError(MSG_UNKNOWN_OBJECT.format(name=args.object, pair=pair,
                                                   names=", ".join(names) or "none"))
    sizes = parse_range(args.size, limit)
    for v in sizes:
        if not -0.95 < v < 10:
            raise SweepError(MSG_SIZE.format(value=v))
    params = params if params is not None else parse_params(args.param)
    for name, values in params:
        for v in values:
            AdapterConfig().replace(**{name: v})  # ConfigError (one line) before any cell runs
    if getattr(args, "config", None):
        given = {k for k, _ in params}
        params = tuple((k, (v,)) for k, v in config_params(args.config) if k not in given
                       ) + tuple(params)
    options = ReadOptions.from_args(args)
    read = options.key()  # another unit is another grid
    for c in clips:  # a clip that does not load is one line now, not an error in every cell
        if c != "default":
            load_clip(c, options=options)
    spec = SweepSpec(pair=pair, clips=clips, sizes=sizes, yaws=parse_range(args.yaw, limit),
                     object=args.object, methods=methods, params=params, cp_counts=cp_counts,
                     seat_raise_m=float(getattr(args, "seat_raise", 0.0)),
                     clip_hashes=tuple(clip_digest(c) for c in clips), read=read)
    if spec.n_cells() > limit:
        raise SweepError(MSG_TOO_MANY_CELLS.format(n=f"{spec.n_cells():,}", limit=limit))
    return spec


def run_spec(spec: SweepSpec, out: str | Path, args: argparse.Namespace,
             csv: bool = False) -> list[dict]:
    """Run a spec into ``out`` with the command's worker options and print a summary.

    ``out`` is claimed for sweeps (bench.io.OutputDir), locked for the run, and refused when it
    holds another grid (bench.studies.sweep.check_spec)."""

    od = OutputDir.claim(out, "sweep", bool(getattr(args, "force", False)))
    out = od.root
    with folder_lock(out, "sweep"):
        check_spec(out, spec)
        od.path("sweep.json")
        od.subdir("cells")
        for name in ("results.parquet", "results.csv"):
            od.path(name)  # a user's file of that name is refused, not replaced
        write_spec(out, spec, versions()["version_package"])
        return _run_and_print(spec, od, args, csv)


def _run_and_print(spec: SweepSpec, od, args: argparse.Namespace, csv: bool) -> list[dict]:

    out = od.root
    cells = spec.cells()
    t0 = time.perf_counter()
    rows = run_sweep(cells, out, workers=args.workers, backend=args.backend,
                     progress=not args.no_progress, csv=csv,
                     ray_address=getattr(args, "ray_address", None))
    record_files(out, ["sweep.json", "results.parquet", *(["results.csv"] if csv else [])],
                 "sweep")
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
