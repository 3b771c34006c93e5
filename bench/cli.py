"""``avatar-bench``: one sub-command per module.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int`` (the exit code). Errors of the project's exception trees are printed as one
line on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from adapter.errors import AdapterError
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
}


def _known_errors() -> tuple[type[BaseException], ...]:
    """The project's exception roots: their messages are printed as one line, exit code 2."""
    return (AdapterError, SceneError, BenchError)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="avatar-bench",
        description="Online avatar motion adaptation (Choi et al.) with a MuJoCo test-bench.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, modname in COMMANDS.items():
        mod = importlib.import_module(modname)
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0
    try:
        return int(args._run(args) or 0)
    except _known_errors() as e:
        print(f"avatar-bench {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"avatar-bench {args.command}: interrupted", file=sys.stderr)
        return 130
