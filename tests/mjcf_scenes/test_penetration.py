"""Exact penetration depth (mjcf_scenes.penetration) on cases with known answers, within 1 mm.

Definition: depth of the body part's deepest point below the geom's surface (docs/METRICS.md).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjcf_scenes.penetration import box_depth, capsule_depth, hull_planes, sphere_depth

TOL = 1e-3  # the bar; the closed forms are exact to ~1e-9 m
SLAB = np.array([[0.6, 0.4, 0.02]])  # a 4 cm table top, 1.2 x 0.8 m
R_CAP = 0.05


def _cap(p0, p1, r=R_CAP, size=SLAB, kind="box", planes=None):
    return float(capsule_depth(kind, np.array([p0], float), np.array([p1], float),
                               np.array([r]), size, planes)[0])


def _rot(*euler_deg):
    return Rotation.from_euler("xyz", euler_deg, degrees=True).as_matrix()


@pytest.mark.parametrize("length", [0.1, 0.3, 0.8])
@pytest.mark.parametrize("x", [0.0, 0.3, -0.45])
def test_capsule_vertically_through_thin_slab_reads_half_its_thickness(length, x):
    # however long the capsule, no point of it lies deeper than the slab's mid-plane: 0.02 m
    assert _cap([x, 0.1, -length], [x, 0.1, length]) == pytest.approx(0.02, abs=TOL)


@pytest.mark.parametrize("sink", [0.002, 0.01, 0.03, 0.06])
def test_capsule_horizontally_on_slab_reads_how_far_it_sank(sink):
    z = 0.02 + R_CAP - sink  # capsule axis above the top face
    expect = min(sink, 0.02)  # once its lowest line passes the mid-plane, the mid-plane is deepest
    assert _cap([-0.3, 0.0, z], [0.3, 0.0, z]) == pytest.approx(expect, abs=TOL)


def test_capsule_horizontally_inside_slab_and_just_clear():
    assert _cap([-0.3, 0, 0.0], [0.3, 0, 0.0]) == pytest.approx(0.02, abs=TOL)
    assert _cap([-0.3, 0, 0.02 + R_CAP + 0.001], [0.3, 0, 0.02 + R_CAP + 0.001]) == 0.0


@pytest.mark.parametrize("angle", [30.0, 45.0, 70.0])
def test_capsule_diagonally_through_and_into_slab(angle):
    d = np.array([np.cos(np.radians(angle)), 0.0, np.sin(np.radians(angle))])
    assert _cap(-0.3 * d, 0.3 * d) == pytest.approx(0.02, abs=TOL)
    # lower end cap 8 mm into the top face, the rest of the capsule above it
    sink = 0.008
    p0 = np.array([0.1, 0.0, 0.02 + R_CAP - sink])
    assert _cap(p0, p0 + 0.3 * d) == pytest.approx(sink, abs=TOL)


def test_capsule_past_the_slab_edge_reads_the_side_depth():
    # horizontal capsule along y, 1 cm inside the +x side face, at the mid-plane height
    x = 0.6 + R_CAP - 0.01
    assert _cap([x, -0.2, 0.0], [x, 0.2, 0.0]) == pytest.approx(0.01, abs=TOL)


@pytest.mark.parametrize("euler", [(0, 0, 45), (30, 40, 50), (10, -70, 20)])
@pytest.mark.parametrize("sink", [0.005, 0.03])
def test_box_corner_in_box(euler, sink):
    R = _rot(*euler)
    h = np.array([0.12, 0.05, 0.035])  # a foot box
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    low = (corners @ R.T)[:, 2].min()
    big = np.array([[0.5, 0.5, 0.5]])
    c = np.array([[0.05, -0.1, 0.5 - low - sink]])  # lowest corner `sink` below the top face
    assert box_depth("box", c, R[None], h[None], big)[0] == pytest.approx(sink, abs=TOL)
    # the same foot box through a thin slab (across its mid-plane): the half thickness
    c2 = np.array([[0.0, 0.0, 0.005]])
    assert box_depth("box", c2, R[None], h[None], SLAB)[0] == pytest.approx(0.02, abs=TOL)


def test_box_face_down_and_clear():
    h = np.array([[0.1, 0.05, 0.03]])
    R = np.eye(3)[None]
    assert box_depth("box", np.array([[0, 0, 0.02 + 0.03 - 0.007]]), R, h, SLAB)[0] == \
        pytest.approx(0.007, abs=TOL)
    assert box_depth("box", np.array([[0, 0, 0.02 + 0.03 + 0.001]]), R, h, SLAB)[0] == 0.0


@pytest.mark.parametrize("r", [0.02, 0.1])
def test_sphere_in_box_face_edge_corner(r):
    a = np.array([[0.3, 0.2, 0.25]])
    s = 0.006
    face = np.array([[0.0, 0.0, 0.25 + r - s]])
    assert sphere_depth("box", face, np.array([r]), a)[0] == pytest.approx(s, abs=TOL)
    # over an edge, centre delta outside both faces: the ball meets the box eroded by d when
    # |(delta + d, delta + d)| = r, d = r / sqrt(2) - delta
    delta = 0.2 * r
    edge = np.array([[0.3 + delta, 0.2 + delta, 0.0]])
    assert sphere_depth("box", edge, np.array([r]), a)[0] == \
        pytest.approx(r / np.sqrt(2) - delta, abs=TOL)
    corner = np.array([[0.3 + delta, 0.2 + delta, 0.25 + delta]])
    assert sphere_depth("box", corner, np.array([r]), a)[0] == \
        pytest.approx(r / np.sqrt(3) - delta, abs=TOL)
    # a big sphere swallowing the slab's middle reads the half thickness
    assert sphere_depth("box", np.zeros((1, 3)), np.array([0.3]), SLAB)[0] == \
        pytest.approx(0.02, abs=TOL)


def test_sphere_and_capsule_in_round_furniture():
    seat = np.array([[0.2, 0.03, 0.0]])  # cylinder stool seat, radius 0.2, 6 cm thick
    r = np.array([0.08])
    on = np.array([[0.05, 0.0, 0.03 + 0.08 - 0.01]])
    assert sphere_depth("cylinder", on, r, seat)[0] == pytest.approx(0.01, abs=TOL)
    assert _cap([0.0, 0.0, -0.5], [0.0, 0.0, 0.5], kind="cylinder", size=seat) == \
        pytest.approx(0.03, abs=TOL)
    ball = np.array([[0.3, 0.0, 0.0]])  # furniture sphere radius 0.3
    assert _cap([0.0, -0.2, 0.3 + 0.04], [0.0, 0.2, 0.3 + 0.04], r=0.05, kind="sphere",
                size=ball) == pytest.approx(0.01, abs=TOL)
    assert _cap([0.0, -0.2, 0.0], [0.0, 0.2, 0.0], r=0.05, kind="sphere", size=ball) == \
        pytest.approx(0.3, abs=TOL)
    bolster = np.array([[0.1, 0.4, 0.0]])  # furniture capsule along z
    assert _cap([0.1 + 0.05 - 0.02, 0.0, -0.2], [0.1 + 0.05 - 0.02, 0.0, 0.2], kind="capsule",
                size=bolster) == pytest.approx(0.02, abs=TOL)


def test_box_in_cylinder():
    seat = np.array([[0.2, 0.03, 0.0]])
    h = np.array([[0.1, 0.05, 0.03]])
    sink = 0.012
    c = np.array([[0.0, 0.0, 0.03 + 0.03 - sink]])
    assert box_depth("cylinder", c, np.eye(3)[None], h, seat)[0] == pytest.approx(sink, abs=TOL)
    R = _rot(0, 0, 45)
    c = np.array([[0.2 + 0.1 * np.sqrt(2) - sink, 0.0, 0.0]])  # an edge into the side
    # the vertical edge of a 45-deg box: depth along the radius
    got = box_depth("cylinder", c, R[None], np.array([[0.1, 0.1, 0.01]]), seat)[0]
    assert got == pytest.approx(sink, abs=TOL)


def _prism():
    """A wedge mesh: triangle (0,0) (1,0) (0,1) in xz, 1 m deep in y (slanted face x + z = 1)."""
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    return np.array([[x, y, z] for x, z in tri for y in (-0.5, 0.5)])


def test_capsule_in_a_mesh():
    planes = hull_planes(_prism())
    n = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)  # outward normal of the slanted face
    sink = 0.015
    base = np.array([0.5, 0.0, 0.5]) + (R_CAP - sink) * n  # axis parallel to the face
    p0, p1 = base + [0, -0.2, 0], base + [0, 0.2, 0]
    assert _cap(p0, p1, kind="mesh", size=np.zeros((1, 3)), planes=planes) == \
        pytest.approx(sink, abs=TOL)
    # the mesh slab equals the box slab
    slab = hull_planes(np.array([[x, y, z] for x in (-0.6, 0.6) for y in (-0.4, 0.4)
                                 for z in (-0.02, 0.02)]))
    for p0, p1 in (([0, 0, -0.4], [0, 0, 0.4]), ([-0.3, 0, 0.06], [0.3, 0, 0.06]),
                   ([-0.3, 0, -0.3], [0.3, 0, 0.3])):
        assert _cap(p0, p1, kind="mesh", size=np.zeros((1, 3)), planes=slab) == \
            pytest.approx(_cap(p0, p1), abs=TOL)
    assert sphere_depth("mesh", np.array([[0.5, 0.0, 0.5]]) + 0.05 * n, np.array([0.06]),
                        None, planes)[0] == pytest.approx(0.01, abs=TOL)
    R = _rot(0, 0, 45)
    c = np.array([[0.2, 0.0, 1.0 - 0.2]])  # a box centred on the slanted face: half inside
    h = np.array([0.05, 0.05, 0.05])
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    expect = float(np.max((1.0 - (c[0] + corners @ R.T) @ [1, 0, 1]) / np.sqrt(2)))
    # deepest box point below the slanted face, capped by the other faces (far away here)
    assert box_depth("mesh", c, R[None], h[None], None, planes)[0] == \
        pytest.approx(expect, abs=TOL)


def test_random_poses_never_exceed_the_inradius_and_grow_when_pushed_in():
    rng = np.random.default_rng(3)
    N = 200
    p0 = rng.normal(0, 0.3, (N, 3))
    p1 = p0 + rng.normal(0, 0.2, (N, 3))
    d = capsule_depth("box", p0, p1, np.full(N, 0.05), np.repeat(SLAB, N, 0))
    assert (d >= 0).all() and (d <= 0.02 + 1e-12).all()
    # a sphere moved straight down onto the slab: depth grows 1:1 until the mid-plane
    zs = 0.02 + 0.05 - np.linspace(0, 0.02, 11)
    c = np.stack([np.zeros(11), np.zeros(11), zs], 1)
    got = sphere_depth("box", c, np.full(11, 0.05), np.repeat(SLAB, 11, 0))
    assert np.allclose(got, np.linspace(0, 0.02, 11), atol=1e-9)
