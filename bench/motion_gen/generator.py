"""Generated user motion with exact per-frame labels (the bench's embedded default clip).

``generate(scene, script, skeleton, fps, seed) -> (Motion, Labels)`` turns a script of actions
(walk, run, turn, sit, stand, touch, lean, foot_on_seat, idle) into a clip in a local scene:

- footsteps are planned along a collision-free path (visibility graph around the furniture
  footprints, corners rounded); each foot is planted (fixed, flat) or swinging on a smooth arc
  (quintic horizontal progress, lift first and land last so a foot low over the floor does
  not slide);
- the pelvis follows the path with a speed ramp at both ends, a vertical bob and a lean that
  grow with speed, and is lowered wherever a planted foot would be out of reach (a smoothed
  deficit: never higher than reachable);
- legs and arms by analytic two-bone IK (bench.motion_gen.pose), arms swing opposite to the legs;
- sitting, standing up, touching/leaning on a table and a foot on a seat blend pelvis, trunk,
  hand and foot targets with quintic (C2) profiles; every segment starts and ends at rest, so
  the joint trajectories are C1 across transitions.

Labels come from the script's intended contacts, kept only on frames where the MuJoCo probe
(the bench's judge) finds the key joint's body within 2 cm of the object (bench.motion_gen.labels), so they
are exactly consistent with the motion. Feet roll over the front/back edges of the probe's foot
boxes (heel-off before toe-off, heel strike at landing; bench.motion_gen.skeletons TOE_PIVOT / HEEL_PIVOT),
so the legs stay near straight without the rolled edge sliding; hands rest a forearm radius above
a surface and a seated pelvis a pelvis-capsule radius above the seat.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion, Skeleton, fk
from bench.errors import BenchError
from bench.motion_gen.labels import CONTACT_TOL, PELVIS_SEAT_CLEARANCE, Labels
from bench.motion_gen.path import plan_path, smooth_polyline
from bench.motion_gen.pose import Poser, PoseTargets, rig_for
from bench.motion_gen.skeletons import (
    ANKLE_HEIGHT,
    HEEL_OFFSET,
    HEEL_PIVOT,
    SOLE_RADIUS,
    TOE_PIVOT,
    TOE_TIP_OFFSET,
    cmu_skeleton,
)
from bench.probe.cache import probe_for
from mjcf_scenes.geometry import polygon_signed_distance
from mjcf_scenes.loader import load_pair, pair_dir

ACTIONS = ("walk", "run", "turn", "sit", "stand", "touch", "lean", "foot_on_seat", "idle")
DEFAULT_SCRIPT = Path(__file__).parent / "data" / "office_default.toml"


@dataclass(frozen=True)
class Gait:
    """Locomotion parameters: step length (m), cadence (steps/s), stance fraction of a cycle."""

    step_length: float
    cadence: float
    duty: float
    swing_height: float  # m, ankle lift above its planted height
    lean: float  # rad, trunk lean at full speed
    arm_swing: float  # hand forward offset per metre of opposite-foot offset
    height_drop: float  # m, pelvis lower than standing at full speed
    bob: float  # m, vertical bob amplitude at full speed
    ramp: float  # s, speed-up and slow-down time
    swing_lag: float = 0.12  # fraction of the swing before (and after) the foot moves forward
    rise: float = 0.3  # fraction of the swing to lift the foot (and to set it down)
    heel_off: float = 0.0  # rad, toe-down foot pitch at toe-off (foot rolled over its toe edge)
    heel_strike: float = 0.0  # rad, toe-up foot pitch at heel strike (rolled onto its heel)
    roll_time: float = 0.4  # fraction of the stance spent rolling over the toe before toe-off
    plant: float = 0.5  # a foot lands where the pelvis will be this far into the stance

    @property
    def speed(self) -> float:
        return self.step_length * self.cadence


WALK = Gait(0.66, 1.9, 0.56, 0.10, 0.06, 0.30, 0.012, 0.018, 0.8, heel_off=0.5,
            heel_strike=0.35, plant=0.4)
RUN = Gait(1.15, 2.8, 0.36, 0.16, 0.20, 0.45, 0.05, 0.02, 1.0, 0.08, 0.25, heel_off=0.6,
           heel_strike=0.1, roll_time=0.5, plant=0.42)
T_FLAT = 0.17  # s, a landed foot rolls flat from its heel (slow enough to keep the jerk low)
STEP_IN_PLACE = Gait(0.3, 2.2, 0.55, 0.08, 0.0, 0.0, 0.0, 0.0, 0.5)


@dataclass(frozen=True)
class GenConfig:
    """Generator constants (not from the paper: a plausible adult, metres and seconds)."""

    stand_height: float = 0.935  # pelvis height standing (legs at ~98 % extension)
    stance_half_width: float = 0.09
    plan_clearance: float = 0.45  # footprints grown by this for path planning
    body_radius: float = 0.2  # the walking pelvis path keeps this from every footprint
    turn_rate: float = 2.8  # rad/s (160 deg/s), mean rate turning on the spot
    lateral_acc: float = 0.6  # m/s^2, walking slows in curves to keep v^2 kappa below this
    sit_time: float = 1.5
    seat_stand_dist: float = 0.52  # pelvis in front of the seat centre before sitting
    table_stand_dist: float = 0.22  # pelvis from the table edge when touching it
    hand_clearance: float = 0.045  # wrist above the surface: the probe's forearm capsule
    # (radius 0.04) rests on it, the hand capsule (fingers tipped down) touches it
    reach_margin: float = 0.992  # planted legs at most this fraction of full length
    seated_lean: float = 0.25
    seated_heel_raise: float = 0.35  # rad, seated feet rolled onto their toes (knees up)
    touch_lean: float = 0.6
    reach_time: float = 0.9
    walk: Gait = WALK
    run: Gait = RUN


@dataclass(frozen=True)
class Action:
    """One script entry: ``type`` (one of ACTIONS) and its parameters."""

    type: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Script:
    """Start pose (xy m, heading rad; None = scene entrance) and the list of actions."""

    actions: tuple[Action, ...]
    start: tuple[float, float] | None = None
    start_heading: float | None = None


def parse_script(data: dict[str, Any] | list[dict[str, Any]], where: str = "script") -> Script:
    """Script from TOML-like data: ``{"start": {"pos": [x, y], "heading_deg": h},
    "action": [{"type": "walk", "to": [x, y]}, ...]}`` or just the list of action tables."""
    if isinstance(data, list):
        data = {"action": data}
    acts = []
    for k, t in enumerate(data.get("action", [])):
        if not isinstance(t, dict) or t.get("type") not in ACTIONS:
            got = t.get("type") if isinstance(t, dict) else t
            raise BenchError(f"{where}: action {k}: type {got!r} is not one of "
                             f"{', '.join(ACTIONS)}")
        acts.append(Action(t["type"], {a: b for a, b in t.items() if a != "type"}))
    if not acts:
        raise BenchError(f"{where}: no [[action]] tables")
    st = data.get("start", {})
    pos = st.get("pos")
    head = st.get("heading_deg")
    return Script(tuple(acts), None if pos is None else (float(pos[0]), float(pos[1])),
                  None if head is None else np.deg2rad(float(head)))


def load_script(path: str | Path) -> Script:
    """Read a TOML script (see ``parse_script``); BenchError naming the file on bad TOML."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise BenchError(f"{path}: cannot read script: {e}") from None
    return parse_script(data, str(path))


