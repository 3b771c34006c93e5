"""Nothing lost: a user's file planted in (or at) every command's output survives the command,
refused without --force, untouched with it; reruns into a command's own output work; outputs
are written atomically (a failing write leaves the old file)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from bench import io
from bench.cli import main

PLANTED = "a user's notes: never delete me\n"


def _plant(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / "notes.txt"
    p.write_text(PLANTED)
    return p


def _one_line(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    return err[0]


@pytest.fixture(scope="module")
def short_clip(cmu_dir: Path, tmp_path_factory) -> Path:
    """A 1 s real clip (CMU 09_01 cut to 120 frames + its T-pose) so each command is quick."""
    lines = (cmu_dir / "09_01.bvh").read_text().splitlines()
    ft = next(k for k, ln in enumerate(lines) if ln.startswith("Frame Time"))
    d = tmp_path_factory.mktemp("clip")
    p = d / "walk.bvh"
    p.write_text("\n".join(lines[:ft - 1] + ["Frames: 121"] + lines[ft:ft + 122]) + "\n")
    return p


def _folder_commands(clip: Path, tmp: Path) -> dict[str, list[str]]:
    """Each folder-writing command, run cheaply, with ``OUT`` for its output folder."""
    results = tmp / "sweep_for_report" / "results.parquet"
    return {
        "adapt": ["adapt", "--motion", str(clip), "--pair", "corridor", "--no-physics",
                  "--out", "OUT"],
        "fit-scene": ["fit-scene", "--motion", str(clip), "--out", "OUT/local.xml"],
        "corpus": ["corpus", "--data", str(clip.parent), "--pair", "corridor", "--methods",
                   "naive", "--fit", "never", "--workers", "1", "--no-progress", "--out", "OUT"],
        "sweep": ["sweep", "--pair", "corridor", "--motion", str(clip), "--method", "naive",
                  "--workers", "1", "--no-progress", "--out", "OUT"],
        "report": ["report", "--results", str(results), "--out", "OUT"],
    }


def test_planted_user_file_survives_every_folder_command(short_clip: Path, tmp_path: Path,
                                                         capsys) -> None:
    cmds = _folder_commands(short_clip, tmp_path)
    # a results table for `report`, from a real one-cell sweep
    assert main([a.replace("OUT", str(tmp_path / "sweep_for_report")) for a in cmds["sweep"]]
                ) == 0
    for name, argv in cmds.items():
        out = tmp_path / f"out_{name}"
        notes = _plant(out)
        run = [a.replace("OUT", str(out)) for a in argv]
        capsys.readouterr()
        assert main(run) == 2, name
        assert _one_line(capsys) == (f"avatar-bench {name}: error: " + io.MSG_OUT_NOT_EMPTY.format(
            path=out, command=name)), name
        assert sorted(p.name for p in out.iterdir()) == ["notes.txt"], name
        assert main([*run, "--force"]) == 0, name
        assert notes.read_text() == PLANTED, name
        written = sorted(p.name for p in out.iterdir())
        assert len(written) > 2, (name, written)
        assert main(run) == 0, name  # its own earlier output: a rerun needs no --force
        assert notes.read_text() == PLANTED, name
        assert json.loads((out / io.MANIFEST).read_text())["owner"] == name
    capsys.readouterr()


def test_demo_and_perf_refuse_a_users_folder_or_file(tmp_path: Path, capsys) -> None:
    out = tmp_path / "demo"
    notes = _plant(out)
    assert main(["demo", "--out", str(out)]) == 2
    assert io.MSG_OUT_NOT_EMPTY.format(path=out, command="demo") in _one_line(capsys)
    assert main(["perf", "--json", str(notes)]) == 2
    assert io.MSG_OUT_NOT_OURS.format(path=notes) in _one_line(capsys)
    assert notes.read_text() == PLANTED and sorted(os.listdir(out)) == ["notes.txt"]


def test_adapt_out_dot_leaves_the_current_folder_alone(short_clip: Path, tmp_path: Path,
                                                       monkeypatch, capsys) -> None:
    """`--out .` emptied the current folder before: now it is refused, nothing touched."""
    notes = _plant(tmp_path / "cwd")
    (tmp_path / "cwd" / "sub").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    assert main(["adapt", "--motion", str(short_clip), "--pair", "corridor", "--out", "."]) == 2
    assert io.MSG_OUT_NOT_EMPTY.format(path=".", command="adapt") in _one_line(capsys)
    assert notes.read_text() == PLANTED and sorted(os.listdir(".")) == ["notes.txt", "sub"]


def test_single_file_outputs_replace_only_their_own_files(short_clip: Path, tmp_path: Path,
                                                          capsys) -> None:
    """convert / inspect --json / generate: a user's file at --out is refused (with --force
    replaced), the command's own earlier output is replaced on a rerun, the input never."""
    users = tmp_path / "mine.bvh"
    users.write_text(PLANTED)
    for argv in (["convert", str(short_clip), "--out", str(users)],
                 ["inspect", str(short_clip), "--json", str(users)],
                 ["generate", "--scene", "office", "--out", str(users)]):
        assert main(argv) == 2, argv
        assert io.MSG_OUT_NOT_OURS.format(path=users) in _one_line(capsys)
        assert users.read_text() == PLANTED
    out = tmp_path / "conv" / "walk.bvh"
    for _ in range(2):  # the second run replaces its own file
        assert main(["convert", str(short_clip), "--out", str(out), "--fps", "60"]) == 0
    assert out.read_text().count("\n") > 60
    rep = tmp_path / "conv" / "report.json"
    assert main(["inspect", str(short_clip), "--json", str(rep)]) == 0
    assert json.loads(rep.read_text())
    assert main(["convert", str(short_clip), "--out", str(users), "--force"]) == 0
    assert users.read_text().startswith("HIERARCHY")
    assert main(["convert", str(short_clip), "--out", str(short_clip), "--force"]) == 2
    assert io.MSG_OUT_IS_INPUT.format(path=short_clip) in _one_line(capsys)
    assert sorted(p.name for p in (tmp_path / "conv").iterdir()) == [
        io.MANIFEST, "report.json", "walk.bvh"]  # no temporary files left


