"""``avatar-bench gate --results FILE --rules gates.toml``: exit 1 when a rule is violated.

FILE is a sweep's results.parquet (or .csv) or a metrics.json (its avatar block). Each violated
rule is printed with the cells that violate it and their values (a relative rule also shows the
user's); an undefined (null) value is skipped and counted unless the rule says ``require = true``.
An unknown or non-numeric metric, a bad rule or an unreadable results file is one line on
stderr and exit 2, never a pass.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.studies.gate import check, load_rows, load_rules, skipped

HELP = "check a results table or metrics.json against gate rules (exit 1 on a violation)"
DEFAULT_RULES = Path(__file__).resolve().parents[1] / "gates.toml"
MAX_LISTED = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--results", required=True,
                        help="results.parquet / results.csv of a sweep, or a metrics.json")
    parser.add_argument("--rules", default=str(DEFAULT_RULES),
                        help=f"rules TOML (default: the project's {DEFAULT_RULES.name})")


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def run(args: argparse.Namespace) -> int:
    rules = load_rules(args.rules)
    rows = load_rows(args.results)
    violations = check(rows, rules, source=args.results)
    n_ok = sum(1 for r in rows if r.get("status", "ok") == "ok")
    invalid = sum(1 for r in rows if r.get("status") == "invalid_variant")
    for metric, n in skipped(rows, rules).items():
        print(f"skipped: {metric} undefined (n/a) in {n} cell{'s' if n != 1 else ''}")
    if not violations:
        print(f"gate: all {len(rules)} rules pass on {n_ok} cells"
              + (f" ({invalid} invalid variants skipped)" if invalid else ""))
        return 0
    for v in violations:
        what = "cells errored" if v.rule.metric == "status" else f"violated: {v.rule.text()}"
        print(f"FAIL {what} ({len(v.cells)} cell{'s' if len(v.cells) != 1 else ''})")
        for label, value in v.cells[:MAX_LISTED]:
            print(f"  {label}: {_fmt(value)}")
        if len(v.cells) > MAX_LISTED:
            print(f"  ... and {len(v.cells) - MAX_LISTED} more")
    print(f"gate: {len(violations)} of {len(rules)} rules violated on {n_ok} cells")
    return 1
