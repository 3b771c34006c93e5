"""The motion-reading flags (--unit/--up/--height/--roles) on the commands that run many clips:
sweep and corpus pass them to their workers and key their results by them (another unit is
another grid). Synthetic convention files: the walker of tests/adapter/motion/bvh_conventions
written in centimetres y-up, in millimetres z-up and as a 2.1x giant rig."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

from adapter.motion.bvh import read_bvh
from bench.cli import main
from bench.clips.load import ReadOptions
from bench.studies import corpus as corpus_mod
from bench.studies.corpus import ClipJob
from bench.studies.sweep import Cell, SweepSpec
from bench.studies.sweep_folder import MSG_OTHER_SPEC, read_results
from tests.adapter.motion.bvh_conventions import MIXAMO7, Convention, walker, write

CONV = Path(__file__).parents[2] / "adapter" / "motion" / "data" / "conventions"
#: columns that are not results (timing, ids, versions, the clip's own path and read flags)
NOT_RESULTS = ("cell_seconds", "adapter_ms", "cell_id", "clip", "read_", "version_", "seconds",
               "file")


def _same_rows(a: dict, b: dict) -> None:
    """Every result column of two rows equal (numbers within 1e-6 relative, 1e-7 absolute: the
    files print 9 significant digits)."""
    keys = {k for k in set(a) | set(b) if not k.startswith(NOT_RESULTS)
            and not re.search(r"_ms(_|$)|seconds", k)}  # wall and CPU times
    for k in sorted(keys):
        x, y = a.get(k), b.get(k)
        if isinstance(x, float) and isinstance(y, float):
            assert (math.isnan(x) and math.isnan(y)) or math.isclose(x, y, rel_tol=1e-6,
                                                                     abs_tol=1e-7), (k, x, y)
        else:
            assert x == y, (k, x, y)


def _sweep(*argv: str) -> int:
    return main(["sweep", "--pair", "office", "--workers", "1", "--no-progress", *argv])


def test_sweep_of_a_mm_z_up_file_with_unit_and_up_equals_the_cm_file(tmp_path, capsys) -> None:
    cm = tmp_path / "walk_cm.bvh"
    cm.write_text(write(walker(), Convention()))
    mm = tmp_path / "walk_mm.bvh"
    shutil.copy(CONV / "zup_millimetres.bvh", mm)
    assert _sweep("--motion", str(cm), "--out", str(tmp_path / "cm")) == 0
    assert _sweep("--motion", str(mm), "--unit", "mm", "--up", "z", "--out",
                  str(tmp_path / "mm")) == 0
    (a,), (b,) = (read_results(tmp_path / d / "results.parquet") for d in ("cm", "mm"))
    assert a["status"] == b["status"] == "ok", (a["message"], b["message"])
    assert b["read_unit"] == 0.001 and b["read_up"] == "z" and "read_unit" not in a
    _same_rows(a, b)
    spec = json.loads((tmp_path / "mm" / "sweep.json").read_text())["spec"]
    assert spec["read"] == [["unit", 0.001], ["up", "z"]]
    # another unit into the same folder is another grid: refused, nothing recomputed
    capsys.readouterr()
    assert _sweep("--motion", str(mm), "--unit", "cm", "--up", "z", "--out",
                  str(tmp_path / "mm")) == 2
    err = capsys.readouterr().err
    assert MSG_OTHER_SPEC.split(" ({diff})")[0].format(out="") in err, err
    assert 'read [["unit", 0.001], ["up", "z"]] here, [["unit", 0.01], ["up", "z"]] asked' in err


def test_cell_ids_and_grids_carry_the_reading_options() -> None:
    base = Cell("/p", "/c.bvh", clip_hash="ab")
    mm = Cell("/p", "/c.bvh", clip_hash="ab", read=ReadOptions(unit=0.001).key())
    cm = Cell("/p", "/c.bvh", clip_hash="ab", read=ReadOptions(unit=0.01).key())
    assert len({base.cell_id, mm.cell_id, cm.cell_id}) == 3
    assert base.cell_id == Cell("/p", "/c.bvh", clip_hash="ab", read=ReadOptions().key()).cell_id
    spec = SweepSpec("/p", clips=("default", "/c.bvh"), read=ReadOptions(up="z").key())
    default, clip = spec.cells()
    assert default.read == () and clip.read == (("up", "z"),)  # the generated clip is metres
    roles = ReadOptions(roles=(("spine", ("Spine", "Chest")), ("head", "Head")))
    assert ReadOptions.from_key(json.loads(json.dumps(roles.key()))) == roles


def test_corpus_of_a_giant_rig_with_height_runs_in_the_workers_as_the_normal_rig(tmp_path
                                                                                 ) -> None:
    """--height scales the 2.1x giant Mixamo rig and the normal-size rig to 90 % of the
    walker's stature: their rows (from two worker processes) are equal, and differ from the
    normal rig read as it is; another --height is another resume key."""
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(CONV / "giant_rig.bvh", data / "giant.bvh")
    normal = data / "normal.bvh"
    normal.write_text(write(walker(), Convention(names=MIXAMO7)))
    stature = 0.9 * read_bvh(normal).info.standing_height_m
    assert 1.3 < stature < 1.8
    out = tmp_path / "out"
    argv = ["corpus", "--data", str(data), "--pair", "office", "--methods", "tps", "--fit",
            "never", "--no-progress", "--workers", "2", "--height", f"{stature:.9g}", "--out",
            str(out)]
    assert main(argv) == 0
    rows = {r["clip"]: r for r in json.loads((out / "corpus.json").read_text())["rows"]}
    assert rows["giant"]["status"] == rows["normal"]["status"] == "ok", rows
    _same_rows(rows["giant"], rows["normal"])
    job = ClipJob(str((data / "giant.bvh").resolve()), corpus_mod.resolve_pair("office"), ("tps",),
                  "never", str(out.resolve()), ReadOptions(height=float(f"{stature:.9g}")).key())
    assert corpus_mod.stored_rows(out, job) == [rows["giant"]]
    (as_is,) = corpus_mod.run_clip(ClipJob(str(normal.resolve()), job.pair, ("tps",), "never"))
    user = [k for k, v in as_is.items() if k.startswith("user_") and isinstance(v, float)
            and abs(v) > 1e-6]
    assert any(abs(rows["normal"][k] / as_is[k] - 1.0) > 0.01 for k in user), user  # scaled
    taller = ClipJob(job.path, job.pair, job.methods, job.fit, job.out,
                     ReadOptions(height=1.9).key())
    assert corpus_mod.stored_rows(out, taller) is None


def test_corpus_key_has_the_content_hash_and_the_project_version(tmp_path, monkeypatch) -> None:
    clip = tmp_path / "a.bvh"
    clip.write_text(write(walker(), Convention()))
    job = ClipJob(str(clip), "/pair", ("tps",))
    k0 = job.key()
    assert ClipJob(str(clip), "/pair", ("tps",)).key() == k0  # stable
    labels = clip.with_suffix(".labels.csv")
    labels.write_text("frame,time_s,action,root,lhand,rhand,lfoot,rfoot\n")
    k1 = job.key()
    assert k1 != k0  # the labels beside the clip are read too
    labels.unlink()
    clip.write_text(clip.read_text().replace("Frame Time: 0.0333333333", "Frame Time: 0.0333"))
    assert job.key() not in (k0, k1)  # same path, other content
    k2 = job.key()
    monkeypatch.setattr(corpus_mod, "versions", lambda: {"version_package": "99.0"})
    assert job.key() != k2  # a new version recomputes
