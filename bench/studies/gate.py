"""CI gates: rules ``metric = { min = .., max = .. }`` checked on a sweep table or a metrics.json.

Rules file (TOML)::

    [rules]
    penetration_furniture_max_m = { max = 0.02 }
    contact_recall = { min = 0.9 }

A metric name is a results column (avatar metrics as in metrics.json's ``avatar`` block, the
user's with ``user_``). An unknown name is an error, never a pass. Only cells with status ok are
checked against the rules (``score`` of bench.studies.score is added to every row); a cell with status
error violates the implicit rule ``status`` (invalid variants are reported by the sweep and
skipped). NaN violates a rule unless the rule says ``allow_nan = true``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.errors import BenchError
from bench.studies.score import add_scores
from bench.studies.sweep import SweepError, flatten_metrics, read_results
from bench.toml_table import read_table

RULE_KEYS = ("min", "max", "allow_nan")


class GateError(BenchError):
    """A rules file or results file is unusable (unknown metric, bad rule, unreadable file)."""


@dataclass(frozen=True)
class Rule:
    """One bound on one metric; ``min``/``max`` inclusive."""

    metric: str
    min: float | None = None
    max: float | None = None
    allow_nan: bool = False

    def ok(self, v: Any) -> bool:
        """Whether value ``v`` satisfies the rule."""
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return self.allow_nan
        v = float(v)
        return (self.min is None or v >= self.min) and (self.max is None or v <= self.max)

    def text(self) -> str:
        parts = ([f">= {self.min:g}"] if self.min is not None else []) + \
                ([f"<= {self.max:g}"] if self.max is not None else [])
        return f"{self.metric} {' and '.join(parts)}"


@dataclass(frozen=True)
class Violation:
    """A rule and the cells (label, value) that break it."""

    rule: Rule
    cells: tuple[tuple[str, Any], ...]


def load_rules(path: str | Path) -> list[Rule]:
    """Rules of a TOML file; every rule needs ``min`` and/or ``max`` (numbers)."""
    p, _, table = read_table(path, "rules", GateError, "rules")
    rules = []
    for name, spec in table.items():
        if not isinstance(spec, dict):
            raise GateError(f"{p}: rule {name!r} must be an inline table like {{ max = 0.02 }}")
        bad = sorted(set(spec) - set(RULE_KEYS))
        if bad:
            raise GateError(f"{p}: rule {name!r} has unknown key(s) {', '.join(bad)} "
                            f"(allowed: {', '.join(RULE_KEYS)})")
        lo, hi = spec.get("min"), spec.get("max")
        for k, v in (("min", lo), ("max", hi)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
                raise GateError(f"{p}: rule {name!r}: {k} must be a number, got {v!r}")
        if lo is None and hi is None:
            raise GateError(f"{p}: rule {name!r} needs min and/or max")
        rules.append(Rule(name, None if lo is None else float(lo), None if hi is None
                          else float(hi), bool(spec.get("allow_nan", False))))
    return rules


def load_rows(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results.parquet/.csv, or the one row of a metrics.json (avatar + ``user_``)."""
    p = Path(path)
    if p.suffix == ".json":
        try:
            m = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise GateError(f"{p}: not a readable metrics.json ({e})") from e
        if not isinstance(m.get("avatar"), dict):
            raise GateError(f"{p}: metrics.json has no 'avatar' block")

        row = flatten_metrics(m)
        row.update(status="ok", cell_id=p.name, method=m.get("method", ""))

        return add_scores([row])

    try:
        return add_scores(read_results(p))
    except SweepError as e:
        raise GateError(str(e)) from e


def cell_label(row: dict[str, Any]) -> str:
    """Short human label of a row: id and axes."""
    if "size" not in row:
        return str(row.get("cell_id", "?"))
    params = " ".join(f"{k[6:]}={row[k]}" for k in sorted(row) if k.startswith("param_"))
    clip = Path(str(row.get("clip", ""))).name
    return (f"{row.get('cell_id', '?')} (size={float(row['size']):+.2f} "
            f"yaw={float(row['yaw_deg']):+.0f} {row.get('method', '')} {clip}"
            f"{' ' + params if params else ''})")


def check(rows: list[dict[str, Any]], rules: list[Rule], source: str = "results"
          ) -> list[Violation]:
    """Violations of ``rules`` on ``rows``; raises GateError for a metric no row has."""
    if not rows:
        raise GateError(f"{source}: no cells to check")
    columns = set().union(*(r.keys() for r in rows))
    unknown = [r.metric for r in rules if r.metric not in columns]
    if unknown:
        known = sorted(c for c in columns if not c.startswith(("version_", "param_")))
        raise GateError(f"{source}: unknown metric(s) {', '.join(unknown)}; known: "
                        f"{', '.join(known)}")
    out = []
    errored = tuple((cell_label(r), r.get("message", "")) for r in rows
                    if r.get("status") == "error")
    if errored:
        out.append(Violation(Rule("status"), errored))
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    for rule in rules:
        bad = tuple((cell_label(r), r.get(rule.metric)) for r in ok
                    if not rule.ok(r.get(rule.metric)))
        if bad:
            out.append(Violation(rule, bad))
    return out
