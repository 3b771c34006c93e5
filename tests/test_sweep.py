"""Sweep runner: range parsing, cell ids, statuses, atomic persistence, SIGKILL + resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.sweep import (
    TIMING_COLUMNS,
    Cell,
    SweepError,
    SweepSpec,
    parse_params,
    parse_range,
    read_results,
    run_sweep,
)
from bench.variants import VariantError

TESTS = Path(__file__).resolve().parent


def fake_cell(cell: Cell) -> dict[str, float]:
    """Deterministic stand-in for adapt_clip: metrics are closed forms of the cell's inputs."""
    time.sleep(float(os.environ.get("FAKE_CELL_SLEEP", "0")))
    if cell.size < -0.45:
        raise VariantError(f"variant size={cell.size}: table outside the room")
    if cell.yaw_deg == 45.0 and cell.size == 0.3:
        raise ValueError("synthetic failure")
    beta = dict(cell.params).get("beta", 0.2)
    return {"penetration_furniture_max_m": 0.001 * abs(cell.yaw_deg) + 0.01 * abs(cell.size),
            "contact_recall": 1.0 - abs(cell.size) / 2.0, "heading_error_deg": 10.0 * beta,
            "user_penetration_furniture_max_m": 0.0, "frames": 100.0, "clip": "fake_name"}


def small_spec(tmp: Path) -> SweepSpec:
    return SweepSpec(pair=str(tmp), clips=("default",), sizes=parse_range("-0.5:0.3:0.2"),
                     yaws=parse_range("-45:45:45"), methods=("tps", "affine"),
                     params=parse_params(["beta=0.1,0.2"]))


def test_parse_range_includes_stop() -> None:
    v = parse_range("-0.5:0.8:0.1")
    assert len(v) == 14 and v[0] == -0.5 and v[-1] == 0.8 and 0.3 in v and 0.0 in v
    assert parse_range("-90:90:15") == tuple(float(x) for x in range(-90, 91, 15))
    assert parse_range("0:1:0.3") == (0.0, 0.3, 0.6, 0.9)  # STOP off the grid is not added
    assert parse_range("3:1:-1") == (3.0, 2.0, 1.0)
    assert parse_range("0.1,0.2") == (0.1, 0.2) and parse_range("5") == (5.0,)
    for bad in ("0:1:0", "1:0:1", "a:b:c", "1:2"):
        with pytest.raises(SweepError):
            parse_range(bad)


def test_parse_params() -> None:
    assert parse_params(["beta=0.05,0.1", "blend=false"]) == (("beta", (0.05, 0.1)),
                                                              ("blend", (False,)))
    with pytest.raises(SweepError, match="NAME=V1"):
        parse_params(["beta"])


def test_cells_product_and_stable_ids(tmp_path: Path) -> None:
    cells = small_spec(tmp_path).cells()
    assert len(cells) == 5 * 3 * 2 * 2
    assert len({c.cell_id for c in cells}) == len(cells)
    again = small_spec(tmp_path).cells()
    assert [c.cell_id for c in again] == [c.cell_id for c in cells]
    c = Cell(pair="/p", clip="default", size=0.1, yaw_deg=15.0)
    assert c.cell_id == Cell(pair="/p", clip="default", size=0.1, yaw_deg=15).cell_id
    assert c.cell_id != Cell(pair="/p", clip="default", size=0.1, yaw_deg=30.0).cell_id


def test_statuses_and_columns(tmp_path: Path) -> None:
    out = tmp_path / "out"
    rows = run_sweep(small_spec(tmp_path).cells(), out, cell_fn=fake_cell, workers=1,
                     progress=False, csv=True)
    assert len(rows) == 60
    by = {}
    for r in rows:
        by.setdefault(r["status"], []).append(r)
    assert len(by["invalid_variant"]) == 3 * 2 * 2  # size -0.5
    assert all("outside the room" in r["message"] for r in by["invalid_variant"])
    assert len(by["error"]) == 2 * 2 and all("synthetic failure" in r["message"]
                                             for r in by["error"])
    ok = by["ok"]
    r = next(r for r in ok if r["size"] == 0.1 and r["yaw_deg"] == -45.0)
    assert r["penetration_furniture_max_m"] == pytest.approx(0.046)
    assert r["param_beta"] in (0.1, 0.2) and r["version_numpy"] and r["version_mujoco"]
    assert r["clip"] == "default" and r["clip_name"] == "fake_name"  # axes are never overwritten
    table = read_results(out / "results.parquet")
    assert len(table) == 60 and (out / "results.csv").exists()
    assert len(read_results(out / "results.csv")) == 60


def _strip(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from pathlib import Path
from test_sweep import fake_cell, small_spec
from bench.sweep import run_sweep
run_sweep(small_spec(Path({tmp!r})).cells(), {out!r}, cell_fn=fake_cell, workers=2,
          progress=False)
"""


def test_sigkill_then_resume_gives_the_same_table(tmp_path: Path) -> None:
    ref = tmp_path / "ref"
    run_sweep(small_spec(tmp_path).cells(), ref, cell_fn=fake_cell, workers=1, progress=False)
    out = tmp_path / "killed"
    env = dict(os.environ, FAKE_CELL_SLEEP="0.05")
    script = SCRIPT.format(tests=str(TESTS), tmp=str(tmp_path), out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True)
    cells = out / "cells"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if cells.exists() and len(list(cells.glob("*.json"))) >= 8:
            break
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, mid-run
    proc.wait()
    n_before = len(list(cells.glob("*.json")))
    assert 8 <= n_before < 60, n_before
    assert not (out / "results.parquet").exists()
    for p in cells.glob("*.json"):  # every stored cell is complete JSON
        json.loads(p.read_text())
    (cells / ".deadbeef.half.tmp").write_text('{"cell_id": "dead')  # as a kill can leave
    calls = []

    def counting(cell: Cell) -> dict:
        calls.append(cell.cell_id)
        return fake_cell(cell)

    rows = run_sweep(small_spec(tmp_path).cells(), out, cell_fn=counting, workers=1,
                     progress=False)
    assert len(calls) == 60 - n_before  # finished cells were skipped
    ids = [r["cell_id"] for r in rows]
    assert len(ids) == len(set(ids)) == 60
    assert _strip(read_results(out / "results.parquet")) == _strip(
        read_results(ref / "results.parquet"))
    # a third run does nothing and keeps the table
    calls.clear()
    run_sweep(small_spec(tmp_path).cells(), out, cell_fn=counting, workers=1, progress=False)
    assert calls == [] and len(read_results(out / "results.parquet")) == 60
    assert not list(cells.glob(".*.tmp"))


def test_parallel_equals_serial(tmp_path: Path) -> None:
    a = run_sweep(small_spec(tmp_path).cells(), tmp_path / "a", cell_fn=fake_cell, workers=1,
                  progress=False)
    b = run_sweep(small_spec(tmp_path).cells(), tmp_path / "b", cell_fn=fake_cell, workers=2,
                  progress=False)
    assert _strip(a) == _strip(b)


def test_ray_backend(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="ray is an optional extra (pip install 'avatar-adapt[ray]')")
    cells = small_spec(tmp_path).cells()[:6]
    a = run_sweep(cells, tmp_path / "a", cell_fn=fake_cell, workers=1, progress=False)
    b = run_sweep(cells, tmp_path / "b", cell_fn=fake_cell, backend="ray", progress=False)
    assert _strip(a) == _strip(b)
