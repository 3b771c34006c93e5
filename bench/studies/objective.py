"""What a multi-parameter tuning study optimises: one weighted objective or several, and the gates.

Objective file (TOML), one of two forms::

    [objective]                      # one objective: J = sum of weight * aggregate(metric)
    penetration_furniture_max_m = 10.0
    heading_error_mean_deg = 0.01
    contact_recall = -1.0            # negative weight: larger is better

    [objectives]                     # or several: a Pareto front (metric = direction)
    penetration_furniture_max_m = "minimize"
    heading_error_mean_deg = "minimize"
    contact_recall = "maximize"

    [options]
    aggregate = "mean"               # or "max": the worst cell (robust choice)

    [constraints]
    rules = "bench/gates.toml"       # a trial whose cells break a gate is infeasible

``[objective]`` is the 1-D ``tune``'s format (bench.studies.tune) and means the same here. A
metric is aggregated over the trial's ok cells (invalid variants do not depend on the adapter
and are left out); a metric no ok cell has a number for (or a trial without ok cells) gives the
worst value, +inf for a minimised objective, -inf for a maximised one.

Constraints: one per gate rule, named by its metric, plus ``status``; each value is the number of
the trial's cells breaking it (``status``: cells that errored), so 0 is feasible and the sum says
how far a trial is from feasible. They are checked with ``bench.studies.gate.check`` on the rows
with ``score`` added, exactly as ``avatar-bench gate`` checks a sweep. A relative ``rules`` path
is looked up beside the objective file, then in the working directory, then in the project.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.studies.gate import Rule, check, load_rules
from bench.studies.score import add_scores
from bench.studies.tune import Objective, TuneError, aggregate, load_objective
from bench.toml_table import read_table

DIRECTIONS = ("minimize", "maximize")
SECTIONS = ("objective", "objectives", "options", "constraints")
STATUS_CONSTRAINT = "status"
PROJECT_DIR = Path(__file__).resolve().parents[2]  # where "bench/gates.toml" resolves last


@dataclass(frozen=True)
class StudyObjective:
    """The objective(s) of a study and the gate rules its trials must keep.

    ``weights`` is set for one weighted objective (minimised), ``metrics`` (metric, direction)
    for several; ``rules`` are the constraints (empty: every trial feasible).
    """

    source: str
    weights: tuple[tuple[str, float], ...] = ()
    metrics: tuple[tuple[str, str], ...] = ()
    aggregate: str = "mean"
    rules_path: str | None = None
    rules: tuple[Rule, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Objective names: ``("J",)`` for the weighted sum, else the metrics."""
        return ("J",) if self.weights else tuple(m for m, _ in self.metrics)

    @property
    def directions(self) -> tuple[str, ...]:
        return ("minimize",) if self.weights else tuple(d for _, d in self.metrics)

    @property
    def multi(self) -> bool:
        return not self.weights

    def record(self) -> dict[str, Any]:
        """JSON-able identity of the objective (stored with the study, compared on resume)."""
        return {"weights": [list(w) for w in self.weights], "metrics": [list(m) for m in
                self.metrics], "aggregate": self.aggregate,
                "rules": [[r.metric, r.text()] for r in self.rules]}

    def values(self, rows: list[dict[str, Any]]) -> tuple[float, ...]:
        """The objective value(s) of a trial's rows (see the module docstring)."""
        ok = [r for r in rows if r.get("status", "ok") == "ok"]
        if self.weights:
            j = sum(w * aggregate(ok, m, self.aggregate) for m, w in self.weights)
            return (math.inf if math.isnan(j) else j,)
        out = []
        for m, d in self.metrics:
            v = aggregate(ok, m, self.aggregate)
            out.append((math.inf if d == "minimize" else -math.inf) if math.isnan(v) else v)
        return tuple(out)

    def metric_values(self, rows: list[dict[str, Any]]) -> dict[str, float]:
        """Each metric the objective reads, aggregated over the ok rows (NaN if none): what a
        weighted J is made of."""
        ok = [r for r in rows if r.get("status", "ok") == "ok"]
        names = [m for m, _ in self.weights] + [m for m, _ in self.metrics]
        return {m: aggregate(ok, m, self.aggregate) for m in names}

    def constraints(self, rows: list[dict[str, Any]]) -> dict[str, float]:
        """Cells breaking each rule (and errored cells under ``status``); all 0 = feasible."""
        if not self.rules:
            return {}
        errored = sum(1 for r in rows if r.get("status") == "error")
        out = {r.metric: 0.0 for r in self.rules}
        ok = [r for r in rows if r.get("status", "ok") == "ok"]
        if not ok:  # nothing to check a rule on: every rule counts as broken by every cell
            return {**{k: float(len(rows)) for k in out}, STATUS_CONSTRAINT: float(errored)}
        for v in check(add_scores([dict(r) for r in ok]), list(self.rules), self.source):
            out[v.rule.metric] = float(len(v.cells))
        out[STATUS_CONSTRAINT] = float(errored)
        return out

    def check_metrics(self, rows: list[dict[str, Any]]) -> None:
        """TuneError naming the objective metrics no row has (a typo, not a bad trial)."""
        ok = [r for r in rows if r.get("status", "ok") == "ok"]
        if not ok:
            return
        cols = set().union(*(r.keys() for r in ok))
        wanted = [m for m, _ in self.weights] + [m for m, _ in self.metrics]
        unknown = [m for m in wanted if m not in cols]
        if unknown:
            known = sorted(c for c in cols if not c.startswith(("version_", "param_")))
            raise TuneError(f"{self.source}: objective metric(s) {', '.join(unknown)} not in the "
                            f"results; known: {', '.join(known)}")


