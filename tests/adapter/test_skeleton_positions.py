"""Motion.positions(joints): the selected joints' rows of the full FK, in the given order."""

from __future__ import annotations

import numpy as np

import adapter.motion.skeleton as sk


def test_positions_of_some_joints_are_the_full_rows(cmu_dir, monkeypatch) -> None:
    from adapter.motion.bvh import read_bvh

    m = read_bvh(cmu_dir / "07_01.bvh").drop_first()
    full = m.positions()
    keep = (0, 7, 3)
    np.testing.assert_array_equal(m.positions(keep), full[:, list(keep)])
    monkeypatch.setattr(sk, "POSITIONS_BLOCK_FRAMES", 50)  # the blocked path of long clips
    np.testing.assert_array_equal(m.positions(keep), full[:, list(keep)])
    np.testing.assert_array_equal(m.positions(), full)
