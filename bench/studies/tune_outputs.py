"""The files of a tuning study: best.toml, trials.csv, summary.json, pareto.csv (atomic writes).

- ``best.toml``: flat AdapterConfig keys (the base config's and the tuned ones), loadable by
  ``adapt --config`` and ``sweep --config``; floats written with ``repr`` so they load back to
  the very values the trial ran (and hence to the same cell ids).
- ``trials.csv``: one row per trial: ``number``, ``state``, ``param_<name>``, ``value`` (one
  objective) or ``value_<metric>`` (several), ``feasible``, ``violations`` (``rule:cells``),
  ``cells`` (ok cells), ``duration_s``, ``cell_ids``.
- ``summary.json``: ``best_params``, ``train_objective``, ``validation_objective`` (a number for
  one objective, {metric: value} for several; null without held-out cells), ``trials``,
  ``feasible_trials``, ``storage``, and the record around them (study, best trial, the base
  config's objectives on the same cells, feasibility on both sides, ``metrics``: each objective
  metric aggregated for tuned and base on train and validation).
- ``pareto.csv``: the Pareto front's trials (several objectives only).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from bench.studies.optimize import Evaluation, TrialRecord


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temp file in the same folder and ``os.replace``."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def toml_value(v: Any) -> str:
    """One TOML value of a config field (number, bool, string, array, inline table)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else
                                                 ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()
                                ) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {v!r}")


def best_toml(params: dict[str, Any], header: list[str]) -> str:
    """best.toml's text: comment lines, then ``name = value`` per parameter."""
    lines = [f"# {h}" for h in header]
    lines += [f"{k} = {toml_value(v)}" for k, v in params.items()]
    return "\n".join(lines) + "\n"


def trials_table(records: list[TrialRecord], names: tuple[str, ...], multi: bool
                 ) -> tuple[list[str], list[list[Any]]]:
    """(columns, rows) of trials.csv."""
    pnames = sorted({k for r in records for k in r.params})
    vcols = [f"value_{n}" for n in names] if multi else ["value"]
    cols = ["number", "state", *[f"param_{p}" for p in pnames], *vcols, "feasible",
            "violations", "cells", "duration_s", "cell_ids"]
    rows = []
    for r in records:
        vals = list(r.values) if r.values is not None else [None] * len(vcols)
        rows.append([r.number, r.state, *[r.params.get(p) for p in pnames], *vals,
                     r.feasible if r.state == "COMPLETE" else None, r.broken(), r.ok_cells,
                     None if r.duration_s is None else round(r.duration_s, 3),
                     " ".join(r.cells)])
    return cols, rows


def csv_text(cols: list[str], rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in rows:
        w.writerow(["" if v is None else v for v in row])
    return buf.getvalue()


def objective_json(ev: Evaluation | None, names: tuple[str, ...], multi: bool) -> Any:
    """A number (one objective), {name: value} (several) or None; infinities as strings."""
    if ev is None:
        return None
    vals = [v if math.isfinite(v) else str(v) for v in ev.values]
    return dict(zip(names, vals, strict=True)) if multi else vals[0]


def _metrics_json(ev: Evaluation | None) -> dict[str, Any] | None:
    if ev is None:
        return None
    return {k: v if math.isfinite(v) else (None if math.isnan(v) else str(v))
            for k, v in ev.metrics.items()}


def summary(records: list[TrialRecord], best: TrialRecord | None, best_params: dict[str, Any],
            train: Evaluation | None, validation: Evaluation | None,
            baseline_train: Evaluation | None, baseline_validation: Evaluation | None,
            names: tuple[str, ...], multi: bool, storage: str, study: str,
            extra: dict[str, Any]) -> dict[str, Any]:
    """summary.json's content (see the module docstring)."""
    return {
        "best_params": best_params,
        "train_objective": objective_json(train, names, multi),
        "validation_objective": objective_json(validation, names, multi),
        "trials": sum(1 for r in records if r.state == "COMPLETE"),
        "feasible_trials": sum(1 for r in records if r.feasible),
        "storage": storage,
        "study": study,
        "objectives": list(names),
        "best_trial": None if best is None else best.number,
        "best_feasible": None if train is None else train.feasible,
        "validation_feasible": None if validation is None else validation.feasible,
        "baseline_train_objective": objective_json(baseline_train, names, multi),
        "baseline_validation_objective": objective_json(baseline_validation, names, multi),
        "metrics": {k: _metrics_json(ev) for k, ev in (
            ("train", train), ("validation", validation), ("baseline_train", baseline_train),
            ("baseline_validation", baseline_validation))},
        "trial_states": {s: sum(1 for r in records if r.state == s)
                         for s in sorted({r.state for r in records})},
        **extra,
    }


def write_outputs(out: str | Path, files: dict[str, str]) -> list[Path]:
    """Each ``name -> text`` written atomically into ``out``."""
    return [write_text_atomic(Path(out) / name, text) for name, text in files.items()]
