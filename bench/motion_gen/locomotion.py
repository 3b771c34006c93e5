"""Locomotion segments: footsteps along a planned path, turning on the spot (builder mixin).

Each foot is planted (fixed, flat) or swinging on a smooth arc (quintic horizontal progress,
lift first and land last so a foot low over the floor does not slide); feet roll over their toe
edge before toe-off and land on the heel. The pelvis follows the path with a speed ramp at both
ends, a vertical bob and a lean that grow with speed, and slows in curves.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from bench.errors import BenchError
from bench.motion_gen.builder import BodyState, BuilderBase, Segment
from bench.motion_gen.gait import STEP_IN_PLACE, T_FLAT, Gait
from bench.motion_gen.path import plan_path, smooth_polyline
from bench.motion_gen.profiles import left_of, smooth5, wrap
from bench.motion_gen.skeletons import ANKLE_HEIGHT
from mjcf_scenes.geometry import polygon_signed_distance


class Locomotion(BuilderBase):
    """Walk, run and turn segments."""

    def locomote(self, st: BodyState, path: np.ndarray | None, heading_end: float | None,
                 gait: Gait, action: str, corner: float = 0.35) -> BodyState:
        """Walk/run along ``path`` (N, 2) from the current position (corners rounded over
        ``corner`` m), or turn on the spot."""
        c, fps = self.cfg, self.fps
        jit = 1.0 + 0.03 * self.rng.uniform(-1, 1)
        gait = replace(gait, cadence=gait.cadence * jit)
        if path is not None:
            xy_p, s_p = smooth_polyline(np.vstack([st.xy, path]), corner)
        if path is not None and s_p[-1] > 0.02:
            d = np.gradient(xy_p, axis=0)
            tang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            v = gait.speed
            # slow down in curves: arc length is weighted by w >= 1 where the lateral
            # acceleration v^2 kappa would exceed c.lateral_acc; the time profile runs on the
            # weighted length (sigma), so the speed is v / w there
            ds = np.gradient(s_p)
            kappa = np.abs(np.gradient(tang)) / np.maximum(ds, 1e-9)
            w = np.maximum(1.0, v * np.sqrt(kappa / c.lateral_acc))
            w = gaussian_filter1d(w, 0.25 / max(float(ds.mean()), 1e-6), mode="nearest")
            sig_p = np.concatenate([[0.0], np.cumsum((w[1:] + w[:-1]) / 2 * np.diff(s_p))])
            L = float(sig_p[-1])
            Tm = L / v + gait.ramp
        else:
            L = 0.0
            h1 = st.heading if heading_end is None else heading_end
            dh = float(wrap(h1 - st.heading))
            if abs(dh) < 1e-3:
                return st
            Tm = max(0.6, abs(dh) / c.turn_rate + 0.15)
            gait = STEP_IN_PLACE
        n_max = int(np.ceil((Tm + 4.0 / gait.cadence + 1.0) * fps))
        tau = np.arange(n_max) / fps
        if L > 0:
            Tr = gait.ramp
            vel = smooth5(tau / Tr) - smooth5((tau - (Tm - Tr)) / Tr)
            s = np.concatenate([[0.0], np.cumsum((vel[1:] + vel[:-1]) / 2)]) / fps
            s = np.minimum(s * L / s[np.searchsorted(tau, Tm)], L)
            ramp = vel / max(vel.max(), 1e-9)
            s = np.interp(s, sig_p, s_p)  # weighted length -> arc length
            xy = np.stack([np.interp(s, s_p, xy_p[:, 0]), np.interp(s, s_p, xy_p[:, 1])], axis=1)
            h_path = np.interp(s, s_p, tang)
            Th = min(0.8, Tm / 2)
            d0 = float(wrap(st.heading - tang[0]))
            d1 = 0.0 if heading_end is None else float(wrap(heading_end - tang[-1]))
            heading = (h_path + d0 * (1 - smooth5(tau / Th))
                       + d1 * smooth5((tau - (Tm - Th)) / Th))
            heading = st.heading + np.concatenate([[0.0], np.cumsum(wrap(np.diff(heading)))])
        else:
            ramp = np.zeros(n_max)
            xy = np.repeat(st.xy[None], n_max, 0)
            heading = st.heading + dh * smooth5(tau / Tm)

        T = 1.0 / gait.cadence
        D = 2 * T * gait.duty
        Tsw = 2 * T - D
        lat = np.array([1.0, -1.0]) * c.stance_half_width

        def target(f: int, tc: float) -> tuple[np.ndarray, float]:
            i = min(int(round(tc * fps)), n_max - 1)
            return xy[i] + lat[f] * left_of(heading[i]), float(heading[i])

        cur_p = st.feet[:, :2].copy()
        cur_y = st.foot_yaw.copy()
        swings: list[list[tuple[float, float, np.ndarray, np.ndarray, float, float]]] = [[], []]
        lead = 1 if (L == 0 and dh < 0) else 0
        done = [False, False]
        t_lift, last_b, i = 0.1, 0.0, 0
        while not all(done) and i < 1000:
            f = (lead + i) % 2
            a = t_lift + i * T
            b = a + Tsw
            i += 1
            if done[f]:
                continue
            tc = b + gait.plant * D
            p1, y1 = target(f, min(tc, Tm))
            y1 = cur_y[f] + float(wrap(y1 - cur_y[f]))
            if np.linalg.norm(p1 - cur_p[f]) > 0.01 or abs(y1 - cur_y[f]) > 0.05:
                swings[f].append((a, b, cur_p[f].copy(), p1, cur_y[f], y1))
                cur_p[f], cur_y[f] = p1, y1
                last_b = max(last_b, b)
            if tc >= Tm:
                done[f] = True
        n = int(np.ceil((max(Tm, last_b) + 0.15) * fps)) + 1
        tau, xy, heading, ramp = tau[:n], xy[:n], heading[:n], ramp[:n]
        ankle = np.repeat(st.feet[None], n, 0)
        foot_yaw = np.repeat(st.foot_yaw[None], n, 0)
        for f in (0, 1):
            for a, b, p0, p1, y0, y1 in swings[f]:
                u = (tau - a) / (b - a)
                m = (u >= 0) & (u < 1)
                g = smooth5((u[m] - gait.swing_lag) / (1 - 2 * gait.swing_lag))
                ankle[m, f, :2] = p0 + (p1 - p0) * g[:, None]
                ankle[m, f, 2] = ANKLE_HEIGHT + gait.swing_height * (
                    smooth5(u[m] / gait.rise) * smooth5((1 - u[m]) / gait.rise))
                foot_yaw[m, f] = y0 + (y1 - y0) * g
                after = u >= 1
                ankle[after, f] = (*p1, ANKLE_HEIGHT)
                foot_yaw[after, f] = y1
        pitch = self._roll(swings, tau, gait, D, Tsw)
        swing_w = np.zeros((n, 2))
        for f in (0, 1):
            for a, b, *_ in swings[f]:
                u = (tau - a) / (b - a)
                m = (u > 0) & (u < 1)
                swing_w[m, f] = smooth5(u[m] / 0.3) * smooth5((1 - u[m]) / 0.2)
        t_mid = t_lift + Tsw + D / 2
        z = (c.stand_height - gait.height_drop * ramp
             + gait.bob * ramp * np.cos(2 * np.pi * (tau - t_mid) / T))
        lean = gait.lean * ramp
        seg = Segment(action, xy, z, heading, lean, ankle, foot_yaw, np.zeros((n, 2)),
                   np.zeros((n, 2, 3)), [[""] * 5 for _ in range(n)], foot_pitch=pitch,
                   swing_w=swing_w)
        return self.push(st, seg)

    @staticmethod
    def _roll(swings: list[list[tuple[float, float, np.ndarray, np.ndarray, float, float]]],
              tau: np.ndarray, gait: Gait, D: float, Tsw: float) -> np.ndarray:
        """Foot pitch (n, 2): heel-off (the foot rolls over its toe edge in the last
        ``roll_time`` of the stance, up to ``heel_off`` at toe-off), unrolling in the first 45 %
        of the swing; toe up to ``heel_strike`` over the last 40 % of the swing, rolling flat on
        the heel in the first ``T_FLAT`` s of the stance. The rolled edge stays put (skeletons
        TOE_PIVOT / HEEL_PIVOT), so the planted point never slides."""
        pitch = np.zeros((len(tau), 2))
        t_roll = gait.roll_time * D
        for f in (0, 1):
            prev_land = -np.inf
            for a, b, *_ in swings[f]:
                ho = gait.heel_off if a - max(prev_land, 0.0) > 0.6 * t_roll + T_FLAT else 0.0
                t0 = max(a - t_roll, prev_land + T_FLAT, 0.0)
                if ho > 0 and a > t0:
                    m = (tau >= t0) & (tau < a)
                    pitch[m, f] += ho * smooth5((tau[m] - t0) / (a - t0))
                u = (tau - a) / (b - a)
                m = (u >= 0) & (u < 1)
                pitch[m, f] += (ho * (1 - smooth5(u[m] / 0.45))
                                - gait.heel_strike * smooth5((u[m] - 0.6) / 0.4))
                m = (tau >= b) & (tau < b + T_FLAT)
                pitch[m, f] -= gait.heel_strike * (1 - smooth5((tau[m] - b) / T_FLAT))
                prev_land = b
        return pitch

    PLAN_CLEARANCES = (0.45, 0.55, 0.38, 0.32)  # m, footprints grown by (first = cfg's)
    CORNERS = (0.35, 0.2, 0.1)  # m, corner rounding tried per clearance
    APPROACH = (0.6, 0.45, 0.3)  # m, straight final approach lengths tried

    def _path_conflict(self, xy_s: np.ndarray, what: str) -> BenchError | None:
        """Why a smoothed path ``xy_s`` (N, 2) is not walkable, or None: the whole body (arms
        and swinging feet, cfg.body_radius) keeps clear of every footprint, except within
        0.75 m of the path's ends, where it may come as close as the end itself (leaving a
        seat, arriving at a top), and 0.15 m from the walls."""
        r = self.cfg.body_radius
        ends = (np.linalg.norm(xy_s - xy_s[0], axis=1) < 0.75,
                np.linalg.norm(xy_s - xy_s[-1], axis=1) < 0.75)
        for name, fp in self.footprints.items():
            d = polygon_signed_distance(xy_s, fp)
            allowed = np.full(len(d), r)
            for near, d_end in zip(ends, (d[0], d[-1]), strict=True):
                allowed = np.where(near, np.minimum(allowed, d_end - 0.03), allowed)
            if (d < allowed).any():
                j = int(np.argmax(allowed - d))
                return BenchError(f"{what}: the path passes {max(d[j], 0):.2f} m from {name!r} "
                                  f"at {np.round(xy_s[j], 2).tolist()} (< body clearance {r} m)")
        if self.room is not None and (polygon_signed_distance(xy_s, self.room) > -0.15).any():
            return BenchError(f"{what}: the path leaves the room (or comes within 0.15 m of a "
                              "wall)")
        return None

    def _step_out(self, p: np.ndarray, r: float) -> np.ndarray | None:
        """A point straight away from the furniture nearest to ``p`` (closer than ``r``) where
        the body has ``r`` of room (leaving a seat or a top before planning around), or None
        when ``p`` is clear or the way out is blocked."""
        if not self.footprints:
            return None
        d = {n: float(polygon_signed_distance(p[None], fp)[0]) for n, fp in self.footprints.items()}
        name = min(d, key=d.get)
        if d[name] >= r:
            return None
        fp = self.footprints[name]
        e = 1e-4
        dd = polygon_signed_distance(p + np.array([[e, 0], [-e, 0], [0, e], [0, -e]]), fp)
        g = np.array([dd[0] - dd[1], dd[2] - dd[3]])
        if np.linalg.norm(g) < 1e-9:
            return None
        q = p + g / np.linalg.norm(g) * (r + 0.03 - d[name])
        others = [float(polygon_signed_distance(q[None], f)[0]) for n, f in self.footprints.items()
                  if n != name]
        if (others and min(others) < 0.2) or (self.room is not None
                                               and polygon_signed_distance(q[None], self.room)[0] > -0.2):
            return None
        return q

    def _plan_walk(self, start: np.ndarray, goal: np.ndarray, waypoints: list[np.ndarray],
                   approach: np.ndarray | None, what: str
                   ) -> tuple[np.ndarray, float]:
        """(polyline (N, 2) from ``start``, corner rounding m) of the first walkable plan: the
        configured clearance and corner rounding first, then the wider search (other
        clearances, tighter corners, shorter final approaches). The first failure's
        BenchError when none is walkable."""
        fps_ = list(self.footprints.values())
        far = np.linalg.norm(goal - start) > 0.9
        use_pre = approach is not None and (bool(waypoints) or far
                                            or (goal - start) @ approach > 0.3)
        pres: tuple[float | None, ...] = (*self.APPROACH, None) if use_pre else (None,)
        clear = (self.cfg.plan_clearance,) + tuple(r for r in self.PLAN_CLEARANCES
                                                    if r != self.cfg.plan_clearance)
        first: BenchError | None = None
        for pre_d in pres:
            stops = list(waypoints) + ([goal - pre_d * approach] if pre_d else []) + [goal]
            for r in clear:
                pts = [start]
                out = self._step_out(start, r)
                if out is not None:
                    pts.append(out)
                try:
                    for j, q in enumerate(stops):
                        if pre_d and j == len(stops) - 1:
                            pts.append(q)  # the last straight approach, checked below
                            continue
                        pts.extend(plan_path(pts[-1], np.asarray(q, float), fps_, r, self.room,
                                             what)[1:])
                except BenchError as e:
                    first = first or e
                    continue
                path = np.array(pts)
                for corner in self.CORNERS:
                    xy_s, _ = smooth_polyline(path, corner)
                    bad = self._path_conflict(xy_s, what)
                    if bad is None:
                        return path, corner
                    first = first or bad
        assert first is not None
        raise first

    def walk_to(self, st: BodyState, goal: np.ndarray, k: int, gait: Gait, action: str,
                approach: np.ndarray | None = None, heading_end: float | None = None,
                waypoints: list[np.ndarray] | None = None, what: str | None = None
                ) -> BodyState:
        """Plan around the furniture to ``goal`` (arriving along ``approach`` if given), see
        ``_plan_walk``; errors start with ``what`` (default: the script action)."""
        what = what or f"script action {k} ({action})"
        if not waypoints and np.linalg.norm(goal - st.xy) < 0.05:
            return st  # already there
        path, corner = self._plan_walk(st.xy, np.asarray(goal, float), list(waypoints or []),
                                       approach, what)
        xy_s, _ = smooth_polyline(path, corner)
        tang0 = np.arctan2(*(xy_s[min(20, len(xy_s) - 1)] - xy_s[0])[::-1])
        # near furniture (after touching a top, leaving a seat) turn toward the path first
        near = min([float(polygon_signed_distance(st.xy[None], fp)[0])
                    for fp in self.footprints.values()] or [9.0]) < 0.6
        if len(xy_s) > 1 and abs(wrap(tang0 - st.heading)) > (0.3 if near else 0.7):
            st = self.locomote(st, None, float(tang0), gait, "turn")
        for piece in _split_at_reversals(path):  # a turn on the spot where the path doubles back
            d = piece[1] - piece[0]
            h0 = float(np.arctan2(d[1], d[0]))
            if abs(wrap(h0 - st.heading)) > 0.7:
                st = self.locomote(st, None, h0, gait, "turn")
            st = self.locomote(st, piece[1:], None, gait, action, corner)
        if heading_end is not None and abs(wrap(heading_end - st.heading)) > 0.05:
            st = self.locomote(st, None, heading_end, gait, "turn")
        return st


def _split_at_reversals(path: np.ndarray, max_turn: float = 2.0) -> list[np.ndarray]:
    """Pieces of a polyline (N, 2) split at vertices where the direction turns by more than
    ``max_turn`` rad (the path doubles back: rounding such a corner would spin the heading)."""
    pieces, start = [], 0
    for i in range(1, len(path) - 1):
        a, b = path[i] - path[i - 1], path[i + 1] - path[i]
        if np.linalg.norm(a) < 1e-9 or np.linalg.norm(b) < 1e-9:
            continue
        ang = np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))
        if ang > max_turn:
            pieces.append(path[start:i + 1])
            start = i
    pieces.append(path[start:])
    return [p for p in pieces if len(p) >= 2]
