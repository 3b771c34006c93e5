"""A live stream keeps running whatever it is fed: hypothesis streams of a real walk with NaN,
inf, teleport jumps, drops, flips, far roots, roots outside the room and bad frame steps. Every
output is finite, every injected fault is flagged (held where the pose cannot be used), and the
avatar never leaves the remote room's neighbourhood."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adapter.adapter import Adapter
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Frame, Motion
from adapter.stream import FAR_ROOT_M, FLIP_DEG, ROOM_MARGIN_M, StreamGuard, check_dt
from tests.adapter.rooms import ROOM, make_pair

N = 24  # frames per fuzzed stream
FAULTS = ("none", "nan", "inf", "drop", "jump", "flip", "far", "far_1km", "outside", "dt_neg",
          "dt_zero", "dt_nan", "dt_inf")
HELD = {"nan": "nan_input", "inf": "nan_input", "drop": "missing", "jump": "teleport",
        "far": "far_root", "far_1km": "far_root", "outside": "outside_room"}


@pytest.fixture(scope="module")
def walk(cmu_dir) -> Motion:
    from adapter.motion.bvh import read_bvh

    return read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, N)


@pytest.fixture(scope="module")
def adapter(walk: Motion) -> Adapter:
    return Adapter(make_pair({}, room_scale=1.1), walk.skeleton, roles_for(walk.skeleton))


def _flip(q: np.ndarray, joint: int) -> np.ndarray:
    """Rotations with ``joint`` turned 180 deg about x on top of its own rotation."""
    q = q.copy()
    w, x, y, z = q[joint]
    q[joint] = [-x, w, -z, y]  # (0, 1, 0, 0) * q: a half turn, still unit norm
    return q


def _inject(kind: str, f: Frame, joint: int) -> tuple[Frame | None, float]:
    dt = 1 / 120
    root, rots = np.array(f.root_pos, float), np.array(f.rotations, float)
    if kind == "nan":
        root[1] = np.nan
    elif kind == "inf":
        rots[joint, 2] = np.inf
    elif kind == "drop":
        return None, dt
    elif kind == "jump":
        root[:2] += [0.0, 2.5]  # inside the room, 2.5 m away
    elif kind == "flip":
        rots = _flip(rots, joint)
    elif kind == "far":
        root[:] = 1e30
    elif kind == "far_1km":
        root[0] = 1.5 * FAR_ROOT_M
    elif kind == "outside":
        root[0] = ROOM[:, 0].max() + ROOM_MARGIN_M + 5.0
    elif kind.startswith("dt_"):
        dt = {"dt_neg": -1 / 120, "dt_zero": 0.0, "dt_nan": math.nan, "dt_inf": math.inf}[kind]
    return Frame(root, rots), dt


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plan=st.lists(st.tuples(st.sampled_from(FAULTS), st.integers(1, 30)), min_size=N,
                     max_size=N))
def test_fuzzed_stream_stays_finite_and_flags_every_fault(walk: Motion, adapter: Adapter,
                                                         plan) -> None:
    adapter.reset()
    remote = np.asarray(adapter.pair.remote.room, float)
    lo, hi = remote.min(axis=0) - 2.0, remote.max(axis=0) + 2.0
    prev_kind = "none"
    for i, (f, (kind, joint)) in enumerate(zip(walk.frames(), plan, strict=True)):
        if i == 0 and kind != "none":
            kind = "none"  # a first good frame: later faults have a pose to hold
        joint = joint % walk.skeleton.n_joints
        frame, dt = _inject(kind, f, joint)
        out = adapter.step(frame, dt=dt)
        assert np.isfinite(out.root_pos).all() and np.isfinite(out.rotations).all(), (i, kind)
        assert np.allclose(np.linalg.norm(out.rotations, axis=1), 1.0, atol=1e-6)
        assert (lo <= out.root_pos[:2]).all() and (out.root_pos[:2] <= hi).all(), (i, kind)
        if kind in HELD:
            want = HELD[kind]
            if kind == "jump" and prev_kind in HELD:
                want = None  # after held frames a 2.5 m jump may be judged vs an older root
            if kind == "outside":  # 9.5 m from the last root: a teleport first, then outside
                want = "outside_room" if "outside_room" in out.flags else "teleport"
            if want:
                assert want in out.flags and "held" in out.flags, (i, kind, out.flags)
        elif kind.startswith("dt_"):
            assert "bad_dt" in out.flags, (i, kind, out.flags)
        elif kind == "flip" and prev_kind == "none":
            assert "flip" in out.flags or "held" in out.flags, (i, kind, out.flags)
        prev_kind = kind


def test_far_and_outside_roots_are_never_accepted(walk: Motion) -> None:
    """A teleport is accepted after teleport_accept consistent frames; a root 1 km away or
    1 m outside the room is held however long it stays (the avatar was at -4.7e45 m)."""
    guard = StreamGuard(walk.skeleton.n_joints, 1.0, 3, room=ROOM)
    f0 = walk.frame(0)
    assert guard.check(f0).fault is None
    for root, fault in (([1e30, 0, 0], "far_root"), ([1001.0, 0.0, 0.9], "far_root"),
                        ([ROOM[:, 0].max() + ROOM_MARGIN_M + 0.5, 0.0, 0.9], "outside_room")):
        faults = [guard.check(Frame(np.array(root, float), f0.rotations)).fault
                  for _ in range(10)]
        # 9.5 m from the last good root: teleport first (held), never accepted
        assert None not in faults and faults[3:] == [fault] * 7, faults
    # just inside the margin is still the room (a user leaning on a wall)
    edge = np.array([ROOM[:, 0].max() + 0.5 * ROOM_MARGIN_M, f0.root_pos[1], 0.9])
    verdicts = [guard.check(Frame(edge, f0.rotations)).fault for _ in range(4)]
    assert verdicts[-1] is None  # a far move inside the margin: a teleport, then accepted


def test_flip_flag_threshold_is_90_degrees(walk: Motion) -> None:
    guard = StreamGuard(walk.skeleton.n_joints, 1.0, 3)
    f0 = walk.frame(0)
    guard.check(f0)
    j = 5

    def turned(deg: float) -> np.ndarray:
        q = np.array(f0.rotations, float)
        h = math.radians(deg) / 2
        w, x, y, z = q[j]
        c, s = math.cos(h), math.sin(h)  # (c, s, 0, 0) * q: turn about x by deg
        q[j] = [c * w - s * x, c * x + s * w, c * y - s * z, c * z + s * y]
        return q

    assert guard.check(Frame(f0.root_pos, turned(FLIP_DEG - 5))).events == ()
    guard.check(f0)
    assert guard.check(Frame(f0.root_pos, turned(FLIP_DEG + 5))).events == ("flip",)


def test_bad_frame_steps_use_the_nominal_one() -> None:
    assert check_dt(1 / 30, 120.0) == (1 / 30, ())
    assert check_dt(None, 120.0) == (1 / 120, ())
    for bad in (0.0, -0.01, -1e-300, math.nan, math.inf, -math.inf, "x", True):
        assert check_dt(bad, 120.0) == (1 / 120, ("bad_dt",))


def test_outside_a_non_rectangular_room_is_measured_to_its_walls(walk: Motion) -> None:
    """An L-shaped room (6 x 6 m less its 3 x 3 m north-east quarter): a root in the missing
    quarter is inside the bounding box but outside the room; 0.5 m in is the room's margin."""
    room = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 3.0], [3.0, 3.0], [3.0, 6.0], [0.0, 6.0]])
    f0 = walk.frame(0)
    rots = f0.rotations

    def fault(x: float, y: float) -> str | None:
        guard = StreamGuard(walk.skeleton.n_joints, 100.0, 3, room=room)  # no teleports here
        return guard.check(Frame(np.array([x, y, 0.9]), rots)).fault

    assert fault(1.5, 1.5) is None and fault(5.0, 2.0) is None
    assert fault(3.0 + 0.5 * ROOM_MARGIN_M, 3.0 + 0.5 * ROOM_MARGIN_M) is None  # 0.5 m out
    assert fault(3.0 + 1.5 * ROOM_MARGIN_M, 3.0 + 1.5 * ROOM_MARGIN_M) == "outside_room"
    assert fault(-1.5 * ROOM_MARGIN_M, 3.0) == "outside_room"
