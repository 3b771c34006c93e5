"""``avatar-bench``: one sub-command per module.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int`` (the exit code). :func:`main` is the one top-level handler: every error,
of the project's exception trees or not, reaches the user as one line on stderr
(``avatar-bench COMMAND: error: ...``), never as a traceback; ``--debug`` (or
``AVATAR_BENCH_DEBUG=1``) shows the traceback too. Usage errors are one line as well.

Exit codes: 0 ok; 1 a check failed (gate, check-pair, a sweep with error cells); 2 bad input or
usage (and any unexpected error, reported as one line); 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import threading
import traceback
from functools import partialmethod
from importlib import metadata

import mujoco
import numpy as np
from tqdm import tqdm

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


EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
MSG_ERROR = "{prog}: error: {message}"
MSG_UNEXPECTED = "{prog}: error: {kind}: {message} (unexpected; --debug shows the traceback)"
MSG_INTERRUPTED = "{prog}: interrupted"
EPILOG = ("exit codes: 0 ok, 1 a check failed (gate, check-pair, sweep error cells), 2 bad input "
          "or usage; --debug shows the traceback of an error")


class OneLineParser(argparse.ArgumentParser):
    """argparse with usage errors as one line (``PROG: error: MESSAGE (see PROG --help)``)."""

    def error(self, message: str):  # noqa: ANN201 - NoReturn
        self.exit(EXIT_BAD_INPUT, MSG_ERROR.format(
            prog=self.prog, message=f"{message} (see {self.prog} --help)") + "\n")


def one_line(text: object) -> str:
    """``text`` with its whitespace runs (newlines included) as single spaces."""
    return " ".join(str(text).split())


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="avatar-bench",
        description="Online avatar motion adaptation (Choi et al.) with a MuJoCo test-bench.",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=version_string())
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an error (also AVATAR_BENCH_DEBUG=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name, modname in COMMANDS.items():
        mod = importlib.import_module(modname)
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP, epilog=EPILOG)
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show the traceback of an error")
        mod.add_arguments(p)
        if name in LONG_COMMANDS:
            p.add_argument("-q", "--quiet", action="store_true",
                           help="no progress bars and no notices (results and errors still print)")
        p.set_defaults(_run=mod.run)
    return parser


def _silence_progress_bars() -> None:
    """-q: every tqdm bar disabled, in this process (tqdm read its environment defaults when it
    was imported, so its constructor default is replaced) and in spawned workers (environment)."""
    os.environ["TQDM_DISABLE"] = "1"
    tqdm.__init__ = partialmethod(tqdm.__init__, disable=True)


#: the compilation notice waits this long (s): a run that fails on bad input before then
#: prints its one error line and nothing else
NOTICE_DELAY_S = 3.0


def _announce_compilation(args: argparse.Namespace) -> threading.Timer | None:
    """Say once, before the first compile, why the first run of a long command is slow: a
    timer that prints the notice unless the run is over (cancelled) within NOTICE_DELAY_S."""
    if args.command in LONG_COMMANDS and not getattr(args, "quiet", False):
        todo = kernels_to_compile()
        if todo:
            msg = (f"compiling kernels (first run only, about 30 s; {len(todo)} numba kernels, "
                   "cached for later runs)")
            timer = threading.Timer(NOTICE_DELAY_S, lambda: print(msg, file=sys.stderr,
                                                                  flush=True))
            timer.daemon = True
            timer.start()
            return timer
    return None


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit code. No exception escapes (see the module doc)."""
    debug = os.environ.get("AVATAR_BENCH_DEBUG", "") not in ("", "0")
    prog = "avatar-bench"
    notice = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        debug = debug or bool(getattr(args, "debug", False))
        if not getattr(args, "_run", None):
            parser.print_help()
            return EXIT_OK
        prog = f"avatar-bench {args.command}"
        if getattr(args, "quiet", False):
            _silence_progress_bars()
        notice = _announce_compilation(args)
        return int(args._run(args) or 0)
    except SystemExit as e:  # argparse (--help, usage errors) and explicit exits
        return e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        print(MSG_INTERRUPTED.format(prog=prog), file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into `head`: not an error of the run
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the exit-time flush
        except OSError:
            pass
        return EXIT_OK
    except Exception as e:  # noqa: BLE001 - the one top-level handler
        if debug:
            traceback.print_exc()
        if isinstance(e, _known_errors()):
            msg = MSG_ERROR.format(prog=prog, message=one_line(e))
        elif isinstance(e, OSError) and e.filename is not None:
            msg = MSG_ERROR.format(prog=prog, message=one_line(
                f"{e.filename}: {e.strerror or e}"))
        else:
            msg = MSG_UNEXPECTED.format(prog=prog, kind=type(e).__name__,
                                        message=one_line(e) or "no message")
        print(msg, file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        if notice is not None:
            notice.cancel()


if __name__ == "__main__":
    raise SystemExit(main())
