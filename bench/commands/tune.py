"""``avatar-bench tune``: tune AdapterConfig parameters on a grid of sweep cells.

Two modes:

- ``--search NAME=LO:HI[:log] ... --objective OBJ.toml --trials N --out OUT``: an Optuna study
  (bench.studies.optimize) over several parameters at once; each trial is a sweep of the
  training cells (--pair/--motion/--size/--yaw/--object) with that trial's config, the gates of
  the objective's ``[constraints]`` make a trial infeasible, the study lives in ``--storage``
  (default ``sqlite:///OUT/study.db``) so a rerun resumes and several processes share it. The
  chosen config is then evaluated on the held-out cells (--validate-size/--validate-yaw/
  --validate-motion) next to the base config. Writes OUT/best.toml, trials.csv, summary.json,
  history.png (and pareto.csv/.png for several objectives; bench.reports.tune_report).
  ``--workers K`` / ``--backend ray`` spread each trial's cells like a sweep's (one Ray instance
  for the whole study); to run trials in parallel, start several ``tune`` processes (or
  machines) on one ``--storage``.
- ``--param beta --values 0.05,0.1,0.2,0.4 --objective OBJ.toml``: the 1-D mode, a sweep over the
  values (or a finished one with --results) and the value minimising the objective.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from adapter.config import AdapterConfig
from bench.commands.sweep import add_sweep_axes, run_spec, spec_from_args
from bench.errors import BenchError
from bench.reports.tune_report import StudyOutcome, format_report, study_outcome, write_report
from bench.studies.objective import load_study_objective
from bench.studies.optimize import TuneSpec, open_storage, run_study
from bench.studies.search_space import parse_search
from bench.studies.sweep import (
    Cell,
    SweepSpec,
    parse_params,
    parse_range,
    ray_session,
    read_results,
)
from bench.studies.tune import (
    TuneError,
    choose,
    evaluate_values,
    format_table,
    load_objective,
)

HELP = ("tune AdapterConfig parameters: an Optuna study over several (--search) under the gates, "
        "or one parameter's values (--param)")
PARAMS = ("beta", "delta_root", "delta_end_effector")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--search", action="append", metavar="NAME=LO:HI[:log]",
                        help="search this AdapterConfig number in [LO, HI] (uniform, or "
                        "log-uniform with :log); repeatable, e.g. --search beta=0.05:0.6 "
                        "--search delta_root=0.2:1.2")
    parser.add_argument("--objective", required=True,
                        help="objective TOML: [objective] weights or [objectives] metric = "
                        "\"minimize\"|\"maximize\", optional [constraints] rules = GATES.toml "
                        "(bench.studies.objective)")
    parser.add_argument("--trials", type=int, default=None,
                        help="--search: finished trials wanted in the study (a rerun resumes "
                        "to this many)")
    parser.add_argument("--storage", default=None, metavar="URL",
                        help="--search: Optuna RDB storage (default sqlite:///OUT/study.db; "
                        "any SQLAlchemy URL, e.g. postgresql://host/db, for a team or a "
                        "cluster)")
    parser.add_argument("--study", default=None, metavar="NAME",
                        help="--search: study name (default tune-<hash of cells, search and "
                        "objective>: the same command finds its study again)")
    parser.add_argument("--validate-size", default=None,
                        help="--search: held-out room sizes (like --size; default the "
                        "training sizes)")
    parser.add_argument("--validate-yaw", default=None,
                        help="--search: held-out yaws (like --yaw; default the training yaws)")
    parser.add_argument("--validate-motion", nargs="+", default=None, metavar="CLIP",
                        help="--search: held-out clips (default the training clips)")
    parser.add_argument("--seed", type=int, default=None,
                        help="--search: sampler seed (a fresh single-process study is "
                        "reproducible)")
    parser.add_argument("--param", default=None, choices=PARAMS,
                        help="1-D mode: the parameter to tune")
    parser.add_argument("--values", default=None,
                        help="1-D mode: values to try, a,b,c or START:STOP:STEP")
    parser.add_argument("--results", default=None,
                        help="1-D mode: read this results.parquet instead of running a sweep")
    parser.add_argument("--out", default=None,
                        help="output folder (the study's files and cell store; resumable)")
    add_sweep_axes(parser, required=False)


def run(args: argparse.Namespace) -> int:
    if args.search and args.param:
        raise TuneError("tune: give --search (a study) or --param (1-D), not both")
    if args.search:
        return _run_study(args)
    if not args.param:
        raise TuneError("tune: give --search NAME=LO:HI ... (a study) or --param NAME (1-D)")
    return _run_1d(args)


def _run_1d(args: argparse.Namespace) -> int:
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


def _validation_cells(args: argparse.Namespace, train: SweepSpec) -> tuple[list[Cell], int]:
    """Held-out cells (the --validate-* grid, other axes as trained) minus training cells."""
    if not (args.validate_size or args.validate_yaw or args.validate_motion):
        return [], 0
    clips = train.clips if not args.validate_motion else tuple(
        m if m == "default" else str(Path(m).resolve()) for m in args.validate_motion)
    spec = SweepSpec(pair=train.pair, clips=clips,
                     sizes=parse_range(args.validate_size) if args.validate_size else train.sizes,
                     yaws=parse_range(args.validate_yaw) if args.validate_yaw else train.yaws,
                     object=train.object, methods=train.methods, params=train.params,
                     cp_counts=train.cp_counts, seat_raise_m=train.seat_raise_m,
                     read=train.read)
    seen = {c.cell_id for c in train.cells()}
    cells = spec.cells()
    kept = [c for c in cells if c.cell_id not in seen]
    if not kept:
        raise TuneError("--validate-size/--validate-yaw/--validate-motion: every held-out cell "
                        "is a training cell; give values the training grid does not have")
    return kept, len(cells) - len(kept)


def _run_study(args: argparse.Namespace) -> int:
    if not args.pair or not args.out or args.trials is None:
        raise TuneError("tune --search: give --pair, --trials and --out")
    if args.trials < 1:
        raise TuneError(f"--trials {args.trials}: expected a whole number >= 1")
    if args.param or args.values or args.results:
        raise TuneError("tune --search: --param/--values/--results belong to the 1-D mode")
    objective = load_study_objective(args.objective)
    base_cfg = AdapterConfig.from_toml(args.config) if args.config else AdapterConfig()
    search = parse_search(args.search, base_cfg)
    out = Path(args.out).resolve()
    if out.exists() and not out.is_dir():
        raise TuneError(f"--out {out}: exists and is not a folder")
    train = spec_from_args(args, params=())
    val_cells, dropped = _validation_cells(args, train)
    made_out = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    storage = args.storage or f"sqlite:///{out / 'study.db'}"
    try:
        open_storage(storage)  # a bad URL fails here, before any cell runs
    except TuneError:
        if made_out and not any(out.iterdir()):
            out.rmdir()
        raise
    spec = TuneSpec(tuple(train.cells()), search, objective, args.trials, storage, str(out),
                    args.seed, args.study)
    run = {"workers": args.workers, "backend": args.backend, "ray_address": args.ray_address}
    bar = None if args.no_progress else _trial_bar(args.trials)
    try:
        if args.backend == "ray":
            with ray_session(args.workers, args.ray_address):
                outcome = _study(spec, val_cells, run, bar)
        else:
            outcome = _study(spec, val_cells, run, bar)
    finally:
        if bar is not None:
            bar.close()
    outcome = replace(outcome, dropped_overlap=dropped)
    paths = write_report(out, outcome)
    print(format_report(outcome))
    print("wrote " + ", ".join(p.name for p in paths) + f" in {out}")
    return 0 if outcome.best.feasible else 1


def _trial_bar(total: int):
    return tqdm(total=total, unit="trial", desc="tune", dynamic_ncols=True, mininterval=0.5)


def _study(spec: TuneSpec, val_cells: list[Cell], run: dict, bar) -> StudyOutcome:
    def progress(n: int) -> None:
        if bar is not None:
            bar.n = min(n, bar.total)
            bar.refresh()

    records = run_study(spec, on_trial=progress, **run)
    return study_outcome(spec, records, val_cells, **run)
