"""Per-frame ground-truth labels of a clip: the action and each key joint's contact object.

CSV columns: frame, time, action, root, lhand, rhand, lfoot, rfoot; a contact cell holds the
object name ('' when the joint touches nothing; floor contacts are not labelled).

Geometry behind a label (what "in contact" means, checked by the generator and the tests): the
key joint's body as the MuJoCo probe models it (bench.probe.probe / bench.probe.avatar_model: the pelvis
capsules, the hand capsule, the foot boxes) is within CONTACT_TOL = 2 cm of the object's surface
(the probe's contact definition, so labels and the probe's geometric contacts agree). Without an
MJCF scene the generator falls back to joint-centre distances:
- hand: the hand (wrist) joint is within 2 cm of the object's surface (signed distance);
- foot: the lowest sole point (heel or toe tip, see bench.motion_gen.skeletons) minus the sole radius
  is within 2 cm of the surface;
- root: pelvis on a seat: |pelvis height above the seat top - PELVIS_SEAT_CLEARANCE| < 2 cm,
  with the pelvis over the seat.
PELVIS_SEAT_CLEARANCE = 0.135 m is the sitting pelvis joint height above the seat surface: the
probe's pelvis capsules (BodyShape radius 0.08 m around the hip joints 0.05 m below the pelvis
joint) rest on the seat with 5 mm to spare, touching it without sinking into it.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adapter.motion.roles import KEY_JOINTS
from bench.errors import BenchError
from bench.io import read_text

COLUMNS = ("frame", "time", "action") + KEY_JOINTS
CONTACT_TOL = 0.02  # m
PELVIS_SEAT_CLEARANCE = 0.135  # m (pelvis capsule 0.08 + hip joint drop 0.05 + 5 mm)


@dataclass(frozen=True, eq=False)
class Labels:
    """``actions`` (F,) names and ``contacts`` (F, 5) object names in KEY_JOINTS order."""

    fps: float
    actions: tuple[str, ...]
    contacts: tuple[tuple[str, str, str, str, str], ...]

    def __post_init__(self) -> None:
        if len(self.actions) != len(self.contacts):
            raise BenchError(f"labels: {len(self.actions)} actions but "
                             f"{len(self.contacts)} contact rows")

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def times(self) -> np.ndarray:
        return np.arange(len(self)) / self.fps

    def contact(self, joint: str) -> np.ndarray:
        """Object names (F,) for one key joint ('root', 'lhand', ...)."""
        k = KEY_JOINTS.index(joint)
        return np.array([row[k] for row in self.contacts], dtype=object)

    def in_contact(self, joint: str, obj: str | None = None) -> np.ndarray:
        """Boolean (F,): joint in contact (with ``obj`` if given)."""
        c = self.contact(joint)
        return (c != "") if obj is None else (c == obj)

    def slice(self, start: int = 0, stop: int | None = None, step: int = 1) -> Labels:
        s = slice(start, stop, step)
        return Labels(self.fps / step, self.actions[s], self.contacts[s])

    def write_csv(self, path: str | Path) -> None:
        """Write the CSV (columns COLUMNS, time in s with 6 decimals)."""
        with open(path, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(COLUMNS)
            for i, (a, c) in enumerate(zip(self.actions, self.contacts, strict=True)):
                w.writerow([i, f"{i / self.fps:.6f}", a, *c])


def read_labels(path: str | Path) -> Labels:
    """Read a labels CSV written by ``Labels.write_csv``; the frame rate comes from the times."""
    path = Path(path)
    rows = list(csv.reader(io.StringIO(read_text(path, "labels CSV file"), newline="")))
    if not rows or tuple(rows[0]) != COLUMNS:
        raise BenchError(f"{path}:1: expected header {','.join(COLUMNS)}")
    actions, contacts, times = [], [], []
    for ln, r in enumerate(rows[1:], start=2):
        if len(r) != len(COLUMNS):
            raise BenchError(f"{path}:{ln}: expected {len(COLUMNS)} columns, got {len(r)}")
        if r[0].strip() != str(ln - 2):
            raise BenchError(f"{path}:{ln}: frame {r[0]!r} out of order (expected {ln - 2})")
        try:
            t = float(r[1])
        except ValueError:
            t = math.nan
        if not (math.isfinite(t) and (not times or t > times[-1])):
            raise BenchError(f"{path}:{ln}: time {r[1]!r} is not a finite time after the "
                             "previous row's")
        times.append(t)
        actions.append(r[2])
        contacts.append(tuple(r[3:8]))
    fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 120.0
    return Labels(round(fps, 6), tuple(actions), tuple(contacts))