# ----------------------------------------------------------------------------------------------
# profiles


def smooth5(x: np.ndarray | float) -> np.ndarray:
    """Quintic smoothstep 6x^5 - 15x^4 + 10x^3 on [0, 1] (zero 1st/2nd derivative at the ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6 * x - 15) + 10)


def bump(x: np.ndarray | float) -> np.ndarray:
    """64 x^3 (1-x)^3 on [0, 1]: 0 at both ends with zero slope, peak 1 at x = 0.5."""
    x = np.clip(x, 0.0, 1.0)
    return 64 * x**3 * (1 - x) ** 3


def _wrap(a: float | np.ndarray) -> float | np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _left(h: np.ndarray | float) -> np.ndarray:
    return np.stack([-np.sin(h), np.cos(h)], axis=-1)


def _fwd(h: np.ndarray | float) -> np.ndarray:
    return np.stack([np.cos(h), np.sin(h)], axis=-1)


# ----------------------------------------------------------------------------------------------
# segments


@dataclass
class _Seg:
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
class _State:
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


class _Builder:
    def __init__(self, scene: Any, cfg: GenConfig, fps: float, rng: np.random.Generator,
                 poser: Poser) -> None:
        self.scene, self.cfg, self.fps, self.rng, self.poser = scene, cfg, fps, rng, poser
        self.segs: list[_Seg] = []
        self.objects = dict(scene.objects)
        self.footprints = {n: o.footprint() for n, o in self.objects.items()}
        self.room = np.asarray(scene.room) if getattr(scene, "room", None) is not None else None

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

    def standing(self, xy: np.ndarray, heading: float) -> _State:
        c = self.cfg
        lat = _left(heading)
        feet = np.array([[*(xy + lat * c.stance_half_width), ANKLE_HEIGHT],
                         [*(xy - lat * c.stance_half_width), ANKLE_HEIGHT]])
        return _State(np.array(xy, float), float(heading), c.stand_height, 0.0, feet,
                      np.array([heading, heading], float), np.zeros(2), np.zeros((2, 3)))

    def _static(self, st: _State, n: int, action: str) -> _Seg:
        return _Seg(action, np.repeat(st.xy[None], n, 0), np.full(n, st.z),
                    np.full(n, st.heading), np.full(n, st.lean), np.repeat(st.feet[None], n, 0),
                    np.repeat(st.foot_yaw[None], n, 0), np.repeat(st.hand_w[None], n, 0),
                    np.repeat(st.hand_world[None], n, 0), [list(st.contact) for _ in range(n)],
                    foot_pitch=np.repeat(st.foot_pitch[None], n, 0))

    def _end_state(self, st: _State, seg: _Seg) -> _State:
        return replace(st, xy=seg.xy[-1].copy(), heading=float(seg.heading[-1]),
                       z=float(seg.z[-1]), lean=float(seg.lean[-1]), feet=seg.ankle[-1].copy(),
                       foot_yaw=seg.foot_yaw[-1].copy(), hand_w=seg.hand_w[-1].copy(),
                       hand_world=seg.hand_world[-1].copy(), contact=tuple(seg.contact[-1]),
                       foot_pitch=(np.zeros(2) if seg.foot_pitch is None
                                   else seg.foot_pitch[-1].copy()))

    def push(self, st: _State, seg: _Seg) -> _State:
        self.segs.append(seg)
        return self._end_state(st, seg)

    def _require_standing(self, st: _State, k: int, what: str) -> None:
        if st.seated_on:
            raise BenchError(f"script action {k} ({what}): the user is seated on "
                             f"{st.seated_on!r}; add a 'stand' action first")

    # -- locomotion ------------------------------------------------------------------------
    def locomote(self, st: _State, path: np.ndarray | None, heading_end: float | None,
                 gait: Gait, action: str) -> _State:
        """Walk/run along ``path`` (N, 2) from the current position, or turn on the spot."""
        c, fps = self.cfg, self.fps
        jit = 1.0 + 0.03 * self.rng.uniform(-1, 1)
        gait = replace(gait, cadence=gait.cadence * jit)
        if path is not None:
            xy_p, s_p = smooth_polyline(np.vstack([st.xy, path]))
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
            dh = float(_wrap(h1 - st.heading))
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
            d0 = float(_wrap(st.heading - tang[0]))
            d1 = 0.0 if heading_end is None else float(_wrap(heading_end - tang[-1]))
            heading = (h_path + d0 * (1 - smooth5(tau / Th))
                       + d1 * smooth5((tau - (Tm - Th)) / Th))
            heading = st.heading + np.concatenate([[0.0], np.cumsum(_wrap(np.diff(heading)))])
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
            return xy[i] + lat[f] * _left(heading[i]), float(heading[i])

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
            y1 = cur_y[f] + float(_wrap(y1 - cur_y[f]))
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
        seg = _Seg(action, xy, z, heading, lean, ankle, foot_yaw, np.zeros((n, 2)),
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

    def walk_to(self, st: _State, goal: np.ndarray, k: int, gait: Gait, action: str,
                approach: np.ndarray | None = None, heading_end: float | None = None,
                waypoints: list[np.ndarray] | None = None) -> _State:
        """Plan around the furniture to ``goal`` (arriving along ``approach`` if given)."""
        what = f"script action {k} ({action})"
        fps_ = list(self.footprints.values())
        pts = [st.xy]
        stops = list(waypoints or []) + [goal]
        pre = None
        if not waypoints and np.linalg.norm(goal - st.xy) < 0.05:
            return st  # already there
        far = np.linalg.norm(goal - st.xy) > 0.9
        if approach is not None and (waypoints or far or (goal - st.xy) @ approach > 0.3):
            pre = goal - 0.6 * approach
            stops[-1:] = [pre, goal]
        for j, q in enumerate(stops):
            if pre is not None and j == len(stops) - 1:
                pts.append(q)  # the last straight approach, checked below
                continue
            leg = plan_path(pts[-1], np.asarray(q, float), fps_, self.cfg.plan_clearance,
                            self.room, what)
            pts.extend(leg[1:])
        path = np.array(pts)
        xy_s, _ = smooth_polyline(path)
        for name, fp in self.footprints.items():
            d = polygon_signed_distance(xy_s, fp)
            if d.min() < self.cfg.body_radius:
                j = int(d.argmin())
                raise BenchError(f"{what}: the path passes {max(d[j], 0):.2f} m from {name!r} "
                                 f"at {np.round(xy_s[j], 2).tolist()} (< body radius "
                                 f"{self.cfg.body_radius} m)")
        if self.room is not None and (polygon_signed_distance(xy_s, self.room) > -0.15).any():
            raise BenchError(f"{what}: the path leaves the room (or comes within 0.15 m of a wall)")
        tang0 = np.arctan2(*(xy_s[min(20, len(xy_s) - 1)] - xy_s[0])[::-1])
        if len(xy_s) > 1 and abs(_wrap(tang0 - st.heading)) > 0.7:
            st = self.locomote(st, None, float(tang0), gait, "turn")
        st = self.locomote(st, path[1:], None, gait, action)
        if heading_end is not None and abs(_wrap(heading_end - st.heading)) > 0.05:
            st = self.locomote(st, None, heading_end, gait, "turn")
        return st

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

    def sit(self, st: _State, obj_name: str, hold: float, k: int) -> _State:
        self._require_standing(st, k, "sit")
        c = self.cfg
        obj, seat, fwd = self._seat_frame(obj_name, k)
        h_sit = float(np.arctan2(fwd[1], fwd[0]))
        stand_xy = seat[:2] + fwd * c.seat_stand_dist
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-fwd)
        st = self.locomote(st, None, h_sit, c.walk, "turn")
        lat = _left(h_sit)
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

    def stand(self, st: _State, k: int) -> _State:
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

    def _table_approach(self, st: _State, obj: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
            others = [polygon_signed_distance(cand, f)[0] for n, f in self.footprints.items()
                      if n != obj.name]
            if others and min(others) < 0.45:
                continue
            if best is None or score < best[0]:
                best = (score, cand, nrm, p)
        if best is None:
            raise BenchError(f"object {obj.name!r}: no free edge to stand at")
        return best[1], best[2], best[3]

    def hands_on(self, st: _State, obj_name: str, hands: tuple[int, ...], hold: float,
                 k: int, action: str) -> _State:
        self._require_standing(st, k, action)
        c = self.cfg
        obj = self._obj(obj_name, k, "table")
        stand_xy, nrm, edge = self._table_approach(st, obj)
        h = float(np.arctan2(-nrm[1], -nrm[0]))
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-nrm)
        st = self.locomote(st, None, h, c.walk, "turn")
        lat = _left(h)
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

    def foot_on_seat(self, st: _State, obj_name: str, foot: int, hold: float, k: int) -> _State:
        self._require_standing(st, k, "foot_on_seat")
        c = self.cfg
        obj, seat, fwd = self._seat_frame(obj_name, k)
        h = float(np.arctan2(-fwd[1], -fwd[0]))
        stand_xy = seat[:2] + fwd * 0.58
        st = self.walk_to(st, stand_xy, k, c.walk, "walk", approach=-fwd)
        st = self.locomote(st, None, h, c.walk, "turn")
        side = 1.0 if foot == 0 else -1.0
        p1 = seat[:2] + fwd * 0.1 + _left(h) * side * 0.1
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

    def idle(self, st: _State, duration: float) -> _State:
        n = max(2, int(round(duration * self.fps)))
        seg = self._static(st, n, "idle")
        tau = np.arange(n) / self.fps
        phase = self.rng.uniform(0, 2 * np.pi)
        win = np.sin(np.pi * tau / tau[-1]) ** 2
        seg.xy = st.xy + 0.012 * (win * np.sin(2 * np.pi * tau / 3.0 + phase))[:, None] * _left(
            st.heading)
        seg.z = st.z - 0.004 * win * (1 - np.cos(2 * np.pi * tau / 4.0))
        return self.push(st, seg)


def _scene_of(scene: Any) -> Any:
    return scene.local if hasattr(scene, "local") else scene


def entrance(scene: Any) -> tuple[np.ndarray, float]:
    """A start pose: 0.45 m inside the room from the middle of its first wall with the most
    free space in front, facing into the room."""
    room = np.asarray(scene.room, float)
    fps_ = [o.footprint() for o in scene.objects.values()]
    best = None
    for k in range(len(room)):
        a, b = room[k], room[(k + 1) % len(room)]
        e = b - a
        nrm = np.array([-e[1], e[0]]) / np.linalg.norm(e)  # inward for a CCW room
        p = (a + b) / 2 + nrm * 0.45
        free = min([polygon_signed_distance(p, f)[0] for f in fps_] or [9.0])
        if best is None or free > best[0] + 0.3:
            best = (free, p, float(np.arctan2(nrm[1], nrm[0])))
    return best[1], best[2]


def default_script(scene: Any) -> Script:
    """Walk in, sit on each seat and stand up, touch each table, walk back out."""
    scene = _scene_of(scene)
    acts: list[Action] = []
    for name, o in scene.objects.items():
        if getattr(o, "seat_center", None) is not None:
            acts += [Action("sit", {"object": name, "hold": 2.0}), Action("stand")]
    for name, o in scene.objects.items():
        if getattr(o, "is_table", False):
            acts.append(Action("touch", {"object": name, "hand": "right", "hold": 1.5}))
    p, h = entrance(scene)
    acts.append(Action("walk", {"to": [float(p[0]), float(p[1])]}))
    return Script(tuple(acts), (float(p[0]), float(p[1])), h)


def _concat(segs: list[_Seg]) -> tuple[dict[str, np.ndarray], list[str], list[list[str]],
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


def rolled_ankle(ankle: np.ndarray, yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Ankle positions (F, 2, 3) of feet pitched by ``pitch`` (toe down > 0) about their toe
    edge (TOE_PIVOT) or, toe up (< 0), about their heel edge (HEEL_PIVOT); ``ankle`` holds the
    flat-foot ankle positions, so the edge on the floor keeps its flat-foot place."""
    cf = np.where(pitch > 0, TOE_PIVOT[0], -HEEL_PIVOT[0])  # pivot forward of the ankle
    cz = np.where(pitch > 0, TOE_PIVOT[1], HEEL_PIVOT[1])  # pivot height rel. ankle (< 0)
    c, s_ = np.cos(pitch), np.sin(pitch)
    # ankle - pivot = Rot(pitch) (-c), Rot taking forward (1, 0) to (cos, -sin)
    df = cf - (cf * c + cz * s_)
    dz = cz - (-cf * s_ + cz * c)
    out = ankle.copy()
    out[..., :2] += df[..., None] * _fwd(yaw)
    out[..., 2] += dz
    return out


