"""``avatar-bench convert``: ASF/AMC (or BVH) -> BVH, optionally resampled to another frame rate."""

from __future__ import annotations

import argparse
from pathlib import Path

from adapter.motion.bvh import write_bvh
from adapter.motion.resample import resample
from bench import flags
from bench.clips.checks import check_rate
from bench.clips.load import ReadOptions, add_read_arguments
from bench.clips.sanity import load_clip
from bench.errors import BenchError
from bench.io import check_input, check_text, output_atomic, output_file

HELP = "convert an AMC (with --asf) or BVH clip to BVH, optionally resampling with --fps"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("clip", help="input motion: .amc (needs --asf) or .bvh")
    p.add_argument("--asf", help="ASF skeleton of an AMC clip")
    p.add_argument("--out", required=True, help="output .bvh file, written atomically (a file "
                   "avatar-bench did not write is not replaced without --force; never the input)")
    p.add_argument("--fps", type=flags.fps,
                   help="output frame rate (default: the input's); resamples (slerp) if different")
    p.add_argument("--amc-fps", type=flags.fps, default=120.0,
                   help="capture rate of the AMC clip, which has no rate field (default: 120, CMU)")
    p.add_argument("--scale", type=flags.number(0.0, 1e3, lo_open=True),
                   help="metres per BVH file unit (default: a BVH input's own; 0.01 = cm for AMC)")
    add_read_arguments(p)
    flags.add_force(p, "the --out file")


def run(args: argparse.Namespace) -> int:


    if Path(args.out).suffix.lower() != ".bvh":
        raise BenchError(f"convert: --out {args.out}: only .bvh output is supported")
    check_input(args.clip, "motion file")
    if str(args.clip).lower().endswith(".amc"):
        check_text(args.clip, "AMC motion file")
    if args.asf:
        check_text(args.asf, "ASF skeleton file")
    output_file(args.out, "convert", args.force, inputs=(args.clip, args.asf))
    motion, info = load_clip(args.clip, asf=args.asf, fps=args.amc_fps, keep_rest=True,
                             options=ReadOptions.from_args(args))
    check_rate(motion, args.clip)
    scale = args.scale
    if scale is None and info.fmt == "bvh":
        scale = info.scale
    src_fps = motion.fps
    out = motion
    if args.fps is not None and abs(args.fps - motion.fps) > 1e-9 * motion.fps:
        out = resample(motion, args.fps)
    with output_atomic(args.out, "convert") as tmp:  # a kill leaves the old file or the new
        write_bvh(out, tmp, scale=scale)
    print(f"wrote {args.out}: {len(out)} frames at {out.fps:g} fps "
          f"(from {len(motion)} at {src_fps:g} fps), {out.skeleton.n_joints} joints, "
          f"1 unit = {scale if scale is not None else 0.01:g} m")
    return 0
