"""Fitted scenes as MJCF files: the room around the body and the objects, the local/remote pair."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from adapter.motion.bvh import write_bvh
from bench.io import OutputDir
from bench.spaces.fit_scene.body import _Body
from bench.spaces.fit_scene.model import FitConfig, FitResult, FittedObject
from bench.spaces.variants import make_variant


def _f(v: np.ndarray | float) -> str:
    return " ".join(f"{x:.4f}" for x in np.atleast_1d(v))


def _scene_xml(name: str, room: np.ndarray, objects: list[FittedObject]) -> str:
    lo, hi = room.min(axis=0), room.max(axis=0)
    c, size = (lo + hi) / 2, (hi - lo) / 2
    lines = [f'<mujoco model="{name}">', '  <compiler angle="radian"/>', "  <worldbody>",
             '    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>',
             f'    <geom name="floor" type="plane" pos="{_f(c)} 0" size="{_f(size)} 0.05"/>']
    for k, p in enumerate(room):
        lines.append(f'    <site name="room.{k}" pos="{_f(p)} 0" size="0.02" group="4"/>')
    floor_pts = list(room) + [p for o in objects for p in o.footprint()]
    for k, p in enumerate(floor_pts):
        lines.append(f'    <site name="cp.floor.{k}" pos="{_f(p)} 0" size="0.02" group="4"/>')
    for o in objects:
        lines.append(f'    <body name="{o.name}" pos="{_f(o.center)} 0" euler="0 0 {o.yaw:.6f}">')
        for g in o.geoms:
            lines.append(f'      <geom name="{o.name}.{g.name}" type="box" pos="{_f(g.pos)}" '
                         f'size="{_f(g.half)}"/>')
        for k, p in enumerate(o.cps):
            lines.append(f'      <site name="cp.{o.name}.{k}" pos="{_f(p)}" size="0.02" '
                         'group="4"/>')
        lines.append("    </body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


def _room(body_xy: np.ndarray, objects: list[FittedObject], margin: float) -> np.ndarray:
    pts = np.concatenate([body_xy] + [o.footprint() for o in objects])
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def write_pair(result: FitResult, out_local: str | Path, config: FitConfig | None = None,
               force: bool = False) -> Path:
    """Write local.xml (at ``out_local``), remote.xml, user.bvh and user.labels.csv beside it.

    The folder is claimed for ``fit-scene`` (bench.io.OutputDir: a non-empty folder that is
    not an earlier fit-scene output is refused unless ``force``); the four files are staged
    and renamed together, nothing else in the folder is touched."""
    cfg = config or FitConfig()
    out_local = Path(out_local)
    od = OutputDir.claim(out_local.parent, "fit-scene", force)
    body_xy = _Body(result.motion).points[..., :2].reshape(-1, 2)
    room = _room(body_xy, result.objects, cfg.room_margin)
    # the remote room comes from the sweeps' own variant code (bench.spaces.variants), so a fitted pair
    # is swept exactly like a shipped one: room scaled about its centre, objects moved with it
    with od.stage():
        with od.atomic(out_local.name) as local_tmp:
            local_tmp.write_text(_scene_xml(f"{od.root.name}_local", room, result.objects))
        od.write_text("remote.xml", make_variant(local_tmp, size=cfg.remote_scale - 1.0))
        with od.atomic("user.bvh") as tmp:
            write_bvh(result.motion, tmp)
        with od.atomic("user.labels.csv") as tmp:
            result.labels().write_csv(tmp)
    return out_local