def _soft_reach(ankle: np.ndarray, hips: np.ndarray, free: np.ndarray, leg: float,
                soft: float = 0.94) -> np.ndarray:
    """Swinging ankle targets (weight ``free`` (F, 2) in [0, 1]) pulled toward the hip past
    ``soft`` x ``leg``:
    distance ds + (leg - ds)(1 - exp(-(d - ds)/(leg - ds))), so a foot reaching ahead of the
    body ends short of its target smoothly instead of the IK snapping the knee straight."""
    v = ankle - hips
    d = np.linalg.norm(v, axis=-1)
    ds = soft * leg
    d_s = np.where(d > ds, ds + (leg - ds) * (1 - np.exp(-(d - ds) / (leg - ds))), d)
    scale = 1.0 + free * (d_s / np.maximum(d, 1e-9) - 1.0)
    return hips + v * scale[..., None]


def _reach_limited(z: np.ndarray, hips_rel: np.ndarray, xy: np.ndarray, ankle: np.ndarray,
                   leg: float, fps: float, held: np.ndarray | None = None) -> np.ndarray:
    """Pelvis heights never above what keeps the ankles within ``leg`` of the hip joints
    (only the ``held`` (F, 2) ones: feet on a surface; swinging feet may fall short).

    The deficit (nominal minus reachable) is dilated and Gaussian-smoothed (sigma 0.04 s,
    support inside the dilation window), so the lowered curve is smooth and below the limit.
    """
    hip_xy = xy[:, None, :] + hips_rel[:, :, :2]
    dxy2 = np.sum((hip_xy - ankle[:, :, :2]) ** 2, axis=-1)
    far = dxy2 > leg * leg
    if held is not None:
        far &= held
    if far.any():
        f = int(np.argwhere(far)[0, 0])
        raise BenchError(f"generated frame {f}: a foot is {np.sqrt(dxy2.max()):.2f} m from its "
                         f"hip horizontally (leg {leg:.2f} m): step too long")
    zmax = ankle[:, :, 2] + np.sqrt(np.maximum(leg * leg - dxy2, 0.0)) - hips_rel[:, :, 2]
    if held is not None:
        zmax = np.where(held, zmax, np.inf)
    zmax = zmax.min(axis=1)
    deficit = np.maximum(z - (zmax - 0.002), 0.0)
    sigma = 0.03 * fps
    half = int(np.ceil(4 * sigma))
    smooth = gaussian_filter1d(maximum_filter1d(deficit, 2 * half + 1, mode="nearest"), sigma,
                               mode="nearest", truncate=4.0)
    return z - np.maximum(smooth, deficit)


