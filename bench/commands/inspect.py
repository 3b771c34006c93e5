"""``avatar-bench inspect``: the sanity report of a clip (units, floor, path, contacts, defects)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bench.clips.load import ReadOptions, add_read_arguments
from bench.clips.sanity import inspect_motion, load_clip

HELP = "sanity report of a motion clip: floor, grounding, heading, contacts, anomalies"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("clip", help="motion: .amc (needs --asf) or .bvh")
    p.add_argument("--asf", help="ASF skeleton of an AMC clip")
    p.add_argument("--amc-fps", type=float, default=120.0,
                   help="capture rate of the AMC clip (default: 120, CMU)")
    p.add_argument("--keep-rest", action="store_true",
                   help="keep a BVH's rest-pose frame 0 (dropped by default when detected)")
    p.add_argument("--json", metavar="OUT", help="also write the report as JSON to OUT (keys "
                   "include scale_m_per_unit, up_axis, roles, standing_pelvis_m, root_path_m, "
                   "frames, fps)")
    add_read_arguments(p)


def run(args: argparse.Namespace) -> int:


    motion, info = load_clip(args.clip, asf=args.asf, fps=args.amc_fps, keep_rest=args.keep_rest,
                             options=ReadOptions.from_args(args))
    report = inspect_motion(motion, info)
    print(report.format())
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report.to_dict(), indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0
