"""The report of a finished tuning study: the files in OUT and the side-by-side text.

``write_report`` takes the trials (bench.studies.optimize.run_study), the chosen trial and the
evaluations of the tuned and the base config on the training and the held-out cells, and writes
best.toml, trials.csv, summary.json, history.png and, for several objectives, pareto.csv and
pareto.png (bench.studies.tune_outputs, bench.reports.tune_plots). ``format_report`` is what
``tune`` prints: the study's counts, the infeasible trials by broken rule, and the base config and
the tuned one side by side, train | validation.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from adapter.config import AdapterConfig
from bench.reports import tune_plots
from bench.studies.optimize import (
    Evaluation,
    TrialRecord,
    TuneSpec,
    choose_best,
    evaluate,
    param_importances,
    pareto_front,
    with_params,
)
from bench.studies.sweep import Cell, CellFn, run_cell
from bench.studies.tune import TuneError
from bench.studies.tune_outputs import (
    best_toml,
    csv_text,
    summary,
    trials_table,
    write_outputs,
)


@dataclass(frozen=True)
class StudyOutcome:
    """Everything the report needs about a finished study."""

    spec: TuneSpec
    records: list[TrialRecord]
    best: TrialRecord
    best_params: dict[str, Any]  # searched parameters of the chosen trial
    base_params: dict[str, Any]  # the base config's non-default fields (--config)
    train: Evaluation
    validation: Evaluation | None
    baseline_train: Evaluation
    baseline_validation: Evaluation | None
    importances: dict[str, dict[str, float]]
    validation_cells: int
    dropped_overlap: int  # held-out cells dropped for being training cells


def write_report(out: str | Path, o: StudyOutcome) -> list[Path]:
    """Write the study's files into ``out``; returns their paths."""
    out = Path(out)
    obj = o.spec.objective
    names, dirs, multi = obj.names, obj.directions, obj.multi
    header = [f"avatar-bench tune: trial {o.best.number} of study {o.spec.name()} "
              f"({o.spec.storage})",
              "train " + _values_text(o.train, names)
              + ("; validation " + _values_text(o.validation, names) if o.validation else ""),
              "searched: " + " ".join(p.text() for p in o.spec.search),
              "load with: avatar-bench adapt --config best.toml ... | avatar-bench sweep "
              "--config best.toml ..."]
    cols, rows = trials_table(o.records, names, multi)
    summ = summary(o.records, o.best, o.best_params, o.train, o.validation, o.baseline_train,
                   o.baseline_validation, names, multi, o.spec.storage, o.spec.name(),
                   {"train_cells": len(o.spec.train), "validation_cells": o.validation_cells,
                    "validation_dropped_overlap": o.dropped_overlap,
                    "search": [p.text() for p in o.spec.search],
                    "objective_file": obj.source, "rules": obj.rules_path,
                    "base_params": o.base_params,
                    "infeasible_by_rule": _broken_counts(o.records),
                    "transfer": transfer(o), "verdict": verdict(o),
                    "importances": o.importances})
    files = {"best.toml": best_toml({**o.base_params, **o.best_params}, header),
             "trials.csv": csv_text(cols, rows),
             "summary.json": json.dumps(summ, indent=2, sort_keys=False) + "\n"}
    front: list[TrialRecord] = []
    if multi:
        front = pareto_front(o.records, dirs)
        fcols, frows = trials_table(front, names, multi)
        files["pareto.csv"] = csv_text(fcols, frows)
    paths = write_outputs(out, files)
    title = study_title(o.spec)
    paths.append(tune_plots.history(o.records, names, dirs, o.importances, out / "history.png",
                                    baseline=o.baseline_train.values, best=o.best, title=title))
    if multi:
        paths.append(tune_plots.pareto(o.records, front, names, o.best, out / "pareto.png",
                                       title=title))
    return paths


def study_title(spec: TuneSpec) -> str:
    """What a study's plots show, in words: study, training cells (pairs, clips, methods,
    axes) and the searched parameters."""
    cells = spec.train

    def names(vals) -> str:
        v = sorted({Path(str(x)).name for x in vals if x not in (None, "")})
        return ", ".join(v[:3]) + (f" (+{len(v) - 3})" if len(v) > 3 else "") if v else "-"

    sizes = sorted({c.size for c in cells})
    yaws = sorted({c.yaw_deg for c in cells})
    axes = (f"sizes {', '.join(f'{100 * x:+.0f} %' for x in sizes)}; yaws "
            f"{', '.join(f'{y:+.0f} deg' for y in yaws)}" + (
                f" of {names(c.object for c in cells)}" if any(c.object for c in cells) else ""))
    return (f"study {spec.name()}: {len(cells)} training cell(s), pair {names(c.pair for c in cells)}"
            f", clip {names(c.clip for c in cells)}, method {names(c.method for c in cells)}; "
            f"{axes}; searched {', '.join(p.name for p in spec.search)}")


def _broken_counts(records: list[TrialRecord]) -> dict[str, int]:
    c: Counter[str] = Counter()
    for r in records:
        if r.state == "COMPLETE":
            c.update(k for k, v in r.constraints.items() if v > 0)
    return dict(sorted(c.items()))


def _fmt(v: float) -> str:
    if math.isnan(v):
        return "n/a"
    return f"{v:.5g}" if math.isfinite(v) else str(v)


