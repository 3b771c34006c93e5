"""The avatar's yaw offset (Eq. 7) rate-limited to yaw_rate_max (beyond the paper, issue #16)."""

from __future__ import annotations

import math

import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.motion.roles import roles_for
from tests.adapter.rooms import make_pair


@pytest.fixture(scope="module")
def adapter(cmu_dir):
    from adapter.motion.bvh import read_bvh

    skel = read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 2).skeleton
    pair = make_pair({"box": ((1.0, 1.0, 0.3), (0.3, 0.3, 0.3), 0.0)})
    return Adapter(pair, skel, roles_for(skel), AdapterConfig())


def test_the_offset_moves_at_most_the_rate(adapter) -> None:
    adapter.reset()
    dt = 1 / 120
    assert adapter._limit_yaw(0.3, dt) == 0.3  # the first frame takes the offset as it is
    lim = adapter.config.yaw_rate_max * dt
    assert adapter._limit_yaw(1.3, dt) == pytest.approx(0.3 + lim, abs=1e-15)
    assert adapter._limit_yaw(0.3 + lim - 1e-3, dt) == pytest.approx(0.3 + lim - 1e-3)  # within
    # the short way round: from +179 deg to -179 deg is 2 deg, not 358
    adapter.reset()
    a = math.radians(179.0)
    adapter._limit_yaw(a, dt)
    got = adapter._limit_yaw(-a, dt)
    assert math.remainder(got - a, math.tau) == pytest.approx(min(math.radians(2.0), lim))


def test_off_and_reset(adapter) -> None:
    off = Adapter(adapter.pair, adapter.skeleton, adapter.roles,
                  AdapterConfig(yaw_rate_max=0.0))
    off._limit_yaw(0.0, 1 / 120)
    assert off._limit_yaw(2.5, 1 / 120) == 2.5  # 0 = the paper: unlimited
    adapter._limit_yaw(1.0, 1 / 120)
    adapter.reset()
    assert adapter._limit_yaw(-1.0, 1 / 120) == -1.0  # a new stream starts from its own offset
