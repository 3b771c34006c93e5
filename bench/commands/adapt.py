"""``avatar-bench adapt``: run the adapter on a motion stream and the probe on both rooms."""

from __future__ import annotations

import argparse
import ctypes
import sys
import warnings

import metrics as M
from adapter.config import AdapterConfig
from adapter.motion.roles import roles_for
from bench import flags
from bench.clips.load import ReadOptions, add_read_arguments
from bench.evaluation.tables import format_table
from bench.io import OutputDir
from bench.methods import fault_exit_code, method_help, parse_method
from bench.pipeline import adapt_clip, load_pair_arg, placement_line, prepare_clip
from bench.reports.run_outputs import write_outputs

HELP = "adapt a user motion from a pair's local room to its remote room and measure both"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--motion", required=True, help="user motion: .bvh, or .amc with --asf")
    p.add_argument("--pair", required=True, help="scene pair folder (local.xml, remote.xml) or a "
                   "shipped pair name (office, lounge, corridor)")
    p.add_argument("--method", default=None, metavar="METHOD",
                   help=f"{method_help()} (default: the --config file's method, else tps, the "
                   "paper's adapter)")
    p.add_argument("--config", help="AdapterConfig TOML file (defaults: the paper's)")
    p.add_argument("--asf", help="ASF skeleton for an AMC motion")
    p.add_argument("--fps", type=flags.fps, help="resample the motion to this rate first "
                   f"(Hz, {flags.FPS_MIN:g} to {flags.FPS_MAX:g})")
    p.add_argument("--place", default="auto", choices=["auto", "always", "none"],
                   help="move a real clip rigidly into the local room if it does not fit as "
                   "captured (default: auto)")
    p.add_argument("--no-physics", action="store_true",
                   help="skip the root-residual physics check (mj_inverse), ~0.4 ms/frame")
    p.add_argument("--out", default="out/adapt", help="output folder (default: out/adapt); a "
                   "non-empty folder that is not an earlier adapt output is refused")
    add_read_arguments(p)
    flags.add_force(p, "avatar.bvh, metrics.json, frames.csv and paths.png")


MMAP_THRESHOLD_BYTES = 16 << 20  # blocks this big or bigger are mapped and unmapped on free


def _libc() -> ctypes.CDLL | None:
    """glibc, for its allocator's knobs; None elsewhere (the knobs are then skipped)."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        return libc if hasattr(libc, "malloc_trim") and hasattr(libc, "mallopt") else None
    except OSError:
        return None


def bound_heap() -> None:
    """Keep the process's resident memory close to what it holds (issue 17: ``adapt`` on a
    41k-frame clip): arrays of 16 MB or more are mapped and given back when freed (glibc would
    otherwise raise that threshold to 32 MB after the first big free and keep such blocks in
    its heap), and the free heap is returned now. A long clip's passes each free tens of MB
    of temporaries; without this they stay resident and the peaks add up (on the 40,749-frame
    clip: peak 708 MB with the trims alone, 674 MB with the threshold too; a 1-4 MB threshold
    gives the same peak for 3-5 s more system time in page faults)."""
    libc = _libc()
    if libc is not None:
        libc.mallopt(-3, MMAP_THRESHOLD_BYTES)  # M_MMAP_THRESHOLD (fixes it: no dynamic growth)
        libc.malloc_trim(0)


def run(args: argparse.Namespace) -> int:
    bound_heap()
    config = AdapterConfig.from_toml(args.config) if args.config else AdapterConfig()
    method = parse_method(args.method or config.method).name  # the config's unless given
    od = OutputDir.claim(args.out, "adapt", args.force)  # refuse before the work, not after
    pair = load_pair_arg(args.pair)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        clip = prepare_clip(args.motion, pair, args.place, asf=args.asf, fps=args.fps,
                            options=ReadOptions.from_args(args))
    for note in clip.notes.get("read_notes", []):
        print(f"read: {note}")
    if (line := placement_line(clip)) is not None:
        print(line)
    for w in caught:
        print(f"warning: {w.message}")
    roles = roles_for(clip.motion.skeleton)
    bound_heap()  # the file's reading and checks are done
    result = adapt_clip(pair, clip, method=method, config=config, roles=roles,
                        physics=not args.no_physics)
    bound_heap()  # the probes and the metrics' temporaries are freed
    out = write_outputs(result, clip, pair, roles, od)
    m = result.metrics
    print(f"{clip.name} in {pair.name} ({method}): {m['frames']} frames, "
          f"adapter {M.fmt(m['adapter_ms_median'])} ms median / {M.fmt(m['adapter_ms_p99'])} "
          "ms p99")
    print(format_table({method: m}))
    for a in clip.notes.get("anomalies", []):
        print(f"clip anomaly (the user's, not the adapter's): {a}")
    print(f"wrote {out}/avatar.bvh, metrics.json, frames.csv, paths.png")
    for line in m["method_faults"]:
        print(f"avatar-bench adapt: {line}", file=sys.stderr)
    return fault_exit_code(m["method_faults"])
