"""What a fitted scene is made of: the fitting settings, box geoms, fitted objects, contacts, the result."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adapter.motion.roles import KEY_JOINTS
from adapter.motion.skeleton import Motion
from bench.clips.signals import smoothed_speed
from bench.motion_gen.labels import Labels


@dataclass(frozen=True)
class FitConfig:
    """Detection thresholds and furniture sizes (conventions of this bench, not the paper's)."""

    stance_speed: float = 0.3  # m/s, smoothed foot point speed below which it may be planted
    min_stance_s: float = 0.1
    foot_clearance: float = 0.02  # joint centres / End Sites sit this far above the ground
    raised_min: float = 0.10  # m, a stance this much above the floor stands on something
    hand_speed: float = 0.1  # m/s
    min_hand_s: float = 0.5
    hand_z: tuple[float, float] = (0.45, 1.3)  # m, surface heights a hand can rest on
    hand_reach_min: float = 0.2  # m, hand this far ahead of the pelvis (not a hanging arm)
    sit_ratio: float = 0.7  # pelvis below this fraction of its standing height ...
    sit_speed: float = 0.3  # ... and slower than this (m/s) = sitting
    min_sit_s: float = 0.3
    clearance: float = 0.35  # m, walking obstacles from the pelvis path
    obstacle_size: tuple[float, float, float] = (0.6, 0.6, 1.0)
    min_path: float = 1.5  # m of root travel for walking obstacles
    margin: float = 0.08  # m, furniture extends this beyond the contact points
    penetration_tol: float = 0.008  # m, body volume allowed this deep inside fitted furniture
    volume_gap: float = 0.004  # m, a fitted table top / seat below the resting body volume
    cushion_sink: float = 0.005  # m, body coming down onto a seat may sink this far into it
    room_margin: float = 1.0
    remote_scale: float = 1.1


@dataclass(frozen=True)
class BoxGeom:
    """A box geom in its object's frame: name suffix, centre (3,), half sizes (3,)."""

    name: str
    pos: np.ndarray
    half: np.ndarray


@dataclass
class FittedObject:
    """A fitted piece of furniture: world xy centre, yaw (rad), kind, box geoms (object frame)."""

    name: str
    kind: str
    center: np.ndarray  # (2,)
    yaw: float
    geoms: list[BoxGeom]
    cps: list[np.ndarray] = field(default_factory=list)  # object-frame control points

    def rot(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def signed_distance(self, P: np.ndarray) -> np.ndarray:
        """Exact signed distance (M,) of world points to the union of the boxes."""
        R = self.rot()
        q0 = (P - np.array([*self.center, 0.0])) @ R  # object frame
        out = np.full(len(P), np.inf)
        for g in self.geoms:
            q = np.abs(q0 - g.pos) - g.half
            d = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
            out = np.minimum(out, d)
        return out

    def footprint(self) -> np.ndarray:
        """(4, 2) world xy corners of the bounding rectangle (CCW)."""
        lo = np.min([g.pos[:2] - g.half[:2] for g in self.geoms], axis=0)
        hi = np.max([g.pos[:2] + g.half[:2] for g in self.geoms], axis=0)
        c = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        return self.center + c @ self.rot()[:2, :2].T

    @property
    def top_z(self) -> float:
        return float(max(g.pos[2] + g.half[2] for g in self.geoms))


@dataclass(frozen=True)
class Contact:
    """A detected sustained contact of key joint ``joint`` over frames start..end (inclusive)."""

    kind: str  # "foot" | "hand" | "seat"
    joint: str  # one of KEY_JOINTS
    start: int
    end: int
    height: float  # m above the floor: lowest contact point (foot, hand) or the pelvis (seat)
    points: np.ndarray  # (K, 2) xy of the contact points
    obj: str = ""


@dataclass
class FitResult:
    """The grounded clip, the applied floor shift (m), contacts and fitted furniture."""

    motion: Motion
    floor_shift: float
    contacts: list[Contact]
    objects: list[FittedObject]
    obstacle_clearance: float | None = None  # m, set when walking obstacles were placed
    notes: list[str] = field(default_factory=list)
    checked: np.ndarray | None = None  # (F,) frames checked for penetration (not around jumps)

    def labels(self) -> Labels:
        """Per-frame labels: contacts from the fit; action sit/step_up/touch/walk/idle."""
        F = len(self.motion)
        cont = [["", "", "", "", ""] for _ in range(F)]
        act = np.where(smoothed_speed(self.motion.root_pos[:, None], self.motion.fps)[:, 0] > 0.3,
                       "walk", "idle").astype(object)
        names = {"seat": "sit", "foot": "step_up", "hand": "touch"}
        for c in self.contacts:
            if not c.obj:
                continue
            k = KEY_JOINTS.index(c.joint)
            for f in range(c.start, c.end + 1):
                cont[f][k] = c.obj
            act[c.start:c.end + 1] = names[c.kind]
        return Labels(self.motion.fps, tuple(str(a) for a in act),
                      tuple(tuple(r) for r in cont))
