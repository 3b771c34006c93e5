"""Generator of the shipped scene pairs (office, lounge, corridor) in mjcf_scenes/pairs/.

The XML files are committed; this module documents how they were made and rebuilds them:
``python -m mjcf_scenes.make_pairs``. Furniture is built in its own frame (the sitter of a
chair faces local +x, the back is at -x), control-point sites are placed by hand in that frame
(so they move rigidly with the body), and floor control points are the room corners plus the
4 corners of each object's footprint rectangle (paper Sec. 9.4), written as world sites.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

PAIRS_DIR = Path(__file__).resolve().parent / "pairs"

WOOD = "0.55 0.38 0.24 1"
FABRIC = "0.25 0.35 0.55 1"
METAL = "0.6 0.6 0.62 1"
GREY = "0.5 0.5 0.5 1"

GeomSpec = tuple[str, str, tuple[float, ...], tuple[float, ...], str]  # role kind pos size rgba


@dataclass(frozen=True)
class Furniture:
    """A piece of furniture in its own frame: geoms, hand-placed control points, footprint."""

    geoms: tuple[GeomSpec, ...]
    cps: tuple[tuple[float, float, float], ...]
    footprint: tuple[float, float, float, float]  # xmin, xmax, ymin, ymax in the object frame


def chair(seat_h: float = 0.45, back_h: float = 0.90) -> Furniture:
    """Dining chair 0.44 x 0.44 m seat, 4 legs, a back; 14 control points."""
    hs, t = 0.22, 0.025
    leg = (seat_h - 2 * t) / 2
    g = [("seat", "box", (0, 0, seat_h - t), (hs, hs, t), WOOD)]
    g += [("", "box", (sx * 0.19, sy * 0.19, leg), (0.02, 0.02, leg), WOOD)
          for sx in (-1, 1) for sy in (-1, 1)]
    bh = (back_h - seat_h) / 2
    g.append(("back", "box", (-0.20, 0, seat_h + bh), (0.02, hs, bh), WOOD))
    cps = [(sx * 0.19, sy * 0.19, 0.0) for sx in (-1, 1) for sy in (-1, 1)]
    cps += [(sx * hs, sy * hs, seat_h) for sx in (-1, 1) for sy in (-1, 1)]
    cps += [(0, 0, seat_h), (hs, 0, seat_h)]
    cps += [(-hs, sy * hs, back_h) for sy in (-1, 1)]
    cps += [(-0.18, sy * hs, seat_h + bh) for sy in (-1, 1)]
    return Furniture(tuple(g), tuple(cps), (-hs, hs, -hs, hs))


def armchair(seat_h: float = 0.44) -> Furniture:
    """Upholstered armchair: base, cushion, two armrests (0.64 m), back (0.85 m); 16 points."""
    arm_h, back_h = seat_h + 0.20, seat_h + 0.41
    g = (
        ("", "box", (0, 0, (seat_h - 0.12) / 2), (0.30, 0.30, (seat_h - 0.12) / 2), FABRIC),
        ("seat", "box", (0, 0, seat_h - 0.06), (0.30, 0.30, 0.06), FABRIC),
        ("", "box", (0, 0.37, arm_h / 2), (0.36, 0.07, arm_h / 2), FABRIC),
        ("", "box", (0, -0.37, arm_h / 2), (0.36, 0.07, arm_h / 2), FABRIC),
        ("back", "box", (-0.38, 0, back_h / 2), (0.08, 0.44, back_h / 2), FABRIC),
    )
    cps = [(sx * 0.30, sy * 0.30, seat_h) for sx in (-1, 1) for sy in (-1, 1)]
    cps += [(0, 0, seat_h)]
    cps += [(sx * 0.36, sy * 0.44, arm_h) for sx in (-1, 1) for sy in (-1, 1)]
    cps += [(-0.46, sy * 0.44, back_h) for sy in (-1, 1)] + [(-0.30, 0, seat_h + 0.21)]
    cps += [(x, sy * 0.44, 0.0) for x in (-0.46, 0.36) for sy in (-1, 1)]
    return Furniture(g, tuple(cps), (-0.46, 0.36, -0.44, 0.44))


def table(lx: float = 1.40, ly: float = 0.80, h: float = 0.74) -> Furniture:
    """Four-legged table with a 4 cm top; 9 control points (top corners, centre, leg feet)."""
    hx, hy, t = lx / 2, ly / 2, 0.02
    leg = (h - 2 * t) / 2
    g = [("top", "box", (0, 0, h - t), (hx, hy, t), WOOD)]
    g += [("", "box", (sx * (hx - 0.06), sy * (hy - 0.06), leg), (0.03, 0.03, leg), WOOD)
          for sx in (-1, 1) for sy in (-1, 1)]
    cps = [(sx * hx, sy * hy, h) for sx in (-1, 1) for sy in (-1, 1)] + [(0, 0, h)]
    cps += [(sx * (hx - 0.06), sy * (hy - 0.06), 0.0) for sx in (-1, 1) for sy in (-1, 1)]
    return Furniture(tuple(g), tuple(cps), (-hx, hx, -hy, hy))


def stool(seat_h: float = 0.46) -> Furniture:
    """Round bar stool (base disc, column, seat disc), no hand-placed control points."""
    col = (seat_h - 0.05 - 0.02) / 2
    g = (
        ("", "cylinder", (0, 0, 0.01), (0.20, 0.01), METAL),
        ("", "cylinder", (0, 0, 0.02 + col), (0.03, col), METAL),
        ("seat", "cylinder", (0, 0, seat_h - 0.025), (0.17, 0.025), FABRIC),
    )
    return Furniture(g, (), (-0.2, 0.2, -0.2, 0.2))


def cabinet(lx: float = 0.6, ly: float = 0.6, h: float = 1.0) -> Furniture:
    """A box-shaped cabinet; control points are its 8 corners."""
    hx, hy = lx / 2, ly / 2
    g = (("top", "box", (0, 0, h / 2), (hx, hy, h / 2), GREY),)
    cps = tuple((sx * hx, sy * hy, z) for z in (0.0, h) for sx in (-1, 1) for sy in (-1, 1))
    return Furniture(g, cps, (-hx, hx, -hy, hy))


@dataclass(frozen=True)
class Placed:
    """A named piece of furniture at (x, y) with a yaw in degrees."""

    name: str
    item: Furniture
    x: float
    y: float
    yaw: float = 0.0

    def to_world(self, local: np.ndarray) -> np.ndarray:
        c, s = np.cos(np.radians(self.yaw)), np.sin(np.radians(self.yaw))
        R = np.array([[c, -s], [s, c]])
        return np.asarray(local, dtype=float)[:, :2] @ R.T + [self.x, self.y]

    def footprint_world(self) -> np.ndarray:
        x0, x1, y0, y1 = self.item.footprint
        return self.to_world(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))


def _f(v) -> str:  # noqa: ANN001
    return " ".join(f"{float(x):.6g}" for x in np.atleast_1d(v))


def scene_xml(model: str, room: list[tuple[float, float]], objects: list[Placed],
              floor_cps: list[tuple[float, float]] | None = None) -> str:
    """MJCF text of a room: floor plane, room.K sites, cp.floor.K sites, furniture bodies."""
    room_a = np.asarray(room, dtype=float)
    lo, hi = room_a.min(axis=0), room_a.max(axis=0)
    c, h = (lo + hi) / 2, (hi - lo) / 2 + 0.5
    lines = [f'<mujoco model="{model}">', '  <compiler angle="degree"/>',
             '  <visual><global offwidth="1280" offheight="720"/></visual>', "  <worldbody>",
             f'    <light name="sun" pos="{_f(c)} 4" dir="0 0 -1" directional="true"/>',
             f'    <geom name="floor" type="plane" pos="{_f(c)} 0" size="{_f(h)} 0.05" '
             'rgba="0.85 0.85 0.8 1"/>']
    site = 'size="0.02" rgba="1 0.2 0.2 1" group="4"'
    lines += [f'    <site name="room.{k}" pos="{_f(p)} 0" {site}/>' for k, p in enumerate(room_a)]
    if floor_cps is None:
        floor_cps = [tuple(p) for p in room_a]
        for o in objects:
            floor_cps += [tuple(p) for p in o.footprint_world()]
    lines += [f'    <site name="cp.floor.{k}" pos="{_f(p)} 0" {site}/>'
              for k, p in enumerate(floor_cps)]
    for o in objects:
        lines.append(f'    <body name="{o.name}" pos="{o.x:.6g} {o.y:.6g} 0" '
                     f'euler="0 0 {o.yaw:.6g}">')
        for i, (role, kind, pos, size, rgba) in enumerate(o.item.geoms):
            gname = f"{o.name}.{role}" if role else f"{o.name}.g{i}"
            lines.append(f'      <geom name="{gname}" type="{kind}" pos="{_f(pos)}" '
                         f'size="{_f(size)}" rgba="{rgba}"/>')
        lines += [f'      <site name="cp.{o.name}.{k}" pos="{_f(p)}" {site}/>'
                  for k, p in enumerate(o.item.cps)]
        lines.append("    </body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


def _rect(lx: float, ly: float, x0: float = 0.0, y0: float = 0.0) -> list[tuple[float, float]]:
    return [(x0, y0), (x0 + lx, y0), (x0 + lx, y0 + ly), (x0, y0 + ly)]


WALL_FRACTIONS = (1 / 3, 2 / 3)


def _wall_points(poly: list[tuple[float, float]],
                 fractions: tuple[float, ...] = WALL_FRACTIONS) -> list[tuple[float, float]]:
    """Points at ``fractions`` along every wall of a polygon (corner k to corner k + 1).

    Beyond the paper's room corners: pinning the walls keeps the floor TPS from bulging the
    mapped room through the remote walls between corners (5.7 % -> 0.8 % of the office)."""
    out = []
    for k, a in enumerate(poly):
        b = poly[(k + 1) % len(poly)]
        out += [(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) for t in fractions]
    return out


def _floor_cps(room: list[tuple[float, float]], objects: list[Placed],
               walls: list[tuple[float, float]] | None = None) -> list[tuple[float, float]]:
    """Floor control points: room corners, wall points, then each object's footprint corners."""
    cps = [*room, *(_wall_points(room) if walls is None else walls)]
    for o in objects:
        cps += [tuple(p) for p in o.footprint_world()]
    return cps


