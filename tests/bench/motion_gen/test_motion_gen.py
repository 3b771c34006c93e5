"""Generated user motion: planted feet, floor contact, labels vs geometry, gait numbers,
smooth transitions, determinism, both skeletons, the CLI."""

from __future__ import annotations

import numpy as np
import pytest

from adapter.motion.skeleton import fk
from bench.errors import BenchError
from bench.motion_gen.generator import (
    DEFAULT_SCRIPT,
    default_clip,
    foot_sole_points,
    generate,
    load_script,
    parse_script,
)
from bench.motion_gen.labels import KEY_JOINTS, PELVIS_SEAT_CLEARANCE, read_labels
from bench.motion_gen.pose import rig_for
from bench.motion_gen.skeletons import (
    HEEL_PIVOT,
    SOLE_RADIUS,
    TOE_PIVOT,
    cmu_skeleton,
    mixamo_skeleton,
)
from mjcf_scenes.loader import load_pair, pair_dir


@pytest.fixture(scope="module")
def office():
    return load_pair(pair_dir("office"))


@pytest.fixture(scope="module")
def clip():
    return default_clip()


def _feet(motion):
    """Sole height above the floor (F, 2) (0 when planted) and ankle positions (F, 2, 3)."""
    pos, rot = fk(motion.skeleton, motion.root_pos, motion.rotations)
    rig = rig_for(motion.skeleton)
    sole = foot_sole_points(motion.skeleton, rig.foot, pos, rot)
    return sole[..., 2].min(axis=2) - SOLE_RADIUS, pos[:, list(rig.foot)], sole


def _edges(motion):
    """World positions (F, 2 feet, 2, 3) of each foot's heel and toe bottom edges (the edges
    a rolling foot pivots on, bench.motion_gen.skeletons HEEL_PIVOT / TOE_PIVOT)."""
    pos, rot = fk(motion.skeleton, motion.root_pos, motion.rotations)
    rig = rig_for(motion.skeleton)
    pts = np.array([[0.0, HEEL_PIVOT[0], HEEL_PIVOT[1]], [0.0, -TOE_PIVOT[0], TOE_PIVOT[1]]])
    return np.stack([pos[:, j, None, :] + np.einsum("fab,pb->fpa", rot[:, j], pts)
                     for j in rig.foot], axis=1)


def _skate_ratio(height, pts, fps, low=0.05):
    """Skating ratio: contact = height < ``low`` in both frames, skating = speed > 0.5 m/s."""
    contact = (height[1:] < low) & (height[:-1] < low)
    speed = np.linalg.norm(np.diff(pts[..., :2], axis=0), axis=-1) * fps
    return float((contact & (speed > 0.5)).sum() / max(contact.sum(), 1)), contact


def _check_feet(motion):
    from bench.clips.signals import glitches

    lead, jumps = glitches(motion)  # no joint moves > 0.1 m in one frame (12 m/s)
    assert lead == 0 and not jumps.any()
    h, ankle, sole = _feet(motion)
    edges = _edges(motion)
    eh = edges[..., 2]  # (F, 2, 2) heel / toe edge heights (0 on the floor)
    flat = (eh < 1e-3).all(axis=2)  # whole sole on the floor
    # skating on the ankle joint while the foot is flat, and on each edge while it is low
    r_ankle, contact = _skate_ratio(np.where(flat, 0.0, 1.0), ankle, motion.fps)
    r_heel, _ = _skate_ratio(eh[:, :, 0], edges[:, :, 0], motion.fps, 0.01)
    r_toe, _ = _skate_ratio(eh[:, :, 1], edges[:, :, 1], motion.fps, 0.01)
    assert r_ankle == 0.0 and r_heel == 0.0 and r_toe == 0.0, (r_ankle, r_heel, r_toe)
    assert contact.mean() > 0.2  # feet are flat on the ground much of the time
    # ground penetration < 5 mm anywhere (sole points and foot edges), all joints above the floor
    assert h.min() > -0.005 and eh.min() > -0.005
    assert motion.positions()[..., 2].min() > 0.0
    # stricter: each planted run of an edge (within 1 mm of the floor) drifts < 2 mm, so a
    # foot rolling over its toe or heel keeps that edge in place
    for s in (0, 1):
        for e in (0, 1):
            planted = eh[:, s, e] < 1e-3
            runs = np.flatnonzero(np.diff(np.concatenate([[0], planted.astype(int), [0]])))
            for a, b in zip(runs[::2], runs[1::2], strict=True):
                xy = edges[a:b, s, e, :2]
                assert np.linalg.norm(xy - xy[0], axis=1).max() < 0.002, (s, e, a, b)
    return np.minimum(h, eh.min(axis=2))


