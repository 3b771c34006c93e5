"""``avatar-bench generate``: a generated user clip (BVH) with its per-frame labels (CSV)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from adapter.motion.bvh import write_bvh
from bench import flags
from bench.errors import BenchError
from bench.io import output_atomic, output_file
from bench.motion_gen.generator import generate
from bench.motion_gen.skeletons import skeleton_by_name
from mjcf_scenes.loader import load_scene, pair_dir, shipped_pairs

HELP = "generate a user motion in a local scene (BVH + CLIP.labels.csv)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", required=True, help="local scene MJCF, or a shipped pair name "
                   "(office, lounge, corridor: uses its local.xml)")
    p.add_argument("--script", help="action script TOML (default: walk in at a free entrance, "
                   "sit on each seat, touch each table/desk/counter, walk past the other "
                   "furniture, walk out across the room)")
    p.add_argument("--seed", type=flags.integer(0, 2**63 - 1), default=0,
                   help="random seed (default 0)")
    p.add_argument("--skeleton", default="cmu", choices=["cmu", "mixamo"],
                   help="built-in skeleton (default cmu)")
    p.add_argument("--fps", type=flags.number(10.0, 1000.0), default=120.0,
                   help="frame rate (Hz, 10 to 1000; default 120)")
    p.add_argument("--out", required=True, help="output CLIP.bvh (labels go to CLIP.labels.csv); "
                   "files avatar-bench did not write are not replaced without --force")
    p.add_argument("--skip-unreachable", action="store_true",
                   help="leave out a scripted action that cannot be done (one line on stderr "
                        "names it, the object and the reason) instead of stopping")
    flags.add_force(p, "CLIP.bvh and CLIP.labels.csv")


def labels_path(bvh: str | Path) -> Path:
    """CLIP.labels.csv beside CLIP.bvh."""
    bvh = Path(bvh)
    return bvh.with_name(bvh.stem + ".labels.csv")


def load_scene_arg(arg: str):  # noqa: ANN201 - returns mjcf_scenes.Scene
    """A scene from an MJCF path or a shipped pair name (its local room)."""

    if arg in shipped_pairs():
        return load_scene(pair_dir(arg) / "local.xml")
    return load_scene(arg)


def run(args: argparse.Namespace) -> int:

    out = Path(args.out)
    if out.suffix.lower() != ".bvh":
        raise BenchError(f"--out {out}: expected CLIP.bvh")
    output_file(out, "generate", args.force, inputs=(args.scene, args.script))
    output_file(labels_path(out), "generate", args.force)
    scene = load_scene_arg(args.scene)
    skipped: list[str] = []
    motion, labels = generate(scene, args.script, skeleton_by_name(args.skeleton), args.fps,
                              args.seed, skip_unreachable=args.skip_unreachable,
                              skipped=skipped)
    for msg in skipped:
        print(f"skipped: {msg}", file=sys.stderr)
    with output_atomic(out, "generate") as tmp:
        write_bvh(motion, tmp)
    with output_atomic(labels_path(out), "generate") as tmp:
        labels.write_csv(tmp)
    n_contact = sum(any(row) for row in labels.contacts)
    print(f"wrote {out} ({motion.n_frames} frames, {motion.duration:.1f} s at {motion.fps:g} fps, "
          f"{motion.skeleton.n_joints} joints) and {labels_path(out)} "
          f"({n_contact} frames with contacts)")
    return 0
