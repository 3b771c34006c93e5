"""The probe's exact penetration (bench.probe.depth) against MuJoCo's own numbers.

The exact depth must equal the analytic value within 1 mm; MuJoCo's ``mj_collision`` contact depth
and ``mj_geomDistance`` are the cross-check. Where MuJoCo's depth differs, it differs by design:
its contact depth is the narrow phase's separating distance along one contact normal (how far the
geom would have to move out), not the depth of the deepest point, and it changes between
releases. Shallow single-face contacts agree; a capsule pushed through a thin slab does not.
"""

import mujoco
import numpy as np
import pytest

from bench.probe.depth import ExactDepth

TOL = 1e-3

XML = """
<mujoco>
  <asset>
    <mesh name="wedge" vertex="0 -0.5 0  1 -0.5 0  0 -0.5 1  0 0.5 0  1 0.5 0  0 0.5 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="table" pos="0 0 0.75">
      <geom name="top" type="box" size="0.6 0.4 0.02"/>
    </body>
    <body name="wedge" pos="3 0 0">
      <geom name="wedge" type="mesh" mesh="wedge"/>
    </body>
    <body name="stool" pos="-3 0 0.45">
      <geom name="seat" type="cylinder" size="0.2 0.03"/>
    </body>
    <body name="probe" pos="0 0 3">
      <freejoint/>
      <geom name="cap" type="capsule" size="0.05 0.15" contype="2" conaffinity="1"/>
    </body>
    <body name="probe2" pos="0 3 3">
      <freejoint/>
      <geom name="box" type="box" size="0.1 0.05 0.035" contype="2" conaffinity="1"/>
    </body>
    <body name="probe3" pos="0 -3 3">
      <freejoint/>
      <geom name="ball" type="sphere" size="0.08" contype="2" conaffinity="1"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def scene():
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    col = np.full(m.ngeom, -1)
    for k, name in enumerate(("top", "wedge", "seat")):
        col[m.geom(name).id] = 1 + k
    col[m.geom("floor").id] = 0
    probes = np.array([m.geom(n).id for n in ("cap", "box", "ball")])
    return m, d, ExactDepth(m, d, probes, col), probes


def _place(m, d, body: str, pos, R=None):
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(np.eye(3) if R is None else R, float).ravel())
    a = m.jnt_qposadr[m.body_jntadr[m.body(body).id]]
    d.qpos[a:a + 3], d.qpos[a + 3:a + 7] = pos, q
    mujoco.mj_kinematics(m, d)


def _exact(m, d, ex, probes, geom: int, obj: int) -> float:
    gx, gm = d.geom_xpos[probes][None], d.geom_xmat[probes][None]
    return float(ex.depths(gx, gm, 3)[0, geom, obj])


def _mj_depth(m, d, a: str, b: str) -> float:
    """MuJoCo's deepest contact depth between two geoms (0 without contact)."""
    mujoco.mj_collision(m, d)
    ga, gb = m.geom(a).id, m.geom(b).id
    n = d.ncon
    sel = [i for i in range(n) if {int(d.contact.geom[i][0]), int(d.contact.geom[i][1])} == {ga, gb}]
    return max([0.0] + [-float(d.contact.dist[i]) for i in sel])


