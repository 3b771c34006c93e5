"""evaluate(): identity pair gives avatar == user; contact pairing kept / lost; labels; targets."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion, fk
from bench.errors import BenchError
from bench.evaluation.evaluate import evaluate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "probe"))  # the probe's test fixtures
from test_probe import SOLE_BELOW_ROOT, humanoid, identity, scene  # noqa: E402

from bench.probe.avatar_model import BodyShape

REQUIRED = ("penetration_furniture_max_m", "penetration_furniture_mean_m",
            "penetration_floor_max_m", "float_mean_m", "skate_mm", "skate_ratio",
            "contact_precision", "contact_recall", "contact_error_mean_m",
            "locomotion_collision_frames", "jerk_mean", "step_length_mean_m")


def test_identity_pair_on_cmu_walk_gives_equal_metrics(cmu_dir):
    from adapter.motion.bvh import read_bvh
    from mjcf_scenes.loader import load_pair, pair_dir

    m = read_bvh(cmu_dir / "07_01.bvh").drop_first()
    m.root_pos[:, 0] += 2.0  # walk through the office, past the chairs
    office = load_pair(pair_dir("office"))
    pair = SimpleNamespace(local=office.local, remote=office.local)
    ev = evaluate(m, m, pair, roles_for(m.skeleton), timing_ms=np.full(len(m), 2.0),
                  physics=True)
    user, avatar = ev.summary["user"], ev.summary["avatar"]
    for k in (*REQUIRED, "root_force_median", "room_exit_frames"):
        assert avatar[k] == user[k], k
    # a walk past the furniture touches nothing: recall and precision are undefined, not 1.0
    assert avatar["contact_precision"] is None and avatar["contact_recall"] is None
    assert user["contact_recall"] is None
    assert avatar["step_length_ratio"] == 1.0 and avatar["adapter_ms_median"] == 2.0
    assert 0.5 < user["step_length_mean_m"] < 0.9  # a real walk's step
    for v in ev.per_frame.values():
        assert len(v) == len(m)
    # known values, computed here another way, so a metric bug hitting both sides shows
    pos, _ = fk(m.skeleton, m.root_pos, m.rotations)
    w = 4  # 120 fps differenced over 1/30 s
    h = w / m.fps
    d3 = np.concatenate([np.diff(pos[o::w], n=3, axis=0) for o in range(w)])
    d2 = np.concatenate([np.diff(pos[o::w], n=2, axis=0) for o in range(w)])
    assert user["jerk_mean"] == pytest.approx(np.linalg.norm(d3, axis=-1).mean() / h**3,
                                              rel=1e-9)
    assert user["accel_mean"] == pytest.approx(np.linalg.norm(d2, axis=-1).mean() / h**2,
                                               rel=1e-9)
    assert user["locomotion_collision_frames"] == 0.0  # the same body cannot add depth
    room = office.local.room  # an axis-aligned rectangle: distance outside per axis
    assert len(room) == 4 and set(room[:, 0]) | set(room[:, 1]) <= {0.0, 4.0, 5.0}
    out = np.linalg.norm(np.maximum(np.maximum(room.min(axis=0) - pos[..., :2],
                                               pos[..., :2] - room.max(axis=0)), 0.0), axis=-1)
    assert user["room_exit_frames"] == float((out.max(axis=1) > 0.01).sum()) > 0
    assert user["room_exit_max_m"] == pytest.approx(out.max(), abs=1e-9)


@pytest.fixture(scope="module")
def hand_on_table():
    """A standing humanoid whose left hand rests on a table top (capsule 5 mm above it)."""
    skel = humanoid()
    root = np.array([0.0, 0.0, SOLE_BELOW_ROOT])
    pos, _ = fk(skel, root, identity(skel))
    hand = pos[skel.index("lHand")] + np.array([0.065, 0, 0])  # under the hand, not the wrist
    top = hand[2] - BodyShape().hand - 0.005

    def table(x: float) -> str:
        return (f'<body name="table" pos="{x} 0 {top / 2}"><geom type="box" '
                f'size="0.02 0.3 {top / 2}"/></body>')

    F = 30
    motion = Motion(skel, 30.0, np.tile(root, (F, 1)), identity(skel, F))
    return skel, motion, table, hand


def test_contact_kept_and_lost(hand_on_table):
    skel, motion, table, hand = hand_on_table
    roles = roles_for(skel)
    labels = np.full((len(motion), 5), "", dtype=object)
    labels[:, 1] = "table"
    kept = SimpleNamespace(local=scene(table(hand[0])), remote=scene(table(hand[0])))
    ev = evaluate(motion, motion, kept, roles, labels=labels)
    assert ev.summary["user"]["contact_recall"] == 1.0  # labels agree with geometry
    assert ev.summary["user"]["contact_error_mean_m"] == pytest.approx(0.005, abs=1e-3)
    assert ev.summary["user"]["penetration_furniture_max_m"] == 0.0
    assert ev.summary["avatar"]["contact_recall"] == 1.0
    assert ev.summary["avatar"]["contact_precision"] == 1.0
    assert set(ev.per_frame["avatar_contact_lhand"]) == {"table"}
    lost = SimpleNamespace(local=kept.local, remote=scene(table(hand[0] + 1.0)))
    ev = evaluate(motion, motion, lost, roles, labels=labels)
    assert ev.summary["avatar"]["contact_recall"] == 0.0
    assert ev.summary["avatar"]["contact_error_mean_m"] == pytest.approx(0.5)  # capped: distmax
    targets = np.full((len(motion), 5, 3), np.nan)
    targets[:, 1] = fk(skel, motion.root_pos, motion.rotations)[0][:, skel.index("lHand")]
    targets[:, 1, 2] += 0.03
    ev = evaluate(motion, motion, lost, roles, labels=labels, targets=targets)
    assert ev.summary["avatar"]["contact_error_mean_m"] == pytest.approx(0.03)


def test_geometric_contacts_without_labels_and_bad_inputs(hand_on_table):
    skel, motion, table, hand = hand_on_table
    pair = SimpleNamespace(local=scene(table(hand[0])), remote=scene(table(hand[0] + 1.0)))
    ev = evaluate(motion, motion, pair, roles_for(skel))
    assert ev.summary["user"]["contact_frames"] == len(motion)  # hand within 2 cm: a contact
    assert ev.summary["avatar"]["contact_recall"] == 0.0
    with pytest.raises(BenchError, match="labels"):
        evaluate(motion, motion, pair, roles_for(skel), labels=np.zeros((3, 5)))
    with pytest.raises(BenchError, match="frames"):
        evaluate(motion, motion.slice(0, 10), pair, roles_for(skel))


def test_scene_file_rewritten_in_place_is_probed_again(tmp_path, hand_on_table):
    skel, motion, table, hand = hand_on_table
    path = tmp_path / "room.xml"
    path.write_text(scene(table(hand[0])))
    pair = SimpleNamespace(local=str(path), remote=str(path))
    labels = np.full((len(motion), 5), "", dtype=object)
    labels[:, 1] = "table"
    ev = evaluate(motion, motion, pair, roles_for(skel), labels)
    assert ev.summary["avatar"]["contact_recall"] == 1.0
    path.write_text(scene(table(hand[0] + 1.0)))  # same path, table moved away
    ev = evaluate(motion, motion, pair, roles_for(skel), labels)
    assert ev.summary["avatar"]["contact_recall"] == 0.0


@pytest.mark.parametrize("clip", ["16_11.amc", "16_17.amc"])
def test_metrics_are_rate_independent(cmu_dir, clip):
    """A 120 fps capture and its 30 fps decimation give the same skate and jerk (issue: real data
    in every flavour): derivatives and skate windows are taken over 1/30 s, not per frame."""
    from adapter.motion.roles import roles_for
    from bench.evaluation.evaluate import evaluate
    from bench.pipeline import load_clip, load_pair_arg, place_clip

    pair = load_pair_arg("lounge")
    m = place_clip(load_clip(cmu_dir / clip), pair).motion
    roles = roles_for(m.skeleton)
    hi = evaluate(m, m, pair, roles).summary["user"]
    lo = evaluate(m.slice(step=4), m.slice(step=4), pair, roles).summary["user"]
    assert lo["jerk_mean"] == pytest.approx(hi["jerk_mean"], rel=0.10)
    assert lo["accel_mean"] == pytest.approx(hi["accel_mean"], rel=0.10)
    # skate is ~1 mm on these clean walks: 10 % or 0.6 mm, whichever is larger
    assert abs(lo["skate_mm"] - hi["skate_mm"]) <= max(0.1 * hi["skate_mm"], 0.6)
    assert abs(lo["skate_ratio"] - hi["skate_ratio"]) <= 0.02
    assert hi["skate_ratio"] < 0.05  # a normal walk barely skates under the whole-sole contact


@pytest.mark.parametrize("clip", ["75_17", "75_20"])
def test_user_keeps_its_own_seat_in_its_fitted_pair(cmu_dir, tmp_path, clip):
    """A real sit in the scene fitted under it: the user's own labelled seat contact is its
    geometric contact (the pelvis within 2 cm of the seat), recall and precision ~1, contact
    error well under 2 cm. 75_17's pelvis tilts 4 cm lower landing than seated (the seat's
    cells used to be lowered under it, leaving the seated pelvis 2.8 cm above: recall 0.00);
    75_20's MotionBuilder skeleton has a zero-length LowerBack (the fit used to seat a phantom
    0.12 m sphere there, 4.5 cm below the probe's pelvis) and mis-solved legs that float
    0.30 m up while seated (a box used to be fitted under them: 5 cm penetration)."""
    from bench.pipeline import adapt_clip, load_clip
    from bench.studies.corpus import fitted_pair

    pair, fitted, _ = fitted_pair(load_clip(cmu_dir / f"{clip}.bvh"), tmp_path / clip, "always")
    assert [o for o in pair.local.objects] == ["chair_1"]  # no box under 75_20's floating feet
    n_seat = sum(1 for r in fitted.labels.contacts if r[0] == "chair_1")
    assert n_seat >= 25  # ~1 s seated at 30 fps
    m = adapt_clip(pair, fitted, method="tps").metrics
    u = m["user"]
    assert u["contact_frames"] == n_seat
    assert u["contact_recall"] >= 0.95 and u["contact_precision"] >= 0.8, u
    assert u["contact_error_mean_m"] < 0.015, u
    assert u["penetration_furniture_max_m"] <= 0.025 + 1e-6  # sinking into the seat only
    assert u["locomotion_collision_frames"] == 0
    assert m["avatar"]["contact_recall"] >= 0.9, m["avatar"]
