"""Plausibility score per sweep cell, in the spirit of the paper's 5-point Likert rating (Sec. 9.5).

The paper asked viewers to rate naturalness from 1 to 5. We cannot ask viewers, so each cell gets
a score from its metrics RELATIVE TO THE USER'S OWN (the user's motion is natural by definition;
what the adaptation adds is what a viewer would notice). Each component maps a defect to [1, 5]
linearly between a ``good`` value (score 5, hardly visible) and a ``bad`` value (score 1, clearly
wrong), clipped outside:

======================  ================================================  ========  ========
component               defect                                              good      bad
======================  ================================================  ========  ========
furniture penetration   avatar - user penetration_furniture_max_m (m)      0.01      0.10
floor penetration       avatar - user penetration_floor_max_m (m)          0.005     0.05
float                   avatar - user float_mean_m (m)                     0.01      0.10
skating                 avatar - user skate_mm (mm)                        1.0       10.0
contact recall          user - avatar contact_recall                        0.05      0.50
jerk                    avatar / user jerk_mean (ratio)                    1.25      3.0
stride                  abs(ln(avatar / user step_length_mean_m))          ln 1.15   ln 1.8
======================  ================================================  ========  ========

Why these bounds: 1 cm of penetration or float is below what a viewer sees at room scale and
10 cm is a hand through a table top; the skate bounds follow the 5 mm tolerance of PhysDiff (Yuan
et al. 2023) per frame of visible sliding; losing half of the user's contacts breaks the
interaction semantics the paper is about; a stride 15 % off the user's at the same cadence is
within normal gait variability, 80 % longer is the "flying" avatar of Fig. 16. The bounds were set
from these arguments before any sweep was run and are not fitted to the paper's acceptable range.

The combined score is the MINIMUM of the components (one clearly wrong aspect makes a motion look
wrong, however good the rest is); the mean is stored too. Components whose metrics are missing or
NaN are left out (e.g. recall when the user has no contacts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

PAPER_ORIENTATION_DEG = (-90.0, 60.0)  # Sec. 9.5: acceptable object orientation differences
PAPER_SIZE = (-0.40, 0.70)  # Sec. 9.5: acceptable room size differences
ACCEPTABLE = 3.0  # middle of the 5-point scale: "neither natural nor unnatural" or better


@dataclass(frozen=True)
class Component:
    """One score component: defect of a row, and its good/bad bounds."""

    name: str
    kind: str  # "excess" (avatar - user), "deficit" (user - avatar), "ratio", "logratio"
    metric: str
    good: float
    bad: float

    def defect(self, row: dict[str, Any]) -> float | None:
        a, u = _num(row.get(self.metric)), _num(row.get(f"user_{self.metric}"))
        if a is None:
            return None
        if self.kind == "excess":
            return a - (u or 0.0)
        if self.kind == "deficit":
            return None if u is None else u - a
        if u is None or u <= 1e-12 or a <= 0:
            return None
        return a / u if self.kind == "ratio" else abs(math.log(a / u))

    def score(self, row: dict[str, Any]) -> float | None:
        d = self.defect(row)
        if d is None:
            return None
        t = (d - self.good) / (self.bad - self.good)
        return 5.0 - 4.0 * min(max(t, 0.0), 1.0)


COMPONENTS: tuple[Component, ...] = (
    Component("furniture", "excess", "penetration_furniture_max_m", 0.01, 0.10),
    Component("floor", "excess", "penetration_floor_max_m", 0.005, 0.05),
    Component("float", "excess", "float_mean_m", 0.01, 0.10),
    Component("skate", "excess", "skate_mm", 1.0, 10.0),
    Component("recall", "deficit", "contact_recall", 0.05, 0.50),
    Component("jerk", "ratio", "jerk_mean", 1.25, 3.0),
    Component("stride", "logratio", "step_length_mean_m", math.log(1.15), math.log(1.8)),
)


def _num(v: Any) -> float | None:
    if v is None or isinstance(v, bool | str):
        return None
    v = float(v)
    return None if math.isnan(v) else v


def score_row(row: dict[str, Any]) -> dict[str, float]:
    """``score`` (min), ``score_mean`` and ``score_<component>`` of one ok row (NaN if none)."""
    out: dict[str, float] = {}
    vals = []
    for c in COMPONENTS:
        s = c.score(row)
        out[f"score_{c.name}"] = float("nan") if s is None else s
        if s is not None:
            vals.append(s)
    out["score"] = min(vals) if vals else float("nan")
    out["score_mean"] = sum(vals) / len(vals) if vals else float("nan")
    return out


def add_scores(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows with score columns added (ok rows only; others get NaN)."""
    out = []
    for r in rows:
        r = dict(r)
        if r.get("status", "ok") == "ok":
            r.update(score_row(r))
        else:
            r.update({f"score_{c.name}": float("nan") for c in COMPONENTS},
                     score=float("nan"), score_mean=float("nan"))
        out.append(r)
    return out


