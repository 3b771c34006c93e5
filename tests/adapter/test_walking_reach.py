"""Eq. 18's walking reach ((1 - omega) R^P of the legs) at 0.1 of its weight (issue #16).

In a room scaled by s the floor map stretches every stride by s; a real walk's swing foot then
leaves the straight leg's reach at push-off, and with the paper's walking reach the root stage
pulls the root toward it on and off, step after step. Known answer: a uniform scale maps the
user's root path to s times itself, so the avatar's root jerk should be about s times the
user's (CMU 07_01 at s = 1.4: 1.33x); with the walking reach it is more (1.44x; in a held-out
room with a turned table, tools/heldout_rooms.py room 9, 6.7x against 1.2x).
"""

from __future__ import annotations

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.motion.roles import roles_for
from metrics.smoothness import jerk
from tests.adapter.rooms import make_pair

SCALE = 1.4


@pytest.fixture(scope="module")
def walk(cmu_dir):
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first()


def _root_jerk(walk, cfg: AdapterConfig) -> tuple[float, float]:
    # one far box: no object matters (omega 0), so the feet and root follow F_P only
    pair = make_pair({"box": ((3.5, 2.5, 0.4), (0.2, 0.2, 0.4), 0.0)}, room_scale=SCALE)
    user = walk
    # centre the walk in the room (the clip is in CMU's capture frame)
    off = np.array([-0.5, 0.0, 0.0]) - np.r_[user.root_pos[:, :2].mean(axis=0), 0.0]
    user = user.__class__(user.skeleton, user.fps, user.root_pos + off, user.rotations,
                          source=user.source)
    av = Adapter(pair, user.skeleton, roles_for(user.skeleton), cfg).run(user)
    r = roles_for(user.skeleton).root
    ja = jerk(av.positions()[:, r:r + 1], user.fps, 4).mean()
    ju = jerk(user.positions()[:, r:r + 1], user.fps, 4).mean()
    return float(ja), float(ju)


def test_root_jerk_scales_with_the_room_with_little_walking_reach(walk) -> None:
    paper = _root_jerk(walk, AdapterConfig(reach_walking_feet=1.0))
    default = _root_jerk(walk, AdapterConfig())
    assert AdapterConfig().reach_walking_feet == 0.1
    assert default[0] <= 1.15 * SCALE * default[1], default  # the stretched path, and no more
    assert paper[0] > default[0], (paper, default)  # the paper's walking reach adds root jerk
