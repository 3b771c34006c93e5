"""Random furnished rooms (MJCF) for property tests of everything that must work in any room.

``random_room(rng) -> RandomRoom``: a rectangular room 4-7 m a side with 1-4 pieces among
chair, stool, sofa, bench, table, desk, counter and cabinet, each of random size, yaw and
position, with at least ``gap`` (0.9 m) of free floor between any two footprints and between a
footprint and the walls. Tables and desks are legged or solid (a pedestal block: no knee space),
counters and cabinets solid, sofas solid blocks (base, back, arms), benches solid or legged.
Seats are 0.35-0.65 m high. Furniture is built in its own frame as in mjcf_scenes.make_pairs
(a sitter faces local +x, a back is at -x) and written with mjcf_scenes.make_pairs.scene_xml,
control points automatic (mjcf_scenes.autocp). Units: metres, degrees in the file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjcf_scenes.make_pairs import FABRIC, GREY, METAL, WOOD, Furniture, Placed, scene_xml

KINDS = ("chair", "stool", "sofa", "bench", "table", "desk", "counter", "cabinet")
GAP_M = 0.9  # free floor between two footprints and between a footprint and a wall
SEAT_RANGE_M = (0.35, 0.65)


def _u(rng: np.random.Generator, a: float, b: float) -> float:
    return float(rng.uniform(a, b))


def _box(role: str, pos: tuple[float, float, float], half: tuple[float, float, float],
         rgba: str = WOOD) -> tuple[str, str, tuple[float, ...], tuple[float, ...], str]:
    return (role, "box", pos, half, rgba)


def _legs(hx: float, hy: float, h: float, inset: float = 0.05, r: float = 0.025
          ) -> list[tuple[str, str, tuple[float, ...], tuple[float, ...], str]]:
    """Four box legs of height ``h`` under a top of half-extents (hx, hy)."""
    return [_box("", (sx * (hx - inset), sy * (hy - inset), h / 2), (r, r, h / 2))
            for sx in (-1, 1) for sy in (-1, 1)]


def chair(rng: np.random.Generator) -> Furniture:
    """Legged chair: seat 0.38-0.5 m square at 0.35-0.65 m, a back 0.35-0.5 m above it."""
    h = _u(rng, *SEAT_RANGE_M)
    hs, t = _u(rng, 0.19, 0.25), 0.025
    g = [_box("seat", (0, 0, h - t), (hs, hs, t))] + _legs(hs, hs, h - 2 * t, 0.03, 0.02)
    bh = _u(rng, 0.35, 0.5) / 2
    g.append(_box("back", (-hs + 0.02, 0, h + bh), (0.02, hs, bh)))
    return Furniture(tuple(g), (), (-hs, hs, -hs, hs))


def stool(rng: np.random.Generator) -> Furniture:
    """Round stool without a back: base disc, column, seat disc 0.15-0.2 m radius."""
    h = _u(rng, *SEAT_RANGE_M)
    r = _u(rng, 0.15, 0.2)
    col = (h - 0.05 - 0.02) / 2
    g = (("", "cylinder", (0, 0, 0.01), (r + 0.03, 0.01), METAL),
         ("", "cylinder", (0, 0, 0.02 + col), (0.03, col), METAL),
         ("seat", "cylinder", (0, 0, h - 0.025), (r, 0.025), FABRIC))
    return Furniture(g, (), (-(r + 0.03), r + 0.03, -(r + 0.03), r + 0.03))


def sofa(rng: np.random.Generator) -> Furniture:
    """Sofa of solid blocks: a base the size of the footprint (its top is the seat, 0.38-0.5 m),
    a back block at -x and two arm blocks; 1.4-2.2 x 0.8-0.95 m."""
    h = _u(rng, 0.38, 0.5)
    hx, hy = _u(rng, 0.4, 0.48), _u(rng, 0.7, 1.1)
    back_t, arm_t = _u(rng, 0.15, 0.22), _u(rng, 0.1, 0.18)
    back_h, arm_h = h + _u(rng, 0.35, 0.45), h + _u(rng, 0.15, 0.25)
    g = (_box("seat", (0, 0, h / 2), (hx, hy, h / 2), FABRIC),
         _box("back", (-hx + back_t / 2, 0, back_h / 2), (back_t / 2, hy, back_h / 2), FABRIC),
         _box("", (0, hy - arm_t / 2, arm_h / 2), (hx, arm_t / 2, arm_h / 2), FABRIC),
         _box("", (0, -hy + arm_t / 2, arm_h / 2), (hx, arm_t / 2, arm_h / 2), FABRIC))
    return Furniture(g, (), (-hx, hx, -hy, hy))


def bench(rng: np.random.Generator) -> Furniture:
    """Bench without a back, 1.0-1.8 x 0.35-0.5 m at 0.38-0.5 m: a solid block or a legged
    plank (its long axis along local y, sat on facing +x)."""
    h = _u(rng, 0.38, 0.5)
    hx, hy = _u(rng, 0.18, 0.25), _u(rng, 0.5, 0.9)
    if rng.random() < 0.5:
        g = (_box("seat", (0, 0, h / 2), (hx, hy, h / 2)),)
    else:
        t = 0.03
        g = (_box("seat", (0, 0, h - t), (hx, hy, t)), *_legs(hx, hy, h - 2 * t, 0.06))
    return Furniture(tuple(g), (), (-hx, hx, -hy, hy))


def _top_piece(rng: np.random.Generator, h: float, hx: float, hy: float, solid: bool
               ) -> Furniture:
    t = 0.02
    g = [_box("top", (0, 0, h - t), (hx, hy, t))]
    if solid:  # a pedestal block under the whole top, 2 cm inset: no knee space
        g.append(_box("", (0, 0, (h - 2 * t) / 2), (hx - 0.02, hy - 0.02, (h - 2 * t) / 2)))
    else:
        g += _legs(hx, hy, h - 2 * t)
    return Furniture(tuple(g), (), (-hx, hx, -hy, hy))


def table(rng: np.random.Generator) -> Furniture:
    """Table 0.7-1.6 x 0.6-1.0 m, top at 0.68-0.78 m (or a coffee table at 0.4-0.5 m), legged
    or solid."""
    h = _u(rng, 0.4, 0.5) if rng.random() < 0.2 else _u(rng, 0.68, 0.78)
    return _top_piece(rng, h, _u(rng, 0.35, 0.8), _u(rng, 0.3, 0.5), rng.random() < 0.4)


def desk(rng: np.random.Generator) -> Furniture:
    """Desk 1.0-1.6 x 0.55-0.8 m, top at 0.72-0.76 m, legged or solid."""
    return _top_piece(rng, _u(rng, 0.72, 0.76), _u(rng, 0.5, 0.8), _u(rng, 0.28, 0.4),
                      rng.random() < 0.5)


def counter(rng: np.random.Generator) -> Furniture:
    """Kitchen counter: a solid block 0.8-2.0 x 0.5-0.7 m, 0.88-0.95 m high (no knee space)."""
    h = _u(rng, 0.88, 0.95)
    hx, hy = _u(rng, 0.25, 0.35), _u(rng, 0.4, 1.0)
    g = (_box("top", (0, 0, h - 0.02), (hx + 0.02, hy, 0.02), GREY),
         _box("", (0, 0, (h - 0.04) / 2), (hx, hy, (h - 0.04) / 2), GREY))
    return Furniture(g, (), (-hx - 0.02, hx + 0.02, -hy, hy))


def cabinet(rng: np.random.Generator) -> Furniture:
    """Tall cabinet: a solid box 0.4-1.2 x 0.35-0.6 m, 0.8-2.0 m high (walked past)."""
    h = _u(rng, 0.8, 2.0)
    hx, hy = _u(rng, 0.18, 0.3), _u(rng, 0.2, 0.6)
    return Furniture((_box("", (0, 0, h / 2), (hx, hy, h / 2), GREY),), (), (-hx, hx, -hy, hy))


BUILDERS = {"chair": chair, "stool": stool, "sofa": sofa, "bench": bench, "table": table,
            "desk": desk, "counter": counter, "cabinet": cabinet}


@dataclass(frozen=True)
class RandomRoom:
    """A random room: its MJCF text, size (m) and the placed pieces (name, kind)."""

    xml: str
    size: tuple[float, float]
    pieces: tuple[tuple[str, str], ...]


def _poly_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two convex polygons (0 if they overlap), by vertex-edge distances."""
    def pt_seg(p: np.ndarray, poly: np.ndarray) -> float:
        q, r = poly, np.roll(poly, -1, axis=0)
        e = r - q
        t = np.clip(np.einsum("kj,kj->k", p - q, e) / np.einsum("kj,kj->k", e, e), 0, 1)
        return float(np.linalg.norm(p - (q + t[:, None] * e), axis=1).min())

    def inside(p: np.ndarray, poly: np.ndarray) -> bool:
        e = np.roll(poly, -1, axis=0) - poly
        w = p - poly
        cr = e[:, 0] * w[:, 1] - e[:, 1] * w[:, 0]
        return bool(np.all(cr >= 0) or np.all(cr <= 0))

    if any(inside(p, b) for p in a) or any(inside(p, a) for p in b):
        return 0.0
    return min(min(pt_seg(p, b) for p in a), min(pt_seg(p, a) for p in b))


