"""``avatar-bench report --results FILE --out DIR [--rules FILE]``: static HTML page (settings,
gate verdicts, tables, PNG plots)."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench import flags
from bench.errors import BenchError
from bench.io import OutputDir
from bench.reports.report import read_settings, write_report
from bench.studies.gate import check, load_rows, load_rules

MSG_NO_ROWS = "{path}: no rows to report (a sweep that ran no cells?)"
HELP = "write an offline HTML report (tables, heatmaps, parameter curves) of a sweep"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--results", required=True, help="results.parquet/.csv or metrics.json")
    parser.add_argument("--out", required=True, help="output folder (index.html + plots/); a "
                        "non-empty folder that is not an earlier report is refused")
    parser.add_argument("--rules", default=None, metavar="FILE",
                        help="gate rules (TOML, as `avatar-bench gate`; e.g. bench/gates.toml): "
                        "each cell marked pass/fail and a summary (default: no verdicts)")
    flags.add_force(parser, "index.html and plots/")


def run(args: argparse.Namespace) -> int:

    OutputDir.claim(args.out, "report", args.force)  # refuse before reading the results
    rows = load_rows(args.results)
    if not rows:  # a header without rows: a page of empty tables would look like a result
        raise BenchError(MSG_NO_ROWS.format(path=args.results))
    rules = load_rules(args.rules) if args.rules else None
    if rules:
        check(rows, rules, args.results)  # unknown or non-numeric metrics: one-line error
    table = Path(args.results)  # a sweep's --out folder: its results.parquet (load_rows)
    table = table / "results.parquet" if table.is_dir() else table
    path = write_report(rows, args.out, source=args.results, force=args.force, rules=rules,
                        rules_name=args.rules or "", settings=read_settings(table))
    print(f"report: {path}")
    return 0
