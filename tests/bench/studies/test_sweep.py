"""Sweep runner: range parsing, cell ids, statuses, atomic persistence, SIGKILL + resume."""

from __future__ import annotations

import functools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from bench.spaces.variants import VariantError
from bench.studies.sweep import (
    TIMING_COLUMNS,
    Cell,
    SweepError,
    SweepSpec,
    parse_params,
    parse_range,
    read_results,
    resolve_pair,
    run_sweep,
)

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
from bench.studies.sweep import run_sweep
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
        if cells.exists() and len(list(cells.glob("[!.]*.json"))) >= 8:
            break
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, mid-run
    proc.wait()
    n_before = len(list(cells.glob("[!.]*.json")))
    assert 8 <= n_before < 60, n_before
    assert not (out / "results.parquet").exists()
    for p in cells.glob("[!.]*.json"):  # every stored cell is complete JSON
        json.loads(p.read_text())
    # as a kill leaves: a half-written temp file of the dead writer (bench.io's temp name)
    (cells / f".deadbeef.json.{proc.pid}-0badcafe.tmp").write_text('{"cell_id": "dead')
    (cells / ".notes.tmp").write_text("a user's file: never removed")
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
    assert [p.name for p in cells.glob(".*.tmp")] == [".notes.tmp"]


def test_parallel_equals_serial(tmp_path: Path) -> None:
    a = run_sweep(small_spec(tmp_path).cells(), tmp_path / "a", cell_fn=fake_cell, workers=1,
                  progress=False)
    b = run_sweep(small_spec(tmp_path).cells(), tmp_path / "b", cell_fn=fake_cell, workers=2,
                  progress=False)
    assert _strip(a) == _strip(b)


def _ray_or_skip():
    """ray, or a skip (a failure with AVATAR_ADAPT_REQUIRE_RAY=1) when it is not installed."""
    try:
        import ray
    except ImportError:
        if os.environ.get("AVATAR_ADAPT_REQUIRE_RAY") == "1":
            pytest.fail("AVATAR_ADAPT_REQUIRE_RAY=1 but ray is not importable "
                        "(pip install 'avatar-adapt[ray]')")
        pytest.skip("ray not installed: optional extra, pip install 'avatar-adapt[ray]' "
                    "(AVATAR_ADAPT_REQUIRE_RAY=1 turns this skip into a failure)")
    # Ray workers cannot import this test module by name: ship its functions by value
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    return ray


def marking_cell(mark_dir: str, cell: Cell) -> dict:
    """fake_cell that leaves one file per call, holding the Ray cluster's CPU count."""
    import ray

    cpus = ray.cluster_resources().get("CPU", 0.0) if ray.is_initialized() else -1.0
    fd, _ = tempfile.mkstemp(prefix=f"{cell.cell_id}.", dir=mark_dir)
    with os.fdopen(fd, "w") as f:
        f.write(str(cpus))
    return fake_cell(cell)


def _marks(mark_dir: Path) -> list[str]:
    return sorted(p.name.split(".")[0] for p in mark_dir.iterdir())


def test_ray_backend_equals_local_and_resumes(tmp_path: Path) -> None:
    ray = _ray_or_skip()
    cells = small_spec(tmp_path).cells()[:15]  # tps, beta 0.1: ok, invalid and error cells
    assert {"ok", "invalid_variant", "error"} == {
        r["status"] for r in run_sweep(cells, tmp_path / "local", cell_fn=fake_cell, workers=1,
                                       progress=False)}
    marks = tmp_path / "marks"
    marks.mkdir()
    fn = functools.partial(marking_cell, str(marks))
    out = tmp_path / "ray"
    first = run_sweep(cells[:6], out, cell_fn=fn, workers=2, backend="ray", progress=False)
    assert len(first) == 6 and not ray.is_initialized()  # its own instance, shut down after
    assert {p.read_text() for p in marks.iterdir()} == {"2.0"}  # num_cpus from --workers
    stored = {p.name: p.read_bytes() for p in (out / "cells").glob("*.json")}
    for p in marks.iterdir():
        p.unlink()
    rows = run_sweep(cells, out, cell_fn=fn, workers=2, backend="ray", progress=False)
    assert _marks(marks) == sorted(c.cell_id for c in cells[6:])  # finished cells skipped
    assert {n: (out / "cells" / n).read_bytes() for n in stored} == stored  # and untouched
    assert sorted(r["cell_id"] for r in rows) == sorted(c.cell_id for c in cells)
    assert _strip(read_results(out / "results.parquet")) == _strip(
        read_results(tmp_path / "local" / "results.parquet"))
    for p in marks.iterdir():
        p.unlink()
    run_sweep(cells, out, cell_fn=fn, backend="ray", progress=False)  # all done: no cell runs
    assert _marks(marks) == [] and not list((out / "cells").glob(".*.tmp"))


def test_ray_backend_real_cells_on_an_existing_cluster(tmp_path: Path) -> None:
    """Two real cells (embedded clip, corridor) through the CLI on a Ray instance started here,
    reached by --ray-address as a lab's cluster would be: same ids and metrics as local."""
    ray = _ray_or_skip()
    temp = tempfile.mkdtemp(prefix="avatar-ray-test-", dir="/tmp")
    ctx = ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
                   object_store_memory=80 * 1024 * 1024, _temp_dir=temp)
    try:
        address = ctx.address_info["gcs_address"]
        out = tmp_path / "ray"
        env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
        proc = subprocess.run([sys.executable, "-m", "bench", "sweep", "--pair", "corridor",
                               "--size", "0,0.1", "--backend", "ray", "--ray-address", address,
                               "--no-progress", "--out", str(out)],
                              env=env, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert "2 cells: ok 2" in proc.stdout, proc.stdout
        assert ray.is_initialized() and ray.cluster_resources()["CPU"] == 2.0  # still up
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)
    pair = resolve_pair("corridor")
    cells = SweepSpec(pair=pair, sizes=(0.0, 0.1)).cells()
    local = run_sweep(cells, tmp_path / "local", workers=1, progress=False)
    remote = read_results(out / "results.parquet")
    assert [r["cell_id"] for r in remote] == [r["cell_id"] for r in local]
    assert all(r["status"] == "ok" and r["frames"] > 100 for r in remote)
    assert _nan_equal(_strip(remote)) == _nan_equal(
        _strip(read_results(tmp_path / "local" / "results.parquet")))  # bit-identical metrics


