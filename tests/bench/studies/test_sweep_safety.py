"""Sweeps that share a folder, change a clip, or lose their parent: locked, content-addressed,
no orphans, no scratch left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench import io, locks
from bench.cli import main
from bench.studies import sweep as sw
from bench.studies import sweep_folder as sf

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))
from test_sweep import fake_cell, small_spec  # noqa: E402

RUN = """
import sys
sys.path.insert(0, {tests!r})
from pathlib import Path
from test_sweep import fake_cell, small_spec
from bench.studies.sweep import run_sweep
run_sweep(small_spec(Path({tmp!r})).cells(), {out!r}, cell_fn=fake_cell, workers={workers},
          progress=False)
print("done", flush=True)
"""


def _start(tmp: Path, out: Path, workers: int, sleep: str) -> subprocess.Popen:
    env = dict(os.environ, FAKE_CELL_SLEEP=sleep)
    script = RUN.format(tests=str(TESTS), tmp=str(tmp), out=str(out), workers=workers)
    return subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE,
                            text=True, start_new_session=True)


def _wait_cells(out: Path, n: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / "cells").glob("[!.]*.json"))) >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f"sweep wrote fewer than {n} cells in {timeout} s")


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def test_two_sweeps_on_one_folder(tmp_path: Path) -> None:
    """The second sweep into a running sweep's folder refuses at once, naming the first one's
    PID; the first one finishes with the complete table; afterwards the folder is free."""
    out = tmp_path / "shared"
    first = _start(tmp_path, out, workers=1, sleep="0.05")
    try:
        _wait_cells(out, 2, first)
        t0 = time.monotonic()
        with pytest.raises(io.OutputError) as e:
            sw.run_sweep(small_spec(tmp_path).cells(), out, cell_fn=fake_cell, workers=1,
                         progress=False)
        assert time.monotonic() - t0 < 5.0  # refused, not queued
        assert str(e.value) == locks.MSG_LOCKED.format(path=out, command="sweep", pid=first.pid)
        assert first.wait(timeout=120) == 0 and "done" in first.stdout.read()
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    rows = sw.run_sweep(small_spec(tmp_path).cells(), out, cell_fn=fake_cell, workers=1,
                        progress=False)
    assert len(rows) == 60 and len({r["cell_id"] for r in rows}) == 60


def test_workers_die_with_their_parent(tmp_path: Path) -> None:
    """SIGKILL of the sweep process alone (not its group): its pool workers are gone within
    a few seconds (they were alive 60 s later before PR_SET_PDEATHSIG)."""
    out = tmp_path / "orphans"
    proc = _start(tmp_path, out, workers=2, sleep="0.2")
    try:
        _wait_cells(out, 1, proc)
        workers = _children(proc.pid)
        assert len(workers) >= 2, workers
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 10
        alive = workers
        while alive and time.monotonic() < deadline:
            alive = [w for w in workers if Path(f"/proc/{w}").exists()
                     and "Z" not in (Path(f"/proc/{w}/stat").read_text().split()[2:3] or ["Z"])]
            time.sleep(0.1)
        assert alive == [], alive
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    # the next sweep into the folder is not locked out by a dead one's workers
    rows = sw.run_sweep(small_spec(tmp_path).cells(), out, cell_fn=fake_cell, workers=1,
                        progress=False)
    assert len(rows) == 60


def test_scratch_folder_removed_after_an_error(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(sf, "_SCRATCH", {})  # as in a fresh sweep process
    seen: list[Path] = []

    def failing(cell: sw.Cell) -> dict:
        seen.append(sf.scratch_dir())
        raise KeyboardInterrupt  # not a cell error: the sweep itself stops

    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(small_spec(tmp_path).cells()[:3], tmp_path / "o", cell_fn=failing,
                     workers=1, progress=False)
    assert seen and not seen[0].exists() and not seen[0].parent.exists()


def test_stale_scratch_of_a_dead_sweep_is_removed_and_nothing_else(tmp_path: Path) -> None:
    import tempfile

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    pid = int(dead.stdout)
    root = Path(tempfile.gettempdir())
    stale = root / f"{sf.SCRATCH_PREFIX}{pid}-abc"
    stale.mkdir(exist_ok=True)
    other = root / f"{sf.SCRATCH_PREFIX}notapid-keep"
    other.mkdir(exist_ok=True)
    try:
        fresh = sf._new_scratch_root()
        assert not stale.exists() and other.exists() and fresh.exists()
        sf._remove_scratch(fresh, os.getpid())
        assert not fresh.exists()
    finally:
        other.rmdir()


def test_a_changed_clip_gets_new_cells_and_only_they_are_in_the_table(tmp_path: Path,
                                                                     monkeypatch) -> None:
    """The cell id hashes the motion file's content (and the project version): a clip edited
    at the same path is recomputed, and results.parquet holds only the current cells."""
    clip = tmp_path / "clip.bvh"
    clip.write_text("version 1\n")
    spec = sw.SweepSpec(pair=str(tmp_path), clips=(str(clip),), sizes=(0.0, 0.1),
                        clip_hashes=(sf.clip_digest(str(clip)),))
    calls: list[str] = []

    def counting(cell: sw.Cell) -> dict:
        calls.append(cell.cell_id)
        return fake_cell(cell)

    out = tmp_path / "o"
    first = sw.run_sweep(spec.cells(), out, cell_fn=counting, workers=1, progress=False)
    assert len(calls) == 2
    clip.write_text("version 2\n")
    spec2 = sw.SweepSpec(pair=str(tmp_path), clips=(str(clip),), sizes=(0.0, 0.1),
                         clip_hashes=(sf.clip_digest(str(clip)),))
    assert sf.grid_dict(spec2) == sf.grid_dict(spec)  # the same grid ...
    assert {c.cell_id for c in spec2.cells()}.isdisjoint(r["cell_id"] for r in first)  # new ids
    rows = sw.run_sweep(spec2.cells(), out, cell_fn=counting, workers=1, progress=False)
    assert len(calls) == 4
    table = sw.read_results(out / "results.parquet")
    assert sorted(r["cell_id"] for r in table) == sorted(r["cell_id"] for r in rows)
    assert len(table) == 2
    c = spec2.cells()[0]
    assert c.cell_id != sw.Cell(**{**c.__dict__, "clip_hash": "0" * 16}).cell_id
    # and the project version is part of the id: a new version recomputes
    before = c.cell_id
    monkeypatch.setattr(sw, "versions", lambda: {"version_package": "999.0"})
    assert c.cell_id != before


def test_cli_refuses_another_grid_in_a_sweep_folder(tmp_path: Path, capsys) -> None:
    """A sweep folder keeps one grid: the same grid resumes, another one is refused before any
    cell runs, naming what differs."""
    out = tmp_path / "grid"
    a = sw.SweepSpec(pair=sw.resolve_pair("office"), sizes=(0.0,))
    od = io.OutputDir.claim(out, "sweep")
    od.subdir("cells")
    sf.write_spec(out, a, sw.versions()["version_package"])
    sf.check_spec(out, a)  # the same grid: fine
    rc = main(["sweep", "--pair", "office", "--size", "0,0.1", "--no-progress", "--out",
               str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "holds a sweep of another grid (sizes [0.0] here, [0.0, 0.1] asked)" in err[0]
    assert not list((out / "cells").iterdir())
