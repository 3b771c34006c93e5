"""``avatar-bench render``: MP4 (or PNG contact sheet) of the user and the avatar side by side."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from adapter.motion.bvh import read_bvh
from adapter.motion.roles import roles_for
from bench import flags
from bench.clips.load import ReadOptions, add_read_arguments
from bench.errors import BenchError
from bench.io import check_input, output_file
from bench.methods import method_help
from bench.pipeline import adapt_clip, default_clip, load_clip, load_pair_arg, place_clip
from bench.probe.render import ViewConfig, render_frames_png, render_video, select_gl

HELP = "render the user in the local room beside the avatar in the remote room (MP4 / PNG)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--motion", required=True,
                   help="user motion (.bvh, .amc with --asf) or 'default' (generated office clip)")
    p.add_argument("--pair", help="scene pair folder or shipped pair name (default with "
                   "--motion default: office)")
    p.add_argument("--avatar", help="avatar motion .bvh (e.g. from `adapt` with the same --place);"
                   " without it the adapter is run")
    p.add_argument("--asf", help="ASF skeleton for an AMC motion")
    p.add_argument("--method", default="tps", metavar="METHOD",
                   help=f"when the avatar is computed: {method_help()} (default: tps)")
    p.add_argument("--place", default="auto", choices=["auto", "always", "none"],
                   help="move a real clip rigidly into the local room if it does not fit as "
                   "captured, as `adapt` does (default: auto)")
    p.add_argument("--show-cp", action="store_true", help="draw the control points (cp.* sites)")
    p.add_argument("--fps", type=flags.number(1.0, flags.VIDEO_FPS_MAX), default=30.0,
                   help=f"video frame rate (1 to {flags.VIDEO_FPS_MAX:g}, default 30)")
    p.add_argument("--width", type=flags.integer(flags.PIXELS_MIN, flags.PIXELS_MAX), default=640,
                   help="width of each half (pixels, default 640)")
    p.add_argument("--height", type=flags.integer(flags.PIXELS_MIN, flags.PIXELS_MAX),
                   default=480, help="height (pixels, default 480)")
    p.add_argument("--camera", default="room", choices=["room", "track"],
                   help="room overview (default: both rooms from one direction at one scale, "
                   "orthographic, equal metres per pixel) or a camera following the root")
    p.add_argument("--no-shadows", action="store_true", help="no shadows (~2x faster under "
                   "software GL; floating and sinking are harder to judge)")
    p.add_argument("--grid", type=flags.number(0.0, 10.0), default=0.5, metavar="M",
                   help="floor grid spacing in metres, whole metres darker (0: none; default 0.5)")
    p.add_argument("--sheet", type=flags.integer(0, 64), metavar="N", default=0,
                   help="also write OUT with .png: a contact sheet of N frames (at most 64)")
    p.add_argument("--out", default="out/render.mp4", help="output .mp4 (or .png for a sheet); "
                   "a file avatar-bench did not write is not replaced without --force")
    add_read_arguments(p, height_flag="--body-height")
    flags.add_force(p, "the --out file (and its .png sheet)")


def _avatar_motion(args: argparse.Namespace, clip, pair, roles):
    """(avatar Motion, how it was obtained)."""

    user = clip.motion
    if args.avatar:
        av = read_bvh(check_input(args.avatar, "avatar motion file"))
        if len(av) == len(user) + 1:  # written with its rest frame
            av = av.drop_first()
        if av.skeleton.n_joints != user.skeleton.n_joints:
            raise BenchError(f"{args.avatar}: {av.skeleton.n_joints} joints, the user motion "
                             f"has {user.skeleton.n_joints}")
        if len(av) != len(user):
            print(f"render: note: {args.avatar} has {len(av)} frames, the user {len(user)}; "
                  "showing the common part", file=sys.stderr)
        return av, args.avatar

    res = adapt_clip(pair, clip, method=args.method, roles=roles)
    for line in res.metrics["method_faults"]:
        print(f"avatar-bench render: {line}", file=sys.stderr)
    return res.avatar, f"method {args.method}"


def run(args: argparse.Namespace) -> int:


    out = Path(args.out)
    if out.suffix.lower() not in (".mp4", ".png"):
        raise BenchError(f"--out {out}: expected a .mp4 video or a .png contact sheet")
    inputs = (args.motion, args.avatar, args.asf)
    output_file(out, "render", args.force, inputs=inputs)
    if args.sheet and out.suffix.lower() != ".png":
        output_file(out.with_suffix(".png"), "render", args.force, inputs=inputs)
    select_gl()  # fail early, with the install hint, before any adaptation work
    if args.motion == "default":
        clip, pair = default_clip()
        if args.pair:
            pair = load_pair_arg(args.pair)
    else:
        if not args.pair:
            raise BenchError("render: --pair is required unless --motion default")
        clip = load_clip(args.motion, asf=args.asf, options=ReadOptions.from_args(args))
        pair = load_pair_arg(args.pair)
        clip = place_clip(clip, pair, args.place)
    roles = roles_for(clip.motion.skeleton)
    avatar, source = _avatar_motion(args, clip, pair, roles)
    view = ViewConfig(width=args.width, height=args.height, camera=args.camera,
                      show_cp=args.show_cp, shadows=not args.no_shadows, grid=args.grid)
    if out.suffix.lower() == ".png":
        idx = render_frames_png(clip.motion, avatar, pair, roles, out, args.sheet or 6, view)
        print(f"wrote {out}: frames {idx} (avatar: {source})")
        return 0
    t0 = time.perf_counter()
    n = render_video(clip.motion, avatar, pair, roles, out, fps=args.fps, view=view)
    rate = n / max(time.perf_counter() - t0, 1e-9)
    print(f"wrote {out}: {n} frames at {args.fps:g} fps, {2 * view.width}x{view.height} "
          f"(avatar: {source}, GL: {select_gl()}; rendered and encoded at {rate:.1f} frames/s)")
    if args.sheet:
        png = out.with_suffix(".png")
        idx = render_frames_png(clip.motion, avatar, pair, roles, png, args.sheet, view)
        print(f"wrote {png}: frames {idx}")
    return 0
