"""More malformed inputs through the CLI (second audit), table-driven like test_malformed: the
reading flags on every command that reads motion (--unit/--up/--height/--roles), garbage inside
well-formed BVH/ASF files (1e30-degree channels, 1e300 offsets, non-UTF-8 names, a bone called
root), results tables and folders, generator scripts with values of the wrong kind. Each case:
exit code 2, one stderr line with the module's message constant, no traceback."""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest

from adapter.motion import asf as asf_mod
from adapter.motion import bvh_parse
from bench import io
from bench.cli import main
from bench.clips import load
from bench.commands import perf as perf_cmd
from bench.commands import report as report_cmd
from bench.motion_gen import script
from bench.studies import sweep_folder


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple[str, ...]  # "{d}" = the inputs folder
    expect: str  # substring of the one stderr line ("{d}" formatted too)
    rc: int = 2


ROT = bvh_parse.ROTATION_MAX_DEG


@pytest.fixture(scope="module")
def d(cmu_dir: Path, tmp_path_factory) -> Path:
    """The inputs, each a small variation of a real CMU file (or a shipped file)."""
    d = tmp_path_factory.mktemp("malformed_more")
    text = (cmu_dir / "09_01.bvh").read_text()
    lines = text.splitlines()
    ft = next(k for k, ln in enumerate(lines) if ln.startswith("Frame Time"))
    (d / "good.bvh").write_text(text)
    rows = [ln.split() for ln in lines[ft + 1:]]
    (d / "rot.bvh").write_text("\n".join(lines[:ft + 1] + [" ".join(v[:3] + ["1e30"] + v[4:])
                                                           for v in rows]) + "\n")
    i = text.index("OFFSET", text.index("JOINT"))
    (d / "offset.bvh").write_text(text[:i] + "OFFSET 1e300 0 0" + text[text.index("\n", i):])
    (d / "latin1.bvh").write_bytes(text.replace("JOINT abdomen", "JOINT abdom\udce9n", 1)
                                   .encode("utf-8", "surrogateescape"))
    (d / "dup.bvh").write_text(text.replace("JOINT head", "JOINT chest", 1))
    (d / "frames.bvh").write_text("\n".join(lines[:ft - 1] + ["Frames: -5"] + lines[ft:]) + "\n")
    (d / "empty.bvh").write_text("")
    (d / "one_joint.bvh").write_text(
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation "
        "Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 10 0\n}\n}\nMOTION\nFrames: 200\n"
        "Frame Time: 0.01\n" + "0 90 0 0 0 0\n" * 200)
    asf = (cmu_dir / "16.asf").read_text()
    (d / "rootbone.asf").write_text(re.sub(r"\blhipjoint\b", "root", asf))
    shutil.copy(cmu_dir / "16_11.amc", d / "c16.amc")
    for name, body in (("empty", ""), ("bad", "lhand = = 1"), ("unknown", 'lhandd = "x"'),
                       ("nojoint", 'lhand = "NoSuchHand"')):
        (d / f"roles_{name}.toml").write_text(body + "\n")
    (d / "roles_bytes.toml").write_bytes(b'lhand = "\xff"\n')
    (d / "roles_dir.toml").mkdir()
    (d / "header.csv").write_text("clip,status\n")
    (d / "bytes.csv").write_bytes(b"clip,status\n\xff,ok\n")
    (d / "nosweep").mkdir()
    for name, body in (("far", "to = [1e30, 0]"), ("str", 'to = "x"'), ("nan", "to = [nan, 1]"),
                       ("key", "to = [1, 1]\nspeed = 3")):
        (d / f"walk_{name}.toml").write_text(f'[[action]]\ntype = "walk"\n{body}\n')
    (d / "sit_hold.toml").write_text('[[action]]\ntype = "sit"\nobject = "chair_1"\nhold = -1\n')
    (d / "user.txt").write_text("a user's own file\n")
    return d