def test_a_failing_write_keeps_the_old_file_and_leaves_no_temp(tmp_path: Path) -> None:
    p = tmp_path / "table.csv"
    io.write_text(p, "old\n")
    with pytest.raises(RuntimeError), io.atomic_path(p) as tmp:
        tmp.write_text("half a ne")
        raise RuntimeError("killed mid-write")
    assert p.read_text() == "old\n" and os.listdir(tmp_path) == ["table.csv"]


def test_staged_outputs_change_all_files_or_none(tmp_path: Path) -> None:
    od = io.OutputDir.claim(tmp_path / "o", "adapt")
    with od.stage():
        od.write_text("a.txt", "1")
        od.write_text("b.txt", "1")
    with pytest.raises(ValueError), od.stage():
        od.write_text("a.txt", "2")
        raise ValueError("the second file failed")
    assert (od.root / "a.txt").read_text() == "1" and (od.root / "b.txt").read_text() == "1"
    assert sorted(os.listdir(od.root)) == [io.MANIFEST, "a.txt", "b.txt"]


def test_stale_temp_files_of_dead_writers_only_are_removed(tmp_path: Path) -> None:
    import subprocess
    import sys

    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)
    stale = tmp_path / f".x.json.{dead}-0123abcd.tmp"
    live = tmp_path / f".y.json.{os.getpid()}-0123abcd.tmp"
    user = tmp_path / ".my.tmp"
    for p in (stale, live, user):
        p.write_text("x")
    assert io.remove_stale_temps(tmp_path) == 1
    assert not stale.exists() and live.exists() and user.exists()
