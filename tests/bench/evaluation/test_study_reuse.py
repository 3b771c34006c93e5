"""Study metrics with the user's part computed once per process (bench.evaluation.study_metrics):
the FK of the feet chains equals the whole-skeleton FK, and the cached user part gives the
numbers of computing everything anew."""

from __future__ import annotations

import numpy as np

import adapter.motion.skeleton as sk
import bench.evaluation.study_metrics as S
from adapter.mapping.space import SpaceMapping
from adapter.motion.roles import roles_for
from bench.pipeline import adapt_clip, load_clip, place_clip
from mjcf_scenes.loader import load_pair, pair_dir


def test_chain_positions_equal_the_whole_fk_in_every_block(cmu_dir, monkeypatch) -> None:
    m = load_clip(cmu_dir / "02_01.bvh").motion
    roles = roles_for(m.skeleton)
    monkeypatch.setattr(sk, "POSITIONS_BLOCK_FRAMES", 64)  # 340 frames: 6 blocks, a short last
    whole = m.positions()
    for joints in (list(roles.foot), [roles.hand[1], roles.root, roles.foot[0]],
                   list(range(m.skeleton.n_joints))):
        np.testing.assert_array_equal(m.positions(joints), whole[:, joints])


def test_cached_user_part_gives_the_numbers_of_a_fresh_one(cmu_dir) -> None:
    pair = load_pair(pair_dir("office"))
    clip = place_clip(load_clip(cmu_dir / "02_01.bvh"), pair)
    res = adapt_clip(pair, clip)
    avatar, frames, user = res.avatar, res.diagnostics, clip.motion
    roles = roles_for(user.skeleton)
    floor = SpaceMapping.from_pair(pair, "tps").floor
    S._USER_STUDIES.clear()
    first = S.study_metrics(user, avatar, frames, pair, roles, floor)
    cached = S.user_study(user, pair.local, roles)
    assert S.user_study(user, pair.local, roles) is cached  # the same content: reused
    again = S.study_metrics(user, avatar, frames, pair, roles, floor)
    assert again == first
    # the old way, everything from scratch: whole-skeleton FK and the distances anew
    feet = list(roles.foot)
    ov_user = float(S.foot_overlap(user.positions()[:, feet]).mean())
    ov_av = float(S.foot_overlap(avatar.positions()[:, feet]).mean())
    assert first["user"]["foot_overlap_frac"] == ov_user
    assert first["avatar"]["foot_overlap_excess_frac"] == ov_av - ov_user
    sd = np.asarray(pair.local.signed_distance(user.root_pos), float)
    np.testing.assert_array_equal(cached.root_sd, sd.reshape(len(user), -1))
    he = S.heading_errors_deg(user, avatar, floor, roles.root, roles.hip)
    assert first["avatar"]["heading_error_mean_deg"] == S._nanmean(he)
    # a user moved in place is measured anew
    moved = user.slice(0)
    moved.root_pos[:, 0] += 0.5
    assert S.user_study(moved, pair.local, roles) is not cached
