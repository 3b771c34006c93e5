"""Whole-body plausibility in rooms nobody tuned on (issue #16's "held-out rooms will be checked").

For each seed: a random furnished room (mjcf_scenes.random_rooms, 4-7 m, 1-4 pieces) is the
local room, the generator's default script gives the user's clip there (bench.motion_gen), and a
remote variant of it (bench.spaces.variants) changes the room size and turns, moves up or down
one piece, drawn from the seed. The clip is adapted with each method and both sides measured as
`avatar-bench adapt` does (physics on), and one line per room and method is printed:

    seed, pieces, variant, furniture pen. max (m), locomotion collision frames, joint step beyond
    the user's (m, per 1/120 s), jerk ratio (avatar / user), root residual p95 ratio, recall

then the totals per method. Deterministic for the seeds given (`--seeds 0:12`).

    python tools/heldout_rooms.py --seeds 0:12 --methods tps [--out DIR]

``--out`` keeps each room's pair folder (local.xml, remote.xml) and clip for `avatar-bench adapt`.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.motion_gen.generator import generate  # noqa: E402
from bench.pipeline import adapt_clip  # noqa: E402
from bench.spaces.variants import VariantSpec, write_pair  # noqa: E402
from mjcf_scenes.loader import load_pair, load_scene  # noqa: E402
from mjcf_scenes.random_rooms import random_room  # noqa: E402

SIZES = (-0.2, 0.0, 0.2, 0.3)


def variant_for(seed: int, pieces: tuple[tuple[str, str], ...]) -> VariantSpec:
    """The remote variant of room ``seed``: a size change, and one piece turned by 30-90 deg
    (either way) or, for a box seat or top (chair, bench, table, desk), raised or lowered by
    5-10 cm."""
    rng = np.random.default_rng(10_000 + seed)
    name, kind = pieces[int(rng.integers(len(pieces)))]
    size = float(rng.choice(SIZES))
    if kind in ("chair", "bench", "table", "desk") and rng.random() < 0.3:
        return VariantSpec(size=size, yaw_deg=0.0, object=name, cp_count=None,
                           seat_raise_m=float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.10)))
    return VariantSpec(size=size, yaw_deg=float(rng.choice([-1, 1]) * rng.uniform(30, 90)),
                       object=name, cp_count=None, seat_raise_m=0.0)


def _ratio(a: float | None, b: float | None) -> float:
    return math.nan if a is None or b is None or b <= 0 else a / b


def run(seeds: range, methods: list[str], out: Path) -> int:
    head = (f"{'seed':>4}  {'method':<6} {'pieces':<34} {'variant':<28} {'furn m':>7} "
            f"{'coll':>5} {'step m':>7} {'jerk x':>7} {'resid x':>7} {'recall':>6}")
    print(head)
    totals: dict[str, list[tuple[float, float, float, float, float]]] = {m: [] for m in methods}
    for seed in seeds:
        room = random_room(np.random.default_rng(seed), name=f"room_{seed}")
        d = out / f"room_{seed}"
        d.mkdir(parents=True, exist_ok=True)
        (d / "src.xml").write_text(room.xml)
        local = load_scene(d / "src.xml")
        motion, labels = generate(local, None, seed=seed)
        spec = variant_for(seed, room.pieces)
        pair = load_pair(write_pair(d / "src.xml", d / "pair", spec))
        pieces = ",".join(n for n, _ in room.pieces)
        what = (f"size {spec.size:+.0%} {spec.object} "
                + (f"yaw {spec.yaw_deg:+.0f}" if spec.yaw_deg else f"top {spec.seat_raise_m:+.2f} m"))
        for m in methods:
            res = adapt_clip(pair, motion, labels=labels, method=m, physics=True)
            a, u = res.metrics["avatar"], res.metrics["user"]
            row = (a["penetration_furniture_max_m"], a["locomotion_collision_frames"],
                   a.get("joint_step_excess_max_m") or math.nan,
                   _ratio(a["jerk_mean"], u["jerk_mean"]),
                   _ratio(a.get("root_force_p95"), u.get("root_force_p95")))
            rec = a.get("contact_recall")
            totals[m].append(row)
            print(f"{seed:>4}  {m:<6} {pieces[:34]:<34} {what[:28]:<28} {row[0]:>7.3f} "
                  f"{row[1]:>5.0f} {row[2]:>7.3f} {row[3]:>7.2f} {row[4]:>7.2f} "
                  f"{'n/a' if rec is None else f'{rec:.2f}':>6}", flush=True)
    print()
    for m, rows in totals.items():
        arr = np.array(rows, dtype=float)
        print(f"{m}: {len(rows)} rooms; furniture pen. max worst {np.nanmax(arr[:, 0]):.3f} m, "
              f"rooms > 1 cm {int((arr[:, 0] > 0.01).sum())}; collision frames {arr[:, 1].sum():.0f} "
              f"(rooms with any {int((arr[:, 1] > 0).sum())}); joint step beyond user's median "
              f"{np.nanmedian(arr[:, 2]):.3f} m, worst {np.nanmax(arr[:, 2]):.3f} m, rooms > 1 cm "
              f"{int((arr[:, 2] > 0.01).sum())}; jerk ratio median {np.nanmedian(arr[:, 3]):.2f}, "
              f"worst {np.nanmax(arr[:, 3]):.2f}; residual ratio median {np.nanmedian(arr[:, 4]):.2f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", default="0:12", help="START:STOP of the random rooms (default 0:12)")
    p.add_argument("--methods", default="tps", help="comma-separated methods (default tps)")
    p.add_argument("--out", help="keep each room's pair folder and clip here (default: a temp dir)")
    a = p.parse_args(argv)
    try:
        lo, hi = (int(v) for v in a.seeds.split(":"))
    except ValueError:
        p.error(f"--seeds {a.seeds!r}: expected START:STOP, e.g. 0:12")
    methods = [m for m in a.methods.split(",") if m]
    if a.out:
        return run(range(lo, hi), methods, Path(a.out))
    with tempfile.TemporaryDirectory() as tmp:
        return run(range(lo, hi), methods, Path(tmp))


if __name__ == "__main__":
    raise SystemExit(main())
