"""Scene loader, signed distances and the shipped pairs (mjcf_scenes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator
from scipy.spatial.transform import Rotation

from mjcf_scenes.errors import SceneError
from mjcf_scenes.geometry import points_in_polygon
from mjcf_scenes.loader import ROOM_TOL, load_pair, load_scene, pair_dir, shipped_pairs
from mjcf_scenes.scene import Geom, SceneObject

I3 = np.eye(3)
RNG = np.random.default_rng(7)


# --- closed-form signed distances ----------------------------------------------------------

def _geom(kind: str, size, pos=(0, 0, 0), rot=I3) -> Geom:  # noqa: ANN001
    return Geom(kind, np.asarray(pos, float), np.asarray(rot, float), np.asarray(size, float))


@pytest.mark.parametrize(("point", "expected"), [
    ((0, 0, 0), -0.1),                        # centre: nearest face is z at 0.1
    ((0.25, 0, 0), -0.05),                    # inside near the +x face
    ((0.5, 0, 0), 0.2),                       # outside a face
    ((0.4, 0.3, 0), np.hypot(0.1, 0.1)),      # outside an edge
    ((0.4, 0.3, 0.2), np.sqrt(3) * 0.1),      # outside a corner
    ((0.3, 0.2, 0.1), 0.0),                   # on a corner
])
def test_box_signed_distance_known_answers(point, expected) -> None:  # noqa: ANN001
    g = _geom("box", (0.3, 0.2, 0.1))
    assert g.signed_distance(np.array([point]))[0] == pytest.approx(expected, abs=1e-12)


def test_rotated_box_equals_box_in_its_frame() -> None:
    R = Rotation.from_euler("zyx", [30, 10, -20], degrees=True).as_matrix()
    p = np.array([1.0, -2.0, 0.5])
    g = _geom("box", (0.3, 0.2, 0.1), p, R)
    Q = RNG.uniform(-0.6, 0.6, (200, 3))  # points in the box frame
    ref = _geom("box", (0.3, 0.2, 0.1)).signed_distance(Q)
    np.testing.assert_allclose(g.signed_distance(p + Q @ R.T), ref, atol=1e-12)
    # a point 0.2 m beyond the local +x face, in world
    assert g.signed_distance(p + R[:, 0] * 0.5)[0] == pytest.approx(0.2, abs=1e-12)


def test_sphere_signed_distance() -> None:
    g = _geom("sphere", (0.2, 0, 0), (1, 2, 3))
    P = RNG.uniform(0, 4, (100, 3))
    np.testing.assert_allclose(g.signed_distance(P), np.linalg.norm(P - [1, 2, 3], axis=1) - 0.2,
                               atol=1e-12)


@pytest.mark.parametrize(("point", "expected"), [
    ((0.5, 0, 0), 0.4), ((0, 0, 0.6), 0.2), ((0.05, 0, 0), -0.05), ((0, 0, 0.35), -0.05),
    ((0.3, 0.4, -0.3), 0.4),  # beside the bottom end of the segment
])
def test_capsule_signed_distance(point, expected) -> None:  # noqa: ANN001
    g = _geom("capsule", (0.1, 0.3, 0))
    assert g.signed_distance(np.array([point]))[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("point", "expected"), [
    ((0.3, 0, 0.2), np.hypot(0.1, 0.1)),   # outside the rim
    ((0.1, 0, 0.3), 0.2),                  # above the cap
    ((0.5, 0, 0), 0.3),                    # beside the side
    ((0, 0, 0), -0.1),                     # centre: the caps are nearer than the side
    ((0.15, 0, 0), -0.05),                 # inside near the side
    ((0, 0.19, 0.05), -0.01),              # inside near the rim: side at 0.01
])
def test_cylinder_signed_distance(point, expected) -> None:  # noqa: ANN001
    g = _geom("cylinder", (0.2, 0.1, 0))
    assert g.signed_distance(np.array([point]))[0] == pytest.approx(expected, abs=1e-12)


def test_mesh_box_matches_primitive_box() -> None:
    import trimesh

    R = Rotation.from_euler("z", 25, degrees=True).as_matrix()
    p = np.array([0.5, 0.2, 0.3])
    m = trimesh.creation.box(extents=(0.6, 0.4, 0.2))
    mesh = Geom("mesh", p, R, np.zeros(3), p + m.vertices @ R.T, np.asarray(m.faces))
    box = _geom("box", (0.3, 0.2, 0.1), p, R)
    P = p + RNG.uniform(-0.5, 0.5, (300, 3))
    np.testing.assert_allclose(mesh.signed_distance(P), box.signed_distance(P), atol=1e-6)


@pytest.mark.parametrize(("kind", "size"), [
    ("box", (0.3, 0.2, 0.1)), ("sphere", (0.2, 0, 0)), ("capsule", (0.1, 0.3, 0)),
    ("cylinder", (0.2, 0.1, 0)),
])
def test_closest_point_is_on_surface_at_the_signed_distance(kind: str, size) -> None:  # noqa: ANN001
    R = Rotation.from_euler("xyz", [20, -35, 50], degrees=True).as_matrix()
    g = _geom(kind, size, (0.1, 0.2, 0.3), R)
    P = RNG.uniform(-0.6, 0.9, (400, 3))
    C = g.closest_point(P)
    np.testing.assert_allclose(g.signed_distance(C), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(P - C, axis=1), np.abs(g.signed_distance(P)),
                               atol=1e-12)


def test_object_is_min_over_geoms() -> None:
    geoms = (_geom("box", (0.2, 0.2, 0.02), (0, 0, 0.43)), _geom("cylinder", (0.03, 0.2, 0)),
             _geom("capsule", (0.02, 0.2, 0), (0.3, 0, 0.2)))
    obj = SceneObject("stool", np.zeros(3), I3, geoms)
    P = RNG.uniform(-0.5, 0.5, (6, 3)) + [0, 0, 0.3]
    ref = np.min([g.signed_distance(P) for g in geoms], axis=0)
    np.testing.assert_allclose(obj.signed_distance(P), ref, atol=1e-12)


def test_normals_of_box_and_sphere() -> None:
    R = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    box = SceneObject("box_1", np.zeros(3), R, (_geom("box", (0.3, 0.2, 0.1), (0, 0, 0), R),))
    n = box.normal(np.array([R[:, 0] * 0.5, R[:, 2] * 0.05, -R[:, 1] * 0.15]))
    np.testing.assert_allclose(n, [R[:, 0], R[:, 2], -R[:, 1]], atol=1e-6)
    ball = SceneObject("ball", np.zeros(3), I3, (_geom("sphere", (0.2, 0, 0), (1, 1, 1)),))
    P = RNG.uniform(0, 2, (20, 3))
    u = (P - 1) / np.linalg.norm(P - 1, axis=1, keepdims=True)
    np.testing.assert_allclose(ball.normal(P), u, atol=1e-6)


def test_footprint_and_aabb_of_rotated_box() -> None:
    R = Rotation.from_euler("z", 45, degrees=True).as_matrix()
    obj = SceneObject("box_1", np.array([1.0, 1.0, 0.0]), R,
                      (_geom("box", (0.3, 0.3, 0.5), (1, 1, 0.5), R),))
    fp = obj.footprint()
    x, y = fp[:, 0], fp[:, 1]
    assert 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) == pytest.approx(0.36)
    h = 0.3 * np.sqrt(2)
    np.testing.assert_allclose(obj.aabb, [[1 - h, 1 - h, 0], [1 + h, 1 + h, 1.0]], atol=1e-12)
    assert obj.top_z == pytest.approx(1.0)


# --- shipped pairs ---------------------------------------------------------------------------

def test_shipped_pairs_listed() -> None:
    assert shipped_pairs() == ("corridor", "lounge", "office")
    assert (pair_dir("office") / "remote.xml").is_file()
    with pytest.raises(SceneError, match="no shipped pair 'attic'"):
        pair_dir("attic")


@pytest.mark.parametrize("name", ["office", "lounge", "corridor"])
def test_shipped_pair_loads_with_enough_control_points(name: str) -> None:
    pair = load_pair(name)
    assert pair.object_names == tuple(pair.local.objects) == tuple(pair.remote.objects)
    for scene in (pair.local, pair.remote):
        for obj in scene.objects.values():
            n = len(scene.control_points[obj.name][0])
            assert n >= (12 if obj.is_seat else 6 if obj.is_table else 8), (obj.name, n)
            if obj.is_seat:
                assert 0.42 <= obj.seat_z <= 0.50, (obj.name, obj.seat_z)
        # floor: room corners plus at least 3 footprint points per object
        assert len(scene.control_points["floor"][0]) >= 4 + 3 * len(scene.objects)
    for key in (*pair.object_names, "floor"):
        S, T = pair.control_point_pairs(key)
        assert S.shape == T.shape and len(S) >= 4


@pytest.mark.parametrize("name", ["office", "lounge", "corridor"])
def test_shipped_furniture_inside_rooms_and_apart(name: str) -> None:
    pair = load_pair(name)
    for scene in (pair.local, pair.remote):
        objs = list(scene.objects.values())
        for o in objs:
            assert points_in_polygon(o.footprint(), scene.room, tol=ROOM_TOL).all(), (scene.path, o.name)
        # no two pieces touch: >= 0.3 m between footprints (convex: attained at a vertex)
        for a in objs:
            for b in objs:
                if a is not b:
                    P = np.c_[b.footprint(), np.full(len(b.footprint()), 0.01)]
                    assert a.signed_distance(P).min() > 0.3, (scene.path, a.name, b.name)


def test_office_layout() -> None:
    pair = load_pair("office")
    area = [np.ptp(s.room[:, 0]) * np.ptp(s.room[:, 1]) for s in (pair.local, pair.remote)]
    assert area[0] == pytest.approx(20.0) and area[1] / area[0] == pytest.approx(0.64)
    t = pair.local.objects["table"]
    assert t.kind == "table" and 0.72 <= t.top_z <= 0.76
    np.testing.assert_allclose(np.ptp(t.aabb, axis=0), [1.4, 0.8, 0.74], atol=1e-9)
    c1, c2 = pair.local.objects["chair_2"], pair.remote.objects["chair_2"]
    yaw = np.degrees(np.arctan2(c2.rot[1, 0], c2.rot[0, 0])
                     - np.arctan2(c1.rot[1, 0], c1.rot[0, 0]))
    assert yaw == pytest.approx(45.0)
    np.testing.assert_allclose(c1.seat_forward, [0, 1], atol=1e-9)  # faces into the room
    assert np.linalg.norm(pair.remote.objects["table"].pos - 0.8 * t.pos) > 0.2  # table moved
    # the chairs stand clear of the table and of each other (walking lanes >= 0.6 m)
    sd = pair.local.signed_distance(np.array([[2.5, 2.0, 0.5], [0.3, 2.0, 0.5]]))
    assert sd.min() > 0.5


def test_lounge_layout() -> None:
    pair = load_pair("lounge")
    assert len(pair.remote.room) == 5 and len(pair.local.room) == 4
    a = pair.local.objects["armchair"]
    assert a.kind == "armchair" and a.seat_z == pytest.approx(0.44)
    assert a.top_z == pytest.approx(0.85)
    np.testing.assert_allclose(a.seat_forward, [0, -1], atol=1e-9)
    assert pair.local.cp_source["stool"] == "auto" and pair.local.cp_source["armchair"] == "sites"
    assert pair.remote.objects["stool"].seat_z == pytest.approx(0.50)
    assert pair.local.objects["coffee_table"].is_table


def _floor_tps(pair):  # noqa: ANN001, ANN202
    S, T = pair.control_point_pairs("floor")
    return RBFInterpolator(S[:, :2], T[:, :2], kernel="thin_plate_spline", degree=1), S, T


@pytest.mark.parametrize("name", ["office", "lounge", "corridor"])
def test_floor_tps_has_no_foldover(name: str) -> None:
    pair = load_pair(name)
    f, _, _ = _floor_tps(pair)
    lo, hi = pair.local.room.min(axis=0), pair.local.room.max(axis=0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 61), np.linspace(lo[1], hi[1], 61)),
                 axis=-1).reshape(-1, 2)
    h = 1e-5
    J = np.stack([(f(g + [h, 0]) - f(g - [h, 0])) / (2 * h),
                  (f(g + [0, h]) - f(g - [0, h])) / (2 * h)], axis=-1)
    assert np.linalg.det(J).min() > 0.02


@pytest.mark.parametrize(("name", "max_outside"), [("office", 0.02), ("lounge", 0.02)])
def test_floor_tps_keeps_the_room_inside_the_remote_walls(name: str, max_outside: float) -> None:
    pair = load_pair(name)
    f, _, _ = _floor_tps(pair)
    lo, hi = pair.local.room.min(axis=0), pair.local.room.max(axis=0)
    c = (np.arange(60) + 0.5) / 60  # cell centres of a 60 x 60 grid
    g = np.stack(np.meshgrid(lo[0] + c * (hi[0] - lo[0]), lo[1] + c * (hi[1] - lo[1])),
                 axis=-1).reshape(-1, 2)
    g = g[points_in_polygon(g, pair.local.room, tol=ROOM_TOL)]
    outside = ~points_in_polygon(f(g), pair.remote.room, tol=0.01)
    assert outside.mean() < max_outside


def test_shipped_files_match_the_generator() -> None:
    from mjcf_scenes import make_pairs

    for name in ("office", "lounge", "corridor"):
        local, remote = getattr(make_pairs, name)()
        assert (pair_dir(name) / "local.xml").read_text() == local
        assert (pair_dir(name) / "remote.xml").read_text() == remote


def test_corridor_tps_clears_and_affine_collides() -> None:
    """Paper Fig. 13: the straight walk through the gap, mapped by the floor TPS, keeps a body
    radius clear of the remote cabinets; a least-squares affine map runs it into one."""
    pair = load_pair("corridor")
    assert np.ptp(pair.remote.room[:, 1]) < np.ptp(pair.local.room[:, 1])  # narrower
    f, S, T = _floor_tps(pair)
    path = np.stack([np.linspace(0.0, 8.0, 801), np.zeros(801)], axis=1)
    assert pair.local.signed_distance(np.c_[path, np.full(801, 0.5)]).min() > 0.5
    tps = f(path)
    X = np.linalg.lstsq(np.c_[S[:, :2], np.ones(len(S))], T[:, :2], rcond=None)[0]
    aff = np.c_[path, np.ones(801)] @ X
    d_tps = pair.remote.signed_distance(np.c_[tps, np.full(801, 0.5)]).min()
    d_aff = pair.remote.signed_distance(np.c_[aff, np.full(801, 0.5)]).min()
    assert d_tps > 0.15, d_tps
    assert d_aff < -0.05, d_aff


# --- malformed scenes ----------------------------------------------------------------------

BOX_CPS = "".join(f'<site name="cp.box_a.{k}" pos="{x} {y} {z}"/>' for k, (x, y, z) in enumerate(
    [(-.3, -.3, 0), (.3, -.3, 0), (.3, .3, 0), (-.3, .3, 0), (-.3, -.3, 1), (.3, .3, 1)]))
ROOM = "".join(f'<site name="room.{k}" pos="{x} {y} 0"/>' for k, (x, y) in enumerate(
    [(0, 0), (4, 0), (4, 3), (0, 3)]))
FLOOR_CPS = "".join(f'<site name="cp.floor.{k}" pos="{x} {y} 0"/>' for k, (x, y) in enumerate(
    [(0, 0), (4, 0), (4, 3), (0, 3), (1.7, 1.2), (2.3, 1.8)]))


def _xml(body: str = "", floor: str = '<geom name="floor" type="plane" size="2 1.5 0.1" '
         'pos="2 1.5 0"/>', room: str = ROOM, floor_cps: str = FLOOR_CPS,
         box: str | None = None) -> str:
    if box is None:
        box = ('<body name="box_a" pos="2 1.5 0"><geom type="box" pos="0 0 0.5" '
               f'size="0.3 0.3 0.5"/>{BOX_CPS}</body>')
    return f"<mujoco><worldbody>{floor}{room}{floor_cps}{box}{body}</worldbody></mujoco>"


def _pair(tmp_path: Path, local: str, remote: str | None = None) -> Path:
    d = tmp_path / "pair"
    d.mkdir(exist_ok=True)
    (d / "local.xml").write_text(local)
    if remote is not None:
        (d / "remote.xml").write_text(remote)
    return d


def test_minimal_pair_is_valid(tmp_path: Path) -> None:
    pair = load_pair(_pair(tmp_path, _xml(), _xml()))
    assert pair.object_names == ("box_a",)
    assert pair.local.cp_report == {"box_a": (6, "sites"), "floor": (6, "sites")}


CHAIR_EXTRA = ('<body name="chair_1" pos="1 1 0"><geom type="box" size="0.2 0.2 0.2" '
               'pos="0 0 .2"/></body>')
MALFORMED = {
    "object only in local": (
        _xml(CHAIR_EXTRA), _xml(), "pair: object 'chair_1' is in local.xml but not in remote.xml"),
    "cp names differ": (
        _xml(), _xml(box=('<body name="box_a" pos="2 1.5 0"><geom type="box" pos="0 0 0.5" '
                          'size="0.3 0.3 0.5"/>' + BOX_CPS.replace("cp.box_a.5", "cp.box_a.9")
                          + "</body>")),
        "control point names of 'box_a' differ: local-only \\['cp.box_a.5'\\], "
        "remote-only \\['cp.box_a.9'\\]"),
    "too few object cps": (
        _xml(box='<body name="box_a" pos="2 1.5 0"><geom type="box" size=".3 .3 .5"/>'
             '<site name="cp.box_a.0" pos="0 0 0"/><site name="cp.box_a.1" pos="0.1 0 0"/>'
             '<site name="cp.box_a.2" pos="0 0.1 0"/></body>'), None,
        "local.xml: object 'box_a' needs at least 4 non-coplanar control points"),
    "coplanar object cps": (
        _xml(box='<body name="box_a" pos="2 1.5 0"><geom type="box" size=".3 .3 .5"/>'
             + "".join(f'<site name="cp.box_a.{k}" pos="{x} {y} 0.2"/>' for k, (x, y) in
                       enumerate([(0, 0), (.3, 0), (0, .3), (.3, .3), (.1, .2)])) + "</body>"),
        None, "object 'box_a' needs at least 4 non-coplanar"),
    "collinear floor cps": (
        _xml(floor_cps="".join(f'<site name="cp.floor.{k}" pos="{x} 1 0"/>'
                               for k, x in enumerate([0.5, 1, 2, 3]))), None,
        "floor needs at least 3 non-collinear control points"),
    "duplicate cps": (
        _xml(floor_cps=FLOOR_CPS + '<site name="cp.floor.9" pos="4 3 0"/>'), None,
        "control points 'cp.floor.2' and 'cp.floor.9' coincide"),
    "site outside room": (
        _xml(floor_cps=FLOOR_CPS + '<site name="cp.floor.7" pos="4.5 1 0"/>'), None,
        "site 'cp.floor.7' at \\[4.5, 1.0\\] is outside the room polygon"),
    "missing floor": (_xml(floor='<geom name="ground" type="plane" size="2 2 .1"/>'), None,
                      "local.xml: no floor: expected a plane geom named 'floor'"),
    "mujoco rejects": (_xml(body='<body name="bad"><geom type="box" size="-1 1 1"/></body>'),
                       None, "local.xml: MuJoCo rejects the XML: Error: .*size.*line"),
    "cps on one side only": (
        _xml(CHAIR_EXTRA), _xml('<body name="chair_1" pos="1 1 0"><geom type="box" '
                                'size="0.2 0.2 0.2" pos="0 0 .2"/>' + "".join(
                                    f'<site name="cp.chair_1.{k}" pos="{x} {y} {z}"/>'
                                    for k, (x, y, z) in enumerate(
                                        [(0, 0, 0), (.2, 0, 0), (0, .2, 0), (0, 0, .4)]))
                                + "</body>"),
        "'chair_1' has cp.chair_1.K sites in remote.xml but none in local.xml"),
    "cp of unknown body": (_xml(body='<site name="cp.sofa.0" pos="1 1 0"/>'), None,
                           "site 'cp.sofa.0' names no top-level body 'sofa'"),
    "bad cp site name": (_xml(body='<site name="cp.box_a.top" pos="1 1 0"/>'), None,
                         "site 'cp.box_a.top' does not match 'cp.NAME.K'"),
    "unsupported geom": (
        _xml(box='<body name="box_a" pos="2 1.5 0"><geom name="egg" type="ellipsoid" '
             f'size=".3 .2 .5"/>{BOX_CPS}</body>'), None,
        "body 'box_a' geom 'egg': unsupported type 'ellipsoid'"),
    "infinite floor, no room": (
        _xml(floor='<geom name="floor" type="plane" size="0 0 0.1"/>', room=""), None,
        "floor plane is infinite and there are no 'room.K' sites"),
    "auto floor, rooms differ": (
        _xml(floor_cps=""),
        _xml(floor_cps="", room=ROOM + '<site name="room.4" pos="-1 1.5 0"/>'),
        "automatic floor control points need rooms with the same number of corners"),
    "duplicate room corner": (
        _xml(room=ROOM + '<site name="room.4" pos="0 3 0"/>'), None,
        "room corners 3 and 4 coincide at \\[0.0, 3.0\\]"),
    "body without geoms": (_xml(body='<body name="ghost" pos="1 1 0"/>'), None,
                           "body 'ghost' has no geoms"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_pair_gives_its_error(tmp_path: Path, case: str) -> None:
    local, remote, pattern = MALFORMED[case]
    d = _pair(tmp_path, local, remote if remote is not None else _xml())
    with pytest.raises(SceneError, match=pattern) as e:
        load_pair(d)
    msg = str(e.value)
    assert "\n" not in msg and str(d) in msg


def test_missing_remote_file(tmp_path: Path) -> None:
    d = _pair(tmp_path, _xml())
    with pytest.raises(SceneError, match="a scene pair folder needs remote.xml"):
        load_pair(d)


def test_missing_scene_file(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="nowhere.xml: scene file not found"):
        load_scene(tmp_path / "nowhere.xml")


def test_room_from_floor_extent_and_kind_hint(tmp_path: Path) -> None:
    xml = ('<mujoco model="hint"><custom><text name="kind.thing" data="table"/></custom>'
           '<worldbody><geom name="floor" type="plane" size="2 1.5 0.1" pos="2 1.5 0"/>'
           '<body name="thing" pos="2 1.5 0"><geom type="box" pos="0 0 0.36" size=".5 .3 .36"/>'
           "</body></worldbody></mujoco>")
    (tmp_path / "s.xml").write_text(xml)
    s = load_scene(tmp_path / "s.xml")
    assert s.name == "hint" and s.objects["thing"].kind == "table"
    np.testing.assert_allclose(s.room, [[0, 0], [4, 0], [4, 3], [0, 3]], atol=1e-12)
    assert s.floor_z == 0.0 and s.objects["thing"].top_z == pytest.approx(0.72)
    assert s.cp_source == {"thing": "auto", "floor": "auto"}
    P = np.array([[2, 1.5, 1.0], [3, 1.5, 0.36]])
    np.testing.assert_allclose(s.signed_distance(P), [[0.28], [0.5]], atol=1e-12)


def test_mesh_geom_through_mujoco_matches_box(tmp_path: Path) -> None:
    """An OBJ box compiled by MuJoCo (which recentres meshes) gives the primitive's distances."""
    v = [(x, y, z) for z in (0, 1) for y in (0, 0.4) for x in (0, 0.6)]
    faces = [(1, 3, 2), (2, 3, 4), (5, 6, 8), (5, 8, 7), (1, 2, 6), (1, 6, 5),
             (3, 7, 8), (3, 8, 4), (1, 5, 7), (1, 7, 3), (2, 4, 8), (2, 8, 6)]
    obj = "".join(f"v {x} {y} {z}\n" for x, y, z in v) + "".join(f"f {a} {b} {c}\n"
                                                                 for a, b, c in faces)
    (tmp_path / "crate.obj").write_text(obj)
    xml = ('<mujoco><asset><mesh name="crate" file="crate.obj"/></asset><worldbody>'
           '<geom name="floor" type="plane" size="2 2 0.1" pos="2 2 0"/>'
           '<body name="box_c" pos="1.5 1.5 0" euler="0 0 30"><geom type="mesh" mesh="crate"/>'
           "</body></worldbody></mujoco>")
    (tmp_path / "m.xml").write_text(xml)
    s = load_scene(tmp_path / "m.xml")
    o = s.objects["box_c"]
    R = o.rot
    box = _geom("box", (0.3, 0.2, 0.5), o.pos + R @ [0.3, 0.2, 0.5], R)
    P = o.pos + RNG.uniform(-0.5, 1.2, (200, 3))
    np.testing.assert_allclose(o.signed_distance(P), box.signed_distance(P), atol=1e-6)
    assert o.top_z == pytest.approx(1.0)


def test_mujoco_warnings_become_python_warnings_not_a_log_file(tmp_path, monkeypatch) -> None:
    """MuJoCo writes its warnings to MUJOCO_LOG.TXT in the current folder unless a handler is
    set; the loader sets one, so a bad scene never leaves a file in the user's folder."""
    import mujoco

    import mjcf_scenes.loader  # noqa: F401 - installs the handler

    monkeypatch.chdir(tmp_path)
    xml = '<mujoco><worldbody><geom type="sphere" size="nan"/></worldbody></mujoco>'
    with pytest.warns(RuntimeWarning, match="MuJoCo: XML contains a 'NaN'"):
        with pytest.raises(ValueError):
            mujoco.MjModel.from_xml_string(xml)
    assert list(tmp_path.iterdir()) == []
