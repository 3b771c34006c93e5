"""End-to-end CLI behaviour: adapt and demo write what they promise, fail cleanly on bad input."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main

REQUIRED_BLOCK = (
    "penetration_furniture_max_m", "penetration_furniture_mean_m", "penetration_floor_max_m",
    "float_mean_m", "skate_mm", "skate_ratio", "contact_precision", "contact_recall",
    "contact_error_mean_m", "locomotion_collision_frames", "jerk_mean", "step_length_mean_m",
)


def test_every_command_has_help(capsys):
    from bench.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert {"demo", "adapt", "render", "perf", "check-pair", "generate", "sweep", "gate"} <= set(
        sub.choices)
    for name, p in sub.choices.items():
        text = p.format_help()
        assert "usage:" in text and len(text) > 40, name


def test_python_m_bench_is_the_same_cli():
    r = subprocess.run([sys.executable, "-m", "bench", "--help"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "adapt" in r.stdout and "demo" in r.stdout


def test_adapt_corridor_tps_clears_affine_collides(cmu_dir: Path, tmp_path: Path, capsys):
    """Paper Fig. 13 as a bench measurement on a real walk: TPS passes the gap, affine hits."""
    frames = {}
    for method in ("tps", "affine"):
        out = tmp_path / method
        assert main(["adapt", "--motion", str(cmu_dir / "08_01.bvh"), "--pair", "corridor",
                     "--method", method, "--out", str(out)]) == 0
        for f in ("avatar.bvh", "metrics.json", "frames.csv", "paths.png"):
            assert (out / f).stat().st_size > 100, f
        m = json.loads((out / "metrics.json").read_text())
        # 278 file frames less the T-pose (frame 0) and the 3 frames that blend out of it
        assert m["method"] == method and m["frames"] == 274 and m["fps"] == pytest.approx(120)
        assert m["clip_notes"]["first_file_frame"] == 4
        for block in ("avatar", "user"):
            assert set(REQUIRED_BLOCK) <= set(m[block]), block
        assert m["adapter_ms_median"] > 0 and m["adapter_ms_p99"] >= m["adapter_ms_median"]
        assert m["user"]["locomotion_collision_frames"] == 0
        frames[method] = m["avatar"]["locomotion_collision_frames"]
    assert frames["tps"] == 0
    assert frames["affine"] > 10


def test_adapt_output_round_trips(cmu_dir: Path, tmp_path: Path):
    from adapter.motion.bvh import read_bvh

    out = tmp_path / "o"
    assert main(["adapt", "--motion", str(cmu_dir / "09_01.bvh"), "--pair", "corridor",
                 "--out", str(out)]) == 0
    avatar = read_bvh(out / "avatar.bvh")
    m = json.loads((out / "metrics.json").read_text())
    # file frames from first_file_frame on, adapted one to one (T-pose and blend-in dropped);
    # avatar.bvh lines up with the input: the dropped frames are the first adapted pose
    lead = m["clip_notes"]["first_file_frame"]
    assert m["frames"] == 149 - lead and len(avatar) == 149
    assert m["avatar_bvh"]["filled_leading_frames"] == lead and m["avatar_bvh"]["lines_up"]
    assert avatar.skeleton.names == read_bvh(cmu_dir / "09_01.bvh").skeleton.names
    np.testing.assert_allclose(avatar.root_pos[:lead], avatar.root_pos[[lead] * lead])
    rows = (out / "frames.csv").read_text().splitlines()
    assert len(rows) == m["frames"] + 1 and rows[0].startswith("frame,time_s")
    assert "importance_root" in rows[0] and "adapter_ms" in rows[0]
    # contents: the written avatar is the adapter's output on the same clip, frame by frame,
    # and frames.csv holds its per-frame diagnostics
    import csv

    from adapter.adapter import Adapter
    from adapter.motion.roles import roles_for
    from bench.pipeline import load_clip, load_pair_arg, place_clip

    pair = load_pair_arg("corridor")
    clip = place_clip(load_clip(str(cmu_dir / "09_01.bvh")), pair, "auto")
    roles = roles_for(clip.motion.skeleton)
    want, diags = Adapter(pair, clip.motion.skeleton, roles).run(clip.adapter_input,
                                                                 return_diagnostics=True)
    assert avatar.fps == pytest.approx(want.fps) and m["fps"] == pytest.approx(want.fps)
    # (the file frames before first_file_frame are the filled lead)
    assert np.abs(avatar.positions()[lead:] - want.positions()).max() < 1e-4  # m, BVH text
    assert len(want) == m["frames"]
    table = list(csv.DictReader(rows))
    for i in (0, len(table) // 2, len(table) - 1):
        r, d = table[i], diags[i]
        assert int(r["frame"]) == i and float(r["time_s"]) == pytest.approx(i / want.fps,
                                                                            abs=1e-4)
        for k, name in enumerate(("root", "lhand", "rhand", "lfoot", "rfoot")):
            assert float(r[f"importance_{name}"]) == pytest.approx(d.importance[k], rel=1e-5,
                                                                   abs=1e-9)
        assert r["closest_object"] == (d.closest_object or "")
        assert float(r["adapter_ms"]) > 0


def _bad_bvh(tmp_path: Path, cmu_dir: Path) -> Path:
    src = (cmu_dir / "09_01.bvh").read_text().splitlines()
    i = next(k for k, ln in enumerate(src) if ln.startswith("Frame Time")) + 5
    src[i] = " ".join(src[i].split()[:-3])  # a motion line three values short
    p = tmp_path / "broken.bvh"
    p.write_text("\n".join(src) + "\n")
    return p


def test_adapt_malformed_bvh_fails_with_one_line_and_no_output(cmu_dir, tmp_path, capsys):
    out = tmp_path / "never"
    rc = main(["adapt", "--motion", str(_bad_bvh(tmp_path, cmu_dir)), "--pair", "corridor",
               "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "broken.bvh:" in err[0] and "frame" in err[0]
    assert not out.exists()
    assert not any(p.name.startswith(".never") for p in tmp_path.iterdir())


def test_adapt_bad_pair_fails_with_one_line_and_no_output(cmu_dir, tmp_path, capsys):
    from mjcf_scenes.loader import pair_dir

    bad = tmp_path / "pair"
    shutil.copytree(pair_dir("office"), bad)
    remote = (bad / "remote.xml").read_text().replace('name="chair_2"', 'name="chair_9"', 1)
    (bad / "remote.xml").write_text(remote)
    out = tmp_path / "never"
    rc = main(["adapt", "--motion", str(cmu_dir / "09_01.bvh"), "--pair", str(bad),
               "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "chair_" in err[0]
    assert not out.exists()


def test_adapt_missing_motion_is_a_clear_error(tmp_path, capsys):
    rc = main(["adapt", "--motion", str(tmp_path / "nope.bvh"), "--pair", "office",
               "--out", str(tmp_path / "o")])
    assert rc == 2 and "no such motion file" in capsys.readouterr().err


def test_demo_runs_three_methods(tmp_path: Path, capsys):
    """Also: README's demo table is what `demo` prints on the installed MuJoCo (printed
    precision), so a stale number fails CI; and a rerun agrees with itself (--check-against)."""
    from bench.evaluation.tables import compare_summaries, format_markdown, readme_table

    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--markdown"]) == 0
    text = capsys.readouterr().out
    assert "tps" in text and "affine" in text and "naive" in text and "contact recall" in text
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"tps", "affine", "naive"}
    for m in ("tps", "affine", "naive"):
        assert (out / m / "avatar.bvh").exists() and (out / m / "paths.png").exists()
    # the paper's method keeps the user's contacts in the remote room; the naive copy loses them
    assert summary["tps"]["avatar"]["contact_recall"] > summary["naive"]["avatar"]["contact_recall"]
    fresh = format_markdown(summary)
    assert fresh in text
    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    assert readme_table(readme) == fresh, ("README's demo table is stale; paste the table of "
                                           "`avatar-bench demo --markdown`:\n" + fresh)
    assert compare_summaries(summary, summary) == []
    shifted = json.loads(json.dumps(summary))
    shifted["affine"]["avatar"]["penetration_furniture_max_m"] += 0.0015
    shifted["naive"]["user"]["contact_recall"] = None
    bad = compare_summaries(summary, shifted)
    assert len(bad) == 2 and "penetration_furniture_max_m" in bad[0] + bad[1]


def test_perf_benchmark_runs_and_writes_its_keys(cmu_dir, tmp_path, capsys):
    """The benchmark itself must keep working (its figures go in README); no timing asserted."""
    out = tmp_path / "perf.json"
    assert main(["perf", "--json", str(out), "--stream-frames", "300", "--objects", "12",
                 "--sweep-workers", "0"]) == 0  # the sweep: tests/bench/perf
    d = json.loads(out.read_text())
    for k in ("adapter_ms_median", "adapter_ms_p99", "lower_bound_ms_median", "first_step_ms",
              "objects_12_ratio", "adapter_cpu_ms_median", "adapter_over_lower_bound",
              "stream_ms_p99_over_median", "stream_cpu_ms_p99_over_median"):
        assert d[k] > 0
    assert math.isclose(d["adapter_over_lower_bound"],
                        d["adapter_ms_median"] / d["lower_bound_ms_median"])
    assert d["adapter_cpu_ms_p99"] >= d["adapter_cpu_ms_median"]
    assert d["stream"]["stream_frames"] == 300 and "stream_rss_growth_mb" in d
    assert d["objects"]["objects_12_ms_median"] > 0
    assert d["adapter_ms_p99"] >= d["adapter_ms_median"]
    assert d["walk"]["frames"] > 200 and d["fk"]["fk_numba_one_frame_us"] > 0
    assert "p99" in capsys.readouterr().out


def test_adapt_keeps_streaming_through_nan_frames(cmu_dir, tmp_path, capsys):
    """A file with NaN values in some frames: the stream keeps running, the adapter holds the
    last good pose on those frames and flags them, and the clip's anomaly names the frames."""
    lines = (cmu_dir / "09_01.bvh").read_text().splitlines()
    first = next(k for k, ln in enumerate(lines) if ln.startswith("Frame Time")) + 1
    for f in (60, 61, 62):  # file frames 60-62
        vals = lines[first + f].split()
        vals[10] = "nan"
        lines[first + f] = " ".join(vals)
    clip = tmp_path / "nan.bvh"
    clip.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o"
    assert main(["adapt", "--motion", str(clip), "--pair", "corridor", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "nan" in printed and "60-62" in printed
    m = json.loads((out / "metrics.json").read_text())
    assert m["clip_notes"]["nan_frames"] == 3
    rows = (out / "frames.csv").read_text().splitlines()
    head = rows[0].split(",")
    flags = [r.split(",")[head.index("flags")] for r in rows[1:]]
    held = [i for i, f in enumerate(flags) if "held" in f]
    first_frame = m["clip_notes"]["first_file_frame"]
    assert held == [60 - first_frame, 61 - first_frame, 62 - first_frame]
    from adapter.motion.bvh import read_bvh

    avatar = read_bvh(out / "avatar.bvh")
    assert np.isfinite(avatar.positions()).all()
    i = held[0] + m["avatar_bvh"]["filled_leading_frames"]  # avatar.bvh row = file frame
    assert i == 60
    np.testing.assert_allclose(avatar.root_pos[i:i + 3], avatar.root_pos[[i - 1] * 3], atol=1e-6)


def test_version_names_the_package_and_its_engines(capsys) -> None:
    import mujoco

    from bench.cli import main

    assert main(["--version"]) == 0  # argparse's exit, returned as the exit code
    out = capsys.readouterr().out.strip()
    assert out.startswith("avatar-bench ") and f"mujoco {mujoco.__version__}" in out


def test_first_run_says_kernels_compile_and_quiet_silences_it(monkeypatch, capsys) -> None:
    import argparse

    from bench import cli

    monkeypatch.setattr(cli, "kernels_to_compile", lambda: ["adapter.kinematics.fk_into"])
    monkeypatch.setattr(cli, "NOTICE_DELAY_S", 0.0)
    cli._announce_compilation(argparse.Namespace(command="demo", quiet=False)).join(5)
    assert "compiling kernels (first run only" in capsys.readouterr().err
    # a run that ends (bad input) before the delay prints nothing but its error
    monkeypatch.setattr(cli, "NOTICE_DELAY_S", 30.0)
    cli._announce_compilation(argparse.Namespace(command="demo", quiet=False)).cancel()
    assert capsys.readouterr().err == ""
    cli._announce_compilation(argparse.Namespace(command="demo", quiet=True))
    cli._announce_compilation(argparse.Namespace(command="gate", quiet=False))  # not a long one
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(cli, "kernels_to_compile", lambda: [])
    cli._announce_compilation(argparse.Namespace(command="demo", quiet=False))
    assert capsys.readouterr().err == ""


def test_quiet_disables_progress_bars_in_process(monkeypatch, capsys) -> None:
    import tqdm as tqdm_module

    from bench import cli

    monkeypatch.setattr(tqdm_module.tqdm, "__init__", tqdm_module.tqdm.__init__)  # restored after
    monkeypatch.setenv("TQDM_DISABLE", "0")
    cli._silence_progress_bars()
    for _ in tqdm_module.tqdm(range(3), desc="should-not-show"):
        pass
    assert "should-not-show" not in capsys.readouterr().err
