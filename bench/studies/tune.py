"""Pick an AdapterConfig parameter value from a sweep by a documented objective.

Objective file (TOML)::

    [objective]                      # metric = weight; J(value) = sum of weight * mean(metric)
    penetration_furniture_max_m = 10.0
    skate_mm = 0.1
    contact_recall = -1.0            # negative weight: larger is better

    [options]
    aggregate = "mean"               # or "max": worst cell per value (robust choice)

For each value of the parameter, ``mean``/``max`` is taken over that value's ok cells (all sizes,
yaws, methods and clips of the sweep); a value with an errored cell or no ok cell gets J = inf.
The chosen value minimises J; ties go to the value nearest the paper's default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.errors import BenchError
from bench.toml_table import read_table

PAPER_DEFAULTS = {"beta": 0.2, "delta_root": 0.6, "delta_end_effector": 0.3}  # Secs. 5.1, 9.1


class TuneError(BenchError):
    """An objective file or a sweep is unusable for tuning."""


@dataclass(frozen=True)
class Objective:
    """Weighted metric sum; ``aggregate`` over a value's cells."""

    weights: tuple[tuple[str, float], ...]
    aggregate: str = "mean"


@dataclass(frozen=True)
class TuneRow:
    """J and the aggregated metrics of one parameter value."""

    value: Any
    objective: float
    metrics: dict[str, float]
    cells: int
    errors: int


def load_objective(path: str | Path) -> Objective:
    """Objective of a TOML file (see the module docstring)."""
    p, doc, table = read_table(path, "objective", TuneError, "objective",
                          " of metric = weight")
    for k, v in table.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise TuneError(f"{p}: objective weight of {k!r} must be a finite number, got {v!r}")
    opts = doc.get("options", {})
    if not isinstance(opts, dict):
        raise TuneError(f"{p}: options must be a table ([options] aggregate = 'mean' or 'max')")
    agg = opts.get("aggregate", "mean")
    if agg not in ("mean", "max"):
        raise TuneError(f"{p}: options.aggregate must be 'mean' or 'max', got {agg!r}")
    return Objective(tuple((k, float(v)) for k, v in table.items()), agg)


def aggregate(rows: list[dict[str, Any]], metric: str, how: str = "mean") -> float:
    """``mean`` or ``max`` of ``metric`` over the rows where it is a number (NaN if none)."""
    vals = [float(r[metric]) for r in rows if isinstance(r.get(metric), int | float)
            and not isinstance(r.get(metric), bool) and not math.isnan(float(r[metric]))]
    if not vals:
        return float("nan")
    return max(vals) if how == "max" else sum(vals) / len(vals)


def evaluate_values(rows: list[dict[str, Any]], param: str, objective: Objective
                    ) -> list[TuneRow]:
    """One TuneRow per value of ``param_<param>`` in the rows, sorted by value."""
    col = f"param_{param}"
    if not any(col in r for r in rows):
        raise TuneError(f"results have no column {col} (sweep with --param {param}=...)")
    cols = set().union(*(r.keys() for r in rows))
    unknown = [m for m, _ in objective.weights if m not in cols]
    if unknown:
        raise TuneError(f"objective metric(s) not in the results: {', '.join(unknown)}")
    out = []
    for v in sorted({r[col] for r in rows if col in r}):
        mine = [r for r in rows if r.get(col) == v]
        ok = [r for r in mine if r.get("status", "ok") == "ok"]
        errors = sum(1 for r in mine if r.get("status") == "error")
        agg = {m: aggregate(ok, m, objective.aggregate) for m, _ in objective.weights}
        j = sum(w * agg[m] for m, w in objective.weights)
        if errors or not ok or math.isnan(j):
            j = math.inf
        out.append(TuneRow(v, j, agg, len(ok), errors))
    return out


def choose(table: list[TuneRow], param: str) -> TuneRow:
    """The row minimising J (ties: nearest the paper's default of ``param``)."""
    finite = [t for t in table if math.isfinite(t.objective)]
    if not finite:
        raise TuneError(f"no value of {param} has a finite objective (all cells failed?)")
    best = min(t.objective for t in finite)
    tied = [t for t in finite if t.objective <= best + 1e-12 * max(1.0, abs(best))]
    ref = PAPER_DEFAULTS.get(param)
    if ref is not None and len(tied) > 1:
        return min(tied, key=lambda t: abs(float(t.value) - ref))
    return tied[0]


def format_table(table: list[TuneRow], param: str, objective: Objective) -> str:
    """The tuning table as text."""
    names = [m for m, _ in objective.weights]
    head = f"{param:>12} {'J':>12} " + " ".join(f"{m[:22]:>22}" for m in names) + "  cells"
    lines = [head]
    for t in table:
        lines.append(f"{t.value!s:>12} {t.objective:>12.5g} "
                     + " ".join(f"{t.metrics[m]:>22.5g}" for m in names)
                     + f"  {t.cells}" + (f" ({t.errors} errors)" if t.errors else ""))
    return "\n".join(lines)
