"""avatar-suite-1: the leaderboard's arithmetic on known rows, and `suite --quick` on a tiny grid
through the CLI with a plugin method, resumed on a rerun."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from bench.studies.gate import Rule
from bench.studies.suite import QUICK_CLIPS, SUITE_ID, leaderboard

REPO = Path(__file__).resolve().parents[3]
PLUGINS = REPO / "tests" / "bench" / "methods" / "data"


def _row(method: str, size: float, yaw: float, pen: float, ms: float) -> dict:
    """A sweep row whose avatar equals the user except for furniture penetration ``pen``."""
    base = {"penetration_furniture_max_m": pen, "user_penetration_furniture_max_m": 0.0,
            "contact_recall": 1.0, "user_contact_recall": 1.0}
    return {"method": method, "status": "ok", "size": size, "yaw_deg": yaw, "clip": "c",
            "adapter_ms_median": ms, "adapter_ms_p99": 2 * ms, "method_fault_frames": 0.0,
            **base}


def test_leaderboard_medians_worst_cases_region_and_rank():
    """Method b stays under the 5 cm rule everywhere, a breaks it in 2 of 4 cells: b ranks
    first; medians, worst cells, acceptable shares (score 5 at 0 cm, 1 at >= 10 cm) and
    latencies are those of the rows."""
    rule = Rule("penetration_furniture_max_m", max=0.05)
    rows = [_row("a", s, y, p, 1.0) for (s, y), p in zip(
        [(0.0, 0.0), (0.0, 30.0), (0.2, 0.0), (0.2, 30.0)], [0.0, 0.12, 0.02, 0.20], strict=True)]
    rows += [_row("b", s, y, 0.01, 3.0) for s in (0.0, 0.2) for y in (0.0, 30.0)]
    board = leaderboard(rows, ["a", "b"], rules=[rule])
    assert [e["method"] for e in board] == ["b", "a"] and [e["rank"] for e in board] == [1, 2]
    b, a = board
    assert a["gate_pass"] == 0.5 and b["gate_pass"] == 1.0
    assert math.isclose(a["penetration_furniture_max_m_median"], 0.07)
    assert a["penetration_furniture_max_m_worst"] == 0.20
    assert a["acceptable_frac"] == 0.5 and b["acceptable_frac"] == 1.0
    assert a["yaw_range_deg"] == (0.0, 0.0) and b["yaw_range_deg"] == (0.0, 30.0)
    assert b["size_range"] == (0.0, 0.2)
    assert b["latency_ms_median"] == 3.0 and b["latency_ms_p99"] == 6.0


def test_suite_quick_on_a_tiny_grid_through_the_cli(cmu_dir, tmp_path):
    out = tmp_path / "suite"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(PLUGINS)]),
               AVATAR_ADAPT_DATA=str(cmu_dir))
    cmd = [sys.executable, "-m", "bench", "suite", "--quick", "--methods", "tps,mymod:factory",
           "--size", "0", "--yaw", "30", "--workers", "2", "--out", str(out), "-q"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert len(rows) == (1 + len(QUICK_CLIPS)) * 2  # clips x methods x 1 size x 1 yaw
    assert {r["suite"] for r in rows} == {SUITE_ID} and {r["status"] for r in rows} == {"ok"}
    assert {r["method"] for r in rows} == {"tps", "mymod:factory"}
    assert {r["suite_clip"] for r in rows} == {"default", *QUICK_CLIPS}
    md = (out / "leaderboard.md").read_text()
    html = (out / "leaderboard.html").read_text()
    assert SUITE_ID in md and SUITE_ID in html and "custom grid" in md
    table = [line for line in md.splitlines() if line.startswith("| ") and "rank" not in line]
    assert [line.split(" | ")[1] for line in table] == ["tps", "mymod:factory"] or \
        [line.split(" | ")[1] for line in table] == ["mymod:factory", "tps"]
    assert "mymod:factory" in html
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "cells").glob("*.json")}
    r2 = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env, cwd=tmp_path)
    assert r2.returncode == 0, r2.stderr[-2000:]
    assert {p.name: p.stat().st_mtime_ns for p in (out / "cells").glob("*.json")} == stamps


def test_suite_needs_the_data_folder(tmp_path, monkeypatch):
    from bench.cli import main

    monkeypatch.delenv("AVATAR_ADAPT_DATA", raising=False)
    code = main(["suite", "--quick", "--methods", "tps", "--out", str(tmp_path / "s"), "-q"])
    assert code == 2


@pytest.mark.parametrize("bad", ["tsp", "mymod:"])
def test_suite_refuses_a_name_that_is_no_method(tmp_path, bad):
    from bench.cli import main

    assert main(["suite", "--methods", bad, "--out", str(tmp_path / "s"), "-q"]) == 2
