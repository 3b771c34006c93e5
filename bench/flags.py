"""Value types of the command-line flags: numbers checked for finiteness and range at parse time.

argparse reports a bad value as one line naming the flag (``argument --fps: expected a finite
number in [1, 10000], got 'nan'``); the texts are the constants below, which the tests assert.
The ranges are the ones a user can mean: a frame rate of 0 or NaN, a 0.5 mm sampling grid
(gigabytes), a seed numpy refuses, a video 100,000 pixels wide are mistakes, not requests.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable

MSG_NUMBER = "expected a finite number{bounds}, got {value!r}"
MSG_INTEGER = "expected a whole number{bounds}, got {value!r}"
MSG_CHOICES = "expected a comma list of {choices}, got {value!r}"

#: frame rates (Hz) a clip, a resampling or a generated motion may have: frame time in
#: [1e-4, 1] s, the BVH ``Frame Time`` range the readers accept
FPS_MIN, FPS_MAX = 1.0, 10_000.0
#: video frame rates of ``render`` (Hz)
VIDEO_FPS_MAX = 240.0
#: pixels of one half of a rendered frame
PIXELS_MIN, PIXELS_MAX = 16, 4096


def _bounds(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    def g(v: float) -> str:
        return f"{v:g}" if isinstance(v, float) else str(v)

    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{g(lo)}, {g(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '>='} {g(lo)}"
    if hi is not None:
        return f" {'<' if hi_open else '<='} {g(hi)}"
    return ""


def number(lo: float | None = None, hi: float | None = None, lo_open: bool = False,
           hi_open: bool = False, allow_inf: bool = False) -> Callable[[str], float]:
    """An argparse ``type=`` for a finite float within the bounds (``*_open``: strict)."""
    bounds = _bounds(lo, hi, lo_open, hi_open)

    def parse(text: str) -> float:
        try:
            v = float(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(MSG_NUMBER.format(bounds=bounds, value=text)
                                             ) from None
        ok = not math.isnan(v) and (allow_inf or math.isfinite(v))
        if ok and lo is not None:
            ok = v > lo if lo_open else v >= lo
        if ok and hi is not None:
            ok = v < hi if hi_open else v <= hi
        if not ok:
            raise argparse.ArgumentTypeError(MSG_NUMBER.format(bounds=bounds, value=text))
        return v

    parse.__name__ = "number"
    return parse


def integer(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """An argparse ``type=`` for a whole number within [lo, hi]."""
    bounds = _bounds(lo, hi, False, False)

    def parse(text: str) -> int:
        try:
            v = int(text.strip())
        except (TypeError, ValueError, AttributeError):
            raise argparse.ArgumentTypeError(MSG_INTEGER.format(bounds=bounds, value=text)
                                             ) from None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(MSG_INTEGER.format(bounds=bounds, value=text))
        return v

    parse.__name__ = "integer"
    return parse


def choice_list(choices: tuple[str, ...]) -> Callable[[str], tuple[str, ...]]:
    """An argparse ``type=`` for a non-empty comma list of ``choices`` (no repeats)."""
    def parse(text: str) -> tuple[str, ...]:
        items = tuple(s.strip() for s in text.split(","))
        if (not items or any(s not in choices for s in items)
                or len(set(items)) != len(items)):
            raise argparse.ArgumentTypeError(MSG_CHOICES.format(choices=",".join(choices),
                                                                value=text))
        return items

    parse.__name__ = "list"
    return parse


fps = number(FPS_MIN, FPS_MAX)
positive = number(0.0, lo_open=True)
workers = integer(1, 256)


def add_workers(p: argparse.ArgumentParser) -> None:
    """``--workers K``: processes of a command that spreads work (sweep, corpus, suite, tune)."""
    p.add_argument("--workers", type=workers, default=None,
                   help=f"processes (default: all {os.cpu_count()} cores; 1 = in process)")


def add_backend(p: argparse.ArgumentParser) -> None:
    """``--backend local|ray`` and ``--ray-address`` of a command that runs sweep cells."""
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray tasks (optional extra)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="--backend ray: an existing cluster (default: RAY_ADDRESS, else a "
                   "private local instance with --workers CPUs)")


def add_force(p: argparse.ArgumentParser, what: str = "the files this command writes") -> None:
    """The ``--force`` flag of a command with outputs (bench.io's ownership rules)."""
    p.add_argument("--force", action="store_true",
                   help=f"write into a non-empty folder or over a file avatar-bench did not "
                   f"write; replaces only {what}, deletes nothing")