def test_default_clip_feet_planted_and_on_floor(clip):
    motion, labels, pair = clip
    assert 18.0 < motion.duration < 26.0
    assert len(labels) == motion.n_frames
    h = _check_feet(motion)
    # no float: in every frame at least one foot is on the floor unless a foot is on a seat
    assert (h.min(axis=1) < 1e-3).all()


def test_default_clip_length():
    """The default script gives the > 18 s clip the demo and sweeps use (its generation time is
    measured by `avatar-bench perf`, not here)."""
    from bench.motion_gen import generator as motion_gen

    pair = load_pair(pair_dir("office"))
    m, _ = motion_gen.generate(pair.local, load_script(DEFAULT_SCRIPT))
    assert m.duration > 18.0, m.duration


def _check_labels_geometry(motion, labels, scene, max_pen=0.015):
    """Every labelled contact is within 2 cm of its object as the MuJoCo probe measures the key
    joint's body (bench.motion_gen.labels), and every intended contact the probe sees is labelled."""
    from adapter.motion.roles import roles_for
    from bench.probe.probe import Probe

    res = Probe(scene, motion.skeleton, roles_for(motion.skeleton)).measure_motion(motion)
    pos = motion.positions()
    rig = rig_for(motion.skeleton)
    n = 0
    for k, joint in enumerate(KEY_JOINTS):
        col = labels.contact(joint)
        for name in set(col) - {""}:
            obj = scene.objects[name]
            fr = np.flatnonzero(col == name)
            n += len(fr)
            d = res.key_dist[fr, k, res.object_names.index(name)]
            assert d.max() < 0.02 and d.min() > -max_pen, (joint, name, d.min(), d.max())
            if joint == "root":  # sitting: the pelvis capsules rest on the seat
                p = pos[fr, rig.root]
                assert np.abs(p[:, 2] - obj.seat_z - PELVIS_SEAT_CLEARANCE).max() < 0.02
                assert np.linalg.norm(p[:, :2] - obj.seat_center[:2], axis=1).max() < 0.25
            elif joint.endswith("hand"):  # the wrist a forearm radius (0.04 m) above
                dw = obj.signed_distance(pos[fr, rig.hand[k - 1]])
                assert 0.03 < dw.min() and dw.max() < 0.08, (joint, name, dw.min(), dw.max())
    return n


def test_default_clip_labels_consistent(clip):
    motion, labels, pair = clip
    n = _check_labels_geometry(motion, labels, pair.local)
    assert n > 500
    seated = np.array(labels.actions) == "seated"
    assert seated.sum() > 200 and (labels.contact("root")[seated] == "chair_1").all()
    assert (labels.contact("lhand")[seated] == "chair_1").all()
    touch = labels.in_contact("rhand", "table")
    assert touch.sum() > 1.2 * motion.fps  # the 1.2 s hold at least
    assert not labels.in_contact("lhand", "table").any()
    # the actions of the script, in order
    acts = [a for i, a in enumerate(labels.actions) if i == 0 or labels.actions[i - 1] != a]
    core = [a for a in acts if a not in ("idle", "turn")]
    assert core == ["walk", "sit_down", "seated", "stand_up", "walk", "touch", "walk"]


