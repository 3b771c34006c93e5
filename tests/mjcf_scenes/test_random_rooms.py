"""Random furnished rooms: valid by construction (sizes, gaps, kinds), and the furniture
semantics the generator relies on (seats on solid blocks, counters as tops)."""

from __future__ import annotations

import numpy as np
import pytest

from mjcf_scenes.loader import load_scene
from mjcf_scenes.make_pairs import Placed, scene_xml
from mjcf_scenes.random_rooms import GAP_M, KINDS, SEAT_RANGE_M, _poly_gap, random_room, sofa


def _load(tmp_path, xml, name="room"):
    p = tmp_path / f"{name}.xml"
    p.write_text(xml)
    return load_scene(p)


@pytest.mark.parametrize("seed", range(12))
def test_random_rooms_are_valid(tmp_path, seed):
    r = random_room(np.random.default_rng(seed))
    sc = _load(tmp_path, r.xml)
    lx, ly = r.size
    assert 4.0 <= lx <= 7.0 and 4.0 <= ly <= 7.0 and 1 <= len(sc.objects) <= 4
    fps = {n: o.footprint() for n, o in sc.objects.items()}
    for n, fp in fps.items():
        assert fp.min() >= GAP_M - 1e-6 and (fp.max(axis=0) <= [lx - GAP_M + 1e-6,
                                                                ly - GAP_M + 1e-6]).all()
        for m, fq in fps.items():
            if m < n:
                assert _poly_gap(fp, fq) >= GAP_M - 1e-6, (n, m)
    for name, kind in r.pieces:
        o = sc.objects[name]
        assert o.kind == kind and kind in KINDS
        assert o.is_seat == (kind in ("chair", "stool", "sofa", "bench"))
        assert o.is_table == (kind in ("table", "desk", "counter"))
        if o.is_seat:
            assert SEAT_RANGE_M[0] - 1e-6 <= o.seat_z <= SEAT_RANGE_M[1] + 1e-6


def test_sofa_of_solid_blocks_has_a_free_seat(tmp_path):
    """The seat of a solid sofa is its base block's top minus the back and arm blocks: the
    centre lies mid-way between the arms, half-way between the back's front face and the front."""
    item = sofa(np.random.default_rng(3))
    sc = _load(tmp_path, scene_xml("s", [(0, 0), (5, 0), (5, 5), (0, 5)],
                                   [Placed("sofa", item, 2.5, 2.5, 90.0)], floor_cps=[]))
    o = sc.objects["sofa"]
    base, back, arm = item.geoms[0], item.geoms[1], item.geoms[2]
    hx = base[3][0]
    front_of_back = back[2][0] + back[3][0]
    assert o.seat_z == pytest.approx(2 * base[3][2])
    # object frame x -> world y (yaw 90 deg): the sitter faces +y
    np.testing.assert_allclose(o.seat_forward, [0, 1], atol=1e-9)
    np.testing.assert_allclose(o.seat_center[:2], [2.5, 2.5 + (front_of_back + hx) / 2], atol=1e-9)
    lo, hi = o.seat_area
    assert hi[1] == pytest.approx(base[3][1] - 2 * arm[3][1])  # between the arms
    assert lo[0] == pytest.approx(front_of_back)


def test_cushion_on_a_base_of_the_same_size_is_the_seat(tmp_path):
    xml = scene_xml("c", [(0, 0), (4, 0), (4, 4), (0, 4)], [], floor_cps=[(0, 0), (4, 0), (4, 4)])
    body = ('<body name="sofa_x" pos="2 2 0"><geom type="box" pos="0 0 0.15" size="0.4 0.8 0.15"/>'
            '<geom type="box" pos="0 0 0.38" size="0.4 0.8 0.08"/></body>')
    sc = _load(tmp_path, xml.replace("</worldbody>", body + "</worldbody>"))
    o = sc.objects["sofa_x"]
    assert o.seat_geom == 1 and o.seat_z == pytest.approx(0.46)


def test_counter_is_a_top(tmp_path):
    r = random_room(np.random.default_rng(0), n_pieces=1, kinds=("counter",))
    o = next(iter(_load(tmp_path, r.xml).objects.values()))
    assert o.kind == "counter" and o.is_table and not o.is_seat
    assert 0.88 <= o.top_z <= 0.95
