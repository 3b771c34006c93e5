"""Limb clearance (beyond the paper, issue #16): continuous in time and still effective.

The constructed case that made the first version jump: a thigh raised forward over a box whose
remote top cuts 5 cm into it, the body swept slowly sideways (12 cm/s) so the thigh slides off
the box's long edge. Over the top or round the side are two local minima of the clearance
problem; the first version switched between them, moving the shin 12-39 cm in one frame.
"""

from __future__ import annotations

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion
from tests.adapter.limbs import RADII, limb_depth, raised_thigh
from tests.adapter.rooms import make_pair


@pytest.fixture(scope="module")
def skel(cmu_dir):
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 2).skeleton


def edge_sweep(skel, cut: float = 0.05, frames: int = 240):
    """The thigh-over-a-box-edge sweep: (clip, pair). The box lies under the raised left thigh
    (from 10 cm past the hip to 12 cm before the knee, its inner long edge on the thigh axis),
    10 cm below the thigh capsule locally and ``cut`` m into it remotely; the body slides
    sideways from the thigh axis 12 cm over the top to 12 cm past the edge."""
    root, q, lat, thigh_z, top, box = raised_thigh(skel, RADII[2])
    new_top = thigh_z - RADII[2] + cut
    pair = make_pair({"box": box}, obj_tf={"box": (0.0, (0.0, 0.0), new_top / top)},
                     floor_follows=False)
    s = np.linspace(0.12, -0.12, frames)
    clip = Motion(skel, 120.0, root[None] + s[:, None] * lat[None], np.tile(q, (frames, 1, 1)),
                  source="edge-sweep")
    return clip, pair


def excess_step(avatar: Motion, user: Motion) -> np.ndarray:
    """(F-1, J) how much farther (m) each avatar joint moves between frames than the user's."""
    pa, pu = avatar.positions(), user.positions()
    return (np.linalg.norm(np.diff(pa, axis=0), axis=2)
            - np.linalg.norm(np.diff(pu, axis=0), axis=2))


@pytest.mark.parametrize("cut", [0.03, 0.05, 0.08])
def test_clearance_is_continuous_over_a_box_edge(skel, cut) -> None:
    clip, pair = edge_sweep(skel, cut)
    roles = roles_for(skel)
    cfg = AdapterConfig(delta_overrides={"box": (1e-3, 1e-3)})  # the avatar pose = the user's
    assert cfg.limb_clearance  # on by default
    avatar = Adapter(pair, skel, roles, cfg).run(clip)
    # no joint moves more than the user's same joint + 1 cm between two frames (120 fps)
    assert excess_step(avatar, clip).max() <= 0.01
    # and the thigh is kept out of the box (user: clear by 10 cm) once the correction has
    # ramped in (a cut deeper than the thigh's radius is not cleared in the first frame)
    assert limb_depth(clip, roles, pair.local).max() == 0.0
    assert limb_depth(avatar, roles, pair.remote)[30:].max() < 0.005


def test_clearance_removes_the_penetration_the_paper_leaves(skel) -> None:
    clip, pair = edge_sweep(skel, 0.05)
    roles = roles_for(skel)
    cfg = AdapterConfig(delta_overrides={"box": (1e-3, 1e-3)})
    off = Adapter(pair, skel, roles, cfg.replace(limb_clearance=False)).run(clip)
    on, diags = Adapter(pair, skel, roles, cfg).run(clip, return_diagnostics=True)
    d_off, d_on = limb_depth(off, roles, pair.remote), limb_depth(on, roles, pair.remote)
    over = d_off > 0.01  # frames where the paper's stages leave the thigh in the box
    assert over.sum() > 100 and d_off.max() > 0.045
    assert d_on[over].max() < 0.005
    assert all("clear_lfoot" in d.flags for d, o in zip(diags, over, strict=True) if o)