def foot_sole_points(skeleton: Skeleton, rig_foot: tuple[int, int], pos: np.ndarray,
                     rot: np.ndarray) -> np.ndarray:
    """World heel and toe-tip points (F, 2 feet, 2 points, 3) from FK output."""
    pts = np.stack([HEEL_OFFSET, TOE_TIP_OFFSET])
    out = []
    for j in rig_foot:
        out.append(pos[:, j, None, :] + np.einsum("fab,pb->fpa", rot[:, j], pts))
    return np.stack(out, axis=1)


def contact_measures(scene: Any, skeleton: Skeleton, motion_pos: np.ndarray,
                     motion_rot: np.ndarray, names: list[list[str]]) -> np.ndarray:
    """Distance (F, 5) of each key joint to its named object per bench.motion_gen.labels (NaN if none)."""

    rig = rig_for(skeleton)
    F = motion_pos.shape[0]
    out = np.full((F, 5), np.nan)
    names_a = np.array(names, dtype=object)
    sole = foot_sole_points(skeleton, rig.foot, motion_pos, motion_rot)
    for obj_name in set(names_a.ravel()) - {""}:
        obj = scene.objects[obj_name]
        m = names_a == obj_name
        if m[:, 0].any():
            fr = np.nonzero(m[:, 0])[0]
            p = motion_pos[fr, rig.root]
            seat = getattr(obj, "seat_center", None)
            if seat is None:
                out[fr, 0] = np.abs(obj.signed_distance(p))
            else:
                dz = np.abs(p[:, 2] - seat[2] - PELVIS_SEAT_CLEARANCE)
                dxy = np.linalg.norm(p[:, :2] - seat[:2], axis=1)
                out[fr, 0] = np.where(dxy < 0.25, dz, np.inf)
        for s in (0, 1):
            fr = np.nonzero(m[:, 1 + s])[0]
            if len(fr):
                out[fr, 1 + s] = np.abs(obj.signed_distance(motion_pos[fr, rig.hand[s]]))
            fr = np.nonzero(m[:, 3 + s])[0]
            if len(fr):
                d = obj.signed_distance(sole[fr, s].reshape(-1, 3)).reshape(-1, 2) - SOLE_RADIUS
                out[fr, 3 + s] = np.abs(d.min(axis=1))
    return out