def load_study_objective(path: str | Path) -> StudyObjective:
    """The StudyObjective of a TOML file (see the module docstring); TuneError naming the file
    and the key for anything else."""
    p = Path(path)
    if not p.is_file():
        raise TuneError(f"--objective {p}: file not found")
    try:
        doc = tomllib.loads(p.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise TuneError(f"{p}: not a readable TOML objective ({e})") from e
    bad = sorted(set(doc) - set(SECTIONS))
    if bad:
        raise TuneError(f"{p}: unknown table(s) {', '.join(bad)} (allowed: {', '.join(SECTIONS)})")
    if ("objective" in doc) == ("objectives" in doc):
        raise TuneError(f"{p}: expected exactly one of [objective] (weights) or [objectives] "
                        f"(metric = \"minimize\" | \"maximize\")")
    options = doc.get("options", {})
    if not isinstance(options, dict) or sorted(set(options) - {"aggregate"}):
        raise TuneError(f"{p}: [options] takes only aggregate = \"mean\" | \"max\"")
    if "objective" in doc:
        one: Objective = load_objective(p)
        weights, metrics, agg = one.weights, (), one.aggregate
    else:
        _, _, table = read_table(p, "objectives", TuneError, "objectives",
                                 ' of metric = "minimize" | "maximize"')
        for k, v in table.items():
            if v not in DIRECTIONS:
                raise TuneError(f"{p}: [objectives] {k} must be \"minimize\" or \"maximize\", "
                                f"got {v!r}")
        weights, metrics = (), tuple((k, str(v)) for k, v in table.items())
        agg = options.get("aggregate", "mean")
        if agg not in ("mean", "max"):
            raise TuneError(f"{p}: options.aggregate must be 'mean' or 'max', got {agg!r}")
    rules_path, rules = _constraints(p, doc.get("constraints"))
    return StudyObjective(str(p.resolve()), weights, metrics, agg, rules_path, rules)


def _constraints(p: Path, table: Any) -> tuple[str | None, tuple[Rule, ...]]:
    if table is None:
        return None, ()
    if not isinstance(table, dict) or set(table) != {"rules"} or not isinstance(table["rules"],
                                                                                 str):
        raise TuneError(f"{p}: [constraints] takes one key, rules = \"PATH/TO/gates.toml\"")
    given = Path(table["rules"])
    tries = [given] if given.is_absolute() else [p.parent / given, Path.cwd() / given,
                                                 PROJECT_DIR / given]
    for t in tries:
        if t.is_file():
            return str(t.resolve()), tuple(load_rules(t))
    raise TuneError(f"{p}: [constraints] rules = {table['rules']!r}: file not found (looked in "
                    f"{', '.join(str(t.parent) for t in tries)})")
