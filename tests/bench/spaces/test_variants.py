"""Remote-space variants: identity, rotation of a footprint, size scaling, invalid variants."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from bench.spaces.variants import VariantError, VariantSpec, layout, make_variant, write_pair

# A 5 x 4 m room centred at (1, 0.5), a table (1.4 x 0.8 x 0.74) and a stool, hand-placed cps.
LOCAL = """
<mujoco model="t">
  <compiler angle="degree"/>
  <worldbody>
    <geom name="floor" type="plane" pos="1 0.5 0" size="2.5 2 0.1"/>
    <site name="room.0" pos="-1.5 -1.5 0"/><site name="room.1" pos="3.5 -1.5 0"/>
    <site name="room.2" pos="3.5 2.5 0"/><site name="room.3" pos="-1.5 2.5 0"/>
    <site name="cp.floor.0" pos="-1.5 -1.5 0"/><site name="cp.floor.1" pos="3.5 -1.5 0"/>
    <site name="cp.floor.2" pos="3.5 2.5 0"/><site name="cp.floor.3" pos="-1.5 2.5 0"/>
    <site name="cp.floor.4" pos="1.3 0.1 0"/><site name="cp.floor.5" pos="2.7 0.9 0"/>
    <body name="table" pos="2 0.5 0" euler="0 0 0">
      <geom type="box" pos="0 0 0.72" size="0.7 0.4 0.02"/>
      <geom type="cylinder" pos="0.6 0.3 0.35" size="0.03 0.35"/>
      <site name="cp.table.0" pos="-0.7 -0.4 0.74"/><site name="cp.table.1" pos="0.7 -0.4 0.74"/>
      <site name="cp.table.2" pos="0.7 0.4 0.74"/><site name="cp.table.3" pos="-0.7 0.4 0.74"/>
      <site name="cp.table.4" pos="-0.7 -0.4 0"/><site name="cp.table.5" pos="0.7 0.4 0"/>
    </body>
    <body name="stool" pos="0 0 0" euler="0 0 30">
      <geom type="box" pos="0 0 0.225" size="0.2 0.15 0.225"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture()
def local_xml(tmp_path: Path) -> Path:
    p = tmp_path / "local.xml"
    p.write_text(LOCAL)
    return p


def _compiled(xml: str):
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    return m, d


def _poses(xml: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m, d = _compiled(xml)
    return d.xpos.copy(), d.xquat.copy(), d.site_xpos.copy()


def test_identity_variant_gives_local_scene_back(local_xml: Path) -> None:
    ref = _poses(LOCAL)
    for xml in (make_variant(local_xml), make_variant(local_xml, size=0.0, yaw_deg=0.0,
                                                      object="table", shift=(0.0, 0.0))):
        got = _poses(xml)
        for a, b in zip(ref, got, strict=True):
            np.testing.assert_allclose(b, a, atol=1e-9)


def test_zero_size_with_other_object_yaw_keeps_table_exactly(local_xml: Path) -> None:
    m0, d0 = _compiled(LOCAL)
    m1, d1 = _compiled(make_variant(local_xml, yaw_deg=20.0, object="stool"))
    t = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_BODY, "table")
    np.testing.assert_allclose(d1.xpos[t], d0.xpos[t], atol=1e-9)
    for k in range(6):
        s = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_SITE, f"cp.table.{k}")
        np.testing.assert_allclose(d1.site_xpos[s], d0.site_xpos[s], atol=1e-9)


def test_yaw_90_rotates_table_footprint_by_90_degrees(local_xml: Path) -> None:
    lay0 = layout(*_compiled(LOCAL))
    lay1 = layout(*_compiled(make_variant(local_xml, yaw_deg=90.0, object="table")))
    f0, f1 = lay0.footprints["table"], lay1.footprints["table"]
    c0 = (f0.min(0) + f0.max(0)) / 2
    c1 = (f1.min(0) + f1.max(0)) / 2
    np.testing.assert_allclose(c1, c0, atol=1e-9)  # turns about its own centre
    ext0, ext1 = f0.max(0) - f0.min(0), f1.max(0) - f1.min(0)
    np.testing.assert_allclose(ext0, [1.4, 0.8], atol=1e-9)
    np.testing.assert_allclose(ext1, [0.8, 1.4], atol=1e-9)  # x and y extents swap
    # each rotated corner is the local corner turned +90 deg about the centre
    rot = (f0 - c0) @ np.array([[0.0, 1.0], [-1.0, 0.0]]) + c0
    d = np.linalg.norm(rot[:, None, :] - f1[None, :, :], axis=2).min(axis=1)
    assert d.max() < 1e-9
    # control points move rigidly with the table: distances between them are kept
    m0, d0 = _compiled(LOCAL)
    m1, d1 = _compiled(make_variant(local_xml, yaw_deg=90.0, object="table"))
    ids = [mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_SITE, f"cp.table.{k}") for k in range(6)]
    P, Q = d0.site_xpos[ids], d1.site_xpos[ids]
    np.testing.assert_allclose(np.linalg.norm(Q - Q[0], axis=1), np.linalg.norm(P - P[0], axis=1),
                               atol=1e-9)
    v0, v1 = P[1] - P[0], Q[1] - Q[0]
    ang = math.degrees(math.atan2(v1[1], v1[0]) - math.atan2(v0[1], v0[0]))
    assert ang == pytest.approx(90.0, abs=1e-7)


