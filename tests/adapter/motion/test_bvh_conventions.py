"""Any humanoid BVH in: exporter conventions give the same world motion, units, axes and roles.

The files in data/conventions are one synthetic walk (bvh_conventions.walker) written in twelve
conventions by bvh_conventions.write (scipy Euler angles, no code of the reader). The property
test applies random renamings, units, up axes and root-OFFSET conventions to a CMU clip.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adapter.errors import BVHError
from adapter.motion.bvh import read_bvh
from adapter.motion.roles import roles_for

HERE = Path(__file__).parent
_spec = importlib.util.spec_from_file_location("bvh_conventions", HERE / "bvh_conventions.py")
conv = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("bvh_conventions", conv)
_spec.loader.exec_module(conv)
DATA = HERE / "data" / "conventions"
MM = 1e-3

CANON = conv.walker()
CANON_POS = CANON.positions()
ROLES = {"root": "Hips", "spine": ("Spine", "Spine1"), "neck": "Neck", "head": "Head",
         **{f"{s[0].lower()}{r}": f"{s}{n}" for s in ("Left", "Right") for r, n in (
             ("shoulder", "Arm"), ("elbow", "ForeArm"), ("hand", "Hand"), ("hip", "UpLeg"),
             ("knee", "Leg"), ("foot", "Foot"), ("toe", "ToeBase"))}}
EXPECT = {  # file -> (unit name, metres per unit, up axis, roles that differ from ROLES)
    "six_channels_walk_in_hips.bvh": ("cm", 0.01, "y", {}),
    "biovision_names.bvh": ("cm", 0.01, "y", {}),
    "makehuman_lowercase.bvh": ("cm", 0.01, "y", {}),
    "mixamorig7_prefix.bvh": ("cm", 0.01, "y", {}),
    "lafan_lefttoe.bvh": ("cm", 0.01, "y", {}),
    "no_head.bvh": ("cm", 0.01, "y", {"head": None}),
    "one_spine_no_neck.bvh": ("cm", 0.01, "y", {"spine": ("Spine",), "neck": None}),
    "zup_millimetres.bvh": ("mm", 0.001, "z", {}),
    "inches.bvh": ("inch", 0.0254, "y", {}),
    "giant_rig.bvh": ("fitted", None, "y", {}),
    "rest_offset_absolute.bvh": ("cm", 0.01, "y", {}),
    "biped_zup_inches.bvh": ("inch", 0.0254, "z", {}),
}


def expected_roles(name: str) -> dict:
    c = conv.FILES[name]
    out = dict(ROLES) | EXPECT[name][3]
    rn = {k: (tuple(c.names.get(x, x) for x in v) if isinstance(v, tuple) else
              (None if v is None else c.names.get(v, v))) for k, v in out.items()}
    return {k: v for k, v in rn.items() if v is not None}


def test_every_convention_has_a_file():
    assert sorted(p.name for p in DATA.glob("*.bvh")) == sorted(conv.FILES) == sorted(EXPECT)


@pytest.mark.parametrize("name", sorted(EXPECT))
def test_convention_file_reads_to_the_same_world_motion_units_axes_and_roles(name):
    c = conv.FILES[name]
    unit, scale, up, _ = EXPECT[name]
    m = read_bvh(DATA / name, scale=0.01 / 2.1 if unit == "fitted" else None)
    auto = read_bvh(DATA / name)
    assert auto.info.unit == unit and auto.info.up_axis == up
    if scale is not None:
        assert auto.info.scale == pytest.approx(scale, rel=1e-12)
    pos = m.positions()
    back = {v: k for k, v in c.names.items()}
    for j, n in enumerate(m.skeleton.names):
        k = CANON.names.index(back.get(n, n))
        assert np.abs(pos[:, j] - CANON_POS[:, k]).max() < MM, (name, n)
    assert m.skeleton.n_joints == len(CANON.names) - len(c.drop) - len(c.merge)
    r = roles_for(m.skeleton)
    got = r.names(m.skeleton)
    want = expected_roles(name)
    assert {k: got.get(k) for k in want} == want
    assert set(got) == set(want)
    # the walk walks: 2.3-2.4 m of pelvis path (not in place), whichever joint carries it
    xy = m.root_pos[:, :2]
    assert 2.3 < np.linalg.norm(np.diff(xy, axis=0), axis=1).sum() < 2.45


def test_giant_rig_is_rescaled_to_a_human_and_height_scales_to_a_stature():
    m = read_bvh(DATA / "giant_rig.bvh")
    assert "pass --unit cm" in m.info.notes[0]
    hip = m.info.hip_height * m.info.scale
    assert hip == pytest.approx(0.95, abs=1e-9)
    kept = read_bvh(DATA / "giant_rig.bvh", scale=0.01)
    assert kept.info.hip_height * kept.info.scale > 1.9
    tall = read_bvh(DATA / "giant_rig.bvh", height=1.80)
    assert tall.info.unit == "height"
    assert tall.info.standing_height_m == pytest.approx(1.80, abs=1e-9)


def test_unplaceable_height_names_the_measure_the_units_and_the_flags(tmp_path):
    txt = (DATA / "inches.bvh").read_text()
    # the same walker at 1/300 of an inch per unit: a 0.95 m hip reads 11,220 units (11 m in mm)
    lines = txt.split("\n")
    p = tmp_path / "odd.bvh"
    scaled = []
    for ln in lines:
        tok = ln.split()
        if tok[:1] == ["OFFSET"]:
            ln = ln.split("OFFSET")[0] + "OFFSET " + " ".join(f"{float(x) * 300:.9g}"
                                                              for x in tok[1:])
        scaled.append(ln)
    body = "\n".join(scaled).split("Frame Time:")
    head, rows = body[0], body[1].split("\n")
    rows = [rows[0]] + [" ".join(f"{float(x) * (300 if k < 3 else 1):.9g}"
                                 for k, x in enumerate(r.split())) for r in rows[1:] if r]
    p.write_text(head + "Frame Time:" + "\n".join(rows) + "\n")
    with pytest.raises(BVHError) as e:
        read_bvh(p)
    msg = str(e.value)
    assert re.search(r"standing hip height \d+(\.\d+)? file units", msg), msg
    assert all(u in msg for u in ("cm ", "mm ", "inch ", "m ")) and "--unit" in msg
    assert "--height" in msg and "\n" not in msg


def test_root_offset_is_the_rest_position_as_pybvh_reads_it():
    pybvh = pytest.importorskip("pybvh")
    for name in ("rest_offset_absolute.bvh", "mixamorig7_prefix.bvh", "lafan_lefttoe.bvh"):
        ref = pybvh.read_bvh_file(DATA / name)
        m = read_bvh(DATA / name)
        idx = [m.skeleton.names.index(n) for n in ref.joint_names]
        ours = m.positions()[:, idx] @ conv.TO_Y_UP.T / m.info.scale
        assert np.abs(ours - ref.joint_positions()).max() < 1e-6, name


# ---- properties on a real CMU clip ----------------------------------------------------------


def _split(n: str) -> tuple[str, str]:
    for a, b in (("Left", "l"), ("Right", "r")):
        if n.startswith(a) and len(n) > len(a):
            return b, n[len(a):]
    if len(n) > 1 and n[0] in "lr" and n[1].isupper():
        return n[0], n[1:]
    return "", n


STYLES = {
    "as_is": lambda s, r: {"l": "Left", "r": "Right", "": ""}[s] + r,
    "L_": lambda s, r: (s.upper() + "_" if s else "") + r,
    "_R": lambda s, r: r + ("_" + s.upper() if s else ""),
    ".l": lambda s, r: r.lower() + ("." + s if s else ""),
    "lower": lambda s, r: (s + r).lower(),
    "UPPER": lambda s, r: ({"l": "LEFT", "r": "RIGHT", "": ""}[s] + r).upper(),
    "Bip01 L": lambda s, r: "Bip01 " + ({"l": "L ", "r": "R ", "": ""}[s]) + r,
}


@pytest.fixture(scope="module")
def cmu_clip(cmu_dir):
    from adapter.motion.rotations import quat_to_mat

    out = {}
    for f in ("07_01.bvh", "75_17.bvh"):
        m = read_bvh(cmu_dir / f)
        m = m.slice(1, 41)
        sk = m.skeleton
        clip = conv.Clip(list(sk.names), [int(p) for p in sk.parents], sk.offsets,
                         dict(sk.end_sites), m.root_pos, quat_to_mat(m.rotations), m.fps)
        out[f] = (clip, roles_for(sk).names(sk))
    return out


@settings(max_examples=16, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(clip=st.sampled_from(["07_01.bvh", "75_17.bvh"]), style=st.sampled_from(sorted(STYLES)),
       ns=st.sampled_from(["", "rig:", "mixamorig4:", "Char|", "Character1_"]),
       unit=st.sampled_from([1.0, 0.01, 0.001, 0.0254]), up=st.sampled_from(["y", "z"]),
       root_offset=st.sampled_from(["zero", "rest"]))
def test_renaming_units_axes_and_root_offset_keep_world_motion_and_roles(
        tmp_path_factory, cmu_clip, clip, style, ns, unit, up, root_offset):
    c, roles = cmu_clip[clip]
    names = {n: ns + STYLES[style](*_split(n)) for n in c.names}
    if len(set(names.values())) < len(names):
        return  # the style merged two names: not a rig anyone exports
    cv = conv.Convention(names=names, unit=unit, up=up, root_offset=root_offset)
    p = tmp_path_factory.mktemp("conv") / "clip.bvh"
    p.write_text(conv.write(c, cv))
    m = read_bvh(p)
    assert m.info.up_axis == up and m.info.scale == pytest.approx(unit)
    assert np.abs(m.positions() - c.positions()).max() < MM
    got = roles_for(m.skeleton).names(m.skeleton)
    want = {k: (tuple(names[x] for x in v) if isinstance(v, tuple) else names[v])
            for k, v in roles.items()}
    assert got == want
