"""The root residual taken in blocks of frames (bounded memory on long clips) equals the
whole-clip computation exactly: the block size is invisible in the numbers."""

from __future__ import annotations

import numpy as np

from adapter.motion.bvh import read_bvh
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion
from bench.probe.probe import Probe
from bench.probe.residual import root_residual
from mjcf_scenes.loader import load_pair, pair_dir


def test_root_residual_does_not_depend_on_the_block_size(cmu_dir):
    m = read_bvh(cmu_dir / "13_10.bvh")
    F = 120
    clip = Motion(m.skeleton, m.fps, m.root_pos[1:F + 1] - [0, 0, 0.02],
                  m.rotations[1:F + 1], m.source)  # 2 cm low: floor contacts matter
    probe = Probe(load_pair(pair_dir("office")).local, clip.skeleton, roles_for(clip.skeleton))
    whole = root_residual(probe, clip, block=F)
    assert whole.force[0] == whole.force[-1] == 0.0  # no central difference at the ends
    assert np.isfinite(whole.force).all() and (whole.force[1:-1] > 0).all()
    for block in (1, 7, 50):
        part = root_residual(probe, clip, block=block)
        assert np.array_equal(part.force, whole.force), block
        assert np.array_equal(part.torque, whole.torque), block
        assert part.mass == whole.mass
