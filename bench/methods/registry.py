"""Which methods the bench knows: the one registry of method names (built-ins and plugins).

A method is named on the command line in one of two ways (docs/METHODS.md):

- ``NAME``: an entry point of the group ``avatar_adapt.methods`` (``NAME = "module:factory"``).
  The built-ins are registered exactly so, in this project's pyproject.toml (``tps``, ``affine``,
  ``naive``: the paper's adapter under its three mappings; ``mink``: the IK baseline). A source
  checkout run without reinstalling (``PYTHONPATH``) also reads the group from its own
  pyproject.toml, so a built-in added there works before ``pip install -e .`` is rerun.
- ``MODULE:NAME``: ``NAME`` (dotted attributes allowed) of a module importable from the Python
  path, e.g. ``--method mymod:factory`` with ``PYTHONPATH=dir/of/mymod``.

The method string, exactly as given, is what tables, parquet rows and plots show. Names are
resolved here without importing anything (:func:`parse_method`), so a typo fails before any work;
:func:`load_factory` imports the factory when a stream starts.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import re
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from adapter.mapping.space import METHODS as MAPPINGS
from bench.errors import BenchError

ENTRY_POINT_GROUP = "avatar_adapt.methods"
#: what demo and corpus run when no method is given: the paper's adapter under its three mappings
DEFAULT_METHODS: tuple[str, ...] = MAPPINGS
_TARGET = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")
_SOURCE_PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"

MethodFactory = Callable[..., Any]


class MethodError(BenchError):
    """A --method value names no method, or a method cannot be loaded (one line, names it)."""


@dataclass(frozen=True)
class MethodRef:
    """A resolved method name: ``name`` as the user gave it, ``target`` ``"module:attr"``."""

    name: str
    target: str

    @property
    def module(self) -> str:
        return self.target.partition(":")[0]

    @property
    def attr(self) -> str:
        return self.target.partition(":")[2]


@functools.lru_cache(maxsize=1)
def registered() -> dict[str, str]:
    """Entry points of the ``avatar_adapt.methods`` group: ``{name: "module:attr"}``.

    Installed distributions first, then this source tree's pyproject.toml (if there is one and
    it is avatar-adapt's) over them: the code being run decides what its built-ins are."""
    out = {ep.name: ep.value for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
    out.update(_source_entry_points(_SOURCE_PYPROJECT))
    return out


def _source_entry_points(pyproject: Path) -> dict[str, str]:
    if not pyproject.is_file():
        return {}
    try:
        data = tomllib.loads(pyproject.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return {}
    project = data.get("project", {})
    if project.get("name") != "avatar-adapt":
        return {}
    group = project.get("entry-points", {}).get(ENTRY_POINT_GROUP, {})
    return {str(k): str(v) for k, v in group.items()}


def available() -> tuple[str, ...]:
    """Registered method names, sorted."""
    return tuple(sorted(registered()))


def method_help() -> str:
    """The --method help text (lists the registered names)."""
    return (f"a registered method ({', '.join(available())}) or MODULE:NAME, a factory "
            "NAME(pair, skeleton, roles, config) importable from the Python path (docs/METHODS.md)")


def parse_method(text: str) -> MethodRef:
    """Resolve a --method value without importing it; MethodError if it names nothing."""
    name = text.strip()
    if ":" in name:
        if not _TARGET.match(name):
            raise MethodError(f"--method {text!r}: expected MODULE:NAME (e.g. mymod:factory)")
        return MethodRef(name, name)
    reg = registered()
    if name not in reg:
        raise MethodError(f"--method {text!r}: unknown method; registered: "
                          f"{', '.join(available()) or 'none'} (or MODULE:NAME)")
    return MethodRef(name, reg[name])


def parse_method_list(text: str | Iterable[str]) -> tuple[str, ...]:
    """``"tps,mink"`` (or a list of such strings) -> checked, de-duplicated method names."""
    items = [text] if isinstance(text, str) else list(text)
    names: list[str] = []
    for item in items:
        for part in str(item).split(","):
            if part.strip():
                ref = parse_method(part)
                if ref.name not in names:
                    names.append(ref.name)
    if not names:
        raise MethodError("no method given (expected a comma list, e.g. tps,mink)")
    return tuple(names)


def add_method_arguments(p: argparse.ArgumentParser, default: Iterable[str]) -> None:
    """``--methods M1,M2`` (default ``default``) and the repeatable ``--method M``.

    ``--method`` adds to an explicit ``--methods`` and replaces the default otherwise (read them
    back with :func:`methods_from_args`).
    """
    shown = ",".join(default)
    p.add_argument("--methods", default=None, metavar="M1,M2",
                   help=f"comma list of methods (default: {shown}); each {method_help()}")
    p.add_argument("--method", action="append", metavar="METHOD",
                   help="one more method (repeatable; added to --methods, else replaces the default)")
    p.set_defaults(_default_methods=tuple(default))


def methods_from_args(args: argparse.Namespace) -> tuple[str, ...]:
    """The checked method names given by :func:`add_method_arguments`'s flags."""
    given = [*([args.methods] if args.methods else []), *(args.method or [])]
    return parse_method_list(given or list(args._default_methods))


def load_factory(method: str | MethodRef) -> MethodFactory:
    """Import the factory of a method; MethodError (one line naming the method) if it fails."""
    ref = parse_method(method) if isinstance(method, str) else method
    try:
        obj: Any = importlib.import_module(ref.module)
    except Exception as e:  # noqa: BLE001 - any import failure of a plugin is the plugin's
        raise MethodError(f"method {ref.name}: cannot import module {ref.module} "
                          f"({type(e).__name__}: {_one_line(e)})") from None
    for part in ref.attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise MethodError(f"method {ref.name}: module {ref.module} has no {ref.attr}"
                              ) from None
    if not callable(obj):
        raise MethodError(f"method {ref.name}: {ref.target} is not callable")
    return obj


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__
