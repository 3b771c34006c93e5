"""BVH reader/writer: known-answer geometry, unit detection, real CMU clips, malformed files."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from adapter.errors import BVHError
from adapter.motion.bvh import (
    C_FILE_TO_WORLD,
    UNIT_SCALES,
    BVHMotion,
    choose_scale,
    iter_bvh,
    read_bvh,
    write_bvh,
)
from adapter.motion.bvh_parse import (
    MSG_HUGE_OFFSET,
    MSG_HUGE_ROTATION,
    OFFSET_MAX_UNITS,
    ROTATION_MAX_DEG,
)
from adapter.motion.roles import roles_for
from adapter.motion.rotations import quat_to_mat, rotvec_to_quat
from adapter.motion.skeleton import Motion, Skeleton, end_site_positions, fk

DATA = Path(__file__).parent / "data"
S = 0.01  # the tiny fixtures are read as centimetres


def world(p_file) -> np.ndarray:
    """File point (x, y, z) -> world (x, -z, y) * S, written out by hand."""
    x, y, z = p_file
    return S * np.array([x, -z, y], float)


def chain_positions(path: Path) -> tuple[np.ndarray, np.ndarray]:
    m = read_bvh(path, scale=S)
    pos, rot = fk(m.skeleton, m.root_pos, m.rotations)
    return pos, end_site_positions(m.skeleton, rot, pos)[2]


# Closed forms for the 2-bone chain base -> a (file +10 y) -> b (+10 x) -> tip (+10 z), frames:
# 0 rest; 1 a: Y=90 (x -> -z); 2 a: X=90 and Y=90; 3 root at (1, 2, 3) with Z=90 (x -> y).
REST = [world((0, 0, 0)), world((0, 10, 0)), world((10, 10, 0)), world((10, 10, 10))]
YAW_A = [world((0, 0, 0)), world((0, 10, 0)), world((0, 10, -10)), world((10, 10, -10))]
ROOT_MOVED = [world((1, 2, 3)), world((-9, 2, 3)), world((-9, 12, 3)), world((-9, 12, 13))]
# Frame 2: ZXY gives R = Rx(90) Ry(90); YXZ gives R = Ry(90) Rx(90).
XY_ZXY = [world((0, 0, 0)), world((0, 10, 0)), world((0, 20, 0)), world((10, 20, 0))]
XY_YXZ = [world((0, 0, 0)), world((0, 10, 0)), world((0, 10, -10)), world((0, 0, -10))]


@pytest.mark.parametrize(("name", "frame2"), [("chain_zxy.bvh", XY_ZXY),
                                               ("chain_yxz_tabs.bvh", XY_YXZ)])
def test_chain_known_positions(name, frame2):
    pos, tip = chain_positions(DATA / name)
    for f, expect in enumerate([REST, YAW_A, frame2, ROOT_MOVED]):
        got = np.vstack([pos[f], tip[f][None]])
        assert np.allclose(got, np.array(expect), atol=1e-12), (name, f, got)


def test_rotation_about_file_y_is_yaw_about_world_z():
    m = read_bvh(DATA / "chain_zxy.bvh", scale=S)
    R = quat_to_mat(m.rotations[1, 1])  # joint a, Yrotation 90
    c, s = 0.0, 1.0
    assert np.allclose(R, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
    assert m.skeleton.rotation_orders == ("ZXY", "ZXY", "ZXY")
    m2 = read_bvh(DATA / "chain_yxz_tabs.bvh", scale=S)
    assert m2.skeleton.rotation_orders == ("ZYX", "YXZ", "YXZ")
    assert np.allclose(m2.skeleton.end_sites[2], [0, -0.1, 0])
    assert m.fps == 30.0 and m.info.frame_time == pytest.approx(0.0333333)


def test_crlf_and_trailing_blank_lines(tmp_path):
    src = (DATA / "chain_yxz_tabs.bvh").read_bytes()
    p = tmp_path / "crlf.bvh"
    p.write_bytes(src.replace(b"\n", b"\r\n") + b"\r\n\r\n")
    a, b = read_bvh(DATA / "chain_yxz_tabs.bvh", scale=S), read_bvh(p, scale=S)
    assert np.array_equal(a.positions(), b.positions())


def test_file_point_maps_to_x_minus_z_y(tmp_path):
    txt = ("HIERARCHY\nROOT r\n{\nOFFSET 0.5 0.25 -0.75\nCHANNELS 6 Xposition Yposition "
           "Zposition Zrotation Xrotation Yrotation\nJOINT j\n{\nOFFSET 3 5 7\n"
           "CHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 0 0\n}\n}\n}\n"
           "MOTION\nFrames: 1\nFrame Time: 0.01\n1 2 3 0 0 0 0 0 0\n")
    p = tmp_path / "map.bvh"
    p.write_text(txt)
    m = read_bvh(p, scale=0.02)
    pos = m.positions()[0]
    # The root's position channels are its position (the OFFSET is its rest position, not
    # added, as Blender's importer and pybvh): file (1, 2, 3) -> world (1, -3, 2) * s.
    assert np.allclose(pos[0], 0.02 * np.array([1, -3, 2]))
    assert np.allclose(pos[1] - pos[0], 0.02 * np.array([3, -7, 5]))
    assert np.allclose(m.skeleton.offsets[0], 0.0)
    assert np.allclose(C_FILE_TO_WORLD @ [3, 5, 7], [3, -7, 5])


def test_non_root_translation_channels_replace_offset(tmp_path):
    txt = ("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
           "JOINT j\n{\nOFFSET 99 99 99\nCHANNELS 6 Xposition Yposition Zposition Zrotation "
           "Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n"
           "MOTION\nFrames: 2\nFrame Time: 0.01\n0 0 0 4 5 6 0 0 0\n0 0 0 4 5 6.5 0 0 0\n")
    p = tmp_path / "t6.bvh"
    p.write_text(txt)
    m = read_bvh(p, scale=S)
    assert np.allclose(m.skeleton.offsets[1], S * np.array([4, -6, 5]))
    assert m.info.translation_drift == pytest.approx(0.5 * S)
    assert np.allclose(m.root_pos, 0.0)  # a root without position channels stays at its OFFSET


def leg_bvh(hip_height: float) -> str:
    """Root with one straight leg of ``hip_height`` file units and a 2-value arm, T-pose."""
    return ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
            "Zrotation Yrotation Xrotation\nJOINT Leg\n{\n"
            f"OFFSET 0 {-hip_height * 0.5:.9g} 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n"
            f"End Site\n{{\nOFFSET 0 {-hip_height * 0.5:.9g} 0\n}}\n}}\n}}\nMOTION\nFrames: 2\n"
            f"Frame Time: 0.0083333\n0 {hip_height:.9g} 0 0 0 0 0 0 0\n"
            f"0 {hip_height * 0.5:.9g} 0 0 0 0 90 0 0\n")


@pytest.mark.parametrize(("units", "unit"), [(85.0, "cm"), (17.8, "cmu_asf"), (0.92, "m"),
                                              (37.0, "inch"), (1010.0, "mm")])
def test_scale_detected_from_hip_height(tmp_path, units, unit):
    p = tmp_path / "leg.bvh"
    p.write_text(leg_bvh(units))
    m = read_bvh(p)
    assert m.info.unit == unit and m.info.scale == UNIT_SCALES[unit]
    assert 0.8 <= m.info.hip_height * m.info.scale <= 1.1
    assert m.root_pos[0, 2] == pytest.approx(units * UNIT_SCALES[unit])
    sk, fps, frames = iter_bvh(p)
    assert fps == 120.0 and np.allclose(next(frames).root_pos, m.root_pos[0])


def test_implausible_hip_height_is_an_error(tmp_path):
    p = tmp_path / "tiny.bvh"
    p.write_text(leg_bvh(4.0))
    with pytest.raises(BVHError, match=r"tiny\.bvh:\d+: standing hip height 4 file units"):
        read_bvh(p)
    assert read_bvh(p, scale=0.25).info.unit == "given"
    with pytest.raises(BVHError):
        choose_scale(-1.0)


BASE = (DATA / "chain_zxy.bvh").read_text()


def variant(old: str, new: str, count: int = 1) -> str:
    assert old in BASE
    return BASE.replace(old, new, count)


# (variant text, line of the error, message fragment)
MALFORMED = {
    "no_hierarchy": (BASE.replace("HIERARCHY", "HIERARCHIE"), 1, "expected HIERARCHY"),
    "no_motion": (BASE.split("MOTION")[0], 20, "file ends where MOTION was expected"),
    "unknown_channel": (variant("CHANNELS 3 Zrotation Xrotation Yrotation",
                                "CHANNELS 3 Zrotation Xrotation Wrotation"), 9,
                        "unknown channel 'Wrotation' in joint 'a'"),
    "repeated_axis": (variant("Zrotation Xrotation Yrotation\n    JOINT b",
                              "Zrotation Xrotation Xrotation\n    JOINT b"), 9,
                      "joint 'a': rotation channels must be X, Y and Z once each"),
    "too_few_values": (variant("0 0 0 0 0 0 0 90 90 0 0 0", "0 0 0 0 0 0 0 90 90 0 0"), 26,
                       "frame 2 has 11 values, expected 12"),
    "too_many_values": (variant("1 2 3 90 0 0", "1 2 3 90 0 0 0"), 27,
                        "frame 3 has 13 values, expected 12"),
    "frames_more_than_lines": (variant("Frames: 4", "Frames: 5"), 27,
                               "Frames: 5 (line 22) but the file has 4 motion lines"),
    "frames_fewer_than_lines": (variant("Frames: 4", "Frames: 3"), 27,
                                "motion line for frame 3 but the header says Frames: 3"),
    "non_numeric": (variant("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 0 0 x1 90"), 25,
                    "frame 1: non-numeric value 'x1' for channel 'a Xrotation'"),
    "nan": (variant("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 0 0 nan 90"), 25,
            "frame 1: non-finite value nan for channel 'a Xrotation'"),
    "nan_offset": (variant("OFFSET 10 0 0", "OFFSET 10 NaN 0"), 12, "OFFSET of 'b' is NaN"),
    "huge_offset": (variant("OFFSET 10 0 0", "OFFSET 10 1e300 0"), 12,
                    MSG_HUGE_OFFSET.format(what="OFFSET of 'b'", value="1e300",
                                           limit=OFFSET_MAX_UNITS)),
    "huge_rotation": (variant("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 0 0 1e30 90"), 25,
                      MSG_HUGE_ROTATION.format(frame=1, value="1e30", channel="a Xrotation",
                                               limit=ROTATION_MAX_DEG)),
    "missing_close_brace": (variant("      }\n    }\n", "      }\n"), 20,
                            "MOTION reached with 1 unclosed '{' (joint 'base' opened at line 2)"),
    "extra_close_brace": (variant("}\nMOTION", "}\n}\nMOTION"), 21, "'}' without matching '{'"),
    "missing_offset": (variant("    OFFSET 0 10 0\n", ""), 18, "joint 'a' (line 6) has no OFFSET"),
    "bad_frame_time": (variant("Frame Time: 0.0333333", "Frame Time: 0"), 23,
                       "Frame Time must be > 0 s"),
    "no_frames_line": (variant("Frames: 4\n", ""), 22, "expected 'Frames: N' after MOTION"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_file_gives_one_line_error_with_file_and_line(tmp_path, case):
    text, line, fragment = MALFORMED[case]
    p = tmp_path / f"{case}.bvh"
    p.write_text(text)
    for reader in (lambda: read_bvh(p, scale=S), lambda: list(iter_bvh(p, scale=S)[2])):
        with pytest.raises(BVHError) as exc:
            reader()
        msg = str(exc.value)
        assert "\n" not in msg
        assert msg.startswith(f"{p}:{line}: "), msg
        assert fragment in msg, msg


def random_motion(rng: np.random.Generator, orders: tuple[str, ...]) -> Motion:
    J = len(orders)
    parents = np.concatenate([[-1], rng.integers(0, np.arange(1, J))])
    skel = Skeleton(tuple(f"j{i}" for i in range(J)), parents, rng.normal(0, 0.2, (J, 3)),
                    {J - 1: np.array([0.0, 0.05, 0.1])}, orders)
    q = rotvec_to_quat(rng.normal(0, 1.5, (20, J, 3)))
    return Motion(skel, 60.0, rng.normal(0, 1.0, (20, 3)), q, "random")


@pytest.mark.parametrize("scale", [0.01, UNIT_SCALES["cmu_asf"], 1.0])
def test_round_trip_of_arbitrary_rotations_and_orders(tmp_path, scale):
    rng = np.random.default_rng(7)
    m = random_motion(rng, ("ZYX", "ZXY", "XYZ", "YZX", "YXZ", "XZY", "ZXY"))
    p = tmp_path / "rt.bvh"
    write_bvh(m, p, scale=scale)
    back = read_bvh(p, scale=scale)
    # The file lists joints depth-first; the random parents are not in that order.
    idx = [back.skeleton.names.index(n) for n in m.skeleton.names]
    assert idx != list(range(len(idx)))
    assert back.fps == 60.0
    assert [back.skeleton.rotation_orders[i] for i in idx] == list(m.skeleton.rotation_orders)
    pos, rot = fk(m.skeleton, m.root_pos, m.rotations)
    pos2, rot2 = fk(back.skeleton, back.root_pos, back.rotations)
    assert np.abs(pos2[:, idx] - pos).max() < 1e-6
    assert np.abs(rot2[:, idx] - rot).max() < 1e-7
    tip = end_site_positions(m.skeleton, rot, pos)[6]
    assert np.abs(end_site_positions(back.skeleton, rot2, pos2)[idx[6]] - tip).max() < 1e-6


def test_write_rejects_non_finite_motion(tmp_path):
    m = random_motion(np.random.default_rng(1), ("ZXY", "ZXY"))
    m.root_pos[3, 1] = np.nan
    with pytest.raises(BVHError, match="non-finite"):
        write_bvh(m, tmp_path / "x.bvh")


# ---- real CMU clips ---------------------------------------------------------------------------


def header_frames(path: Path) -> int:
    return int(re.search(r"^Frames:\s*(\d+)", path.read_text(), re.M).group(1))


@pytest.fixture(scope="module")
def cmu_clips(cmu_dir) -> dict[str, BVHMotion]:
    paths = sorted(cmu_dir.glob("*.bvh"))
    assert len(paths) >= 18
    return {p.name: read_bvh(p) for p in paths}


def test_every_cmu_clip_loads_with_plausible_units(cmu_dir, cmu_clips):
    for name, m in cmu_clips.items():
        mb = name.startswith("75_")
        assert len(m) == header_frames(cmu_dir / name) == m.info.n_frames
        assert m.fps == (30.0 if mb else 120.0)
        assert m.info.unit == ("cmu_asf" if mb else "cm")
        assert m.skeleton.n_joints == (31 if mb else 43)
        assert len(m.skeleton.end_sites) == (7 if mb else 14)
        pos = m.positions()
        roles = roles_for(m.skeleton)
        # Frame 0 stands on the floor (z ~ 0): hip 0.8-1.1 m above it, feet below 0.12 m.
        assert 0.8 <= m.info.hip_height * m.info.scale <= 1.1, name
        assert 0.78 <= pos[0, roles.root, 2] <= 1.1, name
        assert np.all(np.abs(pos[0, list(roles.foot), 2]) < 0.12), name
        lengths = {k: np.linalg.norm(pos[0, list(getattr(roles, a))] - pos[0, list(getattr(
            roles, b))], axis=-1) for k, (a, b) in {"thigh": ("hip", "knee"),
                                                     "shin": ("knee", "foot"),
                                                     "upper_arm": ("shoulder", "elbow"),
                                                     "forearm": ("elbow", "hand")}.items()}
        lo_hi = {"thigh": (0.3, 0.55), "shin": (0.3, 0.55), "upper_arm": (0.2, 0.4),
                 "forearm": (0.18, 0.35)}
        for k, v in lengths.items():
            assert np.all((lo_hi[k][0] <= v) & (v <= lo_hi[k][1])), (name, k, v)
        # Frame 0 is a T-pose facing -y (file +z): left hand at +x, hands at shoulder height.
        hands, shoulders = pos[0, list(roles.hand)], pos[0, list(roles.shoulder)]
        assert hands[0, 0] > shoulders[0, 0] + 0.4 and hands[1, 0] < shoulders[1, 0] - 0.4
        assert np.all(np.abs(hands[:, 2] - shoulders[:, 2]) < 0.1), name
        assert np.isfinite(pos).all()


def test_walks_travel_along_world_minus_y(cmu_clips):
    # File forward +z becomes world -y; the README gives ~3.6 m (07_01) and ~4.2 m (09_01).
    for name, length in (("07_01.bvh", 3.58), ("09_01.bvh", 4.22)):
        m = cmu_clips[name]
        d = m.root_pos[-1] - m.root_pos[1]
        assert -d[1] == pytest.approx(length, abs=0.15) and abs(d[0]) < 0.2 and abs(d[2]) < 0.1


def test_round_trip_reproduces_world_positions_on_every_clip(tmp_path, cmu_clips):
    for name, m in cmu_clips.items():
        p = tmp_path / name
        write_bvh(m, p)  # in the units it was read with
        back = read_bvh(p)
        assert back.info.unit == m.info.unit and len(back) == len(m)
        assert back.skeleton.names == m.skeleton.names
        assert back.skeleton.rotation_orders == m.skeleton.rotation_orders
        pos, rot = fk(m.skeleton, m.root_pos, m.rotations)
        pos2, rot2 = fk(back.skeleton, back.root_pos, back.rotations)
        assert np.abs(pos2 - pos).max() < 1e-6, name
        es, es2 = (end_site_positions(s, r, q) for s, r, q in
                   ((m.skeleton, rot, pos), (back.skeleton, rot2, pos2)))
        assert max(np.abs(es[j] - es2[j]).max() for j in es) < 1e-6, name


def test_streaming_reader_equals_full_reader(cmu_dir, cmu_clips):
    for name, m in cmu_clips.items():
        skel, fps, frames = iter_bvh(cmu_dir / name)
        assert fps == m.fps and skel.names == m.skeleton.names
        assert np.array_equal(skel.offsets, m.skeleton.offsets)
        n = 0
        for i, fr in enumerate(frames):
            assert np.array_equal(fr.root_pos, m.root_pos[i])
            assert np.array_equal(fr.rotations, m.rotations[i])
            n += 1
        assert n == len(m)


def test_positions_agree_with_pybvh(cmu_dir, cmu_clips):
    pybvh = pytest.importorskip("pybvh")
    for name in ("07_01.bvh", "75_17.bvh"):
        ref = pybvh.read_bvh_file(cmu_dir / name)
        m = cmu_clips[name]
        idx = [m.skeleton.names.index(n) for n in ref.joint_names]
        ours_in_file_frame = m.positions()[:, idx] @ C_FILE_TO_WORLD / m.info.scale
        assert np.abs(ours_in_file_frame - ref.joint_positions()).max() < 1e-9


def test_utf8_byte_order_mark_is_accepted(tmp_path):
    p = tmp_path / "bom.bvh"
    p.write_bytes(b"\xef\xbb\xbf" + (DATA / "chain_zxy.bvh").read_bytes())
    a, b = read_bvh(DATA / "chain_zxy.bvh", scale=S), read_bvh(p, scale=S)
    assert np.array_equal(a.positions(), b.positions())


def test_1500_levels_of_nesting_parse_without_recursion(tmp_path):
    n = 1500
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for i in range(1, n):
        lines += [f"JOINT j{i}", "{", "OFFSET 0 -0.1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "OFFSET 0 -0.1 0", "}"] + ["}"] * n
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.01",
              " ".join(["0", "150", "0"] + ["0"] * (3 * n))]
    p = tmp_path / "deep.bvh"
    p.write_text("\n".join(lines) + "\n")
    m = read_bvh(p)  # no humanoid roles: the root above the lowest point, 150 units = cm
    assert m.skeleton.n_joints == n
    assert m.positions()[0, -1, 2] == pytest.approx(m.root_pos[0, 2] - (n - 1) * 0.1 * m.info.scale)


def test_duplicate_joint_names_name_the_file_line_and_joint(tmp_path):
    p = tmp_path / "dup.bvh"
    p.write_text(BASE.replace("JOINT b", "JOINT a"))
    with pytest.raises(BVHError, match=r"dup\.bvh:10: joint name 'a' is used twice \(first at "
                                       r"line 6\)"):
        read_bvh(p, scale=S)


def test_huge_rotation_is_held_like_nan_in_later_frames_and_refused_in_frame_0(tmp_path):
    """A 1e30-degree channel is no angle (sin and cos of it are noise): with ``allow_nan`` a
    later frame holding one is listed in nan_frames with NaN rotations (held and flagged
    downstream, as bench.clips.checks treats single far roots); frame 0 defines the skeleton
    and is refused with its line, file and channel. An unwrapped 7200-degree spin is kept."""
    p = tmp_path / "huge.bvh"
    p.write_text(variant("1 2 3 90 0 0", f"1 2 3 {-5 * ROTATION_MAX_DEG:g} 0 0"))
    m = read_bvh(p, scale=S, allow_nan=True)
    assert m.info.nan_frames == (3,)
    assert np.isnan(m.rotations[3, 0]).all() and np.isfinite(m.rotations[:3]).all()
    assert np.isfinite(m.root_pos).all()
    first = tmp_path / "huge0.bvh"
    first.write_text(variant("0 0 0 0 0 0 0 0 0 0 0 0", "0 0 0 0 0 0 0 0 0 0 0 1e30"))
    with pytest.raises(BVHError) as e:
        read_bvh(first, scale=S, allow_nan=True)
    assert str(e.value) == f"{first}:24: " + MSG_HUGE_ROTATION.format(
        frame=0, value="1e30", channel="b Yrotation", limit=ROTATION_MAX_DEG)
    spin = tmp_path / "spin.bvh"
    spin.write_text(variant("1 2 3 90 0 0", "1 2 3 7290 0 0"))
    a, b = read_bvh(spin, scale=S), read_bvh(DATA / "chain_zxy.bvh", scale=S)
    assert np.allclose(a.positions(), b.positions(), atol=1e-9)  # 7290 = 90 + 20 turns