def _cases() -> list[Case]:
    g = "{d}/good.bvh"
    adapt = ("--pair", "office", "--no-physics", "--out", "{d}/o_adapt")
    sweep = ("sweep", "--pair", "office", "--workers", "1", "--out", "{d}/o_sweep")
    corpus = ("corpus", "--data", "{d}/nosweep", "--pair", "office", "--out", "{d}/o_corpus")
    tune = ("tune", "--objective", "docs/tune/beta_delta.toml", "--search", "beta=0.05:0.5",
            "--pair", "office", "--trials", "1", "--out", "{d}/o_tune")
    unit_range = load.MSG_UNIT_RANGE.format(value=1e300, lo=load.UNIT_RANGE_M[0],
                                            hi=load.UNIT_RANGE_M[1])
    height = load.HEIGHT_RANGE_M

    def h(flag: str, value: float) -> str:
        return load.MSG_HEIGHT.format(flag=flag, value=value, lo=height[0], hi=height[1])

    def roles_fit(clip: str) -> str:
        return load.MSG_ROLES_FIT.format(path=clip, roles="{d}/roles_nojoint.toml",
                                         error="role lhand: no joint named 'NoSuchHand'")

    def action(name: str, what: str, value: object) -> str:
        return script.MSG_ACTION_VALUE.format(where=f"{{d}}/walk_{name}.toml", k=0,
                                              type="walk", name="to", what=what, value=value)

    xy = script._XY
    return [
        # ---- the reading flags, on every command that reads motion
        Case("adapt-unit-huge", ("adapt", "--motion", g, "--unit", "1e300", *adapt), unit_range),
        Case("adapt-unit-word", ("adapt", "--motion", g, "--unit", "furlong", *adapt),
             "--unit: unit 'furlong': want auto, m, cm, mm, inch, cmu or metres per unit"),
        Case("adapt-unit-zero", ("adapt", "--motion", g, "--unit", "0", *adapt),
             "--unit: unit '0': want auto"),
        Case("adapt-height-nan", ("adapt", "--motion", g, "--height", "nan", *adapt),
             h("--height", float("nan"))),
        Case("adapt-height-zero", ("adapt", "--motion", g, "--height", "0", *adapt),
             h("--height", 0.0)),
        Case("adapt-up-x", ("adapt", "--motion", g, "--up", "x", *adapt),
             "argument --up: invalid choice: 'x'"),
        Case("adapt-roles-missing", ("adapt", "--motion", g, "--roles", "{d}/none.toml", *adapt),
             "--roles {d}/none.toml: cannot read roles file (No such file or directory)"),
        Case("adapt-roles-folder", ("adapt", "--motion", g, "--roles", "{d}/roles_dir.toml",
                                    *adapt), "roles_dir.toml: cannot read roles file"),
        Case("adapt-roles-bad-toml", ("adapt", "--motion", g, "--roles", "{d}/roles_bad.toml",
                                      *adapt), "--roles {d}/roles_bad.toml: not a TOML file"),
        Case("adapt-roles-bytes", ("adapt", "--motion", g, "--roles", "{d}/roles_bytes.toml",
                                   *adapt), "--roles {d}/roles_bytes.toml: not a TOML file"),
        Case("adapt-roles-unknown", ("adapt", "--motion", g, "--roles", "{d}/roles_unknown.toml",
                                     *adapt), "unknown role 'lhandd'"),
        Case("adapt-roles-empty", ("adapt", "--motion", g, "--roles", "{d}/roles_empty.toml",
                                   *adapt), load.MSG_ROLES_EMPTY.format(
                                       path="{d}/roles_empty.toml")),
        Case("adapt-roles-no-joint", ("adapt", "--motion", g, "--roles",
                                      "{d}/roles_nojoint.toml", *adapt), roles_fit(g)),
        Case("inspect-roles-no-joint", ("inspect", g, "--roles", "{d}/roles_nojoint.toml"),
             roles_fit(g)),
        Case("convert-roles-no-joint", ("convert", g, "--out", "{d}/o.bvh", "--roles",
                                        "{d}/roles_nojoint.toml"), roles_fit(g)),
        Case("render-body-height", ("render", "--motion", g, "--pair", "office",
                                    "--body-height", "inf", "--out", "{d}/o.mp4"),
             h("--body-height", float("inf"))),
        Case("sweep-unit", (*sweep, "--motion", g, "--unit", "-1"), "--unit: unit '-1'"),
        Case("sweep-height", (*sweep, "--motion", g, "--height", "nan"),
             h("--height", float("nan"))),
        Case("sweep-roles", (*sweep, "--motion", g, "--roles", "{d}/roles_bad.toml"),
             "--roles {d}/roles_bad.toml: not a TOML file"),
        Case("sweep-roles-no-joint", (*sweep, "--motion", g, "--roles",
                                      "{d}/roles_nojoint.toml"), roles_fit(g)),
        Case("corpus-unit", (*corpus, "--unit", "1e300"), unit_range),
        Case("corpus-height", (*corpus, "--height", "0"), h("--height", 0.0)),
        Case("corpus-roles", (*corpus, "--roles", "{d}/none.toml"), "cannot read roles file"),
        Case("tune-unit", (*tune, "--unit", "-1"), "--unit: unit '-1'"),
        Case("perf-unit", ("perf", "--unit", "nan"), "--unit: unit 'nan'"),
        Case("perf-walk-empty", ("perf", "--walk", "{d}/empty.bvh"),
             "{d}/empty.bvh:0: file ends where HIERARCHY was expected"),
        Case("perf-stream-frames", ("perf", "--stream-frames", "-1"),
             "argument --stream-frames: expected a whole number in [0, "),
        Case("perf-objects-neg", ("perf", "--objects", "-1"), "argument --objects"),
        Case("perf-objects-1", ("perf", "--objects", "1"), perf_cmd.MSG_OBJECTS.format(n=1)),
        # ---- garbage inside well-formed motion files
        Case("adapt-rotation-1e30", ("adapt", "--motion", "{d}/rot.bvh", *adapt),
             bvh_parse.MSG_HUGE_ROTATION.format(frame=0, value="1e30", channel="hip Zrotation",
                                                limit=ROT)),
        Case("inspect-offset-1e300", ("inspect", "{d}/offset.bvh"),
             bvh_parse.MSG_HUGE_OFFSET.format(what="OFFSET of 'abdomen'", value="1e300",
                                              limit=bvh_parse.OFFSET_MAX_UNITS)),
        Case("inspect-bvh-not-utf8", ("inspect", "{d}/latin1.bvh"),
             "latin1.bvh:6: " + bvh_parse.MSG_NOT_UTF8.format(byte=0xe9)),
        Case("convert-bvh-not-utf8", ("convert", "{d}/latin1.bvh", "--out", "{d}/o.bvh"),
             bvh_parse.MSG_NOT_UTF8.format(byte=0xe9)),
        Case("inspect-duplicate-joint", ("inspect", "{d}/dup.bvh"),
             "{d}/dup.bvh:18: joint name 'chest' is used twice (first at line 10)"),
        Case("adapt-duplicate-joint", ("adapt", "--motion", "{d}/dup.bvh", *adapt),
             "{d}/dup.bvh:18: joint name 'chest' is used twice (first at line 10)"),
        Case("inspect-frames-negative", ("inspect", "{d}/frames.bvh"),
             "Frames: -5, need at least one frame"),
        Case("inspect-asf-bone-root", ("inspect", "{d}/c16.amc", "--asf", "{d}/rootbone.asf"),
             asf_mod.MSG_BONE_ROOT.format(path="{d}/rootbone.asf", line=18)),
        Case("sweep-motion-empty", (*sweep, "--motion", "{d}/empty.bvh"),
             "{d}/empty.bvh:0: file ends where HIERARCHY was expected"),
        Case("sweep-motion-no-unit", (*sweep, "--motion", "{d}/one_joint.bvh"),
             "fits no known unit"),
        # ---- results tables
        Case("report-results-folder", ("report", "--results", "{d}/nosweep", "--out",
                                       "{d}/o_report"),
             sweep_folder.MSG_RESULTS_DIR.format(path="{d}/nosweep")),
        Case("report-results-no-rows", ("report", "--results", "{d}/header.csv", "--out",
                                        "{d}/o_report"),
             report_cmd.MSG_NO_ROWS.format(path="{d}/header.csv")),
        Case("report-results-bytes", ("report", "--results", "{d}/bytes.csv", "--out",
                                      "{d}/o_report"),
             io.MSG_IN_NOT_UTF8.format(path="{d}/bytes.csv", line=2, byte=0xff, a="a",
                                       what="results CSV file")),
        Case("gate-results-bytes", ("gate", "--results", "{d}/bytes.csv"),
             io.MSG_IN_NOT_UTF8.format(path="{d}/bytes.csv", line=2, byte=0xff, a="a",
                                       what="results CSV file")),
        Case("gate-results-folder", ("gate", "--results", "{d}/nosweep"),
             sweep_folder.MSG_RESULTS_DIR.format(path="{d}/nosweep")),
        # ---- generator scripts
        Case("generate-walk-far", ("generate", "--scene", "office", "--script",
                                   "{d}/walk_far.toml", "--out", "{d}/o.bvh"),
             action("far", xy, [1e30, 0])),
        Case("generate-walk-string", ("generate", "--scene", "office", "--script",
                                      "{d}/walk_str.toml", "--out", "{d}/o.bvh"),
             action("str", xy, "x")),
        Case("generate-walk-nan", ("generate", "--scene", "office", "--script",
                                   "{d}/walk_nan.toml", "--out", "{d}/o.bvh"), "to must be [x, y]"),
        Case("generate-walk-key", ("generate", "--scene", "office", "--script",
                                   "{d}/walk_key.toml", "--out", "{d}/o.bvh"),
             script.MSG_ACTION_KEYS.format(where="{d}/walk_key.toml", k=0, type="walk",
                                           keys="speed", known="to, heading_deg, waypoints")),
        Case("generate-sit-hold", ("generate", "--scene", "office", "--script",
                                   "{d}/sit_hold.toml", "--out", "{d}/o.bvh"),
             "action 0 (sit): hold must be seconds in [0, 600], got -1"),
    ]


CASES = _cases()


def test_the_second_table_is_large_and_unique():
    assert len(CASES) >= 30
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_malformed_input_gets_one_line(case: Case, d: Path, capsys, monkeypatch):
    monkeypatch.chdir(Path(__file__).parents[3])  # docs/tune/... relative to the repo
    argv = [a.format(d=d) for a in case.argv]
    rc = main(argv)
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == case.rc, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0] and "error:" in err[0] and "unexpected" not in err[0]
    assert case.expect.format(d=d) in err[0], err[0]
    assert (d / "user.txt").read_text() == "a user's own file\n"
    for out in ("o_adapt", "o_sweep", "o_corpus", "o_tune", "o_report", "o.bvh", "o.mp4"):
        assert not (d / out).exists(), out  # refused before anything was written
