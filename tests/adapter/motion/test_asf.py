"""ASF/AMC reader: known-answer geometry, the real CMU subject-16 trials, malformed files, and
frame-rate resampling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from adapter.errors import ASFError, MotionError
from adapter.motion.asf import (
    Y_UP_TO_Z_UP,
    asf_forward_kinematics,
    read_amc,
    read_asf,
    read_asf_amc,
)
from adapter.motion.resample import resample, slerp
from adapter.motion.rotations import quat_to_mat, rotvec_to_quat
from adapter.motion.skeleton import Motion, Skeleton, end_site_positions, fk

CMU_UNIT_M = (1 / 0.45) * 2.54 / 100  # 0.056444 m
TRIAL_FRAMES = {"16_11": 534, "16_12": 441, "16_13": 444, "16_14": 476,
                "16_17": 518, "16_18": 520, "16_19": 410, "16_20": 503}

# A two-bone ASF whose world positions are worked out by hand (units: 1 unit = 1 m).
TINY_ASF = """\
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.0254
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name a
     direction 0 1 0
     length 1
     axis 0 0 90 XYZ
    dof rx
    limits (-180 180)
  end
  begin
     id 2
     name b
     direction 1 0 0
     length 2
     axis 0 0 0 XYZ
    dof rz
    limits (-180.0 180.0)
  end
:hierarchy
  begin
    root a
    a b
  end
"""

TINY_AMC = """\
:FULLY-SPECIFIED
:DEGREES
1
root 0 0 0 0 0 0
a 0
b 0
2
root 1 2 3 0 0 0
a 90
b 0
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture
def tiny(tmp_path: Path) -> Motion:
    asf = _write(tmp_path, "tiny.asf", TINY_ASF)
    amc = _write(tmp_path, "tiny.amc", TINY_AMC)
    return read_asf_amc(asf, amc, fps=60)


