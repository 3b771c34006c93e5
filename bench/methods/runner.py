"""Run any method on a user stream, frame by frame, with the stream's fault handling.

The protocol (docs/METHODS.md): ``factory(pair, skeleton, roles, config)`` returns an object with
``reset()`` and ``step(frame)``; ``step`` returns a result with ``.root_pos`` (3,) metres in the
remote room's world frame and ``.rotations`` (J, 4) wxyz local rotations in the input skeleton's
joint order, optionally ``.diagnostics`` (a dict). The bench reads these diagnostics keys (from
the dict, else from attributes of the same name, as the built-in ``AvatarFrame`` has them):
``closest_object`` (str), ``importance`` (5,), ``targets_P`` / ``targets_O`` (5, 3) in
KEY_JOINTS order, ``flags`` (strings). Each is optional.

A method that cannot be imported or built, a ``step`` that raises, or a result of the wrong
shape, with non-finite values or non-unit quaternions never stops the stream: the frame gets
the last good pose (the rest pose at the origin before any, flag ``no_good_frame``), flags
``held`` and one of ``method_unavailable``, ``method_error``, ``bad_output``,
``nonfinite_output``, and the run collects one line per fault kind naming the method, the first
frame (index in the stream, as frames.csv counts) and how many frames it held. Wall time per
frame is measured around ``step`` only (the same clock for every method), and so is the
process CPU time (``cpu_ms``): on a shared machine the wall time of a frame also counts the
time the scheduler gave other processes (a 30-45 ms slice now and then, every few frames under
load, enough to move a short clip's median 10x), the CPU time only what ``step`` cost.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from adapter.motion.skeleton import Motion
from bench.methods.registry import MethodError, load_factory, parse_method

FAULT_FLAGS = ("method_unavailable", "method_error", "bad_output", "nonfinite_output")
UNIT_QUAT_TOL = 0.1  # |‖q‖ - 1| above this is not a rotation (same bound as the adapter's input)
# squared norms strictly inside these pass without the exact test (margins far above rounding)
_N2_LO, _N2_HI = (1.0 - UNIT_QUAT_TOL + 1e-6) ** 2, (1.0 + UNIT_QUAT_TOL - 1e-6) ** 2


@dataclass
class MethodFrame:
    """One output frame of a method, as the bench records it (NaN where a method gives none)."""

    root_pos: np.ndarray
    rotations: np.ndarray
    closest_object: str | None = None
    importance: np.ndarray = field(default_factory=lambda: np.full(5, np.nan))
    targets_P: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))
    targets_O: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))
    flags: tuple[str, ...] = ()
    time_ms_total: float = 0.0
    diagnostics: dict[str, Any] = field(default_factory=dict)
    cpu_ms_total: float = 0.0  # process CPU time of the step (ms), descheduled time excluded


class FrameRecords(Sequence[MethodFrame]):
    """The per-frame records of a run, held as arrays (F rows): item ``i`` is a
    :class:`MethodFrame` of views into them, made on access (its ``diagnostics`` dict is the
    step's own when it gave one, else a new empty dict). A long stream keeps ~0.3 KB a frame
    here, not a few Python objects and small arrays per frame (issue 17: ``adapt`` on a
    41k-frame clip)."""

    def __init__(self, n_frames: int, n_joints: int) -> None:
        F = n_frames
        self.root_pos = np.empty((F, 3))
        self.rotations = np.empty((F, n_joints, 4))
        self.importance = np.full((F, 5), np.nan)
        self.targets_P = np.full((F, 5, 3), np.nan)
        self.targets_O = np.full((F, 5, 3), np.nan)
        self.time_ms = np.zeros(F)
        self.cpu_ms = np.zeros(F)
        self.closest_object: list[str | None] = [None] * F
        self.flags: list[tuple[str, ...]] = [()] * F
        self.diagnostics: dict[int, dict[str, Any]] = {}  # frames whose step gave a dict

    def __len__(self) -> int:
        return len(self.time_ms)

    def __getitem__(self, i):  # noqa: ANN001, ANN204 - int -> MethodFrame, slice -> list
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        i = range(len(self))[i]
        return MethodFrame(self.root_pos[i], self.rotations[i], self.closest_object[i],
                           self.importance[i], self.targets_P[i], self.targets_O[i],
                           self.flags[i], float(self.time_ms[i]),
                           self.diagnostics.get(i, {}), float(self.cpu_ms[i]))

    def __iter__(self) -> Iterator[MethodFrame]:
        return (self[i] for i in range(len(self)))

    def hold(self, i: int, last: int, fault: str, ms: float) -> None:
        """Frame ``i`` held at frame ``last`` (its pose, closest object and importance), the
        rest pose at the origin when ``last`` < 0 (no good frame yet), flagged."""
        self.time_ms[i] = ms
        if last < 0:
            self.root_pos[i] = 0.0
            self.rotations[i] = 0.0
            self.rotations[i, :, 0] = 1.0
            self.flags[i] = (fault, "held", "no_good_frame")
            return
        self.root_pos[i], self.rotations[i] = self.root_pos[last], self.rotations[last]
        self.closest_object[i], self.importance[i] = self.closest_object[last], \
            self.importance[last]
        self.flags[i] = (fault, "held")


@dataclass
class MethodRun:
    """A whole stream through one method: the avatar, per-frame records and the fault lines."""

    method: str
    avatar: Motion
    frames: FrameRecords
    faults: list[str]
    fault_frames: int
    mapping: Any = None  # the method's ``.mapping`` (SpaceMapping-like) if it has one

    @property
    def time_ms(self) -> np.ndarray:
        """(F,) wall time of each step (ms)."""
        return self.frames.time_ms

    @property
    def cpu_ms(self) -> np.ndarray:
        """(F,) process CPU time of each step (ms): the method's own cost per frame."""
        return self.frames.cpu_ms

    @property
    def targets_O(self) -> np.ndarray:
        """(F, 5, 3) F_O targets of the key joints (NaN where the method gave none)."""
        return self.frames.targets_O


class _Faults:
    """Fault bookkeeping: first frame, message and count per fault flag."""

    def __init__(self, method: str) -> None:
        self.method = method
        self.first: dict[str, tuple[int, str]] = {}
        self.count: dict[str, int] = {}

    def add(self, flag: str, frame: int, message: str) -> None:
        self.first.setdefault(flag, (frame, message))
        self.count[flag] = self.count.get(flag, 0) + 1

    def lines(self) -> list[str]:
        out = []
        for flag in FAULT_FLAGS:
            if flag in self.first:
                frame, msg = self.first[flag]
                n = self.count[flag]
                out.append(f"method {self.method}: frame {frame}: {msg}; last good pose held, "
                           f"flagged {flag!r} ({n} frame{'s' if n != 1 else ''} in all)")
        return out

    @property
    def total(self) -> int:
        return sum(self.count.values())


def run_method(method: str, pair: Any, motion: Motion, roles: Any, config: Any = None
               ) -> MethodRun:
    """Stream ``motion`` through ``method`` (a registered name or MODULE:NAME).

    An unknown name raises MethodError (bad input, before any work); everything a method does
    wrong after that is held and flagged (module docstring)."""
    ref = parse_method(method)
    J = motion.skeleton.n_joints
    faults = _Faults(ref.name)
    obj: Any = None
    try:
        obj = load_factory(ref)(pair, motion.skeleton, roles, config)
        obj.reset()
    except MethodError as e:
        unavailable = str(e).removeprefix(f"method {ref.name}: ")
        obj = None
    except Exception as e:  # noqa: BLE001 - a plugin's failure is held, not raised
        unavailable = f"building it raised {type(e).__name__}: {_one_line(e)}"
        obj = None
    F = len(motion)
    rec = FrameRecords(F, J)
    last = -1  # the last good frame
    for i in range(F):
        if obj is None:
            rec.hold(i, last, "method_unavailable", 0.0)
            faults.add("method_unavailable", i, unavailable)
            continue
        frame = motion.frame(i)
        c0, t0 = time.process_time(), time.perf_counter()
        try:
            out = obj.step(frame)
            fault = None
        except Exception as e:  # noqa: BLE001 - held, flagged, the stream goes on
            out, fault = None, ("method_error", f"step raised {type(e).__name__}: "
                                               f"{_one_line(e)}")
        ms = 1e3 * (time.perf_counter() - t0)
        rec.cpu_ms[i] = 1e3 * (time.process_time() - c0)
        if fault is None:
            fault = _store(out, J, ms, rec, i)
        if fault is not None:
            faults.add(fault[0], i, fault[1])
            rec.hold(i, last, fault[0], ms)
        else:
            last = i
    avatar = Motion(motion.skeleton, motion.fps, rec.root_pos, rec.rotations,
                    source=f"avatar<{motion.source}> ({ref.name})")
    return MethodRun(ref.name, avatar, rec, faults.lines(), faults.total,
                     getattr(obj, "mapping", None))


def fault_exit_code(faults: list[str]) -> int:
    """Exit code of a command after runs with these fault lines: 2 if a method never gave a
    frame (it cannot be imported or built), else 0 (faulty frames were held and flagged)."""
    return 2 if any("'method_unavailable'" in line for line in faults) else 0


def _store(out: Any, J: int, ms: float, rec: FrameRecords, i: int) -> tuple[str, str] | None:
    """Write a step result into row ``i`` of ``rec``; (flag, message) instead, writing
    nothing, if it breaks the protocol. Diagnostics of another shape than expected stay NaN."""
    try:
        root = np.asarray(out.root_pos, dtype=float)
        q = np.asarray(out.rotations, dtype=float)
    except AttributeError:
        return ("bad_output", f"step returned {type(out).__name__} without .root_pos and "
                              ".rotations")
    except (TypeError, ValueError) as e:
        return ("bad_output", f"root_pos/rotations are not numeric arrays ({_one_line(e)})")
    if root.shape != (3,) or q.shape != (J, 4):
        return ("bad_output", f"root_pos shape {root.shape}, rotations shape {q.shape}; "
                              f"expected (3,) and ({J}, 4)")
    # fast screen first (squared norms strictly near 1 are finite; a NaN/inf in root_pos makes
    # its sum non-finite), the exact checks only when it fails: the same verdicts
    n2 = np.einsum("ij,ij->i", q, q)
    if not (_N2_LO < n2.min() and n2.max() < _N2_HI and math.isfinite(float(root.sum()))):
        if not (np.isfinite(root).all() and np.isfinite(q).all()):
            bad = "root_pos" if not np.isfinite(root).all() else "rotations"
            return ("nonfinite_output", f"non-finite values in {bad}")
        norm = np.linalg.norm(q, axis=1)
        worst = int(np.argmax(np.abs(norm - 1.0)))
        if abs(norm[worst] - 1.0) > UNIT_QUAT_TOL:
            return ("bad_output", f"rotations[{worst}] is not a unit quaternion (norm "
                                  f"{norm[worst]:.3g})")
    rec.root_pos[i], rec.rotations[i], rec.time_ms[i] = root, q, ms
    d = getattr(out, "diagnostics", None)
    if isinstance(d, Mapping) and d:
        diag = rec.diagnostics[i] = dict(d)

        def get(key: str) -> Any:
            return diag[key] if key in diag else getattr(out, key, None)
    else:
        def get(key: str) -> Any:
            return getattr(out, key, None)

    closest = get("closest_object")
    rec.closest_object[i] = str(closest) if closest else None
    flags = get("flags") or ()
    rec.flags[i] = (flags,) if isinstance(flags, str) else \
        tuple(str(f) for f in flags) if flags else ()
    for name, row, shape in (("importance", rec.importance, (5,)),
                             ("targets_P", rec.targets_P, (5, 3)),
                             ("targets_O", rec.targets_O, (5, 3))):
        v = get(name)
        if v is not None and (type(v) is not np.ndarray  # noqa: E721 - the exact type
                              or v.dtype != np.float64):
            try:
                v = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                v = None
        row[i] = v if v is not None and v.shape == shape else np.nan
    return None


def _one_line(e: BaseException) -> str:
    msg = " ".join(str(e).split())
    return msg if msg else type(e).__name__


__all__ = ["FAULT_FLAGS", "FrameRecords", "MethodFrame", "MethodRun", "fault_exit_code",
           "run_method"]
