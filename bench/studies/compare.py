"""Methods side by side over many runs (the corpus' rows): one summary line per method.

Over the clips a method ran on (status ok): latency as the median over clips of the per-clip
median and the median of the per-clip p99 (ms per frame, wall time around ``step``; the same of
the process CPU time, the method's own cost whatever else the machine runs), furniture
penetration as the median and the worst clip's maximum (m), locomotion collisions summed
(frames), contact recall as the mean over clips whose user has contacts, jerk as the median of
the clips' means (m/s^3), the most a joint moves in one frame beyond the user's same joint
(metrics.joint_step_excess, m per 1/120 s: median clip and worst clip), and the frames a
method's faults held. The user's own values (same
clips) are the first line.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from typing import Any

#: (summary key, header, format)
SUMMARY_COLUMNS = (
    ("clips", "clips", "{:.0f}"),
    ("latency_ms_median", "latency ms median", "{:.2f}"),
    ("latency_ms_p99", "latency ms p99", "{:.2f}"),
    ("cpu_ms_median", "CPU ms median", "{:.2f}"),
    ("cpu_ms_p99", "CPU ms p99", "{:.2f}"),
    ("penetration_median_m", "furniture pen. median (m)", "{:.3f}"),
    ("penetration_worst_m", "furniture pen. worst clip (m)", "{:.3f}"),
    ("collision_frames", "loco. collisions (frames)", "{:.0f}"),
    ("contact_recall_mean", "contact recall mean", "{:.2f}"),
    ("jerk_median", "jerk median (m/s^3)", "{:.1f}"),
    ("joint_step_median_m", "joint step beyond user's, median clip (m)", "{:.3f}"),
    ("joint_step_worst_m", "joint step beyond user's, worst clip (m)", "{:.3f}"),
    ("held_frames", "held frames", "{:.0f}"),
)


def _vals(rows: Sequence[dict[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        v = r.get(key)
        if isinstance(v, int | float) and not isinstance(v, bool) and not math.isnan(float(v)):
            out.append(float(v))
    return out


def _median(v: list[float]) -> float:
    return statistics.median(v) if v else math.nan


def _summary(rows: Sequence[dict[str, Any]], side: str) -> dict[str, float]:
    pen = _vals(rows, f"{side}_penetration_furniture_max_m")
    recall = [r.get(f"{side}_contact_recall") for r in rows
              if isinstance(r.get("user_contact_recall"), float)
              and not math.isnan(r["user_contact_recall"])]
    recall = [float(v) for v in recall if isinstance(v, float) and not math.isnan(v)]
    return {
        "clips": float(len(rows)),
        "latency_ms_median": _median(_vals(rows, "adapter_ms_median")) if side == "avatar"
        else math.nan,
        "latency_ms_p99": _median(_vals(rows, "adapter_ms_p99")) if side == "avatar"
        else math.nan,
        "cpu_ms_median": _median(_vals(rows, "adapter_cpu_ms_median")) if side == "avatar"
        else math.nan,
        "cpu_ms_p99": _median(_vals(rows, "adapter_cpu_ms_p99")) if side == "avatar"
        else math.nan,
        "penetration_median_m": _median(pen),
        "penetration_worst_m": max(pen) if pen else math.nan,
        "collision_frames": sum(_vals(rows, f"{side}_locomotion_collision_frames")),
        "contact_recall_mean": sum(recall) / len(recall) if recall else math.nan,
        "jerk_median": _median(_vals(rows, f"{side}_jerk_mean")),
        # avatar only: the most a joint moves in a frame beyond the user's (metrics.smoothness)
        "joint_step_median_m": _median(_vals(rows, "avatar_joint_step_excess_max_m"))
        if side == "avatar" else math.nan,
        "joint_step_worst_m": max(_vals(rows, "avatar_joint_step_excess_max_m"), default=math.nan)
        if side == "avatar" else math.nan,
        "held_frames": sum(_vals(rows, "method_fault_frames")) if side == "avatar" else math.nan,
    }


def method_summary(rows: Sequence[dict[str, Any]], methods: Sequence[str]
                   ) -> dict[str, dict[str, float]]:
    """``{"user": {...}, method: {...}}`` over the ok rows (module docstring); the user's line is
    taken from the first method's rows (the same clips)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    out: dict[str, dict[str, float]] = {}
    for m in methods:
        mine = [r for r in ok if r.get("method") == m]
        if not out and mine:
            out["user"] = _summary(mine, "user")
        out[m] = _summary(mine, "avatar")
    return out


def format_method_summary(summary: dict[str, dict[str, float]]) -> str:
    """A markdown table: one row per method (the user first), the SUMMARY_COLUMNS."""
    head = ["", *(h for _, h, _ in SUMMARY_COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, s in summary.items():
        cells = [name] + ["-" if math.isnan(s[k]) else fmt.format(s[k])
                          for k, _, fmt in SUMMARY_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