def test_clearance_rate_limits_a_sudden_cut(skel) -> None:
    """A box that appears under the thigh mid-stream (remote cut 8 cm from frame 60 on): the
    correction grows at limb_clearance_rate (0.6 m/s = 5 mm a frame), then clears."""
    clip, pair = edge_sweep(skel, 0.08, frames=200)
    still = Motion(skel, 120.0, np.tile(clip.root_pos[0], (200, 1)), clip.rotations,
                   source="still")
    roles = roles_for(skel)
    cfg = AdapterConfig(delta_overrides={"box": (1e-3, 1e-3)})
    ad = Adapter(pair, skel, roles, cfg)
    far = Motion(skel, 120.0, still.root_pos + [0.0, 0.0, 0.3], still.rotations, source="far")
    frames = [far.frame(i) for i in range(60)] + [still.frame(i) for i in range(60, 200)]
    out = [ad.step(f, dt=1 / 120) for f in frames]
    av = Motion(skel, 120.0, np.array([o.root_pos for o in out]),
                np.array([o.rotations for o in out]), source="avatar")
    user = Motion(skel, 120.0, np.array([f.root_pos for f in frames]),
                  np.array([f.rotations for f in frames]), source="user")
    step = excess_step(av, user)
    assert step[60:].max() <= 0.01  # after the cut appears (the user drops 30 cm at 60)
    d = limb_depth(av, roles, pair.remote)
    assert d[61] > 0.03 and d[-1] < 0.005  # ramped in, not snapped
    with pytest.raises(Exception, match="limb_clearance_rate"):
        AdapterConfig(limb_clearance_rate=0.0)


def _compiled_and_numpy(pair, motion: Motion, cfg: AdapterConfig | None = None
                        ) -> tuple[Motion, Motion, int]:
    """The clip adapted with the clearance's compiled, culled kernels and with its numpy loops
    over objects (``LimbClearance(compiled=False)``, the implementation before the kernels);
    the number of frames where the clearance found a limb cutting the furniture."""
    from adapter.clearance import LimbClearance

    roles = roles_for(motion.skeleton)
    ad = Adapter(pair, motion.skeleton, roles, cfg)
    assert ad.clearance._fast  # both rooms' furniture compiles
    fast, diags = ad.run(motion, return_diagnostics=True)
    ad.clearance = LimbClearance(ad.config, ad.km, roles, ad.joints, ad.remote_scene,
                                 ad.local_scene, compiled=False)
    assert not ad.clearance._fast
    ref = ad.run(motion)
    cutting = sum(any(f.startswith("clear_") for f in d.flags) for d in diags)
    return fast, ref, cutting


def test_compiled_clearance_equals_the_numpy_loops_on_generated_clips(skel) -> None:
    """The office interaction clip around its two clearance episodes (a foot over chair_1, the
    frames 1565-1586 and 2081-2088, with the knee targets off: they shorten the first) and
    the thigh-over-a-box-edge sweep: the same poses within 1e-9 m (float reordering only)."""
    from bench.pipeline import default_clip

    clip, office = default_clip()
    sweep, box = edge_sweep(skel, 0.05)
    # the episodes as the clearance alone meets them (no knee targets, no footprint push)
    alone = AdapterConfig(lambda_mid_limb=0.0, footprint_margin=0.0)
    for pair, motion, cfg, episodes in (
            (office, clip.motion.slice(1540, 1620), alone, 20),
            (office, clip.motion.slice(2060, 2110), alone, 6),
            (box, sweep, AdapterConfig(delta_overrides={"box": (1e-3, 1e-3)}), 100)):
        fast, ref, cutting = _compiled_and_numpy(pair, motion, cfg)
        assert cutting >= episodes  # the clearance was at work
        np.testing.assert_allclose(fast.positions(), ref.positions(), rtol=0, atol=1e-9)


