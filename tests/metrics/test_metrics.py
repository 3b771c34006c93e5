"""Metrics: known answers for skating, contact, penetration, smoothness, steps, timing."""

from __future__ import annotations

import numpy as np
import pytest

import metrics as M
from metrics.penetration import DEEP_M


def sliding_feet(speed: float, fps: float, seconds: float = 1.0, height: float = 0.01,
                 sliding: tuple[bool, bool] = (True, True)) -> tuple[np.ndarray, np.ndarray]:
    F = int(round(seconds * fps)) + 1
    t = np.arange(F) / fps
    xy = np.zeros((F, 2, 2))
    for k, s in enumerate(sliding):
        xy[:, k, 0] = speed * t if s else 0.0
        xy[:, k, 1] = 0.2 * k
    return xy, np.full((F, 2), height)


@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_skate_of_a_foot_sliding_at_known_speed(fps):
    xy, h = sliding_feet(1.0, fps)
    assert M.skate_mm(xy, h) == pytest.approx(1000.0 / fps)  # mm per frame pair
    assert M.skate_ratio(xy, h, fps) == pytest.approx(1.0)
    xy, h = sliding_feet(1.0, fps, sliding=(True, False))  # one foot slides, one planted
    assert M.skate_mm(xy, h) == pytest.approx(500.0 / fps)
    assert M.skate_ratio(xy, h, fps) == pytest.approx(1.0)
    xy, h = sliding_feet(0.3, fps)  # below the 0.5 m/s threshold: displacement, no skating
    assert M.skate_mm(xy, h) == pytest.approx(300.0 / fps)
    assert M.skate_ratio(xy, h, fps) == 0.0
    xy, h = sliding_feet(1.0, fps, height=0.08)  # foot in the air: not in ground contact
    assert M.skate_mm(xy, h) == 0.0 and M.skate_ratio(xy, h, fps) == 0.0