def test_room_size_scales_room_and_positions_not_objects(local_xml: Path) -> None:
    lay0 = layout(*_compiled(LOCAL))
    lay1 = layout(*_compiled(make_variant(local_xml, size=0.2)))
    C = np.array([1.0, 0.5])
    np.testing.assert_allclose(lay1.room, C + 1.2 * (lay0.room - C), atol=1e-9)
    for name in ("table", "stool"):
        f0, f1 = lay0.footprints[name], lay1.footprints[name]
        np.testing.assert_allclose(f1.max(0) - f1.min(0), f0.max(0) - f0.min(0), atol=1e-9)
        c0, c1 = (f0.min(0) + f0.max(0)) / 2, (f1.min(0) + f1.max(0)) / 2
        np.testing.assert_allclose(c1, C + 1.2 * (c0 - C), atol=1e-9)
    m1, d1 = _compiled(make_variant(local_xml, size=0.2))
    fl = mujoco.mj_name2id(m1, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    np.testing.assert_allclose(m1.geom_size[fl][:2], [3.0, 2.4], atol=1e-9)
    corner = mujoco.mj_name2id(m1, mujoco.mjtObj.mjOBJ_SITE, "cp.floor.2")
    np.testing.assert_allclose(d1.site_xpos[corner][:2], C + 1.2 * (np.array([3.5, 2.5]) - C))
    # a floor cp on the table footprint moves with the table, keeping its offset to it
    fp = mujoco.mj_name2id(m1, mujoco.mjtObj.mjOBJ_SITE, "cp.floor.4")
    tc = C + 1.2 * (np.array([2.0, 0.5]) - C)
    np.testing.assert_allclose(d1.site_xpos[fp][:2], tc + np.array([-0.7, -0.4]), atol=1e-9)


def test_height_change_lowers_table_top_and_its_cps(local_xml: Path) -> None:
    lay = layout(*_compiled(make_variant(local_xml, height=-0.1, object="table")))
    assert lay.top_z["table"] == pytest.approx(0.74 * 0.9, abs=1e-9)
    m, d = _compiled(make_variant(local_xml, height_m=0.05, object="stool"))
    assert layout(m, d).top_z["stool"] == pytest.approx(0.50, abs=1e-9)
    m, d = _compiled(make_variant(local_xml, height=-0.1, object="table"))
    s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cp.table.2")
    assert d.site_xpos[s][2] == pytest.approx(0.666, abs=1e-9)


def test_cut_corner_makes_pentagon_and_moves_corner_cp(local_xml: Path) -> None:
    m, d = _compiled(make_variant(local_xml, cut_corner=(2, 1.0)))
    lay = layout(m, d)
    assert len(lay.room) == 5
    np.testing.assert_allclose(lay.room[2], [3.5, 1.5], atol=1e-9)
    np.testing.assert_allclose(lay.room[3], [2.5, 2.5], atol=1e-9)
    s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cp.floor.2")
    np.testing.assert_allclose(d.site_xpos[s][:2], [3.0, 2.0], atol=1e-9)


def test_invalid_variants_are_reported(local_xml: Path) -> None:
    with pytest.raises(VariantError, match="overlap") as e:
        make_variant(local_xml, object="stool", shift=(2.6, 0.8))  # onto the leg
    assert "'stool'" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(VariantError, match="outside the room"):
        make_variant(local_xml, size=-0.7)  # objects keep their size: the table leaves the room
    with pytest.raises(VariantError, match="no object named 'sofa'"):
        make_variant(local_xml, yaw_deg=10, object="sofa")
    with pytest.raises(VariantError, match="cut length"):
        make_variant(local_xml, cut_corner=(0, 9.0))


def test_write_pair_folder(local_xml: Path, tmp_path: Path) -> None:
    out = write_pair(local_xml, tmp_path / "pair", VariantSpec(yaw_deg=15, object="table"))
    assert (out / "local.xml").exists() and (out / "remote.xml").exists()
    _compiled((out / "remote.xml").read_text())
