"""The runner's per-frame records (bench.methods.runner: _store into FrameRecords): the fast
screens give the exact checks' verdicts, the records read back as the step gave them, and a
method that reuses its output arrays still gets every frame stored."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from bench.methods import runner
from bench.methods.runner import FrameRecords, _store

J = 4


def _out(root=None, q=None, **diag):
    if q is None:
        q = np.zeros((J, 4))
        q[:, 0] = 1.0
    return SimpleNamespace(root_pos=np.zeros(3) if root is None else root, rotations=q, **diag)


def _q(scale: float = 1.0, at: int = 2, value: float | None = None) -> np.ndarray:
    q = np.zeros((J, 4))
    q[:, 0] = 1.0
    q[at, 0] = scale
    if value is not None:
        q[at, 1] = value
    return q


UNIT = "rotations[2] is not a unit quaternion"


@pytest.mark.parametrize("out, verdict, message", [
    (_out(), None, None),
    (_out(root=[0.1, 0.2, 0.3], q=_q().tolist()), None, None),  # lists are numbers too
    (_out(q=_q(1.0 + runner.UNIT_QUAT_TOL * 0.99)), None, None),  # within the tolerance
    (_out(q=_q(1.0 + runner.UNIT_QUAT_TOL * 1.01)), "bad_output", UNIT),
    (_out(q=_q(0.0)), "bad_output", UNIT),
    (_out(q=_q(1e200)), "bad_output", UNIT),  # finite, its squared norm overflows
    (_out(root=np.array([0.0, np.nan, 0.0])), "nonfinite_output", "non-finite values in root_pos"),
    (_out(root=np.array([np.inf, 0.0, 0.0])), "nonfinite_output", "non-finite values in root_pos"),
    (_out(q=_q(value=np.nan)), "nonfinite_output", "non-finite values in rotations"),
    (_out(q=_q(value=-np.inf)), "nonfinite_output", "non-finite values in rotations"),
    (_out(q=np.ones((J + 1, 4)) / 2), "bad_output", "root_pos shape (3,), rotations shape (5, 4)"),
    (SimpleNamespace(root_pos=np.zeros(3)), "bad_output", "step returned SimpleNamespace without"),
    (_out(root=["a", "b", "c"]), "bad_output", "root_pos/rotations are not numeric arrays"),
])
@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_verdicts(out, verdict, message):
    rec = FrameRecords(2, J)
    rec.hold(0, -1, "method_error", 0.0)
    rec.hold(1, -1, "method_error", 0.0)
    fault = _store(out, J, 1.0, rec, 1)
    if verdict is None:
        assert fault is None and rec[1].flags == ()
        np.testing.assert_array_equal(rec[1].root_pos, np.asarray(out.root_pos, float))
        np.testing.assert_array_equal(rec[1].rotations, np.asarray(out.rotations, float))
    else:
        assert fault[0] == verdict and fault[1].startswith(message), fault
        np.testing.assert_array_equal(rec.root_pos[1], rec.root_pos[0])  # nothing written
        np.testing.assert_array_equal(rec.rotations[1], rec.rotations[0])


def test_diagnostics_from_the_dict_then_the_attributes():
    out = _out(closest_object="chair_1", flags="held", importance=np.arange(5.0),
               targets_P=np.ones((4, 3)))
    out.diagnostics = {"closest_object": "table", "targets_O": np.zeros((5, 3)).tolist()}
    recs = FrameRecords(3, J)
    assert _store(out, J, 2.5, recs, 1) is None
    rec = recs[1]
    assert rec.closest_object == "table" and rec.flags == ("held",)
    np.testing.assert_array_equal(rec.importance, np.arange(5.0))
    assert np.isnan(rec.targets_P).all()  # wrong shape: NaN
    np.testing.assert_array_equal(rec.targets_O, np.zeros((5, 3)))
    assert rec.time_ms_total == 2.5 and rec.diagnostics["closest_object"] == "table"
    assert recs[0].diagnostics == {} and recs[-1].flags == () and len(recs[1:]) == 2
    # a held frame takes the last good one's pose, closest object and importance, not targets
    recs.hold(2, 1, "bad_output", 0.7)
    held = recs[2]
    assert held.flags == ("bad_output", "held") and held.closest_object == "table"
    np.testing.assert_array_equal(held.importance, np.arange(5.0))
    assert np.isnan(held.targets_O).all() and held.time_ms_total == 0.7
    np.testing.assert_array_equal(held.rotations, rec.rotations)


class _Reuser:
    """Returns the same arrays every step, overwritten with the frame's root."""

    def __init__(self) -> None:
        self.out = _out()

    def reset(self) -> None:
        pass

    def step(self, frame):
        self.out.root_pos[:] = frame.root_pos
        return self.out


def test_a_method_reusing_its_arrays_gets_every_frame_stored(monkeypatch):
    from adapter.motion.skeleton import Motion, Skeleton

    skel = Skeleton(("a", "b", "c", "d"), np.array([-1, 0, 1, 2]), np.eye(4, 3))
    root = np.arange(30.0).reshape(10, 3)
    rot = np.zeros((10, J, 4))
    rot[..., 0] = 1.0
    motion = Motion(skel, 30.0, root, rot)
    monkeypatch.setattr(runner, "load_factory", lambda ref: lambda *a: _Reuser())
    run = runner.run_method("tps", None, motion, None)
    np.testing.assert_array_equal(run.avatar.root_pos, root)
    assert run.fault_frames == 0
