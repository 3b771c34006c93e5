"""avatar.bvh lines up with the input: names, hierarchy, units and frame count kept."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from adapter.motion.bvh import read_bvh, write_bvh
from bench.pipeline import lined_up, load_clip

CONV = Path(__file__).parents[2] / "adapter" / "motion" / "data" / "conventions"


def _header(p: Path) -> list[str]:
    text = p.read_text().split("MOTION")[0]
    return [" ".join(ln.split()) for ln in text.splitlines() if ln.strip()]


def _frames(p: Path) -> int:
    return int(p.read_text().split("Frames:")[1].split()[0])


def test_cmu_output_replaces_the_input_frame_for_frame(cmu_dir, tmp_path):
    src = cmu_dir / "07_01.bvh"
    clip = load_clip(src)
    lead = clip.notes["first_file_frame"]
    assert lead >= 1  # T-pose (and blend-in) dropped by the bench
    avatar, mapping = lined_up(clip.motion, clip)  # stand-in for an adapted clip
    out = tmp_path / "avatar.bvh"
    write_bvh(avatar, out, layout=mapping["layout"])
    assert _header(out) == _header(src) and _frames(out) == _frames(src)
    assert mapping["filled_leading_frames"] == lead and mapping["lines_up"]
    back = read_bvh(out)
    assert back.info.unit == "cm" and back.info.up_axis == "y"
    pos, ref = back.positions(), clip.motion.positions()
    assert np.abs(pos[lead:] - ref).max() < 1e-6
    assert np.abs(pos[:lead] - ref[0]).max() < 1e-6  # leading frames = the first adapted pose


def test_folded_floor_root_and_millimetres_are_written_back_as_read(tmp_path):
    for name in ("six_channels_walk_in_hips.bvh", "zup_millimetres.bvh", "mixamorig7_prefix.bvh"):
        src = CONV / name
        m = read_bvh(src)
        moved = type(m)(m.skeleton, m.fps, m.root_pos + [1.0, -2.0, 0.0], m.rotations,
                        m.source, info=m.info)
        out = tmp_path / name
        write_bvh(moved, out)
        assert _header(out) == _header(src), name
        back = read_bvh(out)
        assert back.info.scale == m.info.scale and back.info.up_axis == m.info.up_axis
        assert np.abs(back.positions() - moved.positions()).max() < 1e-6, name
