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
from collections.abc import Mapping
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


@dataclass
class MethodRun:
    """A whole stream through one method: the avatar, per-frame records and the fault lines."""

    method: str
    avatar: Motion
    frames: list[MethodFrame]
    faults: list[str]
    fault_frames: int
    mapping: Any = None  # the method's ``.mapping`` (SpaceMapping-like) if it has one

    @property
    def time_ms(self) -> np.ndarray:
        return np.array([f.time_ms_total for f in self.frames])

    @property
    def cpu_ms(self) -> np.ndarray:
        """(F,) process CPU time of each step (ms): the method's own cost per frame."""
        return np.array([f.cpu_ms_total for f in self.frames])

    @property
    def targets_O(self) -> np.ndarray:
        return np.stack([f.targets_O for f in self.frames])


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
    root = np.empty((F, 3))
    rots = np.empty((F, J, 4))
    frames: list[MethodFrame] = []
    last: MethodFrame | None = None
    for i in range(F):
        if obj is None:
            rec = _held(last, J, "method_unavailable", 0.0)
            faults.add("method_unavailable", i, unavailable)
        else:
            frame = motion.frame(i)
            c0, t0 = time.process_time(), time.perf_counter()
            try:
                out = obj.step(frame)
                fault = None
            except Exception as e:  # noqa: BLE001 - held, flagged, the stream goes on
                out, fault = None, ("method_error", f"step raised {type(e).__name__}: "
                                                   f"{_one_line(e)}")
            ms = 1e3 * (time.perf_counter() - t0)
            cpu = 1e3 * (time.process_time() - c0)
            rec = None
            if fault is None:
                rec, fault = _record(out, J, ms)
            if fault is not None:
                faults.add(fault[0], i, fault[1])
                rec = _held(last, J, fault[0], ms)
            else:
                last = rec
            rec.cpu_ms_total = cpu
        root[i] = rec.root_pos
        rots[i] = rec.rotations
        rec.root_pos, rec.rotations = root[i], rots[i]  # views: no second copy of the pose
        frames.append(rec)
    avatar = Motion(motion.skeleton, motion.fps, root, rots,
                    source=f"avatar<{motion.source}> ({ref.name})")
    return MethodRun(ref.name, avatar, frames, faults.lines(), faults.total,
                     getattr(obj, "mapping", None))


def fault_exit_code(faults: list[str]) -> int:
    """Exit code of a command after runs with these fault lines: 2 if a method never gave a
    frame (it cannot be imported or built), else 0 (faulty frames were held and flagged)."""
    return 2 if any("'method_unavailable'" in line for line in faults) else 0


def _record(out: Any, J: int, ms: float) -> tuple[MethodFrame | None, tuple[str, str] | None]:
    """The bench's record of a step result, or (None, (flag, message)) if it breaks the protocol.

    The pose arrays are not copied (the stream copies them into its (F, 3) / (F, J, 4) arrays
    at once); float arrays of the right shapes pass through the fast screens below."""
    try:
        root = np.asarray(out.root_pos, dtype=float)
        q = np.asarray(out.rotations, dtype=float)
    except AttributeError:
        return None, ("bad_output", f"step returned {type(out).__name__} without .root_pos and "
                                    ".rotations")
    except (TypeError, ValueError) as e:
        return None, ("bad_output", f"root_pos/rotations are not numeric arrays ({_one_line(e)})")
    if root.shape != (3,) or q.shape != (J, 4):
        return None, ("bad_output", f"root_pos shape {root.shape}, rotations shape {q.shape}; "
                                    f"expected (3,) and ({J}, 4)")
    # fast screen first (squared norms strictly near 1 are finite; a NaN/inf in root_pos makes
    # its sum non-finite), the exact checks only when it fails: the same verdicts
    n2 = np.einsum("ij,ij->i", q, q)
    if not (_N2_LO < n2.min() and n2.max() < _N2_HI and math.isfinite(float(root.sum()))):
        if not (np.isfinite(root).all() and np.isfinite(q).all()):
            bad = "root_pos" if not np.isfinite(root).all() else "rotations"
            return None, ("nonfinite_output", f"non-finite values in {bad}")
        norm = np.linalg.norm(q, axis=1)
        worst = int(np.argmax(np.abs(norm - 1.0)))
        if abs(norm[worst] - 1.0) > UNIT_QUAT_TOL:
            return None, ("bad_output", f"rotations[{worst}] is not a unit quaternion (norm "
                                        f"{norm[worst]:.3g})")
    d = getattr(out, "diagnostics", None)
    if isinstance(d, Mapping) and d:
        diag = dict(d)

        def get(key: str) -> Any:
            return diag[key] if key in diag else getattr(out, key, None)
    else:
        diag = {}

        def get(key: str) -> Any:
            return getattr(out, key, None)

    closest = get("closest_object")
    flags = get("flags") or ()
    if isinstance(flags, str):
        flags = (flags,)
    elif flags:
        flags = tuple(str(f) for f in flags)
    rec = MethodFrame(root, q, str(closest) if closest else None,
                      _array(get("importance"), (5,)), _array(get("targets_P"), (5, 3)),
                      _array(get("targets_O"), (5, 3)), flags, ms, diag)
    return rec, None


def _array(v: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``v`` as a float array of ``shape``, NaN if absent or of another shape."""
    if type(v) is np.ndarray and v.dtype == np.float64:  # noqa: E721 - the common case, exact
        return v if v.shape == shape else np.full(shape, np.nan)
    if v is None:
        return np.full(shape, np.nan)
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return np.full(shape, np.nan)
    return a if a.shape == shape else np.full(shape, np.nan)


def _held(last: MethodFrame | None, J: int, fault: str, ms: float) -> MethodFrame:
    """The last good pose (the rest pose at the origin before any), flagged."""
    if last is None:
        q = np.zeros((J, 4))
        q[:, 0] = 1.0
        return MethodFrame(np.zeros(3), q, flags=(fault, "held", "no_good_frame"),
                           time_ms_total=ms)
    return MethodFrame(last.root_pos.copy(), last.rotations.copy(), last.closest_object,
                       last.importance.copy(), flags=(fault, "held"), time_ms_total=ms)


def _one_line(e: BaseException) -> str:
    msg = " ".join(str(e).split())
    return msg if msg else type(e).__name__


__all__ = ["FAULT_FLAGS", "MethodFrame", "MethodRun", "fault_exit_code", "run_method"]