def test_no_furniture_penetration(clip):
    motion, labels, pair = clip
    P = motion.positions()
    F, J, _ = P.shape
    for name, obj in pair.local.objects.items():
        d = obj.signed_distance(P.reshape(-1, 3)).reshape(F, J)
        assert d.min() > -0.005, name
        # away from contacts, the body keeps clear of the furniture
        walking = np.isin(np.array(labels.actions), ["walk", "run"])
        assert d[walking].min() > 0.02, name  # no contact while walking


def _landings(motion):
    h, ankle, _ = _feet(motion)
    out = []
    for s in (0, 1):
        planted = h[:, s] < 1e-3
        starts = np.flatnonzero(planted[1:] & ~planted[:-1]) + 1
        out += [(int(f), s, ankle[f, s, :2]) for f in starts]
    return sorted(out, key=lambda e: e[0])


def _gait_numbers(motion):
    ev = _landings(motion)
    assert len(ev) >= 6
    ev = ev[2:-2]  # steady state: drop the speed-up and slow-down steps
    t = np.array([e[0] for e in ev]) / motion.fps
    xy = np.array([e[2] for e in ev])
    sides = [e[1] for e in ev]
    assert all(a != b for a, b in zip(sides, sides[1:], strict=False))
    step = np.abs(np.diff(xy[:, 0]))  # the test walks run along +x
    cadence = 1.0 / np.diff(t)
    return step, cadence


STRAIGHT = [{"type": "walk", "to": [4.55, 1.9]}]
STRAIGHT_SCRIPT = parse_script({"start": {"pos": [0.45, 1.9], "heading_deg": 0},
                                "action": STRAIGHT})


@pytest.mark.parametrize("kind", ["walk", "run"])
def test_step_length_and_cadence(office, kind):
    script = parse_script({"start": {"pos": [0.45, 1.9], "heading_deg": 0},
                           "action": [{"type": kind, "to": [4.55, 1.9]}]})
    m, labels = generate(office.local, script)
    _check_feet(m)
    step, cadence = _gait_numbers(m) if kind == "walk" else (None, None)
    if kind == "walk":
        assert 0.6 <= step.min() and step.max() <= 0.8, step
        assert 1.8 <= cadence.min() and cadence.max() <= 2.0, cadence
        speed = np.linalg.norm(np.diff(m.root_pos[:, :2], axis=0), axis=1).max() * m.fps
        assert 1.1 < speed < 1.5
    else:
        ev = _landings(m)
        t = np.array([e[0] for e in ev]) / m.fps
        xy = np.array([e[2] for e in ev])
        step = np.abs(np.diff(xy[:, 0]))
        assert step.max() > 1.0 and np.max(1 / np.diff(t)) > 2.5
        speed = np.linalg.norm(np.diff(m.root_pos[:, :2], axis=0), axis=1).max() * m.fps
        assert speed > 2.5
        h, _, _ = _feet(m)
        assert ((h > 0.01).all(axis=1)).any()  # a flight phase


def test_pelvis_and_lean_vary_with_action(clip):
    motion, labels, pair = clip
    acts = np.array(labels.actions)
    z = motion.root_pos[:, 2]
    assert z[acts == "seated"].max() < 0.6 < 0.8 < z[acts == "walk"].min()
    speed = np.linalg.norm(np.gradient(motion.root_pos[:, :2], axis=0), axis=1) * motion.fps
    cruise = (acts == "walk") & (speed > 0.9 * speed[acts == "walk"].max())
    assert cruise.sum() > 100 and 0.01 < np.ptp(z[cruise]) < 0.08  # vertical bob at speed
    rig = rig_for(motion.skeleton)
    P = motion.positions()
    trunk = P[:, rig.neck] - P[:, rig.root]
    lean = np.degrees(np.arccos(trunk[:, 2] / np.linalg.norm(trunk, axis=1)))
    assert lean[acts == "touch"].max() > 20.0 and lean[acts == "idle"].max() < 5.0
    # arm swing while walking: the hands move forward/back relative to the pelvis
    rel = P[:, rig.hand[0]] - P[:, rig.root]
    assert np.ptp(rel[acts == "walk", 0]) > 0.15 or np.ptp(rel[acts == "walk", 1]) > 0.15


