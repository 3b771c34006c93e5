"""Numba's on-disk cache, in a folder keyed by the source of the whole ``adapter`` package.

Every hot-path kernel is compiled with ``cache=True`` (adapter.kernels). Numba stamps a cached
kernel with its own file's modification time and size only, not with the files of the kernels
it calls: after an update that changes ``adapter/solver.py`` but not ``adapter/stages.py``,
the cached stage kernels still hold the old solver inlined, with the old argument layout, and
the process crashes (a segmentation fault: seen after a ``git pull`` of an editable install,
deterministic until the cache was moved aside). So the cache lives in a folder named by a hash
of every ``.py`` file of the package: any change anywhere in it starts a fresh cache (one
recompile, ~30 s), and switching back to a version reuses that version's folder.

Where: ``$AVATAR_ADAPT_NUMBA_CACHE``, else ``$NUMBA_CACHE_DIR`` (numba's own setting), else the
package's ``__pycache__`` when writable, else ``~/.cache/avatar-adapt/numba``; in each, the
subfolder ``adapter-<hash>``. :func:`configure` must run before any kernel module is imported
(``adapter/__init__.py`` calls it first); kernels outside the package that call adapter
kernels (bench.probe.kernels) import ``adapter`` first and share the key.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from numba.core import config as numba_config

__all__ = ["cache_dir", "configure", "source_key"]

PACKAGE = Path(__file__).resolve().parent


def source_key(package: Path = PACKAGE) -> str:
    """16 hex digits of the SHA-1 over every ``.py`` file of ``package`` (path and bytes)."""
    h = hashlib.sha1()
    for f in sorted(package.rglob("*.py")):
        h.update(str(f.relative_to(package)).encode())
        h.update(b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _base() -> Path:
    for var in ("AVATAR_ADAPT_NUMBA_CACHE", "NUMBA_CACHE_DIR"):
        if os.environ.get(var):
            return Path(os.environ[var])
    pyc = PACKAGE / "__pycache__"
    try:
        pyc.mkdir(exist_ok=True)
        if os.access(pyc, os.W_OK):
            return pyc
    except OSError:
        pass
    return Path.home() / ".cache" / "avatar-adapt" / "numba"


def cache_dir() -> Path:
    """The folder numba caches this version of the package's kernels in."""
    return _base() / f"adapter-{source_key()}"


def configure() -> Path:
    """Point numba's cache at :func:`cache_dir` (before any ``cache=True`` kernel is defined)."""
    d = cache_dir()
    numba_config.CACHE_DIR = str(d)
    return d
