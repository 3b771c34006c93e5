"""``avatar-bench demo``: the embedded default, nothing to download.

A generated user motion in the shipped ``office`` pair (walk in, sit, stand, touch the table, walk
out), adapted with all three mappings side by side (tps, the paper's; affine, Jo et al. 2015;
naive copy), with the key metrics printed as a table and each run's files written.
``--markdown`` also prints the table as README's "Measured" section shows it (a test holds README
to it); ``--check-against OTHER/summary.json`` compares this run with another one (e.g. under
another MuJoCo release, as .ci/run does): exit 1 unless every length figure agrees within 1 mm and
every other printed figure is equal.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from tqdm import tqdm

from adapter.motion.roles import roles_for
from bench import flags
from bench.errors import BenchError
from bench.evaluation.tables import compare_summaries, format_markdown, format_table
from bench.io import OutputDir
from bench.methods import DEFAULT_METHODS, add_method_arguments, fault_exit_code, methods_from_args
from bench.pipeline import adapt_clip, default_clip
from bench.reports.run_outputs import write_outputs

HELP = "run the embedded default (generated office clip) with tps, affine and naive mappings"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="demo_out", help="output folder (default: demo_out); a "
                   "non-empty folder that is not an earlier demo output is refused")
    add_method_arguments(p, DEFAULT_METHODS)
    p.add_argument("--markdown", action="store_true",
                   help="also print the key metrics as README's markdown table")
    p.add_argument("--check-against", metavar="SUMMARY_JSON",
                   help="another demo's summary.json: exit 1 unless the figures agree "
                   "(lengths within 1 mm, the rest as printed)")
    flags.add_force(p, "summary.json and METHOD/(avatar.bvh, metrics.json, frames.csv, paths.png)")


def _read_summary(path: str) -> dict:
    try:
        other = json.loads(Path(path).read_text())
    except OSError as e:
        raise BenchError(f"--check-against {path}: cannot read ({e.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise BenchError(f"--check-against {path}: not JSON ({e})") from None
    if not isinstance(other, dict) or not all(isinstance(v, dict) and "avatar" in v
                                              for v in other.values()):
        raise BenchError(f"--check-against {path}: not a demo summary.json "
                         "(method -> metrics with an 'avatar' block)")
    return other


def run(args: argparse.Namespace) -> int:
    methods = methods_from_args(args)
    other = _read_summary(args.check_against) if args.check_against else None
    od = OutputDir.claim(args.out, "demo", args.force)
    t0 = time.perf_counter()
    clip, pair = default_clip()
    roles = roles_for(clip.motion.skeleton)
    print(f"user motion: {clip.name}, {len(clip.motion)} frames at {clip.motion.fps:g} fps "
          f"({clip.motion.duration:.1f} s), skeleton with {clip.motion.skeleton.n_joints} joints")
    print(f"scene pair: {pair.name}: objects {', '.join(pair.object_names)}")
    out = od.root
    results = {}
    for method in tqdm(methods, desc="adapting", unit="method"):
        res = adapt_clip(pair, clip, method=method, roles=roles, physics=True)
        write_outputs(res, clip, pair, roles, od, prefix=f"{method}/")
        results[method] = res.metrics
    print(format_table(results))
    faults = [line for m in results.values() for line in m["method_faults"]]
    for line in faults:
        print(f"avatar-bench demo: {line}", file=sys.stderr)
    if args.markdown:
        print(format_markdown(results))
    od.write_json("summary.json", results, indent=2)
    print(f"wrote {out}/<method>/(avatar.bvh, metrics.json, frames.csv, paths.png) and "
          f"{out}/summary.json in {time.perf_counter() - t0:.1f} s")
    code = fault_exit_code(faults)
    if other is not None:
        mine = json.loads((out / "summary.json").read_text())
        bad = compare_summaries(mine, other)
        for line in bad:
            print(f"DIFFERS {line}")
        print(f"check against {args.check_against}: "
              + ("every figure agrees (lengths within 1 mm)" if not bad
                 else f"{len(bad)} figure(s) differ"))
        code = code or (1 if bad else 0)
    return code
