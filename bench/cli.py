"""``avatar-bench``: one sub-command per module.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int`` (the exit code). Errors of the project's exception trees are printed as one
line on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from importlib import metadata

import mujoco
import numpy as np

from adapter.errors import AdapterError
from adapter.kernels import kernels_to_compile
from bench.errors import BenchError
from mjcf_scenes.errors import SceneError

# command name -> module (each defines HELP, add_arguments(parser) and run(args) -> exit code).
COMMANDS: dict[str, str] = {
    "demo": "bench.commands.demo",
    "adapt": "bench.commands.adapt",
    "render": "bench.commands.render",
    "perf": "bench.commands.perf",
    "check-pair": "bench.commands.check_pair",
    "generate": "bench.commands.generate",
    "fit-scene": "bench.commands.fit_scene",
    "convert": "bench.commands.convert",
    "inspect": "bench.commands.inspect",
    "corpus": "bench.commands.corpus",
    "sweep": "bench.commands.sweep",
    "tune": "bench.commands.tune",
    "gate": "bench.commands.gate",
    "report": "bench.commands.report",
    "suite": "bench.commands.suite",
}


# Commands that run the adapter (and so its numba kernels) or long loops: they take -q/--quiet.
LONG_COMMANDS = ("demo", "adapt", "render", "perf", "corpus", "sweep", "tune", "generate", "fit-scene",
                 "suite")


def version_string() -> str:
    """``avatar-bench X (mujoco Y, numpy Z)``: the versions a bug report needs."""
    try:
        own = metadata.version("avatar-adapt")
    except metadata.PackageNotFoundError:  # running from a source tree that is not installed
        own = "unknown"
    return f"avatar-bench {own} (mujoco {mujoco.__version__}, numpy {np.__version__})"


def _known_errors() -> tuple[type[BaseException], ...]:
    """The project's exception roots: their messages are printed as one line, exit code 2."""
    return (AdapterError, SceneError, BenchError)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="avatar-bench",
        description="Online avatar motion adaptation (Choi et al.) with a MuJoCo test-bench.",
    )
    parser.add_argument("--version", action="version", version=version_string())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, modname in COMMANDS.items():
        mod = importlib.import_module(modname)
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        if name in LONG_COMMANDS:
            p.add_argument("-q", "--quiet", action="store_true",
                           help="no progress bars and no notices (results and errors still print)")
        p.set_defaults(_run=mod.run)
    return parser


def _announce_compilation(args: argparse.Namespace) -> None:
    """Say once, before the first compile, why the first run of a long command is slow."""
    if args.command in LONG_COMMANDS and not getattr(args, "quiet", False):
        todo = kernels_to_compile()
        if todo:
            print(f"compiling kernels (first run only, about 30 s; {len(todo)} numba kernels, "
                  "cached for later runs)", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0
    if getattr(args, "quiet", False):
        os.environ["TQDM_DISABLE"] = "1"  # tqdm reads it at every bar, here and in workers
    _announce_compilation(args)
    try:
        return int(args._run(args) or 0)
    except _known_errors() as e:
        print(f"avatar-bench {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"avatar-bench {args.command}: interrupted", file=sys.stderr)
        return 130
