"""Methods side by side over corpus rows: medians, worst cases, sums on known rows."""

from __future__ import annotations

import math

from bench.studies.compare import format_method_summary, method_summary


def _row(method: str, ms: float, pen: float, coll: float, recall: float, user_recall: float,
         jerk: float, status: str = "ok") -> dict:
    return {"method": method, "status": status, "adapter_ms_median": ms, "adapter_ms_p99": 3 * ms,
            "avatar_penetration_furniture_max_m": pen, "user_penetration_furniture_max_m": 0.0,
            "avatar_locomotion_collision_frames": coll, "user_locomotion_collision_frames": 0.0,
            "avatar_contact_recall": recall, "user_contact_recall": user_recall,
            "avatar_jerk_mean": jerk, "user_jerk_mean": 40.0, "method_fault_frames": 0.0}


def test_summary_per_method_over_clips():
    rows = [_row("tps", 1.0, 0.02, 5, 1.0, 1.0, 50.0), _row("tps", 2.0, 0.06, 0, 0.5, 1.0, 30.0),
            _row("tps", 9.0, 0.9, 99, 0.0, 1.0, 99.0, status="error"),
            _row("mink", 10.0, 0.01, 0, 1.0, math.nan, 45.0),
            _row("mink", 30.0, 0.0, 1, 0.8, 1.0, 47.0)]
    s = method_summary(rows, ["tps", "mink"])
    assert list(s) == ["user", "tps", "mink"]
    assert s["tps"]["clips"] == 2 and s["tps"]["latency_ms_median"] == 1.5  # error row left out
    assert s["tps"]["latency_ms_p99"] == 4.5 and s["tps"]["penetration_worst_m"] == 0.06
    assert math.isclose(s["tps"]["penetration_median_m"], 0.04)
    assert s["tps"]["collision_frames"] == 5 and s["tps"]["contact_recall_mean"] == 0.75
    assert s["mink"]["contact_recall_mean"] == 0.8  # the clip without user contacts left out
    assert s["mink"]["jerk_median"] == 46.0 and s["user"]["jerk_median"] == 40.0
    assert math.isnan(s["user"]["latency_ms_median"])
    table = format_method_summary(s).splitlines()
    assert len(table) == 5 and table[2].startswith("| user |") and "| 1.50 |" in table[3]
