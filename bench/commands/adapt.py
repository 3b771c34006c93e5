"""``avatar-bench adapt``: run the adapter on a motion stream and the probe on both rooms."""

from __future__ import annotations

import argparse

HELP = "adapt a user motion from a pair's local room to its remote room and measure both"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--motion", required=True, help="user motion: .bvh, or .amc with --asf")
    p.add_argument("--pair", required=True, help="scene pair folder (local.xml, remote.xml) or a "
                   "shipped pair name (office, lounge, corridor)")
    p.add_argument("--method", default="tps", choices=["tps", "affine", "naive"],
                   help="environment mapping (default: tps, the paper's)")
    p.add_argument("--config", help="AdapterConfig TOML file (defaults: the paper's)")
    p.add_argument("--asf", help="ASF skeleton for an AMC motion")
    p.add_argument("--fps", type=float, help="resample the motion to this rate first")
    p.add_argument("--place", default="auto", choices=["auto", "always", "none"],
                   help="move a real clip rigidly into the local room if it does not fit as "
                   "captured (default: auto)")
    p.add_argument("--no-physics", action="store_true",
                   help="skip the root-residual physics check (mj_inverse), ~0.4 ms/frame")
    p.add_argument("--out", default="out/adapt", help="output folder (default: out/adapt)")


def run(args: argparse.Namespace) -> int:
    from adapter.config import AdapterConfig
    from adapter.motion.roles import roles_for
    from bench.pipeline import adapt_clip, load_clip, load_pair_arg, place_clip, write_outputs

    config = AdapterConfig.from_toml(args.config) if args.config else AdapterConfig()
    clip = load_clip(args.motion, asf=args.asf, fps=args.fps)
    pair = load_pair_arg(args.pair)
    clip = place_clip(clip, pair, args.place)
    roles = roles_for(clip.motion.skeleton)
    result = adapt_clip(pair, clip, method=args.method, config=config, roles=roles,
                        physics=not args.no_physics)
    out = write_outputs(result, clip, pair, roles, args.out)
    m = result.metrics
    print(f"{clip.name} in {pair.name} ({args.method}): {m['frames']} frames, "
          f"adapter {m['adapter_ms_median']:.3f} ms median / {m['adapter_ms_p99']:.3f} ms p99")
    print(format_table({args.method: m}))
    for a in clip.notes.get("anomalies", []):
        print(f"clip anomaly (the user's, not the adapter's): {a}")
    print(f"wrote {out}/avatar.bvh, metrics.json, frames.csv, paths.png")
    return 0


KEY_METRICS = (
    ("penetration_furniture_max_m", "furniture pen. max (m)", "{:.3f}"),
    ("penetration_floor_max_m", "floor pen. max (m)", "{:.3f}"),
    ("float_mean_m", "float mean (m)", "{:.3f}"),
    ("skate_mm", "skate (mm)", "{:.2f}"),
    ("skate_ratio", "skate ratio", "{:.3f}"),
    ("contact_recall", "contact recall", "{:.2f}"),
    ("contact_precision", "contact precision", "{:.2f}"),
    ("contact_error_mean_m", "contact error (m)", "{:.3f}"),
    ("locomotion_collision_frames", "locomotion collisions (frames)", "{:.0f}"),
    ("jerk_mean", "jerk mean (m/s^3)", "{:.1f}"),
    ("step_length_mean_m", "step length (m)", "{:.3f}"),
    ("root_force_p95", "root residual force p95 (N/kg)", "{:.2f}"),
)


def format_table(results: dict[str, dict]) -> str:
    """Key metrics as a text table: one column per method, plus the user's own reference."""
    names = list(results)
    first = results[names[0]]
    head = ["metric", "user", *names]
    rows = []
    for key, label, fmt in KEY_METRICS:
        def cell(block, key=key, fmt=fmt):
            v = block.get(key)
            return "-" if v is None or (isinstance(v, float) and v != v) else fmt.format(v)

        rows.append([label, cell(first["user"]), *(cell(results[n]["avatar"]) for n in names)])
    rows.append(["adapter ms/frame (median)", "", *(f"{results[n]['adapter_ms_median']:.3f}"
                                                    for n in names)])
    widths = [max(len(str(r[i])) for r in [head, *rows]) for i in range(len(head))]
    lines = [
        "  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                  for i, (c, w) in enumerate(zip(r, widths, strict=True)))
        for r in [head, *rows]
    ]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)
