"""The probe's pruning bounds (bench.probe.depth.ExactDepth.separation): a pair they rule out can
neither penetrate nor be nearer than MuJoCo's distance says, so the pruned probe gives the numbers
of the unpruned one (every pair measured)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from adapter.motion.roles import roles_for
from bench.probe.depth import ExactDepth
from bench.probe.probe import Probe
from tests.bench.probe.test_depth import XML as DEPTH_XML
from tests.bench.probe.test_depth import _place

# test_depth's scene (a table, a mesh wedge, a cylinder stool; capsule, box and ball probes) and
# a turned desk, a sphere and a tilted capsule: every furniture kind the exact depth handles
XML = DEPTH_XML.replace("  </worldbody>", """    <body name="desk" pos="0 2 0.75" euler="0 0 30">
      <geom name="desk" type="box" size="0.6 0.4 0.02"/>
    </body>
    <body name="globe" pos="2 1 0.5"><geom name="globe" type="sphere" size="0.15"/></body>
    <body name="rail" pos="-2 -1 0.5" euler="40 0 0">
      <geom name="rail" type="capsule" size="0.05 0.3"/>
    </body>
  </worldbody>""")
FURNITURE = ("top", "wedge", "seat", "desk", "globe", "rail")
PROBES = ("cap", "box", "ball")  # bodies probe, probe2, probe3
BODIES = ("probe", "probe2", "probe3")


@pytest.fixture(scope="module")
def scene():
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    col = np.full(m.ngeom, -1)  # object k + 1 per furniture geom (one geom an object)
    col[[m.geom(name).id for name in FURNITURE]] = np.arange(1, len(FURNITURE) + 1)
    probes = np.array([m.geom(name).id for name in PROBES])
    return m, d, ExactDepth(m, d, probes, col), probes


def _separation(m, d, ex, probes, j: int) -> float:
    """ExactDepth.separation of the capsule probe and furniture geom j in the current pose."""
    gx, gm = d.geom_xpos[probes][None], d.geom_xmat[probes][None]
    return float(ex.separation(gx, gm, np.array([0]), np.array([0]), np.array([j]))[0])


def _numpy_separation(ex, gx, gm, g, j) -> np.ndarray:
    """The separation written with numpy (the compiled loop's reference): the avatar geom's box
    (centre c, half-widths e) in j's frame against j's box [lo, hi]."""
    rot = ex.furn_rot[j]
    c = np.einsum("ni,nij->nj", gx[0, g] - ex.furn_pos[j], rot)
    Rl = np.einsum("nki,nkj->nij", rot, gm[0, g].reshape(-1, 3, 3))
    e = np.einsum("nij,nj->ni", np.abs(Rl), ex.avatar_ext[g]) + ex.avatar_rad[g][:, None]
    gap = np.maximum(ex.furn_lo[j] - (c + e), (c - e) - ex.furn_hi[j])
    out = gap.max(axis=1)
    apart = out > 0
    out[apart] = np.linalg.norm(np.maximum(gap[apart], 0.0), axis=1)
    return out


def test_separation_of_a_capsule_above_a_table_is_its_gap(scene):
    """Known answers on the desk (turned 30 deg; top face at z 0.77): an upright capsule
    (radius 0.05, half-length 0.15) centred 0.30 m above it has its lowest point 0.10 m above
    it; moved out beyond an edge, the boxes' distance is the length of the gap vector."""
    m, d, ex, probes = scene
    j = int(np.flatnonzero(ex.furn == m.geom("desk").id)[0])
    R = ex.furn_rot[j]
    _place(m, d, "probe", ex.furn_pos[j] + R @ (0.0, 0.0, 0.02 + 0.30), R)
    assert _separation(m, d, ex, probes, j) == pytest.approx(0.30 - 0.20, abs=1e-12)
    dist = mujoco.mj_geomDistance(m, d, int(probes[0]), int(ex.furn[j]), 1.0, None)
    assert dist == pytest.approx(0.10, abs=1e-9)
    # beyond the top's edge at x 0.6 (desk frame), 0.30 m out along x and 0.14 m up: the boxes
    # are sqrt(0.30^2 + 0.14^2) apart; the capsule (rounded end) is farther: its lower segment
    # end (0.95, 0, 0.21) to the edge (x 0.6, z 0.02), minus the radius
    _place(m, d, "probe", ex.furn_pos[j] + R @ (0.6 + 0.05 + 0.30, 0.0, 0.02 + 0.20 + 0.14), R)
    assert _separation(m, d, ex, probes, j) == pytest.approx(np.hypot(0.30, 0.14), abs=1e-12)
    dist = mujoco.mj_geomDistance(m, d, int(probes[0]), int(ex.furn[j]), 1.0, None)
    assert dist == pytest.approx(np.hypot(0.35, 0.19) - 0.05, abs=1e-9)


def test_separation_bounds_mujoco_distance_and_rules_out_penetration(scene):
    """Random poses of a capsule, a box and a ball around six furniture shapes (two boxes, a
    mesh, a cylinder, a sphere, a capsule): MuJoCo's distance is never below the separation, a pair with a
    positive separation has zero exact depth, and the compiled separation is numpy's within
    1e-12 m."""
    m, d, ex, probes = scene
    rng = np.random.default_rng(7)
    G, J = len(probes), len(ex.furn)
    checked = touching = 0
    for _ in range(400):
        centre = ex.furn_pos[rng.integers(J)] + rng.uniform(-0.5, 0.5, 3)
        for b in BODIES:
            q, R = rng.normal(size=4), np.empty(9)
            mujoco.mju_quat2Mat(R, q / np.linalg.norm(q))
            _place(m, d, b, centre + rng.uniform(-0.1, 0.1, 3), R.reshape(3, 3))
        gx, gm = d.geom_xpos[probes][None], d.geom_xmat[probes][None]
        depth = ex.depths(gx, gm, J)[0]
        g, j = (a.ravel() for a in np.meshgrid(np.arange(G), np.arange(J), indexing="ij"))
        sep = ex.separation(gx, gm, np.zeros(len(g), int), g, j)
        np.testing.assert_allclose(sep, _numpy_separation(ex, gx, gm, g, j), rtol=0, atol=1e-12)
        for gi, ji, s in zip(g, j, sep, strict=True):
            dist = mujoco.mj_geomDistance(m, d, int(probes[gi]), int(ex.furn[ji]), 2.0, None)
            assert dist >= min(s, 2.0) - 1e-12, (PROBES[gi], FURNITURE[ji], dist, s)  # capped
            if s > 0:  # one geom per object here: the object's depth is this pair's
                assert depth[gi, ex.furn_col[ji]] == 0.0
            checked += 1
            touching += dist < 0.0
    assert checked == 400 * G * J and touching > 20  # the poses do reach inside the shapes


def _all_depth_pairs(gx, gm, fpos, *bounds):
    """depth_candidates without pruning: every (frame, geom, furniture) pair."""
    return np.nonzero(np.ones((gx.shape[0], gx.shape[1], len(fpos)), bool))


def _all_distance_pairs(gx, gm, kl, keys, cols, fpos, frot, frb, flo, fhi, arb, ext, rad,
                        key_dist, margin, dm, tol):
    """distance_candidates without bounds: every pair of every group not covered by contacts,
    bound -inf (so each is sent to mj_geomDistance)."""
    rows, starts = [], [0]
    for t in range(gx.shape[0]):
        for k in range(5):
            for c in range(key_dist.shape[2]):
                if key_dist[t, k, c] < margin:
                    continue
                group = [(t, g, j) for g, kg in zip(kl, keys, strict=True) if kg == k
                         for j in range(len(fpos)) if cols[j] == c]
                if group:
                    rows += group
                    starts.append(len(rows))
    t, g, j = (np.array(a, dtype=np.int64) for a in zip(*rows, strict=True))
    return t, g, j, np.full(len(t), -np.inf), np.array(starts)


@pytest.mark.parametrize("pair, side", [("office", "remote"), ("lounge", "local")])
def test_pruned_probe_equals_every_pair_measured(cmu_dir, monkeypatch, pair, side):
    """A real clip where the user's room is not the probed one (so it walks into furniture): the
    probe's arrays with the compiled bounds equal those with none (every pair's depth computed,
    every pair's distance asked of mj_geomDistance) within 1e-9 m."""
    import bench.probe.depth as depth_mod
    import bench.probe.probe as probe_mod
    from bench.pipeline import load_clip, place_clip
    from mjcf_scenes.loader import load_pair, pair_dir

    scenes = load_pair(pair_dir(pair))
    m = place_clip(load_clip(cmu_dir / "02_01.bvh"), scenes).motion
    probe = Probe(getattr(scenes, side), m.skeleton, roles_for(m.skeleton))
    fast = probe.measure_motion(m)
    monkeypatch.setattr(depth_mod, "depth_candidates", _all_depth_pairs)
    monkeypatch.setattr(probe_mod, "distance_candidates", _all_distance_pairs)
    every = probe.measure_motion(m)
    for f in ("depth", "key_dist", "lowest", "key_height", "contact_depth"):
        np.testing.assert_allclose(getattr(fast, f), getattr(every, f), rtol=0, atol=1e-9,
                                   err_msg=f)
    assert fast.furniture_depth.max() > 0.01  # it penetrates somewhere
    near = (fast.key_dist > 0.0) & (fast.key_dist < fast.distmax)
    assert near.sum() > 100  # and the distance pass has work to do


def test_reduced_probe_equals_the_per_geom_one_and_restores_the_model(cmu_dir):
    """per_geom=False collides only key geoms with furniture (its only contacts read): its
    arrays equal the full run's (depth reduced over the geoms), and the model's collision
    flags are as before afterwards."""
    from bench.pipeline import load_clip, place_clip
    from mjcf_scenes.loader import load_pair, pair_dir

    scenes = load_pair(pair_dir("office"))
    m = place_clip(load_clip(cmu_dir / "02_01.bvh"), scenes).motion
    probe = Probe(scenes.remote, m.skeleton, roles_for(m.skeleton))
    flags = probe.model.geom_contype.copy(), probe.model.geom_conaffinity.copy()
    full = probe.measure_motion(m, per_geom=True)
    reduced = probe.measure_motion(m, per_geom=False)
    np.testing.assert_array_equal(probe.model.geom_contype, flags[0])
    np.testing.assert_array_equal(probe.model.geom_conaffinity, flags[1])
    for f in ("key_dist", "lowest", "key_height", "joint_pos", "foot_points"):
        np.testing.assert_array_equal(getattr(reduced, f), getattr(full, f), err_msg=f)
    np.testing.assert_array_equal(reduced.depth[:, 0], full.depth.max(axis=1))
    assert reduced.contact_depth is None and full.contact_depth[..., 0].max() > 0  # floor
    contact = (full.key_dist > 0) & (full.key_dist < 0.03)  # within the key geoms' margin
    assert contact.sum() > 10  # key_dist from contacts is exercised
