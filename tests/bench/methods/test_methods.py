"""The method protocol: one registry, plugins through the CLI, broken plugins held and flagged."""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from bench.methods import (
    DEFAULT_METHODS,
    ENTRY_POINT_GROUP,
    MethodError,
    add_method_arguments,
    methods_from_args,
    parse_method,
    parse_method_list,
    registered,
    run_method,
)

REPO = Path(__file__).resolve().parents[3]
DATA = Path(__file__).resolve().parent / "data"


def _bench(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(DATA)]))
    # -q: no notices (the first run's "compiling kernels" line), so stderr holds only the faults
    return subprocess.run([sys.executable, "-m", "bench", *args, "-q"], capture_output=True,
                          text=True, timeout=300, cwd=cwd, env=env)


def _frames_flags(path: Path) -> list[str]:
    with open(path, newline="") as f:
        return [row["flags"] for row in csv.DictReader(f)]


@pytest.fixture(scope="module")
def walk(cmu_dir):
    from bench.pipeline import load_clip, load_pair_arg, place_clip

    pair = load_pair_arg("office")
    clip = place_clip(load_clip(cmu_dir / "09_05.bvh"), pair, "auto")
    return clip, pair


def test_builtins_are_registered_as_entry_points_in_pyproject():
    table = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["entry-points"]
    group = table[ENTRY_POINT_GROUP]
    assert {"tps", "affine", "naive", "mink"} <= set(group)
    assert all(registered()[k] == v for k, v in group.items())
    assert DEFAULT_METHODS == ("tps", "affine", "naive")
    for name in ("tps", "affine", "naive"):
        assert parse_method(name).target == f"bench.methods.builtin:{name}"


def test_a_name_that_is_no_method_is_one_line_naming_the_choices():
    with pytest.raises(MethodError, match=r"--method 'tsp': unknown method; registered: "
                                          r"affine, mink, naive, tps"):
        parse_method("tsp")
    with pytest.raises(MethodError, match="expected MODULE:NAME"):
        parse_method("mymod:")
    assert parse_method_list(["tps,mymod:factory", "tps"]) == ("tps", "mymod:factory")


