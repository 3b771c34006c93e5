"""``avatar-bench corpus``: every clip of a folder through adapt (tps and the two baselines).

Writes OUT/corpus.csv, OUT/corpus.json and OUT/corpus.md (one row per clip x method; the markdown
is the compact per-clip table of docs/CORPUS.md). Finished clips live in OUT/clips/; a rerun with
the same settings skips them.
"""

from __future__ import annotations

import argparse
import time

from bench import flags
from bench.clips.load import ReadOptions, add_read_arguments
from bench.io import check_input_dir
from bench.methods import DEFAULT_METHODS, add_method_arguments, methods_from_args
from bench.studies.compare import format_method_summary, method_summary
from bench.studies.corpus import STATUS_OK, run_corpus

HELP = "run every clip of a folder through adapt (default: tps, affine, naive) into one table"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="folder of clips: *.bvh, *.amc with their "
                   "subject's ASF beside them (16_11.amc + 16.asf); other files are skipped")
    p.add_argument("--pair", required=True, help="pair folder or shipped pair name (office, "
                   "lounge, corridor) for the clips that do not get a fitted pair")
    add_method_arguments(p, DEFAULT_METHODS)
    p.add_argument("--fit", default="auto", choices=["auto", "always", "never"],
                   help="fitted scene under the clip's contacts: auto = for clips with a seat or "
                   "raised-foot contact (default), always, never")
    flags.add_workers(p)
    add_read_arguments(p)  # every clip of --data read the same way; part of the resume key
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, help="output folder (a rerun resumes; a non-empty "
                   "folder that is not an earlier corpus is refused; locked while running)")
    flags.add_force(p, "corpus.csv/json/md, clips/ and pairs/")


def run(args: argparse.Namespace) -> int:

    check_input_dir(args.data, "folder of clips")
    methods = methods_from_args(args)
    read = ReadOptions.from_args(args)
    t0 = time.perf_counter()
    rows = run_corpus(args.data, args.pair, args.out, methods=methods, fit=args.fit,
                      workers=args.workers, progress=not args.no_progress, force=args.force,
                      read=read)
    dt = time.perf_counter() - t0
    clips = {r["clip"] for r in rows}
    bad = sorted({r["clip"] for r in rows if r["status"] != STATUS_OK})
    print(f"{len(clips)} clips x {len(methods)} methods = {len(rows)} rows in {dt:.1f} s; "
          f"{len(bad)} clip(s) with errors" + (f": {', '.join(bad)}" if bad else ""))
    print(format_method_summary(method_summary(rows, methods)))
    print(f"wrote {args.out}/corpus.csv, corpus.json, corpus.md")
    return 0