def random_room(rng: np.random.Generator, n_pieces: int | None = None,
                kinds: tuple[str, ...] = KINDS, gap: float = GAP_M, name: str = "random_room",
                wall_gap: float | None = None) -> RandomRoom:
    """A random valid room (see the module docstring). ``n_pieces`` 1-4 (random if None); a
    piece that does not fit after 200 random placements is dropped (at least one is kept, by
    drawing a new room). ``wall_gap`` (default ``gap``): free floor between a piece and the
    walls."""
    wall_gap = gap if wall_gap is None else wall_gap
    for _ in range(100):
        lx, ly = _u(rng, 4.0, 7.0), _u(rng, 4.0, 7.0)
        n = int(rng.integers(1, 5)) if n_pieces is None else n_pieces
        placed: list[Placed] = []
        counts: dict[str, int] = {}
        for _k in range(n):
            kind = str(rng.choice(kinds))
            item = BUILDERS[kind](rng)
            for _try in range(200):
                p = Placed("", item, _u(rng, 0, lx), _u(rng, 0, ly), _u(rng, -180, 180))
                fp = p.footprint_world()
                if (fp.min(axis=0) < wall_gap).any() or \
                        (fp.max(axis=0) > [lx - wall_gap, ly - wall_gap]).any():
                    continue
                if all(_poly_gap(fp, o.footprint_world()) >= gap for o in placed):
                    counts[kind] = counts.get(kind, 0) + 1
                    placed.append(Placed(f"{kind}_{counts[kind]}", item, p.x, p.y, p.yaw))
                    break
        if placed:
            room = [(0.0, 0.0), (lx, 0.0), (lx, ly), (0.0, ly)]
            xml = scene_xml(name, room, placed, floor_cps=[])
            return RandomRoom(xml, (lx, ly), tuple((o.name, o.name.rsplit("_", 1)[0])
                                                  for o in placed))
    raise RuntimeError("random_room: no room with a piece after 100 draws")  # pragma: no cover
