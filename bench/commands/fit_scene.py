"""``avatar-bench fit-scene``: a local scene fitted to a real clip's contacts, and a remote one."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench import flags
from bench.clips.load import ReadOptions, add_read_arguments
from bench.errors import BenchError
from bench.spaces.fit_scene import FitConfig, fit_clip

HELP = "fit furniture under a clip's contacts: writes DIR/local.xml, remote.xml, user.bvh, labels"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--motion", required=True, help="user clip (.bvh; a CMU T-pose frame 0 is "
                   "dropped)")
    p.add_argument("--out", required=True, help="DIR/local.xml to write (remote.xml, user.bvh "
                   "and user.labels.csv go beside it); a non-empty DIR that is not an earlier "
                   "fit-scene output is refused")
    p.add_argument("--clearance", type=flags.number(0.0, 5.0, lo_open=True), default=0.35,
                   help="walking obstacles: distance from the pelvis path (m, default 0.35)")
    add_read_arguments(p)
    flags.add_force(p, "local.xml, remote.xml, user.bvh and user.labels.csv")


def run(args: argparse.Namespace) -> int:

    out = Path(args.out)
    if out.suffix != ".xml":
        raise BenchError(f"--out {out}: expected DIR/local.xml")
    res = fit_clip(args.motion, out, FitConfig(clearance=args.clearance),
                   options=ReadOptions.from_args(args), force=args.force)
    print(f"{args.motion}: {len(res.motion)} frames, floor shift {res.floor_shift:+.3f} m")
    for note in res.notes:
        print(f"  note: {note}")
    for c in res.contacts:
        print(f"  {c.kind:<5} {c.joint:<6} frames {c.start}-{c.end} at {c.height:.3f} m -> {c.obj}")
    for o in res.objects:
        print(f"  {o.name:<15} {o.kind:<9} top {o.top_z:.3f} m at {o.center.round(2).tolist()}")
    print(f"wrote {out}, {out.parent / 'remote.xml'}, {out.parent / 'user.bvh'}, "
          f"{out.parent / 'user.labels.csv'}")
    return 0
