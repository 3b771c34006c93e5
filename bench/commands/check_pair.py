"""``avatar-bench check-pair PAIR``: is the pair's environment mapping a bijection?

Fits F_P and every F_O of the pair (paper Sec. 4), samples det J over the local room and around
each object, and reports per map: control points, min/max det J, fold-over fraction and where it
is worst, the condition number of the fitted system and the round-trip error F^-1(F(p)) - p.
Exit code 1 on a fold-over (det J <= 0 at some sample) or a condition number over --max-cond.
"""

from __future__ import annotations

import argparse

from adapter.mapping.diagnostics import JacobianReport, PairDiagnostics, RoundtripError
from adapter.mapping.space import METHODS, SpaceMapping
from bench import flags
from mjcf_scenes.loader import load_pair

HELP = "check a scene pair's environment mapping: fold-overs (det J), conditioning, round trip"
#: finest sampling grid (m): 0.01 m already takes 1.1 GB and 100 s on the corridor pair,
#: 0.0005 m would take gigabytes more than a machine has
GRID_MIN_M, GRID_MAX_M = 0.02, 1.0
MARGIN_MAX_M = 1.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("pair", metavar="PAIR_DIR",
                        help="pair folder (local.xml + remote.xml) or a shipped pair name")
    parser.add_argument("--method", choices=METHODS, default="tps",
                        help="mapping method (default: tps, the paper's)")
    parser.add_argument("--grid", type=flags.number(GRID_MIN_M, GRID_MAX_M), default=0.05,
                        help=f"sample spacing in metres ({GRID_MIN_M:g} to {GRID_MAX_M:g}; "
                        "default: 0.05)")
    parser.add_argument("--margin", type=flags.number(0.0, MARGIN_MAX_M), default=0.3,
                        help="object neighbourhood: aabb grown by this many metres (0 to "
                        f"{MARGIN_MAX_M:g}; default: 0.3)")
    parser.add_argument("--max-cond", type=flags.number(1.0, allow_inf=True), default=1e12,
                        help="largest acceptable condition number (>= 1, inf = no limit; "
                        "default: 1e12)")
    parser.add_argument("--inverse", action="store_true",
                        help="check the remote -> local mapping instead")


def _row(r: JacobianReport, rt: RoundtripError) -> str:
    w = ", ".join(f"{v:5.2f}" for v in r.worst)
    return (f"{r.key:<14} {r.n_control:>4} {r.n_samples:>8} {r.min_det:>9.3f} {r.max_det:>9.3f} "
            f"{100 * r.foldover_fraction:>7.2f} ({w}) {r.condition:>9.2e} "
            f"{rt.max_m:>9.4f} {rt.mean_m:>9.4f}")


def failures(diag: PairDiagnostics, max_cond: float) -> list[str]:
    """One message per map that folds over or whose system is ill-conditioned."""
    out = []
    for r in diag.reports:
        if r.foldover:
            w = ", ".join(f"{v:.2f}" for v in r.worst)
            out.append(f"{r.key}: fold-over on {100 * r.foldover_fraction:.2f} % of samples "
                       f"(min det J {r.min_det:.3f} at ({w}) m)")
        if not r.condition <= max_cond:
            out.append(f"{r.key}: condition number {r.condition:.3g} > {max_cond:.3g}")
    return out


def run(args: argparse.Namespace) -> int:

    pair = load_pair(args.pair)
    mapping = SpaceMapping.from_pair(pair, method=args.method, inverse=args.inverse)
    diag = mapping.diagnose(pair, grid=args.grid, margin=args.margin)
    rt = mapping.roundtrip_report(pair, grid=args.grid, margin=args.margin)
    direction = "remote -> local" if args.inverse else "local -> remote"
    print(f"pair {pair.name} ({pair.path}): method {args.method}, {direction}, "
          f"grid {args.grid} m, object margin {args.margin} m")
    print(f"{'map':<14} {'n_cp':>4} {'samples':>8} {'min detJ':>9} {'max detJ':>9} "
          f"{'fold %':>7} {'worst (x, y, z) m':<21} {'cond':>9} {'rt max m':>9} {'rt mean m':>9}")
    print(_row(diag.floor, rt.floor))
    for name, r in diag.objects.items():
        print(_row(r, rt.objects[name]))
    print(f"floor: {100 * diag.floor_outside_fraction:.2f} % of the room maps beyond the target "
          f"room's walls (worst {diag.floor_outside_max_m:.3f} m outside)")
    bad = failures(diag, args.max_cond)
    if bad:
        print("FAIL: " + "; ".join(bad))
        return 1
    print(f"OK: no fold-over, condition numbers <= {args.max_cond:.3g}")
    return 0
