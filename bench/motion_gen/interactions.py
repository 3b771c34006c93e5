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

    def _front_extent(self, obj: Any, seat: np.ndarray, fwd: np.ndarray) -> float:
        """How far (m) the object reaches in front of the seat centre (legs, solid base,
        seat edge), along ``fwd`` at a few heights up to just below the seat."""
        q = np.linspace(0.0, 1.2, 121)
        out = 0.0
        for z in (0.005, 0.05, 0.2, seat[2] - 0.03):
            P = np.column_stack([seat[0] + q * fwd[0], seat[1] + q * fwd[1], np.full_like(q, z)])
            inside = np.flatnonzero(obj.signed_distance(P) <= 0.0)
            if len(inside):
                out = max(out, float(q[inside[-1]]))
        return out

    NO_CONTACT = 0.03  # m, key joints not meant to touch keep this from the object
    def _seat_extent(self, obj: Any, seat: np.ndarray, d: np.ndarray) -> float:
        """How far (m) the seat surface reaches from its centre along the unit xy ``d``."""
        q = np.linspace(0.0, 0.6, 121)
        P = np.column_stack([seat[0] + q * d[0], seat[1] + q * d[1], np.full_like(q, seat[2] - 0.005)])
        inside = np.flatnonzero(obj.signed_distance(P) <= 0.0)
        return float(q[inside[-1]]) if len(inside) else 0.0

    SIT_OFFSET = (0.0, 0.05, 0.1, 0.15, -0.05)  # m, pelvis ahead of the seat centre
    SIT_FEET = (0.05, 0.15, 0.25, 0.35)  # m, feet in front of the seat's front
    SIT_LIFT = (0.0, 0.08, 0.16, 0.24, 0.32)  # m, feet off the floor (a high seat)
    SIT_PITCH = (0.35, 0.0)  # rad, heels raised
    SIT_LEAN = (0.25, 0.1, 0.4)  # rad

    def _sit_pose(self, obj: Any, seat: np.ndarray, fwd: np.ndarray, stand_dist: float,
                  what: str) -> tuple[float, np.ndarray, float, float, float, np.ndarray]:
        """(pelvis offset ahead of the seat centre, feet midpoint xy, feet lift, heel pitch,
        lean, hand targets (2, 3)) of the seated pose: the nominal one (pelvis on the seat
        centre, feet where the user stood, heels raised) if the probe finds the thighs and
        legs clear of the seat, else the cheapest clear one of a grid (pelvis further forward,
        feet placed or off the floor). BenchError naming ``what`` when none is clear."""
        c = self.cfg
        h = float(np.arctan2(fwd[1], fwd[0]))
        lat = left_of(h)
        front = self._front_extent(obj, seat, fwd)

        def hand_targets(o: float) -> np.ndarray:
            t = np.zeros((2, 3))
            for s, sign in ((0, 1.0), (1, -1.0)):
                arm_xy = seat[:2] + lat * sign * 0.27
                z_arm = self.surface_z(obj, arm_xy, obj.top_z)
                if seat[2] + 0.1 < z_arm < seat[2] + 0.35:  # an armrest
                    t[s] = (*arm_xy, z_arm + c.hand_clearance)
                else:  # on the seat beside the thigh, 2 cm in from its side
                    q = seat[:2] + lat * sign * min(0.2, side[s] - 0.02) + fwd * (0.08 + o)
                    t[s] = (*q, self.surface_z(obj, q, obj.top_z) + c.hand_clearance)
            return t

        side = [self._seat_extent(obj, seat, lat * sign) for sign in (1.0, -1.0)]

        grid = [(0.0, stand_dist, 0.0, c.seated_heel_raise, c.seated_lean)]
        if getattr(self.scene, "xml", None) is None:
            return (0.0, seat[:2] + fwd * stand_dist, 0.0, c.seated_heel_raise, c.seated_lean,
                    hand_targets(0.0))
        grid += [(o, front + f, li, pi, le) for o in self.SIT_OFFSET for f in self.SIT_FEET
                 for li in self.SIT_LIFT for pi in self.SIT_PITCH for le in self.SIT_LEAN
                 if o <= max(front - 0.12, 0.0)]
        sp = self.static_poses()
        r = self.poser.rig
        rest = {r.root} | sp.subtree(r.hand[0]) | sp.subtree(r.hand[1])

        def check(g: np.ndarray) -> np.ndarray:
            n = len(g)
            pelvis = seat[:2] + g[:, :1] * fwd
            feet = seat[:2] + g[:, 1:2] * fwd
            targets = np.stack([hand_targets(float(o)) for o in g[:, 0]])
            b = sp.batch(feet, np.full(n, h), pelvis,
                         np.full(n, seat[2] + PELVIS_SEAT_CLEARANCE), g[:, 4],
                         c.stance_half_width, ankle_z=ANKLE_HEIGHT + g[:, 2],
                         foot_pitch=np.repeat(g[:, 3:4], 2, axis=1), hand_world=targets,
                         hand_w=np.ones((n, 2)))
            hips = self.poser.hip_positions(b.pelvis, b.heading, b.lean)
            reach = (np.linalg.norm(hips - b.ankle, axis=-1)
                     <= c.reach_margin * self.poser.leg_length).all(axis=1)
            chk = sp.measure(b)
            kd = chk.key_dist[:, :, chk.object_names.index(obj.name)]
            on_seat = kd[:, 0] < 0.02
            feet_off = (kd[:, 3:5] >= self.NO_CONTACT).all(axis=1)  # no contact it would label
            return (reach & on_seat & feet_off & chk.clear(rest)
                    & (chk.depth <= 0.008).all(axis=1))

        g = np.array(grid)
        cost = (3.0 * g[:, 2] + 2.0 * np.abs(g[:, 0]) + 0.5 * np.abs(g[:, 1] - stand_dist)
                + 0.05 * (g[:, 3] == 0) + np.abs(g[:, 4] - c.seated_lean))
        cost[0] = -1.0
        i = sp.first_ok(g, cost, check)
        if i is None:
            raise BenchError(f"{what}: no seated pose on {obj.name!r} keeps the thighs and "
                             "legs out of it")
        feet = seat[:2] + g[:, 1:2] * fwd
        return (float(g[i, 0]), feet[i], float(g[i, 2]), float(g[i, 3]), float(g[i, 4]),
                hand_targets(float(g[i, 0])))

    def _stand_dist(self, obj: Any, seat: np.ndarray, fwd: np.ndarray) -> float:
        """Pelvis distance (m) in front of the seat centre to stand before sitting / after."""
        return max(self.cfg.seat_stand_dist, self._front_extent(obj, seat, fwd) + 0.30)

    def sit(self, st: BodyState, obj_name: str, hold: float, k: int) -> BodyState:
        self._require_standing(st, k, "sit")
        c = self.cfg
        obj, seat, fwd = self._seat_frame(obj_name, k)
        h_sit = float(np.arctan2(fwd[1], fwd[0]))
        stand_dist = self._stand_dist(obj, seat, fwd)
        what = f"script action {k} (sit {obj_name!r})"
        off, feet_xy, lift, pitch, lean, targets = self._sit_pose(obj, seat, fwd, stand_dist, what)
        stand_xy = seat[:2] + fwd * stand_dist
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-fwd,
                          what=f"{what}: walking to it")
        st = self.locomote(st, None, h_sit, c.walk, "turn")
        pelvis_xy = seat[:2] + fwd * off
        z_seat = seat[2] + PELVIS_SEAT_CLEARANCE
        n = int(round(c.sit_time * self.fps)) + 1
        u = np.linspace(0, 1, n)
        S = smooth5(u)
        seg = self._static(st, n, "sit_down")
        seg.xy = st.xy + (pelvis_xy - st.xy) * S[:, None]
        seg.z = st.z + (z_seat - st.z) * S
        seg.lean = lean * S + 0.45 * bump(u)
        # heels up (feet rolled onto their toe edges): the knees rise, so the thighs clear the
        # seat's front edge (the probe's thigh capsules have radius 0.07 m)
        seg.foot_pitch = st.foot_pitch + (pitch - st.foot_pitch) * S[:, None]
        self._move_feet(seg, st, self.standing(feet_xy, h_sit).feet + [0, 0, lift], u, 0.45)
        w = smooth5((u - 0.35) / 0.55)
        seg.hand_w = np.stack([w, w], axis=1)
        seg.hand_world[:] = targets
        seg.contact = [[obj_name, obj_name, obj_name, "", ""] for _ in range(n)]
        st = self.push(st, seg)
        st = replace(st, seated_on=obj_name)
        if hold > 0:
            st = self.push(st, self._static(st, int(round(hold * self.fps)), "seated"))
        return st

    @staticmethod
    def _move_feet(seg: Any, st: BodyState, feet: np.ndarray, u: np.ndarray, t0: float) -> None:
        """Ankles of ``seg`` from ``st.feet`` to ``feet`` (2, 3) over u in [t0, t0 + 0.5]: a
        small lift-and-place (3 cm up) while the body is carried by the seat."""
        for s in (0, 1):
            d = feet[s] - st.feet[s]
            if np.linalg.norm(d) < 0.005:
                continue
            g = smooth5((u - t0) / 0.5)
            seg.ankle[:, s] = st.feet[s] + g[:, None] * d
            seg.ankle[:, s, 2] += 0.03 * bump((u - t0) / 0.5)
            if seg.swing_w is None:
                seg.swing_w = np.zeros((len(u), 2))
            seg.swing_w[:, s] = 0.4 * bump((u - t0) / 0.5)

    def stand(self, st: BodyState, k: int) -> BodyState:
        if not st.seated_on:
            raise BenchError(f"script action {k} (stand): the user is not seated")
        c = self.cfg
        obj = self.objects[st.seated_on]
        fwd = np.asarray(obj.seat_forward, float)
        fwd = fwd / np.linalg.norm(fwd)
        seat = np.asarray(obj.seat_center, float)
        stand_xy = seat[:2] + fwd * self._stand_dist(obj, seat, fwd)
        n = int(round(c.sit_time * self.fps)) + 1
        u = np.linspace(0, 1, n)
        S = smooth5(u)
        seg = self._static(st, n, "stand_up")
        seg.xy = st.xy + (stand_xy - st.xy) * S[:, None]
        seg.z = st.z + (c.stand_height - st.z) * S
        seg.lean = st.lean * (1 - S) + 0.45 * bump(u)
        seg.foot_pitch = st.foot_pitch * (1 - S)[:, None]
        self._move_feet(seg, st, self.standing(stand_xy, float(np.arctan2(fwd[1], fwd[0]))).feet,
                        u, 0.0)
        w = 1 - smooth5(u / 0.55)
        seg.hand_w = st.hand_w[None] * w[:, None]
        name = st.seated_on
        seg.contact = [[name, name, name, "", ""] for _ in range(n)]
        st = self.push(st, seg)
        st = replace(st, seated_on="", lean=0.0, hand_w=np.zeros(2), contact=("",) * 5,
                     foot_pitch=np.zeros(2))
        return st

    def _table_approach(self, st: BodyState, obj: Any, what: str
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
            if self.room is not None and polygon_signed_distance(cand[None], self.room)[0] > -0.4:
                continue  # against a wall
            if best is None or score < best[0]:
                best = (score, cand, nrm, p)
        if best is None:
            raise BenchError(f"{what}: no free edge to stand at (every edge of {obj.name!r} "
                             "has furniture within 0.45 m or a wall within 0.4 m of the standing "
                             "spot)")
        return best[1], best[2], best[3]

    def _touch_targets(self, obj: Any, edge: np.ndarray, nrm: np.ndarray, h: float,
                       hands: tuple[int, ...]) -> np.ndarray:
        """(2, 3) wrist targets a forearm radius above the top, 6 cm in from the edge."""
        lat = left_of(h)
        targets = np.zeros((2, 3))
        spread = 0.22 if len(hands) == 2 else 0.15
        for s, sign in ((0, 1.0), (1, -1.0)):
            p = edge - nrm * 0.06 + lat * sign * spread
            targets[s] = (*p, self.surface_z(obj, p, obj.top_z) + self.cfg.hand_clearance)
        return targets

    TOUCH_DIST = (0.22, 0.28, 0.34, 0.40, 0.48)  # m, feet from the edge
    TOUCH_LEAN = (0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.2)  # rad
    TOUCH_DROP = (0.0, 0.03, 0.07, 0.12, 0.18, 0.25)  # m, pelvis lowered
    TOUCH_BACK = (0.0, 0.05, 0.1, 0.15)  # m, pelvis behind the feet (hips back)
    WALK_CLEAR = 0.14  # m, a neutral stance's legs from the furniture at the touch spot

    def _touch_pose(self, obj: Any, edge: np.ndarray, nrm: np.ndarray, hands: tuple[int, ...],
                    what: str) -> tuple[float, float, float, float, np.ndarray]:
        """(feet distance from the edge, lean, pelvis drop, pelvis back shift, hand targets):
        the nominal pose (cfg.table_stand_dist, cfg.touch_lean, 7 cm) if the probe finds it
        clear of the furniture with the hands on their targets, else the cheapest clear one
        of a grid (more lean, lower and further back hips, further away). BenchError naming
        ``what`` when none reaches."""
        c = self.cfg
        h = float(np.arctan2(-nrm[1], -nrm[0]))
        targets = self._touch_targets(obj, edge, nrm, h, hands)
        lean0 = c.touch_lean + (0.08 if len(hands) == 2 else 0.0)
        grid = [(c.table_stand_dist, lean0, 0.07, 0.0)]
        if getattr(self.scene, "xml", None) is None:  # no MJCF to probe: the nominal pose
            return (*grid[0], targets)
        grid += [(d, le, dr, bk) for d in self.TOUCH_DIST for le in self.TOUCH_LEAN
                 for dr in self.TOUCH_DROP for bk in self.TOUCH_BACK]
        sp = self.static_poses()
        arms = set().union(*(sp.arm_joints(s) for s in hands))
        fwd = -nrm
        pts = np.array([[*(q * fwd), z] for q in (0.0, 0.1, 0.2) for z in (0.05, 0.3, 0.55)])

        def check(g: np.ndarray) -> np.ndarray:
            n = len(g)
            hw = np.zeros((n, 2))
            hw[:, list(hands)] = 1.0
            feet = edge + g[:, :1] * nrm
            b = sp.batch(feet, np.full(n, h), feet + g[:, 3:4] * nrm, c.stand_height - g[:, 2],
                         g[:, 1], c.stance_half_width, hand_world=np.repeat(targets[None], n, 0),
                         hand_w=hw)
            hips = self.poser.hip_positions(b.pelvis, b.heading, b.lean)
            reach = (np.linalg.norm(hips - b.ankle, axis=-1)
                     <= c.reach_margin * self.poser.leg_length).all(axis=1)
            # walking up to it: the shins, knees and toes of a neutral stance keep WALK_CLEAR
            wp = np.concatenate([feet[:, None, :] + pts[None, :, :2],
                                 np.broadcast_to(pts[None, :, 2:], (n, len(pts), 1))], axis=2)
            walk_ok = obj.signed_distance(wp.reshape(-1, 3)).reshape(n, -1).min(axis=1) \
                >= self.WALK_CLEAR
            chk = sp.measure(b)
            kd = chk.key_dist[:, :, chk.object_names.index(obj.name)]
            idle = [k for k in range(5) if k - 1 not in hands]  # root, free hand, feet
            walk_ok &= (kd[:, idle] >= self.NO_CONTACT).all(axis=1)
            return (reach & walk_ok & chk.clear(arms) & (chk.hand_miss.max(axis=1) < 0.006)
                    & (chk.depth <= 0.008).all(axis=1))

        g = np.array(grid)
        cost = g[:, 1] + 2.0 * g[:, 2] + 1.5 * g[:, 3] + 0.8 * np.abs(g[:, 0] - 0.3)
        cost[0] = -1.0  # the nominal pose first
        i = sp.first_ok(g, cost, check)
        if i is None:
            raise BenchError(f"{what}: cannot reach the top of {obj.name!r} from its nearest "
                             f"free edge without the legs or trunk in the furniture")
        return (*grid[i], targets)

    def hands_on(self, st: BodyState, obj_name: str, hands: tuple[int, ...], hold: float,
                 k: int, action: str) -> BodyState:
        self._require_standing(st, k, action)
        c = self.cfg
        what = f"script action {k} ({action} {obj_name!r})"
        obj = self._obj(obj_name, k, "table")
        _, nrm, edge = self._table_approach(st, obj, what)
        dist, lean, drop, back, targets = self._touch_pose(obj, edge, nrm, hands, what)
        stand_xy = edge + nrm * dist
        h = float(np.arctan2(-nrm[1], -nrm[0]))
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-nrm,
                          what=f"{what}: walking to it")
        st = self.locomote(st, None, h, c.walk, "turn")
        nr = int(round(c.reach_time * self.fps)) + 1
        u = np.linspace(0, 1, nr)
        contact = ["", "", "", "", ""]
        for s in hands:
            contact[1 + s] = obj_name
        xy0 = st.xy.copy()
        for phase in ("in", "hold", "out"):
            if phase == "hold":
                seg = self._static(st, int(round(hold * self.fps)), action)
                st = self.push(st, seg)
                continue
            S = smooth5(u) if phase == "in" else 1 - smooth5(u)
            seg = self._static(st, nr, action)
            seg.lean = lean * S
            seg.z = c.stand_height - drop * S
            seg.xy = xy0 + (back * S)[:, None] * nrm
            w = smooth5((u - 0.15) / 0.85) if phase == "in" else 1 - smooth5(u / 0.85)
            for s in hands:
                seg.hand_w[:, s] = w
            # the hand comes over the edge from above and outside (hand = (1 - w) free +
            # w (target + lift (1 - w)): up to a quarter of the lift at w = 0.5)
            lift = np.array([*(0.15 * nrm), 0.3])
            seg.hand_world[:] = targets[None] + (1 - w)[:, None, None] * lift
            seg.contact = [list(contact) for _ in range(nr)]
            st = self.push(st, seg)
        return replace(st, hand_w=np.zeros(2), contact=("",) * 5)

    def foot_on_seat(self, st: BodyState, obj_name: str, foot: int, hold: float, k: int) -> BodyState:
        self._require_standing(st, k, "foot_on_seat")
        c = self.cfg
        obj, seat, fwd = self._seat_frame(obj_name, k)
        h = float(np.arctan2(-fwd[1], -fwd[0]))
        stand_xy = seat[:2] + fwd * 0.58
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-fwd,
                          what=f"script action {k} (foot_on_seat {obj_name!r}): walking to it")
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