def test_unknown_method_on_the_cli_exits_2_with_one_line(tmp_path):
    r = _bench("adapt", "--motion", "default", "--pair", "office", "--method", "tsp",
               "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "unknown method" in r.stderr
    assert "Traceback" not in r.stderr


def test_example_plugin_through_the_cli(walk, cmu_dir, tmp_path):
    """``--method mymod:factory`` from PYTHONPATH: the avatar root is F_P of the user's (height
    kept) and its rotations are the user's, and tables and files carry the method string."""
    from adapter.mapping.space import SpaceMapping
    from adapter.motion.bvh import read_bvh

    clip, pair = walk
    out = tmp_path / "adapt"
    r = _bench("adapt", "--motion", str(cmu_dir / "09_05.bvh"), "--pair", "office", "--method",
               "mymod:factory", "--no-physics", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "mymod:factory" in r.stdout and r.stderr.strip() == ""
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["method"] == "mymod:factory" and metrics["method_fault_frames"] == 0
    assert metrics["avatar"]["root_onset_distance_m"] is None  # no F_P targets given: n/a (null)
    avatar = read_bvh(out / "avatar.bvh")
    lead = metrics["avatar_bvh"]["filled_leading_frames"]  # avatar.bvh lines up with the file
    assert len(avatar) == lead + len(clip.motion) == metrics["avatar_bvh"]["input_frames"]
    avatar = avatar.slice(lead)
    user = clip.motion
    assert len(avatar) == len(user)
    want = SpaceMapping.from_pair(pair, "tps").floor.map(user.root_pos)
    assert np.abs(avatar.root_pos - want).max() < 1e-4  # metres; BVH text keeps ~1e-6 m
    assert np.abs(avatar.root_pos[:, 2] - user.root_pos[:, 2]).max() < 1e-4
    dot = np.abs(np.einsum("fjk,fjk->fj", avatar.rotations, user.rotations))
    assert np.degrees(2 * np.arccos(np.clip(dot, 0, 1))).max() < 0.01
    assert set(_frames_flags(out / "frames.csv")) == {""}


@pytest.mark.parametrize("name, flag", [("raises", "method_error"),
                                        ("wrong_shape", "bad_output"),
                                        ("nan", "nonfinite_output")])
def test_a_broken_plugin_gives_one_line_and_a_held_flagged_stream(walk, monkeypatch, name, flag):
    """Frames 5-7 break the protocol: one line names the method and frame 5, those frames hold
    frame 4's pose with the flags, and frame 8 is the plugin's again (the stream went on)."""
    from bench.pipeline import adapt_clip

    monkeypatch.syspath_prepend(str(DATA))
    clip, pair = walk
    method = f"broken_plugins:{name}"
    res = adapt_clip(pair, clip, method=method)
    lines = res.metrics["method_faults"]
    assert len(lines) == 1
    assert lines[0].startswith(f"method {method}: frame 5: ") and "(3 frames in all)" in lines[0]
    assert f"'{flag}'" in lines[0]
    assert res.metrics["method_fault_frames"] == 3
    flags = list(res.per_frame["flags"])
    assert flags[5:8] == [f"{flag};held"] * 3 and set(flags[:5] + flags[8:]) == {""}
    av, user = res.avatar, clip.adapter_input
    for i in (5, 6, 7):
        np.testing.assert_array_equal(av.root_pos[i], av.root_pos[4])
        np.testing.assert_array_equal(av.rotations[i], av.rotations[4])
    np.testing.assert_array_equal(av.root_pos[8], user.root_pos[8])
    assert np.isfinite(res.metrics["avatar"]["penetration_furniture_max_m"])


def test_a_plugin_that_cannot_be_imported_holds_every_frame(cmu_dir, tmp_path):
    out = tmp_path / "adapt"
    r = _bench("adapt", "--motion", str(cmu_dir / "09_05.bvh"), "--pair", "office", "--method",
               "broken_import:factory", "--no-physics", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in r.stderr
    assert err[0].startswith("avatar-bench adapt: method broken_import:factory: frame 0: cannot "
                             "import module broken_import (ModuleNotFoundError")
    flags = _frames_flags(out / "frames.csv")
    assert set(flags) == {"method_unavailable;held;no_good_frame"}
    assert json.loads((out / "metrics.json").read_text())["method_fault_frames"] == len(flags)


def test_a_factory_that_raises_is_unavailable_not_a_crash(walk):
    clip, pair = walk
    short = clip.motion.slice(0, 10)
    run = run_method("bench.methods.registry:parse_method", pair, short, None)
    assert run.fault_frames == 10 and len(run.faults) == 1
    assert "frame 0: building it raised" in run.faults[0]
    assert all(f.flags == ("method_unavailable", "held", "no_good_frame") for f in run.frames)


def test_method_flags_add_or_replace_the_default() -> None:
    """--method replaces the default list, adds to an explicit --methods; both are checked."""
    p = argparse.ArgumentParser()
    add_method_arguments(p, ("tps", "affine"))
    assert methods_from_args(p.parse_args([])) == ("tps", "affine")
    assert methods_from_args(p.parse_args(["--method", "naive"])) == ("naive",)
    assert methods_from_args(p.parse_args(["--methods", "tps", "--method", "naive",
                                           "--method", "tps"])) == ("tps", "naive")
    with pytest.raises(MethodError, match="unknown method"):
        methods_from_args(p.parse_args(["--method", "tsp"]))


def test_cpu_time_is_the_step_cost_not_the_wall_clock(walk, monkeypatch):
    """Wall time counts what the step waits for (here a sleep; on a busy machine other processes'
    time slices), process CPU time only what it costs: the corpus' steady per-frame figure."""
    monkeypatch.syspath_prepend(str(DATA))
    clip, pair = walk
    short = clip.motion.slice(0, 6)
    sleeps = run_method("timing_plugins:Sleeps", pair, short, None)
    assert sleeps.fault_frames == 0
    assert sleeps.time_ms.min() >= 14.5 and np.median(sleeps.cpu_ms) < 5.0
    spins = run_method("timing_plugins:Spins", pair, short, None)
    assert spins.cpu_ms.min() >= 3.0 and (spins.time_ms >= spins.cpu_ms - 0.5).all()
    from bench.pipeline import adapt_clip

    m = adapt_clip(pair, short, method="timing_plugins:Spins").metrics
    assert m["adapter_cpu_ms_median"] >= 3.0 and m["adapter_ms_median"] >= 3.0
