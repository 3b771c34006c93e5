"""CI gates: rules on a sweep table or a metrics.json, absolute or relative to the user.

Rules file (TOML)::

    [rules]
    penetration_furniture_max_m = { max_over_user = 0.01 }   # avatar - user <= 1 cm
    jerk_mean = { max_ratio_to_user = 1.3 }                   # avatar <= 1.3 x user
    contact_recall = { min = 0.9 }                            # absolute
    adapter_ms_median = { max = 5.0, require = true }

Bounds: ``min`` / ``max`` (absolute, inclusive), ``max_over_user`` (the avatar's value minus the
user's, ``user_<metric>``, at most this) and ``max_ratio_to_user`` (avatar <= r x user). A rule
may combine them. A metric name is a numeric results column (avatar metrics as in metrics.json's
``avatar`` block, the user's with ``user_``); an unknown or non-numeric name is an error, never a
pass. Undefined is not perfect and not a failure either: a null (or NaN) value, e.g. contact
recall of a clip without contacts, is skipped unless the rule says ``require = true``, and so is
a relative bound whose user value is null. Only cells with status ok are checked (``score`` of
bench.studies.score is added to every row); a cell with status error violates the implicit rule
``status`` (invalid variants are reported by the sweep and skipped).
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
from metrics.defined import is_undefined

BOUND_KEYS = ("min", "max", "max_over_user", "max_ratio_to_user")
RULE_KEYS = (*BOUND_KEYS, "require", "allow_nan")  # allow_nan: older files (nulls skip anyway)


class GateError(BenchError):
    """A rules file or results file is unusable (unknown metric, bad rule, unreadable file)."""


@dataclass(frozen=True)
class Rule:
    """Bounds on one metric (inclusive); ``require``: a null value violates the rule."""

    metric: str
    min: float | None = None
    max: float | None = None
    max_over_user: float | None = None
    max_ratio_to_user: float | None = None
    require: bool = False

    @property
    def user_metric(self) -> str:
        return f"user_{self.metric}"

    @property
    def relative(self) -> bool:
        return self.max_over_user is not None or self.max_ratio_to_user is not None

    def verdict(self, row: dict[str, Any]) -> bool | None:
        """True (pass), False (violated) or None (skipped: the value is undefined)."""
        v = row.get(self.metric)
        if is_undefined(v):
            return False if self.require else None
        v = float(v)
        if (self.min is not None and v < self.min) or (self.max is not None and v > self.max):
            return False
        if self.relative:
            u = row.get(self.user_metric)
            if is_undefined(u):
                return False if self.require else None
            u = float(u)
            if self.max_over_user is not None and v - u > self.max_over_user + 1e-12:
                return False
            if self.max_ratio_to_user is not None and v > self.max_ratio_to_user * u + 1e-12:
                return False
        return True

    def ok(self, v: Any, user: Any = None) -> bool:
        """Whether value ``v`` (and the user's value ``user``) pass; a skipped value passes."""
        return self.verdict({self.metric: v, self.user_metric: user}) is not False

    def text(self) -> str:
        parts = ([f">= {self.min:g}"] if self.min is not None else []) + \
                ([f"<= {self.max:g}"] if self.max is not None else []) + \
                ([f"<= user + {self.max_over_user:g}"] if self.max_over_user is not None else []) + \
                ([f"<= {self.max_ratio_to_user:g} x user"]
                 if self.max_ratio_to_user is not None else [])
        return f"{self.metric} {' and '.join(parts)}" + (" (required)" if self.require else "")


@dataclass(frozen=True)
class Violation:
    """A rule and the cells (label, value) that break it."""

    rule: Rule
    cells: tuple[tuple[str, Any], ...]


def load_rules(path: str | Path) -> list[Rule]:
    """Rules of a TOML file: each an inline table of finite numeric bounds (at least one),
    ``min <= max``, ``max_ratio_to_user > 0``, ``require`` a boolean; else one-line GateError."""
    p, _, table = read_table(path, "rules", GateError, "rules")
    rules = []
    for name, spec in table.items():
        where = f"{p}: rule {name!r}"
        if not isinstance(spec, dict):
            raise GateError(f"{where} must be an inline table like {{ max = 0.02 }}")
        bad = sorted(set(spec) - set(RULE_KEYS))
        if bad:
            raise GateError(f"{where} has unknown key(s) {', '.join(bad)} "
                            f"(allowed: {', '.join(RULE_KEYS)})")
        vals: dict[str, float] = {}
        for k in BOUND_KEYS:
            if k not in spec:
                continue
            v = spec[k]
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise GateError(f"{where}: {k} must be a number, got {v!r}")
            if not math.isfinite(v):
                raise GateError(f"{where}: {k} must be finite, got {v!r}")
            vals[k] = float(v)
        for k in ("require", "allow_nan"):
            if k in spec and not isinstance(spec[k], bool):
                raise GateError(f"{where}: {k} must be true or false, got {spec[k]!r}")
        if not vals:
            raise GateError(f"{where} needs a bound: {', '.join(BOUND_KEYS)}")
        if "min" in vals and "max" in vals and vals["min"] > vals["max"]:
            raise GateError(f"{where}: min {vals['min']:g} > max {vals['max']:g}, no value passes")
        if vals.get("max_ratio_to_user", 1.0) <= 0:
            raise GateError(f"{where}: max_ratio_to_user must be > 0")
        if name.startswith("user_") and ("max_over_user" in vals or "max_ratio_to_user" in vals):
            raise GateError(f"{where}: a user metric cannot be bounded relative to the user")
        rules.append(Rule(name, vals.get("min"), vals.get("max"), vals.get("max_over_user"),
                          vals.get("max_ratio_to_user"), bool(spec.get("require", False))))
    return rules


def load_rows(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results.parquet/.csv, or the one row of a metrics.json (avatar + ``user_``)."""
    p = Path(path)
    if p.suffix == ".json":
        try:
            m = json.loads(p.read_text())
        except OSError as e:
            raise GateError(f"{p}: cannot read ({e.strerror})") from e
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise GateError(f"{p}: not a readable metrics.json ({e})") from e
        if not isinstance(m, dict) or not isinstance(m.get("avatar"), dict):
            kind = type(m).__name__ if not isinstance(m, dict) else "an object"
            raise GateError(f"{p}: not a metrics.json (expected an object with an 'avatar' "
                            f"block, got {kind})")

        row = flatten_metrics(m)
        row.update(status="ok", cell_id=p.name, method=m.get("method", ""))

        return add_scores([row])

    try:
        rows = read_results(p)
    except SweepError as e:
        raise GateError(str(e)) from e
    except Exception as e:  # noqa: BLE001 - pyarrow's CSV reader raises several types
        raise GateError(f"{p}: not a readable results table ({str(e).splitlines()[0]})") from e
    if rows and not any("status" in r or "cell_id" in r for r in rows[:1]):
        raise GateError(f"{p}: not a results table of a sweep (no status / cell_id column)")
    return add_scores(rows)


def _numeric(v: Any) -> bool:
    return v is None or (isinstance(v, int | float) and not isinstance(v, bool))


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
    numeric = {c for c in columns if all(_numeric(r.get(c)) for r in rows)}
    unknown = [r.metric for r in rules if r.metric not in columns]
    if unknown:
        known = sorted(c for c in numeric if not c.startswith(("version_", "param_")))
        raise GateError(f"{source}: unknown metric(s) {', '.join(unknown)}; known: "
                        f"{', '.join(known)}")
    text = [r.metric for r in rules if r.metric not in numeric]
    if text:
        raise GateError(f"{source}: {', '.join(text)} is not a numeric metric (a rule bounds "
                        "numbers; e.g. clip and method are labels)")
    no_user = [r.user_metric for r in rules if r.relative and r.user_metric not in numeric]
    if no_user:
        raise GateError(f"{source}: relative rule(s) need the user's column(s) "
                        f"{', '.join(no_user)}, which the results do not have")
    out = []
    errored = tuple((cell_label(r), r.get("message", "")) for r in rows
                    if r.get("status") == "error")
    if errored:
        out.append(Violation(Rule("status"), errored))
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    for rule in rules:
        bad = tuple((cell_label(r), _shown(r, rule)) for r in ok if rule.verdict(r) is False)
        if bad:
            out.append(Violation(rule, bad))
    return out


def _shown(row: dict[str, Any], rule: Rule) -> Any:
    """The offending value, with the user's next to it for a relative rule."""
    v = row.get(rule.metric)
    if not rule.relative:
        return v
    u = row.get(rule.user_metric)
    fv = "n/a" if is_undefined(v) else f"{float(v):.4g}"
    fu = "n/a" if is_undefined(u) else f"{float(u):.4g}"
    return f"{fv} (user {fu})"


def skipped(rows: list[dict[str, Any]], rules: list[Rule]) -> dict[str, int]:
    """Per rule metric: how many ok cells were skipped because a value was undefined."""
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    out = {rule.metric: sum(1 for r in ok if rule.verdict(r) is None) for rule in rules}
    return {k: v for k, v in out.items() if v}