def office() -> tuple[str, str]:
    """Office: 5 x 4 m room, table and two chairs; remote 20 % smaller, chair_2 turned 45 deg,
    table moved. Chairs face +y (into the room), leaving a lane along y = 2 from x = 0."""
    local = [Placed("table", table(), 3.3, 3.1), Placed("chair_1", chair(), 1.3, 0.9, 90),
             Placed("chair_2", chair(), 3.9, 0.9, 90)]
    s = 0.8
    remote = [Placed("table", table(), 3.3 * s - 0.35, 3.1 * s - 0.05),
              Placed("chair_1", chair(), 1.3 * s, 0.9 * s, 90),
              Placed("chair_2", chair(), 3.9 * s - 0.05, 0.9 * s + 0.05, 135)]
    room_l, room_r = _rect(5.0, 4.0), _rect(5.0 * s, 4.0 * s)
    return (scene_xml("office_local", room_l, local, _floor_cps(room_l, local)),
            scene_xml("office_remote", room_r, remote, _floor_cps(room_r, remote)))


def lounge() -> tuple[str, str]:
    """Lounge: armchair, low coffee table, stool (automatic control points); remote larger and
    pentagonal (one corner cut), stool taller, armchair turned."""
    local = [Placed("armchair", armchair(), 1.2, 3.55, -90),
             Placed("coffee_table", table(1.0, 0.5, 0.42), 1.2, 2.35),
             Placed("stool", stool(0.46), 3.6, 1.4)]
    remote = [Placed("armchair", armchair(0.46), 1.6, 4.6, -70),
              Placed("coffee_table", table(1.0, 0.5, 0.40), 1.8, 3.3, 10),
              Placed("stool", stool(0.50), 4.7, 1.9, 30)]
    room_l = _rect(5.0, 4.5)
    room_r = [(0.0, 0.0), (6.5, 0.0), (6.5, 4.0), (5.0, 5.5), (0.0, 5.5)]
    # the local corner (5, 4.5) goes to the first end of the remote room's cut (6.5, 4) and a
    # point (4, 4.5) of the local back wall to its other end (5, 5.5); walls are pinned at
    # thirds of these corresponding polygons
    walls_l = _wall_points([*room_l[:3], (4.0, 4.5), room_l[3]])
    walls_r = _wall_points(room_r)
    fl = _floor_cps(room_l, local, [(4.0, 4.5), *walls_l])
    corners_r = [(0.0, 0.0), (6.5, 0.0), (6.5, 4.0), (0.0, 5.5)]
    fr = _floor_cps(corners_r, remote, [(5.0, 5.5), *walls_r])
    return (scene_xml("lounge_local", room_l, local, fl),
            scene_xml("lounge_remote", room_r, remote, fr))