def _values_text(ev: Evaluation | None, names: tuple[str, ...]) -> str:
    if ev is None:
        return "n/a"
    return ", ".join(f"{n} = {_fmt(v)}" for n, v in zip(names, ev.values, strict=True))


def _params_text(params: dict[str, Any]) -> str:
    return " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in params.items())


def transfer(o: StudyOutcome) -> float | None:
    """How much of the training gain over the base config holds on the held-out cells:
    (base - tuned) on validation / (base - tuned) on train, for one objective; None when there
    are no held-out cells, several objectives, or no training gain."""
    if o.validation is None or o.baseline_validation is None or o.spec.objective.multi:
        return None
    gain_train = o.baseline_train.values[0] - o.train.values[0]
    gain_val = o.baseline_validation.values[0] - o.validation.values[0]
    if not (math.isfinite(gain_train) and math.isfinite(gain_val)) or gain_train <= 0:
        return None
    return gain_val / gain_train


def verdict(o: StudyOutcome) -> str:
    """One line on over-fitting, from ``transfer`` (README: "Tuning several parameters")."""
    t = transfer(o)
    if o.validation is None:
        return "no held-out cells: give --validate-size/--validate-yaw/--validate-motion"
    if t is None:
        return "n/a (several objectives, or no training gain over the base config)"
    if t <= 0:
        return (f"over-fitted: the training gain does not hold on the held-out cells "
                f"(transfer {t:.2f})")
    if t < 0.5:
        return f"partly over-fitted: under half of the training gain holds (transfer {t:.2f})"
    return f"generalises: {min(t, 9.99):.2f} of the training gain holds on the held-out cells"


def format_report(o: StudyOutcome) -> str:
    """What ``tune`` prints at the end (see the module docstring)."""
    names = o.spec.objective.names
    done = [r for r in o.records if r.state == "COMPLETE"]
    feas = [r for r in done if r.feasible]
    states = Counter(r.state for r in o.records)
    lines = [f"study {o.spec.name()} ({o.spec.storage}): {len(done)} trials complete, "
             f"{len(feas)} feasible" + "".join(f", {v} {k.lower()}" for k, v in
                                               sorted(states.items()) if k != "COMPLETE")]
    broken = _broken_counts(o.records)
    if broken:
        lines.append("infeasible trials by broken rule: "
                     + ", ".join(f"{k} {v}" for k, v in broken.items()))
    val_head = (f"validation ({o.validation.ok_cells}/{o.validation.cells} ok cells)"
                if o.validation else "validation (no held-out cells)")
    train_head = f"train ({o.train.ok_cells}/{o.train.cells} ok cells)"
    lines.append(f"{'':>34} {train_head:>26} {val_head:>30}")
    base = {p.name: o.base_params.get(p.name, _default(p.name)) for p in o.spec.search}
    for label, params, tr, va in (("base config", base, o.baseline_train, o.baseline_validation),
                                  (f"tuned (trial {o.best.number})", o.best_params, o.train,
                                   o.validation)):
        lines.append(f"{label}: {_params_text(params)}")
        for i, n in enumerate(names):
            t = _fmt(tr.values[i]) + ("" if tr.feasible else " (infeasible)")
            v = "n/a" if va is None else _fmt(va.values[i]) + ("" if va.feasible else
                                                              " (infeasible)")
            lines.append(f"{'  ' + n:>34} {t:>26} {v:>30}")
        if not o.spec.objective.multi:  # what J is made of
            for m, x in tr.metrics.items():
                v = "n/a" if va is None else _fmt(va.metrics.get(m, math.nan))
                lines.append(f"{'    ' + m[:30]:>34} {_fmt(x):>26} {v:>30}")
    lines.append(f"validation: {verdict(o)}")
    if o.dropped_overlap:
        lines.append(f"note: {o.dropped_overlap} held-out cell(s) were training cells and were "
                     f"left out of the validation")
    if not o.best.feasible:
        lines.append("no trial keeps every gate: best.toml holds the least infeasible trial")
    return "\n".join(lines)


def _default(name: str) -> Any:
    return getattr(AdapterConfig(), name)


def study_outcome(spec: TuneSpec, records: list[TrialRecord], val_cells: list[Cell],
                  cell_fn: CellFn = run_cell, **run: Any) -> StudyOutcome:
    """Choose the tuned trial and evaluate it and the base config on the training cells (read
    back from the store) and the held-out ones (computed now, or read back on a rerun)."""
    obj = spec.objective
    best = choose_best(records, obj.directions)
    if best is None:
        raise TuneError(f"study {spec.name()} in {spec.storage} has no complete trial")
    best_params = {p.name: best.params[p.name] for p in spec.search}
    cache = spec.cache_dir

    def ev(cells: list[Cell]) -> Evaluation:
        return evaluate(cells, obj, cache, cell_fn, **run)[0]

    train, base_train = ev(with_params(spec.train, best_params)), ev(list(spec.train))
    val = base_val = None
    if val_cells:
        val, base_val = ev(with_params(val_cells, best_params)), ev(val_cells)
    base_params = dict(spec.train[0].params) if spec.train else {}
    return StudyOutcome(spec, records, best, best_params, base_params, train, val, base_train,
                        base_val, param_importances(spec), len(val_cells), 0)
