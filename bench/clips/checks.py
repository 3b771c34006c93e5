"""Is a loaded clip usable by the bench at all? Frame rate, duration, roots in metres.

The readers (adapter.motion.bvh/asf) accept any well-formed file; these checks refuse what
well-formed files can still say that no capture means: a ``Frame Time`` of 1e-9 s or 1000 s, a
clip too short to adapt and measure (a 2-frame clip "adapted" with contact recall 1.00 is a
number that means nothing), a root kilometres away in every frame (wrong units or garbage).
Each refusal is one :class:`ClipError` line naming the file (and its ``Frame Time`` line).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from adapter.motion.skeleton import Motion
from bench.errors import BenchError

#: frame time range (s) of a capture: 10 kHz to 1 Hz
FRAME_TIME_MIN_S, FRAME_TIME_MAX_S = 1e-4, 1.0
#: shortest clip (s) the bench adapts and measures: the metrics need steps and contacts, and
#: the 1-2 frame clips that pass otherwise score a perfect contact recall of nothing
MIN_DURATION_S = 0.5
#: a root coordinate beyond this (m) is no room position: wrong units or garbage
FAR_ROOT_M = 1000.0

MSG_FRAME_TIME = ("{path}: line {line}: Frame Time {dt:g} s is outside [{lo:g}, {hi:g}] s "
                  "(a capture rate of {fps:g} Hz)")
MSG_FPS = "{path}: frame rate {fps:g} Hz is outside [{lo:g}, {hi:g}] Hz"
MSG_TOO_SHORT = ("{path}: {n} frame(s) at {fps:g} fps = {dur:.3g} s of motion; at least "
                 "{min:g} s is needed to adapt and measure a clip")
MSG_FAR_ROOT = ("{path}: the root is beyond {far:g} m in every frame (frame {frame}: {value:.3g} "
                "m); expected a position in the room, in the file's units")


class ClipError(BenchError):
    """A clip that reads but cannot be a capture the bench can use."""


def frame_time_line(path: str | Path) -> int | None:
    """1-based line of the BVH ``Frame Time:`` header, or None (not a BVH, not found)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for i, ln in enumerate(f, start=1):
                if ln.lstrip().lower().startswith("frame time"):
                    return i
                if i > 100_000:
                    break
    except OSError:
        return None
    return None


def check_rate(motion: Motion, path: str | Path) -> None:
    """The clip's frame time is within [1e-4, 1] s, else :class:`ClipError`."""
    fps = float(motion.fps)
    if math.isfinite(fps) and 1.0 / FRAME_TIME_MAX_S <= fps <= 1.0 / FRAME_TIME_MIN_S:
        return
    line = frame_time_line(path) if str(path).lower().endswith(".bvh") else None
    if line is not None:
        raise ClipError(MSG_FRAME_TIME.format(path=path, line=line, dt=1.0 / fps if fps else
                                              math.inf, lo=FRAME_TIME_MIN_S,
                                              hi=FRAME_TIME_MAX_S, fps=fps))
    raise ClipError(MSG_FPS.format(path=path, fps=fps, lo=1.0 / FRAME_TIME_MAX_S,
                                   hi=1.0 / FRAME_TIME_MIN_S))


def check_duration(motion: Motion, path: str | Path, min_s: float = MIN_DURATION_S) -> None:
    """At least ``min_s`` seconds of frames (``len / fps``), else :class:`ClipError`."""
    n = len(motion)
    dur = n / float(motion.fps)
    if dur < min_s:
        raise ClipError(MSG_TOO_SHORT.format(path=path, n=n, fps=motion.fps, dur=dur, min=min_s))


def far_frames(motion: Motion, far_m: float = FAR_ROOT_M) -> np.ndarray:
    """(F,) mask of frames whose root has a coordinate beyond ``far_m`` (finite or not)."""
    root = np.asarray(motion.root_pos, dtype=float)
    with np.errstate(invalid="ignore"):
        return ~(np.abs(root) <= far_m).all(axis=1)


def check_roots(motion: Motion, path: str | Path, far_m: float = FAR_ROOT_M) -> None:
    """Some frame has its root within ``far_m`` of the origin, else :class:`ClipError` (single
    far frames are stream faults, held and flagged like NaN frames)."""
    root = np.asarray(motion.root_pos, dtype=float)
    finite = np.isfinite(root).all(axis=1)
    if not finite.any():
        return  # all frames NaN: the NaN hold reports that
    far = far_frames(motion, far_m)
    if far[finite].all():
        i = int(np.flatnonzero(finite)[0])
        raise ClipError(MSG_FAR_ROOT.format(path=path, far=far_m, frame=i,
                                            value=float(np.abs(root[i]).max())))


def check_clip(motion: Motion, path: str | Path, min_s: float = MIN_DURATION_S) -> None:
    """All the checks above, in the order a user would fix them."""
    check_rate(motion, path)
    check_roots(motion, path)
    check_duration(motion, path, min_s)
