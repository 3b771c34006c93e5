"""Automatic control points (mjcf_scenes.autocp): counts, correspondence, rigid motion, shape."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator
from scipy.spatial.distance import pdist

from mjcf_scenes.autocp import floor_control_points, object_control_points
from mjcf_scenes.loader import load_pair, load_scene
from mjcf_scenes.scene import Geom, SceneObject

ROOM = "".join(f'<site name="room.{k}" pos="{x} {y} 0"/>' for k, (x, y) in enumerate(
    [(0, 0), (5, 0), (5, 4), (0, 4)]))


def _scene(bodies: str) -> str:
    return (f'<mujoco><compiler angle="degree"/><worldbody><geom name="floor" type="plane" '
            f'size="2.5 2 0.1" pos="2.5 2 0"/>{ROOM}{bodies}</worldbody></mujoco>')


def _stool_body(pos: str, euler: str, seat_h: float = 0.46) -> str:
    """A stool with every primitive kind: disc base, capsule column, seat box, sphere knob."""
    col = (seat_h - 0.07) / 2
    return (f'<body name="stool" pos="{pos}" euler="{euler}">'
            '<geom type="cylinder" size="0.2 0.01" pos="0 0 0.01"/>'
            f'<geom type="capsule" size="0.03 {col - 0.03}" pos="0 0 {0.02 + col}"/>'
            '<geom name="stool.seat" type="box" size="0.18 0.18 0.025" '
            f'pos="0 0 {seat_h - 0.025}"/>'
            '<geom type="sphere" size="0.03" pos="0.18 0 0.2"/></body>')


def _write_pair(tmp_path: Path, local: str, remote: str) -> Path:
    d = tmp_path / "pair"
    d.mkdir()
    (d / "local.xml").write_text(_scene(local))
    (d / "remote.xml").write_text(_scene(remote))
    return d


def test_rigidly_moved_object_gets_rigidly_moved_points(tmp_path: Path) -> None:
    d = _write_pair(tmp_path, _stool_body("1.5 1.2 0", "0 0 0"), _stool_body("3.2 2.5 0", "0 0 37"))
    pair = load_pair(d)
    lo, ro = pair.local.objects["stool"], pair.remote.objects["stool"]
    S, T = pair.control_point_pairs("stool")
    # 4 geoms x (8 box corners + top centre) + 4 seat edge midpoints, none coincide
    assert len(S) == 4 * 9 + 4 and pair.local.cp_report["stool"] == (40, "auto")
    R = ro.rot @ lo.rot.T
    t = ro.pos - R @ lo.pos
    np.testing.assert_allclose(T, S @ R.T + t, atol=1e-9)
    assert np.degrees(np.arctan2(R[1, 0], R[0, 0])) == pytest.approx(37.0)
    # floor: room corners stay, footprint corners move with the stool
    Sf, Tf = pair.control_point_pairs("floor")
    assert len(Sf) == 4 + 4
    np.testing.assert_allclose(Tf[:4], Sf[:4], atol=1e-12)
    np.testing.assert_allclose(Tf[4:], Sf[4:] @ R.T + t, atol=1e-9)
    # a TPS fitted to the automatic points reproduces the rigid motion around the object
    f = RBFInterpolator(S, T, kernel="thin_plate_spline", degree=1)
    P = lo.pos + np.random.default_rng(3).uniform([-0.4, -0.4, 0], [0.4, 0.4, 0.8], (50, 3))
    np.testing.assert_allclose(f(P), P @ R.T + t, atol=1e-8)


def test_general_rotation_is_exact_for_object_points() -> None:
    rng = np.random.default_rng(11)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = q * np.sign(np.linalg.det(q))
    t = np.array([0.3, -1.0, 2.0])
    parts = [("box", [0.2, 0.1, 0.3], [0.1, 0, 0.3]), ("cylinder", [0.1, 0.2, 0], [0, 0.2, 0.1]),
             ("capsule", [0.05, 0.1, 0], [-0.2, 0, 0.5])]
    a = [Geom(k, np.array(p, float), np.eye(3), np.array(s, float)) for k, s, p in parts]
    b = [Geom(g.kind, R @ g.pos + t, R, g.size) for g in a]
    la = SceneObject("chair_9", np.zeros(3), np.eye(3), tuple(a), "chair")
    lb = SceneObject("chair_9", t, R, tuple(b), "chair", floor_z=float(t[2]))
    assert la.seat_geom == lb.seat_geom == 0 and la.top_geom == lb.top_geom == 2
    (na, Pa), (nb, Pb) = object_control_points(la), object_control_points(lb)
    assert na == nb
    np.testing.assert_allclose(Pb, Pa @ R.T + t, atol=1e-12)


def test_single_box_points_known_answer() -> None:
    g = Geom("box", np.array([1.0, 2.0, 0.5]), np.eye(3), np.array([0.3, 0.2, 0.5]))
    names, P = object_control_points(SceneObject("box_1", g.pos, np.eye(3), (g,)))
    assert len(names) == 13  # 8 corners, top centre, 4 top edge midpoints (it is the top geom)
    corners = np.array([[1 + sx * 0.3, 2 + sy * 0.2, 0.5 + sz * 0.5]
                        for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)])
    np.testing.assert_allclose(P[:8], corners, atol=1e-12)
    np.testing.assert_allclose(P[names.index("auto.box_1.g0.top")], [1, 2, 1], atol=1e-12)
    edges = P[[names.index(f"auto.box_1.g0.e{k}") for k in range(4)]]
    np.testing.assert_allclose(np.sort(edges[:, 0]), [0.7, 1, 1, 1.3], atol=1e-12)
    np.testing.assert_allclose(edges[:, 2], 1.0, atol=1e-12)


def test_coincident_points_are_dropped_once() -> None:
    """Two stacked boxes share 4 corners: they are kept once, on the first geom."""
    a = Geom("box", np.array([0, 0, 0.2]), np.eye(3), np.array([0.3, 0.3, 0.2]))
    b = Geom("box", np.array([0, 0, 0.45]), np.eye(3), np.array([0.3, 0.3, 0.05]))
    names, P = object_control_points(SceneObject("cabinet", np.zeros(3), np.eye(3), (a, b)))
    assert len(names) == 9 + 13 - 4
    assert pdist(P).min() >= 1e-4
    assert "auto.cabinet.g0.c4" in names and "auto.cabinet.g1.c0" not in names


def test_reshaped_object_points_still_correspond(tmp_path: Path) -> None:
    """A taller remote stool: same names; points on unchanged geoms identical, the seat's
    points lifted by exactly the height difference."""
    d = _write_pair(tmp_path, _stool_body("2 2 0", "0 0 0", 0.46),
                    _stool_body("2 2 0", "0 0 0", 0.52))
    pair = load_pair(d)
    ln, S = pair.local.control_points["stool"]
    rn, T = pair.remote.control_points["stool"]
    assert ln == rn
    base = [i for i, n in enumerate(ln) if ".g0." in n]
    seat = [i for i, n in enumerate(ln) if ".g2." in n]
    np.testing.assert_allclose(T[base], S[base], atol=1e-12)
    np.testing.assert_allclose(T[seat] - S[seat], [[0, 0, 0.06]] * len(seat), atol=1e-12)
    assert pair.remote.objects["stool"].seat_z == pytest.approx(0.52)


def test_floor_points_room_corners_and_footprints() -> None:
    R = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # 90 deg yaw
    g = Geom("box", np.array([2.0, 1.0, 0.5]), R, np.array([0.4, 0.2, 0.5]))
    obj = SceneObject("box_a", g.pos * [1, 1, 0], R, (g,))
    room = np.array([[0, 0], [5, 0], [5, 4], [0, 4.0]])
    names, P = floor_control_points(room, [obj], floor_z=0.1)
    assert names[:4] == tuple(f"auto.floor.room.{k}" for k in range(4))
    assert names[4:] == tuple(f"auto.floor.box_a.{k}" for k in range(4))
    np.testing.assert_allclose(P[:, 2], 0.1)
    fp = P[4:, :2]
    np.testing.assert_allclose(np.sort(fp[:, 0]), [1.8, 1.8, 2.2, 2.2], atol=1e-12)
    np.testing.assert_allclose(np.sort(fp[:, 1]), [0.6, 0.6, 1.4, 1.4], atol=1e-12)


def test_shipped_lounge_stool_uses_automatic_points() -> None:
    pair = load_pair("lounge")
    assert pair.local.cp_report["stool"][1] == "auto"
    S, T = pair.control_point_pairs("stool")
    assert len(S) >= 12 and len(S) == len(T)
    # the base disc is the same geom in both rooms: its points move rigidly
    lo, ro = pair.local.objects["stool"], pair.remote.objects["stool"]
    R = ro.rot @ lo.rot.T
    t = ro.pos - R @ lo.pos
    names = pair.local.control_points["stool"][0]
    base = [i for i, n in enumerate(names) if ".g0." in n]
    np.testing.assert_allclose(T[base], S[base] @ R.T + t, atol=1e-9)


def test_scene_without_sites_gets_reported_counts(tmp_path: Path) -> None:
    (tmp_path / "s.xml").write_text(_scene(_stool_body("1 1 0", "0 0 0")))
    s = load_scene(tmp_path / "s.xml")
    assert s.cp_report == {"stool": (40, "auto"), "floor": (8, "auto")}