def test_transitions_are_smooth(clip):
    motion, labels, pair = clip
    P = motion.positions()
    acc = np.linalg.norm(np.diff(P, 2, axis=0), axis=-1).max(axis=1) * motion.fps**2  # (F-2,)
    acts = np.array(labels.actions)
    change = np.flatnonzero(acts[1:] != acts[:-1]) + 1
    near = np.zeros(len(acc), bool)
    for c in change:
        near[max(c - 7, 0):c + 6] = True
    assert acc[near].max() <= 2.0 * acc[~near].max()
    assert acc.max() < 200.0  # m/s^2, a foot swing peaks at ~100
    # joint rotations: no jump between consecutive frames (< 1000 deg/s at 120 fps; the
    # fastest are a hand turning flat onto a seat and a swing thigh, ~900 deg/s)
    q = motion.rotations
    dots = np.abs(np.sum(q[1:] * q[:-1], axis=-1))
    assert np.degrees(2 * np.arccos(np.clip(dots, -1, 1))).max() * motion.fps < 1000.0


def test_same_seed_same_clip(office):
    a, la = generate(office.local, load_script(DEFAULT_SCRIPT), seed=3)
    b, lb = generate(office.local, load_script(DEFAULT_SCRIPT), seed=3)
    c, _ = generate(office.local, load_script(DEFAULT_SCRIPT), seed=4)
    assert np.array_equal(a.rotations, b.rotations) and np.array_equal(a.root_pos, b.root_pos)
    assert la.contacts == lb.contacts and la.actions == lb.actions
    assert a.n_frames != c.n_frames or not np.allclose(a.root_pos, c.root_pos)


def test_mixamo_skeleton_and_all_actions(office):
    script = parse_script({"start": {"pos": [0.45, 1.9], "heading_deg": 0}, "action": [
        {"type": "turn", "by_deg": 90}, {"type": "idle", "duration": 1.0},
        {"type": "foot_on_seat", "object": "chair_2", "foot": "right", "hold": 1.0},
        {"type": "lean", "object": "table", "hold": 1.0},
        {"type": "sit", "object": "chair_1", "hold": 1.0}, {"type": "stand"},
        {"type": "run", "to": [4.5, 1.9]}]})
    sk = mixamo_skeleton()
    assert sk.n_joints == 24 and cmu_skeleton().n_joints == 43
    m, labels = generate(office.local, script, sk, seed=1)
    assert m.skeleton is sk
    _check_feet(m)
    # Mixamo's toe box (in the ToeBase body) reads 3 cm deep on the seat: a probe-model detail
    assert _check_labels_geometry(m, labels, office.local, max_pen=0.035) > 300
    assert labels.in_contact("rfoot", "chair_2").sum() > 0.8 * m.fps
    both = labels.in_contact("lhand", "table") & labels.in_contact("rhand", "table")
    assert both.sum() > 0.8 * m.fps
    P = m.positions()
    for name, obj in office.local.objects.items():
        assert obj.signed_distance(P.reshape(-1, 3)).min() > -0.005, name


def test_script_errors(office, tmp_path):
    with pytest.raises(BenchError, match="no object 'sofa'"):
        generate(office.local, [{"type": "sit", "object": "sofa"}])
    with pytest.raises(BenchError, match="not one of"):
        parse_script([{"type": "dance"}])
    with pytest.raises(BenchError, match="not seated"):
        generate(office.local, [{"type": "stand"}])
    with pytest.raises(BenchError, match="from furniture"):
        generate(office.local, [{"type": "walk", "to": [3.3, 3.1]}])  # into the table
    bad = tmp_path / "bad.toml"
    bad.write_text("[[action]\n")
    with pytest.raises(BenchError, match="bad.toml"):
        load_script(bad)