def test_skate_ratio_counts_only_sliding_part():
    fps = 120.0
    xy, h = sliding_feet(1.0, fps, seconds=2.0)
    h[: len(h) // 2] = 0.2  # first half in the air
    assert M.skate_ratio(xy, h, fps) == pytest.approx(0.5, abs=0.02)


def test_contact_kept_gives_recall_one_and_lost_gives_zero():
    F = 50
    ref = np.full((F, 5), -1)
    ref[10:30, 1] = 0  # left hand on object 0
    ref[20:40, 0] = 1  # pelvis on object 1
    assert M.contact_scores(ref, ref) == {"precision": 1.0, "recall": 1.0,
                                          "n_reference": 40.0, "n_test": 40.0}
    lost = np.full((F, 5), -1)
    assert M.contact_scores(ref, lost)["recall"] == 0.0
    wrong = ref.copy()
    wrong[wrong == 0] = 1  # touches the other object instead
    s = M.contact_scores(ref, wrong)
    assert s["recall"] == pytest.approx(0.5) and s["precision"] == pytest.approx(0.5)
    extra = ref.copy()
    extra[40:50, 3] = 0  # a foot touches something the user did not
    assert M.contact_scores(ref, extra)["precision"] == pytest.approx(40 / 50)


def test_contacts_from_distance_and_labels():
    d = np.full((3, 5, 2), 0.5)
    d[0, 1, 0] = 0.015  # within 2 cm of object 0
    d[1, 1, 0], d[1, 1, 1] = 0.019, -0.01  # penetrating object 1: nearest wins
    d[2, 1, 0] = 0.021  # just beyond 2 cm
    c = M.contacts_from_distance(d)
    assert c[:, 1].tolist() == [0, 1, -1] and (c[:, [0, 2, 3, 4]] == -1).all()
    lab = [["", "table", "", "floor", ""]] * 2
    idx = M.contacts_from_labels(lab, ["chair", "table"])
    assert idx.tolist() == [[-1, 1, -1, -1, -1]] * 2


def test_contact_error_known_offsets():
    ref = np.full((4, 5), -1)
    ref[:2, 2] = 0
    dist = np.zeros((4, 5, 1))
    dist[:2, 2, 0] = [0.01, -0.03]
    assert M.contact_error(ref, dist=dist) == pytest.approx(0.02)
    pos = np.zeros((4, 5, 3))
    tgt = np.zeros((4, 5, 3))
    tgt[:2, 2] = [0.0, 0.0, 0.05]
    assert M.contact_error(ref, pos=pos, targets=tgt) == pytest.approx(0.05)
    assert M.contact_error(np.full((4, 5), -1), dist=dist) is None  # nothing to measure: n/a


def test_penetration_and_float():
    depth = np.array([0.0, 0.0, 0.02, 0.04])
    p = M.furniture_penetration(depth)
    assert p == {"max_m": 0.04, "mean_m": pytest.approx(0.015), "frac_deep": 0.5}
    lowest = np.array([-0.01, 0.0, 0.003, 0.105])
    assert M.ground_penetrate(lowest) == pytest.approx(0.0025)
    assert M.ground_float(lowest) == pytest.approx(0.1 / 4)  # 5 mm tolerance
    assert M.non_collision_fraction(depth) == 0.5


def test_smoothness_of_polynomials():
    fps = 100.0
    t = np.arange(200) / fps
    pos = np.zeros((200, 2, 3))
    pos[:, 0, 0] = 0.5 * 3.0 * t**2  # constant acceleration 3 m/s^2
    pos[:, 1, 2] = t**3  # jerk 6 m/s^3
    a = M.acceleration(pos, fps)
    np.testing.assert_allclose(a[:, 0], 3.0, rtol=1e-6)
    j = M.jerk(pos, fps)
    np.testing.assert_allclose(j[:, 0], 0.0, atol=1e-6)
    np.testing.assert_allclose(j[:, 1], 6.0, rtol=1e-6)
    s = M.smoothness(pos, fps)
    assert s["jerk_mean"] == pytest.approx(3.0, rel=1e-6) and s["jerk_max"] == pytest.approx(6.0)


def walk_feet(step: float, fps: float, n_steps: int = 6, stance_s: float = 0.35,
              swing_s: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """Alternating feet: each swing moves a foot 2 * step forward with a smooth arc."""
    per = int(round((stance_s + swing_s) * fps))
    sw = int(round(swing_s * fps))
    F = per * (n_steps // 2 + 1)
    xy = np.zeros((F, 2, 2))
    h = np.full((F, 2), 0.0)
    xy[:, 1, 1] = 0.2
    for foot, start_x, offset in ((0, 0.0, 0), (1, step, per // 2)):
        x = start_x
        for t in range(F):
            ph = (t - offset) % per
            if t >= offset and ph < sw:  # swinging
                s = ph / sw
                xy[t, foot, 0] = x + 2 * step * (3 * s**2 - 2 * s**3)
                h[t, foot] = 0.15 * np.sin(np.pi * s) ** 0.25  # lifts first, then moves
                if ph == sw - 1:
                    x += 2 * step
            else:
                xy[t, foot, 0] = x
    return xy, h


def test_step_length_from_footfalls():
    fps = 120.0
    xy, h = walk_feet(0.7, fps)
    steps = M.step_lengths(xy, h, fps)
    assert len(steps) >= 4
    np.testing.assert_allclose(steps, np.hypot(0.7, 0.2), atol=0.01)  # with the step width
    along = M.step_lengths(xy, h, fps, root_xy=xy.mean(axis=1))
    np.testing.assert_allclose(along, 0.7, atol=0.01)  # along the direction of travel
    assert M.skate_ratio(xy, h, fps) == 0.0  # planted feet do not slide


def test_locomotion_collision_frames():
    avatar = np.array([0.0, 0.02, 0.03, 0.05, 0.0])
    user = np.array([0.0, 0.0, 0.02, 0.0, 0.0])
    touching = np.array([False, False, False, True, False])
    assert M.locomotion_collision_frames(avatar, user) == 2
    assert M.locomotion_collision_frames(avatar, user, touching) == 1


def test_timing_summary():
    s = M.timing_summary(np.arange(1, 101, dtype=float))
    assert s["median_ms"] == pytest.approx(50.5) and s["p99_ms"] == pytest.approx(99.01)


def test_room_exit_distance():
    room = np.array([[0, 0], [4, 0], [4, 3], [0, 3]], dtype=float)
    pts = np.array([[1, 1], [5, 1], [-1, -1], [2, 3], [2, 3.5]], dtype=float)
    np.testing.assert_allclose(M.outside_distance(pts, room), [0, 1, np.sqrt(2), 0, 0.5])
    xy = np.array([[[1, 1], [4.005, 1]], [[2, 2], [4.3, 2]]])
    assert M.room_exit(xy, room) == {"frames": 1.0, "max_m": pytest.approx(0.3)}


def test_documented_bounds_are_exact():
    """Values exactly on each documented threshold fall on the documented side of it."""
    deep = DEEP_M
    # "more than deep" collides, "nothing deeper than deep" for the user is still clean
    assert M.locomotion_collision_frames(np.array([deep, deep, 2 * deep]),
                                         np.array([0.0, 0.0, deep])) == 1
    assert M.locomotion_collision_frames(np.array([np.nextafter(deep, 1.0)]),
                                         np.array([np.nextafter(deep, 0.0)])) == 1
    assert M.locomotion_collision_frames(np.array([2 * deep]),
                                         np.array([np.nextafter(deep, 1.0)])) == 0
    p = M.furniture_penetration(np.array([deep, np.nextafter(deep, 1.0)]))
    assert p["frac_deep"] == 0.5  # d > deep only
    assert M.non_collision_fraction(np.array([deep, np.nextafter(deep, 1.0)])) == 0.5
    tol = 0.005  # PhysDiff float tolerance: a lowest point at tol floats by 0
    assert M.ground_float(np.array([tol])) == 0.0
    assert M.ground_penetrate(np.array([0.0])) == 0.0
    # contact: strictly within 2 cm of the surface
    dist = np.full((2, 5, 1), 0.02)
    dist[1] = np.nextafter(0.02, 0.0)
    c = M.contacts_from_distance(dist)
    assert (c[0] == -1).all() and (c[1] == 0).all()


def test_undefined_metrics_are_none_not_perfect():
    none = np.full((6, 5), -1)
    some = none.copy()
    some[2:4, 1] = 0
    s = M.contact_scores(none, none)  # no reference, nothing claimed
    assert s["recall"] is None and s["precision"] is None
    s = M.contact_scores(none, some)  # corridor: no reference, the avatar touches something
    assert s["recall"] is None and s["precision"] == 0.0
    s = M.contact_scores(some, none)
    assert s["recall"] == 0.0 and s["precision"] is None
    one = np.zeros((1, 2, 2))  # a 1-frame clip: no difference, no frame pair
    assert M.skate_mm(one, np.zeros((1, 2)), 120.0) is None
    assert M.skate_ratio(one, np.zeros((1, 2)), 120.0) is None
    assert all(v is None for v in M.smoothness(np.zeros((2, 4, 3)), 30.0).values())
    assert M.furniture_penetration(np.zeros(0))["max_m"] is None
    assert M.ground_float(np.zeros(0)) is None and M.floor_penetration_max(np.zeros(0)) is None
    assert M.fmt(None) == "n/a" and M.fmt(float("nan")) == "n/a" and M.fmt(0.5, "{:.2f}") == "0.50"
    assert M.ratio(1.0, 0) is None and M.ratio(1.0, 4) == 0.25


def test_floor_penetration_and_float_known_heights():
    h = np.array([0.02, -0.013, 0.0, 0.005, 0.105])  # lowest body point per frame (m)
    assert M.floor_penetration_max(h) == pytest.approx(0.013, abs=1e-12)
    assert M.ground_penetrate(h) == pytest.approx(0.013 / 5, abs=1e-12)
    # float: above the 5 mm PhysDiff tolerance only: (0.015 + 0.1) / 5
    assert M.ground_float(h) == pytest.approx((0.015 + 0.1) / 5, abs=1e-12)
