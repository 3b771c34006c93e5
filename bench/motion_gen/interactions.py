"""Interaction segments: sit, stand up, touch/lean on a top, a foot on a seat, idle (builder mixin).

Each blends pelvis, trunk, hand and foot targets with quintic (C2) profiles and starts and ends
at rest, so the joint trajectories are C1 across transitions. Hands rest a forearm radius above
a surface, a seated pelvis a pelvis-capsule radius above the seat.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from bench.errors import BenchError
from bench.motion_gen.builder import BodyState
from bench.motion_gen.labels import PELVIS_SEAT_CLEARANCE
from bench.motion_gen.locomotion import Locomotion
from bench.motion_gen.profiles import bump, left_of, smooth5
from bench.motion_gen.skeletons import ANKLE_HEIGHT
from mjcf_scenes.geometry import polygon_signed_distance


class Interactions(Locomotion):
    """Sit, stand, touch, lean, foot_on_seat and idle segments."""

    # -- interactions ------------------------------------------------------------------------
    def surface_z(self, obj: Any, xy: np.ndarray, z_top: float) -> float:
        """Height of the object's upper surface above ``xy`` (bisection on the signed distance)."""
        lo, hi = float(getattr(self.scene, "floor_z", 0.0)), z_top + 0.05
        col = np.array([[xy[0], xy[1], z] for z in np.linspace(hi, lo, 200)])
        d = obj.signed_distance(col)
        inside = np.nonzero(d <= 0)[0]
        if len(inside) == 0:
            return lo
        a, b = col[max(inside[0] - 1, 0), 2], col[inside[0], 2]
        for _ in range(30):
            m = 0.5 * (a + b)
            if obj.signed_distance(np.array([[xy[0], xy[1], m]]))[0] > 0:
                a = m
            else:
                b = m
        return 0.5 * (a + b)

    def _seat_frame(self, obj_name: str, k: int) -> tuple[Any, np.ndarray, np.ndarray]:
        """(seat object, seat centre (3,), unit xy direction a sitter faces (2,))."""
        obj = self._obj(obj_name, k, "seat")
        fwd = np.asarray(obj.seat_forward, float)
        return obj, np.asarray(obj.seat_center, float), fwd / np.linalg.norm(fwd)

    def sit(self, st: BodyState, obj_name: str, hold: float, k: int) -> BodyState:
        self._require_standing(st, k, "sit")
        c = self.cfg
        obj, seat, fwd = self._seat_frame(obj_name, k)
        h_sit = float(np.arctan2(fwd[1], fwd[0]))
        stand_xy = seat[:2] + fwd * c.seat_stand_dist
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-fwd)
        st = self.locomote(st, None, h_sit, c.walk, "turn")
        lat = left_of(h_sit)
        targets = np.zeros((2, 3))
        for s, sign in ((0, 1.0), (1, -1.0)):
            arm_xy = seat[:2] + lat * sign * 0.27
            z_arm = self.surface_z(obj, arm_xy, obj.top_z)
            if z_arm > seat[2] + 0.1 and z_arm < seat[2] + 0.35:  # an armrest
                targets[s] = (*arm_xy, z_arm + c.hand_clearance)
            else:
                p = seat[:2] + lat * sign * 0.2 + fwd * 0.08
                targets[s] = (*p, self.surface_z(obj, p, obj.top_z) + c.hand_clearance)
        z_seat = seat[2] + PELVIS_SEAT_CLEARANCE
        n = int(round(c.sit_time * self.fps)) + 1
        u = np.linspace(0, 1, n)
        S = smooth5(u)
        seg = self._static(st, n, "sit_down")
        seg.xy = st.xy + (seat[:2] - st.xy) * S[:, None]
        seg.z = st.z + (z_seat - st.z) * S
        seg.lean = c.seated_lean * S + 0.45 * bump(u)
        # heels up (feet rolled onto their toe edges): the knees rise, so the thighs clear the
        # seat's front edge (the probe's thigh capsules have radius 0.07 m)
        seg.foot_pitch = st.foot_pitch + (c.seated_heel_raise - st.foot_pitch) * S[:, None]
        w = smooth5((u - 0.35) / 0.55)
        seg.hand_w = np.stack([w, w], axis=1)
        seg.hand_world[:] = targets
        seg.contact = [[obj_name, obj_name, obj_name, "", ""] for _ in range(n)]
        st = self.push(st, seg)
        st = replace(st, seated_on=obj_name)
        if hold > 0:
            st = self.push(st, self._static(st, int(round(hold * self.fps)), "seated"))
        return st

    def stand(self, st: BodyState, k: int) -> BodyState:
        if not st.seated_on:
            raise BenchError(f"script action {k} (stand): the user is not seated")
        c = self.cfg
        obj = self.objects[st.seated_on]
        fwd = np.asarray(obj.seat_forward, float)
        fwd = fwd / np.linalg.norm(fwd)
        stand_xy = np.asarray(obj.seat_center, float)[:2] + fwd * c.seat_stand_dist
        n = int(round(c.sit_time * self.fps)) + 1
        u = np.linspace(0, 1, n)
        S = smooth5(u)
        seg = self._static(st, n, "stand_up")
        seg.xy = st.xy + (stand_xy - st.xy) * S[:, None]
        seg.z = st.z + (c.stand_height - st.z) * S
        seg.lean = st.lean * (1 - S) + 0.45 * bump(u)
        seg.foot_pitch = st.foot_pitch * (1 - S)[:, None]
        w = 1 - smooth5(u / 0.55)
        seg.hand_w = st.hand_w[None] * w[:, None]
        name = st.seated_on
        seg.contact = [[name, name, name, "", ""] for _ in range(n)]
        st = self.push(st, seg)
        st = replace(st, seated_on="", lean=0.0, hand_w=np.zeros(2), contact=("",) * 5,
                     foot_pitch=np.zeros(2))
        return st

    def _table_approach(self, st: BodyState, obj: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(stand xy, outward edge normal, edge point) on the footprint edge nearest to us."""
        fp = self.footprints[obj.name]
        a, b = fp, np.roll(fp, -1, axis=0)
        best = None
        for k in range(len(fp)):
            e = b[k] - a[k]
            ln = float(np.linalg.norm(e))
            if ln < 0.5:
                continue
            t = np.clip((st.xy - a[k]) @ e / ln**2, 0.3 / ln, 1 - 0.3 / ln)
            p = a[k] + t * e
            nrm = np.array([e[1], -e[0]]) / ln
            cand = p + nrm * self.cfg.table_stand_dist
            score = float(np.linalg.norm(cand - st.xy))
            others = [polygon_signed_distance(cand[None], f)[0] for n, f in self.footprints.items()
                      if n != obj.name]
            if others and min(others) < 0.45:
                continue
            if best is None or score < best[0]:
                best = (score, cand, nrm, p)
        if best is None:
            raise BenchError(f"object {obj.name!r}: no free edge to stand at")
        return best[1], best[2], best[3]

    def hands_on(self, st: BodyState, obj_name: str, hands: tuple[int, ...], hold: float,
                 k: int, action: str) -> BodyState:
        self._require_standing(st, k, action)
        c = self.cfg
        obj = self._obj(obj_name, k, "table")
        stand_xy, nrm, edge = self._table_approach(st, obj)
        h = float(np.arctan2(-nrm[1], -nrm[0]))
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-nrm)
        st = self.locomote(st, None, h, c.walk, "turn")
        lat = left_of(h)
        targets = np.zeros((2, 3))
        spread = 0.22 if len(hands) == 2 else 0.15
        for s, sign in ((0, 1.0), (1, -1.0)):
            p = edge - nrm * 0.06 + lat * sign * spread
            targets[s] = (*p, self.surface_z(obj, p, obj.top_z) + c.hand_clearance)
        lean = c.touch_lean + (0.08 if len(hands) == 2 else 0.0)
        nr = int(round(c.reach_time * self.fps)) + 1
        u = np.linspace(0, 1, nr)
        contact = ["", "", "", "", ""]
        for s in hands:
            contact[1 + s] = obj_name
        for phase in ("in", "hold", "out"):
            if phase == "hold":
                seg = self._static(st, int(round(hold * self.fps)), action)
                st = self.push(st, seg)
                continue
            S = smooth5(u) if phase == "in" else 1 - smooth5(u)
            seg = self._static(st, nr, action)
            seg.lean = lean * S
            seg.z = c.stand_height - 0.07 * S
            w = smooth5((u - 0.15) / 0.85) if phase == "in" else 1 - smooth5(u / 0.85)
            for s in hands:
                seg.hand_w[:, s] = w
            seg.hand_world[:] = targets
            seg.contact = [list(contact) for _ in range(nr)]
            st = self.push(st, seg)
        return replace(st, hand_w=np.zeros(2), contact=("",) * 5)

    def foot_on_seat(self, st: BodyState, obj_name: str, foot: int, hold: float, k: int) -> BodyState:
        self._require_standing(st, k, "foot_on_seat")
        c = self.cfg
        obj, seat, fwd = self._seat_frame(obj_name, k)
        h = float(np.arctan2(-fwd[1], -fwd[0]))
        stand_xy = seat[:2] + fwd * 0.58
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-fwd)
        st = self.locomote(st, None, h, c.walk, "turn")
        side = 1.0 if foot == 0 else -1.0
        p1 = seat[:2] + fwd * 0.1 + left_of(h) * side * 0.1
        z1 = self.surface_z(obj, p1, obj.top_z) + ANKLE_HEIGHT
        p0 = st.feet[foot].copy()
        nr = int(round(1.0 * self.fps)) + 1
        u = np.linspace(0, 1, nr)
        contact = ["", "", "", "", ""]
        contact[3 + foot] = obj_name
        for phase in ("up", "hold", "down"):
            if phase == "hold":
                st = self.push(st, self._static(st, int(round(hold * self.fps)), "foot_on_seat"))
                continue
            v = u if phase == "up" else 1 - u
            seg = self._static(st, nr, "foot_on_seat")
            g = smooth5((v - 0.2) / 0.6)
            zz = (p0[2] + (z1 + 0.08 - p0[2]) * smooth5(v / 0.5)
                  - 0.08 * smooth5((v - 0.6) / 0.4))
            seg.ankle[:, foot, :2] = p0[:2] + (p1 - p0[:2]) * g[:, None]
            seg.ankle[:, foot, 2] = zz
            seg.lean = 0.15 * smooth5(v)
            seg.z = c.stand_height - 0.03 * smooth5(v)
            seg.contact = [list(contact) for _ in range(nr)]
            st = self.push(st, seg)
        return replace(st, contact=("",) * 5)

    def idle(self, st: BodyState, duration: float) -> BodyState:
        n = max(2, int(round(duration * self.fps)))
        seg = self._static(st, n, "idle")
        tau = np.arange(n) / self.fps
        phase = self.rng.uniform(0, 2 * np.pi)
        win = np.sin(np.pi * tau / tau[-1]) ** 2
        seg.xy = st.xy + 0.012 * (win * np.sin(2 * np.pi * tau / 3.0 + phase))[:, None] * left_of(
            st.heading)
        seg.z = st.z - 0.004 * win * (1 - np.cos(2 * np.pi * tau / 4.0))
        return self.push(st, seg)