def test_tiny_known_answer(tiny: Motion) -> None:
    # Frame 1: rest. a goes up (file +y = world +z) 1 m, b along file +x 2 m.
    # Frame 2: root at file (1,2,3) -> world (1,-3,2). Bone a: C = Rz(90), M = Rx(90), so
    # C M C^-1 is +90 deg about C x = file +y: a's direction (0,1,0) is unchanged and b's
    # (1,0,0) turns to file (0,0,-1); b's tip is at file (1,2,3)+(0,1,0)+(0,0,-2) = (1,3,1)
    # -> world (1,-1,3).
    skel = tiny.skeleton
    assert skel.names == ("root", "a", "b")
    pos, rot = fk(skel, tiny.root_pos, tiny.rotations)
    tip = end_site_positions(skel, rot, pos)[2]
    np.testing.assert_allclose(pos[0], [[0, 0, 0], [0, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(tip[0], [2, 0, 1], atol=1e-12)
    np.testing.assert_allclose(pos[1], [[1, -3, 2], [1, -3, 2], [1, -3, 3]], atol=1e-12)
    np.testing.assert_allclose(tip[1], [1, -1, 3], atol=1e-12)
    assert tiny.fps == 60


def test_units_and_hierarchy_parsed(tmp_path: Path) -> None:
    asf = read_asf(_write(tmp_path, "t.asf", TINY_ASF.replace("length 0.0254", "length 0.45")))
    assert asf.metres_per_unit == pytest.approx(CMU_UNIT_M, rel=1e-12)
    assert asf.bone("a").limits == ((-180.0, 180.0),)
    assert asf.bone("a").axis_order == "XYZ" and asf.bone("b").dof == ("rz",)
    assert asf.parents == {"a": "root", "b": "a"}


@pytest.mark.parametrize("trial", sorted(TRIAL_FRAMES))
def test_all_cmu_trials_load(cmu_dir: Path, trial: str) -> None:
    m = read_asf_amc(cmu_dir / "16.asf", cmu_dir / f"{trial}.amc")
    assert len(m) == TRIAL_FRAMES[trial]
    assert m.skeleton.n_joints == 31 and m.fps == 120.0
    assert np.isfinite(m.rotations).all() and np.isfinite(m.root_pos).all()
    np.testing.assert_allclose(np.linalg.norm(m.rotations, axis=-1), 1.0, atol=1e-12)
    assert "16.asf" in m.source and "0.056444 m" in m.source
    # walking: mean root height 0.98-0.99 m (README), moving ~1 m/s horizontally
    assert 0.95 < m.root_pos[:, 2].mean() < 1.02
    speed = np.linalg.norm(m.root_pos[-1, :2] - m.root_pos[0, :2]) / m.duration
    assert 0.5 < speed < 1.3


def _amc_frame(path: Path, number: int) -> dict[str, np.ndarray]:
    """Values of AMC frame ``number`` parsed here, independently of the reader."""
    out: dict[str, np.ndarray] = {}
    inside = False
    for line in path.read_text().splitlines():
        tok = line.split()
        if not tok or tok[0].startswith((":", "#")):
            continue
        if len(tok) == 1 and tok[0].isdigit():
            if inside:
                break
            inside = int(tok[0]) == number
        elif inside:
            out[tok[0]] = np.array([float(t) for t in tok[1:]])
    return out


def test_skeleton_fk_equals_asf_fk_and_bone_lengths(cmu_dir: Path) -> None:
    asf = read_asf(cmu_dir / "16.asf")
    m = read_amc(cmu_dir / "16_17.amc", asf)
    skel = m.skeleton
    pos, rot = fk(skel, m.root_pos, m.rotations)
    ends = end_site_positions(skel, rot, pos)
    for number in (1, 200, 518):
        ref = asf_forward_kinematics(asf, _amc_frame(cmu_dir / "16_17.amc", number))
        for b in asf.bones:  # the bone's end: its children's joints, or its End Site
            want = Y_UP_TO_Z_UP @ ref[b.name] * CMU_UNIT_M
            j = skel.index(b.name)
            kids = skel.children(j)
            got = [pos[number - 1, k] for k in kids] or [ends[j][number - 1]]
            for g in got:
                np.testing.assert_allclose(g, want, atol=1e-9)
    # bones have subject 16's ASF lengths: femur 7.03469, tibia 7.78223 units
    lengths = skel.bone_lengths()
    assert lengths[skel.index("ltibia")] == pytest.approx(7.03469 * CMU_UNIT_M, abs=1e-9)
    assert lengths[skel.index("lfoot")] == pytest.approx(7.78223 * CMU_UNIT_M, abs=1e-9)
    seg = np.linalg.norm(pos[:, skel.index("lfoot")] - pos[:, skel.index("ltibia")], axis=1)
    np.testing.assert_allclose(seg, 7.78223 * CMU_UNIT_M, atol=1e-9)
    tip = np.linalg.norm(ends[skel.index("rtoes")] - pos[:, skel.index("rtoes")], axis=1)
    np.testing.assert_allclose(tip, 1.16452 * CMU_UNIT_M, atol=1e-9)


def test_feet_rest_on_floor_during_stance(cmu_dir: Path) -> None:
    m = read_asf_amc(cmu_dir / "16.asf", cmu_dir / "16_11.amc")
    p = m.positions()
    for name in ("lfoot", "rfoot"):  # ankles
        a = p[:, m.skeleton.index(name)]
        speed = np.linalg.norm(np.gradient(a, axis=0), axis=1) * m.fps
        stance = a[speed < 0.1, 2]
        assert stance.size > 60
        # ankle joint a few cm above the floor while planted; never below it
        assert 0.04 < np.median(stance) < 0.12 and np.ptp(stance) < 0.05
        assert a[:, 2].min() > 0.03
        assert a[:, 2].max() > np.median(stance) + 0.1  # it does lift in swing


@pytest.mark.parametrize("trial", sorted(TRIAL_FRAMES))
def test_amc_bvh_pybvh_round_trip(cmu_dir: Path, tmp_path: Path, trial: str) -> None:
    """AMC -> our BVH writer -> the independent pybvh reader: same joint world positions."""
    bvh = pytest.importorskip("adapter.motion.bvh")
    pybvh = pytest.importorskip("pybvh")
    m = read_asf_amc(cmu_dir / "16.asf", cmu_dir / f"{trial}.amc")
    out = tmp_path / f"{trial}.bvh"
    bvh.write_bvh(m, out)
    b = pybvh.Bvh.from_file(out)
    joints = [n for n in b.nodes if not n.is_end_site()]
    names = [n.name for n in joints]
    theirs = b.joint_positions()  # file axes (y up) and file units
    ours = m.positions()
    femur = joints[names.index("ltibia")]  # its OFFSET is the femur: file units -> metres
    scale = m.skeleton.bone_lengths()[m.skeleton.index("ltibia")] / np.linalg.norm(femur.offset)
    for j, name in enumerate(m.skeleton.names):
        f = theirs[:, names.index(name)]
        world = np.stack([f[:, 0], -f[:, 2], f[:, 1]], axis=-1) * scale
        np.testing.assert_allclose(world, ours[:, j], atol=1e-6, err_msg=name)
    # and our own reader reads it back to the same positions
    back = bvh.read_bvh(out)
    np.testing.assert_allclose(back.positions(), ours, atol=1e-6)


# --- malformed files: one-line ASFError naming file and line ---------------------------------


def _asf_error(tmp_path: Path, asf_text: str, amc_text: str | None = None) -> str:
    asf = _write(tmp_path, "bad.asf", asf_text)
    with pytest.raises(ASFError) as e:
        if amc_text is None:
            read_asf(asf)
        else:
            read_asf_amc(asf, _write(tmp_path, "bad.amc", amc_text))
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def _line_of(text: str, needle: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


def test_bad_units(tmp_path: Path) -> None:
    for bad in ("length 0", "length -2", "length abc"):
        text = TINY_ASF.replace("length 0.0254", bad)
        msg = _asf_error(tmp_path, text)
        assert msg.startswith(f"{tmp_path / 'bad.asf'}:{_line_of(text, bad)}:")
    text = TINY_ASF.replace("angle deg", "angle grad")
    assert f"bad.asf:{_line_of(text, 'grad')}: bad units: angle" in _asf_error(tmp_path, text)


def test_hierarchy_bone_without_bonedata(tmp_path: Path) -> None:
    text = TINY_ASF.replace("    a b\n", "    a b c\n")
    msg = _asf_error(tmp_path, text)
    assert f"bad.asf:{_line_of(text, 'a b c')}:" in msg and "'c'" in msg and "no bonedata" in msg


def test_unknown_keyword_and_non_numeric(tmp_path: Path) -> None:
    text = TINY_ASF.replace(":bonedata", ":bonedata\n  begin\n     wibble 3\n  end")
    assert f"bad.asf:{_line_of(text, 'wibble')}: unknown keyword 'wibble'" in _asf_error(
        tmp_path, text)
    text = TINY_ASF.replace("direction 1 0 0", "direction 1 x 0")
    msg = _asf_error(tmp_path, text)
    assert f"bad.asf:{_line_of(text, 'direction 1 x 0')}:" in msg and "non-numeric" in msg


def test_amc_wrong_dof_count(tmp_path: Path) -> None:
    amc = TINY_AMC.replace("a 90", "a 90 5")
    msg = _asf_error(tmp_path, TINY_ASF, amc)
    assert msg.startswith(f"{tmp_path / 'bad.amc'}:{_line_of(amc, 'a 90 5')}:")
    assert "'a' has 2 values, ASF gives 1 dof" in msg


def test_amc_missing_and_unknown_bone(tmp_path: Path) -> None:
    amc = TINY_AMC.replace("2\nroot 1 2 3 0 0 0\na 90\n", "2\nroot 1 2 3 0 0 0\n")
    msg = _asf_error(tmp_path, TINY_ASF, amc)
    assert f"bad.amc:{_line_of(amc, '2')}: frame 2 has no line for bone 'a'" in msg
    amc = TINY_AMC.replace("b 0\n2", "b 0\nlfemur 1 2 3\n2")
    msg = _asf_error(tmp_path, TINY_ASF, amc)
    assert f"bad.amc:{_line_of(amc, 'lfemur')}: bone 'lfemur' is not in" in msg


def test_amc_non_numeric_and_gap(tmp_path: Path) -> None:
    amc = TINY_AMC.replace("a 90", "a ninety")
    assert f"bad.amc:{_line_of(amc, 'ninety')}:" in _asf_error(tmp_path, TINY_ASF, amc)
    amc = TINY_AMC.replace("\n2\n", "\n4\n")
    assert "frame 4 follows frame 1" in _asf_error(tmp_path, TINY_ASF, amc)


# --- resampling ------------------------------------------------------------------------------


def _spin_motion(fps: float, n: int) -> Motion:
    """One joint turning about z at 90 deg/s, root moving 1 m/s along x."""
    skel = Skeleton(("r", "c"), np.array([-1, 0]), np.array([[0, 0, 0], [1.0, 0, 0]]))
    t = np.arange(n) / fps
    rots = np.zeros((n, 2, 4))
    rots[:, 0] = [1, 0, 0, 0]
    rots[:, 1] = rotvec_to_quat(np.outer(t * np.pi / 2, [0, 0, 1]))
    return Motion(skel, fps, np.outer(t, [1, 0, 0]), rots, "spin")


def test_resample_decimation_is_exact_slicing(cmu_dir: Path) -> None:
    m = read_asf_amc(cmu_dir / "16.asf", cmu_dir / "16_12.amc")
    r = resample(m, 30.0)
    s = m.slice(step=4)
    assert len(r) == len(s) and r.fps == 30.0
    assert np.array_equal(r.rotations, s.rotations) and np.array_equal(r.root_pos, s.root_pos)
    # and back up: every 4th frame of the 120 fps result is an original 30 fps frame
    u = resample(r, 120.0)
    assert len(u) == 4 * (len(r) - 1) + 1
    assert np.array_equal(u.rotations[::4], r.rotations)
    # the in-between frames are close to the captured ones (30 fps keeps walking motion)
    err = np.linalg.norm(u.positions() - m.positions()[:len(u)], axis=-1)
    assert np.median(err) < 0.005 and err.max() < 0.06


def test_resample_interpolates_known_answers() -> None:
    m = _spin_motion(10.0, 11)  # 1 s
    up = resample(m, 40.0)
    assert len(up) == 41
    t = np.arange(41) / 40.0
    np.testing.assert_allclose(up.root_pos[:, 0], t, atol=1e-12)
    ang = 2 * np.arctan2(up.rotations[:, 1, 3], up.rotations[:, 1, 0])
    np.testing.assert_allclose(ang, t * np.pi / 2, atol=1e-12)  # slerp of a constant spin
    down = resample(m, 4.0)  # 0.25 s steps fall between 0.1 s frames
    np.testing.assert_allclose(down.root_pos[:, 0], [0, 0.25, 0.5, 0.75, 1.0], atol=1e-12)
    # non-integer ratio: 10 -> 3 fps
    assert len(resample(m, 3.0)) == 4
    with pytest.raises(MotionError):
        resample(m, 0.0)


def test_slerp_shortest_arc() -> None:
    q0 = rotvec_to_quat(np.array([0, 0, 0.1]))
    q1 = -rotvec_to_quat(np.array([0, 0, 0.3]))  # same rotation, other hemisphere
    mid = slerp(q0, q1, np.array(0.5))
    np.testing.assert_allclose(quat_to_mat(mid), quat_to_mat(rotvec_to_quat([0, 0, 0.2])),
                               atol=1e-12)


@pytest.mark.parametrize("keyword", ["id 1", "direction 0 1 0", "order TX TY TZ RX RY RZ",
                                     "mass 1.0"])
def test_keyword_line_without_value_is_one_line_naming_file_and_line(tmp_path: Path,
                                                                     keyword: str) -> None:
    text = TINY_ASF.replace(keyword, keyword.split()[0], 1)
    msg = _asf_error(tmp_path, text)
    line = _line_of(text.replace(keyword.split()[0] + "\n", "@@\n", 1), "@@")
    assert msg == f"{tmp_path / 'bad.asf'}:{line}: keyword {keyword.split()[0]!r} has no value"