def _probe_agrees(scene: Any, motion: Motion, intended: list[list[str]]) -> np.ndarray | None:
    """(F, 5) True where the MuJoCo probe (the bench's judge, bench.probe.probe) finds the key joint's
    body within CONTACT_TOL of its intended object; None when the scene has no MJCF model."""
    if getattr(scene, "xml", None) is None:
        return None

    res = probe_for(scene, motion.skeleton, roles_for(motion.skeleton)).measure_motion(motion)
    names = np.array(intended, dtype=object)
    ok = np.zeros(names.shape, bool)
    for i, obj in enumerate(res.object_names):
        m = names == obj
        ok[m] = res.key_dist[:, :, i][m] < CONTACT_TOL
    return ok


def generate(scene: Any, script: Script | list[dict[str, Any]] | str | Path | None = None,
             skeleton: Skeleton | None = None, fps: float = 120.0, seed: int = 0,
             config: GenConfig | None = None) -> tuple[Motion, Labels]:
    """Generate a user clip and its labels in ``scene`` (a Scene or a SpacePair's local room).

    ``script``: a Script, a list of action tables, a TOML path, or None for ``default_script``.
    Deterministic for a given seed (the seed jitters cadence and idle sway).
    """
    scene = _scene_of(scene)
    skeleton = skeleton or cmu_skeleton()
    cfg = config or GenConfig()
    if script is None:
        script = default_script(scene)
    elif isinstance(script, (str, Path)):
        script = load_script(script)
    elif isinstance(script, list):
        script = parse_script(script)
    rng = np.random.default_rng(seed)
    poser = Poser(skeleton)
    b = _Builder(scene, cfg, fps, rng, poser)
    if script.start is None:
        p, h = entrance(scene)
    else:
        p = np.array(script.start, float)
        h = script.start_heading if script.start_heading is not None else 0.0
    if script.start_heading is not None:
        h = script.start_heading
    st = b.standing(np.asarray(p, float), float(h))
    st = b.push(st, b._static(st, int(0.3 * fps), "idle"))
    for k, a in enumerate(script.actions):
        P = a.params
        if a.type in ("walk", "run"):
            b._require_standing(st, k, a.type)
            wps = [np.asarray(w, float) for w in P.get("waypoints", [])]
            if "to" in P:
                wps.append(np.asarray(P["to"], float))
            if not wps:
                raise BenchError(f"script action {k} ({a.type}): needs 'to' or 'waypoints'")
            he = P.get("heading_deg")
            st = b.walk_to(st, wps[-1], k, cfg.walk if a.type == "walk" else cfg.run, a.type,
                           waypoints=wps[:-1],
                           heading_end=None if he is None else np.deg2rad(float(he)))
        elif a.type == "turn":
            b._require_standing(st, k, "turn")
            if "heading_deg" in P:
                h1 = np.deg2rad(float(P["heading_deg"]))
            else:
                h1 = st.heading + np.deg2rad(float(P.get("by_deg", 90.0)))
            st = b.locomote(st, None, float(h1), cfg.walk, "turn")
        elif a.type == "sit":
            st = b.sit(st, P.get("object"), float(P.get("hold", 2.0)), k)
        elif a.type == "stand":
            st = b.stand(st, k)
        elif a.type in ("touch", "lean"):
            hands = (0, 1) if a.type == "lean" else ((0,) if P.get("hand") == "left" else (1,))
            st = b.hands_on(st, P.get("object"), hands, float(P.get("hold", 1.5)), k, a.type)
        elif a.type == "foot_on_seat":
            st = b.foot_on_seat(st, P.get("object"), 0 if P.get("foot") == "left" else 1,
                                float(P.get("hold", 1.5)), k)
        elif a.type == "idle":
            st = b.idle(st, float(P.get("duration", 2.0)))
    st = b.push(st, b._static(st, int(0.3 * fps), "idle" if not st.seated_on else "seated"))

    ch, actions, intended, _ = _concat(b.segs)
    # a swinging foot may be out of reach (the IK leaves it short, in the air); a foot on the
    # floor or on an object must be reached
    free = ch["swing_w"]  # smooth hand-over between the reach limit and the soft swing reach
    held = free < 0.5
    ch["ankle"] = rolled_ankle(ch["ankle"], ch["foot_yaw"], ch["foot_pitch"])
    heading, lean = ch["heading"], ch["lean"]
    hips_rel = (b.poser.hip_positions(np.zeros((len(heading), 3)), heading, lean))
    leg = cfg.reach_margin * poser.leg_length
    root = np.concatenate([ch["xy"], ch["z"][:, None]], axis=1)
    root[:, 2] = _reach_limited(ch["z"], hips_rel, ch["xy"], ch["ankle"], leg, fps, held)
    ch["ankle"] = _soft_reach(ch["ankle"], root[:, None, :] + hips_rel, free, leg)
    # arm swing and shoulder twist from each foot's offset along the heading
    fwd = _fwd(heading)
    rel = np.einsum("fsa,fa->fs", ch["ankle"][:, :, :2] - ch["xy"][:, None], fwd)
    F = len(heading)
    hand_rel = np.zeros((F, 2, 3))
    for s, side in ((0, 1.0), (1, -1.0)):
        fswing = -cfg.walk.arm_swing * rel[:, s]
        hand_rel[:, s] = np.stack([np.full(F, 0.025 * side), 0.02 - fswing,
                                   -0.52 + 0.8 * fswing**2], axis=1)
    twist = 0.25 * (rel[:, 0] - rel[:, 1])
    targets = PoseTargets(root, heading, lean, ch["ankle"], ch["foot_yaw"], ch["foot_pitch"],
                          hand_rel, ch["hand_world"], ch["hand_w"], twist)
    quats, root_pos = poser.solve(targets)
    motion = Motion(skeleton, fps, root_pos, quats, f"generated:{getattr(scene, 'name', '')}")
    ok = _probe_agrees(scene, motion, intended)
    if ok is None:  # no MJCF behind the scene: the joint-centre definitions of bench.motion_gen.labels
        pos, rot = fk(skeleton, root_pos, quats)
        ok = contact_measures(scene, skeleton, pos, rot, intended) < CONTACT_TOL * 0.75
    contacts = tuple(tuple(n if ok[i, j] else "" for j, n in enumerate(row))
                     for i, row in enumerate(intended))
    return motion, Labels(fps, tuple(actions), contacts)


DEFAULT_PAIR = "office"


@lru_cache(maxsize=2)
def default_clip(seed: int = 0) -> tuple[Motion, Labels, Any]:
    """The embedded default: ~20 s in the ``office`` pair (walk in, sit on a chair, stand, walk
    to the table, touch it, walk out), 120 fps, CMU skeleton. Cached per process."""

    pair = load_pair(pair_dir(DEFAULT_PAIR))
    motion, labels = generate(pair.local, load_script(DEFAULT_SCRIPT), cmu_skeleton(), 120.0,
                              seed)
    return motion, labels, pair
