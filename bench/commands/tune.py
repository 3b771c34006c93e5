"""``avatar-bench tune --param beta --values 0.05,0.1,0.2,0.4 --objective FILE.toml ...``.

Runs a sweep over the parameter values (or reads one with --results) and picks the value
minimising the objective's weighted metric sum (bench.studies.tune); prints the table and the choice.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.commands.sweep import add_sweep_axes, run_spec, spec_from_args
from bench.errors import BenchError
from bench.studies.sweep import parse_params, read_results
from bench.studies.tune import choose, evaluate_values, format_table, load_objective

HELP = "pick an adapter parameter value minimising a weighted metric objective over a sweep"
PARAMS = ("beta", "delta_root", "delta_end_effector")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--param", required=True, choices=PARAMS, help="parameter to tune")
    parser.add_argument("--values", default=None,
                        help="values to try, a,b,c or START:STOP:STEP (needed to run a sweep)")
    parser.add_argument("--objective", required=True, help="objective TOML (bench.studies.tune)")
    parser.add_argument("--results", default=None,
                        help="read this results.parquet instead of running a sweep")
    parser.add_argument("--out", default=None, help="sweep output folder (resumable)")
    add_sweep_axes(parser, required=False)


def run(args: argparse.Namespace) -> int:
    objective = load_objective(args.objective)
    if args.results:
        rows = read_results(args.results)
    else:
        if not (args.pair and args.values and args.out):
            raise BenchError("tune: give --results FILE, or --pair, --values and --out to sweep")
        params = parse_params([f"{args.param}={args.values}"])
        spec = spec_from_args(args, params=params)
        rows = run_spec(spec, Path(args.out), args)
    table = evaluate_values(rows, args.param, objective)
    print(format_table(table, args.param, objective))
    best = choose(table, args.param)
    print(f"choice: {args.param} = {best.value} (J = {best.objective:.5g}, "
          f"aggregate {objective.aggregate} over {best.cells} cells)")
    return 0
