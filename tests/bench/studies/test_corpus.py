"""avatar-bench corpus: a small folder of real CMU clips (Daz BVH, MotionBuilder BVH, ASF/AMC,
a broken file) through the CLI; one row per clip x method, error rows that do not stop the run,
the 75_20 foot flip in the anomalies, and numbers equal to adapt_clip run directly."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from bench.cli import main
from bench.errors import BenchError
from bench.studies.corpus import (
    ClipJob,
    compact_anomaly,
    find_clips,
    format_markdown,
    resolve_pair,
    run_corpus,
    stored_rows,
)

TIMING = ("adapter_ms_median", "adapter_ms_p99", "adapter_cpu_ms_median", "adapter_cpu_ms_p99")


def _truncated_amc(src: Path, dst: Path, frames: int) -> None:
    """Copy an AMC keeping its header and the first ``frames`` frames."""
    out = []
    for line in src.read_text().splitlines(keepends=True):
        if line.strip() == str(frames + 1):
            break
        out.append(line)
    dst.write_text("".join(out))


@pytest.fixture(scope="module")
def corpus(cmu_dir: Path, tmp_path_factory) -> tuple[Path, Path, list[dict]]:
    data = tmp_path_factory.mktemp("clips")
    for name in ("09_01.bvh", "75_20.bvh", "16.asf", "16_19.amc"):
        os.symlink(cmu_dir / name, data / name)
    _truncated_amc(cmu_dir / "16_19.amc", data / "17_01.amc", 20)  # no 17.asf beside it
    (data / "broken.bvh").write_text("HIERARCHY\nROOT hip\n{\n  OFFSET 0 0\n")
    (data / "README.md").write_text("not a clip\n")
    out = tmp_path_factory.mktemp("out") / "corpus"
    rc = main(["corpus", "--data", str(data), "--pair", "corridor", "--methods", "tps",
               "--workers", "1", "--no-progress", "--out", str(out)])
    assert rc == 0
    rows = json.loads((out / "corpus.json").read_text())["rows"]
    return data, out, rows


def _by_clip(rows: list[dict]) -> dict[str, dict]:
    return {r["clip"]: r for r in rows}


def test_find_clips_skips_non_motion_files(corpus) -> None:
    data, _, _ = corpus
    assert [p.name for p in find_clips(data)] == [
        "09_01.bvh", "16_19.amc", "17_01.amc", "75_20.bvh", "broken.bvh"]
    with pytest.raises(BenchError, match="no .bvh or .amc"):
        find_clips(data / "..")  # the tmp root holds folders only


def test_one_row_per_clip_and_method_with_error_rows(corpus) -> None:
    _, out, rows = corpus
    assert [(r["clip"], r["method"]) for r in rows] == [
        ("09_01", "tps"), ("16_19", "tps"), ("17_01", "tps"), ("75_20", "tps"), ("broken", "tps")]
    r = _by_clip(rows)
    assert r["09_01"]["status"] == "ok" and r["09_01"]["flavour"] == "Daz BVH"
    assert r["75_20"]["status"] == "ok" and r["75_20"]["flavour"] == "MotionBuilder BVH"
    assert r["16_19"]["status"] == "ok" and r["16_19"]["flavour"] == "ASF-AMC"
    assert r["16_19"]["frames"] == 410 and r["16_19"]["fps"] == 120.0
    assert r["09_01"]["frames"] == 145  # 149 file frames, T-pose and 3 blend-in frames dropped
    for bad, what in (("broken", "broken.bvh"), ("17_01", "--asf")):
        assert r[bad]["status"] == "error" and what in r[bad]["error"]
        assert "\n" not in r[bad]["error"]
    # every row is in the csv and the markdown has one line per clip
    csv_lines = (out / "corpus.csv").read_text().strip().splitlines()
    assert len(csv_lines) == 1 + len(rows)
    text = (out / "corpus.md").read_text()
    md, _, summary = text.partition("\n\nPer method over the clips")
    md = md.strip().splitlines()
    assert len(md) == 2 + 5 and md[-1].startswith("| broken |") and "**error**" in md[-1]
    # caption, blank, header, rule, the user, one line per method
    assert len(summary.strip().splitlines()) == 5 + len({r["method"] for r in rows})


def test_anomalies_name_the_75_20_foot_flip(corpus) -> None:
    _, out, rows = corpus
    r = _by_clip(rows)
    assert "flip LeftFoot 38-92" in r["75_20"]["anomalies"]
    assert "flip RightFoot 38-92" in r["75_20"]["anomalies"]
    assert r["09_01"]["anomalies"] == ""
    line = next(ln for ln in (out / "corpus.md").read_text().splitlines()
                if ln.startswith("| 75_20 |"))
    assert "flip LeftFoot 38-92" in line


def test_pairs_placement_and_fit(corpus) -> None:
    """09_01 (a run) is placed in the corridor; 75_20 (a sit) gets a fitted pair with a chair;
    16_19 (a 90-degree turn, outside the corridor as captured) is moved into it: a rigid move
    that passes through no furniture is accepted, a 15 cm clearance is only a preference."""
    _, out, rows = corpus
    r = _by_clip(rows)
    assert r["09_01"]["pair"] == "corridor" and r["09_01"]["placement"].startswith("yaw ")
    assert r["75_20"]["pair"] == "fitted" and r["75_20"]["placement"] == "none"
    assert "chair_1 (chair" in r["75_20"]["notes"]
    assert (out / "pairs" / "75_20" / "local.xml").exists()
    assert r["16_19"]["pair"] == "corridor" and r["16_19"]["placement"].startswith("yaw ")
    assert "no placement" not in r["16_19"]["notes"]


def _same_numbers(row: dict, metrics: dict) -> None:
    n = 0
    for side in ("avatar", "user"):
        for k, v in metrics[side].items():
            if k in TIMING or not isinstance(v, int | float):
                continue
            got = row[f"{side}_{k}"]
            assert (math.isnan(v) and math.isnan(got)) or got == pytest.approx(v, abs=1e-12), (
                side, k)
            n += 1
    assert n >= 20


def test_metrics_equal_adapt_clip_run_directly(corpus) -> None:
    from bench.pipeline import LoadedClip, adapt_clip, load_clip, load_pair_arg, place_clip
    from bench.spaces.fit_scene import fit_scene, write_pair
    from mjcf_scenes.loader import load_pair

    data, out, rows = corpus
    r = _by_clip(rows)
    pair = load_pair_arg("corridor")
    clip = place_clip(load_clip(data / "09_01.bvh"), pair, "auto")
    direct = adapt_clip(pair, clip, method="tps").metrics
    _same_numbers(r["09_01"], direct)
    assert r["09_01"]["frames"] == direct["frames"]
    assert r["09_01"]["avatar_penetration_furniture_max_m"] == 0.0  # tps keeps out of cabinets

    # the fitted sit: the same fit, written and loaded as a pair folder, adapted directly
    loaded = load_clip(data / "75_20.bvh")
    fit = fit_scene(loaded.motion)
    d = out.parent / "direct_75_20"
    write_pair(fit, d / "local.xml")
    direct = adapt_clip(load_pair(d), LoadedClip(fit.motion, fit.labels(), "75_20"),
                        method="tps").metrics
    _same_numbers(r["75_20"], direct)


def test_rerun_resumes_and_settings_change_recomputes(corpus, tmp_path) -> None:
    data, out, rows = corpus

    def boom(job: ClipJob) -> list[dict]:
        raise AssertionError(f"{job.name} recomputed")

    again = run_corpus(data, "corridor", out, methods=("tps",), workers=1, progress=False,
                       clip_fn=boom)
    assert again == rows
    job = ClipJob(str((data / "09_01.bvh").resolve()), resolve_pair("corridor"), ("tps",),
                  "auto", str(out.resolve()))
    assert stored_rows(out, job) == [r for r in rows if r["clip"] == "09_01"]
    other = ClipJob(job.path, job.pair, ("tps", "naive"), job.fit, job.out)
    assert stored_rows(out, other) is None  # other methods: not the stored result
    with pytest.raises(AssertionError, match="recomputed"):
        run_corpus(data, "corridor", out, methods=("tps", "naive"), workers=1, progress=False,
                   clip_fn=boom)


def test_bad_pair_fails_once(tmp_path, monkeypatch) -> None:
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "a.bvh").write_text("x")
    with pytest.raises(BenchError, match="--pair no_such_pair: neither a folder"):
        run_corpus(tmp_path / "d", "no_such_pair", tmp_path / "o", progress=False)
    # an output folder named like a shipped pair does not shadow the shipped pair
    (tmp_path / "corridor").mkdir()
    monkeypatch.chdir(tmp_path)
    rows = run_corpus(tmp_path / "d", "corridor", tmp_path / "o", methods=("tps",),
                      workers=1, progress=False, clip_fn=_fake)
    assert rows[0]["clip"] == "a"


def _fake(job: ClipJob) -> list[dict]:
    n = len(Path(job.path).read_bytes()) % 97
    assert (Path(job.pair) / "local.xml").exists()  # resolved to a pair folder
    return [{"clip": job.name, "method": m, "status": "ok", "error": "", "pair": "p",
             "frames": n, "fps": 30.0, "avatar_skate_ratio": n / 100.0} for m in job.methods]


def test_process_pool_gives_the_serial_table(tmp_path) -> None:
    data = tmp_path / "d"
    data.mkdir()
    for k in range(5):
        (data / f"{k:02d}_01.bvh").write_text("x" * (10 + 13 * k))
    serial = run_corpus(data, "corridor", tmp_path / "a", methods=("naive", "tps"), workers=1,
                        progress=False, clip_fn=_fake)
    pooled = run_corpus(data, "corridor", tmp_path / "b", methods=("naive", "tps"), workers=2,
                        progress=False, clip_fn=_fake)
    assert pooled == serial
    assert [(r["clip"], r["method"]) for r in serial][:3] == [
        ("00_01", "naive"), ("00_01", "tps"), ("01_01", "naive")]
    assert (tmp_path / "a" / "corpus.md").read_text() == (tmp_path / "b" / "corpus.md").read_text()


def test_markdown_cells_and_compact_anomaly() -> None:
    assert compact_anomaly("flip LeftFoot frames 38-92 local rotation jumps 127 deg") == \
        "flip LeftFoot 38-92"
    assert compact_anomaly("odd  text") == "odd text"
    row = {"clip": "c", "flavour": "Daz BVH", "frames": 10, "fps": 120.0, "pair": "office",
           "placement": "none", "anomalies": "", "status": "ok", "error": "",
           "user_locomotion_collision_frames": 0.0, "user_penetration_furniture_max_m": 0.0,
           "user_skate_ratio": 0.05, "user_contact_recall": 1.0, "adapter_ms_median": 0.5,
           "adapter_cpu_ms_median": 0.25}
    rows = [dict(row, method="tps", avatar_locomotion_collision_frames=3.0,
                 avatar_penetration_furniture_max_m=0.021, avatar_skate_ratio=0.1,
                 avatar_contact_recall=0.5),
            dict(row, method="naive", avatar_locomotion_collision_frames=7.0,
                 avatar_penetration_furniture_max_m=0.2, avatar_skate_ratio=0.2,
                 avatar_contact_recall=float("nan"))]
    md = format_markdown(rows, ("tps", "naive"))
    line = md.splitlines()[-1]
    assert "| 0 · 3 / 7 |" in line and "| 0.0 · 2.1 / 20.0 |" in line
    assert "| 1.00 · 0.50 / n/a |" in line and line.endswith("| - |")
    assert "| 0.25 / 0.25 |" in line  # the CPU time per frame, not the wall clock's 0.5


def test_placement_cell_of_a_clip_kept_as_captured() -> None:
    """A clip that fits the room as captured (02_01 in the corridor) is a row, not a KeyError."""
    from bench.studies.corpus import _placement

    assert _placement({"placement": {"moved": False, "reason": "fits as captured"}}) == \
        "as captured"
    assert _placement({"placement": {"moved": True, "yaw_deg": 89.6, "shift_m": [4.0, -0.004],
                                     "reason": "x"}}) == "yaw +90 deg, shift (+4.00, -0.00) m"
    assert _placement({}) == "none"
