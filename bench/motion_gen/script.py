"""Action scripts of the motion generator: parse/load TOML, and the default script of a room.

A script is a start pose (xy m, heading rad; None = the room's entrance) and a list of actions
(walk, run, turn, sit, stand, touch, lean, foot_on_seat, idle), see ``parse_script``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import BenchError
from bench.io import read_text
from mjcf_scenes.geometry import polygon_signed_distance

ACTIONS = ("walk", "run", "turn", "sit", "stand", "touch", "lean", "foot_on_seat", "idle")
DEFAULT_SCRIPT = Path(__file__).parent / "data" / "office_default.toml"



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


def _finite_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


#: farthest a scripted point may be from the origin (m): no room is larger
SCRIPT_REACH_M = 1000.0
#: longest hold or idle of one action (s)
SCRIPT_HOLD_MAX_S = 600.0
_XY = "[x, y] in metres (finite, within 1 km)"
#: parameters of each action type: name -> (check, what is expected)
_PARAMS: dict[str, dict[str, tuple[Any, str]]] = {}


def _xy(v: Any) -> bool:
    return (isinstance(v, list) and len(v) == 2 and all(_finite_number(x) for x in v)
            and all(abs(x) <= SCRIPT_REACH_M for x in v))


def _hold(v: Any) -> bool:
    return _finite_number(v) and 0 <= v <= SCRIPT_HOLD_MAX_S


_ANGLE = (_finite_number, "a finite number of degrees")
_OBJECT = (lambda v: isinstance(v, str) and bool(v), "an object name")
_HOLD = (_hold, f"seconds in [0, {SCRIPT_HOLD_MAX_S:g}]")
_SIDE = (lambda v: v in ("left", "right"), "'left' or 'right'")
_WALK = {"to": (_xy, _XY), "heading_deg": _ANGLE,
         "waypoints": (lambda v: isinstance(v, list) and all(_xy(w) for w in v),
                       f"a list of {_XY}")}
_PARAMS.update(walk=_WALK, run=_WALK, turn={"heading_deg": _ANGLE, "by_deg": _ANGLE},
               sit={"object": _OBJECT, "hold": _HOLD}, stand={},
               touch={"object": _OBJECT, "hold": _HOLD, "hand": _SIDE},
               lean={"object": _OBJECT, "hold": _HOLD},
               foot_on_seat={"object": _OBJECT, "hold": _HOLD, "foot": _SIDE},
               idle={"duration": _HOLD})
MSG_ACTION_KEYS = "{where}: action {k} ({type}): unknown key(s) {keys} (known: {known})"
MSG_ACTION_VALUE = "{where}: action {k} ({type}): {name} must be {what}, got {value!r}"


def _check_params(where: str, k: int, kind: str, params: dict[str, Any]) -> None:
    """One line naming the action and the key for an unknown key or a value of the wrong kind
    (a string or a 1e30 m target would otherwise fail deep inside the generator)."""
    spec = _PARAMS[kind]
    extra = sorted(set(params) - set(spec))
    if extra:
        raise BenchError(MSG_ACTION_KEYS.format(where=where, k=k, type=kind, keys=", ".join(extra),
                                                known=", ".join(spec) or "none"))
    for name, v in params.items():
        ok, what = spec[name]
        if not ok(v):
            raise BenchError(MSG_ACTION_VALUE.format(where=where, k=k, type=kind, name=name,
                                                     what=what, value=v))


def parse_script(data: dict[str, Any] | list[dict[str, Any]], where: str = "script") -> Script:
    """Script from TOML-like data: ``{"start": {"pos": [x, y], "heading_deg": h},
    "action": [{"type": "walk", "to": [x, y]}, ...]}`` or just the list of action tables."""
    if isinstance(data, list):
        data = {"action": data}
    extra = sorted(set(data) - {"start", "action"})
    if extra:
        raise BenchError(f"{where}: unknown key(s) {', '.join(extra)} (expected [start] and "
                         "[[action]] tables)")
    st = data.get("start", {})
    if not isinstance(st, dict) or set(st) - {"pos", "heading_deg"}:
        raise BenchError(f"{where}: [start] takes pos = [x, y] and heading_deg = number only")
    pos, head = st.get("pos"), st.get("heading_deg")
    if pos is not None and not (isinstance(pos, list) and len(pos) == 2
                                and all(_finite_number(v) for v in pos)):
        raise BenchError(f"{where}: start.pos must be [x, y] in metres, got {pos!r}")
    if head is not None and not _finite_number(head):
        raise BenchError(f"{where}: start.heading_deg must be a finite number, got {head!r}")
    if not isinstance(data.get("action", []), list):
        raise BenchError(f"{where}: action must be a list of [[action]] tables")
    acts = []
    for k, t in enumerate(data.get("action", [])):
        if not isinstance(t, dict) or t.get("type") not in ACTIONS:
            got = t.get("type") if isinstance(t, dict) else t
            raise BenchError(f"{where}: action {k}: type {got!r} is not one of "
                             f"{', '.join(ACTIONS)}")
        params = {a: b for a, b in t.items() if a != "type"}
        _check_params(where, k, t["type"], params)
        acts.append(Action(t["type"], params))
    if not acts:
        raise BenchError(f"{where}: no [[action]] tables")
    return Script(tuple(acts), None if pos is None else (float(pos[0]), float(pos[1])),
                  None if head is None else np.deg2rad(float(head)))


def load_script(path: str | Path) -> Script:
    """Read a TOML script (see ``parse_script``); BenchError naming the file on bad TOML."""
    path = Path(path)
    try:
        data = tomllib.loads(read_text(path, "script TOML file"))
    except tomllib.TOMLDecodeError as e:
        raise BenchError(f"{path}: not valid TOML ({e})") from None
    return parse_script(data, str(path))



def scene_of(scene: Any) -> Any:
    return scene.local if hasattr(scene, "local") else scene


WALL_INSET_M = 0.45  # start/exit pose this far inside the room from a wall
WALL_STEP_M = 0.25  # spacing of the candidate points along the walls
MIN_FREE_M = 0.6  # furniture at least this far from a start/exit pose


def _wall_points(room: np.ndarray) -> list[tuple[np.ndarray, float, int, float]]:
    """Candidate (point, inward heading, wall index, offset from the wall's middle) poses
    WALL_INSET_M inside every wall of a CCW room, every WALL_STEP_M, away from the corners."""
    out = []
    for k in range(len(room)):
        a, b = room[k], room[(k + 1) % len(room)]
        e = b - a
        ln = float(np.linalg.norm(e))
        nrm = np.array([-e[1], e[0]]) / ln  # inward for a CCW room
        n = max(int(np.floor((ln - 2 * WALL_INSET_M) / WALL_STEP_M)), 0)
        ts = np.linspace(WALL_INSET_M, ln - WALL_INSET_M, n + 1) if n else [ln / 2]
        for t in ts:
            p = a + e / ln * t + nrm * WALL_INSET_M
            out.append((p, float(np.arctan2(nrm[1], nrm[0])), k, abs(t - ln / 2)))
    return out


def _free(scene: Any, p: np.ndarray) -> float:
    """Distance (m) from ``p`` (2,) to the nearest furniture footprint (9 with none)."""
    return min([float(polygon_signed_distance(p[None], o.footprint())[0])
                for o in scene.objects.values()] or [9.0])


def entrance(scene: Any) -> tuple[np.ndarray, float]:
    """A start pose found from the room and its furniture: WALL_INSET_M inside a wall, facing
    into the room, at the wall point with the most free floor around it (capped at 1.5 m);
    among free points, a wall the room extends deepest from (a corridor's end, a room's short
    wall), then the first such wall, nearest its middle."""
    room = np.asarray(scene.room, float)
    best = None
    for p, h, k, off in _wall_points(room):
        depth = float(((room - p) @ np.array([np.cos(h), np.sin(h)])).max())
        key = (min(_free(scene, p), 1.5), round(depth, 1), -k, -off)
        if best is None or key > best[0]:
            best = (key, p, h)
    return best[1], best[2]


def exit_point(scene: Any, start: np.ndarray, heading: float) -> np.ndarray:
    """Where the default script walks out: the free wall point farthest ahead of the start
    pose (``start`` facing ``heading``), nearest the start's line on ties, so the walk
    crosses the room (a corridor end to end); ``start`` itself if no point is free."""
    room = np.asarray(scene.room, float)
    cand = [p for p, *_ in _wall_points(room) if _free(scene, p) >= MIN_FREE_M]
    if not cand:
        return np.asarray(start, float)
    f = np.array([np.cos(heading), np.sin(heading)])
    keys = [(round(float((p - start) @ f) / WALL_STEP_M), -abs(float((p - start) @ [-f[1], f[0]])))
            for p in cand]
    return cand[max(range(len(cand)), key=lambda i: keys[i])]


def pass_point(scene: Any, name: str, room_margin: float = 0.5, clear: float = 0.6
               ) -> np.ndarray | None:
    """A point to walk past obstacle ``name``: ``clear`` m beside its footprint on the side
    facing the room's centre (the first of its four sides, most central first, with
    ``clear`` m to other furniture and ``room_margin`` m to the walls); None if no side is
    free."""
    obj = scene.objects[name]
    box = obj.footprint_box()
    c = box.mean(axis=0)
    centre = np.asarray(scene.room, float).mean(axis=0)
    cands = []
    for k in range(4):
        m = (box[k] + box[(k + 1) % 4]) / 2
        out = m - c
        out = out / max(float(np.linalg.norm(out)), 1e-9)
        p = m + out * clear
        cands.append((float(np.linalg.norm(p - centre)), p))
    room = np.asarray(scene.room, float)
    for _, p in sorted(cands, key=lambda t: t[0]):
        others = [float(polygon_signed_distance(p[None], o.footprint())[0])
                  for n, o in scene.objects.items() if n != name]
        if (not others or min(others) >= clear) and polygon_signed_distance(p[None], room)[0] \
                <= -room_margin:
            return p
    return None


def default_script(scene: Any) -> Script:
    """Walk in at the entrance, visit every piece nearest first (sit on each seat and stand
    up, touch each table/desk/counter top, walk past every other piece), walk out at the
    free wall point farthest from the entrance."""
    scene = scene_of(scene)
    p, h = entrance(scene)
    visits: list[tuple[np.ndarray, list[Action]]] = []
    for name, o in scene.objects.items():
        if getattr(o, "seat_center", None) is not None:
            visits.append((np.asarray(o.seat_center)[:2],
                           [Action("sit", {"object": name, "hold": 2.0}), Action("stand")]))
        elif getattr(o, "is_table", False):
            visits.append((np.asarray(o.footprint()).mean(axis=0),
                           [Action("touch", {"object": name, "hand": "right", "hold": 1.5})]))
        else:
            q = pass_point(scene, name)
            if q is not None:
                visits.append((q, [Action("walk", {"to": [float(q[0]), float(q[1])]})]))
    acts: list[Action] = []
    here = np.asarray(p, float)
    while visits:  # nearest first
        i = int(np.argmin([np.linalg.norm(v[0] - here) for v in visits]))
        q, a = visits.pop(i)
        acts += a
        here = q
    out = exit_point(scene, p, h)
    acts.append(Action("walk", {"to": [float(out[0]), float(out[1])]}))
    return Script(tuple(acts), (float(p[0]), float(p[1])), h)
