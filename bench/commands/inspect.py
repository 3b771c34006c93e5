"""``avatar-bench inspect``: the sanity report of a clip (units, floor, path, contacts, defects)."""

from __future__ import annotations

import argparse
import json

from bench import flags
from bench.clips.checks import check_clip
from bench.clips.load import ReadOptions, add_read_arguments
from bench.clips.sanity import inspect_motion, load_clip
from bench.io import check_input, check_text, output_file, write_output

HELP = "sanity report of a motion clip: floor, grounding, heading, contacts, anomalies"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("clip", help="motion: .amc (needs --asf) or .bvh")
    p.add_argument("--asf", help="ASF skeleton of an AMC clip")
    p.add_argument("--amc-fps", type=flags.fps, default=120.0,
                   help="capture rate of the AMC clip (default: 120, CMU)")
    p.add_argument("--keep-rest", action="store_true",
                   help="keep a BVH's rest-pose frame 0 (dropped by default when detected)")
    p.add_argument("--json", metavar="OUT", help="also write the report as JSON to OUT (keys "
                   "include scale_m_per_unit, up_axis, roles, standing_pelvis_m, root_path_m, "
                   "frames, fps; a file avatar-bench did not write is not replaced without "
                   "--force)")
    add_read_arguments(p)
    flags.add_force(p, "the --json file")


def run(args: argparse.Namespace) -> int:


    check_input(args.clip, "motion file")
    if str(args.clip).lower().endswith(".amc"):
        check_text(args.clip, "AMC motion file")
    if args.asf:
        check_text(args.asf, "ASF skeleton file")
    if args.json:
        output_file(args.json, "inspect", args.force, inputs=(args.clip, args.asf))
    motion, info = load_clip(args.clip, asf=args.asf, fps=args.amc_fps, keep_rest=args.keep_rest,
                             options=ReadOptions.from_args(args))
    check_clip(motion, args.clip)  # frame rate, roots in metres, at least 0.5 s
    report = inspect_motion(motion, info)
    print(report.format())
    if args.json:
        write_output(args.json, json.dumps(report.to_dict(), indent=1) + "\n", "inspect")
        print(f"wrote {args.json}")
    return 0
