"""Placement keeps contacts: a clip moves only if it leaves the room or passes through furniture
it does not rest on; a move is printed and recorded; a clip that fits nowhere names fit-scene."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from bench.clips.placement import check_placement, move_on_floor
from bench.errors import BenchError
from bench.pipeline import load_clip, load_pair_arg, place_clip, placement_line
from bench.spaces.fit_scene import fit_clip
from bench.spaces.variants import make_variant
from mjcf_scenes.loader import load_pair


@pytest.fixture(scope="module")
def sit_pair(cmu_dir, tmp_path_factory):
    """75_17 (a real sit) and the pair fitted under its contacts (a seat under the pelvis)."""
    d = tmp_path_factory.mktemp("sit")
    fit_clip(cmu_dir / "75_17.bvh", d / "local.xml")
    shutil.copy(d / "user.bvh", d / "sit.bvh")  # no labels beside it: a real clip to place
    return load_clip(d / "sit.bvh"), load_pair(d)


def test_a_sit_on_the_fitted_seat_stays_on_it(sit_pair):
    clip, pair = sit_pair
    check = check_placement(clip.motion, pair.local)
    assert not check.needs_move, check.reason()
    kept = place_clip(clip, pair, "auto")
    assert kept.notes["placement"]["moved"] is False
    assert np.array_equal(kept.motion.root_pos, clip.motion.root_pos)
    assert placement_line(kept).startswith("placement: kept as captured")


def test_a_walk_through_furniture_is_moved_clear_and_the_move_recorded(cmu_dir):
    pair = load_pair_arg("office")
    clip = load_clip(cmu_dir / "07_01.bvh")
    # put the walk's midpoint on the first object's footprint centre
    xy = np.asarray(list(pair.local.objects.values())[0].footprint(), float).mean(axis=0)
    m = clip.motion
    mid = m.root_pos[len(m) // 2, :2]
    through = move_on_floor(m, 0.0, mid, xy)
    check = check_placement(through, pair.local)
    assert check.collision_frames > 0, check.reason()
    moved = place_clip(type(clip)(through, None, "through", dict(clip.notes)), pair, "auto")
    pl = moved.notes["placement"]
    assert pl["moved"] is True and "furniture" in pl["reason"]
    assert not check_placement(moved.motion, pair.local).needs_move
    line = placement_line(moved)
    assert "turned" in line and "shifted" in line and f"{pl['yaw_deg']:+.1f} deg" in line


def test_a_clip_that_fits_nowhere_says_so_and_names_fit_scene(cmu_dir, tmp_path):
    office = load_pair_arg("office")
    d = tmp_path / "small"
    d.mkdir()
    (d / "local.xml").write_text(make_variant(office.local.path, size=-0.3))
    (d / "remote.xml").write_text(make_variant(office.local.path, size=-0.3))
    small = load_pair(d)
    clip = load_clip(cmu_dir / "05_01.bvh")  # a 4.3 m walk in a 3.5 x 2.8 m room
    with pytest.raises(BenchError) as e:
        place_clip(clip, small, "auto")
    msg = str(e.value)
    assert "does not fit" in msg and "fit-scene" in msg and "\n" not in msg