@pytest.mark.parametrize("lead", [0.0, 0.1])
def test_compiled_clearance_equals_the_numpy_loops_on_a_cmu_clip(cmu_dir, lead) -> None:
    """05_01 through the corridor pair, the frames where its arms swing past the cabinets
    (the clearance cuts in from frame 246 to 317), with and without anticipation
    (limb_clearance_lead), the hands cleared too, the arm-swing narrowing off (it leaves the
    clearance little to do there): the same poses within 1e-9 m."""
    from bench.pipeline import load_pair_arg, prepare_clip

    pair = load_pair_arg("corridor")
    motion = prepare_clip(cmu_dir / "05_01.bvh", pair).motion.slice(220, 340)
    cfg = AdapterConfig(limb_clearance_lead=lead, hand_capsule=HAND, arm_swing=False)
    fast, ref, cutting = _compiled_and_numpy(pair, motion, cfg)
    assert cutting >= 40
    np.testing.assert_allclose(fast.positions(), ref.positions(), rtol=0, atol=1e-9)


HAND = (0.018, 0.08)  # m: the probe's hand capsule (radius, length beyond the wrist)


def hand_depth(m: Motion, roles, scene, radius: float = 0.018, length: float = 0.08
               ) -> np.ndarray:
    """(F,) max penetration (m) of the two hands' capsules (the probe's: ``radius``, from the
    wrist ``length`` towards the mean of the hand's children) in the scene's objects."""
    from adapter.motion.skeleton import fk

    pos, rot = fk(m.skeleton, m.root_pos, m.rotations)
    out = np.zeros(len(m))
    t = np.linspace(0.0, 1.0, 20)
    for h in roles.hand:
        kids = [j for j in range(m.skeleton.n_joints) if m.skeleton.parents[j] == h]
        d = np.mean([m.skeleton.offsets[j] for j in kids], axis=0)
        d = d / np.linalg.norm(d) * length
        tip = pos[:, h] + np.einsum("fab,b->fa", rot[:, h], d)
        p = pos[:, h, None] + t[None, :, None] * (tip - pos[:, h])[:, None]
        for obj in scene.objects.values():
            sd = obj.signed_distance(p.reshape(-1, 3)).reshape(len(m), -1)
            out = np.maximum(out, np.maximum(radius - sd, 0.0).max(axis=1))
    return out


def test_the_hand_beyond_the_wrist_is_kept_out_of_the_cabinets(cmu_dir) -> None:
    """05_01 walks through the corridor pair's gap, 0.55 m remotely (1.2 m locally): its left
    hand hangs up to 7 cm into cabinet_b (frames 250-292) when only the arm bones are cleared. With
    the hand capsule (AdapterConfig.hand_capsule) the hand is pushed out too, at the clearance's
    rate: fewer deep frames, out before the arm bones alone would be, no joint faster than the user's
    + 1 cm a frame. The arm-swing narrowing (adapter/arm_swing.py) is off: it keeps the hand
    out of the cabinet before the clearance is needed (tests/adapter/test_arm_swing.py)."""
    from bench.pipeline import load_pair_arg, prepare_clip

    pair = load_pair_arg("corridor")
    user = prepare_clip(cmu_dir / "05_01.bvh", pair).motion.slice(200, 320)
    roles = roles_for(user.skeleton)
    cfg = AdapterConfig(hand_capsule=HAND, footprint_margin=0.0,  # the clearance alone
                        arm_swing=False)
    off = Adapter(pair, user.skeleton, roles, cfg.replace(hand_capsule=(0.018, 0.0))).run(user)
    on = Adapter(pair, user.skeleton, roles, cfg).run(user)
    d_off, d_on = hand_depth(off, roles, pair.remote), hand_depth(on, roles, pair.remote)
    assert hand_depth(user, roles, pair.local).max() == 0.0  # the user's hands are clear
    assert d_off.max() > 0.06 and (d_off > 0.01).sum() >= 40
    assert (d_on > 0.01).sum() <= 0.7 * (d_off > 0.01).sum()
    # frames 280-291: cleared, while the arm bones alone leave the hand 2-3 cm in
    assert d_on[80:92].max() < 0.005 and d_off[80:92].min() > 0.015
    assert excess_step(on, user).max() <= max(0.01, excess_step(off, user).max())
    with pytest.raises(Exception, match="hand_capsule"):
        AdapterConfig(hand_capsule=(0.0, 0.08))
