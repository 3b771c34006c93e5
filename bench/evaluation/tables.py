"""The key metrics of one run as tables (demo, adapt, corpus): which, in what unit, how printed
(text for the terminal, markdown for README), and the cross-release check of two demo summaries.

``format_table`` is what ``avatar-bench adapt`` and ``demo`` print; ``format_markdown`` is the same
table as markdown (``avatar-bench demo --markdown``), which README's "Measured" section shows
verbatim between ``<!-- demo-table -->`` markers (tests/bench/commands/test_readme_demo.py holds
README to it); ``compare_summaries`` checks two ``summary.json`` of ``demo`` (e.g. under the oldest
and the newest supported MuJoCo release, .ci/run): every length figure within 1 mm.
Undefined values print "n/a" (metrics.defined).
"""

from __future__ import annotations

import re
from typing import Any

import metrics as M

KEY_METRICS = (
    ("penetration_furniture_max_m", "furniture pen. max (m)", "{:.3f}"),
    ("penetration_floor_max_m", "floor pen. max (m)", "{:.3f}"),
    ("float_mean_m", "float mean (m)", "{:.3f}"),
    ("skate_mm", "skate (mm)", "{:.2f}"),
    ("skate_ratio", "skate ratio", "{:.3f}"),
    ("contact_recall", "contact recall", "{:.2f}"),
    ("contact_precision", "contact precision", "{:.2f}"),
    ("contact_error_mean_m", "contact error (m)", "{:.3f}"),
    ("locomotion_collision_frames", "locomotion collisions (frames)", "{:.0f}"),
    ("jerk_mean", "jerk mean (m/s^3)", "{:.1f}"),
    ("joint_step_excess_max_m", "joint step beyond user's max (m)", "{:.3f}"),
    ("step_length_mean_m", "step length (m)", "{:.3f}"),
    ("root_force_p95", "root residual force p95 (N/kg)", "{:.2f}"),
)
#: avatar-only figures, measured against the user's motion (the user column prints "-")
RELATIVE = frozenset({"joint_step_excess_max_m"})
MARK_START, MARK_END = "<!-- demo-table:start -->", "<!-- demo-table:end -->"
LENGTH_TOL_M = 0.001  # the bar: every demo length figure agrees within 1 mm


def _rows(results: dict[str, dict]) -> tuple[list[str], list[list[str]]]:
    names = list(results)
    first = results[names[0]]
    head = ["metric", "user", *names]
    rows = [[label, "-" if key in RELATIVE else M.fmt(first["user"].get(key), fmt),
             *(M.fmt(results[n]["avatar"].get(key), fmt) for n in names)]
            for key, label, fmt in KEY_METRICS]
    return head, rows


def format_table(results: dict[str, dict]) -> str:
    """Key metrics as a text table: one column per method, plus the user's own reference, and
    the adapter's median time per frame (not in the markdown: timing is not a property of the
    method's output)."""
    head, rows = _rows(results)
    names = list(results)
    rows.append(["adapter ms/frame (median)", "",
                 *(M.fmt(results[n].get("adapter_ms_median")) for n in names)])
    widths = [max(len(str(r[i])) for r in [head, *rows]) for i in range(len(head))]
    lines = [
        "  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                  for i, (c, w) in enumerate(zip(r, widths, strict=True)))
        for r in [head, *rows]
    ]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def format_markdown(results: dict[str, dict]) -> str:
    """The same key metrics (same precision) as a markdown table."""
    head, rows = _rows(results)
    out = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def readme_table(text: str) -> str:
    """The markdown table between README's demo-table markers ('' when there are none)."""
    m = re.search(re.escape(MARK_START) + r"\n(.*?)\n" + re.escape(MARK_END), text, re.S)
    return m.group(1).strip() if m else ""


def _length_tol(key: str) -> float | None:
    if key.endswith("_m"):
        return LENGTH_TOL_M
    if key.endswith("_mm"):
        return 1000.0 * LENGTH_TOL_M
    return None


def compare_summaries(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """Differences between two demo summaries (method -> metrics.json): every length metric
    (``*_m``, ``*_mm``) within 1 mm, every other figure of the printed table equal at its printed
    precision, undefined on both or neither. Timings are not compared. [] when they agree."""
    bad = []
    printed = {k: fmt for k, _, fmt in KEY_METRICS}
    for method in sorted(set(a) | set(b)):
        if method not in a or method not in b:
            bad.append(f"{method}: only in one summary")
            continue
        for side in ("user", "avatar"):
            x, y = a[method].get(side, {}), b[method].get(side, {})
            for key in sorted(set(x) | set(y)):
                if key.startswith("adapter_ms"):
                    continue
                u, v = x.get(key), y.get(key)
                if M.is_undefined(u) or M.is_undefined(v):
                    if M.is_undefined(u) != M.is_undefined(v):
                        bad.append(f"{method} {side} {key}: {u} vs {v} (undefined on one side)")
                    continue
                if not isinstance(u, int | float) or not isinstance(v, int | float):
                    continue
                tol = _length_tol(key)
                if tol is not None and abs(float(u) - float(v)) > tol + 1e-12:
                    bad.append(f"{method} {side} {key}: {u:.6g} vs {v:.6g} (> {tol:g})")
                elif key in printed and printed[key].format(u) != printed[key].format(v):
                    bad.append(f"{method} {side} {key}: prints {printed[key].format(u)} vs "
                               f"{printed[key].format(v)}")
    return bad
