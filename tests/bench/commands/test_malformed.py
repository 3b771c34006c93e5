"""Malformed inputs through the CLI, table-driven: every case gets exit code 2 (or 1) and one line
on stderr naming the file, line, element or flag (the texts are the modules' message constants,
as dm_control's tests assert theirs), never a traceback."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest

from adapter import config as adapter_config
from bench import flags, io
from bench.cli import main
from bench.clips import checks
from bench.commands import check_pair as check_pair_cmd
from bench.commands import sweep as sweep_cmd
from bench.studies import sweep as sweep_lib
from mjcf_scenes import loader as scene_loader

FPS = f" in [{flags.FPS_MIN:g}, {flags.FPS_MAX:g}]"


def num(bounds: str, value: str) -> str:
    return flags.MSG_NUMBER.format(bounds=bounds, value=value)


def whole(bounds: str, value: str) -> str:
    return flags.MSG_INTEGER.format(bounds=bounds, value=value)


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple[str, ...]  # "{d}" = the inputs folder, "{cmu}" = the CMU clips
    expect: str  # substring of the one stderr line ("{d}" formatted too)
    rc: int = 2


def _bvh_lines(cmu: Path) -> tuple[list[str], int]:
    lines = (cmu / "09_01.bvh").read_text().splitlines()
    return lines, next(k for k, ln in enumerate(lines) if ln.startswith("Frame Time"))


@pytest.fixture(scope="module")
def d(cmu_dir: Path, tmp_path_factory) -> Path:
    """The malformed inputs, each a small variation of a real CMU file or a shipped pair."""
    from mjcf_scenes.loader import pair_dir

    d = tmp_path_factory.mktemp("malformed")
    lines, ft = _bvh_lines(cmu_dir)
    (d / "good.bvh").write_text("\n".join(lines) + "\n")
    (d / "short.bvh").write_text("\n".join(lines[:ft - 1] + ["Frames: 3"] + lines[ft:ft + 4])
                                 + "\n")
    for name, dt in (("ft_tiny.bvh", "1e-09"), ("ft_huge.bvh", "1000")):
        (d / name).write_text("\n".join(lines[:ft] + [f"Frame Time: {dt}"] + lines[ft + 1:])
                              + "\n")
    far = list(lines)
    for k in range(ft + 1, len(far)):
        v = far[k].split()
        v[0:3] = ["1e28", "1e28", "1e28"]
        far[k] = " ".join(v)
    (d / "far.bvh").write_text("\n".join(far) + "\n")
    (d / "empty.bvh").write_text("")
    for name, text in (("lab_header", "frame,when\n0,0\n"),
                       ("lab_time", "frame,time,action,root,lhand,rhand,lfoot,rfoot\n"
                                    "0,zero,walk,,,,,\n"),
                       ("lab_bytes", None)):
        shutil.copy(d / "good.bvh", d / f"{name}.bvh")
        lab = d / f"{name}.labels.csv"
        if text is None:
            lab.write_bytes(b"frame,time_s\n\xff\xfe\n")
        else:
            lab.write_text(text)
    (d / "folder.bvh").mkdir()
    (d / "text.bvh").write_text("hello, this is not motion capture\n")
    (d / "binary.bvh").write_bytes(bytes(range(256)) * 8)
    (d / "cut.bvh").write_text("\n".join(lines[:12]) + "\n")
    (d / "nonutf8.asf").write_bytes(b"# ASF\n:version 1.10\n:name \xff\xfe\n")
    (d / "clip.amc").write_text((cmu_dir / "16_11.amc").read_text()[:2000])
    (d / "user.txt").write_text("a user's own file\n")
    (d / "photo.png").write_bytes(b"\x89PNG a user's picture")
    (d / "nonempty").mkdir()
    (d / "nonempty" / "notes.txt").write_text("keep me\n")
    # configs
    for name, text in (("bool_beta", "beta = true"), ("str_bool", 'use_Er = "no"'),
                       ("str_refine", 'refine = "false"'), ("teleport", "teleport_distance = 1e-9"),
                       ("unknown", "betta = 0.2"), ("beside", "x = 1\n[adapter]\nbeta = 0.1"),
                       ("fps0", "fps = 0"), ("beta0", "beta = 0"), ("badtoml", "beta = = 1"),
                       ("method", 'method = "magic"'), ("int_iter", "max_iter_root = 1.5"),
                       ("override", "delta_overrides = {no_such_chair = [0.5, 0.2]}"),
                       ("nan_delta", "delta_root = nan")):
        (d / f"{name}.toml").write_text(text + "\n")
    (d / "nonutf8.toml").write_bytes(b"beta = 0.1\n# \xff\n")
    (d / "toml_dir.toml").mkdir()
    # scene pairs
    for name in ("nanpair", "brokenpair", "utf8pair", "nolocal"):
        shutil.copytree(pair_dir("office"), d / name)
    (d / "nolocal" / "local.xml").unlink()
    remote = (d / "nanpair" / "remote.xml").read_text()
    i = remote.index('<geom name="', remote.index("<body"))
    j = remote.index('pos="', i)
    k = remote.index('"', j + 5)
    (d / "nanpair" / "remote.xml").write_text(remote[:j] + 'pos="nan 0 0.4' + remote[k:])
    local = (d / "brokenpair" / "local.xml").read_text()
    (d / "brokenpair" / "local.xml").write_text(local.replace("</worldbody>", "</world>", 1))
    (d / "utf8pair" / "local.xml").write_bytes(
        (d / "utf8pair" / "local.xml").read_bytes().replace(b"<mujoco", b"<!-- \xff -->\n<mujoco", 1))
    # scripts and objectives
    (d / "script_extra.toml").write_text('speed = 3\n[[action]]\ntype = "walk"\nto = [1, 1]\n')
    (d / "script_bad.toml").write_text('[[action]]\ntype = "fly"\n')
    (d / "objective_inf.toml").write_text("[objective]\nskate_mm = inf\n")
    (d / "objective_nonutf8.toml").write_bytes(b"[objective]\nskate_mm = 1 # \xff\n")
    return d


def _cases() -> list[Case]:
    g = "{d}/good.bvh"
    adapt = ("adapt", "--pair", "office", "--no-physics", "--out", "{d}/o_adapt")
    out_of = "{d}/o_never"
    cases = [
        # ---- motion files
        Case("adapt-missing", ("adapt", "--motion", "{d}/nope.bvh", "--pair", "office", "--out",
                               out_of), io.MSG_IN_MISSING.format(path="{d}/nope.bvh",
                                                                 what="motion file")),
        Case("adapt-folder", ("adapt", "--motion", "{d}/folder.bvh", "--pair", "office", "--out",
                              out_of), io.MSG_IN_IS_DIR.format(path="{d}/folder.bvh", a="a",
                                                               what="motion file")),
        Case("adapt-empty", ("adapt", "--motion", "{d}/empty.bvh", *adapt[1:]), "empty.bvh"),
        Case("adapt-text", ("adapt", "--motion", "{d}/text.bvh", *adapt[1:]), "text.bvh"),
        Case("adapt-binary", ("adapt", "--motion", "{d}/binary.bvh", *adapt[1:]), "binary.bvh"),
        Case("adapt-cut", ("adapt", "--motion", "{d}/cut.bvh", *adapt[1:]), "cut.bvh"),
        Case("adapt-short", ("adapt", "--motion", "{d}/short.bvh", *adapt[1:]),
             "s of motion; at least 0.5 s is needed"),
        Case("adapt-frame-time-tiny", ("adapt", "--motion", "{d}/ft_tiny.bvh", *adapt[1:]),
             "Frame Time 1e-09 s is outside"),
        Case("adapt-frame-time-huge", ("adapt", "--motion", "{d}/ft_huge.bvh", *adapt[1:]),
             "Frame Time 1000 s is outside"),
        Case("adapt-far-root", ("adapt", "--motion", "{d}/far.bvh", *adapt[1:]),
             "the root is beyond 1000 m in every frame"),
        Case("adapt-asf-nonutf8", ("adapt", "--motion", "{d}/clip.amc", "--asf",
                                   "{d}/nonutf8.asf", *adapt[1:]),
             io.MSG_IN_NOT_UTF8.format(path="{d}/nonutf8.asf", line=3, byte=0xff, a="an",
                                       what="ASF skeleton file")),
        Case("adapt-asf-missing", ("adapt", "--motion", "{d}/clip.amc", "--asf", "{d}/no.asf",
                                   *adapt[1:]), "no.asf"),
        Case("labels-header", ("adapt", "--motion", "{d}/lab_header.bvh", *adapt[1:]),
             "lab_header.labels.csv:1: expected header frame,time,action"),
        Case("labels-time", ("adapt", "--motion", "{d}/lab_time.bvh", *adapt[1:]),
             "lab_time.labels.csv:2: time 'zero' is not a finite time"),
        Case("labels-bytes", ("adapt", "--motion", "{d}/lab_bytes.bvh", *adapt[1:]),
             "lab_bytes.labels.csv: line 2: not UTF-8 text"),
        Case("adapt-amc-no-asf", ("adapt", "--motion", "{d}/clip.amc", *adapt[1:]),
             "an AMC file needs --asf"),
        # ---- flags
        Case("adapt-fps-0", ("adapt", "--motion", g, "--fps", "0", *adapt[1:]),
             "argument --fps: " + num(FPS, "0")),
        Case("adapt-fps-nan", ("adapt", "--motion", g, "--fps", "nan", *adapt[1:]),
             "argument --fps: " + num(FPS, "nan")),
        Case("adapt-fps-inf", ("adapt", "--motion", g, "--fps", "inf", *adapt[1:]),
             num(FPS, "inf")),
        Case("adapt-fps-text", ("adapt", "--motion", g, "--fps", "fast", *adapt[1:]),
             num(FPS, "fast")),
        Case("adapt-fps-huge", ("adapt", "--motion", g, "--fps", "1e9", *adapt[1:]),
             num(FPS, "1e9")),
        Case("adapt-method", ("adapt", "--motion", g, "--method", "magic", *adapt[1:]),
             "--method 'magic': unknown method; registered:"),
        Case("adapt-no-motion", ("adapt", "--pair", "office"), "--motion"),
        Case("unknown-flag", ("adapt", "--motion", g, "--pair", "office", "--colour", "red"),
             "unrecognized arguments: --colour red"),
        Case("unknown-command", ("adaptt",), "invalid choice: 'adaptt'"),
        # ---- configs
        Case("config-bool-beta", ("adapt", "--motion", g, "--config", "{d}/bool_beta.toml",
                                  *adapt[1:]),
             "bool_beta.toml: line 1: " + adapter_config.MSG_TYPE.format(
                 name="beta", kind="a number", value=True)),
        Case("config-str-bool", ("adapt", "--motion", g, "--config", "{d}/str_bool.toml",
                                 *adapt[1:]),
             adapter_config.MSG_TYPE.format(name="use_Er", kind="true or false", value="no")),
        Case("config-str-refine", ("adapt", "--motion", g, "--config", "{d}/str_refine.toml",
                                   *adapt[1:]),
             adapter_config.MSG_TYPE.format(name="refine", kind="true or false", value="false")),
        Case("config-teleport", ("adapt", "--motion", g, "--config", "{d}/teleport.toml",
                                 *adapt[1:]), "teleport_distance must be a finite number >= 0.1"),
        Case("config-unknown", ("adapt", "--motion", g, "--config", "{d}/unknown.toml",
                                *adapt[1:]), adapter_config.MSG_UNKNOWN.format(
                                    path="{d}/unknown.toml", keys="betta")),
        Case("config-beside-table", ("adapt", "--motion", g, "--config", "{d}/beside.toml",
                                     *adapt[1:]), adapter_config.MSG_UNKNOWN.format(
                                         path="{d}/beside.toml", keys="x")),
        Case("config-fps0", ("adapt", "--motion", g, "--config", "{d}/fps0.toml", *adapt[1:]),
             "fps must be in [1, 10000] Hz"),
        Case("config-beta0", ("adapt", "--motion", g, "--config", "{d}/beta0.toml", *adapt[1:]),
             "beta must be a finite number > 0"),
        Case("config-nan", ("adapt", "--motion", g, "--config", "{d}/nan_delta.toml",
                            *adapt[1:]), "delta_root must be a finite number > 0, got nan"),
        Case("config-method", ("adapt", "--motion", g, "--config", "{d}/method.toml", *adapt[1:]),
             "method must be one of"),
        Case("config-int", ("adapt", "--motion", g, "--config", "{d}/int_iter.toml", *adapt[1:]),
             "max_iter_root must be a whole number"),
        Case("config-bad-toml", ("adapt", "--motion", g, "--config", "{d}/badtoml.toml",
                                 *adapt[1:]), "badtoml.toml: not valid TOML"),
        Case("config-nonutf8", ("adapt", "--motion", g, "--config", "{d}/nonutf8.toml",
                                *adapt[1:]), adapter_config.MSG_NOT_UTF8.format(
                                    path="{d}/nonutf8.toml", line=2)),
        Case("config-folder", ("adapt", "--motion", g, "--config", "{d}/toml_dir.toml",
                               *adapt[1:]), "toml_dir.toml: cannot read adapter config"),
        Case("config-missing", ("adapt", "--motion", g, "--config", "{d}/none.toml", *adapt[1:]),
             "none.toml: cannot read adapter config (No such file or directory)"),
        Case("config-override-object", ("adapt", "--motion", g, "--config", "{d}/override.toml",
                                        *adapt[1:]),
             "delta_overrides names no_such_chair, not an object of pair office"),
        # ---- scene pairs
        Case("pair-unknown", ("adapt", "--motion", g, "--pair", "offfice", "--out", out_of),
             "offfice: neither a pair folder nor a shipped pair name"),
        Case("pair-no-local", ("adapt", "--motion", g, "--pair", "{d}/nolocal", "--out", out_of),
             "nolocal: a scene pair folder needs local.xml"),
        Case("pair-nan-geom", ("adapt", "--motion", g, "--pair", "{d}/nanpair", "--out", out_of),
             scene_loader.MSG_NOT_NUMBER.format(path="{d}/nanpair/remote.xml", line="{line}",
                                                element="geom", attr="pos",
                                                value="nan 0 0.4").split("line")[0]),
        Case("pair-broken-xml", ("adapt", "--motion", g, "--pair", "{d}/brokenpair", "--out",
                                 out_of), "brokenpair/local.xml: MuJoCo rejects the XML"),
        Case("pair-nonutf8", ("adapt", "--motion", g, "--pair", "{d}/utf8pair", "--out", out_of),
             scene_loader.MSG_NOT_UTF8.format(path="{d}/utf8pair/local.xml", line=1)),
        Case("check-pair-nan-geom", ("check-pair", "{d}/nanpair"), "NaN/inf is not a coordinate"),
        Case("check-pair-margin-nan", ("check-pair", "office", "--margin", "nan"),
             "argument --margin: " + num(f" in [0, {check_pair_cmd.MARGIN_MAX_M:g}]", "nan")),
        Case("check-pair-grid-fine", ("check-pair", "office", "--grid", "0.0005"),
             num(f" in [{check_pair_cmd.GRID_MIN_M:g}, {check_pair_cmd.GRID_MAX_M:g}]", "0.0005")),
        Case("check-pair-grid-0", ("check-pair", "office", "--grid", "0"), "argument --grid"),
        Case("check-pair-cond-nan", ("check-pair", "office", "--max-cond", "nan"),
             "argument --max-cond"),
        Case("check-pair-missing", ("check-pair", "{d}/nowhere"), "nowhere"),
        # ---- outputs
        Case("adapt-out-file", ("adapt", "--motion", g, "--pair", "office", "--out",
                                "{d}/user.txt"), io.MSG_OUT_NOT_DIR.format(path="{d}/user.txt")),
        Case("adapt-out-nonempty", ("adapt", "--motion", g, "--pair", "office", "--out",
                                    "{d}/nonempty"),
             io.MSG_OUT_NOT_EMPTY.format(path="{d}/nonempty", command="adapt")),
        Case("adapt-out-under-file", ("adapt", "--motion", g, "--pair", "office", "--out",
                                      "{d}/user.txt/sub"),
             io.MSG_OUT_NOT_DIR.format(path="{d}/user.txt")),
        Case("demo-out-nonempty", ("demo", "--out", "{d}/nonempty"),
             io.MSG_OUT_NOT_EMPTY.format(path="{d}/nonempty", command="demo")),
        Case("demo-methods", ("demo", "--methods", "tps,magic"),
             "--method 'magic': unknown method"),
        Case("inspect-missing", ("inspect", "{d}/nope.bvh"), io.MSG_IN_MISSING.format(
            path="{d}/nope.bvh", what="motion file")),
        Case("inspect-folder", ("inspect", "{d}/folder.bvh"), io.MSG_IN_IS_DIR.format(
            path="{d}/folder.bvh", a="a", what="motion file")),
        Case("inspect-json-folder", ("inspect", g, "--json", "{d}/nonempty"),
             io.MSG_OUT_IS_DIR.format(path="{d}/nonempty")),
        Case("inspect-json-user-file", ("inspect", g, "--json", "{d}/user.txt"),
             io.MSG_OUT_NOT_OURS.format(path="{d}/user.txt")),
        Case("inspect-short", ("inspect", "{d}/short.bvh"), "at least 0.5 s"),
        Case("inspect-amc-fps", ("inspect", g, "--amc-fps", "0"), "argument --amc-fps"),
        Case("convert-out-folder", ("convert", g, "--out", "{d}/folder.bvh"),
             io.MSG_OUT_IS_DIR.format(path="{d}/folder.bvh")),
        Case("convert-out-input", ("convert", g, "--out", g), io.MSG_OUT_IS_INPUT.format(
            path="{d}/good.bvh")),
        Case("convert-out-user-file", ("convert", "{d}/good.bvh", "--out", "{d}/far.bvh"),
             io.MSG_OUT_NOT_OURS.format(path="{d}/far.bvh")),
        Case("convert-out-txt", ("convert", g, "--out", "{d}/x.txt"), "only .bvh output"),
        Case("convert-fps-nan", ("convert", g, "--out", "{d}/x.bvh", "--fps", "nan"),
             "argument --fps"),
        Case("convert-scale-0", ("convert", g, "--out", "{d}/x.bvh", "--scale", "0"),
             "argument --scale"),
        Case("convert-missing", ("convert", "{d}/nope.bvh", "--out", "{d}/x.bvh"), "nope.bvh"),
        Case("convert-frame-time", ("convert", "{d}/ft_tiny.bvh", "--out", "{d}/x.bvh"),
             "Frame Time 1e-09 s is outside"),
        Case("fit-scene-missing", ("fit-scene", "--motion", "{d}/nope.bvh", "--out",
                                   "{d}/fit/local.xml"), io.MSG_IN_MISSING.format(
                                       path="{d}/nope.bvh", what="motion file")),
        Case("fit-scene-nonempty", ("fit-scene", "--motion", g, "--out",
                                    "{d}/nonempty/local.xml"),
             io.MSG_OUT_NOT_EMPTY.format(path="{d}/nonempty", command="fit-scene")),
        Case("fit-scene-clearance", ("fit-scene", "--motion", g, "--out", "{d}/f/local.xml",
                                     "--clearance", "inf"), "argument --clearance"),
        Case("render-width", ("render", "--motion", "default", "--width", "100000"),
             "argument --width: " + whole(f" in [{flags.PIXELS_MIN}, {flags.PIXELS_MAX}]",
                                          "100000")),
        Case("render-fps", ("render", "--motion", "default", "--fps", "0"), "argument --fps"),
        Case("render-sheet", ("render", "--motion", "default", "--sheet", "-1"),
             "argument --sheet"),
        Case("render-out-avi", ("render", "--motion", "default", "--out", "{d}/v.avi"),
             "expected a .mp4 video or a .png contact sheet"),
        Case("render-out-user-file", ("render", "--motion", "default", "--out",
                                      "{d}/photo.png"),
             io.MSG_OUT_NOT_OURS.format(path="{d}/photo.png")),
        Case("generate-seed", ("generate", "--scene", "office", "--seed", "-1", "--out",
                               "{d}/g.bvh"), "argument --seed"),
        Case("generate-fps", ("generate", "--scene", "office", "--fps", "nan", "--out",
                              "{d}/g.bvh"), "argument --fps"),
        Case("generate-out-user", ("generate", "--scene", "office", "--out", "{d}/good.bvh"),
             io.MSG_OUT_NOT_OURS.format(path="{d}/good.bvh")),
        Case("generate-script-extra", ("generate", "--scene", "office", "--script",
                                       "{d}/script_extra.toml", "--out", "{d}/g.bvh"),
             "unknown key(s) speed"),
        Case("generate-script-type", ("generate", "--scene", "office", "--script",
                                      "{d}/script_bad.toml", "--out", "{d}/g.bvh"),
             "type 'fly' is not one of"),
        Case("generate-script-nonutf8", ("generate", "--scene", "office", "--script",
                                         "{d}/nonutf8.toml", "--out", "{d}/g.bvh"),
             "not UTF-8"),
        Case("generate-scene-missing", ("generate", "--scene", "{d}/nope.xml", "--out",
                                        "{d}/g.bvh"), "nope.xml"),
        # ---- sweeps
        Case("sweep-hang", ("sweep", "--pair", "office", "--size=0:1:1e-9", "--out",
                            "{d}/sw"), "values, more than --max-cells 10000"),
        Case("sweep-size-nan", ("sweep", "--pair", "office", "--size", "nan", "--out", "{d}/sw"),
             sweep_lib.MSG_RANGE_FINITE.format(text="nan")),
        Case("sweep-size-room", ("sweep", "--pair", "office", "--size=-2", "--out", "{d}/sw"),
             sweep_cmd.MSG_SIZE.format(value=-2.0)),
        Case("sweep-yaw-inf", ("sweep", "--pair", "office", "--yaw", "0:inf:1", "--out",
                               "{d}/sw"), "expected finite numbers"),
        Case("sweep-object-typo", ("sweep", "--pair", "office", "--object", "chiar_1", "--out",
                                   "{d}/sw"), "--object 'chiar_1': no such object in"),
        Case("sweep-method", ("sweep", "--pair", "office", "--method", "tps,tsp", "--out",
                              "{d}/sw"), "--method 'tsp': unknown method"),
        Case("sweep-workers", ("sweep", "--pair", "office", "--workers", "0", "--out", "{d}/sw"),
             "argument --workers: " + whole(" in [1, 256]", "0")),
        Case("sweep-max-cells", ("sweep", "--pair", "office", "--size=-0.2:0.2:0.1",
                                 "--yaw=-90:90:10", "--max-cells", "50", "--out", "{d}/sw"),
             sweep_lib.MSG_TOO_MANY_CELLS.format(n="95", limit=50)),
        Case("sweep-param-name", ("sweep", "--pair", "office", "--param", "betta=0.1",
                                  "--out", "{d}/sw"), "unknown parameter(s) betta"),
        Case("sweep-param-value", ("sweep", "--pair", "office", "--param", "beta=-1",
                                   "--out", "{d}/sw"), "beta must be a finite number > 0"),
        Case("sweep-param-bool", ("sweep", "--pair", "office", "--param", "beta=true",
                                  "--out", "{d}/sw"), "beta must be a number, got True"),
        Case("sweep-param-form", ("sweep", "--pair", "office", "--param", "beta",
                                  "--out", "{d}/sw"), sweep_lib.MSG_PARAM.format(item="beta")),
        Case("sweep-motion-missing", ("sweep", "--pair", "office", "--motion", "{d}/nope.bvh",
                                      "--out", "{d}/sw"), "nope.bvh: no such motion file"),
        Case("sweep-out-nonempty", ("sweep", "--pair", "office", "--out", "{d}/nonempty"),
             io.MSG_OUT_NOT_EMPTY.format(path="{d}/nonempty", command="sweep")),
        Case("sweep-out-file", ("sweep", "--pair", "office", "--out", "{d}/user.txt"),
             io.MSG_OUT_NOT_DIR.format(path="{d}/user.txt")),
        Case("sweep-broken-pair", ("sweep", "--pair", "{d}/brokenpair", "--out", "{d}/sw"),
             "brokenpair/local.xml: MuJoCo rejects the XML"),
        Case("sweep-cp-count", ("sweep", "--pair", "office", "--object", "chair_1",
                                "--cp-count", "2.5", "--out", "{d}/sw"), "expected whole numbers"),
        Case("corpus-data-missing", ("corpus", "--data", "{d}/nodata", "--pair", "office",
                                     "--out", "{d}/c"), io.MSG_IN_MISSING.format(
                                         path="{d}/nodata", what="folder of clips")),
        Case("corpus-data-file", ("corpus", "--data", g, "--pair", "office", "--out", "{d}/c"),
             io.MSG_IN_NOT_DIR.format(path="{d}/good.bvh", a="a", what="folder of clips")),
        Case("corpus-data-empty", ("corpus", "--data", "{d}/nonempty", "--pair", "office",
                                   "--out", "{d}/c"), "no .bvh or .amc clips in it"),
        Case("corpus-methods", ("corpus", "--data", "{d}", "--pair", "office", "--methods",
                                "all", "--out", "{d}/c"), "--method 'all': unknown method"),
        Case("corpus-out-nonempty", ("corpus", "--data", "{cmu}", "--pair", "office", "--out",
                                     "{d}/nonempty"),
             io.MSG_OUT_NOT_EMPTY.format(path="{d}/nonempty", command="corpus")),
        Case("report-out-nonempty", ("report", "--results", "{d}/x.parquet", "--out",
                                     "{d}/nonempty"),
             io.MSG_OUT_NOT_EMPTY.format(path="{d}/nonempty", command="report")),
        Case("tune-objective-inf", ("tune", "--param", "beta", "--objective",
                                    "{d}/objective_inf.toml", "--results", "{d}/x.parquet"),
             "objective weight of 'skate_mm' must be a finite number"),
        Case("tune-objective-nonutf8", ("tune", "--param", "beta", "--objective",
                                        "{d}/objective_nonutf8.toml", "--results",
                                        "{d}/x.parquet"), "line 2: not UTF-8 text"),
        Case("perf-json-folder", ("perf", "--json", "{d}/nonempty"),
             io.MSG_OUT_IS_DIR.format(path="{d}/nonempty")),
    ]
    return cases


CASES = _cases()


def test_the_table_is_large_and_unique():
    assert len(CASES) >= 60
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_malformed_input_gets_one_line(case: Case, d: Path, cmu_dir: Path, capsys):
    argv = [a.format(d=d, cmu=cmu_dir) for a in case.argv]
    rc = main(argv)
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == case.rc, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0] and "error:" in err[0]
    assert case.expect.format(d=d) in err[0]
    assert (d / "nonempty" / "notes.txt").read_text() == "keep me\n"
    assert (d / "user.txt").read_text() == "a user's own file\n"
    assert (d / "photo.png").read_bytes() == b"\x89PNG a user's picture"
    assert not (d / "o_never").exists()


def test_clip_check_messages_are_the_constants(d: Path):
    """The short-clip and frame-time messages, word for word."""
    from adapter.motion.bvh import read_bvh
    from adapter.motion.skeleton import Motion

    m = read_bvh(d / "short.bvh")
    with pytest.raises(checks.ClipError) as e:
        checks.check_duration(m, d / "short.bvh")
    assert str(e.value) == checks.MSG_TOO_SHORT.format(path=d / "short.bvh", n=3, fps=120.0,
                                                        dur=0.025, min=0.5)
    slow = Motion(m.skeleton, 0.001, m.root_pos, m.rotations, "x.amc")  # no BVH line
    with pytest.raises(checks.ClipError) as e:
        checks.check_rate(slow, "x.amc")
    assert str(e.value) == checks.MSG_FPS.format(path="x.amc", fps=0.001, lo=1.0, hi=1e4)
