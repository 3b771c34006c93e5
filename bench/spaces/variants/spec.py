"""Variant axes (size, yaw, seat raise, control points) and their errors; shared tolerances."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bench.errors import BenchError

FLOOR_CP_ATTACH_M = 0.15  # a cp.floor site this close to an object footprint belongs to it


OVERLAP_TOL_M = 0.005  # penetration between two objects beyond this makes a variant invalid


OUTSIDE_TOL_M = 0.01  # a footprint vertex this far outside the room makes a variant invalid


class VariantError(BenchError):
    """A requested variant would make an invalid scene (overlap, outside the room, unsupported)."""


@dataclass(frozen=True)
class VariantSpec:
    """One remote-space variant; all zeros is the local scene itself."""

    size: float = 0.0  # room size difference, fraction of the local room's linear size (Sec. 9.5)
    yaw_deg: float = 0.0  # object orientation difference in degrees (Sec. 9.5)
    object: str | None = None  # object the yaw/shift/height apply to; None = every object
    shift: tuple[float, float] = (0.0, 0.0)  # object displacement in metres
    height: float = 0.0  # object height difference, fraction of its height above the floor
    height_m: float = 0.0  # or: metres added to the object's top (converted to a fraction)
    cut_corner: tuple[int, float] | None = None  # (room vertex index, cut length in metres)
    cp_count: int | None = None  # keep this many of ``object``'s control points (Fig. 14)
    seat_raise_m: float = 0.0  # raise the chosen object's seat, stretching only below it

    def is_identity(self) -> bool:
        """True when the variant changes nothing (a cp subset changes both sides, not the room)."""
        return (self.size == 0 and self.yaw_deg == 0 and tuple(self.shift) == (0.0, 0.0)
                and self.height == 0 and self.height_m == 0 and self.cut_corner is None
                and self.seat_raise_m == 0)


def _fmt(v: np.ndarray | list[float]) -> str:
    return " ".join(format(float(x), ".17g") for x in np.ravel(v))


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
