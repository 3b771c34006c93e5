"""Segments and body state of the motion generator, and the builder base that strings them.

A clip is built as a list of ``Segment`` s (per-frame target channels of one action piece); the
``BodyState`` is the pose at the end of the last one. ``BuilderBase`` holds the scene, the
config and the segment list; locomotion (bench.motion_gen.locomotion) and interactions
(bench.motion_gen.interactions) add segments to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from bench.errors import BenchError
from bench.motion_gen.gait import GenConfig
from bench.motion_gen.pose import Poser
from bench.motion_gen.profiles import left_of
from bench.motion_gen.skeletons import ANKLE_HEIGHT
from bench.motion_gen.static_pose import StaticPoses


@dataclass
class Segment:
    """Per-frame channels of one segment (n frames); see PoseTargets for the meaning."""

    action: str
    xy: np.ndarray
    z: np.ndarray
    heading: np.ndarray
    lean: np.ndarray
    ankle: np.ndarray
    foot_yaw: np.ndarray
    hand_w: np.ndarray
    hand_world: np.ndarray
    contact: list[list[str]]  # (n, 5) intended contacts
    boundary: bool = True  # its first frame is a transition between actions
    foot_pitch: np.ndarray | None = None  # (n, 2) toe-down pitch about the sole's edge, rad
    swing_w: np.ndarray | None = None  # (n, 2) 0 foot held on a surface .. 1 mid-swing


@dataclass
class BodyState:
    xy: np.ndarray
    heading: float
    z: float
    lean: float
    feet: np.ndarray  # (2, 3) ankle positions
    foot_yaw: np.ndarray  # (2,)
    hand_w: np.ndarray  # (2,)
    hand_world: np.ndarray  # (2, 3)
    seated_on: str = ""
    contact: tuple[str, str, str, str, str] = ("", "", "", "", "")
    foot_pitch: np.ndarray = field(default_factory=lambda: np.zeros(2))


class BuilderBase:
    def __init__(self, scene: Any, cfg: GenConfig, fps: float, rng: np.random.Generator,
                 poser: Poser) -> None:
        self.scene, self.cfg, self.fps, self.rng, self.poser = scene, cfg, fps, rng, poser
        self.segs: list[Segment] = []
        self.objects = dict(scene.objects)
        self.footprints = {n: o.footprint() for n, o in self.objects.items()}
        self.room = np.asarray(scene.room) if getattr(scene, "room", None) is not None else None
        self._static_poses: StaticPoses | None = None

    # -- helpers -------------------------------------------------------------------------------
    def _obj(self, name: Any, k: int, kind: str) -> Any:
        if name not in self.objects:
            raise BenchError(f"script action {k}: no object {name!r} in scene "
                             f"{getattr(self.scene, 'name', '')} (objects: "
                             f"{', '.join(self.objects)})")
        obj = self.objects[name]
        if kind == "seat" and getattr(obj, "seat_center", None) is None:
            raise BenchError(f"script action {k}: object {name!r} has no seat")
        return obj

    def static_poses(self) -> StaticPoses:
        """The probe-checked static pose solver of this scene (built once)."""
        if self._static_poses is None:
            self._static_poses = StaticPoses(self.scene, self.poser)
        return self._static_poses

    def standing(self, xy: np.ndarray, heading: float) -> BodyState:
        c = self.cfg
        lat = left_of(heading)
        feet = np.array([[*(xy + lat * c.stance_half_width), ANKLE_HEIGHT],
                         [*(xy - lat * c.stance_half_width), ANKLE_HEIGHT]])
        return BodyState(np.array(xy, float), float(heading), c.stand_height, 0.0, feet,
                      np.array([heading, heading], float), np.zeros(2), np.zeros((2, 3)))

    def _static(self, st: BodyState, n: int, action: str) -> Segment:
        return Segment(action, np.repeat(st.xy[None], n, 0), np.full(n, st.z),
                    np.full(n, st.heading), np.full(n, st.lean), np.repeat(st.feet[None], n, 0),
                    np.repeat(st.foot_yaw[None], n, 0), np.repeat(st.hand_w[None], n, 0),
                    np.repeat(st.hand_world[None], n, 0), [list(st.contact) for _ in range(n)],
                    foot_pitch=np.repeat(st.foot_pitch[None], n, 0))

    def _end_state(self, st: BodyState, seg: Segment) -> BodyState:
        return replace(st, xy=seg.xy[-1].copy(), heading=float(seg.heading[-1]),
                       z=float(seg.z[-1]), lean=float(seg.lean[-1]), feet=seg.ankle[-1].copy(),
                       foot_yaw=seg.foot_yaw[-1].copy(), hand_w=seg.hand_w[-1].copy(),
                       hand_world=seg.hand_world[-1].copy(), contact=tuple(seg.contact[-1]),
                       foot_pitch=(np.zeros(2) if seg.foot_pitch is None
                                   else seg.foot_pitch[-1].copy()))

    def push(self, st: BodyState, seg: Segment) -> BodyState:
        self.segs.append(seg)
        return self._end_state(st, seg)

    def _require_standing(self, st: BodyState, k: int, what: str) -> None:
        if st.seated_on:
            raise BenchError(f"script action {k} ({what}): the user is seated on "
                             f"{st.seated_on!r}; add a 'stand' action first")


def concat_segments(segs: list[Segment]) -> tuple[dict[str, np.ndarray], list[str], list[list[str]],
                                          np.ndarray]:
    keys = ("xy", "z", "heading", "lean", "ankle", "foot_yaw", "hand_w", "hand_world")
    out = {k: np.concatenate([getattr(s, k) for s in segs]) for k in keys}
    out["foot_pitch"] = np.concatenate([np.zeros((len(s.z), 2)) if s.foot_pitch is None
                                        else s.foot_pitch for s in segs])
    out["swing_w"] = np.concatenate([np.zeros((len(s.z), 2)) if s.swing_w is None
                                     else s.swing_w for s in segs])
    actions = [s.action for s in segs for _ in range(len(s.z))]
    contact = [row for s in segs for row in s.contact]
    starts = np.cumsum([0] + [len(s.z) for s in segs[:-1]])
    return out, actions, contact, starts