def _rot_y(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def test_capsule_through_table_top_vertically_horizontally_diagonally(scene):
    m, d, ex, probes = scene
    top = 0.77
    # vertical, through the 4 cm top: the deepest point is on the mid-plane, 2 cm deep
    _place(m, d, "probe", [0.1, 0.0, 0.75])
    assert _exact(m, d, ex, probes, 0, 0) == pytest.approx(0.02, abs=TOL)
    # MuJoCo differs here, and between releases: 4.0.1 finds no contact at all (its capsule-box
    # test misses a segment through the box), 4.1.0 reads 0.22 m (the way out along the axis)
    assert abs(_mj_depth(m, d, "cap", "top") - 0.02) > TOL
    # horizontal, lying on the top sunk 8 mm: one face, MuJoCo agrees
    _place(m, d, "probe", [0.0, 0.0, top + 0.05 - 0.008], _rot_y(90))
    assert _exact(m, d, ex, probes, 0, 0) == pytest.approx(0.008, abs=TOL)
    assert _mj_depth(m, d, "cap", "top") == pytest.approx(0.008, abs=TOL)
    # diagonal (45 deg) through the top: still 2 cm
    _place(m, d, "probe", [0.0, 0.0, 0.75], _rot_y(45))
    assert _exact(m, d, ex, probes, 0, 0) == pytest.approx(0.02, abs=TOL)
    # diagonal, only the lower end cap 6 mm into the top face
    low_end = np.array([0.0, 0.0, top + 0.05 - 0.006])
    axis = _rot_y(45)[:, 2]
    _place(m, d, "probe", low_end + 0.15 * axis, _rot_y(45))
    assert _exact(m, d, ex, probes, 0, 0) == pytest.approx(0.006, abs=TOL)
    assert _mj_depth(m, d, "cap", "top") == pytest.approx(0.006, abs=TOL)


def test_box_corner_and_sphere_in_the_table(scene):
    m, d, ex, probes = scene
    R = np.array([[1, 0, 0], [0, np.cos(0.6), -np.sin(0.6)], [0, np.sin(0.6), np.cos(0.6)]]) \
        @ _rot_y(35)
    h = np.array([0.1, 0.05, 0.035])
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    low = (corners @ R.T)[:, 2].min()
    _place(m, d, "probe2", [0.2, 0.1, 0.77 - low - 0.007], R)
    assert _exact(m, d, ex, probes, 1, 0) == pytest.approx(0.007, abs=TOL)
    assert _mj_depth(m, d, "box", "top") == pytest.approx(0.007, abs=2 * TOL)
    _place(m, d, "probe3", [-0.3, 0.0, 0.77 + 0.08 - 0.012])
    assert _exact(m, d, ex, probes, 2, 0) == pytest.approx(0.012, abs=TOL)
    assert _mj_depth(m, d, "ball", "top") == pytest.approx(0.012, abs=TOL)
    # a sphere through the whole top: 2 cm deep; MuJoCo (4.0.1 and 4.1.0) reads the way out,
    # radius + half thickness = 0.10 m
    _place(m, d, "probe3", [-0.3, 0.0, 0.75])
    assert _exact(m, d, ex, probes, 2, 0) == pytest.approx(0.02, abs=TOL)
    assert _mj_depth(m, d, "ball", "top") == pytest.approx(0.10, abs=TOL)


def test_capsule_in_mesh_and_on_cylinder(scene):
    m, d, ex, probes = scene
    wedge = 3.0  # the wedge body's x
    n = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    sink = 0.01
    centre = np.array([wedge + 0.5, 0.0, 0.5]) + (0.05 - sink) * n
    R = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # capsule axis along y
    _place(m, d, "probe", centre, R)
    assert _exact(m, d, ex, probes, 0, 1) == pytest.approx(sink, abs=TOL)
    assert _mj_depth(m, d, "cap", "wedge") == pytest.approx(sink, abs=TOL)
    _place(m, d, "probe", [-3.0, 0.0, 0.48 + 0.05 - 0.004], _rot_y(90))
    assert _exact(m, d, ex, probes, 0, 2) == pytest.approx(0.004, abs=TOL)
    assert _mj_depth(m, d, "cap", "seat") == pytest.approx(0.004, abs=TOL)


def test_separated_pairs_read_zero_and_mj_geom_distance_agrees(scene):
    m, d, ex, probes = scene
    _place(m, d, "probe", [0.0, 0.0, 0.77 + 0.05 + 0.013], _rot_y(90))
    assert _exact(m, d, ex, probes, 0, 0) == 0.0
    dist = mujoco.mj_geomDistance(m, d, m.geom("cap").id, m.geom("top").id, 1.0, None)
    assert dist == pytest.approx(0.013, abs=TOL)
