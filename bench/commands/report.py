"""``avatar-bench report --results FILE --out DIR``: static HTML page (tables + PNG plots)."""

from __future__ import annotations

import argparse

from bench import flags
from bench.io import OutputDir
from bench.reports.report import write_report
from bench.studies.gate import load_rows

HELP = "write an offline HTML report (tables, heatmaps, parameter curves) of a sweep"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--results", required=True, help="results.parquet/.csv or metrics.json")
    parser.add_argument("--out", required=True, help="output folder (index.html + plots/); a "
                        "non-empty folder that is not an earlier report is refused")
    flags.add_force(parser, "index.html and plots/")


def run(args: argparse.Namespace) -> int:

    OutputDir.claim(args.out, "report", args.force)  # refuse before reading the results
    path = write_report(load_rows(args.results), args.out, source=args.results, force=args.force)
    print(f"report: {path}")
    return 0