def _nan_equal(rows: list[dict]) -> list[dict]:
    """Rows with NaN (a metric undefined for the clip, e.g. no root onset) made comparable."""
    return [{k: "NaN" if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
            for r in rows]


def watching_cell(out: str, n_others: int, watcher: str, cell: Cell) -> dict:
    """fake_cell; the ``watcher`` cell waits (up to 30 s) until the other cells' rows are on disk,
    and a cell at yaw 0, size 0.1 kills its worker process (a crashed node)."""
    if cell.cell_id == watcher:
        deadline = time.monotonic() + 30
        while len(list(Path(out, "cells").glob("*.json"))) < n_others:
            if time.monotonic() > deadline:
                raise TimeoutError("rows were not persisted while the sweep ran")
            time.sleep(0.05)
    if cell.size == 0.1 and cell.yaw_deg == 0.0 and n_others < 0:
        os._exit(3)
    return fake_cell(cell)


def test_ray_rows_persist_as_they_arrive_and_a_lost_task_is_one_error(tmp_path: Path) -> None:
    ray = _ray_or_skip()
    temp = tempfile.mkdtemp(prefix="avatar-ray-test-", dir="/tmp")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             object_store_memory=80 * 1024 * 1024, _temp_dir=temp)
    try:
        cells = small_spec(tmp_path).cells()[:6]
        out = tmp_path / "watch"
        fn = functools.partial(watching_cell, str(out), 5, cells[0].cell_id)
        rows = run_sweep(cells, out, cell_fn=fn, backend="ray", progress=False)
        assert ray.is_initialized()  # the caller's instance is left running
        statuses = {r["cell_id"]: r["status"] for r in rows}
        assert sorted(statuses.values()) == ["invalid_variant"] * 3 + ["ok"] * 3
        assert statuses[cells[0].cell_id] == "invalid_variant"  # not error: it saw 5 rows stored
        out = tmp_path / "crash"
        cells = small_spec(tmp_path).cells()[3:12]  # tps beta 0.1, sizes -0.3..0.1
        crash = next(c for c in cells if c.size == 0.1 and c.yaw_deg == 0.0)
        fn = functools.partial(watching_cell, str(out), -1, "")
        with pytest.raises(SweepError, match=f"cell {crash.cell_id} .*lost in Ray.*rerun"):
            run_sweep(cells, out, cell_fn=fn, backend="ray", progress=False)
        stored = {p.stem for p in (out / "cells").glob("*.json")}
        assert crash.cell_id not in stored and stored <= {c.cell_id for c in cells}
        rows = run_sweep(cells, out, cell_fn=fake_cell, backend="ray", progress=False)
        assert sorted(r["cell_id"] for r in rows) == sorted(c.cell_id for c in cells)  # resumed
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)


def test_a_cell_write_failing_midway_leaves_no_partial_cell(tmp_path: Path, monkeypatch) -> None:
    """write_cell goes through a temp file, fsync and os.replace: a crash mid-write leaves the
    previous cell file intact, no temp file, and the cell is not counted as finished."""
    from bench.studies import sweep

    out = tmp_path / "sweep"
    old = {"cell_id": "c1", "status": "ok", "x": 1.0}
    replaced, synced = [], []
    real_replace, real_fsync = os.replace, os.fsync
    monkeypatch.setattr(sweep.os, "replace", lambda a, b: (replaced.append((a, b)),
                                                           real_replace(a, b))[1])
    monkeypatch.setattr(sweep.os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd))[1])
    final = sweep.write_cell(out, old)
    assert json.loads(final.read_text()) == old
    assert len(replaced) == 1 and Path(replaced[0][1]) == final and len(synced) == 1
    assert Path(replaced[0][0]).parent == final.parent and Path(replaced[0][0]) != final

    real_write = Path.write_text

    def half_write(self, text, *a, **kw):
        real_write(self, text[:10])  # half a row reaches the file, then the disk fails
        raise OSError(28, "disk full")

    monkeypatch.setattr(Path, "write_text", half_write)
    from bench.io import OutputError

    with pytest.raises(OutputError, match="disk full"):  # one line naming the file
        sweep.write_cell(out, {"cell_id": "c1", "status": "ok", "x": 2.0})
    with pytest.raises(OutputError, match="disk full"):
        sweep.write_cell(out, {"cell_id": "c2", "status": "ok", "x": 3.0})
    monkeypatch.setattr(Path, "write_text", real_write)
    assert json.loads(final.read_text()) == old  # the previous complete cell is untouched
    assert sorted(p.name for p in sweep.cells_dir(out).iterdir()) == ["c1.json"]
    assert sweep.finished_ids(out) == {"c1"} and len(replaced) == 1


def test_variant_pair_carries_the_source_pair_name() -> None:
    from bench.studies.sweep import build_pair
    from mjcf_scenes.loader import pair_dir

    pair = build_pair(Cell(pair=str(pair_dir("office")), clip="default", size=-0.1, yaw_deg=15.0))
    assert pair.name == "office"  # the results' pair_name column, not the scratch folder's name