CORRIDOR_LOCAL = {"width": 3.6, "a": (4.0, 0.9), "b": (4.0, -0.9)}
CORRIDOR_REMOTE = {"width": 3.0, "a": (4.0, 1.2), "b": (4.0, 0.05)}
CORRIDOR_WALL_X = (0.0, 2.0, 6.0, 8.0)


def corridor() -> tuple[str, str]:
    """Corridor 8 x 3.6 m with two 0.6 x 0.6 x 1.0 m cabinets at x = 4 leaving a 1.2 m gap on
    the axis. The remote corridor is narrower (3.0 m); one cabinet stands against the wall and
    the other near the axis, so the gap (0.55 m, wide enough for a walking body) is 0.63 m off
    the axis: a floor TPS follows it,
    a least-squares affine map cannot and runs the straight path into cabinet_b (paper Fig. 13).
    Floor control points: walls at x = 0, 2, 6, 8 (corners and two wall points per side), the
    middles of the corridor's ends and the cabinets' footprint corners."""
    rooms, scenes = [], []
    for side, spec in (("local", CORRIDOR_LOCAL), ("remote", CORRIDOR_REMOTE)):
        w = spec["width"]
        objs = [Placed("cabinet_a", cabinet(), *spec["a"]),
                Placed("cabinet_b", cabinet(), *spec["b"])]
        walls = [(x, y) for x in CORRIDOR_WALL_X for y in (-w / 2, w / 2)]
        rooms.append(_rect(8.0, w, 0.0, -w / 2))
        cps = _floor_cps([], objs, [*walls, (0.0, 0.0), (8.0, 0.0)])
        scenes.append(scene_xml(f"corridor_{side}", rooms[-1], objs, cps))
    return scenes[0], scenes[1]


def write_pairs(out: Path = PAIRS_DIR) -> list[Path]:
    """Write every shipped pair folder under ``out``; returns the folders."""
    dirs = []
    for name, make in (("office", office), ("lounge", lounge), ("corridor", corridor)):
        d = out / name
        d.mkdir(parents=True, exist_ok=True)
        loc, rem = make()
        (d / "local.xml").write_text(loc)
        (d / "remote.xml").write_text(rem)
        dirs.append(d)
    return dirs


if __name__ == "__main__":
    for d in write_pairs():
        print(d)
