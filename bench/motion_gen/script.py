"""Action scripts of the motion generator: parse/load TOML, and the default script of a room.

A script is a start pose (xy m, heading rad; None = the room's entrance) and a list of actions
(walk, run, turn, sit, stand, touch, lean, foot_on_seat, idle), see ``parse_script``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import BenchError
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



def scene_of(scene: Any) -> Any:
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
        free = min([polygon_signed_distance(p[None], f)[0] for f in fps_] or [9.0])
        if best is None or free > best[0] + 0.3:
            best = (free, p, float(np.arctan2(nrm[1], nrm[0])))
    return best[1], best[2]


def default_script(scene: Any) -> Script:
    """Walk in, sit on each seat and stand up, touch each table, walk back out."""
    scene = scene_of(scene)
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