def test_labels_csv_round_trip(clip, tmp_path):
    _, labels, _ = clip
    p = tmp_path / "x.labels.csv"
    labels.write_csv(p)
    back = read_labels(p)
    assert back.actions == labels.actions and back.contacts == labels.contacts
    assert back.fps == pytest.approx(120.0)
    p.write_text("frame,time\n0,0\n")
    with pytest.raises(BenchError, match="x.labels.csv:1"):
        read_labels(p)


def test_cli_generate(tmp_path):
    from adapter.motion.bvh import read_bvh
    from bench.cli import main

    out = tmp_path / "clip.bvh"
    assert main(["generate", "--scene", "office", "--seed", "2", "--skeleton", "mixamo",
                 "--out", str(out)]) == 0
    m = read_bvh(out)
    labels = read_labels(tmp_path / "clip.labels.csv")
    assert len(labels) == m.n_frames and m.skeleton.n_joints == 24
    assert labels.in_contact("root").any()  # the default script sits on each chair
    assert main(["generate", "--scene", str(tmp_path / "nope.xml"), "--out", str(out)]) == 2


def test_default_clip_physical_by_the_probe(clip):
    """The MuJoCo probe (bench.evaluation.evaluate, the bench's judge) on the user's own clip: contact
    without interpenetration, no skating, labels that match the geometry."""
    from adapter.motion.roles import roles_for
    from bench.evaluation.evaluate import evaluate

    motion, labels, pair = clip
    u = evaluate(motion, motion, pair, roles_for(motion.skeleton), labels).summary["user"]
    assert u["penetration_furniture_max_m"] <= 0.015
    assert u["penetration_floor_max_m"] < 0.005 and u["skate_ratio"] == 0.0
    assert u["contact_precision"] >= 0.95 and u["contact_recall"] >= 0.95
    assert u["contact_frames"] > 500 and u["locomotion_collision_frames"] == 0


def test_walk_keeps_legs_near_straight(office):
    """Heel-off / heel-strike: the walking pelvis stays 0.885-0.95 m (standing 0.935) with a
    2-6 cm vertical oscillation; the stance foot pitches over its toe edge before toe-off."""
    m, _ = generate(office.local, STRAIGHT_SCRIPT)
    z = m.root_pos[:, 2]
    speed = np.linalg.norm(np.gradient(m.root_pos[:, :2], axis=0), axis=1) * m.fps
    cruise = speed > 0.9 * speed.max()
    assert cruise.sum() > 150
    assert 0.885 < z[cruise].min() and z[cruise].max() < 0.95, (z[cruise].min(), z[cruise].max())
    assert 0.02 < np.ptp(z[cruise]) < 0.06
    edges = _edges(m)
    heel_up = edges[:, :, 0, 2] > 0.05  # heel edge 5 cm up while the toe edge is planted
    toe_down = edges[:, :, 1, 2] < 1e-3
    assert (heel_up & toe_down).sum() > 0.2 * m.fps


def test_turns_at_human_rates(clip):
    """Turning on the spot: mean yaw rate 90-180 deg/s over each turn segment."""
    from adapter.motion.rotations import quat_to_mat

    motion, labels, _ = clip
    R = quat_to_mat(motion.rotations[:, 0])
    yaw = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    acts = np.array(labels.actions)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], (acts == "turn").astype(int), [0]])))
    rates = [np.degrees(abs(yaw[b - 1] - yaw[a])) / ((b - a) / motion.fps)
             for a, b in zip(edges[::2], edges[1::2], strict=True)]
    assert len(rates) >= 2
    assert all(90.0 <= r <= 180.0 for r in rates), rates
