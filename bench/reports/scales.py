"""Fixed colour scales of the heatmaps, in physical units, tied to the gate and score thresholds.

A heatmap's colours must mean the same on every sweep: a 0.6 mm skate is green whatever else the
sweep holds. Each metric gets a :class:`Scale`: what is plotted (the avatar's value, its excess
over the user's, or its ratio to the user's, as the score component and the gate rule judge it),
in which unit, and three anchors in that unit: ``lo`` and ``hi`` (the colour bar's ends, values
beyond are clipped) and ``mid`` (yellow): the gate's bound (bench/gates.toml) where a rule bounds
the metric, else the score's midpoint (score 3 of bench/studies/score.py). Green is good, red
bad; ``marks`` are the thresholds drawn on the colour bar (score 5 / gate / score 1).

Score components judge the defect relative to the user's own motion (a capture's own floor
sinking does not count against the adaptation), so those metrics are plotted the same way:
penetration, float and skate as avatar - user, jerk and stride as avatar / user, recall as is
(its gate is absolute).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.studies.gate import Rule, load_rules
from bench.studies.score import ACCEPTABLE, COMPONENTS

GATES_TOML = Path(__file__).resolve().parents[1] / "gates.toml"  # the project's CI gate


@dataclass(frozen=True)
class Scale:
    """How one metric is coloured (see the module docstring). ``kind``: "value", "excess"
    (avatar - user), "ratio" (avatar / user); ``factor`` from the stored unit to ``unit``;
    ``two_sided``: good at ``mid``, bad both ways (stride ratio); ``marks`` (value, text)."""

    metric: str
    title: str
    unit: str
    factor: float
    kind: str
    lo: float
    mid: float
    hi: float
    higher_better: bool = False
    two_sided: bool = False
    marks: tuple[tuple[float, str], ...] = ()

    @property
    def label(self) -> str:
        what = {"value": self.title, "excess": f"{self.title}, avatar - user",
                "ratio": f"{self.title}, avatar / user"}[self.kind]
        return f"{what} ({self.unit})" if self.unit else what

    def value(self, row: dict[str, Any]) -> float:
        """The plotted number of a row in ``unit`` (NaN when undefined)."""
        a = _num(row.get(self.metric))
        if self.kind == "value":
            return a * self.factor
        u = _num(row.get(f"user_{self.metric}"))
        if self.kind == "excess":
            return (a - (0.0 if math.isnan(u) else u)) * self.factor
        return a / u if u > 1e-12 else float("nan")


def _num(v: Any) -> float:
    if v is None or isinstance(v, bool | str):
        return float("nan")
    return float(v)


def default_rules() -> list[Rule]:
    """The rules of bench/gates.toml (none if the file is absent)."""
    return load_rules(GATES_TOML) if GATES_TOML.is_file() else []


def _component(metric: str):
    return next((c for c in COMPONENTS if c.metric == metric), None)


def _rule(metric: str, rules: list[Rule]) -> Rule | None:
    return next((r for r in rules if r.metric == metric), None)


# metric -> (title, unit, factor from the stored unit)
_UNITS: dict[str, tuple[str, str, float]] = {
    "penetration_furniture_max_m": ("furniture penetration max", "cm", 100.0),
    "penetration_floor_max_m": ("floor penetration max", "cm", 100.0),
    "float_mean_m": ("float mean", "cm", 100.0),
    "skate_mm": ("foot skate", "mm", 1.0),
    "contact_recall": ("contact recall", "", 1.0),
    "jerk_mean": ("jerk mean", "", 1.0),
    "step_length_mean_m": ("step length mean", "", 1.0),
}


def scale_for(metric: str, rules: list[Rule] | None = None, has_user: bool = True
              ) -> Scale | None:
    """The fixed scale of ``metric`` (None: no physical anchors known; the caller then colours
    by the data range and says so). ``has_user``: the results carry ``user_<metric>``."""
    rules = default_rules() if rules is None else rules
    if metric == "score":
        return Scale("score", "plausibility score (1-5)", "", 1.0, "value", 1.0, ACCEPTABLE, 5.0,
                     higher_better=True, marks=((ACCEPTABLE, "acceptable"),))
    comp, rule = _component(metric), _rule(metric, rules)
    if comp is None or metric not in _UNITS:
        return None
    title, unit, k = _UNITS[metric]
    marks: list[tuple[float, str]] = []
    if comp.kind == "excess":
        kind = "excess" if has_user else "value"
        gate = rule.max_over_user if rule is not None and rule.max_over_user is not None else (
            rule.max if rule is not None else None)
        mid = gate if gate is not None else (comp.good + comp.bad) / 2
        marks = [(comp.good * k, "score 5"), (comp.bad * k, "score 1")]
        if gate is not None:
            marks.append((gate * k, "gate"))
        return Scale(metric, title, unit, k, kind, 0.0, mid * k, comp.bad * k,
                     marks=tuple(sorted(marks)))
    if comp.kind == "deficit":  # recall: the avatar's value (user's recall is 1 on labels)
        gate = rule.min if rule is not None and rule.min is not None else 1.0 - (
            comp.good + comp.bad) / 2
        marks = [(1.0 - comp.good, "score 5"), (1.0 - comp.bad, "score 1"), (gate, "gate")]
        return Scale(metric, title, unit, 1.0, "value", 1.0 - comp.bad, gate, 1.0,
                     higher_better=True, marks=tuple(sorted(marks)))
    if not has_user:
        return None
    if comp.kind == "ratio":  # jerk: avatar / user
        gate = rule.max_ratio_to_user if rule is not None and rule.max_ratio_to_user else None
        mid = gate if gate is not None else (comp.good + comp.bad) / 2
        marks = [(comp.good, "score 5"), (comp.bad, "score 1")] + (
            [(gate, "gate")] if gate is not None else [])
        return Scale(metric, title, "", 1.0, "ratio", 1.0, mid, comp.bad,
                     marks=tuple(sorted(marks)))
    # logratio (stride): good within x exp(good) either way, bad beyond x exp(bad)
    g, b = math.exp(comp.good), math.exp(comp.bad)
    return Scale(metric, title, "", 1.0, "ratio", 1.0 / b, 1.0, b, two_sided=True,
                 marks=((1 / b, "score 1"), (1 / g, "score 5"), (g, "score 5"), (b, "score 1")))
