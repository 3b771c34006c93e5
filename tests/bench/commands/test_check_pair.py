"""``avatar-bench check-pair``: exit 0 on the shipped pairs, 1 on a folded or ill-posed pair."""

from __future__ import annotations

import importlib.util
import re
import shutil
from pathlib import Path

import pytest

from bench.cli import main

pytestmark = pytest.mark.skipif(importlib.util.find_spec("mjcf_scenes.loader") is None,
                                reason="mjcf_scenes.loader not written yet")

PAIRS = ("office", "lounge", "corridor")


@pytest.mark.parametrize("name", PAIRS)
def test_shipped_pairs_pass(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    from mjcf_scenes.loader import load_pair

    assert main(["check-pair", name, "--grid", "0.1"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:-2]}
    pair = load_pair(name)
    assert set(rows) == {"floor", *pair.object_names}
    for key, cols in rows.items():
        n_cp = len(pair.control_point_pairs(key)[0])
        assert int(cols[1]) == n_cp and float(cols[3]) > 0.0 and float(cols[5]) == 0.0
    assert out.splitlines()[-1].startswith("OK")


def test_pair_dir_and_other_methods(capsys: pytest.CaptureFixture[str]) -> None:
    from mjcf_scenes.loader import pair_dir

    d = str(pair_dir("office"))
    assert main(["check-pair", d, "--method", "affine", "--grid", "0.15"]) == 0
    assert main(["check-pair", d, "--method", "naive", "--grid", "0.15"]) == 0
    out = capsys.readouterr().out
    # the naive copy is its own inverse and has det J = 1 everywhere
    naive = out.split("method naive")[1].splitlines()[2:-2]
    for line in naive:
        cols = line.split()
        assert float(cols[3]) == 1.0 and float(cols[4]) == 1.0 and float(cols[-2]) == 0.0


def swap_sites(xml: Path, a: str, b: str) -> None:
    """Swap the pos attributes of two sites in an MJCF file (both must be given by pos)."""
    text = xml.read_text()
    pos = {}
    for name in (a, b):
        m = re.search(rf'<site name="{re.escape(name)}" pos="([^"]*)"', text)
        assert m, f"{xml}: site {name} with a pos attribute not found"
        pos[name] = m.group(1)
    for name, other in ((a, b), (b, a)):
        text = text.replace(f'<site name="{name}" pos="{pos[name]}"',
                            f'<site name="{name}" pos="@@{pos[other]}"')
    xml.write_text(text.replace('pos="@@', 'pos="'))


def test_swapped_floor_control_points_fail(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from mjcf_scenes.loader import pair_dir

    d = tmp_path / "office_swapped"
    shutil.copytree(pair_dir("office"), d)
    swap_sites(d / "remote.xml", "cp.floor.0", "cp.floor.1")  # two room corners cross
    assert main(["check-pair", str(d), "--grid", "0.1"]) == 1
    out = capsys.readouterr().out
    assert "FAIL: floor: fold-over" in out
    floor = next(line for line in out.splitlines() if line.startswith("floor"))
    assert float(floor.split()[3]) < 0.0 and float(floor.split()[5]) > 0.0


def test_condition_bound_fails(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check-pair", "corridor", "--grid", "0.2", "--max-cond", "100"]) == 1
    assert "condition number" in capsys.readouterr().out


def test_unknown_pair_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check-pair", "no_such_pair_here"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("avatar-bench check-pair: error:") and "\n" not in err