def _contiguous(values: list[float], ok: list[bool], centre: float) -> tuple[float, float] | None:
    """The run of consecutive acceptable grid values containing the one nearest ``centre``."""
    if not values:
        return None
    order = sorted(range(len(values)), key=lambda i: values[i])
    vs = [values[i] for i in order]
    oks = [ok[i] for i in order]
    i0 = min(range(len(vs)), key=lambda i: abs(vs[i] - centre))
    if not oks[i0]:
        return None
    lo = hi = i0
    while lo > 0 and oks[lo - 1]:
        lo -= 1
    while hi < len(vs) - 1 and oks[hi + 1]:
        hi += 1
    return vs[lo], vs[hi]


def acceptable_region(results: list[dict[str, Any]], threshold: float = ACCEPTABLE
                      ) -> dict[str, dict[str, Any]]:
    """Per method: yaw range (at the size nearest 0) and size range (at the yaw nearest 0) with
    mean score >= threshold over clips/params, contiguous around 0, next to the paper's ranges.

    An invalid variant counts as not acceptable (the remote room cannot exist).
    """
    rows = add_scores(results)
    out: dict[str, dict[str, Any]] = {}
    for method in sorted({r["method"] for r in rows}):
        mine = [r for r in rows if r["method"] == method]
        sizes = sorted({float(r["size"]) for r in mine})
        yaws = sorted({float(r["yaw_deg"]) for r in mine})
        s0 = min(sizes, key=abs)
        y0 = min(yaws, key=abs)

        def mean_score(sel: list[dict[str, Any]]) -> float:
            vals = [r["score"] for r in sel]
            if any(isinstance(v, float) and math.isnan(v) for v in vals) or not vals:
                return float("nan")
            return sum(vals) / len(vals)

        yaw_scores = [mean_score([r for r in mine if float(r["size"]) == s0
                                  and float(r["yaw_deg"]) == y]) for y in yaws]
        size_scores = [mean_score([r for r in mine if float(r["yaw_deg"]) == y0
                                   and float(r["size"]) == s]) for s in sizes]
        out[method] = {
            "yaw_range_deg": _contiguous(yaws, [v >= threshold for v in yaw_scores], 0.0),
            "size_range": _contiguous(sizes, [v >= threshold for v in size_scores], 0.0),
            "yaw_scores": dict(zip(yaws, yaw_scores, strict=True)),
            "size_scores": dict(zip(sizes, size_scores, strict=True)),
            "at_size": s0, "at_yaw_deg": y0,
            "paper_yaw_range_deg": PAPER_ORIENTATION_DEG, "paper_size_range": PAPER_SIZE,
        }
    return out


def format_region(region: dict[str, dict[str, Any]]) -> str:
    """Human-readable lines of ``acceptable_region``."""
    lines = []
    for m, r in region.items():
        yr, sr = r["yaw_range_deg"], r["size_range"]
        ytxt = f"{yr[0]:+.0f}..{yr[1]:+.0f} deg" if yr else "none"
        stxt = f"{100 * sr[0]:+.0f}..{100 * sr[1]:+.0f} %" if sr else "none"
        lines.append(f"{m}: score >= {ACCEPTABLE:g} for yaw {ytxt} (size {r['at_size']:+.2f}), "
                     f"size {stxt} (yaw {r['at_yaw_deg']:+.0f}); paper: yaw -90..+60 deg, "
                     f"size -40..+70 %")
    return "\n".join(lines)
